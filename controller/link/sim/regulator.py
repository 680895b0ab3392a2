"""A simulated proportional pressure regulator (modelled on the Camozzi K8P).

The device physics, usable in-process (the replay) or behind a wire (device.SimulatedDevice adds
the watchdog and faults; ascii_server and modbus_module put it on a real port).
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from ...errors import InvalidSetting
from ...plant.effects import REGULATOR_EFFECTS, regulator_figures

if TYPE_CHECKING:
    from ...control.datasheet import RegulatorProfile

ALL_EFFECTS = REGULATOR_EFFECTS  # ("lag", "dead_band", "hysteresis", "repeatability")


class RegulatorModel:
    """Output pressure of the regulator over time.

    profile: the RegulatorProfile whose figures the effects use (``K8P``);
    seed: the repeatability's random seed. effects: the subset of ALL_EFFECTS to simulate (none: the output equals
    the command at once). lag: first order, time constant response_time_s;
    dead_band: no correction while |target - output| <= dead_band_pa;
    hysteresis: the command acts through a play of width hysteresis_pa;
    repeatability: each new command settles with an offset drawn from
    N(0, repeatability_pa) (seeded; drawn only when the effect is on).
    """

    def __init__(self, profile: RegulatorProfile, effects: Iterable[str] = ALL_EFFECTS,
                 seed: int | list[int] = 0) -> None:
        try:
            regulator_figures(profile, effects)
        except ValueError as exc:
            raise InvalidSetting(str(exc)) from None
        self.effects = frozenset(effects)
        self.profile = profile  # sets the effects' figures (the registry's profile fields)
        self.rng = np.random.default_rng(seed) if self.repeatability_pa > 0.0 else None
        self.output = 0.0
        self.command = 0.0
        self._played = 0.0  # the command after the hysteresis play
        self._target = 0.0
        self._t = None
        self.vented = True
        # the air's mass balance in place of the lag (controller/plant/pneumatics.py):
        # a Pneumatics plant, with the plate's height and speed where it needs them
        self.pneumatics = None
        self.plate_height: float | None = None
        self.plate_speed = 0.0

    @property
    def profile(self) -> RegulatorProfile:
        """The RegulatorProfile whose figures the effects act with."""
        return self._profile

    @profile.setter
    def profile(self, profile: RegulatorProfile) -> None:
        self._profile = profile
        # an effect that is off acts with 0: no lag, no band, no play, no scatter
        figures = regulator_figures(profile, self.effects)
        self.response_time_s = figures["response_time_s"]
        self.dead_band_pa = figures["dead_band_pa"]
        self.hysteresis_pa = figures["hysteresis_pa"]
        self.repeatability_pa = figures["repeatability_pa"]

    @property
    def _dynamic(self):
        return self.response_time_s > 0.0 or self.pneumatics is not None

    def _advance(self, t) -> None:
        if self._t is None:
            self._t = t
        dt = max(t - self._t, 0.0)
        self._t = t
        if self.pneumatics is not None:
            if dt > 0.0:
                self.pneumatics.advance(self._target, dt, self.plate_height, self.plate_speed,
                                        fast=True)
            self.output = self.pneumatics.p
            return
        err = self.output - self._target
        if self.response_time_s <= 0.0:
            new = 0.0
        elif dt == 0.0:
            new = err  # (exp(-0.0) is 1.0: the same number, without the call)
        else:
            new = err * math.exp(-dt / self.response_time_s)
        db = self.dead_band_pa
        if db > 0.0 and not self.vented:
            if abs(err) <= db:
                new = err  # inside the dead band: no correction
            elif abs(new) < db:
                new = math.copysign(db, err)  # correction stops at the band's edge
        self.output = self._target + new

    def set(self, pressure_pa: float, t: float) -> float:
        """Command ``pressure_pa`` (Pa) at time ``t`` (s); the output then (Pa)."""
        self._advance(t)
        self.command = pressure_pa
        self.vented = False
        played = pressure_pa
        if self.hysteresis_pa > 0.0:
            half = 0.5 * self.hysteresis_pa
            played = min(max(self._played, pressure_pa - half), pressure_pa + half)
        self._played = played
        offset = self.rng.normal(0.0, self.repeatability_pa) if self.rng is not None else 0.0
        self._target = min(max(played + offset, 0.0), self.profile.full_scale_pa)
        if not self._dynamic and self.dead_band_pa <= 0.0:
            self.output = self._target
        return self.read(t)

    def read(self, t: float) -> float:
        """Return the output pressure (Pa) at time ``t`` (s)."""
        self._advance(t)
        return self.output

    def vent(self, t: float) -> None:
        """Vent at time ``t`` (s): the target goes to 0 (with the lag, the output follows)."""
        self._advance(t)
        self.command = 0.0
        self._played = 0.0
        self._target = 0.0
        self.vented = True
        if not self._dynamic:
            self.output = 0.0
