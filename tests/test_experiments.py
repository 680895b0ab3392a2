"""Issue 6: the stack, the paper's figures with docs/validation.md, and the
accuracy-against-time report."""
import json
import math

import pytest

from cli_helpers import run_cli
from membrane import GRAVITY, PAPER_GRAVITY, Membrane
from membrane.applications.stack import Stack


def test_stack_json_matches_direct_solves():
    out = run_cli("stack", "--masses-g", "200,220,240", "--pressure-kpa", 15, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    m = Membrane()
    direct = [m.solve(15e3, g * 1e-3 * GRAVITY).height * 1e3 for g in (200, 220, 240)]
    assert data["heights_mm"] == pytest.approx(direct, rel=1e-12)
    assert data["total_height_mm"] == pytest.approx(sum(direct), rel=1e-12)
    assert data["heights_mm"][0] > data["heights_mm"][1] > data["heights_mm"][2]


def test_stack_generalises():
    one = Stack([1.0]).solve(8e3)
    assert one.total_height == Membrane().solve(8e3, 1.0).height
    mixed = Stack([0.5, 1.0], membranes=[Membrane(radius=0.010), Membrane()])
    state = mixed.solve(6e3)
    assert state.heights[0] == Membrane(radius=0.010).solve(6e3, 0.5).height
    stack = Stack.from_masses([0.2, 0.22, 0.24], gravity=PAPER_GRAVITY)
    assert stack.p_min() == pytest.approx(0.2 * PAPER_GRAVITY / (math.pi * 0.015 ** 2))
    below = stack.solve(stack.p_min() * 0.999)
    assert below.total_height == 0.0
    above = stack.solve(stack.p_min() * 1.05)  # only the top stage lifts first
    assert above.heights[0] > 0 and above.heights[1] == above.heights[2] == 0.0


@pytest.mark.parametrize("args, needle", [
    (["--masses-g", "200,-5", "--pressure-kpa", 5], "-5.0"),
    (["--masses-g", "200,abc", "--pressure-kpa", 5], "comma list"),
    (["--masses-g", "200", "--pressure-kpa", -1], "--pressure-kpa -1.0"),
    (["--masses-g", "200"], "--pressure-kpa is required"),
])
def test_stack_bad_input(args, needle):
    out = run_cli("stack", *args)
    assert out.returncode == 2 and needle in out.stderr and "Traceback" not in out.stderr


def test_figures_and_validation_report(tmp_path):
    doc = tmp_path / "validation.md"
    out = run_cli("figures", "--quick", "--out", tmp_path / "figs", "--doc", doc)
    assert out.returncode == 0, out.stderr
    text = doc.read_text()
    # the report quotes every number the paper states (the report's own
    # constants: a check of the report, not of the model; the model against
    # the paper's measurements, with bounds, is tests/test_paper.py)
    for number in ("2.98", "1.41", "5.34", "2.56", "3.23", "51.23", "12.84", "22.47"):
        assert number in text
    m = Membrane()
    total = sum(m.solve(15e3, g * 1e-3 * PAPER_GRAVITY).height for g in (200, 220, 240)) * 1e3
    assert f"{total:.2f} mm" in text
    assert f"{0.1 * PAPER_GRAVITY / (math.pi * 0.01 ** 2) / 1e3:.2f} kPa" in text  # 10 mm, 100 g
    assert "Misprints" in text and "rhoG = l0 xG" in text
    for png in ("fig3c_height_pressure.png", "fig3b_profiles.png", "fig6b_surface.png",
                "fig6c_stack.png"):
        assert (tmp_path / "figs" / png).stat().st_size > 5000


@pytest.mark.slow
def test_accuracy_report(tmp_path):
    from membrane_actuator.studies.accuracy import report
    solver_rows, table_rows, text = report(str(tmp_path), quick=True)
    by_rtol = {}
    for r in solver_rows:
        by_rtol.setdefault(r["rtol"], []).append(r["h0_rel_error"])
    worst = {k: max(v) for k, v in by_rtol.items()}
    tols = sorted(worst)
    assert worst[tols[0]] < 1e-3 * worst[tols[-1]]  # accuracy follows the tolerance
    assert worst[1e-9] < 1e-8  # the default's promise
    assert table_rows[1]["p0_max_rel_error"] < table_rows[0]["p0_max_rel_error"]
    assert "## The defaults" in text
    assert "| 5 kPa, 0.981 N |" in text and "oracle h0" in text
    assert (tmp_path / "solver_pareto.png").exists() and (tmp_path / "table_pareto.png").exists()
