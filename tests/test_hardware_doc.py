"""docs/hardware.md's commands as written, on the simulated rig: calibrate
(tare and height, then the span with a mass on the load cell), stream on
the calibrated profile, and the page's try-it pair. Only the port differs
(/dev/ttyUSB0 and the fixed 5020 are a free socket here, as parallel
tests need)."""
import os
import re
import shlex
import shutil
import subprocess
import sys
import urllib.request

import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli
from sim_helpers import regulator_sim

pytestmark = pytest.mark.slow


def _commands():
    """The page's commands in order: continuation lines joined, comments and a
    trailing & dropped."""
    text = open(os.path.join(ROOT, "docs", "hardware.md")).read()
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.split("#")[0].strip().rstrip("&").strip()
            if line.startswith("membrane-actuator "):
                commands.append(shlex.split(line)[1:])
    return commands


def _on(command, port):
    """The command with its port replaced by ``port``."""
    out = list(command)
    out[out.index("--port") + 1] = port
    return out


def _sim_args(command):
    """A regulator-sim command of the page, less its port (a free one instead)."""
    out = list(command[1:])
    i = out.index("--port")
    del out[i:i + 2]
    return out + ["--port", "socket://127.0.0.1:0"]


def test_the_hardware_page_runs_as_written(tmp_path):
    commands = _commands()
    kinds = [c[0] for c in commands]
    assert kinds == ["calibrate", "calibrate", "stream", "regulator-sim", "stream", "stream"], \
        kinds
    tare, span, rig_stream, sim, try_it, watched = commands
    # the live view's example is the try-it stream watched: the try-it runs with its view
    # (on a free port, as parallel tests need), and its page is fetched while it streams
    assert watched == try_it + ["--view"], watched
    scene = rig_stream[rig_stream.index("--scene") + 1]
    shutil.copy(os.path.join(ROOT, "devices", "generic_aio_rig.toml"), tmp_path / "rig.toml")
    rig = ["--rig", scene]  # the stage resting at the scene's start, 5 mm: the tare's height
    with regulator_sim(*_sim_args(["regulator-sim", *rig, "--port", "x"])) as (port, _):
        out = run_cli(*_on(tare, port), cwd=tmp_path)
        assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / "rig.calibrated.toml").exists()
    with regulator_sim(*_sim_args(["regulator-sim", *rig, "--calibration-mass-g", 200,
                                   "--port", "x"])) as (port, _):
        out = run_cli(*_on(span, port), cwd=tmp_path)
        assert out.returncode == 0, out.stdout + out.stderr
    # the rig's stream and the try-it pair at once (each on its own simulator):
    # both stream in real time, and side by side they take the time of one
    with regulator_sim(*_sim_args(["regulator-sim", *rig, "--port", "x"])) as (port, _), \
            regulator_sim(*_sim_args(sim)) as (other, _):
        trying = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"),
                                   *_on(watched, other), "127.0.0.1:0"], cwd=tmp_path,
                                  text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        said = []
        while not said or not said[-1].startswith("live view: "):  # its address, once up
            said.append(trying.stderr.readline())
            assert said[-1], "".join(said)
        url = said[-1].split(": ", 1)[1].strip()
        assert url.startswith("http://127.0.0.1:"), url
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200 and b"vent now" in page.read()
        out = run_cli(*_on(rig_stream, port), cwd=tmp_path, timeout=600)
        tried_out, tried_err = trying.communicate(timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    length = float(re.search(r"scene \S+: .* = (\d+) s", out.stdout).group(1))
    assert length < 60  # the page's try-it is under a minute of streaming
    assert (tmp_path / "run.png").exists() and len(pd.read_parquet(tmp_path / "run.parquet"))
    assert trying.returncode == 0, tried_out + tried_err
    frame = pd.read_parquet(tmp_path / "rig.parquet")
    assert frame.t_s.iloc[-1] == pytest.approx(length, abs=0.1)
