"""The pneumatic plant (issue 29): checked against closed forms and an
independent integration, for mass conservation and for monotone physics;
and the `step` command."""
import json
import math

import numpy as np
import pytest

from controller.plant.pneumatics import (P_ATM, R_AIR, RHO0, T0, MembraneVolume,
                                           PneumaticParameters, Pneumatics, RigidVolume)
from controller.plant.step_response import step_response
from cli_helpers import run_cli, error_lines

V_RIGID = 10e-6  # m^3
OPEN = 1e9  # Pa: a setpoint far above, the valve wide open


def _rigid(**changes):
    par = PneumaticParameters(dead_volume_ml=0.0, **changes)
    return Pneumatics(par, RigidVolume(V_RIGID)), par


@pytest.mark.nojit
def test_a_choked_filling_is_linear_in_time():
    """Supply 600 kPa gauge, b = 0.3: the flow is choked while P <= 0.3 x
    701 kPa = 210 kPa absolute, constant, C rho0 P_s, so P rises linearly,
    R T q / V per second (isothermal, rigid): within 0.5 % (RK4 integrates a
    constant exactly; the check is of the flow's choked branch and the
    balance)."""
    plant, par = _rigid(supply_kpa=600.0)
    ps = par.supply_kpa * 1e3 + P_ATM
    rate = R_AIR * T0 * (par.supply_conductance_dm3_s_bar * 1e-8) * RHO0 * ps / V_RIGID
    t_choked = (par.supply_critical_ratio * ps - P_ATM) / rate
    for t in np.linspace(0.1, 1.0, 5) * t_choked:
        plant.p = 0.0
        plant.advance(OPEN, t)
        assert plant.p == pytest.approx(rate * t, rel=5e-3)


@pytest.mark.nojit
def test_the_subsonic_tail_matches_scipy():
    """From where the flow unchokes to 99 % of the supply, against
    scipy's solve_ivp (RK45, rtol 1e-10) on the standard's ellipse written
    out here: within 0.5 %."""
    from scipy.integrate import solve_ivp
    plant, par = _rigid(supply_kpa=600.0)
    ps = par.supply_kpa * 1e3 + P_ATM
    c, b = par.supply_conductance_dm3_s_bar * 1e-8, par.supply_critical_ratio
    p_start = b * ps - P_ATM + 1.0  # just unchoked, gauge

    def rhs(t, y):
        r = (y[0] + P_ATM) / ps
        q = c * RHO0 * ps * math.sqrt(max(1.0 - ((r - b) / (1.0 - b)) ** 2, 0.0))
        return [R_AIR * T0 * q / V_RIGID]

    times = np.linspace(0.0, 0.02, 41)
    ref = solve_ivp(rhs, (0.0, times[-1]), [p_start], t_eval=times, rtol=1e-10, atol=1e-6)
    plant.p = p_start
    got = [p_start]
    for dt in np.diff(times):
        got.append(plant.advance(OPEN, dt))
    got, want = np.array(got), ref.y[0]
    tail = (want + P_ATM) / ps < 0.99  # before the laminar last per mille
    assert tail.sum() > 10
    assert got[tail] == pytest.approx(want[tail], rel=5e-3)


def test_mass_is_conserved_into_the_membrane():
    """A 5 -> 10 kPa step into the membrane held at 10 mm (its volume grows
    with the pressure): the air that flowed in minus out equals the change
    of P V / (R T), within 1e-6 relative (RK4 substeps at a twentieth of
    the local time constant)."""
    from membrane import Membrane
    volume = MembraneVolume(Membrane(), 12e3, height_m=0.010)
    plant = Pneumatics(PneumaticParameters(), volume)
    plant.p = 5e3
    before = plant.gas_mass()
    for _ in range(50):
        plant.advance(10e3, 2e-3)
    moved = plant.mass_in - plant.mass_out
    assert plant.p == pytest.approx(10e3, rel=1e-3)
    assert moved == pytest.approx(plant.gas_mass() - before, rel=1e-6)
    assert moved > 0 and plant.mass_out == 0.0  # filling only


def test_monotone_in_the_physics():
    """A larger dead volume or a smaller conductance rises slower; across
    free loads the rise follows the chamber's capacity (V + P dV/dp): at
    the same pressures a heavier plate sits lower, the chamber is smaller
    and stiffer, and the step is faster."""
    from membrane import Membrane
    m = Membrane()

    def rise(par, **plate):
        return step_response(m, par, 5e3, 10e3, **plate).summary()["pressure_rise_s"]
    base = PneumaticParameters()
    held = rise(base, height_m=0.010)
    assert rise(PneumaticParameters(dead_volume_ml=20.0), height_m=0.010) > held
    assert rise(PneumaticParameters(supply_conductance_dm3_s_bar=0.02), height_m=0.010) > held
    loads = (0.5, 1.0, 2.0)
    rises = [rise(base, force_n=f) for f in loads]
    capacity = []
    for f in loads:
        v = MembraneVolume(m, 12e3, force_n=f)
        vol, dv, _ = v(10e3)
        capacity.append(base.dead_volume_ml * 1e-6 + vol + (10e3 + P_ATM) * dv)
    assert np.argsort(rises).tolist() == np.argsort(capacity).tolist()
    assert rises[0] > rises[-1]


def test_small_steps_follow_the_reported_time_constant():
    """A 1 % step about 10 kPa at 10 mm: the first-order time constant fitted
    to its pressure (log of the remaining fraction, 5 % to 95 %) within 5 %
    of the reported one."""
    from membrane import Membrane
    r = step_response(Membrane(), PneumaticParameters(), 10e3, 10.1e3, height_m=0.010)
    frac = (r.pressure - r.pressure[0]) / (r.pressure[-1] - r.pressure[0])
    inside = (frac > 0.05) & (frac < 0.95)
    slope = np.polyfit(r.t[inside], np.log(1.0 - frac[inside]), 1)[0]
    assert -1.0 / slope == pytest.approx(r.time_constant_s, rel=0.05)


def test_step_command_json():
    """step --json's keys (contract), from force targets through the table;
    the force reaches its targets."""
    out = run_cli("step", "--from-force-n", 0.5, "--to-force-n", 2, "--height-mm", 10, "--json")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert {"pressure_rise_s", "pressure_settle_s", "force_rise_s", "force_settle_s",
            "air_mass_kg", "peak_flow_kg_s", "time_constant_s"} <= set(got)
    assert got["force_from_n"] == pytest.approx(0.5, rel=1e-3)
    assert got["force_to_n"] == pytest.approx(2.0, rel=1e-3)
    # every key that has a unit names it (issue 39): no bare ends
    assert not {"force_from", "force_to"} & set(got)
    assert 0 < got["pressure_rise_s"] < got["pressure_settle_s"]
    free = json.loads(run_cli("step", "--from-pressure-kpa", 2, "--to-pressure-kpa", 8, "--mass-g", 100,
                              "--json").stdout)
    assert {"height_rise_s", "height_settle_s"} <= set(free)


@pytest.mark.parametrize("args, needle", [
    (["--from-pressure-kpa", "5", "--to-pressure-kpa", "10"], "--height-mm"),
    (["--from-pressure-kpa", "5", "--height-mm", "10"],
     "give --from-pressure-kpa and --to-pressure-kpa"),
    (["--from-force-n", "1", "--to-force-n", "2", "--mass-g", "100"], "force targets need the plate held"),
    (["--from-pressure-kpa", "5", "--to-pressure-kpa", "5", "--height-mm", "10"], "is no step"),
    (["--from-pressure-kpa", "5", "--to-pressure-kpa", "10", "--height-mm", "10", "--dead-volume-ml", "-1"],
     "--dead-volume-ml"),
])
def test_bad_steps_exit_2(args, needle):
    out = run_cli("step", *args)
    assert out.returncode == 2 and needle in out.stderr, out.stderr


SHORT = """[run]
name = "pneu"
trials = 1
settle_s = 1
[trajectory]
h_start_mm = 5
h_turn_mm = 15
trial_s = 10
[targets]
force_n = [1.0]
[effects.{effect}]
{line}
"""


def test_the_replay_effect_takes_the_place_of_the_lag(tmp_path):
    """[effects.pneumatics] in a replay. The log pairs each command with the
    output just before it, so the output is compared with the command
    before: filling, it has reached it to within a quarter of a tick's
    change on 95 % of the ticks (the plant's time constant is milliseconds
    on the paper's sheet); exhausting, it trails further, the exhaust to the
    atmosphere from 5-10 kPa being subsonic at a pressure ratio near 0.95;
    both inside half the assumed 0.3 s lag's trail. The scene refuses both
    effects together, and a pneumatic figure out of its range."""
    import numpy as np

    from controller.errors import SceneError
    from controller.replay import parse_scene, run_replay
    from membrane_actuator.data_paths import default_table_path
    lagged = SHORT.format(effect="lag", line="time_constant_s = 0.3")
    pneumatic = SHORT.format(effect="pneumatics", line="dead_volume_ml = 5.0")
    trail = {}
    for name, text in (("lag", lagged), ("pneumatics", pneumatic)):
        frame, _ = run_replay(parse_scene(text), log=lambda line: None,
                              table=default_table_path(), progress=False)
        command = frame.pressure_setpoint_pa.to_numpy()
        gap = np.abs(frame.pressure_pa.to_numpy()[1:] - command[:-1])
        rising = np.diff(command) > 0
        trail[name] = (float(np.percentile(gap[rising], 95)),
                       float(np.percentile(gap[~rising], 95)))
        step = float(np.abs(np.diff(command)).max())
    fill, exhaust = trail["pneumatics"]
    assert fill <= 0.25 * step, (trail, step)
    assert exhaust > fill and exhaust < 0.5 * min(trail["lag"]), trail
    with pytest.raises(SceneError, match="takes the place of effects.lag"):
        parse_scene(pneumatic + "[effects.lag]\ntime_constant_s = 0.3\n")
    with pytest.raises(SceneError, match="effects.pneumatics: supply_critical_ratio"):
        parse_scene(pneumatic.replace("dead_volume_ml = 5.0", "supply_critical_ratio = 1.0"))


def test_design_with_a_rise_time():
    """design --rise-ms: a generous limit takes the smallest feasible design
    and reports its rise, the same as a step simulation of that membrane
    gives; a limit no candidate meets exits 4 naming the fastest one's rise
    (a narrow range: four candidates, each a step simulation)."""
    from controller.plant.step_response import force_rise_s
    from membrane import Membrane
    base = ["design", "--mass-g", 100, "--stroke-mm", 10, "--p-max-kpa", 15,
            "--radius-mm-range", "15,15.8", "--thickness-mm-range", "1.95,2.05"]
    out = run_cli(*base, "--rise-ms", 1000, "--json")
    assert out.returncode == 0, out.stderr
    best = json.loads(out.stdout)["best"]
    assert best["rise_ms"] < 1000 and best["radius_mm"] == pytest.approx(15.0)
    m = Membrane(best["radius_mm"] * 1e-3, best["thickness_mm"] * 1e-3)
    # consistency, not independence: design's figure is the step simulation's
    # of its own membrane (the command's process and this one reach the states
    # by other warm starts, 1e-5 apart in pressure: within a part in 1000)
    direct = force_rise_s(m, PneumaticParameters(), 0.010, 0.1 * 9.80665)
    assert best["rise_ms"] == pytest.approx(direct * 1e3, rel=1e-3)
    # and a bound from first principles: the air between the pressures of 10 %
    # and 90 % of the force (the gas law on the model's volumes and the 5 ml of
    # tubing) cannot pass faster than the valve's choked flow from the supply
    h, force, rt = 0.010, 0.1 * 9.80665, 287.058 * 293.15
    mass = []
    for fraction in (0.1, 0.9):
        p = m.pressure_for(h, fraction * force).pressure
        mass.append((p + 101325.0) * (m.force_for(h, p).volume + 5e-6) / rt)
    choked = 0.05e-3 / 1e5 * 1.185 * (200e3 + 101325.0)  # kg/s, the assumed defaults
    assert best["rise_ms"] * 1e-3 >= (mass[1] - mass[0]) / choked
    miss = run_cli(*base, "--rise-ms", 0.01)
    assert miss.returncode == 4 and "ms to rise (rise time)" in miss.stderr, miss.stderr


def _imc_gains_from_first_principles(h, force, dead_ml, period):
    """The closed loop's gains at (h, F) written out here (issue 36, item 7):
    dp/dF from the model's own inverse solves; the chamber's time constant
    from its capacity (dead volume, the sheet's volume and n P dV/dp, by
    central differences of Membrane.force_for's volume) over n R T times the
    valve's gain (ISO 6358's subsonic flow from the 2 bar supply over the
    2 kPa proportional band); then the IMC rule with the tick as dead time."""
    from membrane import Membrane
    m = Membrane()
    p = m.pressure_for(h, force).pressure
    dp_df = (m.pressure_for(h, 1.01 * force).pressure
             - m.pressure_for(h, 0.99 * force).pressure) / (0.02 * force)
    dp = 1.0
    dv_dp = (m.force_for(h, p + dp).volume - m.force_for(h, p - dp).volume) / (2 * dp)
    absolute = p + 101325.0
    capacity = dead_ml * 1e-6 + m.force_for(h, p).volume + absolute * dv_dp
    upstream, b, conductance = 200e3 + 101325.0, 0.3, 0.05e-3 / 1e5  # the defaults, assumed
    r = absolute / upstream
    flow = conductance * 1.185 * upstream * math.sqrt(1 - ((r - b) / (1 - b)) ** 2)
    tau = capacity / (287.058 * 293.15 * flow / 2e3)
    kp = dp_df * tau / (tau + period)
    return kp, kp / tau, tau


def test_closed_loop_gains_come_from_the_plants_time_constant(tmp_path):
    """With effects.pneumatics and a closed loop, the default gains are the
    IMC rule's with the plant's linear time constant at the operating point
    (the trajectory's middle height, the target's pressure there) in place
    of the lag: against the gains written out from first principles here.
    A 400 ml dead volume makes the chamber slower than the 50 ms tick, so
    the gains depend on its time constant (below the tick they would not).
    Within 0.1 %: the table's slope is a finite difference of its
    interpolant and the volume map a spline, each within about 1e-4 of the
    model's own. And step --plot draws its traces."""
    from controller.replay import parse_scene, run_replay
    from membrane_actuator.data_paths import default_table_path
    text = SHORT.format(effect="pneumatics", line="dead_volume_ml = 400.0") + \
        '[control]\nmode = "closed-loop"\n'
    _, summary = run_replay(parse_scene(text), log=lambda line: None,
                            table=default_table_path(), progress=False)
    control = summary["targets"][0]["control"]
    kp, ki, tau = _imc_gains_from_first_principles(0.010, 1.0, 400.0, 1.0 / 20.0)
    assert tau > 1.0 / 20.0
    assert control["kp_pa_per_n"] == pytest.approx(kp, rel=1e-3)
    assert control["ki_pa_per_n_s"] == pytest.approx(ki, rel=1e-3)
    png = tmp_path / "step.png"
    out = run_cli("step", "--from-pressure-kpa", 5, "--to-pressure-kpa", 10, "--height-mm", 10, "--plot", png)
    assert out.returncode == 0 and png.stat().st_size > 10_000, out.stderr


# ---------------------------------------------------------------- issue 37
def test_a_down_step_is_a_fall_measured_against_its_target():
    """10 -> 5 kPa, the plate held at 10 mm: reported as a fall, its settling
    against 5 kPa (where the run stopped was 0.1 % of the step short of it),
    and its time constant the exhaust side's (72 ms), not the supply's (9
    ms): both given, the exhaust's written out here from first principles."""
    from membrane import Membrane
    result = step_response(Membrane(), PneumaticParameters(), 10e3, 5e3, height_m=0.010)
    out = result.summary()
    assert out["direction"] == "fall" and out["pressure_fall_s"] > 0
    # settling by the trace, against the target: the last sample more than 2 %
    # of the step from 5 kPa, and the next one's time
    outside = np.abs(result.pressure - 5e3) > 0.02 * 5e3
    assert out["pressure_settle_s"] == pytest.approx(result.t[np.nonzero(outside)[0][-1] + 1])
    m = Membrane()
    p = 5e3
    dp = 1.0
    dv_dp = (m.force_for(0.010, p + dp).volume - m.force_for(0.010, p - dp).volume) / (2 * dp)
    capacity = 5e-6 + m.force_for(0.010, p).volume + (p + P_ATM) * dv_dp
    r, b = P_ATM / (p + P_ATM), 0.3
    flow = 0.05e-3 / 1e5 * RHO0 * (p + P_ATM) * math.sqrt(1 - ((r - b) / (1 - b)) ** 2)
    tau = capacity / (R_AIR * T0 * flow / 2e3)
    assert out["time_constant_s"] == pytest.approx(tau, rel=2e-3)
    assert out["time_constant_exhaust_s"] == out["time_constant_s"] > 5 * out[
        "time_constant_fill_s"]


def test_a_step_to_0_gauge_settles_at_0_and_has_no_time_constant():
    from membrane import Membrane
    result = step_response(Membrane(), PneumaticParameters(), 10e3, 0.0, height_m=0.010)
    out = result.summary()
    outside = np.abs(result.pressure) > 0.02 * 10e3
    assert out["pressure_settle_s"] == pytest.approx(result.t[np.nonzero(outside)[0][-1] + 1])
    assert out["time_constant_s"] is None and out["time_constant_exhaust_s"] is None


@pytest.mark.parametrize("args, lines, needle", [
    (["--from-pressure-kpa", 2, "--to-pressure-kpa", 8, "--height-mm", 10], "supply_kpa = 5",
     "supply_kpa = 5: at or below the step's target 8 kPa"),
    (["--from-pressure-kpa", 0, "--to-pressure-kpa", 5, "--mass-g", 100, "--dead-volume-ml", 0], "",
     "the chamber holds no air to move at 0 kPa"),
    (["--from-pressure-kpa", 0.5, "--to-pressure-kpa", 5, "--mass-g", 100, "--dead-volume-ml", 0], "",
     "the chamber holds no air to move at 0.5 kPa"),
    (["--from-pressure-kpa", 5, "--to-pressure-kpa", 10, "--height-mm", 10], "proportional_band_kpa = 0.01",
     "proportional_band_kpa = 0.01: 0.05 to 100"),
    (["--from-pressure-kpa", 5, "--to-pressure-kpa", 10, "--height-mm", 10], "supply_conductance_dm3_s_bar = 1e-6",
     "supply_conductance_dm3_s_bar = 1e-06: 0.001 to 10"),
    (["--from-pressure-kpa", 5, "--to-pressure-kpa", 10, "--height-mm", 10], "supply_kpa = 1e12",
     "supply_kpa = 1000000000000.0: 1 to 1000"),
    (["--from-pressure-kpa", 5, "--to-pressure-kpa", 10, "--height-mm", 10], "temperature_k = 1e9",
     "temperature_k = 1000000000.0: 200 to 400"),
])
def test_step_is_right_or_refuses(tmp_path, args, lines, needle):
    """Issue 37, items 8 and 9: a supply below the target and a chamber with
    nothing to fill were ZeroDivisionErrors (exit 3); a 0.01 kPa band
    reported half the air and a 1e-6 conductance ran for minutes; a
    --pneumatics file took values a scene refuses. Each is exit 2 naming it."""
    path = tmp_path / "p.toml"
    path.write_text("[pneumatics]\n" + lines + "\n")
    out = run_cli("step", *args, "--pneumatics", path)
    assert out.returncode == 2, out.stdout + out.stderr
    assert needle in out.stderr and len(error_lines(out.stderr)) == 1, out.stderr
