"""Issue 10, safety of the regulator: every way out of a stream is safe.
Real processes, real pseudo-terminals and real signals throughout."""
import os
import signal
import socket
import struct
import subprocess
import sys
import time

import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from controller import open_regulator
from sim_helpers import regulator_sim


def _heights(tmp_path, seconds=20.0):
    path = tmp_path / "h.csv"
    pd.DataFrame({"t_s": [0.0, seconds / 2, seconds],
                  "height_mm": [5.0, 15.0, 5.0]}).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module", autouse=True)
def warm_kernels(tmp_path_factory):
    """One short stream first, so that the kernels are compiled and cached
    before the streams below (which wait for the simulator to see their
    first command, not for a time)."""
    tmp = tmp_path_factory.mktemp("warm")
    with regulator_sim("--ideal") as (port, sim):
        assert run_cli("stream", "--port", port, "--force-n", 1, "--heights",
                       _heights(tmp, seconds=0.2)).returncode == 0


def _start_stream(port, heights, log, *extra):
    return subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream", "--port",
                             port, "--force-n", "1", "--heights", str(heights), "--log",
                             str(log), "--rate-hz", "100", *map(str, extra)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("sig, status, word", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_a_signal_vents_logs_and_exits_with_its_status(tmp_path, sig, status, word):
    """Signalled mid-stream (once the simulator has seen its first command,
    however long a loaded machine took to start it): vented, read back over
    a new link, logged, the plot drawn, the signal's exit status."""
    from sim_helpers import wait_for_event
    log, state, plot = tmp_path / "log.parquet", tmp_path / "state.jsonl", tmp_path / "p.png"
    with regulator_sim("--ideal", "--watchdog-s", 60, "--state-log", state) as (port, sim):
        proc = _start_stream(port, _heights(tmp_path), log, "--plot", plot)
        wait_for_event(state, "command")  # streaming (the trajectory is 20 s)
        time.sleep(0.5)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == status, err
        assert word in err and "vented the regulator" in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1
        with open_regulator(port) as driver:  # the simulator, over a new link
            assert driver.read_pressure() == 0.0
    frame = pd.read_parquet(log)
    assert len(frame) > 10 and frame.pressure_readback_pa.iloc[-1] > 3e3
    assert plot.stat().st_size > 0 and f"plot         {plot}" in out  # drawn on the way out


def _stop_for(proc, seconds):
    proc.send_signal(signal.SIGSTOP)
    time.sleep(seconds)
    proc.send_signal(signal.SIGCONT)


def test_a_stall_longer_than_the_watchdog_stops_the_stream(tmp_path):
    """Stopped for 1.5 s against the regulator's 0.5 s watchdog: the simulator
    vented meanwhile, so the stream stops with exit 1 instead of re-pressurising."""
    from sim_helpers import wait_for_event
    log, state = tmp_path / "log.parquet", tmp_path / "state.jsonl"
    with regulator_sim("--ideal", "--state-log", state) as (port, sim):
        proc = _start_stream(port, _heights(tmp_path), log)
        wait_for_event(state, "command")
        time.sleep(0.5)
        assert proc.poll() is None, proc.communicate()
        _stop_for(proc, 1.5)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 1, out + err
        assert "stalled" in err and "watchdog" in err and "Traceback" not in err
        with open_regulator(port) as driver:
            assert driver.read_pressure() == 0.0
    frame = pd.read_parquet(log)
    gaps = frame.t_s.diff().dropna()
    # it stopped instead of going on past the stall: no jump over the 1.5 s
    # (a loaded machine may skip a tick or two before it, by the hiccup rule)
    assert gaps.max() < 0.1, gaps.max()


def test_a_short_hiccup_skips_to_the_present(tmp_path):
    """Stopped for a quarter second mid-stream: the ticks whose time went by
    are skipped, not sent late in a burst. The hiccup comes once the
    simulator has seen the stream's first command (however long a loaded
    machine took to start it), well inside the 8 s trajectory."""
    from sim_helpers import wait_for_event
    log, state = tmp_path / "log.parquet", tmp_path / "state.jsonl"
    with regulator_sim("--ideal", "--state-log", state) as (port, sim):
        proc = _start_stream(port, _heights(tmp_path, seconds=8.0), log)
        wait_for_event(state, "command")
        time.sleep(0.5)
        assert proc.poll() is None, proc.communicate()
        _stop_for(proc, 0.25)  # half the watchdog
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "skipped after a hiccup" in out
    frame = pd.read_parquet(log)
    gaps = frame.t_s.diff().dropna()
    # the ticks of the stopped quarter second were skipped, not sent late in a burst
    assert 0.15 < gaps.max() < 0.5 and len(frame) < 801


def test_the_ceiling_is_kept_to_the_letter(tmp_path):
    log = tmp_path / "log.parquet"
    with regulator_sim("--ideal") as (port, sim):
        out = run_cli("stream", "--port", port, "--force-n", 1, "--heights",
                      _heights(tmp_path, seconds=0.5), "--log", log, "--ceiling-kpa",
                      "0.2197266")
    assert out.returncode == 0, out.stderr
    frame = pd.read_parquet(log)
    assert (frame.pressure_setpoint_pa <= 219.7266).all()
    assert (frame.pressure_readback_pa <= 219.7266).all()  # what the device was sent
    assert frame.pressure_setpoint_pa.max() == 219.726


def _rst(sock):
    """Close with a reset (SO_LINGER 0), as a client process that dies does."""
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def test_a_socket_client_that_dies_leaves_the_simulator_serving(tmp_path):
    with regulator_sim("--ideal", "--port", "socket://127.0.0.1:0") as (url, sim):
        host, port = url[len("socket://"):].rsplit(":", 1)
        for _ in range(2):
            with open_regulator(url) as driver:
                assert driver.set_pressure(5000.0) == 5000.0
                _rst(driver.transport.port._socket)
        time.sleep(0.3)
        assert sim.poll() is None  # still serving
        with open_regulator(url) as driver:
            assert driver.identify().startswith("K8P-SIM")
            assert driver.read_pressure() == 0.0  # vented when the client went away
        sim.send_signal(signal.SIGTERM)
        _, err = sim.communicate(timeout=10)
    assert err.count("went away") >= 2 and "vented" in err and "Traceback" not in err


def _children(pid):
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(entry))
    return kids


PTY_SCENE = """
[run]
name = "pty"
regulator = "pty"
rate_hz = 10
trials = 40
settle_s = 0.5
[trajectory]
trial_s = 30
[targets]
force_n = [1.0]
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_no_simulator_outlives_a_pty_replay(tmp_path, sig):
    scene = tmp_path / "pty.toml"
    scene.write_text(PTY_SCENE)
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "replay", "--scene",
                             str(scene), "--out", str(tmp_path / "out")], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    kids = []
    while not kids and time.monotonic() < deadline:
        time.sleep(0.2)
        kids = _children(proc.pid)
    assert kids, proc.communicate()
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    if sig == signal.SIGTERM:
        assert proc.returncode == 143 and "Traceback" not in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(os.path.exists(f"/proc/{k}") for k in kids):
        time.sleep(0.1)
    alive = [k for k in kids if os.path.exists(f"/proc/{k}")
             and open(f"/proc/{k}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive


def _cpu_s(pid):
    """The CPU seconds (user + sys) process ``pid`` has used so far (Linux's /proc)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


# A warm replay took at most 2.9 s of CPU in all, its five trials' ticks and figures included
# (benchmarks/startup.py's warm exp2_ideal replay, 1.6-2.9 s in four runs, 2026-12-25): past
# 8 s of its own CPU, on a cache a short replay has just filled, a replay is ticking, however
# busy the machine
REPLAY_STARTED_CPU_S = 8.0


@pytest.mark.slow
def test_ctrl_c_during_a_replay_keeps_the_ticks_so_far(tmp_path):
    scene = tmp_path / "long.toml"
    # long enough to be ticking at REPLAY_STARTED_CPU_S: 800 trials, 3.8 million ticks (an
    # ideal scene's later trials repeat the first one's from the plant's memo, about 5 us a
    # tick: some 20 s of CPU in all; signalled at 8 s, 1.2 million ticks were kept)
    scene.write_text('[run]\nname = "long"\nrate_hz = 20\ntrials = 800\n[targets]\n'
                     'force_n = [1.0, 2.0]\n')
    short = tmp_path / "short.toml"
    short.write_text('[run]\nname = "short"\nrate_hz = 20\ntrials = 1\n[targets]\n'
                     'force_n = [1.0, 2.0]\n')
    warm = run_cli("replay", "--scene", short, "--out", tmp_path / "warm")  # (the kernels)
    assert warm.returncode == 0, warm.stderr
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "replay", "--scene",
                             str(scene), "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # (by the replay's own CPU, not the clock: a loaded machine's 6 s were once spent before
    # the first logged tick, and the replay rightly kept none)
    deadline = time.monotonic() + 600
    while proc.poll() is None and _cpu_s(proc.pid) < REPLAY_STARTED_CPU_S:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted after" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    frame = pd.read_parquet(out / "timeseries.parquet")
    assert 0 < len(frame) < 2 * 800 * 2401  # some ticks, not the whole scene
    assert int(err.split("after ")[1].split()[0]) == len(frame)


@pytest.mark.parametrize("protocol", ["ascii", "modbus"])
@pytest.mark.parametrize("second", [signal.SIGINT, signal.SIGTERM])
def test_a_second_signal_during_the_vent_waits_for_it(tmp_path, protocol, second):
    """Issue 37, item 2: Ctrl-C, then 20 ms later a second Ctrl-C or a
    SIGTERM, while the vent's read-back follows the K8P's 30 ms lag down
    (about 0.14 s): the second signal waits until the vent is read back;
    the exit status is the first's (130), the vent reported and seen from
    the device's side. (It aborted the read-back: "could not vent", exit 1.)"""
    from sim_helpers import DEVICE_SIDE, device_events, vented_by_the_controller, wait_for_event
    state, log = tmp_path / "device.jsonl", tmp_path / "log.parquet"
    port_kind = "pty" if protocol == "ascii" else "socket://127.0.0.1:0"
    with regulator_sim("--protocol", protocol, "--port", port_kind, *DEVICE_SIDE,
                       "--state-log", state) as (port, _):
        proc = _start_stream(port, _heights(tmp_path), log, "--protocol", protocol)
        wait_for_event(state, "command")
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.02)
        proc.send_signal(second)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted (Ctrl-C)" in err and "vented the regulator" in err, err
    assert "Traceback" not in err
    assert vented_by_the_controller(state), device_events(state)
