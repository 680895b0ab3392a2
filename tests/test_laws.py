"""Gent, Yeoh and Ogden against checks independent of their kernels.

- the thin-sphere closed form, derived by hand per law from W (not from the
  kernel's tension formula): p = 2 T(l, l) / (l R), T = (h / l) dW/dl1;
- Ogden with mu = (2 C1, -2 C2), alpha = (2, -2) is Mooney-Rivlin exactly,
  so its solves must agree with the Mooney-Rivlin kernel's to the solver
  tolerance in all three modes (a different kernel, the same energy);
- Yeoh (c1, 0, 0) is neo-Hookean exactly; Gent tends to neo-Hookean as
  jm -> infinity, with a gap O(X / jm) (X = I1 - 3);
- the energy-minimisation oracle (membrane/verification/energy_oracle.py) with each law's
  plain-Python energy.
"""
import math

import numpy as np
import pandas as pd
import pytest

from membrane import Gent, Membrane, NeoHookean, NoEquilibriumError, Ogden, \
    UnreachableError, Yeoh
from membrane.kernels.materials import tensions
from membrane.verification import energy_oracle as oracle

H, R = 0.002, 0.02  # a thin sphere: thickness and reference radius, m


def _x(l):
    return 2 * l * l + l ** -4 - 3.0


SPHERES = [  # (material, hand-derived p(l) of the thin sphere)
    (Gent(16e3, 40.0), lambda l: 2 * H * 16e3 / R * (1 / l - l ** -7) * 40.0 / (40.0 - _x(l))),
    (Gent(30e3, 5.0), lambda l: 2 * H * 30e3 / R * (1 / l - l ** -7) * 5.0 / (5.0 - _x(l))),
    (Yeoh(4e3, -100.0, 10.0),
     lambda l: 4 * H * 4e3 / R * (1 / l - l ** -7) * (1 - 2 * 0.025 * _x(l) + 3 * 0.0025 * _x(l) ** 2)),
    (Ogden((12e3,), (3.0,)), lambda l: 2 * H / R * 12e3 * (1.0 - l ** -9)),
    (Ogden((10e3, 50.0, -100.0), (1.5, 5.0, -2.0)),
     lambda l: 2 * H / R * sum(m * (l ** (a - 3) - l ** (-2 * a - 3))
                               for m, a in ((10e3, 1.5), (50.0, 5.0), (-100.0, -2.0)))),
]


@pytest.mark.nojit
@pytest.mark.parametrize("material, closed", SPHERES, ids=[m.spec() for m, _ in SPHERES])
@pytest.mark.parametrize("l", [1.02, 1.3, 1.9])
def test_thin_sphere_closed_form(material, closed, l):
    """The kernel's tension T(l, l) (scaled by 2 h modulus) in p = 2 T / (l R)."""
    t1, _, _, t2 = tensions(material.parameters(), l - 1.0, l - 1.0)
    p = 2.0 * t1 * 2.0 * H * material.modulus / (l * R)
    assert p == pytest.approx(closed(l), rel=1e-12)
    assert t2 == pytest.approx(t1, rel=1e-14)  # equibiaxial: both tensions equal


@pytest.mark.nojit
def test_small_strain_modulus_is_the_scale():
    """Every law's tension starts as the neo-Hookean one of its modulus: the
    non-dimensional scale is the small-strain modulus."""
    e = 1e-7
    ref = tensions(NeoHookean(1.0).parameters(), e, e)[0]
    for m in (Gent(16e3, 40.0), Yeoh(4e3, -100.0, 10.0), Ogden((12e3,), (3.0,)),
              Ogden((10e3, 50.0, -100.0), (1.5, 5.0, -2.0))):
        assert tensions(m.parameters(), e, e)[0] == pytest.approx(ref, rel=1e-5), m


@pytest.mark.nojit
@pytest.mark.parametrize("alpha", [2.0, -2.0, 0.7, 6.0])
def test_ogden_tension_continuous_where_its_formula_switches(alpha):
    """The Ogden kernel forms l^2a l^a - 1 by expm1 below |exponent| 0.5 and
    from exponentials above: across the switch the tension moves only by
    its slope times the step, to a few ulps (not a jump of the expm1's
    lost digits)."""
    from membrane.kernels.materials import OGDEN_EXPM1_BELOW
    mat = Ogden((math.copysign(10e3, alpha),), (alpha,)).parameters()  # mu alpha > 0
    l_switch = math.exp(OGDEN_EXPM1_BELOW / (3.0 * abs(alpha)))  # equibiaxial: exponent 3 a ln l
    lo, hi = l_switch * (1 - 1e-13), l_switch * (1 + 1e-13)
    t_lo, d1, d2, _ = tensions(mat, lo - 1.0, lo - 1.0)
    t_hi = tensions(mat, hi - 1.0, hi - 1.0)[0]
    jump = t_hi - t_lo - (d1 + d2) * (hi - lo)  # both stretches move
    assert abs(jump) < 1e-14 * abs(t_lo), (alpha, jump, t_lo)


OGDEN_MR = Ogden((2 * 8045.0, -2 * 5015.0), (2.0, -2.0))


@pytest.mark.parametrize("p, F", [(4e3, 0.0), (8e3, 0.981), (12e3, 1.962), (15e3, 3.0)])
def test_ogden_reproduces_mooney_rivlin_in_every_mode(ecoflex, p, F):
    """Two kernels, one energy: heights, pressures and forces agree to 1e3
    times the solver tolerance (each side's own error is about 1e-9)."""
    og = Membrane(material=OGDEN_MR)
    tol = 1e3 * og.rtol
    a, b = ecoflex.solve(p, F), og.solve(p, F)
    assert b.height == pytest.approx(a.height, rel=tol)
    assert b.stretch0 == pytest.approx(a.stretch0, rel=tol)
    assert og.pressure_for(a.height, F).pressure == pytest.approx(p, rel=tol)
    if F > 0:
        assert og.force_for(a.height, p).force == pytest.approx(F, rel=tol)


def test_yeoh_and_gent_approach_neo_hookean():
    """Yeoh (c1, 0, 0) is neo-Hookean to the solver tolerance; Gent's gap to
    neo-Hookean (mu = 2 c1) shrinks like 1/jm."""
    nh = Membrane(material=NeoHookean(8045.0))
    ref = nh.solve(3e3, 0.5)
    yeoh = Membrane(material=Yeoh(8045.0)).solve(3e3, 0.5)
    assert yeoh.height == pytest.approx(ref.height, rel=1e3 * nh.rtol)
    gaps = []
    for jm in (1e2, 1e3, 1e4):
        eq = Membrane(material=Gent(2 * 8045.0, jm)).solve(3e3, 0.5)
        gaps.append(abs(eq.height / ref.height - 1.0))
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[0] / gaps[1] == pytest.approx(10.0, rel=0.2)
    assert gaps[1] / gaps[2] == pytest.approx(10.0, rel=0.2)


ORACLE_CASES = [  # (material, p Pa, F N, initial plate height / r0)
    (Gent(16e3, 40.0), 5e3, 0.981, 0.5),
    (Gent(16e3, 5.0), 8e3, 0.0, 0.8),
    (Yeoh(8e3, 400.0, 20.0), 8e3, 0.981, 0.5),
    (Ogden((12e3,), (3.0,)), 5e3, 0.981, 0.5),
]


@pytest.mark.parametrize("material, p, F, h_guess", ORACLE_CASES,
                         ids=[c[0].spec() for c in ORACLE_CASES])
def test_energy_oracle_agrees_for_each_law(material, p, F, h_guess):
    """Same bounds as tests/test_oracle.py: O(dx^2) in h0 at 200 elements,
    the 200-element minimum started from the 100-element one (a stiffening
    law's flat energy valley stops a cold start early: Gent jm = 5 at 8 kPa
    stopped at 6e-4 cold, 6e-5 refined, 6e-5 again at 400 elements)."""
    m = Membrane(material=material)
    eq = m.solve(p, F)
    P, f = p / m.pressure_scale, F / m.force_scale
    h0, xg, result = oracle.minimise_refined(P, f, material, levels=(100, 200),
                                             h_guess=h_guess, graded=False)[-1]
    assert result.success, result.message
    assert abs(h0 / (eq.height / m.radius) - 1.0) < 1e-4
    if F > 0:
        assert abs(xg - eq.contact_radius / m.radius) < 1.0 / 200


# --------------------------------------------------------------- locking
def test_gent_locking_is_refused_never_nan():
    """A height that needs the sheet past I1 - 3 = jm has no Gent state: a
    message naming the locking, in every mode; below it, solves are finite."""
    gent = Gent(16e3, 5.0)
    m = Membrane(material=gent)
    lock = gent.limit_stretch
    assert 2 * lock ** 2 + lock ** -4 - 3 == pytest.approx(5.0 * (1 - 1e-3), rel=1e-12)
    eq = m.solve(60e3, 0.0)  # very high pressure: close to, not past, the locking
    assert eq.stretch0 < lock and math.isfinite(eq.height)
    with pytest.raises((UnreachableError, NoEquilibriumError), match="locking"):
        m.pressure_for(0.03, 0.0)  # 30 mm needs l0 above the locking stretch 1.99
    with pytest.raises(NoEquilibriumError, match="locking"):
        m.solve(1e9, 0.0)


def test_stretch_peaks_where_the_locking_is_checked():
    """The refusal checks the contact disc or pole (equibiaxial); the stretch
    invariant I1 - 3 along the profile must not exceed its value there."""
    m = Membrane(material=Gent(16e3, 5.0))
    for p, F in ((25e3, 0.0), (25e3, 1.0), (9e3, 3.0)):
        eq = m.solve(p, F)
        prof = eq.profile(401)
        x = prof.l1 ** 2 + prof.l2 ** 2 + (prof.l1 * prof.l2) ** -2 - 3.0
        assert x.max() <= _x(eq.stretch0) * (1 + 1e-6), (p, F)


# --------------------------------------------------------------- limit points
def test_limit_point_decided_per_material():
    """The scanning solve is chosen from the law's own free-inflation path:
    a clamped Gent disc with jm = 200 turns, jm = 5 and jm = 40 do not
    (monotone paths were checked sample by sample)."""
    assert Membrane(material=Gent(16e3, 200.0)).has_limit_point
    assert not Membrane(material=Gent(16e3, 5.0)).has_limit_point
    assert not Membrane(material=Gent(16e3, 40.0)).has_limit_point
    assert Membrane(material=NeoHookean()).has_limit_point
    assert not Membrane().has_limit_point


def test_snap_through_branches_are_named():
    """Gent jm = 200 under 3 N: three equilibria between the turning points
    (the smallest-stretch one is returned and the larger stable one named);
    above the first maximum the state lies on the stiffened branch."""
    m = Membrane(material=Gent(16e3, 200.0))
    low = m.solve(6e3, 3.0)
    assert "3 equilibria" in low.branch and "snap-through" in low.branch
    assert low.stretch0 < 1.5
    free = m.solve(9e3, 0.0)
    assert "stiffened" in free.branch
    assert free.stretch0 > 5.0
    # both are equilibria: the inverse mode returns the same pressure
    assert m.pressure_for(low.height, 3.0).pressure == pytest.approx(6e3, rel=1e-6)


# --------------------------------------------------------------- heavy loads
YEOH_ECOFLEX = Yeoh(13871.8, -1132.6, 125.8)  # Yeoh fitted to the paper's Ecoflex 00-50


@pytest.mark.parametrize("material", [Gent(16e3, 40.0), YEOH_ECOFLEX], ids=["gent", "yeoh"])
@pytest.mark.parametrize("F", [1.0, 2.5])
def test_heavy_loads_return_the_lowest_crossing(material, F):
    """These laws' paths turn at loads of about 1 N (Mooney-Rivlin's from
    11 N). Reference: the path scanned by height with pressure_for (unique
    at each height). At pressures spread over the path's range, load
    control must land between the two heights that bracket the path's
    first crossing of that pressure: the stable, smallest-stretch state,
    whichever solve (the fast search clear of the windows, the path
    otherwise) the membrane picked."""
    m = Membrane(material=material)
    heights = np.geomspace(2e-4, 0.045, 90)
    pressures = np.array([m.pressure_for(h, F).pressure for h in heights])
    assert (np.diff(pressures) < 0).any(), "not a heavy load for this law: pick another"
    falls = np.flatnonzero(np.diff(pressures) < 0)
    valley = pressures[falls[0]:].min()
    peak = pressures[:falls[0] + 1].max()
    rng = np.random.default_rng(13)
    # over the whole path, and densely in and around the three-equilibria
    # window (where a wrong branch would hide)
    levels = np.concatenate((rng.uniform(pressures[0], 0.98 * pressures.max(), 15),
                             rng.uniform(0.9 * valley, 1.1 * peak, 25)))
    for p in levels:
        eq = m.solve(p, F)
        # an equilibrium, and no grid height below it reaches its pressure
        # (a crossing the grid itself straddles near the window's ends
        # cannot be told apart: the grid is the reference's resolution)
        assert m.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=1e-7)
        below = heights < eq.height * (1 - 1e-9)
        assert not (pressures[below] >= p).any(), (p, eq.height, eq.branch)
        # the count branch states, where the grid tells it apart (2 % clear
        # of the grid's top and valley, which it samples only to its spacing)
        if 1.02 * valley < p < 0.98 * peak:
            assert "of 3 equilibria" in eq.branch, (p, eq.branch)
        elif p < 0.98 * valley or p > 1.02 * peak:
            assert eq.branch == "unique", (p, eq.branch)


# --------------------------------------------------------------- end to end
def test_gent_table_controller_and_replay_end_to_end(tmp_path):
    """A Gent membrane (an Ecoflex 00-30-like jm = 40) through the whole
    chain from the command line: a table of its own, the table's pressure
    checked against direct solves, and a replay of Experiment 2 with the
    scene naming the material and the table (ideal scene: the force error is
    the interpolation error only)."""
    from cli_helpers import run_cli
    from controller.control.interpolant import ForceController
    from controller.replay.run import run_replay
    from controller.replay.scene import parse_scene
    from membrane import load_table
    spec = "gent:mu=16000,jm=40"
    table = tmp_path / "gent.parquet"
    r = run_cli("table", "--material", spec, "--h-count", "81", "--f-count", "41",
                "--f-max-n", "2.5", "--out", table, timeout=900)
    assert r.returncode == 0, r.stderr
    m = Membrane(material=Gent(16e3, 40.0))
    fc = ForceController(load_table(table, membrane=m))
    for h, F in ((0.006, 1.0), (0.012, 2.0), (0.009, 1.5)):
        # against the inverse solve (unique at a height; under these loads a
        # pressure can hold three states, so load control may pick another)
        p = fc.pressure(h, F)
        assert p == pytest.approx(m.pressure_for(h, F).pressure, rel=1e-3)
        assert m.force_for(h, p).force == pytest.approx(F, rel=1e-2)  # interpolation error
    scene = parse_scene(f"""
[run]
name = "gent"
rate_hz = 10
trials = 1
settle_s = 2
[trajectory]
trial_s = 20
[targets]
force_n = [1.0, 2.0]
[membrane]
material = "{spec}"
table = "{table}"
""")
    frame, summary = run_replay(scene, log=lambda msg: None)
    assert len(summary["targets"]) == 2
    for target in summary["targets"]:
        assert target["max_rel_error"] < 0.01, target
    assert np.isfinite(frame.select_dtypes("number").to_numpy()).all()
    # the wrong table for the membrane is refused, not used
    with pytest.raises(Exception, match="(?i)table"):
        load_table(table, membrane=Membrane())


def test_nondimensional_table_serves_every_gent_sheet_with_its_jm(tmp_path):
    """A non-dimensional Gent table records jm and rescales by mu/2: made for
    mu = 16 kPa on the 15 mm, 2 mm sheet, it gives another sheet's pressures
    (mu = 30 kPa, r0 = 20 mm, h = 1 mm) as that sheet's own solves do; a
    sheet with another jm is refused."""
    from cli_helpers import run_cli
    from membrane import TableError, load_table
    out = tmp_path / "nd.parquet"
    r = run_cli("table", "--nondim", "--material", "gent:mu=16000,jm=40", "--h-count", "11",
                "--f-count", "5", "--out", out)
    assert r.returncode == 0, r.stderr
    other = Membrane(radius=0.02, thickness=0.001, material=Gent(30e3, 40.0))
    table = load_table(out, membrane=other)
    frame = table.frame[table.frame["status"] == "ok"]
    for _, row in frame.sample(5, random_state=3).iterrows():
        direct = other.pressure_for(row["height_m"], row["force_n"]).pressure
        assert row["pressure_pa"] == pytest.approx(direct, rel=1e-7)
    with pytest.raises(TableError, match="jm|Jm"):
        load_table(out, membrane=Membrane(material=Gent(16e3, 41.0)))


@pytest.mark.nojit
@pytest.mark.parametrize("make, words", [
    (lambda: Gent(0.0, 40.0), "mu = 0"), (lambda: Gent(16e3, 0.0), "jm = 0"),
    (lambda: Gent(-1.0, 40.0), "mu = -1"), (lambda: Yeoh(-5.0), "c1 = -5"),
    (lambda: Yeoh(5e3, 0.0, -1.0), "c3 = -1"),
    (lambda: Ogden((1e3,), (-2.0,)), "mu alpha > 0"),
    (lambda: Ogden((1e3, 1e3, 1e3, 1e3), (1.0, 2.0, 3.0, 4.0)), "one to three"),
    (lambda: Ogden((1e3, 2e3), (2.0,)), "as many mu as alpha"),
])
def test_bad_parameters_name_the_value(make, words):
    from membrane import InvalidInputError
    with pytest.raises(InvalidInputError, match=words):
        make()


def test_forward_table_past_the_turning_load_keeps_the_stable_branch(tmp_path):
    """A forward table's columns continue from p_min upward; under loads past
    this Yeoh's turning load (about 0.6 N) every node must still be the state
    load control returns (the stable, smallest-stretch one)."""
    from cli_helpers import run_cli
    out = tmp_path / "f.parquet"
    r = run_cli("table", "--kind", "forward", "--material", "yeoh:c1=13871.8,c2=-1132.6,c3=125.8",
                "--p-max-kpa", "12", "--p-count", "49", "--f-count", "6", "--f-max-n", "2.5",
                "--out", out)
    assert r.returncode == 0, r.stderr
    frame = pd.read_parquet(out)
    ok = frame[frame["status"] == "ok"]
    assert len(ok) > 200
    m = Membrane(material=YEOH_ECOFLEX)
    for _, row in ok.iterrows():
        eq = m.solve(row["pressure_pa"], row["force_n"])
        assert eq.height == pytest.approx(row["height_m"], rel=1e-6, abs=1e-9), dict(row)


@pytest.mark.parametrize("surface", [False, True])
def test_march_inside_windows_agrees_with_the_path_solve(surface):
    """Load control on random heavy states in and around a Yeoh fit's
    windows against the path solve called directly, as `python -m
    membrane.verification.window_check` does: every disagreement must be one
    where the height scan shows load control returned the smallest-stretch
    state, and most states take a short search. With the material's
    cold-start surface, Newton from its start below the hump's top replaces
    the march where it can. (Both are this package's kernels: a consistency
    of two of its routes. The answer against an independent route, scipy's,
    is tests/test_independent.py's window test.)"""
    from membrane.verification.window_check import check
    compared, its, disagree = check(YEOH_ECOFLEX, 60, np.random.default_rng(5), surface)
    assert compared >= 30
    assert all(row[-1] == "solve right" for row in disagree), disagree
    assert np.median(its) < 20  # the march, not the path (about 400)
