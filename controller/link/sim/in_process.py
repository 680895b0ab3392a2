"""The simulated regulator where no port is wanted.

The regulator model on the replay's simulated time as a control loop's port (InProcessRegulator),
and the simulator as its own process on a pseudo-terminal in real time (pty_regulator), which a
replay with ``regulator = "pty"`` drives through the same driver as a stream.
"""
import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys

from ..protocols import open_regulator
from .serve import SimSettings


class InProcessRegulator:
    """The regulator model on simulated time, with optional command latency.

    As a control loop's port: apply(command, t) is the output pressure at t after commanding at
    t.

    Parameters
    ----------
    model : RegulatorModel
        The regulator.
    latency : callable, optional
        s, a draw of each command's delay (the link effect).
    """

    def __init__(self, model, latency=None) -> None:
        self.model, self.latency = model, latency
        self.pending: list = []
        self.now = 0.0

    def set_pressure(self, pressure_pa: float):
        """Command a pressure now (after the link's delay); the output now."""
        delay = self.latency() if self.latency is not None else 0.0
        if delay == 0.0:
            return self.model.set(pressure_pa, self.now)
        self.pending.append((self.now + delay, pressure_pa))
        return self.model.read(self.now)

    def output(self, t: float):
        """Return the output pressure at ``t`` (s), the delayed commands applied."""
        self.now = t
        if self.pending:  # (most ticks have none: no link latency, or none due)
            due = [c for c in self.pending if c[0] <= t]
            self.pending = [c for c in self.pending if c[0] > t]
            for t_apply, p in sorted(due):
                self.model.set(p, t_apply)
        return self.model.read(t)

    def vent(self) -> None:
        """Vent now."""
        self.model.vent(self.now)

    def wire_value(self, command: float):
        """Return the command as sent: in-process, no encoding."""
        return command

    def apply(self, command: float, t: float):
        """One tick's command at ``t``; the output then."""
        self.now = t
        self.set_pressure(command)
        return self.output(t)


def _die_with_parent() -> None:
    """In the child, before exec.

    Ask Linux for SIGTERM when the parent dies, so that not even a SIGKILL of the replay leaves
    the simulator running.
    """
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: the finally below still ends the child on every other exit


@contextlib.contextmanager
def pty_regulator(profile, reg_effects, seed: int = 0):
    """Return the simulator as its own process on a pseudo-terminal (real time).

    Started through its module entry point, driven over the ASCII protocol; the process never
    outlives this block.

    Parameters
    ----------
    profile : RegulatorProfile
        The regulator's figures (its lag, dead band, hysteresis).
    reg_effects : tuple of str
        The regulator effects switched on.
    seed : int or list of int
        The repeatability's seed.
    """
    settings = SimSettings(effects=tuple(reg_effects), time_constant_s=profile.response_time_s,
                           dead_band_pa=profile.dead_band_pa, hysteresis_pa=profile.hysteresis_pa,
                           repeatability_pa=profile.repeatability_pa, seed=seed,
                           watchdog_s=5.0)
    args = [sys.executable, "-m", "controller.link.sim",
            json.dumps(dataclasses.asdict(settings))]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (root, os.environ.get("PYTHONPATH")) if p))
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_die_with_parent)
    try:
        assert proc.stdout is not None  # (stdout=PIPE)
        port = proc.stdout.readline().strip()
        with open_regulator(port, profile=profile, timeout_s=0.1) as driver:
            driver.identify()
            yield driver
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
