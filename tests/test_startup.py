"""Time to first result: what a new install says while it compiles
(benchmarks/startup.py measures how long)."""
import json

import pytest

from cli_helpers import run_cli
from conftest import JIT_DISABLED

@pytest.mark.slow
@pytest.mark.skipif(JIT_DISABLED, reason="compiles: JIT run only")
def test_a_cold_cache_says_it_compiles_once(tmp_path):
    """The first solve on an empty numba cache says, in one line on stderr,
    that it compiles; the JSON on stdout stays clean; the second says nothing."""
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    first = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 100, "--json", env=env)
    assert first.returncode == 0, first.stderr
    assert "compiling the solver for this processor, once: about" in first.stderr
    assert len(first.stderr.strip().splitlines()) == 1
    assert json.loads(first.stdout)["height_mm"] > 0
    again = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 100, "--json", env=env)
    assert again.returncode == 0 and again.stderr == ""
    assert json.loads(again.stdout) == json.loads(first.stdout)


def test_one_stamp_for_every_kernel_cache(tmp_path, monkeypatch):
    """A cache made for other kernel sources is removed before any kernel is
    loaded from it (a stale caller of the integrator's C functions would
    crash); one made for these sources is kept."""
    import types

    from membrane.kernels import cache
    kernel = types.SimpleNamespace(_cache=types.SimpleNamespace(_cache_path=str(tmp_path)))
    stale = [tmp_path / "shooting.shoot-1.py311.nbi", tmp_path / "shooting.shoot-1.py311.1.nbc"]
    for path in stale:
        path.write_bytes(b"old")
    (tmp_path / cache.MARKER).write_text("a hash of other sources\n")
    monkeypatch.setattr(cache, "_CHECKED", [])
    cache.check_once(kernel)
    assert not any(p.exists() for p in stale)
    assert (tmp_path / cache.MARKER).read_text().strip() == cache.sources_hash()
    stale[0].write_bytes(b"new")
    monkeypatch.setattr(cache, "_CHECKED", [])
    cache.check_once(kernel)  # the stamp agrees: the cache stays
    assert stale[0].exists()
