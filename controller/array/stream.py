"""Streaming an array: every channel's setpoint each tick, one write and one read for all.

Each tick the law commands every channel at its height (its height sensor's
reading, or the schedule's height for a channel without one) for its target
at that time (the schedule), open loop (each channel's table, all in one
call of the array controller) or closed loop (plus each channel's PI on its
load cell); the driver writes all the commands and reads every input back;
every channel's readings are watched as a single rig's are (rig_stream.py:
the force limit, the sensors' ranges, the model, a saturated loop, the
read-back).

**The safety rule.** A fault on any channel (its sensor, its model check,
its force limit, its read-back, or the link) stops the stream and vents
every channel, each read back, and the message names the channel that
faulted; Ctrl-C and SIGTERM the same (control/loop.py's one vent, the
driver's ``vent`` of every channel). The log keeps the ticks so far.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from membrane.io import atomic_write

from ..errors import InvalidSetting, ReadbackFault, RigLimit, SensorFault
from ..link.rig_stream import SensorWatch
from ..link.stream import ReadbackWatch, STATUS_HZ, TickStatus, drive

# one column a channel of each, prefixed with the channel's name
CHANNEL_COLUMNS = ("height_m", "force_n", "force_target_n", "pressure_setpoint_pa",
                   "pressure_readback_pa")
# Assumed: a target held this long has been reached (about fifteen of a K8P's
# 30 ms lags: the closed loop's PI settles within a few); the summary scores
# those ticks, not a step's transient.
HOLD_S = 0.5


def log_columns(names) -> tuple:
    """Give the log's columns: t_s, late, and each channel's CHANNEL_COLUMNS."""
    return ("t_s", "late") + tuple(f"{n}_{c}" for n in names for c in CHANNEL_COLUMNS)


def _named(channel, exc):
    """Return the same fault, its message naming the channel."""
    return type(exc)(f"channel {channel!r}: {exc}")


class ArrayPort:
    """An ArrayDriver as the control loop's port: one apply is every channel's tick."""

    vents = "every channel, each read back"  # what the stream's last words say it vented

    def __init__(self, driver) -> None:
        self.driver = driver

    def wire_value(self, commands):
        """Return the commands (Pa) as the module's counts carry them."""
        return self.driver.wire_values(commands)

    def apply(self, commands, t: float):
        """Write every command; the pressures read back (Pa)."""
        return self.driver.set_pressures(commands)

    def vent(self) -> None:
        """Vent every channel, each read back."""
        self.driver.vent()


class ArrayLaw:
    """Every channel's law, asked in one call: ``command(t, heights, forces)``.

    Open loop: the array controller's pressures for the targets (one compiled call), each
    through its channel's chain. Closed loop: each channel's ClosedLoop (control/law.py), its
    target the schedule's at the tick.

    Parameters
    ----------
    array_controller : ArrayController
        The channels' tables.
    chains : list of SetpointChain
        One a channel.
    schedule : ArraySchedule
        The targets.
    closed : list of ClosedLoop, optional
        One a channel for a closed loop; None: open loop.
    """

    def __init__(self, array_controller, chains, schedule, closed=None) -> None:
        self.controller, self.chains, self.schedule = array_controller, chains, schedule
        self.closed = closed
        self.names = array_controller.names
        self.targets = np.zeros(len(self.names))

    def command(self, t: float, heights, forces):
        """Return every channel's command (Pa) at ``t`` for its height and measured force."""
        for k, name in enumerate(self.names):
            self.targets[k] = self.schedule.force(name, t)
        if self.closed is None:
            p = self.controller.pressures(heights, self.targets)
            return np.array([chain(float(x), t) for chain, x in zip(self.chains, p)])
        out = np.empty(len(self.names))
        for k, law in enumerate(self.closed):
            law.force_n = float(self.targets[k])
            out[k] = law.command(t, float(heights[k]), float(forces[k]))
        return out

    def reset(self) -> None:
        """Start again: every chain (and closed loop)."""
        for chain in self.chains:
            chain.reset()
        for law in self.closed or ():
            law.reset()

    def limited(self) -> dict:
        """How many commands each stage changed, summed over the channels."""
        total: dict = {}
        for chain in self.chains:
            for stage, n in chain.limited().items():
                total[stage] = total.get(stage, 0) + n
        return total


class ArrayWorld:
    """What an array's stream observes (sensors or the schedule) and logs, channel by channel.

    Parameters
    ----------
    driver : ArrayDriver
        The open driver.
    law : ArrayLaw
        Its targets are the log's.
    schedule : ArraySchedule
        Heights of the channels without a height sensor (all, without sensors).
    watches : list
        Per channel a SensorWatch (None: not watched; no sensors or no load cell).
    readbacks : list
        Per channel a ReadbackWatch (None without one).
    n : int
        Ticks to log.
    sensors : bool
        Read the sensors each tick.
    clamp : bool
        Clamp a height outside a channel's table instead of stopping.
    status : callable, optional
        The live status line (a TickStatus of the first channel, the worst error's).
    status_every : int
        Ticks between status calls.
    """

    def __init__(self, driver, law, schedule, watches, readbacks, n: int, sensors: bool,
                 clamp: bool, status=None, status_every: int = 1) -> None:
        self.driver, self.law, self.schedule = driver, law, schedule
        self.names = law.names
        self.channels = driver.channels
        self.watches, self.readbacks = watches, readbacks
        self.sensors, self.clamp = sensors, clamp
        self.status, self.status_every = status, max(int(status_every), 1)
        self.columns = log_columns(self.names)
        m = len(self.names)
        self._rows = {"t_s": np.zeros(n), "late": np.zeros(n, bool)}
        self._chan = np.zeros((n, m, len(CHANNEL_COLUMNS)))
        self.n, self.late, self.worst = 0, 0, 0.0
        self.duration = math.nan
        self._h = np.zeros(m)
        self._f = np.full(m, math.nan)
        self._last: np.ndarray | None = None  # the last commands sent
        self._readback: np.ndarray | None = None
        self._ranges = law.controller.h_ranges

    def observe(self, k: int, t: float):
        """Read (or schedule) every channel's height and force for tick ``k`` at ``t``."""
        readings = self.driver.read_sensors() if self.sensors else {}
        for j, (c, name) in enumerate(zip(self.channels, self.names)):
            got = readings.get(name, {})
            h = got["height"] if "height" in got else self.schedule.height(name, t)
            f = got.get("force", math.nan)
            watch = self.watches[j]
            if watch is not None:
                try:
                    watch.check({"height": h, "force": f},
                                None if self._readback is None else float(self._readback[j]),
                                None if self._last is None else float(self._last[j]),
                                float(self.law.targets[j]) if self._last is not None else None,
                                sensed=set(got))
                except (SensorFault, RigLimit) as exc:
                    raise _named(name, exc) from None
            lo, hi = self._ranges[j]
            if not lo <= h <= hi:
                if not self.clamp:
                    raise RigLimit(f"channel {name!r}: height {h * 1e3:.4g} mm is outside its "
                                   f"table's {lo * 1e3:g} to {hi * 1e3:g} mm (--clamp clamps "
                                   "it, logged)")
                h = min(max(h, lo), hi)
            self._h[j], self._f[j] = h, f
        return self._h.copy(), self._f.copy()

    def respond(self, k: int, t: float, commands, pressures, lateness: float) -> None:
        """Log tick ``k``: every channel's command sent and pressure read back."""
        late = math.isfinite(lateness) and lateness > 0.0
        self.late += late
        self.worst = max(self.worst, lateness if math.isfinite(lateness) else 0.0)
        i = self.n
        self._rows["t_s"][i], self._rows["late"][i] = t, late
        row = self._chan[i]
        row[:, 0], row[:, 1], row[:, 2] = self._h, self._f, self.law.targets
        row[:, 3], row[:, 4] = commands, pressures
        self.n += 1
        self._last, self._readback = np.array(commands), np.array(pressures)
        if self.status is not None and self.n % self.status_every == 0:
            self.status(TickStatus(t, self.duration, float(self._h[0]), float(commands[0]),
                                   float(pressures[0]), self.late, float(self._f[0]),
                                   float(self.law.targets[0]), None,
                                   f"{len(self.names)} channels"))
        when = t + (lateness if late else 0.0)  # a late tick's output had longer to follow
        for j, watch in enumerate(self.readbacks):
            if watch is None:
                continue
            try:
                watch.check(when, float(commands[j]), float(pressures[j]))
            except ReadbackFault as exc:
                raise _named(self.names[j], exc) from None

    def view_rows(self, start: int, stop: int) -> dict:
        """Give ticks ``start`` to ``stop`` as a live view shows them, per channel.

        As StreamWorld.view_rows: ``{"t", "channels": {name: {column: values}}, "trial":
        None, "stage": None}``, the columns CHANNEL_COLUMNS.
        """
        span = slice(start, stop)
        return {"t": self._rows["t_s"][span],
                "channels": {name: {c: self._chan[span, j, i]
                                    for i, c in enumerate(CHANNEL_COLUMNS)}
                             for j, name in enumerate(self.names)},
                "trial": None, "stage": None}

    def frame(self) -> pd.DataFrame:
        """Return the ticks logged, one row a tick, channel-named columns."""
        n = self.n
        data = {"t_s": self._rows["t_s"][:n], "late": self._rows["late"][:n]}
        for j, name in enumerate(self.names):
            for c, column in enumerate(CHANNEL_COLUMNS):
                data[f"{name}_{column}"] = self._chan[:n, j, c]
        return pd.DataFrame(data, columns=list(self.columns))

    def log(self, path):
        """Write the ticks logged to ``path`` (Parquet), atomically; the frame."""
        frame = self.frame()
        if path:
            atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False),
                         suffix=".parquet")
        return frame


def channel_summary(frame: pd.DataFrame, names, rate_hz: float) -> dict:
    """Per channel: the ticks, and where the target was held HOLD_S, the measured force's errors.

    ``{name: {"ticks", "held_ticks", "force_target_max_n", "max_abs_error_n",
    "mean_abs_error_n", "max_rel_error", "mean_rel_error"}}`` (errors None without a load
    cell, or with no held tick).
    """
    out = {}
    hold = max(int(round(HOLD_S * rate_hz)), 1)
    for name in names:
        target = frame[f"{name}_force_target_n"].to_numpy()
        force = frame[f"{name}_force_n"].to_numpy()
        changed = np.r_[True, np.abs(np.diff(target)) > 1e-12]
        since = np.zeros(target.size, int)
        for i in range(1, target.size):
            since[i] = 0 if changed[i] else since[i - 1] + 1
        held = (since >= hold) & (target > 0.0) & np.isfinite(force)
        entry = {"ticks": int(target.size), "held_ticks": int(held.sum()),
                 "force_target_max_n": float(target.max()) if target.size else 0.0,
                 "max_abs_error_n": None, "mean_abs_error_n": None, "max_rel_error": None,
                 "mean_rel_error": None}
        if held.any():
            err = np.abs(force[held] - target[held])
            rel = err / target[held]
            entry.update(max_abs_error_n=float(err.max()), mean_abs_error_n=float(err.mean()),
                         max_rel_error=float(rel.max()), mean_rel_error=float(rel.mean()))
        out[name] = entry
    return out


def run_array_stream(driver, array_controller, chains, schedule, rate_hz: float,
                     log_path=None, sensors: bool = False, closed_loop: bool = False,
                     gains=None, force_limit_n=None, clamp: bool = False,
                     vent_at_end: bool = True, clock=None, max_gap_s=None, status=None,
                     view=None):
    """Stream an array's schedule; the report (link/stream.py's StreamReport, and a summary).

    Every way out vents every channel, each read back (the module docstring's rule).

    Parameters
    ----------
    driver : ArrayDriver
        Open, on the array's module.
    array_controller : ArrayController
        The channels' tables, in the driver's order.
    chains : list of SetpointChain
        One a channel.
    schedule : ArraySchedule
        The targets, and the heights of channels without a height sensor.
    rate_hz : float
        Ticks per second.
    log_path : str or path, optional
        The log (Parquet, log_columns).
    sensors : bool
        Read the channels' sensors each tick.
    closed_loop : bool
        Each channel's PI on its load cell (every channel needs one).
    gains : list of (kp, ki), optional
        A channel's gains (default: derived, as replay's, at its first held target).
    force_limit_n : list of float, optional
        A channel's largest measured force (default: its table's largest).
    clamp : bool
        Clamp heights outside a channel's table, instead of stopping.
    vent_at_end : bool
        Vent after a complete run too.
    clock : callable, optional
        Seconds (time.perf_counter by default).
    max_gap_s : float, optional
        s, the longest stall before the stream stops (default: the module's watchdog).
    status : callable, optional
        The live status line's callback.
    view : LiveView, optional
        A live view following the log, every channel (link/stream.py's ``drive``).
    """
    import time

    from ..control.law import ClosedLoop
    from ..link.model_check import ModelCheck, SaturationCheck
    if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
        raise InvalidSetting(f"rate {rate_hz!r} Hz: must be in (0, 1000]")
    names = array_controller.names
    period = 1.0 / rate_hz
    channels = driver.channels
    if closed_loop:
        missing = [c.name for c in channels if not c.senses_force]
        if not sensors or missing:
            raise InvalidSetting("a closed loop needs every channel's load cell read "
                                 + (f"(channel {missing[0]!r} has no [inputs.force])" if missing
                                    else "(--sensors)"))
    closed = None
    if closed_loop:
        from ..replay.assembly import closed_loop_gains
        closed = []
        for k, (c, fc, chain) in enumerate(zip(channels, array_controller.controllers, chains)):
            target = next((float(f) for f in schedule.forces[c.name] if f > 0.0), 0.1)
            h0 = schedule.height(c.name, 0.0) if c.name in schedule.heights else \
                0.5 * sum(fc.h_range)
            kp, ki = (None, None) if gains is None else gains[k]
            kp, ki = closed_loop_gains(fc, h0, target, driver.profiles[k].response_time_s,
                                       period, kp, ki)
            closed.append(ClosedLoop(fc, chain, target, kp, ki))
    law = ArrayLaw(array_controller, chains, schedule, closed)
    watches: list = []
    readbacks: list = []
    for k, (c, fc) in enumerate(zip(channels, array_controller.controllers)):
        prof = driver.profiles[k]
        readbacks.append(ReadbackWatch(prof.readback_tolerance_pa, prof.settling_time_s,
                                       prof.response_time_s) if c.device.has_input else None)
        if not (sensors and c.senses_force):
            watches.append(None)
            continue
        height = c.device.sensor("height")
        d = c.device
        step = d.pressure_of_input(1) - d.pressure_of_input(0) if d.has_input \
            else prof.resolution_pa
        model = ModelCheck(fc, period, prof.readback_tolerance_pa,
                           c.device.sensor("force").scale,
                           height.scale if height is not None else 0.0, step)
        saturation = SaturationCheck(period, chains[k].ceiling_pa, prof.resolution_pa) \
            if closed_loop else None
        limit = fc.f_range[1] if force_limit_n is None else force_limit_n[k]
        watches.append(SensorWatch(limit, period, model, saturation))
    n = schedule.ticks(rate_hz)
    world = ArrayWorld(driver, law, schedule, watches, readbacks, n, sensors, clamp, status,
                       status_every=int(max(rate_hz / STATUS_HZ, 1)))
    world.duration = schedule.duration
    law.reset()
    if max_gap_s is None:
        max_gap_s = min(p.watchdog_s for p in driver.profiles)
    report = drive(driver, law, world, n, rate_hz, log_path, vent_at_end,
                   clock or time.perf_counter, max_gap_s, port=ArrayPort(driver), view=view)
    report.summary = channel_summary(report.log, names, rate_hz)
    return report
