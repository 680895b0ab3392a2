"""The simulated regulator behind the serial bridge's ASCII wire format.

The simulated regulator behind the serial bridge's ASCII wire format, on a real port.



AsciiFrontEnd puts a device (device.SimulatedDevice) behind the wire format
of controller/link/ascii_codec.py; the serving loops here put that on a
pseudo-terminal (os.openpty; the controller opens the slave path with
pyserial as it would open /dev/ttyUSB0) or a TCP socket
(socket://127.0.0.1:PORT). The controller cannot tell it from hardware
behind a serial bridge.
"""
from __future__ import annotations

import math
import os
import select
import socket
import sys
import time
import tty
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..ascii_codec import Decoder, encode
from .device import SimulatedDevice

if TYPE_CHECKING:
    from .regulator import RegulatorModel


class AsciiFrontEnd:
    """The ASCII wire format in front of a simulated device.

    The ASCII wire format of controller/link/ascii_codec.py in front of a device
    (controller.link.sim.device.SimulatedDevice): decodes request frames, dispatches them,
    encodes the replies. Fault: garble_after N requests, replies fail their checksum (a
    wire-level fault, so it lives here).
    """

    def __init__(self, device: SimulatedDevice, garble_after: int | None = None) -> None:
        self.device = device
        self.garble_after = garble_after
        self.decoder = Decoder()

    # what the serving loops ask of a server
    @property
    def stopped(self) -> bool:
        """The device has stopped (the serving loop ends)."""
        return self.device.stopped

    def watchdog(self) -> None:
        """Let the device's watchdog look at the time (vents when it bites)."""
        self.device.watchdog()

    def disconnected(self) -> None:
        """Note that the client went away: the device's own safe state."""
        self.device.disconnected()

    def handle(self, seq: int, fields: list[str]) -> bytes:
        """Reply bytes for one valid request frame (or b'' to stay silent).

        ``seq`` its sequence number, ``fields`` the command and its arguments.
        """
        if not self.device.admit():
            return b""
        cmd, args = fields[0], fields[1:]
        if cmd == "ID" and not args:
            reply = ["OK", self.device.identify()]
        elif cmd == "SET" and len(args) == 1:
            try:
                value = float(args[0])
            except ValueError:
                value = math.nan
            output = self.device.set(value)
            reply = ["ER", "RANGE"] if output is None else ["OK", f"{output:.3f}"]
        elif cmd == "GET" and not args:
            reply = ["OK", f"{self.device.get():.3f}"]
        elif cmd == "VENT" and not args:
            self.device.vent()
            reply = ["OK", "0"]
        else:
            reply = ["ER", "COMMAND"]
        frame = encode(seq, reply[0], ":".join(reply[1:]) if len(reply) > 1 else None)
        if self.garble_after is not None and self.device.requests > self.garble_after:
            frame = frame[:-3] + (b"00" if frame[-3:-1] != b"00" else b"11") + b"\n"
        return frame

    def feed(self, data: bytes) -> bytes:
        """Return the reply bytes for the request bytes ``data``.

        Return the reply bytes for the request bytes ``data`` (any split of the stream: a
        partial frame waits for the rest).
        """
        out = b""
        for seq, fields in self.decoder.feed(data):
            out += self.handle(seq, fields)
        return out


def RegulatorServer(model: RegulatorModel, watchdog_s: float | None = None,
                    garble_after: int | None = None, stall_after: int | None = None,
                    exit_after: int | None = None, clock: Callable[[], float] = time.monotonic,
                    stuck_after: int | None = None, disconnect_vent: bool = True,
                    state_log: str | None = None) -> AsciiFrontEnd:
    """Return the model behind the ASCII wire protocol.

    With a watchdog and fault injection (for tests of the controller's error handling):
    garble_after N requests, replies fail their checksum; stall_after N, no more replies;
    exit_after N, the server stops (the port vanishes); stuck_after N, the output stops
    following commands and vents. watchdog_s: vent after this long with no request (None: no
    watchdog); clock: seconds; disconnect_vent, state_log: as SimulatedDevice's.
    """
    device = SimulatedDevice(model, watchdog_s=watchdog_s, stall_after=stall_after,
                             exit_after=exit_after, clock=clock, stuck_after=stuck_after,
                             disconnect_vent=disconnect_vent, state_log=state_log)
    return AsciiFrontEnd(device, garble_after=garble_after)


def open_pty():
    """(master fd, slave fd, slave path).

    The slave set raw so that nothing is echoed before the controller configures it.
    """
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


def serve_pty(server, master, slave=None, poll_s: float = 0.005) -> None:
    """Serve on the master side of a pseudo-terminal until server.stopped.

    Then close both sides at once, so the controller sees the port vanish (as when a device is
    unplugged) rather than a silent one.
    """
    try:
        _serve_pty(server, master, poll_s)
    finally:
        os.close(master)
        if slave is not None:
            os.close(slave)


def _serve_pty(server, master, poll_s) -> None:
    while not server.stopped:
        ready, _, _ = select.select([master], [], [], poll_s)
        server.watchdog()
        if not ready:
            continue
        try:
            data = os.read(master, 4096)
        except OSError:
            time.sleep(poll_s)  # no one on the slave side yet
            continue
        reply = server.feed(data)
        if reply:
            os.write(master, reply)


def listen_socket(host: str = "127.0.0.1", port: int = 0):
    """Listen on ``host``:``port`` (0: a free port); give the socket and its URL."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(1)
    return sock, f"socket://{host}:{sock.getsockname()[1]}"


def serve_socket(server, sock, poll_s: float = 0.005, log=None) -> None:
    """Serve one client at a time on a listening TCP socket until stopped.

    A client that goes away (closes, or dies: a connection reset) leaves the device vented and
    the server waiting for the next one, as a real device behind a network bridge would;
    log(message) hears of it.
    """
    log = log or (lambda message: print(f"regulator-sim: {message}", file=sys.stderr,
                                        flush=True))
    while not server.stopped:
        ready, _, _ = select.select([sock], [], [], poll_s)
        server.watchdog()
        if not ready:
            continue
        try:
            conn, peer = sock.accept()
        except OSError:
            continue
        with conn:
            reason = _serve_client(server, conn, poll_s)
        if reason is not None:
            server.disconnected()
            kept = "vented" if server.device.disconnect_vent else "output kept"
            log(f"client {peer[0]}:{peer[1]} went away ({reason}): {kept}; waiting for the "
                "next client")


def _serve_client(server, conn, poll_s):
    """Serve one connection; returns why it ended (None if the server stopped)."""
    try:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        while not server.stopped:
            ready, _, _ = select.select([conn], [], [], poll_s)
            server.watchdog()
            if not ready:
                continue
            data = conn.recv(4096)
            if not data:
                return "closed"
            reply = server.feed(data)
            if reply:
                conn.sendall(reply)
    except OSError as exc:  # ConnectionResetError, BrokenPipeError, ...
        return f"{type(exc).__name__}: {exc}"
    return None


# ------------------------------------------------------------- the protocol registry's hooks
WATCHDOG_S = 0.5  # the serial bridge's watchdog: this package's choice


def simulated(settings, model):
    """Give the serial bridge's device for a ``SimSettings`` and a regulator ``model``."""
    return RegulatorServer(model, watchdog_s=(WATCHDOG_S if settings.watchdog_s is None
                                              else settings.watchdog_s),
                           garble_after=settings.garble_after, stall_after=settings.stall_after,
                           exit_after=settings.exit_after, stuck_after=settings.stuck_after,
                           disconnect_vent=settings.disconnect_vent,
                           state_log=settings.state_log)


def serve_on(server, port, announce) -> int:
    """Serve ``server`` on ``port`` ("pty" or socket://HOST:PORT); ``announce`` the path.

    Returns 0 when the device stops; InvalidSetting for a port it cannot
    listen on.
    """
    from ...errors import InvalidSetting
    from .serve import socket_address
    if port == "pty":
        master, slave, path = open_pty()
        announce(path)
        serve_pty(server, master, slave)
        return 0
    host, number = socket_address(port)
    try:
        sock, url = listen_socket(host, number)
    except (OSError, OverflowError) as exc:
        raise InvalidSetting(f"port {port!r}: cannot listen there: {exc}") from None
    announce(url)
    serve_socket(server, sock)
    return 0
