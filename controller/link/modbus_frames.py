"""Modbus as bytes.

The requests the driver sends, the frames that carry them and the check of a reply against its
request. No I/O here: the driver's line (``modbus_line.py``) moves the bytes and its master
(``modbus_master.py``) matches replies to requests; the simulated module (``sim/modbus_module.py``)
answers them.

Two framings carry the same PDU (function code and data), as the Modbus
Application Protocol v1.1b3 and the serial line guide v1.02 define them:

- RTU: unit id, PDU, CRC-16 (polynomial 0xA001 reflected, initial 0xFFFF,
  low byte first); a frame ends with 3.5 characters of silence on the line.
  Serial lines, pseudo-terminals, and RTU-over-TCP gateways (``socket://``).
- Modbus TCP: the MBAP header (transaction id, protocol id 0, length, unit
  id), then the PDU; no CRC (TCP checks the bytes). ``tcp://``.

An RTU reply carries no transaction id and, for a read, not the address it
answers: the only checks a reply allows are its unit id, its function code
(or that code's exception form), its byte count against the quantity asked
and, for a write, the echoed address and value. :meth:`Request.mismatch`
makes all of them.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

READ_HOLDING, READ_INPUT, WRITE_SINGLE, WRITE_MULTIPLE = 3, 4, 6, 16
READS = (READ_HOLDING, READ_INPUT)
WRITES = (WRITE_SINGLE, WRITE_MULTIPLE)
READ_MAX = 125  # registers one read may ask for (the spec's limit: 250 data bytes)
WRITE_MAX = 123  # registers one fc16 write may carry
EXCEPTION_BIT = 0x80
BROADCAST = 0  # unit id 0: every unit executes a write, none replies
TRANSIENT = (5, 6)  # acknowledge, device busy: the request may be sent again
EXCEPTION_NAMES = {1: "illegal function", 2: "illegal data address", 3: "illegal data value",
                   4: "device failure", 5: "acknowledge", 6: "device busy",
                   8: "memory parity error", 10: "gateway path unavailable",
                   11: "gateway target failed to respond"}
FUNCTION_NAMES = {READ_HOLDING: "read holding registers", READ_INPUT: "read input registers",
                  WRITE_SINGLE: "write register", WRITE_MULTIPLE: "write registers"}
MBAP_HEADER = 7  # transaction id (2), protocol id (2), length (2), unit id (1)
TCP_PDU_MAX = 253  # a Modbus PDU is at most 253 bytes in either framing


def _crc_table():
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
        table.append(crc)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """Return the Modbus RTU CRC-16 of ``data`` (as an int; a frame carries its low byte first)."""
    crc = 0xFFFF
    for byte in data:
        crc = (crc >> 8) ^ _CRC_TABLE[(crc ^ byte) & 0xFF]
    return crc


def rtu_frame(unit: int, pdu: bytes) -> bytes:
    """Return an RTU frame: unit id, PDU, CRC low byte first."""
    body = bytes((unit,)) + pdu
    return body + struct.pack("<H", crc16(body))


def rtu_valid(frame: bytes) -> bool:
    """Whether ``frame`` (unit id, PDU, CRC) carries a correct CRC."""
    return len(frame) >= 4 and crc16(frame[:-2]) == struct.unpack("<H", frame[-2:])[0]


def tcp_frame(transaction: int, unit: int, pdu: bytes) -> bytes:
    """Return a Modbus TCP frame: the MBAP header, then the PDU."""
    return struct.pack(">HHHB", transaction & 0xFFFF, 0, len(pdu) + 1, unit) + pdu


def tcp_header(header: bytes) -> tuple[int, int, int, int]:
    """(transaction id, protocol id, length, unit id) of an MBAP header's 7 bytes."""
    return struct.unpack(">HHHB", header[:MBAP_HEADER])


def reply_length(head: bytes) -> int | None:
    """Return the length of the RTU reply frame that begins with ``head``.

    Return the length of the RTU reply frame that begins with ``head`` (at least its first
    three bytes): None if the function code is not one a reply to this driver can carry (the
    bytes are not the start of a reply).
    """
    function = head[1]
    if function & EXCEPTION_BIT:
        return 5 if function & ~EXCEPTION_BIT in READS + WRITES else None
    if function in READS:
        return 5 + head[2]
    if function in WRITES:
        return 8
    return None


def request_length(head: bytes) -> int | None:
    """Return the length of the RTU request frame that begins with ``head``.

    Return the length of the RTU request frame that begins with ``head`` (at least seven bytes
    for fc16); None for a function whose length is not known.
    """
    function = head[1]
    if function in READS + (WRITE_SINGLE,):
        return 8
    if function == WRITE_MULTIPLE:
        return 9 + head[6] if len(head) > 6 else None
    return None


@dataclass(frozen=True)
class Request:
    """One Modbus request to one unit.

    Attributes
    ----------
    unit : int
        The unit id (1-247; 0 broadcasts a write).
    function : int
        3 or 4 (read holding or input registers), 6 or 16 (write one or several).
    address : int
        The first register, 0-based as the protocol carries it.
    quantity : int
        Registers read or written.
    values : tuple of int
        A write's register values (16-bit, unsigned).
    """

    unit: int
    function: int
    address: int
    quantity: int = 1
    values: tuple = ()

    @classmethod
    def read(cls, unit: int, function: int, address: int, quantity: int = 1) -> Request:
        """Return a read of ``quantity`` registers from ``address``."""
        if function not in READS or not 1 <= quantity <= READ_MAX \
                or not 0 <= address <= 0xFFFF - quantity + 1:
            raise ValueError(f"a read of {quantity} registers at {address} with function "
                             f"{function}")
        return cls(unit, function, address, quantity)

    @classmethod
    def write(cls, unit: int, function: int, address: int, values) -> Request:
        """Return a write of ``values`` from ``address`` (function 6: exactly one)."""
        values = tuple(int(v) for v in values)
        if function not in WRITES or not values or (function == WRITE_SINGLE and
                                                    len(values) != 1) \
                or len(values) > WRITE_MAX or not all(0 <= v <= 0xFFFF for v in values):
            raise ValueError(f"a write of {values} with function {function}")
        return cls(unit, function, address, len(values), values)

    def pdu(self) -> bytes:
        """Return the request's PDU: function code and data."""
        if self.function in READS:
            return struct.pack(">BHH", self.function, self.address, self.quantity)
        if self.function == WRITE_SINGLE:
            return struct.pack(">BHH", self.function, self.address, self.values[0])
        return struct.pack(f">BHHB{self.quantity}H", self.function, self.address,
                           self.quantity, 2 * self.quantity, *self.values)

    def describe(self) -> str:
        """Return the request for a message: ``read input registers 0-2``."""
        span = f"{self.address}" if self.quantity == 1 else \
            f"{self.address}-{self.address + self.quantity - 1}"
        what = FUNCTION_NAMES[self.function] if self.quantity > 1 or self.function in WRITES \
            else FUNCTION_NAMES[self.function][:-1]
        written = f" = {', '.join(map(str, self.values))}" if self.values else ""
        return f"{what} {span}{written}"

    def mismatch(self, unit: int, pdu: bytes) -> str | None:
        """Why the reply ``pdu`` from ``unit`` does not answer this request.

        Or None if it does (an exception reply to this function answers it).
        """
        if unit != self.unit:
            return f"a reply from unit {unit}, not {self.unit}"
        if not pdu:
            return "an empty reply"
        function = pdu[0]
        if function == self.function | EXCEPTION_BIT:
            return None if len(pdu) == 2 else f"an exception reply of {len(pdu)} bytes, not 2"
        if function != self.function:
            return f"a reply to function {function & ~EXCEPTION_BIT}" + \
                (" (its exception form)" if function & EXCEPTION_BIT else "") + \
                f", not {self.function}"
        if self.function in READS:
            wanted = 2 * self.quantity
            if len(pdu) < 2 or pdu[1] != wanted or len(pdu) != 2 + wanted:
                count = pdu[1] if len(pdu) > 1 else 0
                return (f"{count // 2} registers ({count} bytes) where {self.quantity} were "
                        "asked for")
            return None
        echoed = self.pdu()[:5]
        if pdu[:5] != echoed or len(pdu) != 5:
            address, value = struct.unpack(">HH", pdu[1:5]) if len(pdu) >= 5 else (None, None)
            what = "value" if self.function == WRITE_SINGLE else "quantity"
            return (f"an echo of register {address}, {what} {value}, where the write was to "
                    f"register {self.address}, {what} "
                    f"{self.values[0] if self.function == WRITE_SINGLE else self.quantity}")
        return None

    def same_reply_as(self, other: Request) -> bool:
        """Say whether a reply to ``other`` would also pass as a reply to this request.

        Whether a reply to ``other`` would also pass as a reply to this request (the same
        unit, function and byte count, and for writes the same echo): the two cannot be
        told apart on an RTU line.
        """
        if (self.unit, self.function) != (other.unit, other.function):
            return False
        if self.function in READS:
            return self.quantity == other.quantity
        return self.pdu()[:5] == other.pdu()[:5]

    def registers(self, pdu: bytes) -> tuple[int, ...]:
        """Return a read reply's register values (the reply already checked)."""
        return struct.unpack(f">{self.quantity}H", pdu[2:2 + 2 * self.quantity])


def exception_code(pdu: bytes) -> int | None:
    """Return the exception code of an exception reply, else None."""
    return pdu[1] if len(pdu) == 2 and pdu[0] & EXCEPTION_BIT else None
