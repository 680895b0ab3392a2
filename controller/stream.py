"""Streaming setpoints at a fixed control rate, with logging and fault handling."""
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import serial

from membrane.io import atomic_write

from .errors import ProtocolError, StreamAborted  # noqa: F401
from .law import OpenLoop
from .loop import SPIN_S, ControlLoop, DriverPort  # noqa: F401

LOG_COLUMNS = ("t_s", "height_m", "force_target_n", "pressure_setpoint_pa",
               "pressure_readback_pa", "late")
MAX_RATE_HZ = 1000.0
DEVICE_FAULTS = (ProtocolError, serial.SerialException, OSError)


class HeightSource:
    """Plate height over time, linear between the points of a trajectory."""

    def __init__(self, t_s, height_m):
        t = np.asarray(t_s, dtype=float)
        h = np.asarray(height_m, dtype=float)
        if t.ndim != 1 or t.size < 2 or t.shape != h.shape:
            raise ValueError("a height trajectory needs at least two (t_s, height) points")
        if not (np.isfinite(t).all() and np.isfinite(h).all()):
            raise ValueError("the height trajectory has NaN or infinite values")
        if t[0] != 0.0 or not (np.diff(t) > 0).all():
            raise ValueError("t_s must start at 0 and increase strictly")
        if (h < 0).any():
            raise ValueError(f"negative height {h.min()!r} m in the trajectory")
        self.t, self.h = t, h
        self.duration = float(t[-1])

    def __call__(self, t):
        return float(np.interp(t, self.t, self.h))

    @classmethod
    def from_csv(cls, path):
        try:
            frame = pd.read_csv(path)
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: cannot read the heights CSV: {exc}") from None
        missing = {"t_s", "height_mm"} - set(frame.columns)
        if missing:
            raise ValueError(f"{path}: missing column(s) {sorted(missing)}; need t_s, height_mm")
        try:
            return cls(frame["t_s"].to_numpy(float), frame["height_mm"].to_numpy(float) * 1e-3)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None


@dataclass
class StreamReport:
    ticks: int
    late: int
    rate_hz: float
    max_lateness_s: float
    limited: dict = field(default_factory=dict)
    log: pd.DataFrame = None

    @property
    def late_fraction(self):
        return self.late / self.ticks if self.ticks else 0.0


class _StreamWorld:
    """What a stream observes (the height trajectory; no force sensor) and
    logs (every tick, with its lateness)."""

    def __init__(self, heights, force_n, n):
        self.heights, self.force_n = heights, force_n
        self.rows = {name: np.zeros(n, dtype=bool if name == "late" else float)
                     for name in LOG_COLUMNS}
        self.late = 0
        self.worst = 0.0
        self._h = 0.0

    def observe(self, k, t):
        self._h = self.heights(t)
        return self._h, math.nan

    def respond(self, k, t, command, pressure, lateness):
        is_late = lateness > 0.0
        self.late += is_late
        self.worst = max(self.worst, lateness)
        for name, value in zip(LOG_COLUMNS, (t, self._h, self.force_n, command, pressure,
                                             is_late)):
            self.rows[name][k] = value

    def log(self, n, path):
        frame = pd.DataFrame({name: self.rows[name][:n] for name in LOG_COLUMNS})
        if path:
            atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False),
                         suffix=".parquet")
        return frame


def run_stream(driver, controller, chain, heights, force_n, rate_hz=100.0, log_path=None,
               vent_at_end=True, clock=time.perf_counter):
    """Stream p0 = controller.pressure(h(t), F) through the setpoint chain to
    the driver at rate_hz for the trajectory's duration; log every tick.

    A tick is late when its exchange ends after its period. However the
    stream ends the regulator is vented (a complete run keeps its last
    command only with vent_at_end=False) and the ticks so far are logged; on
    a device fault StreamAborted says what happened: stale setpoints are
    never sent.
    """
    if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= MAX_RATE_HZ):
        raise ValueError(f"rate {rate_hz!r} Hz: must be in (0, {MAX_RATE_HZ:g}]")
    period = 1.0 / rate_hz
    n = int(math.floor(heights.duration * rate_hz + 1e-9)) + 1
    law = OpenLoop(controller, chain, force_n)
    law.reset()
    world = _StreamWorld(heights, force_n, n)
    loop = ControlLoop(law, DriverPort(driver), world, clock=clock, vent_errors=DEVICE_FAULTS)
    try:
        loop.run((k * period for k in range(n)), period, vent_at_end=vent_at_end)
    except DEVICE_FAULTS as exc:
        k = loop.ticks_done
        world.log(k, log_path)
        raise StreamAborted(f"stopped at tick {k} (t = {k * period:.3f} s): {exc}; "
                            f"{'vented the regulator' if loop.vented else 'could not vent'}; "
                            f"{k} ticks logged") from None
    except BaseException:
        world.log(loop.ticks_done, log_path)
        raise
    frame = world.log(n, log_path)
    return StreamReport(ticks=n, late=int(world.late), rate_hz=rate_hz,
                        max_lateness_s=max(world.worst, 0.0), limited=law.limited(), log=frame)
