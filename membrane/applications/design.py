"""Design: the membrane for a load, a stroke and a pressure budget.

Design: the membrane (radius and thickness) for a load, a stroke and a pressure budget.



The question engineers bring first: which sheet lifts this load by this
stroke within the regulator's pressure, without stretching the silicone past
what it survives? The non-dimensional form makes it cheap. With H = h0/r0,
f = F / (2 h M r0) and P = p r0 / (2 h M) (M the law's modulus scale, C1 for
Mooney-Rivlin), one grid over (H, f) per material's dimensionless
parameters serves every radius, thickness and modulus: a design (r0, h)
needs

    p = (2 h M / r0) * P_path(S / r0, F / (2 h M r0)),

where P_path(H, f) is the largest pressure on the way from the flat state to
height H (the running maximum along H: where heavy loads make p(h0) turn,
the path's hump, not the end, is what the regulator must supply), and its
largest stretch anywhere in the sheet, Lambda(H, f) (the meridian's l1 in
the free ring exceeds the contact disc's l0: 2.47 against 2.10 at 15 kPa,
2 N), is read off the same grid. Every design reported is confirmed by a
direct solve and profile, not only by the grid.
"""
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..contact import Frictionless
from ..errors import InvalidInputError, MembraneError
from ..materials import MooneyRivlin
from ..model import Membrane

DEFAULT_RADIUS_RANGE = (0.005, 0.050)  # m
DEFAULT_THICKNESS_RANGE = (0.0005, 0.005)  # m
# assumed: the largest principal stretch a design may reach. Ecoflex 00-50's
# elongation at break is 980 % (Smooth-On's datasheet), a stretch of 10.8,
# but a sheet cycled thousands of times survives far less; 3 (200 % strain),
# under a third of the break, is the working limit assumed here for every law
# unless --max-stretch says otherwise (Gent's own locking stretch, where
# lower, wins)
DEFAULT_MAX_STRETCH = 3.0
RADII = 46  # candidate radii, log-spaced over the default range (a decade)
THICKNESSES = 37  # candidate thicknesses, log-spaced over the default range (a decade)
# a wider range keeps the default's density: a coarser grid picks a worse
# "best" or none (a range of 0.1-10000 mm found 16.68 mm where 10.85 mm is)
RADII_PER_DECADE = RADII - 1
THICKNESSES_PER_DECADE = THICKNESSES - 1
MAX_DECADES = 4.0  # a range wider than this is refused: the search would not be bounded
GRID_H = 48  # non-dimensional grid: heights H = h0/r0, at least this many
GRID_F = 40  # and loads f, log-spaced, at least this many
H_STEP = 0.065  # the default range's height step (H from 0 to 3 in 47 steps), kept
LOGF_STEP = 0.12  # the default range's load step in log f (100-fold in 39 steps), kept
PROFILE_POINTS = 161  # for a state's largest stretch
REASONS = ("feasible", "p_min above budget", "pressure budget", "stretch limit",
           "no equilibrium")
COLUMNS = ("radius_mm", "thickness_mm", "pressure_kpa", "p_min_kpa", "max_stretch", "reason")


@dataclass
class DesignResult:
    """best: the chosen design (dict with the JSON keys) or None.

    Feasible: a DataFrame of the confirmed feasible candidates (COLUMNS[:5]); table: every
    candidate with its grid estimate and reason; evaluated: how many.
    """

    best: dict | None
    feasible: pd.DataFrame
    table: pd.DataFrame
    evaluated: int
    nearest_miss: dict | None = None
    inputs: dict = field(default_factory=dict)


def largest_stretch(eq, n=PROFILE_POINTS):
    """Return the largest principal stretch anywhere in the sheet at this state."""
    return eq.largest_stretch(n)


class DesignGrid:
    """The design variables on a grid, for one material's dimensionless parameters.

    P_path(H, f) and Lambda(H, f) on a grid, for one material's dimensionless parameters (made
    on a reference sheet, used for all).
    """

    def __init__(self, material, h_range, f_range, n_h=None, n_f=None,
                 progress: bool | None = False) -> None:
        self.ref = Membrane(0.015, 0.002, material)
        top = h_range[1] * 1.02
        lo_f, hi_f = math.log(f_range[0] / 1.05), math.log(f_range[1] * 1.05)
        n_h = max(GRID_H, math.ceil(top / H_STEP) + 1) if n_h is None else n_h
        n_f = max(GRID_F, math.ceil((hi_f - lo_f) / LOGF_STEP) + 1) if n_f is None else n_f
        self.H = np.linspace(0.0, top, n_h)
        self.logf = np.linspace(lo_f, hi_f, n_f)
        P = np.full((n_f, n_h), np.nan)
        L = np.full((n_f, n_h), np.nan)
        r0, ps, fs = self.ref.radius, self.ref.pressure_scale, self.ref.force_scale
        from ..progress import bar
        with bar(n_f, "load", progress, desc="design grid") as loads:
            for i, lf in enumerate(self.logf):
                self._row(i, lf, fs, r0, ps, P, L)
                loads.update()
        self.P_end = P.copy()  # the pressure at H itself
        # the path's running maxima: what reaching H asks on the way
        self.P = np.fmax.accumulate(P, axis=1)
        self.L = np.fmax.accumulate(L, axis=1)
        self.P[np.isnan(P)] = np.nan
        self.L[np.isnan(L)] = np.nan

    def _row(self, i, lf, fs, r0, ps, P, L) -> None:
        """One load's row of the grid, up the heights until out of reach."""
        force = math.exp(lf) * fs
        eq = None
        for j, H in enumerate(self.H):
            if H == 0.0:
                P[i, j], L[i, j] = self.ref.p_min(force) / ps, 1.0
                continue
            try:  # each height from the one below it (continuation)
                eq = self.ref.pressure_for(H * r0, force, guess=eq, warn=False)
                P[i, j], L[i, j] = eq.pressure / ps, largest_stretch(eq)
            except MembraneError:
                break  # out of reach from here up: NaN on

    def __call__(self, H, f: float, grids=None):
        """(P_path, Lambda) at arrays of (H, f), bilinear in (H, log f).

        NaN outside or beyond reach (a NaN corner makes its cell's values NaN). grids: other
        arrays of the same grid. scipy's RegularGridInterpolator (linear, NaN outside) by the
        same operations in the same order, to the bit (tests/test_design.py), without importing
        scipy.interpolate (0.23-0.40 s of a design's CPU).
        """
        x0, x1 = np.log(np.asarray(f, dtype=float)), np.asarray(H, dtype=float)
        i0, y0 = _cell(self.logf, x0)
        i1, y1 = _cell(self.H, x1)
        outside = ((x0 < self.logf[0]) | (x0 > self.logf[-1]) | (x1 < self.H[0])
                   | (x1 > self.H[-1]))
        out = []
        for grid in (self.P, self.L) if grids is None else grids:
            value = (grid[i0, i1] * (1 - y0) * (1 - y1) + grid[i0, i1 + 1] * (1 - y0) * y1
                     + grid[i0 + 1, i1] * y0 * (1 - y1) + grid[i0 + 1, i1 + 1] * y0 * y1)
            value[outside | np.isnan(x0) | np.isnan(x1)] = np.nan
            out.append(value)
        return out


def _cell(nodes, x):
    """Each x's cell on the increasing nodes (its lower node's index) and its place in it.

    Outside the nodes, the end cell's (the caller masks those points).
    """
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    return i, (x - nodes[i]) / (nodes[i + 1] - nodes[i])


_GRIDS: dict = {}  # (material, H and f bounds) -> DesignGrid: a budget or limit changes no node
_GRIDS_MAX = 16


def design_grid(material, h_range, f_range, progress: bool | None = False):
    """Return a DesignGrid covering the ranges (made once per material and ranges).

    Return a DesignGrid covering the ranges, made once per material and ranges in a process (a
    few seconds each).
    """
    key = (material.spec(), round(h_range[1], 12), round(f_range[0], 12), round(f_range[1], 12))
    if key not in _GRIDS:
        if len(_GRIDS) >= _GRIDS_MAX:
            _GRIDS.pop(next(iter(_GRIDS)))
        _GRIDS[key] = DesignGrid(material, h_range, f_range, progress=progress)
    return _GRIDS[key]


def _check(name, value, unit):
    if value is None or not (isinstance(value, (int, float)) and math.isfinite(value)
                             and value > 0.0):
        raise InvalidInputError(f"{name} = {value!r} {unit}: must be a finite number > 0")
    return float(value)


def _check_range(name, rng, unit):
    lo, hi = rng
    _check(f"{name} low end", lo, unit)
    _check(f"{name} high end", hi, unit)
    if not lo < hi:
        raise InvalidInputError(f"{name} = ({lo!r}, {hi!r}) {unit}: an empty range (low < high)")
    return float(lo), float(hi)


def material_stretch_limit(material, max_stretch: float):
    """Return the design's stretch limit.

    The given one, or a Gent sheet's locking (equibiaxial) if that is lower.
    """
    limit = max_stretch
    lock = getattr(material, "limit_stretch", None)
    if lock is not None:
        limit = min(limit, lock)
    return limit


def _candidates(name, lo, hi, anchor, per_decade):
    """Candidates over [lo, hi] (m).

    The points of one log lattice (anchor * 10^(k / per_decade), the default range's own
    points) inside it, and its ends, so that any range holds the default range's candidates
    that fall in it; a range over more than MAX_DECADES refused, naming the widest.
    """
    decades = math.log10(hi / lo)
    if decades > MAX_DECADES * (1 + 1e-12):
        raise InvalidInputError(
            f"{name} = ({lo * 1e3:g}, {hi * 1e3:g}) mm spans {decades:.3g} decades: a bounded "
            f"search spans at most {MAX_DECADES:g} (from {lo * 1e3:g} mm: up to "
            f"{lo * 1e3 * 10 ** MAX_DECADES:g} mm)")
    k_lo = math.ceil(per_decade * math.log10(lo / anchor) - 1e-9)
    k_hi = math.floor(per_decade * math.log10(hi / anchor) + 1e-9)
    inside = [anchor * 10.0 ** (k / per_decade) for k in range(k_lo, k_hi + 1)]
    points = sorted({lo, hi, *[min(max(v, lo), hi) for v in inside]})
    merged = [points[0]]  # an end within 1e-9 of a lattice point is that point
    for v in points[1:]:
        if v > merged[-1] * (1 + 1e-9):
            merged.append(v)
    return np.array(merged)


def design(force: float, stroke: float, p_max: float, material=None,
           radius_range=DEFAULT_RADIUS_RANGE,
           thickness_range=DEFAULT_THICKNESS_RANGE, max_stretch=DEFAULT_MAX_STRETCH,
           contact=None, radii=None, thicknesses=None, progress: bool | None = False):
    """Return the smallest membrane that lifts a load by a stroke within a pressure budget.

    Return the smallest-radius membrane (ties: the thinner) that lifts force (N) by at least
    stroke (m) at a pressure <= p_max (Pa) with no stretch above max_stretch, among radii and
    thicknesses log-spaced over the ranges (m); the radius of the best is then refined by
    bisection on direct solves. progress: bars of the grid's loads and the candidates
    confirmed, on stderr (None: if stderr is a terminal).
    """
    force = _check("force", force, "N")
    stroke = _check("stroke", stroke, "m")
    p_max = _check("pressure budget", p_max, "Pa")
    max_stretch = _check("max stretch", max_stretch, "")
    if max_stretch <= 1.0:
        raise InvalidInputError(f"max stretch = {max_stretch!r}: must be > 1")
    r_lo, r_hi = _check_range("radius range", radius_range, "m")
    t_lo, t_hi = _check_range("thickness range", thickness_range, "m")
    material = MooneyRivlin() if material is None else material
    if contact is not None and not isinstance(contact, Frictionless):
        raise InvalidInputError(f"design assumes a frictionless plate, not {contact.describe()}")
    limit = material_stretch_limit(material, max_stretch)
    R = (_candidates("radius range", r_lo, r_hi, DEFAULT_RADIUS_RANGE[0], RADII_PER_DECADE)
         if radii is None else np.geomspace(r_lo, r_hi, radii))
    T = (_candidates("thickness range", t_lo, t_hi, DEFAULT_THICKNESS_RANGE[0],
                     THICKNESSES_PER_DECADE)
         if thicknesses is None else np.geomspace(t_lo, t_hi, thicknesses))
    rr, tt = np.meshgrid(R, T, indexing="ij")
    ref = Membrane(0.015, 0.002, material)
    modulus = ref.tension_scale / (2.0 * ref.thickness)  # M: tension scale = 2 h M
    H = stroke / rr
    f = force / (2.0 * tt * modulus * rr)
    # the grid spans the candidates that p_min leaves possible (the others
    # are refused on p_min alone, whatever the grid says)
    possible = force / (np.pi * rr ** 2) <= p_max
    span = possible if possible.any() else np.ones_like(possible)
    grid = design_grid(material, (H[span].min(), H[span].max()), (f[span].min(), f[span].max()),
                       progress)
    P, L = grid(H.ravel(), f.ravel())
    # where the path's pressure rises all the way (no hump below the stroke on
    # the grid), one direct solve at the stroke confirms its pressure
    rising = np.zeros(P.shape, dtype=bool)
    rows = grid.P_end >= grid.P * (1.0 - 1e-12)
    for k, (Hk, fk) in enumerate(zip(H.ravel(), f.ravel())):
        i = np.searchsorted(grid.logf, math.log(fk))
        j = np.searchsorted(grid.H, Hk)
        rising[k] = bool(rows[max(i - 1, 0):i + 1, :j + 1].all())
    p_need = P.reshape(rr.shape) * 2.0 * tt * modulus / rr
    stretch = L.reshape(rr.shape)
    p_min = force / (np.pi * rr ** 2)
    table = _classify(rr, tt, p_need, p_min, stretch, p_max, limit)
    table["rising"] = rising
    result = _choose(table, force, stroke, p_max, limit, material, progress)
    del table["rising"]  # the grid's hint, not a result
    result.evaluated = int(table.shape[0])
    result.inputs = {"force_n": force, "stroke_mm": stroke * 1e3, "p_max_kpa": p_max * 1e-3,
                     "max_stretch": limit, "material": material.spec()}
    return result


def _classify(rr, tt, p_need, p_min, stretch, p_max, limit):
    reason = np.full(rr.shape, "feasible", dtype=object)
    reason[np.isnan(p_need) | np.isnan(stretch)] = "no equilibrium"
    ok = reason == "feasible"
    reason[ok & (stretch > limit)] = "stretch limit"
    reason[ok & (p_need > p_max)] = "pressure budget"
    reason[p_min > p_max] = "p_min above budget"
    return pd.DataFrame({"radius_mm": rr.ravel() * 1e3, "thickness_mm": tt.ravel() * 1e3,
                         "pressure_kpa": p_need.ravel() * 1e-3, "p_min_kpa": p_min.ravel() * 1e-3,
                         "max_stretch": stretch.ravel(), "reason": reason.ravel()})


def confirm(radius: float, thickness: float, material, force: float, stroke: float, p_max: float,
            limit, rising: bool = False):
    """Return a direct solve of one design: (pressure Pa on the path, largest stretch, p_min, reason).

    The path's pressure: the largest of five states up to the stroke (where p(h0) turns, the
    hump), or with rising (the grid shows p(h0) rising all the way there) the state at the
    stroke.
    """
    m = Membrane(radius, thickness, material)
    p_min = m.p_min(force)
    if p_min > p_max:
        return math.nan, math.nan, p_min, "p_min above budget"
    try:
        heights = [stroke] if rising else np.linspace(0.0, stroke, 6)[1:]
        states = [m.pressure_for(h, force, warn=False) for h in heights]
    except MembraneError:
        return math.nan, math.nan, p_min, "no equilibrium"
    p_path = max(eq.pressure for eq in states)
    stretch = largest_stretch(states[-1])
    if p_path > p_max:
        return p_path, stretch, p_min, "pressure budget"
    if stretch > limit:
        return p_path, stretch, p_min, "stretch limit"
    return p_path, stretch, p_min, "feasible"


def _record(radius, thickness, p, p_min, stretch):
    return {"radius_mm": radius * 1e3, "thickness_mm": thickness * 1e3, "pressure_kpa": p * 1e-3,
            "p_min_kpa": p_min * 1e-3, "max_stretch": stretch}


def _choose(table, force, stroke, p_max, limit, material, progress: bool | None = False):
    from ..progress import bar
    feasible_rows: list = []
    candidates = table[table.reason == "feasible"]
    with bar(len(candidates), "design", progress, desc="confirming") as confirmed:
        for row in candidates.itertuples():
            _confirm_row(row, table, force, stroke, p_max, limit, material, feasible_rows)
            confirmed.update()
    feasible = pd.DataFrame(feasible_rows, columns=list(COLUMNS[:5]))
    if feasible.empty:
        return DesignResult(None, feasible, table, 0, nearest_miss=_nearest_miss(table, p_max,
                                                                              limit))
    best = _refine(feasible, table, force, stroke, p_max, limit, material)
    return DesignResult(best, feasible, table, 0)


def _confirm_row(row, table, force, stroke, p_max, limit, material, feasible_rows) -> None:
    """Return a grid candidate confirmed by a direct solve.

    Into feasible_rows, or its row of the table corrected (the grid was optimistic there).
    """
    p, s, pm, why = confirm(row.radius_mm * 1e-3, row.thickness_mm * 1e-3, material, force,
                            stroke, p_max, limit, rising=row.rising)
    if why == "feasible":
        feasible_rows.append(_record(row.radius_mm * 1e-3, row.thickness_mm * 1e-3, p, pm, s))
    else:
        table.loc[row.Index, ["pressure_kpa", "max_stretch", "reason"]] = [p * 1e-3, s, why]


def _refine(feasible, table, force, stroke, p_max, limit, material):
    """Return the best grid design's radius, refined by bisection on direct solves.

    Return the best grid design's radius, refined by bisection on direct solves between the
    next smaller grid radius (infeasible at that thickness) and it, for every thickness whose
    smallest feasible grid radius is within one grid step of the overall smallest; the smallest
    refined radius wins, ties to the thinner sheet.
    """
    radii = np.sort(table.radius_mm.unique()) * 1e-3
    by_t = feasible.groupby("thickness_mm").radius_mm.min() * 1e-3
    r_best = by_t.min()
    k_best = int(np.searchsorted(radii, r_best - 1e-12))
    candidates = by_t[by_t <= radii[min(k_best + 1, len(radii) - 1)] * (1 + 1e-9)]
    best = None
    for t_mm, r in sorted(candidates.items()):
        t = t_mm * 1e-3
        k = int(np.searchsorted(radii, r - 1e-12))
        lo = radii[k - 1] if k > 0 else None
        hi = r
        if lo is not None:
            for _ in range(12):  # 1/4096 of a grid step
                mid = math.sqrt(lo * hi)
                if confirm(mid, t, material, force, stroke, p_max, limit)[3] == "feasible":
                    hi = mid
                else:
                    lo = mid
        p, s, pm, why = confirm(hi, t, material, force, stroke, p_max, limit)
        rec = _record(hi, t, p, pm, s)
        if best is None or rec["radius_mm"] < best["radius_mm"] * (1 - 1e-9):
            best = rec
    return best


def _nearest_miss(table, p_max, limit):
    """Return the infeasible candidate closest to feasible.

    The least excess of pressure over the budget or of stretch over the limit (relative).
    """
    t = table[table.reason.isin(["pressure budget", "stretch limit", "p_min above budget"])]
    if t.empty:
        return None
    need = np.where(t.reason == "p_min above budget", t.p_min_kpa, t.pressure_kpa)
    excess_p = need / (p_max * 1e-3) - 1.0
    excess_s = np.where(t.reason == "stretch limit", t.max_stretch / limit - 1.0, 0.0)
    score = np.maximum(np.nan_to_num(excess_p, nan=np.inf), excess_s)
    row = t.iloc[int(np.argmin(score))]

    def known(value):  # not evaluated (refused on p_min alone): null, not NaN, in JSON
        value = float(value)
        return value if math.isfinite(value) else None
    return {"radius_mm": float(row.radius_mm), "thickness_mm": float(row.thickness_mm),
            "reason": row.reason, "pressure_kpa": known(row.pressure_kpa),
            "p_min_kpa": float(row.p_min_kpa), "max_stretch": known(row.max_stretch)}


__all__ = ["design", "DesignResult", "DesignGrid", "largest_stretch", "DEFAULT_MAX_STRETCH"]
