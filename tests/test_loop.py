"""The one control loop: every way out vents the regulator and keeps what was
logged (an exception of any kind, Ctrl-C), in-process and over a real
pseudo-terminal."""
import math
import time

import numpy as np
import pandas as pd
import pytest

from controller import (K8P, ControlLoop, ForceController, HeightSource, OpenLoop,
                        RegulatorModel, SetpointChain, open_regulator, run_stream)
from controller.errors import Stalled, WriteTimedOut
from controller.replay.run import InProcessRegulator
from membrane import load_table
from sim_helpers import regulator_sim
from conftest import DEFAULT_TABLE


class World:
    """A plate at a fixed height; raises `error` when tick `fail_at` is observed."""

    def __init__(self, fail_at=None, error=KeyboardInterrupt):
        self.fail_at, self.error = fail_at, error
        self.logged = []

    def observe(self, k, t):
        if k == self.fail_at:
            raise self.error("stop here")
        return 0.010, math.nan

    def respond(self, k, t, command, pressure, lateness):
        self.logged.append((k, command, pressure))


@pytest.fixture(scope="module")
def law():
    fc = ForceController(load_table(DEFAULT_TABLE))
    return OpenLoop(fc, SetpointChain.for_profile(K8P), 1.0)


def _port():
    return InProcessRegulator(RegulatorModel(K8P, effects=()))


@pytest.mark.parametrize("error", [KeyboardInterrupt, ValueError, RuntimeError, SystemExit])
def test_every_way_out_vents(law, error):
    port, world = _port(), World(fail_at=4, error=error)
    loop = ControlLoop(law, port, world)
    with pytest.raises(error):
        loop.run([0.1 * k for k in range(10)], 0.1)
    assert loop.ticks_done == 4 and len(world.logged) == 4
    assert world.logged[-1][2] > 5e3  # it was pressurised ...
    assert loop.vented and port.model.vented and port.model.read(1.0) == 0.0  # ... and vented


class SwallowingWorld(World):
    """A signal arrives at tick 3 and its raise is lost (as inside numba's C
    callbacks): only the command line's note of it remains."""

    def observe(self, k, t):
        if k == 3:
            from controller.control.loop import note_signal
            note_signal(KeyboardInterrupt)  # what cli.py's handler records before raising
        return super().observe(k, t)


def test_a_lost_signal_is_raised_at_the_next_tick(law):
    port, world = _port(), SwallowingWorld()
    loop = ControlLoop(law, port, world)
    with pytest.raises(KeyboardInterrupt):
        loop.run([0.1 * k for k in range(10)], 0.1)
    assert loop.ticks_done == 4  # tick 3 ran; the lost signal stopped tick 4
    assert port.model.vented
    from controller.control import loop as loop_module
    assert loop_module._pending_signal is None  # consumed


def test_a_complete_run_vents_unless_told_not_to(law):
    port = _port()
    ControlLoop(law, port, World()).run([0.0, 0.1, 0.2], 0.1)
    assert port.model.vented
    port = _port()
    ControlLoop(law, port, World()).run([0.0, 0.1, 0.2], 0.1, vent_at_end=False)
    assert not port.model.vented and port.model.read(0.3) > 5e3


def test_a_failed_vent_is_reported_and_the_first_error_wins(law):
    class DeadPort:
        def apply(self, command, t):
            return command

        def vent(self):
            raise OSError("port gone")

    loop = ControlLoop(law, DeadPort(), World(fail_at=2, error=ValueError),
                       vent_errors=(OSError,))
    with pytest.raises(ValueError, match="stop here"):
        loop.run([0.0, 0.1, 0.2, 0.3], 0.1)
    assert loop.vented is False


class Interrupted(HeightSource):
    """The heights of a trajectory, with Ctrl-C arriving at t_stop."""

    def __init__(self, t_stop):
        super().__init__([0.0, 1.0, 2.0], [0.005, 0.015, 0.005])
        self.t_stop = t_stop

    def __call__(self, t):
        if t >= self.t_stop:
            raise KeyboardInterrupt
        return super().__call__(t)


def test_ctrl_c_during_a_stream_vents_and_logs(tmp_path, law):
    """Over a real pseudo-terminal to the simulator process: Ctrl-C at 0.5 s
    leaves the regulator at 0 Pa (read back over a new link) and a log of
    the ticks before it."""
    log = tmp_path / "log.parquet"
    with regulator_sim("--ideal", "--watchdog-s", 30) as (port, proc):
        with open_regulator(port) as driver:
            with pytest.raises(KeyboardInterrupt):
                run_stream(driver, law.controller, SetpointChain.for_profile(K8P),
                           Interrupted(0.5), 1.0, rate_hz=50, log_path=str(log))
        with open_regulator(port) as driver:
            assert driver.read_pressure() == 0.0  # vented, not left at the last setpoint
    frame = pd.read_parquet(log)
    # the ticks before the interrupt, each on the 50 Hz grid before 0.5 s
    # (a loaded machine may have skipped some: none is sent late, none after)
    ticks = np.rint(frame.t_s.to_numpy() * 50)
    np.testing.assert_allclose(frame.t_s, ticks / 50)
    assert 0 < len(frame) <= 25 and ticks.max() <= 24 and len(set(ticks)) == len(frame)
    assert frame.pressure_readback_pa.iloc[-1] > 5e3


class StallingPort:
    """An in-process regulator whose write at tick `stall_at` takes `stall_s`
    on the loop's clock: a process stopped, or a link hung, mid-exchange."""

    def __init__(self, stall_at, stall_s):
        self.inner, self.stall_at, self.stall_s = _port(), stall_at, stall_s
        self.offset, self.writes = 0.0, 0

    def clock(self):
        return time.perf_counter() + self.offset

    def apply(self, command, t):
        if self.writes == self.stall_at:
            self.offset += self.stall_s
        self.writes += 1
        return self.inner.apply(command, t)

    def vent(self):
        self.inner.vent()


def test_a_stall_inside_a_write_stops_the_loop(law):
    """The stall the before-tick check cannot see (it begins after the check):
    the regulator's watchdog vented meanwhile, so the loop stops with Stalled
    after logging the tick that was sent, and vents."""
    port, world = StallingPort(stall_at=3, stall_s=1.0), World()
    loop = ControlLoop(law, port, world, clock=port.clock, max_gap_s=0.5)
    with pytest.raises(Stalled, match="during the tick at t = 0.030 s"):
        loop.run([0.01 * k for k in range(10)], 0.01)
    assert loop.ticks_done == 4 and len(world.logged) == 4
    assert loop.vented and port.inner.model.vented


class StoppedInTheWritePort(StallingPort):
    """The write at `stall_at` takes `stall_s` and then fails as pyserial's does when the
    process was stopped inside it: its write timeout expired, the bytes written or not."""

    def apply(self, command, t):
        if self.writes == self.stall_at:
            self.offset += self.stall_s
            self.writes += 1
            raise WriteTimedOut("port 'pty': a write did not complete within 1 s (Write timeout)")
        return super().apply(command, t)


@pytest.mark.parametrize("stall_s, raised", [(1.5, Stalled), (0.2, WriteTimedOut)])
def test_a_write_timed_out_by_a_stall_is_the_stall(law, stall_s, raised):
    """A process stopped inside a write longer than the watchdog (the suite's SIGSTOP of a
    stream, landing in a write on a loaded machine): the link's write timeout is the
    stall's consequence, reported as the stall, the link's words kept; one that took less
    than the watchdog is the link's own failure. Vented both ways."""
    port, world = StoppedInTheWritePort(stall_at=3, stall_s=stall_s), World()
    loop = ControlLoop(law, port, world, clock=port.clock, max_gap_s=0.5)
    with pytest.raises(raised) as caught:
        loop.run([0.01 * k for k in range(10)], 0.01)
    if raised is Stalled:
        assert "during the tick at t = 0.030 s" in str(caught.value)
        assert "the link then said: port 'pty': a write did not complete" in str(caught.value)
    assert loop.ticks_done == 3 and loop.vented and port.inner.model.vented


def test_a_stall_shorter_than_the_watchdog_is_skipped_not_stopped(law):
    port, world = StallingPort(stall_at=3, stall_s=0.2), World()
    loop = ControlLoop(law, port, world, clock=port.clock, max_gap_s=0.5)
    assert loop.run([0.01 * k for k in range(40)], 0.01) == 40 - loop.skipped
    assert 15 <= loop.skipped <= 21  # the 0.2 s of ticks that had gone by
