"""Contact laws beyond the frictionless plate (issue 12): Coulomb friction in
full slip, against checks that do not go through its kernel's own form.

- mu = 0 is the frictionless plate (a separate kernel branch: the uniform disc);
- the free region's vertical first integral 2 pi rho T1 sin(theta) =
  p pi (rho^2 - rhoG^2) holds along every friction profile (friction is
  horizontal, so F = p pi rhoG^2 is untouched);
- the disc's tangential balance (rho T1)' = T2 rho' + s mu p rho l1, checked
  by central differences in the reference radius x on the profile (the
  kernel integrates it in the deformed radius r);
- the signs argued in the issue: sliding outward lowers h0 at a given p,
  inward raises it, by more with mu and with the load.
"""
import math

import numpy as np
import pytest

from cli_helpers import error_lines

from membrane import Frictionless, Membrane, NoEquilibriumError, SlidingFriction
from membrane.errors import InvalidInputError

RTOL = 1e-9  # the default solver tolerance
# two independent solves each converge their root to RESIDUAL_FACTOR (1e3)
# times rtol in the residual; heights and stretches follow within that
AGREE = 1e3 * RTOL


@pytest.mark.parametrize("sliding", ["outward", "inward"])
@pytest.mark.parametrize("p, F", [(1.6e3, 1.0), (6e3, 1.0), (12e3, 2.0), (15e3, 0.02)])
def test_zero_friction_is_the_frictionless_plate(sliding, p, F):
    m0, m = Membrane(), Membrane(contact=SlidingFriction(0.0, sliding))
    a, b = m0.solve(p, F), m.solve(p, F)
    assert b.height == pytest.approx(a.height, rel=AGREE)
    assert b.stretch0 == pytest.approx(a.stretch0, rel=AGREE)
    assert b.contact_radius == pytest.approx(a.contact_radius, rel=AGREE)
    assert m.pressure_for(a.height, F).pressure == pytest.approx(p, rel=AGREE)
    assert m.force_for(a.height, p).force == pytest.approx(F, rel=1e-6)  # dF/dh is steep


@pytest.mark.parametrize("mu, sliding", [(0.3, "outward"), (0.3, "inward"), (0.8, "inward")])
@pytest.mark.parametrize("p, F", [(5e3, 0.5), (10e3, 1.5), (14e3, 3.0)])
def test_friction_profiles_keep_the_first_integral_and_the_disc_balance(mu, sliding, p, F):
    m = Membrane(contact=SlidingFriction(mu, sliding))
    eq = m.solve(p, F)
    prof = eq.profile(801)
    rho_g = eq.contact_radius_deformed
    assert rho_g ** 2 * math.pi * p == pytest.approx(F, rel=1e-12)
    free = prof[prof.x > eq.contact_radius * (1 + 1e-9)]
    lhs = 2.0 * np.pi * free.rho * free.T1 * np.sin(free.theta)
    rhs = p * np.pi * (free.rho ** 2 - rho_g ** 2)
    # each row is an RK45 output at rtol 1e-9: 1e-6 of the load's scale
    assert np.max(np.abs(lhs - rhs)) < 1e-6 * p * np.pi * m.radius ** 2
    disc = prof[prof.x < eq.contact_radius * (1 - 1e-9)]
    assert len(disc) > 50 and np.allclose(disc.theta, 0.0) and np.allclose(disc.eta, eq.height)
    # tangential balance by central differences in x over the disc's rows
    x, rho, t1, t2, l1 = (disc[k].to_numpy() for k in ("x", "rho", "T1", "T2", "l1"))
    i = slice(2, -2)
    d_rho_t1 = np.gradient(rho * t1, x)[i]
    d_rho = np.gradient(rho, x)[i]
    s = 1.0 if sliding == "outward" else -1.0
    balance = d_rho_t1 - t2[i] * d_rho - s * mu * p * rho[i] * l1[i]
    # second-order differences on about 400 rows: the truncation, not the
    # kernel, sets this (measured 1e-5 of the friction term at worst)
    assert np.max(np.abs(balance)) < 1e-3 * mu * p * eq.contact_radius_deformed
    # the tension moves the way the friction pushes it
    assert (np.diff(t1) * s > 0).all()


def test_friction_signs_and_growth():
    """Outward sliding lowers h0 at a given p, inward raises it; both by
    more with mu and with the load (the contact disc friction acts on)."""
    p = 10e3
    base = {F: Membrane().solve(p, F).height for F in (0.5, 2.0)}
    for sliding, sign in (("outward", -1.0), ("inward", 1.0)):
        for F in (0.5, 2.0):
            shifts = [Membrane(contact=SlidingFriction(mu, sliding)).solve(p, F).height - base[F]
                      for mu in (0.1, 0.2, 0.4)]
            assert all(sign * d > 0 for d in shifts), (sliding, F, shifts)
            assert abs(shifts[0]) < abs(shifts[1]) < abs(shifts[2])
        light = Membrane(contact=SlidingFriction(0.2, sliding)).solve(p, 0.5).height - base[0.5]
        heavy = Membrane(contact=SlidingFriction(0.2, sliding)).solve(p, 2.0).height - base[2.0]
        assert abs(heavy) > abs(light)


@pytest.mark.parametrize("sliding", ["outward", "inward"])
def test_friction_hard_cases(sliding):
    m = Membrane(contact=SlidingFriction(0.3, sliding))
    m0 = Membrane()
    # just above the pressure that lifts the load: p_min sliding inward;
    # sliding outward the disc then covers nearly the whole sheet and its
    # friction holds it (sticking), so full slip starts higher: found here
    # by bisection, and solved just above
    F = 1.0
    p = m.p_min(F) * (1 + 1e-6)
    if sliding == "outward":
        with pytest.raises(NoEquilibriumError, match="sticks"):
            m.solve(p, F)
        lo, hi = p, 2.0 * p
        assert m.solve(hi, F).lifted
        while hi - lo > 1e-7 * hi:
            mid = 0.5 * (lo + hi)
            try:
                m.solve(mid, F)
                hi = mid
            except NoEquilibriumError:
                lo = mid
        p = hi
    eq = m.solve(p, F)
    assert eq.lifted and eq.height > 0
    if sliding == "inward":
        assert eq.height < 1e-4
    assert m.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=AGREE)
    # F -> 0 tends to free inflation
    free = m0.solve(8e3, 0.0).height
    tiny = [m.solve(8e3, F).height for F in (1e-3, 1e-5, 1e-7)]
    assert abs(tiny[0] - free) > abs(tiny[1] - free) > abs(tiny[2] - free) >= 0
    assert tiny[2] == pytest.approx(free, rel=1e-6)
    # large inflation, and round trips through the three modes
    for p, F in ((20e3, 0.5), (20e3, 4.0), (5e3, 1.5)):
        eq = m.solve(p, F)
        assert m.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=AGREE)
        assert m.force_for(eq.height, p).force == pytest.approx(F, rel=1e-6)


def test_sticking_is_refused_with_its_reason():
    """Sliding outward, friction accumulated over a wide contact disc can
    demand more tension at its edge than the sheet carries even unstretched
    at its centre: no full-slip state exists (the disc sticks)."""
    m = Membrane(contact=SlidingFriction(0.4, "outward"))
    with pytest.raises(NoEquilibriumError, match="sticks"):
        m.solve(4e3, 2.0)
    assert Membrane(contact=SlidingFriction(0.4, "inward")).solve(4e3, 2.0).lifted


@pytest.mark.parametrize("make, words", [
    (lambda: SlidingFriction(-0.1), "mu = -0.1"),
    (lambda: SlidingFriction(float("nan")), "mu = nan"),
    (lambda: SlidingFriction(0.2, "up"), "sliding = 'up'"),
])
def test_bad_friction_names_the_value(make, words):
    with pytest.raises(InvalidInputError, match=words.replace("(", r"\(")):
        make()


def test_contact_law_round_trips_through_table_metadata(tmp_path):
    from membrane import load_table
    from membrane.contact import contact_from_metadata
    from membrane import tables as tb
    law = SlidingFriction(0.25, "inward")
    assert contact_from_metadata(law.metadata()) == law
    assert contact_from_metadata(Frictionless().metadata()) == Frictionless()
    m = Membrane(contact=law)
    path = tmp_path / "friction.parquet"
    frame, spec, _, _ = tb.generate(m, h_max=0.015, h_count=21, f_max=2.0, f_count=11,
                                    progress=False)
    tb.write_table(frame, spec, path)
    table = load_table(path, membrane=m)
    assert table.metadata["membrane"]["contact"] == law.metadata()
    rows = table.frame[(table.frame.status == "ok") & (table.frame.force_n > 0.3)]
    for _, row in rows.sample(5, random_state=3).iterrows():
        direct = m.pressure_for(row.height_m, row.force_n).pressure
        assert row.pressure_pa == pytest.approx(direct, rel=AGREE)
    with pytest.raises(Exception, match="(?i)made for"):
        load_table(path, membrane=Membrane())


# ------------------------------------------------------------ a bonded disc
from membrane import BondedDisc  # noqa: E402

A = 5015 / 8045


@pytest.mark.parametrize("rc_mm, p, F", [(5.0, 8e3, 1.0), (5.0, 12e3, 0.5), (3.0, 5e3, 0.3),
                                         (8.0, 6e3, 2.0)])
def test_bonded_disc_against_the_energy_minimisation(rc_mm, p, F):
    """The shooting's bonded disc against membrane/verification/energy_oracle's frusta with
    the disc's nodes held at rho = x and at one free height (a second method
    sharing no code): the gap is the oracle's O(dx^2) discretisation, so it
    shrinks about fourfold per halving of the mesh (measured 2e-5, 4e-6,
    7e-7 at 100, 200, 400 elements for the first case)."""
    from membrane.verification import energy_oracle as oracle
    m = Membrane(contact=BondedDisc(rc_mm * 1e-3))
    eq = m.solve(p, F)
    P, f = p / m.pressure_scale, F / m.force_scale
    gaps = []
    for n in (100, 200):
        h, result = oracle.minimise_bonded(P, f, A, rc_mm / 15.0, n=n, h_guess=0.5)
        assert result.success, result.message
        gaps.append(abs(h / (eq.height / m.radius) - 1.0))
    assert gaps[1] < 2e-5 and gaps[1] < gaps[0], gaps


def test_bonded_disc_modes_round_trip_and_its_rest():
    m = Membrane(contact=BondedDisc(0.005))
    for p, F in ((8e3, 1.0), (12e3, 2.0), (3e3, 0.5), (4e3, 0.0)):
        eq = m.solve(p, F)
        assert eq.lifted and eq.in_contact and eq.contact_radius == pytest.approx(0.005)
        assert eq.contact_radius_deformed == pytest.approx(0.005)  # the disc is rigid
        assert m.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=AGREE)
        assert m.force_for(eq.height, p).force == pytest.approx(F, rel=1e-6, abs=1e-9)
        prof = eq.profile(201)
        disc = prof[prof.x < 0.005 * (1 - 1e-9)]
        assert np.allclose(disc.l1, 1.0) and np.allclose(disc.eta, eq.height)
    # above the free disc's height only a negative load would hold it
    free = m.solve(8e3, 0.0)
    with pytest.raises(Exception, match="negative load"):
        m.force_for(free.height * 1.01, 8e3)
    # the load lifts from lift_pressure(F), above p_min: below it the disc
    # rests on its stop at the clamp plane (reported flat, not lifted)
    F = 1.0
    p_lift = m.lift_pressure(F)
    assert p_lift > m.p_min(F)
    below, above = m.solve(p_lift * 0.999, F), m.solve(p_lift * 1.001, F)
    assert not below.lifted and below.height == 0.0 and "stop" in below.branch
    assert above.lifted and 0 < above.height < 1e-3
    assert m.pressure_for(0.0, F).pressure == pytest.approx(p_lift, rel=1e-9)
    with pytest.raises(InvalidInputError, match="smaller than the membrane"):
        Membrane(contact=BondedDisc(0.02))
    # F -> 0 tends to the free disc; a large inflation round-trips
    free = m.solve(8e3, 0.0).height
    tiny = [m.solve(8e3, F).height for F in (1e-2, 1e-4, 1e-6)]
    assert abs(tiny[0] - free) > abs(tiny[1] - free) > abs(tiny[2] - free)
    assert tiny[2] == pytest.approx(free, rel=1e-6)
    eq = m.solve(20e3, 3.0)
    assert m.pressure_for(eq.height, 3.0).pressure == pytest.approx(20e3, rel=AGREE)


# ------------------------------------------------------------ command line
def test_cli_contact_options_and_json_key():
    from cli_helpers import run_json
    base = ("solve", "--pressure-kpa", "8", "--force-n", "1")
    assert run_json(*base)["contact"] == "frictionless"
    out = run_json(*base, "--friction", "0.3", "--sliding", "outward")
    assert out["contact"] == "sliding friction mu=0.3 outward"
    direct = Membrane(contact=SlidingFriction(0.3, "outward")).solve(8e3, 1.0)
    assert out["height_mm"] == pytest.approx(direct.height * 1e3, rel=1e-12)
    out = run_json(*base, "--bonded-disc-mm", "5")
    assert out["contact"] == "bonded disc 5 mm" and out["contact_radius_mm"] == pytest.approx(5)
    out = run_json("stack", "--masses-g", "100,120", "--pressure-kpa", "12", "--friction", "0.2",
                   "--sliding", "inward")
    assert out["total_height_mm"] > 0


@pytest.mark.parametrize("args, words", [
    (("--friction", "0.3"), "--sliding"),
    (("--sliding", "inward"), "--friction"),
    (("--friction", "-0.2", "--sliding", "inward"), "--friction -0.2"),
    (("--friction", "nan", "--sliding", "inward"), "--friction nan"),
    (("--friction", "0.2", "--sliding", "inward", "--bonded-disc-mm", "5"), "not both"),
    (("--bonded-disc-mm", "15"), "--bonded-disc-mm 15"),
    (("--bonded-disc-mm", "0"), "--bonded-disc-mm 0"),
    (("--sliding", "up", "--friction", "0.1"), "sliding"),
])
def test_cli_contact_mistakes_are_one_line_exit_2(args, words):
    from cli_helpers import run_cli
    proc = run_cli("solve", "--pressure-kpa", "8", "--force-n", "1", *args)
    assert proc.returncode == 2
    assert words in proc.stderr and "Traceback" not in proc.stderr
    assert len(error_lines(proc.stderr)) == 1, proc.stderr


@pytest.mark.parametrize("contact", [SlidingFriction(0.2, "outward"), SlidingFriction(0.2, "inward"),
                                     BondedDisc(0.005)], ids=["outward", "inward", "bonded"])
@pytest.mark.parametrize("material", ["gent:mu=16000,jm=40", "yeoh:c1=13871.8,c2=-1132.6,c3=125.8",
                                      "ogden:mu1=16090,alpha1=2,mu2=-10030,alpha2=-2"],
                         ids=["gent", "yeoh", "ogden"])
def test_every_law_with_every_contact_round_trips(material, contact):
    """Hard cases for each material law under each contact law: a light load,
    a large inflation and a load near p_min's side, through the three modes."""
    from membrane.materials import parse_material
    m = Membrane(material=parse_material(material), contact=contact)
    for p, F in ((6e3, 0.05), (15e3, 1.0), (4e3, 0.4)):
        eq = m.solve(p, F)
        if not eq.lifted:
            continue
        assert m.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=AGREE)
        assert m.force_for(eq.height, p).force == pytest.approx(F, rel=1e-6)
    free = Membrane(material=parse_material(material)).solve(8e3, 0.0).height
    if not isinstance(contact, BondedDisc):  # F -> 0 is free inflation
        assert m.solve(8e3, 1e-7).height == pytest.approx(free, rel=1e-6)


def test_bonded_disc_tables_rest_until_lift_off():
    """Inverse: the h0 = 0 row holds the lift-off pressure, not p_min.
    Forward: a node between p_min and the lift-off pressure is not lifted,
    at h0 = 0; a lifted node agrees with load control."""
    from membrane import tables as tb
    m = Membrane(contact=BondedDisc(0.005))
    inv, _, _, _ = tb.generate(m, h_max=0.012, h_count=9, f_max=2.0, f_count=5, progress=False)
    rest = inv[inv.height_m == 0.0]
    for _, row in rest.iterrows():
        assert row.status == "not_lifted"
        assert row.pressure_pa == pytest.approx(m.lift_pressure(row.force_n), rel=1e-9)
    assert (inv.status == "ok").sum() == len(inv) - len(rest)
    fwd, _, _, _ = tb.generate(m, kind="forward", p_max=12e3, p_count=25, f_max=2.0, f_count=5,
                               progress=False)
    for _, row in fwd[fwd.force_n > 0].iterrows():
        lifts = row.pressure_pa > m.lift_pressure(row.force_n)
        assert (row.status == "ok") == lifts, row
        if lifts:
            assert row.height_m == pytest.approx(m.solve(row.pressure_pa, row.force_n).height,
                                                 rel=AGREE)
        else:
            assert row.height_m == 0.0
