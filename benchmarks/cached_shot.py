"""A shot's time in a process that compiled its kernels against one that loaded them.

One shot of the default's kernels (Mooney-Rivlin's named tuple) and one of an Ogden sheet's
(the plain arrays' shared compile, its integrator Ogden's own), each at the converged unknowns
of pressure_for at two working-range states, timed in alternate rounds (the best of each,
benchmarks/solve.py's ``_shot_at`` and ``_best_times``). The same script runs in child
processes on one NUMBA_CACHE_DIR, empty at first: the first child compiles every kernel, the
next ones load them from the cache, as every later process of a user does; then one child
with only the default's integrator C function removed from the cache (it compiles, the rest
loads), and one with only the default's ``shoot`` removed. Nothing of the checkout's own
cache is touched.

    python benchmarks/cached_shot.py          # about a minute on 2 cores

Prints each child's microseconds a shot for the two, and their ratio: benchmarks/solve.py's
"a shot" column for Ogden, which moves with whether that run compiled.
"""
import glob
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
STATES = ((0.010, 1.0), (0.008, 2.0))


def child():
    sys.path.insert(0, HERE)
    sys.path.insert(0, os.path.dirname(HERE))
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import warnings

    from membrane import Membrane, MembraneWarning
    from solve import _best_times, _shot_at, ecoflex_in_each_law
    warnings.filterwarnings("ignore", category=MembraneWarning)
    default = Membrane()
    ogden = Membrane(material=ecoflex_in_each_law()["ogden"])
    cells = []
    for h, F in STATES:
        (og, _), (mr, _) = _shot_at(ogden, h, F), _shot_at(default, h, F)
        t_og, t_mr = _best_times([og, mr])
        cells.append(f"h0 {h * 1e3:g} mm, F {F:g} N: default {t_mr * 1e6:5.1f} us, "
                     f"Ogden {t_og * 1e6:5.1f} us ({t_og / t_mr:.2f}x)")
    print("; ".join(cells))


def main():
    with tempfile.TemporaryDirectory(prefix="cached-shot-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label, fresh in (("compiled in the process", None),
                             ("loaded from the cache", None), ("loaded from the cache", None),
                             ("the integrator compiled", "integrator.integrate_MooneyRivlin*"),
                             ("shoot compiled", "shooting.shoot-*")):
            if fresh:  # that kernel's cache files only: it compiles, the rest loads
                for path in glob.glob(os.path.join(cache, "**", fresh), recursive=True):
                    os.unlink(path)
            proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--child"],
                                  env=env, capture_output=True, text=True, timeout=900)
            if proc.returncode != 0:
                raise SystemExit(proc.stderr)
            print(f"{label:24s} {proc.stdout.strip()}", flush=True)


if __name__ == "__main__":
    child() if sys.argv[1:] == ["--child"] else main()
