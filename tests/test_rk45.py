"""The Dormand-Prince integrator on its own, against known solutions and scipy."""
import math

import numpy as np
import pytest
from scipy.integrate import RK45

from membrane.kernels import rk45 as R
from membrane.kernels.equations import PROBLEM_DECAY, PROBLEM_OSCILLATOR

pytestmark = pytest.mark.nojit

A = np.array([
    [0, 0, 0, 0, 0, 0],
    [R.A21, 0, 0, 0, 0, 0],
    [R.A31, R.A32, 0, 0, 0, 0],
    [R.A41, R.A42, R.A43, 0, 0, 0],
    [R.A51, R.A52, R.A53, R.A54, 0, 0],
    [R.A61, R.A62, R.A63, R.A64, R.A65, 0],
])
B = np.array([R.B1, 0.0, R.B3, R.B4, R.B5, R.B6])
C = np.array([0.0, R.C2, R.C3, R.C4, R.C5, 1.0])
E = np.array([R.E1, 0.0, R.E3, R.E4, R.E5, R.E6, R.E7])


def test_tableau_consistency():
    assert abs(B.sum() - 1.0) < 1e-15
    np.testing.assert_allclose(A.sum(axis=1), C, atol=1e-15)
    assert abs(E.sum()) < 1e-15  # both solutions integrate constants exactly
    # order conditions of the fifth-order weights up to order 5 on c^k
    for k in range(5):
        assert abs(B @ C ** k - 1.0 / (k + 1)) < 1e-14


def test_error_weights_match_scipy():
    from scipy.integrate._ivp.rk import RK45 as S
    np.testing.assert_allclose(-E, S.E, atol=1e-16)  # scipy stores the opposite sign
    np.testing.assert_allclose(B, S.B, atol=1e-16)


def _fixed_step_error(h):
    y = np.array([1.0, 0.0])
    params = np.array([1.0])
    mat = np.zeros(2)
    k = np.empty((7, 2))
    tmp = np.empty(2)
    y_new = np.empty(2)
    err = np.empty(2)
    n = int(round(1.0 / h))
    from membrane.kernels.equations import rhs
    rhs(PROBLEM_OSCILLATOR, 0.0, y, params, mat, k, 0)
    x = 0.0
    for _ in range(n):
        R.dp_step(PROBLEM_OSCILLATOR, x, y, h, params, mat, k, tmp, y_new, err)
        y[:] = y_new
        k[0] = k[6]
        x += h
    return math.hypot(y[0] - math.cos(1.0), y[1] + math.sin(1.0))


def test_fifth_order_convergence():
    hs = np.array([0.2, 0.1, 0.05, 0.025])
    errs = np.array([_fixed_step_error(h) for h in hs])
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 4.7 < slope < 5.3, slope


def _integrate(problem, y0, x1, params, rtol, atol):
    y = np.array(y0, dtype=float)
    stats = np.zeros(R.N_STATS)
    code = R.integrate(problem, 0.0, x1, y, np.array(params, float), np.zeros(2), rtol,
                       np.full(y.size, atol), np.empty(0), np.empty((0, y.size)), stats)
    return code, y, stats


@pytest.mark.parametrize("rtol", [1e-4, 1e-7, 1e-10])
def test_same_steps_as_scipy_rk45(rtol):
    """Same control law, same steps: accepted steps and evaluations match exactly."""
    atol = 1e-12
    code, y, stats = _integrate(PROBLEM_OSCILLATOR, [1.0, 0.0], 10.0, [1.3], rtol, atol)
    assert code == R.OK
    solver = RK45(lambda t, y: [y[1], -1.69 * y[0]], 0.0, [1.0, 0.0], 10.0, rtol=rtol, atol=atol)
    n_steps = 0
    while solver.status == "running":
        solver.step()
        n_steps += 1
    assert stats[R.STATS_ACCEPTED] == n_steps
    assert stats[R.STATS_FEV] == solver.nfev
    np.testing.assert_allclose(y, solver.y, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("rtol", [1e-6, 1e-9, 1e-12])
def test_global_error_follows_tolerance(rtol):
    code, y, _ = _integrate(PROBLEM_DECAY, [1.0], 5.0, [2.0], rtol, rtol * 1e-3)
    exact = math.exp(-10.0)
    assert code == R.OK
    # global error of a tolerance-controlled method: a small multiple of rtol
    assert abs(y[0] - exact) / (rtol * exact) < 50


def test_output_points_are_hit_exactly():
    y = np.array([1.0, 0.0])
    out_x = np.linspace(0.5, 5.0, 10)
    out_y = np.zeros((10, 2))
    stats = np.zeros(R.N_STATS)
    code = R.integrate(PROBLEM_OSCILLATOR, 0.0, 5.0, y, np.array([1.0]), np.zeros(2), 1e-10,
                       np.full(2, 1e-13), out_x, out_y, stats)
    assert code == R.OK
    np.testing.assert_allclose(out_y[:, 0], np.cos(out_x), atol=1e-8)
    np.testing.assert_allclose(out_y[:, 1], -np.sin(out_x), atol=1e-8)


def test_error_norm_and_step_factor():
    err = np.array([1e-6, -2e-6])
    y = np.array([1.0, -3.0])
    y_new = np.array([2.0, 1.0])
    atol = np.array([1e-8, 1e-8])
    scale = atol + 1e-3 * np.maximum(np.abs(y), np.abs(y_new))
    expected = np.sqrt(np.mean((err / scale) ** 2))
    assert R.error_norm(err, y, y_new, 1e-3, atol) == pytest.approx(expected, rel=1e-14)
    assert R.step_factor(0.0, False) == R.FACTOR_MAX
    assert R.step_factor(1e-30, False) == R.FACTOR_MAX
    assert R.step_factor(0.5, True) == 1.0  # no growth right after a rejection
    assert R.step_factor(0.5, False) == pytest.approx(R.SAFETY * 0.5 ** -0.2)
    assert R.step_factor(1e6, False) == R.FACTOR_MIN
    assert R.step_factor(2.0, False) == pytest.approx(R.SAFETY * 2.0 ** -0.2)


def test_a_named_tuple_material_never_integrates_a_disc():
    """The default pairing's integrator leaves the sliding disc's code out (equations.disc_rhs):
    asked to integrate a disc all the same, it stops on a non-finite state, never returning a
    number. With a plain array the disc integrates (run as Python, both do)."""
    from numba import config
    from membrane.kernels.equations import PROBLEM_DISC_FRICTION
    from membrane.kernels.layout import N_STATE
    from membrane.kernels.materials import MooneyRivlinParameters
    if config.DISABLE_JIT:
        pytest.skip("compiled dispatch only")
    from membrane.kernels import cache
    cache.check_once(R.integrate)  # (the kernels' one stamp: no code cached before an edit)
    y0 = np.array([0.2, 0.0, 0.0, 0.0, 0.0])[:N_STATE]
    params = np.zeros(8)
    for mat, ok in ((MooneyRivlinParameters(0.0, 0.6), False), (np.array([0.0, 0.6]), True)):
        y = y0.copy()
        code = R.integrate(PROBLEM_DISC_FRICTION, 0.3, 0.31, y, params, mat, 1e-9,
                           np.full(y.size, 1e-12), np.empty(0), np.empty((0, y.size)),
                           np.zeros(R.N_STATS))
        assert (code == R.OK) == ok, (mat, code)
        if not ok:
            assert code != R.OK


def test_a_plain_array_integrates_by_its_laws_own_integrator():
    """A plain array's shot (the shared compile) calls its law's integrator through the table
    (kernels/integrator.py): Mooney-Rivlin as an array gives the named tuple's shot to the bit;
    an id that is no law's, and an array of the wrong length for its law, integrate nothing
    (the table refuses them rather than reading the array as another law's parameters)."""
    from numba import config
    if config.DISABLE_JIT:
        pytest.skip("compiled dispatch only")
    from membrane import Membrane
    from membrane.kernels import integrator
    from membrane.kernels import shooting as K
    from membrane.kernels import status as S
    m = Membrane()
    P, delta, rho_g, omr = m.pressure_for(0.010, 1.0).shot

    def shot(mat, contact):
        stats, res = np.zeros(K.N_SOLVE_STATS), np.zeros(K.N_RESULT)
        code = K.shoot(P, delta, rho_g, omr, mat, contact, m.rtol, stats, res,
                       K.PROBLEM_MEMBRANE)
        return code, res
    contact = np.asarray(m.kernels.contact, dtype=float)
    mat = np.asarray(m.kernels.mat, dtype=float)
    integrator.ensure(mat)
    code, res = shot(mat, contact)
    ok, expected = shot(m.kernels.mat, m.kernels.contact)
    assert code == ok == S.OK
    assert res.tobytes() == expected.tobytes()
    for wrong in (np.array([7.0, mat[1]]), np.array([mat[0], mat[1], 0.0]),
                  np.array([np.nan, mat[1]])):
        integrator.ensure(wrong)  # (a no-op: no law of that id)
        code, res = shot(wrong, contact)
        assert code == S.INTEGRATION_FAILED, (wrong, code)
