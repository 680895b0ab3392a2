"""Issue 10, files the user owns and damaged files: nothing the user owns is
deleted or overwritten, and every damaged file is one line and exit 2."""
import json
import os

import numpy as np
import pytest

from cli_helpers import run_cli
from membrane import Membrane, TableError, load_table
from membrane import tables as tb

TINY = dict(h_max=0.020, h_count=6, f_max=4.0, f_count=9)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    frame, spec, _, _ = tb.generate(Membrane(), **TINY)
    path = str(tmp_path_factory.mktemp("t") / "tiny.parquet")
    tb.write_table(frame, spec, path)
    return path, frame


# ------------------------------------------------------------ checkpoints
def test_a_folder_this_program_did_not_make_is_never_used_or_deleted(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    out = run_cli("table", "--out", tmp_path / "t.parquet", "--checkpoint", mine,
                  "--h-count", 6, "--f-count", 5)
    assert out.returncode == 2 and "not made by this program" in out.stderr
    assert (mine / "thesis.tex").read_text() == "years of work"
    assert not (tmp_path / "t.parquet").exists()  # refused before any work


def test_the_checkpoint_may_not_hold_the_output(tmp_path):
    folder = tmp_path / "d"
    out = run_cli("table", "--out", folder / "t.parquet", "--checkpoint", folder,
                  "--h-count", 6, "--f-count", 5)
    assert out.returncode == 2 and "would hold" in out.stderr


def test_cwd_as_checkpoint_is_refused(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    import subprocess
    import sys

    from cli_helpers import ROOT
    proc = subprocess.run([sys.executable, os.path.join(ROOT, "cli.py"), "table", "--out",
                           "t.parquet", "--checkpoint", ".", "--h-count", "6", "--f-count", "5"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and (tmp_path / "keep.txt").exists()


def test_own_checkpoints_are_cleaned_and_an_empty_folder_is_kept(tmp_path):
    out = run_cli("table", "--out", tmp_path / "t.parquet", "--h-count", 6, "--f-count", 5)
    assert out.returncode == 0, out.stderr
    assert not (tmp_path / "t.parquet.chunks").exists()  # made, then removed
    empty = tmp_path / "empty"
    empty.mkdir()
    out = run_cli("table", "--out", tmp_path / "u.parquet", "--checkpoint", empty,
                  "--h-count", 6, "--f-count", 5)
    assert out.returncode == 0, out.stderr
    assert empty.is_dir() and not os.listdir(empty)  # the user's folder stays, emptied


def test_damaged_chunks_are_recomputed_with_a_note(tmp_path):
    m = Membrane()
    folder = str(tmp_path / "ck")
    reference, _, _, _ = tb.generate(m, chunk_columns=2, **TINY)
    tb.generate(m, chunk_columns=2, checkpoint=folder, **TINY)
    chunks = sorted(f for f in os.listdir(folder) if f.startswith("chunk-"))
    assert len(chunks) == 5
    path = lambda k: os.path.join(folder, chunks[k])  # noqa: E731
    data = open(path(1), "rb").read()
    open(path(1), "wb").write(data[:len(data) // 2])  # truncated
    flipped = bytearray(open(path(2), "rb").read())
    flipped[len(flipped) // 2] ^= 0x10
    open(path(2), "wb").write(bytes(flipped))  # one bit
    open(path(3), "wb").write(b"")  # empty
    open(path(4), "wb").write(open(path(0), "rb").read())  # plausible, but chunk 0's
    notes = []
    frame, _, _, reused = tb.generate(m, chunk_columns=2, checkpoint=folder, resume=True,
                                      notes=notes, **TINY)
    assert reused == 1 and len(notes) == 4 and all("recomputed" in n for n in notes)
    assert tb.content_hash(frame) == tb.content_hash(reference)


# ---------------------------------------------------------------- outputs
def test_an_output_that_is_an_input_is_refused(tmp_path, tiny):
    path, _ = tiny
    copy = tmp_path / "t.parquet"
    copy.write_bytes(open(path, "rb").read())
    out = run_cli("stream", "--port", "/dev/null", "--force-n", 1, "--heights",
                  tmp_path / "h.csv", "--table", copy, "--log", copy)
    assert out.returncode == 2 and "is also an input" in out.stderr
    assert load_table(copy).metadata["content_sha256"]  # untouched


@pytest.mark.parametrize("command", [
    ["stream", "--port", "/dev/null", "--force-n", 1, "--heights", "examples/exp2_heights.csv",
     "--log", "{file}/log.parquet"],
    ["solve", "--pressure-kpa", 5, "--force-n", 1, "--profile", "{file}/shape.csv"],
    ["table", "--h-count", 6, "--f-count", 5, "--out", "{file}/t.parquet"],
    ["replay", "--out", "{file}/out"],
    ["bench", "accuracy", "--quick", "--out", "{file}/b"],
])
def test_unwritable_outputs_are_refused_before_the_run(tmp_path, command):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    args = [str(a).replace("{file}", str(blocker)) for a in command]
    out = run_cli(*args)
    assert out.returncode == 2 and "cannot be written" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("name", ["../../x", "/tmp/abs", "a/b", "..", ""])
def test_a_scene_name_is_a_name_not_a_path(name):
    from controller.replay.scene import SceneError, parse_scene
    with pytest.raises(SceneError, match="run.name"):
        parse_scene(f'[run]\nname = "{name}"\n[targets]\nforce_n = [1.0]\n')


# ---------------------------------------------------------- damaged tables
def test_the_hash_covers_the_metadata(tmp_path, tiny):
    """A changed radius (as a bit flip once turned 0.015 into 0.025) is refused."""
    import pyarrow.parquet as pq
    path, _ = tiny
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[tb.METADATA_KEY])
    meta["membrane"]["radius_m"] = 0.025
    bad = tmp_path / "radius.parquet"
    pq.write_table(table.replace_schema_metadata(
        {**table.schema.metadata, tb.METADATA_KEY: json.dumps(meta).encode()}), bad)
    with pytest.raises(TableError, match="metadata do not match"):
        load_table(bad)
    out = run_cli("table-info", bad)
    assert out.returncode == 2 and "Traceback" not in out.stderr


def test_every_single_bit_flip_is_refused_or_harmless(tmp_path, tiny):
    """Seeded sample of one-bit flips over the whole file: each one either
    loads the very same table or raises TableError, never another exception."""
    path, frame = tiny
    data = open(path, "rb").read()
    rng = np.random.default_rng(10)
    positions = rng.choice(len(data) * 8, size=600, replace=False)
    bad = str(tmp_path / "flip.parquet")
    refused = 0
    for bit in positions:
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        with open(bad, "wb") as fh:
            fh.write(bytes(flipped))
        try:
            table = load_table(bad)
        except TableError:
            refused += 1
            continue
        assert tb.content_hash(table.frame) == tb.content_hash(frame)
        assert table.metadata["membrane"] == load_table(path).metadata["membrane"]
    assert refused > 300  # most bytes matter
