"""Controller speed: interpolant queries and streaming jitter, in one run.

- One scalar query from Python (target <= 2 us), beside scipy's
  RectBivariateSpline.ev on the same table, a scalar call (the baseline).
- Vectorised queries per second (target >= 10 million), beside the same
  scipy call on the same arrays.
- Streaming at 100 Hz and 1 kHz over a pseudo-terminal to a simulated
  regulator in its own process (target < 1 % missed deadlines at 1 kHz),
  beside the same loop with a do-nothing driver (the baseline: what the
  timing loop alone misses on this machine).
- The Modbus RTU path in the same run: the simulated
  analogue-output module (its RS-485 line timed at the device profile's
  baud), streaming at 100 Hz, then the highest rate of a ladder that keeps
  < 1 % missed deadlines, beside what the line's bit time allows in theory
  (DeviceProfile.exchange_time_s: one write and one read a tick).

    python benchmarks/controller.py
"""
import os
import platform
import subprocess
import sys
import time

import numpy as np
from scipy.interpolate import RectBivariateSpline

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the checkout first: this script's own folder (on the path already, for
# _timing) holds this file, controller.py, which must not shadow the package
sys.path.insert(0, ROOT)
from controller import (K8P, Codec, ForceController, HeightSource, K8PDriver,  # noqa: E402
                        SerialTransport, SetpointChain, run_stream)
from membrane import load_table  # noqa: E402
DEFAULT_TABLE = os.path.join(ROOT, "tables", "default.parquet")
PROFILE = os.path.join(ROOT, "devices", "generic_ao.toml")
from _timing import per_call  # noqa: E402


class NullDriver:
    profile = None

    def wire_value(self, p):
        return float(p)

    def set_pressure(self, p):
        return p

    def vent(self):
        pass


def stream_once(driver, fc, rate, seconds):
    heights = HeightSource([0.0, seconds / 2, seconds], [0.005, 0.015, 0.005])
    chain = SetpointChain.for_profile(getattr(driver, "profile", None) or K8P)
    return run_stream(driver, fc, chain, heights, 1.0, rate_hz=rate, vent_at_end=False)


def main():
    table = load_table(DEFAULT_TABLE)
    fc = ForceController(table)
    forces, heights = table.axes()
    spline = RectBivariateSpline(heights, forces, table.values("pressure_pa").T, kx=3, ky=3)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    ours = per_call(lambda: fc.pressure(0.0123, 1.37), 100000, rounds=5)
    theirs = per_call(lambda: spline.ev(0.0123, 1.37), 20000, rounds=5)
    print(f"scalar query: {ours * 1e6:.2f} us (target <= 2 us); scipy "
          f"RectBivariateSpline.ev {theirs * 1e6:.2f} us; ratio {theirs / ours:.1f}x")
    rng = np.random.default_rng(0)
    n = 2_000_000
    hs, fs = rng.uniform(0, 0.02, n), rng.uniform(0, 4, n)
    fc.pressure(hs[:10], fs[:10])
    t_ours = min(_timed(lambda: fc.pressure(hs, fs)) for _ in range(3))
    t_theirs = min(_timed(lambda: spline.ev(hs, fs)) for _ in range(2))
    print(f"vectorised: {n / t_ours / 1e6:.1f} million queries/s (target >= 10); scipy "
          f"{n / t_theirs / 1e6:.1f} million/s; ratio {t_theirs / t_ours:.1f}x")
    sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                            "--ideal"], stdout=subprocess.PIPE, text=True)
    try:
        port = sim.stdout.readline().strip()
        with SerialTransport(port) as transport:
            driver = K8PDriver(Codec(transport, timeout_s=0.05), K8P)
            driver.identify()
            for rate, seconds in ((100.0, 5.0), (1000.0, 5.0)):
                base = stream_once(NullDriver(), fc, rate, seconds)
                real = stream_once(driver, fc, rate, seconds)
                print(f"streaming {rate:g} Hz over a pseudo-terminal: {real.late} of "
                      f"{real.ticks} ticks late ({real.late_fraction * 100:.2f} %, worst "
                      f"{real.max_lateness_s * 1e3:.2f} ms over); baseline without I/O: "
                      f"{base.late} late ({base.late_fraction * 100:.2f} %)"
                      + (" (target < 1 %)" if rate == 1000.0 else ""))
    finally:
        sim.terminate()
        sim.wait()
    modbus(fc)


MODBUS_RATES = (25.0, 50.0, 75.0, 100.0, 125.0, 150.0, 200.0, 300.0)


def modbus(fc):
    from controller.link.register_map import load_profile
    from controller.link.protocols import open_regulator
    device = load_profile(PROFILE)
    floor = device.exchange_time_s()
    print(f"modbus: {device.name}, {device.baud} baud; the line's floor per tick (write and "
          f"read one register, 31 bytes and four frame silences) {floor * 1e3:.2f} ms, so at "
          f"most {1.0 / floor:.0f} Hz in theory")
    sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                            "--protocol", "modbus", "--ideal"], stdout=subprocess.PIPE,
                           text=True)
    try:
        port = sim.stdout.readline().strip()
        with open_regulator(port, "modbus", device_profile=PROFILE, timeout_s=0.05) as driver:
            driver.identify()
            best = None
            for rate in MODBUS_RATES:
                base = stream_once(NullDriver(), fc, rate, 5.0)
                real = stream_once(driver, fc, rate, 5.0)
                ok = real.late_fraction < 0.01
                best = rate if ok else best
                print(f"modbus streaming {rate:g} Hz over the pseudo-terminal line: {real.late} "
                      f"of {real.ticks} ticks late ({real.late_fraction * 100:.2f} %, worst "
                      f"{real.max_lateness_s * 1e3:.2f} ms over); baseline without I/O "
                      f"{base.late_fraction * 100:.2f} %")
                if not ok and rate > 100.0:
                    break
            print(f"modbus: highest rate with < 1 % missed deadlines: "
                  f"{'none of the ladder' if best is None else f'{best:g} Hz'} (theory "
                  f"{1.0 / floor:.0f} Hz at {device.baud} baud)")
    finally:
        sim.terminate()
        sim.wait()


def _timed(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
