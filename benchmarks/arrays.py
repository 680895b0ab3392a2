"""Arrays (issue 41): the array controller's query, and an 8-channel stream on the wire.

- The array controller's one call for 8 channels against its call for one channel, the
  same table each (target: at most 2x), and against 8 scalar ForceController calls.
- An 8-channel stream at 50 Hz (a regulator, a height sensor and a load cell a channel:
  8 outputs, 24 inputs) against `regulator-sim --array --rig`, closed loop on the load
  cells, over a pseudo-terminal at 115200 baud (Modbus RTU) and over Modbus TCP (target:
  under 1 % late ticks each), beside the line's floor for the tick
  (ArrayProfile.exchange_time_s).

    python benchmarks/arrays.py [--seconds 20]
"""
import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from _timing import per_call  # noqa: E402

CHANNELS = 8


def profile_text(n):
    """An n-channel rig: outputs 0..n-1, monitors 0..n-1, heights n..2n-1, forces 2n..3n-1."""
    out = ['[module]', 'name = "benchmark array"', 'unit_id = 1', 'baud = 115200',
           'watchdog_s = 0.5']
    for k in range(n):
        out += ['[[channel]]', f'name = "c{k}"', 'table = "default"',
                '[channel.output]', 'function = 16', f'register = {k}',
                'counts_per_volt = 1000', 'max_counts = 10000', 'safe_counts = 0',
                '[channel.input]', 'function = 4', f'register = {k}', 'counts_per_volt = 1000',
                '[channel.regulator]', 'volts_full_scale = 10.0',
                'pressure_full_scale_kpa = 100.0',
                '[channel.inputs.height]', f'register = {n + k}', 'scale = 2.5e-6',
                'min = 0.0', 'max = 0.025',
                '[channel.inputs.force]', f'register = {2 * n + k}', 'scale = 1e-3',
                'min = 0.0', 'max = 10.0']
    return "\n".join(out) + "\n"


def schedule_text(n, seconds):
    """Every channel: 0.5 to 1.5 N and back, its plate at 6 to 12 mm, over ``seconds``."""
    t = np.linspace(0.0, seconds, 9)
    cols = ["t_s"] + [f"c{k}_{c}" for k in range(n) for c in ("force_n", "height_mm")]
    rows = [",".join(cols)]
    for i, ti in enumerate(t):
        vals = [f"{ti:g}"]
        for k in range(n):
            vals += [f"{0.5 + 0.125 * (i if i <= 4 else 8 - i):g}", f"{6 + 0.5 * k:g}"]
        rows.append(",".join(vals))
    return "\n".join(rows) + "\n"


def controller_ratio():
    from controller import ForceController
    from controller.array.controller import ArrayController
    from membrane import load_table
    fc = ForceController(load_table(os.path.join(ROOT, "tables", "default.parquet")))
    one = ArrayController([fc], ["a"])
    many = ArrayController([fc] * CHANNELS, [f"c{k}" for k in range(CHANNELS)])
    h1, f1 = np.array([0.01]), np.array([1.0])
    hn, fn = np.full(CHANNELS, 0.01), np.full(CHANNELS, 1.0)
    t1 = per_call(lambda: one.pressures(h1, f1), 20000)
    tn = per_call(lambda: many.pressures(hn, fn), 20000)
    ts = per_call(lambda: [fc.pressure(0.01, 1.0) for _ in range(CHANNELS)], 5000)
    print(f"array controller: 1 channel {t1 * 1e6:.2f} us, {CHANNELS} channels {tn * 1e6:.2f} us "
          f"a call: {tn / t1:.2f}x (target <= 2x); {CHANNELS} scalar ForceController calls "
          f"{ts * 1e6:.2f} us ({ts / tn:.1f}x the array's one call)")


def stream(port, profile, schedule, rate, env):
    sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                            "--array", profile, "--rig", schedule, "--port", port],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = sim.stdout.readline().strip()
        out = subprocess.run([sys.executable, os.path.join(ROOT, "cli.py"), "stream",
                              "--port", url, "--array", profile, "--schedule", schedule,
                              "--sensors", "--mode", "closed-loop", "--rate-hz", str(rate)],
                             capture_output=True, text=True, env=env)
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    m = re.search(r"(\d+) of (\d+) late \(([\d.]+) %", out.stdout)
    if out.returncode != 0 or m is None:
        return f"failed (exit {out.returncode}): {out.stderr.strip()[-300:]}"
    worst = re.search(r"worst ([\d.]+) ms", out.stdout)
    return (f"{m.group(1)} of {m.group(2)} ticks late ({m.group(3)} %; target < 1 %), worst "
            f"{worst.group(1)} ms over")


def main(argv=None):
    import numba
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="each stream's length")
    args = ap.parse_args(argv)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numba {numba.__version__}")
    controller_ratio()
    from controller.array.profile import load_array
    with tempfile.TemporaryDirectory() as tmp:
        profile = os.path.join(tmp, "array8.toml")
        schedule = os.path.join(tmp, "schedule.csv")
        with open(profile, "w") as fh:
            fh.write(profile_text(CHANNELS))
        with open(schedule, "w") as fh:
            fh.write(schedule_text(CHANNELS, args.seconds))
        floor = load_array(profile).exchange_time_s(True)
        print(f"{CHANNELS} channels at 115200 baud, a height sensor and a load cell each: the "
              f"line's floor for a tick {floor * 1e3:.2f} ms ({1 / floor:.0f} Hz at most)")
        env = dict(os.environ, MEMBRANE_ACTUATOR_DATA=tmp)
        for port, what in (("pty", "pseudo-terminal, Modbus RTU at 115200 baud"),
                           ("tcp://127.0.0.1:0", "Modbus TCP, localhost")):
            print(f"{CHANNELS}-channel stream at 50 Hz for {args.seconds:g} s, {what}: "
                  f"{stream(port, profile, schedule, 50, env)}")


if __name__ == "__main__":
    main()
