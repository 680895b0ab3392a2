"""The Modbus RTU device path: a real pymodbus server (cli.py regulator-sim
--protocol modbus) in its own process, a real pymodbus client, over a
pseudo-terminal pair (the RS-485 line, timed at the profile's baud) or a TCP
socket. No mocks of pymodbus."""
import dataclasses
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from controller.link.register_map import load_profile, parse_profile
from controller.errors import DeviceError, DeviceTimeout, InvalidSetting
from controller.link.protocols import open_regulator
from controller.link.stream import LOG_COLUMNS
from sim_helpers import DEVICE_SIDE, device_events, regulator_sim, vented_by_the_controller

PROFILE = os.path.join(ROOT, "devices", "generic_ao.toml")


@pytest.fixture
def heights(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("t_s,height_mm\n0,5\n2,8\n")
    return str(path)


# ------------------------------------------------------------- the profile
def test_profile_scalings():
    p = load_profile(PROFILE)
    assert p.unit_id == 1 and p.baud == 115200 and p.has_input
    assert p.resolution_pa == pytest.approx(10.0)  # 1 mV of 10 V over 100 kPa
    for pressure in (0.0, 123.456, 5000.0, 99999.99, 100e3):
        counts = p.counts_for(pressure)
        assert p.pressure_of_output(counts) <= pressure + 1e-9  # never above the ask
        assert pressure - p.pressure_of_output(counts) < p.resolution_pa
    assert p.counts_for(2e5) == 10000 and p.counts_for(-5.0) == 0
    assert p.input_counts(5000.0) == 500
    # the line's floor: 31 bytes of 10 bits and four 1.75 ms silences at 115200 baud
    assert p.exchange_time_s() == pytest.approx(31 * 10 / 115200 + 4 * 1.75e-3)
    slow = dataclasses.replace(p, baud=9600)
    assert slow.exchange_time_s() == pytest.approx(31 * 10 / 9600 + 4 * 3.5 * 10 / 9600)


@pytest.mark.parametrize("change, needle", [
    ({"module": {"unit_id": 0, "baud": 9600}}, "unit_id"),
    ({"module": {"unit_id": 1, "baud": 1234}}, "module.baud"),
    ({"output": {"function": 5, "register": 0, "counts_per_volt": 1000, "max_counts": 10000}},
     "output.function"),
    ({"output": {"register": 0, "counts_per_volt": 1000, "max_counts": 20000}}, "exceeds"),
    ({"extra": {}}, "unknown section"),
    ({"module": {"unit_id": 1, "baud": 9600, "speed": 3}}, "module.speed"),
    ({"input": {"function": 4}}, "input.register"),
])
def test_profile_errors_name_the_key(change, needle):
    import tomllib
    with open(PROFILE, "rb") as fh:
        raw = tomllib.load(fh)
    raw.update(change)
    with pytest.raises(InvalidSetting, match=needle):
        parse_profile(raw, "p.toml")


# ------------------------------------------------------------- streaming
@pytest.mark.parametrize("port", ["pty", "socket://127.0.0.1:0"])
def test_stream_over_modbus(port, heights, tmp_path):
    """The same stream as the ASCII protocol's: the same log columns, the
    deadline report; with an ideal regulator the monitor input reads back
    the command to one count."""
    log = tmp_path / "run.parquet"
    with regulator_sim("--protocol", "modbus", "--port", port, "--ideal") as (url, proc):
        r = run_cli("stream", "--protocol", "modbus", "--port", url, "--force-n", "1",
                    "--heights", heights, "--rate-hz", "50", "--log", log)
    assert r.returncode == 0, r.stderr
    # 101 ticks, less any skipped after a hiccup of a loaded machine
    sent = int(re.search(r"streamed (\d+) ticks at 50 Hz", r.stdout).group(1))
    skipped = re.search(r"(\d+) skipped", r.stdout)
    assert sent + (int(skipped.group(1)) if skipped else 0) == 101 and "late" in r.stdout
    frame = pd.read_parquet(log)
    assert tuple(frame.columns) == LOG_COLUMNS and len(frame) == sent
    steps = frame.pressure_setpoint_pa.to_numpy() / 10.0  # whole counts of 10 Pa
    assert np.allclose(steps, np.round(steps), atol=1e-9)
    assert (frame.pressure_readback_pa - frame.pressure_setpoint_pa).abs().max() <= 10.0


def test_driver_api_and_the_module_watchdog():
    """open_regulator(port, "modbus"): set and read back; left alone longer
    than the module's watchdog (0.5 s), the module sets its safe output and
    the K8P vents."""
    with regulator_sim("--protocol", "modbus", "--ideal") as (url, proc):
        with open_regulator(url, "modbus", device_profile=PROFILE, timeout_s=0.2) as d:
            assert "unit 1" in d.identify()
            assert d.set_pressure(5000.0) == pytest.approx(5000.0)
            assert d.read_pressure() == pytest.approx(5000.0)
            time.sleep(0.3)
            assert d.read_pressure() == pytest.approx(5000.0)  # reads do not feed the watchdog
            time.sleep(0.5)
            assert d.read_pressure() == 0.0
            d.set_pressure(3000.0)
            d.vent()
            assert d.read_pressure() == 0.0


def test_exception_response_and_a_silent_unit():
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0") as (url, _):
        bad = dataclasses.replace(load_profile(PROFILE), out_register=100)
        with open_regulator(url, "modbus", device_profile=bad, timeout_s=0.2) as d:
            with pytest.raises(DeviceError, match="illegal data address"):
                d.set_pressure(1000.0)
        with open_regulator(url, "modbus", device_profile=PROFILE, unit_id=9, timeout_s=0.05, retries=0) as d:
            with pytest.raises(DeviceTimeout, match="unit 9"):
                d.set_pressure(1000.0)


@pytest.mark.parametrize("fault, needle", [
    ("--exit-after", "is gone"),
    ("--stall-after", "no reply"),
    ("--garble-after", "no valid RTU frame"),
])
def test_faults_end_safe(fault, needle, heights, tmp_path):
    """A vanished port, a silent module, garbled replies: exit 1, one line
    that says what happened and whether the vent went through, and the
    ticks so far logged (21 requests: the identity read and 10 ticks). On
    the device's side (its own vents off): a vanished or silent module was
    never vented, as the stream says; through garbled replies the vent's
    write did land, though the stream could not confirm it."""
    log, state = tmp_path / "run.parquet", tmp_path / "device.jsonl"
    with regulator_sim("--protocol", "modbus", fault, "21", *DEVICE_SIDE,
                       "--state-log", state) as (url, proc):
        r = run_cli("stream", "--protocol", "modbus", "--port", url, "--force-n", "1",
                    "--heights", heights, "--rate-hz", "50", "--log", log, "--timeout-ms", "50")
    assert r.returncode == 1, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr
    assert "stopped at tick 10" in r.stderr and "could not vent" in r.stderr
    assert len(pd.read_parquet(log)) == 10
    assert vented_by_the_controller(state) == (fault == "--garble-after"), device_events(state)


def test_sigterm_vents_through_the_module(heights, tmp_path):
    long = tmp_path / "long.csv"
    long.write_text("t_s,height_mm\n0,5\n60,8\n")
    state = tmp_path / "device.jsonl"
    with regulator_sim("--protocol", "modbus", "--ideal", "--port", "socket://127.0.0.1:0",
                       *DEVICE_SIDE, "--state-log", state) as (url, _):
        proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                                 "--protocol", "modbus", "--port", url, "--force-n", "1",
                                 "--heights", str(long), "--rate-hz", "50"], cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        from sim_helpers import wait_for_event
        wait_for_event(state, "command")  # streaming, however long the start took
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 143, err
        assert "vented the regulator" in err
        with open_regulator(url, "modbus", device_profile=PROFILE, timeout_s=0.2) as d:
            assert d.read_pressure() == 0.0  # over a second link: the module did not vent itself
    assert vented_by_the_controller(state), device_events(state)


@pytest.mark.parametrize("args, needle", [
    (["--protocol", "ascii", "--unit-id", "3"], "--protocol modbus"),
    (["--protocol", "modbus", "--device-profile", "/nonexistent.toml"], "no such file"),
    (["--protocol", "modbus", "--unit-id", "300"], "--unit-id 300"),
    (["--protocol", "rtu"], "invalid choice"),
])
def test_stream_bad_modbus_options(args, needle, heights):
    r = run_cli("stream", "--port", "/dev/null", "--force-n", "1", "--heights", heights, *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr


def test_simulator_bad_modbus_options():
    r = run_cli("regulator-sim", "--protocol", "modbus", "--device-profile", "/nonexistent.toml")
    assert r.returncode == 2 and "no such file" in r.stderr
    r = run_cli("regulator-sim", "--unit-id", "2")
    assert r.returncode == 2 and "--protocol modbus" in r.stderr


# ------------------------------------------------------------- signals and offsets (issue 35)
LOOP = os.path.join(ROOT, "devices", "generic_4_20ma_rig.toml")


def test_a_4_20ma_profile_scales_from_4ma():
    """0 Pa is 4 mA (4000 counts), full scale 20 mA; one count is 6.25 Pa;
    a vent writes 4000; counts below 4 mA never go out."""
    p = load_profile(LOOP)
    assert (p.signal_unit, p.signal_at_zero, p.signal_full_scale) == ("mA", 4.0, 20.0)
    assert p.counts_for(0.0) == 4000 == p.out_safe_counts and p.counts_for(-50.0) == 4000
    assert p.counts_for(9000.0) == 4000 + 1440 and p.counts_for(1e6) == 20000
    assert p.resolution_pa == pytest.approx(6.25)
    assert p.pressure_of_input(5440) == pytest.approx(9000.0, abs=1e-9)
    assert p.sensor("force").value(4000) == pytest.approx(0.0, abs=1e-12)


def _raw(path, section, **keys):
    import tomllib
    with open(path, "rb") as fh:
        raw = tomllib.load(fh)
    raw[section].update(keys)
    return raw


@pytest.mark.parametrize("path, section, keys, needle", [
    (LOOP, "output", {"safe_counts": 0}, "output.safe_counts = 0: commands -25 kPa; the safe "
                                         "output must command 0 Pa (4000 counts"),
    (LOOP, "output", {"counts_per_volt": 1000.0},
     "output.counts_per_volt: the regulator's signal is in mA"),
    (PROFILE, "regulator", {"volts_at_zero": 10.0}, "regulator.volts_at_zero = 10 must be >= 0 "
                                                    "and below volts_full_scale = 10"),
    (PROFILE, "regulator", {"milliamps_full_scale": 20.0}, "needs volts_full_scale"),
    (PROFILE, "output", {"offset_counts": -5.0}, "output.offset_counts = -5: 0 Pa would be -5"),
])
def test_a_signal_s_scaling_is_checked(path, section, keys, needle):
    with pytest.raises(InvalidSetting) as caught:
        parse_profile(_raw(path, section, **keys), "p.toml")
    assert needle in str(caught.value), str(caught.value)


def test_a_half_to_four_and_a_half_volt_regulator():
    """0.5-4.5 V over 0-100 kPa on a 0-10 V module: 0 Pa is 500 mV, and
    the safe output is 500 counts."""
    raw = _raw(PROFILE, "regulator", volts_at_zero=0.5, volts_full_scale=4.5)
    raw["output"].update(max_counts=4500, safe_counts=500)
    p = parse_profile(raw, "p.toml")
    assert p.counts_for(0.0) == 500 and p.counts_for(50e3) == 2500
    assert p.pressure_of_input(4500) == pytest.approx(100e3)
