"""Replay of the paper's Experiment 2 (open-loop force control) from a scene.

The plate moves along the scene's trajectory; at every tick the controller
(the same ForceController and setpoint chain as streaming) turns the height
it sees into a pressure command; the regulator (in-process model, or the
simulator process over a pseudo-terminal) produces the actual pressure; the
plant, the membrane model itself (Membrane.force_for at the plate's actual
height and the regulator's actual pressure, never the controller's
interpolant), gives the force exerted; the force sensor reads it.

Time is simulated in-process (deterministic, as fast as the plant solves)
and real over the pseudo-terminal (the simulator keeps wall-clock time).
"""
from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from membrane.io import atomic_write, atomic_write_json

from ..errors import Terminated
from ..control.loop import ControlLoop, DriverPort
from ..link.sim.in_process import InProcessRegulator, pty_regulator
from ..link.sim.regulator import RegulatorModel
from .assembly import (CEILING_PA, check_targets, check_trajectory, feed_forward, regulator_of,
                       replay_chain, scene_controller, scene_law, scene_plant, scene_pneumatics,
                       stage_effects)
# the names a replay's callers took from here before the assembly moved out
from ..control.interpolant import ForceController  # noqa: F401
from .assembly import build_effects, scene_table  # noqa: F401
from ..plant.effects import effect_seed
from ..plant.friction import FrictionlessPlant
from .summary import summarise
from .timeline import stage_of as _stage, stages_of, trajectory  # noqa: F401 (re-exported)

if TYPE_CHECKING:
    from membrane import Membrane

    from .scene import Scene

COLUMNS = ("t_s", "trial", "stage", "height_m", "height_measured_m", "pressure_setpoint_pa",
           "pressure_pa", "force_target_n", "force_exerted_n", "force_measured_n")


class ReplayWorld:
    """The plant and the sensors of one target's run, as a control loop sees them.

    The plate follows the trajectory; the controller observes the measured height (clamped to
    the table) and the measured force; the plant, the membrane model (force_for at the actual
    height and the actual pressure), responds. ticks[k] is (trial, time within the trial) of
    tick k, or None for the ticks that settle the regulator at the start height: nothing is
    drawn, solved or logged there.
    """

    def __init__(self, membrane, fc, effects, t_pts, h_pts, ticks, force_n: float, rows, plant=None,
                 on_tick=None, on_height=None) -> None:
        self.membrane = membrane
        self.on_tick = on_tick  # called once a tick (a progress bar's update)
        self.on_height = on_height  # called with the plate's height and speed each tick
        self._h_prev: tuple[float, float] | None = None
        self.t_pts, self.h_pts = t_pts, h_pts
        self.ticks, self.force_n, self.rows = ticks, force_n, rows
        self.h_lo, self.h_hi = fc.query_range  # the heights the controller takes
        self.height_noise = effects.height_sensor
        self.force_noise = effects.force_sensor
        self.supply_noise = effects.supply
        self.plant = FrictionlessPlant(membrane) if plant is None else plant
        self.force_measured = math.nan  # nothing measured before the first logged tick
        self._tick: tuple | None = None
        # each logged tick's height on the trajectory and its stage, found once for all
        # ticks (the same np.interp and stage_of, by the array: a tenth of a tick's Python)
        logged = [k for k, tick in enumerate(ticks) if tick is not None]
        tl = np.array([ticks[k][1] for k in logged], dtype=float)
        self._height: list[float] = [math.nan] * len(ticks)  # (NaN, "": the settling ticks)
        self._stage: list[str] = [""] * len(ticks)
        for k, h, stage in zip(logged, np.interp(tl, t_pts, h_pts).tolist(),
                               stages_of(t_pts, h_pts, tl)):
            self._height[k], self._stage[k] = h, stage

    def observe(self, k: int, t: float):
        """Give the height the controller sees for tick ``k`` at time ``t``."""
        if self.ticks[k] is None:
            self._tick = None
            return min(max(self.h_pts[0], self.h_lo), self.h_hi), math.nan
        trial, tl = self.ticks[k]
        h = self._height[k]
        if self.on_height is not None:  # the pneumatics: the stage pumps air too
            speed = 0.0
            if self._h_prev is not None and tl > self._h_prev[1]:
                speed = (h - self._h_prev[0]) / (tl - self._h_prev[1])
            self.on_height(h, speed)
            self._h_prev = (h, tl)
        h_meas = h + self.height_noise() if self.height_noise is not None else h
        h_meas = min(max(h_meas, self.h_lo), self.h_hi)
        self._tick = (trial, tl, h, h_meas, self._stage[k])
        return h_meas, self.force_measured

    def respond(self, k: int, t: float, command: float, p, lateness: float) -> None:
        """Apply tick ``k`` at ``t``: the plant's force at the pressure ``p`` reached, logged."""
        if self.on_tick is not None:
            self.on_tick()
        if self._tick is None:
            return
        trial, tl, h, h_meas, stage = self._tick
        if self.supply_noise is not None:
            p = max(p + self.supply_noise(t), 0.0)
        force = self.plant.force(h, p)
        f_meas = force + self.force_noise() if self.force_noise is not None else force
        self.force_measured = f_meas
        for c, v in zip(COLUMNS, (t, trial, stage, h, h_meas, command, p, self.force_n, force,
                                  f_meas)):
            self.rows[c].append(v)


def _tick_times(scene, period, n_tick):
    """Return (times, ticks) of one target's run.

    Settling (ticks None), then every trial's ticks as (trial, time within the trial).
    """
    n_settle = int(round(scene.run.settle_s / period))
    times = [k * period for k in range(n_settle)]
    ticks = [None] * n_settle
    t_offset = n_settle * period
    local_t = np.arange(n_tick) * period
    for trial in range(1, scene.run.trials + 1):
        times.extend(t_offset + tl for tl in local_t)
        ticks.extend((trial, tl) for tl in local_t)
        t_offset += local_t[-1] + period
    return times, ticks


def run_replay(scene: Scene, log: Callable[[str], object] = print,
               table: str | os.PathLike | None = None, progress: bool | None = False,
               plant: Membrane | None = None) -> tuple[pd.DataFrame, dict]:
    """Replay a scene.

    The controller, the simulated regulator and sensors and the membrane model as the plant,
    tick by tick on simulated time.

    Parameters
    ----------
    scene : Scene
        From :func:`parse_scene` or :func:`load_scene`.
    log : callable
        Takes one line of progress text (print by default).
    table : str or os.PathLike, optional
        The controller's table, if the scene names none or another one.
    progress : bool or None
        A bar of ticks on stderr (None: if stderr is a terminal).
    plant : Membrane, optional
        The plant's membrane where it is not the scene's (a campaign's
        material drawn from a fit): the controller keeps the scene's
        membrane and table.

    Returns
    -------
    (pandas.DataFrame, dict)
        The time series (one row per logged tick) and the summary (per
        target: force_n, max_rel_error, mean_rel_error, hysteresis, stages).

    Raises
    ------
    SceneError
        The scene names no table and none is given, or a target the table
        does not reach.
    ReplayStopped
        Ctrl-C or SIGTERM, with the ticks so far.
    """
    rows, control = _replay_rows(scene, log, table, progress, plant)
    frame = _frame(rows)
    return frame, summarise(frame, scene, control)


def replay_summary(scene: Scene, table: str | os.PathLike | None = None,
                   plant: Membrane | None = None,
                   controller: ForceController | None = None) -> dict:
    """Replay a scene for its summary alone (a campaign's run): :func:`run_replay`'s summary.

    The same ticks, the same figures to the bit; the time series is summarised from its
    columns, never made a DataFrame (a tenth of a campaign's run went to building and
    grouping it). ``controller``: the scene's table's controller where the caller has it
    already (a campaign's worker, for the runs that share a table), checked to reach the
    scene's targets here as scene_controller checks its own.
    """
    if controller is not None:
        check_targets(scene, controller)
    rows, control = _replay_rows(scene, lambda line: None, table, False, plant, controller)
    return summarise(_logged(rows), scene, control)


def _replay_rows(scene, log, table, progress, plant, fc=None):
    """Run a replay's ticks: the logged columns by name, and each target's law."""
    membrane = scene.membrane.membrane()
    if fc is None:
        fc = scene_controller(scene, membrane, table)
    effects = stage_effects(scene)
    profile, reg_effects = regulator_of(scene)
    chain = replay_chain(scene, profile)
    t_pts, h_pts = trajectory(scene)
    check_trajectory(scene, fc, h_pts)
    period = scene.run.period_s
    n_tick = int(math.floor(t_pts[-1] / period + 1e-9)) + 1
    times, ticks = _tick_times(scene, period, n_tick)
    rows: dict[str, list] = {c: [] for c in COLUMNS}
    control = {}  # per target: the law and its gains
    from membrane.progress import bar as progress_bar
    ticked = progress_bar(len(times) * len(scene.targets), "tick", progress)
    feed = feed_forward(scene, membrane, fc, log)
    truth = membrane if plant is None else plant
    volume = None
    if scene.effect("pneumatics") is not None:  # the membrane's volume, once for every target
        from ..plant.pneumatics import MembraneVolumeMap
        volume = MembraneVolumeMap(truth, CEILING_PA, float(min(h_pts)), float(max(h_pts)))
    try:
        for F in scene.targets:
            world = ReplayWorld(truth, fc, effects, t_pts, h_pts, ticks, F, rows,
                                scene_plant(scene, truth), on_tick=ticked.update)
            if feed is not fc:
                feed.reset()
            model = RegulatorModel(profile, reg_effects,
                                   seed=effect_seed(scene.run.seed, "repeatability"))
            law_profile = profile
            if volume is not None:
                model.pneumatics, law_profile = scene_pneumatics(
                    scene, volume, fc, F, h_pts, profile, reg_effects)
                model.plate_height = float(h_pts[0])

                def follow(h: float, speed, model=model) -> None:
                    model.plate_height, model.plate_speed = h, speed
                world.on_height = follow
            law = scene_law(scene, feed, fc, chain, F, law_profile, h_pts, period)
            control[F] = law  # recorded in the summary after the run
            if scene.run.regulator == "pty":
                with pty_regulator(profile, reg_effects,
                                   effect_seed(scene.run.seed, "repeatability")) as driver:
                    ControlLoop(law, DriverPort(driver), world, clock=time.perf_counter).run(
                        times, period)
            else:
                port = InProcessRegulator(model, latency=effects.link)
                ControlLoop(law, port, world).run(times, period)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: the loop has vented already
        frame = _frame(rows)
        try:
            summary = summarise(frame, scene, control) if len(frame) else None
        except (KeyError, ValueError, IndexError):  # too few ticks to summarise
            summary = None
        raise ReplayStopped(frame, summary, isinstance(exc, Terminated)) from None
    finally:
        ticked.close()
    return rows, control


def _logged(rows):
    """Give the columns up to the last tick logged whole (one interrupted while logged)."""
    n = min(len(v) for v in rows.values())
    return {c: v[:n] for c, v in rows.items()}


def _frame(rows):
    frame = pd.DataFrame(_logged(rows))
    frame["stage"] = frame["stage"].astype("category")
    return frame


class ReplayStopped(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a replay.

    The regulator was vented, and frame and summary hold the ticks so far (summary None if
    there are none).
    """

    def __init__(self, frame, summary, terminated) -> None:
        super().__init__("replay stopped")
        self.frame, self.summary, self.terminated = frame, summary, terminated


def write_outputs(frame, summary, out_dir) -> None:
    """Return the run's data.

    Timeseries.parquet and summary.json in out_dir (written whole or not at all; the command
    line adds the figures).
    """
    os.makedirs(out_dir, exist_ok=True)
    atomic_write(os.path.join(out_dir, "timeseries.parquet"),
                 lambda tmp: frame.to_parquet(tmp, index=False), suffix=".parquet")
    atomic_write_json(os.path.join(out_dir, "summary.json"), summary, indent=2)
