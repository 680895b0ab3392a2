"""Adaptive Dormand-Prince 5(4) integrator, compiled with numba.

Pieces are separate so each can be tested alone (tests/test_rk45.py):
the tableau (module constants), one step (:func:`dp_step`), the error norm
(:func:`error_norm`), the step-size proposal (:func:`step_factor`), the first
step (:func:`initial_step`) and the driver (:func:`integrate`). Step control
follows scipy.integrate.RK45 (same safety factor, limits and norm) so that the
two can be compared step by step. The right-hand side is selected by an integer
problem id (:mod:`membrane.kernels.equations`), not passed as a function: numba cannot
cache a kernel that takes a function argument.

The right-hand side is compiled into the driver with numpy's error model: a
wild trial stage outside a law's domain gives inf or NaN, which the driver
retreats from, rather than a ZeroDivisionError that would end the whole solve.

Dense output is by exact landing: with output points requested, steps are
clipped so that every output point is a step end (used for profiles only).
"""
import math

import numpy as np
from numba import njit

from .equations import CONTINUE, check, rhs
from .layout import N_STATS  # noqa: F401 (rk45's callers size its counts by it)
from .layout import STATS_ACCEPTED, STATS_FEV, STATS_REJECTED, STATS_STOP_CODE

# Dormand & Prince (1980) tableau.
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0,
                           49.0 / 176.0, -5103.0 / 18656.0)
# fifth-order weights (also row 7 of A: the FSAL stage is f(x + h, y_new))
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
# error weights: fifth- minus fourth-order solution, per stage
E1, E3, E4, E5, E6, E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0,
                          -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0)

SAFETY = 0.9  # step-size safety factor
FACTOR_MIN = 0.2  # the step shrinks by at most 5x after a rejection
FACTOR_MAX = 10.0  # and grows by at most 10x after an acceptance
ERROR_EXPONENT = -1.0 / 5.0  # 1/(order of the embedded estimate + 1)
MAX_STEPS = 20000  # accepted + rejected steps per integration

OK = 0
STOPPED = 1  # the problem's check stopped the integration (see equations)
TOO_MANY_STEPS = 2
STEP_UNDERFLOW = 3
NONFINITE_STEP = 4

# the stage rows as typed integers: a literal row would compile one right-hand
# side per stage (typed_booleans.py)
ROWS = tuple(np.int64(k) for k in range(7))


@njit(cache=True, inline="always")
def dp_step(problem, x, y, h, params, mat, k, tmp, y_new, err):
    """One Dormand-Prince step from (x, y) with k[0] = f(x, y).

    Fills y_new (fifth order), err (difference to the fourth-order solution)
    and k[6] = f(x + h, y_new) (first same as last: the next step's k[0]).
    k is a (7, n) stage array, tmp an n-vector of scratch (preallocated: the
    step allocates nothing).
    """
    n = y.shape[0]
    for i in range(n):
        tmp[i] = y[i] + h * A21 * k[0, i]
    rhs(problem, x + C2 * h, tmp, params, mat, k, ROWS[1])
    for i in range(n):
        tmp[i] = y[i] + h * (A31 * k[0, i] + A32 * k[1, i])
    rhs(problem, x + C3 * h, tmp, params, mat, k, ROWS[2])
    for i in range(n):
        tmp[i] = y[i] + h * (A41 * k[0, i] + A42 * k[1, i] + A43 * k[2, i])
    rhs(problem, x + C4 * h, tmp, params, mat, k, ROWS[3])
    for i in range(n):
        tmp[i] = y[i] + h * (A51 * k[0, i] + A52 * k[1, i] + A53 * k[2, i] + A54 * k[3, i])
    rhs(problem, x + C5 * h, tmp, params, mat, k, ROWS[4])
    for i in range(n):
        tmp[i] = y[i] + h * (A61 * k[0, i] + A62 * k[1, i] + A63 * k[2, i]
                             + A64 * k[3, i] + A65 * k[4, i])
    rhs(problem, x + h, tmp, params, mat, k, ROWS[5])
    for i in range(n):
        y_new[i] = y[i] + h * (B1 * k[0, i] + B3 * k[2, i] + B4 * k[3, i]
                               + B5 * k[4, i] + B6 * k[5, i])
    rhs(problem, x + h, y_new, params, mat, k, ROWS[6])
    for i in range(n):
        err[i] = h * (E1 * k[0, i] + E3 * k[2, i] + E4 * k[3, i] + E5 * k[4, i]
                      + E6 * k[5, i] + E7 * k[6, i])


@njit(cache=True, inline="always")
def error_norm(err, y, y_new, rtol, atol):
    """RMS of err / (atol + rtol max(|y|, |y_new|)), as scipy's RK45."""
    n = err.shape[0]
    acc = 0.0
    for i in range(n):
        scale = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
        r = err[i] / scale
        acc += r * r
    return math.sqrt(acc / n)


@njit(cache=True, inline="always")
def step_factor(norm, rejected_before):
    """Factor for the next step size; norm < 1 means the step is accepted."""
    if norm < 1.0:
        if norm == 0.0:
            factor = FACTOR_MAX
        else:
            factor = min(FACTOR_MAX, SAFETY * norm ** ERROR_EXPONENT)
        if rejected_before:
            factor = min(1.0, factor)
        return factor
    return max(FACTOR_MIN, SAFETY * norm ** ERROR_EXPONENT)


@njit(cache=True)
def _rms_scaled(v, scale):
    acc = 0.0
    for i in range(v.shape[0]):
        r = v[i] / scale[i]
        acc += r * r
    return math.sqrt(acc / v.shape[0])


@njit(cache=True, error_model="numpy")
def initial_step(problem, x0, y0, k, span, params, mat, rtol, atol, stats):
    """First step size, scipy's select_initial_step (Hairer, Norsett, Wanner II.4).

    k[0] holds f(x0, y0); k[1] is used as scratch.
    """
    n = y0.shape[0]
    f0 = k[0]
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol[i] + abs(y0[i]) * rtol
    d0 = _rms_scaled(y0, scale)
    d1 = _rms_scaled(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    y1 = np.empty(n)
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    rhs(problem, x0 + h0, y1, params, mat, k, ROWS[1])
    stats[STATS_FEV] += 1
    f1 = np.empty(n)
    for i in range(n):
        f1[i] = k[1, i] - f0[i]
    d2 = _rms_scaled(f1, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100.0 * h0, h1, span)


@njit(cache=True, error_model="numpy")
def integrate(problem, x0, x1, y, params, mat, rtol, atol, out_x, out_y, stats):
    """Integrate from x0 to x1 > x0; y holds the initial state and gets the final one.

    out_x: increasing output abscissae in (x0, x1] (may be empty); the state at
    each is written to the matching row of out_y. stats gets accepted and
    rejected steps, function evaluations and the problem's stop code.
    Returns a status code (OK, STOPPED, TOO_MANY_STEPS, STEP_UNDERFLOW,
    NONFINITE_STEP); never raises.
    """
    n = y.shape[0]
    k = np.empty((7, n))
    tmp = np.empty(n)
    y_new = np.empty(n)
    err = np.empty(n)
    rhs(problem, x0, y, params, mat, k, ROWS[0])
    stats[STATS_FEV] += 1
    h = initial_step(problem, x0, y, k, x1 - x0, params, mat, rtol, atol, stats)
    x = x0
    j_out = 0
    n_out = out_x.shape[0]
    rejected_before = False
    for _ in range(MAX_STEPS):
        min_step = 10.0 * abs(np.nextafter(x, np.inf) - x)
        if h < min_step:
            return STEP_UNDERFLOW
        target = x1
        if j_out < n_out and out_x[j_out] < x1:
            target = out_x[j_out]
        x_new = x + h
        if x_new >= target:
            x_new = target
        step = x_new - x
        dp_step(problem, x, y, step, params, mat, k, tmp, y_new, err)
        stats[STATS_FEV] += 6
        norm = error_norm(err, y, y_new, rtol, atol)
        if not math.isfinite(norm):
            stats[STATS_REJECTED] += 1
            h = step * FACTOR_MIN  # a stage left the domain: retreat
            rejected_before = True
            continue
        factor = step_factor(norm, rejected_before)
        if norm >= 1.0:
            stats[STATS_REJECTED] += 1
            h = step * factor
            rejected_before = True
            continue
        stats[STATS_ACCEPTED] += 1
        rejected_before = False
        h = step * factor
        x = x_new
        for i in range(n):
            y[i] = y_new[i]
            k[0, i] = k[6, i]
        while j_out < n_out and out_x[j_out] <= x:
            for i in range(n):  # (element by element: a row assignment compiles its
                out_y[j_out, i] = y[i]  # shape-mismatch message, string formatting and all)
            j_out += 1
        code = check(problem, x, y, params, mat)
        if code != CONTINUE:
            stats[STATS_STOP_CODE] = code
            return STOPPED
        if x >= x1:
            return OK
    return TOO_MANY_STEPS
