"""The pressure's response from the air's mass balance (issue 29).

The regulator as a proportional valve with its own pressure loop, filling the chamber from the
supply and exhausting it to the atmosphere through flow paths rated as ISO 6358 rates them, into a
chamber that is the tubing's dead volume plus the membrane's own volume V(p, h0) or V(p, F), which
the model computes.

Flow (ISO 6358-1:2013, the mass flow through a component of sonic
conductance C and critical pressure ratio b, upstream P1 absolute,
downstream P2, upstream temperature T1):

    q_m = C rho0 P1 sqrt(T0 / T1)                          r = P2/P1 <= b (choked)
    q_m = C rho0 P1 sqrt(T0 / T1) sqrt(1 - ((r - b)/(1 - b))^2)   b < r < 1

with the standard's reference atmosphere rho0 = 1.185 kg/m^3, T0 = 293.15 K
(ISO 8778). Near r = 1 the ellipse's slope is infinite (a zero flow that no
explicit step can approach), so above r = LAMINAR_RATIO the flow goes over
to a laminar line through 0 that meets the ellipse there, as pneumatic
simulation codes do.

The chamber (its gas polytropic with index n; n = 1, isothermal, the
default: a small chamber's walls, a silicone sheet and a few millilitres of
tube, exchange heat with air that moves in milliseconds, and the mass
balance is then exact in P V):

    d(P V)/dt = R T q_m          (isothermal)
    dP/dt (V + n P dV/dp) = n (R T q_m - P dV/dh dh/dt)

with dV/dp and dV/dh from the membrane's volume (a moving stage pumps air
too). The valve: opening u = clip((p_set - p) / band, -1, 1); u > 0 opens
the supply path by u, u < 0 the exhaust path by -u. Every figure is in
PneumaticParameters, each marked assumed where no datasheet gives it.
"""
import math
from dataclasses import dataclass, field

R_AIR = 287.058  # J/(kg K), the specific gas constant of dry air
RHO0 = 1.185  # kg/m^3, ISO 6358's reference density (ISO 8778 reference atmosphere)
T0 = 293.15  # K, ISO 6358's reference temperature
LAMINAR_RATIO = 0.999  # the ellipse's last 0.1 % of pressure ratio goes over to a line
P_ATM = 101325.0  # Pa, the standard atmosphere (gauge pressures are above it)
FAST_BAND_FRACTION = 0.05  # a replay's substep on a saturated valve: a twentieth of the band


# The range of each figure, a scene's and a --pneumatics file's alike (assumed,
# generous on purpose): at the top, what describes an actuator's rig at all (a
# 10 bar supply, an industrial regulator's 10 dm^3/(s bar), a litre of
# tubing); at the bottom, what the step's integration resolves in bounded
# time: a band below 0.05 kPa makes the valve a switch chattering faster than
# its substeps (a 0.01 kPa band reported half the air), a conductance below
# 1e-3 dm^3/(s bar) (0.4 Nl/min from 6 bar) a step of minutes whose fast and
# slow times lie five orders apart (1e-6 ran for minutes).
RANGES = {"supply_kpa": (1.0, 1000.0, "kPa gauge: up to a 10 bar supply"),
          "supply_conductance_dm3_s_bar": (1e-3, 10.0, "dm^3/(s bar), ISO 6358's C"),
          "exhaust_conductance_dm3_s_bar": (1e-3, 10.0, "dm^3/(s bar), ISO 6358's C"),
          "proportional_band_kpa": (0.05, 100.0, "kPa: the valve fully open this far off"),
          "dead_volume_ml": (0.0, 1000.0, "ml of tubing"),
          "temperature_k": (200.0, 400.0, "K")}


@dataclass(frozen=True)
class PneumaticParameters:
    """The valve, the supply, the tubing and the gas, with units in the names.

    Every default is assumed (no K8P datasheet was at hand), with its
    reasoning in ``sources``.
    """

    supply_kpa: float = 200.0  # gauge
    supply_conductance_dm3_s_bar: float = 0.05
    supply_critical_ratio: float = 0.3
    exhaust_conductance_dm3_s_bar: float = 0.05
    exhaust_critical_ratio: float = 0.3
    proportional_band_kpa: float = 2.0
    dead_volume_ml: float = 5.0
    temperature_k: float = 293.15
    polytropic_index: float = 1.0
    sources: dict = field(default_factory=lambda: {
        "supply_kpa": "assumed: a 2 bar gauge supply for a 0-1 bar regulator",
        "supply_conductance_dm3_s_bar": "assumed: a micro proportional regulator passing "
                                        "about 20 Nl/min from 6 bar",
        "supply_critical_ratio": "assumed: typical of small poppet valves (0.2 to 0.5)",
        "exhaust_conductance_dm3_s_bar": "assumed: the same valve's exhaust path",
        "exhaust_critical_ratio": "assumed: as the supply path",
        "proportional_band_kpa": "assumed: the valve fully open 2 kPa (2 % of the 0-1 bar "
                                 "scale) below its setpoint",
        "dead_volume_ml": "assumed: 0.5 m of 2.5 mm bore tube (2.5 ml) and the fittings",
        "temperature_k": "assumed: the room's, 20 C",
        "polytropic_index": "1: isothermal, for a small chamber (module docstring)",
    }, compare=False)

    def check(self):
        """Every figure finite and in its range, RANGES (ValueError naming it)."""
        for name, (lo, hi, why) in RANGES.items():
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{name} = {v!r}: {lo:g} to {hi:g} ({why})")
        for name in ("supply_critical_ratio", "exhaust_critical_ratio"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v < 1.0):
                raise ValueError(f"{name} = {v!r}: must be in [0, 1)")
        if not (math.isfinite(self.polytropic_index) and 1.0 <= self.polytropic_index <= 1.4):
            raise ValueError(f"polytropic_index = {self.polytropic_index!r}: 1 (isothermal) "
                             "to 1.4 (adiabatic)")
        return self


def iso6358_flow(conductance, critical_ratio, p_up, p_down, t_up=T0):
    """Give the mass flow, in kg/s, through an ISO 6358 flow path.

    kg/s through a path of sonic conductance ``conductance`` (m^3/(s Pa)) and critical ratio
    ``critical_ratio`` from ``p_up`` to ``p_down`` (Pa, absolute; 0 if p_down >= p_up), laminar
    above LAMINAR_RATIO.
    """
    if p_up <= p_down or p_up <= 0.0:
        return 0.0
    full = conductance * RHO0 * p_up * math.sqrt(T0 / t_up)
    r = p_down / p_up
    b = critical_ratio
    if r <= b:
        return full
    if r <= LAMINAR_RATIO:
        return full * math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)
    at = math.sqrt(1.0 - ((LAMINAR_RATIO - b) / (1.0 - b)) ** 2)
    return full * at * (1.0 - r) / (1.0 - LAMINAR_RATIO)


class SubstepBudget(ValueError):
    """The integration took more substeps than it was allowed."""


class RigidVolume:
    """A chamber of fixed volume (the checks' closed forms)."""

    def __init__(self, volume_m3: float) -> None:
        self.v = float(volume_m3)

    def __call__(self, p_gauge: float, h: float | None = None):
        """(V, dV/dp, dV/dh) at gauge pressure ``p_gauge``."""
        return self.v, 0.0, 0.0


class Pneumatics:
    """The valve and the chamber, integrated in substeps that resolve them.

    Parameters
    ----------
    parameters : PneumaticParameters
        The valve, the supply, the tubing, the gas.
    volume : callable
        ``volume(p_gauge, h) -> (V m^3, dV/dp m^3/Pa, dV/dh m^2)``: the
        membrane's (MembraneVolume), or a RigidVolume.
    """

    SUBSTEPS_PER_TAU = 80  # RK4 substeps per local time constant (and per band): the
    # kinks (the valve off its stop, the laminar switch) make the error second order
    # there; 80 keeps the mass balance within 1e-6 (20: 9e-6, 40: 2e-6)

    def __init__(self, parameters, volume) -> None:
        self.par = parameters.check()
        self.volume = volume
        self.cs = parameters.supply_conductance_dm3_s_bar * 1e-3 / 1e5  # m^3/(s Pa)
        self.ce = parameters.exhaust_conductance_dm3_s_bar * 1e-3 / 1e5
        self.dead = parameters.dead_volume_ml * 1e-6
        self.p = 0.0  # Pa gauge
        self.dead_band_pa = 0.0  # the valve's loop does not correct inside this band
        self.mass_in = 0.0  # kg that came in from the supply
        self.mass_out = 0.0  # kg that left to the atmosphere
        self.peak_flow = 0.0  # kg/s, the largest |q_m| seen
        self.substeps = 0  # RK4 substeps taken
        self.max_substeps: int | None = None  # past this many, SubstepBudget (None: no limit)
        # Pa absolute upstream of the supply path; None: the supply itself (an array's
        # shared manifold sets its own pressure here, shared_supply.py)
        self.upstream_pa: float | None = None

    def flows(self, p, p_set: float):
        """Give the mass flows in from the supply and out to the atmosphere.

        (kg/s in from the supply, kg/s out to the atmosphere) at gauge pressure ``p`` with
        setpoint ``p_set``.
        """
        par = self.par
        if abs(p_set - p) <= self.dead_band_pa:
            return 0.0, 0.0
        u = max(min((p_set - p) / (par.proportional_band_kpa * 1e3), 1.0), -1.0)
        P = p + P_ATM
        if u > 0.0:
            up = par.supply_kpa * 1e3 + P_ATM if self.upstream_pa is None else self.upstream_pa
            return u * iso6358_flow(self.cs, par.supply_critical_ratio, up, P,
                                    par.temperature_k), 0.0
        if u < 0.0:
            return 0.0, -u * iso6358_flow(self.ce, par.exhaust_critical_ratio, P, P_ATM,
                                          par.temperature_k)
        return 0.0, 0.0

    def _rates(self, p, p_set, h, dh_dt):
        """(dp/dt, q_in, q_out)."""
        n, T = self.par.polytropic_index, self.par.temperature_k
        v, dv_dp, dv_dh = self.volume(p, h)
        V = self.dead + v
        q_in, q_out = self.flows(p, p_set)
        P = p + P_ATM
        dp = n * (R_AIR * T * (q_in - q_out) - P * dv_dh * dh_dt) / (V + n * P * dv_dp)
        return dp, q_in, q_out

    def local_time_constant(self, p, p_set: float, h: float | None = None, rate=None):
        """s, the chamber's response to its valve here.

        Its capacity over the flow's slope in pressure (a step's resolution scale). rate:
        dp/dt at ``p`` with the plate still, where the caller has it already.
        """
        dp = max(1.0, 1e-4 * abs(p) + 1.0)
        a = self._rates(p, p_set, h, 0.0)[0] if rate is None else rate
        b = self._rates(p + dp, p_set, h, 0.0)[0]
        slope = abs(b - a) / dp
        return 1.0 / slope if slope > 0.0 else math.inf

    def advance(self, p_set: float, dt: float, h: float | None = None, dh_dt: float = 0.0,
                fast: bool = False):
        """Integrate ``dt`` seconds toward the setpoint ``p_set``.

        Integrate ``dt`` s toward setpoint ``p_set`` (Pa gauge) with the plate at ``h``
        moving at ``dh_dt``; the gauge pressure at the end.

        fast: where the valve is off its stops (inside its proportional band)
        one exponential step of the balance linearised there takes the rest
        of ``dt`` (exact for a linear plant, stable at any step: the replay's
        ticks); RK4 substeps elsewhere. The default integrates everything in
        RK4 substeps (``step``: the mass balance to 1e-6).
        """
        if fast:
            return self._advance_fast(p_set, dt, h, dh_dt)
        t = 0.0
        band = self.par.proportional_band_kpa * 1e3
        while t < dt:
            rate = self._rates(self.p, p_set, h, dh_dt)[0]
            tau = self.local_time_constant(self.p, p_set, h, rate if dh_dt == 0.0 else None)
            step = min(dt - t, tau / self.SUBSTEPS_PER_TAU if math.isfinite(tau) else dt - t)
            # a saturated valve's linearisation says nothing of the kink where it
            # comes off its stop: move at most 1/SUBSTEPS_PER_TAU of the band a substep
            if rate != 0.0:
                step = min(step, band / (self.SUBSTEPS_PER_TAU * abs(rate)))
            self._rk4(p_set, step, h, dh_dt)
            t += step
        return self.p

    def _advance_fast(self, p_set, dt, h, dh_dt):
        band = self.par.proportional_band_kpa * 1e3
        t = 0.0
        while t < dt:
            rest = dt - t
            rate, q_in, q_out = self._rates(self.p, p_set, h, dh_dt)
            if abs(p_set - self.p) < band:  # the valve's linear range: one exponential step
                dp = max(1.0, 1e-4 * abs(self.p))
                slope = (self._rates(self.p + dp, p_set, h, dh_dt)[0] - rate) / dp
                x = slope * rest
                grow = math.expm1(x) / slope if abs(x) > 1e-12 else rest
                self.p += rate * grow
                flow = q_in - q_out
                self.mass_in += max(flow, 0.0) * rest
                self.mass_out += max(-flow, 0.0) * rest
                self.peak_flow = max(self.peak_flow, q_in, q_out)
                return self.p
            # the valve on a stop (a large step's start): RK4 substeps, each moving the
            # pressure by at most FAST_BAND_FRACTION of the band, until it comes off it
            step = rest if rate == 0.0 else min(rest, FAST_BAND_FRACTION * band / abs(rate))
            self._rk4(p_set, step, h, dh_dt)
            t += step
        return self.p

    def _rk4(self, p_set, dt, h, dh_dt):
        self.substeps += 1
        if self.max_substeps is not None and self.substeps > self.max_substeps:
            raise SubstepBudget(self.max_substeps)
        p0 = self.p
        k1, i1, o1 = self._rates(p0, p_set, h, dh_dt)
        k2, i2, o2 = self._rates(p0 + 0.5 * dt * k1, p_set, h, dh_dt)
        k3, i3, o3 = self._rates(p0 + 0.5 * dt * k2, p_set, h, dh_dt)
        k4, i4, o4 = self._rates(p0 + dt * k3, p_set, h, dh_dt)
        self.p = p0 + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        self.mass_in += dt * (i1 + 2 * i2 + 2 * i3 + i4) / 6.0
        self.mass_out += dt * (o1 + 2 * o2 + 2 * o3 + o4) / 6.0
        self.peak_flow = max(self.peak_flow, i1, o1, i4, o4)

    def gas_mass(self, h: float | None = None):
        """Kg of air in the chamber now (at its temperature)."""
        v, _, _ = self.volume(self.p, h)
        return (self.p + P_ATM) * (self.dead + v) / (R_AIR * self.par.temperature_k)

    def capacity(self, p, h: float | None = None):
        """m^3, the chamber's capacity at gauge pressure ``p``: V + n P dV/dp."""
        v, dv_dp, _ = self.volume(p, h)
        return self.dead + v + self.par.polytropic_index * (p + P_ATM) * dv_dp

    def time_constant(self, p_op, h: float | None = None, side: str = "fill"):
        """s, the first-order time constant of small steps about gauge pressure ``p_op``.

        The chamber's capacity (V + n P dV/dp) over n R T times the valve's flow gain, the
        flow of the path that moves the air (``side``: "fill", the supply path, for a step
        up; "exhaust", to the atmosphere, for a step down) over the proportional band. inf
        where that path passes nothing at ``p_op`` (the exhaust at 0 gauge, the supply at
        its own pressure): no exponential approach there.
        """
        par = self.par
        P = p_op + P_ATM
        if side == "fill":
            q = iso6358_flow(self.cs, par.supply_critical_ratio, par.supply_kpa * 1e3 + P_ATM,
                             P, par.temperature_k)
        else:
            q = iso6358_flow(self.ce, par.exhaust_critical_ratio, P, P_ATM, par.temperature_k)
        gain = q / (par.proportional_band_kpa * 1e3)  # kg/(s Pa)
        if gain <= 0.0:
            return math.inf
        return self.capacity(p_op, h) / (par.polytropic_index * R_AIR * par.temperature_k * gain)


class MembraneVolume:
    """The membrane's enclosed volume as the chamber sees it.

    Tabulated in pressure for a plate held at ``height_m`` or a free plate under ``force_n``:
    V(p) on a grid from 0 to ``p_max_pa``, between nodes a cubic spline (scipy's, not-a-knot),
    whose derivative is continuous: the balance's dV/dp then has no jumps for the integrator to
    step across.

    Parameters
    ----------
    membrane : Membrane
        The sheet.
    p_max_pa : float
        Pa, the highest gauge pressure the table needs.
    height_m, force_n : float
        The plate held at a height, or free under a force (one of them).
    nodes : int
        Grid nodes.
    """

    def __init__(self, membrane, p_max_pa: float, height_m: float | None = None,
                 force_n: float | None = None, nodes: int = 161) -> None:
        import numpy as np
        from scipy.interpolate import CubicSpline
        self.p = np.linspace(0.0, float(p_max_pa), int(nodes))
        if force_n is not None:  # the free plate lifts at p_min: the spline starts there
            lift = membrane.p_min(force_n)
            self.p = np.concatenate(([0.0], np.linspace(lift, float(p_max_pa), int(nodes))))
        self.v = np.array([self._v(membrane, p, height_m, force_n) for p in self.p])
        self.spline = CubicSpline(self.p, self.v)
        self.lift = 0.0 if force_n is None else self.p[1]

    @staticmethod
    def _v(membrane, p, height_m, force_n):
        if p <= 0.0:
            return 0.0
        if height_m is not None:
            return membrane.force_for(height_m, p, warn=False).volume
        if p <= membrane.p_min(force_n):
            return 0.0  # the plate still holds the sheet flat
        return membrane.solve(p, force_n, warn=False).volume

    def __call__(self, p_gauge: float, h: float | None = None):
        """Give the membrane's volume (m^3) at gauge pressure ``p_gauge``, free or at ``h``."""
        p = min(max(p_gauge, 0.0), self.p[-1])
        if p < self.lift:  # the free plate not yet lifted: the sheet lies flat
            return 0.0, 0.0, 0.0
        return float(self.spline(p)), float(self.spline(p, 1)), 0.0


class MembraneVolumeMap:
    """The membrane's volume over pressure and the held plate's height.

    For a plate that moves (a replay's stage): V(p, h0) on a grid, a bicubic spline between
    nodes (scipy's RectBivariateSpline), with dV/dp and dV/dh (the stage pumps air too).
    Outside the grid, its edge.

    Parameters
    ----------
    membrane : Membrane
        The sheet (the frictionless model: friction changes the force, not
        the volume, to first order).
    p_max_pa : float
        Pa, the highest gauge pressure.
    h_lo, h_hi : float
        m, the heights the plate moves over.
    nodes_p, nodes_h : int
        Grid nodes.
    """

    def __init__(self, membrane, p_max_pa: float, h_lo, h_hi, nodes_p: int = 41,
                 nodes_h: int = 21) -> None:
        import numpy as np
        from scipy.interpolate import RectBivariateSpline
        self.p = np.linspace(0.0, float(p_max_pa), int(nodes_p))
        pad = 0.02 * (h_hi - h_lo) + 1e-4
        self.h = np.linspace(max(h_lo - pad, 1e-4), h_hi + pad, int(nodes_h))
        v = np.array([[membrane.force_for(h, p, warn=False).volume if p > 0.0 else 0.0
                        for h in self.h]
                      for p in self.p])
        self.spline = RectBivariateSpline(self.p, self.h, v)

    def __call__(self, p_gauge: float, h: float):
        """Give the membrane's volume (m^3) at ``p_gauge`` with the plate at ``h``."""
        p = min(max(p_gauge, self.p[0]), self.p[-1])
        h = min(max(h, self.h[0]), self.h[-1])
        return (float(self.spline(p, h)[0, 0]), float(self.spline(p, h, dx=1)[0, 0]),
                float(self.spline(p, h, dy=1)[0, 0]))
