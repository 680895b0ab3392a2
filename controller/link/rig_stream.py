"""Streaming on a rig (issue 27).

Each tick reads the plate's height and the force from the module's inputs, the law commands at the
measured height (open loop: the table's feed-forward; closed loop: plus a PI on the measured
force), and the readings are watched.

The watch stops the stream (the regulator vents, the log is written, the
command line exits 1), naming the sensor:

- a measured force above the force limit (RigLimit);
- a reading outside the sensor's range or a Modbus exception on its
  register (SensorFault, from the driver's ``read_sensors``);
- a reading the membrane model cannot explain (SensorFault,
  ``model_check.ModelCheck``): the force against the model's at the
  pressure read back and the height, for longer than MODEL_S; a reading
  frozen where the model says it should move, or where its noise about the
  model has gone;
- a closed loop held at its ceiling or floor with its error not closing
  (RigLimit, ``model_check.SaturationCheck``);
- a plate outside the table's heights (RigLimit), unless clamping was asked.
"""
from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from ..errors import RigLimit, SensorFault
from .model_check import ModelCheck, SaturationCheck
from .stream import STATUS_HZ, Status, StreamReport, StreamWorld, drive, readback_watch

if TYPE_CHECKING:
    from ..control.interpolant import ForceController
    from ..control.law import ControlLaw
    from .driver import RegulatorDriver

SENSED_COLUMNS = ("t_s", "height_m", "force_n", "force_target_n", "pressure_setpoint_pa",
                  "pressure_readback_pa", "late", "trial", "stage")

# Assumed: half a second of one unchanged value is long for a live analogue
# input (an ADC shows a count or more of noise on every read) and short
# enough that a stuck one is caught within a second; a window holds at least
# FROZEN_READS reads however slow the stream.
FROZEN_S = 0.5
FROZEN_READS = 5


class SensorWatch:
    """The checks on each tick's readings (module docstring).

    Parameters
    ----------
    force_limit_n : float
        N, the largest force the rig may measure.
    period : float
        s, one tick.
    model : ModelCheck, optional
        The readings against the membrane model (None: not checked).
    saturation : SaturationCheck, optional
        A closed loop's limits (None: an open loop).
    """

    def __init__(self, force_limit_n: float, period: float, model=None, saturation=None) -> None:
        self.limit = float(force_limit_n)
        self.period = float(period)
        self.window = max(int(math.ceil(FROZEN_S / period - 1e-9)), FROZEN_READS)
        self.model, self.saturation = model, saturation
        self.values: dict = {}

    def check(self, readings, pressure: float | None = None, command: float | None = None,
              target=None, sensed=None):
        """One tick's ``readings`` ({name: value}, m and N).

        The pressure read back with them (Pa; None before the first command), the last
        command sent and its target force (a scored tick of a closed loop). ``sensed``: the
        readings that come from a sensor (default: all; an array's channel without a height
        sensor gives its scheduled height, which holds still rightly and is not watched for
        freezing).
        """
        force = readings.get("force")
        if force is not None and force > self.limit:
            raise RigLimit(f"force sensor: reads {force:.4g} N, above the force limit "
                           f"{self.limit:.4g} N (--force-limit-n)")
        if self.model is not None and pressure is not None:
            self.model.check(readings["height"], force, pressure)
        watched = readings if sensed is None else [n for n in readings if n in sensed]
        for name in watched:
            self.values.setdefault(name, deque(maxlen=self.window)).append(readings[name])
        # the force first: a held plate's height may rightly stay still while
        # the pressure moves, a force at a held height may not
        for name in sorted(watched, key=lambda n: n != "force"):
            self._frozen(name, self.values[name])
        if self.saturation is not None and command is not None and target is not None:
            self.saturation.check(command, target, force)

    def _frozen(self, name, history):
        if len(history) < self.window or self.model is None:
            return
        if any(v != history[0] for v in history):
            return
        frozen, why = self.model.frozen(name, list(history))
        if frozen:
            raise SensorFault(f"{name} sensor: frozen at {history[0]:.6g} "
                              f"{'m' if name == 'height' else 'N'} for {self.window} reads "
                              f"({self.window * self.period:.3g} s) {why}")


class Schedule(Protocol):
    """A stream's targets over its ticks (SteadySchedule, a scene's)."""

    ticks: int
    targets: tuple[float, ...]

    def at(self, k: int) -> tuple[int, int, str]: ...  # noqa: D102


class SteadySchedule:
    """One force target for ``ticks`` ticks, every tick scored.

    Parameters
    ----------
    force_n : float
        N, the force to hold.
    ticks : int
        Ticks of the stream.
    """

    def __init__(self, force_n: float, ticks: int) -> None:
        self.targets, self.ticks = (float(force_n),), int(ticks)

    def at(self, k: int) -> tuple[int, int, str]:
        """(target index, trial, stage) of tick ``k``.

        Trial 0 is not scored (the closed loop sees no force there).
        """
        return 0, 1, ""


class SensedWorld(StreamWorld):
    """What a stream on a rig observes (the sensors) and logs."""

    columns = SENSED_COLUMNS
    kinds = {"late": bool, "trial": int, "stage": str}

    def __init__(self, driver, controller, schedule, watch, n: int, clamp, status=None,
                 status_every: float = 1, readback=None) -> None:
        super().__init__(None, math.nan, n, status, status_every, readback)
        self.driver, self.schedule, self.sensors = driver, schedule, watch
        self.h_lo, self.h_hi = controller.query_range
        self.clamp = clamp
        self._last: float | None = None  # the last command sent
        self._readback: float | None = None  # the pressure read back with the last readings
        self._scored = None  # the last tick's target, where a closed loop scored it
        self._tick: tuple = ()  # (h, f, target, trial, stage) of the tick observed

    def observe(self, k: int, t: float):
        """Read the rig's sensors for tick ``k`` at time ``t``: the height the law commands at."""
        readings = self.driver.read_sensors()
        self.sensors.check(readings, self._readback, self._last, self._scored)
        h, f = readings["height"], readings["force"]
        if not self.clamp and not self.h_lo <= h <= self.h_hi:
            raise RigLimit(f"height sensor: reads {h * 1e3:.4g} mm, outside the table's "
                           f"{self.h_lo * 1e3:g} to {self.h_hi * 1e3:g} mm (--clamp clamps "
                           "it, logged)")
        target, trial, stage = self.schedule.at(k)
        self._tick = (h, f, target, trial, stage)
        return min(max(h, self.h_lo), self.h_hi), (f if trial else math.nan)

    def respond(self, k: int, t: float, command: float, pressure: float, lateness: float) -> None:
        """Log tick ``k`` at ``t``.

        ``command`` sent, ``pressure`` read back and the tick's ``lateness``.
        """
        h, f, target, trial, stage = self._tick
        self._last, self._readback = command, pressure
        self._scored = self.schedule.targets[target] if trial else None
        self._record(t, h, command, pressure, lateness,
                     (t, h, f, self.schedule.targets[target], command, pressure,
                      lateness > 0.0, trial, stage))

    def _status_extra(self) -> tuple:
        """(force, target, trial, stage) of the tick: what the status line shows on a rig."""
        h, f, target, trial, stage = self._tick
        return f, self.schedule.targets[target], trial, stage


def write_empty_sensed_log(path) -> None:
    """Write a rig's log of no ticks, with its columns.

    Return a rig's log of no ticks, with its columns (a stream on a rig that stopped before its
    first tick).
    """
    SensedWorld.write_empty(path)


def run_sensed_stream(driver: RegulatorDriver, controller: ForceController, law: ControlLaw,
                      schedule: Schedule, rate_hz: float = 100.0,
                      log_path: str | os.PathLike | None = None,
                      force_limit_n: float | None = None, clamp: bool = False,
                      vent_at_end: bool = True, clock: Callable[[], float] | None = None,
                      max_gap_s: float | None = None, status: Status | None = None,
                      closed_loop: bool = False, ceiling_pa: float | None = None,
                      view=None) -> StreamReport:
    """Stream on a rig.

    Each tick reads the sensors, then commands ``law`` at the measured height (and, on scored
    ticks, the measured force). Every way out vents, as :func:`run_stream`'s does; a force
    above the limit, a sensor fault or a plate outside the table stops the stream
    (StreamAborted, naming the sensor).

    Parameters
    ----------
    driver : ModbusDriver
        An open driver whose profile names both sensors.
    controller : ForceController
        The table's interpolant (its heights bound the plate's).
    law : ControlLaw
        ``command(t, height, force)``: OpenLoop, ClosedLoop, or one per target.
    schedule : SteadySchedule or a scene's
        ``ticks``, ``targets`` and ``at(k) -> (target index, trial, stage)``.
    rate_hz : float
        Ticks per second.
    log_path : str or path, optional
        The log (Parquet; SENSED_COLUMNS).
    force_limit_n : float, optional
        N (default: the table's largest force).
    clamp : bool
        Clamp a height outside the table instead of stopping.
    vent_at_end : bool
        Vent after a complete run too.
    clock : callable, optional
        Seconds (time.perf_counter by default).
    max_gap_s : float, optional
        s, the longest stall before the stream stops.
    status : callable, optional
        The live status line's callback, given a :class:`~controller.link.stream.TickStatus`
        with the measured force, the target, the trial and the stage.
    closed_loop : bool
        The law corrects on the measured force: its limits are watched.
    ceiling_pa : float, optional
        Pa, the chain's highest command (default: the regulator's full scale).
    view : LiveView, optional
        A live view following the log (link/stream.py's ``drive``).

    Returns
    -------
    StreamReport
    """
    import time
    from ..errors import InvalidSetting
    height, force = driver.sensor("height"), driver.sensor("force")
    if height is None or force is None:
        raise InvalidSetting(f"{driver.source}: streaming on a rig needs "
                             f"[inputs.{'height' if height is None else 'force'}] in the "
                             "device profile")
    profile = driver.profile
    if profile is None:
        raise InvalidSetting(f"{driver.source}: streaming on a rig needs the regulator's "
                             "profile (its read-back tolerance and range)")
    limit = controller.f_range[1] if force_limit_n is None else force_limit_n
    period = 1.0 / rate_hz
    model = ModelCheck(controller, period, profile.readback_tolerance_pa, force.scale,
                       height.scale, driver.readback_step_pa)
    saturation = SaturationCheck(period, profile.full_scale_pa if ceiling_pa is None
                                 else ceiling_pa, profile.resolution_pa) if closed_loop else None
    watch = SensorWatch(limit, period, model, saturation)
    world = SensedWorld(driver, controller, schedule, watch, schedule.ticks, clamp, status,
                         status_every=rate_hz / STATUS_HZ, readback=readback_watch(driver))
    world.duration = (schedule.ticks - 1) / rate_hz
    law.reset()
    return drive(driver, law, world, schedule.ticks, rate_hz, log_path, vent_at_end,
                 clock or time.perf_counter, max_gap_s, view=view)
