"""The inverse modes by Newton on both shooting unknowns, from the cold-start surface.

``pressure_for`` (h, f) -> (P, l0) and ``force_for`` (h, P) -> (f, l0) each have
two unknowns where load control has one: the contact stretch u = log(l0 - 1)
and a second one z, log P at a fixed load (MODE_PRESSURE) or t = log(1 - rhoG)
at a fixed pressure (MODE_FORCE). The nested searches (pressure_control.py,
force_control.py) spend 50 to 60 integrations on them. Here the surface gives
both at once: its root u*(a, b) and the root's height log h0*(a, b) (layer
hr) are read along the line the fixed quantity traces (b = 1 - sqrt(f / (pi
P)) for a load, a = log P for a pressure); the z at which that height is the
target's is found on the interpolant alone (no shot), and Newton on (u, z)
goes on from there with the true shots, its Jacobian from the surface:

    dR/du = s,  dR/dz = -s G',   d log h0/du = lh,  d log h0/dz = K' - lh G'

(s = dR/du and lh = d log h0/du at fixed (a, b), from the surface's layers;
G(z) = u* and K(z) = log h0* along the line, differentiated on the
interpolant). Its determinant is s K', so the step has a closed form. A shot
is the answer when the Newton step from it is within the root tolerance in
both unknowns (the tolerance the nested searches stop at) and its residual is
resolved. Anything else (off the surface, a failed shot, a step longer than
the surface can be wrong by, no convergence in NEWTON_MAX shots) returns
NOT_CONVERGED and the caller takes the nested searches.

Used only where the state at (h, f) and at (h, P) is unique along the path
(a frictionless plate below the heavy-load turning: the contact law says so,
ContactLaw.inverse_from_surface), so a converged state is the answer.
"""
import math

import numpy as np
from numba import njit

from . import status as S
from .cold_start import (B_FLOOR, L_G, L_HR, L_LH, L_S, NEWTON_STEP_MAX, SF_A0, SF_NA,
                         _stencil, locate, node_a)
from .equations import PROBLEM_MEMBRANE
from .layout import (R_DELTA, R_HEIGHT, R_INNER, R_RESIDUAL, R_SHOT_STATUS, R_OFFSET_U,
                     R_OFFSET_Z, ST_ITERATIONS)
from .load_control import pressure_variable
from .shot import LOG_DELTA_MAX, LOG_DELTA_MIN, ROOT_XTOL, converged, shoot

MODE_PRESSURE = 0  # (h, f) -> P: z = log P, the load fixed
MODE_FORCE = 1  # (h, P) -> f: z = log(1 - rhoG), the pressure fixed
NEWTON_MAX = 6  # shots before the nested searches take over
D_READ = 1e-5  # difference step in z for the surface's derivatives along its line
N_TARGET = 60  # steps of the target's search on the interpolant (bisection's worst case)
TARGET_XTOL = 1e-12  # in z: far below the surface's own error, far above the doubles' noise
LIFT_MARGIN = 1e-9  # the lowest log P read above the lift-off pressure f / pi
AS_OFFSET = -1.0  # H_near's value saying u_near, z_near are an offset from the surface


@njit(cache=True)
def root_read(surf, P, omr, out):
    """Read (u*, log h0*) at (P, 1 - rhoG = omr) into out[0:2]; False off the surface."""
    wa = np.empty(4)
    wb = np.empty(4)
    i, j, _, _ = locate(surf, P, omr, wa, wb)
    if i < 0:
        return False
    lb = math.log(omr)
    out[0] = _stencil(surf, L_G, i, j, wa, wb) + lb
    out[1] = _stencil(surf, L_HR, i, j, wa, wb) + lb
    return math.isfinite(out[0]) and math.isfinite(out[1])


@njit(cache=True, inline="always")
def slope_read(surf, P, omr):
    """Give (dR/du, d log h0/du) at fixed (P, 1 - rhoG = omr) from the surface; NaN off it.

    The two of surface_read's fields the Newton step uses, without its error estimates.
    """
    wa = np.empty(4)
    wb = np.empty(4)
    i, j, _, _ = locate(surf, P, omr, wa, wb)
    if i < 0:
        return math.nan, math.nan
    return (math.exp(_stencil(surf, L_S, i, j, wa, wb) + math.log(omr)),
            _stencil(surf, L_LH, i, j, wa, wb))


@njit(cache=True, inline="always")
def line_state(mode, c, z):
    """Give (P, rhoG, 1 - rhoG) at z on the line of the fixed c (a load f, or log P)."""
    if mode == MODE_PRESSURE:
        P = math.exp(z)
        q = c / (math.pi * P)  # rhoG^2
        rhoG = math.sqrt(q)
        return P, rhoG, (1.0 - q) / (1.0 + rhoG)  # 1 - rhoG without cancellation
    omr = math.exp(z)
    return math.exp(c), 1.0 - omr, omr


@njit(cache=True)
def line_read(surf, mode, c, z, out):
    """Read the surface (root_read) at z on the line of c."""
    P, _, omr = line_state(mode, c, z)
    return root_read(surf, P, omr, out)


@njit(cache=True, inline="always")
def line_bounds(surf, mode, c):
    """Give the z range of the line of c that the surface covers."""
    if mode == MODE_PRESSURE:
        lo = surf[SF_A0]
        if c > 0.0:
            lo = max(lo, math.log(c / math.pi) + LIFT_MARGIN)
        return lo, node_a(surf, int(surf[SF_NA]) - 1)
    return math.log(B_FLOOR), 0.0


@njit(cache=True)
def target_on_surface(surf, mode, c, h_log, out):
    """Find the z on the line of c whose root the surface puts at log height h_log.

    The root's height rises along the line (more pressure under a load, a
    smaller contact under a pressure). Regula falsi (Illinois) on the
    interpolant, bisecting wherever a read fails (counted as above: the
    surface leaves out roots past its largest stretch, which lie high) or the
    interpolated point would not shrink the bracket; out then holds the read
    at the returned z. NaN if the height is not inside the line's range.
    """
    lo, hi = line_bounds(surf, mode, c)
    if not (line_read(surf, mode, c, lo, out) and out[1] < h_log):
        return math.nan
    f_lo = out[1] - h_log
    if line_read(surf, mode, c, hi, out):
        f_hi = out[1] - h_log
        if f_hi < 0.0:
            return math.nan
    else:
        f_hi = math.nan
    side = 0
    z_prev = math.nan
    for _ in range(N_TARGET):
        if math.isfinite(f_hi):
            z = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            if not (lo < z < hi):
                z = 0.5 * (lo + hi)
        else:
            z = 0.5 * (lo + hi)
        if line_read(surf, mode, c, z, out):
            g = out[1] - h_log
        else:
            g = math.nan
        if g < 0.0:
            lo, f_lo = z, g
            if side == -1 and math.isfinite(f_hi):
                f_hi *= 0.5  # (Illinois: the stale end's value halved)
            side = -1
        elif g >= 0.0:
            hi, f_hi = z, g
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            hi, f_hi = z, math.nan
        if hi - lo <= TARGET_XTOL or g == 0.0 or abs(z - z_prev) <= TARGET_XTOL:
            break
        z_prev = z
    z = lo if abs(f_lo) <= abs(f_hi) or not math.isfinite(f_hi) else hi
    line_read(surf, mode, c, z, out)
    return z


@njit(cache=True, inline="always")
def line_slopes(surf, mode, c, z, out):
    """Give (G', K'), d u* / dz and d log h0* / dz along the line at z (central differences)."""
    if not line_read(surf, mode, c, z + D_READ, out):
        return math.nan, math.nan
    g_hi, k_hi = out[0], out[1]
    if not line_read(surf, mode, c, z - D_READ, out):
        return math.nan, math.nan
    return (g_hi - out[0]) / (2.0 * D_READ), (k_hi - out[1]) / (2.0 * D_READ)


@njit(cache=True)
def newton_step(surf, mode, c, z, h_log, P, omr, res, out):
    """Give the Newton step (du, dz) from the shot in res at z; NaN where the surface has none.

    The closed form of the module's docstring, with the residual R and the log-height
    residual of the shot; out is a work array of 2.
    """
    s, lh = slope_read(surf, P, omr)
    g_z, k_z = line_slopes(surf, mode, c, z, out)
    if not (s > 0.0 and k_z > 0.0 and math.isfinite(g_z) and math.isfinite(lh)):
        return math.nan, math.nan
    r = res[R_RESIDUAL]
    dz = (lh * r / s - (math.log(res[R_HEIGHT]) - h_log)) / k_z
    return g_z * dz - r / s, dz


@njit(cache=True)
def step_from_state(surf, mode, c, H, P, delta, rhoG, omr, mat, contact, rtol, stats, res):
    """Give the larger of |du|, |dz| of the Newton step from a state, by a fresh shot at it.

    How far a state (an answer of either route) lies from its root in the search variables
    (tests/test_inverse_floor.py, benchmarks/solve.py); NaN where the surface has no step.
    """
    shoot(P, delta, rhoG, omr, mat, contact, rtol, stats, res, PROBLEM_MEMBRANE)
    if res[R_SHOT_STATUS] != S.OK or not res[R_HEIGHT] > 0.0:
        return math.nan
    z = math.log(P) if mode == MODE_PRESSURE else math.log(omr)
    du, dz = newton_step(surf, mode, c, z, math.log(H), P, omr, res, np.empty(2))
    return max(abs(du), abs(dz))


@njit(cache=True, inline="always")
def extrapolated(offsets, n):
    """Give the next start's offset from the last n answers' (0 to 3, the latest last).

    offsets[k] is an answer's (u, z) offset (res[R_OFFSET_U], res[R_OFFSET_Z]): through
    the last three quadratically, two linearly, one as it is; NaNs for none. (A table's
    columns call it compiled, on an array; membrane.tracking's ForceTrack as Python, on a
    list of pairs.)
    """
    if n == 0:
        return math.nan, math.nan
    if n == 1:
        return offsets[0][0], offsets[0][1]
    if n == 2:
        return 2.0 * offsets[1][0] - offsets[0][0], 2.0 * offsets[1][1] - offsets[0][1]
    return (3.0 * (offsets[2][0] - offsets[1][0]) + offsets[0][0],
            3.0 * (offsets[2][1] - offsets[1][1]) + offsets[0][1])


@njit(cache=True)
def solve_inverse_surface(mode, c, H, mat, contact, rtol, surf, u_near, z_near, c_near, H_near,
                          stats, res):
    """Solve for (u, z), the state on the line of c (a load f, or log P) with its plate at H.

    Started from the surface's target moved by an offset, the root's offset from the
    surface varying slowly: with u_near, z_near finite, that of a nearby state's root
    (u_near, z_near) of targets c_near, H_near, or, H_near = AS_OFFSET, (u_near, z_near)
    is the offset itself (a caller that keeps its last answers' offsets and extrapolates
    them). Returns OK (res holds the root's shot, res[R_INNER] the search variable the
    nested searches leave there, res[R_OFFSET_U], res[R_OFFSET_Z] the root's offset:
    the shot's, moved by the last Newton step, the closer estimate) or NOT_CONVERGED.
    """
    h_log = math.log(H)
    out = np.empty(2)
    z = target_on_surface(surf, mode, c, h_log, out)
    if not math.isfinite(z):
        return S.NOT_CONVERGED
    u = u_target = out[0]
    z_target = z
    if math.isfinite(u_near) and math.isfinite(z_near):
        if H_near == AS_OFFSET:
            u_off, z_off = u_near, z_near
        else:
            z_ref = target_on_surface(surf, mode, c_near, math.log(H_near), out)
            u_off, z_off = u_near - out[0], z_near - z_ref
        if math.isfinite(u_off) and math.isfinite(z_off) and line_read(surf, mode, c,
                                                                       z + z_off, out):
            u, z = u + u_off, z + z_off  # (else the surface's own start)
    tol = ROOT_XTOL * rtol
    lo, hi = line_bounds(surf, mode, c)
    for _ in range(NEWTON_MAX):
        if not (LOG_DELTA_MIN < u < LOG_DELTA_MAX and lo <= z <= hi):
            return S.NOT_CONVERGED
        P, rhoG, omr = line_state(mode, c, z)
        stats[ST_ITERATIONS] += 1
        shoot(P, math.exp(u), rhoG, omr, mat, contact, rtol, stats, res, PROBLEM_MEMBRANE)
        if res[R_SHOT_STATUS] != S.OK or not res[R_HEIGHT] > 0.0:
            return S.NOT_CONVERGED
        du, dz = newton_step(surf, mode, c, z, h_log, P, omr, res, out)
        if not (math.isfinite(du) and math.isfinite(dz)):
            return S.NOT_CONVERGED
        if abs(du) <= tol and abs(dz) <= tol and converged(res, rtol):
            res[R_INNER] = (pressure_variable(P, c, res[R_DELTA]) if mode == MODE_PRESSURE
                            else z)
            res[R_OFFSET_U] = u + du - u_target
            res[R_OFFSET_Z] = z + dz - z_target
            return S.OK
        if not (abs(du) <= NEWTON_STEP_MAX and abs(dz) <= NEWTON_STEP_MAX):
            return S.NOT_CONVERGED
        u += du
        z += dz
    return S.NOT_CONVERGED
