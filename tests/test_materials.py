"""The tension law against the strain energy it comes from, and a closed form."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from membrane import MooneyRivlin, NeoHookean
from membrane.kernels.materials import tension, tensions
from membrane.errors import InvalidInputError

pytestmark = pytest.mark.nojit

stretch = st.floats(1.01, 4.0)
ratio = st.floats(0.0, 2.0)


def _w(l1, l2, a):
    """Mooney-Rivlin energy / C1 with l3 = 1 / (l1 l2), written independently."""
    i1 = l1 ** 2 + l2 ** 2 + 1 / (l1 * l2) ** 2
    i2 = 1 / l1 ** 2 + 1 / l2 ** 2 + (l1 * l2) ** 2
    return (i1 - 3) + a * (i2 - 3)


@given(stretch, stretch, ratio)
def test_tension_is_the_energy_derivative(l1, l2, a):
    """T1 = (h / l2) dW/dl1, i.e. t1 = T1 / (2 h C1) = (dw/dl1) / (2 l2)."""
    eps = 1e-6 * l1
    dw = (_w(l1 + eps, l2, a) - _w(l1 - eps, l2, a)) / (2 * eps)
    mat = np.array([0.0, a])
    t1 = tension(mat, l1 - 1.0, l2 - 1.0)[0]
    assert t1 == pytest.approx(dw / (2 * l2), rel=1e-7)


@given(stretch, stretch, ratio)
def test_tension_derivatives(l1, l2, a):
    mat = np.array([0.0, a])
    t, d1, d2 = tension(mat, l1 - 1.0, l2 - 1.0)
    eps = 1e-6
    fd1 = (tension(mat, l1 - 1 + eps, l2 - 1)[0] - tension(mat, l1 - 1 - eps, l2 - 1)[0]) / (2 * eps)
    fd2 = (tension(mat, l1 - 1, l2 - 1 + eps)[0] - tension(mat, l1 - 1, l2 - 1 - eps)[0]) / (2 * eps)
    assert d1 == pytest.approx(fd1, rel=1e-6, abs=1e-9)
    assert d2 == pytest.approx(fd2, rel=1e-6, abs=1e-9)


@given(stretch, stretch, ratio)
def test_shared_kernel_matches_single_tensions(l1, l2, a):
    mat = np.array([0.0, a])
    t1, d1, d2, t2 = tensions(mat, l1 - 1, l2 - 1)
    assert (t1, d1, d2) == pytest.approx(tension(mat, l1 - 1, l2 - 1), rel=1e-14)
    assert t2 == pytest.approx(tension(mat, l2 - 1, l1 - 1)[0], rel=1e-14)


def test_small_strain_keeps_its_digits():
    """At strains of 1e-12 the tension is the linear law (4 e1 + 2 e2)(1 + a)
    to many digits; l1/l2 - 1/(l1 l2)^3 evaluated naively would keep ~4."""
    a = 5015 / 8045
    for e1, e2 in [(1e-12, 3e-13), (2e-10, 1e-10), (5e-13, -1e-13)]:
        t = tension(np.array([0.0, a]), e1, e2)[0]
        assert t == pytest.approx((4 * e1 + 2 * e2) * (1 + a), rel=1e-9)


@pytest.mark.parametrize("l", [1.05, 1.3, 2.0, 3.5])
@pytest.mark.parametrize("c2", [0.0, 5015.0])
def test_thin_sphere_closed_form(l, c2):
    """Laplace's law on a thin sphere (reference radius R, stretch l) with the
    kernel's equibiaxial tension gives p = 4 C1 (h/R)(1/l - 1/l^7)(1 + (C2/C1) l^2)."""
    c1, h, R = 8045.0, 2e-3, 0.05
    mat = MooneyRivlin(c1, c2)
    t = tension(mat.parameters(), l - 1.0, l - 1.0)[0] * 2 * h * c1
    p_laplace = 2 * t / (l * R)
    p_closed = 4 * c1 * (h / R) * (1 / l - 1 / l ** 7) * (1 + c2 / c1 * l ** 2)
    assert p_laplace == pytest.approx(p_closed, rel=1e-13)


def test_material_validation():
    for c1, c2 in [(0.0, 1.0), (-1.0, 0.0), (math.nan, 1.0), (1.0, -2.0), (1.0, math.inf)]:
        with pytest.raises(InvalidInputError, match="C[12] ="):
            MooneyRivlin(c1, c2)
    assert NeoHookean(1000.0).c2 == 0.0
    assert NeoHookean().may_have_limit_point
    assert not MooneyRivlin().may_have_limit_point


# ---------------------------------------------------------- every registered law
from membrane.materials import MATERIALS, material_from_metadata, parse_material  # noqa: E402

EXAMPLES = [m for cls in MATERIALS.values() for m in cls.example()]
IDS = [m.spec() for m in EXAMPLES]


@pytest.mark.parametrize("material", EXAMPLES, ids=IDS)
def test_every_law_kernel_matches_its_energy(material):
    """The compiled tension of each registered law against central differences
    of the law's own plain-Python energy: t1 = (dw/dl1) / (2 l2), t2 likewise,
    and the energy's analytic gradient against the same differences."""
    mat = material.parameters()
    rng = np.random.default_rng(7)
    checked = 0
    for l1, l2 in rng.uniform(1.01, 3.5, size=(40, 2)):
        if not np.isfinite(material.reduced_energy(l1 * 1.001, l2 * 1.001)[0]):
            continue  # past a Gent law's locking
        checked += 1
        eps = 1e-6
        w = lambda a, b: material.reduced_energy(a, b)[0]  # noqa: E731
        fd1 = (w(l1 + eps, l2) - w(l1 - eps, l2)) / (2 * eps)
        fd2 = (w(l1, l2 + eps) - w(l1, l2 - eps)) / (2 * eps)
        _, dw1, dw2 = material.reduced_energy(l1, l2)
        assert dw1 == pytest.approx(fd1, rel=1e-7) and dw2 == pytest.approx(fd2, rel=1e-7)
        t1, _, _, t2 = tensions(mat, l1 - 1.0, l2 - 1.0)
        assert t1 == pytest.approx(fd1 / (2 * l2), rel=1e-7)
        assert t2 == pytest.approx(fd2 / (2 * l1), rel=1e-7)
    assert checked >= 10
    assert material.strain_energy(1.0, 1.0) == pytest.approx(0.0, abs=1e-12 * material.modulus)


@pytest.mark.parametrize("material", EXAMPLES, ids=IDS)
def test_every_law_round_trips(material):
    """Metadata (tables) and spec (CLI, scenes) give back the same law."""
    assert material_from_metadata(material.metadata()) == material
    assert parse_material(material.spec()) == material
    assert np.isfinite(material.guess_coefficients()).all()
    assert material.may_have_limit_point in (True, False, None)  # None: Membrane scans
    assert set(material.dimensionless()) and material.modulus > 0


def test_material_spec_errors_name_the_value():
    for text, words in [("rubber:mu=1", "unknown law 'rubber'"),
                        ("gent:mu=1", "missing jm"), ("mooney-rivlin:c1", "not key=number"),
                        ("mooney-rivlin:c3=1", "unknown parameter"),
                        ("mooney-rivlin:c1=-5,c2=1", "C1 = -5.0"), ("mooney-rivlin:c1=5", "missing c2")]:
        with pytest.raises(InvalidInputError, match=words):
            parse_material(text)
    assert parse_material("neo-hookean:c1=1000") == NeoHookean(1000.0)
    assert parse_material("Mooney-Rivlin") == MooneyRivlin()
