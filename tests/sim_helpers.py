import contextlib
import os
import signal
import subprocess
import sys

from cli_helpers import ROOT


@contextlib.contextmanager
def regulator_sim(*args):
    """Run `cli.py regulator-sim` as its own process; yield (port, process)."""
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "cli.py"), "regulator-sim",
                             *map(str, args)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        port = proc.stdout.readline().strip()
        assert port, proc.stderr.read()
        yield port, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


# The device's side of a safety test (issue 36): the simulator keeps its
# output when its client goes away, its watchdog is a minute long, and it logs
# what raised and what vented its output; only the controller can vent it then.
DEVICE_SIDE = ("--no-disconnect-vent", "--watchdog-s", "60")


def device_events(path):
    """The simulator's state log (--state-log): its events, in order."""
    import json
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def vented_by_the_controller(path):
    """True if the last thing that happened to the output before the
    simulator stopped was a commanded vent, and it read vented at exit."""
    events = device_events(path)
    acts = [e for e in events if e["event"] != "exit"]
    return bool(acts) and acts[-1]["event"] == "vent" and not acts[-1]["stuck"] \
        and events[-1]["event"] == "exit" and events[-1]["output_pa"] <= 100.0


def wait_for_event(path, event, timeout_s=120.0):
    """Block until the simulator's state log has ``event`` (a stream has
    started commanding: "command"; an injected fault has struck: "stuck"),
    however long a loaded machine takes to start the stream; then return."""
    import os
    import time
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if os.path.exists(path) and any(e["event"] == event for e in device_events(path)):
            return
        time.sleep(0.02)
    raise AssertionError(f"the simulator logged no {event!r} within {timeout_s:g} s")
