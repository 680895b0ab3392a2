"""The same state by an axisymmetric solid finite-element model (felupe).

A second method for the one assumption membrane theory cannot check itself:
that a 2 mm sheet behaves as a surface. The sheet is meshed through its
thickness with 9-node quads (u-p-J mixed, nearly incompressible), its outer
face clamped, the inflation pressure a follower load on its bottom face, and
the plate a rigid frictionless plane that touches the top face.

felupe is GPL-3.0-or-later, so it is an optional extra (``pip install -e
".[fe]"``) and this module imports it only inside :func:`solve_solid`; the
rest of the package never imports this module.

Units inside: mm, N, MPa (felupe's usual choice; the numbers stay near 1).
Axisymmetric convention (felupe's): mesh axis 0 is the axial coordinate z,
axis 1 the radius r. The undeformed sheet spans 0 <= z <= h, 0 <= r <= r0.

How the state is found: the pressure is ramped with the plate held at the
membrane model's plate height, then the plate (displacement-controlled) is
moved until its reaction equals the load. The reaction falls monotonically
as the plate rises, so a bracketing root search on the plate height closes
in a few solves.
"""
import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg

from ..errors import InvalidInputError, MembraneError, SolverError

INSTALL_HINT = ('pip install "membrane-actuator[fe]" (felupe, GPL-3.0-or-later, an optional '
                'extra; in a checkout: pip install -e ".[fe]")')
# near incompressibility by a bulk modulus of this many shear moduli: the
# volume then changes by ~p/K ~ 1e-5 at these pressures, far below the
# height differences the cross-check looks for
BULK_OVER_SHEAR = 5000.0
# penalty stiffness of the plate contact per node, N/mm. At 1e3 N/mm Newton
# cycles as a top node enters contact (12 kPa, 200 g: stuck at 9.02 kPa of
# the ramp however small the step); at 1e2 it converges and the top surface
# sinks into the plate by ~1e-3 mm (reported per run as the penetration),
# 1e-4 of the height and far below the mesh's own ~1 %
CONTACT_PENALTY = 1e2
# radial elements: square elements up to this many, longer ones beyond (a
# 0.3 mm sheet at 8 through its thickness would otherwise need 400)
MAX_RADIAL_ELEMENTS = 240
# the plate's root search stops when the reaction matches the load to this
# relative tolerance, or the plate height to this many mm
FORCE_RTOL = 1e-4
HEIGHT_TOL_MM = 1e-5
NEWTON_TOL = 1e-9
NEWTON_MAXITER = 25
# a Newton solve is given up as diverging once its residual's norm has grown past this many
# times its first iteration's, not run on to NEWTON_MAXITER (assumed, from the norms of every
# solve in the tests' three states, 8 kPa/100 g, 12 kPa/200 g, 4 kPa/200 g: the solves that
# converged peaked at 14 times their first norm, the failed ones passed 1e3 times within 2 to
# 5 iterations and none came back; their 25 iterations were 61 of the 87 s of CPU of the 12
# kPa, 200 g state). The step is then subdivided as after any failure.
DIVERGED_GROWTH = 1e3
MAX_SUBDIVISIONS = 12
# What a step that is too long can raise (and a smaller step cures): our own
# no-convergence, felupe's NewtonConvergenceError (a ValueError), numpy's
# LinAlgError (a ValueError) on a singular matrix, floating-point trouble.
# Anything else (an ImportError, a TypeError: a bug or a changed dependency)
# is not a convergence failure and is not reported as one.
SOLVER_FAILURES = (SolverError, ValueError, ArithmeticError)


class FEUnavailableError(MembraneError):
    """felupe is not installed."""


@dataclass(frozen=True)
class SolidState:
    """One converged state of the solid model (SI units).

    mid_height: the axis node at the sheet's mid-thickness, its rise above
    the undeformed mid-surface (the membrane's h0). plate_height: the plate
    above the undeformed top surface. force: the plate's reaction (N).
    """

    pressure: float
    force: float
    mid_height: float
    plate_height: float
    elements_through_thickness: int
    elements_radial: int
    penetration: float  # m, the deepest top-surface node inside the plate
    plate_solves: int  # Newton solves of the plate's root search
    pole_thickness: float  # m, the sheet's thickness on the axis

    def mesh(self):
        """Give the mesh's description, for the JSON."""
        return {"elements_through_thickness": self.elements_through_thickness,
                "elements_radial": self.elements_radial,
                "element": "quad9 u-p-J (axisymmetric)"}


def require_felupe():
    """Import felupe, or say how to install the ``fe`` extra."""
    try:
        import felupe
    except ImportError:
        raise FEUnavailableError(f"the solid FE cross-check needs felupe: {INSTALL_HINT}") \
            from None
    return felupe


def _solid_material(fem, material):
    """Return the package's material as a felupe isochoric energy (MPa) and its shear modulus.

    From the law's own solid form. The volumetric part is added by the mixed formulation.
    """
    import tensortrax.math as tm
    return material.solid_form(fem, tm)


def radial_elements(radius: float, thickness: float, through):
    """Square elements (through-thickness size) up to MAX_RADIAL_ELEMENTS."""
    return int(min(MAX_RADIAL_ELEMENTS, max(8, round(radius / thickness * through))))


class _Model:
    """The meshed sheet, its items and boundaries; one field, solved in place."""

    def __init__(self, fem, membrane, through, radial) -> None:
        self.fem = fem
        r0, h = membrane.radius * 1e3, membrane.thickness * 1e3
        self.r0, self.h = r0, h
        mesh = fem.Rectangle(a=(0.0, 0.0), b=(h, r0), n=(through + 1, radial + 1))
        mesh = mesh.convert(order=2, calc_midfaces=True)
        # the plate's reference point, on the axis above the top surface: a
        # top node is in contact once it has passed the point's plane
        self.zc0 = h + 0.5
        mesh.update(points=np.vstack([mesh.points, [self.zc0, 0.0]]))
        self.centre = mesh.npoints - 1
        X = mesh.points
        region = fem.RegionBiQuadraticQuad(mesh)
        self.field = fem.FieldsMixed(region, n=3, axisymmetric=True)
        law, shear = _solid_material(fem, membrane.material)
        solid = fem.SolidBody(fem.NearlyIncompressible(law, bulk=BULK_OVER_SHEAR * shear),
                              self.field)
        centre = np.zeros(mesh.npoints, dtype=bool)
        centre[self.centre] = True
        self.boundaries = {
            "clamp": fem.Boundary(self.field[0], mask=np.isclose(X[:, 1], r0)),
            "axis": fem.Boundary(self.field[0], mask=np.isclose(X[:, 1], 0.0), skip=(1, 0)),
            "plate": fem.Boundary(self.field[0], mask=centre, skip=(0, 1)),
        }
        bottom = fem.RegionBiQuadraticQuadBoundary(mesh, only_surface=True,
                                                   mask=np.isclose(X[:, 0], 0.0), ensure_3d=True)
        self.pressure = fem.SolidBodyPressure(
            fem.FieldContainer([fem.FieldAxisymmetric(bottom, dim=2)]))
        self.top = np.where(np.isclose(X[:, 0], h))[0]
        self.contact = fem.MultiPointContact(self.field, self.top, self.centre,
                                             skip=(False, True), multiplier=CONTACT_PENALTY)
        self.items = [solid, self.pressure, self.contact]
        on_axis = np.isclose(X[:, 1], 0.0)
        self.mid = int(np.where(on_axis & np.isclose(X[:, 0], h / 2.0))[0][0])
        self.pole_top = int(np.where(on_axis & np.isclose(X[:, 0], h))[0][0])
        self.pole_bottom = int(np.where(on_axis & np.isclose(X[:, 0], 0.0))[0][0])
        self.plate_mm, self.pressure_mpa = self.zc0 - h, 0.0  # plate height above the top
        self.solves = 0
        self.on_solve = None  # called after each Newton solve (a progress bar's update)
        self.max_subdivisions = MAX_SUBDIVISIONS

    def _values(self):
        return [f.values.copy() for f in self.field.fields]

    def _restore(self, values) -> None:
        for f, v in zip(self.field.fields, values):
            f.values[...] = v

    def _newton(self, plate_mm, pressure_mpa):
        fem = self.fem
        self.boundaries["plate"].update(self.h + plate_mm - self.zc0)
        self.pressure.update(pressure_mpa)
        dof0, dof1 = fem.dof.partition(self.field, self.boundaries)
        ext0 = fem.dof.apply(self.field, self.boundaries, dof0)
        res = fem.newtonraphson(items=self.items, x0=self.field, dof1=dof1, dof0=dof0,
                                ext0=ext0, verbose=0, tol=NEWTON_TOL, maxiter=NEWTON_MAXITER,
                                plugins=[_divergence_guard(fem)])
        self.solves += 1
        if self.on_solve is not None:
            self.on_solve()
        if not res.success or not np.all(np.isfinite(self.field[0].values)):
            raise SolverError("no convergence")

    def go(self, plate_mm: float, pressure_mpa):
        """Move to (plate, pressure) from the current state.

        Subdividing the step where Newton fails; SolverError if it cannot.
        """
        start = (self.plate_mm, self.pressure_mpa)
        done, step = 0.0, 1.0
        for _ in range(64):
            t = min(1.0, done + step)
            target = (start[0] + t * (plate_mm - start[0]), start[1] + t * (pressure_mpa - start[1]))
            saved = self._values()
            try:
                self._newton(*target)
            except SOLVER_FAILURES as exc:
                self._restore(saved)
                step /= 2.0
                if step < 0.5 ** self.max_subdivisions:
                    raise SolverError(
                        f"the solid FE model did not converge between plate {start[0]:.4g} mm, "
                        f"{start[1] * 1e3:.4g} kPa and plate {plate_mm:.4g} mm, "
                        f"{pressure_mpa * 1e3:.4g} kPa ({type(exc).__name__})") from None
                continue
            done = t
            self.plate_mm, self.pressure_mpa = target
            if done >= 1.0:
                return
            step = min(2.0 * step, 1.0 - done)
        raise SolverError("the solid FE model took too many substeps")

    def reaction(self):
        """Return the plate's force on the sheet (N, >= 0)."""
        v = self.contact.assemble.vector()
        v = np.asarray(v.toarray() if hasattr(v, "toarray") else v).ravel()
        return -float(v[2 * self.centre])

    def mid_height_mm(self):
        return float(self.field[0].values[self.mid, 0])

    def pole_thickness_mm(self):
        u = self.field[0].values
        return self.h + float(u[self.pole_top, 0] - u[self.pole_bottom, 0])

    def penetration_mm(self):
        z = self.field.region.mesh.points[self.top, 0] + self.field[0].values[self.top, 0]
        return max(0.0, float(np.max(z)) - (self.h + self.plate_mm))


def _divergence_guard(fem):
    """Return a felupe plugin that stops a Newton solve diverging past DIVERGED_GROWTH."""
    class DivergenceGuard(fem.Plugin):
        first = None

        def after_iteration(self, context, state):
            if self.first is None:
                self.first = state.fnorm
            elif state.fnorm > DIVERGED_GROWTH * self.first:
                raise SolverError(f"Newton diverging (residual {state.fnorm:.3g}, "
                                  f"{state.fnorm / self.first:.3g} times its first)")
    return DivergenceGuard()


def _ramp(model, plate_mm, pressure_mpa) -> None:
    """Ramp the pressure with the plate held.

    Small first steps, where the flat sheet is soft and the first Newton steps are longest.
    """
    model.go(plate_mm, 0.0)
    for fraction in (0.002, 0.02, 0.08, 0.2, 0.4, 0.6, 0.8, 1.0):
        model.go(plate_mm, fraction * pressure_mpa)


# mm the plate is held above the membrane model's guess for the pressure ramp, tried in
# turn (assumed: a guess a few micrometres from where the sheet's contact with the plate
# changes can make Newton cycle at every step size, as 12 kPa under 1.96133 N did at the
# model's 11.26 mm; a plate a little higher leaves the sheet room, and the root search moves
# it to the force from there)
RAMP_LIFTS_MM = (0.0, 0.05, 0.25)
RETRY_SUBDIVISIONS = 5  # halvings of a step before the next lift is tried (the last: all)


def _ramped(fem, membrane, n, radial, guess_mm, pressure_mpa, on_solve):
    """Return a model ramped to ``pressure_mpa`` with the plate held, and where it is held.

    At the guess, else a little above it (RAMP_LIFTS_MM); the last failure if none converges.
    """
    failure = None
    for k, lift in enumerate(RAMP_LIFTS_MM):
        model = _Model(fem, membrane, n, radial)
        model.on_solve = on_solve
        if k < len(RAMP_LIFTS_MM) - 1:  # a ramp that needs this many halvings will not do
            model.max_subdivisions = RETRY_SUBDIVISIONS
        try:
            _ramp(model, guess_mm + lift, pressure_mpa)
            return model, guess_mm + lift
        except SolverError as exc:
            failure = exc
    raise failure


def _plate_root(model, force, guess_mm):
    """Return the plate height where the reaction equals force.

    Bracket, then the Illinois false position (the reaction falls as the plate rises).
    """
    p = model.pressure_mpa
    step = max(0.02 * guess_mm, 0.05)

    def residual(z):
        model.go(z, p)
        return model.reaction() - force

    z1, r1 = guess_mm, residual(guess_mm)
    if r1 == 0.0:
        return z1
    direction = 1.0 if r1 > 0.0 else -1.0  # too much force: the plate goes up
    z2, r2 = z1, r1
    for _ in range(40):
        z2 = z1 + direction * step
        if z2 <= 0.0:
            z2 = 0.0
        r2 = residual(z2)
        if r2 * r1 <= 0.0:
            break
        if z2 == 0.0:
            raise SolverError(
                f"the plate does not lift {force:g} N at {p * 1e3:g} kPa in the solid model: "
                f"its reaction with the plate on the undeformed top surface is "
                f"{model.reaction():.4g} N")
        z1, r1, step = z2, r2, 2.0 * step
    else:
        raise SolverError("the solid model's plate search found no bracket")
    a, ra, b, rb = z1, r1, z2, r2
    for _ in range(60):
        z = b - rb * (b - a) / (rb - ra)
        r = residual(z)
        if abs(r) <= FORCE_RTOL * max(force, 1e-9) or abs(b - a) < HEIGHT_TOL_MM:
            return z
        if r * rb < 0.0:
            a, ra = b, rb
        else:
            ra /= 2.0  # Illinois: halve the end that stayed
        b, rb = z, r
    raise SolverError("the solid model's plate search did not converge")


def solve_solid(membrane, pressure: float, force: float, elements_through_thickness: int = 8,
                plate_guess=None,
                radial=None, progress: bool | None = False):
    """Return the solid model's state at pressure (Pa) under force (N) on a frictionless plate.

    plate_guess (m): where the plate starts (default: the membrane model's plate height).
    progress: a count of the Newton solves on stderr (None: if stderr is a terminal).
    """
    fem = require_felupe()
    from ..contact import Frictionless
    if not isinstance(membrane.contact, Frictionless):
        raise InvalidInputError(f"the solid FE model has a frictionless plate only, not "
                                f"{membrane.contact.describe()}")
    n = int(elements_through_thickness)
    if n != elements_through_thickness or not 1 <= n <= 32:
        raise InvalidInputError(f"elements through the thickness = "
                                f"{elements_through_thickness!r}: an integer from 1 to 32")
    for name, value in (("pressure", pressure), ("force", force)):
        if not (math.isfinite(value) and value > 0.0):
            raise InvalidInputError(f"{name} = {value!r}: the solid model needs it > 0")
    if plate_guess is None:
        plate_guess = membrane.solve(pressure, force).plate_height
    radial = radial_elements(membrane.radius, membrane.thickness, n) if radial is None else radial
    with warnings.catch_warnings():  # tensortrax's 0 ** negative in unused branches
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", getattr(scipy.sparse.linalg, "MatrixRankWarning",
                                                RuntimeWarning))
        from ..progress import bar
        with bar(None, "FE solve", progress, desc=f"solid FE, {n} through") as solves:
            model, guess_mm = _ramped(fem, membrane, n, radial, max(plate_guess * 1e3, 0.0),
                                      pressure * 1e-6, solves.update)
            model.solves = 0
            plate_mm = _plate_root(model, force, guess_mm)
    return SolidState(pressure=pressure, force=model.reaction(),
                      mid_height=model.mid_height_mm() * 1e-3, plate_height=plate_mm * 1e-3,
                      elements_through_thickness=n, elements_radial=radial,
                      penetration=model.penetration_mm() * 1e-3, plate_solves=model.solves,
                      pole_thickness=model.pole_thickness_mm() * 1e-3)


def crosscheck(membrane, pressure: float, force: float, elements_through_thickness: int = 8,
               progress: bool | None = False):
    """Return the state by membrane theory and by the solid model on two meshes.

    Return the state by membrane theory and by the solid model on two meshes (n and n/2 through
    the thickness, radial elements in proportion): the fine mesh's numbers, the membrane's, and
    how much the mesh halving moved them (first-order convergence, so about the fine mesh's own
    error).
    """
    n = int(elements_through_thickness)
    if n != elements_through_thickness or not 2 <= n <= 32:
        raise InvalidInputError(f"--elements-through-thickness {elements_through_thickness!r}: "
                                f"an integer from 2 to 32 (the check also solves n/2)")
    eq = membrane.solve(pressure, force)
    fine = solve_solid(membrane, pressure, force, n, plate_guess=eq.plate_height,
                       progress=progress)
    coarse_n = max(1, n // 2)
    coarse = solve_solid(membrane, pressure, force, coarse_n, plate_guess=fine.plate_height,
                         radial=max(8, fine.elements_radial * coarse_n // n), progress=progress)
    return eq, fine, coarse


def crosscheck_json(eq, fine, coarse):
    """Give the cross-check of ``eq`` against the ``fine`` and ``coarse`` meshes as JSON."""
    def rel(a, b):
        return abs(a - b) / abs(a) if a != 0.0 else float("inf")
    return {
        "pressure_kpa": eq.pressure * 1e-3,
        "force_n": eq.force,
        "fe_mid_height_mm": fine.mid_height * 1e3,
        "fe_plate_height_mm": fine.plate_height * 1e3,
        "membrane_height_mm": eq.height * 1e3,
        "membrane_plate_height_mm": eq.plate_height * 1e3,
        "relative_difference_mid": (eq.height - fine.mid_height) / fine.mid_height,
        "relative_difference_plate": (eq.plate_height - fine.plate_height) / fine.plate_height,
        "fe_force_n": fine.force,
        "fe_pole_thickness_mm": fine.pole_thickness * 1e3,
        "membrane_pole_thickness_mm": eq.membrane.thickness / eq.stretch0 ** 2 * 1e3,
        "fe_penetration_mm": fine.penetration * 1e3,
        "mesh": fine.mesh(),
        "convergence": {
            "coarse_mesh": coarse.mesh(),
            "coarse_mid_height_mm": coarse.mid_height * 1e3,
            "coarse_plate_height_mm": coarse.plate_height * 1e3,
            "mid_height_change": rel(fine.mid_height, coarse.mid_height),
            "plate_height_change": rel(fine.plate_height, coarse.plate_height),
            "order": "about first (the clamped corner): the change is about the fine mesh's "
                     "own error",
        },
        "warnings": eq.warnings,
    }
