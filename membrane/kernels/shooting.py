"""Compiled shooting for the loaded membrane (non-dimensional: docs/physics.md).

Lengths are in r0, tensions in 2 h C1, P = p r0 / (2 h C1), f = F / (2 h C1 r0).
For a contact disc of deformed radius rhoG the load is f = pi P rhoG^2, so for
given (P, f) the only unknown is the contact stretch l0: the contact law
(contact.py) gives the state at the edge of the contact region, the free
region is integrated from there to the clamp, and rho(1) = 1 is required. The
unknown is carried as delta = l0 - 1 and the free annulus as w = 1 - xG, both
computed without cancellation so that a thin annulus just above p_min keeps
its precision.

Residual R = rho(1) - 1 >= -1. A shot whose meridian folds back (curls) has too
little tension for its pressure; it is given R = -1, which has the right sign
for every search below (tension too small <=> l0 too small <=> P too large).

Every mode is one search of roots.py (bracket, then Brent) over its own
variable, with its own evaluation; each returns a status code of status.py
and leaves its root's shot in res (read in Python by membrane._results):
  solve_load       (P, f)  -> l0            load control, monotone path
  solve_load_scan  (P, f)  -> l0            paths with a limit point: the
                                            smallest-stretch stable root
  solve_pressure   (h, f)  -> (P, l0)       outer l0, inner P at fixed l0
  solve_force      (h, P)  -> (f, l0)       outer contact radius, inner l0
A root is accepted the same way in every mode: the search closed its bracket
(or a shot already sits at the integration's noise) and the root's residual
is resolved (:func:`converged`, or the log-height residual for the outer
searches).
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .contact import FRICTIONLESS, edge_state
from .equations import N_STATE, P_CONTACT_X, P_PRESSURE, PROBLEM_MEMBRANE, \
    PROBLEM_MEMBRANE_FOLDING, Y_DISP, Y_E1, Y_HEIGHT, Y_THETA, Y_VOLUME
from .integrator import integrate_law
from .rk45 import N_STATS, OK, STATS_ACCEPTED, STATS_FEV, STATS_REJECTED, STOPPED
from .roots import (N_SEARCH, SEARCH_ABOVE, SEARCH_BELOW, SEARCH_CAPPED, SEARCH_DONE,
                     search_accept, search_bracketed, search_start, search_start_bracket,
                     search_wants)
from .flags import FALSE, TRUE

L0_MAX = 20.0  # largest contact (or pole) stretch searched
DELTA_MIN = 1e-15  # smallest l0 - 1 searched: below it l0 is 1 to double precision
E_MIN = 1e-300  # smallest relative pressure excess over the contact-limit pressure searched
V_MAX = 700.0  # largest pressure variable searched (exp(700): beyond any physical pressure)
UNREACHABLE_RESIDUAL = 1e3  # log-height residual given to a state beyond every reachable one
LOG_DELTA_MIN = math.log(DELTA_MIN)
LOG_DELTA_MAX = math.log(L0_MAX - 1.0)
LOG_E_MIN = math.log(E_MIN)
ROOT_XTOL = 0.1  # root tolerance in log variables, times the integration rtol
BRENT_MAX = 200  # Brent iterations per root
BRENT_RTOL = 8.9e-16  # 4 eps: Brent's relative step floor, so it always terminates (scipy's)
STEP_COLD = 0.7  # first bracket step in a log variable without a warm start
STEP_WARM = 0.05  # first bracket step from a warm start
N_SCAN = 40  # stretch samples in the limit-point scan
SCAN_DELTA_LO = 1e-4
GOLDEN_ITERS = 40
RESIDUAL_FACTOR = 1e3  # accepted |rho(1) - 1| at a root, in rtol times the shot's scale
RESIDUAL_STOP = 0.1  # |rho(1) - 1| below which a search stops at once (same units)
ATOL_ANGLE = 1e-2  # absolute tolerance on theta (and h, V per unit annulus) in units of rtol

# solver statistics
ST_ITERATIONS = 0
ST_INTEGRATIONS = 1
ST_RK_ACCEPTED = 2
ST_RK_REJECTED = 3
ST_FEV = 4
N_SOLVE_STATS = 5

# result layout (the state of the last shot, plus search information); Python
# reads it through membrane._results, never by these indices
R_RESIDUAL = 0
R_HEIGHT = 1
R_VOLUME = 2
R_THETA_END = 3
R_L1_END = 4
R_P = 5
R_DELTA = 6
R_RHOG = 7
R_OMR = 8  # 1 - rhoG
R_XG = 9
R_W = 10  # 1 - xG
R_PEAK_P = 11  # limit-point scan: largest P found on the equilibrium path
R_N_ROOTS = 12  # limit-point scan: equilibria found at this pressure
R_INNER = 13  # inner log variable of the last solve (warm start for the next)
R_SHOT_STATUS = 14
R_FIRST_MAX = 15  # limit-point scan: the path's first local maximum of P (-1: none seen)
N_RESULT = 16


@njit(cache=True)
def shoot_to(P, delta, rhoG, omr, mat, contact, rtol, out_s, out_y, stats, res, problem):
    """Integrate the free region for contact stretch 1 + delta and contact
    radius rhoG (omr = 1 - rhoG, given exactly). Fills res; returns a status
    (OK, CURLED, INTEGRATION_FAILED or UNKNOWN_LAW)."""
    y = np.empty(N_STATE)
    rk = np.zeros(N_STATS)
    code, xG, w, s0 = edge_state(contact, P, delta, rhoG, omr, mat, rtol, rk, y)
    res[R_P] = P
    res[R_DELTA] = delta
    res[R_RHOG] = rhoG
    res[R_OMR] = omr
    res[R_XG] = xG
    res[R_W] = w
    if code == S.CURLED:  # no contact region with this stretch: too little tension
        stats[ST_RK_ACCEPTED] += rk[STATS_ACCEPTED]
        stats[ST_RK_REJECTED] += rk[STATS_REJECTED]
        stats[ST_FEV] += rk[STATS_FEV]
        res[R_W] = 1.0
        res[R_RESIDUAL] = -1.0
        res[R_SHOT_STATUS] = code
        return code
    if code != S.OK:
        res[R_RESIDUAL] = math.nan
        res[R_SHOT_STATUS] = code
        return code
    params = np.empty(2)
    params[P_PRESSURE] = P
    params[P_CONTACT_X] = xG
    atol = np.empty(N_STATE)
    # absolute tolerances on the scale of each component in this shot, so that
    # a barely stretched sheet or a thin annulus is resolved as finely as a
    # large inflation (relative control takes over once a component grows)
    strain = min(delta, 1.0)
    atol[Y_E1] = rtol * strain
    atol[Y_DISP] = rtol * min(1.0, max(strain, w))
    atol[Y_THETA] = rtol * ATOL_ANGLE
    atol[Y_HEIGHT] = rtol * w * ATOL_ANGLE
    atol[Y_VOLUME] = rtol * w * ATOL_ANGLE
    if w > 0.0:
        code = integrate_law(problem, s0, w, y, params, mat, rtol, atol, out_s, out_y, rk)
    else:  # (a contact disc over the whole sheet: no free region to integrate)
        code = OK
    stats[ST_INTEGRATIONS] += 1
    stats[ST_RK_ACCEPTED] += rk[STATS_ACCEPTED]
    stats[ST_RK_REJECTED] += rk[STATS_REJECTED]
    stats[ST_FEV] += rk[STATS_FEV]
    res[R_HEIGHT] = y[Y_HEIGHT]
    res[R_VOLUME] = y[Y_VOLUME]
    res[R_THETA_END] = y[Y_THETA]
    res[R_L1_END] = 1.0 + y[Y_E1]
    if code == OK:
        res[R_RESIDUAL] = y[Y_DISP]  # rho(1) - 1
        res[R_SHOT_STATUS] = S.OK
    else:
        # Curling (detected), or the step size collapsing as theta -> pi or the
        # tension -> 0 on the way there: in every search here this means too
        # little tension for the pressure, the side where rho(1) < 1.
        res[R_RESIDUAL] = -1.0
        res[R_SHOT_STATUS] = S.CURLED if code == STOPPED else S.INTEGRATION_FAILED
    return int(res[R_SHOT_STATUS])


@njit(cache=True, inline="always")
def copy_into(dst, src):
    """dst[:] = src element by element (an array assignment compiles its
    shape-mismatch message, string formatting and all)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def residual_scale(res):
    """The size rho(1) - 1 is measured against for the last shot: the free
    annulus or the strain, whichever is larger (a thin annulus just above
    p_min has a tiny residual at every candidate stretch), at most 1."""
    return min(1.0, max(res[R_W], min(res[R_DELTA], 1.0)))


@njit(cache=True, inline="always")
def settled(res, rtol):
    """True if the last shot's residual is already below the integration's own
    noise: a root search may stop there without closing its bracket."""
    if res[R_SHOT_STATUS] != S.OK:
        return False
    return abs(res[R_RESIDUAL]) <= RESIDUAL_STOP * rtol * residual_scale(res)


@njit(cache=True, inline="always")
def settled_at(res, rtol, u, u_prev, r_prev):
    """settled, and the root no further than the root tolerance in u by the
    slope from the previous shot (u_prev, r_prev; NaN: none yet). A residual
    at the noise alone is not enough where dR/du is small against the
    residual's scale (a light load on a wide annulus, l0 - 1 ~ 1e-4): there
    such a shot was measured 2e-7 off in u, h0 1e-8 off at rtol 1e-9."""
    if not settled(res, rtol):
        return False
    slope = (res[R_RESIDUAL] - r_prev) / (u - u_prev)
    return slope > 0.0 and abs(res[R_RESIDUAL]) <= ROOT_XTOL * rtol * slope


@njit(cache=True, inline="always")
def converged(res, rtol):
    """True if the last shot is a genuine, resolved zero of the residual.

    Brent converges to any sign change, including the jump between a curled
    shot (R = -1) and a positive residual; this rejects that case.
    """
    if res[R_SHOT_STATUS] != S.OK:
        return False
    return abs(res[R_RESIDUAL]) <= RESIDUAL_FACTOR * rtol * residual_scale(res)


@njit(cache=True)
def shoot(P, delta, rhoG, omr, mat, contact, rtol, stats, res, problem):
    empty_s = np.empty(0)
    empty_y = np.empty((0, N_STATE))
    return shoot_to(P, delta, rhoG, omr, mat, contact, rtol, empty_s, empty_y, stats, res,
                    problem)


@njit(cache=True)
def finish(sr, resolved):
    """The status of a finished search: its root if resolved, else why not."""
    action = int(sr[0])
    if action == SEARCH_DONE:
        return S.OK if resolved else S.NOT_CONVERGED
    if action == SEARCH_ABOVE:
        return S.NO_EQUILIBRIUM
    if action == SEARCH_BELOW:
        return S.UNRESOLVED
    if action == SEARCH_CAPPED:
        return S.NO_CONTACT
    return S.NOT_CONVERGED  # SEARCH_EXHAUSTED


@njit(cache=True)
def start(x0, warm, sign, x_min, x_max, clamp_max, rtol):
    """A new search with this package's bracket steps and root tolerances."""
    sr = np.empty(N_SEARCH)
    search_start(sr, x0, STEP_WARM if warm else STEP_COLD, sign, x_min, x_max, clamp_max,
                 ROOT_XTOL * rtol, BRENT_RTOL, BRENT_MAX)
    return sr


# log((l0 - 1) / (1 - rhoG)) fitted as a cubic in (log P, 1 - rhoG) to 385
# Ecoflex (C2/C1 = 0.62) solutions from 100 Pa to 30 kPa and 0 to 6 N: rms
# 0.09, worst 0.54 in the logarithm. The form keeps the asymptote l0 - 1 ~
# (1 - rhoG) just above p_min. Only the start of the bracket search, never
# the answer; other materials supply their own coefficients (the material
# interface's cold-start guess) or start from these, close enough.
GUESS = np.array([-2.227438, 0.7785151, 0.80248873, 0.16783698, 0.43791528, -0.99689844,
                  0.03291991, 0.16161441, -0.02986167, -0.34094863, 0.0])
# the last coefficient shifts log P before the fit is read: 0 for Mooney-
# Rivlin (the fit's own variable, P in units of C1); a law scaled by its
# small-strain modulus mu/2 reads the fit at the Ecoflex pressure with the
# same mu, log((C1 + C2)/C1) higher
GUESS_LOG_P_LO = -3.5  # the fit's range of log P
GUESS_LOG_P_HI = 3.0


@njit(cache=True)
def stretch_guess(P, omr, c):
    """Cold guess of l0 - 1 for load control at pressure P with 1 - rhoG = omr,
    from a material's guess coefficients c (the form of GUESS)."""
    a = min(max(math.log(P) + c[10], GUESS_LOG_P_LO), GUESS_LOG_P_HI)
    b = omr
    g = (c[0] + c[1] * a + c[2] * b + c[3] * a * a + c[4] * a * b + c[5] * b * b
         + c[6] * a ** 3 + c[7] * b ** 3 + c[8] * a * a * b + c[9] * a * b * b)
    return min(max(math.exp(g) * omr, 1e-14), 5.0)


@njit(cache=True)
def height_stretch_guess(H):
    """Cold guess of l0 - 1 for a plate at height H (in r0): a rough fit."""
    return min(max(0.5 * H * H + 0.25 * H, 1e-14), 5.0)


# ---------------------------------------------------------------- load control
@njit(cache=True)
def solve_load(P, rhoG, omr, mat, contact, rtol, delta_guess, warm, stats, res, problem):
    """Contact stretch for load control at (P, rhoG): u = log(l0 - 1), R(u)
    increasing. Returns a status; res holds the root's shot. problem:
    PROBLEM_MEMBRANE_FOLDING lets the meridian turn past pi (heavy loads)."""
    sr = start(math.log(delta_guess), warm, 1.0, LOG_DELTA_MIN, LOG_DELTA_MAX, FALSE, rtol)
    if run_load_search(sr, P, rhoG, omr, mat, contact, rtol, math.nan, math.nan, stats, res,
                       problem):
        return S.OK
    return finish(sr, converged(res, rtol))


@njit(cache=True)
def run_load_search(sr, P, rhoG, omr, mat, contact, rtol, u_prev, r_prev, stats, res,
                    problem):
    """Shoot a load-control search sr over u = log(l0 - 1) to its end.
    (u_prev, r_prev): the last OK shot before it (NaN: none), for the slope
    settled_at needs. True if a shot settled at the root (res holds it);
    False when the search ended otherwise (finish(sr, ...) says how)."""
    while search_wants(sr):
        stats[ST_ITERATIONS] += 1
        u = sr[1]
        shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res, problem)
        if settled_at(res, rtol, u, u_prev, r_prev):
            return True
        if res[R_SHOT_STATUS] == S.OK:
            u_prev, r_prev = u, res[R_RESIDUAL]
        search_accept(sr, res[R_RESIDUAL])
    return False


# first step down in u from the top of the hump (measured: the stable root
# lies 0.2 to 0.5 below it)
HUMP_STEP = 0.2


@njit(cache=True)
def solve_load_below(P, rhoG, omr, u_top, u_valley, mat, contact, rtol, stats, res):
    """Load control for the smallest-stretch root under a heavy load, given
    u_top = log(l0 - 1) at the top of the path's hump under that load (from
    Membrane's window table), below its stiffened branch.

    Under a load whose path turns, R(u) at fixed (P, rhoG) rises through the
    smallest-stretch root, falls through the unstable one and rises through
    the stiffened one. R(u_top) > 0 puts u_top between the first two (the
    third lies past the path's valley, above u_top), so R < 0 below the
    first root and > 0 from it up to u_top: marching down from u_top brackets
    exactly that root. R(u_top) <= 0 (u_top is not between them, as near the
    top of a window) returns UNRESOLVED: the caller then follows the path.
    res[R_N_ROOTS]: 3 if R < 0 at u_valley, the stretch at the path's
    valley (P above the valley's pressure: the unstable and the stiffened
    states exist too), else 1."""
    n_roots = valley_roots(P, rhoG, omr, u_valley, mat, contact, rtol, stats, res)
    r_hi = top_residual(P, rhoG, omr, u_top, mat, contact, rtol, stats, res)
    if not r_hi > 0.0:
        return S.UNRESOLVED
    code = march_below(P, rhoG, omr, u_top, r_hi, mat, contact, rtol, stats, res)
    res[R_N_ROOTS] = n_roots
    return code


@njit(cache=True)
def valley_roots(P, rhoG, omr, u_valley, mat, contact, rtol, stats, res):
    """3.0 if R < 0 at the path's valley stretch u_valley (the pressure
    holds three states), else 1.0: one shot (solve_load_below)."""
    stats[ST_ITERATIONS] += 1
    shoot(P, math.exp(u_valley), rhoG, omr, mat, contact, rtol, stats, res,
          PROBLEM_MEMBRANE_FOLDING)
    return 3.0 if res[R_SHOT_STATUS] == S.OK and res[R_RESIDUAL] < 0.0 else 1.0


@njit(cache=True)
def top_residual(P, rhoG, omr, u_top, mat, contact, rtol, stats, res):
    """R at the hump's top stretch u_top: one shot; NaN if it did not
    complete (solve_load_below goes on only if it is positive)."""
    stats[ST_ITERATIONS] += 1
    shoot(P, math.exp(u_top), rhoG, omr, mat, contact, rtol, stats, res, PROBLEM_MEMBRANE_FOLDING)
    return res[R_RESIDUAL] if res[R_SHOT_STATUS] == S.OK else math.nan


@njit(cache=True)
def march_below(P, rhoG, omr, u_hi, r_hi, mat, contact, rtol, stats, res):
    """From a shot (u_hi, r_hi > 0) between the smallest-stretch root and the
    hump's top, down in doubling steps to a shot below the root, then Brent
    in that bracket (solve_load_below)."""
    step = HUMP_STEP
    while True:
        u_lo = u_hi - step
        if u_lo < LOG_DELTA_MIN:
            return S.UNRESOLVED
        stats[ST_ITERATIONS] += 1
        shoot(P, math.exp(u_lo), rhoG, omr, mat, contact, rtol, stats, res,
              PROBLEM_MEMBRANE_FOLDING)
        r_lo = res[R_RESIDUAL]
        if not math.isfinite(r_lo):
            return S.INTEGRATION_FAILED
        if r_lo < 0.0:
            break
        u_hi, r_hi = u_lo, r_lo
        step *= 2.0
    sr = np.empty(N_SEARCH)
    search_start_bracket(sr, u_lo, r_lo, u_hi, r_hi, 1.0, ROOT_XTOL * rtol, BRENT_RTOL, BRENT_MAX)
    if run_load_search(sr, P, rhoG, omr, mat, contact, rtol, math.nan, math.nan, stats, res,
                       PROBLEM_MEMBRANE_FOLDING):
        return S.OK
    return finish(sr, converged(res, rtol))


# ------------------------------------------------------- pressure at a stretch
@njit(cache=True)
def pressure_shot(f, delta, v, mat, contact, rtol, stats, res, problem):
    """Shot at contact stretch 1 + delta with the pressure given by v.

    f = 0: P = exp(v). f > 0: P = P_lo (1 + exp(v)) with P_lo = f / (pi l0^2),
    the pressure at which the contact disc would cover the whole membrane
    (xG = 1); then rhoG = l0 / sqrt(1 + e) and xG = 1 / sqrt(1 + e).
    The inverse is :func:`pressure_variable`.
    """
    stats[ST_ITERATIONS] += 1
    if f == 0.0:
        return shoot(math.exp(v), delta, 0.0, 1.0, mat, contact, rtol, stats, res, problem)
    e = math.exp(v)
    l0 = 1.0 + delta
    P = f / (math.pi * l0 * l0) * (1.0 + e)
    half_log = 0.5 * math.log1p(e)
    rhoG = l0 * math.exp(-half_log)
    omr = -math.expm1(math.log1p(delta) - half_log)
    return shoot(P, delta, rhoG, omr, mat, contact, rtol, stats, res, problem)


@njit(cache=True)
def pressure_variable(P, f, delta):
    """The v for which pressure_shot(f, delta, v) shoots at pressure P."""
    if f == 0.0:
        return math.log(P)
    p_lo = f / (math.pi * (1.0 + delta) ** 2)
    return math.log(max(P / p_lo - 1.0, 1e-300))


@njit(cache=True)
def solve_pressure_at_stretch(f, delta, v_guess, warm, mat, contact, rtol, stats, res):
    """Pressure for which contact stretch 1 + delta is an equilibrium under load f.

    R(P) at fixed l0 decreases: small P leaves a nearly flat annulus
    (rho(1) = l0 > 1), large P curls it. Unique root; works on both sides of
    a limit point, since it parametrises the equilibrium path by the stretch.
    res[R_INNER] holds the root's pressure variable v. A shot already at the
    noise stops the search only once the root is bracketed: stopping during
    the bracketing too was measured to cost the outer height search more
    shots (its log-height residual then carries the inner noise).
    """
    sr = start(v_guess, warm, -1.0, LOG_E_MIN, V_MAX, FALSE, rtol)
    while search_wants(sr):
        res[R_INNER] = sr[1]
        pressure_shot(f, delta, sr[1], mat, contact, rtol, stats, res, PROBLEM_MEMBRANE)
        if search_bracketed(sr) and settled(res, rtol):
            return S.OK
        search_accept(sr, res[R_RESIDUAL])
    return finish(sr, converged(res, rtol))


@njit(cache=True)
def pressure_guess(f, delta):
    """A cold starting value of the inner log variable for a contact stretch."""
    if f == 0.0:
        return math.log(4.0 * delta + 1e-300)
    return math.log(1.0)  # P = 2 P_lo: contact disc at 1/sqrt(2) of the radius


# ------------------------------------------------- height target (inverse mode)
@njit(cache=True)
def log_height_resolved(r, rtol):
    """The outer searches' acceptance: the log-height residual at the root is
    resolved (its inner solve converged by construction)."""
    return abs(r) <= RESIDUAL_FACTOR * rtol


@njit(cache=True)
def solve_pressure(f, h_target, mat, contact, rtol, delta_guess, v_guess, warm, stats, res):
    """Pressure and contact stretch that put the plate (load f) at height h_target.

    First along the stretch (solve_pressure_by_stretch, fast); where that
    fails under a load, along the contact radius (solve_pressure_by_contact),
    which heavy loads need: there the pressure at a fixed stretch is not
    unique, while at a fixed reference contact radius the stretch is, and the
    height rises monotonically as the contact shrinks.
    """
    code = solve_pressure_by_stretch(f, h_target, mat, contact, rtol, delta_guess, v_guess, warm,
                                     stats, res)
    if code == S.OK or f == 0.0:
        return code
    first = res.copy()
    again = solve_pressure_by_contact(f, h_target, mat, contact, rtol, stats, res)
    if again == S.OK:
        return again
    if int(contact[0]) != FRICTIONLESS:  # (see solve_pressure_by_load)
        again = solve_pressure_by_load(f, h_target, mat, contact, rtol, stats, res)
        if again == S.OK:
            return again
    copy_into(res, first)  # none found it: say what the first search found (out of reach, ...)
    return code


Z_MIN = -36.0  # log(P / P_min - 1): P within 2e-16 of p_min


@njit(cache=True)
def _load_control_residual(P, q, h_log, h_target, delta, warm, mat, contact, rtol, stats, res):
    """(code, log(h0 / h_target)) of load control at P with rhoG^2 = q, for
    the outer searches on the pressure or the load: -UNREACHABLE_RESIDUAL
    where the load is not lifted (a bonded disc hanging at or below the
    clamp plane) or no sliding state exists yet (friction: the disc
    sticks), below; UNREACHABLE_RESIDUAL past every stretch, above. A code
    other than OK ends the outer search. delta, warm: the inner start."""
    rhoG = math.sqrt(q)
    omr = (1.0 - q) / (1.0 + rhoG)
    guess = delta if warm else max(min(h_target * h_target, 1.0), 1e-12)
    code = solve_load(P, rhoG, omr, mat, contact, rtol, guess, warm, stats, res, PROBLEM_MEMBRANE)
    if code == S.OK and res[R_HEIGHT] > 0.0:
        return S.OK, math.log(res[R_HEIGHT]) - h_log
    if code == S.OK or code == S.UNRESOLVED:
        return S.OK, -UNREACHABLE_RESIDUAL
    if code == S.NO_EQUILIBRIUM:
        return S.OK, UNREACHABLE_RESIDUAL
    return code, 0.0


@njit(cache=True)
def solve_pressure_by_load(f, h_target, mat, contact, rtol, stats, res):
    """(h, f) -> P by load control inside: outer z = log(P / P_min - 1)
    (P_min = f / pi, the pressure that just lifts the load), residual
    log(h0(P) / h_target), increasing below the turning load. Slower than the
    searches along the stretch or the contact radius (a load-control solve
    per outer step), it needs neither to be monotone: a contact law with
    friction can make the pressure at a fixed stretch, or at a fixed contact
    radius, hold a window of states (inward sliding sheds the disc's tension
    over a wide disc, so the state curls on both sides of the root)."""
    p_min = f / math.pi
    h_log = math.log(h_target)
    sr = start(0.0, FALSE, 1.0, Z_MIN, V_MAX, FALSE, rtol)
    delta = 0.0
    warm = False
    r = math.inf
    while search_wants(sr):
        e = math.exp(sr[1])
        P = p_min * (1.0 + e) if f > 0.0 else e
        code, r = _load_control_residual(P, 1.0 / (1.0 + e), h_log, h_target, delta, warm,
                                         mat, contact, rtol, stats, res)
        if code != S.OK:
            return code
        if abs(r) < UNREACHABLE_RESIDUAL:
            delta, warm = res[R_DELTA], True
        search_accept(sr, r)
    code = finish(sr, log_height_resolved(r, rtol))
    if code == S.OK:
        res[R_INNER] = pressure_variable(res[R_P], f, res[R_DELTA])
    return code


@njit(cache=True)
def _stretch_at_contact(f, v, u0, warm, mat, contact, rtol, stats, res):
    """The contact stretch at which the reference contact radius
    xG = 1 / sqrt(1 + exp(v)) holds load f: u = log(l0 - 1), R(u) increasing
    (more stretch and less pressure both open the meridian). Returns a status."""
    sr = start(u0, warm, 1.0, LOG_DELTA_MIN, LOG_DELTA_MAX, FALSE, rtol)
    u_prev, r_prev = math.nan, math.nan
    while search_wants(sr):
        u = sr[1]
        pressure_shot(f, math.exp(u), v, mat, contact, rtol, stats, res,
                      PROBLEM_MEMBRANE_FOLDING)
        if settled_at(res, rtol, u, u_prev, r_prev):
            return S.OK
        if res[R_SHOT_STATUS] == S.OK:
            u_prev, r_prev = u, res[R_RESIDUAL]
        search_accept(sr, res[R_RESIDUAL])
    return finish(sr, converged(res, rtol))


@njit(cache=True)
def solve_pressure_by_contact(f, h_target, mat, contact, rtol, stats, res):
    """(h, f) -> (P, l0) along the reference contact radius, for f > 0.

    Outer: v = log(1 / xG^2 - 1) (the pressure variable of pressure_shot),
    residual log(h0 / h_target), increasing as the contact shrinks. Inner:
    the contact stretch at that contact radius. A contact radius at which no
    stretch up to L0_MAX holds the load lies beyond every reachable height.
    res[R_INNER] holds the root's v.
    """
    h_log = math.log(h_target)
    sr = start(0.0, FALSE, 1.0, LOG_E_MIN, V_MAX, FALSE, rtol)
    u = math.log(height_stretch_guess(h_target))
    inner_warm = False
    r = math.inf
    while search_wants(sr):
        v = sr[1]
        code = _stretch_at_contact(f, v, u, inner_warm, mat, contact, rtol, stats, res)
        if code == S.OK and res[R_HEIGHT] > 0.0:
            u, inner_warm = math.log(res[R_DELTA]), True
            r = math.log(res[R_HEIGHT]) - h_log
        elif code == S.NO_EQUILIBRIUM:
            r = UNREACHABLE_RESIDUAL  # too small a contact for any stretch: far above
        else:
            return S.INTEGRATION_FAILED if code == S.OK else code
        res[R_INNER] = v
        search_accept(sr, r)
    return finish(sr, log_height_resolved(r, rtol))


@njit(cache=True)
def solve_pressure_by_stretch(f, h_target, mat, contact, rtol, delta_guess, v_guess, warm,
                              stats, res):
    """Pressure and contact stretch that put the plate (load f) at height h_target.

    Outer: u = log(l0 - 1), residual log(h0 / h_target), increasing along the
    equilibrium path. Inner: the pressure at that stretch, warm-started from
    the last one. Returns a status.
    """
    h_log = math.log(h_target)
    sr = start(math.log(delta_guess), warm, 1.0, LOG_DELTA_MIN, LOG_DELTA_MAX, FALSE, rtol)
    v = v_guess if warm else pressure_guess(f, delta_guess)
    inner_warm = warm
    r = math.inf
    while search_wants(sr):
        code = solve_pressure_at_stretch(f, math.exp(sr[1]), v, inner_warm, mat, contact, rtol,
                                         stats, res)
        if code == S.OK and res[R_HEIGHT] <= 0.0:
            code = S.INTEGRATION_FAILED
        if code != S.OK:
            return code
        v, inner_warm = res[R_INNER], True
        r = math.log(res[R_HEIGHT]) - h_log
        search_accept(sr, r)
    return finish(sr, log_height_resolved(r, rtol))


# ------------------------------------------- load control across a limit point
@njit(cache=True)
def _scan_pressure(f, u, v, mat, contact, rtol, stats, res):
    """P on the equilibrium path at contact stretch 1 + exp(u); NaN if none."""
    code = solve_pressure_at_stretch(f, math.exp(u), v, TRUE, mat, contact, rtol, stats, res)
    if code != S.OK:
        return math.nan
    return res[R_P]


@njit(cache=True)
def _golden_peak(f, a, b, v, mat, contact, rtol, stats, res):
    """(u, P) at the top of the path between u = a and b (golden section)."""
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    c = b - gr * (b - a)
    d = a + gr * (b - a)
    pc = _scan_pressure(f, c, v, mat, contact, rtol, stats, res)
    pd = _scan_pressure(f, d, v, mat, contact, rtol, stats, res)
    for _ in range(GOLDEN_ITERS):
        if pc > pd:
            b, d, pd = d, c, pc
            c = b - gr * (b - a)
            pc = _scan_pressure(f, c, v, mat, contact, rtol, stats, res)
        else:
            a, c, pc = c, d, pd
            d = a + gr * (b - a)
            pd = _scan_pressure(f, d, v, mat, contact, rtol, stats, res)
    u_top = 0.5 * (a + b)
    return u_top, _scan_pressure(f, u_top, v, mat, contact, rtol, stats, res)


@njit(cache=True)
def crossings(ps, P):
    """Where samples of the pressure along the path (NaN: none there) meet P:
    (crossings, first sample at or above P after one below, or -1, the
    largest sample, its index). The path starts below every lifted
    equilibrium, so the first crossing is counted from below."""
    n_roots = 0
    first = -1
    prev = -1.0
    peak = 0.0
    i_peak = 0
    for i in range(ps.shape[0]):
        if not math.isfinite(ps[i]):
            continue
        g = ps[i] - P
        if (g >= 0.0) != (prev >= 0.0):
            n_roots += 1
            if first < 0 and g >= 0.0:
                first = i
        prev = g
        if ps[i] > peak:
            peak = ps[i]
            i_peak = i
    return n_roots, first, peak, i_peak


@njit(cache=True)
def _scan_root(P, f, lo_u, hi_u, mat, contact, rtol, stats, res):
    """The search on g(u) = P(u) - P inside the scan's rising bracket [lo_u,
    hi_u]; res holds the root's shot. Returns a status code."""
    g_lo = _scan_pressure(f, lo_u, pressure_guess(f, math.exp(lo_u)), mat, contact, rtol, stats,
                          res) - P
    v = res[R_INNER]
    g_hi = _scan_pressure(f, hi_u, v, mat, contact, rtol, stats, res) - P
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)):
        return S.INTEGRATION_FAILED
    sr = np.empty(N_SEARCH)
    search_start_bracket(sr, lo_u, g_lo, hi_u, g_hi, 1.0, ROOT_XTOL * rtol, BRENT_RTOL, BRENT_MAX)
    while search_wants(sr):
        g = _scan_pressure(f, sr[1], v, mat, contact, rtol, stats, res) - P
        if not math.isfinite(g):
            return S.INTEGRATION_FAILED
        v = res[R_INNER]
        search_accept(sr, g)
    return finish(sr, TRUE)


@njit(cache=True)
def solve_load_scan(P, f, mat, contact, rtol, stats, res):
    """Load control for a material whose pressure-stretch path may turn.

    Samples P(l0) along the equilibrium path (pressure at fixed stretch) and
    returns the smallest-stretch root of P(l0) = P with P rising there: the one
    stable under pressure control. res[R_N_ROOTS] counts the equilibria seen,
    res[R_PEAK_P] the largest pressure met (the limit point if one is passed).
    """
    us = np.linspace(math.log(SCAN_DELTA_LO), LOG_DELTA_MAX, N_SCAN)
    ps = np.empty(N_SCAN)
    v = pressure_guess(f, SCAN_DELTA_LO)
    for i in range(N_SCAN):
        ps[i] = _scan_pressure(f, us[i], v, mat, contact, rtol, stats, res)
        if math.isfinite(ps[i]):
            v = res[R_INNER]
    # the path starts at P = P_lo(l0 -> 1) < P: below every lifted equilibrium
    n_roots, first, peak, i_peak = crossings(ps, P)
    lo_u = 0.0
    hi_u = 0.0
    if first < 0 and 0 < i_peak < N_SCAN - 1:
        # refine the highest sample's neighbourhood: a narrow window above P
        # between two samples would otherwise be missed
        u_top, p_top = _golden_peak(f, us[i_peak - 1], us[i_peak + 1], v, mat, contact, rtol,
                                    stats, res)
        if p_top > peak:
            peak = p_top
        if p_top >= P:
            n_roots = 2
            lo_u, hi_u = us[i_peak - 1], u_top
            first = -2
    res[R_PEAK_P] = peak
    if first == -1:
        res[R_N_ROOTS] = 0
        return S.NO_EQUILIBRIUM
    if first == 0:
        hi_u = us[0]
        lo_u = hi_u
        while True:  # below the first sample: walk down to a pressure below P
            lo_u -= 2.0
            if lo_u < LOG_DELTA_MIN:
                return S.UNRESOLVED
            p_lo = _scan_pressure(f, lo_u, pressure_guess(f, math.exp(lo_u)), mat, contact, rtol,
                                  stats, res)
            if math.isfinite(p_lo) and p_lo < P:
                break
    elif first > 0:
        lo_u, hi_u = us[first - 1], us[first]
    # (first == -2: the bracket was set by the refinement)
    code = _scan_root(P, f, lo_u, hi_u, mat, contact, rtol, stats, res)
    if code != S.OK:
        return code
    u_root, v_root = math.log(res[R_DELTA]), res[R_INNER]
    # final shot exactly at the requested pressure, from the converged stretch
    rhoG = math.sqrt(f / (math.pi * P)) if f > 0.0 else 0.0
    omr = (1.0 - f / (math.pi * P)) / (1.0 + rhoG)
    code = solve_load(P, rhoG, omr, mat, contact, rtol, res[R_DELTA], TRUE, stats, res,
                      PROBLEM_MEMBRANE)
    if code != S.OK:
        # next to the limit point dP/dl0 -> 0 and the shot in load control
        # cannot settle; the scan's root, at fixed stretch, holds the pressure
        # to within the solver's tolerance there: it is the answer
        p_root = _scan_pressure(f, u_root, v_root, mat, contact, rtol, stats, res)
        if math.isfinite(p_root) and abs(p_root - P) <= rtol * P:
            code = S.OK
    res[R_N_ROOTS] = max(n_roots, 1)
    res[R_PEAK_P] = peak
    res[R_FIRST_MAX] = first_maximum(ps)
    return code


@njit(cache=True)
def first_maximum(ps):
    """The first local maximum of the finite samples (the limit point, where
    the path first turns), or -1 if they never fall."""
    prev = math.nan
    for i in range(ps.shape[0]):
        if not math.isfinite(ps[i]):
            continue
        if math.isfinite(prev) and ps[i] < prev:
            return prev
        prev = ps[i]
    return -1.0


# ------------------------------------------------------- displacement control
@njit(cache=True)
def solve_load_any(P, rhoG, omr, f, mat, contact, rtol, delta_guess, warm, scan, stats, res):
    if scan:
        return solve_load_scan(P, f, mat, contact, rtol, stats, res)
    return solve_load(P, rhoG, omr, mat, contact, rtol, delta_guess, warm, stats, res,
                      PROBLEM_MEMBRANE)


@njit(cache=True)
def solve_force(P, h_target, mat, contact, rtol, scan, t_guess, delta_guess, warm, stats, res):
    """Load on a plate held at h_target under pressure P (displacement control).

    First along the contact radius with load control inside
    (solve_force_by_radius, fast); where that fails, under a heavy load whose
    stable branch jumps across the height, the load whose pressure at this
    height is P (solve_force_by_load: the state at a given height is unique).
    If neither finds it, res and the status are the first search's.
    """
    code = solve_force_by_radius(P, h_target, mat, contact, rtol, scan, t_guess, delta_guess,
                                 warm, stats, res)
    if code == S.OK or code == S.NO_CONTACT:
        return code
    first = res.copy()
    if res[R_DELTA] > 0.0 and 0.0 < res[R_OMR] < 1.0:
        # from where the radius search stopped (a fold of the load-control
        # branch it followed), both unknowns at once usually close in a few
        # shots; the state at (h, P) is unique, so a converged one is it
        again = solve_force_newton(P, h_target, math.log(res[R_DELTA]), math.log(res[R_OMR]),
                                   mat, contact, rtol, stats, res)
        if again == S.OK:
            return again
    again = solve_force_by_load(P, h_target, mat, contact, rtol, stats, res)
    if again == S.OK or again == S.NO_CONTACT:
        return again
    copy_into(res, first)
    return code


NEWTON_ITERS = 10  # Newton steps of a warm-started force_for before it gives up
NEWTON_FD = 1e-7  # finite-difference step in the log variables (u, t)


@njit(cache=True)
def _force_shot(P, u, t, mat, contact, rtol, stats, res):
    """Shot at contact stretch 1 + exp(u) and contact radius 1 - exp(t)."""
    stats[ST_ITERATIONS] += 1
    return shoot(P, math.exp(u), 1.0 - math.exp(t), math.exp(t), mat, contact, rtol, stats, res,
                 PROBLEM_MEMBRANE_FOLDING)


@njit(cache=True)
def solve_force_newton(P, h_target, u, t, mat, contact, rtol, stats, res):
    """Displacement control from a nearby state: Newton on the contact
    stretch u = log(l0 - 1) and contact radius t = log(1 - rhoG) at once,
    for the residuals (rho(1) - 1) / scale and log(h0 / h_target), with a
    finite-difference Jacobian and step halving. Three to four shots per
    step where the nested searches take tens; from a state a tick away in a
    replay it converges in one or two steps. The state at (h, P) is unique,
    so a converged answer is the answer; anything else returns
    NOT_CONVERGED and the caller takes the nested searches."""
    h_log = math.log(h_target)
    for _ in range(NEWTON_ITERS):
        if t >= 0.0:
            return S.NOT_CONVERGED
        _force_shot(P, u, t, mat, contact, rtol, stats, res)
        if res[R_SHOT_STATUS] != S.OK or res[R_HEIGHT] <= 0.0:
            return S.NOT_CONVERGED
        scale = residual_scale(res)
        g1 = res[R_RESIDUAL] / scale
        g2 = math.log(res[R_HEIGHT]) - h_log
        if converged(res, rtol) and abs(g2) <= ROOT_XTOL * rtol:
            res[R_INNER] = t
            return S.OK
        _force_shot(P, u + NEWTON_FD, t, mat, contact, rtol, stats, res)
        if res[R_SHOT_STATUS] != S.OK or res[R_HEIGHT] <= 0.0:
            return S.NOT_CONVERGED
        a1 = (res[R_RESIDUAL] / scale - g1) / NEWTON_FD
        a2 = (math.log(res[R_HEIGHT]) - h_log - g2) / NEWTON_FD
        t_fd = t - NEWTON_FD if t - NEWTON_FD < 0.0 else t  # (t < 0 always here)
        _force_shot(P, u, t_fd, mat, contact, rtol, stats, res)
        if res[R_SHOT_STATUS] != S.OK or res[R_HEIGHT] <= 0.0:
            return S.NOT_CONVERGED
        b1 = -(res[R_RESIDUAL] / scale - g1) / NEWTON_FD
        b2 = -(math.log(res[R_HEIGHT]) - h_log - g2) / NEWTON_FD
        det = a1 * b2 - b1 * a2
        if det == 0.0 or not math.isfinite(det):
            return S.NOT_CONVERGED
        du = -(b2 * g1 - b1 * g2) / det
        dt = -(-a2 * g1 + a1 * g2) / det
        if not (math.isfinite(du) and math.isfinite(dt)):
            return S.NOT_CONVERGED
        # a step of more than one e-fold is no longer local: let the nested
        # searches take it
        if abs(du) > 1.0 or abs(dt) > 1.0:
            return S.NOT_CONVERGED
        u += du
        t += dt
    return S.NOT_CONVERGED


@njit(cache=True)
def solve_force_by_radius(P, h_target, mat, contact, rtol, scan, t_guess, delta_guess, warm,
                          stats, res):
    """Load on a plate held at h_target under pressure P (displacement control).

    Unknown t = log(1 - rhoG) <= 0, t = 0 being free inflation; the residual
    log(h0 / h_target) increases with t. Bracketing starts at t_guess (cold:
    t = 0); if it reaches t = 0 with the free membrane at or below the plate
    there is no contact (NO_CONTACT, res holds the free state). Inner: load
    control at f = pi P rhoG^2, warm-started along the search. res[R_INNER]
    holds the root's t.
    """
    h_log = math.log(h_target)
    sr = start(min(t_guess, 0.0), warm, 1.0, LOG_DELTA_MIN, 0.0, TRUE, rtol)
    delta = delta_guess
    r = math.inf
    while search_wants(sr):
        t = sr[1]
        rhoG = 1.0 - math.exp(t)
        code = solve_load_any(P, rhoG, math.exp(t), math.pi * P * rhoG * rhoG, mat, contact, rtol,
                              delta, TRUE, scan, stats, res)
        if code == S.OK and res[R_HEIGHT] <= 0.0:
            code = S.INTEGRATION_FAILED
        if code != S.OK:
            return code
        delta = res[R_DELTA]
        res[R_INNER] = t
        r = math.log(res[R_HEIGHT]) - h_log
        search_accept(sr, r)
    return finish(sr, log_height_resolved(r, rtol))


# ------------------------------------------------------------------ heavy loads
# Under a heavy load the pressure at a fixed stretch is not unique and the
# pressure along the equilibrium path at a fixed load is not monotone (a
# pressure then holds three equilibria). Along the reference contact radius
# the path is a function (the stretch is unique there and the height rises as
# the contact shrinks), so these solves follow it; the meridian may turn past
# pi there (PROBLEM_MEMBRANE_FOLDING).
N_CONTACT_SCAN = 48
V_SCAN_LO = -12.0  # xG = 0.9999988: the plate on nearly the whole sheet
V_SCAN_HI = 10.0  # xG = 0.0067: a contact spot


@njit(cache=True)
def path_pressure(f, v, u0, warm, mat, contact, rtol, stats, res):
    """P on the equilibrium path under load f at contact variable v (NaN if
    no stretch up to L0_MAX holds it there); res holds the state."""
    code = _stretch_at_contact(f, v, u0, warm, mat, contact, rtol, stats, res)
    if code != S.OK:
        return math.nan
    return res[R_P]


@njit(cache=True)
def sample_path(f, mat, contact, rtol, stats, res, p_stop=math.inf):
    """(vs, ps, us): the pressure P and the stretch variable u along the path
    under load f at N_CONTACT_SCAN contact variables v, each solve started
    from the last (P NaN where no stretch up to L0_MAX holds the load). The
    samples stop (NaN from there on) after the first above p_stop: towards a
    contact spot the path climbs to pressures far beyond any asked for, and
    its samples there cost a hundred times the others."""
    vs = np.linspace(V_SCAN_LO, V_SCAN_HI, N_CONTACT_SCAN)
    ps = np.full(N_CONTACT_SCAN, math.nan)
    us = np.full(N_CONTACT_SCAN, math.nan)
    u = math.log(1e-3)
    for i in range(N_CONTACT_SCAN):
        ps[i] = path_pressure(f, vs[i], u, i > 0, mat, contact, rtol, stats, res)
        if math.isfinite(ps[i]):
            u = math.log(res[R_DELTA])
        us[i] = u
        if ps[i] > p_stop:
            break
    return vs, ps, us


HUMP_BAND = 0.1  # relative distance from P within which a flattening of the samples is searched


@njit(cache=True)
def golden_path_extreme(f, a, b, u, sign, mat, contact, rtol, stats, res):
    """(v, P) at the top (sign = 1) or the bottom (sign = -1) of the path
    under load f between v = a and b; res holds that state."""
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    c = b - gr * (b - a)
    d = a + gr * (b - a)
    pc = path_pressure(f, c, u, TRUE, mat, contact, rtol, stats, res)
    pd = path_pressure(f, d, u, TRUE, mat, contact, rtol, stats, res)
    for _ in range(GOLDEN_ITERS // 2):  # the extreme to 1e-4 of the interval: enough to compare
        if sign * pc > sign * pd:
            b, d, pd = d, c, pc
            c = b - gr * (b - a)
            pc = path_pressure(f, c, u, TRUE, mat, contact, rtol, stats, res)
        else:
            a, c, pc = c, d, pd
            d = a + gr * (b - a)
            pd = path_pressure(f, d, u, TRUE, mat, contact, rtol, stats, res)
    v = c if sign * pc > sign * pd else d
    return v, path_pressure(f, v, u, TRUE, mat, contact, rtol, stats, res)


@njit(cache=True)
def solve_load_by_contact(P, f, mat, contact, rtol, stats, res, p_stop=math.inf):
    """Load control along the contact radius, for heavy loads (f > 0).

    Samples P(v) along the path and returns the first root with P rising
    (the smallest stretch and height: stable under pressure control);
    res[R_N_ROOTS] counts the equilibria the samples show, res[R_PEAK_P] the
    largest pressure met. The root is refined along v, then solved at
    exactly P in load control from its stretch. p_stop: the samples may stop
    above it (the caller knows the path holds no crossing of P beyond the
    first sample there)."""
    vs, ps, us = sample_path(f, mat, contact, rtol, stats, res, max(p_stop, P))
    n_roots, first, peak, _ = crossings(ps, P)
    res[R_PEAK_P] = peak
    res[R_N_ROOTS] = n_roots
    if first < 1:
        return S.NO_EQUILIBRIUM if first < 0 else S.UNRESOLVED
    lo, hi = vs[first - 1], vs[first]
    # a hump the samples straddle: just past the load at which the path
    # starts to turn, its window of three equilibria is narrower than the
    # sample spacing. If the samples cross P only once, look for a top above
    # P where their slope dips lowest (a local minimum) at a pressure near P
    # before that crossing: one golden search, so the few solves that reach
    # here (Membrane sends only pressures inside the windows) stay bounded.
    if n_roots == 1:
        k_best = -1
        s_best = math.inf
        for k in range(1, first - 1):
            if not (math.isfinite(ps[k - 1]) and math.isfinite(ps[k + 2])):
                continue
            s_prev, s_k, s_next = ps[k] - ps[k - 1], ps[k + 1] - ps[k], ps[k + 2] - ps[k + 1]
            if s_k < s_prev and s_k <= s_next and abs(ps[k] - P) < HUMP_BAND * P \
                    and s_k < s_best:
                k_best, s_best = k, s_k
        if k_best > 0:
            k = k_best
            v_top, p_top = golden_path_extreme(f, vs[k - 1], vs[k + 2], us[k - 1], 1.0, mat,
                                               contact, rtol, stats, res)
            if p_top >= P:
                lo, hi = vs[k - 1], v_top
                n_roots = 3
                res[R_N_ROOTS] = n_roots
                first = k
    g_lo = path_pressure(f, lo, us[first - 1], TRUE, mat, contact, rtol, stats, res) - P
    g_hi = path_pressure(f, hi, us[first - 1], TRUE, mat, contact, rtol, stats, res) - P
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)):
        return S.INTEGRATION_FAILED
    u = math.log(res[R_DELTA])
    sr = np.empty(N_SEARCH)
    search_start_bracket(sr, lo, g_lo, hi, g_hi, 1.0, ROOT_XTOL * rtol, BRENT_RTOL, BRENT_MAX)
    while search_wants(sr):
        g = path_pressure(f, sr[1], u, TRUE, mat, contact, rtol, stats, res) - P
        if not math.isfinite(g):
            return S.INTEGRATION_FAILED
        u = math.log(res[R_DELTA])
        search_accept(sr, g)
    code = finish(sr, TRUE)
    if code != S.OK:
        return code
    rhoG = math.sqrt(f / (math.pi * P))
    omr = (1.0 - f / (math.pi * P)) / (1.0 + rhoG)
    delta = res[R_DELTA]
    code = solve_load(P, rhoG, omr, mat, contact, rtol, delta, TRUE, stats, res,
                      PROBLEM_MEMBRANE_FOLDING)
    res[R_N_ROOTS] = max(n_roots, 1)
    res[R_PEAK_P] = peak
    return code


@njit(cache=True)
def path_is_monotone(f, mat, contact, rtol, stats, res):
    """True if P rises all along the path under load f (on the scan's samples)."""
    ps = sample_path(f, mat, contact, rtol, stats, res)[1]
    prev = -math.inf
    for p in ps:
        if math.isfinite(p):
            if p < prev:
                return False
            prev = p
    return True


Y_LOAD_MAX = 40.0  # log(pi P / f - 1): loads down to 4e-18 pi P


@njit(cache=True)
def solve_force_by_load_control(P, h_target, delta_free, mat, contact, rtol, stats, res):
    """(h, P) -> f by load control inside, for a bonded disc (whose contact
    does not move, so the plate's searches along the contact radius do not
    apply): outer y = log(pi P / f - 1) (f < pi P: a lifted disc needs p >
    p_min), residual log(h0(f) / h_target), increasing as the load falls.
    NO_CONTACT: the residual stays negative down to the lightest load, the
    height lies above the free disc's (only a negative load would hold it).
    delta_free: the free disc's stretch at P, the first inner start (the
    search begins at a light load, f = pi P / 21, and walks in from there)."""
    h_log = math.log(h_target)
    sr = start(3.0, FALSE, 1.0, -Y_LOAD_MAX, Y_LOAD_MAX, FALSE, rtol)
    delta = delta_free
    warm = True
    r = math.inf
    while search_wants(sr):
        code, r = _load_control_residual(P, 1.0 / (1.0 + math.exp(sr[1])), h_log, h_target,
                                         delta, warm, mat, contact, rtol, stats, res)
        if code != S.OK:
            return code
        if abs(r) < UNREACHABLE_RESIDUAL:
            delta = res[R_DELTA]
        search_accept(sr, r)
    code = finish(sr, log_height_resolved(r, rtol))
    if code == S.NO_EQUILIBRIUM:  # (SEARCH_ABOVE: still below at the lightest load)
        return S.NO_CONTACT
    return code


@njit(cache=True)
def solve_force_by_load(P, h_target, mat, contact, rtol, stats, res):
    """(h, P) -> f for heavy loads: the load whose pressure at height h (found
    along the contact radius, unique there) is P. Outer z = log f, residual
    log(P(h, f) / P), increasing. Heavy loads bulge the sheet out past the
    clamp, so the deformed contact radius may exceed r0 and f exceed pi P
    (the load a flat sheet would carry): the search runs up to a contact
    radius of L0_MAX r0. Down to 690 e-folds below that with the residual
    still positive: the free membrane stays below the plate (NO_CONTACT)."""
    z_max = math.log(math.pi * P * L0_MAX * L0_MAX)
    z0 = math.log(math.pi * P)
    sr = start(z0 - 1.0, FALSE, 1.0, z_max - 690.0, z_max, FALSE, rtol)
    r = math.inf
    while search_wants(sr):
        f = math.exp(sr[1])
        code = solve_pressure_by_contact(f, h_target, mat, contact, rtol, stats, res)
        # a load no state at this height carries (in the searched range) needs
        # more pressure than any: above P. The root is accepted only where the
        # residual is resolved, so this never passes for an answer.
        r = math.log(res[R_P]) - math.log(P) if code == S.OK else UNREACHABLE_RESIDUAL
        search_accept(sr, r)
    code = finish(sr, log_height_resolved(r, rtol))
    if code == S.UNRESOLVED:
        return S.NO_CONTACT
    return code


@njit(cache=True)
def free_path(mat, contact, rtol, stats, res):
    """(us, ps): the free-inflation pressure P at N_SCAN contact stretches
    1 + exp(u) up to L0_MAX (f = 0: the pressure at each stretch is unique;
    NaN where none holds it). Where P falls somewhere, the law with these
    parameters has a limit point and load control must take the scanning
    solve; where it rises, the samples correct the cold-start guess."""
    us = np.empty(N_SCAN)
    ps = np.full(N_SCAN, math.nan)
    v = pressure_guess(0.0, SCAN_DELTA_LO)
    u_lo = math.log(SCAN_DELTA_LO)
    for i in range(N_SCAN):
        us[i] = u_lo + (LOG_DELTA_MAX - u_lo) * i / (N_SCAN - 1)
        ps[i] = _scan_pressure(0.0, us[i], v, mat, contact, rtol, stats, res)
        if math.isfinite(ps[i]):
            v = res[R_INNER]
    return us, ps
