"""Load control inside the three-equilibria windows against the path solve.

    python -m membrane.verification.window_check [--states N] [--seed S]

For laws whose path turns under working loads (a Yeoh fit of Ecoflex 00-50,
Gent jm = 40 and 17.7), random heavy states in and around the windows of
membrane/multi_root_windows.py: Membrane.solve (the fast search, the march down from
the hump's top or Newton from the material's cold-start surface below it,
or the path, as it picks; --no-surface: without the surface) against the path solve along the
contact radius called directly (kernels.shooting.solve_load_by_contact, a second
method). Where they differ, the height scan of pressure_for (unique at each
height) says which returned the smallest-stretch state. Prints, per law, the
states compared, disagreements, and integrations per solve.
"""
import argparse
import math

import numpy as np

from ..kernels import shooting
from ..kernels import status
from .._results import buffers
from ..materials import Gent, Yeoh
from ..model import Membrane

LAWS = (Yeoh(13871.8, -1132.6, 125.8), Gent(16e3, 40.0), Gent(20.3e3, 17.7))
F_TOP = 60.0  # non-dimensional loads up to this (about 50 N on the default sheet)
P_TOP = 60e3  # Pa


def _first_crossing_height(m, p, F):
    """Return the smallest height on a fine grid whose inverse pressure reaches p."""
    hs = np.geomspace(1e-4, 0.03, 400)
    for h in hs:
        if m.pressure_for(h, F, warn=False).pressure >= p:
            return h
    return math.inf


def check(material, n: int, rng, surface: bool = True):
    """Compare ``n`` random heavy states of ``material`` with the path solve (``rng``)."""
    m = Membrane(material=material)
    if surface:  # (what a process has after BUILD_AFTER cold solves of the material)
        m.prepare_cold_start()
    w = m.window_table()
    compared, its, disagree = 0, [], []
    for _ in range(n):
        f = math.exp(rng.uniform(math.log(m.heavy_load()), math.log(F_TOP)))
        i = int(np.searchsorted(w.loads, f))
        if i == 0 or i >= w.loads.size or math.isnan(w.lows[i]) or math.isnan(w.lows[i - 1]):
            continue
        lo, hi = min(w.lows[i], w.lows[i - 1]), max(w.highs[i], w.highs[i - 1])
        P = rng.uniform(0.9 * lo, 1.05 * hi) * f
        p, F = P * m.pressure_scale, f * m.force_scale
        if p > P_TOP:
            continue
        eq = m.solve(p, F, warn=False)
        stats, res = buffers()
        if shooting.solve_load_by_contact(P, f, m.kernels.mat, m.kernels.contact, m.rtol, stats, res,
                                   math.inf) != status.OK:
            continue  # the path solve itself gives up there (no reference)
        compared += 1
        its.append(eq.integrations)
        if abs(eq.stretch0 - 1.0 - res[shooting.R_DELTA]) > 1e-6 * res[shooting.R_DELTA]:
            h_ref = _first_crossing_height(m, p, F)
            disagree.append((p, F, eq.stretch0, 1.0 + res[shooting.R_DELTA],
                             "solve right" if eq.height <= h_ref * 1.02 else "solve WRONG"))
    return compared, np.array(its), disagree


def main(argv=None) -> None:
    """Run the check from the command line (``argv``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=300, help="random draws per law")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-surface", action="store_true",
                    help="without the material's cold-start surface (the march down from "
                    "the hump's top alone)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    for material in LAWS:
        compared, its, disagree = check(material, args.states, rng, not args.no_surface)
        print(f"{material.spec()}: {compared} states, {len(disagree)} disagree; integrations "
              f"median {np.median(its):.0f}, mean {its.mean():.1f}, over 100 in "
              f"{(its > 100).sum()}")
        for row in disagree:
            print("   p = %.6g Pa, F = %.6g N: solve l0 %.6g, path l0 %.6g: %s" % row)


if __name__ == "__main__":
    main()
