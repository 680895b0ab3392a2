"""The inverse interpolant p0 = f(h0, F): the controller's feed-forward."""
from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np

from membrane.compile_notice import install as _install_compile_notice

from ..kernels import interpolant as kernel
from ..errors import OutOfTableError, TableMismatch  # noqa: F401

if TYPE_CHECKING:
    from membrane import Table

log = logging.getLogger("controller")
_SCALARS = (float, int, np.floating, np.integer)  # isinstance is ~20x cheaper than np.ndim


_install_compile_notice()  # its kernels say when they compile (membrane/compile_notice.py)

class ForceController:
    """Pressure that makes the membrane exert a force F on a plate at height h0.

    Built from a loaded (h0, F) -> p0 table (:func:`membrane.load_table`): a
    bicubic Hermite interpolant, monotone along h0 on every force of the grid
    (Fritsch-Carlson slopes) and smooth across. SI in, SI out.

    Parameters
    ----------
    table : membrane.Table
        kind 'inverse', every node solved (status ok or not_lifted).
    clamp : bool
        Queries outside the grid raise OutOfTableError by default; with
        clamp=True they are clamped to the grid's edge and logged (warning).
    height : "mid-surface" or "plate"
        What the queried height is: the sheet's mid-surface h0 (the table's
        axis, the default), or the plate's height above the undeformed top
        surface, as a rail or a position sensor on the plate reads it
        (Equilibrium.plate_height). A plate height is turned into h0 by the
        fixed point h0 = h_plate + offset(h0, F), the offset interpolated
        from the table's plate-height column (it changes by < 0.1 mm per mm
        of h0, so the iteration contracts by > 10x a step).
    """

    HEIGHTS = ("mid-surface", "plate")
    GRADINGS = ("uniform", "quadratic")
    PLATE_TOL = 1e-12  # m, the fixed point's step at which it stops
    PLATE_ITERATIONS = 30

    def __repr__(self) -> str:
        """Name the table and its ranges."""
        return (f"ForceController(heights {self.h_range[0] * 1e3:g}-{self.h_range[1] * 1e3:g} mm "
                f"({self.height}), forces {self.f_range[0]:g}-{self.f_range[1]:g} N "
                f"({self.grading}), clamp={self.clamp}, table={self.table.path or '(in memory)'!r})")

    def __init__(self, table: Table, clamp: bool = False, height: str = "mid-surface") -> None:
        meta = table.metadata
        if meta.get("kind") != "inverse":
            raise TableMismatch(f"{table.path or 'table'}: kind {meta.get('kind')!r}; the "
                             "controller needs an inverse (h0, F) -> p0 table")
        if meta.get("nondimensional"):
            raise TableMismatch(f"{table.path or 'table'}: a non-dimensional table; load it for "
                                "a membrane (load_table(path, membrane=Membrane(...))) to give "
                                "the controller pressures in Pa")
        status = table.frame["status"].astype(str).to_numpy()
        bad = ~np.isin(status, ("ok", "not_lifted"))
        if bad.any():
            raise TableMismatch(f"{table.path or 'table'}: {int(bad.sum())} nodes without an "
                             "equilibrium (unreachable or failed): no interpolant over them")
        forces, heights = table.axes()
        p = table.values("pressure_pa")
        self.table = table
        self.clamp = bool(clamp)
        self.clamped = 0  # queries clamped so far
        self.h_range = (float(heights[0]), float(heights[-1]))
        self.f_range = (float(forces[0]), float(forces[-1]))
        self.grading = meta.get("grid", {}).get("force", {}).get("grading", "uniform")
        if self.grading not in self.GRADINGS:
            raise TableMismatch(f"{table.path or 'table'}: force grading {self.grading!r}: "
                                f"the interpolant knows {', '.join(self.GRADINGS)}")
        self._f_max = float(forces[-1])
        axis = self._axis(forces)  # the force coordinate the grid is uniform in
        _uniform(table, "force" if self.grading == "uniform" else "sqrt(force)", axis)
        _uniform(table, "height", heights)
        dF = (axis[-1] - axis[0]) / (axis.size - 1)
        dh = (heights[-1] - heights[0]) / (heights.size - 1)
        # grid[6]: the first force cell takes the F log F form (the grid starts at
        # F = 0), in F (1) or in u = sqrt(F / F_max) (2)
        first = 0.0 if forces[0] != 0.0 else (1.0 if self.grading == "uniform" else 2.0)
        self._grid = np.array([axis[0], dF, forces.size, heights[0], dh, heights.size, first])
        self._coeff, self._first = _surface(p, dF, dh, first == 2.0)
        if height not in self.HEIGHTS:
            raise TableMismatch(f"height = {height!r}: one of {', '.join(self.HEIGHTS)}")
        self.height = height
        self.query_range = self.h_range
        if height == "plate":
            offset = table.values("height_m") - table.values("plate_height_m")
            self._off_coeff, self._off_first = _surface(offset, dF, dh, first == 2.0)
            # plate heights every force's column reaches
            top = table.values("plate_height_m")[:, -1]
            self.query_range = (self.h_range[0], float(np.min(top)))

    def _axis(self, force):
        """Return the grid's force coordinate: F, or u = sqrt(F / F_max) (graded)."""
        if self.grading == "uniform":
            return force
        if isinstance(force, _SCALARS):
            return math.sqrt(force / self._f_max)
        return np.sqrt(np.asarray(force) / self._f_max)

    # ------------------------------------------------------------ queries
    def _check(self, name, value, lo, hi, unit):
        if lo <= value <= hi:
            return value
        if math.isnan(value):
            raise OutOfTableError(f"{name} = nan {unit}: not a number")
        if not self.clamp:
            raise OutOfTableError(f"{name} = {value!r} {unit} is outside the table "
                                  f"[{lo:g}, {hi:g}] {unit}")
        self.clamped += 1
        clamped = min(max(value, lo), hi)
        log.warning("clamped %s = %r %s to the table edge %r", name, value, unit, clamped)
        return clamped

    def mid_surface(self, plate_height: float, force: float) -> float:
        """h0 (m) of the state whose plate is at plate_height (m) under force (N).

        Both inside the table (scalars).
        """
        h = plate_height
        for _ in range(self.PLATE_ITERATIONS):
            h_new = plate_height + kernel.evaluate(self._off_coeff, self._off_first, self._grid,
                                                    min(h, self.h_range[1]), self._axis(force))
            if abs(h_new - h) <= self.PLATE_TOL:
                return h_new
            h = h_new
        raise OutOfTableError(f"plate height {plate_height!r} m at {force!r} N: the "
                              "mid-surface height did not settle (the table's plate column "
                              "is not a contraction there)")

    def pressure(self, height: float | np.ndarray,
                 force: float | np.ndarray) -> float | np.ndarray:
        """Return the pressure that makes the sheet exert a force at a height.

        Parameters
        ----------
        height : float or array_like
            m: the plate's h0, or the plate's height with height="plate".
        force : float or array_like
            N, broadcast against height.

        Returns
        -------
        float or numpy.ndarray
            p0 in Pa, of the broadcast shape.

        Raises
        ------
        OutOfTableError
            A query outside the table's grid (unless clamp=True).

        Examples
        --------
        >>> from membrane import load_table
        >>> from membrane_actuator.data_paths import find
        >>> from controller import ForceController
        >>> round(ForceController(load_table(find("default", "tables"))).pressure(0.010, 1.0))
        9088
        """
        if self.height == "plate":
            return self._pressure_at_plate(height, force)
        if isinstance(height, _SCALARS) and isinstance(force, _SCALARS):
            h = self._check("height", float(height), *self.h_range, "m")
            f = self._check("force", float(force), *self.f_range, "N")
            return kernel.evaluate(self._coeff, self._first, self._grid, h, self._axis(f))
        hs, fs = np.broadcast_arrays(np.asarray(height, dtype=float),
                                     np.asarray(force, dtype=float))
        shape = hs.shape
        hs = np.ascontiguousarray(hs.ravel())
        fs = np.ascontiguousarray(fs.ravel())
        hs = self._check_array("height", hs, *self.h_range, "m")
        fs = self._check_array("force", fs, *self.f_range, "N")
        out = np.empty(hs.size)
        kernel.evaluate_many(self._coeff, self._first, self._grid, hs,
                              np.ascontiguousarray(self._axis(fs)), out)
        return out.reshape(shape)

    def force_at(self, height: float, pressure: float) -> float:
        """N, the force the table puts at ``height`` (m, inside it) and ``pressure`` (Pa).

        The inverse of :meth:`pressure` in F, by a compiled bisection: the table's end forces
        where the pressure lies beyond them (what a rig's model check asks of every reading).
        """
        if self.height != "mid-surface":
            raise TableMismatch("force_at: on mid-surface heights (height='mid-surface')")
        return kernel.force_at(self._coeff, self._first, self._grid, float(height),
                               float(pressure), *self.f_range, self._f_max,
                               self.grading == "quadratic")

    def height_at(self, pressure: float, force: float) -> float:
        """m, the height at which the table puts ``force`` (N, inside it) at ``pressure`` (Pa).

        The inverse of :meth:`pressure` in h, by a compiled bisection (the table's end heights
        where the pressure lies beyond them).
        """
        if self.height != "mid-surface":
            raise TableMismatch("height_at: on mid-surface heights (height='mid-surface')")
        return kernel.height_at(self._coeff, self._first, self._grid, self._axis(float(force)),
                                float(pressure), *self.h_range)

    def _pressure_at_plate(self, height, force):
        hs, fs = np.broadcast_arrays(np.asarray(height, dtype=float),
                                     np.asarray(force, dtype=float))
        out = np.empty(hs.shape)
        for i, (hp, f) in enumerate(zip(hs.ravel(), fs.ravel())):
            hp = self._check("plate height", float(hp), *self.query_range, "m")
            f = self._check("force", float(f), *self.f_range, "N")
            h = min(self.mid_surface(hp, f), self.h_range[1])
            out.flat[i] = kernel.evaluate(self._coeff, self._first, self._grid, h, self._axis(f))
        return float(out) if out.ndim == 0 else out

    def _check_array(self, name, values, lo, hi, unit):
        bad = ~((values >= lo) & (values <= hi))
        if not bad.any():
            return values
        if np.isnan(values).any():
            raise OutOfTableError(f"{name}: NaN among the queries")
        if not self.clamp:
            worst = values[bad][np.argmax(np.abs(values[bad] - (lo + hi) / 2))]
            raise OutOfTableError(f"{name}: {int(bad.sum())} queries outside the table "
                                  f"[{lo:g}, {hi:g}] {unit}, e.g. {worst!r}")
        self.clamped += int(bad.sum())
        log.warning("clamped %d %s queries to the table [%g, %g] %s", int(bad.sum()), name,
                    lo, hi, unit)
        return np.clip(values, lo, hi)


def _surface(values, dF, dh, graded):
    """Return the interpolant's coefficients of one column of node values.

    The bicubic cells and the F log F first cell.
    """
    return (kernel.bicubic_coefficients(values, dF, dh),
            kernel.first_cell_coefficients(values, dF, dh, graded=graded))


def _uniform(table, name, values):
    """Check the grid is uniform in the coordinate the lookup assumes."""
    step = np.diff(values)
    if not np.allclose(step, step[0], rtol=1e-9, atol=1e-15 * abs(values[-1])):
        raise TableMismatch(f"{table.path or 'table'}: its {name} axis is not uniform (steps "
                            f"{step.min():.6g} to {step.max():.6g}): not a grid the interpolant "
                            "understands")
