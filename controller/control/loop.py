"""The control loop that streaming and the replay share.

Every tick: the world is observed (measured height and force), the control
law gives a command, the regulator port applies it and answers with a
pressure, and the world responds (logs the tick; in a replay the plant, the
membrane model, turns that pressure into a force). Time comes from an
injected clock: None runs on simulated time as fast as the ticks compute;
a real clock paces every tick to its time and measures how late it ends.

However the loop ends (done, a device fault, any exception, Ctrl-C), the
regulator is vented in a ``finally`` and what was logged stays logged; the
loop records whether the vent went through.

On a real clock a tick is never sent for a time already past: after a
hiccup the loop skips the ticks whose period has gone by (counted in
``skipped``) and carries on from the present; after a stall longer than
``max_gap_s`` (the regulator's watchdog, which has vented it meanwhile) it
stops with Stalled rather than re-pressurise the rig unannounced.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from typing import Protocol

from ..errors import Stalled, WriteTimedOut


class Regulator(Protocol):
    """What a port needs of a regulator driver (``controller.RegulatorDriver``)."""

    def wire_value(self, pressure_pa: float) -> float: ...  # noqa: D102

    def set_pressure(self, pressure_pa: float) -> float: ...  # noqa: D102

    def vent(self) -> None: ...  # noqa: D102


class Law(Protocol):
    """What a loop asks of its law (ControlLaw; an array's ArrayLaw, whose values are arrays)."""

    def command(self, t: float, height_m, force_measured_n): ...  # noqa: D102

    def reset(self) -> None: ...  # noqa: D102

    def limited(self) -> dict: ...  # noqa: D102


class Port(Protocol):
    """Where a loop's commands go: a driver's port or a simulated plant."""

    def apply(self, command: float, t: float) -> float: ...  # noqa: D102

    def vent(self) -> None: ...  # noqa: D102


class World(Protocol):
    """What a loop observes and where it logs (a stream's, a rig's, a replay's)."""

    def observe(self, k: int, t: float) -> tuple[float, float]: ...  # noqa: D102

    def respond(self, k: int, t: float, command: float, pressure: float,  # noqa: D102
                lateness: float) -> None: ...

SPIN_S = 0.001  # the last millisecond before a tick is waited by spinning, not sleeping

# A signal the command line's handlers have seen (an exception class), raised
# again at the next tick: the handler's own raise can be lost when it lands
# inside a C callback (numba loading or compiling a kernel prints "Exception
# ignored" and carries on), and a lost Ctrl-C must not leave a stream running.
_pending_signal = None
# Once a signal has asked the command to stop, or a vent is under way, a
# further signal (a second Ctrl-C, a SIGTERM from `timeout`) is held, not
# raised: raised inside the vent it aborted the vent's read-back, and could
# stop its write. A held signal raises once the vent is done only where the
# vent ended a run that had finished; otherwise the first cause stands.
_stopping = False
_venting = False
_held = None


def note_signal(exc_type) -> None:
    """Record that a signal asked for exc_type (KeyboardInterrupt, Terminated)."""
    global _pending_signal
    _pending_signal = exc_type


def signal_may_raise(exc_type) -> bool:
    """Asked by a signal handler before it raises exc_type.

    True the first time (the command stops); False while a stop or a vent is under way, the
    signal held for after the vent.
    """
    global _stopping, _held
    if _stopping or _venting:
        _held = _held or exc_type
        return False
    _stopping = True
    return True


def reset_signals() -> None:
    """Say whether a command has ended: no signal pending, held or stopping."""
    global _pending_signal, _stopping, _venting, _held
    _pending_signal, _stopping, _venting, _held = None, False, False, None


def _raise_pending():
    global _pending_signal
    exc_type, _pending_signal = _pending_signal, None
    if exc_type is not None:
        raise exc_type()


def wait_until(target, clock) -> None:
    """Sleep, then spin, until ``clock()`` reads ``target``."""
    remaining = target - clock()
    if remaining > SPIN_S:
        time.sleep(remaining - SPIN_S)
    while clock() < target:
        pass


class DriverPort:
    """A regulator driver as a loop's port.

    Apply = one SET exchange, whose reply is the pressure read back.

    Parameters
    ----------
    driver : RegulatorDriver
        An open driver (:func:`controller.open_regulator`).
    """

    def __init__(self, driver: Regulator) -> None:
        self.driver = driver

    def wire_value(self, command: float) -> float:
        """Return the command exactly as the link carries it (what is logged).

        Parameters
        ----------
        command : float
            Pa.

        Returns
        -------
        float
            Pa, after the link's rounding.
        """
        return self.driver.wire_value(command)

    def apply(self, command: float, t: float) -> float:
        """Send one command; the pressure the regulator reads back (Pa).

        Parameters
        ----------
        command : float
            Pa.
        t : float
            s, the tick's time (unused by a driver).
        """
        return self.driver.set_pressure(command)

    def vent(self) -> None:
        """Vent the regulator (the driver reads the vent back)."""
        self.driver.vent()


class ControlLoop:
    """The tick loop that a stream and a replay share.

    Parameters
    ----------
    law : OpenLoop or ClosedLoop
        ``command(t, h, f) -> Pa``.
    port : DriverPort or a plant
        ``apply(command, t) -> Pa`` and ``vent()``, optionally
        ``wire_value(command)``: the command as its link carries it.
    world : object
        ``observe(k, t) -> (height_m, force_measured_n)`` and
        ``respond(k, t, command, pressure, lateness_s)``.
    clock : callable, optional
        Seconds (``time.perf_counter``); None runs on simulated time as fast
        as the ticks compute.
    vent_errors : tuple of exception classes
        The errors on which the loop vents and re-raises.
    max_gap_s : float, optional
        s, the longest pause between two sent ticks before the loop stops
        with ``Stalled`` (the regulator's watchdog).
    """

    def __init__(self, law: Law, port: Port, world: World,
                 clock: Callable[[], float] | None = None,
                 vent_errors: tuple[type[BaseException], ...] = (Exception,),
                 max_gap_s: float | None = None) -> None:
        self.law, self.port, self.world, self.clock = law, port, world, clock
        self.vent_errors = vent_errors
        self.max_gap_s = max_gap_s
        # what the link will carry (and so what is logged): a port may round
        self._wire = getattr(port, "wire_value", float)
        self.ticks_done = 0  # ticks sent (the log's rows)
        self.skipped = 0  # ticks whose time had passed before they could be sent
        self.vented: bool | None = None
        self.vent_error: BaseException | None = None  # why the vent failed, if it did

    def run(self, times: Iterable[float], period: float, vent_at_end: bool = True) -> int:
        """Run the ticks.

        Parameters
        ----------
        times : iterable of float
            s, each tick's time from the start.
        period : float
            s, the time a tick must end within to be on time.
        vent_at_end : bool
            Vent after a complete run too; False keeps the last command
            applied (benchmarks). A loop that does not complete always vents.

        Returns
        -------
        int
            The number of ticks sent.
        """
        start = None
        last_sent = None
        completed = False
        try:
            for k, t in enumerate(times):
                lateness = math.nan
                if self.clock is not None:
                    if start is None:
                        start = self.clock() - t
                    if self.clock() > start + t + period:  # its time has gone by: never sent
                        self.skipped += 1
                        continue
                    wait_until(start + t, self.clock)
                    self._check_gap(last_sent, self.clock(), t, "before")
                if _pending_signal is not None:
                    _raise_pending()
                height, force = self.world.observe(k, t)
                command = self.law.command(t, height, force)
                sent = self._wire(command)
                writing = self.clock() if self.clock is not None else None
                try:
                    pressure = self.port.apply(sent, t)
                except WriteTimedOut as exc:
                    # stopped while it wrote (the write's timeout then expires, however
                    # fast the write went): past the watchdog, the stall it was
                    if self.clock is not None:
                        self._check_gap(writing if last_sent is None else last_sent,
                                        self.clock(), t, "during", exc)
                    raise
                if self.clock is not None and start is not None:
                    done = self.clock()
                    lateness = done - (start + t + period)
                self.world.respond(k, t, sent, pressure, lateness)
                self.ticks_done += 1
                if self.clock is not None:
                    # A stall inside the write (a stopped process, a hung link)
                    # shows only here: the command may have reached a regulator
                    # that had vented meanwhile, so it counts like a gap before.
                    self._check_gap(writing if last_sent is None else last_sent, done, t,
                                    "during")
                    # the command left no earlier than this: the next gap counts from it
                    last_sent = writing
            completed = True
        finally:
            if vent_at_end or not completed:
                self.vented = self._vent()
        global _held
        held, _held = _held, None
        if held is not None:  # a signal came during the vent of a finished run
            raise held()
        return self.ticks_done

    def _check_gap(self, since, now, t, where, link=None):
        if self.max_gap_s is None or since is None or now - since <= self.max_gap_s:
            return
        raise Stalled(
            f"the controller stalled for {now - since:.3f} s ({where} the tick at "
            f"t = {t:.3f} s), longer than the regulator's {self.max_gap_s:g} s watchdog: "
            "it has vented, and the stream stops rather than re-pressurise the rig unannounced"
            + (f" (the link then said: {link})" if link is not None else "")) from link

    def _vent(self) -> bool:
        """Vent through the port, every signal held meanwhile."""
        global _venting
        _venting = True
        try:
            self.port.vent()
            return True
        except self.vent_errors as exc:
            self.vent_error = exc
            return False
        finally:
            _venting = False
