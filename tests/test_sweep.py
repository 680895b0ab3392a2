"""Campaigns on dask.distributed (issue 28): a grid x seeds of replays, each
run exactly once whatever the cluster: one worker or two, a scheduler and a
worker started with dask's own command line, a worker killed mid-campaign,
the campaign itself killed and resumed; materials drawn from a fit."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from cli_helpers import ROOT, run_cli

distributed = pytest.importorskip("distributed", reason="the sweep extra (dask.distributed)")

SCENE = """[run]
name = "mini"
seed = 7
trials = 2
settle_s = 1
[trajectory]
h_start_mm = 5
h_turn_mm = 15
trial_s = 6
[targets]
force_n = [1.0]
[effects.lag]
time_constant_s = 0.3
[effects.force_noise]
sigma_n = 0.01
[effects.position_noise]
sigma_m = 1e-4
"""
CAMPAIGN = """scene = "{scene}"
seeds = 6
[vary]
"trajectory.h_turn_mm" = [12.0, 15.0]
"""


@pytest.fixture
def campaign(tmp_path):
    scene = tmp_path / "mini.toml"
    scene.write_text(SCENE)
    path = tmp_path / "campaign.toml"
    path.write_text(CAMPAIGN.format(scene=scene))
    return path


def _sweep(campaign, out, *args, timeout=300):
    return run_cli("sweep", campaign, "--out", out, *args, timeout=timeout)


def _rows(out):
    return pd.read_parquet(os.path.join(out, "runs.parquet"))


@pytest.mark.nojit
@pytest.mark.parametrize("text, needle", [
    ('seeds = 2\n[vary]\n"trajectory.h_turn" = [12.0]\n', "trajectory.h_turn: unknown key"),
    ('seeds = 2\n[vary]\n"trajectory.h_turn_mm" = []\n', "a non-empty list of values"),
    ('seeds = 2\n[vary]\n"trajectory.h_turn_mm" = [12.0, -1.0]\n',
     "trajectory.h_turn_mm = -1.0: must be >= 0"),
    ('seeds = 0\n', "seeds = 0: at least 1"),
    ('seeds = 2\nworkers = 3\n', "workers: unknown key"),
    ('seeds = 2\n[vary]\n"effects.warp.factor" = [1.0]\n', "effects.warp: unknown effect"),
])
def test_a_campaign_is_checked_before_any_run(tmp_path, text, needle):
    """An unknown key, an empty list, a value the scene refuses: refused
    before any run starts (nothing written), naming it."""
    from controller.errors import SceneError
    from controller.replay.campaign import Campaign
    scene = tmp_path / "mini.toml"
    scene.write_text(SCENE)
    with pytest.raises(SceneError) as caught:
        Campaign(f'scene = "{scene}"\n' + text, "c.toml")
    assert needle in str(caught.value), str(caught.value)


def test_the_command_refuses_a_bad_campaign_with_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'scene = "{tmp_path / "none.toml"}"\n')
    out = _sweep(bad, tmp_path / "out")
    assert out.returncode == 2 and "none.toml" in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_without_dask_sweep_says_how_to_install_it(tmp_path, campaign):
    shim = tmp_path / "shim" / "distributed"
    shim.mkdir(parents=True)
    (shim / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    out = run_cli("sweep", campaign, "--out", tmp_path / "out",
                  env={"PYTHONPATH": str(tmp_path / "shim")})
    assert out.returncode == 2, out.stderr
    assert 'pip install "membrane-actuator[sweep]"' in out.stderr, out.stderr


def test_two_workers_give_the_same_rows_as_one(tmp_path, campaign):
    """The issue's 12 runs (two values x six seeds, two trials each): the
    same rows to the bit on --workers 2 as on --workers 1, one per run, the
    columns named by the varied key and by target (the speed ratio is
    benchmarks/sweep.py's)."""
    one, two = tmp_path / "one", tmp_path / "two"
    for out, workers in ((one, 1), (two, 2)):
        done = _sweep(campaign, out, "--workers", workers)
        assert done.returncode == 0, done.stdout + done.stderr
        assert "12 runs (0 done, 12 to run)" in done.stdout
    a, b = _rows(one), _rows(two)
    assert len(a) == 12 and a.run_key.is_unique
    assert list(a.columns) == ["trajectory.h_turn_mm", "seed", "max_rel_error_1.0N",
                               "mean_rel_error_1.0N", "hysteresis_1.0N", "run_key"]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert sorted(a.seed.unique()) == list(range(6))
    # the seeds draw different noise; a higher turn, a larger error (the lag over more travel)
    by_turn = a.groupby("trajectory.h_turn_mm")["max_rel_error_1.0N"]
    assert by_turn.nunique().min() == 6 and by_turn.mean()[15.0] > by_turn.mean()[12.0]
    assert (tmp_path / "one" / "sweep.png").stat().st_size > 10_000
    # the whole campaign again: nothing to run, the same file; and its page (sweep --html):
    # the twelve rows, the figure embedded, the campaign's text, nothing loaded from elsewhere
    page = tmp_path / "campaign.html"
    again = _sweep(campaign, one, "--resume", "--html", page)
    assert again.returncode == 0 and "12 runs (12 done, 0 to run)" in again.stdout, again.stdout
    pd.testing.assert_frame_equal(_rows(one), a, check_exact=True)
    text = page.read_text()
    assert text.count("<img") == 1 and "data:image/png;base64," in text
    assert not re.search(r"(src|href)\s*=\s*['\"]?https?:", text) and "<script" not in text
    body = text.split("<tbody>", 1)[1].split("</tbody>", 1)[0]
    assert body.count("<tr>") == 12 and "h_turn_mm" in text
    refused = _sweep(campaign, one)
    assert refused.returncode == 2 and "--resume to finish it" in refused.stderr


@pytest.fixture
def dask_cluster(tmp_path):
    """A scheduler and two workers, each started with dask's own command line
    on 127.0.0.1; yields (address, [worker processes]). The scheduler binds a
    port the system picks (--port 0) and writes its address to a file: a port
    picked free beforehand could be taken by another test's server before the
    scheduler bound it (a handshake with that server, closed: seen once on CI)."""
    env = dict(os.environ, PYTHONPATH=ROOT)
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--host", "127.0.0.1", "--port", "0",
                               "--dashboard-address", ":0",
                               "--scheduler-file", str(scheduler_file)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        address = _scheduler_address(scheduler_file, procs[0])
        workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                     address, "--nthreads", "1", "--no-nanny",
                                     "--no-dashboard"],
                                    env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL) for _ in range(2)]
        procs += workers
        from distributed import Client
        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:  # the test's own processes: no graceful shutdown to wait for
        for p in procs:
            if p.poll() is None:
                p.kill()
        for p in procs:
            p.wait()


def _scheduler_address(scheduler_file, scheduler, timeout=120):
    """The address a scheduler wrote to its file, once it is there whole."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert scheduler.poll() is None, "the scheduler exited before it wrote its address"
        try:
            return json.loads(scheduler_file.read_text())["address"]
        except (OSError, ValueError, KeyError):  # not there yet, or being written
            time.sleep(0.05)
    raise AssertionError(f"no scheduler address in {scheduler_file} after {timeout} s")


def test_a_scheduler_and_workers_from_dasks_command_line(tmp_path, campaign, dask_cluster):
    """--scheduler tcp://127.0.0.1:PORT: the same rows as the runs' replays
    in this process, without a cluster;
    then a worker SIGKILLed mid-campaign: its runs are retried on the other,
    every run is there exactly once, and the rows are the same again."""
    from controller.replay.campaign import Campaign, run_row
    from membrane_actuator.data_paths import default_table_path
    address, workers = dask_cluster
    # the rows without any cluster: each run's replay in this process, in order
    plan = Campaign(campaign.read_text(), str(campaign), table=default_table_path())
    local = pd.DataFrame([run_row(r, plan.scene(r), plan.table(r)) for r in plan.runs])
    remote = tmp_path / "remote"
    done = _sweep(campaign, remote, "--scheduler", address)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"on {address}" in done.stdout
    pd.testing.assert_frame_equal(_rows(remote), local, check_exact=True)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "sweep", campaign,
                             "--out", killed, "--scheduler", address], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = killed / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(runs.glob("*.json"))) < 2:
        time.sleep(0.05)
    workers[0].send_signal(signal.SIGKILL)
    done_at_kill = len(list(runs.glob("*.json")))
    assert done_at_kill < 12, "the campaign finished before the worker was killed"
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, out + err
    rows = _rows(killed)
    assert len(rows) == 12 and rows.run_key.is_unique
    pd.testing.assert_frame_equal(rows, local, check_exact=True)


def test_resume_after_the_campaign_was_killed(tmp_path, campaign):
    """sweep SIGKILLed (with its LocalCluster) after some runs: --resume
    computes only the missing ones (the finished runs' files untouched) and
    the rows are those of an uninterrupted campaign."""
    from controller.replay.campaign import Campaign, run_row
    from membrane_actuator.data_paths import default_table_path
    campaign.write_text(campaign.read_text().replace("seeds = 6", "seeds = 4"))  # 8 runs
    plan = Campaign(campaign.read_text(), str(campaign), table=default_table_path())
    whole = pd.DataFrame([run_row(r, plan.scene(r), plan.table(r)) for r in plan.runs])  # in-process
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "sweep", campaign,
                             "--out", out, "--workers", "1"], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(runs.glob("*.json"))) < 2:
        time.sleep(0.02)  # (a run in flight is a hidden temporary file, not counted)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    assert 2 <= len(finished) < 8, len(finished)
    assert not (out / "runs.parquet").exists()
    resumed = _sweep(campaign, out, "--resume", "--workers", 1)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert f"8 runs ({len(finished)} done, {8 - len(finished)} to run)" in resumed.stdout
    assert {p: p.stat().st_mtime_ns for p in finished} == finished  # not recomputed
    pd.testing.assert_frame_equal(_rows(out), whole, check_exact=True)


@pytest.mark.nojit
def test_material_draws_refuse_unstable_ones():
    """A multivariate normal about the fit; a draw the law refuses (C1 <= 0)
    or that is not a stable material is drawn again and counted; the same
    generator, the same draws."""
    import numpy as np

    from membrane.materials import check_stable, parse_material
    from controller.replay.campaign import draw_materials
    fit = {"law": "mooney-rivlin", "parameters": {"c1": 8045.0, "c2": 5015.0},
           "covariance": [[6.4e7, 0.0], [0.0, 1.0e6]]}  # C1's standard error 8000 Pa
    specs, refused = draw_materials(fit, 50, np.random.default_rng(1))
    assert len(specs) == 50 and refused > 5  # about one draw in six has C1 < 0
    for spec in specs:
        check_stable(parse_material(spec))
    assert draw_materials(fit, 50, np.random.default_rng(1)) == (specs, refused)


def test_materials_drawn_from_a_fit(tmp_path):
    """[material]: the plant's materials drawn from fit --json's parameters
    and covariance; each run's material in its row; the figures vary with it."""
    scene = tmp_path / "mini.toml"
    scene.write_text(SCENE)
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"law": "mooney-rivlin", "parameters": {"c1": 8045.0, "c2": 5015.0},
                               "covariance": [[4.0e5, 0.0], [0.0, 4.0e5]]}))
    camp = tmp_path / "materials.toml"
    camp.write_text(f'scene = "{scene}"\nseeds = 1\n[material]\nfit = "{fit}"\nsamples = 4\n')
    done = _sweep(camp, tmp_path / "out", "--workers", 1)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "materials: 4 drawn from the fit, 0 refused" in done.stdout, done.stdout
    rows = _rows(tmp_path / "out")
    assert len(rows) == 4 and rows.material.is_unique and list(rows["sample"]) == [0, 1, 2, 3]
    assert rows.material.str.startswith("mooney-rivlin:c1=").all()
    assert rows["max_rel_error_1.0N"].nunique() == 4


def test_the_solid_fe_map_on_the_same_engine(tmp_path):
    """The validity map on the engine (--workers 1: a LocalCluster, one
    felupe solve per task): its row is the committed map's
    (docs/validity_map.csv, made by the sequential loop) to the CSV's six
    digits, but for the solve time."""
    pytest.importorskip("felupe", reason="the fe extra")
    csv = tmp_path / "dist.csv"
    out = subprocess.run([sys.executable, "-m", "membrane_actuator.studies.validity_map",
                          "--quick", "--cases", "1", "--csv", str(csv), "--figure",
                          str(tmp_path / "dist.png"), "--workers", "1"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    got = pd.read_csv(csv).drop(columns="seconds")
    committed = pd.read_csv(os.path.join(ROOT, "docs", "validity_map.csv"))
    want = committed[(committed.thickness_mm == 0.75) & (committed.mass_g_at_2mm == 100)
                     & (committed.above_p_min == 0.1)].drop(columns="seconds")
    assert len(got) == 1 and len(want) == 1 and got.fe_ok.all()
    pd.testing.assert_frame_equal(got.reset_index(drop=True), want.reset_index(drop=True),
                                  check_exact=True)


# ---------------------------------------------------------------- issue 37
@pytest.mark.nojit
@pytest.mark.parametrize("text, needle", [
    ("seeds = 1000000000000000000\n", "1000000000000000000 runs"),
    ('[vary]\n' + "".join(f'"trajectory.h_{k}" = {list(range(100))}\n'
                          for k in ("turn_mm", "start_mm", "x", "y")), "100000000 runs"),
    ('[material]\nfit = "f.json"\nsamples = 1000000000\n', "1000000000 runs"),
    ('[vary]\n"run.seed" = [1, 2, 999]\n', "vary.'run.seed': a campaign's seeds are its own"),
    ('[vary]\n"effects.lag" = [{time_constant_s = 0.2}]\n', "a value of one key"),
    ('[vary]\n"membrane.table" = ["/nonexistent.parquet"]\n', "no such file"),
    ('[vary]\n"membrane.table" = ["/dev/zero"]\n', "not a regular file"),
    ('[vary]\n"membrane.table" = ["/etc/passwd"]\n', "not a readable table"),
])
def test_a_campaign_is_sized_and_its_tables_checked_before_anything(tmp_path, text, needle):
    """Issue 37, items 4, 5, 7, 8: a campaign too large is refused from its
    size alone (it grew memory at 65 MB/s: a hang here), run.seed is the
    campaign's own, a grid value is one key's, and every table a run would
    use must be a readable table (a campaign varying membrane.table over
    junk gave identical rows)."""
    from controller.errors import SceneError
    from controller.replay.campaign import Campaign
    scene = tmp_path / "mini.toml"
    scene.write_text(SCENE)
    with pytest.raises(SceneError) as caught:
        Campaign(f'scene = "{scene}"\n' + text, str(tmp_path / "c.toml"))
    assert needle in str(caught.value), str(caught.value)


@pytest.mark.nojit
def test_run_keys_cover_the_scene_and_the_table(tmp_path):
    """The same grid over another base scene, or another table, keys other
    runs; a relative scene path is the campaign file's folder's."""
    from controller.replay.campaign import Campaign
    from membrane_actuator.data_paths import default_table_path
    (tmp_path / "mini.toml").write_text(SCENE)
    (tmp_path / "other.toml").write_text(SCENE.replace("seed = 7", "seed = 8"))
    here = tmp_path / "c.toml"
    a = Campaign('scene = "mini.toml"\n', str(here), table=default_table_path())
    b = Campaign('scene = "other.toml"\n', str(here), table=default_table_path())
    import shutil
    shutil.copy(default_table_path(), tmp_path / "t.parquet")
    c = Campaign('scene = "mini.toml"\n', str(here), table=str(tmp_path / "t.parquet"))
    assert a.scene_path == str(tmp_path / "mini.toml")
    assert a.runs[0].key != b.runs[0].key  # another scene
    assert a.runs[0].key == c.runs[0].key  # the same table's contents: the same run
    # a table of other contents: other runs
    from membrane import Membrane, tables
    frame, spec = tables.generate(Membrane(), kind="inverse", h_count=5, f_count=3,
                                  progress=False)[:2]
    tables.write_table(frame, spec, str(tmp_path / "small.parquet"))
    d = Campaign('scene = "mini.toml"\n', str(here), table=str(tmp_path / "small.parquet"))
    assert d.runs[0].key != a.runs[0].key


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """One tiny campaign run to its end: (campaign file, its folder)."""
    tmp = tmp_path_factory.mktemp("finished")
    scene = tmp / "tiny.toml"
    scene.write_text(SCENE.replace("trials = 2", "trials = 1").replace("trial_s = 6",
                                                                         "trial_s = 1"))
    path = tmp / "campaign.toml"
    path.write_text('scene = "tiny.toml"\nseeds = 2\n')
    done = _sweep(path, tmp / "out", "--workers", 1)
    assert done.returncode == 0, done.stdout + done.stderr
    return path, tmp / "out"


def _copy(finished, tmp_path):
    import shutil
    path, out = finished
    shutil.copytree(out, tmp_path / "out")
    return path, tmp_path / "out"


@pytest.mark.parametrize("damage, needle", [
    ("truncated", "is damaged (JSONDecodeError"),
    ("empty", "is damaged (JSONDecodeError"),
    ("symlink", "is a symbolic link"),
    ("swapped", "holds another run's row"),
    ("campaign.json", "campaign.json is damaged"),
])
def test_resume_refuses_damaged_or_mixed_runs_naming_the_file(tmp_path, finished, damage,
                                                             needle):
    """A truncated, empty or linked runs/KEY.json, a row under another key's
    name, a corrupt campaign.json: exit 2 naming it (a JSONDecodeError, exit
    3, or the row collected)."""
    path, out = _copy(finished, tmp_path)
    runs = sorted((out / "runs").glob("*.json"))
    if damage == "truncated":
        runs[0].write_text(runs[0].read_text()[:20])
    elif damage == "empty":
        runs[0].write_text("")
    elif damage == "symlink":
        target = tmp_path / "elsewhere.json"
        target.write_text(runs[0].read_text())
        runs[0].unlink()
        runs[0].symlink_to(target)
    elif damage == "swapped":
        runs[0].write_text(runs[1].read_text())
    else:
        (out / "campaign.json").write_text("{not json")
    r = _sweep(path, out, "--resume")
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_resume_refuses_another_table(tmp_path, finished):
    """--resume --table other.parquet mixed two tables' rows: refused,
    naming the table as what changed."""
    from membrane import Membrane, tables
    path, out = _copy(finished, tmp_path)
    frame, spec = tables.generate(Membrane(), kind="inverse", h_count=5, f_count=3,
                                  progress=False)[:2]
    tables.write_table(frame, spec, str(tmp_path / "other.parquet"))
    r = _sweep(path, out, "--resume", "--table", tmp_path / "other.parquet")
    assert r.returncode == 2 and "another campaign: its controller's table differ" in r.stderr, \
        r.stderr


def test_a_bad_scheduler_is_refused_before_anything_is_written(tmp_path, campaign):
    r = _sweep(campaign, tmp_path / "out", "--scheduler", "garbage")
    assert r.returncode == 2 and "--scheduler 'garbage'" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
