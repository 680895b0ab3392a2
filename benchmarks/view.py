"""The live view's cost to a stream (issue 42): late ticks with and without a page open.

The hardest stream the package ships a figure for: 8 channels at 50 Hz over a
pseudo-terminal at 115200 baud (three quarters of the line's floor; benchmarks/arrays.py),
closed loop against `regulator-sim --array --rig`; `--channels 3` is the gripper's size.
Every stream serves ``--view 127.0.0.1:0``. Each round streams once per condition, the
order rotated from round to round so that a drifting machine weighs on all alike: no
page open; headless Chromium (Debian's chromium and chromium-driver, through Selenium)
on a blank page, the browser's mere running; and the live page open in it. With
``--viewer python`` (or without a browser), the second condition is a Python client
reading the events as a page would: the server's own cost, without a browser's. Prints
each run's late ticks, the CPU the stream and the simulator used and the browser's
(cores: CPU seconds per second of the stream), and the totals with the median run.

    python benchmarks/view.py [--seconds 20] [--rounds 2] [--channels 8] [--viewer chromium|python]
    python benchmarks/view.py --page-only [--seconds 20]   # the page's own cost, no stream
"""
import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from arrays import CHANNELS, profile_text, schedule_text  # noqa: E402

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


def browser():
    """A headless Chromium, or None where there is none."""
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        return None
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        return None
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def _cpu_s(pid):
    """(name, CPU seconds so far, user + sys) of one process, from /proc; None if gone."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            stat = fh.read()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()
    return (stat[stat.index("(") + 1:stat.rindex(")")],
            (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"))


def browser_cpu_s():
    """CPU seconds (user + sys) so far of every Chromium process on the machine."""
    found = (_cpu_s(pid) for pid in filter(str.isdigit, os.listdir("/proc")))
    return sum(cpu for name, cpu in filter(None, found) if "chrom" in name)


def python_viewer(url, stop):
    """Read the page's events as a page would, until ``stop``."""
    with urllib.request.urlopen(url + "events", timeout=30) as reply:
        while not stop.is_set() and reply.readline():
            pass


def run(profile, schedule, env, viewer):
    """One stream; (late, ticks, worst ms, events seen by the page or None)."""
    sim = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                            "--array", profile, "--rig", schedule, "--port", "pty"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    stop = threading.Event()
    try:
        port = sim.stdout.readline().strip()
        stream = subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "cli.py"), "stream", "--port", port,
             "--array", profile, "--schedule", schedule, "--sensors", "--mode", "closed-loop",
             "--rate-hz", "50", "--view", "127.0.0.1:0"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        url = None
        for line in stream.stderr:
            m = re.search(r"live view: (http://\S+)", line)
            if m:
                url = m.group(1)
                break
        seen = None
        cpu0, wall0 = browser_cpu_s(), time.monotonic()
        if viewer == "chromium":
            BROWSER.get(url)
        elif viewer == "blank":
            BROWSER.get("about:blank")
        elif viewer == "python":
            threading.Thread(target=python_viewer, args=(url, stop), daemon=True).start()
        out = stream.stdout.read()
        # the stream's and the simulator's own CPU, against the stream's wall time: how
        # much of the machine's two cores they leave a browser
        wall = time.monotonic() - wall0
        busy = sum((_cpu_s(p.pid) or ("", 0.0))[1] for p in (stream, sim))
        seen = f"stream + simulator {busy / wall:.2f} cores"
        if viewer == "chromium":
            seen += "; the page's count " + BROWSER.find_element("id", "status-ticks").text
        if viewer in ("chromium", "blank"):
            seen += f"; Chromium {(browser_cpu_s() - cpu0) / wall:.2f} cores"
        stream.stderr.read()
        stream.wait()
    finally:
        stop.set()
        sim.terminate()
        sim.wait(timeout=10)
    m = re.search(r"(\d+) of (\d+) late", out)
    worst = re.search(r"worst ([\d.]+) ms", out)
    if stream.returncode != 0 or m is None:
        raise SystemExit(f"the stream failed (exit {stream.returncode}): {out[-300:]}")
    return int(m.group(1)), int(m.group(2)), float(worst.group(1)), seen


BROWSER = None


class SyntheticWorld:
    """A stream's log as the view reads it, rows at ``hz`` made up as time passes."""

    COLUMNS = ("height_m", "force_n", "force_target_n", "pressure_setpoint_pa",
               "pressure_readback_pa")

    def __init__(self, channels, hz=50.0, duration=600.0):
        self.t0, self.hz, self.channels = time.monotonic(), hz, channels
        self.late, self.duration = 0, duration

    @property
    def n(self):
        return int((time.monotonic() - self.t0) * self.hz)

    def view_rows(self, start, stop):
        import numpy as np
        t = np.arange(start, stop) / self.hz
        return {"t": t, "channels": {f"c{j}": {c: 2.0 + np.sin(t + j + i)
                                               for i, c in enumerate(self.COLUMNS)}
                                     for j in range(self.channels)},
                "trial": None, "stage": None}


def page_cost(channels, seconds):
    """Chromium's cores while the live page follows a made-up log of ``channels`` at
    50 Hz: the page's own cost, with no stream or simulator beside it."""
    from membrane_actuator.view.server import LiveView
    view = LiveView("127.0.0.1", 0, log=lambda m: None).start()
    world = SyntheticWorld(channels)
    view.attach(world, int(world.duration * world.hz))
    try:
        BROWSER.get(view.url)
        time.sleep(3.0)  # the page loaded and its panels made
        cpu0, wall0 = browser_cpu_s(), time.monotonic()
        time.sleep(seconds)
        return (browser_cpu_s() - cpu0) / (time.monotonic() - wall0)
    finally:
        view.finish(0)


LABELS = {None: "no page", "python": "events read", "blank": "blank page",
          "chromium": "page open"}


def main(argv=None):
    global BROWSER
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="each stream's length")
    ap.add_argument("--rounds", type=int, default=2,
                    help="rounds, each streaming once per condition (the order rotated)")
    ap.add_argument("--channels", type=int, default=CHANNELS,
                    help="membranes on the module (8: the line's hardest case at 50 Hz)")
    ap.add_argument("--viewer", choices=("chromium", "python"), default="chromium",
                    help="the page in headless Chromium (default, where there is one), or a "
                         "Python client reading the events only (the server's own cost)")
    ap.add_argument("--page-only", action="store_true",
                    help="no stream: the page's own cost in Chromium, for 1 to --channels "
                         "channels of made-up rows at 50 Hz, --seconds each")
    args = ap.parse_args(argv)
    BROWSER = browser() if args.viewer == "chromium" else None
    if args.page_only:
        if BROWSER is None:
            raise SystemExit("--page-only needs Chromium and chromedriver (and selenium)")
        print(f"machine: {platform.machine()}, {os.cpu_count()} cores; "
              f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; the live page alone in "
              f"headless Chromium, {args.seconds:g} s a count")
        try:
            for n in sorted({1, max(1, args.channels // 2), args.channels}):
                cores = page_cost(n, args.seconds)
                print(f"  {n} channel(s): Chromium {cores:.3f} cores, "
                      f"{1000 * cores / 5:.1f} ms of CPU a drawn frame (5 a second)", flush=True)
        finally:
            BROWSER.quit()
        return
    # with a browser: none, Chromium on about:blank (its mere running), and the page;
    # without one: none, and a client reading the events as a page would
    conditions = [None, "blank", "chromium"] if BROWSER is not None else [None, "python"]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"{args.channels}-channel closed loop at 50 Hz for {args.seconds:g} s over a 115200-baud "
          f"pty; the page in {'headless Chromium' if BROWSER else 'a Python events client'}")
    totals = {LABELS[c]: [0, 0] for c in conditions}
    runs: dict[str, list[float]] = {LABELS[c]: [] for c in conditions}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            profile = os.path.join(tmp, "array8.toml")
            schedule = os.path.join(tmp, "schedule.csv")
            with open(profile, "w") as fh:
                fh.write(profile_text(args.channels))
            with open(schedule, "w") as fh:
                fh.write(schedule_text(args.channels, args.seconds))
            env = dict(os.environ, MEMBRANE_ACTUATOR_DATA=tmp)
            run(profile, schedule, env, None)  # the tables built and compiled, not counted
            for k in range(args.rounds):
                for v in conditions[k % len(conditions):] + conditions[:k % len(conditions)]:
                    late, ticks, worst, seen = run(profile, schedule, env, v)
                    key = LABELS[v]
                    totals[key][0] += late
                    totals[key][1] += ticks
                    runs[key].append(100 * late / ticks)
                    print(f"  {key:<11} {late} of {ticks} ticks late ({100 * late / ticks:.2f} "
                          f"%), worst {worst:.2f} ms over" + (f"; {seen}" if seen else ""),
                          flush=True)
    finally:
        if BROWSER is not None:
            BROWSER.quit()
    # the median run as well as the sum: one run's burst (the machine is shared) weighs
    # on the sum alone
    for key, (late, ticks) in totals.items():
        print(f"{key:<11} in all: {late} of {ticks} late ({100 * late / max(ticks, 1):.2f} %); "
              f"median run {statistics.median(runs[key]):.2f} %")


if __name__ == "__main__":
    main()
