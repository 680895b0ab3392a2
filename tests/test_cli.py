"""`python cli.py solve` as a user runs it: real processes."""
import math
import sys

import pandas as pd
import pytest

from cli_helpers import run_cli, run_json, error_lines
from membrane import GRAVITY, Membrane

KEYS = {"height_mm", "plate_height_mm", "pressure_kpa", "force_n", "stretch0",
        "contact_radius_mm", "contact_radius_deformed_mm", "volume_mm3", "lifted", "material",
        "contact", "branch", "warnings"}


def test_solve_json_matches_the_api():
    out = run_json("solve", "--pressure-kpa", 5, "--mass-g", 100)
    assert set(out) == KEYS
    eq = Membrane().solve(5e3, 0.1 * GRAVITY)  # --mass-g: standard gravity
    assert out["height_mm"] == pytest.approx(eq.height * 1e3, rel=1e-12)
    assert out["contact_radius_mm"] == pytest.approx(eq.contact_radius * 1e3, rel=1e-12)
    assert out["volume_mm3"] == pytest.approx(eq.volume * 1e9, rel=1e-12)
    assert out["lifted"] is True and out["force_n"] == pytest.approx(0.1 * GRAVITY, rel=1e-12)


def test_three_modes_agree():
    load = run_json("solve", "--pressure-kpa", 8, "--force-n", 1.5)
    inverse = run_json("solve", "--height-mm", load["height_mm"], "--force-n", 1.5)
    plate = run_json("solve", "--height-mm", load["height_mm"], "--pressure-kpa", 8)
    assert inverse["pressure_kpa"] == pytest.approx(8.0, rel=1e-8)
    assert plate["force_n"] == pytest.approx(1.5, rel=1e-8)


def test_membrane_options():
    small = run_json("solve", "--pressure-kpa", 5, "--mass-g", 100, "--radius-mm", 10,
                     "--thickness-mm", 1.5, "--c1", 9000, "--c2", 4000)
    eq = Membrane(0.010, 0.0015).__class__(
        0.010, 0.0015, __import__("membrane").MooneyRivlin(9000, 4000)).solve(5e3, 0.1 * GRAVITY)
    assert small["height_mm"] == pytest.approx(eq.height * 1e3, rel=1e-12)


def test_readable_summary_and_flat_state():
    proc = run_cli("solve", "--pressure-kpa", 1, "--mass-g", 100)
    assert proc.returncode == 0
    assert "flat (not lifted)" in proc.stdout
    out = run_json("solve", "--pressure-kpa", 1, "--mass-g", 100)
    assert out["lifted"] is False and out["height_mm"] == 0.0


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_profile_file(tmp_path, suffix):
    path = tmp_path / f"shape{suffix}"
    proc = run_cli("solve", "--pressure-kpa", 6, "--force-n", 1, "--profile", path,
                   "--profile-points", 101)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
    assert {"x", "rho", "eta", "l1", "l2", "T1", "T2"} <= set(frame.columns)
    assert frame.x.iloc[-1] == pytest.approx(0.015) and abs(frame.eta.iloc[-1]) < 1e-12
    assert not list(tmp_path.glob(".tmp-*"))  # nothing half-written left behind


@pytest.mark.parametrize("args, needle", [
    (["--pressure-kpa", "nan", "--force-n", 1], "--pressure-kpa nan"),
    (["--pressure-kpa", "inf", "--force-n", 1], "--pressure-kpa inf"),
    (["--pressure-kpa", -2, "--force-n", 1], "--pressure-kpa -2.0"),
    (["--height-mm", 5, "--mass-g", -10], "--mass-g -10.0"),
    (["--pressure-kpa", 5], "exactly two"),
    (["--pressure-kpa", 5, "--force-n", 1, "--height-mm", 3], "exactly two"),
    (["--pressure-kpa", 5, "--force-n", 1, "--mass-g", 100], "not both"),
    (["--height-mm", 400, "--force-n", 1], "out of reach"),
    (["--pressure-kpa", 5, "--force-n", 1, "--radius-mm", 0], "--radius-mm 0.0"),
    (["--pressure-kpa", 5, "--force-n", 1, "--rtol", 1], "--rtol 1.0"),
    (["--pressure-kpa", 5, "--force-n", 1, "--profile", "shape.txt"], ".csv or .parquet"),
    (["--pressure-kpa", "five", "--force-n", 1], "invalid float value"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    proc = run_cli("solve", *args)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert needle in lines[-1], proc.stderr
    assert lines[-1].startswith("cli.py")


def test_limit_point_message():
    proc = run_cli("solve", "--pressure-kpa", 4.2, "--force-n", 0, "--c2", 0)
    assert proc.returncode == 2 and "limit point" in proc.stderr
    [line] = error_lines(proc.stderr)
    assert math.isfinite(float(line.split("about ")[1].split(" Pa")[0]))


def test_an_escaping_exception_is_one_line_and_exit_3(monkeypatch, capsys):
    """The last guard: a bug (here a command that raises) names the command,
    says 'internal error', exit status 3; the traceback only under --debug."""
    from membrane_actuator.cli import main, stack

    def broken(args):
        raise RuntimeError("a bug")
    monkeypatch.setattr(stack, "run", broken)
    monkeypatch.setattr(sys, "argv", ["cli.py"])  # the program name the user typed
    assert main(["stack", "--masses-g", "100", "--pressure-kpa", "5"]) == 3
    err = capsys.readouterr().err
    assert err.strip() == ("cli.py stack: internal error: RuntimeError: a bug (--debug shows "
                           "the traceback)")
    assert main(["stack", "--masses-g", "100", "--pressure-kpa", "5", "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: a bug" in err
