"""Where a heavy load's equilibrium path holds more than one state.

Past the turning load (Membrane.heavy_load) the pressure along the path
under a load f, followed along the contact radius, rises to a top, falls to
a valley and rises again (the stiffened branch): a pressure between the two
holds three equilibria. The windows are scanned once per material and
contact law on loads a factor 2^(1/4) apart, and tell load control which
search a state needs:

- a pressure clear of the windows at the nearest scanned loads below and
  above its load has one equilibrium: the fast search finds it;
- otherwise, the stretch at the top of the hump (interpolated between the
  two loads) lies above the smallest-stretch root whenever the pressure is
  not right at the top: load control marches down from it
  (kernels.shooting.solve_load_below), and follows the whole path only where that
  fails.
"""
import math
from dataclasses import dataclass

import numpy as np

from .kernels import shooting
from ._results import buffers

WINDOW_LOADS = 2.0 ** (np.arange(-8, 49) / 4.0)  # 0.25 to 4096, a factor 2^(1/4) apart
# relative widening of a window's lower end: it comes from 48 path samples,
# whose valley misses the true one by well under this (tests/test_laws.py
# checks the fast answer against the path's just outside the windows)
WINDOW_MARGIN = 0.05
# relative widening of a window's top: refined by a golden search along the
# path, and interpolated geometrically between neighbouring loads, it misses
# the top found at the load between by at most 0.14 % (measured for a Yeoh
# fit and Gent jm = 40 and 17.7, loads 0.9 to 50)
TOP_MARGIN = 0.01
WINDOW_TOP_FACTOR = 2.0  # path samples stop above this times the bracketing windows' top
WINDOW_SCAN_TOP = 4.0  # the window scan's samples stop above P = 4 f
# a hump narrower than the samples shows as a slope that drops to below
# this fraction of the one before and rises again: searched for a top
HUMP_SLOPE_DROP = 0.5
# the top's stretch is used only this far (in log(l0 - 1)) below the valley's
# at both neighbouring loads (measured gaps: 0.4 to 2 for a Yeoh fit)
VALLEY_CLEARANCE = 0.1


@dataclass(frozen=True)
class Windows:
    """Per scanned load.

    The window of P / f (NaN where the path holds one state), the stretch variable u = log(l0 -
    1) at its top and at its valley.
    """

    loads: np.ndarray
    lows: np.ndarray
    highs: np.ndarray
    u_tops: np.ndarray
    u_valleys: np.ndarray

    def single_root(self, P: float, f: float):
        """Return True if pressure ``P`` under load ``f`` lies clear of the windows.

        Return True if pressure P under the heavy load f lies clear of the union of the
        windows at the nearest scanned loads below and above f that show one (the windows
        fall steadily with the load). False where unsure: past the last window, or before
        the first with P above it.
        """
        loads, lows, highs = self.loads, self.lows, self.highs
        i = int(np.searchsorted(loads, f))
        if i == 0 or i >= loads.size:
            return False
        above = [j for j in range(i, loads.size) if not math.isnan(lows[j])]
        below = [j for j in range(i - 1, -1, -1) if not math.isnan(lows[j])]
        if not above:
            return False  # past the loads with a window (or it left the samples): unsure
        q = P / f
        ja = above[0]
        if ja > i + 1:
            return False  # no window for several loads above: unsure
        if not below:  # the path starts to turn below the first window
            return q < lows[ja] * (1.0 - WINDOW_MARGIN)
        jb = below[0]
        lo = min(lows[jb], lows[ja]) * (1.0 - WINDOW_MARGIN)
        if jb == i - 1 and ja == i:  # the tops, refined, interpolate well
            hi = math.exp(self._interpolate(np.log(highs), f)) * (1.0 + TOP_MARGIN)
        else:
            hi = max(highs[jb], highs[ja]) * (1.0 + TOP_MARGIN)
        return q < lo or q > hi

    def hump_top(self, f: float):
        """Give the stretch variable at the top of the hump under load ``f``, or None.

        U at the top of the hump under load f, interpolated in log f between the scanned
        loads either side, or None where either has no window or the top comes within
        VALLEY_CLEARANCE of a valley.
        """
        i = int(np.searchsorted(self.loads, f))
        if i == 0 or i >= self.loads.size:
            return None
        a, b = i - 1, i
        if math.isnan(self.u_tops[a]) or math.isnan(self.u_tops[b]):
            return None
        u = self._interpolate(self.u_tops, f)
        if u > min(self.u_valleys[a], self.u_valleys[b]) - VALLEY_CLEARANCE:
            return None
        return u

    def valley(self, f: float):
        """U at the valley under load f, interpolated as hump_top's."""
        return self._interpolate(self.u_valleys, f)

    def _interpolate(self, col, f):
        i = int(np.searchsorted(self.loads, f))
        a, b = i - 1, i
        w = math.log(f / self.loads[a]) / math.log(self.loads[b] / self.loads[a])
        return (1.0 - w) * col[a] + w * col[b]

    def top(self, f: float):
        """P above which the path samples under load f may stop.

        WINDOW_TOP_FACTOR times the top of the nearest windows below and above f (inf where
        unsure).
        """
        i = int(np.searchsorted(self.loads, f))
        finite = ~np.isnan(self.highs)
        if i == 0 or i >= self.loads.size or not finite[i:].any() or not finite[:i].any():
            return math.inf
        return WINDOW_TOP_FACTOR * f * float(np.nanmax(self.highs[max(i - 3, 0):i + 2]))


def _hump(q):
    """Give the index of the flattest dip of the sampled slope, or -1.

    Index k of the flattest dip of the sampled slope (q[k + 1] - q[k] below HUMP_SLOPE_DROP of
    the slope before and no more than the one after), or -1: a top narrower than the samples
    may sit there.
    """
    s = np.diff(q)
    best, k_best = HUMP_SLOPE_DROP, -1
    for k in range(1, s.size - 1):
        if s[k - 1] > 0.0 and s[k] <= s[k + 1] and s[k] / s[k - 1] < best:
            best, k_best = s[k] / s[k - 1], k
    return k_best


def path_window(f: float, mat, contact, rtol: float, stats, res):
    """(low, high, u_top, u_valley) of the window under load f.

    All NaN if the path holds one state there (as far as its samples and one search at the
    flattest dip of their slope show).
    """
    none = (math.nan,) * 4
    vs, ps, us = shooting.sample_path(f, mat, contact, rtol, stats, res, WINDOW_SCAN_TOP * f)
    idx = np.flatnonzero(np.isfinite(ps))
    q = ps[idx] / f
    if q.size < 4:
        return none
    falls = np.flatnonzero(np.diff(q) < 0.0)
    if falls.size:
        j = falls[0] + int(np.argmin(q[falls[0]:]))  # the valley's sample
        k = int(np.argmax(q[:j + 1]))  # the top's
        if k == 0 or j + 1 >= q.size:
            return none
        a, b, c = idx[k - 1], idx[k + 1], idx[j + 1]
    else:
        k = _hump(q)
        if k < 0:
            return none
        a, b = idx[k - 1], idx[min(k + 2, q.size - 1)]
        c = b
    v_top, p_top = shooting.golden_path_extreme(f, vs[a], vs[b], us[a], 1.0, mat, contact, rtol,
                                         stats, res)
    u_top = math.log(res[shooting.R_DELTA])
    p_val = shooting.golden_path_extreme(f, v_top, vs[c], u_top, -1.0, mat, contact, rtol, stats,
                                  res)[1]
    u_valley = math.log(res[shooting.R_DELTA])
    if not (math.isfinite(p_top) and math.isfinite(p_val) and p_val < p_top):
        return none
    return p_val / f, p_top / f, u_top, u_valley


def multi_root_windows(mat, contact, heavy, rtol: float):
    """Return the windows of three equilibria over the heavy loads.

    Return the Windows of loads from just below the heavy threshold up (NaN where the samples
    show none: below the turning load, or past the loads where the window stays inside the
    samples). Samples stop above P = WINDOW_SCAN_TOP f: every window measured lies below 1.8 f,
    and the samples towards a contact spot, far above, cost a hundred times the others. About
    0.5 to 1.5 s per material and contact law, once.
    """
    loads = WINDOW_LOADS[WINDOW_LOADS >= heavy / math.sqrt(2.0)]
    cols = np.full((4, loads.size), math.nan)
    stats, res = buffers()
    for i, f in enumerate(loads):
        try:
            cols[:, i] = path_window(f, mat, contact, rtol, stats, res)
        except ArithmeticError:
            continue
    return Windows(loads, *cols)
