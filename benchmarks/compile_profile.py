"""Where a command's compile time goes: numba's own compile events, per
function, in CPU seconds, exclusive of the functions compiled inside them
(a caller's exclusive time includes emitting the code of the callees numba
links into it). Run it on an empty cache:

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_profile.py cli.py solve --pressure-kpa 5 --mass-g 100

The command's own output goes to stdout, the table to stderr. (The
integrator's C functions, membrane/kernels/integrator.py, are compiled
without a dispatcher event: they show as rk45.integrate, compiled inside.)
"""
import os
import runpy
import sys
import time

from numba.core import event

ROWS = 40


class CompileTimes(event.Listener):
    """Collects (function, inclusive, exclusive) CPU seconds of each compile."""

    def __init__(self):
        self.open = []  # [dispatcher, start, seconds of nested compiles]
        self.records = []

    def on_start(self, ev):
        self.open.append([ev.data["dispatcher"], time.process_time(), 0.0])

    def on_end(self, ev):
        dispatcher, start, nested = self.open.pop()
        total = time.process_time() - start
        if self.open:
            self.open[-1][2] += total
        func = getattr(dispatcher, "py_func", dispatcher)
        self.records.append((f"{func.__module__}.{func.__qualname__}", total, total - nested))


def main():
    times = CompileTimes()
    event.register("numba:compile", times)
    script = sys.argv[1]
    sys.argv = sys.argv[1:]
    sys.path.insert(0, os.path.dirname(os.path.abspath(script)))
    start = time.process_time()
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit:
        pass
    total = time.process_time() - start
    by_function = {}
    for name, inclusive, exclusive in times.records:
        row = by_function.setdefault(name, [0, 0.0, 0.0])
        row[0] += 1
        row[1] += exclusive
        row[2] = max(row[2], inclusive)
    print(f"\n# process CPU {total:.1f} s; {len(times.records)} compiles of {len(by_function)} "
          f"functions; exclusive sum {sum(r[1] for r in by_function.values()):.1f} s",
          file=sys.stderr)
    for name, (n, exclusive, inclusive) in sorted(by_function.items(),
                                                  key=lambda kv: -kv[1][1])[:ROWS]:
        print(f"{exclusive:7.2f} s excl {inclusive:7.2f} s incl  x{n}  {name}", file=sys.stderr)


if __name__ == "__main__":
    main()
