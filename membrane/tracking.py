"""force_for along a path, for a plant that asks it every tick.

A replay's plant and the rig simulator ask :meth:`Membrane.force_for` for the force at the
plate's height and the regulator's pressure on every tick, each state a tick away from the
last. :class:`ForceTrack` answers the same question by the same compiled Newton from the
cold-start surface, started from the last tick's state as force_for starts from a guess
(kernels/inverse_surface.py), but keeps only the shot between ticks instead of building an
:class:`Equilibrium` and its checks each time: the Python around the kernel was most of a
tick's cost once the kernel took two shots (docs/accuracy-and-speed.md). Where that route
does not apply (a law with friction, Gent's locking, no surface, a heavy load) or a tick's
Newton does not converge, the tick is force_for's own, warm from the last state, and the
track goes on from its answer. Either way the force is force_for's to the root tolerance.

A tick whose height and pressure are exactly those of an earlier kernel tick takes that
tick's answer without a shot (a bounded memo): the state at a height and a pressure is one
state, so the shot would only find the same root again to the tolerance. An ideal scene's
trials repeat their first trial's inputs to the bit (exp2_ideal: 3540 distinct ticks of
24010); a noisy one's never do, and pays one dictionary lookup a tick.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ._results import buffers
from .kernels import inverse_surface, status
from .kernels.layout import R_OFFSET_U, R_OFFSET_Z, R_P, R_RHOG
from .limits import H_MAX, P_MAX

# kernel answers kept (276 bytes each, measured: 4.5 MB); a full memo starts again empty
MEMO_MAX = 1 << 14

# the table columns' compiled extrapolation, as Python (a list of pairs; no compile, no call
# into numba a tick)
_extrapolated = getattr(inverse_surface.extrapolated, "py_func", inverse_surface.extrapolated)

if TYPE_CHECKING:
    from .equilibrium import Equilibrium
    from .model import Membrane


class ForceTrack:
    """The force a sheet exerts on a plate, tick after tick (:meth:`force`).

    Parameters
    ----------
    membrane : Membrane
        The sheet; its contact law and material decide whether the fast route applies.
    """

    def __init__(self, membrane: Membrane) -> None:
        self.membrane = membrane
        self.guess: Equilibrium | None = None  # the last state, when force_for made it
        self._near: tuple | None = None  # force_for's last state as the kernel starts from it
        self._offsets: list[tuple[float, float]] = []  # the kernel's last answers' offsets
        # (the route's own gates are Membrane._inverse_surface's; Gent's locking is
        # checked in building an Equilibrium, which this route skips)
        self._fast = membrane.contact.inverse_from_surface and membrane._limit is None
        self._surf = None
        self._stats, self._res = buffers()
        self.fast_ticks = 0  # ticks answered by the kernel alone (the rest: force_for)
        # (height, pressure) -> (force, the root's offsets) of the kernel's answers
        self._answers: dict[tuple[float, float], tuple[float, float, float]] = {}
        self.memo_ticks = 0  # of fast_ticks, those answered from the memo

    def force(self, height: float, pressure: float) -> float:
        """Give the force (N) on a plate held at ``height`` (m) under ``pressure`` (Pa)."""
        m = self.membrane
        if ((self._near is not None or self._offsets) and 0.0 < height < H_MAX * m.radius
                and 0.0 < pressure < P_MAX * m.pressure_scale):
            # (inputs force_for would refuse, or answer without a shot, are its own)
            known = self._answers.get((height, pressure))
            if known is not None:
                self.fast_ticks += 1
                self.memo_ticks += 1
                self._keep_offset(known[1], known[2])
                return known[0]
            force = self._step(height, pressure)
            if force is not None:
                return force
        # (after kernel ticks the kept state is older than the last tick's: a guess may
        # only speed force_for up, never change its answer)
        eq = self.membrane.force_for(height, pressure, guess=self.guess, warn=False)
        self._remember(eq)
        return eq.force

    def restart(self, eq: Equilibrium | None) -> None:
        """Go on from ``eq`` (a state force_for or solve made), or cold from None."""
        if eq is None:
            self.guess, self._near = None, None
        else:
            self._remember(eq)

    def _remember(self, eq: Equilibrium) -> None:
        self.guess = eq if eq.in_contact else None
        self._near, self._offsets = None, []
        if not (self._fast and eq.in_contact and eq.shot is not None):
            return
        surf = self.membrane._inverse_surface(0.0, warm=True)
        near = self.membrane._near_state(eq, inverse_surface.MODE_FORCE)
        if surf is not None and math.isfinite(near[0]):
            self._surf, self._near = surf, near

    def _start(self) -> tuple:
        """Give the kernel's start: the answers' offset from the surface, extrapolated.

        An answer's offset from the surface's own root (the surface's error there) varies
        smoothly along a path of ticks a step apart: extrapolated through the last three
        (quadratically, in the tick), it puts the first shot within the root tolerance on
        most of a replay's ticks (docs/accuracy-and-speed.md), where the last offset alone
        leaves it about 1e-8 off and a second shot to take. The start only speeds the
        Newton up: its shots decide the answer.
        """
        if not self._offsets:
            assert self._near is not None  # (force() steps only from a kept state)
            return self._near
        du, dz = _extrapolated(self._offsets, len(self._offsets))
        return du, dz, 0.0, inverse_surface.AS_OFFSET

    def _step(self, height: float, pressure: float) -> float | None:
        """Give the kernel's answer from the last states, or None (force_for takes the tick)."""
        m = self.membrane
        P = pressure / m.pressure_scale
        H = height / m.radius
        stats, res = self._stats, self._res
        code = m._surface_newton(self._surf, inverse_surface.MODE_FORCE, math.log(P), H,
                                 self._start(), stats, res)
        if code != status.OK:
            return None
        rhoG = res[R_RHOG]
        self.fast_ticks += 1
        self._keep_offset(res[R_OFFSET_U], res[R_OFFSET_Z])
        force = math.pi * res[R_P] * rhoG * rhoG * m.force_scale
        if len(self._answers) >= MEMO_MAX:
            self._answers.clear()
        self._answers[(height, pressure)] = (force, res[R_OFFSET_U], res[R_OFFSET_Z])
        return force

    def _keep_offset(self, du: float, dz: float) -> None:
        """Keep an answer's offset from the surface among the last three (:meth:`_start`)."""
        offsets = self._offsets[-2:]
        offsets.append((du, dz))
        self._offsets = offsets
