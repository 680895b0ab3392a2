"""The membrane model's Python API (SI units in and out): :class:`Membrane`.

Each solve checks its values, scales them to the non-dimensional problem,
calls one compiled kernel from :mod:`membrane.kernels.shooting` and turns its
status code into an exception or its result into an :class:`Equilibrium`.
Split by concern beside it: a membrane's inputs, their checks and the
kernels' form (:mod:`membrane.inputs`), how a solve is attempted and what a
law's paths are like (:mod:`membrane.strategy`), and the result with its
shape and profile (:mod:`membrane.equilibrium`).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from . import cold_start, strategy
from ._results import buffers, read_shot, stats_counts
from .compile_notice import compiling, install as _install_compile_notice
from .contact import ContactLaw
from .equilibrium import EQ_NAMES, Equilibrium, new_equilibrium  # noqa: F401 (re-exported)
from .errors import NoEquilibriumError, NotLiftedWarning, SolverError, UnreachableError
from .inputs import (DEFAULT_RADIUS, DEFAULT_RTOL, DEFAULT_THICKNESS, GRAVITY,  # noqa: F401
                     RTOL_RANGE, KernelInputs, checked_inputs, finite_nonneg, kernel_parameters)
from .kernels import cold_start as surface_kernels
from .kernels import inverse_surface
from .kernels import integrator, shooting, status
from .kernels.contact import flat_contact
from .limits import P_MAX, check_nondimensional
from .materials import Material
from .multi_root_windows import Windows
from .strategy import attempt, in_turn, is_warm
from .strategy import first_turning_load as _first_turning_load  # noqa: F401 (tests)

# a bonded disc's height within this many rtol of its free height is taken
# as the free state (load 0): the search on the load cannot close there
BONDED_FREE_MATCH = 1e3
# the inverse modes start from the cold-start surface only for loads below this fraction
# of the heavy-load turning, where load control's own fast search is trusted too
# (Membrane.heavy_load): there the path is monotone and the state at a height unique
HEAVY_FRACTION = 0.9
NEGLIGIBLE_LOAD = 1e-150  # f = F / (2 h C1 r0) below which a load changes no digit


_install_compile_notice()  # a kernel that compiles says so (membrane/compile_notice.py)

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
                 contact: ContactLaw | None = None) -> None:
        self.radius, self.thickness, self.material, self.contact, self.rtol = checked_inputs(
            radius, thickness, material, contact, rtol)
        self._mat, self._contact = kernel_parameters(self.material.parameters(),
                                                     self.contact.parameters(self.radius))
        # which law and contact law the kernels compile for (the compile notice's words)
        self._laws = f"{self.material.name}, {self.contact.name or 'a loose plate'}"
        with compiling("the solver", self._laws):  # said when it compiles first here
            integrator.ensure(self._mat)  # the law's integrator, by symbol, before any kernel
        self._key = cold_start.key_of(self._mat, self._contact)  # the cold-start surface's
        self._guess = np.ascontiguousarray(self.material.guess_coefficients(), dtype=float)
        turns = self.material.may_have_limit_point
        self._guess_shift = None  # (log P, shift of log(l0 - 1)) nodes, or None
        if turns is None:  # the law cannot say from its parameters alone: scan, once
            turns, self._guess_shift = strategy.path_facts(self._mat, self._contact, self._guess)
        self._scan = bool(turns)
        self._heavy: float | None = None  # heavy_load(), found on first use
        self._windows: Windows | None = None  # multi_root_windows(), on the first heavy solve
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

    def __repr__(self) -> str:
        """Give the call that makes this membrane."""
        return (f"Membrane(radius={self.radius!r}, thickness={self.thickness!r}, "
                f"material={self.material!r}, rtol={self.rtol!r}, contact={self.contact!r})")

    def sweep(self, pressure: float | None = None, force: float | None = None,
              height: float | None = None) -> pd.DataFrame:
        """Many states at once.

        Two of pressure (Pa), force (N) and height (m), scalars or arrays that broadcast,
        solved for the third.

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
        """Return the same sheet (radius, thickness, material, rtol) with another contact law.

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
        """Return the pressure below which a load is not lifted.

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
        force = finite_nonneg("force", force, "N")
        return force / (math.pi * self.radius ** 2)

    def lift_pressure(self, force: float) -> float:
        """Pressure (Pa) from which the load is lifted above the clamp plane.

        P_min for a loose plate; for a bonded disc the pressure at which the free disc's
        height is 0 (below it the disc would hang below the clamp plane: at p_min the whole
        annulus still rises outward from the disc, since 2 pi rho T1 sin(theta) = p pi
        rho^2 - F < 0 there).

        Parameters
        ----------
        force : float
            N, the load, >= 0.

        Returns
        -------
        float
            Pa.
        """
        F = finite_nonneg("force", force, "N")
        if F == 0.0:
            return 0.0
        return self.contact.lift_pressure(self, F)

    def bonded_lift_pressure(self, force: float) -> float:
        """Give a bonded disc's lift-off pressure, in Pa.

        Pa, a bonded disc's lift-off pressure (its law's
        :meth:`~membrane.contact.BondedDisc.lift_pressure`): the pressure at which the free
        disc's height is 0, by bisection.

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

    def _flat(self, pressure, force, in_contact, notes=()):
        r0 = self.radius
        x_g, rho_g = flat_contact(self._contact, force / self.force_scale if in_contact else 0.0)
        in_contact, branch = self.contact.flat_branch(in_contact)
        return Equilibrium(
            pressure=pressure, force=force, height=0.0, stretch0=1.0,
            contact_radius=x_g * r0, contact_radius_deformed=rho_g * r0,
            volume=0.0, lifted=False, in_contact=in_contact, branch=branch,
            membrane=self, _notes=notes)

    def _answer(self, what: str, solve, args: tuple, warn: bool) -> Equilibrium:
        """Run a public solve: what compiles said as ``what``, the warnings issued if ``warn``."""
        with compiling(what, self._laws):
            eq = solve(*args)
        return eq.issue_warnings(stacklevel=3) if warn else eq

    def _resting(self, pressure: float, force: float) -> tuple:
        """Give the note of a pressure below the lift-off of its load (the plate rests)."""
        lift = self.lift_pressure(force)
        return ((NotLiftedWarning,
                 f"pressure {pressure:g} Pa is below the {lift:.6g} Pa that lifts a load of "
                 f"{force:g} N: the plate rests on the flat sheet (a pressure meant in kPa? "
                 "the API takes Pa)"),)

    def _equilibrium(self, res, stats, pressure=None, force=None, branch: str = "unique",
                     in_contact=None, unreachable: bool = False, shot=None):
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
        return new_equilibrium(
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
        """(h - h_c) / 2, m.

        How far the sheet's top surface under the plate lies below where the mid-surface's
        height puts it, with h_c = h / (l1 l2) the incompressible thickness where the plate
        rests. The flat plate touches the sheet's thickest point: a frictionless disc is
        uniform (l1 = l2 = l0); a sliding one varies monotonically from the pole to its
        edge: thickest at the pole sliding outward, and sliding inward the thicker of the
        pole and the edge; a bonded disc's sheet is unstrained (no offset); a free apex,
        the pole.
        """
        return self._thinning_at(shot.pressure, shot.delta, shot.rho_g, shot.omr)

    def _thinning_at(self, pressure_nd, delta, rho_g, omr):
        """_thinning from a shot's non-dimensional pressure, delta = l0 - 1.

        Deformed contact radius / r0 and 1 - rho_g: the contact law's.
        """
        return self.contact.thinning(self, pressure_nd, delta, rho_g, omr)

    def plate_offsets(self, pressure_nd: np.ndarray, delta: np.ndarray,
                      rho_g: np.ndarray) -> np.ndarray:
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
        """Return True if the stretch the locking is checked at lies past Gent's locking.

        The contact disc's or pole's equibiaxial l0, or for a bonded disc l1 at its edge
        with l2 = 1 (its I1 - 3 against the equibiaxial limit's).
        """
        return self.contact.past_locking(l0, self._limit)

    def _raise(self, code, res, what, stable_branch: bool = False):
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
        """Return True if this material's free-inflation path turns.

        True if this material's free-inflation path P(l0) turns (found by sampling it once
        per law and parameters): load control then follows the path and returns the stable,
        smallest-stretch state.
        """
        return self._scan

    def _make_surface(self):
        return cold_start.build_for(self)

    def prepare_cold_start(self) -> None:
        """Build this material's cold-start surface now.

        Build this material's cold-start surface now rather than after
        cold_start.BUILD_AFTER cold solves (about 1.3 s, once per process and material):
        cold load-control solves then start from it. No-op for laws whose free path has a
        limit point (they scan).
        """
        if not self._scan:
            cold_start.prepare(self._key, self._make_surface)

    def _unique_root(self, P, rhoG, omr, guess, warm):
        """Load control where the state has one equilibrium.

        Newton from the material's cold-start surface if it has one, a guess moving the
        surface's start by the change from it; else the bracketed search from the fitted
        guess (or the guess's stretch).
        """
        mat, contact, rtol = self._mat, self._contact, self.rtol
        surf = cold_start.surface_for(self._key, self._make_surface, count=warm is None)
        if surf is None:
            # a cold start from the material's fitted guess takes the coarse
            # first bracket step: the fine one suits a neighbouring state's
            # guess, not a fitted one (docs/accuracy-and-speed.md)
            return attempt(lambda st, r: shooting.solve_load(P, rhoG, omr, mat, contact, rtol,
                                                       self._cold_guess(P, omr), False, st, r,
                                                       shooting.PROBLEM_MEMBRANE),
                            warm)
        near = cold_start.start_near(guess) if warm is not None else (math.nan,) * 3
        # (cold_start.solve_load makes the fitted guess itself when the law has no shift)
        cold = math.nan if self._guess_shift is None else self._cold_guess(P, omr)
        return attempt(
            lambda st, r: cold_start.solve_load(P, rhoG, omr, mat, contact, rtol, surf,
                                                self._guess, cold, math.nan, math.nan, math.nan,
                                                st, r, self._laws),
            None if warm is None else
            lambda st, r: cold_start.solve_load(P, rhoG, omr, mat, contact, rtol, surf,
                                                self._guess, cold, *near, st, r, self._laws))

    def _cold_guess(self, P, omr):
        """l0 - 1 to start a cold load-control search from.

        The material's guess, shifted by how far it missed the free path at this pressure
        (laws scanned for a limit point; Mooney-Rivlin's is its own fit).
        """
        delta = shooting.stretch_guess(P, omr, self._guess)
        if self._guess_shift is None:
            return delta
        shift = float(np.interp(math.log(P), *self._guess_shift))
        return min(max(delta * math.exp(shift), 1e-14), 5.0)

    # ------------------------------------------------------------ heavy loads
    def heavy_load(self) -> float:
        """Return the load from which the path's pressure stops rising monotonically.

        Return the non-dimensional load f = F / (2 h C1 r0) from which the pressure along
        the equilibrium path stops rising monotonically (a pressure then holds three
        equilibria), for this material and contact law: found once per law and parameters
        by scanning the path (about 0.13 s), then cached. Below 0.9 of it load control
        takes the fast search; from there on the window table
        (membrane/multi_root_windows.py) picks the fast search, the march down from the
        hump's top, or the path along the contact radius. Default membrane: the path turns
        from about 10.8 N, so loads from 9.7 N on consult the table. (Materials whose free
        inflation already has a limit point keep their own scan along the stretch.)
        """
        if self._heavy is None and not self.contact.loose:
            # the turning under heavy loads comes from a loose plate's moving
            # contact edge; a fixed edge's loads are not scanned
            self._heavy = math.inf
        if self._heavy is None:  # per instance too: a solve asks every time
            self._heavy = strategy.turning_load(  # (the default membrane's is shipped)
                self._mat, self._contact, cold_start.shipped_heavy_load(self._key))
        return self._heavy

    def window_table(self) -> Windows:
        """Return the heavy-load windows of this membrane's multi-root region.

        Found once per material and contact (by scanning the path past
        :meth:`heavy_load`) and kept; a heavy solve searches only inside them.
        """
        if self._windows is None:
            self._windows = strategy.windows(self._mat, self._contact, self.heavy_load())
        return self._windows

    # ------------------------------------------------------------ load control
    def solve(self, pressure: float, force: float = 0.0,
              guess: Equilibrium | None = None,
              warn: bool = True) -> Equilibrium:
        """Return the equilibrium under a pressure with a load on the plate (load control).

        Parameters
        ----------
        pressure : float
            Pa, the pressure under the sheet.
        force : float
            N, the load on the plate (its weight, for a free plate).
        guess : Equilibrium, optional
            A nearby lifted state to start from (continuation); it may only
            speed the solve up, never change its answer.

        warn : bool
            Issue the state's :attr:`~Equilibrium.warnings` through
            :func:`warnings.warn` too (default); False for a loop that reads
            them itself.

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
        return self._answer("the solver", self._solve, (pressure, force, guess), warn)

    def _solve(self, pressure: float, force: float = 0.0,
               guess: Equilibrium | None = None) -> Equilibrium:
        """Solve under load control, no warnings issued (:meth:`solve`)."""
        p = finite_nonneg("pressure", pressure, "Pa")
        F = finite_nonneg("force", force, "N")
        area_p = math.pi * self.radius ** 2 * p
        if p == 0.0 or area_p <= F:
            return self._flat(p, F, in_contact=F > 0.0,
                              notes=self._resting(p, F) if p > 0.0 else ())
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
        if is_warm(guess):
            warm = lambda st, r: shooting.solve_load(P, rhoG, omr, mat, contact, rtol,  # noqa: E731
                                              guess.stretch0 - 1.0, True, st, r, shooting.PROBLEM_MEMBRANE)
        if windows is not None and windows.single_root(P, f):
            # a heavy load, but a pressure outside every window where its path
            # holds more than one equilibrium: the fast search finds the one
            code, stats, res = self._unique_root(P, rhoG, omr, guess, warm)
        elif windows is not None and windows.hump_top(f) is not None:
            # inside or next to a window: down from the top of the hump to
            # the smallest-stretch root, then one shot at the valley's
            # stretch says whether the pressure holds three states
            # (from the cold-start surface's start where it has one)
            u_top, u_valley = windows.hump_top(f), windows.valley(f)
            surf = cold_start.surface_for(self._key, self._make_surface, count=warm is None)
            code, stats, res = attempt(
                (lambda st, r: shooting.solve_load_below(P, rhoG, omr, u_top, u_valley, mat, contact,
                                                  rtol, st, r)) if surf is None else
                (lambda st, r: surface_kernels.solve_load_below_surface(P, rhoG, omr, u_top, u_valley, mat,
                                                          contact, rtol, surf, st, r)))
        if windows is not None:
            if code != status.OK:  # inside a window, at its top, or unsure: follow the path
                p_stop = windows.top(f)
                code, stats, res = attempt(
                    lambda st, r: shooting.solve_load_by_contact(P, f, mat, contact, rtol, st, r,
                                                          p_stop))
        elif self._scan:
            code, stats, res = attempt(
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
            return self._flat(p, F, in_contact=True, notes=self._resting(p, F) if F > 0.0 else ())
        return eq

    # --------------------------------------------------------- inverse modes
    def pressure_for(self, height: float, force: float = 0.0,
                     guess: Equilibrium | None = None,
                     warn: bool = True) -> Equilibrium:
        """Return the state in which a load is held with the plate at a given height.

        The controller's question.

        Parameters
        ----------
        height : float
            m, the plate's h0 (the sheet's mid-surface under it).
        force : float
            N, the load on the plate.
        guess : Equilibrium, optional
            A nearby lifted state to start from (continuation).

        warn : bool
            Issue the state's :attr:`~Equilibrium.warnings` through
            :func:`warnings.warn` too (default); False for a loop that reads
            them itself.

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
        return self._answer("the inverse solve", self._pressure_for, (height, force, guess), warn)

    def _pressure_for(self, height: float, force: float = 0.0,
                      guess: Equilibrium | None = None) -> Equilibrium:
        """Find the pressure at a height, no warnings issued (:meth:`pressure_for`)."""
        h = finite_nonneg("height", height, "m")
        F = finite_nonneg("force", force, "N")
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
        surf = self._inverse_surface(f, warm=is_warm(guess))
        if is_warm(guess):
            delta0 = guess.stretch0 - 1.0
            v0 = shooting.pressure_variable(guess.pressure / self.pressure_scale, f, delta0)
            warm = in_turn(
                self._inverse_newton(surf, inverse_surface.MODE_PRESSURE, f, H, guess),
                lambda st, r: shooting.solve_pressure_from_python(f, H, mat, contact, rtol,
                                                                  delta0, v0, True, st, r))
        code, stats, res = attempt(in_turn(
            self._inverse_newton(surf, inverse_surface.MODE_PRESSURE, f, H),
            lambda st, r: shooting.solve_pressure_from_python(
                f, H, mat, contact, rtol, shooting.height_stretch_guess(H), 0.0, False, st, r)),
            warm)
        if code == status.NO_EQUILIBRIUM:
            raise UnreachableError(
                f"height {h!r} m under force {F!r} N is out of reach: it needs a contact "
                f"stretch above {shooting.L0_MAX:g}")
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, force {F!r} N")
        return self._equilibrium(res, stats, force=F, unreachable=True)

    def force_for(self, height: float, pressure: float,
                  guess: Equilibrium | None = None,
                  warn: bool = True) -> Equilibrium:
        """Return the state of a sheet pressing on a plate held at a given height.

        Parameters
        ----------
        height, pressure : float
            m and Pa: the plate's h0 (the sheet's mid-surface under it) and the
            pressure under the sheet.
        guess : Equilibrium, optional
            A lifted state near the answer, to start from (a continuation's last).

        warn : bool
            Issue the state's :attr:`~Equilibrium.warnings` through
            :func:`warnings.warn` too (default); False for a loop that reads
            them itself.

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
        return self._answer("the force solve", self._force_for, (height, pressure, guess), warn)

    def _force_for(self, height: float, pressure: float,
                   guess: Equilibrium | None = None) -> Equilibrium:
        """Find the force at a height, no warnings issued (:meth:`force_for`)."""
        h = finite_nonneg("height", height, "m")
        p = finite_nonneg("pressure", pressure, "Pa")
        if p == 0.0:
            return self._flat(0.0, 0.0, in_contact=False)
        if h == 0.0:  # the plate at the clamp presses the whole disc flat
            return self._flat(p, math.pi * self.radius ** 2 * p, in_contact=True)
        P = p / self.pressure_scale
        check_nondimensional(self, P=P, H=h / self.radius,
                             what=f"height {h!r} m, pressure {p!r} Pa")
        mat, contact, rtol, scan, H = self._mat, self._contact, self.rtol, self._scan, \
            h / self.radius
        own = self.contact.force_for(self, h, p)
        if own is not None:
            return own
        warm = None
        warm_start = is_warm(guess) and guess.in_contact
        surf = self._inverse_surface(0.0, warm=warm_start)
        if warm_start:
            assert guess is not None
            t0 = math.log(max(1.0 - guess.contact_radius_deformed / self.radius, 1e-300))
            delta0 = guess.stretch0 - 1.0
            u0 = math.log(max(delta0, 1e-300))
            # from the surface with the neighbour's offset; else Newton on (stretch,
            # contact radius) from the neighbour with a difference Jacobian, a few shots
            # where the nested searches take tens or hundreds; else those searches
            warm = in_turn(
                self._inverse_newton(surf, inverse_surface.MODE_FORCE, math.log(P), H, guess),
                lambda st, r: shooting.solve_force_newton(P, H, u0, t0, mat, contact, rtol, st, r),
                lambda st, r: shooting.solve_force(P, H, mat, contact, rtol, scan, t0, delta0, True,
                                                   st, r))
        code, stats, res = attempt(in_turn(
            self._inverse_newton(surf, inverse_surface.MODE_FORCE, math.log(P), H),
            lambda st, r: shooting.solve_force(P, H, mat, contact, rtol, scan, 0.0, 0.5, False,
                                               st, r)), warm)
        if code == status.NO_CONTACT:
            return self._equilibrium(res, stats, pressure=p, force=0.0, in_contact=False,
                                     branch="no contact: the plate is above the free membrane")
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, pressure {p!r} Pa", stable_branch=True)
        return self._equilibrium(res, stats, pressure=p)

    def _inverse_surface(self, f: float, warm: bool):
        """Return the cold-start surface the inverse modes may start from, or None.

        Only where the contact law says the state at a height is unique
        (ContactLaw.inverse_from_surface), for a load below the heavy-load
        turning (``f``; force_for checks its answer's instead), and where this
        material has a surface (shipped, or built after enough cold solves).
        """
        if not self.contact.inverse_from_surface or self._scan:
            return None
        surf = cold_start.surface_for(self._key, self._make_surface, count=not warm)
        if surf is None or (f > 0.0 and f >= HEAVY_FRACTION * self.heavy_load()):
            return None
        return surf

    def _inverse_surface_below(self):
        """Return (surface, load) for many inverse solves at once (a table's columns).

        The surface the inverse modes start from (None where they may not:
        :meth:`_inverse_surface`) and the load, over the force scale, from which
        it is not used (HEAVY_FRACTION of the heavy-load turning).
        """
        surf = self._inverse_surface(0.0, warm=True)
        if surf is None:
            return None, 0.0
        return surf, HEAVY_FRACTION * self.heavy_load()

    def _surface_newton(self, surf, mode: int, c: float, H: float, near: tuple, stats,
                        res) -> int:
        """Run the surface's Newton on both unknowns (inverse_surface.solve_inverse_surface).

        ``near``: a nearby state's (u, z, c, H) or NaNs (:meth:`_near_state`). A force_for
        answer carrying a load from HEAVY_FRACTION of the heavy-load turning is not taken
        (NOT_CONVERGED): past the turning a converged state need not be the stable one, and
        the searches after this route decide there.
        """
        u_n, z_n, c_n, H_n = near
        code = inverse_surface.solve_inverse_surface(mode, c, H, self._mat, self._contact,
                                                     self.rtol, surf, u_n, z_n, c_n, H_n, stats,
                                                     res)
        if code == status.OK and mode == inverse_surface.MODE_FORCE:
            load = math.pi * res[shooting.R_P] * res[shooting.R_RHOG] ** 2
            if load >= HEAVY_FRACTION * self.heavy_load():
                return status.NOT_CONVERGED
        return code

    def _near_state(self, eq: Equilibrium | None, mode: int) -> tuple:
        """Give a lifted state's (u, z, c, H) as the surface's Newton starts from it, else NaNs."""
        if eq is None or eq.shot is None:
            return (math.nan,) * 4
        P, delta, rhoG, omr = eq.shot
        if not (delta > 0.0 and omr > 0.0):
            return (math.nan,) * 4
        if mode == inverse_surface.MODE_PRESSURE:
            return math.log(delta), math.log(P), math.pi * P * rhoG ** 2, eq.height / self.radius
        return math.log(delta), math.log(omr), math.log(P), eq.height / self.radius

    def _inverse_newton(self, surf, mode: int, c: float, H: float,
                        guess: Equilibrium | None = None):
        """Return the surface's Newton on both unknowns as a compiled call (None: no surface).

        ``mode`` and ``c`` as inverse_surface.solve_inverse_surface takes them;
        ``guess``, a nearby state whose offset from the surface moves the start.
        """
        if surf is None:
            return None
        near = self._near_state(guess, mode)
        return lambda st, r: self._surface_newton(surf, mode, c, H, near, st, r)

    def bonded_force_for(self, height: float, pressure: float) -> Equilibrium:
        """force_for with a bonded disc (its law's :meth:`~membrane.contact.BondedDisc.force_for`).

        Load control inside a search on the load. At the free disc's own height the load is
        0; above it only a negative load (the disc pulling the sheet up) would hold it.

        Parameters
        ----------
        height, pressure : float
            m and Pa, checked by :meth:`force_for`.
        """
        h, p = height, pressure
        P, H = p / self.pressure_scale, h / self.radius
        free = self._solve(p, 0.0)
        if abs(h - free.height) <= BONDED_FREE_MATCH * self.rtol * free.height:
            return free
        if h > free.height:
            raise UnreachableError(
                f"height {h!r} m, pressure {p!r} Pa: above the bonded disc's free height "
                f"{free.height!r} m at this pressure; only a negative load (the disc pulling "
                "the sheet up) would hold it there")
        code, stats, res = attempt(
            lambda st, r: shooting.solve_force_by_load_control(P, H, free.stretch0 - 1.0, self._mat,
                                                        self._contact, self.rtol, st, r))
        if code != status.OK:
            self._raise(code, res, f"height {h!r} m, pressure {p!r} Pa")
        return self._equilibrium(res, stats, pressure=p)

    # ---------------------------------------------------------------- shape
