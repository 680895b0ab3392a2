"""An array's regulators behind one Modbus module: every channel in a tick's two exchanges.

Each tick writes every channel's command (one function 16 write for the
outputs whose registers follow one another, plan.write_runs) and then reads
every channel's inputs, the monitors and the sensors, one request per block
of contiguous registers (modbus_plan.read_blocks). The sensors read with the
monitors after a write are the next tick's readings, as the single
regulator's driver keeps them (modbus_driver.ModbusDriver).

Every reply is matched to its request by this package's master before a
value in it is used (modbus_master.py). A vent writes every channel's safe
output and then reads each channel's monitor back alone, so that a broken
channel cannot hide another's vent; it says which channels did not vent.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import DeviceError, InvalidSetting, NotVented, SensorFault
from ..link.driver import wait_vented
from ..link.modbus_driver import find_culprit, link_counts, patient, regulator_profile
from ..link.modbus_frames import Request
from ..link.modbus_line import open_line
from ..link.modbus_master import ModbusMaster
from ..link.modbus_plan import read_blocks
from .plan import write_runs


def wire_values(channels, pressures):
    """Return the pressures (Pa) of the counts each channel's output will be written."""
    return np.array([c.device.pressure_of_output(c.device.counts_for(float(p)))
                     for c, p in zip(channels, pressures)])


class ArrayDriver:
    """The regulators and sensors of an array profile's channels on one module.

    Parameters
    ----------
    port : str
        A serial device or pseudo-terminal, ``socket://HOST:PORT`` (RTU over TCP) or
        ``tcp://HOST:PORT`` (Modbus TCP).
    array : ArrayProfile
        The channels and their registers.
    timeout_s : float
        s, how long a reply may take.
    retries : int
        How often a request without a valid answer is sent again.
    unit_id : int, optional
        The module's unit id (default: the profile's).
    base_profile : RegulatorProfile, optional
        The regulators' datasheet figures (default: the K8P's).
    """

    def __init__(self, port, array, timeout_s: float = 0.05, retries: int = 2, unit_id=None,
                 base_profile=None) -> None:
        from ..control.datasheet import K8P
        self.array = array
        self.channels = array.channels
        module = array.module
        self.unit = module.unit_id if unit_id is None else int(unit_id)
        if not 1 <= self.unit <= 247:
            raise InvalidSetting(f"unit id {unit_id!r}: 1 to 247")
        base = K8P if base_profile is None else base_profile
        self.profiles = [regulator_profile(c.device, base) for c in self.channels]
        self.port = port
        self.line = open_line(port, module)
        self.master = ModbusMaster(self.line, timeout_s, retries, echo=module.echo)
        self._runs = write_runs(self.channels)
        self._blocks = read_blocks(array.inputs(sensors=True))
        self._fresh: dict = {}  # sensors read after the last write, not yet used
        self._monitor_blocks = [b for b in self._blocks
                                if any(m[0].endswith(".monitor") for m in b.members)]

    @property
    def source(self) -> str:
        """The array profile's path."""
        return self.array.path

    @property
    def names(self) -> tuple:
        """The channels' names."""
        return self.array.names

    # ------------------------------------------------------------- requests
    def _write_counts(self, counts, every: bool = False) -> None:
        """Write the runs' counts; with ``every``, each run even after one fails (a vent)."""
        failed = None
        for run in self._runs:
            values = [counts[k] for k in run.channels]
            try:
                self.master.transact(Request.write(self.unit, run.function, run.address,
                                                   values))
            except Exception as exc:
                if not every:
                    raise
                failed = failed or exc
        if failed is not None:
            raise failed

    def _read_block(self, block):
        request = Request.read(self.unit, block.function, block.address, block.quantity)
        try:
            reply = self.master.transact(request)
        except DeviceError as exc:
            raise self._fault_of(block, exc) from None
        return block.split(request.registers(reply))

    def _fault_of(self, block, exc):
        """Return the error an exception reply to a block's read means, naming the input.

        A module's broken input channel fails every read that includes it: the block is read
        input by input to find it (a sensor's is a SensorFault naming its channel).
        """
        culprit, error = find_culprit(self.master, self.unit, block, exc)
        if culprit is None:
            return error
        channel, _, what = culprit.partition(".")
        if what == "monitor":
            fault = DeviceError(f"channel {channel!r}: monitor input: {error}")
            fault.code = getattr(error, "code", None)
            return fault
        return SensorFault(f"channel {channel!r}: {what} sensor: {error}")

    def _read_inputs(self):
        """Read every block; return the monitors' pressures (Pa), the sensors kept."""
        registers: dict = {}
        for block in self._blocks:
            registers.update(self._read_block(block))
        self._fresh = {k: v for k, v in registers.items() if not k.endswith(".monitor")}
        out = np.empty(len(self.channels))
        for k, c in enumerate(self.channels):
            d = c.device
            out[k] = d.pressure_of_input(registers[f"{c.name}.monitor"][0]) if d.has_input \
                else math.nan
        return out

    # ------------------------------------------------------------- the regulators
    def identify(self) -> str:
        """Return the module and its channels; one real exchange proves it answers."""
        self._read_inputs()
        framing = "Modbus TCP" if self.line.framing == "tcp" else "Modbus RTU"
        return (f"{self.array.name},unit {self.unit},{len(self.channels)} channels "
                f"({', '.join(self.names)}),{framing}")

    def counts_for(self, pressures):
        """Return each channel's output counts for its pressure (Pa), rounded down."""
        return [c.device.counts_for(float(p)) for c, p in zip(self.channels, pressures)]

    def wire_values(self, pressures):
        """Return the pressures (Pa) of the counts the module will be written."""
        return wire_values(self.channels, pressures)

    def set_pressures(self, pressures):
        """Write every channel's command and read every input back: the monitors, in Pa.

        A channel without a monitor input gives the pressure of its command.
        """
        pressures = np.asarray(pressures, dtype=float)
        for c, p, prof in zip(self.channels, pressures, self.profiles):
            if not (math.isfinite(p) and 0.0 <= p <= prof.full_scale_pa):
                raise InvalidSetting(f"channel {c.name!r}: set_pressure({p!r} Pa): outside "
                                     f"the device range [0, {prof.full_scale_pa:g}] Pa")
        counts = self.counts_for(pressures)
        self._write_counts(counts)
        out = self._read_inputs()
        for k, c in enumerate(self.channels):
            if not c.device.has_input:
                out[k] = c.device.pressure_of_output(counts[k])
        return out

    def read_sensors(self):
        """Return every channel's sensors: ``{channel: {name: value}}`` (m, N).

        From the read that followed the last write where there was one, else read now.

        Raises
        ------
        SensorFault
            A reading outside its sensor's range, or a Modbus exception on its register,
            naming the channel and the sensor.
        """
        fresh, self._fresh = self._fresh, {}
        if not fresh:
            for block in self._blocks:
                fresh.update(self._read_block(block))
        out = {}
        for c in self.channels:
            values = {}
            for s in c.device.sensors:
                value = s.value(s.decode(fresh[f"{c.name}.{s.name}"]))
                if not s.in_range(value):
                    raise SensorFault(f"channel {c.name!r}: {s.out_of_range(value)}")
                values[s.name] = value
            out[c.name] = values
        return out

    def vent(self) -> None:
        """Write every channel's safe output, then read each channel's monitor back alone.

        NotVented naming every channel that does not read as vented within its regulator's
        vent time (or whose output register does not hold its safe counts, without a
        monitor). Each exchange has VENT_PATIENCE_S of retries (a held-up link's late
        replies are matched to their requests, never taken for the vent's).
        """
        with patient(self.master):
            self._write_counts([c.device.out_safe_counts for c in self.channels], every=True)
            bad = []
            for c, prof in zip(self.channels, self.profiles):
                try:
                    self._confirm_vented(c, prof)
                except NotVented as exc:
                    bad.append(f"channel {c.name!r}: {exc}")
        if bad:
            raise NotVented("; ".join(bad))

    def _confirm_vented(self, channel, profile):
        d = channel.device
        if not d.has_input:
            request = Request.read(self.unit, 3, d.out_register, 1)
            counts = request.registers(self.master.transact(request))[0]
            if d.pressure_of_output(counts) > profile.vented_pa:
                raise NotVented(f"output register {d.out_register} reads {counts} counts after "
                                f"a write of the safe {d.out_safe_counts}")
            return
        def monitor():
            request = Request.read(self.unit, d.in_function, d.in_register, 1)
            return d.pressure_of_input(request.registers(self.master.transact(request))[0])
        wait_vented(monitor, profile, "its monitor", lead="")

    @property
    def link_counts(self):
        """What the line brought that was not an answer (modbus_driver.link_counts)."""
        return link_counts(self.master)

    def close(self) -> None:
        """Close the line."""
        self.line.close()

    def __enter__(self):
        """Enter the driver's context; leaving it closes the line."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the line, whatever ended the block."""
        self.close()
