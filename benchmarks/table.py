"""Cost of the default lookup table, against one RK45 integration.

Prints, from one run: the wall time of the default 201 x 161 (h0, F) -> p0
table on all cores, the time per node, and the ratio of the time per node on
one worker to the time of a single RK45 integration of the free region at the
same tolerance (one integration per node is the floor; target <= 3). Both are
measured here, in the same process, so the ratio does not depend on how busy
this shared machine is.

    python benchmarks/table.py
"""
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from membrane import Membrane  # noqa: E402
from membrane.kernels import shooting as K  # noqa: E402
from membrane import tables as tb  # noqa: E402


def one_integration(m, height=0.010, force=2.0, repeats=2000):
    """Median time of one shot at a mid-table node's converged state."""
    eq = m.pressure_for(height, force)
    P, delta, rho_g, omr = eq.shot
    stats = np.zeros(K.N_SOLVE_STATS)
    res = np.zeros(K.N_RESULT)
    K.shoot(P, delta, rho_g, omr, m.kernels.mat, m.kernels.contact, m.rtol, stats, res, K.PROBLEM_MEMBRANE)
    times = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeats):
            K.shoot(P, delta, rho_g, omr, m.kernels.mat, m.kernels.contact, m.rtol, stats, res,
                    K.PROBLEM_MEMBRANE)
        times.append((time.perf_counter() - t) / repeats)
    return float(np.median(times)), stats[K.ST_RK_ACCEPTED] / stats[K.ST_INTEGRATIONS]


def main():
    import numba
    m = Membrane()
    tb.generate(m, h_count=11, f_count=5)  # load the compiled kernels
    workers = numba.config.NUMBA_NUM_THREADS
    walls = []
    for _ in range(3):
        frame, _, seconds, _ = tb.generate(m, workers=workers, progress=False)
        walls.append(seconds)
    nodes = len(frame)
    wall = min(walls)
    one_worker = min(tb.generate(m, workers=1, progress=False)[2] for _ in range(2))
    t_int, steps = one_integration(m)
    ok = frame[frame.status == "ok"]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numba {numba.__version__}")
    print(f"default table: 201 x 161 = {nodes} nodes in {wall:.2f} s wall on {workers} "
          f"workers (target < 5 s)")
    print(f"time per node: {wall / nodes * 1e6:.1f} us wall on {workers} workers, "
          f"{one_worker / nodes * 1e6:.1f} us on one worker")
    print(f"one RK45 integration at rtol {m.rtol:g}: {t_int * 1e6:.1f} us ({steps:.0f} steps)")
    print(f"ratio, one-worker time per node / one integration: "
          f"{one_worker / nodes / t_int:.2f} (target <= 3); integrations per solved node: "
          f"{ok.iterations.mean():.2f}")
    # the default's force axis is graded towards 0; the uniform one, in the same run
    uniform = min(tb.generate(m, workers=1, progress=False, f_grading="uniform")[2]
                  for _ in range(2))
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        sizes = {}
        for grading in ("quadratic", "uniform"):
            f, spec = tb.generate(m, workers=workers, progress=False, f_grading=grading)[:2]
            path = os.path.join(tmp, f"{grading}.parquet")
            tb.write_table(f, spec, path)
            sizes[grading] = os.path.getsize(path)
    print(f"graded against uniform force axis: one-worker time {one_worker:.2f} s against "
          f"{uniform:.2f} s ({one_worker / uniform:.2f}x), file {sizes['quadratic'] / 1e6:.2f} MB "
          f"against {sizes['uniform'] / 1e6:.2f} MB ({sizes['quadratic'] / sizes['uniform']:.2f}x; "
          f"target: both within 1.5x)")


if __name__ == "__main__":
    main()
