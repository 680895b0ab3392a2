"""Streaming: two processes over a pseudo-terminal, and the fault paths."""
import re

import numpy as np
import pandas as pd
import pytest

from cli_helpers import run_cli
from controller import K8P, ForceController, K8PDriver, SetpointChain
from membrane import load_table
from sim_helpers import regulator_sim
from conftest import DEFAULT_TABLE


@pytest.fixture()
def heights(tmp_path):
    path = tmp_path / "h.csv"
    pd.DataFrame({"t_s": [0.0, 1.0, 2.0], "height_mm": [5.0, 15.0, 5.0]}).to_csv(path, index=False)
    return path


def test_stream_end_to_end(heights, tmp_path):
    log = tmp_path / "log.parquet"
    with regulator_sim("--ideal") as (port, proc):
        out = run_cli("stream", "--port", port, "--force-n", 1, "--heights", heights,
                      "--log", log, "--rate-hz", 100)
    assert out.returncode == 0, out.stderr
    # 201 ticks, less any skipped after a hiccup of a loaded machine (the
    # suite runs on every core: another test's work can delay a tick)
    sent = int(re.search(r"streamed (\d+) ticks at 100 Hz", out.stdout).group(1))
    skipped = re.search(r"(\d+) skipped", out.stdout)
    skipped = int(skipped.group(1)) if skipped else 0
    # (what is guarded: every tick either sent on time or skipped, none sent
    # late; most of them sent, however loaded the machine)
    assert sent + skipped == 201 and skipped < sent, out.stdout
    frame = pd.read_parquet(log)
    assert list(frame.columns) == ["t_s", "height_m", "force_target_n", "pressure_setpoint_pa",
                                   "pressure_readback_pa", "late"]
    assert len(frame) == sent
    ticks = np.rint(frame.t_s.to_numpy() * 100.0)  # each logged tick on the 100 Hz grid
    np.testing.assert_allclose(frame.t_s, ticks / 100.0)
    assert ticks[0] == 0 and ticks[-1] == 200 and len(set(ticks)) == sent
    # every tick sent carries the trajectory's height at its own time
    np.testing.assert_allclose(frame.height_m, np.interp(frame.t_s, [0.0, 1.0, 2.0],
                                                         [0.005, 0.015, 0.005]))
    # the setpoints are the chain applied to the interpolant, and read back (ideal device)
    fc = ForceController(load_table(DEFAULT_TABLE))
    chain = SetpointChain.for_profile(K8P)
    # logged as sent: the wire's 3 decimals, rounded down (issue 10: never above the chain)
    wire = K8PDriver(None, K8P).wire_value
    expected = [wire(chain(fc.pressure(h, 1.0), t)) for h, t in zip(frame.height_m, frame.t_s)]
    np.testing.assert_allclose(frame.pressure_setpoint_pa, expected)
    np.testing.assert_allclose(frame.pressure_readback_pa, frame.pressure_setpoint_pa,
                               atol=1e-3)
    assert frame.pressure_setpoint_pa.max() > 1e4 > frame.pressure_setpoint_pa.min() > 3e3


@pytest.mark.parametrize("fault, needle", [
    ("--stall-after", "no reply within"),
    ("--garble-after", "garbled"),
    ("--exit-after", "vanished"),
])
def test_faults_stop_the_stream(heights, tmp_path, fault, needle):
    """The stream stops on the fault and says whether it vented; the
    device's side (its own vents off) agrees: a silent or vanished bridge
    was never vented; through garbled replies the VENT landed, unconfirmed."""
    from sim_helpers import DEVICE_SIDE, device_events, vented_by_the_controller
    log, state = tmp_path / "log.parquet", tmp_path / "device.jsonl"
    with regulator_sim("--ideal", fault, 30, *DEVICE_SIDE, "--state-log", state) as (port, proc):
        out = run_cli("stream", "--port", port, "--force-n", 1, "--heights", heights,
                      "--log", log, "--timeout-ms", 20)
    assert out.returncode == 1, out.stdout + out.stderr
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert "stopped at tick" in out.stderr and "could not vent" in out.stderr
    assert vented_by_the_controller(state) == (fault == "--garble-after"), device_events(state)
    logged = pd.read_parquet(log)
    assert 20 <= len(logged) <= 30  # the ticks before the fault, then nothing more


@pytest.mark.parametrize("args, needle", [
    (["--force-n", -1], "--force-n -1.0"), (["--force-n", 9], "outside the table"),
    (["--rate-hz", 5000], "--rate-hz 5000.0"), (["--rate-hz", 0], "--rate-hz 0.0"),
    (["--log", "x.csv"], ".parquet"),
])
def test_bad_stream_requests_exit_2(heights, args, needle):
    base = {"--force-n": 1}
    argv = ["stream", "--port", "/dev/null", "--heights", heights]
    if "--force-n" not in args:
        argv += ["--force-n", base["--force-n"]]
    out = run_cli(*argv, *args)
    assert out.returncode == 2 and needle in out.stderr and "Traceback" not in out.stderr


def test_heights_outside_the_table_are_refused(tmp_path):
    path = tmp_path / "far.csv"
    pd.DataFrame({"t_s": [0.0, 1.0], "height_mm": [5.0, 25.0]}).to_csv(path, index=False)
    out = run_cli("stream", "--port", "/dev/null", "--force-n", 1, "--heights", path)
    assert out.returncode == 2 and "leave the table" in out.stderr
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"t": [0.0, 1.0], "h": [5.0, 6.0]}).to_csv(bad, index=False)
    out = run_cli("stream", "--port", "/dev/null", "--force-n", 1, "--heights", bad)
    assert out.returncode == 2 and "missing column" in out.stderr


def test_unopenable_port_is_a_device_fault(heights):
    out = run_cli("stream", "--port", "/nonexistent/tty", "--force-n", 1, "--heights", heights)
    assert out.returncode == 1 and "cannot open port" in out.stderr


def test_stream_from_a_scene(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[run]\nname = "s"\n[trajectory]\ntrial_s = 1\n[targets]\nforce_n = [2.0]\n')
    log = tmp_path / "log.parquet"
    with regulator_sim("--ideal") as (port, proc):
        out = run_cli("stream", "--port", port, "--scene", scene, "--log", log)
    assert out.returncode == 0, out.stderr
    frame = pd.read_parquet(log)
    skipped = re.search(r"(\d+) skipped", out.stdout)
    assert len(frame) + (int(skipped.group(1)) if skipped else 0) == 101  # one trial, 1 s
    assert (frame.force_target_n == 2.0).all()
    assert frame.height_m.max() == pytest.approx(0.015)
    both = run_cli("stream", "--port", "/dev/null", "--scene", scene, "--heights", scene)
    assert both.returncode == 2 and "exactly one of" in both.stderr


@pytest.mark.parametrize("port", ["socket://127.0.0.1:1", "/dev/nonexistent"])
def test_a_stream_that_never_opens_its_port_keeps_the_old_log(tmp_path, heights, port):
    """Issue 37, item 11: an unopenable port emptied an existing log (141
    rows to 0); the log is written only once the port is open."""
    log = tmp_path / "keep.parquet"
    with regulator_sim("--ideal") as (good, _):
        assert run_cli("stream", "--port", good, "--force-n", 1, "--heights", heights,
                       "--log", log).returncode == 0
    before = pd.read_parquet(log)
    assert len(before) > 100
    out = run_cli("stream", "--port", port, "--force-n", 1, "--heights", heights, "--log", log)
    assert out.returncode == 1, out.stderr
    pd.testing.assert_frame_equal(pd.read_parquet(log), before)


@pytest.mark.nojit
def test_the_status_line_says_what_a_rig_engineer_watches():
    """Time and time left, trial and stage, measured force against target,
    pressures set and read back, height, late ticks; a plain stream's line
    names its target instead of a force it does not measure."""
    from controller.link.stream import TickStatus
    from membrane_actuator.cli.stream_status import status_text
    rig = status_text(TickStatus(12.5, 25.0, 6.2e-3, 5123.0, 5101.0, 3, 0.987, 1.0, 1,
                                 "loading"))
    for part in ("t   12.5/25 s ( 12.5 s left)", "trial 1 loading", "force  0.987 N of 1",
                 "p set  5.123 read  5.101 kPa", "h  6.20 mm", "late 3"):
        assert part in rig, rig
    settling = status_text(TickStatus(1.0, 25.0, 6e-3, 5e3, 5e3, 0, 0.5, 1.0, 0, ""))
    assert "trial 0 (settling)" in settling
    plain = status_text(TickStatus(1.0, 8.0, 6e-3, 5e3, 5e3, 0, target=1.0))
    assert "target 1 N" in plain and "force" not in plain and "trial" not in plain
