"""The plate height a rail or a position sensor on the plate sees (issue 13,
first deliverable): h0 - (h - h_c)/2 above the sheet's undeformed top
surface, h_c = h / (l1 l2) the incompressible thickness under the plate."""
import pytest

from membrane import BondedDisc, Membrane, SlidingFriction
from membrane.stack import Stack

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
    """The paper's stack at 15 kPa: the issue's 54.69 mm of plate height
    against the model's 56.99 mm mid-surface total (and the measured 51.23)."""
    state = Stack.from_masses([0.2, 0.22, 0.24]).solve(15e3)
    assert state.total_height * 1e3 == pytest.approx(56.99, abs=0.01)
    assert state.total_plate_height * 1e3 == pytest.approx(54.69, abs=0.01)


def test_cli_reports_plate_heights():
    from cli_helpers import run_json
    out = run_json("solve", "--pressure-kpa", "8", "--mass-g", "100")
    eq = Membrane().solve(8e3, 0.1 * 9.81)
    assert out["plate_height_mm"] == pytest.approx(eq.plate_height * 1e3, rel=1e-12)
    st = run_json("stack", "--masses-g", "200,220,240", "--pressure-kpa", "15")
    assert st["total_plate_height_mm"] == pytest.approx(sum(st["plate_heights_mm"]), rel=1e-12)
    assert st["total_plate_height_mm"] < st["total_height_mm"]
