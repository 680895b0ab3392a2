"""Experiment 2 replays: the ideal bound, effects one at a time, and scenes."""
import json
import math
import os

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from controller.replay import run as rp
from controller.replay.scene import SceneError, load_scene, parse_scene
from conftest import DEFAULT_TABLE

SHORT = """
[run]
name = "short"
rate_hz = 10
trials = 1
settle_s = 3
[trajectory]
trial_s = 30
[targets]
force_n = [1.0]
"""


def _run(extra=""):
    return rp.run_replay(parse_scene(SHORT + extra), log=lambda m: None, table=DEFAULT_TABLE)


@pytest.fixture(scope="module")
def ideal():
    return _run()


@pytest.mark.slow
def test_ideal_scene_error_is_the_interpolation_error():
    """scenes/exp2_ideal.toml: no effects, so the force error is only the
    interpolant's; at 1 N and 2 N it is far inside the 0.5 % bound."""
    frame, summary = rp.run_replay(load_scene(os.path.join(ROOT, "scenes", "exp2_ideal.toml")),
                                   log=lambda m: None, table=DEFAULT_TABLE)
    assert summary["effects"] == []
    assert len(summary["targets"]) == 2
    for t in summary["targets"]:
        assert t["max_rel_error"] <= 0.005 and t["mean_rel_error"] <= 0.005
    np.testing.assert_array_equal(frame.pressure_pa, frame.pressure_setpoint_pa)
    np.testing.assert_array_equal(frame.force_measured_n, frame.force_exerted_n)


def test_short_ideal_is_deterministic(ideal):
    frame, summary = ideal
    again, _ = _run()
    pd.testing.assert_frame_equal(frame, again)
    assert summary["targets"][0]["max_rel_error"] < 0.005
    assert summary["targets"][0]["hysteresis"] < 0.001


def test_lag_alone_creates_hysteresis(ideal):
    frame, summary = _run("[effects.lag]\ntime_constant_s = 1.0\n")
    assert summary["targets"][0]["hysteresis"] > 0.05 > 10 * ideal[1]["targets"][0]["hysteresis"]
    np.testing.assert_array_equal(frame.height_m, ideal[0].height_m)  # the plate is the same
    np.testing.assert_array_equal(frame.force_measured_n, frame.force_exerted_n)  # no sensor noise


def test_force_noise_alone_leaves_the_exerted_force_ideal(ideal):
    frame, summary = _run("[effects.force_noise]\nsigma_n = 0.02\n")
    np.testing.assert_array_equal(frame.force_exerted_n, ideal[0].force_exerted_n)
    noise = frame.force_measured_n - frame.force_exerted_n
    assert noise.std() == pytest.approx(0.02, rel=0.15)


def test_position_noise_alone_changes_what_the_controller_sees(ideal):
    frame, _ = _run("[effects.position_noise]\nsigma_m = 1e-4\n")
    np.testing.assert_array_equal(frame.height_m, ideal[0].height_m)
    assert (frame.height_measured_m - frame.height_m).std() == pytest.approx(1e-4, rel=0.15)
    assert not np.array_equal(frame.pressure_setpoint_pa, ideal[0].pressure_setpoint_pa)
    np.testing.assert_array_equal(frame.pressure_pa, frame.pressure_setpoint_pa)


@pytest.mark.parametrize("effect, params", [
    ("supply_noise", "sigma_pa = 30\nripple_pa = 40\n"),
    ("dead_band", "width_pa = 100\n"), ("hysteresis", "width_pa = 200\n"),
])
def test_regulator_side_effects_leave_the_commands_alone(ideal, effect, params):
    frame, _ = _run(f"[effects.{effect}]\n{params}")
    np.testing.assert_array_equal(frame.pressure_setpoint_pa, ideal[0].pressure_setpoint_pa)
    assert not np.array_equal(frame.pressure_pa, frame.pressure_setpoint_pa)


def test_resolution_quantises_the_commands():
    frame, _ = _run("[effects.resolution]\nstep_pa = 50\n")
    steps = frame.pressure_setpoint_pa / 50.0
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_serial_latency_delays_the_commands(ideal):
    frame, _ = _run("[effects.serial_latency]\nmean_s = 0.2\njitter_s = 0.0\n")
    moved = frame.pressure_pa.to_numpy() != frame.pressure_setpoint_pa.to_numpy()
    assert moved.mean() > 0.9  # the output still holds the previous command at each tick


def test_unnamed_effects_draw_no_random_numbers(monkeypatch):
    from controller.replay import assembly  # where the replay builds its effects
    made = []
    real = assembly.effect_rng
    monkeypatch.setattr(assembly, "effect_rng",
                        lambda seed, name: made.append(name) or real(seed, name))
    _run("[effects.lag]\ntime_constant_s = 0.1\n[effects.hysteresis]\nwidth_pa = 100\n")
    assert made == []  # deterministic effects only: no generator was even made
    _run("[effects.force_noise]\nsigma_n = 0.01\n")
    assert made == ["force_noise"]
    assert set(rp.build_effects(parse_scene(SHORT))) == set()


@pytest.mark.parametrize("text, needle", [
    ("[effects.wobble]\n", "effects.wobble: unknown effect"),
    ("[effects.lag]\ntime_constant_s = \"fast\"\n", "effects.lag.time_constant_s"),
    ("[effects.lag]\ntau = 1\n", "effects.lag.tau: unknown parameter"),
    ("[effects.force_noise]\nsigma_n = -0.1\n", "effects.force_noise.sigma_n"),
    ("[trajectory]\ntrial_s = -5\n", "trajectory.trial_s = -5.0"),
    ("[run]\nsettle_s = -1\n", "run.settle_s"),
    ("[run]\nrate_hz = 0\n", "run.rate_hz"),
    ("[targets]\nforce_n = []\n", "targets.force_n"),
    ("[run]\nregulator = \"usb\"\n", "run.regulator"),
    ("[bogus]\nx = 1\n", "unknown section"),
    ("[run]\nregulator = \"pty\"\n[effects.serial_latency]\n", "effects.serial_latency"),
])
def test_malformed_scenes_name_the_key(tmp_path, text, needle):
    # each variant is a complete scene with one bad part merged in
    base = {"run": 'name = "bad"', "targets": "force_n = [1.0]"}
    section = text.split("]")[0].strip("[").split(".")[0]
    lines = [f"[{s}]\n{v}\n" for s, v in base.items() if s != section]
    scene = "".join(lines) + text
    if section == "run" and "name" not in text:
        scene = scene.replace("[run]\n", '[run]\nname = "bad"\n')
    if section == "targets" and "force_n" not in text:
        scene += "force_n = [1.0]\n"
    with pytest.raises(SceneError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        parse_scene(scene)
    path = tmp_path / "bad.toml"
    path.write_text(scene)
    proc = run_cli("replay", "--scene", path, "--out", tmp_path / "out")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle.split(" =")[0].split(":")[0] in proc.stderr


def test_missing_keys_are_named():
    with pytest.raises(SceneError, match="run.name: missing"):
        parse_scene("[targets]\nforce_n = [1.0]\n")
    with pytest.raises(SceneError, match="targets.force_n: missing"):
        parse_scene('[run]\nname = "x"\n')


def test_replay_outputs(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SHORT + "[effects.force_noise]\nsigma_n = 0.01\n")
    proc = run_cli("replay", "--scene", path, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "hysteresis" in proc.stdout
    frame = pd.read_parquet(tmp_path / "out" / "timeseries.parquet")
    for col in ("t_s", "height_m", "height_measured_m", "pressure_setpoint_pa", "pressure_pa",
                "force_target_n", "force_exerted_n", "force_measured_n", "stage", "trial"):
        assert col in frame.columns
    assert set(frame.stage) == {"unloading", "loading"}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    [target] = summary["targets"]
    assert set(target) >= {"force_n", "mean_rel_error", "max_rel_error", "hysteresis"}
    assert 0 < target["mean_rel_error"] < 0.1
    for png in ("force_time.png", "force_displacement.png", "pressure_displacement.png"):
        assert (tmp_path / "out" / png).stat().st_size > 1000


def test_replay_over_a_pseudo_terminal():
    """regulator = "pty": the simulator as its own process, real time."""
    text = SHORT.replace('trials = 1', 'trials = 1\nregulator = "pty"').replace(
        "settle_s = 3", "settle_s = 0.5").replace("trial_s = 30", "trial_s = 2")
    frame, summary = rp.run_replay(parse_scene(text), log=lambda m: None, table=DEFAULT_TABLE)
    assert len(frame) == 21
    np.testing.assert_allclose(frame.pressure_pa, frame.pressure_setpoint_pa, atol=1e-3)
    assert summary["targets"][0]["max_rel_error"] < 0.005


def test_default_table_is_made_when_missing(tmp_path, monkeypatch):
    """The command line's default table (membrane_actuator.data_paths), made
    first when a checkout has lost it; a replay given no table refuses."""
    from membrane import tables as tb
    from membrane_actuator import data_paths as shipped
    missing = tmp_path / "default.parquet"
    monkeypatch.setattr(shipped, "default_table_path", lambda: str(missing))
    monkeypatch.setattr(tb, "DEFAULT_INVERSE", dict(h_max=0.020, h_count=41, f_max=2.0,
                                                    f_count=21))
    said = []
    scene = parse_scene(SHORT.replace("trial_s = 30", "trial_s = 4"))
    assert shipped.default_table(log=said.append) == str(missing)
    assert missing.exists() and "making the default table" in said[0]
    rp.run_replay(scene, log=said.append, table=str(missing))
    with pytest.raises(SceneError, match="names no table"):
        rp.run_replay(scene, log=said.append)


def test_every_effect_declares_its_stage():
    """One registry: each effect names the loop stage it acts at, and what the
    replay needs for that stage exists (a profile field, a chain stage, a
    plant, a draw)."""
    import dataclasses

    from controller.plant.effects import EFFECTS, STAGES
    from controller.control.datasheet import K8P
    fields = {f.name for f in dataclasses.fields(K8P)}
    for name, cls in EFFECTS.items():
        assert cls.stage in STAGES, name
        if cls.stage == "regulator":
            field, param = cls.profile_field
            assert field in fields and param in cls.params, name
        elif cls.stage == "command":
            assert callable(cls.chain_stage), name
        elif cls.stage in ("plant", "manifold"):
            assert callable(cls.plant), name
        elif cls.stage == "pneumatics":  # its parameters are the plant's, checked by it
            from controller.plant.pneumatics import PneumaticParameters
            assert set(cls.params) == {f.name for f in dataclasses.fields(
                PneumaticParameters)} - {"sources"}, name
        else:
            assert "__init__" in cls.__dict__ and callable(cls.__call__), name


@pytest.mark.nojit
@pytest.mark.parametrize("name, params, draw", [
    ("force_noise", {"sigma_n": 0.02}, lambda rng, p: rng.normal(0.0, p["sigma_n"])),
    ("position_noise", {"sigma_m": 1e-4}, lambda rng, p: rng.normal(0.0, p["sigma_m"])),
    ("serial_latency", {"mean_s": 0.002, "jitter_s": 0.001},
     lambda rng, p: max(0.0, rng.normal(p["mean_s"], p["jitter_s"]))),
])
def test_noise_drawn_in_blocks_is_one_draw_a_call(name, params, draw):
    """A noise draws from its generator in blocks: the numbers, in order, are one call's each."""
    from controller.plant.effects import EFFECTS, effect_rng
    effect = EFFECTS[name](params, effect_rng(7, name))
    reference = effect_rng(7, name)
    n = 3 * effect._draw.BLOCK + 5  # past the first blocks' ends
    assert [effect() for _ in range(n)] == [draw(reference, params) for _ in range(n)]


@pytest.mark.nojit
def test_supply_noise_drawn_in_blocks_is_one_draw_a_call():
    from controller.plant.effects import EFFECTS, effect_rng
    p = {"sigma_pa": 30.0, "ripple_pa": 40.0, "ripple_hz": 2.0}
    effect = EFFECTS["supply_noise"](p, effect_rng(3, "supply_noise"))
    reference = effect_rng(3, "supply_noise")
    times = [0.05 * k for k in range(600)]
    assert [effect(t) for t in times] == [
        p["ripple_pa"] * math.sin(2 * math.pi * p["ripple_hz"] * t)
        + reference.normal(0.0, p["sigma_pa"]) for t in times]


def test_a_legend_over_a_million_points_is_placed_without_the_best_search():
    """matplotlib's "best" legend place searches every plotted point, and warns the user
    past 1 s of it (a replay stopped after a million ticks did, on a loaded machine): past
    BEST_LEGEND_POINTS the legend goes to the upper right, below them to the best place."""
    import numpy as np

    from membrane_actuator.plots.figure import BEST_LEGEND_POINTS, legend, subplots
    for n, where in ((1000, 0), (BEST_LEGEND_POINTS + 1, 1)):  # (matplotlib's codes)
        _, ax = subplots()
        ax.plot(np.arange(n), np.arange(n), label="a")
        assert legend(ax)._loc == where
    _, ax = subplots()
    ax.plot(np.arange(10), label="a")
    assert legend(ax, loc="lower left")._loc == 3  # (a place asked for is kept)
