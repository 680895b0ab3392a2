"""A simulated rig behind the Modbus module.

What a replay simulates, served over the wire (issue 27, item 2).

The module's output drives the simulated K8P as always; its inputs now
read the rig's sensors: a stage moves the plate along the scene's
trajectory (its trials, one after the other, from the first setpoint the
module receives), and the membrane model gives the force the sheet exerts
at the regulator's actual pressure and the stage's height. The scene's
effects act where they act in a replay: the regulator's own (lag, dead
band, hysteresis) in its model, supply noise on the pressure the sheet
feels, position and force noise on the sensors, friction in the plant.
The stage keeps the replay's clock (timeline.SceneTimeline): for each
target, settle_s at the start, then the trials.

A sensor fault can be injected (``--sensor-fault SENSOR:KIND
--fault-after-s T``, T from the first setpoint): ``frozen``, the register
keeps the counts it showed then; ``out-of-range``, it shows the register's
extreme outside the sensor's range; ``dead``, the module answers a read of
it with Modbus exception 4 (device failure), as a module with a broken
input channel does.
"""
from __future__ import annotations

import math
from typing import Any

from ..plant.effects import effect_seed
from .assembly import regulator_of, scene_plant, stage_effects
from .timeline import SceneTimeline

# Pa: a pressure far below any contact at a rig's heights (the default sheet's free apex
# rises 0.4 mm under it), to compile the route of a sheet below the plate (Rig.prepare)
NO_CONTACT_PA = 1.0


def plant_force(plant, height: float, pressure: float) -> float:
    """N, the force a plant's sheet exerts on a plate at ``height`` under ``pressure``.

    0 where no pressure acts, or where no state holds the plate there (the sheet does not
    push it).
    """
    from membrane import MembraneError
    if pressure <= 0.0:
        return 0.0
    try:
        return plant.force(height, pressure)
    except MembraneError:
        return 0.0


class SensorReadings:
    """What a simulated rig's inputs show: its sensors' readings, an injected fault's effect.

    A rig gives ``device`` (its regulator, whose ``clock`` is the time), ``fault`` (a
    SensorFaultPlan or None), ``sensors`` (its SensorInputs), ``_frozen`` (the counts a
    frozen sensor keeps), ``elapsed(now)`` (s since its stage started, None before) and
    ``reading(sensor, now)`` (the sensor's value, in its unit, noise included).
    """

    device: Any
    fault: Any
    _frozen: Any

    @property
    def sensors(self):
        """The rig's sensors (SensorInput), as its profile names them."""
        raise NotImplementedError

    def elapsed(self, now: float):
        """Give the seconds since the rig's stage started, or None before."""
        raise NotImplementedError

    def reading(self, sensor, now: float) -> float:
        """Give the sensor's value at ``now`` (its unit), noise included."""
        raise NotImplementedError

    def faulty(self, sensor, now: float):
        """Return the injected fault's kind if it acts on ``sensor`` at ``now``, else None."""
        f = self.fault
        elapsed = self.elapsed(now)
        if f is None or f.sensor != sensor.name or elapsed is None or elapsed < f.after_s:
            return None
        return f.kind

    def dead(self, function, register):
        """Whether the register is a dead sensor's (a read gets an exception)."""
        now = self.device.clock()
        return any(s.function == function and s.register <= register < s.register + s.width
                   and self.faulty(s, now) == "dead" for s in self.sensors)

    def read(self, sensor):
        """Return the raw number (counts, or a float32's value) the sensor's register shows now."""
        now = self.device.clock()
        kind = self.faulty(sensor, now)
        if kind == "out-of-range":
            return out_of_range_counts(sensor)
        if kind == "frozen" and self._frozen is not None:
            return self._frozen
        value = self.reading(sensor, now)
        counts = sensor.counts(value if math.isfinite(value) else sensor.low)
        if kind == "frozen":
            self._frozen = counts  # the last reading before the fault, kept
        return counts


class Rig(SensorReadings):
    """The sensors' readings of a scene's rig, in time.

    Parameters
    ----------
    scene : Scene
        From :func:`load_scene`.
    device : SimulatedDevice
        The module's regulator (its ``get()`` is the output pressure, its
        ``clock`` the time).
    profile : DeviceProfile
        The module's profile; its ``sensors`` say which registers read what.
    fault : SensorFaultPlan, optional
        A fault to inject.
    """

    def __init__(self, scene, device, profile, fault=None) -> None:
        self.device, self.profile = device, profile
        self.timeline = SceneTimeline(scene)
        self.fault = fault
        self._frozen = None  # the counts a frozen sensor keeps
        self.extra_force_n = 0.0  # N, a calibration mass's weight on the load cell
        membrane = self.plant_membrane = scene.membrane.membrane()
        self.plant = scene_plant(scene, membrane)
        effects = stage_effects(scene)
        self.height_noise = effects.height_sensor
        self.force_noise = effects.force_sensor
        self.supply_noise = effects.supply
        self.start = None  # the clock at the first setpoint: the stage starts then

    def restart(self) -> None:
        """Back to the start.

        The stage waits for the next first setpoint (and an injected fault times itself
        from that one).
        """
        self.start = None
        self._frozen = None

    def started(self) -> None:
        """Note a setpoint (called at each): the first starts the stage."""
        if self.start is None:
            self.start = self.device.clock()

    def height(self, now: float):
        """m, the stage's plate height at ``now``.

        The trajectory's start until the first setpoint, then the scene's run on its
        timeline.
        """
        if self.start is None:
            return float(self.timeline.h_pts[0])
        return self.timeline.height(now - self.start)

    def force(self, now: float):
        """N, the force the sheet exerts on the plate at ``now``."""
        p = self.device.get()
        if self.supply_noise is not None:
            p = max(p + self.supply_noise(now), 0.0)
        return plant_force(self.plant, self.height(now), p)

    @property
    def sensors(self):
        """The profile's sensors."""
        return self.profile.sensors

    def elapsed(self, now: float):
        """Give the seconds since the first setpoint, or None before it."""
        return None if self.start is None else now - self.start

    def reading(self, sensor, now: float) -> float:
        """Give the sensor's value at ``now``, the scene's noise on it."""
        if sensor.name == "height":
            value = self.height(now)
            if self.height_noise is not None:
                value += self.height_noise()
            return value
        value = self.force(now) + self.extra_force_n
        if self.force_noise is not None:
            value += self.force_noise()
        return value

    def prepare(self, log) -> None:
        """Solve the membrane once, before the module answers anything.

        On a fresh install that compiles the model's kernels (tens of seconds), which
        inside the first request made every client time out.
        """
        from membrane.compile_cache import solver_cached
        if not solver_cached(self.plant_membrane.material, self.plant_membrane.contact,
                             self.plant_membrane.radius):
            log("compiling the rig's membrane model for this processor (once; about 20 s on "
                "2 cores); serving when it is ready")
        from membrane import MembraneError
        h0 = float(self.timeline.h_pts[0])
        try:
            self.plant.force(h0, 5e3)
        except MembraneError:
            pass
        # and the route of a sheet below the plate (a stream's first ticks, the regulator
        # still filling): its first compile inside a read, 12 s on an empty cache, made the
        # stream's first sensor read time out; on the membrane itself, the plant's own
        # state (a friction plant's sense of sliding) untouched
        for p in (NO_CONTACT_PA, 0.0):
            try:
                self.plant_membrane.force_for(h0, p, warn=False)
            except MembraneError:
                pass


FAULT_KINDS = ("frozen", "out-of-range", "dead")


class SensorFaultPlan:
    """A fault the rig injects.

    ``sensor`` ("height" or "force"), ``kind`` (FAULT_KINDS), ``after_s`` s from the first
    setpoint.

    Parameters
    ----------
    spec : str
        ``SENSOR:KIND``, as ``regulator-sim --sensor-fault`` takes it.
    after_s : float
        s, from the first setpoint.
    """

    def __init__(self, spec: str, after_s: float) -> None:
        from ..errors import InvalidSetting
        from ..link.sensors import SENSORS
        sensor, _, kind = str(spec).partition(":")
        if sensor not in SENSORS or kind not in FAULT_KINDS:
            raise InvalidSetting(f"--sensor-fault {spec!r}: SENSOR:KIND with SENSOR one of "
                                 f"{', '.join(SENSORS)} and KIND one of {', '.join(FAULT_KINDS)}")
        if not (math.isfinite(after_s) and after_s >= 0.0):
            raise InvalidSetting(f"--fault-after-s {after_s!r}: must be finite and >= 0")
        self.sensor, self.kind, self.after_s = sensor, kind, float(after_s)


def out_of_range_counts(sensor):
    """Return the register's extreme furthest outside the sensor's range (a broken wire reads a rail)."""
    lo, hi = sensor.raw_range
    for counts in (hi, lo):
        if not sensor.in_range(sensor.value(counts)):
            return counts
    return None  # the range covers every count: refused where the fault is planned


def build_rig(scene, settings, fault=None):
    """Return the simulated module of ``settings`` with the scene's rig behind it.

    Return the simulated module of ``settings`` (a SimSettings with a device profile naming
    both sensors) with the scene's regulator and rig behind it, ready to serve
    (controller.link.sim.serve.serve).
    """
    import dataclasses

    from ..errors import InvalidSetting
    from ..link.modbus_driver import regulator_profile
    from ..link.register_map import load_profile
    from ..link.sim.modbus_module import build_module
    from ..link.sim.regulator import RegulatorModel
    device = load_profile(settings.device_profile)
    missing = [name for name in ("height", "force") if device.sensor(name) is None]
    if missing:
        raise InvalidSetting(f"{device.path}: a rig needs [inputs.{missing[0]}] in the device "
                             "profile (the shipped generic_aio_rig has both)")
    if fault is not None and fault.kind == "out-of-range" and \
            out_of_range_counts(device.sensor(fault.sensor)) is None:
        raise InvalidSetting(f"--sensor-fault {fault.sensor}:out-of-range: the {fault.sensor} "
                             "sensor's range covers every count its register can show")
    profile, effects = regulator_of(scene)
    profile = dataclasses.replace(profile, full_scale_pa=regulator_profile(device).full_scale_pa)
    model = RegulatorModel(profile, effects, seed=effect_seed(scene.run.seed, "repeatability"))
    module = build_module(model, device, unit_id=settings.unit_id,
                          watchdog_s=settings.watchdog_s, garble_after=settings.garble_after,
                          stall_after=settings.stall_after, exit_after=settings.exit_after,
                          stuck_after=settings.stuck_after, line_echo=settings.line_echo,
                          disconnect_vent=settings.disconnect_vent,
                          state_log=settings.state_log)
    module.rig = Rig(scene, module.device, device, fault)
    return module
