"""A setpoint step through the pneumatic plant (``cli.py step``).

The pressure, the force (plate held) or the height (plate free), the air moved and the peak flow,
sampled in time; the 10-90 % transition (a rise for a step up, a fall for a step down) and the
settling (2 %) times, each measured against the step's target (not where the run happened to stop).
"""
import math
from dataclasses import dataclass

import numpy as np

from .pneumatics import P_ATM, R_AIR, RHO0, MembraneVolume, Pneumatics, SubstepBudget

P_TABLE_MARGIN = 1.25  # the volume's table reaches a quarter past the larger setpoint
# Assumed: the RK4 substeps a step may take (about 30 s of CPU): a plant
# whose fast and slow times lie further apart than the parameters' ranges
# allow is refused rather than run for minutes.
SUBSTEP_BUDGET = 2_000_000


@dataclass
class StepResponse:
    """A step's traces and figures (s, Pa gauge, N, m, kg, kg/s)."""

    t: np.ndarray
    pressure: np.ndarray
    output: np.ndarray  # force (plate held) or height (plate free)
    output_name: str
    flow: np.ndarray  # kg/s, in minus out
    p_from: float
    p_to: float
    air_mass_kg: float
    peak_flow_kg_s: float
    time_constant_s: float  # the governing side's: the fill's up, the exhaust's down
    band: float
    output_to: float = math.nan  # the output at the target pressure
    time_constant_fill_s: float = math.nan
    time_constant_exhaust_s: float = math.nan

    @property
    def direction(self):
        """"rise" for a step up, "fall" for a step down."""
        return "rise" if self.p_to > self.p_from else "fall"

    def summary(self):
        """Return the JSON keys of ``step --json``.

        The transition time under its direction's name (``pressure_rise_s`` or
        ``pressure_fall_s``), each figure measured against the target; time constants of
        both sides (null where that side passes nothing at the target).
        """
        name, way = self.output_name, self.direction
        unit = "n" if name == "force" else "m"
        pressure = rise_time(self.t, self.pressure, self.p_to)
        output = rise_time(self.t, self.output, self.output_to)
        out = {"from_kpa": self.p_from * 1e-3, "to_kpa": self.p_to * 1e-3, "direction": way,
               f"pressure_{way}_s": pressure,
               "pressure_settle_s": settle_time(self.t, self.pressure, self.band, self.p_to),
               f"{name}_{way}_s": output,
               f"{name}_settle_s": settle_time(self.t, self.output, self.band, self.output_to),
               f"{name}_from_{unit}": float(self.output[0]),
               f"{name}_to_{unit}": float(self.output_to),
               "air_mass_kg": self.air_mass_kg, "peak_flow_kg_s": self.peak_flow_kg_s,
               "time_constant_s": _finite(self.time_constant_s),
               "time_constant_fill_s": _finite(self.time_constant_fill_s),
               "time_constant_exhaust_s": _finite(self.time_constant_exhaust_s)}
        # issue 29's names (its contract), kept for one release (docs/cli.md):
        # the transition time as a "rise" whatever its sense
        out.update({"pressure_rise_s": pressure, f"{name}_rise_s": output})
        return out


def _finite(value):
    return float(value) if math.isfinite(value) else None


def rise_time(t: float, y, target=None):
    """S from 10 % to 90 % of the way from y[0] to ``target`` (default y[-1]; either sense).

    Each crossing interpolated between its samples; None for no change, or if the 90 % is never
    reached.
    """
    end = y[-1] if target is None else target
    span = end - y[0]
    if span == 0.0:
        return None
    frac = (y - y[0]) / span
    if not (frac >= 0.9).any():
        return None

    def crossing(level):  # linear between the samples either side of the first crossing
        k = int(np.argmax(frac >= level))
        if k == 0:
            return float(t[0])
        a, b = frac[k - 1], frac[k]
        return float(t[k - 1] + (t[k] - t[k - 1]) * (level - a) / (b - a))
    return crossing(0.9) - crossing(0.1)


def settle_time(t: np.ndarray, y: np.ndarray, band: float, target: float | None = None):
    """S until y stays within ``band`` of the step of ``target`` (default y[-1]).

    None if the last sample is outside (not settled).
    """
    end = y[-1] if target is None else target
    span = abs(end - y[0])
    if span == 0.0:
        return None
    outside = np.abs(y - end) > band * span
    if not outside.any():
        return 0.0
    last = int(np.nonzero(outside)[0][-1])
    return float(t[last + 1]) if last + 1 < len(t) else None


def step_response(membrane, parameters, p_from: float, p_to: float, height_m: float | None = None,
                  force_n: float | None = None,
                  band: float = 0.02, samples_per_tau: int = 50, max_taus: int = 400, volume=None):
    """Return a pressure step's response through the pneumatic plant.

    Return the step from gauge pressure ``p_from`` to ``p_to`` (Pa) with the plate held at
    ``height_m`` or free under ``force_n``: the chamber starts settled at p_from; sampled every
    time constant / samples_per_tau until the pressure, and the force or height, have settled
    within ``band`` for as long again, or ``max_taus`` time constants.
    """
    par = parameters.check()
    if p_to >= par.supply_kpa * 1e3:
        raise ValueError(f"supply_kpa = {par.supply_kpa:g}: at or below the step's target "
                         f"{p_to * 1e-3:g} kPa, which the regulator cannot reach from it")
    volume = volume or MembraneVolume(membrane, P_TABLE_MARGIN * max(p_from, p_to),
                                      height_m=height_m, force_n=force_n)
    plant = Pneumatics(par, volume)
    for p in (p_from, p_to):
        if plant.capacity(p, height_m) <= 0.0:
            raise ValueError(f"the chamber holds no air to move at {p * 1e-3:g} kPa (no dead "
                             "volume, and a sheet that cannot grow there: the plate resting "
                             "below its lift-off): give the tubing a volume (dead_volume_ml "
                             "> 0; real tubing has some)")
    plant.p = p_from
    fill, exhaust = plant.time_constant(p_to, height_m), \
        plant.time_constant(p_to, height_m, "exhaust")
    tau = fill if p_to > p_from else exhaust
    # the large-signal time: the air between the two pressures through the
    # governing path choked, fully open (what a narrow band's valve does)
    gas = abs(_gas(plant, p_to, height_m) - _gas(plant, p_from, height_m))
    upstream = par.supply_kpa * 1e3 + P_ATM if p_to > p_from else p_from + P_ATM
    conductance = plant.cs if p_to > p_from else plant.ce
    large = gas / (conductance * RHO0 * upstream)
    pace = min(tau, large) if math.isfinite(tau) else large
    dt = pace / samples_per_tau
    m0 = plant.gas_mass(height_m)

    def output(p):
        if height_m is not None:
            return membrane.force_for(height_m, p, warn=False).force if p > 0.0 else 0.0
        if p <= membrane.p_min(force_n):
            return 0.0
        return membrane.solve(p, force_n, warn=False).height

    t, ps, flows = [0.0], [p_from], [0.0]
    settled_for = 0
    plant.max_substeps = SUBSTEP_BUDGET
    n_max = int(max_taus * samples_per_tau * max(1.0, large / pace))
    while len(t) <= n_max:
        before = plant.mass_in - plant.mass_out
        try:
            plant.advance(p_to, dt, height_m)
        except SubstepBudget:
            raise ValueError(f"the step needs more than {SUBSTEP_BUDGET} integration substeps "
                             f"(its small-step time constant {tau:.3g} s, its large-signal "
                             f"time {large:.3g} s): refused as unresolvable in bounded time; "
                             "check the conductances and the proportional band") from None
        t.append(t[-1] + dt)
        ps.append(plant.p)
        flows.append((plant.mass_in - plant.mass_out - before) / dt)
        inside = abs(plant.p - p_to) <= 0.1 * band * abs(p_to - p_from)
        settled_for = settled_for + 1 if inside else 0
        if settled_for > samples_per_tau * 5:  # five paces within a tenth of the band
            break
    pressure = np.array(ps)
    out = np.array([output(p) for p in pressure])
    moved = plant.gas_mass(height_m) - m0
    return StepResponse(t=np.array(t), pressure=pressure, output=out,
                        output_name="force" if height_m is not None else "height",
                        flow=np.array(flows), p_from=p_from, p_to=p_to,
                        air_mass_kg=float(moved), peak_flow_kg_s=float(plant.peak_flow),
                        time_constant_s=float(tau), band=band, output_to=float(output(p_to)),
                        time_constant_fill_s=float(fill),
                        time_constant_exhaust_s=float(exhaust))


def _gas(plant, p, h):
    """Kg of air in the chamber at gauge pressure ``p`` (at its temperature)."""
    v, _, _ = plant.volume(p, h)
    return (p + P_ATM) * (plant.dead + v) / (R_AIR * plant.par.temperature_k)


def force_rise_s(membrane, parameters, height_m: float, force_n: float):
    """Give the 10-90 % rise time of the force for a touch-to-hold step.

    s, the 10-90 % rise of the force when the setpoint steps from the pressure at which the
    sheet just touches the plate held at ``height_m`` (0 N) to the one that holds ``force_n``
    there (``design --rise-ms``).
    """
    p0 = membrane.pressure_for(height_m, 0.0, warn=False).pressure
    p1 = membrane.pressure_for(height_m, force_n, warn=False).pressure
    return step_response(membrane, parameters, p0, p1, height_m=height_m).summary()[
        "force_rise_s"]
