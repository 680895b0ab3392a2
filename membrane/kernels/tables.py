"""Compiled table generation: whole columns of nodes at fixed force.

Every node is solved to the solver tolerance (never interpolated). Where the
cold-start surface serves, :func:`surface_column` solves each node by the
inverse solves' Newton on both unknowns from it (the last node's offset from
the surface moving the start). Elsewhere, along a column of fixed force the
neighbours make it cheap: a cubic predictor in
log(height) (or log(pressure excess)) from the last three nodes, then Newton
iterations with a Broyden-updated Jacobian carried along the column, one RK45
shot per iteration. A node that does not settle in a few shots falls back to
the robust nested solve of :mod:`membrane.kernels.shooting` and re-seeds the
Jacobian. Columns are independent: each kernel fills one and releases the GIL, and
membrane.tables runs them on a pool of threads, with results that do not
depend on the number of threads. (numba's prange over the columns did the
same, but its parallel compile cost a table's first run 1.4-1.8 s of CPU more
than the columns' own kernels: docs/accuracy-and-speed.md.)

Inverse table, unknowns z = (u, v): u = log(l0 - 1), v the pressure variable
of shooting.pressure_shot; equations: rho(1) = 1 and log h0 = log h.
Forward table, unknown u: rho(1) = 1 at the node's pressure.
"""
import math

import numpy as np
from numba import njit

from . import inverse_surface as IS
from . import shooting as K
from . import status as S
from .contact import flat_contact
from .typed_booleans import FALSE, TRUE
from .layout import (N_OUT, O_DELTA, O_HEIGHT, O_PRESSURE, O_RHOG, O_SHOTS, O_VOLUME, O_XG,
                     R_OFFSET_U, R_OFFSET_Z)

# node status: a code of status.py (OK, NOT_LIFTED, NO_EQUILIBRIUM for a
# height out of reach, or the failure code of the node's solve)


NEWTON_MAX = 6  # shots per node before the robust fallback
# A node is done when |h0 - h| <= HEIGHT_TOL (in r0) and |rho(1) - 1| <=
# RESIDUAL_TOL rtol (times the shot's scale). The table's promise is
# |h(p0, F) - h0| <= 1e-9 r0 when p0 is solved forward again; the forward
# solve's own error (~1e-10 r0 at the default rtol) needs the margin.
HEIGHT_TOL = 3e-10
RESIDUAL_TOL = 1.0
PREDICTOR_POINTS = 4  # cubic extrapolation along the column
FD_STEP = 1e-6  # finite-difference step in the log variables for a fresh Jacobian


@njit(cache=True)
def _inverse_shot(f, u, v, mat, contact, rtol, stats, res):
    """Return the solver's pressure_shot, with the stretch as u = log(l0 - 1)."""
    return K.pressure_shot(f, math.exp(u), v, mat, contact, rtol, stats, res, K.PROBLEM_MEMBRANE)


@njit(cache=True)
def _g(res, scale):
    """Return the inverse node's raw equations: (rho(1) - 1) / scale and log h0."""
    h = res[K.R_HEIGHT]
    return res[K.R_RESIDUAL] / scale, math.log(h) if h > 0.0 else -1e3


@njit(cache=True)
def _record(out, i, res, shots):
    out[i, O_PRESSURE] = res[K.R_P]
    out[i, O_DELTA] = res[K.R_DELTA]
    out[i, O_XG] = res[K.R_XG]
    out[i, O_RHOG] = res[K.R_RHOG]
    out[i, O_VOLUME] = res[K.R_VOLUME]
    out[i, O_HEIGHT] = res[K.R_HEIGHT]
    out[i, O_SHOTS] = shots


@njit(cache=True)
def _flat(out, i, f, pressure, contact):
    xg, rhog = flat_contact(contact, f)
    out[i, O_PRESSURE] = pressure
    out[i, O_DELTA] = 0.0
    out[i, O_XG] = xg
    out[i, O_RHOG] = rhog
    out[i, O_VOLUME] = 0.0
    out[i, O_HEIGHT] = 0.0
    out[i, O_SHOTS] = 0.0


@njit(cache=True)
def _fail(out, i):
    for k in range(N_OUT):
        out[i, k] = math.nan


@njit(cache=True)
def _extrapolate(xs, ys, n, x):
    """Lagrange extrapolation through the last min(n, PREDICTOR_POINTS) points."""
    m = min(n, PREDICTOR_POINTS)
    total = 0.0
    for a in range(n - m, n):
        w = 1.0
        for b in range(n - m, n):
            if b != a:
                w *= (x - xs[b]) / (xs[a] - xs[b])
        total += w * ys[a]
    return total


@njit(cache=True)
def _fd_jacobian(f, u, v, scale, mat, contact, rtol, stats, res, jac):
    """Fresh Jacobian of (R / scale, log h0) in (u, v) by forward differences."""
    _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
    g1, g2 = _g(res, scale)
    _inverse_shot(f, u + FD_STEP, v, mat, contact, rtol, stats, res)
    a1, a2 = _g(res, scale)
    _inverse_shot(f, u, v + FD_STEP, mat, contact, rtol, stats, res)
    b1, b2 = _g(res, scale)
    jac[0, 0] = (a1 - g1) / FD_STEP
    jac[1, 0] = (a2 - g2) / FD_STEP
    jac[0, 1] = (b1 - g1) / FD_STEP
    jac[1, 1] = (b2 - g2) / FD_STEP


@njit(cache=True)
def _newton_node(f, h, u, v, jac, have_jac, mat, contact, rtol, stats, res):
    """Newton iterations with Broyden updates of jac for the node (f, h) from (u, v).

    A fresh finite-difference Jacobian is made first if not have_jac. Returns (done, u, v); res
    holds the last shot, jac the updated Jacobian of (R / scale, log h0) with scale = res's
    scale at exit.
    """
    s = math.log(h)
    _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
    if res[K.R_SHOT_STATUS] != S.OK:
        return False, u, v
    scale = K.residual_scale(res)
    if not have_jac:
        _fd_jacobian(f, u, v, scale, mat, contact, rtol, stats, res, jac)
        _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
    for _ in range(NEWTON_MAX):
        if res[K.R_SHOT_STATUS] != S.OK:
            return False, u, v
        g1, g2 = _g(res, scale)
        r2 = g2 - s
        if (abs(res[K.R_RESIDUAL]) <= RESIDUAL_TOL * rtol * scale
                and abs(res[K.R_HEIGHT] - h) <= HEIGHT_TOL):
            new_scale = K.residual_scale(res)  # carry the Jacobian in the next node's units
            jac[0, 0] *= scale / new_scale
            jac[0, 1] *= scale / new_scale
            return True, u, v
        det = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
        if det == 0.0 or not math.isfinite(det):
            return False, u, v
        du = -(jac[1, 1] * g1 - jac[0, 1] * r2) / det
        dv = -(-jac[1, 0] * g1 + jac[0, 0] * r2) / det
        u += du
        v += dv
        _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
        if res[K.R_SHOT_STATUS] != S.OK:
            return False, u, v
        n1, n2 = _g(res, scale)
        # Broyden's (good) update with the step just taken
        y1 = n1 - g1 - (jac[0, 0] * du + jac[0, 1] * dv)
        y2 = n2 - g2 - (jac[1, 0] * du + jac[1, 1] * dv)
        dd = du * du + dv * dv
        if dd > 0.0:
            jac[0, 0] += y1 * du / dd
            jac[0, 1] += y1 * dv / dd
            jac[1, 0] += y2 * du / dd
            jac[1, 1] += y2 * dv / dd
    return False, u, v


@njit(cache=True)
def _robust_node(f, h, d0, v0, warm, mat, contact, rtol, stats, res, jac):
    """Run the nested solve, then a fresh Jacobian at its root. Returns (code, u, v)."""
    code = K.solve_pressure(f, h, mat, contact, rtol, d0, v0, warm, stats, res)
    if code != S.OK:
        return code, 0.0, 0.0
    u = math.log(res[K.R_DELTA])
    v = res[K.R_INNER]
    _fd_jacobian(f, u, v, K.residual_scale(res), mat, contact, rtol, stats, res, jac)
    _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
    return S.OK, u, v


@njit(cache=True)
def inverse_seeds(forces, h, mat, contact, rtol, seed_u, seed_v, seed_jac, seed_code):
    """Return the first lifted node (height h) of every column.

    Sequentially in force so that each starts from its neighbour; deterministic, so the
    parallel columns that start from these seeds do not depend on the thread count.
    """
    stats = np.zeros(K.N_SOLVE_STATS)
    res = np.zeros(K.N_RESULT)
    jac = np.zeros((2, 2))
    n = forces.shape[0]
    fs = np.empty(n)
    us = np.empty(n)
    vs = np.empty(n)
    n_hist = 0
    for j in range(n):
        f = forces[j]
        done = False
        if n_hist >= 1 and f > 0.0:  # the pressure variable changes form at f = 0
            u = _extrapolate(fs, us, n_hist, f)
            v = _extrapolate(fs, vs, n_hist, f)
            done, u, v = _newton_node(f, h, u, v, jac, FALSE, mat, contact, rtol, stats, res)
        if not done:
            code, u, v = _robust_node(f, h, K.height_stretch_guess(h), 0.0, FALSE, mat, contact,
                                      rtol, stats, res, jac)
            seed_code[j] = code
            if code != S.OK:
                n_hist = 0
                continue
        seed_code[j] = S.OK
        seed_u[j] = u
        seed_v[j] = v
        for a in range(jac.shape[0]):  # (element by element, as shooting.copy_into)
            for b in range(jac.shape[1]):
                seed_jac[j, a, b] = jac[a, b]
        if f > 0.0:
            fs[n_hist] = f
            us[n_hist] = u
            vs[n_hist] = v
            n_hist += 1


@njit(cache=True, nogil=True)
def inverse_column(f, heights, seed_u, seed_v, seed_jac, seed_code, mat, contact, rtol, out,
                   status):
    """Pressure at every height of one column (load f), heights ascending.

    Starting from the seed at the first positive height.
    """
    n = heights.shape[0]
    stats = np.zeros(K.N_SOLVE_STATS)
    res = np.zeros(K.N_RESULT)
    jac = seed_jac.copy()
    have_jac = seed_code == S.OK
    s_hist = np.empty(n)
    u_hist = np.empty(n)
    v_hist = np.empty(n)
    n_hist = 0
    seeded = False
    for i in range(n):
        h = heights[i]
        if h <= 0.0:
            _flat(out, i, f, f / math.pi, contact)  # p_min: the pressure that just holds the load
            status[i] = S.NOT_LIFTED
            continue
        s = math.log(h)
        shots0 = stats[K.ST_INTEGRATIONS]
        done = False
        if not seeded and have_jac:
            u, v = seed_u, seed_v  # already converged at this height
            _inverse_shot(f, u, v, mat, contact, rtol, stats, res)
            done = res[K.R_SHOT_STATUS] == S.OK
        elif n_hist >= 1 and have_jac:
            u = _extrapolate(s_hist, u_hist, n_hist, s)
            v = _extrapolate(s_hist, v_hist, n_hist, s)
            done, u, v = _newton_node(f, h, u, v, jac, TRUE, mat, contact, rtol, stats, res)
        seeded = True
        if not done:
            if n_hist >= 1:
                d0 = math.exp(_extrapolate(s_hist, u_hist, n_hist, s))
                v0 = _extrapolate(s_hist, v_hist, n_hist, s)
            else:
                d0, v0 = K.height_stretch_guess(h), 0.0
            code, u, v = _robust_node(f, h, d0, v0, n_hist >= 1, mat, contact, rtol, stats, res,
                                      jac)
            if code != S.OK:
                _fail(out, i)
                status[i] = code
                have_jac = False
                continue
            have_jac = True
        _record(out, i, res, stats[K.ST_INTEGRATIONS] - shots0)
        status[i] = S.OK
        s_hist[n_hist] = s
        u_hist[n_hist] = u
        v_hist[n_hist] = v
        n_hist += 1


@njit(cache=True, nogil=True)
def surface_column(f, heights, surf, mat, contact, rtol, out, status):
    """Pressure at every height of one column (load f) by the cold-start surface's Newton.

    Each node starts from the surface moved by the root's offset from it, extrapolated
    through the last three nodes' (inverse_surface.solve_inverse_surface; the offset,
    the surface's error, varies smoothly along a column), and is held to the same height
    and residual tolerances as the continuation's nodes. A node the surface's route
    leaves is NOT_CONVERGED: the caller solves that column again by continuation.
    """
    stats = np.zeros(K.N_SOLVE_STATS)
    res = np.zeros(K.N_RESULT)
    offsets = np.empty((3, 2))  # the last nodes' offsets, the latest last
    n_off = 0
    for i in range(heights.shape[0]):
        h = heights[i]
        if h <= 0.0:
            _flat(out, i, f, f / math.pi, contact)  # p_min: the pressure that just holds the load
            status[i] = S.NOT_LIFTED
            continue
        shots0 = stats[K.ST_INTEGRATIONS]
        du, dz = IS.extrapolated(offsets, n_off)
        code = IS.solve_inverse_surface(IS.MODE_PRESSURE, f, h, mat, contact, rtol, surf, du,
                                        dz, f, IS.AS_OFFSET, stats, res)
        if code != S.OK or not (abs(res[K.R_HEIGHT] - h) <= HEIGHT_TOL and abs(
                res[K.R_RESIDUAL]) <= RESIDUAL_TOL * rtol * K.residual_scale(res)):
            _fail(out, i)
            status[i] = S.NOT_CONVERGED
            n_off = 0
            continue
        _record(out, i, res, stats[K.ST_INTEGRATIONS] - shots0)
        status[i] = S.OK
        if n_off == 3:
            for k in range(2):
                offsets[k, 0], offsets[k, 1] = offsets[k + 1, 0], offsets[k + 1, 1]
        else:
            n_off += 1
        offsets[n_off - 1, 0] = res[R_OFFSET_U]
        offsets[n_off - 1, 1] = res[R_OFFSET_Z]


@njit(cache=True, nogil=True)
def forward_column(f, pressures, mat, contact, guess, rtol, out, status):
    """Height at every pressure of one column (load f), pressures ascending."""
    n = pressures.shape[0]
    stats = np.zeros(K.N_SOLVE_STATS)
    res = np.zeros(K.N_RESULT)
    s_hist = np.empty(n)
    u_hist = np.empty(n)
    n_hist = 0
    slope = 0.0
    p_min = f / math.pi
    for i in range(n):
        P = pressures[i]
        if P <= 0.0 or P <= p_min:
            _flat(out, i, f, P, contact)
            status[i] = S.NOT_LIFTED
            continue
        q = f / (math.pi * P)
        rhoG = math.sqrt(q)
        omr = (1.0 - q) / (1.0 + rhoG)
        s = math.log(P - p_min) if f > 0.0 else math.log(P)
        shots0 = stats[K.ST_INTEGRATIONS]
        done = False
        if n_hist >= 1 and slope != 0.0:
            u = _extrapolate(s_hist, u_hist, n_hist, s)
            K.shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res, K.PROBLEM_MEMBRANE)
            for _ in range(NEWTON_MAX):
                if res[K.R_SHOT_STATUS] != S.OK:
                    break
                r = res[K.R_RESIDUAL]
                # at the noise, and within the root tolerance by the secant
                # (the noise alone can leave u far off where dR/du is small)
                if K.settled(res, rtol) and slope > 0.0 and \
                        abs(r) <= K.ROOT_XTOL * rtol * slope:
                    done = True
                    break
                if slope == 0.0 or not math.isfinite(slope):
                    break  # a flat or broken secant: the bracketed search takes over
                du = -r / slope
                if du == 0.0 or not math.isfinite(du):
                    break
                u += du
                K.shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res,
                        K.PROBLEM_MEMBRANE)
                if res[K.R_SHOT_STATUS] != S.OK:
                    break
                slope = (res[K.R_RESIDUAL] - r) / du  # secant
        if not done:
            d0 = math.exp(_extrapolate(s_hist, u_hist, n_hist, s)) if n_hist >= 1 else \
                K.stretch_guess(P, omr, guess)
            code = K.solve_load(P, rhoG, omr, mat, contact, rtol, d0, TRUE, stats, res,
                                K.PROBLEM_MEMBRANE)
            if code != S.OK:
                _fail(out, i)
                status[i] = code
                slope = 0.0
                continue
            u = math.log(res[K.R_DELTA])
            keep = res.copy()
            K.shoot(P, math.exp(u + FD_STEP), rhoG, omr, mat, contact, rtol, stats, res,
                    K.PROBLEM_MEMBRANE)
            slope = (res[K.R_RESIDUAL] - keep[K.R_RESIDUAL]) / FD_STEP
            K.copy_into(res, keep)
        _record(out, i, res, stats[K.ST_INTEGRATIONS] - shots0)
        status[i] = S.OK
        s_hist[n_hist] = s
        u_hist[n_hist] = u
        n_hist += 1
