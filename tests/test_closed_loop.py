"""Closed-loop force control: the table's feed-forward plus a PI correction
on the measured force (issue 14, first part)."""
import math

import numpy as np
import pytest

from cli_helpers import ROOT
from controller.replay import run as rp
from controller.errors import InvalidSetting
from controller.control.law import ClosedLoop, OpenLoop, default_gains
from controller.replay.scene import SceneError, load_scene, parse_scene
from controller.control.setpoints import DeviceRange, SafetyCeiling, SetpointChain
from membrane import Membrane
from conftest import DEFAULT_TABLE


class Flat:
    """A feed-forward that asks the same pressure everywhere."""

    f_range = (0.0, 4.0)

    def __init__(self, p):
        self.p = p

    def pressure(self, h, f):
        return self.p


def chain(ceiling=20e3):
    return SetpointChain([SafetyCeiling(ceiling), DeviceRange(0.0, 100e3)])


def test_bumpless_start_then_pi():
    law = ClosedLoop(Flat(5000.0), chain(), 1.0, kp=2000.0, ki=8000.0)
    assert law.command(0.0, 0.01) == 5000.0  # nothing measured: the feed-forward
    assert law.command(0.05, 0.01, 0.9) == 5000.0  # first measurement: still p_ff
    # then: p_ff + kp e + I, the integral grown by ki e dt from -kp e
    e = 0.1
    assert law.command(0.10, 0.01, 0.9) == pytest.approx(5000.0 + 2000.0 * e - 2000.0 * e
                                                         + 8000.0 * e * 0.05)
    assert law.command(0.15, 0.01, 1.0) == pytest.approx(5000.0 - 2000.0 * e + 8000.0 * e * 0.05)


def test_force_filter_is_first_order():
    law = ClosedLoop(Flat(5000.0), chain(), 1.0, kp=1000.0, ki=0.0, force_filter_hz=2.0)
    law.command(0.0, 0.01, 1.0)
    law.command(0.1, 0.01, 2.0)
    a = 1.0 - math.exp(-2.0 * math.pi * 2.0 * 0.1)
    assert law.filtered == pytest.approx(1.0 + a * 1.0)


def test_anti_windup_holds_the_integrator_while_the_ceiling_cuts():
    """A target the ceiling cannot reach: the integrator holds instead of
    winding up, so when the need drops the command leaves the ceiling at
    once; without the hold it would stay pinned for seconds."""
    law = ClosedLoop(Flat(9000.0), chain(ceiling=10e3), 1.0, kp=1000.0, ki=20000.0)
    law.command(0.0, 0.01, 0.5)
    for k in range(1, 200):  # 10 s with the force 0.5 N short: command at the ceiling
        out = law.command(0.05 * k, 0.01, 0.5)
    assert out == 10e3 and law.held > 150
    assert law.integral < 20000.0  # ~ki e over the unsaturated ticks only
    out = law.command(10.0, 0.01, 1.2)  # now too much force: the command falls at once
    assert out < 10e3


def test_gains_from_the_plant():
    """default_gains reads dp/dF from the table; checked against the slope
    of direct solves (a second method) at the operating point."""
    from controller import ForceController
    from membrane import load_table
    import os
    fc = ForceController(load_table(os.path.join(ROOT, "tables", "default.parquet")))
    h, F, tau, theta = 0.010, 1.0, 0.3, 0.05
    kp, ki = default_gains(fc, h, F, tau, theta)
    m = Membrane()
    dp_df = (m.pressure_for(h, 1.01).pressure - m.pressure_for(h, 0.99).pressure) / 0.02
    assert kp == pytest.approx(dp_df * tau / (tau + theta), rel=2e-3)
    assert ki == pytest.approx(kp / tau)
    with pytest.raises(InvalidSetting):
        ClosedLoop(Flat(1.0), chain(), 1.0, kp=-1.0, ki=0.0)


@pytest.mark.parametrize("text, needle", [
    ('[control]\nmode = "pid"\n', "control.mode"),
    ('[control]\nkp_pa_per_n = 100.0\n', "only with control.mode"),
    ('[control]\nmode = "closed-loop"\nki_pa_per_n_s = -1.0\n', "ki_pa_per_n_s"),
    ('[control]\nmode = "closed-loop"\nforce_filter_hz = 0.0\n', "force_filter_hz"),
    ('[control]\nmode = "closed-loop"\ngain = 1.0\n', "control.gain"),
])
def test_scene_refuses_bad_control(text, needle):
    base = '[run]\nname = "x"\n[targets]\nforce_n = [1.0]\n'
    with pytest.raises(SceneError, match=needle):
        parse_scene(base + text)


def test_the_law_sees_only_measured_forces(monkeypatch):
    """The forces a closed loop is given are the sensor's (noise and one
    tick's delay), never the plant's exact force."""
    seen = []
    original = ClosedLoop.command

    def spy(self, t, h, f=float("nan")):
        seen.append(f)
        return original(self, t, h, f)

    monkeypatch.setattr(ClosedLoop, "command", spy)
    text = ('[run]\nname = "s"\nrate_hz = 10\ntrials = 1\nsettle_s = 1\n[trajectory]\n'
            'trial_s = 10\n[targets]\nforce_n = [1.0]\n[control]\nmode = "closed-loop"\n'
            '[effects.force_noise]\nsigma_n = 0.01\n')
    frame, summary = rp.run_replay(parse_scene(text), log=lambda m: None, table=DEFAULT_TABLE)
    logged = np.array(seen[-len(frame):])
    assert np.isnan(logged[0])  # the first logged tick: nothing measured yet
    np.testing.assert_array_equal(logged[1:], frame.force_measured_n.to_numpy()[:-1])
    assert not np.allclose(frame.force_measured_n, frame.force_exerted_n)
    assert summary["targets"][0]["control"]["mode"] == "closed-loop"


@pytest.mark.slow
def test_closed_loop_against_open_loop_on_the_paper_scene():
    """scenes/exp2_closed_loop.toml against exp2_paper.toml (the same
    effects and seed): the exerted force's hysteresis falls to at most a
    third (measured 0.22 at 1 N and 2 N), its mean and max errors fall, the
    max by less than the issue's third: the pressure noise the scene adds
    after the regulator (docs/control.md, Closed loop) stays."""
    open_ = rp.run_replay(load_scene(f"{ROOT}/scenes/exp2_paper.toml"), log=lambda m: None, table=DEFAULT_TABLE)[1]
    closed = rp.run_replay(load_scene(f"{ROOT}/scenes/exp2_closed_loop.toml"),
                           log=lambda m: None, table=DEFAULT_TABLE)[1]
    assert closed["mode"] == "closed-loop" and open_["mode"] == "open-loop"
    assert closed["effects"] == open_["effects"]
    for a, b in zip(open_["targets"], closed["targets"]):
        assert b["exerted_hysteresis"] <= a["exerted_hysteresis"] / 3.0
        assert b["hysteresis"] <= a["hysteresis"] / 3.0
        assert b["exerted_mean_rel_error"] < 0.7 * a["exerted_mean_rel_error"]
        assert b["exerted_max_rel_error"] < 0.85 * a["exerted_max_rel_error"]
        assert b["control"]["kp_pa_per_n"] > 0 and b["control"]["integrator_held_ticks"] == 0


def test_open_loop_is_unchanged_by_the_mode_key():
    base = ('[run]\nname = "s"\nrate_hz = 10\ntrials = 1\nsettle_s = 1\n[trajectory]\n'
            'trial_s = 6\n[targets]\nforce_n = [1.0]\n')
    a = rp.run_replay(parse_scene(base), log=lambda m: None, table=DEFAULT_TABLE)[0]
    b = rp.run_replay(parse_scene(base + '[control]\nmode = "open-loop"\n'), log=lambda m: None, table=DEFAULT_TABLE)[0]
    np.testing.assert_array_equal(a.pressure_setpoint_pa, b.pressure_setpoint_pa)
    assert isinstance(rp.scene_law(parse_scene(base), None, None, None, 1.0, None, [0.005],
                                   0.1), OpenLoop)
