"""The membrane model's Python API (SI units in and out).

Thin wrappers: validate, scale to the non-dimensional problem, call one
compiled kernel from :mod:`membrane.kernels.shooting`, turn its status code
into an exception or its result into an :class:`Equilibrium`.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from .kernels import cold_start as surface_kernels
from .kernels import integrator
from .kernels import shooting
from .kernels import status
from . import cold_start
from .kernels.contact import (X_POLE, FrictionlessParameters, disc_profile, edge_state,
                              flat_contact)
from .kernels.equations import N_STATE, Y_DISP, Y_E1, Y_HEIGHT, Y_THETA
from .kernels.materials import MooneyRivlinParameters, tension
from ._results import buffers, read_shot, stats_counts
from .kernels.layout import N_STATS
from ._windows import multi_root_windows
from .contact import ContactLaw, Frictionless
from .errors import InvalidInputError, NoEquilibriumError, SolverError, UnreachableError
from .limits import LENGTH_RANGE, MODULUS_RANGE, P_MAX, PROFILE_POINTS_MAX, \
    check_nondimensional, in_range
from .materials import Material, MooneyRivlin
from .validity import warnings_for

DEFAULT_RADIUS = 0.015  # m, the paper's membrane
DEFAULT_THICKNESS = 0.002  # m
DEFAULT_RTOL = 1e-9  # RK45 relative tolerance: h0 to ~1e-9 relative (tests/test_accuracy.py)
RTOL_RANGE = (1e-14, 1e-3)
GRAVITY = 9.81  # m/s^2, as in the paper (F = m g)
# a bonded disc's height within this many rtol of its free height is taken
# as the free state (load 0): the search on the load cannot close there
BONDED_FREE_MATCH = 1e3
NEGLIGIBLE_LOAD = 1e-150  # f = F / (2 h C1 r0) below which a load changes no digit


def kernel_parameters(mat, contact):
    """The kernels' form of a material's and a contact law's parameters. The
    default pairing, Mooney-Rivlin on a frictionless plate (the paper's, and
    every default), keeps its named tuples, whose types select kernels
    compiled for it alone; any other passes plain arrays, which share one
    compile choosing the law at run time: a compile of its own for every
    pairing would multiply what a user trying laws, and the test suite,
    wait for (docs/accuracy-and-speed.md, "Time to first result")."""
    if isinstance(mat, MooneyRivlinParameters) and isinstance(contact, FrictionlessParameters):
        return mat, contact
    return np.asarray(mat, dtype=float), np.asarray(contact, dtype=float)


def _finite_nonneg(name, value, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} = {value!r}: not a number") from None
    if not math.isfinite(v) or v < 0.0:
        raise InvalidInputError(f"{name} = {v!r} {unit}: must be finite and >= 0")
    return v


class KernelInputs(NamedTuple):
    """What :attr:`Membrane.kernels` returns: the compiled kernels' inputs."""

    mat: np.ndarray
    contact: np.ndarray
    guess: np.ndarray
    key: tuple


@dataclass(frozen=True)
class Equilibrium:
    """One equilibrium of the membrane under a rigid plate (SI units).

    Attributes
    ----------
    pressure, force : float
        Pa, N (force on the plate; 0 without contact).
    height : float
        m, height h0 of the sheet's mid-surface under the plate (or at the
        free apex) above the clamp plane: what the membrane theory solves.
    plate_height : float
        m, the plate's height above the sheet's undeformed top surface, as a
        rail or a position sensor on the plate sees it: h0 - (h - h_c) / 2,
        with h_c = h / (l1 l2) the incompressible thickness where the plate
        rests on the sheet (docs/physics.md, "The plate height").
    stretch0 : float
        l0, the uniform equibiaxial stretch of the contact disc (or the pole);
        with friction the pole's; for a bonded disc l1 at its edge.
    contact_radius, contact_radius_deformed : float
        m, xG (reference) and rhoG = l0 xG (deformed) of the contact disc.
    volume : float
        m^3 enclosed between the membrane and the clamp plane.
    lifted : bool
        The membrane has left the flat state (h0 > 0).
    in_contact : bool
        The plate touches the membrane (force > 0).
    stable : bool
        Stable under pressure control (always True for what solve returns).
    branch : str
        Which equilibrium this is when more than one exists.
    iterations, integrations, rk_steps, rk_rejected : int
        Root-finder evaluations, RK45 integrations, accepted and rejected steps.
    residual : float
        rho(r0)/r0 - 1 at the returned shot (the shooting condition); for
        an answer moved to its root from one shot (the cold-start surface,
        membrane/kernels/cold_start.py), the bound on it there, with the
        shot's sign.
    warnings : list of str
        Why not to trust this state on this sheet, if anything: empty unless
        it lies where the solid FE map finds membrane theory unreliable
        (:mod:`membrane.validity`).
    """

    pressure: float
    force: float
    height: float
    stretch0: float
    contact_radius: float
    contact_radius_deformed: float
    volume: float
    lifted: bool
    in_contact: bool
    plate_height: float = 0.0
    stable: bool = True
    branch: str = "unique"
    iterations: int = 0
    integrations: int = 0
    rk_steps: int = 0
    rk_rejected: int = 0
    residual: float = 0.0
    membrane: Membrane = field(default=None, repr=False, compare=False)
    _shot: tuple = field(default=None, repr=False, compare=False)

    @property
    def shot(self) -> tuple | None:
        """The non-dimensional shot behind this state, ``(P, delta, rho_g, 1 - rho_G)``.

        For warm starts and the cold-start surface; ``None`` for a flat state, which
        no shot produced.
        """
        return self._shot

    @property
    def warnings(self) -> list[str]:
        """Why not to trust this state on this sheet, one sentence each:
        empty unless it lies where the solid FE map finds membrane theory
        unreliable (:mod:`membrane.validity`)."""
        return list(warnings_for(self))

    def __repr__(self) -> str:
        state = ", ".join(w for w, on in (("lifted", self.lifted), ("in contact", self.in_contact))
                          if on) or "flat, no contact"
        return (f"Equilibrium(p={self.pressure:.6g} Pa, F={self.force:.6g} N, "
                f"h0={self.height * 1e3:.6g} mm, l0={self.stretch0:.6g}, "
                f"contact radius={self.contact_radius * 1e3:.4g} mm, "
                f"V={self.volume * 1e9:.5g} mm^3, {state}, {_first_clause(self.branch)})")

    def to_dict(self) -> dict:
        """The public fields and the warnings, as plain Python values (what
        ``json.dumps`` takes; SI units, the fields' names).

        Examples
        --------
        >>> from membrane import Membrane
        >>> d = Membrane().solve(5e3, 0.981).to_dict()
        >>> round(d["height"] * 1e3, 3), d["lifted"], d["branch"]
        (5.012, True, 'unique')
        """
        out = {}
        for f in fields(self):
            if f.name.startswith("_") or f.name == "membrane":
                continue
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)):
                value = bool(value)
            elif isinstance(value, (int, np.integer)):
                value = int(value)
            elif isinstance(value, (float, np.floating)):
                value = float(value)
            out[f.name] = value
        out["warnings"] = self.warnings
        return out

    def profile(self, n: int = 201) -> pd.DataFrame:
        """The deformed shape, from the pole to the clamp.

        Parameters
        ----------
        n : int
            About how many rows, shared between the contact disc and the free
            region in proportion to their reference widths (4 to the limit).

        Returns
        -------
        pandas.DataFrame
            Columns x (reference radius, m), rho, eta (deformed radius and
            height, m), l1, l2 (meridian and hoop stretch), T1, T2 (tensions,
            N/m), theta (angle of the meridian below the horizontal, rad).

        Examples
        --------
        >>> from membrane import Membrane
        >>> shape = Membrane().solve(5e3, 0.981).profile(101)
        >>> round(float(shape.rho.iloc[-1]), 6), round(float(shape.eta.iloc[-1]), 12)  # clamp
        (0.015, 0.0)
        """
        return self.membrane._profile(self, _profile_points("profile", n))

    def plot(self, ax=None, n: int = 201):
        """Draw this state to scale: the sheet in section, the plate and the
        clamp, the plate's height marked (:func:`membrane.plotting.plot_profile`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw (default: a new figure's).
        n : int
            The profile's points (as :meth:`profile`).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from .plotting import plot_profile
        return plot_profile(self, ax=ax, n=n)

    def largest_stretch(self, n: int = 201) -> float:
        """The largest principal stretch anywhere in the sheet (meridian or
        hoop, contact disc or free ring): what a silicone's working limit is
        checked against.

        Parameters
        ----------
        n : int
            The profile's points it is taken over (as :meth:`profile`).

        Returns
        -------
        float
            The stretch; 1.0 when flat.

        Examples
        --------
        >>> from membrane import Membrane
        >>> round(Membrane().solve(8e3, 0.5).largest_stretch(), 3)
        1.407
        """
        if not self.lifted:
            return 1.0
        _, e1, e2, _, _ = self.membrane._shape(self, _profile_points("largest_stretch", n))
        return float(max((1.0 + e1).max(), (1.0 + e2).max(), self.stretch0))


def _profile_points(what, n):
    """n, the points of a profile, checked."""
    n = int(n)
    if not 4 <= n <= PROFILE_POINTS_MAX:
        raise InvalidInputError(f"{what} n = {n}: need at least 4 points and at most "
                                f"{PROFILE_POINTS_MAX} (each is a step of the integrator)")
    return n


def _first_clause(text, most=56):
    """A branch's description up to its first ':' or ';', at most most characters."""
    short = text.split(";")[0].split(":")[0].strip()
    return short if len(short) <= most else short[:most - 3].rsplit(" ", 1)[0] + " ..."


_EQ_DEFAULTS = {f.name: f.default for f in fields(Equilibrium)
                if f.default is not MISSING}
EQ_NAMES = frozenset(f.name for f in fields(Equilibrium))


def _new_equilibrium(**values):
    """Equilibrium(**values) for the hot path: a frozen dataclass's __init__
    sets each field through object.__setattr__, a measurable share of a
    one-shot solve (docs/accuracy-and-speed.md); this fills the instance's
    dict at once (the same object: tests compare; its one caller passes only
    field names, which tests/test_cold_start.py checks against EQ_NAMES)."""
    eq = object.__new__(Equilibrium)
    eq.__dict__.update(_EQ_DEFAULTS)
    eq.__dict__.update(values)
    return eq


class Membrane:
    """A clamped circular membrane inflated under a rigid, flat plate.

    Parameters
    ----------
    radius : float
        Clamp radius r0 in m (default 15 mm).
    thickness : float
        Undeformed thickness h in m (default 2 mm).
    material : membrane.materials.Material
        Default: the paper's Ecoflex 00-50, MooneyRivlin(C1 = 8045 Pa, C2 = 5015 Pa).
    contact : membrane.contact.ContactLaw
        How the sheet meets the plate (default: Frictionless()).
    rtol : float
        RK45 relative tolerance (default 1e-9, which gives h0 to about 1e-9
        relative; see the accuracy tests and ``cli.py bench``).
    """

    def __init__(self, radius: float = DEFAULT_RADIUS, thickness: float = DEFAULT_THICKNESS,
                 material: Material | None = None, rtol: float = DEFAULT_RTOL,
                 contact: ContactLaw | None = None):
        self.radius = _finite_nonneg("radius", radius, "m")
        self.thickness = _finite_nonneg("thickness", thickness, "m")
        if self.radius == 0.0 or self.thickness == 0.0:
            raise InvalidInputError(
                f"radius = {self.radius!r} m, thickness = {self.thickness!r} m: both must be > 0")
        in_range("radius", self.radius, LENGTH_RANGE, "m")
        in_range("thickness", self.thickness, LENGTH_RANGE, "m")
        self.material = MooneyRivlin() if material is None else material
        if not isinstance(self.material, Material):
            raise InvalidInputError(f"material = {material!r}: must be a membrane.materials "
                                    "law (e.g. MooneyRivlin(c1, c2))")
        in_range(f"{self.material.describe()}: modulus", self.material.modulus, MODULUS_RANGE,
                 "Pa")
        self.contact = Frictionless() if contact is None else contact
        if not isinstance(self.contact, ContactLaw):
            raise InvalidInputError(f"contact = {contact!r}: must be a membrane.contact law "
                                    "(e.g. Frictionless())")
        rtol = float(rtol)
        if not (RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]):
            raise InvalidInputError(
                f"rtol = {rtol!r}: must lie in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g}]")
        self.rtol = rtol
        self.contact.check(self.radius)
        self._mat, self._contact = kernel_parameters(self.material.parameters(),
                                                     self.contact.parameters(self.radius))
        integrator.ensure(self._mat)  # the law's integrator, by symbol, before any kernel runs
        self._key = cold_start.key_of(self._mat, self._contact)  # the cold-start surface's
        self._guess = np.ascontiguousarray(self.material.guess_coefficients(), dtype=float)
        turns = self.material.may_have_limit_point
        self._guess_shift = None  # (log P, shift of log(l0 - 1)) nodes, or None
        if turns is None:  # the law cannot say from its parameters alone: scan, once
            key = (tuple(self._mat), tuple(self._contact))
            if key not in _TURNS:
                _TURNS[key] = _free_path_facts(self._mat, self._contact, self._guess)
            turns, self._guess_shift = _TURNS[key]
        self._scan = bool(turns)
        self._heavy = None  # heavy_load(), found on first use
        self._windows = None  # multi_root_windows(), found on the first heavy solve
        self._limit = self.material.limit_stretch  # None, or Gent's locking stretch
        # scales of the non-dimensional problem
        self.tension_scale = 2.0 * self.thickness * self.material.modulus  # N/m
        self.pressure_scale = self.tension_scale / self.radius  # Pa
        self.force_scale = self.tension_scale * self.radius  # N

    @property
    def kernels(self) -> KernelInputs:
        """The arrays the compiled kernels take for this membrane.

        For code that calls :mod:`membrane.kernels` directly (tables, the cold-start
        surface, the verification scripts, benchmarks): the law's parameters ``mat``,
        the contact law's ``contact``, the law's stretch-guess coefficients ``guess``
        and the cold-start surface's ``key``. The arrays are the membrane's own: read
        them, never write to them.
        """
        return KernelInputs(self._mat, self._contact, self._guess, self._key)

    def __repr__(self):
        return (f"Membrane(radius={self.radius!r}, thickness={self.thickness!r}, "
                f"material={self.material!r}, rtol={self.rtol!r}, contact={self.contact!r})")

    def sweep(self, pressure=None, force=None, height=None) -> pd.DataFrame:
        """Many states at once: two of pressure (Pa), force (N) and height
        (m), scalars or arrays that broadcast, solved for the third.

        Parameters
        ----------
        pressure, force, height : float or array_like, two of them
            (pressure, force): the height, as :meth:`solve`; (height, force):
            the pressure, as :meth:`pressure_for` (each state started from
            the one before); (height, pressure): the force, as
            :meth:`force_for`.

        Returns
        -------
        pandas.DataFrame
            One row per state, in C order of the broadcast shape: pressure_pa,
            force_n, height_m, plate_height_m, stretch0, contact_radius_m
            (reference), volume_m3 and status (ok, not_lifted, unreachable,
            failed). A state without an equilibrium is a row with its status
            and NaN values.

        Raises
        ------
        InvalidInputError
            Not two of the three, shapes that do not broadcast, or a value
            that is not a finite number >= 0 (named with its index).

        Examples
        --------
        >>> from membrane import Membrane
        >>> frame = Membrane().sweep(pressure=[4e3, 8e3], force=[[0.5], [1.0], [2.0]])
        >>> frame.shape
        (6, 8)
        >>> [round(h * 1e3, 2) for h in frame.height_m[:2]]
        [5.43, 10.28]
        """
        from .sweep import sweep
        return sweep(self, pressure=pressure, force=force, height=height)

    def with_contact(self, contact: ContactLaw) -> Membrane:
        """The same sheet (radius, thickness, material, rtol) with another contact law.

        Parameters
        ----------
        contact : ContactLaw
            ``Frictionless()``, ``SlidingFriction(mu, sliding)`` or
            ``BondedDisc(radius)``.

        Returns
        -------
        Membrane

        Examples
        --------
        >>> from membrane import SlidingFriction
        >>> Membrane().with_contact(SlidingFriction(0.3)).contact.describe()
        'sliding friction mu=0.3 outward'
        """
        return Membrane(self.radius, self.thickness, self.material, rtol=self.rtol,
                        contact=contact)

    # ------------------------------------------------------------ helpers
    def p_min(self, force: float) -> float:
        """The pressure below which a load is not lifted.

        Parameters
        ----------
        force : float
            N, the load.

        Returns
        -------
        float
            F / (pi r0^2) in Pa. (A bonded disc lifts only from
            :meth:`lift_pressure`, above it.)

        Examples
        --------
        >>> from membrane import Membrane
        >>> round(Membrane().p_min(0.981))
        1388
        """
        force = _finite_nonneg("force", force, "N")
        return force / (math.pi * self.radius ** 2)

    def lift_pressure(self, force: float) -> float:
        """Pressure (Pa) from which the load is lifted above the clamp plane:
        p_min for a loose plate; for a bonded disc the pressure at which the
        free disc's height is 0 (below it the disc would hang below the
        clamp plane: at p_min the whole annulus still rises outward from
        the disc, since 2 pi rho T1 sin(theta) = p pi rho^2 - F < 0 there).

        Parameters
        ----------
        force : float
            N, the load, >= 0.

        Returns
        -------
        float
            Pa.
        """
        F = _finite_nonneg("force", force, "N")
        if F == 0.0:
            return 0.0
        return self.contact.lift_pressure(self, F)

    def bonded_lift_pressure(self, force: float) -> float:
        """Pa, a bonded disc's lift-off pressure (its law's
        :meth:`~membrane.contact.BondedDisc.lift_pressure`): the pressure at
        which the free disc's height is 0, by bisection.

        Parameters
        ----------
        force : float
            N, > 0.
        """
        F = force
        p_min = self.p_min(F)
        f = F / self.force_scale
        stats, res = buffers()

        def height(z):  # the free disc's height at P = P_min (1 + e^z)
            P = f / math.pi * (1.0 + math.exp(z))
            q = 1.0 / (1.0 + math.exp(z))
            rho_g = math.sqrt(q)
            code = shooting.solve_load(P, rho_g, (1.0 - q) / (1.0 + rho_g), self._mat, self._contact,
                                self.rtol, 0.1, False, stats, res, shooting.PROBLEM_MEMBRANE)
            if code != status.OK:
                self._raise(code, res, f"the lift-off pressure of force {F!r} N")
            return res[shooting.R_HEIGHT]
        lo, hi = -30.0, 0.0
        while height(hi) <= 0.0:
            lo, hi = hi, hi + 2.0
            if hi > 30.0:
                raise SolverError(f"force {F!r} N: no lift-off below {p_min * math.exp(30):g} Pa")
        for _ in range(200):  # bisection in z to the solver's tolerance
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if height(mid) <= 0.0 else (lo, mid)
            if hi - lo <= self.rtol:
                break
        return p_min * (1.0 + math.exp(hi))

    def _flat(self, pressure, force, in_contact):
        r0 = self.radius
        x_g, rho_g = flat_contact(self._contact, force / self.force_scale if in_contact else 0.0)
        in_contact, branch = self.contact.flat_branch(in_contact)
        return Equilibrium(
            pressure=pressure, force=force, height=0.0, stretch0=1.0,
            contact_radius=x_g * r0, contact_radius_deformed=rho_g * r0,
            volume=0.0, lifted=False, in_contact=in_contact, branch=branch,
            membrane=self)

    def _equilibrium(self, res, stats, pressure=None, force=None, branch="unique",
                     in_contact=None, unreachable=False, shot=None):
        r0 = self.radius
        shot = read_shot(res) if shot is None else shot
        iterations, integrations, rk_steps, rk_rejected = stats_counts(stats)
        if pressure is None:
            pressure = shot.pressure * self.pressure_scale
        if force is None:
            force = math.pi * shot.pressure * shot.rho_g * shot.rho_g * self.force_scale
        if in_contact is None:
            in_contact = force > 0.0
        in_contact, rho_g = self.contact.contact_edge(shot, in_contact)
        height = shot.height * r0
        if self._limit is not None and self._past_locking(1.0 + shot.delta):
            cls = UnreachableError if unreachable else NoEquilibriumError
            where = "contact disc" if in_contact else "pole"
            raise cls(f"pressure {pressure!r} Pa, force {force!r} N: the {self.material.describe()} "
                      f"sheet would be stretched to {1.0 + shot.delta:.6g} at its {where}, past "
                      f"its locking (I1 - 3 >= jm from stretch {self._limit:.6g}): no state of "
                      "this material")
        if not (math.isfinite(height) and math.isfinite(pressure) and math.isfinite(force)
                and math.isfinite(shot.volume)):
            for name, value in (("height", height), ("pressure", pressure), ("force", force),
                                ("volume", shot.volume)):
                if not math.isfinite(value):
                    raise SolverError(f"non-finite {name} at pressure {pressure!r} Pa, "
                                      f"force {force!r} N")
        return _new_equilibrium(
            pressure=float(pressure), force=float(force), height=float(height),
            plate_height=float(height - self._thinning(shot)),
            stretch0=1.0 + shot.delta,
            contact_radius=shot.x_g * r0 if in_contact else 0.0,
            contact_radius_deformed=rho_g * r0 if in_contact else 0.0,
            volume=shot.volume * r0 ** 3, lifted=height > 0.0,
            in_contact=bool(in_contact), stable=True, branch=branch, membrane=self,
            _shot=(shot.pressure, shot.delta, shot.rho_g, shot.omr),
            iterations=iterations, integrations=integrations, rk_steps=rk_steps,
            rk_rejected=rk_rejected, residual=shot.residual)

    def _thinning(self, shot):
        """(h - h_c) / 2, m: how far the sheet's top surface under the plate
        lies below where the mid-surface's height puts it, with h_c = h / (l1
        l2) the incompressible thickness where the plate rests. The flat
        plate touches the sheet's thickest point: a frictionless disc is
        uniform (l1 = l2 = l0); a sliding one varies monotonically from the
        pole to its edge: thickest at the pole sliding outward, and sliding
        inward the thicker of the pole and the edge; a bonded disc's sheet
        is unstrained (no offset); a free apex, the pole."""
        return self._thinning_at(shot.pressure, shot.delta, shot.rho_g, shot.omr)

    def _thinning_at(self, pressure_nd, delta, rho_g, omr):
        """_thinning from a shot's non-dimensional pressure, delta = l0 - 1,
        deformed contact radius / r0 and 1 - rho_g: the contact law's."""
        return self.contact.thinning(self, pressure_nd, delta, rho_g, omr)

    def plate_offsets(self, pressure_nd, delta, rho_g):
        """Mid-surface height minus plate height at a table's nodes.

        Parameters
        ----------
        pressure_nd, delta, rho_g : array_like
            The nodes' non-dimensional pressure, l0 - 1 and rhoG / r0; delta
            is NaN at a node without an equilibrium.

        Returns
        -------
        ndarray
            m, flat; NaN where delta is NaN.
        """
        pressure_nd, delta, rho_g = (np.asarray(a, dtype=float).ravel()
                                     for a in (pressure_nd, delta, rho_g))
        return self.contact.plate_offsets(self, pressure_nd, delta, rho_g)

    def _past_locking(self, l0):
        """True if the stretch the locking is checked at lies past Gent's
        locking: the contact disc's or pole's equibiaxial l0, or for a bonded
        disc l1 at its edge with l2 = 1 (its I1 - 3 against the equibiaxial
        limit's)."""
        return self.contact.past_locking(l0, self._limit)

    def _raise(self, code, res, what, stable_branch=False):
        shot = read_shot(res)
        if code == status.NO_EQUILIBRIUM:
            if self._scan and shot.peak_pressure > 0.0:
                peak = shot.peak_pressure * self.pressure_scale
                raise NoEquilibriumError(
                    f"no equilibrium at {what}: the {self.material.describe()} membrane's "
                    f"pressure-stretch path peaks at about {peak:.6g} Pa (a limit point) "
                    f"for contact stretches up to {shooting.L0_MAX:g}")
            raise NoEquilibriumError(
                f"no equilibrium at {what} for contact stretches up to {shooting.L0_MAX:g}")
        reason = self.contact.unresolved_reason(what) if code == status.UNRESOLVED else None
        if reason is not None:
            raise NoEquilibriumError(reason)
        if code == status.UNRESOLVED:
            raise SolverError(f"{what}: the solution is too close to the flat state to "
                              "resolve in double precision")
        jump = ""
        if self._scan and stable_branch and code == status.NOT_CONVERGED:
            jump = ("; this material's pressure-stretch path has a limit point, and the search "
                    "closed on a jump of the stable branch across the target (snap-through)")
        raise SolverError(f"{what}: the shooting did not converge ({status.NAMES.get(code, code)}, "
                          f"residual {shot.residual!r}){jump}")

    @property
    def has_limit_point(self) -> bool:
        """True if this material's free-inflation path P(l0) turns (found by
        sampling it once per law and parameters): load control then follows
        the path and returns the stable, smallest-stretch state."""
        return self._scan

    def _make_surface(self):
        return cold_start.build_for(self)

    def prepare_cold_start(self) -> None:
        """Build this material's cold-start surface now rather than after
        cold_start.BUILD_AFTER cold solves (about 1.3 s, once per process
        and material): cold load-control solves then start from it. No-op
        for laws whose free path has a limit point (they scan)."""
        if not self._scan:
            cold_start.prepare(self._key, self._make_surface)

    def _unique_root(self, P, rhoG, omr, guess, warm):
        """Load control where the state has one equilibrium: Newton from the
        material's cold-start surface if it has one, a guess
        moving the surface's start by the change from it; else the
        bracketed search from the fitted guess (or the guess's stretch)."""
        mat, contact, rtol = self._mat, self._contact, self.rtol
        surf = cold_start.surface_for(self._key, self._make_surface, count=warm is None)
        if surf is None:
            # a cold start from the material's fitted guess takes the coarse
            # first bracket step: the fine one suits a neighbouring state's
            # guess, not a fitted one (docs/accuracy-and-speed.md)
            return _attempt(lambda st, r: shooting.solve_load(P, rhoG, omr, mat, contact, rtol,
                                                       self._cold_guess(P, omr), False, st, r,
                                                       shooting.PROBLEM_MEMBRANE),
                            warm)
        near = cold_start.start_near(guess) if warm is not None else (math.nan,) * 3
        # (the kernel makes the fitted guess itself when the law has no shift)
        cold = math.nan if self._guess_shift is None else self._cold_guess(P, omr)
        return _attempt(
            lambda st, r: surface_kernels.solve_load_surface(P, rhoG, omr, mat, contact, rtol, surf,
                                               self._guess, cold, math.nan, math.nan, math.nan,
                                               st, r),
            None if warm is None else
            lambda st, r: surface_kernels.solve_load_surface(P, rhoG, omr, mat, contact, rtol, surf,
                                               self._guess, cold, *near, st, r))

    def _cold_guess(self, P, omr):
        """l0 - 1 to start a cold load-control search from: the material's
        guess, shifted by how far it missed the free path at this pressure
        (laws scanned for a limit point; Mooney-Rivlin's is its own fit)."""
        delta = shooting.stretch_guess(P, omr, self._guess)
        if self._guess_shift is None:
            return delta
        shift = float(np.interp(math.log(P), *self._guess_shift))
        return min(max(delta * math.exp(shift), 1e-14), 5.0)

    # ------------------------------------------------------------ heavy loads
    def heavy_load(self) -> float:
        """The non-dimensional load f = F / (2 h C1 r0) from which the
        pressure along the equilibrium path stops rising monotonically (a
        pressure then holds three equilibria), for this material and contact
        law: found once per law and parameters by scanning the path (about
        0.13 s), then cached. Below 0.9 of it load control takes the fast
        search; from there on the window table (membrane/_windows.py) picks
        the fast search, the march down from the hump's top, or the path
        along the contact radius. Default membrane: the path turns from about
        10.8 N, so loads from 9.7 N on consult the table. (Materials whose
        free inflation already has a limit point keep their own scan along
        the stretch.)"""
        if self._heavy is None and not self.contact.loose:
            # the turning under heavy loads comes from a loose plate's moving
            # contact edge; a fixed edge's loads are not scanned
            self._heavy = math.inf
        if self._heavy is None:  # per instance too: a solve asks every time
            key = (tuple(self._mat), tuple(self._contact))
            if key not in _HEAVY:
                known = cold_start.shipped_heavy_load(self._key)  # the default membrane's
                _HEAVY[key] = _first_turning_load(self._mat, self._contact) if known is None \
                    else known
            self._heavy = _HEAVY[key]
        return self._heavy

    def window_table(self):
        """The heavy-load windows of this membrane's multi-root region.

        Found once per material and contact (by scanning the path past
        :meth:`heavy_load`) and kept; a heavy solve searches only inside them.
        """
        if self._windows is None:
            key = (tuple(self._mat), tuple(self._contact))
            if key not in _WINDOWS:
                _WINDOWS[key] = multi_root_windows(self._mat, self._contact, self.heavy_load(),
                                                   HEAVY_RTOL)
            self._windows = _WINDOWS[key]
        return self._windows

    # ------------------------------------------------------------ load control
    def solve(self, pressure: float, force: float = 0.0,
              guess: Equilibrium | None = None) -> Equilibrium:
        """The equilibrium under a pressure with a load on the plate (load control).

        Parameters
        ----------
        pressure : float
            Pa, the pressure under the sheet.
        force : float
            N, the load on the plate (its weight, for a free plate).
        guess : Equilibrium, optional
            A nearby lifted state to start from (continuation); it may only
            speed the solve up, never change its answer.

        Returns
        -------
        Equilibrium
            Its ``height`` is the plate's h0 (the sheet's mid-surface under
            it). At p <= p_min = F / (pi r0^2) the load rests on a flat sheet
            (``lifted`` False). Where a pressure holds several states (a law
            with a limit point, a heavy load) the stable one of smallest
            stretch, and ``branch`` says which.

        Raises
        ------
        InvalidInputError
            A value that is not a finite number >= 0, or outside the working
            bounds.
        NoEquilibriumError
            No state of this material holds the load (e.g. past Gent's locking).

        Examples
        --------
        >>> from membrane import Membrane
        >>> eq = Membrane().solve(pressure=5e3, force=0.981)
        >>> round(eq.height * 1e3, 5), round(eq.stretch0, 7)
        (5.01195, 1.1341333)
        """
        p = _finite_nonneg("pressure", pressure, "Pa")
        F = _finite_nonneg("force", force, "N")
        area_p = math.pi * self.radius ** 2 * p
        if p == 0.0 or area_p <= F:
            return self._flat(p, F, in_contact=F > 0.0)
        P = p / self.pressure_scale
        f = F / self.force_scale
        if not P <= P_MAX:  # (the check itself only when it may refuse: every solve passes)
            check_nondimensional(self, P=P, what=f"pressure {p!r} Pa, force {F!r} N")
        q = F / area_p  # rhoG^2
        rhoG = math.sqrt(q)
        omr = (area_p - F) / area_p / (1.0 + rhoG)  # 1 - rhoG without cancellation
        mat, contact, rtol = self._mat, self._contact, self.rtol
        heavy = not self._scan and f > 0.0 and f >= (
            self._heavy if self._heavy is not None else self.heavy_load())
        multi = self._scan or heavy  # a pressure may hold several states: say which this is
        windows = self.window_table() if heavy else None
        code = None
        warm = None
        if _is_warm(guess):
            warm = lambda st, r: shooting.solve_load(P, rhoG, omr, mat, contact, rtol,  # noqa: E731
                                              guess.stretch0 - 1.0, True, st, r, shooting.PROBLEM_MEMBRANE)
        if heavy and windows.single_root(P, f):
            # a heavy load, but a pressure outside every window where its path
            # holds more than one equilibrium: the fast search finds the one
            code, stats, res = self._unique_root(P, rhoG, omr, guess, warm)
        elif heavy and windows.hump_top(f) is not None:
            # inside or next to a window: down from the top of the hump to
            # the smallest-stretch root, then one shot at the valley's
            # stretch says whether the pressure holds three states
            # (from the cold-start surface's start where it has one)
            u_top, u_valley = windows.hump_top(f), windows.valley(f)
            surf = cold_start.surface_for(self._key, self._make_surface, count=warm is None)
            code, stats, res = _attempt(
                (lambda st, r: shooting.solve_load_below(P, rhoG, omr, u_top, u_valley, mat, contact,
                                                  rtol, st, r)) if surf is None else
                (lambda st, r: surface_kernels.solve_load_below_surface(P, rhoG, omr, u_top, u_valley, mat,
                                                          contact, rtol, surf, st, r)))
        if heavy:
            if code != status.OK:  # inside a window, at its top, or unsure: follow the path
                p_stop = windows.top(f)
                code, stats, res = _attempt(
                    lambda st, r: shooting.solve_load_by_contact(P, f, mat, contact, rtol, st, r,
                                                          p_stop))
        elif self._scan:
            code, stats, res = _attempt(
                lambda st, r: shooting.solve_load_scan(P, f, mat, contact, rtol, st, r))
        else:
            code, stats, res = self._unique_root(P, rhoG, omr, guess, warm)
        if code != status.OK:
            self._raise(code, res, f"pressure {p!r} Pa, force {F!r} N")
        branch = "unique"
        shot = read_shot(res)
        n_roots = shot.n_roots
        if self._scan and 0.0 < shot.first_max < P:
            branch = (f"on the stiffened branch: above the limit point at about "
                      f"{shot.first_max * self.pressure_scale:.6g} Pa the sheet snaps through "
                      "to this larger-stretch state")
        elif multi and n_roots >= 3:
            branch = (f"stable (smallest stretch) of {n_roots} equilibria at this pressure; "
                      "a larger-stretch stable one exists on the stiffened branch (a "
                      "snap-through: the sheet jumps there past the limit point at about "
                      f"{shot.first_max * self.pressure_scale:.6g} Pa)" if shot.first_max > 0
                      else f"stable (smallest stretch) of {n_roots} equilibria at this "
                      "pressure; a larger-stretch stable one exists (a snap-through)")
        elif multi and n_roots > 1:
            branch = (f"stable (smaller stretch) of {n_roots} equilibria at this "
                      "pressure; the others are unstable under pressure control")
        eq = self._equilibrium(res, stats, pressure=p, force=F, branch=branch, shot=shot)
        if self.contact.rests_on_stop and not eq.lifted:
            return self._flat(p, F, in_contact=True)
        return eq

    # --------------------------------------------------------- inverse modes
    def pressure_for(self, height: float, force: float = 0.0,
                     guess: Equilibrium | None = None) -> Equilibrium:
        """The state in which a load is held with the plate at a given height:
        the controller's question.

        Parameters
        ----------
        height : float
            m, the plate's h0 (the sheet's mid-surface under it).
        force : float
            N, the load on the plate.
        guess : Equilibrium, optional
            A nearby lifted state to start from (continuation).

        Returns
        -------
        Equilibrium
            Its ``pressure`` is the pressure that holds it (Pa).

        Raises
        ------
        InvalidInputError
            A value that is not a finite number >= 0, or outside the working
            bounds.
        UnreachableError
            No pressure holds the plate that high under that load.

        Examples
        --------
        >>> from membrane import Membrane
        >>> round(Membrane().pressure_for(height=0.010, force=1.0).pressure)
        9088
        """
        h = _finite_nonneg("height", height, "m")
        F = _finite_nonneg("force", force, "N")
        if h == 0.0:
            return self._flat(self.lift_pressure(F), F, in_contact=F > 0.0)
        f = F / self.force_scale
        H = h / self.radius
        check_nondimensional(self, f=f, H=H, what=f"height {h!r} m, force {F!r} N")
        if f < NEGLIGIBLE_LOAD:
            # its effect on the pressure is O(f log f) relative: nothing a
            # double holds, while its contact spot would need exp(500)-sized
            # search variables; solved as free inflation, reported with F
            f = 0.0
        mat, contact, rtol = self._mat, self._contact, self.rtol
        warm = None
        if _is_warm(guess):
            delta0 = guess.stretch0 - 1.0
            v0 = shooting.pressure_variable(guess.pressure / self.pressure_scale, f, delta0)
            warm = lambda st, r: shooting.solve_pressure(f, H, mat, contact, rtol, delta0, v0,  # noqa
                                                  True, st, r)
        code, stats, res = _attempt(
            lambda st, r: shooting.solve_pressure(f, H, mat, contact, rtol, shooting.height_stretch_guess(H),
                                           0.0, False, st, r), warm)
        if code == status.NO_EQUILIBRIUM:
            raise UnreachableError(
                f"height {h!r} m under force {F!r} N is out of reach: it needs a contact "
                f"stretch above {shooting.L0_MAX:g}")
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, force {F!r} N")
        return self._equilibrium(res, stats, force=F, unreachable=True)

    def force_for(self, height: float, pressure: float,
                  guess: Equilibrium | None = None) -> Equilibrium:
        """The state of a sheet pressing on a plate held at a given height.

        Parameters
        ----------
        height, pressure : float
            m and Pa: the plate's h0 (the sheet's mid-surface under it) and the
            pressure under the sheet.
        guess : Equilibrium, optional
            A lifted state near the answer, to start from (a continuation's last).

        Returns
        -------
        Equilibrium
            Its ``force`` is the force the sheet exerts on the plate (N). If
            the freely inflated sheet stays at or below the plate there is no
            contact: force 0, ``in_contact`` False, ``height`` the free apex's.

        Raises
        ------
        InvalidInputError
            A value that is not a finite number >= 0, or outside the working
            bounds.

        Examples
        --------
        >>> from membrane import Membrane
        >>> round(Membrane().force_for(height=0.010, pressure=9e3).force, 4)
        0.9621
        """
        h = _finite_nonneg("height", height, "m")
        p = _finite_nonneg("pressure", pressure, "Pa")
        if p == 0.0:
            return self._flat(0.0, 0.0, in_contact=False)
        if h == 0.0:  # the plate at the clamp presses the whole disc flat
            return self._flat(p, math.pi * self.radius ** 2 * p, in_contact=True)
        P = p / self.pressure_scale
        check_nondimensional(self, P=P, H=h / self.radius,
                             what=f"height {h!r} m, pressure {p!r} Pa")
        mat, contact, rtol, scan, H = self._mat, self._contact, self.rtol, self._scan, \
            h / self.radius
        warm = None
        if _is_warm(guess) and guess.in_contact:
            t0 = math.log(max(1.0 - guess.contact_radius_deformed / self.radius, 1e-300))
            delta0 = guess.stretch0 - 1.0
            u0 = math.log(max(delta0, 1e-300))

            def warm(st, r):
                # Newton on (stretch, contact radius) from the neighbour first:
                # a few shots where the nested searches take tens or hundreds
                code = shooting.solve_force_newton(P, H, u0, t0, mat, contact, rtol, st, r)
                if code == status.OK:
                    return code
                return shooting.solve_force(P, H, mat, contact, rtol, scan, t0, delta0, True, st, r)
        own = self.contact.force_for(self, h, p)
        if own is not None:
            return own
        code, stats, res = _attempt(
            lambda st, r: shooting.solve_force(P, H, mat, contact, rtol, scan, 0.0, 0.5, False, st, r),
            warm)
        if code == status.NO_CONTACT:
            return self._equilibrium(res, stats, pressure=p, force=0.0, in_contact=False,
                                     branch="no contact: the plate is above the free membrane")
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, pressure {p!r} Pa", stable_branch=True)
        return self._equilibrium(res, stats, pressure=p)

    def bonded_force_for(self, height: float, pressure: float) -> Equilibrium:
        """force_for with a bonded disc (its law's
        :meth:`~membrane.contact.BondedDisc.force_for`): load control inside
        a search on the load. At the free disc's own height the load is 0;
        above it only a negative load (the disc pulling the sheet up) would
        hold it.

        Parameters
        ----------
        height, pressure : float
            m and Pa, checked by :meth:`force_for`.
        """
        h, p = height, pressure
        P, H = p / self.pressure_scale, h / self.radius
        free = self.solve(p, 0.0)
        if abs(h - free.height) <= BONDED_FREE_MATCH * self.rtol * free.height:
            return free
        if h > free.height:
            raise UnreachableError(
                f"height {h!r} m, pressure {p!r} Pa: above the bonded disc's free height "
                f"{free.height!r} m at this pressure; only a negative load (the disc pulling "
                "the sheet up) would hold it there")
        code, stats, res = _attempt(
            lambda st, r: shooting.solve_force_by_load_control(P, H, free.stretch0 - 1.0, self._mat,
                                                        self._contact, self.rtol, st, r))
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, pressure {p!r} Pa")
        return self._equilibrium(res, stats, pressure=p)

    # ---------------------------------------------------------------- shape
    def _profile(self, eq, n):
        r0 = self.radius
        import pandas as pd  # (only a profile needs it: a solve does not import it)
        if eq.shot is None:  # flat
            x = np.linspace(0.0, r0, n)
            one = np.ones(n)
            zero = np.zeros(n)
            return pd.DataFrame({"x": x, "rho": x, "eta": zero, "l1": one, "l2": one,
                                 "T1": zero, "T2": zero, "theta": zero})
        x, e1, e2, eta, theta = self._shape(eq, n)
        t1 = np.array([tension(self._mat, a, b)[0] for a, b in zip(e1, e2)])
        t2 = np.array([tension(self._mat, b, a)[0] for a, b in zip(e1, e2)])
        return pd.DataFrame({
            "x": x * r0, "rho": x * (1.0 + e2) * r0, "eta": eta * r0,
            "l1": 1.0 + e1, "l2": 1.0 + e2,
            "T1": t1 * self.tension_scale, "T2": t2 * self.tension_scale, "theta": theta,
        })

    def _shape(self, eq, n):
        """(x, e1, e2, eta, theta), non-dimensional, from the pole to the
        clamp, of a lifted state: the profile's geometry and strains without
        its tensions."""
        P, delta, rhoG, omr = eq.shot
        y0 = np.zeros(N_STATE)
        _, xG, w, s0 = edge_state(self._contact, P, delta, rhoG, omr, self._mat, self.rtol,
                                  np.zeros(N_STATS), y0)
        n_contact = int(round(n * xG)) if xG > 0.0 else 0
        n_contact = max(n_contact, 2) if xG >= X_POLE else 1  # (1: the pole)
        n_free = max(n - n_contact, 3)
        out_s = np.linspace(s0, w, n_free)[1:]
        out_y = np.zeros((out_s.size, N_STATE))
        stats, res = buffers()
        code = shooting.shoot_to(P, delta, rhoG, omr, self._mat, self._contact, self.rtol, out_s, out_y,
                          stats, res, shooting.PROBLEM_MEMBRANE)
        if code != status.OK:
            raise SolverError(f"profile integration failed at pressure {eq.pressure!r} Pa")
        h0 = read_shot(res).height
        s_all = np.concatenate(([s0], out_s))
        y_all = np.vstack((y0, out_y))
        x_free = xG + s_all
        x_c, e1_c, e2_c = disc_profile(self._contact, P, delta, rhoG, omr, self._mat, self.rtol,
                                       n_contact)
        eta_c, theta_c = np.full(x_c.size, h0), np.zeros(x_c.size)
        x = np.concatenate((x_c, x_free))
        e1 = np.concatenate((e1_c, y_all[:, Y_E1]))
        e2 = np.concatenate((e2_c, y_all[:, Y_DISP] / x_free))
        eta = np.concatenate((eta_c, h0 - y_all[:, Y_HEIGHT]))
        theta = np.concatenate((theta_c, y_all[:, Y_THETA]))
        return x, e1, e2, eta, theta


_HEAVY = {}  # (material, contact) parameters -> heavy_load()
_TURNS = {}  # (material, contact) parameters -> _free_path_facts()
FREE_PATH_RTOL = 1e-7  # the free path's scan: it decides a limit point and starts, never an answer
HEAVY_LOADS = 2.0 ** np.arange(-2, 13)  # non-dimensional loads scanned: 0.25 to 4096
HEAVY_MARGIN = 0.9  # the fast search only below 0.9 of the first turning load
HEAVY_RTOL = 1e-7  # the scan's tolerance: it decides where the path turns, not an answer


def _free_path_facts(mat, contact, guess):
    """(turns, shift) from the free-inflation path sampled once: whether it
    has a limit point, and where it rises, the nodes (log P, u - u_guess) by
    which the cold-start guess (fitted to Ecoflex's Mooney-Rivlin path) misses
    this law's stretch. Gent and Yeoh fits stiffen or soften away from it by
    up to 1.4 in u = log(l0 - 1), three bracket steps, at 8 kPa."""
    stats, res = buffers()
    us, ps = shooting.free_path(mat, contact, FREE_PATH_RTOL, stats, res)
    ok = np.isfinite(ps)
    us, ps = us[ok], ps[ok]
    falls = np.flatnonzero(np.diff(ps) < 0.0)
    if falls.size:
        return True, None
    if ps.size < 2:
        return False, None
    log_p = np.log(ps)
    shift = np.array([u - math.log(shooting.stretch_guess(p, 1.0, guess)) for u, p in zip(us, ps)])
    return False, (log_p, shift)


def _first_turning_load(mat, contact):
    """The smallest load (to about 2 %) whose path of pressure against the
    contact radius is not monotone, times HEAVY_MARGIN; inf if none is up to
    4096 (far beyond where a sheet is lifted at any physical pressure)."""
    stats, res = buffers()

    def monotone(f):
        try:
            return shooting.path_is_monotone(f, mat, contact, HEAVY_RTOL, stats, res)
        except ArithmeticError:
            return False
    prev = None
    for f in HEAVY_LOADS:
        if not monotone(f):
            if prev is None:
                return 0.0
            lo, hi = prev, f
            for _ in range(6):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if monotone(mid) else (lo, mid)
            return HEAVY_MARGIN * lo
        prev = f
    return math.inf


_WINDOWS = {}  # (material, contact) parameters -> multi_root_windows()


def _attempt(cold, warm=None):
    """Run a compiled solve: from the guess if there is one, and cold if there
    is none or the warm start fails. A guess may only ever speed a solve up,
    never change its outcome or break it: a guess from far away (another
    load, another membrane) can start a search where a shot degenerates (a
    division by zero in numba is an exception, not an inf). Both attempts
    count in the statistics. Returns (status, stats, res)."""
    stats, res = buffers()
    if warm is not None:
        try:
            code = warm(stats, res)
        except ArithmeticError:
            code = status.INTEGRATION_FAILED
        if code in (status.OK, status.NO_CONTACT):
            return code, stats, res
        res[:] = 0.0
    try:
        code = cold(stats, res)
    except ArithmeticError:  # a degenerate shot even from the cold start
        code = status.INTEGRATION_FAILED
    return code, stats, res


def _is_warm(guess):
    if guess is None:
        return False
    if not isinstance(guess, Equilibrium):
        raise InvalidInputError(f"guess = {guess!r}: must be an Equilibrium")
    return guess.lifted and guess.stretch0 > 1.0
