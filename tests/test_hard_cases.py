"""Hard cases of issue 2: each asserts numbers, not just the absence of errors."""
import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from membrane import Membrane, NeoHookean, NoEquilibriumError

F_100G = 0.1 * 9.81


def test_just_above_p_min(ecoflex):
    """A thin free annulus: h0 small, positive, increasing, and linear in the
    excess pressure (a regular perturbation of the flat state), which shows the
    1e-9 case keeps its digits."""
    p_min = ecoflex.p_min(F_100G)
    eqs = {eps: ecoflex.solve(p_min * (1 + eps), F_100G) for eps in (1e-9, 1e-6, 1e-3)}
    heights = [eqs[e].height for e in (1e-9, 1e-6, 1e-3)]
    assert all(h > 0 for h in heights)
    assert heights[0] < heights[1] < heights[2]
    assert heights[2] < 1e-5 * 1.0  # under 10 micrometres at 0.1 % excess
    slope = [eqs[e].height / e for e in (1e-9, 1e-6, 1e-3)]
    assert slope[0] == pytest.approx(slope[1], rel=1e-5)
    assert slope[1] == pytest.approx(slope[2], rel=1e-2)
    for eq in eqs.values():
        assert eq.lifted and eq.contact_radius < ecoflex.radius
        assert eq.stretch0 > 1.0
    # and at or below p_min: the flat state
    for p in (p_min, p_min * (1 - 1e-9)):
        assert ecoflex.solve(p, F_100G).height == 0.0


@pytest.mark.parametrize("p", [2e3, 5e3, 12e3])
def test_vanishing_load_agrees_with_free_inflation(ecoflex, p):
    free = ecoflex.solve(p, 0.0)
    tiny = ecoflex.solve(p, 1e-9)
    assert tiny.height == pytest.approx(free.height, rel=1e-6)
    assert tiny.stretch0 == pytest.approx(free.stretch0, rel=1e-6)
    assert free.contact_radius == 0.0 and not free.in_contact


def test_neo_hookean_limit_point():
    nh = Membrane(material=NeoHookean())
    scale = nh.pressure_scale
    # pressure_for works on both sides of the limit point ...
    P = {H: nh.pressure_for(H * nh.radius).pressure / scale for H in (0.5, 1.0, 1.5, 2.0, 3.0)}
    assert P[0.5] < P[1.0]  # rising branch
    assert P[1.5] > P[2.0] > P[3.0]  # falling branch
    # ... the peak is the limit point, about P = 1.87 (issue 2)
    with pytest.raises(NoEquilibriumError, match="limit point") as info:
        nh.solve(1.9 * scale)
    peak_pa = float(info.value.args[0].split("about ")[1].split(" Pa")[0])
    assert 1.86 < peak_pa / scale < 1.89
    # below it two equilibria: solve returns the smaller-stretch, stable one
    target = P[2.0] * scale
    eq = nh.solve(target)
    high = nh.pressure_for(2.0 * nh.radius)
    assert eq.stretch0 < high.stretch0 and eq.height < high.height
    assert eq.stable and "stable (smaller stretch) of 2" in eq.branch
    assert nh.pressure_for(eq.height).pressure == pytest.approx(target, rel=1e-9)


def test_default_material_has_no_limit_point():
    """Mooney-Rivlin at the Ecoflex ratio: the scanning solve (which would find
    every equilibrium) finds one, equal to the fast path's, so the fast path's
    single-root assumption holds where it is used."""
    fast = Membrane()
    scanned = Membrane()
    scanned._scan = True
    for p, F in [(2e3, 0.0), (8e3, 0.0), (15e3, 0.0), (6e3, 1.5), (14e3, 3.0)]:
        a, b = fast.solve(p, F), scanned.solve(p, F)
        assert b.branch == "unique"
        assert a.height == pytest.approx(b.height, rel=1e-8)


@pytest.mark.parametrize("scale", [1e-3, 1e-2, 10.0])
def test_scale_invariance(ecoflex, scale):
    """r0 and h scaled together over the sizes a membrane actuator has (15 um
    to 15 cm): the same non-dimensional answer. (Sizes outside them, 15 nm or
    1.5 m, are refused as the likely unit slips they are: test_api_refusals.)"""
    m = Membrane(ecoflex.radius * scale, ecoflex.thickness * scale)
    base = ecoflex.solve(5e3, 0.981)
    eq = m.solve(5e3, 0.981 * scale ** 2)  # same P and f: p fixed, F ~ r0^2
    assert eq.height / m.radius == pytest.approx(base.height / ecoflex.radius, rel=1e-12)
    assert eq.stretch0 == pytest.approx(base.stretch0, rel=1e-13)
    assert eq.volume / m.radius ** 3 == pytest.approx(base.volume / ecoflex.radius ** 3, rel=1e-12)


GRID = [(p, F) for p in (3e3, 6e3, 10e3, 14e3) for F in (0.0, 0.5, 1.0, 2.0, 3.0)
        if F < p * math.pi * 0.015 ** 2]


@pytest.mark.parametrize("p, F", GRID)
def test_round_trips(ecoflex, p, F):
    """solve -> pressure_for -> force_for recover the inputs. Each inverse is a
    root of integrated quantities: errors of order rtol (measured: < 2e-3 rtol)."""
    eq = ecoflex.solve(p, F)
    back_p = ecoflex.pressure_for(eq.height, F)
    back_f = ecoflex.force_for(eq.height, p)
    assert abs(back_p.pressure / p - 1) < 10 * ecoflex.rtol
    assert abs(back_f.force - F) / ecoflex.force_scale < 10 * ecoflex.rtol
    assert back_f.stretch0 == pytest.approx(eq.stretch0, rel=10 * ecoflex.rtol)


pressures = st.floats(1.5e3, 15e3)
forces = st.floats(0.0, 3.0)


@given(pressures, pressures, forces)
def test_height_increases_with_pressure(p1, p2, F):
    m = Membrane()
    assume(abs(p1 - p2) > 1.0)
    lo, hi = sorted((p1, p2))
    assert m.solve(lo, F).height <= m.solve(hi, F).height
    if lo > m.p_min(F):
        assert m.solve(lo, F).height < m.solve(hi, F).height


@given(pressures, forces, forces)
def test_height_decreases_with_force(p, F1, F2):
    m = Membrane()
    assume(abs(F1 - F2) > 1e-3)
    lo, hi = sorted((F1, F2))
    assert m.solve(p, lo).height >= m.solve(p, hi).height


def _any_float(lo, hi):
    return st.one_of(st.floats(lo, hi), st.sampled_from([math.nan, math.inf, -math.inf, -0.0]))


@given(_any_float(-1e4, 3e4), _any_float(-1.0, 6.0))
def test_never_a_silent_nan(p, F):
    """Every call returns finite numbers or raises an error naming its inputs."""
    m = Membrane()
    try:
        eq = m.solve(p, F)
    except Exception as exc:  # noqa: BLE001 - the point is what every failure says
        assert repr(p) in str(exc) or repr(F) in str(exc), str(exc)
        return
    values = [eq.pressure, eq.force, eq.height, eq.stretch0, eq.contact_radius,
              eq.contact_radius_deformed, eq.volume]
    assert all(math.isfinite(v) for v in values)
