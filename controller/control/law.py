"""Control laws: what pressure to command, from what a real controller sees.

A law is asked ``command(t, height_m, force_measured_n)`` once per tick with
the measured plate height and the measured force (NaN where no force sensor
is read) and returns the command in Pa, already through its setpoint chain.
OpenLoop is the paper's; ClosedLoop adds a PI correction on the measured
force to the same feed-forward.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import InvalidSetting
from .setpoints import DeviceRange, RateLimiter, SafetyCeiling, SetpointChain

if TYPE_CHECKING:
    from .interpolant import ForceController

# the stages that saturate (the integrator must not wind up against them);
# a quantiser or a dead band changes a command by less than a step
SATURATING = (SafetyCeiling, DeviceRange, RateLimiter)


class ControlLaw:
    """What a control loop asks of a law (OpenLoop, ClosedLoop)."""

    chain: SetpointChain  # (every law has one: set by its __init__)

    def command(self, t: float, height_m: float, force_measured_n: float = math.nan) -> float:
        """Return the command for this tick.

        Parameters
        ----------
        t : float
            s, the tick's time (a clock of the caller's).
        height_m : float
            m, the measured plate height.
        force_measured_n : float
            N, the measured force; NaN where no force sensor is read.

        Returns
        -------
        float
            Pa, the command, through the setpoint chain.
        """
        raise NotImplementedError

    def limited(self) -> dict[str, int]:
        """How many commands each stage of the chain changed, by stage."""
        return self.chain.limited()

    def reset(self) -> None:
        """Start again (the chain's counts and rate limit; a law's own state too)."""
        self.chain.reset()


class OpenLoop(ControlLaw):
    """p = chain(table(h_measured, F*), t): the paper's Experiment 2.

    Parameters
    ----------
    controller : ForceController
        The inverse table's interpolant.
    chain : SetpointChain
        What every command passes (ceiling, device range, rate limit,
        resolution).
    force_n : float
        N, the force to hold.
    """

    def __init__(self, controller: ForceController, chain: SetpointChain, force_n: float) -> None:
        self.controller = controller
        self.chain = chain
        self.force_n = float(force_n)

    def command(self, t: float, height_m: float, force_measured_n: float = math.nan) -> float:
        """Give the command (Pa) at time ``t`` for ``height_m``; ``force_measured_n`` is unused."""
        return self.chain(float(self.controller.pressure(height_m, self.force_n)), t)



def default_gains(controller: ForceController, height_m: float, force_n: float, lag_s: float,
                  delay_s: float):
    """PI gains from the plant at the operating point.

    The inverse table's slope there, G = dF/dp = 1 / (dp/dF) (N/Pa), the regulator's
    first-order lag tau and the loop's dead time theta (a tick's measurement delay plus any
    link latency). IMC (lambda) tuning for a first-order plant with dead time, closed-loop time
    constant lambda = tau: kp = tau / (G (lambda + theta)), ki = kp / tau (the integral time
    equals the lag). Returns (kp Pa/N, ki Pa/(N s)).
    """
    f_lo, f_hi = controller.f_range
    df = 0.01 * max(force_n, 0.1)
    a, b = max(force_n - df, f_lo), min(force_n + df, f_hi)
    dp_df = (controller.pressure(height_m, b) - controller.pressure(height_m, a)) / (b - a)
    if not (math.isfinite(dp_df) and dp_df > 0.0):
        raise InvalidSetting(f"the table's dp/dF at {height_m * 1e3:.3g} mm, {force_n:g} N is "
                             f"{dp_df!r} Pa/N: no default gains there; give kp and ki")
    tau = max(lag_s, delay_s)  # an instant regulator: the dead time sets the pace
    kp = dp_df * tau / (tau + delay_s)
    return kp, kp / tau


class ClosedLoop(ControlLaw):
    """p = chain(p_ff + kp e + I, t) with e = F* - F_measured (filtered).

    Feed-forward from the table, a PI correction on the measured force.

    - Anti-windup: the integrator holds while a saturating stage of the chain
      (ceiling, device range, rate limit) has cut the command and the error
      would push it further that way.
    - Bumpless start: until a force is measured the command is the
      feed-forward alone; at the first measurement the integrator starts at
      -kp e, so that tick's command is still the feed-forward, and the
      correction grows from there.
    - force_filter_hz: an optional first-order low-pass on the measured
      force (None: unfiltered), started at the first measurement.

    Parameters
    ----------
    controller : ForceController
        The feed-forward (or any object with the same ``pressure(h, F)``).
    chain : SetpointChain
        What every command passes.
    force_n : float
        N, the force to hold.
    kp, ki : float
        Pa/N and Pa/(N s), finite and >= 0 (``replay`` derives defaults from
        the plant: :func:`default_gains`).
    force_filter_hz : float, optional
        Hz, the cut-off of the measured force's low-pass.
    """

    def __init__(self, controller: ForceController, chain: SetpointChain, force_n: float,
                 kp: float, ki: float, force_filter_hz: float | None = None) -> None:
        for name, v in (("kp", kp), ("ki", ki)):
            if not (math.isfinite(v) and v >= 0.0):
                raise InvalidSetting(f"{name} = {v!r}: must be finite and >= 0")
        if force_filter_hz is not None and not (math.isfinite(force_filter_hz)
                                                and force_filter_hz > 0.0):
            raise InvalidSetting(f"force filter {force_filter_hz!r} Hz: must be finite and > 0")
        self.controller, self.chain = controller, chain
        self.force_n = float(force_n)
        self.kp, self.ki = float(kp), float(ki)
        self.filter_hz = force_filter_hz
        self.reset()

    def reset(self) -> None:
        """Start again: the integrator, the filter and the chain."""
        self.chain.reset()
        self.integral = 0.0  # Pa
        self.filtered: float | None = None  # N, None before the first measurement
        self._t: float | None = None
        self.held = 0  # ticks the integrator held against a saturated chain

    def _filter(self, f, t):
        if self.filtered is None or self.filter_hz is None:
            self.filtered = f
        else:
            dt = max(t - self._t, 0.0)
            self.filtered += (1.0 - math.exp(-2.0 * math.pi * self.filter_hz * dt)) \
                * (f - self.filtered)
        return self.filtered

    def _saturated(self):
        return sum(s.limited for s in self.chain.stages if isinstance(s, SATURATING))

    def command(self, t: float, height_m: float, force_measured_n: float = math.nan) -> float:
        """Give the command (Pa) at time ``t`` from ``height_m`` and ``force_measured_n``."""
        p_ff = self.controller.pressure(height_m, self.force_n)
        if math.isnan(force_measured_n):  # nothing measured yet: feed-forward alone
            self._t = t
            return self.chain(p_ff + self.integral, t)
        first = self.filtered is None
        e = self.force_n - self._filter(force_measured_n, t)
        step = 0.0
        if first:
            self.integral = -self.kp * e  # bumpless: this tick commands p_ff
        elif self._t is not None:
            step = self.ki * e * max(t - self._t, 0.0)
            self.integral += step
        self._t = t
        u = p_ff + self.kp * e + self.integral
        before = self._saturated()
        out = self.chain(u, t)
        if self._saturated() > before and not first and (out - u) * e < 0.0:
            # cut, and the error pushes the same way: undo this tick's integration
            self.integral -= step
            self.held += 1
        return out
