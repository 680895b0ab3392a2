"""The inverse mode, (h, f) -> (P, l0): the pressure that holds a load at a height (compiled).

The outer search is on the contact stretch (or the load or the contact radius where the stretch is
not unique), the inner one on the pressure at that stretch.
"""
import math

from numba import njit

from . import status as S
from .as_python import PythonFirst, as_python
from .contact import FRICTIONLESS
from .equations import PROBLEM_MEMBRANE, PROBLEM_MEMBRANE_FOLDING
from .typed_booleans import FALSE, TRUE
from .layout import R_DELTA, R_HEIGHT, R_INNER, R_P, R_RESIDUAL, R_SHOT_STATUS
from .load_control import (pressure_guess, pressure_shot, pressure_variable, solve_load,
                           solve_pressure_at_stretch)
from .roots import search_accept, search_wants
from .shot import (LOG_DELTA_MAX, LOG_DELTA_MIN, LOG_E_MIN, RESIDUAL_FACTOR, UNREACHABLE_RESIDUAL,
                   V_MAX, converged, copy_into, finish, height_stretch_guess, settled_at, start)


# ------------------------------------------------- height target (inverse mode)
@njit(cache=True)
def log_height_resolved(r, rtol):
    """Return the outer searches' acceptance.

    The log-height residual at the root is resolved (its inner solve converged by
    construction).
    """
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
def load_control_residual(P, q, h_log, h_target, delta, warm, mat, contact, rtol, stats, res):
    """(code, log(h0 / h_target)) of load control at P with rhoG^2 = q.

    For the outer searches on the pressure or the load: -UNREACHABLE_RESIDUAL where the load is
    not lifted (a bonded disc hanging at or below the clamp plane) or no sliding state exists
    yet (friction: the disc sticks), below; UNREACHABLE_RESIDUAL past every stretch, above. A
    code other than OK ends the outer search. delta, warm: the inner start.
    """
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
    """(h, f) -> P by load control inside.

    Outer z = log(P / P_min - 1) (P_min = f / pi, the pressure that just lifts the load),
    residual log(h0(P) / h_target), increasing below the turning load. Slower than the searches
    along the stretch or the contact radius (a load-control solve per outer step), it needs
    neither to be monotone: a contact law with friction can make the pressure at a fixed
    stretch, or at a fixed contact radius, hold a window of states (inward sliding sheds the
    disc's tension over a wide disc, so the state curls on both sides of the root).
    """
    p_min = f / math.pi
    h_log = math.log(h_target)
    sr = start(0.0, FALSE, 1.0, Z_MIN, V_MAX, FALSE, rtol)
    delta = 0.0
    warm = FALSE  # (typed booleans: a literal would compile the callee once more)
    r = math.inf
    while search_wants(sr):
        e = math.exp(sr[1])
        P = p_min * (1.0 + e) if f > 0.0 else e
        code, r = load_control_residual(P, 1.0 / (1.0 + e), h_log, h_target, delta, warm,
                                         mat, contact, rtol, stats, res)
        if code != S.OK:
            return code
        if abs(r) < UNREACHABLE_RESIDUAL:
            delta, warm = res[R_DELTA], TRUE
        search_accept(sr, r)
    code = finish(sr, log_height_resolved(r, rtol))
    if code == S.OK:
        res[R_INNER] = pressure_variable(res[R_P], f, res[R_DELTA])
    return code


@njit(cache=True)
def stretch_at_contact(f, v, u0, warm, mat, contact, rtol, stats, res):
    """Find the contact stretch at which a reference contact radius holds load ``f``.

    Return the contact stretch at which the reference contact radius xG = 1 / sqrt(1 + exp(v))
    holds load f: u = log(l0 - 1), R(u) increasing (more stretch and less pressure both open
    the meridian). Returns a status.
    """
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
    inner_warm = FALSE  # (typed: a literal False compiled stretch_at_contact twice)
    r = math.inf
    while search_wants(sr):
        v = sr[1]
        code = stretch_at_contact(f, v, u, inner_warm, mat, contact, rtol, stats, res)
        if code == S.OK and res[R_HEIGHT] > 0.0:
            u, inner_warm = math.log(res[R_DELTA]), TRUE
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
        v, inner_warm = res[R_INNER], TRUE
        r = math.log(res[R_HEIGHT]) - h_log
        search_accept(sr, r)
    return finish(sr, log_height_resolved(r, rtol))


# The same search run as Python over the compiled routes, for a caller in Python (the model's
# pressure_for): it compiles the routes it takes and no other. A design's heavy-load grid rows
# take the stretch's (276 of 278 in the README's design) and the contact radius's (2), never
# load control inside (friction only): 2.5 s of the 9.4 s the whole search's compile costs.
# The routes after the stretch's are Python too, down to their shots and load-control solves
# (kernels/as_python.py): the contact radius's compile cost a design 0.85 s for its 2 rows,
# which take about 1 ms each as Python. The stretch's route is Python down to its shots for a
# process's first PYTHON_STRETCH_SOLVES solves while numba's cache lacks it (PythonFirst): its
# compile, about 4 s, was most of a first design's; as Python a design's 276 take about
# 0.2 s more than compiled, so a process past that many compiles it (and a design run again
# loads it). A table's columns call the compiled search from their own kernel.
PYTHON_STRETCH_SOLVES = 1000
solve_pressure_by_stretch_first = PythonFirst(solve_pressure_by_stretch, keep=(pressure_shot,),
                                              calls=PYTHON_STRETCH_SOLVES)
solve_pressure_from_python = as_python(
    solve_pressure, keep=(pressure_shot, solve_load),
    swap={solve_pressure_by_stretch: solve_pressure_by_stretch_first})
