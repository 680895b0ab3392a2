"""Load control by Newton's method from a cold-start surface.

The root of a load-control solve, u = log(l0 - 1), is a smooth function of
(log P, 1 - rhoG) for one material's dimensionless parameters, and so is the
residual's slope dR/du there. Both are tabulated once per material
(:func:`build_surface`), with the residual's curvature and the
log-derivatives in u of the shot's outputs h0, V and w = 1 - xG. A solve
reads its start, slope and curvature bicubically and takes a Newton step on
the quadratic model of R(u).

One shot is enough when that step is short: the read estimates its own
errors (how much a stencil moved by one node changes it: at least twice the
error of a smooth layer), and :func:`accept_linear` takes the first shot,
moved to the root along the outputs' log-derivatives, when both error
bounds are within the root tolerance the bracketed search stops at. Such an
answer is an extrapolation of one shot over its step, not a shot at the root.
Otherwise the solve goes on with the slope from its last two shots and stops
where Brent would; any doubt (a curled shot, a step leaving the bracket its
shots found, a step longer than the surface can be that wrong) hands over to
the bracketed search with what the shots found so far.

Surface layout (one flat array, numba's cheapest container):
    [a0, da, n1, da2, na, nb, then eight layers of na * nb nodes
     (row-major in a): g, s, c, lh, lv, lw, d2, hr]
with a = log P on nodes a0 + i da up to node n1 - 1 and da2 apart from
there (finer where the path steepens), and b = 1 - rhoG on j / (nb - 1);
g = u - log(b), s = log(dR/du) - log(b) (both bounded as b -> 0, where
l0 - 1 and the slope vanish like b), c = (d2R/du2) / (dR/du), lh, lv, lw =
d log(h0, V, w) / du, and d2 the largest of |d2 log(h0, V, w) / du2|, by
fourth-order central differences of shots either side of each node's root,
and hr = log(h0) - log(b), the root's own height (bounded as b -> 0 like g:
the free annulus and its height vanish together), which the inverse modes
read to start both unknowns (kernels/inverse_surface.py). NaN marks a node without a root. Under a heavy load a node's root is
whichever the bracketed search found, and the surface is read only where
the state has one equilibrium, so a node on another branch costs shots,
never the answer. docs/accuracy-and-speed.md ("Close to the floor") has the
measurements behind these choices, and what a wrong surface costs.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .equations import PROBLEM_MEMBRANE, PROBLEM_MEMBRANE_FOLDING
from .roots import N_SEARCH, search_start_bracket_at
from .shooting import (BRENT_MAX, BRENT_RTOL, LOG_DELTA_MAX, LOG_DELTA_MIN, R_DELTA,
                        R_HEIGHT, R_N_ROOTS, R_RESIDUAL, R_SHOT_STATUS, R_VOLUME, R_W, R_XG,
                        ROOT_XTOL,
                        ST_ITERATIONS, converged, finish, march_below, run_load_search, shoot,
                        solve_load, solve_load_below, stretch_guess, top_residual,
                        valley_roots)
from .typed_booleans import FALSE, TRUE

SF_A0, SF_DA, SF_N1, SF_DA2, SF_NA, SF_NB = range(6)
SF_HEAD = 6
# the layers, each na * nb nodes (see the module's docstring)
L_G, L_S, L_C, L_LH, L_LV, L_LW, L_D2, L_HR = (np.int64(k) for k in range(8))  # typed_booleans.py
N_LAYERS = 8
# what surface_read fills: the start, the slope and the curvature, their
# estimated errors, the log-derivatives of h0, V and w and their
# largest estimated error, and the largest second log-derivative of the
# three over the stencil's nodes
O_U, O_SLOPE, O_CURV, O_SLOPE_ERR, O_CURV_ERR, O_LH, O_LV, O_LW, O_DERIV_ERR, O_D2 = range(10)
N_READ = 10
NEWTON_MAX = 6  # Newton and secant shots before the bracketed search takes over
# a step in u longer than this means the start was far off (the surface is
# good to about 1e-3): bracket instead of trusting the slope
NEWTON_STEP_MAX = 0.5
SLOPE_STEP = 1e-3  # difference step in u for the derivative nodes (see build_surface)
B_FLOOR = 1e-9  # the b = 0 column is solved at this b (the limit is reached long before)
# A floor under the read's error estimates of the slope and the derivatives
# (relative): the nodes' fourth-order differences of values good to about
# BUILD_RTOL (1e-9) over steps of SLOPE_STEP carry about 1.5 rtol / SLOPE_STEP
# = 1.5e-6 of integration noise, which the stencils' disagreement sees only
# where it happens to differ between neighbours. Derived, not measured.
NODE_NOISE = 1.5e-6


@njit(cache=True)
def _lagrange_at(x, z0, z1, z2, z3, w):
    """Cubic Lagrange weights at x for nodes z0 < z1 < z2 < z3."""
    w[0] = (x - z1) * (x - z2) * (x - z3) / ((z0 - z1) * (z0 - z2) * (z0 - z3))
    w[1] = (x - z0) * (x - z2) * (x - z3) / ((z1 - z0) * (z1 - z2) * (z1 - z3))
    w[2] = (x - z0) * (x - z1) * (x - z3) / ((z2 - z0) * (z2 - z1) * (z2 - z3))
    w[3] = (x - z0) * (x - z1) * (x - z2) / ((z3 - z0) * (z3 - z1) * (z3 - z2))


@njit(cache=True)
def node_a(surf, i):
    """Log P at node i of the surface's first axis."""
    n1 = surf[SF_N1]
    if i <= n1 - 1.0:
        return surf[SF_A0] + i * surf[SF_DA]
    return surf[SF_A0] + (n1 - 1.0) * surf[SF_DA] + (i - (n1 - 1.0)) * surf[SF_DA2]


@njit(cache=True, inline="always")
def _cell_a(surf, a):
    """Return the fractional node index of log P = a (piecewise linear in a)."""
    a_break = node_a(surf, int(surf[SF_N1]) - 1)
    if a < a_break:
        return (a - surf[SF_A0]) / surf[SF_DA]
    return surf[SF_N1] - 1.0 + (a - a_break) / surf[SF_DA2]


@njit(cache=True)
def _stencil(surf, layer, i, j, wa, wb):
    """Return the 4 x 4 Lagrange sum of one layer around cell (i, j).

    NaN if the stencil holds a left-out node.
    """
    nb = int(surf[SF_NB])
    base = SF_HEAD + layer * int(surf[SF_NA]) * nb
    v = 0.0
    for p in range(4):
        row = base + (i - 1 + p) * nb + (j - 1)
        for q in range(4):
            v += wa[p] * wb[q] * surf[row + q]
    return v


@njit(cache=True)
def _moved_change(surf, layer, v, i, j, i2, j2, wa, wb, wa2, wb2):
    """Give how much a layer's read changes with its stencil moved.

    How much the layer's read v at stencil (i, j) changes with the stencil moved to (i2, j) and
    to (i, j2), summed: surface_read's error estimate (infinite where a moved stencil holds a
    left-out node).
    """
    e = (abs(_stencil(surf, layer, i2, j, wa2, wb) - v)
         + abs(_stencil(surf, layer, i, j2, wa, wb2) - v))
    return e if math.isfinite(e) else math.inf


@njit(cache=True, inline="always")
def _weights_a(surf, a, i, w):
    _lagrange_at(a, node_a(surf, i - 1), node_a(surf, i), node_a(surf, i + 1),
                 node_a(surf, i + 2), w)


@njit(cache=True)
def locate(surf, P, omr, wa, wb):
    """Give the stencil of the point (P, 1 - rhoG = omr): (i, j, log P, y), weights in wa, wb.

    i, j the stencil's cell (the cubics' second nodes), y = omr (nb - 1) the point's b in
    index units; i = -1 if the point is off the surface.
    """
    if not (P > 0.0 and omr > 0.0 and omr <= 1.0):
        return -1, -1, 0.0, 0.0
    na, nb = int(surf[SF_NA]), int(surf[SF_NB])
    a = math.log(P)
    x = _cell_a(surf, a)
    y = omr * (nb - 1)
    if not (0.0 <= x <= na - 1.0):
        return -1, -1, a, y
    i = min(max(int(math.floor(x)), 1), na - 3)
    j = min(max(int(math.floor(y)), 1), nb - 3)
    _weights_a(surf, a, i, wa)
    _lagrange_at(y, j - 1.0, float(j), j + 1.0, j + 2.0, wb)  # (b's nodes, in index units)
    return i, j, a, y


@njit(cache=True)
def surface_read(surf, P, omr, out):
    """Fill out (N_READ, the O_ fields) at (P, 1 - rhoG = omr).

    Returns False if the point is off the surface or the start's stencil holds a left-out node.

    The error estimates (O_SLOPE_ERR of log dR/du, O_CURV_ERR, O_DERIV_ERR the largest of
    the log-derivatives') are the change when the stencil moves one node
    along each axis, summed over the two. For a smooth layer the moved
    cubic's error less the first's is 4 x (x - 1) (x - 2) h^4 f4 / 24 against
    the first's own (x + 1) x (x - 1) (x - 2) h^4 f4 / 24 (cell coordinate x
    in [0, 1], f4 the fourth derivative), so the change is at least twice the
    read's error anywhere in the cell; a noisy node shows as a change too.
    NaN estimates are made infinite (the read is then only a start).
    """
    wa = np.empty(4)
    wb = np.empty(4)
    i, j, a, y = locate(surf, P, omr, wa, wb)
    if i < 0:
        return False
    na, nb = int(surf[SF_NA]), int(surf[SF_NB])
    g = _stencil(surf, L_G, i, j, wa, wb)
    s = _stencil(surf, L_S, i, j, wa, wb)
    c = _stencil(surf, L_C, i, j, wa, wb)
    if not (math.isfinite(g) and math.isfinite(s) and math.isfinite(c)):
        return False
    lb = math.log(omr)
    out[O_U] = g + lb
    out[O_SLOPE] = math.exp(s + lb)
    out[O_CURV] = c
    # the moved stencils: one node on along each axis (back at the far end)
    i2 = i + 1 if i + 1 <= na - 3 else i - 1
    j2 = j + 1 if j + 1 <= nb - 3 else j - 1
    wa2 = np.empty(4)
    wb2 = np.empty(4)
    _weights_a(surf, a, i2, wa2)
    _lagrange_at(y, j2 - 1.0, float(j2), j2 + 1.0, j2 + 2.0, wb2)
    out[O_SLOPE_ERR] = _moved_change(surf, L_S, s, i, j, i2, j2, wa, wb, wa2, wb2)
    out[O_CURV_ERR] = _moved_change(surf, L_C, c, i, j, i2, j2, wa, wb, wa2, wb2)
    worst = 0.0
    for k in range(3):
        v = _stencil(surf, L_LH + k, i, j, wa, wb)
        out[O_LH + k] = v
        worst = max(worst, _moved_change(surf, L_LH + k, v, i, j, i2, j2, wa, wb, wa2, wb2))
    out[O_DERIV_ERR] = worst
    # the second log-derivatives: the largest over the stencil's nodes (a
    # bound over the cell, not an interpolation)
    base = SF_HEAD + L_D2 * na * nb
    d2 = 0.0
    for p in range(4):
        for q in range(4):
            v = surf[base + (i - 1 + p) * nb + (j - 1 + q)]
            d2 = max(d2, v) if math.isfinite(v) else math.inf
    out[O_D2] = d2
    return True


@njit(cache=True)
def newton_from_surface(P, rhoG, omr, mat, contact, rtol, surf, u_near, P_near, omr_near,
                        stats, res, found):
    """Load control's first stage from the surface: _newton from its start.

    u_near (finite): the root of a nearby state (P_near, omr_near), moved by the surface's
    change between the two (its error varies slowly, so the difference is far better than
    either reading). membrane.cold_start.solve_load chains the stages.

    Returns OK (or the status of its answer), HANDED_OVER with what its shots found in
    `found` (F_START: where it started), or OFF_SURFACE where the surface has no read.
    """
    read = np.empty(N_READ)
    if not surface_read(surf, P, omr, read):
        return OFF_SURFACE
    u0 = read[O_U]
    if math.isfinite(u_near):
        at_near = np.empty(N_READ)
        if surface_read(surf, P_near, omr_near, at_near):
            u0 = u_near + (u0 - at_near[O_U])
    found[F_START] = u0
    return _newton(P, rhoG, omr, mat, contact, rtol, u0, read, math.inf, math.nan,
                   PROBLEM_MEMBRANE, TRUE, stats, res, found)


@njit(cache=True)
def search_after_newton(P, rhoG, omr, mat, contact, rtol, found, stats, res):
    """Load control's second stage from the surface, where _newton handed over.

    Brent inside the bracket its shots found, or the bracketed search from its last point.
    """
    if math.isfinite(found[F_LO]) and math.isfinite(found[F_HI]):
        return _brent_in(found, P, rhoG, omr, mat, contact, rtol, stats, res, PROBLEM_MEMBRANE)
    u = found[F_U]
    start = min(max(u if math.isfinite(u) else found[F_START], LOG_DELTA_MIN), LOG_DELTA_MAX)
    return solve_load(P, rhoG, omr, mat, contact, rtol, math.exp(start), TRUE, stats, res,
                      PROBLEM_MEMBRANE)


@njit(cache=True, inline="always")
def accept_linear(res, u, step, r, read, tol):
    """Accept a shot moved by the surface's Newton step, if its outputs stay in tolerance.

    Accept the shot at u (residual r) moved by the Newton step `step` of the surface's slope
    and curvature, if the root and the outputs it gives are within the root tolerance tol of a
    shot at the root: the outputs h0, V and w moved by their log-derivatives from the surface,
    the stretch to the root. Bounds (a = |step|): root:    a (e_s + NODE_NOISE) + a^2 (|c| +
    e_c)  (the slope's error, and the quadratic model's with the whole curvature doubted)
    outputs: a (e_d + NODE_NOISE) + d2 a^2 / 2       (the log-derivatives' error, and the
    second-order term by the largest second log-derivative d2 at the stencil's nodes) with e_s,
    e_c, e_d the read's error estimates. Fills res as the root's shot (its residual: the root
    bound times the slope, signed as the shot's) and returns True; False leaves res as it was.
    """
    a = abs(step)
    root_err = (a * (read[O_SLOPE_ERR] + NODE_NOISE)
                + a * a * (abs(read[O_CURV]) + read[O_CURV_ERR]))
    out_err = a * (read[O_DERIV_ERR] + NODE_NOISE) + 0.5 * read[O_D2] * a * a
    if not (root_err <= tol and out_err <= tol):
        return False
    res[R_HEIGHT] *= math.exp(read[O_LH] * step)
    res[R_VOLUME] *= math.exp(read[O_LV] * step)
    w = res[R_W]
    w_new = w * math.exp(read[O_LW] * step)
    res[R_W] = w_new
    res[R_XG] -= w_new - w  # (x_g = 1 - w, each kept where it is the small one)
    res[R_DELTA] = math.exp(u + step)
    res[R_RESIDUAL] = math.copysign(root_err * read[O_SLOPE], r)
    return True


# what _newton leaves in its `found` array when it hands over
F_LO, F_R_LO, F_HI, F_R_HI, F_LAST, F_U, F_START = range(7)
N_FOUND = 7
HANDED_OVER = -1  # _newton's code when it stopped without an answer
OFF_SURFACE = -2  # newton_from_surface's code where the surface has no read


@njit(cache=True, inline="always")
def _newton(P, rhoG, omr, mat, contact, rtol, u0, read, hi, r_hi, problem, linear, stats,
            res, found):
    """Newton from u0 with the surface's slope and curvature (read, a quadratic model of R(u)).

    Then the same with the slope from the last two shots, inside the bracket the shots find
    (hi, r_hi: a shot above the root already, or inf, NaN). Returns OK with the root's shot in
    res, or HANDED_OVER with the bracket so far, the last shot and the last point in found.
    linear: the first shot alone may be the answer (accept_linear).
    """
    tol = ROOT_XTOL * rtol
    lo, r_lo = -math.inf, math.nan
    u, s, curv = u0, read[O_SLOPE], read[O_CURV]
    u_prev, r_prev = math.nan, math.nan
    last = math.nan
    for k in range(NEWTON_MAX):
        if not (LOG_DELTA_MIN < u < LOG_DELTA_MAX and lo < u < hi):
            break
        stats[ST_ITERATIONS] += 1
        shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res, problem)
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
        # (the first shot's slope is the surface's, whose error the read
        # estimates; a later one's is the secant's)
        if linear and k == 0 and accept_linear(res, u, step, r, read, tol):
            return S.OK
        u_next = u + step
        if abs(step) > NEWTON_STEP_MAX or not (lo < u_next < hi):
            break
        u_prev, r_prev = u, r
        u = u_next
    found[F_LO] = lo
    found[F_R_LO] = r_lo
    found[F_HI] = hi
    found[F_R_HI] = r_hi
    found[F_LAST] = last
    found[F_U] = u
    return HANDED_OVER


@njit(cache=True, inline="always")
def _brent_in(found, P, rhoG, omr, mat, contact, rtol, stats, res, problem):
    """Brent inside the bracket _newton found, from its last shot."""
    tol = ROOT_XTOL * rtol
    last = found[F_LAST]
    sr = np.empty(N_SEARCH)
    search_start_bracket_at(sr, found[F_LO], found[F_R_LO], found[F_HI], found[F_R_HI], last,
                            1.0, tol, BRENT_RTOL, BRENT_MAX)
    r_last = res[R_RESIDUAL] if res[R_SHOT_STATUS] == S.OK else math.nan
    if run_load_search(sr, P, rhoG, omr, mat, contact, rtol, last, r_last, stats, res,
                       problem):
        return S.OK
    return finish(sr, converged(res, rtol))


@njit(cache=True)
def solve_load_below_surface(P, rhoG, omr, u_top, u_valley, mat, contact, rtol, surf, stats,
                             res):
    """Solve load control below a heavy load's hump from the cold-start surface.

    shooting.solve_load_below (the smallest-stretch root under a heavy load, inside or next to
    a window of three equilibria), its march and Brent replaced by _newton from the surface's
    start where the surface reads one below the hump's top u_top.

    R < 0 below the smallest root and > 0 from it up to u_top (see
    solve_load_below), so every bracket below u_top holds that root and no
    other: a node holding another branch's root costs shots, never the
    answer. No one-shot answer here (a window's nodes may mix branches, whose
    derivatives are not this root's); if the shots find no bracket, the
    march down from the lowest shot above the root.
    """
    read = np.empty(N_READ)
    if not (surface_read(surf, P, omr, read) and read[O_U] < u_top):
        return solve_load_below(P, rhoG, omr, u_top, u_valley, mat, contact, rtol, stats, res)
    n_roots = valley_roots(P, rhoG, omr, u_valley, mat, contact, rtol, stats, res)
    r_top = top_residual(P, rhoG, omr, u_top, mat, contact, rtol, stats, res)
    if not r_top > 0.0:
        return S.UNRESOLVED
    found = np.empty(N_FOUND)
    code = _newton(P, rhoG, omr, mat, contact, rtol, read[O_U], read, u_top, r_top,
                   PROBLEM_MEMBRANE_FOLDING, FALSE, stats, res, found)
    if code == HANDED_OVER:
        if math.isfinite(found[F_LO]):
            code = _brent_in(found, P, rhoG, omr, mat, contact, rtol, stats, res,
                             PROBLEM_MEMBRANE_FOLDING)
        else:
            code = march_below(P, rhoG, omr, found[F_HI], found[F_R_HI], mat, contact, rtol,
                               stats, res)
    res[R_N_ROOTS] = n_roots
    return code


@njit(cache=True)
def _difference(f2m, f1m, f1p, f2p, h):
    """Return the fourth-order central first difference (error h^4 f5 / 30)."""
    return (8.0 * (f1p - f1m) - (f2p - f2m)) / (12.0 * h)


@njit(cache=True)
def _second_difference(f2m, f1m, f0, f1p, f2p, h):
    """Return the fourth-order central second difference."""
    return (16.0 * (f1p + f1m) - (f2p + f2m) - 30.0 * f0) / (12.0 * h * h)


@njit(cache=True)
def _record(rv, m, res):
    """Row m of build_surface's shots: the shot's residual, h0, V and w."""
    rv[m, 0] = res[R_RESIDUAL]
    rv[m, 1] = res[R_HEIGHT]
    rv[m, 2] = res[R_VOLUME]
    rv[m, 3] = res[R_W]


@njit(cache=True)
def build_surface(mat, contact, rtol, guess, a0, da, n1, da2, na, nb, surf, stats, res):
    """Fill surf (the layout above) with roots, slopes.

    Curvatures and the outputs' log-derivatives solved at every node; a node without a root (or
    with a shot that fails around it) stays NaN. Returns the number of nodes solved.
    """
    surf[SF_A0] = a0
    surf[SF_DA] = da
    surf[SF_N1] = n1
    surf[SF_DA2] = da2
    surf[SF_NA] = na
    surf[SF_NB] = nb
    n = na * nb
    surf[SF_HEAD:] = math.nan
    solved = 0
    # shots at u + m SLOPE_STEP, m = -2, -1, 0 (the root), 1, 2: residual, h0, V, w
    rv = np.empty((5, 4))
    for i in range(na):
        P = math.exp(node_a(surf, i))
        for j in range(nb):
            b = max(j / (nb - 1.0), B_FLOOR)
            rhoG = 1.0 - b
            code = solve_load(P, rhoG, b, mat, contact, rtol, stretch_guess(P, b, guess),
                              FALSE, stats, res, PROBLEM_MEMBRANE)
            if code != S.OK:
                continue
            u = math.log(res[R_DELTA])
            _record(rv, 2, res)
            rv[2, 0] = 0.0  # R = 0 at the root, to the root tolerance (see below)
            good = True
            for m in (0, 1, 3, 4):
                shoot(P, math.exp(u + (m - 2) * SLOPE_STEP), rhoG, b, mat, contact, rtol,
                      stats, res, PROBLEM_MEMBRANE)
                if res[R_SHOT_STATUS] != S.OK:
                    good = False
                    break
                _record(rv, m, res)
            if not good or not (rv[:, 1:] > 0.0).all():
                continue
            slope = _difference(rv[0, 0], rv[1, 0], rv[3, 0], rv[4, 0], SLOPE_STEP)
            if not slope > 0.0:
                continue
            # (the root's own residual, left out as 0, would add 2.5 R / (h^2
            # dR/du) to the curvature: at most 2.5e-4 at the root tolerance)
            curv = _second_difference(rv[0, 0], rv[1, 0], 0.0, rv[3, 0], rv[4, 0],
                                      SLOPE_STEP) / slope
            k = SF_HEAD + i * nb + j
            surf[k + L_G * n] = u - math.log(b)
            surf[k + L_S * n] = math.log(slope) - math.log(b)
            surf[k + L_C * n] = curv
            d2 = 0.0
            for q in range(3):
                lf = np.log(rv[:, 1 + q])
                surf[k + (L_LH + q) * n] = _difference(lf[0], lf[1], lf[3], lf[4], SLOPE_STEP)
                d2 = max(d2, abs(_second_difference(lf[0], lf[1], lf[2], lf[3], lf[4],
                                                    SLOPE_STEP)))
            surf[k + L_D2 * n] = d2
            surf[k + L_HR * n] = math.log(rv[2, 1]) - math.log(b)
            solved += 1
    return solved
