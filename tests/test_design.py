"""cli.py design and membrane.applications.design: the smallest membrane for a load, a
stroke and a pressure budget (issue 15), checked by direct solves."""
import json
import math

import pytest

from cli_helpers import run_cli, error_lines
from membrane import GRAVITY, Membrane
from membrane.applications.design import DEFAULT_MAX_STRETCH, confirm, design, largest_stretch

LOAD = 0.2 * GRAVITY  # 200 g
STROKE = 0.015
COARSE = dict(radii=16, thicknesses=12)


@pytest.fixture(scope="module")
def paper_question():
    return design(LOAD, STROKE, 15e3, **COARSE)


def test_the_best_design_holds_and_a_smaller_radius_does_not(paper_question):
    """At the design: a direct solve reaches the stroke within the budget and
    the stretch limit; at a radius 1 % smaller, the same sheet does not."""
    b = paper_question.best
    r, t = b["radius_mm"] * 1e-3, b["thickness_mm"] * 1e-3
    m = Membrane(r, t)
    eq = m.pressure_for(STROKE, LOAD)
    assert eq.pressure <= 15e3 and largest_stretch(eq) <= DEFAULT_MAX_STRETCH
    assert eq.pressure * 1e-3 == pytest.approx(b["pressure_kpa"], rel=1e-6)
    assert b["p_min_kpa"] == pytest.approx(LOAD / (math.pi * r * r) * 1e-3)
    assert confirm(0.99 * r, t, m.material, LOAD, STROKE, 15e3, DEFAULT_MAX_STRETCH)[3] != \
        "feasible"
    # every listed feasible design, too, is what a direct solve says
    for row in paper_question.feasible.sample(5, random_state=0).itertuples():
        eq = Membrane(row.radius_mm * 1e-3, row.thickness_mm * 1e-3).pressure_for(STROKE, LOAD)
        assert eq.pressure <= 15e3 and largest_stretch(eq) <= DEFAULT_MAX_STRETCH
    assert paper_question.evaluated == 16 * 12


def test_a_larger_budget_never_gives_a_larger_radius():
    radii = [design(LOAD, STROKE, p, **COARSE).best["radius_mm"] for p in (10e3, 15e3, 20e3)]
    assert radii[0] >= radii[1] >= radii[2]
    assert radii[0] > radii[2]


def test_the_stretch_limit_binds(paper_question):
    """Without the stretch limit the pressure budget alone allows a thinner,
    smaller sheet that stretches past 3; with it, the design is the one whose
    stretch sits at the limit."""
    free = design(LOAD, STROKE, 15e3, max_stretch=50.0, **COARSE).best
    limited = paper_question.best
    assert free["max_stretch"] > DEFAULT_MAX_STRETCH
    assert free["radius_mm"] < limited["radius_mm"]
    assert limited["max_stretch"] == pytest.approx(DEFAULT_MAX_STRETCH, abs=0.05)
    reasons = set(paper_question.table.reason)
    assert {"feasible", "pressure budget", "stretch limit", "p_min above budget"} <= reasons


def test_the_grid_agrees_with_direct_solves(paper_question):
    """The non-dimensional grid's estimate at feasible candidates against
    the direct solves that confirmed them: the interpolation's error."""
    t = paper_question.table
    feas = paper_question.feasible.merge(t, on=["radius_mm", "thickness_mm"],
                                         suffixes=("", "_grid"))
    assert len(feas) > 10
    err = (feas.pressure_kpa_grid / feas.pressure_kpa - 1).abs()
    assert err.max() < 0.02


def test_cli_json_and_plot(tmp_path):
    plot = tmp_path / "space.png"
    r = run_cli("design", "--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "15", "--json",
                "--radius-mm-range", "8,20", "--thickness-mm-range", "0.8,2", "--plot", plot)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"best", "feasible", "evaluated"}
    assert set(out["best"]) == {"radius_mm", "thickness_mm", "pressure_kpa", "p_min_kpa",
                                "max_stretch"}
    assert 8 <= out["best"]["radius_mm"] <= 20 and out["evaluated"] > 100
    assert all(f["pressure_kpa"] <= 15 for f in out["feasible"])
    assert plot.stat().st_size > 10_000


def test_no_design_is_exit_4_with_the_nearest_miss():
    """Its own status: 1 is a device fault's (docs/cli.md)."""
    r = run_cli("design", "--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "2",
                "--radius-mm-range", "5,10")
    assert r.returncode == 4
    assert "nearest miss" in r.stderr and "p_min" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("args, needle", [
    (["--mass-g", "0", "--stroke-mm", "15", "--p-max-kpa", "15"], "> 0"),
    (["--mass-g", "200", "--stroke-mm", "-1", "--p-max-kpa", "15"], "--stroke-mm"),
    (["--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "0"], "--p-max-kpa"),
    (["--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "15", "--radius-mm-range", "9,5"],
     "empty"),
    (["--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "15", "--material", "rubber:x=1"],
     "--material"),
    (["--mass-g", "200", "--force-n", "2", "--stroke-mm", "15", "--p-max-kpa", "15"], "not both"),
    (["--mass-g", "200", "--stroke-mm", "15", "--p-max-kpa", "15", "--max-stretch", "1"],
     "--max-stretch"),
])
def test_cli_bad_input(args, needle):
    r = run_cli("design", *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
    assert len(error_lines(r.stderr)) == 1


def test_largest_stretch_is_the_profiles_largest():
    """Equilibrium.largest_stretch (strains only, no tensions, no frame)
    against the full profile's l1 and l2 at the same points: the same
    numbers, and a flat sheet's 1."""
    m = Membrane(0.015, 0.002)
    for eq in (m.solve(8e3, 0.5), m.pressure_for(0.012, 1.0), m.solve(6e3, 0.0)):
        pr = eq.profile(161)
        assert eq.largest_stretch(161) == max(pr.l1.max(), pr.l2.max(), eq.stretch0)
        assert eq.largest_stretch(161) > 1.2
    assert m.solve(100.0, 5.0).largest_stretch() == 1.0  # below p_min: flat


def test_the_grids_interpolation_is_scipys_to_the_bit():
    """DesignGrid reads its nodes bilinearly in (log f, H) by scipy's RegularGridInterpolator's
    own operations (linear, NaN outside the grid and in a cell with a node beyond reach):
    against scipy itself at seeded random points inside, on nodes, outside both ways and in
    the cells by the reach's edge."""
    import numpy as np
    from scipy.interpolate import RegularGridInterpolator

    from membrane.applications.design import design_grid
    from membrane.materials import MooneyRivlin
    grid = design_grid(MooneyRivlin(), (0.05, 1.5), (0.02, 40.0))
    assert np.isnan(grid.P).any() and np.isfinite(grid.P).any()  # a reach's edge to cross
    rng = np.random.default_rng(7)
    logf = np.concatenate([rng.uniform(grid.logf[0] - 0.3, grid.logf[-1] + 0.3, 3000),
                           grid.logf, grid.logf[[0, -1]]])
    H = np.concatenate([rng.uniform(-0.05, grid.H[-1] + 0.05, 3000),
                        rng.choice(grid.H, grid.logf.size), grid.H[[0, -1]]])
    got = grid(H, np.exp(logf))
    for mine, nodes in zip(got, (grid.P, grid.L)):
        want = RegularGridInterpolator((grid.logf, grid.H), nodes, bounds_error=False,
                                       fill_value=np.nan)(np.column_stack([np.log(np.exp(logf)),
                                                                           H]))
        np.testing.assert_array_equal(mine, want)
        assert np.isnan(mine).sum() > 100 and np.isfinite(mine).sum() > 1000
