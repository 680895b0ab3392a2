"""The solid FE cross-check (felupe, an optional extra; CI installs it).

A second method, independent of the membrane code: an axisymmetric
nearly-incompressible solid, meshed through the sheet's thickness. Skipped
with the reason when felupe is not installed.
"""
import math
import subprocess
import sys

import pytest

from cli_helpers import ROOT, run_cli, run_json
from membrane import GRAVITY, Membrane
from membrane.errors import SolverError

felupe = pytest.importorskip("felupe", reason='felupe not installed: pip install -e ".[fe]"')
from membrane.applications.solid_fe import crosscheck, solve_solid  # noqa: E402


@pytest.fixture(scope="module")
def paper_case():
    m = Membrane()
    return m, m.solve(8e3, 0.1 * GRAVITY), solve_solid(m, 8e3, 0.1 * GRAVITY, 4)


def test_the_plate_sits_the_thinning_offset_below_the_mid_surface(paper_case):
    """Where the mid-surfaces agree (8 kPa, 100 g), the solid's plate lies
    below its own mid-surface by the membrane's offset (h - h/l0^2)/2 =
    0.41 mm. Tolerance 0.03 mm: the offset's change from 4 to 2 elements
    through the thickness is 0.01 mm, the contact penetration 1e-3 mm, and
    the pole's thickness differs from h/l0^2 by 3 % (0.02 mm of offset)."""
    m, eq, fe = paper_case
    offset = 0.5 * m.thickness * (1.0 - 1.0 / eq.stretch0 ** 2)
    assert eq.height - eq.plate_height == pytest.approx(offset, rel=1e-12)
    assert fe.mid_height - fe.plate_height == pytest.approx(offset, abs=3e-5)
    assert fe.mid_height == pytest.approx(eq.height, rel=0.01)
    assert fe.force == pytest.approx(0.1 * GRAVITY, rel=2e-4)
    assert fe.penetration < 5e-6
    assert fe.pole_thickness == pytest.approx(m.thickness / eq.stretch0 ** 2, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("p, g, mid, plate", [(8e3, 100, 8.60, 8.21),
                                              (12e3, 200, 11.70, 11.12)])
def test_the_issue_table_8_elements(p, g, mid, plate):
    """Issue 13's solid runs, 8 elements through the thickness: 8.60 / 8.21
    mm at 8 kPa, 100 g and 11.70 / 11.12 mm at 12 kPa, 200 g (mid-surface /
    plate), to the table's two decimals. (Two tests: each its own, so a suite
    on two workers runs them side by side.)"""
    fe = solve_solid(Membrane(), p, g * 1e-3 * GRAVITY, 8)
    assert fe.mid_height * 1e3 == pytest.approx(mid, abs=0.01)
    assert fe.plate_height * 1e3 == pytest.approx(plate, abs=0.01)


@pytest.mark.slow
def test_the_narrow_ring_fails_membrane_theory_and_warns():
    """4 kPa, 200 g: the solid lifts the plate 0.47 mm, membrane theory says
    1.52 mm, and it says so itself (the warning)."""
    m = Membrane()
    eq, fine, coarse = crosscheck(m, 4e3, 0.2 * GRAVITY, 4)
    assert fine.mid_height * 1e3 == pytest.approx(0.47, abs=0.03)
    assert eq.height / fine.mid_height > 2.5
    assert eq.warnings


def test_crosscheck_json_on_a_coarse_mesh():
    out = run_json("crosscheck", "--pressure-kpa", "8", "--mass-g", "100",
                   "--elements-through-thickness", "2")
    for key in ("fe_mid_height_mm", "fe_plate_height_mm", "membrane_height_mm",
                "membrane_plate_height_mm", "mesh", "convergence", "warnings"):
        assert key in out
    assert out["mesh"]["elements_through_thickness"] == 2
    assert out["convergence"]["coarse_mesh"]["elements_through_thickness"] == 1
    # the coarse mesh is within a few % and its change is the estimate
    assert out["fe_mid_height_mm"] == pytest.approx(out["membrane_height_mm"], rel=0.03)
    assert 0.0 < out["convergence"]["mid_height_change"] < 0.03
    assert out["membrane_plate_height_mm"] < out["membrane_height_mm"]
    assert out["warnings"] == []


@pytest.mark.parametrize("args, needle", [
    (["--pressure-kpa", "8", "--mass-g", "100", "--elements-through-thickness", "1"],
     "--elements-through-thickness 1"),
    (["--pressure-kpa", "8", "--mass-g", "0"], "load > 0"),
    (["--mass-g", "100"], "--pressure-kpa is required"),
    (["--pressure-kpa", "8", "--mass-g", "100", "--bonded-disc-mm", "5"], "frictionless plate"),
])
def test_crosscheck_bad_input(args, needle):
    r = run_cli("crosscheck", *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_without_felupe_the_command_says_how_to_install_it():
    """felupe made unimportable (sys.modules[name] = None is Python's own way
    to block an import): exit 2, the install line, no traceback."""
    code = ("import sys; sys.modules['felupe'] = None; import cli; "
            "sys.exit(cli.main(['crosscheck', '--pressure-kpa', '8', '--mass-g', '100']))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2, r.stderr
    assert 'pip install "membrane-actuator[fe]"' in r.stderr and "Traceback" not in r.stderr


# |solid - membrane| / membrane h0 at the test's state, 2 elements through the
# thickness, measured 2026-12-21 (the thick sheet's own difference, per law)
SOLID_DIFFERENCE = {"mooney-rivlin": 0.013, "gent": 0.047, "yeoh": 0.069, "ogden": 0.0014,
                    "neo-hookean": 0.052}


def _each_law():
    """One sheet of every registered law (its defaults), and neo-Hookean."""
    from membrane.materials import MATERIALS, NeoHookean
    return [cls.example()[0] for cls in MATERIALS.values()] + [NeoHookean()]


@pytest.mark.parametrize("material", _each_law(), ids=lambda m: m.spec().split(":")[0])
def test_every_law_crosschecks(material):
    """Each law's solid form builds, solves and is that law (Gent's once
    failed on a tensortrax function that had moved, reported as a
    convergence failure). The same non-dimensional load for each law's
    defaults on the default sheet (4 kPa and 50 g at Mooney-Rivlin's
    modulus, scaled by the law's), no validity warning, 2 elements through
    the thickness: the solid's mid-surface lies within 10 % of membrane
    theory's by each law's own measured difference plus 2 % (the mesh's
    0.9 %, 2 against 4 elements, and as much again). Measured 2026-12-21 on
    these 2 elements (SOLID_DIFFERENCE); on 4 elements 2026-12-17: 0.3 %
    (Ogden) to 6.1 % (Yeoh), the thick sheet's own difference. A solid form
    off by 25 % in its modulus moves h0 by 10.7 % (Mooney-Rivlin), past
    every law's bound."""
    scale = material.modulus / 8045.0
    p, f = 4e3 * scale, 0.05 * GRAVITY * scale
    m = Membrane(material=material)
    eq = m.solve(p, f)
    assert not eq.warnings, eq.warnings
    fe = solve_solid(m, p, f, 2)
    bound = SOLID_DIFFERENCE[material.spec().split(":")[0]] + 0.02
    assert fe.mid_height == pytest.approx(eq.height, rel=bound), material.describe()
    assert fe.force == pytest.approx(f, rel=2e-4)


def test_a_broken_dependency_is_not_reported_as_a_convergence_failure(monkeypatch):
    """The step loop catches the solver's own failures only: an AttributeError
    (a function a dependency moved) comes out as itself."""
    import tensortrax.math as tm
    monkeypatch.delattr(tm.linalg, "det")
    from membrane import Gent
    with pytest.raises(AttributeError):
        solve_solid(Membrane(material=Gent.example()[0]), 4e3, 0.05 * GRAVITY, 2)


def test_a_diverging_newton_solve_is_given_up_early(monkeypatch):
    """The whole 12 kPa in one step from a flat sheet on one element through: Newton's
    residual grows past DIVERGED_GROWTH times its first within a few iterations and the solve
    is given up there (a step subdivides after it), not run on to NEWTON_MAXITER; without the
    guard the same step runs to felupe's own iteration limit."""
    from membrane.applications import solid_fe
    fem = solid_fe.require_felupe()
    m = Membrane()

    def one_step():
        model = solid_fe._Model(fem, m, 1, solid_fe.radial_elements(m.radius, m.thickness, 1))
        model._newton(11.26, 12e-3)

    with pytest.raises(SolverError, match="diverging"):
        one_step()
    monkeypatch.setattr(solid_fe, "DIVERGED_GROWTH", math.inf)
    with pytest.raises(ValueError, match="Maximum number of iterations"):
        one_step()
