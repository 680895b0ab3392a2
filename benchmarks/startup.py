"""Time to first result: each command as a new user meets it, in a fresh
process whose NUMBA_CACHE_DIR is an empty folder, against the same command
run again warm (the cache it just made) in the same run.

Prints, per row, the process's CPU seconds (user + sys of the child, from
the operating system's own accounting) and its wall seconds, cold and warm,
and their difference, what compiling costs the command.
"then" rows start from the cache the solve row left (a user's second
command): what each further mode costs to compile on top of it; the law rows,
what a sheet of another law costs on it, and a third law after that (each law's
integrator is its own; the searches are shared).

    python benchmarks/startup.py            # about 2 minutes on 2 cores

The checkout's bytecode is written first (compileall), as pip writes an installed wheel's:
where PYTHONDONTWRITEBYTECODE is set (as on this project's development machines) an editable
checkout never writes it, and every command then compiles some 80 modules from source,
about 0.05 s of a warm solve's CPU (interleaved runs, 2026-12-25) that no installed user pays.
"""
import compileall
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = [sys.executable, os.path.join(ROOT, "cli.py")]
# CPU s: issue 40's (issue 24's were 20, 40, 10 and 1.0)
TARGETS = {"solve": 8.0, "replay": 15.0, "then": 5.0, "warm solve": 0.9, "readme": None,
           "law": None}
# the Ecoflex 00-50 fits of benchmarks/solve.py, rounded: a sheet of another law, whose
# kernels are the plain arrays' shared compile, and a third law on top of it, which compiles
# its own integrator alone
OTHER_LAWS = [("then a Gent sheet", "gent:mu=20273,jm=17.7"),
              ("then an Ogden sheet after it", "ogden:mu1=16090,alpha1=2,mu2=-10030,alpha2=-2")]


def run(args, cache, cwd, stdin=None):
    """(CPU s, wall s) of one command, checked to succeed."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, input=stdin,
                          timeout=1800)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args[1:])} failed:\n{proc.stdout}\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def stream(cache, work):
    """A one-second stream to the simulated regulator (started warm, so that
    only the stream's own compile is timed)."""
    heights = os.path.join(work, "heights.csv")
    with open(heights, "w") as fh:
        fh.write("t_s,height_mm\n0,5\n1,6\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    sim = subprocess.Popen(CLI + ["regulator-sim", "--ideal"], stdout=subprocess.PIPE, text=True,
                           env=env, cwd=work)
    try:
        port = sim.stdout.readline().strip()
        return run(CLI + ["stream", "--port", port, "--force-n", "1", "--heights", heights],
                   cache, work)
    finally:
        sim.terminate()
        sim.wait(timeout=10)


FLOOR = """import os
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the commands set it
import numpy as np
from numba import njit


@njit(cache=True)
def one(x):
    return x[0] + 1.0


one(np.zeros(2))
"""


def numba_floor(work):
    """(cold, warm) of the least a numba program costs: import numpy and
    numba, and call one cached @njit function of an array. A warm command
    cannot go below its warm figure (numba loads its typing registries, and
    with them scipy.linalg for its BLAS check, at the first call)."""
    script = os.path.join(work, "numba_floor.py")
    with open(script, "w") as fh:
        fh.write(FLOOR)
    cache = os.path.join(work, "cache-floor")
    os.mkdir(cache)
    return run([sys.executable, script], cache, work), run([sys.executable, script], cache, work)


def write_bytecode():
    """Write the checkout's bytecode into its __pycache__ folders, as pip does for a wheel."""
    for package in ("membrane", "controller", "membrane_actuator"):
        compileall.compile_dir(os.path.join(ROOT, package), quiet=1)
    compileall.compile_file(os.path.join(ROOT, "cli.py"), quiet=1)


def main():
    write_bytecode()
    work = tempfile.mkdtemp(prefix="startup-")
    rows = []
    try:
        solve = ["solve", "--pressure-kpa", "5", "--mass-g", "100"]
        cache = os.path.join(work, "cache-solve")
        os.mkdir(cache)
        cold = run(CLI + solve, cache, work)
        warm = run(CLI + solve, cache, work)
        rows.append(("cli.py " + " ".join(solve), "solve", cold, warm))
        then = [("inverse solve", CLI + ["solve", "--height-mm", "10", "--force-n", "1"]),
                ("table", CLI + ["table", "--h-count", "51", "--f-count", "41", "--out",
                                 os.path.join(work, "t.parquet")]),
                ("design", CLI + ["design", "--mass-g", "200", "--stroke-mm", "15",
                                  "--p-max-kpa", "15"])]
        for name, args in then:
            cold_then = run(args, cache, work)
            rows.append((f"then {name}", "then", cold_then, run(args, cache, work)))
        rows.append(("then stream (1 s at 100 Hz)", "then", stream(cache, work),
                     stream(cache, work)))
        for name, spec in OTHER_LAWS:
            args = CLI + solve[:3] + ["--force-n", "1", "--material", spec]
            rows.append((name, "law", run(args, cache, work), run(args, cache, work)))
        replay = ["replay", "--scene", os.path.join(ROOT, "scenes", "exp2_ideal.toml"), "--out",
                  os.path.join(work, "out")]
        cache = os.path.join(work, "cache-replay")
        os.mkdir(cache)
        cold = run(CLI + replay, cache, work)
        rows.append(("cli.py replay --scene exp2_ideal (empty cache)", "replay", cold,
                     run(CLI + replay, cache, work)))
        readme = ["replay", "--out", os.path.join(work, "out-paper")]  # the README's set-up
        cache = os.path.join(work, "cache-readme")
        os.mkdir(cache)
        cold = run(CLI + readme, cache, work)
        rows.append(("cli.py replay (exp2_paper, empty cache)", "readme", cold,
                     run(CLI + readme, cache, work)))
        floor = numba_floor(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"# {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"{time.strftime('%Y-%m-%d')}; CPU = user + sys of the process")
    print(f"{'first command on an empty cache':52} {'cold CPU':>9} {'cold wall':>10} "
          f"{'warm CPU':>9} {'warm wall':>10} {'compiling':>10} {'target':>8}")
    for label, kind, (c_cpu, c_wall), (w_cpu, w_wall) in rows:
        target = "" if TARGETS[kind] is None else f"{TARGETS[kind]:7.1f}s"
        print(f"{label:52} {c_cpu:8.1f}s {c_wall:9.1f}s {w_cpu:8.2f}s {w_wall:9.2f}s "
              f"{c_cpu - w_cpu:9.1f}s {target:>8}")
    w_cpu = rows[0][3][0]
    print(f"{'warm solve (the first row, run again)':52} {'':9} {'':10} {w_cpu:8.2f}s "
          f"{rows[0][3][1]:9.2f}s {'':10} {TARGETS['warm solve']:7.1f}s")
    print(f"{'numba alone: one cached @njit call (the floor)':52} {floor[0][0]:8.1f}s "
          f"{floor[0][1]:9.1f}s {floor[1][0]:8.2f}s {floor[1][1]:9.2f}s")
    print("compiling = cold CPU - warm CPU; targets are of the cold CPU (the warm solve's: "
          "its CPU)")


if __name__ == "__main__":
    main()
