"""What a second worker buys a campaign (issue 28's check): the issue's
12-run campaign (two values x six seeds, two trials each, scenes/exp2_paper's
effects) as one whole `sweep` command on --workers 1 and on --workers 2, in
the same run, each from a fresh folder; the rows checked the same to the bit.

Prints each command's wall seconds and the ratio (wanted: at least 1.6 on
2 cores). The whole command is timed: the cluster's start, the workers'
imports and kernel loads, the runs, the parquet and the figure.

    python benchmarks/sweep.py            # about 2 minutes on 2 cores

With --one-process, the same campaign's runs in this one process instead, no cluster: the
CPU seconds of the first run (the kernels' load, the table, the surface) and of each later
one (what a worker pays a run once loaded; issue 40's campaign figures).

    python benchmarks/sweep.py --one-process    # about 15 s
"""
import os
import platform
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = [sys.executable, os.path.join(ROOT, "cli.py")]
WANTED = 1.6
CAMPAIGN = """scene = "exp2_paper"
seeds = 6
[vary]
"trajectory.h_turn_mm" = [12.0, 15.0]
"run.trials" = [2]
"""


def one_process():
    """CPU seconds of the campaign's runs, one after another in this process."""
    sys.path.insert(0, ROOT)
    from controller.replay.campaign import Campaign, run_row
    from membrane_actuator.data_paths import default_table_path, find
    campaign = Campaign(CAMPAIGN, "campaign", find=find, table=default_table_path())
    cpu = []
    for run in campaign.runs:
        t0 = time.process_time()
        run_row(run, campaign.scene(run), campaign.table(run))
        cpu.append(time.process_time() - t0)
    later = sorted(cpu[1:])
    print(f"{len(cpu)} runs in one process: the first {cpu[0]:.2f} s of CPU, the later ones "
          f"{later[0]:.2f}-{later[-1]:.2f} s (median {later[len(later) // 2]:.2f} s, "
          f"mean {sum(later) / len(later):.2f} s)")


def main():
    if "--one-process" in sys.argv[1:]:
        return one_process()
    import pandas as pd
    folder = tempfile.mkdtemp(prefix="sweep-bench-")
    campaign = os.path.join(folder, "campaign.toml")
    with open(campaign, "w") as fh:
        fh.write(CAMPAIGN)
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
          f"{os.cpu_count()} cores")
    # one untimed run first: the kernels compiled into the cache, as a user's second campaign
    subprocess.run(CLI + ["sweep", campaign, "--out", os.path.join(folder, "warm"),
                          "--workers", "1"], check=True, capture_output=True)
    walls, rows = {}, {}
    for workers in (1, 2):
        out = os.path.join(folder, f"w{workers}")
        t0 = time.perf_counter()
        proc = subprocess.run(CLI + ["sweep", campaign, "--out", out, "--workers", str(workers)],
                              capture_output=True, text=True)
        walls[workers] = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(proc.stdout + proc.stderr)
        rows[workers] = pd.read_parquet(os.path.join(out, "runs.parquet"))
        print(f"--workers {workers}: {walls[workers]:6.1f} s wall, {len(rows[workers])} rows")
    same = rows[1].equals(rows[2])
    ratio = walls[1] / walls[2]
    print(f"speed-up {ratio:.2f}x (wanted: at least {WANTED}); rows the same to the bit: {same}")


if __name__ == "__main__":
    main()
