"""Streaming on a rig (issue 27, items 3 and 4): `stream --sensors` against
`regulator-sim --rig`, over a Modbus socket on localhost, open and closed
loop, scored as a replay scores a scene; and every sensor fault and the
force limit vent, log and exit 1 within a second."""
import json
import os
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT
from sim_helpers import regulator_sim

# exp2_closed_loop.toml's effects, seed and gains, one target, its 120 s trial
# shortened to 20 s (the plate moves 6x as fast)
SHORT = """[run]
name = "exp2_closed_loop_short"
seed = 2024
rate_hz = 20
trials = 1
settle_s = 2
[trajectory]
h_start_mm = 5
h_turn_mm = 15
trial_s = 20
[targets]
force_n = [1.0]
[control]
mode = "closed-loop"
[effects.lag]
time_constant_s = 0.3
[effects.hysteresis]
width_pa = 150
[effects.dead_band]
width_pa = 50
[effects.resolution]
step_pa = 24.4140625
[effects.supply_noise]
sigma_pa = 30
ripple_pa = 40
ripple_hz = 2
[effects.position_noise]
sigma_m = 1e-4
[effects.force_noise]
sigma_n = 0.01
"""


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def _stream(port, *args):
    return subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                             "--protocol", "modbus", "--port", port, "--sensors",
                             "--timeout-ms", "500", *map(str, args)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.nojit
def test_the_timeline_is_the_replays():
    """SceneTimeline's ticks are the replay's own (its _tick_times) for each
    target, one after another on one clock; the stage's height follows them."""
    from controller.replay.run import _tick_times
    from controller.replay.scene import parse_scene
    from controller.replay.timeline import SceneTimeline
    scene = parse_scene(SHORT.replace("force_n = [1.0]", "force_n = [1.0, 2.0]")
                        .replace("trials = 1", "trials = 2"))
    tl = SceneTimeline(scene)
    times, ticks = _tick_times(scene, tl.period, tl.n_trial)
    assert tl.ticks == 2 * len(times)
    for k in range(tl.ticks):
        target, trial, local = tl.tick(k)
        expected = ticks[k % len(times)]
        assert target == k // len(times)
        assert (trial, local) == ((0, local) if expected is None else
                                  (expected[0], pytest.approx(expected[1], abs=1e-12)))
    # the stage: the start while settling, the turn half-way through a trial
    assert tl.height(0.5) == pytest.approx(0.005)
    assert tl.height(2.0 + 10.0) == pytest.approx(0.015)
    assert tl.height(tl.duration_s + 1.0) == pytest.approx(0.005)


@pytest.mark.nojit
def test_the_sensor_watch():
    """The force limit; a live reading that sticks is frozen after the
    window; a still, noiseless one is not, unless the command moves a force."""
    from controller.errors import RigLimit, SensorFault
    from controller.link.sensed import SensorWatch
    rng = np.random.default_rng(5)
    from controller.link.register_map import load_profile
    from membrane_actuator.shipped import find
    force = load_profile(find("generic_aio_rig", "devices")).sensor("force")
    assert not force.in_range(float("nan")) and not force.in_range(10.001)
    assert force.in_range(0.0) and force.in_range(10.0)
    watch = SensorWatch(5.0, 0.05, 300.0)
    with pytest.raises(RigLimit, match="force sensor: reads 5.1 N, above the force limit 5"):
        watch.check({"force": 5.1, "height": 0.01}, 1000.0)
    watch = SensorWatch(5.0, 0.05, 300.0)
    for k in range(40):  # a still plate, no noise, a steady command: nothing wrong
        watch.check({"height": 0.01, "force": 1.0}, 3000.0)
    for k in range(20):  # noisy and live ...
        watch.check({"height": 0.01 + 1e-4 * rng.normal(), "force": 1.0}, 3000.0)
    with pytest.raises(SensorFault, match=r"height sensor: frozen at .* for 10 reads "
                                          r"\(0.5 s\) while it had been changing"):
        for k in range(11):  # ... then stuck
            watch.check({"height": 0.0123, "force": 1.0}, 3000.0)
    watch = SensorWatch(5.0, 0.05, 300.0)
    with pytest.raises(SensorFault, match="force sensor: frozen at 1 N .* while the command "
                                          "moved"):
        for k in range(40):  # the command moves 500 Pa a window: a live force would follow
            watch.check({"height": 0.01, "force": 1.0}, 3000.0 + 50.0 * k)
    watch = SensorWatch(5.0, 0.05, 300.0)
    for k in range(40):  # the height does not follow the command: no fault
        watch.check({"height": 0.01, "force": 1.0 + 0.01 * k}, 3000.0 + 50.0 * k)


def test_the_whole_path_on_a_rig(scene, tmp_path):
    """regulator-sim --rig and stream --sensors over a Modbus socket, closed
    and open loop side by side, against replay of the same scene: the closed
    loop's per-target max error and hysteresis over the wire within 1.5x of
    the replay's (the measured force), and its hysteresis well below the
    open loop's (the issue's 0.4x is checked on the full scene:
    benchmarks/rig.py); the log's columns and the summary's keys."""
    from controller.replay import load_scene, run_replay
    from membrane_actuator.shipped import default_table_path
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--rig", scene) as (port_c, _), \
            regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                          "--rig", scene) as (port_o, _):
        closed = _stream(port_c, "--scene", scene, "--mode", "closed-loop",
                         "--log", tmp_path / "closed.parquet")
        opened = _stream(port_o, "--scene", scene, "--log", tmp_path / "open.parquet",
                         "--summary", tmp_path / "open-loop.json")
        # the replay while the streams run in real time
        _, expected = run_replay(load_scene(scene), log=lambda line: None, progress=False,
                                 table=default_table_path())
        outs = [p.communicate(timeout=180) for p in (closed, opened)]
    for p, (out, err) in zip((closed, opened), outs):
        assert p.returncode == 0, out + err
    log = pd.read_parquet(tmp_path / "closed.parquet")
    assert {"height_m", "force_n", "trial", "stage"} <= set(log.columns)
    skipped = re.search(r"(\d+) skipped", outs[0][0])
    # 2 s settling and a 20 s trial at 20 Hz, less any tick a loaded machine skipped
    assert len(log) + (int(skipped.group(1)) if skipped else 0) == 40 + 401
    assert 0 < (log.trial == 0).sum() <= 40
    summary = json.loads((tmp_path / "closed.summary.json").read_text())
    open_summary = json.loads((tmp_path / "open-loop.json").read_text())
    assert summary["mode"] == "closed-loop" and open_summary["mode"] == "open-loop"
    for wire, opened, replay in zip(summary["targets"], open_summary["targets"],
                                    expected["targets"]):
        assert {"force_n", "max_rel_error", "mean_rel_error", "hysteresis", "stages"} <= \
            set(wire)
        assert wire["max_rel_error"] <= 1.5 * replay["max_rel_error"], (wire, replay)
        assert wire["hysteresis"] <= 1.5 * replay["hysteresis"], (wire, replay)
        assert wire["hysteresis"] <= 0.6 * opened["hysteresis"], (wire, opened)


FAULT_AT_S = 1.0


@pytest.mark.parametrize("fault", ["height:frozen", "height:out-of-range", "height:dead",
                                   "force:frozen", "force:out-of-range", "force:dead", "limit"])
def test_a_fault_vents_logs_and_exits_1_within_a_second(scene, tmp_path, fault):
    """Each injected sensor fault, and a force above --force-limit-n: the
    stream stops on it naming the sensor, the regulator vented (read back:
    the driver reads the vent back before it reports it; and on the
    device's side, its own vents off, the last act on its output was the
    stream's vent), the log written to the last tick before the stop, at
    most a second after the fault."""
    import re

    from cli_helpers import run_cli
    from sim_helpers import DEVICE_SIDE, device_events, vented_by_the_controller
    state = tmp_path / "device.jsonl"
    sim = ["--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--rig", scene,
           *DEVICE_SIDE, "--state-log", state]
    stream = ["--scene", scene, "--mode", "closed-loop", "--log", tmp_path / "run.parquet"]
    if fault == "limit":
        stream += ["--force-limit-n", "0.6"]  # the 1 N target passes it as the force rises
    else:
        sim += ["--sensor-fault", fault, "--fault-after-s", FAULT_AT_S]
    with regulator_sim(*sim) as (port, _):
        proc = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                       "--timeout-ms", "500", *stream, timeout=120)
    err = proc.stderr
    assert proc.returncode == 1 and "Traceback" not in err, proc.stdout + err
    assert "could not vent" not in err and "vented the regulator" in err, err
    assert vented_by_the_controller(state), device_events(state)  # the stream's vent, not the module's
    sensor = "force" if fault == "limit" else fault.split(":")[0]
    assert f"{sensor} sensor" in err and len(err.strip().splitlines()) == 1, err
    log = pd.read_parquet(tmp_path / "run.parquet")
    assert len(log), err
    if fault == "limit":
        read = float(re.search(r"force sensor: reads ([\d.]+) N, above the force limit 0.6 N",
                               err).group(1))
        # the first reading past the limit stopped it: that tick was not sent
        assert read > 0.6 and log.force_n.max() <= 0.6, (read, log.force_n.max())
        return
    assert {"frozen": "frozen", "out-of-range": "outside its range",
            "dead": "Modbus exception 4"}[fault.split(":")[1]] in err, err
    stopped = log.t_s.iloc[-1] + 0.05
    assert FAULT_AT_S - 0.1 < stopped < FAULT_AT_S + 1.0, (stopped, err)


@pytest.mark.parametrize("args, needle", [
    (["--sensors", "--scene", "exp2_ideal"], "--sensors: the sensors are on a Modbus module"),
    (["--protocol", "modbus", "--sensors", "--heights", "exp2_heights"],
     "--sensors measures the plate's height"),
    (["--protocol", "modbus", "--sensors", "--force-n", "1"],
     "--sensors needs --scene FILE, or --force-n and --duration-s"),
    (["--protocol", "modbus", "--sensors", "--scene", "exp2_ideal", "--force-n", "1"],
     "--force-n: the scene gives the targets"),
    (["--protocol", "modbus", "--sensors", "--scene", "exp2_ideal", "--rate-hz", "50"],
     "--rate-hz 50: the scene runs at 20 Hz"),
    (["--protocol", "modbus", "--sensors", "--scene", "exp2_ideal", "--device-profile",
      "generic_ao"], "--sensors: "),
    (["--protocol", "modbus", "--sensors", "--force-n", "1", "--duration-s", "5",
      "--summary", "s.json"], "--summary needs --scene"),
    (["--protocol", "modbus", "--sensors", "--scene", "exp2_ideal", "--summary", "s.csv"],
     "--summary 's.csv': the file must end in .json"),
    (["--protocol", "modbus", "--sensors", "--scene", "exp2_ideal", "--force-limit-n", "-1"],
     "--force-limit-n"),
    (["--protocol", "modbus", "--sensors", "--force-n", "99", "--duration-s", "5"],
     "--force-n 99"),
    (["--force-n", "1", "--heights", "exp2_heights", "--mode", "closed-loop"],
     "--mode closed-loop needs a force sensor (--sensors)"),
    (["--force-n", "1", "--heights", "exp2_heights", "--force-limit-n", "2"],
     "--force-limit-n is for a stream on a rig (--sensors)"),
])
def test_bad_rig_streams_exit_2_before_any_port(args, needle):
    from cli_helpers import run_cli
    out = run_cli("stream", "--port", "socket://127.0.0.1:9", *args)
    assert out.returncode == 2 and needle in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


@pytest.mark.parametrize("args, needle", [
    (["--protocol", "modbus", "--rig", "exp2_ideal", "--sensor-fault", "height:melted"],
     "--sensor-fault 'height:melted': SENSOR:KIND"),
    (["--protocol", "modbus", "--rig", "exp2_ideal", "--sensor-fault", "force:dead",
      "--fault-after-s", "-1"], "--fault-after-s"),
    (["--protocol", "modbus", "--rig", "exp2_ideal", "--fault-after-s", "1"],
     "--fault-after-s: without --sensor-fault"),
    (["--protocol", "modbus", "--sensor-fault", "force:dead"], "are for a rig (--rig SCENE)"),
])
def test_bad_fault_injections_exit_2(args, needle):
    from cli_helpers import run_cli
    out = run_cli("regulator-sim", *args, timeout=60)
    assert out.returncode == 2 and needle in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_a_steady_stream_on_a_rig(tmp_path):
    """Without a scene (--force-n, --duration-s), open loop, on a rig with
    the K8P's own figures (the stream's profile): every tick logged with the
    measured height and force; the plate at the stage's start, the force at
    its target once the regulator has followed (to the table's
    interpolation, the module's 10 Pa counts and the load cell's 1 mN: 2 %)."""
    from cli_helpers import run_cli
    still = tmp_path / "still.toml"
    still.write_text(SHORT.split("[control]")[0])  # no effects: the K8P as its profile says
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--rig", still) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--force-n", 1, "--duration-s", 3, "--rate-hz", 20, "--timeout-ms", 500,
                      "--log", tmp_path / "steady.parquet")
    assert out.returncode == 0, out.stdout + out.stderr
    log = pd.read_parquet(tmp_path / "steady.parquet")
    skipped = re.search(r"(\d+) skipped", out.stdout)
    assert len(log) + (int(skipped.group(1)) if skipped else 0) == 61  # 3 s at 20 Hz
    assert (log.trial == 1).all()
    held = log[log.t_s < 1.95]  # the rig's scene settles 2 s at its start, then rises
    assert held.height_m.to_numpy() == pytest.approx(0.005, abs=1e-12)
    assert log.height_m.iloc[-1] > 0.0055
    settled = held[held.t_s > 1.0]
    assert settled.force_n.mean() == pytest.approx(1.0, rel=0.02), settled.force_n.describe()
