"""Heavy loads, past the path's first turning point (compiled).

Under a heavy load the pressure at a fixed stretch is not unique and the
pressure along the equilibrium path at a fixed load is not monotone. Along
the reference contact radius the path is a function, so these solves follow
it.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .equations import PROBLEM_MEMBRANE_FOLDING
from .typed_booleans import FALSE, TRUE
from .layout import R_DELTA, R_INNER, R_N_ROOTS, R_P, R_PEAK_P
from .load_control import crossings, pressure_guess, scan_pressure, solve_load
from .pressure_control import (load_control_residual, log_height_resolved,
                               solve_pressure_by_contact, stretch_at_contact)
from .roots import N_SEARCH, search_accept, search_start_bracket, search_wants
from .shot import (BRENT_MAX, BRENT_RTOL, GOLDEN_ITERS, L0_MAX, LOG_DELTA_MAX, N_SCAN, ROOT_XTOL,
                   SCAN_DELTA_LO, UNREACHABLE_RESIDUAL, finish, start)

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
    """Give the pressure on the path under load ``f`` at contact variable ``v``.

    P on the equilibrium path under load f at contact variable v (NaN if no stretch up to
    L0_MAX holds it there); res holds the state.
    """
    code = stretch_at_contact(f, v, u0, warm, mat, contact, rtol, stats, res)
    if code != S.OK:
        return math.nan
    return res[R_P]


@njit(cache=True)
def sample_path(f, mat, contact, rtol, stats, res, p_stop=math.inf):
    """Sample the path under load ``f`` at N_CONTACT_SCAN contact variables.

    (vs, ps, us): the pressure P and the stretch variable u along the path under load f at
    N_CONTACT_SCAN contact variables v, each solve started from the last (P NaN where no
    stretch up to L0_MAX holds the load). The samples stop (NaN from there on) after the first
    above p_stop: towards a contact spot the path climbs to pressures far beyond any asked for,
    and its samples there cost a hundred times the others.
    """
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
    """Find the top or the bottom of the path under load ``f`` between ``a`` and ``b``.

    (v, P) at the top (sign = 1) or the bottom (sign = -1) of the path under load f between v =
    a and b; res holds that state.
    """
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
    first sample there).
    """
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
    """Return True if P rises all along the path under load f (on the scan's samples)."""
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
    """Solve (h, P) -> f by load control inside, for a bonded disc.

    (h, P) -> f by load control inside, for a bonded disc (whose contact does not move, so the
    plate's searches along the contact radius do not apply): outer y = log(pi P / f - 1) (f <
    pi P: a lifted disc needs p > p_min), residual log(h0(f) / h_target), increasing as the
    load falls. NO_CONTACT: the residual stays negative down to the lightest load, the height
    lies above the free disc's (only a negative load would hold it). delta_free: the free
    disc's stretch at P, the first inner start (the search begins at a light load, f = pi P /
    21, and walks in from there).
    """
    h_log = math.log(h_target)
    sr = start(3.0, FALSE, 1.0, -Y_LOAD_MAX, Y_LOAD_MAX, FALSE, rtol)
    delta = delta_free
    warm = TRUE  # (typed: a literal compiles load_control_residual once more)
    r = math.inf
    while search_wants(sr):
        code, r = load_control_residual(P, 1.0 / (1.0 + math.exp(sr[1])), h_log, h_target,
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
    """(h, P) -> f for heavy loads.

    The load whose pressure at height h (found along the contact radius, unique there) is P.
    Outer z = log f, residual log(P(h, f) / P), increasing. Heavy loads bulge the sheet out
    past the clamp, so the deformed contact radius may exceed r0 and f exceed pi P (the load a
    flat sheet would carry): the search runs up to a contact radius of L0_MAX r0. Down to 690
    e-folds below that with the residual still positive: the free membrane stays below the
    plate (NO_CONTACT).
    """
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
    """Sample the free-inflation pressure at N_SCAN contact stretches.

    (us, ps): the free-inflation pressure P at N_SCAN contact stretches 1 + exp(u) up to L0_MAX
    (f = 0: the pressure at each stretch is unique; NaN where none holds it). Where P falls
    somewhere, the law with these parameters has a limit point and load control must take the
    scanning solve; where it rises, the samples correct the cold-start guess.
    """
    us = np.empty(N_SCAN)
    ps = np.full(N_SCAN, math.nan)
    v = pressure_guess(0.0, SCAN_DELTA_LO)
    u_lo = math.log(SCAN_DELTA_LO)
    for i in range(N_SCAN):
        us[i] = u_lo + (LOG_DELTA_MAX - u_lo) * i / (N_SCAN - 1)
        ps[i] = scan_pressure(0.0, us[i], v, mat, contact, rtol, stats, res)
        if math.isfinite(ps[i]):
            v = res[R_INNER]
    return us, ps
