import os
import sys

import pytest
from hypothesis import HealthCheck, settings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))

# Deterministic property tests: the same examples every run (seeded), no
# wall-clock deadline (the first call may load numba's cache).
settings.register_profile("ci", derandomize=True, deadline=None, max_examples=40,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")

JIT_DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") == "1"


@pytest.fixture(scope="session")
def ecoflex():
    from membrane import Membrane
    return Membrane()

# the shipped default table, which the lower floors never find on their own
# (the command line resolves it; a test names it)
DEFAULT_TABLE = os.path.join(ROOT, "tables", "default.parquet")
