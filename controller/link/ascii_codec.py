"""Wire format and codec: framing, checksum, request/response matching, timeouts and retries.

The middle of the three layers (transport, codec, driver); another protocol (Modbus:
modbus_frames.py and modbus_master.py) replaces this module and keep the driver's interface.

Frame (ASCII):  '$' BODY '*' CRC newline
    BODY  'SS:CMD' or 'SS:CMD:ARG', SS the request number (2 hex digits);
          at most MAX_BODY printable ASCII characters, no '$', '*' or newline
    CRC   CRC-32 (zlib) of BODY, 8 upper-case hex digits

Requests: ID, SET:<pa>, GET, VENT. Replies echo SS: 'SS:OK[:VALUE]' or
'SS:ER:REASON'. CRC-32 detects every error burst up to 32 bits and all but
2^-32 of random corruption; the decoder resynchronises on the next '$'.
"""
from __future__ import annotations

import time
import zlib
from typing import Protocol

MAX_BODY = 48
MAX_FRAME = MAX_BODY + 11  # '$' + body + '*' + 8 hex + '\n'
_FORBIDDEN = frozenset(b"$*\n\r")


from ..errors import (DeviceError, DeviceTimeout, GarbledReply, InvalidSetting,  # noqa: F401
                     ProtocolError)


def crc(body):
    """Give the frame checksum of ``body`` (text)."""
    return f"{zlib.crc32(body) & 0xFFFFFFFF:08X}".encode()


def encode(seq, cmd, arg=None):
    """Encode one request frame: sequence number ``seq``, command ``cmd``, argument ``arg``."""
    body = f"{seq & 0xFF:02X}:{cmd}" + ("" if arg is None else f":{arg}")
    raw = body.encode("ascii")
    if len(raw) > MAX_BODY or any(b in _FORBIDDEN or b < 32 or b > 126 for b in raw):
        raise InvalidSetting(f"cannot frame {body!r}")
    return b"$" + raw + b"*" + crc(raw) + b"\n"


class Decoder:
    """Turns a byte stream into validated frames.

    Never raises on input, keeps a bounded buffer, and counts what it had to throw away.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.rejected = 0  # frames dropped: bad checksum, bad layout, too long

    @property
    def buffered(self):
        """Bytes held for a frame not complete yet (at most MAX_FRAME after a feed)."""
        return len(self._buf)

    def feed(self, data):
        """Add bytes; return the list of (seq, fields) of complete valid frames."""
        self._buf += data
        frames = []
        while True:
            start = self._buf.find(b"$")
            if start < 0:
                if self._buf:
                    self.rejected += 1 if self._buf.strip(b"\r\n") else 0
                self._buf.clear()
                return frames
            if start:
                if self._buf[:start].strip(b"\r\n"):
                    self.rejected += 1
                del self._buf[:start]
            end = self._buf.find(b"\n")
            nxt = self._buf.find(b"$", 1)
            if nxt >= 0 and (end < 0 or nxt < end):
                # a new frame starts before this one ended: drop the fragment
                self.rejected += 1
                del self._buf[:nxt]
                continue
            if end < 0:
                if len(self._buf) > MAX_FRAME:
                    self.rejected += 1
                    self._buf.clear()
                return frames
            frame = bytes(self._buf[:end + 1])
            del self._buf[:end + 1]
            parsed = parse(frame)
            if parsed is None:
                self.rejected += 1
            else:
                frames.append(parsed)


def parse(frame):
    """(seq, [fields]) of one complete frame, or None if it is not valid."""
    if len(frame) > MAX_FRAME or len(frame) < 14 or frame[:1] != b"$" or frame[-1:] != b"\n":
        return None
    body_crc = frame[1:-1].rstrip(b"\r")
    star = body_crc.rfind(b"*")
    if star < 0:
        return None
    body, check = body_crc[:star], body_crc[star + 1:]
    if len(check) != 8 or check != crc(body):
        return None
    if any(b < 32 or b > 126 or b in _FORBIDDEN for b in body):
        return None
    fields = body.decode("ascii").split(":")
    if len(fields) < 2 or len(fields[0]) != 2:
        return None
    try:
        seq = int(fields[0], 16)
    except ValueError:
        return None
    return seq, fields[1:]


class Transport(Protocol):
    """Bytes both ways: ``SerialTransport``, or a test's own."""

    def write(self, data: bytes) -> None: ...  # noqa: D102

    def read_available(self, timeout_s: float) -> bytes: ...  # noqa: D102


class Codec:
    """Request/response over a transport, with matching, timeouts and retries.

    Each request gets a new sequence number; replies with another number
    (late answers to an earlier try) are dropped.

    Parameters
    ----------
    transport : SerialTransport
        Or any object with ``write(bytes)`` and ``read_available(timeout_s)
        -> bytes``.
    timeout_s : float
        s, how long one try waits for its reply.
    retries : int
        Tries after the first before the request fails.
    """

    def __init__(self, transport: Transport, timeout_s: float = 0.05, retries: int = 2) -> None:
        self.transport = transport
        self.timeout_s = float(timeout_s)
        self.retries = int(retries)
        self.decoder = Decoder()
        self._seq = 0
        self.sent = 0
        self.retried = 0

    def request(self, cmd: str, arg: str | None = None) -> list[str]:
        """One request and its matching reply.

        Parameters
        ----------
        cmd : str
            The command (``ID``, ``SET``, ``GET``, ``VENT``).
        arg : str, optional
            Its argument (``SET``'s value).

        Returns
        -------
        list of str
            The reply's fields after ``OK``.

        Raises
        ------
        DeviceTimeout
            No matching reply in any try.
        GarbledReply
            Only garbled replies.
        DeviceError
            The device answered with an error.
        """
        garbled_before = self.decoder.rejected
        for attempt in range(self.retries + 1):
            self._seq = (self._seq + 1) & 0xFF
            seq = self._seq
            self.transport.write(encode(seq, cmd, arg))
            self.sent += 1
            if attempt:
                self.retried += 1
            deadline = time.perf_counter() + self.timeout_s
            while True:
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    break
                for got_seq, fields in self.decoder.feed(self.transport.read_available(remaining)):
                    if got_seq != seq:
                        continue
                    if fields[0] == "OK":
                        return fields[1:]
                    if fields[0] == "ER":
                        raise DeviceError(f"{cmd}: the device refused: "
                                          f"{':'.join(fields[1:]) or 'no reason given'}")
        if self.decoder.rejected > garbled_before:
            raise GarbledReply(f"{cmd}: {self.decoder.rejected - garbled_before} garbled "
                               f"replies (bad checksum or layout) in {self.retries + 1} tries")
        raise DeviceTimeout(f"{cmd}: no reply within {self.timeout_s * 1e3:g} ms, "
                            f"{self.retries + 1} tries")
