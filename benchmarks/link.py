"""The Modbus link's time per tick on a rig, before and after the contiguous
inputs are read in one request (issue 35, item 7).

A tick on a rig reads the height and the force and writes the command, then
reads the monitor back. Before: four requests (height, force, write,
monitor), one a register. After: two (the write, then one read of the
monitor, the height and the force, which sit in three contiguous input
registers of the shipped rig profile). Both run in this one process against
the same simulated module (``regulator-sim --protocol modbus``, its RS-485
line on a pseudo-terminal timed at the profile's 115200 baud), back to
back, as many ticks as fit in the time given; then the same over Modbus TCP
on localhost, where there is no line to wait for. Printed: the line's floor
per tick (DeviceProfile.exchange_time_s), the measured median tick, and the
ratio after / before.

    python benchmarks/link.py [--ticks N]
"""
import argparse
import os
import platform
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from controller.link.modbus_driver import ModbusDriver  # noqa: E402
from controller.link.register_map import load_profile  # noqa: E402

RIG = os.path.join(ROOT, "devices", "generic_aio_rig.toml")


def ticks(driver, n):
    """Seconds per tick of n ticks (read the sensors, write, read back)."""
    out = []
    for k in range(n):
        t = time.perf_counter()
        driver.read_sensors()
        driver.set_pressure(5000.0 + 10.0 * (k % 50))
        out.append(time.perf_counter() - t)
    return out


def run(port, n):
    """{merged: median s per tick} on one simulator, the two ways alternating."""
    samples = {False: [], True: []}
    for _ in range(5):  # alternating rounds: the machine's load falls on both
        for merged in samples:  # one link at a time: a port is opened exclusively
            driver = ModbusDriver(port, RIG, timeout_s=0.2, merged=merged)
            try:
                driver.identify()
                samples[merged] += ticks(driver, n // 5)
                driver.vent()
            finally:
                driver.close()
    return {m: statistics.median(s) for m, s in samples.items()}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=1000, help="ticks each way")
    args = p.parse_args()
    device = load_profile(RIG)
    print(f"{time.strftime('%Y-%m-%d %H:%M')} on {platform.machine()}, {os.cpu_count()} cores, "
          f"{device.name}, {device.baud} baud")
    for merged in (False, True):
        floor = device.exchange_time_s(sensors=True, merged=merged)
        print(f"  the line's floor per tick, {'one read' if merged else 'a read an input'}: "
              f"{floor * 1e3:.2f} ms (at most {1.0 / floor:.0f} Hz)")
    for where in ("pty", "tcp://127.0.0.1:0"):
        sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                                "--protocol", "modbus", "--ideal", "--device-profile", RIG,
                                "--port", where], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
        try:
            port = sim.stdout.readline().strip()
            got = run(port, args.ticks)
        finally:
            sim.terminate()
            sim.wait()
        print(f"  {where.split(':')[0]:4s}: median tick {got[False] * 1e3:.2f} ms before, "
              f"{got[True] * 1e3:.2f} ms after: ratio {got[True] / got[False]:.2f}")


if __name__ == "__main__":
    main()
