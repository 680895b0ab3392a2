"""A replay's summary, taken by numpy, against the same figures taken by pandas' groupby.

summarise groups and reduces with numpy (a campaign's run no longer builds a DataFrame); the
oracle here is the pandas code it replaced, written out: every figure must agree to the bit, on
random frames with NaNs and ties and on a real replay's frame and its columns as lists.
"""
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import DEFAULT_TABLE
from controller.replay import run as rp
from controller.replay.scene import parse_scene
from controller.replay.summary import HYSTERESIS_BINS, summarise

SCENE = parse_scene("""
[run]
name = "summary"
trials = 2
[targets]
force_n = [1.0, 2.0]
""")


def _oracle_hysteresis(g, column="force_measured_n"):
    up = g[g.stage == "unloading"]
    down = g[g.stage == "loading"]
    if len(up) < 2 or len(down) < 2:
        return 0.0
    lo = max(up.height_m.min(), down.height_m.min())
    hi = min(up.height_m.max(), down.height_m.max())
    if hi <= lo:
        return 0.0
    edges = np.linspace(lo, hi, HYSTERESIS_BINS + 1)

    def binned(stage):
        idx = np.clip(np.digitize(stage.height_m, edges) - 1, 0, HYSTERESIS_BINS - 1)
        inside = (stage.height_m >= lo) & (stage.height_m <= hi)
        sums = np.bincount(idx[inside], weights=stage[column][inside], minlength=HYSTERESIS_BINS)
        counts = np.bincount(idx[inside], minlength=HYSTERESIS_BINS)
        with np.errstate(invalid="ignore", divide="ignore"):
            return sums / counts

    gap = np.abs(binned(up) - binned(down))
    return float(np.nanmax(gap)) if np.isfinite(gap).any() else 0.0


def _oracle(frame):
    """The per-target figures as pandas' groupby takes them (the code summarise replaced)."""
    targets = []
    exerted = "force_exerted_n" in frame
    for F, g in frame.groupby("force_target_n", observed=True):
        rel = (g.force_measured_n - F).abs() / F
        per = []
        hyst = hyst_exerted = 0.0
        for trial, gt in g.groupby("trial"):
            for stage, gs in gt.groupby("stage", observed=True):
                r = (gs.force_measured_n - F).abs() / F
                per.append({"trial": int(trial), "stage": str(stage),
                            "mean_rel_error": float(r.mean()), "max_rel_error": float(r.max()),
                            "pressure_min_pa": float(gs.pressure_pa.min()),
                            "pressure_max_pa": float(gs.pressure_pa.max())})
            hyst = max(hyst, _oracle_hysteresis(gt) / F)
            if exerted:
                hyst_exerted = max(hyst_exerted, _oracle_hysteresis(gt, "force_exerted_n") / F)
        target = {"force_n": float(F), "mean_rel_error": float(rel.mean()),
                  "max_rel_error": float(rel.max()), "hysteresis": float(hyst)}
        if exerted:
            rel_exerted = (g.force_exerted_n - F).abs() / F
            target.update({"exerted_mean_rel_error": float(rel_exerted.mean()),
                           "exerted_max_rel_error": float(rel_exerted.max()),
                           "exerted_hysteresis": float(hyst_exerted)})
        target.update({"pressure_min_pa": float(g.pressure_pa.min()),
                       "pressure_max_pa": float(g.pressure_pa.max()), "stages": per})
        targets.append(target)
    return targets


def _same(a, b):
    """Equal to the bit, NaN equal to NaN, through nested dicts and lists."""
    if isinstance(a, dict):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


def _figures(summary):
    return [{k: v for k, v in t.items() if k != "control"} for t in summary["targets"]]


@st.composite
def frames(draw):
    n = draw(st.integers(4, 120))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    height = rng.uniform(3e-3, 15e-3, n)
    height[rng.random(n) < 0.1] = 5e-3  # ties: the bins' edges and equal heights
    force = rng.normal(1.0, 0.1, n)
    force[rng.random(n) < draw(st.sampled_from([0.0, 0.05]))] = np.nan  # a lost reading
    frame = pd.DataFrame({
        "force_target_n": rng.choice([1.0, 2.0, 0.5], n),
        "trial": rng.integers(1, 4, n),
        "stage": rng.choice(["loading", "unloading", "hold"], n),
        "height_m": height, "force_measured_n": force,
        "pressure_pa": rng.uniform(1e3, 9e3, n)})
    if draw(st.booleans()):
        frame["force_exerted_n"] = rng.normal(1.0, 0.05, n)
    if draw(st.booleans()):
        frame["stage"] = frame["stage"].astype("category")
    return frame


@pytest.mark.nojit
@settings(max_examples=60, deadline=None)
@given(frames())
def test_summary_matches_pandas_groupby_to_the_bit(frame):
    assert _same(_figures(summarise(frame, SCENE)), _oracle(frame))


@pytest.mark.slow
def test_replay_summary_from_lists_matches_the_frame():
    """A real replay's frame, summarised as the DataFrame and as its columns' lists."""
    frame, summary = rp.run_replay(SCENE, log=lambda m: None, table=DEFAULT_TABLE)
    assert _same(_figures(summary), _oracle(frame))
    lists = {c: frame[c].astype(object).tolist() if c == "stage" else frame[c].tolist()
             for c in frame.columns}
    assert _same(summarise(lists, SCENE), summary)


CAMPAIGN_SCENE = """[run]
name = "memo"
seed = 7
trials = 1
settle_s = 1
[trajectory]
h_start_mm = 5
h_turn_mm = 12
trial_s = 4
[targets]
force_n = [1.0]
[effects.force_noise]
sigma_n = 0.01
"""


def test_a_workers_kept_controllers_change_no_row(tmp_path):
    """A worker keeps a table's controller for the runs that share it (campaign._controller):
    each grid point's row is the same whichever ran before it in the process, and the same as
    a replay that builds its own controller (run_replay's summary)."""
    from controller.replay import campaign as cp
    from membrane_actuator.data_paths import find
    scene = tmp_path / "memo.toml"
    scene.write_text(CAMPAIGN_SCENE)
    text = (f'scene = "{scene}"\nseeds = 1\n[vary]\n"control.height" = ["mid-surface", "plate"]\n'
            '"trajectory.h_turn_mm" = [12.0, 11.0]\n')
    c = cp.Campaign(text, str(tmp_path / "c.toml"), find=find, table=DEFAULT_TABLE)
    rows = {}
    for order in (c.runs, c.runs[::-1]):
        cp._CONTROLLERS.clear()
        for run in order:
            rows.setdefault(run.key, []).append(cp.run_row(run, c.scene(run), c.table(run)))
    assert len(cp._CONTROLLERS) == 2  # one for each meaning of a height, shared by the paths
    for run in c.runs:
        first, second = rows[run.key]
        assert _same(first, second)
        _, summary = rp.run_replay(c.scene(run), log=lambda m: None, table=c.table(run))
        assert _same(first["max_rel_error_1.0N"], summary["targets"][0]["max_rel_error"])
        assert _same(first["hysteresis_1.0N"], summary["targets"][0]["hysteresis"])
