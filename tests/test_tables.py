"""Lookup tables: node-exact, self-describing, refused when damaged, resumable."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cli_helpers import ROOT, run_cli, run_on_a_terminal
from membrane import Membrane, MooneyRivlin, TableError, load_table
from membrane import tables as tb
from conftest import DEFAULT_TABLE

SMALL = dict(h_max=0.020, h_count=21, f_max=4.0, f_count=9)
NODE_TOL = 1e-9  # |h(p0, F) - h0| / r0, the table's promise


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    m = Membrane()
    frame, spec, _, _ = tb.generate(m, **SMALL)
    path = str(tmp_path_factory.mktemp("t") / "small.parquet")
    tb.write_table(frame, spec, path)
    return m, path, frame


def test_every_node_is_exact(small):
    """Solving forward at each node's pressure gives back its height."""
    m, path, frame = small
    ok = frame[frame.status == "ok"]
    assert len(ok) == 20 * 9
    for row in ok.itertuples():
        h = m.solve(row.pressure_pa, row.force_n).height
        assert abs(h - row.height_m) / m.radius <= NODE_TOL


def test_flat_row_and_statuses(small):
    m, path, frame = small
    flat = frame[frame.height_m == 0.0]
    assert set(flat.status) == {"not_lifted"}
    np.testing.assert_allclose(flat.pressure_pa, flat.force_n / (math.pi * m.radius ** 2),
                               rtol=1e-13)
    assert not frame.drop(columns="status").isna().any().any()
    free = frame[(frame.force_n == 0.0) & (frame.status == "ok")]
    assert (free.contact_radius_m == 0.0).all() and (free.pressure_pa > 0).all()
    loaded = frame[(frame.force_n > 0) & (frame.status == "ok")]
    assert ((loaded.contact_radius_m > 0) & (loaded.contact_radius_m < m.radius)).all()


def test_default_table_random_nodes_against_direct_solves():
    path = DEFAULT_TABLE
    table = load_table(path)
    meta = table.metadata
    assert meta["kind"] == "inverse" and table.shape == (161, 201)
    assert meta["grid"]["inner"]["max"] == 0.020 and meta["grid"]["force"]["max"] == 4.0
    m = tb.membrane_from_metadata(meta)
    assert (m.radius, m.thickness, m.material.c1, m.material.c2) == (0.015, 0.002, 8045, 5015)
    rng = np.random.default_rng(20261213)
    ok = table.frame[table.frame.status == "ok"]
    for row in ok.iloc[rng.choice(len(ok), 40, replace=False)].itertuples():
        direct = m.pressure_for(row.height_m, row.force_n)
        assert direct.pressure == pytest.approx(row.pressure_pa, rel=1e-7)
        assert abs(m.solve(row.pressure_pa, row.force_n).height - row.height_m) / m.radius \
            <= NODE_TOL


def test_forward_table():
    m = Membrane()
    frame, spec, _, _ = tb.generate(m, kind="forward", p_max=15e3, p_count=16, f_max=4.0,
                                    f_count=5)
    for row in frame.itertuples():
        h = m.solve(row.pressure_pa, row.force_n).height
        assert abs(h - row.height_m) / m.radius <= NODE_TOL
        lifted = row.pressure_pa > row.force_n / (math.pi * m.radius ** 2)
        assert (row.status == "ok") == lifted
        assert (row.height_m > 0) == lifted


def test_threads_and_chunks_do_not_change_the_table():
    m = Membrane()
    a = tb.generate(m, workers=1, chunk_columns=1, **SMALL)[0]
    b = tb.generate(m, workers=2, chunk_columns=8, **SMALL)[0]
    assert tb.content_hash(a) == tb.content_hash(b)


def test_metadata(small):
    m, path, frame = small
    table = load_table(path)
    meta = table.metadata
    for key in ("membrane", "grid", "solver", "package_version", "source_commit",
                "created_utc", "content_sha256", "status_counts"):
        assert key in meta
    assert meta["solver"]["rtol"] == m.rtol
    assert meta["membrane"]["radius_m"] == 0.015 and meta["membrane"]["c2_pa"] == 5015
    assert meta["grid"]["force"]["count"] == 9 and meta["grid"]["inner"]["count"] == 21
    pd.testing.assert_frame_equal(table.frame, frame)
    forces, heights = table.axes()
    np.testing.assert_allclose(heights, np.linspace(0, 0.02, 21), rtol=1e-14)
    # the force axis graded towards 0 (the default), recorded in the metadata
    assert meta["grid"]["force"]["grading"] == "quadratic"
    np.testing.assert_allclose(forces, 4.0 * np.linspace(0, 1, 9) ** 2, rtol=1e-14)
    assert table.values("pressure_pa").shape == (9, 21)


def _rewrite(path, new_path, frame=None, metadata=None):
    original = pq.read_table(path)
    table = pa.Table.from_pandas(original.to_pandas() if frame is None else frame,
                                 preserve_index=False)
    meta = original.schema.metadata if metadata is None else metadata
    pq.write_table(table.replace_schema_metadata(meta), new_path)


def test_refuses_damaged_or_changed_files(small, tmp_path):
    m, path, frame = small
    raw = open(path, "rb").read()
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TableError, match="damaged or truncated"):
        load_table(truncated)
    changed = frame.copy()
    changed.loc[37, "pressure_pa"] *= 1.001
    edited = tmp_path / "edited.parquet"
    _rewrite(path, edited, frame=changed)
    with pytest.raises(TableError, match="content hash"):
        load_table(edited)
    no_meta = tmp_path / "plain.parquet"
    frame.to_parquet(no_meta)
    with pytest.raises(TableError, match="without membrane-table metadata"):
        load_table(no_meta)
    missing = tmp_path / "missing.parquet"
    _rewrite(path, missing, frame=frame.drop(columns="volume_m3"))
    with pytest.raises(TableError, match="columns"):
        load_table(missing)
    short = tmp_path / "short.parquet"
    _rewrite(path, short, frame=frame.iloc[:-1])
    with pytest.raises(TableError, match="rows, but the grid is 9 x 21"):
        load_table(short)
    shuffled = tmp_path / "shuffled.parquet"
    _rewrite(path, shuffled, frame=frame.iloc[::-1].reset_index(drop=True))
    with pytest.raises(TableError, match="rectangular grid"):
        load_table(shuffled)
    with pytest.raises(TableError, match="not the membrane given"):
        load_table(path, membrane=Membrane(radius=0.010))
    with pytest.raises(TableError, match="no such file"):
        load_table(tmp_path / "absent.parquet")


@pytest.mark.parametrize("status", ["bogus", None], ids=["unknown", "missing"])
def test_refuses_a_status_it_does_not_know(small, tmp_path, status):
    """The status column is checked by category since it is read as one (tables.py): a
    value outside STATUS_NAMES, or none, in one row of many is still refused; the hash's
    status strings are the same whether the column is categorical or plain."""
    m, path, frame = small
    changed = frame.copy()
    changed["status"] = changed["status"].astype(object)
    changed.loc[37, "status"] = status
    bad = tmp_path / "status.parquet"
    _rewrite(path, bad, frame=changed)
    with pytest.raises(TableError, match="unknown status values in column status"):
        load_table(bad)
    loaded = load_table(path).frame
    plain = loaded.assign(status=loaded["status"].astype(str))
    assert tb.content_hash(plain) == tb.content_hash(loaded)


def test_nondimensional_table_rescales(tmp_path):
    base = Membrane()
    frame, spec, _, _ = tb.generate(base, nondim=True, **SMALL)
    path = str(tmp_path / "nd.parquet")
    tb.write_table(frame, spec, path)
    assert "pressure_nd" in load_table(path).frame.columns
    other = Membrane(0.010, 0.0015, MooneyRivlin(8045 * 1.7, 5015 * 1.7))
    rescaled = load_table(path, membrane=other)
    scale_f = other.force_scale / base.force_scale
    direct = tb.generate(other, h_max=0.020 * 0.010 / 0.015, h_count=21, f_max=4.0 * scale_f,
                         f_count=9)[0]
    for col in ("height_m", "force_n", "pressure_pa", "stretch0", "contact_radius_m",
                "volume_m3"):
        np.testing.assert_allclose(rescaled.frame[col], direct[col], rtol=1e-8, atol=1e-300)
    assert rescaled.metadata["membrane"]["radius_m"] == 0.010
    with pytest.raises(TableError, match="C2/C1"):
        load_table(path, membrane=Membrane(material=MooneyRivlin(8045, 1000)))


def test_killed_run_resumes_to_the_same_table(tmp_path):
    """SIGKILL a real generation mid-run; --resume loses no finished chunk and
    gives the table an uninterrupted run gives (same content hash)."""
    out = tmp_path / "big.parquet"
    chunks = tmp_path / "big.parquet.chunks"
    args = [sys.executable, os.path.join(ROOT, "cli.py"), "table", "--out", str(out),
            "--chunk-columns", "1", "--threads", "1"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    seen = []
    while time.time() < deadline:
        seen = sorted(chunks.glob("chunk-*.npz")) if chunks.is_dir() else []
        if len(seen) >= 5:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(seen) >= 5 and proc.returncode == -signal.SIGKILL
    assert not out.exists()  # nothing half-written under the final name
    n_done = len(sorted(chunks.glob("chunk-*.npz")))
    assert n_done < 161, "the run finished before it could be killed"
    done = run_cli("table", "--out", out, "--chunk-columns", 1, "--resume")
    assert done.returncode == 0, done.stderr
    reused = int(done.stdout.split("resumed ")[1].split()[0])
    assert reused >= n_done
    assert not chunks.exists()
    reference = tb.generate(Membrane(), chunk_columns=8)[0]
    assert load_table(out).metadata["content_sha256"] == tb.content_hash(reference)


@pytest.mark.parametrize("args, needle", [
    (["--h-max-mm", 0], "--h-max-mm 0.0"), (["--h-max-mm", -5], "--h-max-mm -5.0"),
    (["--h-count", 1], "--h-count 1"), (["--f-count", 0], "--f-count 0"),
    (["--f-max-n", -1], "--f-max-n -1.0"), (["--rtol", 1e-20], "--rtol 1e-20"),
    (["--rtol", 0.5], "--rtol 0.5"), (["--kind", "forward", "--p-max-kpa", 0], "--p-max-kpa 0.0"),
    (["--threads", 0], "--threads 0"), (["--workers", 0], "--threads 0"), (["--out", "x.csv"], ".parquet"),
    (["--resume", "--out", "/nonexistent/t.parquet"], "no checkpoint folder"),
])
def test_bad_table_requests_exit_2(args, needle):
    proc = run_cli("table", *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle in proc.stderr.strip().splitlines()[-1]


def test_table_info(small, tmp_path):
    m, path, frame = small
    proc = run_cli("table-info", path)
    assert proc.returncode == 0 and "content hash" in proc.stdout and "x 21" in proc.stdout
    meta = json.loads(run_cli("table-info", path, "--json").stdout)
    assert meta["content_sha256"] == tb.content_hash(frame)
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(open(path, "rb").read()[:100])
    proc = run_cli("table-info", bad)
    assert proc.returncode == 2 and "damaged or truncated" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_progress_bar_only_on_a_terminal(tmp_path):
    quiet = run_cli("table", "--h-count", 11, "--f-count", 5, "--out", tmp_path / "q.parquet")
    assert quiet.returncode == 0 and quiet.stderr == ""
    shown = run_on_a_terminal("table", "--h-count", "101", "--f-count", "41", "--out",
                              tmp_path / "t.parquet")
    assert "node/s" in shown  # tqdm's rate field: the bar, shown on a terminal


@pytest.mark.nojit
def test_tiny_table_also_as_plain_python():
    """The same compiled code paths (seeds, Newton-Broyden columns, fallback)
    on a 4 x 3 grid, cheap enough for the NUMBA_DISABLE_JIT=1 subset."""
    m = Membrane()
    frame = tb.generate(m, h_max=0.012, h_count=4, f_max=2.0, f_count=3, progress=False)[0]
    assert list(frame.status).count("ok") == 9
    for row in frame[frame.status == "ok"].itertuples():
        assert abs(m.solve(row.pressure_pa, row.force_n).height - row.height_m) / m.radius \
            <= NODE_TOL


def test_surface_columns_give_the_inverse_solves_answers_in_fewer_shots():
    """An inverse table's columns by the cold-start surface's Newton (issue 40).

    Each node is pressure_for's cold answer: both stop within the root
    tolerance (ROOT_XTOL rtol in log p) of the same discrete root, so they agree
    to twice it. Down to 0.1 mm on the free column, where the surface had to
    reach log P = -12.5. Continuation (the route where the surface does not
    serve) takes more shots per node for the same table.
    """
    from membrane.kernels.shot import ROOT_XTOL
    m = Membrane()
    grid = dict(h_max=0.002, h_count=21, f_max=0.05, f_count=5)
    frame = tb.generate(m, **grid)[0]
    ok = frame[frame.status == "ok"]
    assert len(ok) == 20 * 5 and ok.height_m.min() == pytest.approx(1e-4)
    for row in ok.itertuples():
        direct = m.pressure_for(row.height_m, row.force_n)
        assert abs(math.log(direct.pressure / row.pressure_pa)) <= 2 * ROOT_XTOL * m.rtol
    assert ok.iterations.median() <= 3 and ok.iterations.max() <= 6
    by_continuation = Membrane()
    by_continuation._inverse_surface_below = lambda: (None, 0.0)
    other = tb.generate(by_continuation, **grid)[0]
    assert (other.status == frame.status).all()
    assert ok.iterations.mean() < other[other.status == "ok"].iterations.mean()


def test_heavy_columns_go_by_continuation_beside_the_surfaces():
    """A load from 0.9 of the heavy-load turning is not the surface's (its state need not be
    the stable one): that column is solved by continuation, the others from the surface,
    every node exact, and the result the same whatever the chunks and threads."""
    m = Membrane()
    heavy = 0.9 * m.heavy_load() * m.force_scale
    grid = dict(h_max=0.02, h_count=5, f_max=heavy * 1.02, f_count=3)
    a = tb.generate(m, workers=1, chunk_columns=1, **grid)[0]
    b = tb.generate(m, workers=2, chunk_columns=3, **grid)[0]
    assert tb.content_hash(a) == tb.content_hash(b)
    ok = a[a.status == "ok"]
    assert ok.force_n.max() > heavy and ok.force_n.min() < heavy
    # the heavy column meets the nested searches (tens of shots at a node), the others only
    # the surface's Newton (at most its 6)
    most = ok.groupby("force_n").iterations.max()
    assert (most[most.index > heavy] > 6).all() and (most[most.index < heavy] <= 6).all()
    for row in ok.itertuples():
        assert abs(m.solve(row.pressure_pa, row.force_n).height - row.height_m) / m.radius \
            <= NODE_TOL
