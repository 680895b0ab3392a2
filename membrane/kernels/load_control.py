"""Load control, (P, f) -> l0: the forward solve (compiled).

:func:`solve_load` searches the contact stretch along a monotone path;
below a heavy load's hump, :func:`solve_load_below` and the march find the
other roots; across a limit point, :func:`solve_load_scan` scans the path for
the smallest-stretch stable root. The pressure at a fixed stretch (the
scan's inner solve) is here too.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .equations import PROBLEM_MEMBRANE, PROBLEM_MEMBRANE_FOLDING
from .typed_booleans import FALSE, TRUE
from .layout import (R_DELTA, R_FIRST_MAX, R_INNER, R_N_ROOTS, R_P, R_PEAK_P, R_RESIDUAL,
                     R_SHOT_STATUS, ST_ITERATIONS)
from .roots import N_SEARCH, search_accept, search_bracketed, search_start_bracket, search_wants
from .shot import (BRENT_MAX, BRENT_RTOL, GOLDEN_ITERS, LOG_DELTA_MAX, LOG_DELTA_MIN, LOG_E_MIN,
                   N_SCAN, ROOT_XTOL, SCAN_DELTA_LO, V_MAX, converged, finish, settled,
                   settled_at, shoot, start)


# ---------------------------------------------------------------- load control
@njit(cache=True)
def solve_load(P, rhoG, omr, mat, contact, rtol, delta_guess, warm, stats, res, problem):
    """Contact stretch for load control at (P, rhoG): u = log(l0 - 1), R(u) increasing.

    Returns a status; res holds the root's shot. problem: PROBLEM_MEMBRANE_FOLDING lets the
    meridian turn past pi (heavy loads).
    """
    sr = start(math.log(delta_guess), warm, 1.0, LOG_DELTA_MIN, LOG_DELTA_MAX, FALSE, rtol)
    if run_load_search(sr, P, rhoG, omr, mat, contact, rtol, math.nan, math.nan, stats, res,
                       problem):
        return S.OK
    return finish(sr, converged(res, rtol))


@njit(cache=True)
def run_load_search(sr, P, rhoG, omr, mat, contact, rtol, u_prev, r_prev, stats, res,
                    problem):
    """Shoot a load-control search sr over u = log(l0 - 1) to its end.

    (u_prev, r_prev): the last OK shot before it (NaN: none), for the slope settled_at needs.
    True if a shot settled at the root (res holds it); False when the search ended otherwise
    (finish(sr, ...) says how).
    """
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
    """Load control for the smallest-stretch root under a heavy load.

    Given u_top = log(l0 - 1) at the top of the path's hump under that load (from Membrane's
    window table), below its stiffened branch.

    Under a load whose path turns, R(u) at fixed (P, rhoG) rises through the
    smallest-stretch root, falls through the unstable one and rises through
    the stiffened one. R(u_top) > 0 puts u_top between the first two (the
    third lies past the path's valley, above u_top), so R < 0 below the
    first root and > 0 from it up to u_top: marching down from u_top brackets
    exactly that root. R(u_top) <= 0 (u_top is not between them, as near the
    top of a window) returns UNRESOLVED: the caller then follows the path.
    res[R_N_ROOTS]: 3 if R < 0 at u_valley, the stretch at the path's
    valley (P above the valley's pressure: the unstable and the stiffened
    states exist too), else 1.
    """
    n_roots = valley_roots(P, rhoG, omr, u_valley, mat, contact, rtol, stats, res)
    r_hi = top_residual(P, rhoG, omr, u_top, mat, contact, rtol, stats, res)
    if not r_hi > 0.0:
        return S.UNRESOLVED
    code = march_below(P, rhoG, omr, u_top, r_hi, mat, contact, rtol, stats, res)
    res[R_N_ROOTS] = n_roots
    return code


@njit(cache=True)
def valley_roots(P, rhoG, omr, u_valley, mat, contact, rtol, stats, res):
    """3.0 if R < 0 at the path's valley stretch u_valley (the pressure holds three states).

    Else 1.0: one shot (solve_load_below).
    """
    stats[ST_ITERATIONS] += 1
    shoot(P, math.exp(u_valley), rhoG, omr, mat, contact, rtol, stats, res,
          PROBLEM_MEMBRANE_FOLDING)
    return 3.0 if res[R_SHOT_STATUS] == S.OK and res[R_RESIDUAL] < 0.0 else 1.0


@njit(cache=True)
def top_residual(P, rhoG, omr, u_top, mat, contact, rtol, stats, res):
    """R at the hump's top stretch u_top.

    One shot; NaN if it did not complete (solve_load_below goes on only if it is positive).
    """
    stats[ST_ITERATIONS] += 1
    shoot(P, math.exp(u_top), rhoG, omr, mat, contact, rtol, stats, res, PROBLEM_MEMBRANE_FOLDING)
    return res[R_RESIDUAL] if res[R_SHOT_STATUS] == S.OK else math.nan


@njit(cache=True)
def march_below(P, rhoG, omr, u_hi, r_hi, mat, contact, rtol, stats, res):
    """From a shot (u_hi, r_hi > 0) between the smallest-stretch root and the hump's top.

    Down in doubling steps to a shot below the root, then Brent in that bracket
    (solve_load_below).
    """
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
    """Return the v for which pressure_shot(f, delta, v) shoots at pressure P."""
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
    """Return a cold starting value of the inner log variable for a contact stretch."""
    if f == 0.0:
        return math.log(4.0 * delta + 1e-300)
    return math.log(1.0)  # P = 2 P_lo: contact disc at 1/sqrt(2) of the radius


# ------------------------------------------- load control across a limit point
@njit(cache=True)
def scan_pressure(f, u, v, mat, contact, rtol, stats, res):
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
    pc = scan_pressure(f, c, v, mat, contact, rtol, stats, res)
    pd = scan_pressure(f, d, v, mat, contact, rtol, stats, res)
    for _ in range(GOLDEN_ITERS):
        if pc > pd:
            b, d, pd = d, c, pc
            c = b - gr * (b - a)
            pc = scan_pressure(f, c, v, mat, contact, rtol, stats, res)
        else:
            a, c, pc = c, d, pd
            d = a + gr * (b - a)
            pd = scan_pressure(f, d, v, mat, contact, rtol, stats, res)
    u_top = 0.5 * (a + b)
    return u_top, scan_pressure(f, u_top, v, mat, contact, rtol, stats, res)


@njit(cache=True)
def crossings(ps, P):
    """Find where samples of the pressure along the path meet ``P``.

    Where samples of the pressure along the path (NaN: none there) meet P: (crossings, first
    sample at or above P after one below, or -1, the largest sample, its index). The path
    starts below every lifted equilibrium, so the first crossing is counted from below.
    """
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
    """Return the search on g(u) = P(u) - P inside the scan's rising bracket [lo_u, hi_u].

    Res holds the root's shot. Returns a status code.
    """
    g_lo = scan_pressure(f, lo_u, pressure_guess(f, math.exp(lo_u)), mat, contact, rtol, stats,
                          res) - P
    v = res[R_INNER]
    g_hi = scan_pressure(f, hi_u, v, mat, contact, rtol, stats, res) - P
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)):
        return S.INTEGRATION_FAILED
    sr = np.empty(N_SEARCH)
    search_start_bracket(sr, lo_u, g_lo, hi_u, g_hi, 1.0, ROOT_XTOL * rtol, BRENT_RTOL, BRENT_MAX)
    while search_wants(sr):
        g = scan_pressure(f, sr[1], v, mat, contact, rtol, stats, res) - P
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
        ps[i] = scan_pressure(f, us[i], v, mat, contact, rtol, stats, res)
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
            p_lo = scan_pressure(f, lo_u, pressure_guess(f, math.exp(lo_u)), mat, contact, rtol,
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
        p_root = scan_pressure(f, u_root, v_root, mat, contact, rtol, stats, res)
        if math.isfinite(p_root) and abs(p_root - P) <= rtol * P:
            code = S.OK
    res[R_N_ROOTS] = max(n_roots, 1)
    res[R_PEAK_P] = peak
    res[R_FIRST_MAX] = first_maximum(ps)
    return code


@njit(cache=True)
def first_maximum(ps):
    """Return the first local maximum of the finite samples, or -1.

    Return the first local maximum of the finite samples (the limit point, where the path first
    turns), or -1 if they never fall.
    """
    prev = math.nan
    for i in range(ps.shape[0]):
        if not math.isfinite(ps[i]):
            continue
        if math.isfinite(prev) and ps[i] < prev:
            return prev
        prev = ps[i]
    return -1.0
