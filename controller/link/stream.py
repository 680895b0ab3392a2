"""Streaming setpoints at a fixed control rate, with logging and fault handling."""
from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
import pandas as pd
import serial

from membrane.io import atomic_write

from ..errors import (InvalidSetting, ProtocolError, ReadbackFault, Stalled,  # noqa: F401
                      StreamAborted, StreamStopped, Terminated)
from ..control.law import OpenLoop
from ..control.loop import SPIN_S, ControlLoop, DriverPort  # noqa: F401

if TYPE_CHECKING:
    from ..control.interpolant import ForceController
    from ..control.setpoints import SetpointChain
    from .driver import RegulatorDriver



class TickStatus(NamedTuple):
    """What a person watching a stream is shown, about four times a second.

    Times in s, the height in m, pressures in Pa, forces in N (NaN where the stream has
    none: no force sensor, no target); ``trial`` None and ``stage`` "" off a rig.
    """

    t: float
    duration: float
    height: float
    setpoint: float
    readback: float
    late: int
    force: float = math.nan
    target: float = math.nan
    trial: int | None = None
    stage: str = ""


Status = Callable[[TickStatus], None]

LOG_COLUMNS = ("t_s", "height_m", "force_target_n", "pressure_setpoint_pa",
               "pressure_readback_pa", "late")
# what a live view (membrane_actuator/view) shows of each channel, by its log's names
VIEW_COLUMNS = ("height_m", "force_n", "force_target_n", "pressure_setpoint_pa",
                "pressure_readback_pa")
MAX_RATE_HZ = 1000.0
DEVICE_FAULTS = (ProtocolError, serial.SerialException, OSError)


class HeightSource:
    """Plate height over time, linear between the points of a trajectory.

    Call it with a time in s for the height in m.

    Parameters
    ----------
    t_s : array_like
        s, starting at 0 and increasing strictly.
    height_m : array_like
        m, >= 0, one per time.
    """

    def __init__(self, t_s: ArrayLike, height_m: ArrayLike) -> None:
        t = np.asarray(t_s, dtype=float)
        h = np.asarray(height_m, dtype=float)
        if t.ndim != 1 or t.size < 2 or t.shape != h.shape:
            raise InvalidSetting("a height trajectory needs at least two (t_s, height) points")
        if not (np.isfinite(t).all() and np.isfinite(h).all()):
            raise InvalidSetting("the height trajectory has NaN or infinite values")
        if t[0] != 0.0 or not (np.diff(t) > 0).all():
            raise InvalidSetting("t_s must start at 0 and increase strictly")
        if (h < 0).any():
            raise InvalidSetting(f"negative height {float(h.min())!r} m in the trajectory")
        self.t, self.h = t, h
        self.duration = float(t[-1])

    def __call__(self, t: float):
        """Give the height (m) at time ``t`` (s), linear between the samples."""
        return float(np.interp(t, self.t, self.h))

    @classmethod
    def from_csv(cls, path: str | os.PathLike) -> HeightSource:
        """Return the trajectory of a CSV file with columns ``t_s`` and ``height_mm``.

        Return the trajectory of a CSV file ``path`` with columns ``t_s`` and ``height_mm``
        (as ``stream --heights`` reads it).
        """
        import io

        from membrane.io import TABLE_TEXT_LIMIT, read_limited
        data = read_limited(path, TABLE_TEXT_LIMIT, InvalidSetting, "the heights CSV")
        try:
            frame = pd.read_csv(io.BytesIO(data))
        except (OSError, ValueError) as exc:
            raise InvalidSetting(f"{path}: cannot read the heights CSV: {exc}") from None
        missing = {"t_s", "height_mm"} - set(frame.columns)
        if missing:
            raise InvalidSetting(f"{path}: missing column(s) {sorted(missing)}; need t_s, height_mm")
        try:
            return cls(frame["t_s"].to_numpy(float), frame["height_mm"].to_numpy(float) * 1e-3)
        except ValueError as exc:
            raise InvalidSetting(f"{path}: {exc}") from None


STATUS_HZ = 4.0  # a live status line's refresh: readable, and nothing to a tick's budget


@dataclass
class StreamReport:
    """What a stream did.

    Attributes
    ----------
    ticks : int
        Ticks the stream was to send.
    late : int
        Ticks that ended after their period, or were skipped.
    rate_hz : float
        The tick rate.
    max_lateness_s : float
        s, the latest a tick ended after its period.
    limited : dict
        How many commands each setpoint stage changed, by stage.
    log : pandas.DataFrame
        One row per tick sent (the log's columns).
    skipped : int
        Ticks not sent because their time had gone by (counted in late).
    link : dict
        What the link discarded, never used (``ModbusDriver.link_counts``),
        where the driver counts it.
    summary : dict
        An array's figures per channel (``controller.array.stream.channel_summary``);
        None for a single regulator.
    """

    ticks: int
    late: int
    rate_hz: float
    max_lateness_s: float
    limited: dict = field(default_factory=dict)
    log: pd.DataFrame | None = None
    skipped: int = 0  # ticks not sent because their time had gone by (counted in late)
    link: dict | None = None  # what the link discarded (ModbusDriver.link_counts), where it counts
    summary: dict | None = None  # an array's figures per channel (array/stream.py)

    @property
    def late_fraction(self) -> float:
        """The fraction of ticks that were late (0 for no ticks)."""
        return self.late / self.ticks if self.ticks else 0.0


class ReadbackWatch:
    """A regulator that does not do what it is told.

    The pressure read back further than ``tolerance_pa`` outside the band from a first-order
    output with the regulator's time constant (the slowest response the datasheet allows) to
    the command itself, for longer than ``settle_s``, raises ReadbackFault (the stream vents
    and stops).

    Parameters
    ----------
    tolerance_pa : float
        Pa, how far a settled output may lie from its command
        (``RegulatorProfile.readback_tolerance_pa``).
    settle_s : float
        s, how long the output may take to follow
        (``RegulatorProfile.settling_time_s``).
    time_constant_s : float
        s, the regulator's first-order response time (0: it follows at once).
    """

    def __init__(self, tolerance_pa: float, settle_s: float, time_constant_s: float = 0.0) -> None:
        self.tolerance, self.settle = float(tolerance_pa), float(settle_s)
        self.tau = float(time_constant_s)
        self._followed = 0.0  # Pa, the command as the output follows it (vented: 0)
        self._t: float | None = None
        self._since: float | None = None  # when the readback left the band

    def check(self, t: float, command: float, pressure: float):
        """One tick at ``t`` (s): ``command`` sent, ``pressure`` read back (Pa)."""
        dt = 0.0 if self._t is None else max(t - self._t, 0.0)
        self._t = t
        follow = 1.0 if self.tau <= 0.0 else -math.expm1(-dt / self.tau)
        self._followed += follow * (command - self._followed)
        # A regulator faster than its datasheet's first order (an ideal one reads
        # the command at once) is not a fault: the band runs from the slow
        # response to the command itself, widened by the tolerance.
        low, high = sorted((self._followed, command))
        if max(low - pressure, pressure - high) <= self.tolerance:
            self._since = None
            return
        if self._since is None:
            self._since = t
        if t - self._since > self.settle:
            raise ReadbackFault(
                f"the regulator reads {pressure:.6g} Pa against a command of {command:.6g} Pa, "
                f"more than {self.tolerance:.4g} Pa off its response for "
                f"{t - self._since:.3f} s (it settles in {self.settle:.4g} s): check the "
                "supply, the regulator and the module")


class StreamWorld:
    """What a stream observes and logs.

    What a stream observes (the height trajectory; no force sensor) and logs (every tick sent,
    with its lateness). A world of another kind (a rig's) names its own ``columns`` and their
    ``kinds`` (float unless named), observes its own way and logs through ``_record``.
    """

    columns: tuple[str, ...] = LOG_COLUMNS
    kinds: dict[str, type] = {"late": bool}

    def __init__(self, heights, force_n: float, n: int, status=None, status_every: float = 1,
                 watch=None) -> None:
        self.heights, self.force_n = heights, force_n
        self.watch = watch
        self.status, self.status_every = status, max(int(status_every), 1)
        self.duration = math.nan  # s, the stream's length (its driver sets it)
        self.rows = {name: np.empty(n, dtype=object) if self.kinds.get(name) is str
                     else np.zeros(n, dtype=self.kinds.get(name, float))
                     for name in self.columns}
        self.n = 0  # rows logged
        self.late = 0
        self.worst = 0.0
        self._h = 0.0

    def observe(self, k: int, t: float):
        """Give the trajectory's height for tick ``k`` at time ``t``."""
        self._h = self.heights(t)
        return self._h, math.nan

    def _status_extra(self) -> tuple:
        """(force, target, trial, stage) for the status line: a plain stream's one target."""
        return math.nan, self.force_n, None, ""

    def respond(self, k: int, t: float, command: float, pressure: float, lateness: float) -> None:
        """Log tick ``k`` at ``t``.

        ``command`` sent, ``pressure`` read back and the tick's ``lateness``.
        """
        self._record(t, self._h, command, pressure, lateness,
                     (t, self._h, self.force_n, command, pressure, lateness > 0.0))

    def _record(self, t, h, command, pressure, lateness, row) -> None:
        """One tick sent.

        Its row (the columns' values) logged, its lateness counted, the status line and the
        read-back watch told.
        """
        self.late += lateness > 0.0
        self.worst = max(self.worst, lateness)
        for name, value in zip(self.columns, row):
            self.rows[name][self.n] = value
        self.n += 1
        if self.status is not None and self.n % self.status_every == 0:
            self.status(TickStatus(t, self.duration, h, command, pressure, self.late,
                                   *self._status_extra()))
        if self.watch is not None:
            # a late tick's output had longer to follow (an early one no less than t)
            late = lateness if math.isfinite(lateness) and lateness > 0.0 else 0.0
            self.watch.check(t + late, command, pressure)

    def view_rows(self, start: int, stop: int) -> dict:
        """Give ticks ``start`` to ``stop`` of the log as a live view shows them.

        ``{"t": [...], "channels": {"regulator": {column: [...]}}, "trial": [...] or None,
        "stage": [...] or None}``; a column the stream does not log (a force without a load
        cell) is NaN. Rows below ``n`` are complete: a view's thread may read them while the
        stream logs the next.
        """
        rows, span = self.rows, slice(start, stop)
        nan = np.full(max(stop - start, 0), math.nan)
        channel = {c: rows[c][span] if c in rows else nan for c in VIEW_COLUMNS}
        return {"t": rows["t_s"][span], "channels": {"regulator": channel},
                "trial": rows["trial"][span] if "trial" in rows else None,
                "stage": rows["stage"][span] if "stage" in rows else None}

    @classmethod
    def write_empty(cls, path) -> None:
        """Return a log of this kind of stream with no ticks, its columns and types."""
        empty = cls.__new__(cls)
        StreamWorld.__init__(empty, None, math.nan, 0)
        empty.log(path)

    def log(self, path):
        """Write the ticks logged to ``path`` (Parquet or CSV by its suffix), atomically."""
        frame = pd.DataFrame({name: self.rows[name][:self.n] for name in self.columns})
        for name, kind in self.kinds.items():
            if kind is str:
                frame[name] = frame[name].astype(str)
        if path:
            atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False),
                         suffix=".parquet")
        return frame


def write_empty_log(path) -> None:
    """Return a log of no ticks, with the log's columns (a stream that stopped before its first tick)."""
    StreamWorld.write_empty(path)


def run_stream(driver: RegulatorDriver, controller: ForceController, chain: SetpointChain,
               heights: HeightSource, force_n: float, rate_hz: float = 100.0,
               log_path: str | os.PathLike | None = None, vent_at_end: bool = True,
               clock: Callable[[], float] = time.perf_counter, max_gap_s: float | None = None,
               status: Status | None = None, view=None) -> StreamReport:
    """Stream the table's pressure for a height trajectory to a driver.

    Stream p0 = controller.pressure(h(t), F) through the setpoint chain to the driver at
    rate_hz for the trajectory's duration; log every tick sent.

    A tick is late when its exchange ends after its period; a tick whose
    period has already gone by (a hiccup) is skipped, never sent late, and
    counted late. However the stream ends the regulator is vented (a complete
    run keeps its last command only with vent_at_end=False) and the ticks so
    far are logged. A device fault, or a stall longer than max_gap_s
    (default: the regulator's watchdog), raises StreamAborted; Ctrl-C or
    SIGTERM raise StreamStopped (a KeyboardInterrupt) saying what was done.
    status: called with a :class:`TickStatus` (the time and the stream's length,
    the height, setpoint and read-back, the late ticks, the target) about four
    times a second of the stream (a live line for a person watching).

    Parameters
    ----------
    driver : RegulatorDriver
        An open driver (:func:`controller.open_regulator`).
    controller : ForceController
        The inverse table's interpolant.
    chain : SetpointChain
        What every command passes.
    heights : HeightSource
        The plate's height over time.
    force_n : float
        N, the force to hold.
    rate_hz : float
        Ticks per second, in (0, 1000].
    log_path : str or path, optional
        Where the log goes (Parquet, written under a temporary name and moved
        into place).
    vent_at_end : bool
        Vent after a complete run too.
    clock : callable
        Seconds; the real clock by default.
    max_gap_s : float, optional
        s, the longest stall before the stream stops.
    status : callable, optional
        The live status line's callback, given a :class:`TickStatus`.
    view : LiveView, optional
        A live view following the log (:func:`drive`).

    Returns
    -------
    StreamReport
    """
    if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= MAX_RATE_HZ):
        raise InvalidSetting(f"rate {rate_hz!r} Hz: must be in (0, {MAX_RATE_HZ:g}]")
    n = int(math.floor(heights.duration * rate_hz + 1e-9)) + 1
    law = OpenLoop(controller, chain, force_n)
    law.reset()
    world = StreamWorld(heights, force_n, n, status, status_every=rate_hz / STATUS_HZ,
                         watch=readback_watch(driver))
    world.duration = heights.duration
    return drive(driver, law, world, n, rate_hz, log_path, vent_at_end, clock, max_gap_s,
                 view=view)


def readback_watch(driver):
    """Return the ReadbackWatch of a driver's regulator profile (None without one)."""
    profile = getattr(driver, "profile", None)
    return None if profile is None else ReadbackWatch(
        profile.readback_tolerance_pa, profile.settling_time_s, profile.response_time_s)


def drive(driver, law, world, n: int, rate_hz: float, log_path, vent_at_end: bool = True,
          clock=time.perf_counter,
          max_gap_s: float | None = None, port=None, view=None):
    """Run ``n`` ticks of ``law`` on ``driver`` at ``rate_hz``.

    ``world`` observing and logging (``n``, ``late``, ``worst``, ``log(path)``): the one way a
    stream ends, vented and logged, whichever way it ends (see :func:`run_stream`). ``port``:
    the loop's port (default: the driver's DriverPort; an array's ArrayPort vents every
    channel). ``view``: a live view (membrane_actuator/view's LiveView) that follows the
    world's log from its own thread (``view.attach(world, ticks)``); its "vent now" arrives
    as Ctrl-C does, and the stop says it came from there (``view.vent_requested``).
    """
    period = 1.0 / rate_hz
    profile = getattr(driver, "profile", None)
    if max_gap_s is None and profile is not None:
        max_gap_s = profile.watchdog_s
    port = DriverPort(driver) if port is None else port
    loop = ControlLoop(law, port, world, clock=clock, vent_errors=DEVICE_FAULTS,
                       max_gap_s=max_gap_s)
    what = getattr(port, "vents", "the regulator")

    if view is not None:
        view.attach(world, n)

    def done() -> str:
        vent = f"vented {what}" if loop.vented else \
            f"could not vent ({loop.vent_error})" if loop.vent_error else "could not vent"
        return f"{vent}; {world.n} ticks logged"

    def tell(text: str) -> None:  # the live view's page says how it ended
        if view is not None:
            view.ended_with(text)
    try:
        loop.run((k * period for k in range(n)), period, vent_at_end=vent_at_end)
    except DEVICE_FAULTS + (Stalled,) as exc:
        frame = world.log(log_path)
        k = loop.ticks_done + loop.skipped
        aborted = StreamAborted(f"stopped at tick {k} (t = {k * period:.3f} s): {exc}; "
                                f"{done()}")
        aborted.log = frame  # the ticks so far (a plot of how it ended)
        tell(str(aborted))
        raise aborted from None
    except KeyboardInterrupt as exc:
        frame = world.log(log_path)
        terminated = isinstance(exc, Terminated)
        how = "terminated (SIGTERM)" if terminated else \
            "stopped by the live view's vent now" if view is not None and \
            view.vent_requested.is_set() else "interrupted (Ctrl-C)"
        stopped = StreamStopped(
            f"{how} at t = "
            f"{(loop.ticks_done + loop.skipped) * period:.3f} s; {done()}", world.n,
            loop.vented, terminated)
        stopped.log = frame
        tell(str(stopped))
        raise stopped from None
    except BaseException:
        world.log(log_path)
        raise
    frame = world.log(log_path)
    if vent_at_end and not loop.vented:
        aborted = StreamAborted(f"the stream ran to its end, then {done()}")
        aborted.log = frame
        tell(str(aborted))
        raise aborted
    tell(f"ran to its end; {done()}")
    return StreamReport(ticks=world.n, late=int(world.late) + loop.skipped, rate_hz=rate_hz,
                        max_lateness_s=max(world.worst, 0.0), limited=law.limited(), log=frame,
                        skipped=loop.skipped)
