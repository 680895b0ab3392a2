"""Compiled right-hand sides, dispatched by an integer problem id.

The membrane problem is the free (non-contact) region of the inflated sheet in
the angle form (docs/physics.md): independent variable s = x - xG (reference radius
measured from the contact edge, in units of r0, so that a thin annulus keeps
full precision), state

    y = (e1, d, theta, h, V)

with e1 = l1 - 1 the meridian stretch less one, d = rho - x the radial
displacement, theta the angle of the meridian below the horizontal, and h, V
the running height drop and volume. Deviations rather than l1 and rho keep
their digits when the sheet is barely stretched (just above p_min). The hoop
stretch is l2 = rho / x = 1 + d / x. Equations (tensions t = T / (2 h C1),
pressure P = p r0 / (2 h C1)):

    rho'   = l1 cos(theta),   so d' = e1 cos(theta) - 2 sin^2(theta / 2)
    l2'    = (rho' - l2) / x = (d' - d / x) / x
    t1'    = (t2 - t1) rho' / rho             (tangential: (rho T1)' = T2 rho')
    theta' = l1 (P - t2 sin(theta) / rho) / t1 (normal: k1 T1 + k2 T2 = p)
    h'     = l1 sin(theta),   V' = pi rho^2 l1 sin(theta)

l1' follows from t1' = dt1/dl1 l1' + dt1/dl2 l2'. At the clamp x = 1 the
boundary condition rho = 1 is simply d = 0. The paper's omega form is not
used: the flat contact state is a fixed point of it.

Problems 1 and 2 are small test problems with known solutions so that the
integrator can be checked without the membrane.
"""
import math

import numpy as np
from numba import njit, types
from numba.extending import overload

from .layout import (N_STATE, P_CONTACT_X, P_PRESSURE, P_SLIDING_MU, Y_DISP, Y_E1, Y_HEIGHT,
                     Y_THETA, Y_VOLUME)
from .materials import tension, tensions

PROBLEM_MEMBRANE = np.int64(0)
# The same equations with a meridian allowed to turn past pi (the sheet bulging
# out beyond the clamp and back, as a heavy load's thin annulus does); it stops
# only where the state stops being a membrane (rho <= 0, l1 <= 0, no tension)
# or the meridian has turned full circle. Only the searches for heavy loads use
# it, so every other solve keeps its curl test.
PROBLEM_MEMBRANE_FOLDING = np.int64(3)
# The contact disc under a plate with Coulomb friction, integrated
# from the pole outward over the deformed radius r (see friction_disc_rhs).
PROBLEM_DISC_FRICTION = np.int64(4)
PROBLEM_DECAY = np.int64(1)  # y' = -k y, params = [k]
PROBLEM_OSCILLATOR = np.int64(2)  # y0' = y1, y1' = -w^2 y0, params = [w]


CONTINUE = 0
CURL_HOOP = 0.05  # hoop stretch below which a shot counts as curled back to the axis
CURLED = 1  # the meridian folds back (theta >= pi), reaches the axis or loses tension
NONFINITE = 2


@njit(cache=True, inline="always")
def membrane_rhs(s, y, params, mat, out, row):
    """Write y' into out[row].

    The integrator's stage array, indexed rather than sliced, so the hot loop makes no array
    views.
    """
    P = params[P_PRESSURE]
    x = params[P_CONTACT_X] + s
    e1 = y[Y_E1]
    d = y[Y_DISP]
    theta = y[Y_THETA]
    e2 = d / x
    l1 = 1.0 + e1
    rho = x + d
    t1, dt1_dl1, dt1_dl2, t2 = tensions(mat, e1, e2)
    # half-angle forms: two transcendentals, and 1 - cos(theta) = 2 sin^2(theta/2) exact
    sh = math.sin(0.5 * theta)
    ch = math.cos(0.5 * theta)
    sn = 2.0 * sh * ch
    c = (ch - sh) * (ch + sh)
    dd = e1 * c - 2.0 * sh * sh
    dl2 = (dd - e2) / x
    out[row, Y_E1] = ((t2 - t1) * l1 * c / rho - dt1_dl2 * dl2) / dt1_dl1
    out[row, Y_DISP] = dd
    out[row, Y_THETA] = l1 * (P - t2 * sn / rho) / t1
    out[row, Y_HEIGHT] = l1 * sn
    out[row, Y_VOLUME] = math.pi * rho * rho * l1 * sn


@njit(cache=True, inline="always")
def membrane_check(s, y, params, mat, theta_max=math.pi):
    """Stop codes for states the physical solution never visits."""
    for i in range(N_STATE):
        if not math.isfinite(y[i]):
            return NONFINITE
    x = params[P_CONTACT_X] + s
    # rho < CURL_HOOP x: the meridian has come back to near the axis. A curling
    # shot approaches rho = 0 and theta = pi only asymptotically, its meridian
    # stretch blowing up meanwhile (thousands of ever smaller steps for a Gent
    # sheet); no equilibrium's hoop stretch comes near this
    if y[Y_THETA] >= theta_max or x + y[Y_DISP] <= CURL_HOOP * x or y[Y_E1] <= -1.0:
        return CURLED
    if tension(mat, y[Y_E1], y[Y_DISP] / x)[0] <= 0.0:
        return CURLED
    return CONTINUE


# (the disc's right-hand side and check are called, not inlined into rhs and
# check: a second copy of the law's tension there would grow the integrator,
# for a problem only friction solves integrate). numpy's error model, as the
# integrator's own ("never raises"): a stage that leaves the disc's domain
# (x = r - d, l1 or dt1/dl1 at 0) gives inf or NaN and the step retreats.
# Python's would raise ZeroDivisionError inside the integrator's C function,
# which cannot pass it on: numba prints it and the integration returns 0, OK.
@njit(cache=True, error_model="numpy")
def friction_disc_rhs(r, y, params, mat, out, row):
    """Give the right-hand side of the contact disc sliding over the plate, in r.

    Flat (theta = 0, rho' = l1 with ' = d/dx), under the contact pressure p
    and the friction traction s mu p opposing the sliding (s = +1 outward).
    The tangential balance (rho T1)' = T2 rho' + s mu p rho l1, divided by
    rho' = l1, reads in r: dt1/dr = (t2 - t1)/r + s mu P. The state keeps the
    free region's layout, y = (e1, d = r - x, 0, 0, r): x = r - d, l2 = r/x,
    dl2/dr = (l1 - l2)/(l1 x), dd/dr = 1 - 1/l1, and l1' from t1' as there.
    r, rather than x, makes the disc's edge rho = rhoG the integration's end.
    """
    P = params[P_PRESSURE]
    smu = params[P_SLIDING_MU]
    e1 = y[Y_E1]
    d = y[Y_DISP]
    x = r - d
    e2 = d / x
    l1 = 1.0 + e1
    t1, dt1_dl1, dt1_dl2, t2 = tensions(mat, e1, e2)
    dt1 = (t2 - t1) / r + smu * P
    dl2 = (e1 - e2) / (l1 * x)
    out[row, Y_E1] = (dt1 - dt1_dl2 * dl2) / dt1_dl1
    out[row, Y_DISP] = e1 / l1
    out[row, Y_THETA] = 0.0
    out[row, Y_HEIGHT] = 0.0
    out[row, Y_VOLUME] = 1.0  # the disc carries r itself there, for a stop's caller


@njit(cache=True, error_model="numpy")
def friction_disc_check(r, y, mat):
    """Stop codes for the disc.

    Past the clamp (x >= 1) or without tension (inward sliding sheds it towards the edge) is no
    disc of an equilibrium.
    """
    for i in range(N_STATE):
        if not math.isfinite(y[i]):
            return NONFINITE
    x = r - y[Y_DISP]
    if y[Y_E1] <= -1.0 or x <= 0.0 or x >= 1.0:
        return CURLED
    if tension(mat, y[Y_E1], y[Y_DISP] / x)[0] <= 0.0:
        return CURLED
    return CONTINUE


def disc_rhs(r, y, params, mat, out, row):
    """friction_disc_rhs, where the parameters' type may integrate a disc.

    Compiled, the overload below leaves the disc's code out of an integrator whose material
    is a law's own named tuple: only the default pairing passes one (inputs.kernel_parameters:
    Mooney-Rivlin on a frictionless plate), which never integrates a sliding disc, and its
    compile (0.4-0.5 s of a first solve's, benchmarks/compile_profile.py) bought nothing.
    Asked of it all the same, that integrator meets a non-finite state (NaN), a status code.
    The integrators a plain array's law runs on (integrator.py) pass the law's variant that
    keeps the disc (materials.with_disc).
    """
    friction_disc_rhs(r, y, params, mat, out, row)


def disc_check(r, y, mat):
    """friction_disc_check, where the parameters' type may integrate a disc (disc_rhs)."""
    return friction_disc_check(r, y, mat)


def _no_disc(mat) -> bool:
    """Tell whether mat is a law's own named tuple: no disc (materials.with_disc keeps it)."""
    return isinstance(mat, types.BaseNamedTuple) \
        and not getattr(getattr(mat, "instance_class", None), "integrates_disc", False)


@overload(disc_rhs)
def _disc_rhs_compiled(r, y, params, mat, out, row):
    if _no_disc(mat):
        def no_disc(r, y, params, mat, out, row):
            for i in range(out.shape[1]):
                out[row, i] = math.nan
        return no_disc
    return lambda r, y, params, mat, out, row: friction_disc_rhs(r, y, params, mat, out, row)


@overload(disc_check)
def _disc_check_compiled(r, y, mat):
    if _no_disc(mat):
        return lambda r, y, mat: NONFINITE
    return lambda r, y, mat: friction_disc_check(r, y, mat)


@njit(cache=True)
def rhs(problem, s, y, params, mat, out, row):
    """Y' of the selected problem into out[row] (out is 2-D).

    Called, not inlined, by the integrator's seven stages: one copy compiles in a third of the
    time, for a call a stage.
    """
    if problem == PROBLEM_MEMBRANE or problem == PROBLEM_MEMBRANE_FOLDING:
        membrane_rhs(s, y, params, mat, out, row)
    elif problem == PROBLEM_DISC_FRICTION:
        disc_rhs(s, y, params, mat, out, row)
    elif problem == PROBLEM_DECAY:
        out[row, 0] = -params[0] * y[0]
    else:
        out[row, 0] = y[1]
        out[row, 1] = -params[0] * params[0] * y[0]


@njit(cache=True, inline="always")
def check(problem, s, y, params, mat):
    """Give the stop code of ``problem``'s state ``y`` at ``s`` (CONTINUE: go on)."""
    if problem == PROBLEM_MEMBRANE:
        return membrane_check(s, y, params, mat)
    if problem == PROBLEM_MEMBRANE_FOLDING:
        return membrane_check(s, y, params, mat, 2.0 * math.pi)
    if problem == PROBLEM_DISC_FRICTION:
        return disc_check(s, y, mat)
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return NONFINITE
    return CONTINUE
