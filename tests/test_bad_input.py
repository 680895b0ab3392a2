"""Issue 10, items 10 and 11: every bad input, however extreme, is one line on
stderr and exit status 2, named; never a traceback, never exit 1 (which
means a device fault). Sizes beyond the machine or a documented limit are
refused with their estimate before any work starts."""
import pytest

from cli_helpers import run_cli, error_lines

H = "examples/exp2_heights.csv"


def _scene(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text('[run]\nname = "x"\n' + text)
    return path


@pytest.fixture(scope="module")
def other_tables(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tables")
    for kind, extra in (("nd", ["--nondim", "--h-count", 6]), ("fw", ["--kind", "forward",
                                                                      "--p-count", 6])):
        assert run_cli("table", *extra, "--f-count", 5, "--out", tmp / f"{kind}.parquet"
                       ).returncode == 0
    return tmp


CASES = [
    (["solve", "--height-mm", 10, "--force-n", 1e11], "working bound"),
    (["solve", "--pressure-kpa", 1e150, "--force-n", 1], "working bound"),
    (["solve", "--pressure-kpa", 5, "--force-n", 1, "--c1", 1e-320], "modulus"),
    (["solve", "--pressure-kpa", 5, "--force-n", 1, "--thickness-mm", 1e-320], "thickness"),
    (["solve", "--pressure-kpa", 5, "--force-n", 1, "--radius-mm", 1e308], "radius"),
    (["solve", "--pressure-kpa", 5, "--force-n", 1, "--profile-points", 50000, "--profile",
      "{tmp}/p.csv"], "at most 10000"),
    (["table", "--f-max-n", 1e12, "--out", "{tmp}/t.parquet"], "f_max"),
    (["table", "--radius-mm", 1e-320, "--out", "{tmp}/t.parquet"], "radius"),
    (["table", "--kind", "forward", "--p-max-kpa", 1e-320, "--out", "{tmp}/t.parquet"],
     "p_max"),
    (["table", "--kind", "forward", "--h-count", 1, "--out", "{tmp}/t.parquet"],
     "--h-count applies to --kind inverse"),
    (["table", "--h-count", 20000, "--f-count", 20000, "--out", "{tmp}/t.parquet"],
     "--allow-large"),
    (["table", "--h-count", 20000, "--f-count", 20000, "--allow-large", "--out",
      "{tmp}/t.parquet"], "of memory"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--ceiling-kpa", 1e308],
     "--ceiling-kpa"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--rate-limit-kpa-s",
      1e308], "--rate-limit-kpa-s"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--timeout-ms", 1e308],
     "--timeout-ms"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--rate-hz", 1e-320],
     "--rate-hz"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", "{tmp}/long.csv"],
     "--allow-long"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--table",
      "{tables}/nd.parquet"], "non-dimensional"),
    (["stream", "--port", "/dev/null", "--force-n", 1, "--heights", H, "--table",
      "{tables}/fw.parquet"], "kind 'forward'"),
    (["stream", "--port", "/dev/null", "--scene", "{scene:[trajectory]\ntrial_s = 5e-324\n"
      "[targets]\nforce_n = [1.0]\n}"], "trajectory.trial_s"),
    (["replay", "--scene", "{scene:[targets]\nforce_n = [5.0]\n}"], "membrane-actuator table"),
    (["replay", "--scene", "{scene:[targets]\nforce_n = [1.0]\n[effects.resolution]\n"
      "step_pa = 0\n}"], "step_pa"),
    (["replay", "--scene", "{scene:seed = -1\n[targets]\nforce_n = [1.0]\n"
      "[effects.force_noise]\n}"], "run.seed"),
    (["replay", "--scene", "{scene:[trajectory]\npoints = [[0, 5], [nan, 6]]\n[targets]\n"
      "force_n = [1.0]\n}"], "finite"),
    (["replay", "--scene", "{scene:[trajectory]\ntrial_s = 1e300\n[targets]\n"
      "force_n = [1.0]\n}"], "ticks"),
    (["replay", "--scene", "{scene:trials = 1000000000\n[targets]\nforce_n = [1.0]\n}"],
     "ticks"),
    (["replay", "--scene", "{scene:settle_s = 1e300\n[targets]\nforce_n = [1.0]\n}"], "ticks"),
    (["replay", "--scene", "{scene:[membrane]\ntable = \"{tables}/fw.parquet\"\n[targets]\n"
      "force_n = [1.0]\n}"], "kind 'forward'"),
    (["replay", "--scene", "{scene:[targets]\nforce_n = [1.0]\n[effects.lag]\n"
      "time_constant_s = 0\n}"], "time_constant_s"),
    (["regulator-sim", "--port", "socket://127.0.0.1:99999"], "65535"),
    (["regulator-sim", "--seed", -1], "--seed"),
    (["regulator-sim", "--time-constant-s", 0], "--time-constant-s"),
]


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(map(str, a))[:60] for a, _ in CASES])
def test_bad_input_is_one_line_and_exit_2(tmp_path, other_tables, args, needle):
    (tmp_path / "long.csv").write_text("t_s,height_mm\n0,5\n1e300,6\n")
    argv = []
    for a in args:
        a = str(a).replace("{tmp}", str(tmp_path)).replace("{tables}", str(other_tables))
        if a.startswith("{scene:"):
            a = str(_scene(tmp_path, a[len("{scene:"):-1]))
        argv.append(a)
    if argv[0] == "replay":
        argv += ["--out", str(tmp_path / "out")]
    proc = run_cli(*argv, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, \
        proc.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "t.parquet").exists()
