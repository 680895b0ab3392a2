"""Load control by Newton's method from a cold-start surface (issue 16).

A bracket-then-Brent search from a rough guess spends about six shots per
cold solve. The root of a load-control solve, u = log(l0 - 1), is a smooth
function of (log P, 1 - rhoG) for one material's dimensionless parameters,
and so is the residual's slope dR/du there. Both are tabulated once per
material on a grid (the cold-start surface, built by :func:`build_surface`),
with the residual's curvature; a solve reads its start, slope and curvature
from the surface by bicubic interpolation, takes a Newton step on the
quadratic model of R(u), then the same with the slope from its last two
shots, and stops where Brent would: the step it would take next is below
the same root tolerance. (Not on a residual at the integration's noise
alone: where dR/du is small against the residual's scale such a shot was
measured 2e-7 off in u; the bracketed searches now check the same with the
slope from their last shot, _shooting.settled_at.) Any doubt (a curled
shot, a step leaving the bracket the shots have found, a step longer than
the surface can be that wrong) hands over to the bracketed search with what
the shots found so far.

Surface layout (one flat array, numba's cheapest container):
    [a0, da, n1, da2, na, nb, g (na * nb, row-major in a), s, c (the same)]
with a = log P on nodes a0 + i da up to node n1 - 1 and da2 apart from
there (finer where the path steepens: measured, the start's error at
p = 6 to 15 kPa was 20 times that below with one spacing), and b = 1 - rhoG
on j / (nb - 1), b in [0, 1];
g = u - log(b), s = log(dR/du) - log(b) (both bounded as b -> 0, where
l0 - 1 and the slope vanish like b) and c = (d2R/du2) / (dR/du), the
residual's curvature, which lets each step use a quadratic model of R(u):
a step then leaves an error of about e^2 times the curvature's own error
rather than e^2 times the curvature (measured: 2.5 shots per cold solve
without it, see docs/accuracy-and-speed.md). NaN marks a node without a root. Under
a heavy load (one whose path turns) a node's root is whichever the
bracketed search found; the surface is read only for states with one
equilibrium (a light load, or a heavy one outside every window of three),
where any root the search converges to is that one, so a node on another
branch costs shots, never the answer.
"""
import math

import numpy as np
from numba import njit

from . import _status as S
from ._equations import PROBLEM_MEMBRANE
from ._roots import N_SEARCH, search_start_bracket_at
from ._shooting import (BRENT_MAX, BRENT_RTOL, LOG_DELTA_MAX, LOG_DELTA_MIN, R_DELTA,
                        R_RESIDUAL, R_SHOT_STATUS, ROOT_XTOL, ST_ITERATIONS, converged, finish,
                        run_load_search, shoot, solve_load, stretch_guess)

SF_A0, SF_DA, SF_N1, SF_DA2, SF_NA, SF_NB = range(6)
SF_HEAD = 6
NEWTON_MAX = 6  # Newton and secant shots before the bracketed search takes over
# a step in u longer than this means the start was far off (the surface is
# good to about 1e-3): bracket instead of trusting the slope
NEWTON_STEP_MAX = 0.5
SLOPE_STEP = 1e-3  # central difference in u for the slope nodes (see build_surface)
B_FLOOR = 1e-9  # the b = 0 column is solved at this b (the limit is reached long before)


@njit(cache=True)
def _lagrange_at(x, z0, z1, z2, z3, w):
    """Cubic Lagrange weights at x for nodes z0 < z1 < z2 < z3."""
    w[0] = (x - z1) * (x - z2) * (x - z3) / ((z0 - z1) * (z0 - z2) * (z0 - z3))
    w[1] = (x - z0) * (x - z2) * (x - z3) / ((z1 - z0) * (z1 - z2) * (z1 - z3))
    w[2] = (x - z0) * (x - z1) * (x - z3) / ((z2 - z0) * (z2 - z1) * (z2 - z3))
    w[3] = (x - z0) * (x - z1) * (x - z2) / ((z3 - z0) * (z3 - z1) * (z3 - z2))


@njit(cache=True)
def node_a(surf, i):
    """log P at node i of the surface's first axis."""
    n1 = surf[SF_N1]
    if i <= n1 - 1.0:
        return surf[SF_A0] + i * surf[SF_DA]
    return surf[SF_A0] + (n1 - 1.0) * surf[SF_DA] + (i - (n1 - 1.0)) * surf[SF_DA2]


@njit(cache=True)
def _cell_a(surf, a):
    """The fractional node index of log P = a (piecewise linear in a)."""
    a_break = node_a(surf, surf[SF_N1] - 1.0)
    if a < a_break:
        return (a - surf[SF_A0]) / surf[SF_DA]
    return surf[SF_N1] - 1.0 + (a - a_break) / surf[SF_DA2]


@njit(cache=True)
def surface_read(surf, P, omr, out):
    """(u, dR/du, curvature) at (P, 1 - rhoG = omr) into out[0:3]. Returns False
    if the point is off the surface or its stencil holds a left-out node."""
    if not (P > 0.0 and omr > 0.0 and omr <= 1.0):
        return False
    na, nb = int(surf[SF_NA]), int(surf[SF_NB])
    a = math.log(P)
    x = _cell_a(surf, a)
    y = omr * (nb - 1)
    if not (0.0 <= x <= na - 1.0):
        return False
    i = min(max(int(math.floor(x)), 1), na - 3)
    j = min(max(int(math.floor(y)), 1), nb - 3)
    wa = np.empty(4)
    wb = np.empty(4)
    _lagrange_at(a, node_a(surf, i - 1), node_a(surf, i), node_a(surf, i + 1),
                 node_a(surf, i + 2), wa)
    _lagrange_at(y, j - 1.0, float(j), j + 1.0, j + 2.0, wb)  # (b's nodes, in index units)
    g = 0.0
    s = 0.0
    c = 0.0
    n = na * nb
    for p in range(4):
        for q in range(4):
            k = SF_HEAD + (i - 1 + p) * nb + (j - 1 + q)
            gv = surf[k]
            sv = surf[k + n]
            cv = surf[k + 2 * n]
            if not (math.isfinite(gv) and math.isfinite(sv) and math.isfinite(cv)):
                return False
            w = wa[p] * wb[q]
            g += w * gv
            s += w * sv
            c += w * cv
    lb = math.log(omr)
    out[0] = g + lb
    out[1] = math.exp(s + lb)
    out[2] = c
    return True


@njit(cache=True)
def solve_load_surface(P, rhoG, omr, mat, contact, rtol, surf, guess, delta_cold, u_near,
                       P_near, omr_near, stats, res):
    """Load control at (P, rhoG) as solve_load, started from the surface.

    u_near (finite): the root of a nearby state (P_near, omr_near), moved by
    the surface's change between the two (its error varies slowly, so the
    difference is far better than either reading). Off the surface the
    search starts from the near root, or cold from delta_cold (NaN: the
    material's fitted guess, from its coefficients `guess`), as solve_load."""
    out = np.empty(3)
    near = math.isfinite(u_near)
    if not surface_read(surf, P, omr, out):
        if near:
            return solve_load(P, rhoG, omr, mat, contact, rtol, math.exp(u_near), True, stats,
                              res)
        if not math.isfinite(delta_cold):
            delta_cold = stretch_guess(P, omr, guess)
        return solve_load(P, rhoG, omr, mat, contact, rtol, delta_cold, False, stats, res)
    u0, slope, curv = out[0], out[1], out[2]
    if near and surface_read(surf, P_near, omr_near, out):
        u0 = u_near + (u0 - out[0])
    return newton_load(P, rhoG, omr, mat, contact, rtol, u0, slope, curv, stats, res)


@njit(cache=True)
def newton_load(P, rhoG, omr, mat, contact, rtol, u0, slope, curv, stats, res):
    """Newton from u0 with the residual's slope and curvature estimates (a
    quadratic model of R(u)), then the same with the slope from the last two
    shots; the bracketed search from what was found if a step is in doubt."""
    tol = ROOT_XTOL * rtol
    lo, r_lo = -math.inf, math.nan
    hi, r_hi = math.inf, math.nan
    u, s = u0, slope
    u_prev, r_prev = math.nan, math.nan
    last = math.nan
    for k in range(NEWTON_MAX):
        if not (LOG_DELTA_MIN < u < LOG_DELTA_MAX):
            break
        stats[ST_ITERATIONS] += 1
        shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res)
        last = u
        r = res[R_RESIDUAL]
        if not math.isfinite(r):
            break
        if r < 0.0:
            lo, r_lo = u, r
        else:
            hi, r_hi = u, r
        if res[R_SHOT_STATUS] != S.OK:  # curled: below the root, but no slope to use
            break
        if k > 0:
            # the tangent at u from the chord to the last shot: the chord's
            # slope is the tangent's at the midpoint of a quadratic R
            secant = (r - r_prev) / (u - u_prev)
            tangent = secant * (1.0 + 0.5 * curv * (u - u_prev))
            if tangent > 0.0 and math.isfinite(tangent):
                s = tangent
        newton = -r / s
        step = newton / (1.0 + 0.5 * curv * newton) if abs(curv * newton) < 0.5 else newton
        if abs(step) <= tol and converged(res, rtol):
            return S.OK
        u_next = u + step
        if abs(step) > NEWTON_STEP_MAX or not (lo < u_next < hi):
            break
        u_prev, r_prev = u, r
        u = u_next
    if math.isfinite(lo) and math.isfinite(hi):  # a bracket: Brent inside it
        sr = np.empty(N_SEARCH)
        search_start_bracket_at(sr, lo, r_lo, hi, r_hi, last, 1.0, tol, BRENT_RTOL, BRENT_MAX)
        r_last = res[R_RESIDUAL] if res[R_SHOT_STATUS] == S.OK else math.nan
        if run_load_search(sr, P, rhoG, omr, mat, contact, rtol, last, r_last, stats, res,
                           PROBLEM_MEMBRANE):
            return S.OK
        return finish(sr, converged(res, rtol))
    start = min(max(u if math.isfinite(u) else u0, LOG_DELTA_MIN), LOG_DELTA_MAX)
    return solve_load(P, rhoG, omr, mat, contact, rtol, math.exp(start), True, stats, res)


@njit(cache=True)
def build_surface(mat, contact, rtol, guess, a0, da, n1, da2, na, nb, surf, stats, res):
    """Fill surf (the layout above) with roots, slopes and curvatures solved
    at every node; a node without a root stays NaN. Returns the number of
    nodes solved."""
    surf[SF_A0] = a0
    surf[SF_DA] = da
    surf[SF_N1] = n1
    surf[SF_DA2] = da2
    surf[SF_NA] = na
    surf[SF_NB] = nb
    n = na * nb
    surf[SF_HEAD:] = math.nan
    solved = 0
    for i in range(na):
        P = math.exp(node_a(surf, i))
        for j in range(nb):
            b = max(j / (nb - 1.0), B_FLOOR)
            rhoG = 1.0 - b
            code = solve_load(P, rhoG, b, mat, contact, rtol, stretch_guess(P, b, guess),
                              False, stats, res)
            if code != S.OK:
                continue
            u = math.log(res[R_DELTA])
            shoot(P, math.exp(u + SLOPE_STEP), rhoG, b, mat, contact, rtol, stats, res)
            r_up = res[R_RESIDUAL]
            ok_up = res[R_SHOT_STATUS] == S.OK
            shoot(P, math.exp(u - SLOPE_STEP), rhoG, b, mat, contact, rtol, stats, res)
            r_dn = res[R_RESIDUAL]
            slope = (r_up - r_dn) / (2.0 * SLOPE_STEP)
            if not (ok_up and res[R_SHOT_STATUS] == S.OK and slope > 0.0):
                continue
            # R(u) = 0 at the root to the root tolerance, so the central
            # second difference needs no third shot
            curv = (r_up + r_dn) / (SLOPE_STEP * SLOPE_STEP) / slope
            k = SF_HEAD + i * nb + j
            surf[k] = u - math.log(b)
            surf[k + n] = math.log(slope) - math.log(b)
            surf[k + 2 * n] = curv
            solved += 1
    return solved
