"""Independent oracle: total potential energy of an axisymmetric polyline.

Shares no code with the shooting solver (only numpy, scipy and the material's
plain-Python strain energy, membrane.materials.Material.reduced_energy): the membrane
is a chain of conical frusta between nodes at reference radii x_i; each
frustum has uniform meridian stretch l1 = |segment| / dx and hoop stretch
l2 = (rho_i + rho_i+1) / (x_i + x_i+1). The total potential

    Pi = sum_e pi x_e dx_e w(l1, l2) - P V + f H,
    w = W / modulus,          (non-dimensional, energy / (2 h modulus r0^2);
                               Mooney-Rivlin: w = (I1 - 3) + (C2/C1)(I2 - 3))

is minimised over the node positions and the plate height H, with the plate
as the bound eta_i <= H (written eta_i = H - g_i, g_i >= 0) and the clamp
rho_N = 1, eta_N = 0. Its discretisation error is O(dx^2) in h0, and the
contact edge is known to about one element.

minimise_bonded is the same energy for a rigid disc bonded to the sheet:
the disc's nodes held at rho = x and at one free height, the
annulus free of any plate.
"""
import numpy as np
from scipy.optimize import minimize

from ..materials import Material, MooneyRivlin


OBJECTIVE_SCALE = 1.0  # energies normalised to order one
LOCKED_ENERGY = 1e30  # the potential of a state where W is not finite


def as_material(material):
    """Return a material law.

    A bare number is Mooney-Rivlin's C2/C1 (the form in which the oracle was first written).
    """
    if isinstance(material, Material):
        return material
    return MooneyRivlin(1.0, float(material))


def potential(z, x, P: float, f: float, material):
    """Pi and its gradient; z = (rho_1..rho_N-1, g_0..g_N-1, H)."""
    material = as_material(material)
    n = x.size - 1
    rho = np.empty(n + 1)
    rho[0] = 0.0
    rho[1:n] = z[:n - 1]
    rho[n] = 1.0
    g = z[n - 1:2 * n - 1]
    H = z[-1]
    eta = np.empty(n + 1)
    eta[:n] = H - g
    eta[n] = 0.0
    value, g_rho, g_eta = _node_energy(rho, eta, x, P, material)
    pi_total = value + f * H
    grad = np.empty_like(z)
    grad[:n - 1] = g_rho[1:n]
    grad[n - 1:2 * n - 1] = -g_eta[:n]
    grad[-1] = np.sum(g_eta[:n]) + f
    if not np.isfinite(pi_total):
        # a trial state outside the law's domain (a Gent sheet past its
        # locking, where W is infinite): an energy above any admissible one,
        # so the line search steps back
        return LOCKED_ENERGY, np.zeros_like(z)
    return pi_total, grad


def graded_mesh(P: float, f: float, n: int):
    """N elements, three quarters of them outside 0.9 rhoG.

    The deformed contact radius rhoG = sqrt(f / (pi P)) follows from the inputs alone and
    bounds the reference one (xG = rhoG / l0 <= rhoG), so a thin free annulus gets its share of
    elements without any knowledge of the solution.
    """
    rho_g = np.sqrt(f / (np.pi * P)) if f > 0 else 0.0
    if rho_g < 0.2:
        return np.linspace(0.0, 1.0, n + 1)
    inner = n // 4
    cut = 0.9 * rho_g
    return np.concatenate((np.linspace(0.0, cut, inner + 1)[:-1],
                           np.linspace(cut, 1.0, n - inner + 1)))


# restarts of L-BFGS-B from where its line search gave up (below)
RESTARTS = 3
# A run is at the doubles' floor when each of its last FLOOR_ITERATIONS iterations lowered the
# energy by at most FLOOR_REDUCTION of itself. Measured (1.5 kPa under 100 g, 100-400
# elements, and 5 kPa under 100 g): the runs that ended on the relative-reduction test took
# at most 1.3e-14 a step over their last 20, those whose line search failed at most 3.2e-13;
# 1e-12 is three times that, and some 5000 doubles' epsilons: a run still descending lowers
# it by far more. (Assumed: no run descends that slowly far from its minimum; the oracle's
# tests check each minimum's height against the mesh's own convergence besides.)
FLOOR_ITERATIONS = 20
FLOOR_REDUCTION = 1e-12


def _lbfgsb(objective, z0, bounds):
    """L-BFGS-B to the doubles' floor, its line search's failure there not taken for another.

    At ftol 1e-15 the last iterations work at the objective's rounding, and there the line
    search can fail ("ABNORMAL") before the relative-reduction test stops the run; which of
    the two ends it depends on the rounding of the BLAS products inside the minimiser, which
    changes with OpenBLAS's thread count (measured: 1.5 kPa under 100 g at 200 and 400
    elements ended ABNORMAL on 2 threads and converged on 1, the energies alike to 1e-13 and
    the heights to 2e-7). A failed search is restarted there with a fresh curvature memory
    (its first step along the projected gradient); a restart that moves goes on to the
    ordinary stopping tests. One that finds no lower energy at its first step, after a run
    whose last iterations were already at the floor (FLOOR_REDUCTION), is the minimum to the
    doubles' floor, and is reported a success, saying so. A failure anywhere else (a wrong
    gradient, say, which fails the first step of the first run) stays a failure. The result
    carries every run's iterations and evaluations.
    """
    options = {"maxiter": 200000, "maxfun": 400000, "ftol": 1e-15, "gtol": 1e-11, "maxcor": 50}

    def run(z):
        energies = []

        def record(intermediate_result):
            energies.append(intermediate_result.fun)

        result = minimize(objective, z, jac=True, method="L-BFGS-B", bounds=bounds,
                          options=options, callback=record)
        last = energies[-FLOOR_ITERATIONS - 1:]
        steps = [abs(a - b) / max(abs(a), abs(b), 1e-300) for a, b in zip(last, last[1:])]
        at_floor = len(steps) == FLOOR_ITERATIONS and max(steps) <= FLOOR_REDUCTION
        return result, at_floor

    result, at_floor = run(z0)
    nit, nfev = result.nit, result.nfev
    for _ in range(RESTARTS):
        if result.success or "ABNORMAL" not in str(result.message):
            break
        again, again_at_floor = run(result.x)
        nit, nfev = nit + again.nit, nfev + again.nfev
        if again.nit == 0 and not again.fun < result.fun:
            if at_floor:
                result.success = True
                result.message = ("CONVERGENCE: AT THE DOUBLES' FLOOR (THE LINE SEARCH FOUND "
                                  "NO LOWER ENERGY, RESTARTED ALONG THE GRADIENT)")
            break
        result, at_floor = again, again_at_floor
    result.nit, result.nfev = nit, nfev
    return result


def minimise_refined(P: float, f: float, material, levels=(100, 200, 400), h_guess: float = 0.5,
                     graded: bool = True):
    """Minimise the energy on successively finer meshes.

    Minimise on successively finer meshes, each started from the previous minimum interpolated
    onto it (a cold start on a fine mesh can stall far from the minimum). Returns [(h0, xG,
    result)] per level.
    """
    out = []
    start = None
    for n in levels:
        x = graded_mesh(P, f, n) if graded else np.linspace(0.0, 1.0, n + 1)
        z_start: np.ndarray | None = None
        if start is not None:
            x_old, z_old = start
            m = x_old.size - 1
            rho_old = np.concatenate(([0.0], z_old[:m - 1], [1.0]))
            g_old = np.concatenate((z_old[m - 1:2 * m - 1], [z_old[-1]]))
            z_start = np.concatenate((np.interp(x[1:-1], x_old, rho_old),
                                      np.interp(x[:-1], x_old, g_old), [z_old[-1]]))
        h0, xg, result = minimise(P, f, material, h_guess=h_guess, x=x, z0=z_start)
        out.append((h0, xg, result))
        start = (x, result.x)
    return out


def minimise(P: float, f: float, material, n: int = 400, h_guess: float = 0.5, x=None, z0=None):
    """Give the minimum-energy state for pressure ``P`` and load ``f``.

    Minimum-energy state for pressure P and load f (non-dimensional) of a sheet of the given
    material (any membrane.materials law).

    x: the reference node radii (default: uniform with n elements).
    Returns (h0, xG, result) with xG the reference radius of the last node
    still on the plate (interpolated to where the gap g opens), 0 if none.
    """
    material = as_material(material)
    if x is None:
        x = np.linspace(0.0, 1.0, n + 1)
    n = x.size - 1
    if z0 is None:
        rho0 = x[1:n] * 1.05
        g0 = h_guess * x[:n] ** 2  # a paraboloid touching the plate only at the pole
        z0 = np.concatenate((rho0, g0, [h_guess]))
        if potential(z0, x, P, f, material)[0] >= LOCKED_ENERGY:
            # that start overstretches the last element (a Gent sheet locks
            # there): let the radial stretch fade to 1 at the clamp instead
            z0[:n - 1] = x[1:n] * (1.0 + 0.05 * (1.0 - x[1:n]))
    bounds = [(1e-9, None)] * (n - 1) + [(0.0, None)] * n + [(0.0, None)]
    # L-BFGS-B stops on (f_k - f_k+1) / max(|f_k|, |f_k+1|, 1) <= ftol: the 1
    # makes that an absolute test for small energies (near-flat states), so the
    # objective is scaled to make it relative
    scale = OBJECTIVE_SCALE / max(abs(potential(z0, x, P, f, material)[0]), 1e-300)

    def scaled(z):
        value, grad = potential(z, x, P, f, material)
        return value * scale, grad * scale

    result = _lbfgsb(scaled, z0, bounds)
    z = result.x
    g = z[n - 1:2 * n - 1]
    h0 = z[-1]
    gap_tol = 1e-6 * max(h0, 1e-12)
    touching = np.nonzero(g <= gap_tol)[0]
    if f == 0.0 or touching.size == 0:
        return h0, 0.0, result
    last = touching.max()
    if last + 1 < n:
        # the gap opens quadratically past the edge: g ~ c (x - xG)^2
        x_a, x_b = x[last + 1], x[min(last + 2, n - 1)]
        g_a, g_b = np.sqrt(g[last + 1]), np.sqrt(g[min(last + 2, n - 1)])
        xg = x_a - g_a * (x_b - x_a) / (g_b - g_a) if g_b > g_a else x[last]
    else:
        xg = x[last]
    return h0, xg, result


# ------------------------------------------------------------ a bonded disc
def bonded_mesh(rc, n: int, n_disc: int = 4):
    """Nodes with the disc's edge rc as one of them.

    N_disc elements on the (unstrained, energy-free) disc, the rest on the free annulus.
    """
    return np.concatenate((np.linspace(0.0, rc, n_disc + 1),
                           np.linspace(rc, 1.0, n - n_disc + 1)[1:]))


def potential_bonded(z, x, m, P: float, f: float, material):
    """Pi and its gradient for a rigid disc bonded over nodes 0..m (x_m = rc).

    Those stay at rho = x (unstrained) and at the disc's height H; z = (rho_m+1..rho_N-1,
    eta_m+1..eta_N-1, H). The annulus has no plate above it (it may rise above the disc near
    its edge). The frustum volume sum is the whole volume under the sheet, the cylinder under
    the disc included, so P V needs no separate disc term.
    """
    n = x.size - 1
    k = n - 1 - m  # free nodes
    rho = x.copy()
    rho[m + 1:n] = z[:k]
    H = z[-1]
    eta = np.empty(n + 1)
    eta[:m + 1] = H
    eta[m + 1:n] = z[k:2 * k]
    eta[n] = 0.0
    value, g_rho, g_eta = _node_energy(rho, eta, x, P, material)
    grad = np.empty_like(z)
    grad[:k] = g_rho[m + 1:n]
    grad[k:2 * k] = g_eta[m + 1:n]
    grad[-1] = np.sum(g_eta[:m + 1]) + f
    total = value + f * H
    if not np.isfinite(total):
        return LOCKED_ENERGY, np.zeros_like(z)
    return total, grad


def _node_energy(rho, eta, x, P, material):
    """Strain energy minus P V of a polyline, and its gradient per node."""
    dx = np.diff(x)
    xm = 0.5 * (x[1:] + x[:-1])
    drho = np.diff(rho)
    deta = np.diff(eta)
    length = np.sqrt(drho ** 2 + deta ** 2)
    l1 = length / dx
    l2 = (rho[1:] + rho[:-1]) / (2 * xm)
    with np.errstate(invalid="ignore", divide="ignore"):
        w, dw1, dw2 = material.reduced_energy(l1, l2)
    weight = np.pi * xm * dx
    quad = rho[:-1] ** 2 + rho[:-1] * rho[1:] + rho[1:] ** 2
    dh = eta[:-1] - eta[1:]
    value = np.sum(weight * w) - P * np.sum(np.pi / 3.0 * quad * dh)
    n = x.size - 1
    g_rho = np.zeros(n + 1)
    g_eta = np.zeros(n + 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c1 = np.where(length > 0, weight * dw1 / (length * dx), 0.0)
    g_rho[1:] += c1 * drho
    g_rho[:-1] -= c1 * drho
    g_eta[1:] += c1 * deta
    g_eta[:-1] -= c1 * deta
    c2 = weight * dw2 / (2 * xm)
    g_rho[1:] += c2
    g_rho[:-1] += c2
    g_rho[:-1] -= P * np.pi / 3.0 * (2 * rho[:-1] + rho[1:]) * dh
    g_rho[1:] -= P * np.pi / 3.0 * (rho[:-1] + 2 * rho[1:]) * dh
    g_eta[:-1] -= P * np.pi / 3.0 * quad
    g_eta[1:] += P * np.pi / 3.0 * quad
    return value, g_rho, g_eta


def minimise_bonded(P: float, f: float, material, rc, n: int = 400, h_guess: float = 0.5):
    """Minimum-energy height of a disc of reference radius rc (in r0) bonded to the sheet.

    Under pressure P and load f (non-dimensional). Returns (H, result).
    """
    material = as_material(material)
    x = bonded_mesh(rc, n)
    m = int(np.flatnonzero(x == rc)[0])
    n = x.size - 1
    xf = x[m + 1:n]
    s = (xf - rc) / (1.0 - rc)
    eta0 = h_guess * (1.0 - s * s)  # a cap from the disc's height down to the clamp
    z0 = np.concatenate((xf * 1.02, eta0, [h_guess]))
    scale = OBJECTIVE_SCALE / max(abs(potential_bonded(z0, x, m, P, f, material)[0]), 1e-300)

    def scaled(z):
        value, grad = potential_bonded(z, x, m, P, f, material)
        return value * scale, grad * scale

    k = xf.size
    bounds = [(1e-9, None)] * k + [(None, None)] * k + [(None, None)]
    result = _lbfgsb(scaled, z0, bounds)
    return result.x[-1], result
