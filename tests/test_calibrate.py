"""calibrate (issue 27, item 5): a rig's sensors from its own readings, into a
copy of the device profile, against the simulated rig (its sensors with two
counts of noise, as live inputs have: the figures are exact to the noise's
mean over the reads, a count)."""
import pytest

from cli_helpers import run_cli, error_lines
from controller.link.register_map import load_profile
from membrane_actuator.data_paths import find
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
[effects.force_noise]
sigma_n = 0.002
[effects.position_noise]
sigma_m = 5e-6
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
    # vented, bare: 0 N reads 0 counts, the noise clipped at the register's 0
    assert tared.sensor("force").offset == pytest.approx(0.0, abs=2e-3 * 2)
    # 6 mm reads 2400 counts: the offset within a count and a half of 0
    assert tared.sensor("height").offset == pytest.approx(0.0, abs=2.5e-6 * 1.5)
    text = copy.read_text()
    assert "         # N at 0 V (the tare sets it)" in text, text  # its comment kept
    assert "# channel 3" in text and text.startswith("# calibrated from mine.toml on ")
    with regulator_sim("--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--ideal",
                       "--rig", scene, "--calibration-mass-g", 100) as (port, _):
        out = run_cli("calibrate", "--protocol", "modbus", "--port", port, "--device-profile",
                      copy, "--span-mass-g", 100, "--reads", 5, "--out", tmp_path / "final.toml")
    assert out.returncode == 0, out.stdout + out.stderr
    final = load_profile(tmp_path / "final.toml").sensor("force")
    # 100 g is 981 counts above the tared zero, to the noise's mean (a count)
    zero = -tared.sensor("force").offset / 2e-3
    assert final.scale == pytest.approx(0.1 * 9.80665 / (981 - zero), rel=2e-3)
    assert final.scale == pytest.approx(1e-3, rel=3e-3)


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
    assert len(error_lines(out.stderr)) == 1, out.stderr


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
    assert (frame.height_m - 6e-3).abs().max() <= 5 * 5e-6  # its noise: 5 sigma
    assert (frame.force_n.iloc[1:] - 1.0).abs().max() < 0.01, frame.force_n.describe()


def test_the_sensors_imply_modbus_and_the_line_sets_the_default_rate(tmp_path, scene):
    """No --protocol anywhere (issue 39, item 7): --rig, calibrate and
    --sensors each imply the protocol whose devices carry sensors; without
    --rate-hz the stream runs at the most the rig module's RS-485 line
    carries (socket:// is RTU framing, the line's timing), says so, and
    streams. A stream without sensors or a profile stays ASCII."""
    import pandas as pd
    from cli_helpers import run_cli as cli
    log = tmp_path / "run.parquet"
    line_hz = int(1.0 / load_profile(RIG).exchange_time_s(True))
    assert line_hz < 100  # the shipped rig's line: the default 100 Hz would not fit
    with regulator_sim("--port", "socket://127.0.0.1:0", "--ideal", "--rig", scene) as (port, _):
        out = cli("calibrate", "--port", port, "--tare", "--reads", 5,
                  "--out", tmp_path / "rig.toml")
        assert out.returncode == 0, out.stdout + out.stderr
        out = cli("stream", "--port", port, "--sensors", "--device-profile",
                  tmp_path / "rig.toml", "--force-n", 1, "--duration-s", 1, "--log", log)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"--rate-hz {line_hz}: the most the module's line carries" in out.stderr
    assert f"at {line_hz} Hz" in out.stdout
    assert len(pd.read_parquet(log)) >= 2
    out = cli("stream", "--port", "/dev/null", "--protocol", "ascii", "--sensors", "--force-n", 1,
              "--duration-s", 1)
    assert out.returncode == 2 and "--sensors: the sensors are on" in out.stderr


@pytest.mark.parametrize("case, needle", [
    ("span without the mass", "force sensor: the mass moves the reading"),
    ("span from a wrong zero", "force sensor: the span would change the scale"),
    ("height at its rail", "height sensor: reads 65535, the rail of its register"),
    ("force at its rail", "force sensor: reads 65535, the rail of its register"),
    ("a noiseless input", "force sensor: reads 0 on every one of 20 reads"),
])
def test_calibrate_refuses_noise_a_rail_and_a_dead_input(tmp_path, scene, case, needle):
    """Issue 37, item 3: a span with no mass on the cell (the noise alone:
    it wrote scales of 1.6 or -1.7), a span from a wrong zero (an
    untared cell: it gave 396x), a sensor stuck at its rail (it calibrated
    a height offset of -0.159 m) and an input with no noise at all are
    sensor faults naming the sensor and why, and write nothing. (A zero 900
    counts off leaves 81 of the mass's 981: a scale 12x the datasheet's.)"""
    text = open(RIG).read()
    profile = tmp_path / "rig.toml"
    if case == "span from a wrong zero":
        text = text.replace("offset = 0.0           # N at 0 V", "offset = -0.9          # N at 0 V")
    profile.write_text(text)
    sim = ["--protocol", "modbus", "--port", "socket://127.0.0.1:0", "--ideal", "--rig", scene]
    calibrate = ["calibrate", "--protocol", "modbus", "--device-profile", profile,
                 "--out", tmp_path / "out.toml"]
    if case.startswith("span"):
        calibrate += ["--span-mass-g", 100]
        if case == "span from a wrong zero":
            sim += ["--calibration-mass-g", 100]
    elif case == "height at its rail":
        sim += ["--sensor-fault", "height:out-of-range"]
        calibrate += ["--height-mm", 6]
    else:
        calibrate += ["--tare"]
        if case == "force at its rail":
            sim += ["--sensor-fault", "force:out-of-range"]
        else:
            quiet = tmp_path / "quiet.toml"
            quiet.write_text(STILL.split("[effects.force_noise]")[0])
            sim[sim.index(scene)] = quiet
    with regulator_sim(*sim) as (port, _):
        out = run_cli(*calibrate[:1], "--port", port, *calibrate[1:])
    assert out.returncode == 1, out.stdout + out.stderr
    assert needle in out.stderr and len(error_lines(out.stderr)) == 1, out.stderr
    assert not (tmp_path / "out.toml").exists()
