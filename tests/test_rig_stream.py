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
def _watch(closed_loop=False, period=0.05):
    """A SensorWatch on the default table with the shipped rig's sensors."""
    from controller import ForceController
    from controller.link.model_check import ModelCheck, SaturationCheck
    from controller.link.rig_stream import SensorWatch
    from membrane import load_table
    from membrane_actuator.data_paths import default_table_path
    fc = ForceController(load_table(default_table_path()))
    model = ModelCheck(fc, period, 424.0, 1e-3, 2.5e-6, 10.0)
    saturation = SaturationCheck(period, 20e3, 10.0) if closed_loop else None
    return SensorWatch(4.0, period, model, saturation), fc


def test_the_sensor_watch():
    """The force limit; against the model (issue 37): a reading the model
    explains is never a fault, however still (a noise-free sensor on a held
    plate, or one toggling a count then holding: item 10); one frozen while
    the model moves, or whose noise about the model stops, is; a force the
    model cannot explain at the pressure and height read with it is (the
    issue's unconnected load cell: 0 N at 20 kPa and 5.5 mm, where the model
    gives 10.3 N); and a closed loop held at its ceiling, its error not
    closing, is."""
    from controller.errors import RigLimit, SensorFault
    from controller.link.register_map import load_profile
    from membrane_actuator.data_paths import find
    rng = np.random.default_rng(5)
    force = load_profile(find("generic_aio_rig", "devices")).sensor("force")
    assert not force.in_range(float("nan")) and not force.in_range(10.021)
    # the range's 20 counts of noise either side (a tared cell at rest, issue 39)
    assert force.in_range(0.0) and force.in_range(10.019) and force.in_range(-0.019)
    watch, fc = _watch()
    with pytest.raises(RigLimit, match="force sensor: reads 4.1 N, above the force limit 4"):
        watch.check({"force": 4.1, "height": 0.01}, 9088.0)
    watch, fc = _watch()
    p = fc.pressure(0.010, 1.0)
    for k in range(40):  # a still plate, no noise, the force the model gives: nothing wrong
        watch.check({"height": 0.010, "force": 1.0}, p)
    for k in range(40):  # a count either way, then holding still: still the model's
        watch.check({"height": 0.010, "force": 1.0 + 1e-3 * (k % 2) * (k < 20)}, p)
    watch, fc = _watch()
    for k in range(40):  # both sensors noisy about the model, as live inputs are ...
        watch.check({"height": 0.010 + 1e-4 * rng.normal(),
                     "force": 1.0 + 1e-2 * rng.normal()}, p)
    with pytest.raises(SensorFault, match=r"height sensor: frozen at .* for 10 reads "
                                          r"\(0.5 s\) after it had jittered"):
        for k in range(11):  # ... then the height stuck
            watch.check({"height": 0.01001, "force": 1.0 + 1e-2 * rng.normal()}, p)
    watch, fc = _watch()
    with pytest.raises(SensorFault, match="force sensor: frozen at 1 N .* while the model's "
                                          "force moved"):
        for k in range(40):  # the pressure rises 50 Pa a tick: a live force would follow
            watch.check({"height": 0.010, "force": 1.0}, p + 50.0 * k)
    watch, fc = _watch()
    for k in range(40):  # the force follows the model as the pressure rises: no fault
        pk = p + 50.0 * k
        watch.check({"height": 0.010, "force": watch.model.force_at(0.010, pk)}, pk)
    watch, fc = _watch()
    with pytest.raises(SensorFault, match="force sensor disagrees with the model: reads 0 N, "
                                          "the model gives 4 N .the table's end. at 20.0 kPa "
                                          "and 5.50 mm"):
        for k in range(11):
            watch.check({"height": 0.0055, "force": 0.0}, 20e3)
    watch, fc = _watch(closed_loop=True)
    watch.model = None  # the loop's limits alone
    with pytest.raises(RigLimit, match="held its 20 kPa ceiling for 2 s with the force 0 N "
                                       "against a target of 1 N"):
        for k in range(41):
            watch.check({"height": 0.0055, "force": 0.0}, 20e3, 20e3, 1.0)


@pytest.mark.slow
def test_the_whole_path_on_a_rig(scene, tmp_path):
    """regulator-sim --rig and stream --sensors over a Modbus socket, closed
    and open loop side by side, against replay of the same scene: the closed
    loop's per-target max error and hysteresis over the wire within 1.5x of
    the replay's (the measured force), and its hysteresis well below the
    open loop's (the issue's 0.4x is checked on the full scene:
    benchmarks/rig.py); the log's columns and the summary's keys."""
    from controller.replay import load_scene, run_replay
    from membrane_actuator.data_paths import default_table_path
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--rig", scene) as (port_c, _), \
            regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                          "--rig", scene) as (port_o, _):
        closed = _stream(port_c, "--scene", scene, "--mode", "closed-loop",
                         "--log", tmp_path / "closed.parquet")
        # the scene says closed loop: --mode overrides it (issue 37, item 6)
        opened = _stream(port_o, "--scene", scene, "--mode", "open-loop",
                         "--log", tmp_path / "open.parquet",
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
    (["--protocol", "ascii", "--sensors", "--scene", "exp2_ideal"],
     "--sensors: the sensors are on a Modbus module"),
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


# exp2_lag's effects (the lag alone: a noise-free rig), one target, its
# 120 s trial shortened to 12 s, its 5 s settling to 2 s
NOISE_FREE = """[run]
name = "exp2_lag_short"
rate_hz = 20
trials = 1
settle_s = 2
[trajectory]
h_start_mm = 5
h_turn_mm = 15
trial_s = 12
[targets]
force_n = [1.0]
[effects.lag]
time_constant_s = 0.3
"""


@pytest.mark.slow
def test_a_noise_free_rig_streams_to_its_end(tmp_path):
    """Issue 37, item 10: a noise-free scene on the simulated rig (the load
    cell's reading flickers a count and holds, as a quantised noiseless
    input does) is not taken for a frozen sensor: the model explains it."""
    from cli_helpers import run_cli
    scene = tmp_path / "quiet.toml"
    scene.write_text(NOISE_FREE)
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--rig", scene) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--scene", scene, "--log", tmp_path / "run.parquet", timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    log = pd.read_parquet(tmp_path / "run.parquet")
    assert log.force_n.diff().eq(0).rolling(10).sum().max() >= 8  # it did hold still


def test_an_unconnected_load_cell_is_caught_by_the_model(tmp_path):
    """Issue 37, item 1: the force register on an unconnected channel (0 V:
    0 N, inside the range), the closed loop integrating alone (kp 0): the
    stream stops within a second of the pressure rising, naming the force
    and the model's, vented, exit 1 (it had driven the pressure to the
    ceiling, the force reading 0 N throughout, exit 0)."""
    from cli_helpers import run_cli
    from sim_helpers import DEVICE_SIDE, device_events, vented_by_the_controller
    scene = tmp_path / "ideal.toml"
    scene.write_text(NOISE_FREE.split("[effects.lag]")[0])  # the K8P as its profile says
    profile = tmp_path / "miswired.toml"
    text = open(os.path.join(ROOT, "devices", "generic_aio_rig.toml")).read()
    profile.write_text(text.replace("register = 2           # channel 3",
                                    "register = 5           # channel 6: nothing there"))
    state = tmp_path / "device.jsonl"
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--rig", scene,
                       *DEVICE_SIDE, "--state-log", state) as (port, _):  # wired as shipped
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--device-profile", profile, "--force-n", 1, "--duration-s", 30,
                      "--rate-hz", 20, "--mode", "closed-loop", "--kp-pa-per-n", 0,
                      "--ki-pa-per-n-s", 3000, "--force-limit-n", 2,
                      "--log", tmp_path / "run.parquet", timeout=120)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "force sensor disagrees with the model: reads 0 N" in out.stderr, out.stderr
    assert "vented the regulator" in out.stderr
    assert vented_by_the_controller(state), device_events(state)
    log = pd.read_parquet(tmp_path / "run.parquet")
    assert (log.force_n == 0).all() and log.pressure_setpoint_pa.max() < 20e3


@pytest.mark.parametrize("scene_mode, args, expected", [
    ("closed-loop", [], "mode: closed-loop (the scene's [control] mode)"),
    ("closed-loop", ["--mode", "open-loop"], "mode: open-loop (--mode)"),
    (None, ["--kp-pa-per-n", 100, "--ki-pa-per-n-s", 1000], "refused"),
    (None, ["--mode", "open-loop", "--ki-pa-per-n-s", 1000], "refused"),
])
def test_no_control_option_is_dropped(tmp_path, scene_mode, args, expected):
    """Issue 37, item 6: a scene's [control] mode is the stream's unless
    --mode overrides it, and the stream says which (a closed-loop scene
    streamed open loop); gains with an open loop are refused, not dropped."""
    from cli_helpers import run_cli
    scene = tmp_path / "s.toml"
    text = NOISE_FREE.split("[effects.lag]")[0].replace("trial_s = 12", "trial_s = 0.5") \
        .replace("settle_s = 2", "settle_s = 0")
    if scene_mode:
        text += f'[control]\nmode = "{scene_mode}"\n'
    scene.write_text(text)
    if expected == "refused":
        out = run_cli("stream", "--protocol", "modbus", "--port", "socket://127.0.0.1:9",
                      "--sensors", "--scene", scene, *args)
        assert out.returncode == 2 and "gains are for a closed loop" in out.stderr, out.stderr
        return
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0",
                       "--rig", scene) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--scene", scene, *args, "--log", tmp_path / "run.parquet")
    assert out.returncode == 0, out.stdout + out.stderr
    assert expected in out.stdout, out.stdout
    mode = expected.split()[1]
    assert json.loads((tmp_path / "run.summary.json").read_text())["mode"] == mode


def test_a_scene_s_table_is_honoured_or_refused_everywhere(tmp_path):
    """Issue 37, item 5: a scene naming a table that does not exist is refused
    by stream --sensors and by regulator-sim --rig, as replay refuses it (they
    took the default table without a word)."""
    from cli_helpers import run_cli
    scene = tmp_path / "s.toml"
    scene.write_text(NOISE_FREE.replace("[targets]", '[membrane]\ntable = "/nonexistent.parquet"\n'
                                                     "[targets]"))
    for command in (["stream", "--protocol", "modbus", "--port", "socket://127.0.0.1:9",
                     "--sensors", "--scene", scene],
                    ["regulator-sim", "--protocol", "modbus", "--rig", scene],
                    ["replay", "--scene", scene, "--out", tmp_path / "out"]):
        out = run_cli(*command)
        assert out.returncode == 2, (command, out.stderr)
        assert "/nonexistent.parquet" in out.stderr and "Traceback" not in out.stderr
