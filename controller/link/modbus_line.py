"""The byte pipes a Modbus master talks through.

By the port's form:

- a serial device path or a pseudo-terminal (``/dev/ttyUSB0``, ``/dev/pts/3``),
  or ``socket://HOST:PORT`` (an RTU-over-TCP gateway, as pyserial names it):
  :class:`SerialLine`, through pyserial, RTU framing;
- ``tcp://HOST:PORT``: :class:`TcpLine`, a TCP socket, Modbus TCP framing.

A line reads without blocking longer than asked, keeps the 3.5-character
silence before every frame it sends on an RTU line (the Modbus serial line
guide's t3.5: 3.5 character times, 1.75 ms fixed above 19200 baud), and
turns every way the port can fail into PortVanished.
"""
from __future__ import annotations

import select
import socket
import time

import serial

from ..errors import InvalidSetting, PortVanished, WriteTimedOut
from .transport import IN_USE, port_in_use

TCP_SCHEME, RTU_TCP_SCHEME = "tcp://", "socket://"
CONNECT_S = 3.0  # s, the longest a TCP connect may take before the port counts as absent


def framing_of(port: str) -> str:
    """"tcp" for a ``tcp://`` port (Modbus TCP), else "rtu"."""
    return "tcp" if port.startswith(TCP_SCHEME) else "rtu"


def host_and_port(port: str, scheme: str) -> tuple[str, int]:
    """(host, port number) of ``SCHEME//HOST:PORT``; InvalidSetting naming the port."""
    host, _, number = port[len(scheme):].rpartition(":")
    try:
        value = int(number)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise InvalidSetting(f"port {port!r}: {scheme}HOST:PORT with a port number from 0 to "
                             "65535")
    return host or "127.0.0.1", value


def silence_s(baud: int, byte_time_s: float) -> float:
    """t3.5, the silence that ends an RTU frame (fixed above 19200 baud)."""
    return 3.5 * byte_time_s if baud <= 19200 else 1.75e-3


class SerialLine:
    """An RTU line through pyserial.

    An RTU line through pyserial: a serial device, a pseudo-terminal or ``socket://HOST:PORT``.



    Parameters
    ----------
    url : str
        The port.
    profile : DeviceProfile
        The line's settings (baud, parity, stop bits, byte size).

    Raises
    ------
    PortVanished
        The port cannot be opened.
    """

    framing = "rtu"

    def __init__(self, url: str, profile) -> None:
        self.url = url
        self.byte_time_s = profile.byte_time_s()
        self.silence_s = silence_s(profile.baud, self.byte_time_s)
        # a device path is locked for this process alone (flock): two
        # controllers on one regulator would interleave their setpoints
        lock = {} if "://" in url else {"exclusive": True}
        try:
            self.port = serial.serial_for_url(url, baudrate=profile.baud, parity=profile.parity,
                                              stopbits=profile.stopbits,
                                              bytesize=profile.bytesize, timeout=0,
                                              write_timeout=1.0, **lock)
        except (serial.SerialException, OSError, ValueError) as exc:
            busy = port_in_use(url)
            raise PortVanished(f"cannot open {url!r} for Modbus RTU"
                               + (f": {IN_USE}" if busy else f": {exc}")) from None
        self._quiet_from = 0.0  # when the line last fell silent (the last byte in or out)

    def _gone(self, exc):
        return PortVanished(f"the port {self.url!r} is gone ({exc})")

    def receive(self, until: float) -> bytes:
        """Return the bytes that arrive before the clock reads ``until``.

        Return the bytes that arrive before the clock reads ``until`` (returns as soon as
        any do; b"" if none).
        """
        try:
            self.port.timeout = max(until - time.perf_counter(), 0.0)
            first = self.port.read(1)
            if not first:
                return b""
            waiting = self.port.in_waiting
            data = first + (self.port.read(waiting) if waiting else b"")
        except (serial.SerialException, OSError, TypeError) as exc:
            # pyserial reports a vanished pseudo-terminal as readiness with no data
            raise self._gone(exc) from None
        self._quiet_from = time.perf_counter()
        return data

    def send(self, frame: bytes) -> float:
        """Send ``frame`` after the line's silence; the time it went out."""
        wait = self._quiet_from + self.silence_s - time.perf_counter()
        if wait > 0.0:
            time.sleep(wait)
        try:
            self.port.write(frame)
        except serial.SerialTimeoutException as exc:
            raise WriteTimedOut(f"the port {self.url!r}: a write did not complete within "
                                f"{self.port.write_timeout:g} s ({exc})") from None
        except (serial.SerialException, OSError) as exc:
            raise self._gone(exc) from None
        now = time.perf_counter()
        # the frame is on the wire until its last byte has gone
        self._quiet_from = now + len(frame) * self.byte_time_s
        return now

    def close(self) -> None:
        """Close the port (a vanished one too)."""
        try:
            self.port.close()
        except (serial.SerialException, OSError):
            pass


class TcpLine:
    """A Modbus TCP connection (``tcp://HOST:PORT``).

    Parameters
    ----------
    url : str
        ``tcp://HOST:PORT``.

    Raises
    ------
    PortVanished
        Nothing accepts the connection.
    """

    framing = "tcp"
    silence_s = 0.0
    byte_time_s = 0.0

    def __init__(self, url: str, profile=None) -> None:
        self.url = url
        host, number = host_and_port(url, TCP_SCHEME)
        try:
            self.sock = socket.create_connection((host, number), timeout=CONNECT_S)
        except OSError as exc:
            raise PortVanished(f"cannot open {url!r} for Modbus TCP: {exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)

    def receive(self, until: float) -> bytes:
        """Return the bytes that arrive before the clock reads ``until``."""
        try:
            ready, _, _ = select.select([self.sock], [], [],
                                        max(until - time.perf_counter(), 0.0))
            if not ready:
                return b""
            data = self.sock.recv(65536)
        except (OSError, ValueError) as exc:
            raise PortVanished(f"the port {self.url!r} is gone ({exc})") from None
        if not data:
            raise PortVanished(f"the port {self.url!r} is gone (the module closed the "
                               "connection)")
        return data

    def send(self, frame: bytes) -> float:
        """Send ``frame``; the time it went out."""
        try:
            self.sock.setblocking(True)
            self.sock.settimeout(1.0)
            self.sock.sendall(frame)
            self.sock.setblocking(False)
        except OSError as exc:
            raise PortVanished(f"the port {self.url!r} is gone ({exc})") from None
        return time.perf_counter()

    def close(self) -> None:
        """Close the connection."""
        try:
            self.sock.close()
        except OSError:
            pass


def open_line(url: str, profile):
    """Return the line for a port: TcpLine for ``tcp://``, else SerialLine."""
    if url.startswith(TCP_SCHEME):
        return TcpLine(url, profile)
    if url.startswith(RTU_TCP_SCHEME):
        host_and_port(url, RTU_TCP_SCHEME)
    return SerialLine(url, profile)
