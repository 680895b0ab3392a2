"""Plate friction in the replay (issue 12): the plant on the full-slip branch
of the plate's motion, the passage rule at a reversal, the paper's trend,
and the friction-aware feed-forward."""
import pytest

from controller.errors import SceneError
from controller.plant.friction import FrictionPlant
from controller.replay.run import run_replay
from controller.replay.scene import parse_scene
from membrane import Membrane, SlidingFriction
from conftest import DEFAULT_TABLE

SHORT = """
[run]
name = "friction_short"
seed = 1
rate_hz = 10
trials = 1
settle_s = 1
[trajectory]
h_start_mm = 5
h_turn_mm = 15
trial_s = 40
[targets]
force_n = [1.0, 2.0]
[effects.plate_friction]
mu = {mu}
"""


def _hysteresis(mu, extra=""):
    _, summary = run_replay(parse_scene(SHORT.format(mu=mu) + extra), log=lambda m: None, table=DEFAULT_TABLE)
    return {t["force_n"]: t["hysteresis"] for t in summary["targets"]}, summary


def test_plant_takes_the_branch_of_the_motion_and_passes_between_them():
    m = Membrane()
    mu, stick = 0.3, 1e-3
    plant = FrictionPlant(m, mu, stick)
    out_m = Membrane(contact=SlidingFriction(mu, "outward"))
    in_m = Membrane(contact=SlidingFriction(mu, "inward"))
    p = 10e3
    heights = [0.009, 0.0095, 0.010]  # rising: outward
    for h in heights:
        f = plant.force(h, p)
    assert f == pytest.approx(out_m.force_for(0.010, p).force, rel=1e-9)
    # falling: halfway through the stick span the force is halfway between
    f_half = plant.force(0.010 - stick / 2, p)
    a = out_m.force_for(0.010 - stick / 2, p).force
    b = in_m.force_for(0.010 - stick / 2, p).force
    assert f_half == pytest.approx(0.5 * (a + b), rel=1e-9)
    assert b > a  # at the same height and pressure inward sliding needs more load
    f_past = plant.force(0.010 - 2 * stick, p)
    assert f_past == pytest.approx(in_m.force_for(0.010 - 2 * stick, p).force, rel=1e-9)


def test_friction_reproduces_the_papers_trend_and_grows_with_mu():
    """More hysteresis at 2 N than at 1 N (the paper: 12.84 % and 22.47 %),
    which a regulator's play gives the other way round; and more with mu."""
    low, _ = _hysteresis(0.1)
    high, summary = _hysteresis(0.3)
    assert high[2.0] > high[1.0] > 0.0 and low[2.0] > low[1.0] > 0.0
    assert high[1.0] > 2.0 * low[1.0] and high[2.0] > 2.0 * low[2.0]
    assert summary["effects"] == ["plate_friction"]


def test_friction_aware_feed_forward_removes_most_of_the_hysteresis():
    plain, _ = _hysteresis(0.15)
    aware, _ = _hysteresis(0.15, "[control]\nfriction_feedforward = true\n")
    for F in (1.0, 2.0):
        assert aware[F] < 0.5 * plain[F], (F, aware, plain)


@pytest.mark.parametrize("extra, words", [
    ("[control]\nfriction_feedforward = true\n", "needs effects.plate_friction"),
    ("[control]\nfriction_feedforward = 1\n", "must be bool"),
    ("[control]\nsmoothing = 'on'\n", "control.smoothing: unknown key"),
    ("[effects.plate_friction]\nmu = -0.2\n", "effects.plate_friction.mu = -0.2"),
    ("[effects.plate_friction]\nstick_m = 0\n", "stick_m = 0.0"),
    ("[effects.plate_friction]\nsense = 1\n", "unknown parameter"),
])
def test_friction_scene_mistakes_are_named(extra, words):
    base = SHORT.split("[effects.plate_friction]")[0]
    with pytest.raises(SceneError, match=words.replace("(", r"\(")):
        parse_scene(base + extra)
