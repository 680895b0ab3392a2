"""Time to first result: what a new install says while it compiles
(benchmarks/startup.py measures how long)."""
import json

import pytest

from cli_helpers import run_cli
from conftest import JIT_DISABLED

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(JIT_DISABLED, reason="compiles: JIT run only")]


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
