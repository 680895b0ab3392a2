"""Dense lookup tables: generation, Parquet storage with metadata, loading.

Two kinds, both on a rectangular grid with force as the outer axis:

- ``inverse``: (h0, F) -> p0, the table the controller inverts;
- ``forward``: (p0, F) -> h0, the surface of the paper's Fig. 6b.

Every node is solved directly to the solver tolerance (the cold-start surface,
or continuation along each column of fixed force, only supplies the starting
point, see :mod:`membrane.kernels.tables`). Generation runs in chunks of columns with a
checkpoint folder, so a killed run resumes without losing a finished chunk and
produces a table identical to an uninterrupted run. Files are written
atomically and carry their own description and a content hash, which
:func:`load_table` checks.
"""
from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import subprocess
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .kernels import status as S
from .kernels import tables as T
from .compile_notice import compiling
from .checkpoint import MARKER, Checkpoint
from ._version import __version__
from .io import atomic_write
from .limits import F_MAX, H_MAX, P_MAX, check_memory
from .errors import InvalidInputError, MembraneError, SolverError
from .contact import contact_from_metadata
from .materials import material_from_metadata
from .model import Membrane
from .validity import table_summary

FORMAT = "membrane-table"
FORMAT_VERSION = 3  # 2: the metadata carries its own hash; 3: a plate-height column
# version 1 files: the data are checked, the metadata cannot be; versions 1
# and 2 gain the plate-height column on loading (from stretch0, as written)
READABLE_VERSIONS = (1, 2, 3)
METADATA_KEY = b"membrane_table"
STATUS_NAMES = ("ok", "not_lifted", "unreachable", "failed")
COLUMNS = ("height_m", "force_n", "pressure_pa", "stretch0", "contact_radius_m",
           "contact_radius_deformed_m", "volume_m3", "plate_height_m", "status", "iterations")
# non-dimensional tables: lengths / r0, pressure P = p r0 / (2 h C1),
# force f = F / (2 h C1 r0), volume / r0^3
NONDIM_COLUMNS = ("height_nd", "force_nd", "pressure_nd", "stretch0", "contact_radius_nd",
                  "contact_radius_deformed_nd", "volume_nd", "plate_height_nd", "status",
                  "iterations")
FLOAT_COLUMNS = 8
PLATE_COLUMN = 7  # its index: versions 1 and 2 had the columns without it
DEFAULT_CHUNK_COLUMNS = 8
# the force axis: uniform, or graded towards F = 0 as F_k = F_max (k/(n-1))^2,
# whose inverse u = sqrt(F / F_max) is uniform (so a lookup stays O(1)); near
# F = 0 p rises like F log(1/F), and the graded axis puts nodes there
GRADINGS = ("uniform", "quadratic")
DEFAULT_F_GRADING = "quadratic"
DEFAULT_INVERSE = dict(h_max=0.020, h_count=201, f_max=4.0, f_count=161)
DEFAULT_FORWARD = dict(p_max=15e3, p_count=151, f_max=4.0, f_count=161)
# the source tree this package runs from, for a table's provenance (the git
# commit that made it); None when installed from a wheel
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FROM_CHECKOUT = os.path.exists(os.path.join(ROOT, "pyproject.toml"))


class TableError(MembraneError):
    """A table file that is damaged, truncated, changed or does not fit."""


@dataclass
class Table:
    """A loaded lookup table (:func:`load_table` makes one from a file).

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per node of the (force, height or pressure) grid.
    metadata : dict
        The membrane, the grid, the solver's tolerance and the generator's
        version, as the file stores them.
    path : str
        The file it was read from ("" for a table made in memory).
    """

    frame: pd.DataFrame
    metadata: dict
    path: str = ""

    def _summary(self) -> list[tuple[str, str]]:
        from .materials import material_from_metadata
        meta, m, g = self.metadata, self.metadata["membrane"], self.metadata["grid"]
        inner = g["inner"]
        return [("kind", meta["kind"] + (" (non-dimensional)" if meta.get("nondimensional")
                                         else "")),
                ("membrane", f"r0 = {m['radius_m'] * 1e3:g} mm, h = {m['thickness_m'] * 1e3:g} "
                             f"mm, {material_from_metadata(m).describe()}"),
                ("grid", f"{g['force']['count']} forces 0-{g['force']['max']:g} N x "
                         f"{inner['count']} {inner['name']}s 0-{inner['max']:g} {inner['unit']}"),
                ("path", self.path or "(in memory)")]

    def __repr__(self) -> str:
        """Name the table's kind, grid and membrane."""
        return "Table(" + ", ".join(v for _, v in self._summary()) + ")"

    def _repr_html_(self) -> str:
        import html
        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
                       for k, v in self._summary())
        return f"<table><caption>membrane.Table</caption>{rows}</table>"

    @property
    def kind(self) -> str:
        """"inverse" (pressure by force and height) or "forward" (by force and pressure)."""
        return self.metadata["kind"]

    @property
    def shape(self) -> tuple[int, int]:
        """(number of forces, number of heights or pressures)."""
        g = self.metadata["grid"]
        return g["force"]["count"], g["inner"]["count"]

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the grid's axes.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            The forces (N) and the inner axis (heights in m for an inverse
            table, pressures in Pa for a forward one), in the frame's units.
        """
        col_f, col_i = self.frame.columns[1], self.frame.columns[0 if self.kind == "inverse" else 2]
        n_f, n_i = self.shape
        return (self.frame[col_f].to_numpy()[::n_i].copy(),
                self.frame[col_i].to_numpy()[:n_i].copy())

    def values(self, column: str) -> np.ndarray:
        """Return a column of the frame on the grid.

        Parameters
        ----------
        column : str
            A column of the frame, e.g. ``"pressure_pa"``.

        Returns
        -------
        numpy.ndarray
            Of shape :attr:`shape`, (forces, inner axis).

        Examples
        --------
        >>> from membrane import load_table
        >>> from membrane_actuator.data_paths import find
        >>> load_table(find("default", "tables")).values("pressure_pa").shape
        (161, 201)
        """
        return self.frame[column].to_numpy().reshape(self.shape)


# ------------------------------------------------------------------ generation
def _checked_grid(kind, spec):
    def positive(name: str, value, unit: str):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InvalidInputError(f"{name} = {value!r} {unit}: must be finite and > 0")

    def count(name: str, value):
        if not (isinstance(value, (int, np.integer)) and value >= 2):
            raise InvalidInputError(f"{name} = {value!r}: need at least 2 nodes")

    positive("f_max", spec["f_max"], "N")
    count("f_count", spec["f_count"])
    if kind == "inverse":
        positive("h_max", spec["h_max"], "m")
        count("h_count", spec["h_count"])
    elif kind == "forward":
        positive("p_max", spec["p_max"], "Pa")
        count("p_count", spec["p_count"])
    else:
        raise InvalidInputError(f"kind = {kind!r}: must be 'inverse' or 'forward'")


GRID_MIN = 1e-12  # the largest value of an axis, at least this many of the membrane's scales
NODES_MAX = 20_000_000  # a documented limit (about 7 min on 2 cores); allow_large lifts it
BYTES_PER_NODE = 400  # kernel outputs, the frame and its Parquet copy (measured ~300)


def _checked_range(kind, spec, membrane):
    """Axes inside the model's working range (membrane/limits.py), and a grid the machine can hold."""
    f_nd = spec["f_max"] / membrane.force_scale
    if kind == "inverse":
        inner_nd, name, unit, bound = spec["h_max"] / membrane.radius, "h_max", "m", H_MAX
    else:
        inner_nd, name, unit, bound = spec["p_max"] / membrane.pressure_scale, "p_max", "Pa", \
            P_MAX
    for label, value, nd, top, scale_name in (
            ("f_max", spec["f_max"], f_nd, F_MAX, "2 h C1 r0"),
            (name, spec[name], inner_nd, bound, "r0" if kind == "inverse" else "2 h C1 / r0")):
        if not GRID_MIN <= nd <= top:
            raise InvalidInputError(
                f"{label} = {value!r} {'N' if label == 'f_max' else unit}: {nd:.3g} times the "
                f"membrane's scale {scale_name}, outside the working range [{GRID_MIN:g}, "
                f"{top:g}] of the model")
    check_memory(f"a table of {spec['f_count']} x {spec[name[0] + '_count']} nodes",
                 spec["f_count"] * spec[name[0] + "_count"] * BYTES_PER_NODE)


def table_spec(membrane, kind: str = "inverse", nondim: bool = False, f_grading=DEFAULT_F_GRADING,
               **grid):
    """Return the full description of a table to generate (what metadata records).

    f_grading: 'quadratic' (the default: nodes graded towards F = 0) or 'uniform'.
    """
    defaults = DEFAULT_INVERSE if kind == "inverse" else DEFAULT_FORWARD
    spec = dict(defaults)
    spec.update({k: v for k, v in grid.items() if v is not None})
    _checked_grid(kind, spec)
    if f_grading not in GRADINGS:
        raise InvalidInputError(f"f_grading = {f_grading!r}: one of {', '.join(GRADINGS)}")
    _checked_range(kind, spec, membrane)
    inner = ("height", spec["h_max"], spec["h_count"], "m") if kind == "inverse" else \
        ("pressure", spec["p_max"], spec["p_count"], "Pa")
    return {
        "kind": kind,
        "nondimensional": bool(nondim),
        "membrane": membrane_metadata(membrane),
        "grid": {"force": {"min": 0.0, "max": float(spec["f_max"]), "count": int(spec["f_count"]),
                           "unit": "N", "grading": f_grading},
                 "inner": {"name": inner[0], "min": 0.0, "max": float(inner[1]),
                           "count": int(inner[2]), "unit": inner[3]}},
        "solver": {"rtol": membrane.rtol, "method": "Dormand-Prince 5(4) shooting along "
                   "each column of fixed force: Newton on both unknowns from the cold-start "
                   "surface where it serves, else continuation"},
    }


def membrane_metadata(membrane):
    """Return the membrane as table metadata.

    Geometry, the material's own record (the material interface) and the contact law.
    """
    return {"radius_m": membrane.radius, "thickness_m": membrane.thickness,
            **membrane.material.metadata(), "contact": membrane.contact.metadata()}


def _inner_scale(kind, membrane):
    """SI units per non-dimensional unit of the inner axis.

    R0 for heights, 2 h C1 / r0 for pressures.
    """
    return membrane.radius if kind == "inverse" else membrane.pressure_scale




def force_axis(force_grid):
    """Return the force nodes of a metadata grid entry.

    Return the force nodes of a metadata grid entry (no 'grading': uniform, as every table
    before the graded axis).
    """
    grading = force_grid.get("grading", "uniform")
    u = np.linspace(0.0, 1.0, force_grid["count"])
    if grading == "uniform":
        return force_grid["max"] * u
    if grading == "quadratic":
        return force_grid["max"] * u * u
    raise InvalidInputError(f"force grading {grading!r}: one of {', '.join(GRADINGS)}")


def _si_axes(spec):
    g = spec["grid"]
    return (force_axis(g["force"]),
            np.linspace(0.0, g["inner"]["max"], g["inner"]["count"]))


def _grid_axes(spec, membrane):
    """Non-dimensional axes (forces, inner) of a spec."""
    forces, inner = _si_axes(spec)
    return forces / membrane.force_scale, inner / _inner_scale(spec["kind"], membrane)


def remove_checkpoint(folder) -> None:
    """Remove a finished run's checkpoint: only what this program put there."""
    marker = os.path.join(folder, MARKER)
    if os.path.exists(marker):
        Checkpoint(folder, "", Checkpoint._read_marker(marker)).remove()


_threads = [1]  # the columns' threads (generate's workers, at most the cores)


def _set_workers(workers):
    import numba
    available = numba.config.NUMBA_NUM_THREADS  # (numba's count of the cores; no thread started)
    if workers is None:
        workers = available
    if not (isinstance(workers, (int, np.integer)) and workers >= 1):
        raise InvalidInputError(f"workers = {workers!r}: must be an integer >= 1")
    _threads[0] = min(int(workers), available)
    return _threads[0]


def generate(membrane, kind: str = "inverse", nondim: bool = False, workers=None, checkpoint=None,
             resume: bool = False, chunk_columns=DEFAULT_CHUNK_COLUMNS, progress=None, notes=None,
             protect=(), **grid):
    """Solve every node of a table; returns (frame, spec, seconds, reused chunks).

    grid: h_max (m), h_count, f_max (N), f_count for kind 'inverse';
    p_max (Pa), p_count, f_max, f_count for 'forward'. checkpoint: folder for
    finished chunks (membrane/checkpoint.py; kept until the caller removes it
    with remove_checkpoint); resume: reuse the whole chunks already there.
    protect: paths (the output) the checkpoint folder must not hold. notes: a
    list that hears of damaged chunks recomputed. progress: show a bar
    (default: when stderr is a terminal).
    """
    spec = table_spec(membrane, kind, nondim, **grid)
    if not (isinstance(chunk_columns, (int, np.integer)) and chunk_columns >= 1):
        raise InvalidInputError(f"chunk_columns = {chunk_columns!r}: must be an integer >= 1")
    store = None
    if checkpoint:  # checked before any work starts
        store = Checkpoint.prepare(checkpoint, dict(spec, chunk_columns=int(chunk_columns)),
                                   resume, protect=protect)
    _set_workers(workers)
    forces, inner = _grid_axes(spec, membrane)
    # the cold-start surface an inverse table's columns start from, and the load from which
    # it does not serve (Membrane._inverse_surface_below); (None, 0): continuation throughout
    route = membrane._inverse_surface_below() if kind == "inverse" else (None, 0.0)
    with compiling(_compile_label(kind, forces, route), membrane._laws):
        n_f, n_i = forces.size, inner.size
        t0 = time.perf_counter()
        seeds = _continuation_seeds(kind, forces, inner, membrane, route)
        out = np.empty((n_f, n_i, T.N_OUT))
        status = np.empty((n_f, n_i), np.int64)
        chunks = [(a, min(a + chunk_columns, n_f)) for a in range(0, n_f, chunk_columns)]
        from .progress import bar as progress_bar
        bar = progress_bar(n_f * n_i, "node", progress)
        reused = 0
        for k, (a, b) in enumerate(chunks):
            done = None
            if store is not None and resume:
                done_out, done_status, note = store.load(k, out[a:b].shape, status[a:b].shape)
                if note and notes is not None:
                    notes.append(note)
                done = None if done_out is None else (done_out, done_status)
            if done is not None:
                out[a:b], status[a:b] = done
                reused += 1
            else:
                _solve_chunk(kind, forces[a:b], inner, membrane, route,
                             [x[a:b] for x in seeds], out[a:b], status[a:b])
                if store is not None:
                    store.save(k, out[a:b], status[a:b])
            bar.update((b - a) * n_i)
    bar.close()
    seconds = time.perf_counter() - t0
    return _frame(out, status, forces, inner, kind, nondim, membrane), spec, seconds, reused


def node_status_index(codes, kind: str, sticks: bool = False):
    """Index into STATUS_NAMES of the kernels' node codes (kernels/status.py).

    A height out of reach is 'unreachable' in an inverse table; every other failure (and any in
    a forward table) is 'failed'. sticks (friction at the plate): a node whose search found no
    state above the smallest stretch has no full-slip state (the disc sticks), 'unreachable'
    too. (_frame also marks 'unreachable' a node past the material's locking.)
    """
    index = np.full(codes.shape, STATUS_NAMES.index("failed"), np.int64)
    index[codes == S.OK] = STATUS_NAMES.index("ok")
    index[codes == S.NOT_LIFTED] = STATUS_NAMES.index("not_lifted")
    if kind == "inverse":
        index[codes == S.NO_EQUILIBRIUM] = STATUS_NAMES.index("unreachable")
    if sticks:
        index[codes == S.UNRESOLVED] = STATUS_NAMES.index("unreachable")
    return index


def _compile_label(kind, forces, route) -> str:
    """Say which columns' kernels a table compiles (compile_notice.ESTIMATE_S has each's time)."""
    if kind == "forward":
        return "a forward table's columns"
    surf, heavy = route
    if surf is not None and forces.max() < heavy:
        return "a table's columns"
    return "a table's columns by continuation"


def _continuation_seeds(kind, forces, inner, membrane, route):
    """Give an inverse table's column seeds (u, v, Jacobian, code) for continuation.

    Made in force order over the columns the cold-start surface does not serve
    (``route``; all of them where it does not apply),
    each from its neighbour, before any chunk is solved, so a table's nodes do not
    depend on its chunks or the thread count. The others' are marked NOT_CONVERGED.
    """
    n_f, n_i = forces.size, inner.size
    seeds = [np.zeros(n_f), np.zeros(n_f), np.zeros((n_f, 2, 2)),
             np.full(n_f, S.NOT_CONVERGED, np.int64)]
    if kind != "inverse":
        return seeds
    surf, heavy = route
    rest = np.flatnonzero(forces >= heavy) if surf is not None else np.arange(n_f)
    if rest.size:
        part = [x[rest] for x in seeds]
        T.inverse_seeds(forces[rest], inner[1] if n_i > 1 else inner[0], membrane.kernels.mat,
                        membrane.kernels.contact, membrane.rtol, *part)
        for x, y in zip(seeds, part):
            x[rest] = y
    return seeds


def _solve_chunk(kind, forces, inner, membrane, route, seeds, out, status):
    try:
        if kind == "inverse":
            _inverse_chunk(forces, inner, membrane, route, seeds, out, status)
        else:
            mat, contact, rtol = membrane.kernels.mat, membrane.kernels.contact, membrane.rtol
            guess = membrane.kernels.guess
            _by_column(lambda j: T.forward_column(forces[j], inner, mat, contact, guess, rtol,
                                                  out[j], status[j]), forces.size)
    except ArithmeticError as exc:  # a degenerate shot inside a compiled column
        raise SolverError(f"table columns at forces {forces[0] * membrane.force_scale:.6g} to "
                          f"{forces[-1] * membrane.force_scale:.6g} N: the shooting failed "
                          f"({type(exc).__name__})") from None


def _by_column(solve, n):
    """Run ``solve(j)`` for every column j < n on the table's threads.

    The column kernels release the GIL (nogil), so the threads run them side by side; each
    column depends on its own inputs alone, so the table is the same on any number of
    threads. An exception (a column's ArithmeticError, Ctrl-C) cancels the columns not yet
    started.
    """
    threads = min(_threads[0], n)
    if threads <= 1:
        for j in range(n):
            solve(j)
        return
    from concurrent.futures import ThreadPoolExecutor
    pool = ThreadPoolExecutor(threads, thread_name_prefix="table-column")
    try:
        for done in [pool.submit(solve, j) for j in range(n)]:
            done.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _inverse_chunk(forces, inner, membrane, route, seeds, out, status):
    """Fill an inverse table's columns, from the cold-start surface where it serves.

    Else by continuation from the column's seed (_continuation_seeds). A column the
    surface's route leaves at any node is solved again by continuation from a seed of its
    own, so that it too depends on nothing but its force.
    """
    mat, contact, rtol = membrane.kernels.mat, membrane.kernels.contact, membrane.rtol
    surf, heavy = route
    light = np.flatnonzero(forces < heavy) if surf is not None else np.empty(0, np.int64)
    again = np.ones(forces.size, bool)
    if light.size:
        part_out = np.empty((light.size,) + out.shape[1:])
        part_status = np.empty((light.size,) + status.shape[1:], np.int64)
        fl = forces[light]
        _by_column(lambda j: T.surface_column(fl[j], inner, surf, mat, contact, rtol,
                                              part_out[j], part_status[j]), fl.size)
        out[light], status[light] = part_out, part_status
        again[light] = (part_status == S.NOT_CONVERGED).any(axis=1)
    rest = np.flatnonzero(again)
    if not rest.size:
        return
    part = [x[rest] for x in seeds]
    first = inner[1] if inner.size > 1 else inner[0]
    for k in np.flatnonzero(forces[rest] < heavy) if surf is not None else ():
        one = [x[k:k + 1] for x in part]  # (views: inverse_seeds fills them in place)
        T.inverse_seeds(forces[rest][k:k + 1], first, mat, contact, rtol, *one)
    part_out = np.empty((rest.size,) + out.shape[1:])
    part_status = np.empty((rest.size,) + status.shape[1:], np.int64)
    fr, (seed_u, seed_v, seed_jac, seed_code) = forces[rest], part
    _by_column(lambda j: T.inverse_column(fr[j], inner, seed_u[j], seed_v[j], seed_jac[j],
                                          seed_code[j], mat, contact, rtol, part_out[j],
                                          part_status[j]), fr.size)
    out[rest], status[rest] = part_out, part_status


def _frame(out, status, forces, inner, kind, nondim, membrane):
    n_f, n_i = status.shape
    force = np.repeat(forces, n_i)
    if kind == "inverse":
        height = np.tile(inner, n_f)
        pressure = out[:, :, T.O_PRESSURE].ravel()
    else:
        pressure = np.tile(inner, n_f)
        height = out[:, :, T.O_HEIGHT].ravel()
    friction = membrane.contact.has_friction
    st = node_status_index(status.ravel(), kind, sticks=friction)
    limit = membrane.material.limit_stretch
    if limit is not None:  # past a Gent sheet's locking: no state of the material
        locked = (st == STATUS_NAMES.index("ok")) & (1.0 + out[:, :, T.O_DELTA].ravel() >= limit)
        st[locked] = STATUS_NAMES.index("unreachable")
    if membrane.contact.rests_on_stop:
        pressure, height = _bonded_rest(st, pressure, height, force, kind, membrane)
    bad = st >= STATUS_NAMES.index("unreachable")
    nd = {
        "height": np.where(bad, np.nan, height) if kind == "forward" else height,
        "force": force,
        "pressure": pressure if kind == "forward" else np.where(bad, np.nan, pressure),
        "stretch0": 1.0 + out[:, :, T.O_DELTA].ravel(),
        "contact": out[:, :, T.O_XG].ravel(),
        "contact_deformed": out[:, :, T.O_RHOG].ravel(),
        "volume": out[:, :, T.O_VOLUME].ravel(),
    }
    for key in ("stretch0", "contact", "contact_deformed", "volume"):
        nd[key] = np.where(bad, np.nan, nd[key])
    iterations = np.where(bad, 0, out[:, :, T.O_SHOTS].ravel()).astype(np.int64)
    no_contact = force == 0.0
    nd["contact"] = np.where(no_contact & ~bad, 0.0, nd["contact"])
    nd["contact_deformed"] = np.where(no_contact & ~bad, 0.0, nd["contact_deformed"])
    status_col = pd.Categorical.from_codes(st, categories=list(STATUS_NAMES))
    nd["plate"] = nd["height"] - _plate_offsets_nd(membrane, nd["pressure"], nd["stretch0"],
                                                   nd["contact_deformed"], nd["height"])
    if nondim:
        data = [nd["height"], nd["force"], nd["pressure"], nd["stretch0"], nd["contact"],
                nd["contact_deformed"], nd["volume"], nd["plate"]]
        names = NONDIM_COLUMNS
    else:
        r0 = membrane.radius
        data = [nd["height"] * r0, nd["force"] * membrane.force_scale,
                nd["pressure"] * membrane.pressure_scale, nd["stretch0"], nd["contact"] * r0,
                nd["contact_deformed"] * r0, nd["volume"] * r0 ** 3, nd["plate"] * r0]
        names = COLUMNS
    frame = pd.DataFrame({n: d for n, d in zip(names[:FLOAT_COLUMNS], data)})
    frame["status"] = status_col
    frame["iterations"] = iterations
    return frame


def _plate_offsets_nd(membrane, pressure_nd, stretch0, rho_g_nd, height_nd):
    """Give the mid-surface minus the plate height, over r0, at each node.

    Mid-surface minus plate height / r0 at each node (0 where not lifted: the flat sheet's top
    surface is where it started).
    """
    off = membrane.plate_offsets(pressure_nd, np.asarray(stretch0) - 1.0, rho_g_nd)
    return np.where(np.asarray(height_nd) > 0.0, off / membrane.radius, 0.0)


def with_plate_column(frame, membrane, nondim):
    """Return a version 1 or 2 frame with the plate-height column inserted."""
    names = NONDIM_COLUMNS if nondim else COLUMNS
    r0 = 1.0 if nondim else membrane.radius
    p_scale = 1.0 if nondim else membrane.pressure_scale
    plate = frame[names[0]] - r0 * _plate_offsets_nd(
        membrane, frame[names[2]].to_numpy() / p_scale, frame["stretch0"].to_numpy(),
        frame[names[5]].to_numpy() / r0, frame[names[0]].to_numpy())
    out = frame.copy()
    out.insert(PLATE_COLUMN, names[PLATE_COLUMN], plate.to_numpy(np.float64))
    return out


def _bonded_rest(st, pressure, height, force, kind, membrane):
    """Rest a bonded disc on its stop until its lift-off pressure.

    Return a bonded disc rests on its stop at the clamp plane until its lift-off pressure
    (Membrane.lift_pressure, above p_min), where the compiled columns know only p_min: an
    inverse table's h0 = 0 nodes get the lift-off pressure, a forward table's nodes whose free
    disc hangs at or below the clamp plane are not lifted, at h0 = 0.
    """
    ok, rest = STATUS_NAMES.index("ok"), STATUS_NAMES.index("not_lifted")
    pressure, height = pressure.copy(), height.copy()
    if kind == "inverse":
        for i in np.flatnonzero(st == rest):
            f = force[i]
            pressure[i] = membrane.lift_pressure(f * membrane.force_scale) / membrane.pressure_scale
    else:
        hanging = (st == ok) & (height <= 0.0)
        st[hanging] = rest
        height[hanging | (st == rest)] = 0.0
    return pressure, height


def content_hash(frame):
    """SHA-256 of the table's content.

    Column names, float bytes (little endian), status names and iteration counts, in row order.
    """
    h = hashlib.sha256()
    floats = FLOAT_COLUMNS - (frame.columns[PLATE_COLUMN] == "status")  # a version 1, 2 frame
    for name in frame.columns[:floats]:
        h.update(name.encode())
        h.update(np.ascontiguousarray(frame[name].to_numpy(np.float64)).astype("<f8").tobytes())
    h.update(b"status")
    h.update("\n".join(_status_names(frame["status"])).encode())
    h.update(b"iterations")
    h.update(frame["iterations"].to_numpy(np.int64).astype("<i8").tobytes())
    return h.hexdigest()


def _status_column(path, column):
    """Give a table's status column as categories in STATUS_NAMES' order, or refuse it.

    Read as a dictionary it is checked and recoded by category; anything else (a missing
    value, a column not kept as strings), value by value.
    """
    if isinstance(column.dtype, pd.CategoricalDtype) and not column.isna().any():
        names = [str(c) for c in column.cat.categories]
        if set(names) <= set(STATUS_NAMES):
            recode = np.array([STATUS_NAMES.index(n) for n in names], dtype=np.int64)
            return pd.Categorical.from_codes(recode[column.cat.codes.to_numpy()],
                                             categories=list(STATUS_NAMES))
    values = column.astype(str)
    if not set(values) <= set(STATUS_NAMES):
        raise TableError(f"{path}: unknown status values in column status")
    return pd.Categorical(values, categories=list(STATUS_NAMES))


def _status_names(column):
    """Give a status column's values as a list of str, in row order.

    A categorical one through its codes, once per category rather than per row (a table's
    64 000-odd nodes took 0.05 s element by element); the same strings either way.
    """
    if isinstance(column.dtype, pd.CategoricalDtype):
        codes = column.cat.codes.to_numpy()
        if codes.size and codes.min() >= 0:  # (a missing value: its own str, below)
            names = np.array([str(c) for c in column.cat.categories], dtype=object)
            return names[codes].tolist()
    return list(column.astype(str))


def metadata_hash(meta):
    """SHA-256 of the metadata (everything but this hash itself) as canonical JSON.

    A changed radius, tolerance or grid is as detectable as changed data.
    """
    rest = {k: v for k, v in meta.items() if k != "metadata_sha256"}
    return hashlib.sha256(json.dumps(rest, sort_keys=True, separators=(",", ":"))
                          .encode()).hexdigest()


def status_counts(frame):
    """Give how many nodes of ``frame`` have each status."""
    counts = frame["status"].value_counts()
    return {name: int(counts.get(name, 0)) for name in STATUS_NAMES}


def _source_commit():
    if not FROM_CHECKOUT:
        return None
    try:
        out = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        if out.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", "membrane"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def write_table(frame: pd.DataFrame, spec: dict, path: str | os.PathLike,
                seconds: float | None = None) -> dict:
    """Write the frame and its metadata to a Parquet file, atomically."""
    meta = dict(spec)
    meta.update({
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "columns": list(frame.columns), "rows": int(len(frame)),
        "status_counts": status_counts(frame),
        "thick_sheet": table_summary(frame, spec["membrane"]["radius_m"],
                                     spec["membrane"]["thickness_m"], spec["nondimensional"]),
        "package_version": __version__, "source_commit": _source_commit(),
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "generation_seconds": None if seconds is None else round(seconds, 3),
        "content_sha256": content_hash(frame),
    })
    meta["metadata_sha256"] = metadata_hash(meta)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           METADATA_KEY: json.dumps(meta).encode()})
    atomic_write(path, lambda tmp: pq.write_table(table, tmp), suffix=".parquet")
    return meta


# --------------------------------------------------------------------- loading
def read_metadata(path):
    """Return the table's metadata dict, checking only that the file is a table."""
    try:
        schema = pq.read_schema(path)
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except Exception as exc:  # a damaged footer fails in Arrow, or as an OSError
        raise TableError(f"{path}: not a readable Parquet file (damaged or truncated): "
                         f"{type(exc).__name__}: {exc}") from None
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise TableError(f"{path}: a Parquet file without membrane-table metadata")
    try:
        meta = json.loads(raw)  # bytes: a bad UTF-8 sequence is a ValueError too
    except ValueError:
        raise TableError(f"{path}: its membrane-table metadata is not valid JSON") from None
    if not isinstance(meta, dict):
        raise TableError(f"{path}: its membrane-table metadata is not a JSON object")
    if meta.get("format") != FORMAT or meta.get("format_version") not in READABLE_VERSIONS:
        raise TableError(f"{path}: format {meta.get('format')!r} version "
                         f"{meta.get('format_version')!r}, expected {FORMAT!r} {FORMAT_VERSION}")
    if meta["format_version"] >= 2 and meta.get("metadata_sha256") != metadata_hash(meta):
        raise TableError(f"{path}: its metadata do not match their recorded hash: the "
                         "description (membrane, grid, tolerance) was changed or damaged")
    try:
        _check_structure(meta)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise TableError(f"{path}: damaged membrane-table metadata "
                         f"({type(exc).__name__}: {exc})") from None
    return meta


def _check_structure(meta):
    """Return the metadata fields the loader relies on, with their types."""
    def number(value, positive: bool = True):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or (positive and value <= 0):
            raise ValueError(f"{value!r} is not a {'positive ' if positive else ''}number")
    if meta["kind"] not in ("inverse", "forward") or not isinstance(meta["nondimensional"],
                                                                      bool):
        raise ValueError(f"kind {meta['kind']!r}")
    m = meta["membrane"]
    number(m["radius_m"])
    number(m["thickness_m"])
    if meta["grid"]["force"].get("grading", "uniform") not in GRADINGS:
        raise ValueError(f"force grading {meta['grid']['force']['grading']!r} is not one of "
                         f"{GRADINGS}")
    for axis in ("force", "inner"):
        g = meta["grid"][axis]
        number(g["max"])
        if isinstance(g["count"], bool) or not isinstance(g["count"], int) or g["count"] < 2:
            raise ValueError(f"grid {axis} count {g['count']!r}")
    number(meta["solver"]["rtol"])
    if not isinstance(meta["content_sha256"], str):
        raise ValueError("content_sha256")
    material_from_metadata(m)
    contact_from_metadata(m.get("contact"))


def _check_grid(path, frame, meta):
    g = meta["grid"]
    n_f, n_i = g["force"]["count"], g["inner"]["count"]
    if len(frame) != n_f * n_i:
        raise TableError(f"{path}: {len(frame)} rows, but the grid is {n_f} x {n_i}")
    force_col = frame.columns[1]
    inner_col = frame.columns[0] if meta["kind"] == "inverse" else frame.columns[2]
    if meta["nondimensional"]:
        forces, inner = _grid_axes(meta, membrane_from_metadata(meta))
    else:
        forces, inner = _si_axes(meta)
    got_f = frame[force_col].to_numpy().reshape(n_f, n_i)
    got_i = frame[inner_col].to_numpy().reshape(n_f, n_i)
    if not (np.allclose(got_f, forces[:, None], rtol=1e-12, atol=0.0)
            and np.allclose(got_i, inner[None, :], rtol=1e-12, atol=0.0)):
        raise TableError(f"{path}: the nodes are not the rectangular grid its metadata "
                         "describes")


def load_table(path: str | os.PathLike, membrane: Membrane | None = None) -> Table:
    """Load and check a lookup table.

    Parameters
    ----------
    path : str or os.PathLike
        A table file written by ``membrane-actuator table`` (Parquet), or a
        shipped table's name (``default``: the default table, the user's own
        where ``table --as-default`` set one).
    membrane : Membrane, optional
        For a non-dimensional table, rescale it to this membrane (its C2/C1
        must match); for a dimensional one, require that it was made for
        this membrane.

    Returns
    -------
    Table
        ``frame`` (one row per node) and ``metadata``.

    Raises
    ------
    TableError
        Naming the problem: a file that is not readable, lacks or mangles its
        metadata, has other columns, is not the rectangular grid it claims,
        or whose content hash does not match.

    Examples
    --------
    >>> from membrane import load_table
    >>> load_table("default").shape  # a shipped name, as the command line takes it
    (161, 201)
    """
    from .shipped_names import resolve
    path = os.fspath(resolve(path, "tables"))
    meta = read_metadata(path)
    try:
        # (the status column read as categories: its checks and hash go by category)
        frame = pq.read_table(path, read_dictionary=["status"]).to_pandas()
    except Exception as exc:  # damaged pages fail in Arrow, zstd/snappy or pandas
        raise TableError(f"{path}: not a readable Parquet file (damaged or truncated): "
                         f"{type(exc).__name__}: {exc}") from None
    expected = list(NONDIM_COLUMNS if meta["nondimensional"] else COLUMNS)
    old = meta["format_version"] < 3
    if old:
        expected.pop(PLATE_COLUMN)
    if list(frame.columns) != expected:
        raise TableError(f"{path}: columns {list(frame.columns)}, expected {expected}")
    for name in expected[:FLOAT_COLUMNS - old]:
        if frame[name].dtype != np.float64:
            raise TableError(f"{path}: column {name} has dtype {frame[name].dtype}, not float64")
    frame["status"] = _status_column(path, frame["status"])
    try:
        frame["iterations"] = frame["iterations"].astype(np.int64)
    except (ValueError, TypeError, OverflowError) as exc:  # a null or a non-integer read back
        raise TableError(f"{path}: column iterations is damaged ({type(exc).__name__}: "
                         f"{exc})") from None
    _check_grid(path, frame, meta)
    digest = content_hash(frame)
    if digest != meta.get("content_sha256"):
        raise TableError(f"{path}: content hash {digest[:12]}... does not match the recorded "
                         f"{str(meta.get('content_sha256'))[:12]}...: the data were changed")
    if old:
        frame = with_plate_column(frame, membrane_from_metadata(meta), meta["nondimensional"])
        mm = meta["membrane"]
        meta = dict(meta, thick_sheet=dict(table_summary(frame, mm["radius_m"], mm["thickness_m"],
                                                         meta["nondimensional"]),
                                           computed_on_loading=True))
    if meta["nondimensional"]:
        if membrane is not None:
            rescaled, new_meta = _rescale(path, frame, meta, membrane), _rescaled_meta(meta,
                                                                                     membrane)
            new_meta["thick_sheet"] = table_summary(rescaled, membrane.radius,
                                                    membrane.thickness, nondim=False)
            return Table(rescaled, new_meta, path)
        return Table(frame, meta, path)
    if membrane is not None:
        _require_membrane(path, meta, membrane)
    return Table(frame, meta, path)


def _same_record(a, b) -> bool:
    """Two metadata records agree: the same keys, numbers to 1e-12 relative."""
    if set(a) != set(b):
        return False
    for key, va in a.items():
        vb = b[key]
        if isinstance(va, (int, float)) and isinstance(vb, (int, float)):
            if not math.isclose(va, vb, rel_tol=1e-12, abs_tol=0.0):
                return False
        elif va != vb:
            return False
    return True


def _describe_membrane(m) -> str:
    contact = (m.get("contact") or {}).get("law", "frictionless")
    return (f"r0 = {m['radius_m']} m, h = {m['thickness_m']} m, "
            f"{material_from_metadata(m).describe()}, {contact}")


def _require_membrane(path, meta, membrane):
    theirs = dict(meta["membrane"])
    theirs.setdefault("law", "mooney-rivlin")
    theirs.setdefault("contact", {"law": "frictionless"})
    mine = membrane_metadata(membrane)
    if not _same_record(mine, theirs):
        raise TableError(f"{path}: made for {_describe_membrane(theirs)}, not the membrane "
                         f"given ({_describe_membrane(mine)})")


def _rescale(path, frame, meta, membrane):
    source = membrane_from_metadata(meta)
    theirs, mine = source.material.dimensionless(), membrane.material.dimensionless()
    same_contact = (source.contact.name == membrane.contact.name
                    and np.allclose(source.kernels.contact, membrane.kernels.contact, rtol=1e-12, atol=0.0))
    if not same_contact:
        raise TableError(f"{path}: a non-dimensional table for a {source.contact.describe()} "
                         f"contact cannot describe a membrane with a "
                         f"{membrane.contact.describe()} one (a bonded disc's radius counts "
                         "relative to the sheet's)")
    if source.material.name != membrane.material.name or not _same_record(theirs, mine):
        def show(m):
            labels = m.dimensionless_labels
            return ", ".join(f"{labels.get(k, k)} = {v:.6g}" for k, v in m.dimensionless().items())
        raise TableError(f"{path}: a non-dimensional table for {source.material.name} "
                         f"({show(source.material)}) cannot describe a membrane of "
                         f"{membrane.material.name} ({show(membrane.material)})")
    r0 = membrane.radius
    out = pd.DataFrame({
        "height_m": frame["height_nd"] * r0,
        "force_n": frame["force_nd"] * membrane.force_scale,
        "pressure_pa": frame["pressure_nd"] * membrane.pressure_scale,
        "stretch0": frame["stretch0"],
        "contact_radius_m": frame["contact_radius_nd"] * r0,
        "contact_radius_deformed_m": frame["contact_radius_deformed_nd"] * r0,
        "volume_m3": frame["volume_nd"] * r0 ** 3,
    })
    out["status"] = frame["status"]
    out["iterations"] = frame["iterations"]
    # the plate's offset is h (1 - 1/l0^2) / 2: it scales with this sheet's
    # h/r0, not the table's
    return with_plate_column(out, membrane, nondim=False)


def _rescaled_meta(meta, membrane):
    """Metadata of a non-dimensional table rescaled to a membrane: the grid in SI."""
    source = membrane_from_metadata(meta)
    new = json.loads(json.dumps(meta))
    new["nondimensional"] = False
    new["rescaled_from_nondimensional"] = True
    new["membrane"] = membrane_metadata(membrane)
    new["grid"]["force"]["max"] = (meta["grid"]["force"]["max"] / source.force_scale
                                   * membrane.force_scale)
    kind = meta["kind"]
    new["grid"]["inner"]["max"] = (meta["grid"]["inner"]["max"] / _inner_scale(kind, source)
                                   * _inner_scale(kind, membrane))
    return new


def membrane_from_metadata(meta):
    """Give the Membrane a table's metadata ``meta`` describes."""
    m = meta["membrane"]
    return Membrane(m["radius_m"], m["thickness_m"], material_from_metadata(m),
                    rtol=meta["solver"]["rtol"], contact=contact_from_metadata(m.get("contact")))
