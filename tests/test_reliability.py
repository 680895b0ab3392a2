"""Reliability of the device path (issue 26): a vent is read back before it
is reported, one controller drives a regulator at a time, and a profile
whose module cannot do what the stream needs is refused before a port opens."""
import math
import os
import re
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli, error_lines
from controller.errors import InvalidSetting, ReadbackFault
from controller.link.register_map import check_reach, parse_profile
from controller.link.stream import ReadbackWatch
from sim_helpers import regulator_sim

GENERIC = {"module": {"unit_id": 1, "baud": 115200},
           "output": {"function": 6, "register": 0, "counts_per_volt": 1000.0,
                      "max_counts": 10000, "safe_counts": 0},
           "input": {"function": 4, "register": 0, "counts_per_volt": 1000.0},
           "regulator": {"volts_full_scale": 10.0, "pressure_full_scale_kpa": 100.0}}


def _profile(**changes):
    raw = {section: dict(keys) for section, keys in GENERIC.items()}
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        raw[section][key] = value
    return raw


def _toml(path, raw):
    lines = []
    for section, keys in raw.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"'
                  for k, v in keys.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture()
def heights(tmp_path):
    path = tmp_path / "h.csv"
    pd.DataFrame({"t_s": [0.0, 1.0, 2.0], "height_mm": [5.0, 15.0, 5.0]}).to_csv(path, index=False)
    return path


def _flat(tmp_path, seconds=20.0):
    path = tmp_path / "flat.csv"
    pd.DataFrame({"t_s": [0.0, seconds], "height_mm": [10.0, 10.0]}).to_csv(path, index=False)
    return path


# ---------------------------------------------------------------- profiles
def test_a_safe_output_that_is_not_zero_pressure_is_refused():
    """safe_counts = 10000 made "vent" mean 100 kPa."""
    with pytest.raises(InvalidSetting, match=r"output.safe_counts = 10000: commands 100 kPa"):
        parse_profile(_profile(output__safe_counts=10000))
    assert parse_profile(_profile(output__safe_counts=1)).out_safe_counts == 1


@pytest.mark.parametrize("changes, needle", [
    ({"output__max_counts": 1}, "output.max_counts = 1 at counts_per_volt = 1000 commands at "
                                "most 10 Pa, below the 20000 Pa ceiling"),
    ({"output__counts_per_volt": 1e300}, "commands at most 1e-292 Pa"),
    ({"output__counts_per_volt": 1.0, "output__max_counts": 10},
     "output.counts_per_volt = 1 gives 1e+04 Pa per count"),
])
def test_a_module_that_cannot_reach_the_ceiling_finely_is_refused(changes, needle):
    profile = parse_profile(_profile(**changes))
    with pytest.raises(InvalidSetting, match=needle.replace("+", r"\+")):
        check_reach(profile, 20e3)
    check_reach(parse_profile(_profile()), 20e3)  # the shipped module's scalings pass


def test_an_input_scaling_a_register_cannot_hold_is_refused():
    for scale, counts in ((1e-300, "1e-299"), (1e300, "1e+301")):
        with pytest.raises(InvalidSetting, match=re.escape(
                f"input.counts_per_volt = {scale!r}: the regulator's full scale would read "
                f"{counts} counts")):
            parse_profile(_profile(input__counts_per_volt=scale))


@pytest.mark.parametrize("changes, needle", [
    ({"output__safe_counts": 10000}, "output.safe_counts = 10000"),
    ({"output__max_counts": 1}, "output.max_counts = 1"),
    ({"input__counts_per_volt": 1e-300}, "input.counts_per_volt = 1e-300"),
])
def test_the_stream_refuses_such_a_profile_before_any_port(tmp_path, heights, changes, needle):
    profile = _toml(tmp_path / "module.toml", _profile(**changes))
    out = run_cli("stream", "--protocol", "modbus", "--device-profile", profile, "--port",
                  "/dev/null", "--force-n", 1, "--heights", heights)
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and len(error_lines(out.stderr)) == 1, out.stderr


# ---------------------------------------------------------------- readback
def test_a_readback_that_follows_the_command_does_not_trip_the_watch():
    """A first-order output with the regulator's time constant, off by less
    than the tolerance, through steps and ramps: no fault; the same output
    held (a stuck valve) once the command moves: a fault after the settling
    time, not before."""
    tau, dt = 0.03, 0.01
    watch = ReadbackWatch(424.0, 5 * tau, tau)
    out = 0.0
    for k in range(400):
        t = k * dt
        command = 6000.0 + (2000.0 if k > 100 else 0.0) + 8000.0 * max(0.0, t - 2.0)
        out += -math.expm1(-dt / tau) * (command - out)
        watch.check(t, command, out + 300.0 * math.sin(k))  # within the band
    stuck = ReadbackWatch(424.0, 5 * tau, tau)
    for k in range(100):
        stuck.check(k * dt, 6000.0, 6000.0)
    with pytest.raises(ReadbackFault, match=r"more than 424 Pa off its response for 0.1[56]"):
        for k in range(100, 200):
            stuck.check(k * dt, 9000.0, 6000.0)
    assert k >= 100 + 15  # not before the settling time (0.15 s of 10 ms ticks)


def test_a_regulator_faster_than_its_datasheet_is_not_a_fault_but_overshoot_is():
    """An ideal output (the command at once) through a steep ramp lies
    ahead of the datasheet's first order by far more than the tolerance: no
    fault. An output that holds 600 Pa beyond its command does fault."""
    tau, dt = 0.05, 0.01
    ideal = ReadbackWatch(424.0, 3 * tau, tau)
    for k in range(100):
        command = 65000.0 * k * dt  # 650 Pa a tick: 3.25 kPa ahead of the first order
        ideal.check(k * dt, command, command)
    over = ReadbackWatch(424.0, 3 * tau, tau)
    with pytest.raises(ReadbackFault, match="off its response"):
        for k in range(100):
            over.check(k * dt, 6000.0, 6600.0)
    assert k * dt > 3 * tau


@pytest.mark.parametrize("protocol", ["ascii", "modbus"])
def test_a_stuck_regulator_is_a_fault_and_is_not_reported_vented(heights, protocol):
    """After 60 requests the simulated output holds, vents included: the
    stream stops on the readback, and says it could not vent (exit 1)."""
    from sim_helpers import DEVICE_SIDE, device_events
    state = heights.parent / f"{protocol}.jsonl"
    with regulator_sim("--protocol", protocol, "--stuck-after", 60, *DEVICE_SIDE,
                       "--state-log", state) as (port, _):
        out = run_cli("stream", "--protocol", protocol, "--port", port, "--force-n", 1,
                      "--heights", heights)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "off its response" in out.stderr and "could not vent (vent: " in out.stderr
    assert "vented the regulator" not in out.stderr and "Traceback" not in out.stderr
    events = device_events(state)  # the device's side: the output still up, as said
    assert events[-1]["event"] == "exit" and events[-1]["output_pa"] > 1e3, events


def test_ctrl_c_with_a_regulator_that_does_not_vent_exits_1(tmp_path):
    """The issue's case: Ctrl-C printed "vented the regulator" and exited 130
    with the output up. A flat trajectory keeps the stuck output on its
    command, so only the vent's readback can tell."""
    from sim_helpers import DEVICE_SIDE, wait_for_event
    state = tmp_path / "device.jsonl"
    with regulator_sim("--ideal", "--stuck-after", 150, *DEVICE_SIDE, "--state-log",
                       state) as (port, _):
        proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                                 "--port", port, "--force-n", "1", "--heights",
                                 str(_flat(tmp_path))], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        wait_for_event(state, "stuck")  # the valve stuck, the stream still running
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert "interrupted (Ctrl-C)" in err and "could not vent (vent: the output reads" in err


# ---------------------------------------------------------------- one controller
@pytest.mark.parametrize("protocol", ["ascii", "modbus"])
def test_a_second_controller_on_the_port_is_refused_and_the_first_runs_on(tmp_path, protocol):
    from sim_helpers import wait_for_event
    log, state = tmp_path / "first.parquet", tmp_path / "device.jsonl"
    with regulator_sim("--protocol", protocol, "--ideal", "--state-log", state) as (port, _):
        first = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                                  "--protocol", protocol, "--port", port, "--force-n", "1",
                                  "--heights", str(_flat(tmp_path, 6.0)), "--log", str(log)],
                                 cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
        wait_for_event(state, "command")  # the first stream holds the port and streams
        assert first.poll() is None, first.communicate()
        second = run_cli("stream", "--protocol", protocol, "--port", port, "--force-n", 1.5,
                         "--heights", _flat(tmp_path, 1.0))
        out, err = first.communicate(timeout=60)
    assert second.returncode == 1, second.stderr
    assert "in use by another program" in second.stderr
    assert len(error_lines(second.stderr)) == 1
    assert first.returncode == 0, err
    frame = pd.read_parquet(log)
    # the first stream's own setpoint throughout: nothing of the second's 1.5 N
    assert frame.pressure_setpoint_pa.nunique() == 1
    assert (frame.pressure_readback_pa - frame.pressure_setpoint_pa).abs().max() < 10.0


# ---------------------------------------------------------------- bad input
def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _inflation_csv(tmp_path, name, height_unit):
    """Inflation test data made by the model (the default sheet), heights in
    the unit given (1: metres, as the column says; 1000: millimetres)."""
    from membrane import Membrane
    m = Membrane()
    rows = ["pressure_pa,force_n,height_m"]
    for h in (0.006, 0.009, 0.012):
        for f in (0.3, 0.6, 1.0):
            rows.append(f"{m.pressure_for(h, f).pressure!r},{f!r},{h * height_unit!r}")
    return _write(tmp_path, name, "\n".join(rows) + "\n")


SLOW_LINE = """[module]
unit_id = 1
baud = 1200
[output]
register = 0
counts_per_volt = 1000.0
max_counts = 10000
[regulator]
volts_full_scale = 10.0
pressure_full_scale_kpa = 100.0
"""

BAD = [
    (["fit", "--law", "neo-hookean", "--uniaxial", "{csv:stretch,stress_pa\n1.1,0\n1.2,0\n1.3,0\n}"], "carry no tension"),
    (["fit", "--law", "neo-hookean", "--uniaxial", "{csv:stretch,stress_pa\n1.1,-5\n1.2,-9\n1.3,-12\n}"],
     "carry no tension"),
    (["fit", "--law", "neo-hookean", "--uniaxial", "{csv:stretch,stress_pa\n0.7,5\n0.8,9\n0.9,12\n}"], "carry no tension"),
    (["fit", "--law", "neo-hookean", "--uniaxial", "{csv:stretch,stress_pa\n1.1,1e308\n1.2,1e308\n1.3,1e308\n}"],
     "stress_pa = 1e+308: must be at most 1e+09 Pa"),
    (["fit", "--law", "gent", "--terms", 2, "--uniaxial", "ecoflex0030_uniaxial"],
     "only Ogden has terms"),
    (["fit", "--law", "neo-hookean", "--uniaxial", "ecoflex0030_uniaxial", "--plot", "{tmp}/fit.jpg"], ".png"),
    (["fit", "--law", "neo-hookean", "--inflation", "{inflation_mm}"], "have no equilibrium at any constants"),
    (["solve", "--pressure-kpa", 5, "--mass-g", 100, "--material", "gent:mu=16000,jm=1e308"],
     "jm = 1e+308"),
    (["solve", "--pressure-kpa", 5, "--mass-g", 100, "--material", "ogden:mu2=1000,alpha2=2"],
     "term 2 without term 1"),
    (["solve", "--pressure-kpa", 5, "--mass-g", 100, "--material",
      "mooney-rivlin:c1=1_0000,c2=5"], "'c1=1_0000' is not key=number"),
    (["solve", "--pressure-kpa", 5, "--mass-g", 100, "--material-file", "/dev/zero"],
     "larger than the 1 MiB"),
    (["replay", "--scene", "/dev/zero", "--out", "{tmp}/out"], "larger than the 1 MiB"),
    (["stream", "--protocol", "modbus", "--device-profile", "/dev/zero", "--port", "/dev/null",
      "--force-n", 1, "--heights", "exp2_heights"], "larger than the 1 MiB"),
    (["stream", "--protocol", "modbus", "--device-profile", "{slow_line}", "--port", "/dev/null",
      "--force-n", 1, "--heights", "exp2_heights", "--rate-hz", 100], "1200-baud line"),
    (["fit", "--law", "gent", "--uniaxial", "{csv:stretch,stress_pa\n1.1,nan\n1.2,5\n1.3,8\n}"],
     "row 1, stress_pa = nan: not a finite number"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", "{csv:t_s,height_mm\n0,5\n1,-1\n}"],
     "negative height -0.001 m"),
    (["replay", "--scene", "{scene:[trajectory]\nh_turn_mm = 25.0\n[targets]\nforce_n = [1.0]\n}",
      "--out", "{tmp}/out"],
     "outside the default table's"),
]


@pytest.mark.parametrize("args, needle", BAD, ids=[" ".join(map(str, a))[:50] for a, _ in BAD])
def test_bad_input_named_in_one_line(tmp_path, args, needle):
    argv = []
    for a in map(str, args):
        if a.startswith("{csv:"):
            a = _write(tmp_path, "data.csv", a[len("{csv:"):-1])
        elif a.startswith("{scene:"):
            a = _write(tmp_path, "scene.toml", '[run]\nname = "x"\n' + a[len("{scene:"):-1])
        elif a == "{inflation_mm}":
            a = _inflation_csv(tmp_path, "inflation_mm.csv", 1000.0)
        elif a == "{slow_line}":
            a = _write(tmp_path, "slow.toml", SLOW_LINE)
        argv.append(a.replace("{tmp}", str(tmp_path)))
    proc = run_cli(*argv, timeout=300)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert "np.float64" not in proc.stderr  # a number as the user wrote it, not numpy's repr


def test_an_inflation_fit_in_metres_fits_and_counts_its_points(tmp_path):
    """The same data with heights in metres: a fit, over all nine points, that
    finds the constants the data were made with."""
    import json
    out = run_cli("fit", "--law", "mooney-rivlin", "--inflation", _inflation_csv(tmp_path, "inflation.csv", 1.0),
                  "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["n_fitted"] == result["n_points"] == 9
    assert result["r2"] > 0.999999, result
    assert result["parameters"]["c1"] == pytest.approx(8045, rel=1e-3)
    assert result["parameters"]["c2"] == pytest.approx(5015, rel=1e-3)


def test_a_poor_fit_warns(tmp_path):
    """Strains given as stretches (the example's stretch - 1, kept above 1)."""
    frame = pd.read_csv(os.path.join(ROOT, "examples", "ecoflex0030_uniaxial.csv"),
                        comment="#", skipinitialspace=True)
    frame.columns = [c.strip() for c in frame.columns]
    frame["stretch"] = frame["stretch"] - 1.0
    frame = frame[frame["stretch"] > 1.0]
    path = tmp_path / "strain.csv"
    frame.to_csv(path, index=False)
    out = run_cli("fit", "--law", "neo-hookean", "--uniaxial", path)
    assert out.returncode == 0, out.stderr
    assert "warning      a poor fit (r2 = " in out.stdout, out.stdout


@pytest.mark.parametrize("protocol", ["ascii", "modbus"])
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_the_simulator_exits_with_the_signals_status(protocol, sig, status):
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                             "--protocol", protocol], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == status, err
    assert "Exception" not in err and "Traceback" not in err, err


def test_neo_hookean_is_named_so_and_the_branch_is_in_the_json():
    import json
    out = run_cli("solve", "--pressure-kpa", 3, "--mass-g", 50, "--material",
                  "neo-hookean:c1=8045", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["material"] == "neo-hookean:c1=8045" and result["branch"]


def test_an_output_error_names_the_file_asked_for(tmp_path):
    from membrane.io import atomic_write
    target = tmp_path / "t.parquet"

    def full(tmp):
        raise OSError(28, "No space left on device", tmp)
    with pytest.raises(OSError) as caught:
        atomic_write(target, full)
    assert caught.value.filename == str(target) and ".tmp-" not in str(caught.value)
    assert os.listdir(tmp_path) == []


def test_a_stream_that_fails_before_its_first_tick_writes_an_empty_log(tmp_path, heights):
    """A wrong --unit-id: no reply, exit 1, and a log of no ticks."""
    log = tmp_path / "log.parquet"
    with regulator_sim("--protocol", "modbus", "--ideal") as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--unit-id", 7, "--port", port,
                      "--force-n", 1, "--heights", heights, "--log", log, "--timeout-ms", 20)
    assert out.returncode == 1, out.stderr
    frame = pd.read_parquet(log)
    assert len(frame) == 0 and "pressure_setpoint_pa" in frame.columns


# ---------------------------------------------------------------- limit point
def test_every_pressure_below_a_limit_point_solves():
    """The issue's sheet (neo-Hookean, C1 = 10 kPa, r0 = 10 mm, h = 1 mm,
    free) refused 3.758 and 3.7583 kPa below its 3758.35 Pa peak. Against an
    independent route (benchmarks/solve.py: scipy's RK45 shooting, golden
    search for the peak of P(l0)): every pressure from 1e-3 to 1e-9 below
    the peak solves, and the state's stretch gives the pressure back by the
    scipy route to 1e-8 (ten times the solver's rtol: the two routes' own
    tolerances, and near the peak P(l0) is flat, so a stretch error hardly
    moves it)."""
    import sys
    from scipy.optimize import minimize_scalar
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    from solve import scipy_pressure_at_stretch

    from membrane import Membrane, NoEquilibriumError
    from membrane.materials import NeoHookean
    m = Membrane(0.01, 0.001, NeoHookean(10e3))
    scale = m.pressure_scale

    def p_at(l0):
        return scipy_pressure_at_stretch(l0, 0.0, 0.0, 1e-11)[0] * scale
    top = minimize_scalar(lambda l0: -p_at(l0), bounds=(2.0, 2.4), method="bounded",
                          options={"xatol": 1e-10})
    peak = -top.fun
    assert peak == pytest.approx(3758.35, abs=0.01)
    for below in (1e-3, 1e-5, 1e-7, 1e-9):
        p = peak * (1.0 - below)
        eq = m.solve(p, 0.0)
        assert eq.stretch0 < top.x and p_at(eq.stretch0) == pytest.approx(p, rel=1e-8), below
    with pytest.raises(NoEquilibriumError, match="peaks at about 3758.35 Pa"):
        m.solve(peak * (1.0 + 1e-6), 0.0)


# ---------------------------------------------------------------- stability
UNSTABLE = "yeoh:c1=10000,c2=-3000,c3=10"


def test_drucker_stability_agrees_with_the_equibiaxial_stress():
    """The check flags the issue's Yeoh law and none of the laws' examples;
    independently of it, the flagged law's equibiaxial nominal stress falls
    somewhere below a stretch of 3, and every unflagged one's rises."""
    from membrane.applications.fitting import nominal_stress
    from membrane.materials import MATERIALS, parse_material
    from membrane.materials.stability import drucker_violation
    stretch = np.linspace(1.0, 3.0, 401)
    flagged = parse_material(UNSTABLE)
    assert drucker_violation(flagged) is not None
    assert (np.diff(nominal_stress(flagged, "equibiaxial", stretch)) < 0).any()
    for material in (m for cls in MATERIALS.values() for m in cls.example()):
        assert drucker_violation(material) is None, material.describe()
        top = min(3.0, 0.98 * material.limit_stretch) if material.limit_stretch else 3.0
        s = nominal_stress(material, "equibiaxial", np.linspace(1.0, top, 401))
        assert (np.diff(s) > 0).all(), material.describe()


def test_an_unstable_material_is_refused_by_name(tmp_path):
    path = tmp_path / "yeoh.toml"
    path.write_text('[material]\nlaw = "yeoh"\nc1 = 10000.0\nc2 = -3000.0\nc3 = 10.0\n')
    for option, value in (("--material", UNSTABLE), ("--material-file", path)):
        out = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 50, option, value)
        assert out.returncode == 2, out.stderr
        assert f"{option}: Yeoh (c1 = 10000 Pa, c2 = -3000 Pa, c3 = 10 Pa) is not a stable " \
               "material" in out.stderr and "(Drucker)" in out.stderr, out.stderr


def test_a_fit_to_an_unstable_law_warns(tmp_path):
    """Data made by the unstable law where it is still stable (up to 1.4):
    the fit finds it, and says it is not stable where a membrane goes."""
    from membrane.applications.fitting import nominal_stress
    from membrane.materials import parse_material
    stretch = np.linspace(1.05, 1.4, 15)
    stress = nominal_stress(parse_material(UNSTABLE), "uniaxial", stretch)
    path = tmp_path / "u.csv"
    pd.DataFrame({"stretch": stretch, "stress_pa": stress}).to_csv(path, index=False)
    out = run_cli("fit", "--law", "yeoh", "--uniaxial", path)
    assert out.returncode == 0, out.stderr
    assert "is not a stable material at stretches up to 3 (Drucker)" in out.stdout, out.stdout


# ---------------------------------------------------------------- design ranges
def test_a_wider_design_range_finds_the_default_ranges_answer():
    """The candidates are one log lattice at the default's density, so a range
    holding the default answer holds its candidates: the same best (the
    issue: 0.1-10000 mm found 16.68 mm where 10.85 mm is feasible)."""
    from membrane import GRAVITY
    from membrane.applications.design import design
    load = dict(force=0.2 * GRAVITY, stroke=0.015, p_max=15e3)
    default = design(**load).best
    wide = design(**load, radius_range=(0.002, 0.2), thickness_range=(0.0001, 0.01)).best
    assert default["radius_mm"] == pytest.approx(10.85, abs=0.01)
    assert (wide["radius_mm"], wide["thickness_mm"]) == pytest.approx(
        (default["radius_mm"], default["thickness_mm"]), rel=1e-9)


def test_a_range_too_wide_to_search_is_refused_with_the_widest_allowed():
    out = run_cli("design", "--mass-g", 200, "--stroke-mm", 15, "--p-max-kpa", 15,
                  "--radius-mm-range", "0.1,10000")
    assert out.returncode == 2, out.stderr
    assert "spans 5 decades: a bounded search spans at most 4 (from 0.1 mm: up to 1000 mm)" \
        in out.stderr and len(error_lines(out.stderr)) == 1


def test_no_design_json_has_no_nan():
    """A candidate refused on p_min alone, outside the grid, has no pressure:
    null in the nearest miss, not NaN (which is not JSON)."""
    import json

    from membrane.applications.design import _nearest_miss
    table = pd.DataFrame({"radius_mm": [6.3], "thickness_mm": [0.5], "pressure_kpa": [np.nan],
                          "p_min_kpa": [15.7], "max_stretch": [np.nan],
                          "reason": ["p_min above budget"]})
    miss = _nearest_miss(table, 15e3, 3.0)
    assert miss["pressure_kpa"] is None and miss["max_stretch"] is None
    json.dumps(miss, allow_nan=False)


def test_a_module_register_near_the_top_streams(tmp_path, heights):
    """output.register = 65530 was accepted by the profile check, then the
    simulated module's eight channels ran past register 65535 (a TypeError
    in pymodbus): the channels that fit are served."""
    raw = _profile(output__register=65530, input__register=65535)
    profile = _toml(tmp_path / "top.toml", raw)
    with regulator_sim("--protocol", "modbus", "--ideal", "--device-profile",
                       profile) as (port, _):
        out = run_cli("stream", "--protocol", "modbus", "--device-profile", profile, "--port",
                      port, "--force-n", 1, "--heights", heights)
    assert out.returncode == 0, out.stderr
    assert "streamed" in out.stdout and "Traceback" not in out.stderr


@pytest.mark.parametrize("effect, key, needle", [
    ("supply_noise", "sigma_pa", "effects.supply_noise.sigma_pa = 1e+300 Pa: at most 100000 Pa"),
    ("plate_friction", "mu", "effects.plate_friction.mu = 1e+300: at most 10 "),
    ("serial_latency", "mean_s", "effects.serial_latency.mean_s = 1e+300 s: at most 60 s"),
])
def test_a_huge_effect_value_is_named_itself(tmp_path, effect, key, needle):
    """It named a derived pressure (supply noise), or ran for minutes (friction)."""
    scene = tmp_path / "s.toml"
    scene.write_text(f'[run]\nname = "x"\n[targets]\nforce_n = [1.0]\n[effects.{effect}]\n'
                     f"{key} = 1e300\n")
    out = run_cli("replay", "--scene", scene, "--out", tmp_path / "out")
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr and len(error_lines(out.stderr)) == 1, out.stderr


@pytest.mark.parametrize("protocol, port", [("ascii", "socket://8.8.8.8:5020"),
                                            ("modbus", "socket://8.8.8.8:5020"),
                                            ("modbus", "tcp://8.8.8.8:5020")])
def test_an_address_that_cannot_be_bound_is_exit_2(protocol, port):
    """Issue 37, item 8: it was a RuntimeError (exit 3)."""
    out = run_cli("regulator-sim", "--protocol", protocol, "--port", port)
    assert out.returncode == 2, out.stderr
    assert port in out.stderr and "Traceback" not in out.stderr
