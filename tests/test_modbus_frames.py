"""Modbus as bytes (issue 35): the frames against the Modbus spec's examples
and pymodbus's own encoder, and the master's matching of replies to requests
over a scripted line (the exact bytes sent, the exact bytes and times of what
comes back), as pymeasure's expected_protocol scripts an instrument."""
import struct
import time

import pytest
from hypothesis import given, strategies as st

from controller.errors import DeviceError, DeviceTimeout, GarbledReply
from controller.link.modbus_frames import (Request, crc16, rtu_frame, rtu_valid, tcp_frame)
from controller.link.modbus_master import EchoMismatch, MismatchedReply, ModbusMaster

pytestmark = pytest.mark.nojit


# ------------------------------------------------------------- frames
def test_the_crc_of_the_specs_example():
    """The serial line guide's read of one holding register from unit 1:
    01 03 00 00 00 01, CRC 84 0A (low byte first)."""
    assert rtu_frame(1, Request.read(1, 3, 0, 1).pdu()).hex(" ") == "01 03 00 00 00 01 84 0a"
    assert crc16(bytes.fromhex("010300000001")) == 0x0A84


@given(st.integers(1, 247), st.binary(min_size=1, max_size=60))
def test_the_crc_is_pymodbus_s(unit, pdu):
    """Against pymodbus's own RTU framer, which shares no code with ours."""
    from pymodbus.framer.rtu import FramerRTU
    body = bytes((unit,)) + pdu
    theirs = body + FramerRTU.compute_CRC(body).to_bytes(2, "big")
    assert rtu_frame(unit, pdu) == theirs and rtu_valid(theirs)
    assert not rtu_valid(theirs[:-1] + bytes([theirs[-1] ^ 1]))


def test_the_requests_pdus_are_the_specs():
    """The application protocol's examples: read holding registers 108-110
    (03 00 6B 00 03), read input register 8 (04 00 08 00 01), write register
    1 = 3 (06 00 01 00 03), write registers 1-2 = 0x000A, 0x0102 (10 00 01
    00 02 04 00 0A 01 02)."""
    assert Request.read(1, 3, 107, 3).pdu().hex() == "03006b0003"
    assert Request.read(1, 4, 8, 1).pdu().hex() == "0400080001"
    assert Request.write(1, 6, 1, [3]).pdu().hex() == "0600010003"
    assert Request.write(1, 16, 1, [10, 258]).pdu().hex() == "100001000204000a0102"
    assert tcp_frame(0x1234, 7, b"\x03\x00\x00\x00\x01").hex() == "12340000000607" "0300000001"


READ = Request.read(1, 4, 0, 3)
WRITE = Request.write(1, 6, 0, [500])


@pytest.mark.parametrize("request_, unit, pdu, why", [
    (READ, 1, bytes.fromhex("0406" "0001 0002 0003"), None),
    (READ, 2, bytes.fromhex("0406" "0001 0002 0003"), "from unit 2"),
    (READ, 1, bytes.fromhex("0402" "0001"), "1 registers (2 bytes) where 3"),
    (READ, 1, bytes.fromhex("0408" "0001 0002 0003 0004"), "4 registers (8 bytes) where 3"),
    (READ, 1, bytes.fromhex("0306" "0001 0002 0003"), "function 3, not 4"),
    (READ, 1, bytes.fromhex("8402"), None),  # its exception form answers it
    (READ, 1, bytes.fromhex("8602"), "function 6 (its exception form), not 4"),
    (READ, 1, bytes.fromhex("0600 0001f4"), "function 6, not 4"),
    (WRITE, 1, bytes.fromhex("06 0000 01f4"), None),
    (WRITE, 1, bytes.fromhex("06 0000 01f5"), "value 501, where the write was to register 0, "
                                              "value 500"),
    (WRITE, 1, bytes.fromhex("06 0001 01f4"), "register 1"),
])
def test_a_reply_is_checked_against_its_request(request_, unit, pdu, why):
    got = request_.mismatch(unit, pdu)
    assert (got is None) if why is None else (why in got), got


def test_which_replies_look_alike():
    """On an RTU line a read's reply carries no address: reads of the same
    length look alike, a write's echo does not."""
    assert Request.read(1, 4, 1, 1).same_reply_as(Request.read(1, 4, 2, 1))
    assert not Request.read(1, 4, 1, 1).same_reply_as(Request.read(1, 4, 1, 2))
    assert not Request.read(1, 4, 1, 1).same_reply_as(Request.read(1, 3, 1, 1))
    assert not WRITE.same_reply_as(Request.write(1, 6, 0, [501]))


# ------------------------------------------------------------- the master
class ScriptedLine:
    """A line whose peer is a script: each entry is the exact frame the
    master must send and the replies it gets, as (delay after the send in s,
    bytes). A test fails on a frame sent out of script or a script left."""

    def __init__(self, script, framing="rtu"):
        self.framing, self.url = framing, "scripted"
        self.script = list(script)
        self.pending = []  # (time, bytes)

    def send(self, frame):
        assert self.script, f"sent {frame.hex(' ')} after the script ended"
        expected, replies = self.script.pop(0)
        assert frame == expected, f"sent {frame.hex(' ')}, expected {expected.hex(' ')}"
        now = time.perf_counter()
        self.pending += [(now + delay, data) for delay, data in replies]
        self.pending.sort(key=lambda item: item[0])
        return now

    def receive(self, until):
        now = time.perf_counter()
        nxt = self.pending[0][0] if self.pending else None
        if nxt is None or nxt > until:
            time.sleep(max(until - now, 0.0))
            return b""
        time.sleep(max(nxt - now, 0.0))
        data = self.pending.pop(0)[1]
        return data


def rtu(request):
    return rtu_frame(request.unit, request.pdu())


def reply(unit, *values, function=4):
    return rtu_frame(unit, bytes((function, 2 * len(values))) + struct.pack(
        f">{len(values)}H", *values))


def test_a_late_reply_is_never_taken_for_the_next_request():
    """The link issue's case: the reply to a read of register 1 comes 80 ms
    later (the timeout is 50 ms), so the retry's reply comes behind it, and
    register 2's behind that (a line keeps its order). The late one answers
    the read (the same request); the retry's, which looks like a reply to
    the next read of register 2, is taken for the retry's, not for it."""
    a, b = Request.read(1, 4, 1, 1), Request.read(1, 4, 2, 1)
    line = ScriptedLine([(rtu(a), [(0.08, reply(1, 111))]),
                         (rtu(a), [(0.035, reply(1, 111))]),
                         (rtu(b), [(0.02, reply(1, 222))])])
    master = ModbusMaster(line, timeout_s=0.05, retries=2)
    assert a.registers(master.transact(a)) == (111,)
    assert b.registers(master.transact(b)) == (222,)
    assert master.late == 1 and not line.script


def test_a_lost_reply_costs_a_retry_never_a_value():
    """The reply to a read of register 1 is lost; its retry's is taken for
    the lost one's (they look the same, and it is the same request), so the
    retry still waits when register 2 is read: register 2's first reply is
    taken for it and discarded, and the read is tried again; its value is
    register 2's."""
    a, b = Request.read(1, 4, 1, 1), Request.read(1, 4, 2, 1)
    line = ScriptedLine([(rtu(a), []), (rtu(a), [(0.002, reply(1, 111))]),
                         (rtu(b), [(0.002, reply(1, 222))]),
                         (rtu(b), [(0.002, reply(1, 222))])])
    master = ModbusMaster(line, timeout_s=0.03, retries=2)
    assert a.registers(master.transact(a)) == (111,)
    assert b.registers(master.transact(b)) == (222,)
    assert master.exchanges == 4 and not line.script


def test_a_late_reply_of_another_kind_is_discarded_not_used():
    """A write's echo held past the timeout, then the monitor read: the held
    echo answers the write's retry (the same request), the retry's own comes
    behind it (a line keeps its order) during the read, and is discarded; the
    read's reply is the answer. (Each frame 40 ms or more from the next event:
    with 1 ms between them a loaded machine's scheduling reordered them.)"""
    w, r = Request.write(1, 6, 0, [500]), Request.read(1, 4, 0, 3)
    # t = 0: the write; 0.2: its retry; 0.28: the held echo (the read sent);
    # >= 0.32: the retry's echo, during the read; 0.42: the read's reply (its timeout 0.48)
    line = ScriptedLine([(rtu(w), [(0.28, rtu(w))]),
                         (rtu(w), [(0.12, rtu(w))]),
                         (rtu(r), [(0.14, reply(1, 500, 4000, 1000))])])
    master = ModbusMaster(line, timeout_s=0.2, retries=2)
    master.transact(w)
    assert r.registers(master.transact(r)) == (500, 4000, 1000)
    assert master.late == 1


def test_modbus_tcp_matches_the_transaction_id():
    """A late reply to transaction 1 arrives while transaction 3 waits: it
    is told apart by its id, though its bytes would answer the request."""
    a, b = Request.read(1, 4, 1, 1), Request.read(1, 4, 2, 1)

    def tcp(tid, req):
        return tcp_frame(tid, 1, req.pdu())

    def answer(tid, value):
        return tcp_frame(tid, 1, bytes((4, 2)) + struct.pack(">H", value))
    line = ScriptedLine([(tcp(1, a), []),
                         (tcp(2, a), [(0.001, answer(2, 111))]),
                         (tcp(3, b), [(0.001, answer(1, 111)), (0.003, answer(3, 222))])],
                        framing="tcp")
    master = ModbusMaster(line, timeout_s=0.05, retries=2)
    assert a.registers(master.transact(a)) == (111,)
    assert b.registers(master.transact(b)) == (222,)
    assert master.late == 1


def test_a_reply_with_the_wrong_register_count_is_a_fault_never_a_value():
    r = Request.read(1, 4, 0, 3)
    line = ScriptedLine([(rtu(r), [(0.001, reply(1, 1, 2, 3, 4))])] * 2)
    master = ModbusMaster(line, timeout_s=0.03, retries=1)
    with pytest.raises(MismatchedReply, match="4 registers .8 bytes. where 3"):
        master.transact(r)


def test_garbage_before_a_frame_is_dropped():
    r = Request.read(1, 4, 0, 1)
    line = ScriptedLine([(rtu(r), [(0.001, b"\x00\xff\x13" + reply(1, 7))])])
    master = ModbusMaster(line, timeout_s=0.05, retries=0)
    assert r.registers(master.transact(r)) == (7,) and master.garbage_bytes == 3


def test_a_busy_unit_is_asked_again_within_the_timeout():
    """Exception 6 (device busy) once: the request goes again and its answer
    is used; busy for longer than the timeout: DeviceError with the code."""
    r = Request.read(1, 4, 0, 1)
    busy = rtu_frame(1, b"\x84\x06")
    line = ScriptedLine([(rtu(r), [(0.001, busy)]), (rtu(r), [(0.001, reply(1, 9))])])
    assert r.registers(ModbusMaster(line, 0.05, 0).transact(r)) == (9,)
    line = ScriptedLine([(rtu(r), [(0.001, busy)])] * 200)
    with pytest.raises(DeviceError, match="exception 6 .device busy.") as caught:
        ModbusMaster(line, 0.02, 0).transact(r)
    assert caught.value.code == 6


def test_silence_is_a_timeout_and_bytes_without_a_frame_are_garbled():
    r = Request.read(1, 4, 0, 1)
    with pytest.raises(DeviceTimeout, match="no reply from unit 1"):
        ModbusMaster(ScriptedLine([(rtu(r), [])] * 3), 0.01, 2).transact(r)
    broken = bytearray(reply(1, 7))
    broken[-1] ^= 0xFF
    with pytest.raises(GarbledReply, match="7 bytes came back from unit 1 but no valid RTU"):
        ModbusMaster(ScriptedLine([(rtu(r), [(0.001, bytes(broken))])]), 0.02, 0).transact(r)


def test_a_local_echo_is_read_and_checked():
    """[module] echo = true: the echo, then the reply. A wrong or missing
    echo is refused, naming it; an echo on a line said to have none too."""
    r = Request.read(1, 4, 0, 1)
    line = ScriptedLine([(rtu(r), [(0.001, rtu(r)), (0.003, reply(1, 5))])])
    assert r.registers(ModbusMaster(line, 0.05, 0, echo=True).transact(r)) == (5,)
    wrong = bytearray(rtu(r))
    wrong[3] ^= 0x10
    line = ScriptedLine([(rtu(r), [(0.001, bytes(wrong)), (0.003, reply(1, 5))])])
    with pytest.raises(EchoMismatch, match="is not the request sent"):
        ModbusMaster(line, 0.05, 0, echo=True).transact(r)
    with pytest.raises(EchoMismatch, match="no echo of the request came back"):
        ModbusMaster(ScriptedLine([(rtu(r), [])]), 0.02, 0, echo=True).transact(r)
    line = ScriptedLine([(rtu(r), [(0.001, rtu(r)), (0.003, reply(1, 5))])])
    with pytest.raises(EchoMismatch, match=r"set \[module\] echo = true"):
        ModbusMaster(line, 0.05, 0).transact(r)
