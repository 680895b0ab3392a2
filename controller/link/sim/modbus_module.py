"""The simulated analogue I/O module, with the simulated K8P behind it.

    python cli.py regulator-sim --protocol modbus [--port pty|socket://HOST:PORT|tcp://HOST:PORT]

The module answers as a Modbus module does (Modbus Application Protocol
v1.1b3; serial line guide v1.02), on its own server written here:

- functions 3 and 4 read its holding and input registers, 6 and 16 write
  holding registers; any other function gets exception 01 (illegal
  function), a register it does not have exception 02, a quantity or value
  out of range exception 03;
- a write to unit 0 (broadcast) is executed and not answered; a request to
  another unit is not answered;
- on an RTU line a frame ends at 3.5 characters of silence, so a broken or
  unknown frame costs that frame only (and two frames that arrive together
  are taken apart by their lengths);
- its communication watchdog: no valid write for watchdog_s sets the output
  register to its safe counts, and the K8P vents (the same SimulatedDevice
  watchdog the ASCII simulator has); a TCP client that goes away vents it
  too.

Its output register drives the K8P's command (counts -> signal -> pressure,
by the device profile) and its input register reads the K8P's monitor
output; on a rig (controller/replay/rig.py) its other inputs read the stage
and the load cell.

Ports: on a pseudo-terminal the RS-485 line is two pseudo-terminals joined
by a relay that passes each chunk after its time on the wire at the
profile's baud (start, data, parity and stop bits per byte), optionally
echoing each chunk back as a 2-wire RS-485 adapter does; ``socket://`` is
RTU framing over TCP (an RTU-over-TCP gateway), ``tcp://`` Modbus TCP.

Faults, for tests of the controller's error handling: garble_after N
requests, replies fail their CRC (or, on Modbus TCP, their header);
stall_after N, the module stops answering; exit_after N, the simulator
quits and its port vanishes; stuck_after N, the regulator's output stops
following its command (a stuck valve, a lost supply), vents included, while
the module answers on.
"""
import os
import select
import socket
import struct
import sys
import threading
import time
import tty
from typing import Any

from ..modbus_frames import (BROADCAST, EXCEPTION_BIT, MBAP_HEADER, READ_MAX, WRITE_MAX,
                             request_length, rtu_frame, rtu_valid, tcp_frame, tcp_header)
from ..modbus_line import TCP_SCHEME, host_and_port, silence_s
from .device import SimulatedDevice

POLL_S = 0.005
ILLEGAL_FUNCTION, ILLEGAL_ADDRESS, ILLEGAL_VALUE, DEVICE_FAILURE = 1, 2, 3, 4


class ModbusModule:
    """The module's registers in front of a simulated device.

    The module's registers in front of a SimulatedDevice (the K8P model with its watchdog and
    faults).

    Parameters
    ----------
    device : SimulatedDevice
        The regulator behind the module.
    profile : DeviceProfile
        The register map.
    unit_id : int, optional
        The module's unit id (default: the profile's).
    garble_after : int, optional
        Replies fail their check after this many requests.
    line_echo : bool
        On a pseudo-terminal, the line echoes each request back.
    """

    CHANNELS = 8

    def __init__(self, device, profile, unit_id=None, garble_after=None,
                 line_echo: bool = False) -> None:
        self.device, self.profile = device, profile
        self.rig: Any = None  # a rig's sensors on the spare inputs (controller.replay.rig.Rig)
        self.unit = profile.unit_id if unit_id is None else unit_id
        self.garble_after = garble_after
        self.line_echo = line_echo
        p = profile
        # the module's channels, as many as fit below 65536, and the sensors' registers
        self.holding = {r: 0 for r in range(p.out_register,
                                            min(p.out_register + self.CHANNELS, 65536))}
        self.holding[p.out_register] = p.out_safe_counts
        first_in = p.in_register if p.has_input else 0
        self.input = {r: 0 for r in range(first_in, min(first_in + self.CHANNELS, 65536))}
        for sensor in p.sensors:
            block = self.input if sensor.function == 4 else self.holding
            for register in range(sensor.register, sensor.register + sensor.width):
                block.setdefault(register, 0)
        self._vents_seen = 0

    @property
    def counts(self):
        """The output register as the module holds it."""
        return self.holding[self.profile.out_register]

    # ------------------------------------------------------------- requests
    def answer(self, unit: int, pdu: bytes) -> bytes | None:
        """Return the reply PDU to a request ``pdu`` addressed to ``unit``, or None.

        Return the reply PDU to a request ``pdu`` addressed to ``unit``, or None (not ours,
        a broadcast, or a fault says to stay silent).
        """
        if unit not in (self.unit, BROADCAST) or not pdu:
            return None
        if not self.device.admit():
            return None
        function = pdu[0]
        try:
            if function in (3, 4):
                reply = self._read(function, pdu)
            elif function in (6, 16):
                reply = self._write(function, pdu)
            else:
                raise _Refused(ILLEGAL_FUNCTION)
        except _Refused as refused:
            reply = bytes((function | EXCEPTION_BIT, refused.code))
        return None if unit == BROADCAST else reply

    def _read(self, function, pdu):
        """Answer a read: its registers' values, the live inputs filled in (:meth:`_fill`)."""
        if len(pdu) != 5:
            raise _Refused(ILLEGAL_VALUE)
        address, quantity = struct.unpack(">HH", pdu[1:5])
        if not 1 <= quantity <= READ_MAX:
            raise _Refused(ILLEGAL_VALUE)
        block = self.input if function == 4 else self.holding
        span = range(address, address + quantity)
        if any(r not in block for r in span):
            raise _Refused(ILLEGAL_ADDRESS)
        values = {r: block[r] for r in span}
        self._fill(function, span, values)
        data = b"".join(struct.pack(">H", values[r]) for r in span)
        return bytes((function, 2 * quantity)) + data

    def _fill(self, function, span, values) -> None:
        """Put the regulator's monitor and the rig's sensors into a read's ``values``."""
        p = self.profile
        if function == p.in_function and p.has_input and p.in_register in values:
            values[p.in_register] = p.input_counts(self.device.get())
        if self.rig is not None:
            fill_sensors(self.rig, p.sensors, function, span, values)

    def _write(self, function, pdu):
        """Carry out a write: the registers set, the outputs among them commanded."""
        if function == 6:
            if len(pdu) != 5:
                raise _Refused(ILLEGAL_VALUE)
            address, value = struct.unpack(">HH", pdu[1:5])
            values = (value,)
        else:
            if len(pdu) < 6:
                raise _Refused(ILLEGAL_VALUE)
            address, quantity, count = struct.unpack(">HHB", pdu[1:6])
            if not 1 <= quantity <= WRITE_MAX or count != 2 * quantity \
                    or len(pdu) != 6 + count:
                raise _Refused(ILLEGAL_VALUE)
            values = struct.unpack(f">{quantity}H", pdu[6:6 + count])
        span = range(address, address + len(values))
        if any(r not in self.holding for r in span):
            raise _Refused(ILLEGAL_ADDRESS)
        outputs = self._outputs(span)
        for register, top in outputs:
            if not 0 <= values[register - address] <= top:
                raise _Refused(ILLEGAL_VALUE)
        for r, value in zip(span, values):
            self.holding[r] = value
        if outputs:
            self._commanded([register for register, _ in outputs])
        return pdu[:5]

    def _outputs(self, span):
        """(register, its largest counts) of each output a write's ``span`` sets."""
        p = self.profile
        return [(p.out_register, p.out_max_counts)] if p.out_register in span else []

    def _commanded(self, registers) -> None:
        """Command the regulator: ``registers`` (its output among them) were written."""
        self._command(self.holding[self.profile.out_register])

    def _command(self, counts) -> None:
        """Return a write of the output register: the K8P's command."""
        p = self.profile
        if self.rig is not None:
            self.rig.started()
        if counts <= p.out_safe_counts:  # 0 Pa on the command input: the K8P exhausts
            self.device.vent()
        else:
            self.device.set(p.pressure_of_output(counts))

    # ------------------------------------------------------------- the module's own
    def watchdog(self) -> None:
        """Run the communication watchdog.

        After watchdog_s without a valid write the output register holds the safe counts
        and the K8P vents.
        """
        self.device.watchdog()
        if self.device.watchdog_vents != self._vents_seen:
            self._vents_seen = self.device.watchdog_vents
            self.holding[self.profile.out_register] = self.profile.out_safe_counts

    def disconnected(self) -> None:
        """Note that a TCP client went away.

        The safe output, as a module would (unless the device keeps its output then, for
        tests).
        """
        self.device.disconnected()
        if self.device.disconnect_vent:
            self.holding[self.profile.out_register] = self.profile.out_safe_counts
        if self.rig is not None:
            self.rig.restart()  # the next client's first setpoint starts the stage again

    def _garbling(self):
        d = self.device
        return self.garble_after is not None and d.requests > self.garble_after

    # ------------------------------------------------------------- frames
    def rtu_reply(self, frame):
        """Return the RTU reply frame to one received frame (b"" if none)."""
        if not rtu_valid(frame):
            return b""
        pdu = self.answer(frame[0], frame[1:-2])
        if pdu is None:
            return b""
        reply = rtu_frame(self.unit, pdu)
        if self._garbling():
            reply = reply[:-2] + bytes([reply[-2] ^ 0xFF, reply[-1] ^ 0xFF])
        return reply

    def rtu_chunk(self, data):
        """Return the replies to the bytes one silence closed.

        One frame, or frames that came together, taken apart by their lengths; bytes that
        form no frame cost themselves only.
        """
        if rtu_valid(data):
            return self.rtu_reply(data)
        replies, rest = [], bytes(data)
        while len(rest) >= 8:
            length = request_length(rest[:7])
            if length is None or length > len(rest) or not rtu_valid(rest[:length]):
                break
            replies.append(self.rtu_reply(rest[:length]))
            rest = rest[length:]
        return b"".join(replies)

    def tcp_reply(self, transaction: int, unit: int, pdu: bytes) -> bytes:
        """Return the Modbus TCP reply frame to one request (b"" if none)."""
        reply = self.answer(unit, pdu)
        if reply is None:
            return b""
        frame = tcp_frame(transaction, unit, reply)
        if self._garbling():
            frame = frame[:2] + b"\x00\x07" + frame[4:]  # a protocol id no client takes
        return frame


def fill_sensors(rig, sensors, function, span, values) -> None:
    """Put a rig's sensors' registers that a read of ``span`` asks for into its ``values``.

    Only the registers asked for (a force is a solve); a read that includes a dead sensor's
    register is refused with exception 4, as a module with a broken input channel does.
    """
    if any(rig.dead(function, r) for r in span):
        raise _Refused(DEVICE_FAILURE)
    for sensor in sensors:
        first = sensor.register
        if sensor.function != function or first + sensor.width <= span.start \
                or first >= span.stop:
            continue
        for i, word in enumerate(sensor.encode(rig.read(sensor))):
            if first + i in values:
                values[first + i] = word


class _Refused(Exception):
    def __init__(self, code) -> None:
        self.code = code


def build_module(model, profile, unit_id=None, watchdog_s: float | None = None, garble_after=None,
                 stall_after=None, exit_after=None, stuck_after=None, line_echo: bool = False,
                 disconnect_vent: bool = True, state_log=None):
    """Return the module of ``profile`` with the regulator ``model`` behind it."""
    device = SimulatedDevice(model, watchdog_s=profile.watchdog_s if watchdog_s is None
                             else watchdog_s, stall_after=stall_after, exit_after=exit_after,
                             stuck_after=stuck_after, disconnect_vent=disconnect_vent,
                             state_log=state_log)
    return ModbusModule(device, profile, unit_id=unit_id, garble_after=garble_after,
                        line_echo=line_echo)


# ------------------------------------------------------------- the line
def _raw_pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


class PtyLine:
    """Two pseudo-terminals joined by a relay thread: the RS-485 line.

    Each chunk is passed on after its bytes' time on the wire (byte_time_s); with ``echo`` the
    controller's chunks also come back to it, as a 2-wire adapter hears its own transmission.
    """

    def __init__(self, byte_time_s: float, echo: bool = False) -> None:
        self.byte_time = byte_time_s
        self.echo = echo
        self.a = _raw_pty()  # the server's side
        self.b = _raw_pty()  # the controller's side
        self.closed = False
        self.thread = threading.Thread(target=self._relay, daemon=True)
        self.thread.start()

    @property
    def server_fd(self):
        """Give the file descriptor the module reads and writes."""
        return self.a[1]

    @property
    def client_path(self):
        """Give the path a controller opens."""
        return self.b[2]

    def _relay(self) -> None:
        ma, mb = self.a[0], self.b[0]
        while not self.closed:
            try:
                ready, _, _ = select.select([ma, mb], [], [], 0.05)
            except (OSError, ValueError):
                return
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except OSError:  # nobody on that side yet, or closing
                    time.sleep(POLL_S)
                    continue
                if data:
                    time.sleep(len(data) * self.byte_time)
                    try:
                        if fd == mb and self.echo:
                            os.write(mb, data)
                        os.write(mb if fd == ma else ma, data)
                    except OSError:
                        pass

    def close(self) -> None:
        """Both ends at once: the controller sees its port vanish."""
        self.closed = True
        for master, slave, _ in (self.b, self.a):
            for fd in (master, slave):
                try:
                    os.close(fd)
                except OSError:
                    pass


def free_port(host):
    """Give a TCP port number free on ``host`` now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class _Client:
    """One connection (or the pseudo-terminal): bytes in, frames out."""

    def __init__(self, read, write, framing: str, gap_s: float, peer=None) -> None:
        self.read, self.write, self.framing, self.gap_s = read, write, framing, gap_s
        self.peer = peer
        self.buffer = bytearray()
        self.last = 0.0  # when the last byte came

    def feed(self, module, data, now: float) -> None:
        self.buffer += data
        self.last = now
        if self.framing == "tcp":
            self._tcp(module)

    def due(self, now: float):
        """On RTU: the silence after the buffered bytes has closed a frame."""
        return self.framing == "rtu" and self.buffer and now - self.last >= self.gap_s

    def close_frame(self, module) -> None:
        data, self.buffer = bytes(self.buffer), bytearray()
        reply = module.rtu_chunk(data)
        if reply:
            self.write(reply)

    def _tcp(self, module):
        while len(self.buffer) >= MBAP_HEADER:
            transaction, protocol, length, unit = tcp_header(self.buffer)
            if protocol != 0 or not 2 <= length <= 254:
                raise ConnectionError("not a Modbus TCP frame (its header)")
            end = 6 + length
            if len(self.buffer) < end:
                return
            pdu = bytes(self.buffer[MBAP_HEADER:end])
            del self.buffer[:end]
            reply = module.tcp_reply(transaction, unit, pdu)
            if reply:
                self.write(reply)


def _log(message) -> None:
    print(f"regulator-sim: {message}", file=sys.stderr, flush=True)


def serve(module, port, announce=print, log=_log) -> None:
    """Serve the module on ``port`` until it stops or the process is interrupted.

    Serve the module on ``port`` ('pty', socket://HOST:PORT for RTU over TCP or tcp://HOST:PORT
    for Modbus TCP; PORT 0 for a free one) until it stops or the process is interrupted;
    announce(url) hears the port the controller should open, once the module is ready to
    answer.
    """
    p = module.profile
    gap = max(silence_s(p.baud, p.byte_time_s()), 1.75e-3)
    if module.rig is not None:
        module.rig.prepare(log)  # compiled before the first request, not during it
    if port == "pty":
        line = PtyLine(p.byte_time_s(), echo=module.line_echo)
        fd = line.server_fd
        os.set_blocking(fd, False)

        def write(data) -> None:
            os.write(fd, data)
        client = _Client(lambda: os.read(fd, 4096), write, "rtu", gap)
        announce(line.client_path)
        try:
            _loop(module, None, {fd: client}, log)
        finally:
            line.close()
        return
    scheme = TCP_SCHEME if port.startswith(TCP_SCHEME) else "socket://"
    host, number = host_and_port(port, scheme)
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((host, number))
        listener.listen(8)
        number = listener.getsockname()[1]
        announce(f"{scheme}{host}:{number}")
        _loop(module, listener, {}, log, "tcp" if scheme == TCP_SCHEME else "rtu", gap)
    finally:
        listener.close()


def _loop(module, listener, clients, log, framing: str = "rtu", gap: float = 1.75e-3) -> None:
    """Run the one serving loop.

    Requests answered as their frames close, the watchdog kept, until the module stops.
    """
    while not module.device.stopped:
        now = time.monotonic()
        waits = [c.gap_s - (now - c.last) for c in clients.values() if c.buffer]
        timeout = max(min(waits + [POLL_S]), 0.0)
        ready, _, _ = select.select(([listener] if listener else []) + list(clients), [], [],
                                    timeout)
        now = time.monotonic()
        for fd in ready:
            if fd is listener:
                _accept(listener, clients, framing, gap)
                continue
            client = clients[fd]
            try:
                data = client.read()
            except BlockingIOError:
                continue
            except OSError:  # a pseudo-terminal with no one on the other side yet
                if listener is None:
                    time.sleep(POLL_S)
                    continue
                data = b""
            if not data and listener is not None:
                _drop(module, clients, fd, "closed", log)
                continue
            try:
                client.feed(module, data, now)
            except (ConnectionError, OSError) as exc:
                _drop(module, clients, fd, str(exc), log)
        for fd, client in list(clients.items()):
            if client.due(time.monotonic()):
                try:
                    client.close_frame(module)
                except OSError as exc:
                    _drop(module, clients, fd, str(exc), log)
        module.watchdog()
    for fd in list(clients):
        if listener is not None:
            fd.close()


def _accept(listener, clients, framing, gap) -> None:
    try:
        conn, peer = listener.accept()
    except OSError:
        return
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    conn.setblocking(False)
    clients[conn] = _Client(lambda c=conn: c.recv(4096), conn.sendall, framing, gap, peer)


def _drop(module, clients, conn, reason, log) -> None:
    client = clients.pop(conn)
    try:
        conn.close()
    except OSError:
        pass
    module.disconnected()
    peer = f"{client.peer[0]}:{client.peer[1]}" if client.peer else "the client"
    kept = "vented" if module.device.disconnect_vent else "output kept"
    log(f"client {peer} went away ({reason}): {kept}; waiting for the next client")


# ------------------------------------------------------------- the protocol registry's hooks
def simulated(settings, model):
    """Give the module of a ``SimSettings``' register map with the regulator ``model`` behind it."""
    import dataclasses

    from ...errors import InvalidSetting
    from ..modbus_driver import regulator_profile
    from ..register_map import load_profile
    if settings.device_profile is None:
        raise InvalidSetting("the modbus module needs a device profile (its register map)")
    device = load_profile(settings.device_profile)
    # the K8P behind the module: its range is the module's scaling
    model.profile = dataclasses.replace(model.profile,
                                        full_scale_pa=regulator_profile(device).full_scale_pa)
    return build_module(model, device, unit_id=settings.unit_id, watchdog_s=settings.watchdog_s,
                        garble_after=settings.garble_after, stall_after=settings.stall_after,
                        exit_after=settings.exit_after, stuck_after=settings.stuck_after,
                        line_echo=settings.line_echo, disconnect_vent=settings.disconnect_vent,
                        state_log=settings.state_log)


def serve_on(module, port, announce) -> int:
    """Serve ``module`` on ``port``: "pty", socket://HOST:PORT (RTU) or tcp://HOST:PORT.

    ``announce`` gets the port's path or URL first. Returns 0 when the device
    stops; InvalidSetting for a port it cannot serve on.
    """
    from ...errors import InvalidSetting
    from .serve import socket_address
    if port != "pty":
        scheme = "tcp://" if port.startswith("tcp://") else "socket://"
        try:
            socket_address("socket://" + port[len(scheme):] if port.startswith(scheme) else port)
        except InvalidSetting:
            raise InvalidSetting(f"port {port!r}: 'pty', socket://HOST:PORT (RTU over TCP) or "
                                 "tcp://HOST:PORT (Modbus TCP), a port number from 0 to "
                                 "65535") from None
    try:
        serve(module, port, announce=announce)
    except OSError as exc:
        raise InvalidSetting(f"port {port!r}: cannot serve there: {exc}") from None
    return 0
