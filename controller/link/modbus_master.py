"""A Modbus master that never takes one reply for another's.

The driver's requests go out one at a time through a line
(``modbus_line.py``); every frame that comes back is matched to a request
before any value in it is used:

- A frame is first checked on its own: an RTU frame's CRC, a Modbus TCP
  frame's header. Bytes that form no frame are discarded and counted.
- It is then assigned to a request still waiting for its reply. On Modbus
  TCP the transaction id says which. An RTU reply carries no id, but a
  serial line keeps the order of its bytes and a unit answers its requests
  in the order they came: a reply is the one of the oldest waiting request
  that it can answer (unit id, function code or its exception form, byte
  count against the quantity, a write's echoed address and value:
  ``Request.mismatch``), and every request older than that one lost its
  reply.
- Only a frame assigned to the present request is its answer. A late reply
  to an earlier request, a stray frame, a frame that answers nothing is
  discarded and counted (``late``, ``discarded``), never used.

Requests whose replies may still come are kept for ``late_s`` after they
were sent (assumed: LATE_S): only a reply later than that could be taken
for a later request's that looks the same (the same unit, function and
byte count: two single-register reads of different registers). A reply
lost on the line leaves its request waiting until a later reply pops it;
meanwhile it may take one reply of its look for its own, which costs that
request a retry, never a wrong value.

Everything received before a request is sent is read and sorted before it
goes (the drain); on a line with a local echo (``echo``: a 2-wire RS-485
adapter that hears itself) the echo is read and compared with the request
before the reply is awaited. A transient exception (5, acknowledge; 6,
device busy) is sent again until the request's timeout has passed since
the first such reply.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

from ..errors import DeviceError, DeviceTimeout, GarbledReply
from .modbus_frames import (EXCEPTION_NAMES, MBAP_HEADER, READS, TRANSIENT, exception_code,
                            reply_length, rtu_frame, rtu_valid, tcp_frame, tcp_header)

# Assumed: a module answers within milliseconds, and a reply later than this
# after its request is taken as lost. Only two different requests that look
# alike on an RTU line (see the module docstring) depend on it; a longer
# window costs nothing but memory (WAITING_MAX requests at most).
LATE_S = 2.0
WAITING_MAX = 64
# a partial frame followed by this much silence is not the start of a frame
# (RTU: many character times; TCP: a segment does not stall that long)
HUNT_GAP_S = 0.02
BUSY_PAUSE_S = 0.002  # s between tries of a request the unit called busy


class EchoMismatch(GarbledReply):
    """The line's local echo is not the request sent.

    The line's local echo is not the request sent (or is missing, or comes where none was
    expected).
    """


class MismatchedReply(GarbledReply):
    """Replies came back, but none answered the request."""


@dataclass
class _Sent:
    request: object  # modbus_frames.Request
    at: float
    transaction: int | None = None


class ModbusMaster:
    """Requests out, checked replies back, over one line.

    Parameters
    ----------
    line : SerialLine or TcpLine
        The byte pipe; its ``framing`` ("rtu" or "tcp") is the frames'.
    timeout_s : float
        s, how long a reply may take.
    retries : int
        How often a request that got no valid answer is sent again.
    echo : bool
        The line echoes what it sends (RTU only).
    late_s : float
        s, how long a request's reply may still be expected after its
        timeout (default LATE_S).
    """

    def __init__(self, line, timeout_s: float, retries: int, echo: bool = False,
                 late_s=LATE_S) -> None:
        self.line = line
        self.framing = line.framing
        self.timeout_s, self.retries = float(timeout_s), int(retries)
        self.echo = bool(echo) and self.framing == "rtu"
        self.late_s = max(float(late_s), self.timeout_s)
        self.waiting: deque = deque()  # _Sent whose replies may still come, oldest first
        self.buffer = bytearray()
        self._transaction = 0
        # what the line brought that was not an answer (for reports and tests)
        self.late = 0  # replies to earlier requests, discarded
        self.discarded = 0  # frames that answered no waiting request
        self.garbage_bytes = 0  # bytes that formed no frame
        self.exchanges = 0  # requests sent

    # ------------------------------------------------------------- public
    def transact(self, request) -> bytes:
        """Send ``request`` and return its reply's PDU, checked.

        Raises
        ------
        DeviceError
            An exception reply (the code as ``code``); 5 and 6 only once
            they have lasted the timeout.
        DeviceTimeout, GarbledReply, MismatchedReply, EchoMismatch
            No valid answer after every retry, saying what came instead.
        PortVanished
            The port went away.
        """
        attempts, busy_until = 0, None
        came = _Came()
        while True:
            self._settle()
            outcome = self._attempt(request, came)
            if outcome is None:
                attempts += 1
                if attempts > self.retries:
                    raise came.error(request, self)
                continue
            code = exception_code(outcome)
            if code in TRANSIENT:
                now = time.perf_counter()
                busy_until = busy_until or now + self.timeout_s
                if now < busy_until:
                    time.sleep(BUSY_PAUSE_S)
                    continue
            if code is not None:
                error = DeviceError(f"{request.describe()}: Modbus exception {code} "
                                    f"({EXCEPTION_NAMES.get(code, 'unknown')}) from unit "
                                    f"{request.unit}")
                error.code = code
                raise error
            return outcome

    # ------------------------------------------------------------- sending
    def _settle(self) -> None:
        """Before a request goes.

        Forget requests past their late window, and sort what has arrived (the drain).
        """
        now = time.perf_counter()
        while self.waiting and (now - self.waiting[0].at > self.late_s
                                or len(self.waiting) > WAITING_MAX):
            self.waiting.popleft()
        self._sort_received(until=now)

    def _sort_received(self, until) -> None:
        """Read what has arrived and give every whole frame to its waiting request.

        Read what has arrived (until ``until``), assign every whole frame to its waiting
        request (none is an answer now: each is a late reply, or discarded), and drop the
        rest: bytes that came before a request cannot be its reply.
        """
        stop = max(until, time.perf_counter()) + HUNT_GAP_S  # a line that never falls silent
        while True:
            data = self.line.receive(until)
            if data:
                self.buffer += data
            while (frame := self._take(quiet=not data)) is not None:
                if self._assign(*frame) is not None:
                    self.late += 1
            now = time.perf_counter()
            if (not data and now >= until) or now > stop:
                self.garbage_bytes += len(self.buffer)
                self.buffer.clear()
                return

    def _attempt(self, request, came):
        """One try: send, then await the answer. Its PDU, or None."""
        self._transaction = (self._transaction + 1) & 0xFFFF
        pdu = request.pdu()
        if self.framing == "tcp":
            frame = tcp_frame(self._transaction, request.unit, pdu)
        else:
            frame = rtu_frame(request.unit, pdu)
        at = self.line.send(frame)
        self.exchanges += 1
        self.waiting.append(_Sent(request, at,
                                  self._transaction if self.framing == "tcp" else None))
        deadline = at + self.timeout_s
        if self.echo:
            self._check_echo(frame, deadline)
        return self._await(request, frame, deadline, came)

    def _check_echo(self, frame, deadline):
        """Return the local echo, read and compared with the request.

        EchoMismatch if it is not the request, or does not come in time.
        """
        while len(self.buffer) < len(frame):
            data = self.line.receive(deadline)
            if not data and time.perf_counter() >= deadline:
                break
            self.buffer += data
        echo = bytes(self.buffer[:len(frame)])
        head = bytes(self.buffer[:3])
        length = reply_length(head) if len(head) == 3 else None
        replied = length is not None and rtu_valid(bytes(self.buffer[:length]))
        if echo == frame:
            del self.buffer[:len(frame)]
            return
        if not echo or replied:
            raise EchoMismatch(f"no echo of the request came back within "
                               f"{self.timeout_s * 1e3:g} ms"
                               + (" (its reply came instead)" if replied else "")
                               + ": the profile's [module] echo = true is for a line that hears "
                               "itself (a 2-wire RS-485 adapter without echo suppression); "
                               "remove it for this line")
        raise EchoMismatch(f"the line's echo {echo.hex(' ')} is not the request sent "
                               f"({frame.hex(' ')}): a line with [module] echo = true must "
                               "return each request as sent (check the adapter and the wiring)")

    def _await(self, request, frame, deadline, came):
        """Frames until the present request's answer (its PDU) or the deadline (None)."""
        # a read's own frame can never pass as its reply: seen first, it is an echo
        look_for_echo = not self.echo and request.function in READS
        garbage_before = self.garbage_bytes
        while True:
            until = deadline if not self.buffer else \
                min(deadline, time.perf_counter() + HUNT_GAP_S)
            data = self.line.receive(until)
            if data:
                self.buffer += data
            if look_for_echo and len(self.buffer) >= len(frame):
                look_for_echo = False
                if self.buffer.startswith(frame):
                    raise EchoMismatch(
                        "the line echoed the request back before the reply: set [module] "
                        "echo = true in the device profile for a line that hears itself (a "
                        "2-wire RS-485 adapter without echo suppression)")
            expired = not data and time.perf_counter() >= deadline
            while (got := self._take(quiet=not data)) is not None:
                owner = self._assign(*got)
                if owner is not None and owner.request == request:
                    return got[2]
                if owner is None:
                    came.refused(request, got)
                else:
                    self.late += 1
            if expired:
                self.garbage_bytes += len(self.buffer)
                self.buffer.clear()
                came.garbled += self.garbage_bytes - garbage_before
                return None

    # ------------------------------------------------------------- frames
    def _take(self, quiet):
        """Return the next whole frame in the buffer as (unit, transaction, pdu).

        The bytes before it dropped as garbage; None if there is none yet. ``quiet``: the
        line has fallen silent, so a partial frame will not be completed (its bytes are
        garbage too).
        """
        if self.framing == "tcp":
            return self._take_tcp(quiet)
        buf = self.buffer
        start = 0
        while start + 3 <= len(buf):
            length = reply_length(buf[start:start + 3]) if 1 <= buf[start] <= 247 else None
            if length is not None:
                end = start + length
                if end > len(buf):
                    if not quiet:
                        return None  # its rest may be on its way
                elif rtu_valid(buf[start:end]):
                    frame = bytes(buf[start:end])
                    self.garbage_bytes += start
                    del buf[:end]
                    return frame[0], None, frame[1:-2]
            start += 1
        if quiet and buf:
            self.garbage_bytes += len(buf)
            buf.clear()
        return None

    def _take_tcp(self, quiet):
        buf = self.buffer
        if len(buf) >= MBAP_HEADER:
            transaction, protocol, length, unit = tcp_header(buf)
            if protocol != 0 or not 2 <= length <= 254:  # the frames' boundaries are lost
                self.garbage_bytes += len(buf)
                buf.clear()
                return None
            end = 6 + length
            if len(buf) >= end:
                pdu = bytes(buf[MBAP_HEADER:end])
                del buf[:end]
                return unit, transaction, pdu
        if quiet and buf:
            self.garbage_bytes += len(buf)
            buf.clear()
        return None

    def _assign(self, unit, transaction, pdu):
        """Return the waiting request a frame answers, or None.

        Return the waiting request a frame answers, removed from the waiting (on RTU with
        every older one: their replies are lost), or None: the frame answers none and is
        discarded.
        """
        for i, sent in enumerate(self.waiting):
            if self.framing == "tcp" and sent.transaction != transaction:
                continue
            if sent.request.mismatch(unit, pdu) is None:
                if self.framing == "tcp":
                    del self.waiting[i]
                else:
                    for _ in range(i + 1):
                        self.waiting.popleft()
                return sent
            if self.framing == "tcp":
                break  # its transaction, answered with something else
        self.discarded += 1
        return None


class _Came:
    """What came back over a request's attempts, for the error that ends it."""

    def __init__(self) -> None:
        self.garbled = 0  # bytes that formed no frame
        self.reasons: list[str] = []  # why the frames that answered nothing did not answer it

    def refused(self, request, frame) -> None:
        unit, _, pdu = frame
        self.reasons.append(request.mismatch(unit, pdu) or "an answer to nothing waiting")

    def error(self, request, master):
        what = request.describe()
        if self.reasons:
            return MismatchedReply(f"{what}: {len(self.reasons)} frame(s) came back from unit "
                                   f"{request.unit} but none answered it ({self.reasons[-1]}); "
                                   "discarded, never used")
        if self.garbled:
            return GarbledReply(f"{what}: {self.garbled} bytes came back from unit "
                                f"{request.unit} but no valid "
                                f"{'Modbus TCP' if master.framing == 'tcp' else 'RTU'} frame "
                                "(CRC or framing)")
        return DeviceTimeout(f"{what}: no reply from unit {request.unit} on "
                             f"{master.line.url!r} within the timeout "
                             f"({master.timeout_s * 1e3:g} ms, {master.retries} retries)")
