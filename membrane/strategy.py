"""How a solve is attempted.

What a membrane's paths are like, found once per material and contact law (a limit point on the
free path, the first turning load of a heavy one, the windows of three equilibria), and a compiled
solve tried warm, then cold.
"""
from __future__ import annotations

import math
from typing import TypeGuard

import numpy as np

from ._results import buffers
from .equilibrium import Equilibrium
from .errors import InvalidInputError
from .kernels import shooting
from .kernels import status
from .multi_root_windows import multi_root_windows

_HEAVY: dict = {}  # (material, contact) parameters -> heavy_load()
_TURNS: dict = {}  # (material, contact) parameters -> free_path_facts()
FREE_PATH_RTOL = 1e-7  # the free path's scan: it decides a limit point and starts, never an answer
HEAVY_LOADS = 2.0 ** np.arange(-2, 13)  # non-dimensional loads scanned: 0.25 to 4096
HEAVY_MARGIN = 0.9  # the fast search only below 0.9 of the first turning load
HEAVY_RTOL = 1e-7  # the scan's tolerance: it decides where the path turns, not an answer


def free_path_facts(mat, contact, guess):
    """Return (turns, shift) from the free-inflation path sampled once.

    Whether it has a limit point, and where it rises, the nodes (log P, u - u_guess) by which
    the cold-start guess (fitted to Ecoflex's Mooney-Rivlin path) misses this law's stretch.
    Gent and Yeoh fits stiffen or soften away from it by up to 1.4 in u = log(l0 - 1), three
    bracket steps, at 8 kPa.
    """
    stats, res = buffers()
    us, ps = shooting.free_path(mat, contact, FREE_PATH_RTOL, stats, res)
    ok = np.isfinite(ps)
    us, ps = us[ok], ps[ok]
    falls = np.flatnonzero(np.diff(ps) < 0.0)
    if falls.size:
        return True, None
    if ps.size < 2:
        return False, None
    log_p = np.log(ps)
    shift = np.array([u - math.log(shooting.stretch_guess(p, 1.0, guess)) for u, p in zip(us, ps)])
    return False, (log_p, shift)


def first_turning_load(mat, contact):
    """Return the smallest load whose path is not monotone, times HEAVY_MARGIN.

    Return the smallest load (to about 2 %) whose path of pressure against the contact radius
    is not monotone, times HEAVY_MARGIN; inf if none is up to 4096 (far beyond where a sheet is
    lifted at any physical pressure).
    """
    stats, res = buffers()

    def monotone(f: float):
        try:
            return shooting.path_is_monotone(f, mat, contact, HEAVY_RTOL, stats, res)
        except ArithmeticError:
            return False
    prev = None
    for f in HEAVY_LOADS:
        if not monotone(f):
            if prev is None:
                return 0.0
            lo, hi = prev, f
            for _ in range(6):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if monotone(mid) else (lo, mid)
            return HEAVY_MARGIN * lo
        prev = f
    return math.inf


_WINDOWS: dict = {}  # (material, contact) parameters -> multi_root_windows()


def attempt(cold, warm=None):
    """Run a compiled solve.

    From the guess if there is one, and cold if there is none or the warm start fails. A guess
    may only ever speed a solve up, never change its outcome or break it: a guess from far away
    (another load, another membrane) can start a search where a shot degenerates (a division by
    zero in numba is an exception, not an inf). Both attempts count in the statistics. Returns
    (status, stats, res).
    """
    stats, res = buffers()
    if warm is not None:
        try:
            code = warm(stats, res)
        except ArithmeticError:
            code = status.INTEGRATION_FAILED
        if code in (status.OK, status.NO_CONTACT):
            return code, stats, res
        res[:] = 0.0
    try:
        code = cold(stats, res)
    except ArithmeticError:  # a degenerate shot even from the cold start
        code = status.INTEGRATION_FAILED
    return code, stats, res


def in_turn(*calls):
    """One compiled solve made of several, tried in turn (None: left out).

    The first that ends OK (or NO_CONTACT) is the answer; each starts from a cleared result
    and all count in the same statistics; if none does, the last one's status. For
    :func:`attempt`: a fast route first, the general one after it.
    """
    def run(stats, res):
        code = status.NOT_CONVERGED
        for call in calls:
            if call is None:
                continue
            res[:] = 0.0
            try:
                code = call(stats, res)
            except ArithmeticError:
                code = status.INTEGRATION_FAILED
            if code in (status.OK, status.NO_CONTACT):
                return code
        return code
    return run


def is_warm(guess: object) -> TypeGuard[Equilibrium]:
    """Whether ``guess`` is a lifted Equilibrium to start from (None: no; else refused)."""
    if guess is None:
        return False
    if not isinstance(guess, Equilibrium):
        raise InvalidInputError(f"guess = {guess!r}: must be an Equilibrium")
    return guess.lifted and guess.stretch0 > 1.0


def path_facts(mat, contact, guess):
    """free_path_facts(), once per material and contact law."""
    key = (tuple(mat), tuple(contact))
    if key not in _TURNS:
        _TURNS[key] = free_path_facts(mat, contact, guess)
    return _TURNS[key]


def turning_load(mat, contact, shipped=None):
    """Give first_turning_load(), once per material and contact law.

    first_turning_load(), once per material and contact law (``shipped``: the figure the
    package ships for this membrane, used as it is).
    """
    key = (tuple(mat), tuple(contact))
    if key not in _HEAVY:
        _HEAVY[key] = first_turning_load(mat, contact) if shipped is None else shipped
    return _HEAVY[key]


def windows(mat, contact, heavy_load):
    """multi_root_windows() past ``heavy_load``, once per material and contact law."""
    key = (tuple(mat), tuple(contact))
    if key not in _WINDOWS:
        _WINDOWS[key] = multi_root_windows(mat, contact, heavy_load, HEAVY_RTOL)
    return _WINDOWS[key]
