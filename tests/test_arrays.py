"""Arrays: several membranes on one module (issue 41).

The profile and the schedule checked across channels; the array controller
against each channel's own interpolant; the driver against pymodbus's server
(a device this project did not write) and the simulated module against
pymodbus's client; and the whole: stream --array against regulator-sim
--array over a pseudo-terminal and over Modbus TCP, a fault on one finger
venting all three, read back, and Ctrl-C the same."""
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT, error_lines, run_cli
from sim_helpers import (DEVICE_SIDE, device_events, regulator_sim, vented_by_the_controller,
                         wait_for_event)

GRIPPER = os.path.join(ROOT, "devices", "gripper3_rig.toml")
GRASP = os.path.join(ROOT, "examples", "gripper3_grasp.csv")
NAMES = ("thumb", "index", "middle")


@pytest.fixture(scope="module")
def data_home(tmp_path_factory):
    """One user data folder for the module: the fingers' tables are made once, on first use."""
    return {"MEMBRANE_ACTUATOR_DATA": str(tmp_path_factory.mktemp("data"))}


@pytest.fixture(scope="module")
def gripper(data_home):
    from controller.array.profile import load_array
    old = os.environ.get("MEMBRANE_ACTUATOR_DATA")
    os.environ["MEMBRANE_ACTUATOR_DATA"] = data_home["MEMBRANE_ACTUATOR_DATA"]
    try:
        from membrane_actuator.array_tables import channel_controllers
        array = load_array(GRIPPER)
        controllers, paths = channel_controllers(array, log=lambda m: None)
    finally:
        if old is None:
            os.environ.pop("MEMBRANE_ACTUATOR_DATA")
        else:
            os.environ["MEMBRANE_ACTUATOR_DATA"] = old
    return array, controllers, paths


# ------------------------------------------------------------------ the profile
def test_the_shipped_gripper_is_three_fingers_in_one_write_and_one_read(gripper):
    from controller.array.plan import write_runs
    from controller.link.modbus_plan import read_blocks
    array, controllers, paths = gripper
    assert array.names == NAMES
    radii = [c.membrane.radius_mm for c in array.channels]
    assert len(set(radii)) == 3
    runs = write_runs(array.channels)
    assert [(r.function, r.address, r.channels) for r in runs] == [(16, 0, (0, 1, 2))]
    blocks = read_blocks(array.inputs(sensors=True))
    assert [(b.function, b.address, b.quantity) for b in blocks] == [(4, 0, 6)]
    # the line's floor: a 15-byte write and its 8-byte echo, an 8-byte read and its 17-byte
    # reply, at 10 bits a byte, each frame followed by 1.75 ms of silence
    assert array.exchange_time_s(True) == pytest.approx(48 * 10 / 115200 + 4 * 1.75e-3)
    # each finger's table fits its membrane: made for it, the grid scaled by its radius
    for c, fc in zip(array.channels, controllers):
        assert fc.h_range[1] == pytest.approx(0.020 * c.membrane.radius_mm / 15.0)
    assert paths[0].endswith(os.path.join("tables", "default.parquet"))


def _profile(tmp_path, text):
    path = tmp_path / "array.toml"
    path.write_text(text)
    return path


def _channel(name, out, mon, force=None, extra="", head=""):
    text = f"""
[[channel]]
name = "{name}"
{head}[channel.output]
function = 16
register = {out}
counts_per_volt = 1000
max_counts = 10000
[channel.input]
register = {mon}
counts_per_volt = 1000
[channel.regulator]
volts_full_scale = 10.0
pressure_full_scale_kpa = 100.0
"""
    if force is not None:
        text += f"""[channel.inputs.force]
register = {force}
scale = 1e-3
min = 0.0
max = 10.0
"""
    return text + extra


MODULE = '[module]\nunit_id = 1\nbaud = 115200\n'


@pytest.mark.parametrize("text, needle", [
    (MODULE + _channel("a", 0, 0, 3) + _channel("b", 1, 1, 3),
     "channel 'b''s force sensor is register 3 (function 4's space), already channel 'a''s "
     "force sensor"),
    (MODULE + _channel("a", 0, 0) + _channel("b", 0, 1),
     "channel 'b''s output is register 0 (function 3's space), already channel 'a''s output"),
    (MODULE + _channel("a", 0, 0) + _channel("a", 1, 1), "name = 'a': already another"),
    (MODULE + _channel("1st", 0, 0), "name = '1st': a letter"),
    (MODULE + _channel("a", 0, 0, extra="gain = 2\n"), "gain: unknown key"),
    (MODULE + _channel("a", 0, 0, extra="[channel.membrane]\nradius_mm = -3\n"),
     "membrane.radius_mm = -3: must be a number > 0"),
    (MODULE + _channel("a", 0, 0, extra='[channel.membrane]\nmaterial = "putty"\n'),
     "putty"),
    (MODULE + "[output]\nregister = 0\nmax_counts = 10\n", "[[channel]]"),
    (MODULE, "no [[channel]] tables"),
    ("[[channel]]\nname = \"a\"\n", "[module] is required"),
])
def test_a_bad_array_profile_is_refused_naming_what(tmp_path, text, needle):
    from controller.array.profile import load_array
    from controller.errors import InvalidSetting
    with pytest.raises(InvalidSetting) as info:
        load_array(_profile(tmp_path, text))
    assert needle in str(info.value)


def test_the_command_line_refuses_a_bad_profile_in_one_line(tmp_path):
    path = _profile(tmp_path, MODULE + _channel("a", 0, 0) + _channel("b", 0, 1))
    out = run_cli("stream", "--port", "/dev/null", "--array", path, "--schedule", GRASP)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    (line,) = error_lines(out.stderr)
    assert "--array" in line and "already channel 'a''s output" in line


# ------------------------------------------------------------------ the schedule
@pytest.mark.parametrize("drop, needle", [
    ("index_force_n", "no column index_force_n: channel 'index' has no schedule"),
    ("middle_height_mm", "no column middle_height_mm: channel 'middle' needs it (it has no "
                         "height sensor"),
])
def test_a_channel_without_a_schedule_is_refused_naming_the_column(tmp_path, drop, needle):
    frame = pd.read_csv(GRASP).drop(columns=[drop])
    path = tmp_path / "s.csv"
    frame.to_csv(path, index=False)
    out = run_cli("stream", "--port", "/dev/null", "--array", GRIPPER, "--schedule", path,
                  "--sensors")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert needle in error_lines(out.stderr)[0]


def test_a_schedule_column_of_no_channel_is_refused(tmp_path, gripper):
    from controller.array.schedule import ArraySchedule
    from controller.errors import InvalidSetting
    frame = pd.read_csv(GRASP).assign(ring_force_n=0.0)
    path = tmp_path / "s.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(InvalidSetting, match="column ring_force_n: not a channel's"):
        ArraySchedule.from_csv(path, gripper[0])


# ------------------------------------------------------------------ the controller
def test_the_array_controller_is_each_channels_interpolant_in_one_call(gripper):
    from controller import OutOfTableError
    from controller.array.controller import ArrayController
    array, controllers, _ = gripper
    ac = ArrayController(controllers, array.names)
    rng = np.random.default_rng(41)
    for _ in range(200):
        hs = np.array([rng.uniform(*fc.h_range) for fc in controllers])
        fs = np.array([rng.uniform(*fc.f_range) for fc in controllers])
        want = [fc.pressure(float(h), float(f)) for fc, h, f in zip(controllers, hs, fs)]
        assert list(ac.pressures(hs, fs)) == want  # the same kernel cell by cell: equal
    top = controllers[2].h_range[1]
    with pytest.raises(OutOfTableError, match="channel 'middle': height"):
        ac.pressures(np.array([0.005, 0.005, top * 1.01]), np.array([1.0, 1.0, 1.0]))
    clamped = ArrayController(controllers, array.names, clamp=True)
    p = clamped.pressures(np.array([0.005, 0.005, top * 1.01]), np.array([1.0, 1.0, 1.0]))
    assert list(clamped.clamped) == [0, 0, 1]
    assert p[2] == controllers[2].pressure(top, 1.0)


# ------------------------------------------------------------------ against other stacks
def _pymodbus(framing, port, *extra):
    from test_link_peers import pymodbus_server
    return pymodbus_server(framing, port, "--channels", 3, *extra)


def test_the_driver_against_pymodbus_one_write_and_one_read_a_tick(gripper):
    """pymodbus's server as the module: every command reaches its own register, every
    monitor is read back from its own, and a vent reads each channel back."""
    from controller.array.driver import ArrayDriver
    from controller.errors import NotVented
    array = gripper[0]
    with _pymodbus("tcp", "127.0.0.1:0", "--input", "4=2500") as url:
        with ArrayDriver(url, array) as driver:
            before = driver.master.exchanges
            back = driver.set_pressures([5000.0, 7000.0, 9000.0])
            assert driver.master.exchanges - before == 2  # one write, one read
            assert back == pytest.approx([5000.0, 7000.0, 9000.0], rel=1e-12)  # 100 counts a kPa
            sensed = driver.read_sensors()  # read with the monitors: no third exchange
            assert driver.master.exchanges - before == 2
            assert sensed["index"]["force"] == pytest.approx(2.5)
            driver.vent()
            assert list(driver.set_pressures([0.0, 0.0, 0.0])) == [0.0, 0.0, 0.0]  # 0 counts
    with _pymodbus("tcp", "127.0.0.1:0", "--fixed-monitor", "1=3000") as url:
        with ArrayDriver(url, array) as driver:
            with pytest.raises(NotVented) as info:
                driver.vent()
    assert "channel 'index'" in str(info.value) and "thumb" not in str(info.value)


def test_the_simulated_module_answers_pymodbus_client(gripper):
    """The array's simulated module as a client this project did not write sees it: one
    function 16 write sets the three regulators, their monitors read back as commanded."""
    from pymodbus.client import ModbusTcpClient
    with regulator_sim("--array", GRIPPER, "--ideal", "--port", "tcp://127.0.0.1:0") \
            as (url, _):
        host, _, number = url.split("://")[1].rpartition(":")
        client = ModbusTcpClient(host, port=int(number))
        assert client.connect()
        try:
            assert not client.write_registers(0, [500, 700, 900], device_id=1).isError()
            reply = client.read_input_registers(0, count=3, device_id=1)
            assert reply.registers == [500, 700, 900]
            assert client.read_holding_registers(0, count=3, device_id=1).registers == \
                [500, 700, 900]
            assert client.write_registers(2, [20000], device_id=1).isError()  # > max_counts
        finally:
            client.close()


# ------------------------------------------------------------------ the whole, over the wire
def _stream(port, *extra, env, log=None, timeout=300):
    args = ["stream", "--port", port, "--array", GRIPPER, "--schedule", GRASP, *extra]
    if log is not None:
        args += ["--log", log]
    return run_cli(*args, env=env, timeout=timeout)


@pytest.mark.parametrize("port", ["pty", "tcp://127.0.0.1:0"])
def test_a_closed_loop_grasp_over_the_wire(port, tmp_path, data_home, gripper):
    """The issue's command against the simulated module with a rig, over a pseudo-terminal
    and over Modbus TCP: three channels logged, every finger's force held at its target."""
    log = tmp_path / "grasp.parquet"
    with regulator_sim("--array", GRIPPER, "--rig", GRASP, "--port", port) as (path, _):
        out = _stream(path, "--sensors", "--mode", "closed-loop", env=data_home, log=log)
    assert out.returncode == 0, out.stderr
    frame = pd.read_parquet(log)
    for name in NAMES:
        for column in ("height_m", "force_n", "force_target_n", "pressure_setpoint_pa",
                       "pressure_readback_pa"):
            assert f"{name}_{column}" in frame.columns
    sent = int(out.stdout.split("streamed ")[1].split()[0])
    assert len(frame) == sent > 0 and "3 channels" in out.stdout  # every tick sent, logged
    # The held targets' errors: the table's feed-forward is this model's own, so what is
    # left is the closed loop's work against the K8P's dead band, hysteresis and
    # quantisation (10 Pa a count) and the load cells' 1 mN counts and noise: a few
    # percent; 10 % at the worst held tick, 4 % on average, would be a loop not closing
    from controller.array.stream import channel_summary
    rate = 59 if port == "pty" else 100
    summary = channel_summary(frame, NAMES, rate)
    for name in NAMES:
        s = summary[name]
        assert s["held_ticks"] > 100
        assert s["max_rel_error"] < 0.10 and s["mean_rel_error"] < 0.04, (name, s)


@pytest.mark.parametrize("supply", [(), ("--shared-supply",)], ids=["lags", "shared-supply"])
def test_a_fault_on_one_finger_vents_all_three(supply, tmp_path, data_home, gripper):
    """The index finger's load cell dies 1 s into the grasp: the stream stops naming it, and
    every channel is vented by the controller (the simulator keeps its output when the
    client goes away, and its watchdog is a minute long: only the stream's vent counts);
    with each regulator its own lag, and with every chamber on the shared supply."""
    state = tmp_path / "state.jsonl"
    with regulator_sim("--array", GRIPPER, "--rig", GRASP, *supply, "--sensor-fault", "force:dead",
                       "--fault-channel", "index", "--fault-after-s", 1, "--state-log", state,
                       *DEVICE_SIDE) as (path, proc):
        # (on an empty numba cache, as on CI, this also holds the simulator to its first
        # reply within the stream's default timeout: the shared supply's balance compiled
        # before the module serves)
        out = _stream(path, "--sensors", "--mode", "closed-loop", env=data_home,
                      log=tmp_path / "log.parquet")
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    assert out.returncode == 1, out.stderr
    (line,) = [x for x in error_lines(out.stderr) if "device fault" in x]  # (and the rate's)
    assert "channel 'index': force sensor" in line and "vented every channel, each read back" \
        in line
    logs = [state] + [tmp_path / f"state.{name}.jsonl" for name in NAMES[1:]]
    for name, path in zip(NAMES, logs):
        assert vented_by_the_controller(path), (name, device_events(path))
    frame = pd.read_parquet(tmp_path / "log.parquet")
    assert 0 < len(frame) and frame.t_s.iloc[-1] < 1.5


def test_ctrl_c_vents_every_channel(tmp_path, data_home, gripper):
    state = tmp_path / "state.jsonl"
    with regulator_sim("--array", GRIPPER, "--rig", GRASP, "--state-log", state,
                       *DEVICE_SIDE) as (path, sim):
        env = dict(os.environ, **data_home)
        proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                                 "--port", path, "--array", GRIPPER, "--schedule", GRASP,
                                 "--sensors"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            wait_for_event(state, "command")
            time.sleep(0.2)
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
    assert proc.returncode == 130, err
    assert "interrupted (Ctrl-C)" in err and "vented every channel, each read back" in err
    for name, path in zip(NAMES, [state] + [tmp_path / f"state.{n}.jsonl" for n in NAMES[1:]]):
        assert vented_by_the_controller(path), (name, device_events(path))


def test_a_rate_the_line_cannot_carry_is_refused(data_home, gripper):
    out = _stream("/dev/null", "--sensors", "--rate-hz", 200, env=data_home)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    line = error_lines(out.stderr)[0]
    assert "--rate-hz 200" in line and "3 channels" in line and "at most 89 Hz" in line


# ------------------------------------------------------------------ the shared supply
def test_the_shared_supply_against_its_limits():
    """Three identical channels filling together through one path are exactly one channel
    behind a third of that path and a third of the manifold (each draws a third of the
    flow: the coupling's symmetry); the air is conserved; and a path too wide to matter
    gives the single channel's own step (pneumatics.py, checked against an ISO 6358 model
    written apart)."""
    from controller.plant.pneumatics import MembraneVolume, PneumaticParameters
    from controller.plant.shared_supply import SharedSupply, shared_step
    from controller.plant.step_response import rise_time, step_response
    from membrane import Membrane
    m, par, h = Membrane(), PneumaticParameters().check(), 0.006
    supply = {"conductance_dm3_s_bar": 0.1, "critical_ratio": 0.3, "manifold_volume_ml": 10.0}
    t3, p3, _ = shared_step([m] * 3, [par] * 3, [0.0] * 3, [10e3] * 3, [h] * 3, supply,
                            {0, 1, 2}, 2e-4, 1.0)
    third = dict(supply, conductance_dm3_s_bar=0.1 / 3, manifold_volume_ml=10.0 / 3)
    t1, p1, _ = shared_step([m], [par], [0.0], [10e3], [h], third, {0}, 2e-4, 1.0)
    n = min(len(t1), len(t3))
    # the same equations, evaluated in another order: rounding only
    assert np.max(np.abs(p3[:n, 0] - p1[:n, 0])) <= 1e-9 * 10e3
    plant = SharedSupply([par] * 3, [MembraneVolume(m, 12.5e3, height_m=h)] * 3, 0.1, 0.3,
                         10.0)
    before = plant.manifold_mass() + sum(c.gas_mass(h) for c in plant.chambers)
    for _ in range(100):
        plant.advance([10e3] * 3, 1e-3, [h] * 3)
    after = plant.manifold_mass() + sum(c.gas_mass(h) for c in plant.chambers)
    # RK4 at 80 substeps a time constant keeps a chamber's balance within 1e-6
    # (pneumatics.py); the manifold is one more such balance
    assert abs(after - before - plant.mass_source) <= 1e-5 * plant.mass_source
    wide = {"conductance_dm3_s_bar": 10.0, "critical_ratio": 0.3, "manifold_volume_ml": 1000.0}
    t, p, lowest = shared_step([m], [par], [0.0], [10e3], [h], wide, {0}, 2e-4, 1.0)
    single = step_response(m, par, 0.0, 10e3, height_m=h)
    # the wide path's manifold dips 30 Pa of 300 kPa absolute (1e-4 of the choked flow);
    # each rise is interpolated between its samples (0.2 ms here, tau/50 there)
    assert rise_time(t, p[:, 0], 10e3) == pytest.approx(
        rise_time(single.t, single.pressure, 10e3), rel=1e-3)
    assert lowest > 199.9e3


def test_step_array_shows_channels_filling_together_slow_each_other():
    import json
    out = run_cli("step", "--array", GRIPPER, "--from-pressure-kpa", 0, "--to-pressure-kpa",
                  10, "--height-mm", 6, "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert set(got["channels"]) == set(NAMES)
    for name, r in got["channels"].items():
        assert r["pressure_rise_together_s"] > r["pressure_rise_alone_s"] > 0, name
        assert r["slowdown"] == pytest.approx(r["pressure_rise_together_s"]
                                              / r["pressure_rise_alone_s"])
    assert got["manifold_lowest_together_kpa"] < got["manifold_lowest_alone_kpa"] < 200.0
    narrow = json.loads(run_cli("step", "--array", GRIPPER, "--from-pressure-kpa", 0,
                                "--to-pressure-kpa", 10, "--height-mm", 6, "--json",
                                "--supply-conductance-dm3-s-bar", 0.03).stdout)
    for name in NAMES:  # a narrower path: each channel slowed more
        assert narrow["channels"][name]["slowdown"] > got["channels"][name]["slowdown"]
    bad = run_cli("step", "--array", GRIPPER, "--from-pressure-kpa", 0, "--to-pressure-kpa",
                  10, "--height-mm", 6, "--manifold-volume-ml", 0)
    assert bad.returncode == 2 and "--manifold-volume-ml 0.0: must be > 0" in \
        error_lines(bad.stderr)[0]


def test_the_simulators_shared_supply_slows_a_fill_and_vents_by_the_datasheet():
    """regulator-sim --array --shared-supply's bank: three fingers commanded at once reach
    9 kPa later than the thumb alone (the manifold sags), and a vented chamber falls as the
    K8P's first-order vent, exp(-t / 30 ms), which is what the stream's vent check allows."""
    from controller.array.profile import load_array
    from controller.array.schedule import ArraySchedule
    from controller.array.sim import _supply_bank, supplied_regulators
    from controller.control.datasheet import K8P
    from controller.link.sim.regulator import RegulatorModel
    from controller.plant.effects import EFFECTS
    gripper = load_array(GRIPPER)
    schedule = ArraySchedule.from_csv(GRASP, gripper, needs_height=list(gripper.names))
    figures = EFFECTS["shared_supply"].check("shared_supply", {}, ValueError)
    heights = [float(np.max(schedule.heights[n])) for n in gripper.names]

    def bank():
        b = _supply_bank(gripper, schedule, figures, None, K8P.response_time_s)
        b.heights = lambda t: heights
        return supplied_regulators([RegulatorModel(K8P, (), seed=k) for k in range(3)], b)

    def rise(which, dt=5e-4):
        regulators = bank()
        for k in which:
            regulators[k].set(10e3, 0.0)
        t = 0.0
        while regulators[0].read(t) < 9e3:
            t += dt
        return t
    alone, together = rise([0]), rise([0, 1, 2])
    assert together > alone + 2e-3, (alone, together)
    regulators = bank()
    regulators[0].set(10e3, 0.0)
    held = regulators[0].read(1.0)
    regulators[0].vent(1.0)
    for t in (1.01, 1.05, 1.2):
        expected = held * math.exp(-(t - 1.0) / K8P.response_time_s)
        assert regulators[0].read(t) == pytest.approx(expected, rel=1e-9)


def test_the_shared_supply_option_is_refused_where_it_cannot_act():
    alone = run_cli("regulator-sim", "--shared-supply", "--port", "pty")
    assert alone.returncode == 2 and "an array's channels share it" in alone.stderr
    no_rig = run_cli("regulator-sim", "--array", GRIPPER, "--shared-supply", "--port", "pty")
    assert no_rig.returncode == 2 and "--rig SCHEDULE" in no_rig.stderr
    assert "Traceback" not in alone.stderr + no_rig.stderr


def test_a_single_membranes_scene_refuses_the_shared_supply():
    from controller import SceneError, parse_scene
    with pytest.raises(SceneError, match="effects.shared_supply: an array's channels share it"):
        parse_scene('[run]\nname = "one"\n[targets]\nforce_n = [1.0]\n'
                    '[effects.shared_supply]\n')


def test_sweep_channels_is_each_membranes_own_sweep(gripper):
    import warnings

    from membrane import InvalidInputError, sweep_channels
    array = gripper[0]
    membranes = array.membranes()
    heights, forces = [0.008, 0.007, 0.006], [1.0, 0.8, 0.6]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (thick-sheet warnings: not what this checks)
        frame = sweep_channels(membranes, array.names, height=heights, force=forces)
        for k, m in enumerate(membranes):
            own = m.sweep(height=heights[k], force=forces[k])
            assert frame.iloc[k].drop("channel").equals(own.iloc[0]), array.names[k]
        assert list(frame.channel) == list(NAMES)
        same = sweep_channels(membranes, array.names, pressure=8e3, force=forces)
    assert (same.pressure_pa == 8e3).all()  # a scalar for all
    with pytest.raises(InvalidInputError, match="height has shape \\(2,\\): one value a "
                                                "membrane \\(3\\)"):
        sweep_channels(membranes, array.names, height=[0.008, 0.007], force=forces)


# ------------------------------------------------------------------ the array's replay
def test_replay_of_an_array_writes_each_channels_figures(tmp_path, data_home):
    import json
    out = run_cli("replay", "--array", GRIPPER, "--schedule", GRASP, "--mode", "closed-loop",
                  "--out", tmp_path / "run", env=data_home)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    frame = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert len(frame) == summary["ticks"] == 801  # 8 s at 100 Hz, simulated
    for name in NAMES:
        per = summary["channels"][name]
        for key in ("held_ticks", "max_abs_error_n", "mean_abs_error_n", "max_rel_error",
                    "mean_rel_error"):
            assert summary[f"{name}_{key}"] == per[key]  # flat, as a campaign's rows take
        # the same closed loop as over the wire (test_a_closed_loop_grasp_over_the_wire's
        # bounds), against the same simulated K8P and membrane, in process
        assert per["max_rel_error"] < 0.10 and per["mean_rel_error"] < 0.04, (name, per)
    bad = run_cli("replay", "--schedule", GRASP)
    assert bad.returncode == 2 and "--schedule is for an array's replay" in bad.stderr


SCENES = os.path.join(ROOT, "examples", "gripper3_scenes.toml")


def test_a_scene_a_channel_is_each_scenes_targets_and_trajectory():
    """examples/gripper3_scenes.toml: each finger's target is its scene's force, its plate's
    height its scene's trajectory (the start while settling 5 s, the turn at each trial's
    midpoint: a trial is 201 ticks of 50 ms, 0 to 10 s, so the second turns at 5 + 10.05 + 5
    s), on one clock, 20 Hz ticks."""
    from controller.array.profile import load_array
    from controller.array.schedule import load_schedule
    schedule = load_schedule(SCENES, load_array(GRIPPER))
    start, turn = {"thumb": 5.0, "index": 5.0, "middle": 4.0}, \
        {"thumb": 15.0, "index": 9.0, "middle": 7.0}
    for name, force in (("thumb", 1.0), ("index", 0.8), ("middle", 0.6)):
        assert np.all(schedule.forces[name] == force)
        for t, h_mm in ((0.0, start[name]), (4.9, start[name]), (10.0, turn[name]),
                        (15.0, start[name]), (20.05, turn[name])):
            assert schedule.height(name, t) == pytest.approx(h_mm * 1e-3, abs=1e-12), (name, t)
        # halfway up the first trial's rise: linear between start and turn
        assert schedule.height(name, 7.5) == pytest.approx(
            0.5 * (start[name] + turn[name]) * 1e-3, abs=1e-12)
    assert schedule.t[1] == pytest.approx(0.05) and schedule.duration == pytest.approx(25.05)


@pytest.mark.parametrize("body, needle", [
    ('[scenes]\nthumb = "exp2_closed_loop_short"\nindex = "exp2_closed_loop_short"\n',
     "no scenes.middle: channel 'middle' has no schedule"),
    ('[scenes]\nthumb = "a"\nindex = "a"\nmiddle = "a"\nring = "a"\n',
     "scenes.ring: not a channel's"),
    ('[scenes]\nthumb = "exp2_closed_loop_short"\nindex = "exp2_closed_loop_short"\n'
     '[scenes.middle.targets]\nforce_n = [-1.0]\n', "channel 'middle'"),
    ('[scene]\nthumb = "x"\n', "[scene]: not a schedule's table"),
])
def test_a_bad_scene_schedule_is_refused_naming_what(tmp_path, body, needle):
    from controller.array.profile import load_array
    from controller.array.schedule import load_schedule
    from controller.errors import InvalidSetting
    path = tmp_path / "s.toml"
    path.write_text(body)
    with pytest.raises(InvalidSetting, match=re.escape(needle)):
        load_schedule(path, load_array(GRIPPER))


def test_replay_of_a_scene_a_channel(tmp_path, data_home):
    """The scenes' schedule replayed, and its page (replay --html: the channels' rows, one
    figure embedded, the profile's and the schedule's text)."""
    import json
    page = tmp_path / "grasp.html"
    out = run_cli("replay", "--array", GRIPPER, "--schedule", "gripper3_scenes", "--mode",
                  "closed-loop", "--out", tmp_path / "run", "--html", page, env=data_home)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["ticks"] == 2506  # 25.05 s at 100 Hz
    for name in NAMES:
        per = summary["channels"][name]
        assert per["held_ticks"] > 2000 and per["mean_rel_error"] < 0.04, (name, per)
    text = page.read_text()
    assert text.count("<img") == 1 and "data:image/png;base64," in text
    for name in NAMES:
        assert f"<td>{name}</td>" in text
    assert "[[channel]]" in text and "[scenes.index.run]" in text


def test_a_narrow_shared_supply_slows_every_channels_fill(gripper, tmp_path):
    """The replay with the shared supply acting tick by tick: when the three fingers' targets
    step together, through a narrow path their pressures take longer to rise than through a
    path too wide to matter (the regulators otherwise ideal: the air alone sets the pace)."""
    from controller import SetpointChain
    from controller.array.controller import ArrayController
    from controller.array.driver import regulator_profile
    from controller.array.replay import run_array_replay
    from controller.array.schedule import ArraySchedule
    array, controllers, _ = gripper
    t = np.array([0.0, 0.2, 0.21, 0.8])
    step = {"t_s": t}
    for name, force, h in zip(NAMES, (1.0, 0.8, 0.6), (8.0, 7.0, 6.0)):
        step[f"{name}_force_n"] = np.where(t < 0.2, 0.05, force)
        step[f"{name}_height_mm"] = np.full(t.size, h)
    path = tmp_path / "step.csv"
    pd.DataFrame(step).to_csv(path, index=False)
    schedule = ArraySchedule.from_csv(path, array, needs_height=list(array.names))
    ac = ArrayController(controllers, array.names)
    rise = {}
    # a 0.5 ml manifold: a 10 ml one holds the three fills' air several times over, and
    # its path then hardly shows in one step (step --array's 1.1x)
    for c in (10.0, 0.01):
        chains = [SetpointChain.for_profile(regulator_profile(ch.device), ceiling_pa=20e3)
                  for ch in array.channels]
        supply = {"conductance_dm3_s_bar": c, "critical_ratio": 0.3, "manifold_volume_ml": 0.5}
        frame, _ = run_array_replay(array, ac, chains, schedule, 200.0, shared_supply=supply)
        rise[c] = {}
        for name in NAMES:
            p = frame[f"{name}_pressure_readback_pa"].to_numpy()
            start, end = p[frame.t_s.to_numpy() < 0.2][-1], p[-1]
            reached = frame.t_s.to_numpy()[(frame.t_s.to_numpy() > 0.2)
                                          & (p >= start + 0.9 * (end - start))]
            rise[c][name] = float(reached[0]) - 0.2
    for name in NAMES:  # a fifth of one valve's conductance for three: several times slower
        assert rise[0.01][name] > 2.0 * rise[10.0][name] > 0, (name, rise)


def test_sweep_runs_an_array_campaign_with_channel_prefixed_keys(tmp_path, data_home):
    """sweep over an array's replays: one row a run, each channel's figures named by it; the
    closed loop's mean error below the open loop's on every finger."""
    short = pd.read_csv(GRASP)
    short = short[short.t_s <= 2.0]
    short.to_csv(tmp_path / "short.csv", index=False)
    (tmp_path / "campaign.toml").write_text(
        f'array = "{GRIPPER}"\nschedule = "short.csv"\nseeds = 1\n'
        '[vary]\n"mode" = ["open-loop", "closed-loop"]\n')
    out = run_cli("sweep", tmp_path / "campaign.toml", "--out", tmp_path / "out", "--workers",
                  1, env=data_home, timeout=600)
    assert out.returncode == 0, out.stderr
    frame = pd.read_parquet(tmp_path / "out" / "runs.parquet").set_index("mode")
    assert sorted(frame.index) == ["closed-loop", "open-loop"]
    for name in NAMES:
        assert frame.loc["closed-loop", f"{name}_mean_rel_error"] < \
            frame.loc["open-loop", f"{name}_mean_rel_error"], name
        assert frame.loc["closed-loop", f"{name}_held_ticks"] > 0
    bad = tmp_path / "bad.toml"
    bad.write_text(f'array = "{GRIPPER}"\nschedule = "short.csv"\n'
                   '[vary]\n"effects.shared_supply.manifold_volume_ml" = [0.0]\n')
    refused = run_cli("sweep", bad, "--out", tmp_path / "out2", env=data_home)
    assert refused.returncode == 2 and "shared_supply.manifold_volume_ml = 0.0" in \
        error_lines(refused.stderr)[0]


def test_a_table_made_for_another_membrane_is_refused_naming_the_channel(tmp_path, data_home):
    """A 10 mm finger given the default table (made for the paper's 15 mm sheet)."""
    path = _profile(tmp_path, MODULE + _channel("small", 0, 0, 1, head='table = "default"\n',
                                                extra="[channel.membrane]\nradius_mm = 10.0\n"))
    schedule = tmp_path / "s.csv"
    schedule.write_text("t_s,small_force_n,small_height_mm\n0,0.5,6\n1,0.5,6\n")
    out = run_cli("stream", "--port", "/dev/null", "--array", path, "--schedule", schedule,
                  env=data_home)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    line = error_lines(out.stderr)[0]
    assert "channel 'small': table" in line and "r0 = 0.015" in line, line


def test_the_compiled_shared_supply_is_the_python_balance():
    """The replay's compiled balance (kernels/shared_supply.py) against plant/shared_supply.py's
    SharedSupply given the same volume tables: the same equations, valve and substep rule,
    so the same pressures (numba and Python take the same floating-point steps)."""
    from controller.kernels import shared_supply as K
    from controller.plant.pneumatics import PneumaticParameters
    from controller.plant.shared_supply import CompiledSharedSupply, SharedSupply
    from membrane import Membrane
    membranes = [Membrane(0.015, 0.002), Membrane(0.0125, 0.002), Membrane(0.010, 0.002)]
    par, heights = PneumaticParameters().check(), [0.008, 0.007, 0.006]
    supply = {"conductance_dm3_s_bar": 0.1, "critical_ratio": 0.3, "manifold_volume_ml": 10.0}
    fast = CompiledSharedSupply([par] * 3, membranes, [(h, h) for h in heights], 25e3, supply,
                                80, nodes_p=41)

    class Table:  # the compiled table as the Python balance's volume(p, h)
        def __init__(self, k):
            self.k = k

        def __call__(self, p, h):
            return K.volume(self.k, p, h, fast.pgrid, fast.hgrid, fast.vol, fast.dvdp)
    slow = SharedSupply([par] * 3, [Table(k) for k in range(3)], 0.1, 0.3, 10.0, 80)
    a, b = [], []
    for setpoints in ([10e3] * 3, [15e3, 12e3, 9e3], [2e3] * 3):
        for _ in range(30):
            a.append(fast.advance(setpoints, 1e-3, heights))
            b.append(slow.advance(setpoints, 1e-3, heights))
    assert np.max(np.abs(np.array(a) - np.array(b))) <= 1e-9 * 15e3
    assert fast.pm == pytest.approx(slow.pm, rel=1e-12)
    # (the lowest manifold pressure: the compiled one looks at the ends of its calls, the
    # Python one at every substep's)
    assert slow.lowest_pm <= fast.lowest_pm < 190e3
