"""Displacement control, (h, P) -> (f, l0).

The force of a sheet on a plate held at a height (compiled): an outer search on the contact radius,
an inner load-control solve, a warm-started Newton step where a guess is near.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .equations import PROBLEM_MEMBRANE, PROBLEM_MEMBRANE_FOLDING
from .typed_booleans import TRUE
from .heavy_loads import solve_force_by_load
from .layout import R_DELTA, R_HEIGHT, R_INNER, R_OMR, R_RESIDUAL, R_SHOT_STATUS, ST_ITERATIONS
from .load_control import solve_load, solve_load_scan
from .pressure_control import log_height_resolved
from .roots import search_accept, search_wants
from .shot import (LOG_DELTA_MIN, ROOT_XTOL, converged, copy_into, finish, residual_scale, shoot,
                   start)


# ------------------------------------------------------- displacement control
@njit(cache=True)
def solve_load_any(P, rhoG, omr, f, mat, contact, rtol, delta_guess, warm, scan, stats, res):
    """Solve load control by the scanning solve where ``scan``, else the monotone one."""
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
    """Displacement control from a nearby state.

    Newton on the contact stretch u = log(l0 - 1) and contact radius t = log(1 - rhoG) at once,
    for the residuals (rho(1) - 1) / scale and log(h0 / h_target), with a finite-difference
    Jacobian. Three shots per step where the nested searches take tens; from a state a tick
    away in a replay it converges in two or three steps (the last one only to show that the
    step from it is within the root tolerance). For materials without a cold-start surface;
    with one, kernels/inverse_surface.py takes one shot per step. The state at
    (h, P) is unique, so a converged answer is the answer; anything else returns NOT_CONVERGED
    and the caller takes the nested searches.
    """
    h_log = math.log(h_target)
    base = np.empty(res.shape[0])
    for _ in range(NEWTON_ITERS):
        if t >= 0.0:
            return S.NOT_CONVERGED
        _force_shot(P, u, t, mat, contact, rtol, stats, res)
        if res[R_SHOT_STATUS] != S.OK or res[R_HEIGHT] <= 0.0:
            return S.NOT_CONVERGED
        scale = residual_scale(res)
        g1 = res[R_RESIDUAL] / scale
        g2 = math.log(res[R_HEIGHT]) - h_log
        resolved = converged(res, rtol)
        copy_into(base, res)  # (the differences' shots overwrite it)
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
        # the answer once the step from it is within the root tolerance in both
        # unknowns, as every search here stops (a height residual alone let the
        # stretch stay 1e-8 off where the residual's slope is small)
        if resolved and abs(du) <= ROOT_XTOL * rtol and abs(dt) <= ROOT_XTOL * rtol:
            copy_into(res, base)
            res[R_INNER] = t
            return S.OK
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
