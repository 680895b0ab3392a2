"""A rig's readings checked against the membrane model (issue 37).

A sensor that lies is caught by the physics it contradicts.

On a rig every tick knows three things the model ties together: the
pressure read back from the regulator's monitor, the plate's height and the
force, the two sensors read in the same exchange as the pressure. The
table's interpolant gives the force the sheet exerts at that pressure and
height (and, turned round, the height at which it exerts the measured
force). A reading the model cannot explain is a fault, not a measurement:

- **Disagreement.** The measured force further from the model's than the
  band, on every tick for MODEL_S, is a SensorFault naming the force and
  the height it disagrees at (one of the two sensors, or the regulator's
  monitor, lies; the message gives the model's height for the measured force
  too). The band is MODEL_REL of the force (the model's own uncertainty) plus
  the force that the regulator's read-back tolerance and HEIGHT_TOL_M of
  height move, plus NOISE_COUNTS of the load cell.
- **Frozen.** One value, unchanged over the frozen window, is a fault where
  the model says the reading should have moved (its value at the window's
  pressures and the other sensor's readings moved: the window's halves
  apart by more than FROZEN_SPAN_COUNTS counts, every value of one beyond
  every value of the other, which the other sensor's noise does not do), or
  where the reading had scattered about the model by
  more than a count before (a live analogue input's noise, gone): a
  noise-free reading that holds still because the physics holds still is
  not frozen.
- **A closed loop held at its ceiling or at its floor** (the command at the
  chain's top, the force short of its target; or vented, the force above
  it) with the error not shrinking for SATURATED_S: the loop is integrating
  against something it cannot move (a load cell that reads 0 V), a fault.

Every figure here is assumed, with its reasoning at its definition; they
are docs/hardware.md's "The model watches the sensors".
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..errors import RigLimit, SensorFault

# Assumed: half a second of disagreement on every tick is long for a
# transient (a step's overshoot, the sheet's own settling are tens of ms)
# and short enough that a lying sensor stops the rig within a second.
MODEL_S = 0.5
MODEL_READS = 5  # a window holds at least this many reads however slow the stream
# Assumed: the model's own uncertainty, as a fraction of the force: a
# material fit's spread between batches of a silicone (tens of percent in
# modulus move the force at a pressure and height by about half as much),
# the plate friction a frictionless table leaves out (2 % at mu = 0.15).
# A disconnected load cell (0 N where 1 N is due) lies far outside it.
MODEL_REL = 0.25
HEIGHT_TOL_M = 1e-4  # assumed: the sensor's zero against the clamp plane, 0.1 mm
NOISE_COUNTS = 10  # assumed: an analogue input's noise, peak, in counts
FROZEN_SPAN_COUNTS = 3  # the model's own movement that a live reading must show
# a live analogue input's jitter: the standard deviation of its readings'
# second differences; a smooth motion's quantised reading keeps them within
# a count or two (assumed: an ADC's noise is a few counts at least)
JITTER_COUNTS = 3.0
SATURATED_S = 2.0  # assumed: four of the scenes' regulator lags; a loop that
# has not closed its error at its limit in that long is not going to
SATURATED_SHRINK = 0.1  # the error must fall by this fraction to count as closing


class ModelCheck:
    """The rig's readings against the table's model (the module docstring).

    Parameters
    ----------
    controller : ForceController
        The table (its ``pressure(h, F)``, monotone in F and in h).
    period : float
        s, one tick.
    pressure_tol_pa : float
        Pa, the regulator's read-back tolerance.
    force_scale_n, height_scale_m : float
        The sensors' units per count.
    pressure_step_pa : float
        Pa, one count of the monitor input (the read-back's quantisation).
    """

    def __init__(self, controller, period: float, pressure_tol_pa: float, force_scale_n: float,
                 height_scale_m: float,
                 pressure_step_pa: float = 0.0) -> None:
        self.controller = controller
        self.p_step = float(pressure_step_pa)  # one count of the monitor
        self.window = max(int(math.ceil(MODEL_S / period - 1e-9)), MODEL_READS)
        self.p_tol = float(pressure_tol_pa)
        self.f_count, self.h_count = abs(float(force_scale_n)), abs(float(height_scale_m))
        self.f_lo, self.f_hi = controller.f_range
        self.h_lo, self.h_hi = controller.query_range
        # the interpolant's own compiled inverses where it has them (a ForceController over
        # mid-surface heights): the same bisection, some 100x faster than in Python
        self._compiled = getattr(controller, "height", None) == "mid-surface" and \
            hasattr(controller, "force_at")
        if self._compiled:  # compiled (or loaded) now, before the first tick: inside it, on
            # an empty cache, their compile stalled a stream 11.6 s, past the watchdog
            controller.force_at(self.h_lo, 0.0)
            controller.height_at(0.0, self.f_lo)
        self._last_pressure = 0.0
        self.outside: deque = deque(maxlen=self.window)  # ticks outside the band, in a row
        self.history: deque = deque(maxlen=2 * self.window)  # (force, height, model force, model height)

    # ------------------------------------------------------------- the model
    def force_at(self, h: float, p):
        """N, the force the model's sheet exerts at height ``h`` and pressure ``p``.

        Within the table's forces (the table's ends where ``p`` lies beyond them).
        """
        h = min(max(h, self.h_lo), self.h_hi)
        if self._compiled:
            return self.controller.force_at(h, p)
        pressure = self.controller.pressure
        if p <= pressure(h, self.f_lo):
            return self.f_lo
        if p >= pressure(h, self.f_hi):
            return self.f_hi
        return _bisect(lambda f: pressure(h, f) - p, self.f_lo, self.f_hi)

    def height_at(self, p, f: float):
        """Give the height, in m, at which the model's sheet exerts ``f`` at ``p``.

        m, the height at which the model's sheet exerts force ``f`` at pressure ``p``
        (within the table's heights).
        """
        f = min(max(f, self.f_lo), self.f_hi)
        if self._compiled:
            return self.controller.height_at(p, f)
        pressure = self.controller.pressure
        if p <= pressure(self.h_lo, f):
            return self.h_lo
        if p >= pressure(self.h_hi, f):
            return self.h_hi
        return _bisect(lambda h: pressure(h, f) - p, self.h_lo, self.h_hi)

    def band(self, h: float, p, f_model, f_measured):
        """N, how far a measured force may lie from the model's."""
        dp = max(self.p_tol, 1.0)
        df_dp = abs(self.force_at(h, p + dp) - self.force_at(h, max(p - dp, 0.0))) / 2.0
        df_dh = abs(self.force_at(h + HEIGHT_TOL_M, p) - self.force_at(h - HEIGHT_TOL_M, p)) / 2.0
        return MODEL_REL * max(f_model, f_measured) + df_dp + df_dh + NOISE_COUNTS * self.f_count

    # ------------------------------------------------------------- a tick
    def check(self, height: float, force: float, pressure: float):
        """One tick's height (m) and force (N) with the pressure read back with them (Pa).

        SensorFault when the model has disagreed for MODEL_S.
        """
        self._last_pressure = pressure
        model = self.force_at(height, pressure)
        band = self.band(height, pressure, model, force)
        self.outside.append(abs(force - model) > band)
        self.history.append((force, height, model, self.height_at(pressure, force)))
        if len(self.outside) == self.window and all(self.outside):
            where = self.height_at(pressure, force)
            beyond = " (the table's end)" if model in (self.f_lo, self.f_hi) else ""
            raise SensorFault(
                f"force sensor disagrees with the model: reads {force:.3g} N, the model gives "
                f"{model:.3g} N{beyond} at {pressure * 1e-3:.1f} kPa and {height * 1e3:.2f} mm "
                f"(the band {band:.2g} N, {self.window} ticks); or the height sensor does: the "
                f"model puts {force:.3g} N at {where * 1e3:.2f} mm; check both, and the "
                "regulator's monitor")

    def _quantum(self, name, force, height):
        """Give how far one count of every reading moves the model's value of ``name``.

        How far one count of every reading the model uses moves the model's value of
        ``name`` (a noise-free reading's own scatter about the model, which is no noise:
        the counts of the monitor, the other sensor and this one, in quadrature).
        """
        p = self._last_pressure
        if name == "force":
            dp = abs(self.force_at(height, p + self.p_step) - self.force_at(height, p))
            dh = abs(self.force_at(height + self.h_count, p) - self.force_at(height, p))
            return math.sqrt(self.f_count ** 2 + dp ** 2 + dh ** 2)
        dp = abs(self.height_at(p + self.p_step, force) - self.height_at(p, force))
        df = abs(self.height_at(p, force + self.f_count) - self.height_at(p, force))
        return math.sqrt(self.h_count ** 2 + dp ** 2 + df ** 2)

    def frozen(self, name: str, values):
        """Say whether ``values``, all equal, are a frozen reading.

        Whether ``values`` (the last window of one sensor's readings, all equal) are a
        frozen reading: the model moved meanwhile, or the reading had scattered about the
        model before.
        """
        if len(self.history) < 2 * self.window:
            return False, ""
        column = {"force": (0, 2, self.f_count), "height": (1, 3, self.h_count)}[name]
        read, model, count = column
        rows = np.asarray(self.history)
        recent, before = rows[self.window:], rows[:self.window]
        quantum = self._quantum(name, *rows[-1, :2])
        # the model moved over the window: its two halves apart (every value of
        # one beyond every value of the other: a trend or a step, which the
        # other sensor's noise does not make)
        expected = recent[:, model]
        half = len(expected) // 2
        first, last = expected[:half], expected[half:]
        moved = max(last.min() - first.max(), first.min() - last.max())
        if moved > max(FROZEN_SPAN_COUNTS * count, 3.0 * quantum):
            return True, (f"while the model's {name} moved {moved / count:.0f} counts (at the "
                          "pressures read back and the other sensor's readings)")
        # its noise, gone: the readings before had jittered tick to tick (their
        # second differences, which a smooth motion's quantised reading keeps
        # within a count or two)
        jitter = float(np.std(np.diff(before[:, read], 2)))
        if jitter > JITTER_COUNTS * count:
            return True, f"after it had jittered {jitter / count:.1f} counts a tick"
        return False, ""


class SaturationCheck:
    """A closed loop at its ceiling with the force short of its target.

    Or at its floor with the force above it, the error not shrinking by SATURATED_SHRINK over
    SATURATED_S: RigLimit.

    Parameters
    ----------
    period : float
        s, one tick.
    ceiling_pa : float
        Pa, the chain's highest command.
    resolution_pa : float
        Pa, one step of command.
    """

    def __init__(self, period: float, ceiling_pa: float, resolution_pa: float) -> None:
        self.ticks = max(int(math.ceil(SATURATED_S / period)), 2)
        self.top, self.step = float(ceiling_pa), max(float(resolution_pa), 1e-9)
        self.errors: deque = deque(maxlen=self.ticks)
        self.side: str | None = None

    def check(self, command: float, target, force: float):
        """One scored tick of a closed loop.

        The command sent, its target and the force measured (N).
        """
        side = "ceiling" if command >= self.top - 2 * self.step and force < target else \
            "floor" if command <= 2 * self.step and force > target else None
        if side != self.side:
            self.errors.clear()
            self.side = side
        if side is None:
            return
        self.errors.append(abs(target - force))
        if len(self.errors) == self.ticks and \
                self.errors[-1] > (1.0 - SATURATED_SHRINK) * self.errors[0]:
            where = f"{self.top * 1e-3:g} kPa ceiling" if side == "ceiling" else "floor (vented)"
            raise RigLimit(
                f"the closed loop has held its {where} for {SATURATED_S:g} s with the force "
                f"{force:.3g} N against a target of {target:.3g} N, the error not closing: "
                "check the force sensor (an unconnected load cell reads 0), the supply and "
                "the regulator")


def _bisect(fn, lo, hi, iterations: int = 48):
    """Return the root of an increasing fn on [lo, hi] (fn(lo) < 0 < fn(hi))."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if fn(mid) < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-10 * max(abs(hi), 1e-12):
            break
    return 0.5 * (lo + hi)
