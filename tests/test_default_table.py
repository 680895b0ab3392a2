"""The default table is the shipped one unless the user says otherwise.

`table` without --out writes to the working folder and leaves every other
command's default alone; `--as-default` makes the user's own default, which
`table-info default` and `data` name; no command writes a shipped file.
(From a wheel: tests/test_wheel.py. Over the whole suite: conftest.py's
session check of every shipped file's hash.)"""
import json
import os

from cli_helpers import run_cli
from conftest import ROOT, _shipped_hashes


def _fresh_home(tmp_path):
    """A user with an empty home folder and no data folder set."""
    home = tmp_path / "home"
    home.mkdir()
    return {"HOME": home, "MEMBRANE_ACTUATOR_DATA": "", "XDG_DATA_HOME": ""}


def _default_info(env, cwd):
    out = run_cli("table-info", "default", "--json", env=env, cwd=cwd)
    assert out.returncode == 0, out.stderr
    meta = json.loads(out.stdout)
    return (meta["grid"]["force"]["count"], meta["grid"]["inner"]["count"],
            meta["content_sha256"])


def test_a_table_without_out_goes_to_the_working_folder_and_changes_no_default(tmp_path):
    from membrane import load_table
    shipped = load_table(os.path.join(ROOT, "tables", "default.parquet")).metadata
    before = _shipped_hashes()
    env, work = _fresh_home(tmp_path), tmp_path / "work"
    work.mkdir()
    out = run_cli("table", "--h-count", 21, "--f-count", 11, env=env, cwd=work)
    assert out.returncode == 0, out.stderr
    assert (work / "inverse.parquet").exists() and "wrote inverse.parquet" in out.stdout
    assert _shipped_hashes() == before
    assert not any((tmp_path / "home").rglob("*.parquet"))  # nothing in the home folder
    assert _default_info(env, work) == (161, 201, shipped["content_sha256"])
    text = run_cli("table-info", "default", env=env, cwd=work).stdout
    assert "default       yes: the shipped table" in text


def test_as_default_sets_the_users_own_and_deleting_it_goes_back(tmp_path):
    env, work = _fresh_home(tmp_path), tmp_path / "work"
    work.mkdir()
    out = run_cli("table", "--h-count", 21, "--f-count", 11, "--as-default", env=env, cwd=work)
    assert out.returncode == 0, out.stderr
    mine = tmp_path / "home" / ".local" / "share" / "membrane-actuator" / "default.parquet"
    assert mine.exists() and "now the default table" in out.stderr
    assert _default_info(env, work)[:2] == (11, 21)
    assert "your own" in run_cli("table-info", "default", env=env, cwd=work).stdout
    listed = json.loads(run_cli("data", "--json", env=env, cwd=work).stdout)
    names = {r["name"]: r["path"] for r in listed if r["kind"] == "tables"}
    assert names["default"] == str(mine) and "default (shipped)" in names
    mine.unlink()
    assert _default_info(env, work)[:2] == (161, 201)


def test_no_command_writes_a_shipped_file(tmp_path):
    before = _shipped_hashes()
    for args in (["table", "--h-count", 6, "--f-count", 5, "--out", "tables/default.parquet"],
                 ["table", "--h-count", 6, "--f-count", 5, "--out",
                  os.path.join(ROOT, "tables", "new.parquet")],
                 ["table", "--as-default", "--out", tmp_path / "t.parquet"],
                 ["solve", "--pressure-kpa", 5, "--mass-g", 100, "--profile",
                  os.path.join(ROOT, "scenes", "p.csv")]):
        out = run_cli(*args)
        assert out.returncode == 2 and "Traceback" not in out.stderr, (args, out.stderr)
        assert "--out" in out.stderr or "--profile" in out.stderr or "--as-default" in out.stderr
    assert _shipped_hashes() == before
