"""An array's channels filling through one supply path (issue 41's shared supply).

Each channel is pneumatics.Pneumatics (its regulator's valve, its tubing, its membrane's
volume), but its valve's supply side is a manifold, not the source: the manifold fills from
the source through one ISO 6358 flow path (conductance C, critical ratio b: the line, the
filter, the manifold's inlet) and every channel's valve draws from it. One channel filling
alone barely dips the manifold; channels filling at once share its flow, and each fills
more slowly. The manifold is a rigid volume of air, isothermal as the chambers are:

    dP_m/dt = R T (q_source(P_s -> P_m) - sum_k q_k(P_m -> P_k)) / V_m

integrated together with every chamber's balance (RK4 substeps that resolve the fastest of
them). The figures are ``SharedSupplyEffect``'s (controller/plant/effects.py), each assumed.
"""
from __future__ import annotations

import math

import numpy as np

from .pneumatics import P_ATM, R_AIR, Pneumatics, iso6358_flow


class SharedSupply:
    """Channels' chambers behind one manifold.

    Parameters
    ----------
    parameters : list of PneumaticParameters
        Each channel's valve, tubing and gas; the first's supply pressure is the source's.
    volumes : list of callable
        Each channel's ``volume(p, h)`` (pneumatics.MembraneVolume or RigidVolume).
    conductance_dm3_s_bar, critical_ratio : float
        The supply path from the source to the manifold (ISO 6358's C and b).
    manifold_volume_ml : float
        The manifold's own volume.
    """

    SUBSTEPS_PER_TAU = 80  # as Pneumatics': the mass balance within 1e-6 (step --array)

    def __init__(self, parameters, volumes, conductance_dm3_s_bar: float, critical_ratio: float,
                 manifold_volume_ml: float, substeps_per_tau: int | None = None) -> None:
        # fewer for a replay's ticks, where a pressure to a few pascals is what counts
        # (array/replay.py measures what it moves)
        self.per_tau = self.SUBSTEPS_PER_TAU if substeps_per_tau is None else \
            int(substeps_per_tau)
        self.chambers = [Pneumatics(p, v) for p, v in zip(parameters, volumes)]
        first = self.chambers[0].par
        self.source_pa = first.supply_kpa * 1e3  # gauge
        self.temperature = first.temperature_k
        self.c = conductance_dm3_s_bar * 1e-3 / 1e5  # m^3/(s Pa)
        self.b = float(critical_ratio)
        self.v_m = manifold_volume_ml * 1e-6
        self.pm = self.source_pa  # gauge: the manifold starts full, nothing drawn
        self.lowest_pm = self.pm
        self.mass_source = 0.0  # kg that came in from the source (a mass balance's check)

    @property
    def pressures(self) -> np.ndarray:
        """Each chamber's gauge pressure, Pa."""
        return np.array([c.p for c in self.chambers])

    def manifold_mass(self) -> float:
        """Kg of air in the manifold now."""
        return (self.pm + P_ATM) * self.v_m / (R_AIR * self.temperature)

    def _source(self, pm):
        return iso6358_flow(self.c, self.b, self.source_pa + P_ATM, pm + P_ATM,
                            self.temperature)

    def _rates(self, pm, ps, setpoints, heights):
        """(dP_m/dt, each chamber's dp/dt)."""
        drawn = 0.0
        dps = np.empty(len(self.chambers))
        for k, (c, p, p_set, h) in enumerate(zip(self.chambers, ps, setpoints, heights)):
            c.upstream_pa = pm + P_ATM
            dp, q_in, _ = c._rates(p, p_set, h, 0.0)
            dps[k] = dp
            drawn += q_in
        return R_AIR * self.temperature * (self._source(pm) - drawn) / self.v_m, dps

    def _substep(self, setpoints, heights, rates):
        """Give the longest substep that resolves the manifold and every chamber.

        ``rates``: each chamber's dp/dt now (what :meth:`_rates` just gave).
        """
        taus = []
        for c, p_set, h, rate in zip(self.chambers, setpoints, heights, rates):
            c.upstream_pa = self.pm + P_ATM
            taus.append(c.local_time_constant(c.p, p_set, h, rate))
        # the manifold's own: its volume over its inlet's flow slope in pressure
        dp = max(1.0, 1e-4 * abs(self.pm))
        slope = abs(self._source(self.pm + dp) - self._source(self.pm)) / dp \
            * R_AIR * self.temperature / self.v_m
        if slope > 0.0:
            taus.append(1.0 / slope)
        tau = min(taus)
        return tau / self.per_tau if math.isfinite(tau) else math.inf

    def advance(self, setpoints, dt: float, heights) -> np.ndarray:
        """Integrate ``dt`` s toward each channel's setpoint (Pa); the chambers' pressures."""
        t = 0.0
        band = min(c.par.proportional_band_kpa for c in self.chambers) * 1e3
        while t < dt:
            ps = self.pressures
            first = self._rates(self.pm, ps, setpoints, heights)
            step = min(dt - t, self._substep(setpoints, heights, first[1]))
            fastest = max(float(np.max(np.abs(first[1]))), 0.0)
            if fastest > 0.0:  # a valve on its stop: at most 1/per_tau of the band a substep
                step = min(step, band / (self.per_tau * fastest))
            self._rk4(setpoints, heights, step, first)
            t += step
        return self.pressures

    def _rk4(self, setpoints, heights, h, first):
        """One RK4 substep of ``h`` s, ``first`` the rates at its start."""
        pm0, p0 = self.pm, self.pressures
        a1, k1 = first
        a2, k2 = self._rates(pm0 + 0.5 * h * a1, p0 + 0.5 * h * k1, setpoints, heights)
        a3, k3 = self._rates(pm0 + 0.5 * h * a2, p0 + 0.5 * h * k2, setpoints, heights)
        a4, k4 = self._rates(pm0 + h * a3, p0 + h * k3, setpoints, heights)
        # the source's flow at the stages' manifold pressures, as RK4 weighs them
        self.mass_source += h * (self._source(pm0) + 2 * self._source(pm0 + 0.5 * h * a1)
                                 + 2 * self._source(pm0 + 0.5 * h * a2)
                                 + self._source(pm0 + h * a3)) / 6.0
        self.pm = pm0 + h * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0
        ps = p0 + h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        for c, p in zip(self.chambers, ps):
            c.p = float(p)
        self.lowest_pm = min(self.lowest_pm, self.pm)


SETTLED = 0.002  # a step is over when every stepping chamber is this close to its target


def shared_step(membranes, parameters, p_from, p_to, heights, supply, stepping, dt, t_end):
    """Step some channels behind one manifold; the others hold.

    The ``stepping`` channels (indices) go from ``p_from`` to ``p_to`` (Pa, each channel's),
    the others hold at ``p_from``; ``supply`` is the effect's figures. Sampled every ``dt``
    s until every stepping chamber is within SETTLED of its step's end for a tenth of the
    time so far, or ``t_end``. Returns (t, pressures [samples, channels], the manifold's
    lowest gauge pressure).
    """
    from .pneumatics import MembraneVolume
    from .step_response import P_TABLE_MARGIN
    volumes = [MembraneVolume(m, P_TABLE_MARGIN * max(a, b), height_m=h)
               for m, a, b, h in zip(membranes, p_from, p_to, heights)]
    plant = SharedSupply(parameters, volumes, supply["conductance_dm3_s_bar"],
                         supply["critical_ratio"], supply["manifold_volume_ml"])
    for c, p in zip(plant.chambers, p_from):
        c.p = float(p)
    targets = [b if k in stepping else a for k, (a, b) in enumerate(zip(p_from, p_to))]
    t, rows = [0.0], [plant.pressures]
    span = np.array([abs(b - a) for a, b in zip(p_from, p_to)])
    close = 0
    while t[-1] < t_end:
        rows.append(plant.advance(targets, dt, heights))
        t.append(t[-1] + dt)
        near = all(abs(rows[-1][k] - targets[k]) <= SETTLED * span[k] for k in stepping)
        close = close + 1 if near else 0
        if close * 10 > len(t):
            break
    return np.array(t), np.array(rows), plant.lowest_pm


class CompiledSharedSupply:
    """SharedSupply's balance in one compiled call (kernels/shared_supply.py), for real time.

    Each chamber's volume from a table over (pressure, the plate's heights), bilinear; the
    rest as SharedSupply. A simulated module calls it at every request
    (array/sim.py, ``regulator-sim --array --shared-supply``).

    Parameters
    ----------
    parameters : list of PneumaticParameters
        Each channel's valve, tubing and gas; the first's supply is the source.
    membranes : list of Membrane
        Each channel's sheet.
    heights : list of (float, float)
        Each plate's lowest and highest height, m (the table's range).
    p_max_pa : float
        The table's highest pressure.
    supply : dict
        The ``shared_supply`` effect's figures.
    substeps_per_tau : int
        RK4 substeps a local time constant.
    nodes_p, nodes_h : int
        The volume tables' nodes.
    """

    def __init__(self, parameters, membranes, heights, p_max_pa: float, supply,
                 substeps_per_tau: int = 8, nodes_p: int = 161, nodes_h: int = 5) -> None:
        n = len(membranes)
        first = parameters[0]
        self.par = np.array([[p.supply_conductance_dm3_s_bar * 1e-8, p.supply_critical_ratio,
                              p.exhaust_conductance_dm3_s_bar * 1e-8, p.exhaust_critical_ratio,
                              p.proportional_band_kpa * 1e3, p.dead_volume_ml * 1e-6,
                              p.temperature_k, p.polytropic_index] for p in parameters])
        self.path = np.array([first.supply_kpa * 1e3, supply["conductance_dm3_s_bar"] * 1e-8,
                              supply["critical_ratio"], supply["manifold_volume_ml"] * 1e-6,
                              first.temperature_k])
        self.pgrid = np.linspace(0.0, float(p_max_pa), int(nodes_p))
        lo = min(h for h, _ in heights)
        hi = max(h for _, h in heights)
        pad = 0.02 * (hi - lo) + 1e-4
        self.hgrid = np.linspace(max(lo - pad, 1e-4), hi + pad, int(nodes_h))
        from membrane import MembraneError
        self.vol = np.zeros((n, self.pgrid.size, self.hgrid.size))
        for k, m in enumerate(membranes):
            for i, p in enumerate(self.pgrid[1:], start=1):
                for j, h in enumerate(self.hgrid):
                    try:
                        self.vol[k, i, j] = m.force_for(float(h), float(p), warn=False).volume
                    except MembraneError:  # no state to resolve there (the sheet nearly flat
                        # on a low plate at a high pressure): the volume held from below
                        self.vol[k, i, j] = self.vol[k, i - 1, j]
        self.dvdp = np.ascontiguousarray(np.gradient(self.vol, self.pgrid, axis=1))
        self.per_tau = int(substeps_per_tau)
        self.state = np.zeros(n + 1)
        self.state[0] = self.path[0]  # the manifold starts full
        self.lowest_pm = float(self.state[0])

    @property
    def pm(self) -> float:
        """The manifold's gauge pressure, Pa (``lowest_pm``: its lowest at a call's end)."""
        return float(self.state[0])

    @property
    def pressures(self) -> np.ndarray:
        """Each chamber's gauge pressure, Pa."""
        return self.state[1:].copy()

    def warm(self) -> None:
        """Compile the balance now, not at its first call; the state is left as it was.

        A simulated module's first request would otherwise wait for the compile on an
        empty cache, past the stream's reply timeout.
        """
        heights = np.full(self.state.size - 1, 0.5 * (self.hgrid[0] + self.hgrid[-1]))
        self._integrate(self.state.copy(), np.zeros(self.state.size - 1), 1e-6, heights)

    def advance(self, setpoints, dt: float, heights) -> np.ndarray:
        """Integrate ``dt`` s toward each channel's setpoint (Pa); the chambers' pressures."""
        if dt > 0.0:
            self._integrate(self.state, setpoints, dt, heights)
            self.lowest_pm = min(self.lowest_pm, float(self.state[0]))
        return self.pressures

    def _integrate(self, state, setpoints, dt: float, heights) -> None:
        from ..kernels import shared_supply as K
        K.advance(state, np.asarray(setpoints, dtype=float), float(dt),
                  np.asarray(heights, dtype=float), self.par, self.path, self.pgrid,
                  self.hgrid, self.vol, self.dvdp, float(self.per_tau))
