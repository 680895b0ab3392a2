"""The inverse interpolant against the table and against direct solves."""
import logging
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller import ForceController, OutOfTableError
from membrane import load_table
from membrane import tables as tb
from conftest import DEFAULT_TABLE


@pytest.fixture(scope="module")
def table():
    return load_table(DEFAULT_TABLE)


@pytest.fixture(scope="module")
def fc(table):
    return ForceController(table)


@pytest.mark.nojit
def test_reproduces_the_nodes(fc, table):
    forces, heights = table.axes()
    H, F = np.meshgrid(heights, forces)
    np.testing.assert_allclose(fc.pressure(H, F), table.values("pressure_pa"), rtol=1e-12)


def _errors(fc, table, n, f_lo, f_hi, seed):
    """Max relative errors in p0 and in the force that p0 produces, at n
    seeded random off-grid points: h0 uniform in 0.5 to 20 mm, F
    log-uniform in [f_lo, f_hi]."""
    m = tb.membrane_from_metadata(table.metadata)
    rng = np.random.default_rng(seed)
    p_err, f_err = [], []
    for _ in range(n):
        h, F = rng.uniform(0.0005, 0.020), math.exp(rng.uniform(math.log(f_lo), math.log(f_hi)))
        p = fc.pressure(h, F)
        p_err.append(abs(p / m.pressure_for(h, F).pressure - 1))
        f_err.append(abs(m.force_for(h, p).force - F) / F)
    return max(p_err), max(f_err)


# Off-grid errors by force decade on the default table (its force axis graded
# towards 0, F_k = 4 N (k/160)^2), 60 seeded random points each. The target
# (issue 16): <= 1e-3 in the force p0 produces from 0.01 N to 4 N. Measured
# (docs/control.md): 0.01-0.1 N 6e-5, 0.1-1 N 2e-6, 1-4 N 2e-7 in the force.
@pytest.mark.parametrize("f_lo, f_hi, seed", [(0.01, 0.1, 3), (0.1, 1.0, 4), (1.0, 4.0, 5)])
def test_off_grid_error(fc, table, f_lo, f_hi, seed):
    p_err, f_err = _errors(fc, table, 60, f_lo, f_hi, seed)
    assert f_err <= 1e-3 and p_err <= 1e-3, (p_err, f_err)


@pytest.mark.slow
def test_the_uniform_axis_stays_available_and_is_what_the_grading_cures(tmp_path):
    """The same table on a uniform force axis: still a valid table and
    interpolant, exact at its nodes, but errs by percents below 0.025 N
    (dp/dF is unbounded at F = 0), where the graded one holds 1e-3."""
    from membrane import Membrane
    frame, spec = tb.generate(Membrane(), kind="inverse", f_grading="uniform")[:2]
    tb.write_table(frame, spec, tmp_path / "u.parquet")
    uniform = load_table(tmp_path / "u.parquet")
    assert uniform.metadata["grid"]["force"]["grading"] == "uniform"
    fu = ForceController(uniform)
    forces, heights = uniform.axes()
    np.testing.assert_allclose(np.diff(forces), forces[1])
    _, f_err = _errors(fu, uniform, 30, 0.01, 0.025, 3)
    assert f_err > 1e-2


def test_refuses_a_grid_it_does_not_understand(table):
    from controller.errors import TableMismatch
    from membrane.tables import Table
    meta = dict(table.metadata, grid=dict(table.metadata["grid"]))
    meta["grid"]["force"] = dict(meta["grid"]["force"], grading="cubic")
    with pytest.raises(TableMismatch, match="grading 'cubic'"):
        ForceController(Table(table.frame, meta))
    meta["grid"]["force"] = dict(meta["grid"]["force"], grading="uniform")  # says uniform, is not
    with pytest.raises(TableMismatch, match="not uniform"):
        ForceController(Table(table.frame, meta))


def test_first_cell_is_continuous_with_the_next(fc):
    """The F log F cell meets the bicubic ones at F1 in value (to rounding)
    and in slope (one-sided differences over 1e-6 F1 agree to 1e-3)."""
    from controller.kernels import interpolant as _interp
    assert fc.grading == "quadratic" and fc._grid[6] == 2.0
    for i in (3, 60, 150):
        for b in (0.0, 0.37, 1.0):
            edge = _interp._first_cell(fc._first, i, 1.0, b, fc._grid[6])
            assert edge == pytest.approx(_interp._patch(fc._coeff, 1, i, 0.0, b), rel=1e-12)
    f1 = fc.f_range[1] / (fc._grid[2] - 1) ** 2
    for h in (0.002, 0.009, 0.017):
        at = fc.pressure(h, f1)
        eps = 1e-6 * f1
        slope_lo = (at - fc.pressure(h, f1 - eps)) / eps
        slope_hi = (fc.pressure(h, f1 + eps) - at) / eps
        assert slope_lo == pytest.approx(slope_hi, rel=1e-3)


@given(st.floats(0.0, 4.0))
def test_monotone_along_height(force):
    fc = ForceController(load_table(DEFAULT_TABLE))
    h = np.linspace(0.0, 0.020, 4001)
    p = fc.pressure(h, np.full_like(h, force))
    assert (np.diff(p) >= 0).all()


@pytest.mark.nojit
def test_scalars_and_arrays_agree(fc):
    hs = np.array([[0.003, 0.009], [0.015, 0.019]])
    fs = np.array([[0.5, 1.0], [2.0, 3.5]])
    grid = fc.pressure(hs, fs)
    assert grid.shape == (2, 2)
    for idx in np.ndindex(2, 2):
        assert grid[idx] == fc.pressure(float(hs[idx]), float(fs[idx]))
    assert isinstance(fc.pressure(0.01, 1), float)
    assert fc.pressure(np.float32(0.01), np.int64(1)) == pytest.approx(fc.pressure(0.01, 1.0))


@pytest.mark.parametrize("h, F, needle", [
    (0.021, 1.0, "height = 0.021 m"), (-1e-4, 1.0, "height = -0.0001 m"),
    (0.01, 4.5, "force = 4.5 N"), (0.01, -0.1, "force = -0.1 N"),
    (math.nan, 1.0, "height = nan"),
])
def test_outside_the_table_raises(fc, h, F, needle):
    with pytest.raises(OutOfTableError, match=needle):
        fc.pressure(h, F)
    with pytest.raises(OutOfTableError):
        fc.pressure(np.array([0.01, h]), np.array([1.0, F]))


def test_clamping_is_explicit_and_logged(table, caplog):
    fc = ForceController(table, clamp=True)
    with caplog.at_level(logging.WARNING, logger="controller"):
        p = fc.pressure(0.025, 1.0)
    assert p == pytest.approx(fc.pressure(0.020, 1.0))
    assert fc.clamped == 1 and "clamped height" in caplog.text


def test_refuses_other_tables(tmp_path):
    from membrane import Membrane
    frame, spec, _, _ = tb.generate(Membrane(), kind="forward", p_max=15e3, p_count=4,
                                    f_max=1.0, f_count=2)
    path = tmp_path / "fwd.parquet"
    tb.write_table(frame, spec, path)
    with pytest.raises(ValueError, match="inverse"):
        ForceController(load_table(path))


def test_the_compiled_inverses_are_the_model_checks_bisection():
    """ForceController.force_at and height_at (compiled) give what the model check's Python
    bisection gives, to the bit: the same 48 halvings, the same stop, the same cells."""
    from controller.link.model_check import ModelCheck
    fc = ForceController(load_table(DEFAULT_TABLE))
    compiled = ModelCheck(fc, 0.01, 100.0, 1e-3, 2.5e-6)
    python = ModelCheck(fc, 0.01, 100.0, 1e-3, 2.5e-6)
    python._compiled = False
    assert compiled._compiled
    rng = np.random.default_rng(37)
    for h, p, f in zip(rng.uniform(0, 0.02, 300), rng.uniform(0, 20e3, 300),
                       rng.uniform(0, 4.0, 300)):
        assert compiled.force_at(h, p) == python.force_at(h, p)
        assert compiled.height_at(p, f) == python.height_at(p, f)
