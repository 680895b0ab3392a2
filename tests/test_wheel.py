"""The built wheel works on its own: installed (not editable) into a fresh
virtual environment, run from another folder, it solves, reads its shipped
table, replays a short scene, and writes nothing into the installation. It
installs three top-level names, no generic one."""
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from conftest import JIT_DISABLED, ROOT
from test_readme import _readme_cli_commands

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(JIT_DISABLED, reason="builds and installs; JIT run only")]

SHORT_SCENE = """
[run]
name = "wheel"
rate_hz = 5
trials = 1
settle_s = 1
[trajectory]
trial_s = 4
[targets]
force_n = [1.0]
"""


def _run(args, **kw):
    proc = subprocess.run(args, capture_output=True, text=True, timeout=900, **kw)
    assert proc.returncode == 0, f"{args}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _version():
    """The one version source, read as setuptools reads it (no import)."""
    text = open(os.path.join(ROOT, "membrane", "_version.py")).read()
    return text.split('__version__ = "')[1].split('"')[0]


def _tree(folder):
    return sorted(os.path.relpath(os.path.join(d, f), folder)
                  for d, _, files in os.walk(folder) for f in files)


def test_wheel_installs_and_runs_from_elsewhere(tmp_path):
    # built from a copy, so that setuptools' build/ folder never lands in the checkout
    source = tmp_path / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", ".ci-venv", "build", "dist", "*.egg-info", "__pycache__", "out",
        ".pytest_cache", ".hypothesis", "*.chunks"))
    dist = tmp_path / "dist"
    # no build isolation: setuptools and wheel come with the test extra, so no network
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
          "-w", str(dist), str(source)], cwd=tmp_path)
    [wheel] = list(dist.glob("membrane_actuator-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        tops = {n.split("/")[0] for n in z.namelist() if ".dist-info/" not in n}
    assert tops == {"membrane", "controller", "membrane_actuator"}, tops
    venv = tmp_path / "fresh"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q",
          str(wheel)])
    site = _run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
                ).stdout.strip()
    # the dependencies come from this environment's site-packages (a .pth adds the
    # folder itself, not the .pth files in it, so the editable checkout stays out)
    with open(os.path.join(site, "deps.pth"), "w") as fh:
        fh.write(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env["MEMBRANE_ACTUATOR_DATA"] = str(tmp_path / "userdata")
    # the kernels as plain Python: what this test is for is the installed
    # package (its data, its entry point, that it writes nothing into the
    # installation), and compiling every kernel afresh for a new install path
    # was about two of this suite's fifteen minutes; the same code compiled
    # runs in every other test, and the nojit subset runs it as Python too
    env["NUMBA_DISABLE_JIT"] = "1"
    where = _run([str(py), "-c", "import membrane, controller, membrane_actuator; "
                  "from membrane_actuator.data_paths import default_table_path as d; "
                  "from membrane import cold_start as c; "
                  "print(membrane.__file__); print(d()); print(c._shipped()[1].size)"],
                 cwd=work, env=env).stdout.split()
    assert where[0].startswith(site) and where[1].startswith(site), where
    assert int(where[2]) > 10000  # the cold-start surface is shipped and read
    shipped = where[1]
    before = _tree(site)
    exe = str(venv / "bin" / "membrane-actuator")
    out = _run([exe, "solve", "--pressure-kpa", "5", "--mass-g", "100"], cwd=work, env=env)
    assert "5.01293 mm" in out.stdout  # 100 g at standard gravity
    out = _run([exe, "--version"], cwd=work, env=env)
    assert out.stdout.strip() == f"membrane-actuator {_version()}"
    bad = subprocess.run([exe, "solve", "--pressure-kpa", "-1", "--mass-g", "1"], cwd=work,
                         env=env, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and bad.stderr.startswith("membrane-actuator solve: error: ")
    out = _run([exe, "table-info", shipped], cwd=work, env=env)
    assert "(checked)" in out.stdout and "201" in out.stdout
    (work / "short.toml").write_text(SHORT_SCENE)
    out = _run([exe, "replay", "--scene", "short.toml", "--out", "out"], cwd=work, env=env)
    assert "hysteresis" in out.stdout and (work / "out" / "summary.json").exists()
    # the shipped scene by default, through the same entry point as cli.py
    out = _run([str(py), "-c", "from membrane_actuator.data_paths import scene_path; "
                "print(scene_path('exp2_paper.toml'))"], cwd=work, env=env)
    assert os.path.exists(out.stdout.strip())
    # shipped data by name, from the installation (tests/test_data.py: the same in a checkout)
    out = _run([exe, "data", "--json"], cwd=work, env=env)
    listed = {(r["kind"], r["name"]): r["path"] for r in json.loads(out.stdout)}
    assert ("examples", "ecoflex0030_uniaxial") in listed and ("scenes", "exp2_ideal") in listed
    assert all(p.startswith(site) for p in listed.values()), listed
    out = _run([exe, "table-info", "default"], cwd=work, env=env)
    assert "(checked)" in out.stdout
    # shipped names in Python, as the command line takes them
    out = _run([str(py), "-c", "from membrane import load_table; "
                "from controller.replay.scene import load_scene; "
                "from controller.link.register_map import load_profile; "
                "print(load_table('default').shape, load_scene('exp2_ideal').run.name, "
                "len(load_profile('generic_aio_rig').sensors))"], cwd=work, env=env)
    assert out.stdout.split() == ["(161,", "201)", "exp2_ideal", "2"], out.stdout
    # an array (issue 41's package in the wheel): the shipped gripper and its schedule
    out = _run([str(py), "-c", "from controller.array.profile import load_array; "
                "from controller.array.schedule import ArraySchedule; "
                "import controller.array.stream, controller.array.sim, "
                "membrane_actuator.array_tables; a = load_array('gripper3_rig'); "
                "from membrane_actuator.data_paths import find; "
                "from controller.array.schedule import load_schedule; "
                "print(a.names, ArraySchedule.from_csv(find('gripper3_grasp', 'examples'), "
                "a).duration, load_schedule(find('gripper3_scenes', 'examples'), a).duration)"],
               cwd=work, env=env)
    # (the scenes' schedule names a shipped scene: found in the wheel's data)
    assert out.stdout.strip() == "('thumb', 'index', 'middle') 8.0 25.05", out.stdout
    # the live view's page ships in the wheel (issue 42: nothing it loads from elsewhere)
    out = _run([str(py), "-c", "from membrane_actuator.view.server import LiveView; "
                "v = LiveView('127.0.0.1', 0); print(len(v.page()[0]) > 4000); v.finish(0)"],
               cwd=work, env=env)
    assert out.stdout.strip() == "True", out.stdout
    # a table without --out lands in the working folder; the default stays the shipped one
    _run([exe, "table", "--h-count", "3", "--f-count", "2"], cwd=work, env=env)
    assert (work / "inverse.parquet").exists()
    out = _run([exe, "table-info", "default"], cwd=work, env=env)
    assert "yes: the shipped table" in out.stdout and "x 201" in out.stdout
    assert not os.path.exists(tmp_path / "userdata" / "default.parquet")
    out = _run([exe, "fit", "--law", "gent", "--uniaxial", "ecoflex0030_uniaxial"], cwd=work,
               env=env)
    assert "r2 = 0.98" in out.stdout
    out = _run([str(py), "-c", "from membrane_actuator.data_paths import find; "
                "print(find('scenes/exp2_ideal.toml', 'scenes'))"], cwd=work, env=env)
    assert out.stdout.strip() == listed[("scenes", "exp2_ideal")]
    # the README's commands as written, in this empty folder; a replay and a
    # design take minutes as plain Python, so those two run compiled from an
    # empty folder in tests/test_readme.py, and here only their data resolve
    readme = [c for c in _readme_cli_commands() if c[0] not in ("replay", "design")]
    assert len(readme) >= 3
    for command in readme:
        _run([exe, *command], cwd=work, env=env)
    _compile_notices(exe, work, env, tmp_path / "numba-cache")
    after = [f for f in _tree(site) if "__pycache__" not in f]
    assert after == [f for f in before if "__pycache__" not in f]  # nothing written there


def _compile_notices(exe, work, env, cache):
    """Compiled, on an empty numba cache, from the installed wheel (issue 39):
    the first solve says in one line on stderr that it compiles, its JSON on
    stdout stays clean, the second says nothing; a later command's first
    compile (the inverse solve) says so too, once."""
    env = {k: v for k, v in env.items() if k != "NUMBA_DISABLE_JIT"}
    env["NUMBA_CACHE_DIR"] = str(cache)
    first = _run([exe, "solve", "--pressure-kpa", "5", "--mass-g", "100", "--json"], cwd=work,
                 env=env)
    assert first.stderr.startswith("membrane-actuator solve: compiling the solver for this "
                                   "processor, once: about"), first.stderr
    assert len(first.stderr.strip().splitlines()) == 1
    assert json.loads(first.stdout)["height_mm"] > 0
    again = _run([exe, "solve", "--pressure-kpa", "5", "--mass-g", "100", "--json"], cwd=work,
                 env=env)
    assert again.stderr == "" and json.loads(again.stdout) == json.loads(first.stdout)
    inverse = _run([exe, "solve", "--height-mm", "10", "--force-n", "1"], cwd=work, env=env)
    assert inverse.stderr.strip().splitlines() == [
        "membrane-actuator solve: compiling the inverse solve for this processor, once: "
        "about 3 s (mooney-rivlin, frictionless; numba's cache keeps it)"]
    assert _run([exe, "solve", "--height-mm", "12", "--force-n", "1"], cwd=work,
                env=env).stderr == ""
