"""What a compiled solve hands back, as named fields.

The kernels fill flat float arrays (numba's cheapest container); this is the
only module that knows their layout on the Python side.
"""
from typing import NamedTuple

import numpy as np

from . import _shooting as K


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


class SolveStats(NamedTuple):
    iterations: int
    integrations: int
    rk_steps: int
    rk_rejected: int


def buffers():
    """Fresh (stats, res) arrays for one compiled solve."""
    return np.zeros(K.N_SOLVE_STATS), np.zeros(K.N_RESULT)


def read_shot(res):
    return Shot(
        residual=float(res[K.R_RESIDUAL]), height=float(res[K.R_HEIGHT]),
        volume=float(res[K.R_VOLUME]), pressure=float(res[K.R_P]),
        delta=float(res[K.R_DELTA]), rho_g=float(res[K.R_RHOG]), omr=float(res[K.R_OMR]),
        x_g=float(res[K.R_XG]), peak_pressure=float(res[K.R_PEAK_P]),
        n_roots=int(res[K.R_N_ROOTS]), first_max=float(res[K.R_FIRST_MAX]), inner=float(res[K.R_INNER]),
        shot_status=int(res[K.R_SHOT_STATUS]))


def read_stats(stats):
    return SolveStats(iterations=int(stats[K.ST_ITERATIONS]),
                      integrations=int(stats[K.ST_INTEGRATIONS]),
                      rk_steps=int(stats[K.ST_RK_ACCEPTED]),
                      rk_rejected=int(stats[K.ST_RK_REJECTED]))
