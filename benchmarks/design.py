"""Design speed: candidate designs evaluated per second through the
non-dimensional grid, against direct solves of the same designs, in one run.

Target: >= 10,000 designs in under a second (issue 15). The grid is made once
per material (its cost is printed too); a design is then a lookup of its
path pressure and largest stretch. The baseline is what the grid replaces:
a direct solve (Membrane.pressure_for at the stroke) and a profile for the
largest stretch, per design.

    python benchmarks/design.py
"""
import os
import platform
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from membrane import GRAVITY, Membrane, MooneyRivlin  # noqa: E402
from membrane.applications.design import DesignGrid, largest_stretch  # noqa: E402

N = 20_000
DIRECT = 100


def main():
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    force, stroke = 0.2 * GRAVITY, 0.015
    rng = np.random.default_rng(0)
    r = np.exp(rng.uniform(np.log(0.010), np.log(0.050), N))
    h = np.exp(rng.uniform(np.log(0.001), np.log(0.005), N))
    ref = Membrane(0.015, 0.002, MooneyRivlin())
    modulus = ref.tension_scale / (2.0 * ref.thickness)
    H, f = stroke / r, force / (2.0 * h * modulus * r)
    t = time.perf_counter()
    grid = DesignGrid(ref.material, (H.min(), H.max()), (f.min(), f.max()))
    made = time.perf_counter() - t
    grid(H[:10], f[:10])
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        P, L = grid(H, f)
        p_need = P * 2.0 * h * modulus / r
        best = min(best, time.perf_counter() - t)
    per_grid = best / N
    t = time.perf_counter()
    for i in range(DIRECT):
        eq = Membrane(r[i], h[i]).pressure_for(stroke, force)
        largest_stretch(eq)
    per_direct = (time.perf_counter() - t) / DIRECT
    check = np.array([Membrane(r[i], h[i]).pressure_for(stroke, force).pressure
                      for i in range(20)])
    err = np.nanmax(np.abs(p_need[:20] / check - 1))
    print(f"grid made once: {made:.2f} s ({grid.P.size} nodes)")
    print(f"designs through the grid: {N} in {best * 1e3:.1f} ms, {1 / per_grid:,.0f} per s "
          f"(target >= 10,000 in under 1 s)")
    print(f"direct solve + profile per design: {per_direct * 1e3:.2f} ms, {1 / per_direct:,.0f} "
          f"per s; ratio {per_direct / per_grid:,.0f}x")
    print(f"grid against direct pressure on 20 designs: largest relative difference {err:.2e}")


if __name__ == "__main__":
    main()
