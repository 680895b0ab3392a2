"""Compiled bicubic Hermite evaluation on a uniform grid.

The force coordinate is F itself (a uniform force axis) or u = sqrt(F /
F_max) (the quadratic graded axis, uniform in u): the caller maps F to it.

coeff[j, i, m, n] holds, for the cell [F_j, F_j+1] x [h_i, h_i+1], the
coefficients of p = sum_mn c_mn a^m b^n with a, b in [0, 1] the local
coordinates along force and height. grid = (F0, dF, nF, h0, dh, nh).

The first force cell, when the grid starts at F = 0, is different: there
p(h, F) - p(h, 0) grows like F log(1/F) (the logarithmic point-load response
of a membrane: a small contact disc carries F), whose slope is unbounded at
F = 0, and no cubic in F follows it. With x = F / F1 the cell uses

    p = P0(h) + A(h) (-x ln x) + B(h) x,   B = P1 - P0,  A = B - F1 dp/dF(F1),

which matches the node values at both edges and dp/dF at F1, so the surface
stays C1 across F1. first[i, k, n] holds the cubic-in-h coefficients of P0,
A and B (k = 0, 1, 2) for height cell i.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _cell(x, x0, dx, n):
    t = (x - x0) / dx
    k = int(t)
    if k > n - 2:
        k = n - 2
    if k < 0:
        k = 0
    return k, t - k


@njit(cache=True, inline="always")
def _patch(c, j, i, a, b):
    r0 = c[j, i, 0, 0] + b * (c[j, i, 0, 1] + b * (c[j, i, 0, 2] + b * c[j, i, 0, 3]))
    r1 = c[j, i, 1, 0] + b * (c[j, i, 1, 1] + b * (c[j, i, 1, 2] + b * c[j, i, 1, 3]))
    r2 = c[j, i, 2, 0] + b * (c[j, i, 2, 1] + b * (c[j, i, 2, 2] + b * c[j, i, 2, 3]))
    r3 = c[j, i, 3, 0] + b * (c[j, i, 3, 1] + b * (c[j, i, 3, 2] + b * c[j, i, 3, 3]))
    return r0 + a * (r1 + a * (r2 + a * r3))


@njit(cache=True, inline="always")
def _first_cell(first, i, a, b, mode):
    p0 = first[i, 0, 0] + b * (first[i, 0, 1] + b * (first[i, 0, 2] + b * first[i, 0, 3]))
    amp = first[i, 1, 0] + b * (first[i, 1, 1] + b * (first[i, 1, 2] + b * first[i, 1, 3]))
    rise = first[i, 2, 0] + b * (first[i, 2, 1] + b * (first[i, 2, 2] + b * first[i, 2, 3]))
    x = a if mode == 1.0 else a * a  # F / F1: the axis is F, or u = sqrt(F / F_max)
    xlogx = x * math.log(x) if x > 0.0 else 0.0
    return p0 - amp * xlogx + rise * x


@njit(cache=True, inline="always")
def _value(coeff, first, grid, h, f):
    j, a = _cell(f, grid[0], grid[1], int(grid[2]))
    i, b = _cell(h, grid[3], grid[4], int(grid[5]))
    if j == 0 and grid[6] != 0.0:
        return _first_cell(first, i, a, b, grid[6])
    return _patch(coeff, j, i, a, b)


@njit(cache=True)
def evaluate(coeff, first, grid, h, f):
    """p0 at one (height, force), both inside the grid (checked by the caller)."""
    return _value(coeff, first, grid, h, f)


@njit(cache=True)
def evaluate_many(coeff, first, grid, hs, fs, out):
    """Evaluate the interpolant at the points (hs, fs) into ``out``.

    (One loop, not numba's prange: its parallel compile cost more CPU than the queries any
    command makes; docs/accuracy-and-speed.md has the figures.)
    """
    for k in range(hs.shape[0]):
        out[k] = _value(coeff, first, grid, hs[k], fs[k])


@njit(cache=True, inline="always")
def _axis_of(f, f_max, graded):
    return math.sqrt(f / f_max) if graded else f


@njit(cache=True, inline="always")
def _p_along(coeff, first, grid, fixed, v, along_force, f_max, graded):
    """p0 at F = v with h = fixed (along_force), or at h = v with the force coordinate fixed."""
    if along_force:
        return _value(coeff, first, grid, fixed, _axis_of(v, f_max, graded))
    return _value(coeff, first, grid, v, fixed)


@njit(cache=True)
def _inverse(coeff, first, grid, fixed, p, lo, hi, along_force, f_max, graded):
    """Give the v in [lo, hi] at which p0 = p along one axis (p0 rises along either).

    The ends where p lies beyond them; else 48 halvings at most, stopping at 1e-10 of v:
    model_check.ModelCheck's bisection, compiled.
    """
    if p <= _p_along(coeff, first, grid, fixed, lo, along_force, f_max, graded):
        return lo
    if p >= _p_along(coeff, first, grid, fixed, hi, along_force, f_max, graded):
        return hi
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        if _p_along(coeff, first, grid, fixed, mid, along_force, f_max, graded) - p < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-10 * max(abs(hi), 1e-12):
            break
    return 0.5 * (lo + hi)


@njit(cache=True)
def force_at(coeff, first, grid, h, p, f_lo, f_hi, f_max, graded):
    """Give the force (N) at which p0(h, F) = p, by bisection in F (p0 rises with F).

    The table's end forces where p lies beyond them.
    """
    return _inverse(coeff, first, grid, h, p, f_lo, f_hi, True, f_max, graded)


@njit(cache=True)
def height_at(coeff, first, grid, x, p, h_lo, h_hi):
    """Give the height (m) at which p0(h, F) = p at force coordinate x (p0 rises with h)."""
    return _inverse(coeff, first, grid, x, p, h_lo, h_hi, False, 1.0, False)


# evaluate_channels' answer per channel
CH_OK, CH_HEIGHT_OUT, CH_FORCE_OUT, CH_NAN, CH_CLAMPED = 0, 1, 2, 3, 4


@njit(cache=True)
def evaluate_channels(coeffs, firsts, grids, bounds, hs, fs, clamp, out, status):
    """Every channel's p0 at its own (height, force), each from its own table.

    coeffs[k], firsts[k], grids[k]: channel k's interpolant (padded to the largest grid);
    bounds[k] = (h_lo, h_hi, f_lo, f_hi, F_max, graded). A query outside its table is
    clamped (status CH_CLAMPED) with ``clamp``, else left NaN with CH_HEIGHT_OUT or
    CH_FORCE_OUT; a NaN query CH_NAN. status[k] CH_OK otherwise.
    """
    for k in range(hs.shape[0]):
        h, f = hs[k], fs[k]
        b = bounds[k]
        status[k] = CH_OK
        if math.isnan(h) or math.isnan(f):
            status[k] = CH_NAN
            out[k] = math.nan
            continue
        inside = b[0] <= h <= b[1] and b[2] <= f <= b[3]
        if not inside:
            if not clamp:
                status[k] = CH_HEIGHT_OUT if not b[0] <= h <= b[1] else CH_FORCE_OUT
                out[k] = math.nan
                continue
            status[k] = CH_CLAMPED
            h = min(max(h, b[0]), b[1])
            f = min(max(f, b[2]), b[3])
        x = math.sqrt(f / b[4]) if b[5] == 1.0 else f
        out[k] = _value(coeffs[k], firsts[k], grids[k], h, x)


# Hermite basis: [f(0), f(1), f'(0), f'(1)] -> power coefficients
_A = np.array([[1.0, 0.0, 0.0, 0.0],
               [0.0, 0.0, 1.0, 0.0],
               [-3.0, 3.0, -2.0, -1.0],
               [2.0, -2.0, 1.0, 1.0]])


def pchip_slopes(y, dx):
    """Fritsch-Carlson monotone slopes along the last axis (scipy's pchip rule on a uniform grid).

    Harmonic mean of neighbouring secants where they agree in sign, zero at extrema,
    shape-preserving one-sided ends.
    """
    delta = np.diff(y, axis=-1) / dx
    d = np.zeros_like(y)
    same = (delta[..., :-1] * delta[..., 1:]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = 2.0 / (1.0 / delta[..., :-1] + 1.0 / delta[..., 1:])
    d[..., 1:-1] = np.where(same, hm, 0.0)
    for end, (d0, d1) in ((0, (delta[..., 0], delta[..., 1])), (-1, (delta[..., -1], delta[..., -2]))):
        s = (3.0 * d0 - d1) / 2.0  # three-point one-sided estimate
        s = np.where(np.sign(s) != np.sign(d0), 0.0, s)
        s = np.where((np.sign(d0) != np.sign(d1)) & (np.abs(s) > np.abs(3.0 * d0)), 3.0 * d0, s)
        d[..., end] = s
    return d


def central_slopes(y, dx, axis):
    """Second-order finite-difference derivative along axis (one-sided ends)."""
    return np.gradient(y, dx, axis=axis, edge_order=2)


def _hermite_rows(v, dv, dh):
    """Power coefficients in b of the cubic Hermite through v[i].

    V[i+1] with slopes dv (per unit height), for every height cell: shape (n - 1, 4).
    """
    data = np.stack([v[:-1], v[1:], dv[:-1] * dh, dv[1:] * dh], axis=-1)
    return data @ _A.T


def first_cell_coefficients(p, dF, dh, graded=False):
    """first[i, k] (k = P0, A, B; 4 coefficients in b each) for the F log F cell.

    graded: the force axis is u = sqrt(F / F_max), dF its step; then F1 dp/dF at the cell's end
    is du dp/du / 2 (dF/du = 2 F / u there).
    """
    p_h, p_f, p_fh = _slopes(p, dF, dh)
    end = 0.5 if graded else 1.0
    rise = p[1] - p[0]
    amp = rise - end * dF * p_f[1]
    rise_h = p_h[1] - p_h[0]
    amp_h = rise_h - end * dF * p_fh[1]
    return np.ascontiguousarray(np.stack([_hermite_rows(p[0], p_h[0], dh),
                                          _hermite_rows(amp, amp_h, dh),
                                          _hermite_rows(rise, rise_h, dh)], axis=1))


def _slopes(p, dF, dh):
    p_h = pchip_slopes(p, dh)  # along height: monotone where p is
    # along force too: p rises with F, and near F = 0 it rises like F log F
    # (a membrane's point-load response); shape-preserving slopes follow that
    # steep start without the overshoot of a one-sided difference
    p_f = pchip_slopes(p.T, dF).T
    p_fh = central_slopes(p_h, dF, axis=0)
    return p_h, p_f, p_fh


def bicubic_coefficients(p, dF, dh):
    """coeff[j, i] (4 x 4) for node values p[j, i] (force j, height i)."""
    p_h, p_f, p_fh = _slopes(p, dF, dh)
    nf, nh = p.shape
    # corner data, scaled to the unit cell
    F = np.empty((nf - 1, nh - 1, 4, 4))
    F[:, :, 0, 0] = p[:-1, :-1]
    F[:, :, 0, 1] = p[:-1, 1:]
    F[:, :, 1, 0] = p[1:, :-1]
    F[:, :, 1, 1] = p[1:, 1:]
    F[:, :, 0, 2] = p_h[:-1, :-1] * dh
    F[:, :, 0, 3] = p_h[:-1, 1:] * dh
    F[:, :, 1, 2] = p_h[1:, :-1] * dh
    F[:, :, 1, 3] = p_h[1:, 1:] * dh
    F[:, :, 2, 0] = p_f[:-1, :-1] * dF
    F[:, :, 2, 1] = p_f[:-1, 1:] * dF
    F[:, :, 3, 0] = p_f[1:, :-1] * dF
    F[:, :, 3, 1] = p_f[1:, 1:] * dF
    F[:, :, 2, 2] = p_fh[:-1, :-1] * dF * dh
    F[:, :, 2, 3] = p_fh[:-1, 1:] * dF * dh
    F[:, :, 3, 2] = p_fh[1:, :-1] * dF * dh
    F[:, :, 3, 3] = p_fh[1:, 1:] * dF * dh
    return np.ascontiguousarray(np.einsum("mk,jikl,nl->jimn", _A, F, _A, optimize=True))
