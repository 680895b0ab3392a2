"""The same code as plain Python: the `nojit` subset under NUMBA_DISABLE_JIT=1."""
import os
import subprocess
import sys

import pytest

from conftest import JIT_DISABLED, ROOT


@pytest.mark.slow
@pytest.mark.skipif(JIT_DISABLED, reason="this is the runner of the no-JIT subset itself")
def test_nojit_subset_passes():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "nojit", "-p",
                           "no:cacheprovider", os.path.join(ROOT, "tests")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    tail = proc.stdout[-3000:]
    assert proc.returncode == 0, tail
    assert " passed" in tail and " failed" not in tail
