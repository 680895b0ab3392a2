"""One shot and the pieces every search shares (compiled; docs/physics.md).

A shot integrates the free region from the contact law's edge state to the
clamp and writes the residual R = rho(1) - 1 and the state into ``res``
(layout.py). Here too: the search bounds and acceptance (:func:`converged`),
the start of a bracket, and the fitted first guesses of the contact stretch.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .contact import edge_state
from .integrator import integrate_law
from .layout import (N_STATE, N_STATS, P_CONTACT_X, P_PRESSURE, R_DELTA, R_HEIGHT, R_L1_END,
                     R_OMR, R_P, R_RESIDUAL, R_RHOG, R_SHOT_STATUS, R_THETA_END, R_VOLUME, R_W,
                     R_XG, ST_FEV, ST_INTEGRATIONS, ST_RK_ACCEPTED, ST_RK_REJECTED,
                     STATS_ACCEPTED, STATS_FEV, STATS_REJECTED, Y_DISP, Y_E1, Y_HEIGHT, Y_THETA,
                     Y_VOLUME)
from .rk45 import OK, STOPPED
from .roots import N_SEARCH, SEARCH_ABOVE, SEARCH_BELOW, SEARCH_CAPPED, SEARCH_DONE, search_start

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


@njit(cache=True)
def shoot_to(P, delta, rhoG, omr, mat, contact, rtol, out_s, out_y, stats, res, problem):
    """Integrate the free region from the contact edge to the clamp.

    Integrate the free region for contact stretch 1 + delta and contact radius rhoG (omr = 1 -
    rhoG, given exactly). Fills res; returns a status (OK, CURLED, INTEGRATION_FAILED or
    UNKNOWN_LAW).
    """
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
    """Copy ``src`` into ``dst`` element by element.

    dst[:] = src element by element (an array assignment compiles its shape-mismatch message,
    string formatting and all).
    """
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def residual_scale(res):
    """Return the size rho(1) - 1 is measured against for the last shot.

    The free annulus or the strain, whichever is larger (a thin annulus just above p_min has a
    tiny residual at every candidate stretch), at most 1.
    """
    return min(1.0, max(res[R_W], min(res[R_DELTA], 1.0)))


@njit(cache=True, inline="always")
def settled(res, rtol):
    """Return True if the last shot's residual is already below the integration's own noise.

    A root search may stop there without closing its bracket.
    """
    if res[R_SHOT_STATUS] != S.OK:
        return False
    return abs(res[R_RESIDUAL]) <= RESIDUAL_STOP * rtol * residual_scale(res)


@njit(cache=True, inline="always")
def settled_at(res, rtol, u, u_prev, r_prev):
    """Say whether a shot is settled and the root within the tolerance from the last.

    settled, and the root no further than the root tolerance in u by the slope from the
    previous shot (u_prev, r_prev; NaN: none yet). A residual at the noise alone is not enough
    where dR/du is small against the residual's scale (a light load on a wide annulus, l0 - 1 ~
    1e-4): there such a shot was measured 2e-7 off in u, h0 1e-8 off at rtol 1e-9.
    """
    if not settled(res, rtol):
        return False
    slope = (res[R_RESIDUAL] - r_prev) / (u - u_prev)
    return slope > 0.0 and abs(res[R_RESIDUAL]) <= ROOT_XTOL * rtol * slope


@njit(cache=True, inline="always")
def converged(res, rtol):
    """Return True if the last shot is a genuine, resolved zero of the residual.

    Brent converges to any sign change, including the jump between a curled
    shot (R = -1) and a positive residual; this rejects that case.
    """
    if res[R_SHOT_STATUS] != S.OK:
        return False
    return abs(res[R_RESIDUAL]) <= RESIDUAL_FACTOR * rtol * residual_scale(res)


@njit(cache=True, inline="always")
def shoot(P, delta, rhoG, omr, mat, contact, rtol, stats, res, problem):
    """Shoot once from the contact edge to the clamp; fills ``res``, gives a status."""
    empty_s = np.empty(0)
    empty_y = np.empty((0, N_STATE))
    return shoot_to(P, delta, rhoG, omr, mat, contact, rtol, empty_s, empty_y, stats, res,
                    problem)


@njit(cache=True)
def finish(sr, resolved):
    """Return the status of a finished search: its root if resolved, else why not."""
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
    """Return a new search with this package's bracket steps and root tolerances."""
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
    """Cold guess of l0 - 1 for load control at pressure P with 1 - rhoG = omr.

    From a material's guess coefficients c (the form of GUESS).
    """
    a = min(max(math.log(P) + c[10], GUESS_LOG_P_LO), GUESS_LOG_P_HI)
    b = omr
    g = (c[0] + c[1] * a + c[2] * b + c[3] * a * a + c[4] * a * b + c[5] * b * b
         + c[6] * a ** 3 + c[7] * b ** 3 + c[8] * a * a * b + c[9] * a * b * b)
    return min(max(math.exp(g) * omr, 1e-14), 5.0)


@njit(cache=True)
def height_stretch_guess(H):
    """Cold guess of l0 - 1 for a plate at height H (in r0): a rough fit."""
    return min(max(0.5 * H * H + 0.25 * H, 1e-14), 5.0)
