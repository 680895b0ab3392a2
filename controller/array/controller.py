"""The array controller: every channel's pressure in one compiled call.

Each channel has its own table (its own membrane), so its own interpolant
(control/interpolant.py); an array's tick asks all of them at once. The
channels' coefficients are stacked, each padded to the largest grid, and one
compiled loop over the channels (kernels/interpolant.py,
``evaluate_channels``) checks every query against its own table's range and
evaluates it: the cost of one Python call, not of one a channel
(``benchmarks/arrays.py`` measures it for 8 channels against one).
"""
from __future__ import annotations

import logging
import math

import numpy as np

from ..control.interpolant import ForceController
from ..errors import InvalidSetting, OutOfTableError
from ..kernels import interpolant as kernel

log = logging.getLogger("controller")
# the kernel's answer per channel (kernels/interpolant.py's CH_*)
_WHAT = {kernel.CH_HEIGHT_OUT: ("height", "m", 0), kernel.CH_FORCE_OUT: ("force", "N", 1),
         kernel.CH_NAN: ("query", "", 0)}


class ArrayController:
    """Pressures for several membranes at once, each from its own table.

    Parameters
    ----------
    controllers : sequence of ForceController
        One per channel, each over its channel's table (mid-surface heights).
    names : sequence of str
        The channels' names, for messages.
    clamp : bool
        Clamp a query outside its table to the edge (counted per channel, logged) instead
        of raising OutOfTableError.
    """

    def __init__(self, controllers, names, clamp: bool = False) -> None:
        controllers, names = list(controllers), [str(n) for n in names]
        if not controllers or len(controllers) != len(names):
            raise InvalidSetting(f"an array controller needs one table a channel: "
                                 f"{len(controllers)} tables for {len(names)} channels")
        for c, name in zip(controllers, names):
            if not isinstance(c, ForceController) or c.height != "mid-surface":
                raise InvalidSetting(f"channel {name!r}: a ForceController over mid-surface "
                                     "heights")
        self.controllers, self.names = controllers, tuple(names)
        self.clamp = bool(clamp)
        n = len(controllers)
        nj = max(c._coeff.shape[0] for c in controllers)
        ni = max(c._coeff.shape[1] for c in controllers)
        self._coeff = np.zeros((n, nj, ni, 4, 4))
        self._first = np.zeros((n, ni) + controllers[0]._first.shape[1:])
        self._grid = np.zeros((n, 7))
        # per channel: h_lo, h_hi, f_lo, f_hi, F_max, graded (1.0) or not
        self._bounds = np.zeros((n, 6))
        for k, c in enumerate(controllers):
            a, b = c._coeff.shape[:2]
            self._coeff[k, :a, :b] = c._coeff
            self._first[k, :c._first.shape[0]] = c._first
            self._grid[k] = c._grid
            self._bounds[k] = (*c.h_range, *c.f_range, c._f_max,
                               1.0 if c.grading == "quadratic" else 0.0)
        self.clamped = np.zeros(n, np.int64)
        self._status = np.zeros(n, np.int64)

    @property
    def h_ranges(self) -> list:
        """Each channel's table heights, (low, high) in m."""
        return [c.h_range for c in self.controllers]

    @property
    def f_ranges(self) -> list:
        """Each channel's table forces, (low, high) in N."""
        return [c.f_range for c in self.controllers]

    def pressures(self, heights, forces) -> np.ndarray:
        """Return every channel's pressure (Pa) for its height (m) and force (N).

        Parameters
        ----------
        heights, forces : array_like
            One a channel, in the channels' order.

        Raises
        ------
        OutOfTableError
            A channel's query outside its table (unless clamp), naming the channel.
        """
        hs = np.ascontiguousarray(heights, dtype=float)
        fs = np.ascontiguousarray(forces, dtype=float)
        n = len(self.names)
        if hs.shape != (n,) or fs.shape != (n,):
            raise InvalidSetting(f"pressures: one height and one force a channel ({n}), not "
                                 f"{hs.shape} and {fs.shape}")
        out = np.empty(n)
        kernel.evaluate_channels(self._coeff, self._first, self._grid, self._bounds, hs, fs,
                                 self.clamp, out, self._status)
        if self._status.any():
            self._report(hs, fs)
        return out

    def _report(self, hs, fs):
        for k in np.flatnonzero(self._status):
            code = int(self._status[k])
            if code == kernel.CH_CLAMPED:
                self.clamped[k] += 1
                log.warning("channel %s: clamped the query (%r m, %r N) to its table's edge",
                            self.names[k], float(hs[k]), float(fs[k]))
                continue
            what, unit, which = _WHAT[code]
            value = (hs, fs)[which][k]
            lo, hi = self.controllers[k].h_range if which == 0 else self.controllers[k].f_range
            if code == kernel.CH_NAN or math.isnan(value):
                raise OutOfTableError(f"channel {self.names[k]!r}: height {hs[k]!r} m, force "
                                      f"{fs[k]!r} N: not a number")
            raise OutOfTableError(f"channel {self.names[k]!r}: {what} = {float(value)!r} {unit} "
                                  f"is outside its table [{lo:g}, {hi:g}] {unit}")

    def prepare(self) -> None:
        """Compile (or load) what a stream's ticks call, before the first tick.

        The one call for all channels. (The tables' inverses a rig's model check asks,
        ForceController.force_at and height_at, its ModelCheck compiles as it is made.)
        """
        lo = np.array([c.h_range[0] for c in self.controllers])
        f = np.array([c.f_range[0] for c in self.controllers])
        self.pressures(lo, f)

    def channel(self, name: str) -> ForceController:
        """Return channel ``name``'s own interpolant."""
        return self.controllers[self.names.index(name)]
