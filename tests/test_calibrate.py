"""calibrate (issue 27, item 5): a rig's sensors from its own readings, into a
copy of the device profile, against the simulated rig (no noise: the
figures are exact to a count)."""
import pytest

from cli_helpers import run_cli
from controller.link.register_map import load_profile
from membrane_actuator.shipped import find
from sim_helpers import regulator_sim

RIG = find("generic_aio_rig", "devices")
STILL = """[run]
name = "still"
trials = 1
[trajectory]
h_start_mm = 6.0
h_turn_mm = 12.0
trial_s = 4.0
[targets]
force_n = [1.0]
"""


def _profile(tmp_path, **lines):
    """The shipped rig profile with some lines replaced (key: (old, new))."""
    text = open(RIG).read()
    for old, new in lines.values():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "still.toml"
    path.write_text(STILL)
    return path


def test_tare_and_height_then_span(tmp_path, scene):
    """A profile off in all three (force zero 50 mN low, span twice too large,
    height 1 mm low): the tare and the height offset come back to the
    module's own 0 and 6 mm; the span from 100 g (0.981 N, 981 counts) to
    1e-3 N per count within a count's part (1/981). The user's file is never
    written; the copy keeps its comments."""
    mine = _profile(tmp_path,
                    force=("offset = 0.0           # N at 0 V", "offset = -0.05         # N at 0 V"),
                    scale=("scale = 1e-3           # N per count", "scale = 2e-3           # N per count"),
                    fmax=("max = 10.0", "max = 20.0"),
                    height=("offset = 0.0           # m at 0 V", "offset = -0.001         # m at 0 V"))
    before = mine.read_text()
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--ideal",
                       "--rig", scene) as (port, _):
        out = run_cli("calibrate", "--protocol", "modbus", "--port", port, "--device-profile",
                      mine, "--tare", "--height-mm", 6, "--reads", 5, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert mine.read_text() == before
    copy = tmp_path / "mine.calibrated.toml"
    tared = load_profile(copy)
    assert tared.sensor("force").offset == 0.0  # vented, bare: 0 counts
    assert tared.sensor("height").offset == pytest.approx(0.0, abs=1e-12)  # 2400 counts
    text = copy.read_text()
    assert "offset = 0         # N at 0 V (the tare sets it)" in text, text  # its comment kept
    assert "# channel 3" in text and text.startswith("# calibrated from mine.toml on ")
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--ideal",
                       "--rig", scene, "--calibration-mass-g", 100) as (port, _):
        out = run_cli("calibrate", "--protocol", "modbus", "--port", port, "--device-profile",
                      copy, "--span-mass-g", 100, "--reads", 5, "--out", tmp_path / "final.toml")
    assert out.returncode == 0, out.stdout + out.stderr
    scale = load_profile(tmp_path / "final.toml").sensor("force").scale
    assert scale == pytest.approx(0.1 * 9.80665 / 981) and scale == pytest.approx(1e-3, rel=1e-3)


@pytest.mark.parametrize("args, needle", [
    (["--tare", "--span-mass-g", "100"], "tare first, then the span"),
    ([], "give --tare, --span-mass-g or --height-mm"),
    (["--span-mass-g", "-1"], "--span-mass-g"),
    (["--tare", "--device-profile", "generic_ao"], "no [inputs.force] to calibrate"),
    (["--height-mm", "5", "--out", "x.json"], "--out 'x.json': the file must end in .toml"),
])
def test_bad_calibrations_exit_2(args, needle):
    out = run_cli("calibrate", "--protocol", "modbus", "--port", "socket://127.0.0.1:9", *args)
    assert out.returncode == 2 and needle in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_calibrate_then_stream_over_modbus_tcp(tmp_path, scene):
    """The whole rig path over Modbus TCP (issue 35): the simulated module
    with its rig on tcp://, calibrated (tare and height), then streamed on
    with the calibrated copy: the stage holds the plate at 6 mm while the
    scene settles, and the load cell reads the 1 N the open loop commands
    (the table's inverse at the measured height, against the model's own
    force at the pressure read back)."""
    import pandas as pd
    log = tmp_path / "run.parquet"
    with regulator_sim("--protocol", "modbus", "--port", "tcp://127.0.0.1:0", "--ideal",
                       "--rig", scene) as (port, _):
        assert port.startswith("tcp://")
        out = run_cli("calibrate", "--protocol", "modbus", "--port", port, "--tare",
                      "--height-mm", 6, "--reads", 5, "--out", tmp_path / "rig.toml")
        assert out.returncode == 0, out.stdout + out.stderr
        out = run_cli("stream", "--protocol", "modbus", "--port", port, "--sensors",
                      "--device-profile", tmp_path / "rig.toml", "--force-n", 1,
                      "--duration-s", 1, "--rate-hz", 20, "--log", log)
    assert out.returncode == 0, out.stdout + out.stderr
    frame = pd.read_parquet(log)
    assert (frame.height_m - 6e-3).abs().max() <= 3e-6
    assert (frame.force_n.iloc[1:] - 1.0).abs().max() < 0.01, frame.force_n.describe()
