"""Transport: the byte pipe, through pyserial.

The controller opens a port exactly as it would open /dev/ttyUSB0:
``serial.serial_for_url(url)`` takes a device path (a real port or the
simulator's pseudo-terminal) or a pyserial URL (``socket://127.0.0.1:PORT``,
``loop://``).
"""
import errno
import fcntl
import os

import serial

from ..errors import PortVanished, WriteTimedOut


IN_USE = ("in use by another program (another stream?): a regulator takes commands from "
          "one controller at a time")


def port_in_use(url: str) -> bool:
    """Return True if the device path ``url`` is locked by another process.

    Return True if the device path url is locked by another process (the flock that pyserial's
    exclusive open takes).
    """
    if "://" in url:
        return False
    try:
        fd = os.open(url, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        return exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN)
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


class SerialTransport:
    """A pyserial port as the codecs' byte pipe (non-blocking reads).

    Parameters
    ----------
    url : str
        A device path (``/dev/ttyUSB0``, the simulator's pseudo-terminal) or a
        pyserial URL (``socket://127.0.0.1:PORT``, ``loop://``).
    baudrate : int
        The line's baud rate (a pseudo-terminal ignores it).

    Raises
    ------
    PortVanished
        The port cannot be opened.
    """

    def __init__(self, url: str, baudrate: int = 115200) -> None:
        self.url = url
        # a device path is locked for this process alone (flock), as the Modbus line
        # locks its ports: two controllers on one regulator would interleave
        # their setpoints
        lock = {} if "://" in url else {"exclusive": True}
        try:
            self.port = serial.serial_for_url(url, baudrate=baudrate, timeout=0,
                                              write_timeout=1.0, **lock)
        except (serial.SerialException, OSError, ValueError) as exc:
            if port_in_use(url):
                raise PortVanished(f"cannot open port {url!r}: {IN_USE}") from None
            raise PortVanished(f"cannot open port {url!r}: {exc}") from None

    def write(self, data: bytes) -> None:
        """Write the bytes ``data``; PortVanished if the port has gone."""
        try:
            self.port.write(data)
        except serial.SerialTimeoutException as exc:
            raise WriteTimedOut(f"port {self.url!r}: a write did not complete within "
                                f"{self.port.write_timeout:g} s ({exc})") from None
        except (serial.SerialException, OSError) as exc:
            raise PortVanished(f"port {self.url!r} vanished while writing: {exc}") from None

    def read_available(self, timeout_s: float) -> bytes:
        """Return the bytes that arrive within ``timeout_s``.

        Bytes that arrive within timeout_s (s; returns as soon as any do, b"" if none);
        PortVanished if the port has gone.
        """
        try:
            self.port.timeout = max(timeout_s, 0.0)
            first = self.port.read(1)
            if not first:
                return b""
            waiting = self.port.in_waiting
            return first + (self.port.read(waiting) if waiting else b"")
        except (serial.SerialException, OSError, TypeError) as exc:
            # pyserial reports a vanished pseudo-terminal as a read of no bytes
            # "device reports readiness to read but returned no data"
            raise PortVanished(f"port {self.url!r} vanished while reading: {exc}") from None

    def close(self) -> None:
        """Close the port (closing a vanished one is not an error)."""
        try:
            self.port.close()
        except (serial.SerialException, OSError):
            pass

    def __enter__(self):
        """Enter the transport's context; leaving it closes the port."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the port, whatever ended the block (``exc``)."""
        self.close()
