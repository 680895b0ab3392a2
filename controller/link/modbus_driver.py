"""The Modbus device path: the K8P behind an analogue I/O module.

The driver writes the command as the module's output counts (0-10 V, 4-20 mA
or whatever the profile's scaling says, on the regulator's command input)
and, where the module has an analogue input, reads the regulator's monitor
output back; on a rig it reads the height sensor and the load cell on the
module's other inputs. The register map is a DeviceProfile
(controller/link/register_map.py), never code. The port says the framing:

- a serial device or pseudo-terminal (``/dev/ttyUSB0``, ``/dev/pts/3``):
  Modbus RTU on an RS-485 line;
- ``socket://HOST:PORT``: RTU framing over TCP (an RTU-over-TCP gateway,
  as pyserial names it);
- ``tcp://HOST:PORT``: Modbus TCP (the MBAP header), an Ethernet module or
  a Modbus TCP gateway.

Requests go through this package's own master (modbus_master.py), which
checks every reply against its request before a value in it is used; the
tests check the master against pymodbus's server, and the simulated module
against other clients (docs/hardware.md, "Transports").

Every failure is a ProtocolError the stream ends safely on: no reply within
the timeout (DeviceTimeout), bytes that form no valid frame (GarbledReply),
frames that answer no request (MismatchedReply), a Modbus exception reply
(DeviceError, with the code's name; 5 and 6, acknowledge and device busy,
are sent again until the request's timeout has passed), the port gone
(PortVanished).
"""
import contextlib
import dataclasses
import math

from .driver import RegulatorDriver
from .modbus_frames import EXCEPTION_NAMES, Request  # noqa: F401  (re-exported names)
from .modbus_line import open_line
from .modbus_master import ModbusMaster
from .modbus_plan import read_blocks
from .register_map import DeviceProfile, load_profile
from ..control.datasheet import K8P, RegulatorProfile
from ..errors import DeviceError, GarbledReply, InvalidSetting, NotVented, SensorFault


# Assumed: a link slow enough to lose a reply (a module held up, a gateway
# queueing) answers within a second; the vent, the last exchange a stream
# makes, keeps trying that long before it reports that it could not vent.
VENT_PATIENCE_S = 1.0


def regulator_profile(device, base=K8P):
    """Return the regulator as the controller sees it through the module.

    The module's counts set the resolution, its scaling the full scale, its watchdog the
    stream's stall limit.
    """
    return dataclasses.replace(base, full_scale_pa=device.pressure_full_scale_pa,
                               resolution_pa=device.resolution_pa,
                               watchdog_s=device.watchdog_s)


def find_culprit(master, unit, block, exc):
    """Return (the input's name, its error) behind an exception reply to a block's read.

    A module's broken input channel fails every read that includes it, so a block of several
    inputs is read input by input to find the one; (None, exc) where none fails alone.
    """
    if len(block.members) == 1:
        return block.members[0][0], exc
    for name, offset, width in block.members:
        try:
            master.transact(Request.read(unit, block.function, block.address + offset, width))
        except DeviceError as own:
            return name, own
    return None, exc


@contextlib.contextmanager
def patient(master):
    """Give a vent's exchanges their own patience.

    Retried for VENT_PATIENCE_S, not the stream's few retries (the replies of a held-up link
    come late, and each is still matched to its request).
    """
    retries = master.retries
    master.retries = max(retries, math.ceil(VENT_PATIENCE_S / master.timeout_s))
    try:
        yield
    finally:
        master.retries = retries


def link_counts(master):
    """Give what the line brought that was not an answer.

    {"late": replies to earlier requests, "discarded": frames that answered nothing,
    "garbage_bytes": bytes that formed no frame, "exchanges": requests sent}, all discarded,
    never used.
    """
    return {"late": master.late, "discarded": master.discarded,
            "garbage_bytes": master.garbage_bytes, "exchanges": master.exchanges}


class ModbusDriver(RegulatorDriver):
    """A regulator behind a Modbus analogue I/O module.

    Parameters
    ----------
    port : str
        A serial device or pseudo-terminal, ``socket://HOST:PORT`` (RTU over
        TCP) or ``tcp://HOST:PORT`` (Modbus TCP).
    device : DeviceProfile or path
        The module's register map.
    timeout_s : float
        s, how long a reply may take.
    retries : int
        How often a request without a valid answer is sent again.
    unit_id : int, optional
        The module's unit id (default: the profile's).
    base_profile : RegulatorProfile
        The regulator's datasheet figures.
    merged : bool
        Read contiguous inputs in one request (False: one request an input,
        for benchmarks/link.py's baseline).
    """

    profile: RegulatorProfile  # (always set: the module's scaling of the K8P's figures)

    def __init__(self, port, device, timeout_s: float = 0.05, retries: int = 2, unit_id=None,
                 base_profile=K8P, merged: bool = True) -> None:
        self.device = device if isinstance(device, DeviceProfile) else load_profile(device)
        self.unit = self.device.unit_id if unit_id is None else int(unit_id)
        if not 1 <= self.unit <= 247:
            raise InvalidSetting(f"unit id {unit_id!r}: 1 to 247")
        self.profile = regulator_profile(self.device, base_profile)
        self.port = port
        self.line = open_line(port, self.device)
        self.master = ModbusMaster(self.line, timeout_s, retries, echo=self.device.echo)
        d = self.device
        # the inputs a tick reads: the block that holds the monitor is read
        # after every write, and the sensors in it kept for the next tick
        self._blocks = read_blocks(d.inputs(sensors=True), merged)
        self._monitor_block = next((b for b in self._blocks if b.holds("monitor")), None)
        self._fresh: dict = {}  # sensor registers read with the last monitor read, not yet used

    # ------------------------------------------------------------- requests
    def _read_block(self, block):
        """{input name: its registers} of one block's read."""
        request = Request.read(self.unit, block.function, block.address, block.quantity)
        try:
            reply = self.master.transact(request)
        except DeviceError as exc:
            raise self._fault_of(block, exc) from None
        return block.split(request.registers(reply))

    def _fault_of(self, block, exc):
        """Return the error an exception reply to a block's read means.

        A module's broken input channel fails every read that includes it, so a block of
        several inputs is read input by input to find the one: a sensor's is a SensorFault
        naming it, the monitor's stays a DeviceError.
        """
        culprit, error = find_culprit(self.master, self.unit, block, exc)
        if culprit is not None and culprit != "monitor":
            return SensorFault(f"{culprit} sensor: {error}")
        return error

    def _write(self, counts) -> None:
        d = self.device
        request = Request.write(self.unit, d.out_function, d.out_register, [counts])
        self.master.transact(request)

    def _read_monitor(self):
        """Return the monitor's pressure (Pa); the sensors read with it are kept."""
        registers = self._read_block(self._monitor_block)
        self._fresh = {name: regs for name, regs in registers.items() if name != "monitor"}
        return self.device.pressure_of_input(registers["monitor"][0])

    def _read_monitor_alone(self):
        """Return the monitor's pressure (Pa) from a read of its register alone.

        A vent's read-back depends on no sensor's channel.
        """
        d = self.device
        request = Request.read(self.unit, d.in_function, d.in_register, 1)
        return d.pressure_of_input(request.registers(self.master.transact(request))[0])

    def _read_output_register(self):
        d = self.device
        request = Request.read(self.unit, 3, d.out_register, 1)
        return request.registers(self.master.transact(request))[0]

    # ------------------------------------------------------------- the regulator
    def identify(self) -> str:
        """Return the module as the profile names it.

        One real exchange (a read of the monitor input, or of the output register) proves
        it answers.
        """
        d = self.device
        if d.has_input:
            self._read_monitor()
        else:
            self._read_output_register()
        framing = "Modbus TCP" if self.line.framing == "tcp" else "Modbus RTU"
        return f"{d.name},unit {self.unit},{self.profile.resolution_pa:.6g} Pa per count," \
               f"{framing}"

    def wire_value(self, pressure_pa: float):
        """Return the pressure of the counts the module will be written.

        Rounded down, never above the asked pressure.
        """
        return self.device.pressure_of_output(self.device.counts_for(pressure_pa))

    def set_pressure(self, pressure_pa: float):
        """Write the command's counts and read the monitor back: the pressure, in Pa."""
        if not (math.isfinite(pressure_pa) and 0.0 <= pressure_pa <= self.profile.full_scale_pa):
            raise InvalidSetting(f"set_pressure({pressure_pa!r} Pa): outside the device range "
                                 f"[0, {self.profile.full_scale_pa:g}] Pa")
        counts = self.device.counts_for(pressure_pa)
        self._write(counts)
        if self.device.has_input:
            return self._read_monitor()
        return self.device.pressure_of_output(counts)  # no monitor input: the command

    def read_pressure(self):
        """Read the monitor input: the output pressure, in Pa."""
        if not self.device.has_input:
            raise InvalidSetting(f"{self.device.path}: the profile has no [input] to read")
        return self._read_monitor()

    def vent(self):
        """Write the safe output and read it back.

        The regulator's monitor pressure until it reads as vented where the profile has an
        input, else the output register (NotVented if either does not). A late reply to an
        exchange the stream was stopped inside is never taken for the vent's: the master
        matches every reply to its request. The monitor is read alone, so that a broken
        sensor channel in its block cannot hide the vent.
        """
        d = self.device
        with patient(self.master):
            self._write(d.out_safe_counts)
            if d.has_input:
                self._confirm_vented(self._read_monitor_alone, "the regulator's monitor output")
                return
            counts = self._read_output_register()
        if d.pressure_of_output(counts) > self.profile.vented_pa:
            raise NotVented(f"vent: output register {d.out_register} reads {counts} counts "
                            f"after a write of the safe {d.out_safe_counts}")

    # ------------------------------------------------------------- a rig's sensors
    @property
    def sensors(self):
        """The profile's sensors (``[inputs.height]``, ``[inputs.force]``)."""
        return self.device.sensors

    @property
    def source(self):
        """The device profile's path."""
        return self.device.path

    @property
    def readback_step_pa(self):
        """Pa, one count of the monitor input (the command's resolution without one)."""
        d = self.device
        return d.pressure_of_input(1) - d.pressure_of_input(0) if d.has_input \
            else self.profile.resolution_pa

    def read_sensors(self):
        """Return the rig's sensors: ``{name: value}`` in m or N.

        Sensors in the monitor's block come from the read that followed the last write (the
        exchange a tick already makes), the others from their own blocks' reads.

        Raises
        ------
        SensorFault
            A reading outside the sensor's range, or a Modbus exception on its
            register, naming the sensor.
        InvalidSetting
            The profile names no sensors.
        """
        if not self.device.sensors:
            raise InvalidSetting(f"{self.device.path}: the profile names no [inputs.height] or "
                                 "[inputs.force]")
        registers = self._sensor_registers()
        out = {}
        for s in self.device.sensors:
            value = s.value(s.decode(registers[s.name]))
            if not s.in_range(value):
                raise SensorFault(s.out_of_range(value))
            out[s.name] = value
        return out

    def _sensor_registers(self):
        fresh, self._fresh = self._fresh, {}
        wanted = {s.name for s in self.device.sensors} - set(fresh)
        for block in self._blocks:
            names = {m[0] for m in block.members} & wanted
            if not names:
                continue
            fresh.update(self._read_block(block))
            wanted -= names
        return fresh

    def read_sensor_counts(self, sensor):
        """Return the raw number on a sensor's register(s).

        Decoded by its type (for calibration: before the profile's scale and offset).

        Parameters
        ----------
        sensor : SensorInput
            One of the profile's sensors.
        """
        request = Request.read(self.unit, sensor.function, sensor.register, sensor.width)
        try:
            reply = self.master.transact(request)
        except DeviceError as exc:
            raise SensorFault(f"{sensor.name} sensor: {exc}") from None
        return sensor.decode(request.registers(reply))

    @property
    def link_counts(self):
        """What the line brought that was not an answer (:func:`link_counts`)."""
        return link_counts(self.master)

    def close(self) -> None:
        """Close the line."""
        self.line.close()


__all__ = ["ModbusDriver", "regulator_profile", "EXCEPTION_NAMES", "GarbledReply"]
