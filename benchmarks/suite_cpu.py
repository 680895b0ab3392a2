"""Where the suite's CPU goes: each test's CPU seconds, its own process and every
process it started (a fork server's runs, simulators, clusters, browsers).

A pytest plugin and its report. Run the README's test command with it, then the report:

    export SUITE_CPU_DIR=$(mktemp -d)
    python -m pytest -n auto --dist worksteal -p benchmarks.suite_cpu -q
    python benchmarks/suite_cpu.py $SUITE_CPU_DIR [--top 40]

(``-p benchmarks.suite_cpu`` from the checkout's root, not benchmarks/ on PYTHONPATH,
where its controller.py would shadow the package for every process the suite starts.)

A test's figure is its worker's whole process tree, user + system, over the test's
setup, call and teardown: the process's own time, its reaped children's (which the
kernel adds to it), and every live descendant's with theirs. A process that outlives
its test (a session fixture's cluster) counts in the tests it runs beside; one
that leaves the tree (a daemon's child, re-parented) is missed. On 2 cores the wall
time a test reports under ``--durations`` is its CPU plus waiting on the clock plus
waiting for a core; this says which tests cost the processor. The report ends with
the run's shape: the CPU of the tests ending in each minute (a long test's whole CPU
in the minute it ends) and the last tests to end (a long test started late leaves
the other workers idle at the end).
"""
import json
import os
import sys
import time

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")  # (Linux alone: /proc)


def _stat(pid):
    """(ppid, own CPU ticks, reaped children's CPU ticks) of one process, or None."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            text = fh.read()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    # fields[0] is the state (the third field of proc(5)); utime is the 14th
    return int(fields[1]), int(fields[11]) + int(fields[12]), int(fields[13]) + int(fields[14])


def tree_cpu_s(root=None):
    """CPU seconds of the process root and all its descendants, living and reaped."""
    root = os.getpid() if root is None else root
    stats = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            found = _stat(int(name))
            if found is not None:
                stats[int(name)] = found
    children = {}
    for pid, (ppid, _, _) in stats.items():
        children.setdefault(ppid, []).append(pid)
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        if pid in stats:
            _, own, reaped = stats[pid]
            total += own + reaped
        todo.extend(children.get(pid, ()))
    return total / CLOCK_TICKS


def _out_path():
    folder = os.environ["SUITE_CPU_DIR"]
    return os.path.join(folder, f"cpu-{os.getpid()}.jsonl")


def pytest_runtest_protocol(item, nextitem):
    item.config._suite_cpu_start = (tree_cpu_s(), time.time())


def pytest_runtest_makereport(item, call):
    if call.when != "teardown":
        return
    cpu0, t0 = item.config._suite_cpu_start
    row = {"test": item.nodeid, "cpu_s": round(tree_cpu_s() - cpu0, 2), "start": t0,
           "end": time.time(), "worker": os.getpid()}
    with open(_out_path(), "a") as fh:
        fh.write(json.dumps(row) + "\n")


def report(folder, top=40):
    rows = []
    for name in sorted(os.listdir(folder)):
        with open(os.path.join(folder, name)) as fh:
            rows.extend(json.loads(line) for line in fh if line.strip())
    rows.sort(key=lambda r: -r["cpu_s"])
    total = sum(r["cpu_s"] for r in rows)
    print(f"{len(rows)} tests, {total:.0f} s of CPU in all")
    by_file = {}
    for r in rows:
        name = r["test"].split("::")[0]
        by_file[name] = by_file.get(name, 0.0) + r["cpu_s"]
    print("\nby file:")
    for name, cpu in sorted(by_file.items(), key=lambda kv: -kv[1])[:top]:
        print(f"{cpu:7.1f}  {name}")
    print("\nby test:")
    for r in rows[:top]:
        print(f"{r['cpu_s']:7.1f}  {r['test']}")
    # the run's shape: each minute's CPU against what its workers could have used
    t0 = min(r["start"] for r in rows)
    t1 = max(r["end"] for r in rows)
    workers = sorted({r["worker"] for r in rows})
    print(f"\n{len(workers)} workers, {t1 - t0:.0f} s from the first test's start to the last's end")
    print("minute  tests run  CPU s (tests ending in it)  workers still running at its end")
    for m in range(int((t1 - t0) // 60) + 1):
        lo, hi = t0 + 60 * m, t0 + 60 * (m + 1)
        ending = [r for r in rows if lo <= r["end"] < hi]
        running = {r["worker"] for r in rows if r["end"] >= hi}
        print(f"{m:6d}  {len(ending):9d}  {sum(r['cpu_s'] for r in ending):26.0f}  {len(running)}")
    print("\nthe last tests to end:")
    for r in sorted(rows, key=lambda r: -r["end"])[:8]:
        print(f"{r['end'] - t0:6.0f} s  ({r['end'] - r['start']:5.1f} s long)  {r['test']}")


if __name__ == "__main__":
    args = sys.argv[1:]
    top = 40
    if "--top" in args:
        i = args.index("--top")
        top = int(args[i + 1])
        del args[i:i + 2]
    if len(args) != 1 or not os.path.isdir(args[0]):
        sys.exit("usage: python benchmarks/suite_cpu.py SUITE_CPU_DIR [--top N]")
    report(args[0], top)
