"""Wire format, decoder robustness (hypothesis) and scripted exchanges."""
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller import K8P, Codec, DeviceError, DeviceTimeout, GarbledReply, K8PDriver
from controller.link.ascii_codec import MAX_FRAME, Decoder, encode, parse

pytestmark = pytest.mark.nojit


def test_frame_layout():
    frame = encode(0x1F, "SET", "5000.000")
    assert frame.startswith(b"$1F:SET:5000.000*") and frame.endswith(b"\n")
    assert parse(frame) == (0x1F, ["SET", "5000.000"])
    assert parse(frame.replace(b"5000", b"5001")) is None  # checksum
    with pytest.raises(ValueError):
        encode(1, "SET", "a*b")


@given(st.binary(max_size=4000))
def test_random_bytes_never_crash_and_never_yield_a_frame(data):
    d = Decoder()
    frames = d.feed(data)
    # a random frame passes CRC-32 with probability 2^-32: none is expected
    assert frames == []
    assert len(d._buf) <= MAX_FRAME


@st.composite
def traffic(draw):
    """A stream of valid frames, some mutated in a burst of up to 4 bytes
    (32 bits, which CRC-32 always detects), with garbage between them."""
    sent, stream = [], b""
    for _ in range(draw(st.integers(1, 12))):
        seq = draw(st.integers(0, 255))
        value = draw(st.floats(0, 1e5, allow_nan=False))
        frame = bytearray(encode(seq, "SET", f"{value:.3f}"))
        if draw(st.booleans()):
            at = draw(st.integers(1, len(frame) - 2))
            width = draw(st.integers(1, 4))
            for k in range(at, min(at + width, len(frame) - 1)):
                frame[k] ^= draw(st.integers(1, 255))
        else:
            sent.append(parse(bytes(frame)))
        stream += draw(st.binary(max_size=20)).replace(b"$", b"") + bytes(frame)
    return sent, stream


@given(traffic(), st.integers(1, 64))
def test_decoder_yields_only_what_was_sent(case, chunk):
    sent, stream = case
    d = Decoder()
    got = []
    for k in range(0, len(stream), chunk):
        got += d.feed(stream[k:k + chunk])
        # its state stays bounded whatever comes (what "never hangs" rests on:
        # every byte is consumed or dropped, none waits for ever)
        assert d.buffered <= MAX_FRAME
    for frame in got:
        assert frame in sent
    assert len(got) <= len(sent)


class ScriptedTransport:
    """pymeasure-style: the exact bytes expected and the bytes replied, in
    order; fails on anything else and if an exchange was left unused."""

    def __init__(self, exchanges):
        self.exchanges = list(exchanges)
        self.pending = b""

    def write(self, data):
        assert self.exchanges, f"unexpected write {data!r}"
        expected, reply = self.exchanges.pop(0)
        assert data == expected
        self.pending += reply

    def read_available(self, timeout_s):
        out, self.pending = self.pending, b""
        if not out:
            time.sleep(min(timeout_s, 0.001))
        return out

    def done(self):
        assert not self.exchanges, f"unused exchanges {self.exchanges}"


def test_scripted_driver_exchange():
    t = ScriptedTransport([
        (b"$01:ID*" + encode(1, "ID")[7:], encode(1, "OK", "K8P-SIM,100000,24.4141")),
        (encode(2, "SET", "5000.000"), encode(2, "OK", "4990.500")),
        (encode(3, "GET"), encode(3, "OK", "5000.000")),
        (encode(4, "VENT"), encode(4, "OK", "0")),
        # the vent read back: still falling, then vented
        (encode(5, "GET"), encode(5, "OK", "2500.000")),
        (encode(6, "GET"), encode(6, "OK", "40.000")),
    ])
    drv = K8PDriver(Codec(t, timeout_s=0.05), K8P)
    assert drv.identify().startswith("K8P-SIM")
    assert drv.set_pressure(5000.0) == 4990.5
    assert drv.read_pressure() == 5000.0
    drv.vent()
    t.done()


def test_a_vent_that_does_not_read_back_as_vented_is_not_reported_as_one():
    """VENT acknowledged, but the output stays up (a stuck valve): NotVented,
    after the regulator's vent time, naming the pressure."""
    from controller.errors import NotVented
    script = [(encode(1, "VENT"), encode(1, "OK", "0"))]
    script += [(encode(k, "GET"), encode(k, "OK", "9980.000")) for k in range(2, 256)]
    t = ScriptedTransport(script)
    drv = K8PDriver(Codec(t, timeout_s=0.05), K8P)
    with pytest.raises(NotVented, match="reads 9980 Pa"):
        drv.vent()
    assert K8P.vented_pa == 100.0 and 0.2 < K8P.vent_time_s < 0.5


def test_out_of_range_setpoint_is_never_sent():
    t = ScriptedTransport([])  # any write fails the test
    drv = K8PDriver(Codec(t), K8P)
    for bad in (-1.0, K8P.full_scale_pa * 1.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="outside the device range"):
            drv.set_pressure(bad)
    t.done()


def test_stale_replies_are_dropped_and_retries_counted():
    t = ScriptedTransport([
        (encode(1, "GET"), b""),  # no answer: timeout, retry
        (encode(2, "GET"), encode(1, "OK", "1.0") + encode(2, "OK", "2.000")),  # late answer first
    ])
    codec = Codec(t, timeout_s=0.01, retries=2)
    assert K8PDriver(codec, K8P).read_pressure() == 2.0
    assert codec.retried == 1
    t.done()


def test_timeout_garbled_and_refused():
    silent = ScriptedTransport([(encode(k, "GET"), b"") for k in (1, 2, 3)])
    with pytest.raises(DeviceTimeout, match="no reply within 10 ms, 3 tries"):
        Codec(silent, timeout_s=0.01, retries=2).request("GET")
    bad = encode(1, "OK", "5.000")[:-3] + b"00\n"
    garbled = ScriptedTransport([(encode(1, "GET"), bad), (encode(2, "GET"), bad)])
    with pytest.raises(GarbledReply, match="garbled"):
        Codec(garbled, timeout_s=0.01, retries=1).request("GET")
    refused = ScriptedTransport([(encode(1, "SET", "1"), encode(1, "ER", "RANGE"))])
    with pytest.raises(DeviceError, match="RANGE"):
        Codec(refused).request("SET", "1")
