"""The physics against routes independent of the code under test (issue 36,
items 4 and 5): every law's equilibria in all three modes, and Coulomb
friction in full slip, against tests/scipy_route.py (the paper's equations
through scipy's solve_ivp and brentq, each law's energy written there from
its textbook form); the homogeneous tests' nominal stresses against closed
forms derived here from each law's strain energy.

Why 1e-8: the package's default rtol = 1e-9 gives h0 to about 1e-10 of an
rtol = 1e-13 reference (docs/physics.md, "Accuracy"), the scipy route at
rtol = 1e-11 to a few 1e-11; the claim under test is the documented "h0 to
better than 1e-8", so that is the bound. A wrong law, sign or boundary
condition moves h0 by percent (friction's two senses differ by 4 % in h0
at 10 kPa and 1.5 N)."""
import numpy as np
import pytest

from membrane import Gent, Membrane, MooneyRivlin, NeoHookean, Ogden, SlidingFriction, Yeoh
from scipy_route import height_at

TOL = 1e-8

LAWS = {
    "mooney-rivlin": MooneyRivlin(),
    "neo-hookean": NeoHookean(8045.0),
    "gent": Gent(mu=16000.0, jm=30.0),
    "yeoh": Yeoh(c1=8000.0, c2=300.0, c3=5.0),
    "ogden": Ogden(mu=(16090.0, -10030.0, 200.0), alpha=(2.0, -2.0, 5.0)),
}


def _states(name, n, seed):
    """A seeded sample of the working range: h0 3-20 mm, F 0.05-3 N (the
    neo-Hookean sheet, whose path has a limit point, to 12 mm and 1 N)."""
    rng = np.random.default_rng(seed)
    h_hi, f_hi = (0.012, 1.0) if name == "neo-hookean" else (0.020, 3.0)
    return list(zip(rng.uniform(0.003, h_hi, n), np.exp(rng.uniform(np.log(0.05),
                                                                    np.log(f_hi), n))))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(LAWS))
def test_every_mode_of_every_law_against_the_scipy_route(name):
    """At each sampled (h, F): pressure_for(h, F) gives p, and the scipy
    route's equilibrium at (p, F) stands at the h asked for; force_for(h, p)
    gives back F, and the scipy route at (p, F_found) stands at h too;
    solve(p, F) gives h0, and so does the scipy route. Mooney-Rivlin on six
    states, every other law on three."""
    m = Membrane(material=LAWS[name])
    for h, f in _states(name, 6 if name == "mooney-rivlin" else 3, seed=36):
        need = m.pressure_for(h, f)
        assert need.height == pytest.approx(h, rel=1e-12)  # the state asked for
        assert height_at(m, need.pressure, f, need.stretch0) == pytest.approx(h, rel=TOL)
        held = m.force_for(h, need.pressure)
        assert held.force == pytest.approx(f, rel=1e-7)
        assert height_at(m, need.pressure, held.force, held.stretch0) == \
            pytest.approx(h, rel=TOL)
        eq = m.solve(need.pressure, f)
        assert height_at(m, need.pressure, f, eq.stretch0) == pytest.approx(eq.height, rel=TOL)


@pytest.mark.slow
@pytest.mark.parametrize("sliding, sense", [("outward", 1), ("inward", -1)])
@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_friction_against_an_independent_shooting(sliding, sense, mu):
    """Full slip, both senses, against the scipy route's own disc
    integration (dt1/dr = (t2 - t1)/r + s mu P from the pole series); and
    the opposite sense, which the scipy route must tell apart by far more
    than the bound (a wrong sign in the kernel's friction fails here)."""
    m = Membrane(contact=SlidingFriction(mu, sliding))
    for p, f in ((10e3, 1.5), (8e3, 0.5), (14e3, 2.5)):
        eq = m.solve(p, f)
        assert height_at(m, p, f, eq.stretch0, friction=(mu, sense)) == \
            pytest.approx(eq.height, rel=TOL)
        with pytest.raises(ValueError):  # no root of the other sense there
            height_at(m, p, f, eq.stretch0, width=1e-6, friction=(mu, -sense))


# ------------------------------------------------------------- homogeneous tests
def _closed_forms(material, kind, l):
    """Nominal stress (Pa) from the law's strain energy, derived by hand:
    d W(l1(l), l2(l)) / dl, halved for the equibiaxial test's one direction."""
    span = {"uniaxial": l - l ** -2, "planar": l - l ** -3, "equibiaxial": l - l ** -5}[kind]
    x = {"uniaxial": l ** 2 + 2 / l - 3, "planar": l ** 2 + l ** -2 - 2,
         "equibiaxial": 2 * l ** 2 + l ** -4 - 3}[kind]
    if isinstance(material, Ogden):
        power = {"uniaxial": -0.5, "planar": -1.0, "equibiaxial": -2.0}[kind]
        return sum(m * (l ** (a - 1) - l ** (power * a - 1))
                   for m, a in zip(material.mu, material.alpha))
    if isinstance(material, Gent):
        return material.mu * span * material.jm / (material.jm - x)
    if isinstance(material, Yeoh):
        return 2 * span * (material.c1 + 2 * material.c2 * x + 3 * material.c3 * x ** 2)
    c2 = getattr(material, "c2", 0.0)
    second = {"uniaxial": c2 / l, "planar": c2, "equibiaxial": c2 * l ** 2}[kind]
    return 2 * span * (material.c1 + second)


@pytest.mark.nojit
@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("kind", ["uniaxial", "planar", "equibiaxial"])
def test_nominal_stresses_against_closed_forms(name, kind):
    """The fit's model of a homogeneous test (fitting.nominal_stress) at
    stretches 1.05 to 4 (to 3.5 for Gent, whose chains lock), to 1e-12."""
    from membrane.applications.fitting import nominal_stress
    material = LAWS[name]
    l = np.linspace(1.05, 3.5 if name == "gent" else 4.0, 25)
    expected = _closed_forms(material, kind, l)
    assert np.allclose(nominal_stress(material, kind, l), expected, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_load_control_in_a_window_returns_the_smallest_stretch_root():
    """Under a heavy load a Yeoh fit's path turns, and a pressure between its
    turns holds three equilibria; load control must return the one of the
    smallest stretch (stable under pressure control). Found by a height scan
    of pressure_for; then, with the scipy route's own clamp residual, the
    returned state is a root (its height to 1e-8) and no root lies between
    the unstretched sheet and it (no sign change on a scan in l0), while
    two more lie above it: the window is real and the answer is its first."""
    from scipy_route import shot
    m = Membrane(material=Yeoh(13871.8, -1132.6, 125.8))
    f = 2.0 * m.heavy_load() * m.force_scale
    heights = np.geomspace(3e-4, 0.06, 80)
    pressures = np.array([m.pressure_for(h, f).pressure for h in heights])
    peak = int(np.argmax(np.diff(pressures) < 0))
    valley = peak + int(np.argmax(np.diff(pressures)[peak:] > 0))
    p = 0.5 * (pressures[peak] + max(pressures[valley], m.p_min(f)))
    eq = m.solve(p, f)
    assert height_at(m, p, f, eq.stretch0) == pytest.approx(eq.height, rel=TOL)
    P, fn = p * m.radius / (2 * m.thickness), f / (2 * m.thickness * m.radius)
    below = [shot(m.material, P, fn, l0, 1e-9)[0]
             for l0 in np.linspace(1.0 + 1e-4, eq.stretch0 * (1 - 1e-4), 40)]
    assert len(set(np.sign(below))) == 1, below
    above = [shot(m.material, P, fn, l0, 1e-9)[0]
             for l0 in np.linspace(eq.stretch0 * (1 + 1e-4), 4.0, 60)]
    assert np.count_nonzero(np.diff(np.sign(above))) == 2, above
