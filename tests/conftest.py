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


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker more than the processor has cores.

    A third of the suite's time on 2 workers was real-time streams, simulators and
    browsers waiting on the clock (the processor 75 % busy over a clean-clone run,
    2026-12-25); a third worker fills that: 1102 tests in 359 s on 3 workers against
    480 s on 2, and 368 s on 4 (docs/accuracy-and-speed.md). Measured on 2 cores only.
    """
    cores = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
             else os.cpu_count() or 1)
    return cores + 1

# The user's own default table (table --as-default) would be every command's
# default, the suite's included: the suite runs with a user data folder of
# its own, empty, so a developer's choice never changes what a test sees.
if "MEMBRANE_ACTUATOR_DATA_SUITE" not in os.environ:
    import tempfile
    os.environ["MEMBRANE_ACTUATOR_DATA_SUITE"] = tempfile.mkdtemp(prefix="membrane-suite-data-")
os.environ["MEMBRANE_ACTUATOR_DATA"] = os.path.join(
    os.environ["MEMBRANE_ACTUATOR_DATA_SUITE"], "userdata")


def _shipped_hashes():
    """sha256 of every file the package ships (tables, scenes, examples, devices)."""
    import hashlib

    from membrane_actuator.data_paths import KINDS
    found = {}
    for kind in KINDS:
        folder = os.path.join(ROOT, kind)
        for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
            path = os.path.join(folder, name)
            if os.path.isfile(path):
                with open(path, "rb") as fh:
                    found[os.path.join(kind, name)] = hashlib.sha256(fh.read()).hexdigest()
    return found


def pytest_sessionstart(session):
    if not hasattr(session.config, "workerinput"):  # the controlling process alone
        session.config._shipped_before = _shipped_hashes()


def pytest_sessionfinish(session, exitstatus):
    """No test, and no command a test runs, writes a file the package ships."""
    before = getattr(session.config, "_shipped_before", None)
    if before is None:
        return
    after = _shipped_hashes()
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    if changed:
        session.config.get_terminal_writer().line(
            f"FAILED: shipped files written, added or removed during the run: {changed}",
            red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session")
def ecoflex():
    from membrane import Membrane
    return Membrane()

# the shipped default table, which the lower floors never find on their own
# (the command line resolves it; a test names it)
DEFAULT_TABLE = os.path.join(ROOT, "tables", "default.parquet")
