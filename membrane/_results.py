"""What a compiled solve hands back, as named fields.

The kernels fill flat float arrays (numba's cheapest container); this is the
only module that knows their layout on the Python side.
"""
from typing import NamedTuple

import numpy as np

from .kernels import shooting


class Shot(NamedTuple):
    """The root's shot (non-dimensional: lengths / r0, P = p r0 / (2 h C1))."""

    residual: float  # rho(1) - 1
    height: float
    volume: float
    pressure: float
    delta: float  # l0 - 1
    rho_g: float  # deformed contact radius
    omr: float  # 1 - rho_g, exact
    x_g: float  # reference contact radius
    peak_pressure: float  # limit-point scan: the largest P met on the path
    n_roots: int  # limit-point scan: equilibria seen at this pressure
    first_max: float  # limit-point scan: the path's first local maximum of P (-1: none)
    inner: float  # the root's inner search variable (warm starts)
    shot_status: int


def buffers():
    """Fresh (stats, res) arrays for one compiled solve."""
    return np.zeros(shooting.N_SOLVE_STATS), np.zeros(shooting.N_RESULT)


def read_shot(res):
    v = res.tolist()  # (one conversion to Python floats: this runs on every solve)
    return Shot(
        residual=v[shooting.R_RESIDUAL], height=v[shooting.R_HEIGHT], volume=v[shooting.R_VOLUME],
        pressure=v[shooting.R_P], delta=v[shooting.R_DELTA], rho_g=v[shooting.R_RHOG], omr=v[shooting.R_OMR],
        x_g=v[shooting.R_XG], peak_pressure=v[shooting.R_PEAK_P], n_roots=int(v[shooting.R_N_ROOTS]),
        first_max=v[shooting.R_FIRST_MAX], inner=v[shooting.R_INNER], shot_status=int(v[shooting.R_SHOT_STATUS]))


def stats_counts(stats):
    """Return (iterations, integrations, rk_steps, rk_rejected) as ints.

    Without the named tuple (every solve reads them).
    """
    v = stats.tolist()
    return (int(v[shooting.ST_ITERATIONS]), int(v[shooting.ST_INTEGRATIONS]), int(v[shooting.ST_RK_ACCEPTED]),
            int(v[shooting.ST_RK_REJECTED]))
