"""Shipped data by name: every option that reads a data file also takes the
name of a shipped one where no file of that path exists, and `data` lists
what ships, one line each. Run from an empty folder, as a wheel user would
(tests/test_wheel.py runs the same names from an installed wheel)."""
import json
import os

import pytest

from cli_helpers import ROOT, run_cli

SHIPPED = {"scenes": ".toml", "tables": ".parquet", "examples": None, "devices": ".toml"}


def _on_disk():
    names = set()
    for kind, ext in SHIPPED.items():
        for f in os.listdir(os.path.join(ROOT, kind)):
            if (ext is None and f.endswith((".csv", ".toml"))) or (ext and f.endswith(ext)):
                names.add((kind, os.path.splitext(f)[0]))
    return names


@pytest.mark.nojit
def test_data_lists_every_shipped_file_once():
    rows = json.loads(run_cli("data", "--json").stdout)
    assert {(r["kind"], r["name"]) for r in rows} == _on_disk()
    assert len(rows) == len(_on_disk()) >= 18
    for r in rows:
        assert os.path.isfile(r["path"]) and 10 < len(r["description"]) <= 130, r
        assert "issue" not in r["description"] and "cli.py" not in r["description"], r
    text = run_cli("data").stdout
    for r in rows:  # one line each, name first
        assert sum(line.split()[:1] == [r["name"]] for line in text.splitlines()) == 1, r


@pytest.mark.nojit
@pytest.mark.parametrize("args, needle", [
    (["table-info", "default"], "(checked)"),
    (["table-info", "tables/default.parquet"], "(checked)"),  # the path the docs write
    # (fit's data by name and by the docs' path, a replay's scene by name: the
    # README's and the guide's commands, which tests/test_readme.py runs from
    # an empty folder)
])
def test_names_work_from_an_empty_folder(tmp_path, args, needle):
    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert needle in proc.stdout


def test_a_material_file_by_name_is_the_shipped_file(tmp_path):
    by_name = run_cli("solve", "--material-file", "ecoflex0030_gent", "--pressure-kpa", 3,
                      "--force-n", 0.5, "--json", cwd=tmp_path)
    by_path = run_cli("solve", "--material-file",
                      os.path.join(ROOT, "examples", "ecoflex0030_gent.toml"), "--pressure-kpa",
                      3, "--force-n", 0.5, "--json")
    assert by_name.returncode == 0, by_name.stderr
    assert json.loads(by_name.stdout) == json.loads(by_path.stdout)


@pytest.mark.nojit
def test_a_file_of_that_name_wins_over_the_shipped_one(tmp_path):
    """The user's own file in the working folder is read, not the shipped
    one it shares a name with (this one has no run.name, and says so)."""
    (tmp_path / "exp2_ideal.toml").write_text("[run]\nrate_hz = 5\n")
    proc = run_cli("replay", "--scene", "exp2_ideal.toml", cwd=tmp_path)
    assert proc.returncode == 2 and "run.name: missing" in proc.stderr, proc.stderr


@pytest.mark.nojit
@pytest.mark.parametrize("args, option", [
    (["replay", "--scene", "exp2_nosuch"], "--scene"),
    (["table-info", "nosuch"], "file"),
    (["fit", "--law", "gent", "--uniaxial", "nosuch"], "--uniaxial"),
])
def test_an_unknown_name_is_one_line_and_exit_2(tmp_path, args, option):
    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    [line] = proc.stderr.strip().splitlines()
    assert option in line and repr(args[-1]) in line and "data command lists" in line
