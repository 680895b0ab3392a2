"""The plate height a rail or a position sensor on the plate sees (issue 13,
first deliverable): h0 - (h - h_c)/2 above the sheet's undeformed top
surface, h_c = h / (l1 l2) the incompressible thickness under the plate."""
import os

import pytest

from cli_helpers import ROOT
from membrane import GRAVITY, PAPER_GRAVITY, BondedDisc, Membrane, SlidingFriction
from membrane.applications.stack import Stack
from conftest import DEFAULT_TABLE

# The solid FE runs (felupe, nearly incompressible Mooney-Rivlin, 8
# elements through the thickness): mid-surface and plate heights, mm. Where
# the mid-surface agrees with the membrane's, the offset between the two is
# the thinning the formula gives; read to 0.01 mm each, so 0.03 mm apart.
FE = {(8e3, 0.1): (8.60, 8.21), (12e3, 0.2): (11.70, 11.12)}


@pytest.mark.parametrize("p, mass_kg", list(FE))
def test_thinning_offset_against_the_fe_plate(p, mass_kg):
    m = Membrane()
    eq = m.solve(p, mass_kg * 9.81)
    fe_mid, fe_plate = FE[(p, mass_kg)]
    offset = (eq.height - eq.plate_height) * 1e3
    assert offset == pytest.approx(fe_mid - fe_plate, abs=0.03)
    assert offset == pytest.approx((2.0 - 2.0 / eq.stretch0 ** 2) / 2.0, rel=1e-12)


def test_plate_height_across_contact_laws_and_the_flat_state():
    m = Membrane()
    assert m.solve(1e3, 1.0).plate_height == 0.0  # not lifted: the sheet flat and unstretched
    free = m.solve(8e3, 0.0)
    assert free.plate_height < free.height  # the apex has thinned too
    bonded = Membrane(contact=BondedDisc(0.005)).solve(8e3, 1.0)
    assert bonded.plate_height == bonded.height  # the sheet under a bonded disc is unstrained
    # sliding inward the disc's edge is its thickest part, outward its pole
    for sliding in ("outward", "inward"):
        eq = Membrane(contact=SlidingFriction(0.3, sliding)).solve(10e3, 1.5)
        pole = (2e-3 - 2e-3 / eq.stretch0 ** 2) / 2.0
        offset = eq.height - eq.plate_height
        assert (offset == pytest.approx(pole, rel=1e-12)) == (sliding == "outward")
        assert offset <= pole * (1 + 1e-12)


def test_stack_plate_heights_at_15_kpa():
    """The paper's stack at 15 kPa: the model's 54.69 mm of plate height and
    56.99 mm mid-surface total, pinned as regression values (a change to
    the model shows here); the model against the measured 51.23 mm, with
    its bound, is tests/test_paper.py."""
    state = Stack.from_masses([0.2, 0.22, 0.24], gravity=PAPER_GRAVITY).solve(15e3)
    assert state.total_height * 1e3 == pytest.approx(56.99, abs=0.01)
    assert state.total_plate_height * 1e3 == pytest.approx(54.69, abs=0.01)


def test_cli_reports_plate_heights():
    from cli_helpers import run_json
    out = run_json("solve", "--pressure-kpa", "8", "--mass-g", "100")
    eq = Membrane().solve(8e3, 0.1 * GRAVITY)  # --mass-g: standard gravity
    assert out["plate_height_mm"] == pytest.approx(eq.plate_height * 1e3, rel=1e-12)
    st = run_json("stack", "--masses-g", "200,220,240", "--pressure-kpa", "15")
    assert st["total_plate_height_mm"] == pytest.approx(sum(st["plate_heights_mm"]), rel=1e-12)
    assert st["total_plate_height_mm"] < st["total_height_mm"]


# ------------------------------------------------------------ tables and control
def _small_inverse(membrane, tmp_path, name="t.parquet", nondim=False):
    from membrane.tables import generate, load_table, write_table
    frame, spec = generate(membrane, kind="inverse", nondim=nondim, h_max=0.012, h_count=7,
                           f_max=2.0, f_count=5, workers=1)[:2]
    path = str(tmp_path / name)
    write_table(frame, spec, path)
    return load_table(path, membrane=membrane if nondim else None)


@pytest.mark.parametrize("contact", [None, SlidingFriction(0.2, "inward"), BondedDisc(0.004)])
def test_table_plate_column_is_the_direct_solves(tmp_path, contact):
    """The plate-height column at every solved node equals the direct solve's
    plate_height at that node (the same offset, computed per node)."""
    m = Membrane() if contact is None else Membrane(contact=contact)
    table = _small_inverse(m, tmp_path)
    ok = table.frame[table.frame.status.astype(str) == "ok"]
    assert len(ok) > 10
    for r in ok.iloc[::3].itertuples():
        eq = m.pressure_for(r.height_m, r.force_n)
        assert r.plate_height_m == pytest.approx(eq.plate_height, rel=1e-6, abs=1e-12)
    flat = table.frame[table.frame.status.astype(str) == "not_lifted"]
    assert (flat.plate_height_m == 0.0).all()


def test_nondimensional_table_plate_column_follows_the_sheet(tmp_path):
    """A non-dimensional table serves every thickness; the plate's offset
    scales with h/r0, so rescaling recomputes it for the sheet it is loaded
    for: a 1 mm sheet's offsets are half the 2 mm sheet's at the same l0."""
    thick = _small_inverse(Membrane(), tmp_path, "nd.parquet", nondim=True)
    from membrane.tables import load_table
    thin = load_table(str(tmp_path / "nd.parquet"), membrane=Membrane(thickness=0.001))
    ok = (thick.frame.status.astype(str) == "ok").to_numpy()
    off_thick = (thick.frame.height_m - thick.frame.plate_height_m).to_numpy()[ok]
    off_thin = (thin.frame.height_m - thin.frame.plate_height_m).to_numpy()[ok]
    assert off_thin == pytest.approx(0.5 * off_thick, rel=1e-12)


def test_a_version_2_table_gains_the_plate_column(tmp_path):
    """Tables written before the column (format 2) load with it computed
    from their stretch0, the same numbers a version 3 table holds."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from membrane.tables import (METADATA_KEY, PLATE_COLUMN, content_hash, load_table,
                                 metadata_hash, read_metadata)
    m = Membrane()
    new = _small_inverse(m, tmp_path)
    meta = read_metadata(str(tmp_path / "t.parquet"))
    old = new.frame.drop(columns=[new.frame.columns[PLATE_COLUMN]])
    meta = dict(meta, format_version=2, columns=list(old.columns), content_sha256=content_hash(old))
    meta.pop("thick_sheet")
    meta["metadata_sha256"] = metadata_hash(meta)
    t = pa.Table.from_pandas(old, preserve_index=False)
    t = t.replace_schema_metadata({**t.schema.metadata, METADATA_KEY: json.dumps(meta).encode()})
    pq.write_table(t, str(tmp_path / "v2.parquet"))
    loaded = load_table(str(tmp_path / "v2.parquet"))
    assert list(loaded.frame.columns) == list(new.frame.columns)
    assert loaded.frame.plate_height_m.to_numpy() == pytest.approx(
        new.frame.plate_height_m.to_numpy(), rel=1e-15, nan_ok=True)


def test_controller_driven_by_the_plate_height():
    """ForceController(height="plate") takes the plate's height: at the
    plate heights of direct solves it gives their pressures to the
    interpolant's accuracy, and its fixed point finds their h0; the default
    (mid-surface) controller fed the same plate heights is off by the offset."""
    from controller.control.interpolant import ForceController
    from membrane import load_table
    table = load_table(os.path.join(ROOT, "tables", "default.parquet"))
    plate, mid = ForceController(table, height="plate"), ForceController(table)
    m = Membrane()
    for h, F in ((0.004, 0.5), (0.008, 1.0), (0.015, 2.0), (0.0015, 0.2)):
        eq = m.pressure_for(h, F)
        assert plate.mid_surface(eq.plate_height, F) == pytest.approx(h, abs=1e-9)
        assert plate.pressure(eq.plate_height, F) == pytest.approx(eq.pressure, rel=2e-3)
        wrong = mid.pressure(eq.plate_height, F)
        assert abs(wrong / eq.pressure - 1) > 2e-3  # what the option is for
    with pytest.raises(Exception, match="plate height"):
        plate.pressure(plate.query_range[1] * 1.01, 1.0)
    with pytest.raises(Exception, match="height"):
        ForceController(table, height="top")


@pytest.mark.slow
def test_replay_driven_by_the_plate_height():
    """A short ideal replay whose trajectory is in plate heights: with
    [control] height = "plate" the exerted force keeps the interpolant's
    accuracy; read as mid-surface heights the same trajectory errs by the
    thinning offset's share of the pressure."""
    from controller.replay import run as rp
    from controller.replay.scene import parse_scene
    short = ('[run]\nname = "p"\nrate_hz = 5\ntrials = 1\nsettle_s = 1\n[trajectory]\n'
             'trial_s = 20\n[targets]\nforce_n = [1.0]\n')
    _, good = rp.run_replay(parse_scene(short + '[control]\nheight = "plate"\n'),
                            log=lambda m: None, table=DEFAULT_TABLE)
    assert good["height"] == "plate"
    assert good["targets"][0]["max_rel_error"] < 5e-3
    world = rp.scene_plant(parse_scene(short + '[control]\nheight = "plate"\n'), Membrane())
    fc = rp.ForceController(rp.scene_table(parse_scene(short), Membrane(), DEFAULT_TABLE))
    # the mid-surface controller at a plate height: the force it gets
    p = fc.pressure(0.012, 1.0)
    assert abs(world.force(0.012, p) - 1.0) > 0.01
