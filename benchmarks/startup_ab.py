"""A cold command in two checkouts, interleaved: how compile time moved.

Each run is a fresh process on an empty numba cache, in a folder of its own;
the figure is the child's CPU (user + sys, the operating system's
accounting), the ratio B/A per pair (the order alternates, so a machine
that slows or speeds through the run biases neither), and their median.

    python benchmarks/startup_ab.py OLD_CHECKOUT NEW_CHECKOUT --pairs 4 -- solve --pressure-kpa 5 --force-n 1

With --warm, each checkout keeps one numba cache for the whole run, filled by
an untimed first run: what a command costs once compiled (issue 40's warm
replay and campaign, before and after).

    python benchmarks/startup_ab.py OLD NEW --warm --pairs 3 -- replay --scene exp2_ideal
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile


def cold_cpu(tree, args, cache=None):
    """CPU seconds of ``cli.py args`` from ``tree`` on an empty cache (or on ``cache``)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache or tempfile.mkdtemp(), PYTHONPATH=tree)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, os.path.join(tree, "cli.py"), *args],
                          cwd=tempfile.mkdtemp(), env=env, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: {' '.join(args)} failed:\n{proc.stderr}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     usage="%(prog)s A B [--pairs N] -- COMMAND ...")
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--warm", action="store_true",
                        help="one cache per checkout, filled by an untimed first run")
    argv = sys.argv[1:]
    if "--" not in argv:
        parser.error("give the command after --")
    args = parser.parse_args(argv[:argv.index("--")])
    command = argv[argv.index("--") + 1:]
    ratios = []
    caches = {tree: tempfile.mkdtemp() if args.warm else None for tree in (args.a, args.b)}
    for tree, cache in caches.items():
        if cache:
            cold_cpu(tree, command, cache)
    for k in range(args.pairs):
        order = (args.a, args.b) if k % 2 == 0 else (args.b, args.a)
        cpu = {tree: cold_cpu(tree, command, caches[tree]) for tree in order}
        ratios.append(cpu[args.b] / cpu[args.a])
        print(f"pair {k}: A {cpu[args.a]:.2f} s, B {cpu[args.b]:.2f} s, B/A {ratios[-1]:.3f}",
              flush=True)
    print(f"median B/A {statistics.median(ratios):.3f} over {len(ratios)} pairs")


if __name__ == "__main__":
    main()
