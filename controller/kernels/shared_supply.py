"""The shared supply's balance, compiled: fast enough to run beside a simulated module.

plant/shared_supply.py's SharedSupply integrates the manifold and every chamber in Python,
the membranes' volumes from scipy splines: about 1.2 s of CPU a simulated second for three
channels, too slow for a simulator that must answer in real time. This kernel integrates
the same equations (the same valve, ISO 6358 paths, laminar switch, substep rule) with each
chamber's volume from a table on a (pressure, height) grid, V and dV/dp bilinear in both
(dV/dp continuous, as the balance needs), dV/dh from the table's height steps.

par rows (one a chamber): supply C, b, exhaust C, b (C in m^3/(s Pa)), band Pa, dead m^3,
temperature K, polytropic index. path: source gauge Pa, C m^3/(s Pa), b, manifold m^3,
temperature K. tables: pgrid (np), hgrid (nh), vol[k, i, j] and dvdp[k, i, j] at
(pgrid[i], hgrid[j]).
"""
import math

import numpy as np
from numba import njit

# the gas and the standard's constants: the Python balance's own (numba takes them as
# compile-time constants)
from ..plant.pneumatics import LAMINAR_RATIO, P_ATM, R_AIR, RHO0, T0


@njit(cache=True)
def iso_flow(c, b, p_up, p_down, t_up):
    """Give the kg/s through an ISO 6358 path: pneumatics.iso6358_flow, compiled.

    The balance's equality to the Python one (tests/test_arrays.py) holds them to the same
    numbers.
    """
    if p_up <= p_down or p_up <= 0.0:
        return 0.0
    full = c * RHO0 * p_up * math.sqrt(T0 / t_up)
    r = p_down / p_up
    if r <= b:
        return full
    if r <= LAMINAR_RATIO:
        return full * math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)
    at = math.sqrt(1.0 - ((LAMINAR_RATIO - b) / (1.0 - b)) ** 2)
    return full * at * (1.0 - r) / (1.0 - LAMINAR_RATIO)


@njit(cache=True)
def _cell(x, grid):
    n = grid.shape[0]
    if x <= grid[0]:
        return 0, 0.0
    if x >= grid[n - 1]:
        return n - 2, 1.0
    step = (grid[n - 1] - grid[0]) / (n - 1)
    i = min(int((x - grid[0]) / step), n - 2)
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@njit(cache=True)
def volume(k, p, h, pgrid, hgrid, vol, dvdp):
    """(V, dV/dp, dV/dh) of chamber k's membrane at gauge p and height h, from its table."""
    i, a = _cell(max(p, 0.0), pgrid)
    j, b = _cell(h, hgrid)
    v00, v10 = vol[k, i, j], vol[k, i + 1, j]
    v01, v11 = vol[k, i, j + 1], vol[k, i + 1, j + 1]
    v = (1 - a) * ((1 - b) * v00 + b * v01) + a * ((1 - b) * v10 + b * v11)
    d = (1 - a) * ((1 - b) * dvdp[k, i, j] + b * dvdp[k, i, j + 1]) \
        + a * ((1 - b) * dvdp[k, i + 1, j] + b * dvdp[k, i + 1, j + 1])
    dh = hgrid[j + 1] - hgrid[j]
    dvdh = ((1 - a) * (v01 - v00) + a * (v11 - v10)) / dh if dh > 0.0 else 0.0
    return v, d, dvdh


@njit(cache=True)
def chamber_rate(k, p, p_set, pm, h, par, pgrid, hgrid, vol, dvdp):
    """(dp/dt, kg/s in from the manifold) of chamber k (the plate still)."""
    band = par[k, 4]
    u = max(min((p_set - p) / band, 1.0), -1.0)
    P = p + P_ATM
    q_in, q_out = 0.0, 0.0
    if u > 0.0:
        q_in = u * iso_flow(par[k, 0], par[k, 1], pm + P_ATM, P, par[k, 6])
    elif u < 0.0:
        q_out = -u * iso_flow(par[k, 2], par[k, 3], P, P_ATM, par[k, 6])
    v, d, _ = volume(k, p, h, pgrid, hgrid, vol, dvdp)
    n, T = par[k, 7], par[k, 6]
    dp = n * R_AIR * T * (q_in - q_out) / (par[k, 5] + v + n * P * d)
    return dp, q_in


@njit(cache=True)
def _rates(pm, ps, setpoints, heights, par, path, pgrid, hgrid, vol, dvdp, out):
    drawn = 0.0
    for k in range(ps.shape[0]):
        dp, q = chamber_rate(k, ps[k], setpoints[k], pm, heights[k], par, pgrid, hgrid, vol,
                             dvdp)
        out[k] = dp
        drawn += q
    src = iso_flow(path[1], path[2], path[0] + P_ATM, pm + P_ATM, path[4])
    return R_AIR * path[4] * (src - drawn) / path[3]


@njit(cache=True)
def advance(state, setpoints, dt, heights, par, path, pgrid, hgrid, vol, dvdp, per_tau):
    """Integrate dt s: state = [manifold gauge Pa, each chamber's]; returns the substeps.

    RK4 substeps of the smallest local time constant over ``per_tau`` (each chamber's and
    the manifold's), at most 1/per_tau of the narrowest band a substep on a saturated valve.
    """
    n = state.shape[0] - 1
    ps = np.empty(n)
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    tmp = np.empty(n)
    band = par[0, 4]
    for k in range(n):
        band = min(band, par[k, 4])
    t, steps = 0.0, 0
    while t < dt:
        pm = state[0]
        for k in range(n):
            ps[k] = state[k + 1]
        a1 = _rates(pm, ps, setpoints, heights, par, path, pgrid, hgrid, vol, dvdp, k1)
        tau = math.inf
        for k in range(n):  # each chamber's response to its valve here
            d = max(1.0, 1e-4 * abs(ps[k]) + 1.0)
            r1, _ = chamber_rate(k, ps[k] + d, setpoints[k], pm, heights[k], par, pgrid, hgrid,
                                 vol, dvdp)
            slope = abs(r1 - k1[k]) / d
            if slope > 0.0:
                tau = min(tau, 1.0 / slope)
        d = max(1.0, 1e-4 * abs(pm))
        q0 = iso_flow(path[1], path[2], path[0] + P_ATM, pm + P_ATM, path[4])
        q1 = iso_flow(path[1], path[2], path[0] + P_ATM, pm + d + P_ATM, path[4])
        slope = abs(q1 - q0) / d * R_AIR * path[4] / path[3]
        if slope > 0.0:
            tau = min(tau, 1.0 / slope)
        h = dt - t
        if math.isfinite(tau):
            h = min(h, tau / per_tau)
        fastest = 0.0
        for k in range(n):
            fastest = max(fastest, abs(k1[k]))
        if fastest > 0.0:
            h = min(h, band / (per_tau * fastest))
        for k in range(n):
            tmp[k] = ps[k] + 0.5 * h * k1[k]
        a2 = _rates(pm + 0.5 * h * a1, tmp, setpoints, heights, par, path, pgrid, hgrid, vol,
                    dvdp, k2)
        for k in range(n):
            tmp[k] = ps[k] + 0.5 * h * k2[k]
        a3 = _rates(pm + 0.5 * h * a2, tmp, setpoints, heights, par, path, pgrid, hgrid, vol,
                    dvdp, k3)
        for k in range(n):
            tmp[k] = ps[k] + h * k3[k]
        a4 = _rates(pm + h * a3, tmp, setpoints, heights, par, path, pgrid, hgrid, vol, dvdp,
                    k4)
        state[0] = pm + h * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0
        for k in range(n):
            state[k + 1] = ps[k] + h * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]) / 6.0
        t += h
        steps += 1
    return steps
