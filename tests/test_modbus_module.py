"""The simulated module behaves like a module (issue 35, item 8), seen by
clients this project did not write: minimalmodbus over the pseudo-terminal
(Modbus RTU), uModbus over Modbus TCP and RTU over TCP, and raw frames
whose CRC pymodbus computes. And the profile forms the link issue added,
streamed: a line's local echo, a 4-20 mA loop."""
import os
import socket
import struct
import time

import pandas as pd
import pytest
import serial

from cli_helpers import ROOT, run_cli
from sim_helpers import regulator_sim

RIG = os.path.join(ROOT, "devices", "generic_aio_rig.toml")
CURRENT_LOOP = os.path.join(ROOT, "devices", "generic_4_20ma_rig.toml")


def _crc(body):
    from pymodbus.framer.rtu import FramerRTU
    return body + FramerRTU.compute_CRC(body).to_bytes(2, "big")


def _instrument(port, unit=1):
    import minimalmodbus
    inst = minimalmodbus.Instrument(port, unit)
    inst.serial.baudrate = 115200
    inst.serial.timeout = 0.5
    inst.clear_buffers_before_each_transaction = True
    return inst


def test_minimalmodbus_reads_and_writes_the_module_over_the_pty():
    """Write 5 kPa (500 mV) to the output; the monitor input reads it back,
    the output register holds it, the idle inputs read 0 V."""
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile", RIG) as (port, _):
        inst = _instrument(port)
        try:
            inst.write_register(0, 500, functioncode=6)
            assert inst.read_register(0, functioncode=4) == 500
            assert inst.read_register(0, functioncode=3) == 500
            assert inst.read_registers(0, 3, functioncode=4) == [500, 0, 0]
            inst.write_registers(0, [300])
            assert inst.read_register(0, functioncode=4) == 300
        finally:
            inst.serial.close()


def test_a_broadcast_write_is_executed_and_not_answered():
    """Unit 0 (broadcast): minimalmodbus waits for no reply; the module sets
    its output all the same."""
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile", RIG,
                       "--watchdog-s", 60) as (port, _):
        everyone = _instrument(port, 0)
        try:
            everyone.write_register(0, 700)
        finally:
            everyone.serial.close()
        inst = _instrument(port)
        try:
            assert inst.read_register(0, functioncode=3) == 700
            assert inst.read_register(0, functioncode=4) == 700
        finally:
            inst.serial.close()


def _exchange(link, frame):
    """Everything that comes back within the link's timeout (0.3 s)."""
    link.write(frame)
    return link.read(256)


def test_an_unknown_function_gets_exception_01_and_the_next_request_its_answer():
    """Function 0x41: 01 C1 01 (illegal function); a truncated frame costs
    itself only; then a read is answered. Over the pty (RTU, a frame ends at
    its silence) and RTU over TCP."""
    for where in ("pty", "socket://127.0.0.1:0"):
        with regulator_sim("--protocol", "modbus", "--ideal", "--port", where) as (port, _):
            link = serial.serial_for_url(port, baudrate=115200, timeout=0.3)
            try:
                assert _exchange(link, _crc(b"\x01\x41")) == _crc(b"\x01\xc1\x01")
                assert _exchange(link, _crc(b"\x01\x04\x00\x00\x00\x01")[:5]) == b""
                read = _exchange(link, _crc(b"\x01\x04\x00\x00\x00\x01"))
                assert read == _crc(b"\x01\x04\x02\x00\x00"), read.hex(" ")
                assert _exchange(link, _crc(b"\x01\x04\x00\x64\x00\x01")) == \
                    _crc(b"\x01\x84\x02")  # register 100: illegal data address
                assert _exchange(link, _crc(b"\x01\x04\x00\x00\x00\x7e")) == \
                    _crc(b"\x01\x84\x03")  # 126 registers: illegal data value
                assert _exchange(link, _crc(b"\x09\x04\x00\x00\x00\x01")) == b""  # unit 9
            finally:
                link.close()


def test_umodbus_over_modbus_tcp_and_rtu_over_tcp():
    """uModbus builds and checks its own frames (MBAP, and RTU's CRC)."""
    from umodbus.client import tcp
    from umodbus.client.serial import rtu
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile", RIG, "--port",
                       "tcp://127.0.0.1:0") as (port, _):
        host, number = port[len("tcp://"):].rsplit(":", 1)
        with socket.create_connection((host, int(number)), timeout=1.0) as sock:
            tcp.send_message(tcp.write_single_register(1, 0, 800), sock)
            assert tcp.send_message(tcp.read_input_registers(1, 0, 3), sock) == [800, 0, 0]
            assert tcp.send_message(tcp.read_holding_registers(1, 0, 1), sock) == [800]
            frame = struct.pack(">HHHB", 7, 0, 2, 1) + b"\x41"
            sock.sendall(frame)
            assert sock.recv(64) == struct.pack(">HHHB", 7, 0, 3, 1) + b"\xc1\x01"
    with regulator_sim("--protocol", "modbus", "--ideal", "--port",
                       "socket://127.0.0.1:0") as (port, _):
        link = serial.serial_for_url(port, timeout=1.0)
        try:
            rtu.send_message(rtu.write_single_register(1, 0, 600), link)
            assert rtu.send_message(rtu.read_input_registers(1, 0, 1), link) == [600]
        finally:
            link.close()


@pytest.mark.parametrize("profile, safe", [(RIG, 0), (CURRENT_LOOP, 4000)])
def test_after_its_watchdog_the_output_register_reads_the_safe_counts(profile, safe):
    """Left alone past its 0.5 s watchdog, the module's output register holds
    its safe counts (4000 on a 4-20 mA loop), not the last value written,
    and the regulator reads vented."""
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile",
                       profile) as (port, _):
        inst = _instrument(port)
        try:
            inst.write_register(0, safe + 900)
            assert inst.read_register(0, functioncode=3) == safe + 900
            time.sleep(0.9)
            assert inst.read_register(0, functioncode=3) == safe
            assert inst.read_register(0, functioncode=4) == safe
        finally:
            inst.serial.close()


def _with_echo(tmp_path, echo):
    text = open(os.path.join(ROOT, "devices", "generic_ao.toml")).read()
    path = tmp_path / ("echo.toml" if echo else "plain.toml")
    path.write_text(text.replace("bytesize = 8\n", f"bytesize = 8\necho = {str(echo).lower()}\n"))
    return path


@pytest.fixture
def heights(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("t_s,height_mm\n0,5\n1,8\n")
    return str(path)


def test_a_line_that_echoes_streams_with_echo_true(tmp_path, heights):
    """[module] echo = true through a line that echoes every request (a
    2-wire RS-485 adapter): the stream reads each echo, then each reply, and
    every read-back is its command. The same line with echo = false, and
    echo = true on a line without one, are refused naming the echo."""
    echo, plain = _with_echo(tmp_path, True), _with_echo(tmp_path, False)
    log = tmp_path / "run.parquet"
    with regulator_sim("--protocol", "modbus", "--ideal", "--line-echo", "--device-profile",
                       echo) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--device-profile", echo, "--port", port,
                      "--force-n", 1, "--heights", heights, "--rate-hz", 20, "--log", log)
        assert out.returncode == 0, out.stdout + out.stderr
        frame = pd.read_parquet(log)
        assert (frame.pressure_readback_pa - frame.pressure_setpoint_pa).abs().max() < 1e-6
        out = run_cli("stream", "--protocol", "modbus", "--device-profile", plain, "--port",
                      port, "--force-n", 1, "--heights", heights)
        assert out.returncode == 1 and "set [module] echo = true" in out.stderr, out.stderr
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile", echo) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--device-profile", echo, "--port", port,
                      "--force-n", 1, "--heights", heights, "--rate-hz", 20)
    assert out.returncode == 1 and "no echo of the request came back" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


def test_a_4_20ma_loop_streams_and_vents_at_4ma(tmp_path, heights):
    """The shipped 4-20 mA rig profile: each command is 4000 counts plus 160
    a kPa (one count is 6.25 Pa), the monitor reads it back, and the vent
    writes 4000 counts (4 mA: 0 Pa), read over a second client after the
    stream (the module's own watchdog held off for a minute)."""
    log = tmp_path / "run.parquet"
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile", CURRENT_LOOP,
                       "--watchdog-s", 60, "--port", "tcp://127.0.0.1:0") as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--device-profile", CURRENT_LOOP,
                      "--port", port, "--force-n", 1, "--heights", heights, "--rate-hz", 20,
                      "--log", log)
        assert out.returncode == 0, out.stdout + out.stderr
        from umodbus.client import tcp
        host, number = port[len("tcp://"):].rsplit(":", 1)
        with socket.create_connection((host, int(number)), timeout=1.0) as sock:
            assert tcp.send_message(tcp.read_holding_registers(1, 0, 1), sock) == [4000]
    frame = pd.read_parquet(log)
    counts = 4000 + frame.pressure_setpoint_pa / 6.25
    assert (counts - counts.round()).abs().max() < 1e-9 and (counts > 4000).all()
    assert (frame.pressure_readback_pa - frame.pressure_setpoint_pa).abs().max() < 1e-6
