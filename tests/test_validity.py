"""Where membrane theory fails on a thick sheet: the warnings and the map they rest on.

The threshold (membrane.validity.RING_SCALE) is read off the solid FE map,
docs/validity_map.csv (python -m membrane_actuator.studies.validity_map). These tests check
the committed map against the code: that the map's membrane states are
today's, that the threshold covers every case the map finds unreliable,
and that the warning fires exactly where the threshold says; and the
threshold on cases the map does not hold, solved afresh by the solid model.
"""
import json
import os

import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from membrane import GRAVITY, PAPER_GRAVITY, Membrane
from membrane.tables import generate, read_metadata, write_table
from membrane.validity import RELIABLE_ERROR, RING_SCALE, ring_limit, warnings_for

MAP = os.path.join(ROOT, "docs", "validity_map.csv")


@pytest.fixture(scope="module")
def fe_map():
    return pd.read_csv(MAP)


def test_the_narrow_ring_warns_and_the_paper_case_does_not():
    """4 kPa, 200 g on the paper's sheet: the free ring is ~1.4 thicknesses
    wide, where the solid model's h0 is 0.47 mm against the membrane's 1.52
    mm (issue 13). 8 kPa, 100 g: the two agree to 0.4 %, no warning."""
    m = Membrane()
    narrow = m.solve(4e3, 0.2 * GRAVITY)
    assert len(narrow.warnings) == 1 and "free ring" in narrow.warnings[0]
    assert (m.radius - narrow.contact_radius_deformed) < ring_limit(m.radius, m.thickness)
    assert m.solve(8e3, 0.1 * GRAVITY).warnings == []
    assert m.solve(12e3, 0.2 * GRAVITY).warnings == []
    # the flat state and the free bubble: nothing of the sort to warn about
    # below p_min, not lifted: no thick sheet, only the lift-off note (issue 39)
    [rests] = m.solve(500.0, 0.2 * GRAVITY, warn=False).warnings
    assert "below the" in rests and "that lifts a load" in rests
    assert m.solve(3e3, 0.0).warnings == []


def test_solve_json_carries_the_warnings():
    narrow = json.loads(run_cli("solve", "--pressure-kpa", "4", "--mass-g", "200",
                                "--json").stdout)
    assert len(narrow["warnings"]) == 1
    assert json.loads(run_cli("solve", "--pressure-kpa", "8", "--mass-g", "100",
                              "--json").stdout)["warnings"] == []
    text = run_cli("solve", "--pressure-kpa", "4", "--mass-g", "200").stdout
    assert "warning" in text and "sqrt(h r0)" in text


def test_the_threshold_covers_every_unreliable_mapped_case(fe_map):
    """Every mapped case off by more than RELIABLE_ERROR has a ring below
    RING_SCALE sqrt(h r0); and the threshold is not so wide that it warns on
    most reliable cases. (The threshold was read off this map, so this is a
    check that the constant still matches its source; cases the map does
    not hold are the next test's.)"""
    from membrane_actuator.studies.validity_map import measured_ring_scale
    assert fe_map.fe_ok.all()
    bad = fe_map.rel_diff_mid.abs() > RELIABLE_ERROR
    assert bad.sum() >= 20 and (~bad).sum() >= 20  # the map spans both regions
    widest = measured_ring_scale(fe_map)
    assert widest < RING_SCALE < 1.1 * widest
    warned = fe_map.ring_over_sqrt_hr0 < RING_SCALE
    assert warned[bad].all()
    false_alarms = warned & ~bad
    assert false_alarms.sum() < 0.5 * (~bad).sum()  # (11 of 33 on the committed map)
    # a ring in thicknesses alone does not separate them (why sqrt(h r0)):
    # some reliable thick-sheet ring is narrower, in h, than an unreliable thin one
    assert fe_map.ring_thicknesses[~bad].min() < fe_map.ring_thicknesses[bad].max()


@pytest.mark.slow
@pytest.mark.parametrize("above_p_min, unreliable", [(0.6, True), (4.0, False)])
def test_the_threshold_on_cases_the_map_does_not_hold(above_p_min, unreliable):
    """Held out: a 1.7 mm sheet (h/r0 = 0.113, between the map's 0.1 and
    0.133) under 150 g, solved afresh by the solid FE model (felupe: an
    implementation this package did not write). Just above p_min the ring is
    0.6 sqrt(h r0): warned, and the solid's height is off by far more than
    RELIABLE_ERROR; at 5 p_min the ring is 1.6 sqrt(h r0): not warned, and
    within it. A threshold read too narrow fails the first, one whose
    warning stays silent on a bad state the second's converse."""
    pytest.importorskip("felupe", reason='felupe not installed: pip install -e ".[fe]"')
    from membrane.applications.solid_fe import solve_solid
    m = Membrane(0.015, 1.7e-3)
    force = 0.15 * GRAVITY
    p = m.p_min(force) * (1.0 + above_p_min)
    eq = m.solve(p, force)
    error = abs(solve_solid(m, p, force, 2).mid_height - eq.height) / eq.height
    assert bool(warnings_for(eq)) == unreliable
    assert (error > RELIABLE_ERROR) == unreliable, error


def test_the_map_is_of_todays_membrane_model(fe_map):
    """The map's membrane heights are what the model gives now (to the
    CSV's 6 digits): a changed model would need the map regenerated."""
    rows = fe_map.iloc[::7]
    for _, r in rows.iterrows():
        m = Membrane(0.015, r.thickness_mm * 1e-3)
        # the case as the script sets it (the CSV's 6 digits of p would move
        # a near-p_min height by more than that)
        force = r.mass_g_at_2mm * 1e-3 * PAPER_GRAVITY * r.thickness_mm / 2.0  # the paper's g
        assert force == pytest.approx(r.force_n, rel=1e-5)
        eq = m.solve(m.p_min(force) * (1.0 + r.above_p_min), force)
        assert eq.height * 1e3 == pytest.approx(r.membrane_height_mm, rel=2e-5)
        ring = (m.radius - eq.contact_radius_deformed) / m.thickness
        assert ring == pytest.approx(r.ring_thicknesses, rel=2e-5)
        assert bool(warnings_for(eq)) == (r.ring_over_sqrt_hr0 < RING_SCALE)


@pytest.mark.slow
def test_table_metadata_records_the_unreliable_fraction(tmp_path):
    """A small inverse table's metadata: the share of its solved nodes in the
    region, equal to the warnings of direct solves at the same nodes."""
    m = Membrane()
    frame, spec = generate(m, kind="inverse", h_max=0.004, h_count=9, f_max=2.0, f_count=5,
                           workers=1)[:2]
    write_table(frame, spec, str(tmp_path / "t.parquet"))
    info = read_metadata(str(tmp_path / "t.parquet"))["thick_sheet"]
    ok = frame[(frame.status.astype(str) == "ok") & (frame.force_n > 0)
               & (frame.height_m > 0)]
    warned = sum(bool(m.pressure_for(r.height_m, r.force_n).warnings)
                 for r in ok.itertuples())
    assert info["unreliable_nodes"] == warned > 0
    assert info["fraction_unreliable"] == pytest.approx(warned / info["solved_nodes"])
    assert 0.0 < info["fraction_unreliable"] < 1.0
