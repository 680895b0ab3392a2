"""Compiled contact laws.

How the sheet meets the plate, and where the free region's integration starts.

A law's parameters are a named tuple ``(law id, parameters...)``, one tuple
type per law; compiled, :func:`edge_state`, :func:`flat_contact` and
:func:`disc_profile` select the law by that type, so that a frictionless
solve compiles no friction disc (the same scheme as the materials in
materials.py; from Python, and for a plain array, by the id). The shooting
asks a law for two things only:

- :func:`edge_state`: given the pressure P, the contact stretch 1 + delta
  (the shooting unknown) and the contact radius rhoG = sqrt(f / (pi P))
  (with 1 - rhoG given exactly), the state at which the free region begins,
  its reference abscissa xG and the free annulus w = 1 - xG;
- :func:`flat_contact`: the reference and deformed contact radius of the
  flat (not lifted) state under a load.

Adding a law (friction at the plate, a bonded disc) is an id, its
parameter type, its functions here, a row in ``CONTACT_LAWS`` and a branch in
the compiled dispatch by id, and
a class in membrane/contact.py.
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from . import status as S
from .equations import N_STATE, P_PRESSURE, P_SLIDING_MU, PROBLEM_DISC_FRICTION, Y_DISP, \
    Y_E1, Y_HEIGHT, Y_THETA, Y_VOLUME
from .materials import tension, tensions
from .integrator import integrate_law
from .rk45 import OK, STOPPED

FRICTIONLESS = 0  # contact = [FRICTIONLESS]
SLIDING_FRICTION = 1  # contact = [SLIDING_FRICTION, s mu], s = +1 sliding outward, -1 inward
BONDED_DISC = 2  # contact = [BONDED_DISC, Rc / r0]
FrictionlessParameters = namedtuple("FrictionlessParameters", ["law"])
SlidingFrictionParameters = namedtuple("SlidingFrictionParameters", ["law", "signed_mu"])
BondedDiscParameters = namedtuple("BondedDiscParameters", ["law", "disc_radius"])
ATOL_DISC = 1e-3  # the disc's absolute tolerances, in rtol times the strain (and radius)

X_POLE = 1e-5  # free inflation starts this far (in r0) off the singular pole, from the series


@njit(cache=True, inline="always")
def frictionless_start(P, delta, xG, mat, y):
    """Give the initial free-region state of a frictionless plate and s0 = x0 - xG.

    The frictionless disc under contact pressure p is stretched uniformly and
    equibiaxially, so with a contact disc wider than X_POLE the free region
    starts at its edge: theta = 0, l1 = l2 = l0. Otherwise (free inflation,
    or a contact disc too small to resolve) it starts at x = X_POLE from the
    leading terms of the series about the pole: l1 = l2 = l0 + O(x^2), and
    theta from the vertical force balance 2 pi rho T1 sin(theta) =
    p pi (rho^2 - rhoG^2), with h and V the integrals of that series.
    """
    l0 = 1.0 + delta
    y[Y_E1] = delta
    if xG >= X_POLE:
        y[Y_DISP] = xG * delta  # rhoG - xG
        y[Y_THETA] = 0.0
        y[Y_HEIGHT] = 0.0
        y[Y_VOLUME] = 0.0
        return 0.0
    t0 = tension(mat, delta, delta)[0]
    xs = X_POLE
    xg2 = xG * xG
    y[Y_DISP] = xs * delta
    y[Y_THETA] = math.asin(min(1.0, P * l0 * (xs * xs - xg2) / (2.0 * xs * t0)))
    log_term = xg2 * math.log(xs / xG) if xG > 0.0 else 0.0
    y[Y_HEIGHT] = P * l0 * l0 / (2.0 * t0) * (0.5 * (xs * xs - xg2) - log_term)
    y[Y_VOLUME] = (math.pi * P * l0 ** 4 / (2.0 * t0)
                   * (0.25 * (xs ** 4 - xg2 * xg2) - 0.5 * xg2 * (xs * xs - xg2)))
    return xs - xG


@njit(cache=True)
def friction_disc(P, delta, rhoG, smu, mat, rtol, r_out, y_out, y, rk):
    """Integrate the sliding contact disc from the pole to its edge.

    Integrate the sliding contact disc (equations.friction_disc_rhs) from the pole to its edge
    rho = rhoG; y gets the state there, y_out the states at the deformed radii r_out
    (increasing, inside the disc). Returns the integrator's status.

    It starts at r_s = X_POLE l0 from the series about the pole: by symmetry
    l1 = l2 = l0 there, and with t1 = t2 at r = 0 the balance dt1/dr =
    (t2 - t1)/r + s mu P fixes the first-order terms e1 = delta + a r, e2 =
    delta + a r / 2 with a = 2 s mu P / (3 dt1/dl1) (dt1/dl2 cancels at the
    equibiaxial point, where dt2/dl1 = dt1/dl2); the neglected terms are
    O(r_s^2) = 1e-10.
    """
    l0 = 1.0 + delta
    r_s = X_POLE * l0
    d11 = tensions(mat, delta, delta)[1]
    a = 2.0 * smu * P / (3.0 * d11)
    e2 = delta + 0.5 * a * r_s
    y[Y_E1] = delta + a * r_s
    y[Y_DISP] = r_s * e2 / (1.0 + e2)  # r - x with x = r / l2
    y[Y_THETA] = 0.0
    y[Y_HEIGHT] = 0.0
    y[Y_VOLUME] = r_s  # the disc problem carries r in this slot
    params = np.empty(2)
    params[P_PRESSURE] = P
    params[P_SLIDING_MU] = smu
    strain = min(delta, 1.0)
    atol = np.empty(N_STATE)
    atol[:] = rtol * ATOL_DISC
    atol[Y_VOLUME] = rtol
    atol[Y_E1] = rtol * strain
    atol[Y_DISP] = rtol * strain * rhoG
    return integrate_law(PROBLEM_DISC_FRICTION, r_s, rhoG, y, params, mat, rtol, atol, r_out,
                     y_out, rk)


@njit(cache=True, inline="always")
def frictionless_edge(P, delta, rhoG, omr, mat, y):
    """edge_state() of a frictionless plate (and of a friction disc too narrow to matter)."""
    l0 = 1.0 + delta
    xG = rhoG / l0
    w = (delta + omr) / l0  # 1 - xG without cancellation
    return S.OK, xG, w, frictionless_start(P, delta, xG, mat, y)


@njit(cache=True)
def sliding_edge(smu, P, delta, rhoG, omr, mat, rtol, rk, y):
    """edge_state() of a plate with Coulomb friction s mu = smu, full slip."""
    if rhoG < X_POLE * (1.0 + delta):
        # (a disc narrower than X_POLE: its friction moves the tension by
        # mu P rhoG < 1e-5 mu P over a load f = pi P rhoG^2 < 3e-10 P: no
        # effect on the free region the tolerance sees)
        return frictionless_edge(P, delta, rhoG, omr, mat, y)
    code = friction_disc(P, delta, rhoG, smu, mat, rtol, np.empty(0), np.empty((0, N_STATE)), y,
                         rk)
    r = y[Y_VOLUME]
    y[Y_VOLUME] = 0.0
    if code == STOPPED and r - y[Y_DISP] >= 1.0:
        # the disc reached the clamp before its edge rho = rhoG: no free
        # region, and rho(1) - 1 (a step's linear correction back to x =
        # 1, rho' = l1) is the residual, continuous with a free annulus
        # shrinking to nothing
        x = r - y[Y_DISP]
        y[Y_DISP] = r - (x - 1.0) * (1.0 + y[Y_E1]) - 1.0
        return S.OK, 1.0, 0.0, 0.0
    if code != OK:
        return S.CURLED, math.nan, math.nan, 0.0
    d = y[Y_DISP]
    xG = rhoG - d
    return S.OK, xG, omr + d, 0.0  # w = 1 - rhoG + d without cancellation


@njit(cache=True)
def bonded_edge(rc, P, delta, rhoG, mat, y):
    """edge_state() of a rigid disc of radius rc bonded to the sheet."""
    # the disc's edge: unstrained hoop (l2 = 1), l1 = 1 + delta the
    # unknown, theta from the disc's vertical balance p pi Rc^2 = F +
    # 2 pi Rc T1 sin(theta), i.e. sin(theta) = P (Rc^2 - rhoG^2) / (2 Rc t1)
    t1 = tension(mat, delta, 0.0)[0]
    if not t1 > 0.0:
        return S.CURLED, math.nan, math.nan, 0.0
    sin_theta = P * (rc - rhoG) * (rc + rhoG) / (2.0 * rc * t1)
    if abs(sin_theta) >= 1.0:
        return S.CURLED, math.nan, math.nan, 0.0
    y[Y_E1] = delta
    y[Y_DISP] = 0.0
    y[Y_THETA] = math.asin(sin_theta)
    y[Y_HEIGHT] = 0.0
    y[Y_VOLUME] = 0.0
    return S.OK, rc, 1.0 - rc, 0.0


# every law's edge_state(contact, ...): the dispatched function's own signature
@njit(cache=True, inline="always")
def _frictionless(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    return frictionless_edge(P, delta, rhoG, omr, mat, y)


@njit(cache=True, inline="always")
def _sliding(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    return sliding_edge(contact[1], P, delta, rhoG, omr, mat, rtol, rk, y)


@njit(cache=True, inline="always")
def _bonded(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    return bonded_edge(contact[1], P, delta, rhoG, mat, y)


# The one table of contact laws: (id, parameter type, edge kernel), as
# materials.LAWS; the compiled dispatch by id mirrors it by hand.
CONTACT_LAWS = (
    (FRICTIONLESS, FrictionlessParameters, _frictionless),
    (SLIDING_FRICTION, SlidingFrictionParameters, _sliding),
    (BONDED_DISC, BondedDiscParameters, _bonded),
)
_KERNEL_OF_ID = {code: kernel for code, _, kernel in CONTACT_LAWS}


def edge_state(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    """(status, xG, w, s0).

    The free region runs from x = xG + s0 to the clamp, w = 1 - xG wide, from the state written
    into y. rk accumulates the integrator's counts of a contact region that must be integrated.
    CURLED: no state of this law has this shooting variable; its residual side is that of too
    little tension (rho(1) < 1). (Compiled, the overload below chooses the law by the
    parameters' type; from Python, by the id.)
    """
    kernel = _KERNEL_OF_ID.get(int(contact[0]))
    if kernel is None:
        return S.UNKNOWN_LAW, math.nan, math.nan, 0.0
    return kernel(contact, P, delta, rhoG, omr, mat, rtol, rk, y)


@njit(cache=True)
def edge_state_by_id(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    """Give edge_state() of a plain array, the law chosen by its id at run time.

    edge_state() of a plain array [law id, ...], the law chosen at run time (CONTACT_LAWS by
    hand).
    """
    law = int(contact[0])
    if law == FRICTIONLESS:
        return _frictionless(contact, P, delta, rhoG, omr, mat, rtol, rk, y)
    if law == SLIDING_FRICTION:
        return _sliding(contact, P, delta, rhoG, omr, mat, rtol, rk, y)
    if law == BONDED_DISC:
        return _bonded(contact, P, delta, rhoG, omr, mat, rtol, rk, y)
    return S.UNKNOWN_LAW, math.nan, math.nan, 0.0


def _law_of(contact):
    """Return the parameter type's class, or None for an array (dispatch by id)."""
    return getattr(contact, "instance_class", None) \
        if isinstance(contact, types.BaseNamedTuple) else None


@overload(edge_state)
def _edge_state_compiled(contact, P, delta, rhoG, omr, mat, rtol, rk, y):
    law = _law_of(contact)
    for _, parameters, kernel in CONTACT_LAWS:
        if law is parameters:
            return kernel.py_func
    if isinstance(contact, types.Array):
        return lambda contact, P, delta, rhoG, omr, mat, rtol, rk, y: \
            edge_state_by_id(contact, P, delta, rhoG, omr, mat, rtol, rk, y)
    return None


@njit(cache=True)
def flat_contact(contact, f):
    """(xG, rhoG) of the flat state under load f.

    The plate rests on the whole sheet (or, without a load, touches nothing); a bonded disc is
    its own contact, loaded or not.
    """
    if int(contact[0]) == BONDED_DISC:
        return contact[-1], contact[-1]
    if f > 0.0:
        return 1.0, 1.0
    return 0.0, 0.0


@njit(cache=True)
def _disc_points(xG, delta, n):
    """Return a uniformly stretched disc of reference radius xG sampled at n radii.

    (Array operations, not a loop: as Python, from a profile, a loop took 24 us of its 200.)
    """
    x = xG * np.arange(n) / n
    return x, np.full(n, delta), np.full(n, delta)


@njit(cache=True)
def _friction_disc_points(smu, P, delta, rhoG, mat, rtol, n):
    """Return the sliding disc's own integration, sampled evenly in r."""
    l0 = 1.0 + delta
    xG = rhoG / l0
    if xG < X_POLE or n < 2:
        return _disc_points(xG, delta, n)
    x = np.empty(n)
    e1 = np.empty(n)
    e2 = np.empty(n)
    r_s = X_POLE * l0
    r_out = np.empty(n - 1)
    for i in range(n - 1):
        r_out[i] = r_s + (rhoG - r_s) * (i + 1) / n
    y_out = np.empty((n - 1, N_STATE))
    y = np.empty(N_STATE)
    friction_disc(P, delta, rhoG, smu, mat, rtol, r_out, y_out, y, np.zeros(4))
    x[0] = 0.0
    e1[0] = delta
    e2[0] = delta
    for i in range(n - 1):
        xi = r_out[i] - y_out[i, Y_DISP]
        x[i + 1] = xi
        e1[i + 1] = y_out[i, Y_E1]
        e2[i + 1] = y_out[i, Y_DISP] / xi
    return x, e1, e2


def disc_profile(contact, P, delta, rhoG, omr, mat, rtol, n):
    """(x, e1, e2) at n reference radii of the contact region.

    From the pole up to (not including) its edge; empty where the law has none to show (a disc
    narrower than X_POLE). The region is flat, at the plate's height.
    """
    law = int(contact[0])
    if law == BONDED_DISC:
        return _disc_points(contact[1], 0.0, n)
    if law == SLIDING_FRICTION:
        return _friction_disc_points(contact[1], P, delta, rhoG, mat, rtol, n)
    return _disc_points(rhoG / (1.0 + delta), delta, n)
