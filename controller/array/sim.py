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

With the shared supply (``--shared-supply``, the ``shared_supply`` effect), the
regulators' outputs are no longer their own lags: every chamber fills from one
manifold through its valve (the compiled balance, plant/shared_supply.py's
CompiledSharedSupply), at the heights the rig's stages hold, so that fingers
filling together slow each other behind the wire as in ``replay --array
--shared-supply``. A vented channel falls as the regulator's datasheet says
(SupplyBank).

Faults, for tests of the array's safety: ``fault_channel`` names the channel
a sensor fault (rig.SensorFaultPlan: frozen, out-of-range, dead) or a stuck
regulator (``stuck_after``) acts on; the module-wide ones (garble_after,
stall_after, exit_after) act on every exchange.
"""
from __future__ import annotations

import math

import numpy as np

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


class SupplyBank:
    """Every channel's chamber on one manifold, as the module's regulators read them.

    Each regulator (SuppliedRegulator) asks the bank for its chamber's pressure at a time;
    the bank brings every chamber to that time at once, toward each regulator's target,
    the plates at the heights ``heights(t)`` gives (the rig's stages).

    A vented channel falls as its datasheet's first-order vent (``vent_tau_s``, the
    response time the stream's vent check rests on, RegulatorProfile.vent_time_s), not
    through the balance's exhaust. Both are assumed; they disagree near 0 Pa, where a
    compliant membrane's capacity is large (V grows like p^(1/3)): the balance's fully
    open exhaust (PneumaticParameters' 0.05 dm^3/(s bar), assumed) took 0.55 s to bring the
    thumb from 10 kPa below 100 Pa, where the datasheet's lag takes 0.14 s. Until a
    datasheet settles the vent with a load on it, the simulator takes the datasheet's.
    """

    def __init__(self, supply, heights, vent_tau_s: float) -> None:
        self.supply, self.heights, self.vent_tau_s = supply, heights, float(vent_tau_s)
        self.regulators: list = []
        self.t: float | None = None

    def pressure(self, k: int, t: float) -> float:
        """Give channel k's chamber pressure (Pa) at time ``t`` (s), every chamber there."""
        if self.t is None:
            self.t = t
        dt = t - self.t
        if dt > 0.0:
            before = self.supply.state[1:].copy()
            vented = [r.vented for r in self.regulators]
            # a vented chamber holds in the balance (its setpoint its pressure: the valve
            # shut) and falls by its own lag after
            targets = [float(p) if v else r.balance_target
                       for r, p, v in zip(self.regulators, before, vented)]
            self.supply.advance(targets, dt, self.heights(self.t))
            fall = math.exp(-dt / self.vent_tau_s) if self.vent_tau_s > 0.0 else 0.0
            for j, v in enumerate(vented):
                if v:
                    self.supply.state[j + 1] = before[j] * fall
            self.t = t
        return float(self.supply.state[k + 1])


def supplied_regulators(models, bank: SupplyBank):
    """Give each of ``models`` as a SuppliedRegulator on ``bank`` (its figures, its seed)."""
    regulators = [SuppliedRegulator(m, bank, k) for k, m in enumerate(models)]
    bank.regulators = regulators
    return regulators


class SuppliedRegulator:
    """A simulated K8P whose output is its chamber's pressure on the shared supply.

    Its command passes the model's hysteresis and repeatability (``model``, a
    RegulatorModel whose lag and dead band the balance's valve replaces); its output is what
    the bank's balance gives its chamber (channel ``k``).
    """

    def __init__(self, model, bank: SupplyBank, k: int) -> None:
        self.model, self.bank, self.k = model, bank, k

    @property
    def profile(self):
        """The regulator's figures (RegulatorModel.profile)."""
        return self.model.profile

    @property
    def vented(self) -> bool:
        """Whether the regulator is vented (its safe command)."""
        return self.model.vented

    @property
    def balance_target(self) -> float:
        """Pa, the setpoint the balance's valve steers toward."""
        return float(self.model._target)

    def set(self, pressure_pa: float, t: float) -> float:
        """Command ``pressure_pa`` (Pa) at ``t`` (s); the output then."""
        out = self.read(t)  # the chambers brought to t under the old command
        self.model.set(pressure_pa, t)
        return out

    def read(self, t: float) -> float:
        """Return the chamber's pressure (Pa) at ``t`` (s)."""
        return self.bank.pressure(self.k, t)

    def vent(self, t: float) -> None:
        """Vent at ``t`` (s): the chamber falls by the datasheet's lag from here."""
        self.read(t)
        self.model.vent(t)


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
                       disconnect_vent: bool = True, state_log=None, seed: int = 0,
                       shared_supply=None, pneumatics=None):
    """Return the simulated module of ``array``, one regulator ``models[k]`` a channel.

    ``schedule`` (an ArraySchedule with every channel's height): a rig on the sensors.
    ``fault`` (a SensorFaultPlan) and ``stuck_after`` act on ``fault_channel`` (a name;
    the first channel by default); ``state_log`` hears the first channel's device, and a
    ``.<name>`` before its suffix each other channel's; ``seed`` the sensors' noise's.
    ``shared_supply`` (the effect's figures; needs ``schedule`` for the plates' heights):
    every chamber fills from one manifold (SupplyBank), each channel's valve and tubing
    ``pneumatics`` (PneumaticParameters; its defaults, the shipped K8P's, if None).
    """
    import os
    names = array.names
    bank = None
    if shared_supply is not None:
        if schedule is None:
            raise ValueError("the shared supply needs the plates' heights: a rig's schedule")
        bank = _supply_bank(array, schedule, shared_supply, pneumatics,
                            min(m.profile.response_time_s for m in models))
        models = supplied_regulators(models, bank)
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
        if bank is not None:
            rigs = module.rigs
            bank.heights = lambda t: [r.height(t) for r in rigs]
    return module


def _supply_bank(array, schedule, figures, pneumatics, vent_tau_s: float) -> SupplyBank:
    """Give the shared supply's balance for ``array``.

    Its volume tables over the schedule's heights, to 25 kPa (a quarter over the stream's
    20 kPa ceiling, as the replay's).
    """
    from ..plant.pneumatics import PneumaticParameters
    from ..plant.shared_supply import CompiledSharedSupply
    par = (pneumatics or PneumaticParameters()).check()
    heights = [(float(np.min(schedule.heights[n])), float(np.max(schedule.heights[n])))
               for n in array.names]
    supply = CompiledSharedSupply([par] * len(array.channels), array.membranes(), heights,
                                  25e3, figures)
    supply.warm()  # compiled before the module serves: its first reply is on time
    return SupplyBank(supply, lambda t: [h for h, _ in heights], vent_tau_s)
