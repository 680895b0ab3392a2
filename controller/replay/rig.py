"""A simulated rig behind the Modbus module: what a replay simulates, served
over the wire (issue 27, item 2).

The module's output drives the simulated K8P as always; its inputs now
read the rig's sensors: a stage moves the plate along the scene's
trajectory (its trials, one after the other, from the first setpoint the
module receives), and the membrane model gives the force the sheet exerts
at the regulator's actual pressure and the stage's height. The scene's
effects act where they act in a replay: the regulator's own (lag, dead
band, hysteresis) in its model, supply noise on the pressure the sheet
feels, position and force noise on the sensors, friction in the plant.
"""
from __future__ import annotations

import math

import numpy as np

from .run import _at, build_effects, scene_plant, trajectory
from .scene import scene_membrane


class Rig:
    """The sensors' readings of a scene's rig, in time.

    Parameters
    ----------
    scene : dict
        From :func:`load_scene`.
    device : SimulatedDevice
        The module's regulator (its ``get()`` is the output pressure, its
        ``clock`` the time).
    profile : DeviceProfile
        The module's profile; its ``sensors`` say which registers read what.
    """

    def __init__(self, scene, device, profile):
        self.device, self.profile = device, profile
        self.t_pts, self.h_pts = trajectory(scene)
        self.trials = scene["run"]["trials"]
        membrane = scene_membrane(scene)
        self.plant = scene_plant(scene["effects"], membrane, scene["control"]["height"])
        built = build_effects(scene)
        self.height_noise = _at(built, "height_sensor")
        self.force_noise = _at(built, "force_sensor")
        self.supply_noise = _at(built, "supply")
        self.start = None  # the clock at the first setpoint: the stage starts then

    def started(self):
        """Called at each setpoint: the first starts the stage."""
        if self.start is None:
            self.start = self.device.clock()

    def height(self, now):
        """m, the stage's plate height at ``now``: the trajectory's start
        until the first setpoint, its trials one after another, then its end."""
        if self.start is None:
            return float(self.h_pts[0])
        elapsed = now - self.start
        duration = float(self.t_pts[-1])
        trial = int(elapsed // duration)
        if trial >= self.trials:
            return float(self.h_pts[-1])
        return float(np.interp(elapsed - trial * duration, self.t_pts, self.h_pts))

    def force(self, now):
        """N, the force the sheet exerts on the plate at ``now``."""
        from membrane import MembraneError
        p = self.device.get()
        if self.supply_noise is not None:
            p = max(p + self.supply_noise(now), 0.0)
        try:
            force = self.plant.force(self.height(now), p) if p > 0.0 else 0.0
        except MembraneError:  # no state holds the plate there: the sheet does not push it
            force = 0.0
        return force

    def read(self, function, register):
        """The counts a sensor's register shows now, or None if no sensor is there."""
        for sensor in self.profile.sensors:
            if (sensor.function, sensor.register) != (function, register):
                continue
            now = self.device.clock()
            if sensor.name == "height":
                value = self.height(now)
                if self.height_noise is not None:
                    value += self.height_noise()
            else:
                value = self.force(now)
                if self.force_noise is not None:
                    value += self.force_noise()
            return sensor.counts(value if math.isfinite(value) else sensor.low)
        return None


def build_rig(scene, settings):
    """The simulated module of ``settings`` (a SimSettings with a device
    profile naming both sensors) with the scene's regulator and rig behind
    it, ready to serve (controller.link.sim.serve.serve)."""
    import dataclasses

    from ..errors import InvalidSetting
    from ..link.modbus_driver import regulator_profile
    from ..link.register_map import load_profile
    from ..link.sim.modbus_module import build_module
    from ..link.sim.regulator import RegulatorModel
    from .run import _regulator_profile
    device = load_profile(settings.device_profile)
    missing = [name for name in ("height", "force") if device.sensor(name) is None]
    if missing:
        raise InvalidSetting(f"{device.path}: a rig needs [inputs.{missing[0]}] in the device "
                             "profile (the shipped generic_aio_rig has both)")
    profile, effects = _regulator_profile(scene["effects"])
    profile = dataclasses.replace(profile, full_scale_pa=regulator_profile(device).full_scale_pa)
    model = RegulatorModel(profile, effects, seed=scene["run"]["seed"])
    module = build_module(model, device, unit_id=settings.unit_id,
                          watchdog_s=settings.watchdog_s, garble_after=settings.garble_after,
                          stall_after=settings.stall_after, exit_after=settings.exit_after,
                          stuck_after=settings.stuck_after)
    module.rig = Rig(scene, module.device, device)
    return module
