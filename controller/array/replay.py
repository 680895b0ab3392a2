"""An array's replay: its stream against simulated channels, in process, on simulated time.

The same law and log as ``stream --array`` (array/stream.py's ArrayLaw and ArrayWorld),
against one simulated K8P a channel (link/sim/regulator.py, with the effects asked for) and
the channel's membrane as its plant (the force its sheet exerts at its chamber's pressure
and its plate's scheduled height), every tick computed as fast as it goes. With the shared
supply (the ``shared_supply`` effect) the regulators' outputs are no longer their own
first-order lags: every chamber fills from one manifold (plant/shared_supply.py), tick by
tick, so that channels filling together slow each other as they would on the rig.

The summary is the stream's per channel (array/stream.py's channel_summary), and the same
figures flat with the channel's name before each key (``thumb_max_rel_error``), which is
what a campaign's rows take.
"""
from __future__ import annotations

import math

import numpy as np

from ..control.loop import ControlLoop
from ..errors import InvalidSetting
from .stream import ArrayLaw, ArrayWorld, channel_summary

# RK4 substeps a local time constant for the shared supply's balance in a replay (its
# compiled kernel, kernels/shared_supply.py, the chambers' volumes tabulated): 8 where
# step --array takes 80; compared on the gripper's grasp in docs/arrays.md
REPLAY_SUBSTEPS = 8
# Assumed: a vented K8P (its safe, 0 V command) opens its exhaust fully, where a setpoint
# of a few pascals would leave its proportional valve nearly shut on the last of the air
VENT_SETPOINT_PA = -1e9
FLAT_KEYS = ("held_ticks", "max_abs_error_n", "mean_abs_error_n", "max_rel_error",
             "mean_rel_error")


class SimulatedArray:
    """An array's channels simulated in process: regulators, chambers, membranes.

    Parameters
    ----------
    array : ArrayProfile
        The channels (their scalings and membranes).
    schedule : ArraySchedule
        Every channel's plate height over time.
    effects : iterable of str
        The regulator effects each channel's K8P simulates (link/sim/regulator.py).
    seed : int
        The regulators' repeatability draws (channel k's seed is [seed, k]).
    shared_supply : dict, optional
        The ``shared_supply`` effect's figures: the chambers fill from one manifold (the
        regulators' lag replaced by the air's mass balance).
    pneumatics : PneumaticParameters, optional
        Each channel's valve, tubing and gas with the shared supply (default: the shipped
        devices/pneumatics_k8p.toml's figures, PneumaticParameters' defaults).
    p_max_pa : float
        Pa, the highest pressure a chamber's volume map needs (a quarter over the ceiling).
    substeps_per_tau : int, optional
        The shared supply's RK4 substeps a local time constant (REPLAY_SUBSTEPS).
    """

    def __init__(self, array, schedule, effects, seed: int = 0, shared_supply=None,
                 pneumatics=None, p_max_pa: float = 25e3,
                 substeps_per_tau: int | None = REPLAY_SUBSTEPS) -> None:
        import dataclasses

        from ..control.datasheet import K8P
        from ..link.modbus_driver import regulator_profile
        from ..link.sim.regulator import RegulatorModel
        from ..plant.friction import FrictionlessPlant
        self.array, self.schedule = array, schedule
        self.channels = array.channels
        self.names = array.names
        self.profiles = [regulator_profile(c.device, K8P) for c in self.channels]
        effects = tuple(effects)
        if shared_supply is not None:
            effects = tuple(e for e in effects if e != "lag")  # the mass balance replaces it
        self.models = [RegulatorModel(dataclasses.replace(K8P, full_scale_pa=p.full_scale_pa),
                                      effects, seed=[seed, k])
                       for k, p in enumerate(self.profiles)]
        self.membranes = array.membranes()
        self.plants = [FrictionlessPlant(m) for m in self.membranes]
        self.supply = None
        if shared_supply is not None:
            from ..plant.pneumatics import PneumaticParameters
            from ..plant.shared_supply import CompiledSharedSupply
            par = (pneumatics or PneumaticParameters()).check()
            heights = [(float(np.min(schedule.heights[n])), float(np.max(schedule.heights[n])))
                       for n in self.names]
            self.supply = CompiledSharedSupply([par] * len(self.channels), self.membranes,
                                               heights, p_max_pa, shared_supply,
                                               substeps_per_tau or REPLAY_SUBSTEPS)
        self.t = 0.0
        self.pressures = np.zeros(len(self.channels))

    def _heights(self, t):
        return [self.schedule.height(n, t) for n in self.names]

    def advance(self, t: float) -> None:
        """Bring every chamber to time ``t`` (s) toward its regulator's target."""
        dt = t - self.t
        if dt > 0.0 and self.supply is not None:
            targets = [VENT_SETPOINT_PA if m.vented else m.read(self.t)  # each regulator's
                       for m in self.models]
            self.supply.advance(targets, dt, self._heights(self.t))
            self.pressures = self.supply.pressures
        self.t = max(self.t, t)
        if self.supply is None:
            self.pressures = np.array([m.read(t) for m in self.models])

    def apply(self, commands, t: float):
        """Command every channel at ``t``; the pressures its monitors read (Pa)."""
        self.advance(t)
        for m, p in zip(self.models, commands):
            if p <= 0.0:
                m.vent(t)
            else:
                m.set(float(p), t)
        if self.supply is None:
            self.pressures = np.array([m.read(t) for m in self.models])
        return self.pressures.copy()

    def forces(self, t: float):
        """N, the force each sheet exerts at its chamber's pressure and scheduled height."""
        from membrane import MembraneError
        out = np.zeros(len(self.channels))
        for k, (plant, h) in enumerate(zip(self.plants, self._heights(t))):
            p = float(self.pressures[k])
            if p <= 0.0:
                continue
            try:
                out[k] = float(plant.force(h, p))
            except MembraneError:
                out[k] = 0.0
        return out


class _Port:
    """The simulated array as the control loop's port."""

    vents = "every channel"

    def __init__(self, sim, driver) -> None:
        self.sim, self.driver = sim, driver

    def wire_value(self, commands):
        """Return the commands as the module's counts carry them."""
        return self.driver.wire_values(commands)

    def apply(self, commands, t: float):
        """Command every channel; the pressures read back."""
        return self.sim.apply(commands, t)

    def vent(self) -> None:
        """Vent every channel (in process: at once)."""
        for m in self.sim.models:
            m.vent(self.sim.t)


class _SimDriver:
    """What ArrayWorld asks of a driver, from the simulated array on its own clock."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.channels = sim.channels
        self.profiles = sim.profiles
        self.t = 0.0

    def wire_values(self, pressures):
        from .driver import wire_values
        return wire_values(self.channels, pressures)

    def read_sensors(self):
        forces = self.sim.forces(self.sim.t)
        return {c.name: {"force": float(f)} for c, f in zip(self.channels, forces)
                if c.senses_force}


def run_array_replay(array, array_controller, chains, schedule, rate_hz: float,
                     closed_loop: bool = False, effects=(), seed: int = 0,
                     shared_supply=None, gains=None, substeps_per_tau=REPLAY_SUBSTEPS):
    """Replay an array's schedule in process; (the log, the summary).

    Parameters
    ----------
    array : ArrayProfile
    array_controller : ArrayController
        The channels' tables.
    chains : list of SetpointChain
        One a channel.
    schedule : ArraySchedule
        Every channel's target and plate height.
    rate_hz : float
        Ticks per second of simulated time.
    closed_loop : bool
        Each channel's PI on its (simulated) load cell.
    effects : iterable of str
        The K8P effects each regulator simulates.
    seed : int
        The regulators' draws.
    shared_supply : dict, optional
        The ``shared_supply`` effect's figures (None: each regulator its own lag).
    gains : list of (kp, ki), optional
        A channel's gains (default: derived, as the stream's).
    substeps_per_tau : int
        The shared supply's substeps a local time constant.
    """
    from ..control.law import ClosedLoop
    if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
        raise InvalidSetting(f"rate {rate_hz!r} Hz: must be in (0, 1000]")
    sim = SimulatedArray(array, schedule, effects, seed, shared_supply,
                         p_max_pa=1.25 * max(chain.ceiling_pa for chain in chains),
                         substeps_per_tau=substeps_per_tau)
    driver = _SimDriver(sim)
    period = 1.0 / rate_hz
    closed = None
    if closed_loop:
        from ..replay.assembly import closed_loop_gains
        missing = [c.name for c in array.channels if not c.senses_force]
        if missing:
            raise InvalidSetting(f"a closed loop needs every channel's load cell (channel "
                                 f"{missing[0]!r} has no [inputs.force])")
        closed = []
        for k, (c, fc, chain) in enumerate(zip(array.channels, array_controller.controllers,
                                               chains)):
            target = next((float(f) for f in schedule.forces[c.name] if f > 0.0), 0.1)
            kp, ki = (None, None) if gains is None else gains[k]
            kp, ki = closed_loop_gains(fc, schedule.height(c.name, 0.0), target,
                                       sim.profiles[k].response_time_s, period, kp, ki)
            closed.append(ClosedLoop(fc, chain, target, kp, ki))
    law = ArrayLaw(array_controller, chains, schedule, closed)
    n = schedule.ticks(rate_hz)
    world = ArrayWorld(driver, law, schedule, [None] * len(array.channels),
                       [None] * len(array.channels), n, sensors=closed_loop or any(
                           c.senses_force for c in array.channels), clamp=False)
    world.duration = schedule.duration
    law.reset()
    loop = ControlLoop(law, _Port(sim, driver), world, clock=None)
    loop.run((k * period for k in range(n)), period)
    frame = world.frame()
    per = channel_summary(frame, array.names, rate_hz)
    summary = {"channels": per, "rate_hz": rate_hz, "mode":
               "closed-loop" if closed_loop else "open-loop",
               "shared_supply": shared_supply, "ticks": int(len(frame))}
    for name, s in per.items():
        for key in FLAT_KEYS:
            summary[f"{name}_{key}"] = s[key]
    return frame, summary
