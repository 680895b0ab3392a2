"""The rig over the wire against the replay (issue 27's checks): a scene
replayed in-process, and the same scene's rig served by ``regulator-sim
--protocol modbus --rig`` on a localhost socket and driven by ``stream
--sensors``, closed loop and open loop side by side (each its own simulator,
both in real time), all in the same run.

Prints, per target, the measured force's max error and hysteresis of each,
the ratios wire/replay (wanted: at most 1.5) and closed/open over the wire
(wanted: at most 0.4 for the hysteresis).

    python benchmarks/rig.py                          # exp2_closed_loop: about 21 min
    python benchmarks/rig.py --scene my_short.toml
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = [sys.executable, os.path.join(ROOT, "cli.py")]
WIRE_OVER_REPLAY = 1.5
CLOSED_OVER_OPEN = 0.4


def simulator(scene):
    proc = subprocess.Popen(CLI + ["regulator-sim", "--protocol", "modbus", "--port",
                                   "socket://127.0.0.1:0", "--rig", scene],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, proc.stdout.readline().strip()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=os.path.join(ROOT, "scenes", "exp2_closed_loop.toml"))
    args = parser.parse_args()
    out = tempfile.mkdtemp(prefix="rig-bench-")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
          f"{os.cpu_count()} cores; scene {args.scene}")
    # the replay first: its solves would load the machine the real-time streams run on
    replay = subprocess.run(CLI + ["replay", "--scene", args.scene, "--out",
                                   os.path.join(out, "replay")], capture_output=True, text=True)
    if replay.returncode != 0:
        raise SystemExit(f"replay failed:\n{replay.stdout}{replay.stderr}")
    sims = [simulator(args.scene) for _ in range(2)]
    streams = {}
    try:
        for mode, (_, port) in zip(("closed-loop", "open-loop"), sims):
            streams[mode] = subprocess.Popen(
                CLI + ["stream", "--protocol", "modbus", "--port", port, "--sensors", "--scene",
                       args.scene, "--mode", mode, "--timeout-ms", "500",
                       "--log", os.path.join(out, f"{mode}.parquet")],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for mode, proc in streams.items():
            o, e = proc.communicate()
            if proc.returncode != 0:
                raise SystemExit(f"stream {mode} failed:\n{o}{e}")
            print(next(line for line in o.splitlines() if line.startswith("streamed")))
    finally:
        for proc, _ in sims:
            proc.terminate()
            proc.wait()
    read = {mode: json.load(open(os.path.join(out, f"{mode}.summary.json")))
            for mode in streams}
    read["replay"] = json.load(open(os.path.join(out, "replay", "summary.json")))
    print(f"{'target':>7} {'figure':>14} {'replay':>8} {'closed':>8} {'open':>8} "
          f"{'closed/replay':>14} {'closed/open':>12}")
    ok = True
    for r, c, o in zip(*(read[k]["targets"] for k in ("replay", "closed-loop", "open-loop"))):
        for key in ("max_rel_error", "hysteresis"):
            wire = c[key] / r[key]
            versus = c[key] / o[key]
            ok &= wire <= WIRE_OVER_REPLAY and (key != "hysteresis" or versus <= CLOSED_OVER_OPEN)
            print(f"{r['force_n']:6.2f}N {key:>14} {r[key] * 100:7.2f}% {c[key] * 100:7.2f}% "
                  f"{o[key] * 100:7.2f}% {wire:14.2f} {versus:12.2f}")
    print(f"wanted: closed/replay <= {WIRE_OVER_REPLAY}, closed/open hysteresis <= "
          f"{CLOSED_OVER_OPEN}: {'met' if ok else 'NOT met'}; logs in {out}")


if __name__ == "__main__":
    main()
