"""From a wanted pressure to the command a regulator may receive.

An explicit chain, each stage a small object testable alone:

    SafetyCeiling -> DeviceRange -> RateLimiter -> Quantiser

Every stage returns the value it lets through and counts how often it had to
change one (``limited``). The quantiser never rounds above the ceiling, so
no command above it is ever produced.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

from ..errors import InvalidSetting

if TYPE_CHECKING:
    from .datasheet import RegulatorProfile


class _Stage:
    limited = 0

    def __call__(self, p: float, t: float) -> float:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the past.

        The count of changed commands (and a rate limiter's last command) start again.
        """
        self.limited = 0


def _finite(value, what):
    if not math.isfinite(value):
        raise InvalidSetting(f"{what}: setpoint {value!r} Pa is not a finite number")
    return value


class SafetyCeiling(_Stage):
    """No command above max_pa, whatever is asked.

    Parameters
    ----------
    max_pa : float
        Pa, finite and > 0 (default 20 kPa, the paper's working ceiling).

    Examples
    --------
    >>> SafetyCeiling(20e3)(25e3, 0.0)
    20000.0
    """

    def __init__(self, max_pa: float = 20e3) -> None:
        if not (math.isfinite(max_pa) and max_pa > 0):
            raise InvalidSetting(f"safety ceiling {max_pa!r} Pa: must be finite and > 0")
        self.max_pa = float(max_pa)

    def __call__(self, p: float, t: float) -> float:
        """Give the command ``p`` (Pa) at time ``t`` through this stage."""
        _finite(p, "safety ceiling")
        if p > self.max_pa:
            self.limited += 1
            return self.max_pa
        return p


class DeviceRange(_Stage):
    """Clip to what the device can produce, [min_pa, max_pa].

    Parameters
    ----------
    min_pa, max_pa : float
        Pa, finite, min_pa < max_pa.
    """

    def __init__(self, min_pa: float, max_pa: float) -> None:
        if not (math.isfinite(min_pa) and math.isfinite(max_pa) and min_pa < max_pa):
            raise InvalidSetting(f"device range [{min_pa!r}, {max_pa!r}] Pa: must be finite, min < max")
        self.min_pa, self.max_pa = float(min_pa), float(max_pa)

    def __call__(self, p: float, t: float) -> float:
        """Give the command ``p`` (Pa) at time ``t`` through this stage."""
        _finite(p, "device range")
        if p < self.min_pa or p > self.max_pa:
            self.limited += 1
            return min(max(p, self.min_pa), self.max_pa)
        return p


class RateLimiter(_Stage):
    """At most rate_pa_s Pa per second of change between successive commands.

    Parameters
    ----------
    rate_pa_s : float
        Pa/s, finite and > 0.
    initial : float, optional
        Pa, the regulator's state before the first command (0 after a vent);
        without it the first command passes unchanged.

    Examples
    --------
    >>> limit = RateLimiter(1e3, initial=0.0)
    >>> limit(5e3, 0.0), limit(5e3, 0.5), limit(5e3, 1.0)
    (0.0, 500.0, 1000.0)
    """

    def __init__(self, rate_pa_s: float, initial: float | None = None) -> None:
        if not (math.isfinite(rate_pa_s) and rate_pa_s > 0):
            raise InvalidSetting(f"rate limit {rate_pa_s!r} Pa/s: must be finite and > 0")
        self.rate = float(rate_pa_s)
        self.initial = initial
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next command is limited from ``initial``."""
        self.limited = 0
        self._last: float | None = self.initial
        self._t: float | None = None

    def __call__(self, p: float, t: float) -> float:
        """Give the command ``p`` (Pa) at time ``t`` through this stage."""
        _finite(p, "rate limiter")
        if self._last is None:
            out = p
        else:
            dt = 0.0 if self._t is None else max(t - self._t, 0.0)
            step = self.rate * dt
            out = min(max(p, self._last - step), self._last + step)
            if out != p:
                self.limited += 1
        self._last, self._t = out, t
        return out


class Quantiser(_Stage):
    """Round to the device's resolution, never above a ceiling.

    Parameters
    ----------
    step_pa : float
        Pa, the resolution, finite and > 0.
    ceiling : float
        Pa; a command that rounds above it takes the step below.
    """

    def __init__(self, step_pa: float, ceiling: float = math.inf) -> None:
        if not (math.isfinite(step_pa) and step_pa > 0):
            raise InvalidSetting(f"resolution {step_pa!r} Pa: must be finite and > 0")
        self.step = float(step_pa)
        self.ceiling = float(ceiling)

    def __call__(self, p: float, t: float) -> float:
        """Give the command ``p`` (Pa) at time ``t`` through this stage."""
        _finite(p, "quantiser")
        q = round(p / self.step) * self.step
        while q > self.ceiling:
            q -= self.step
        if q != p:
            self.limited += 1
        return q


class SetpointChain:
    """The stages in order; call with (pressure Pa, time s) -> command Pa.

    Parameters
    ----------
    stages : iterable
        Callables ``stage(p, t) -> p`` with ``reset()`` and ``limited``
        (the classes of this module).

    Examples
    --------
    >>> chain = SetpointChain([SafetyCeiling(20e3), Quantiser(10.0)])
    >>> chain(5004.0, 0.0), chain(30e3, 0.1)
    (5000.0, 20000.0)
    >>> chain.limited()
    {'SafetyCeiling': 1, 'Quantiser': 1}
    """

    def __init__(self, stages: Iterable[_Stage]) -> None:
        self.stages = list(stages)

    def __call__(self, p: float, t: float) -> float:
        """Give the command ``p`` (Pa) at time ``t`` through every stage in turn."""
        for stage in self.stages:
            p = stage(p, t)
        return p

    def reset(self) -> None:
        """Reset every stage (before a new run)."""
        for stage in self.stages:
            stage.reset()

    def limited(self) -> dict[str, int]:
        """How many commands each stage changed, by the stage's class name."""
        return {type(s).__name__: s.limited for s in self.stages}

    @property
    def ceiling_pa(self) -> float:
        """Give the highest command the chain lets through, in Pa.

        Pa, the highest command the chain lets through (its ceiling's and its device
        range's lower top; inf without either).
        """
        tops = [s.max_pa for s in self.stages if isinstance(s, (SafetyCeiling, DeviceRange))]
        return min(tops) if tops else math.inf

    @classmethod
    def for_profile(cls, profile: RegulatorProfile, ceiling_pa: float = 20e3,
                    rate_kpa_s: float | None = None) -> SetpointChain:
        """Return the standard chain for a regulator.

        The ceiling, the device's range, an optional rate limit and its resolution (never
        above either).

        Parameters
        ----------
        profile : RegulatorProfile
            The regulator's datasheet figures (``K8P``).
        ceiling_pa : float
            Pa, the safety ceiling.
        rate_kpa_s : float, optional
            kPa/s, a rate limit; none without it.

        Returns
        -------
        SetpointChain
        """
        top = min(ceiling_pa, profile.full_scale_pa)
        stages = [SafetyCeiling(ceiling_pa), DeviceRange(0.0, profile.full_scale_pa)]
        if rate_kpa_s is not None:
            stages.append(RateLimiter(rate_kpa_s * 1e3))
        stages.append(Quantiser(profile.resolution_pa, ceiling=top))
        return cls(stages)
