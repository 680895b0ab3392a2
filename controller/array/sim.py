"""The simulated module of an array: one regulator, membrane, stage and sensors a channel.

    python cli.py regulator-sim --array devices/gripper3_rig.toml [--rig SCHEDULE.csv]

The module answers as the single regulator's simulated module does
(link/sim/modbus_module.py: its functions, exceptions, framing, watchdog and
ports), with every channel's registers: a write of a channel's output
commands that channel's simulated K8P, a read of its monitor input reads
that regulator's output, and on a rig (``--rig``) each channel's sensors
read its own stage and membrane: the stage holds the plate at the
schedule's ``<name>_height_mm`` (from the first setpoint the module receives,
all stages on one clock), and the channel's membrane model gives the force
its sheet exerts at its regulator's pressure there.

Faults, for tests of the array's safety: ``fault_channel`` names the channel
a sensor fault (rig.SensorFaultPlan: frozen, out-of-range, dead) or a stuck
regulator (``stuck_after``) acts on; the module-wide ones (garble_after,
stall_after, exit_after) act on every exchange.
"""
from __future__ import annotations

import math

from ..link.sim.device import SimulatedDevice
from ..link.sim.modbus_module import ModbusModule, fill_sensors
from ..replay.rig import SensorReadings, plant_force


class StageClock:
    """The stages' one clock: it starts at the module's first setpoint."""

    def __init__(self, clock) -> None:
        self.clock = clock
        self.start = None

    def started(self) -> None:
        """Note a setpoint: the first starts every stage."""
        if self.start is None:
            self.start = self.clock()

    def elapsed(self, now: float):
        """Give the seconds since the start, or None before it."""
        return None if self.start is None else now - self.start


# Assumed: each simulated input shows an analogue input's noise, Gaussian with this
# standard deviation in counts (a 0-10 V input read as 10000 counts carries a few mV
# of noise); a noise-free reading that settles exactly would pose as a frozen sensor to
# the model check, which takes a live input's jitter for granted (model_check.py).
SENSOR_NOISE_COUNTS = 2.0


class ChannelRig(SensorReadings):
    """One channel's stage, membrane and sensors.

    Parameters
    ----------
    channel : Channel
        Its registers (``device.sensors``) and membrane.
    device : SimulatedDevice
        Its regulator.
    schedule : ArraySchedule
        The stage's plate height over time (``<name>_height_mm``).
    clock : StageClock
        The stages' shared start.
    fault : SensorFaultPlan, optional
        A sensor fault on this channel.
    """

    def __init__(self, channel, device, schedule, clock, fault=None, seed=0) -> None:
        import numpy as np

        from ..plant.friction import FrictionlessPlant
        self.channel, self.device, self.schedule, self.clock = channel, device, schedule, clock
        self.fault = fault
        self.rng = np.random.default_rng(seed)
        self.membrane = channel.membrane.membrane()
        self.plant = FrictionlessPlant(self.membrane)
        self._frozen = None

    def height(self, now: float) -> float:
        """m, the stage's plate height at ``now``."""
        elapsed = self.clock.elapsed(now)
        return self.schedule.height(self.channel.name, 0.0 if elapsed is None else elapsed)

    def force(self, now: float) -> float:
        """N, the force the sheet exerts on the plate at ``now``."""
        return float(plant_force(self.plant, self.height(now), self.device.get()))

    @property
    def sensors(self):
        """The channel's sensors."""
        return self.channel.device.sensors

    def elapsed(self, now: float):
        """Give the seconds since the stages started, or None before."""
        return self.clock.elapsed(now)

    def reading(self, sensor, now: float) -> float:
        """Give the sensor's value at ``now``, an analogue input's noise on it."""
        value = self.height(now) if sensor.name == "height" else self.force(now)
        if math.isfinite(value):
            value += self.rng.normal(0.0, SENSOR_NOISE_COUNTS) * sensor.scale
        return value

    def restart(self) -> None:
        """Back to the start (a new client): the frozen reading forgotten."""
        self._frozen = None

    def prepare(self) -> None:
        """Solve the membrane once before the module answers (its kernels compiled)."""
        from membrane import MembraneError
        try:
            self.plant.force(self.schedule.height(self.channel.name, 0.0), 5e3)
        except MembraneError:
            pass


class ArrayRig:
    """Every channel's rig, as the server's loop sees one rig (prepare, started, restart)."""

    def __init__(self, rigs, clock) -> None:
        self.rigs, self.clock = rigs, clock

    def prepare(self, log) -> None:
        """Compile each membrane's kernels before serving (said once, if it compiles)."""
        from membrane.compile_cache import solver_cached
        if any(not solver_cached(r.membrane.material, r.membrane.contact, r.membrane.radius)
               for r in self.rigs):
            log("compiling the rig's membrane models for this processor (once; about 20 s on "
                "2 cores); serving when they are ready")
        for r in self.rigs:
            r.prepare()

    def started(self) -> None:
        """Note a setpoint (the first starts every stage)."""
        self.clock.started()

    def restart(self) -> None:
        """Every stage back to its start, waiting for the next first setpoint."""
        self.clock.start = None
        for r in self.rigs:
            r.restart()


class ArrayModule(ModbusModule):
    """The module's registers in front of one simulated regulator a channel.

    Parameters
    ----------
    array : ArrayProfile
        The channels and their registers.
    devices : list of SimulatedDevice
        One a channel, in the array's order.
    unit_id : int, optional
        The module's unit id (default: the profile's).
    garble_after : int, optional
        Replies fail their check after this many requests.
    line_echo : bool
        On a pseudo-terminal, the line echoes each request back.
    """

    def __init__(self, array, devices, unit_id=None, garble_after=None,
                 line_echo: bool = False) -> None:
        self.array, self.devices = array, list(devices)
        self.device = self.devices[0]  # the module's own faults count its requests
        self.profile = array.module  # the line: every channel's is the module's
        self.rig = None
        self.rigs: list = [None] * len(self.devices)
        self.unit = self.profile.unit_id if unit_id is None else unit_id
        self.garble_after, self.line_echo = garble_after, line_echo
        self.holding, self.input = {}, {}
        for c in array.channels:
            d = c.device
            self.holding[d.out_register] = d.out_safe_counts
            if d.has_input:
                self.input[d.in_register] = 0
            for s in d.sensors:
                block = self.input if s.function == 4 else self.holding
                for r in range(s.register, s.register + s.width):
                    block.setdefault(r, 0)
        self._channel_vents = [0] * len(self.devices)

    @property
    def counts(self):
        """The channels' output registers as the module holds them."""
        return [self.holding[c.device.out_register] for c in self.array.channels]

    def answer(self, unit: int, pdu: bytes):
        """Return the reply PDU to a request, or None (ModbusModule.answer).

        Every channel's regulator counts the request (a stuck regulator's fault times itself
        by them); the module's own faults are the first channel's device's.
        """
        for d in self.devices[1:]:  # (their stall and exit faults are None: the module's)
            d.admit()
        return super().answer(unit, pdu)

    def _fill(self, function, span, values) -> None:
        """Put every channel's monitor and its rig's sensors into a read's ``values``."""
        for c, device, rig in zip(self.array.channels, self.devices, self.rigs):
            d = c.device
            if d.has_input and function == d.in_function and d.in_register in values:
                values[d.in_register] = d.input_counts(device.get())
            if rig is not None:
                fill_sensors(rig, d.sensors, function, span, values)

    def _outputs(self, span):
        """(register, its largest counts) of each channel's output a write's ``span`` sets."""
        return [(c.device.out_register, c.device.out_max_counts) for c in self.array.channels
                if c.device.out_register in span]

    def _commanded(self, registers) -> None:
        """Command the regulators of the channels whose outputs ``registers`` wrote."""
        if self.rig is not None:
            self.rig.started()
        for c, device in zip(self.array.channels, self.devices):
            d = c.device
            if d.out_register not in registers:
                continue
            counts = self.holding[d.out_register]
            if counts <= d.out_safe_counts:
                device.vent()
            else:
                device.set(d.pressure_of_output(counts))

    def watchdog(self) -> None:
        """Each regulator's watchdog: its output to the safe counts when it has vented."""
        for k, (c, device) in enumerate(zip(self.array.channels, self.devices)):
            device.watchdog()
            if device.watchdog_vents != self._channel_vents[k]:
                self._channel_vents[k] = device.watchdog_vents
                self.holding[c.device.out_register] = c.device.out_safe_counts

    def disconnected(self) -> None:
        """Note that a TCP client went away: every channel's safe output (unless kept)."""
        for c, device in zip(self.array.channels, self.devices):
            device.disconnected()
            if device.disconnect_vent:
                self.holding[c.device.out_register] = c.device.out_safe_counts
        if self.rig is not None:
            self.rig.restart()


def build_array_module(array, models, schedule=None, fault=None, fault_channel=None,
                       unit_id=None, watchdog_s=None, garble_after=None, stall_after=None,
                       exit_after=None, stuck_after=None, line_echo: bool = False,
                       disconnect_vent: bool = True, state_log=None, seed: int = 0):
    """Return the simulated module of ``array``, one regulator ``models[k]`` a channel.

    ``schedule`` (an ArraySchedule with every channel's height): a rig on the sensors.
    ``fault`` (a SensorFaultPlan) and ``stuck_after`` act on ``fault_channel`` (a name;
    the first channel by default); ``state_log`` hears the first channel's device, and a
    ``.<name>`` before its suffix each other channel's; ``seed`` the sensors' noise's.
    """
    import os
    names = array.names
    faulted = names[0] if fault_channel is None else fault_channel
    devices = []
    for k, (c, model) in enumerate(zip(array.channels, models)):
        log = state_log
        if state_log and k > 0:
            stem, ext = os.path.splitext(state_log)
            log = f"{stem}.{c.name}{ext}"
        front = k == 0
        devices.append(SimulatedDevice(
            model, watchdog_s=c.device.watchdog_s if watchdog_s is None else watchdog_s,
            stall_after=stall_after if front else None, exit_after=exit_after if front else None,
            stuck_after=stuck_after if c.name == faulted else None,
            disconnect_vent=disconnect_vent, state_log=log))
    module = ArrayModule(array, devices, unit_id=unit_id, garble_after=garble_after,
                         line_echo=line_echo)
    if schedule is not None:
        clock = StageClock(devices[0].clock)
        module.rigs = [ChannelRig(c, d, schedule, clock, fault if c.name == faulted else None,
                                  seed=[seed, k])
                       for k, (c, d) in enumerate(zip(array.channels, devices))]
        module.rig = ArrayRig(module.rigs, clock)
    return module
