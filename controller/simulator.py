"""A simulated proportional pressure regulator (modelled on the Camozzi K8P).

RegulatorModel is the device physics, usable in-process; SimulatedDevice
(controller/device.py) adds what the device does besides (watchdog, faults);
AsciiFrontEnd puts it behind the wire format of controller/codec.py, and the
serving loops here put that on a real port (a second protocol adds a front
end and reuses the rest): a
pseudo-terminal (os.openpty; the controller opens the slave path with pyserial
as it would open /dev/ttyUSB0) or a TCP socket (socket://127.0.0.1:PORT). The
controller cannot tell it from hardware behind a serial bridge.
"""
import math
import os
import select
import socket
import sys
import time
import tty

import numpy as np

from .codec import Decoder, encode
from .device import SimulatedDevice
from .errors import InvalidSetting

ALL_EFFECTS = ("lag", "dead_band", "hysteresis", "repeatability")


class RegulatorModel:
    """Output pressure of the regulator over time.

    effects: the subset of ALL_EFFECTS to simulate (none: the output equals
    the command at once). lag: first order, time constant response_time_s;
    dead_band: no correction while |target - output| <= dead_band_pa;
    hysteresis: the command acts through a play of width hysteresis_pa;
    repeatability: each new command settles with an offset drawn from
    N(0, repeatability_pa) (seeded; drawn only when the effect is on).
    """

    def __init__(self, profile, effects=ALL_EFFECTS, seed=0):
        unknown = set(effects) - set(ALL_EFFECTS)
        if unknown:
            raise InvalidSetting(f"unknown regulator effects {sorted(unknown)}; known: {ALL_EFFECTS}")
        self.profile = profile
        self.effects = frozenset(effects)
        self.rng = np.random.default_rng(seed) if "repeatability" in self.effects else None
        self.output = 0.0
        self.command = 0.0
        self._played = 0.0  # the command after the hysteresis play
        self._target = 0.0
        self._t = None
        self.vented = True

    def _advance(self, t):
        if self._t is None:
            self._t = t
        dt = max(t - self._t, 0.0)
        self._t = t
        err = self.output - self._target
        if "lag" not in self.effects:
            new = 0.0
        else:
            new = err * math.exp(-dt / self.profile.response_time_s)
        if "dead_band" in self.effects and not self.vented:
            db = self.profile.dead_band_pa
            if abs(err) <= db:
                new = err  # inside the dead band: no correction
            elif abs(new) < db:
                new = math.copysign(db, err)  # correction stops at the band's edge
        self.output = self._target + new

    def set(self, pressure_pa, t):
        self._advance(t)
        self.command = pressure_pa
        self.vented = False
        played = pressure_pa
        if "hysteresis" in self.effects:
            half = 0.5 * self.profile.hysteresis_pa
            played = min(max(self._played, pressure_pa - half), pressure_pa + half)
        self._played = played
        offset = self.rng.normal(0.0, self.profile.repeatability_pa) if self.rng is not None \
            else 0.0
        self._target = min(max(played + offset, 0.0), self.profile.full_scale_pa)
        if "lag" not in self.effects and "dead_band" not in self.effects:
            self.output = self._target
        return self.read(t)

    def read(self, t):
        self._advance(t)
        return self.output

    def vent(self, t):
        self._advance(t)
        self.command = 0.0
        self._played = 0.0
        self._target = 0.0
        self.vented = True
        if "lag" not in self.effects:
            self.output = 0.0


class AsciiFrontEnd:
    """The ASCII wire format of controller/codec.py in front of a device
    (controller.device.SimulatedDevice): decodes request frames, dispatches
    them, encodes the replies. Fault: garble_after N requests, replies fail
    their checksum (a wire-level fault, so it lives here)."""

    def __init__(self, device, garble_after=None):
        self.device = device
        self.garble_after = garble_after
        self.decoder = Decoder()

    # what the serving loops ask of a server
    @property
    def stopped(self):
        return self.device.stopped

    def watchdog(self):
        self.device.watchdog()

    def disconnected(self):
        """The client went away: the device's own safe state."""
        self.device.disconnected()

    def handle(self, seq, fields):
        """Reply bytes for one valid request frame (or b'' to stay silent)."""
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

    def feed(self, data):
        out = b""
        for seq, fields in self.decoder.feed(data):
            out += self.handle(seq, fields)
        return out


def RegulatorServer(model, watchdog_s=None, garble_after=None, stall_after=None,
                    exit_after=None, clock=time.monotonic):
    """The model behind the ASCII wire protocol, with a watchdog and fault
    injection (for tests of the controller's error handling): garble_after N
    requests, replies fail their checksum; stall_after N, no more replies;
    exit_after N, the server stops (the port vanishes)."""
    device = SimulatedDevice(model, watchdog_s=watchdog_s, stall_after=stall_after,
                             exit_after=exit_after, clock=clock)
    return AsciiFrontEnd(device, garble_after=garble_after)


def open_pty():
    """(master fd, slave fd, slave path): the slave set raw so that nothing is
    echoed before the controller configures it."""
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


def serve_pty(server, master, slave=None, poll_s=0.005):
    """Serve on the master side of a pseudo-terminal until server.stopped;
    then close both sides at once, so the controller sees the port vanish
    (as when a device is unplugged) rather than a silent one."""
    try:
        _serve_pty(server, master, poll_s)
    finally:
        os.close(master)
        if slave is not None:
            os.close(slave)


def _serve_pty(server, master, poll_s):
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


def listen_socket(host="127.0.0.1", port=0):
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(1)
    return sock, f"socket://{host}:{sock.getsockname()[1]}"


def serve_socket(server, sock, poll_s=0.005, log=None):
    """Serve one client at a time on a listening TCP socket until stopped. A
    client that goes away (closes, or dies: a connection reset) leaves the
    device vented and the server waiting for the next one, as a real device
    behind a network bridge would; log(message) hears of it."""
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
            log(f"client {peer[0]}:{peer[1]} went away ({reason}): vented; waiting for the "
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
