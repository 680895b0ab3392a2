"""The control loop that streaming and the replay share.

Every tick: the world is observed (measured height and force), the control
law gives a command, the regulator port applies it and answers with a
pressure, and the world responds (logs the tick; in a replay the plant, the
membrane model, turns that pressure into a force). Time comes from an
injected clock: None runs on simulated time as fast as the ticks compute;
a real clock paces every tick to its time and measures how late it ends.

However the loop ends (done, a device fault, any exception, Ctrl-C), the
regulator is vented in a ``finally`` and what was logged stays logged; the
loop records whether the vent went through.
"""
import math
import time

SPIN_S = 0.001  # the last millisecond before a tick is waited by spinning, not sleeping


def wait_until(target, clock):
    remaining = target - clock()
    if remaining > SPIN_S:
        time.sleep(remaining - SPIN_S)
    while clock() < target:
        pass


class DriverPort:
    """A regulator driver as a loop's port: apply = one SET exchange, whose
    reply is the pressure read back."""

    def __init__(self, driver):
        self.driver = driver

    def apply(self, command, t):
        return self.driver.set_pressure(command)

    def vent(self):
        self.driver.vent()


class ControlLoop:
    """law: command(t, h, f) -> Pa; port: apply(command, t) -> Pa and vent();
    world: observe(k, t) -> (height_m, force_measured_n) and
    respond(k, t, command, pressure, lateness_s); clock: None or a callable
    in seconds (time.perf_counter)."""

    def __init__(self, law, port, world, clock=None, vent_errors=(Exception,)):
        self.law, self.port, self.world, self.clock = law, port, world, clock
        self.vent_errors = vent_errors
        self.ticks_done = 0
        self.vented = None

    def run(self, times, period, vent_at_end=True):
        """Run the ticks at the given times (s); period: the tick length a
        tick must end within to be on time. Returns the number of ticks done.
        A loop that does not complete always vents; vent_at_end=False keeps
        the last command applied after a complete run (benchmarks)."""
        start = None
        completed = False
        try:
            for k, t in enumerate(times):
                lateness = math.nan
                if self.clock is not None:
                    if start is None:
                        start = self.clock() - t
                    wait_until(start + t, self.clock)
                height, force = self.world.observe(k, t)
                command = self.law.command(t, height, force)
                pressure = self.port.apply(command, t)
                if self.clock is not None:
                    lateness = self.clock() - (start + t + period)
                self.world.respond(k, t, command, pressure, lateness)
                self.ticks_done = k + 1
            completed = True
        finally:
            if vent_at_end or not completed:
                self.vented = self._vent()
        return self.ticks_done

    def _vent(self):
        try:
            self.port.vent()
            return True
        except self.vent_errors:
            return False
