"""The shooting solution against an independent energy minimisation.

membrane/verification/energy_oracle.py discretises the membrane as conical frusta and
minimises the total potential with L-BFGS-B; it shares no code with the ODE
path. Its error is O(dx^2) in h0 (dx = 1/n of the radius, so about 2.5e-5 at
n = 200 times a shape constant of order one: the bound used is 1e-4) and
about one element in the contact edge. Cases with a thin free annulus need
finer meshes; there the test checks that the gap closes as the mesh refines.
"""
import pytest

from membrane.verification import energy_oracle as oracle

A = 5015 / 8045
N = 200
CASES = [  # (p Pa, F N, initial plate height / r0 for the minimiser)
    (5e3, 0.981, 0.5), (10e3, 1.962, 0.5), (3e3, 0.981, 0.2), (15e3, 0.981, 1.0),
    (8e3, 0.0, 0.5),
]


def _compare(m, p, F, n, h_guess, graded=False):
    eq = m.solve(p, F)
    P, f = p / m.pressure_scale, F / m.force_scale
    x = oracle.graded_mesh(P, f, n) if graded else None
    h0, xg, result = oracle.minimise(P, f, A, n=n, h_guess=h_guess, x=x)
    assert result.success, result.message
    return h0 / (eq.height / m.radius) - 1.0, xg - eq.contact_radius / m.radius


@pytest.mark.parametrize("p, F, h_guess", CASES)
def test_energy_minimum_matches_shooting(ecoflex, p, F, h_guess):
    dh, dx = _compare(ecoflex, p, F, N, h_guess)
    assert abs(dh) < 1e-4
    assert abs(dx) < 1.0 / N


@pytest.mark.slow
@pytest.mark.parametrize("p, F, h_guess", [(5e3, 0.981, 0.5), (1.5e3, 0.981, 0.05)])
def test_energy_minimum_converges_to_shooting(ecoflex, p, F, h_guess):
    """The gap closes as the mesh refines: second order would shrink it 16x
    over a fourfold refinement; required: it shrinks at every level, at least
    8x in all (the finest level nears the minimiser's own stopping accuracy),
    and ends under 5e-5. Meshes graded towards the free annulus
    (energy_oracle.graded_mesh), each level started from the one before."""
    eq = ecoflex.solve(p, F)
    levels = oracle.minimise_refined(p / ecoflex.pressure_scale, F / ecoflex.force_scale, A,
                                     levels=(100, 200, 400), h_guess=h_guess)
    assert all(r.success for _, _, r in levels)
    gaps = [abs(h0 / (eq.height / ecoflex.radius) - 1.0) for h0, _, _ in levels]
    assert gaps[0] > gaps[1] > gaps[2], gaps
    assert gaps[0] / gaps[2] > 8.0, gaps
    assert gaps[2] < 5e-5


def test_a_wrong_gradient_stays_a_failure():
    """The doubles'-floor rule (energy_oracle._lbfgsb) turns a line search's failure into a
    success only after a run whose last iterations were at the floor: a gradient of the wrong
    sign fails the first step of the first run, and stays a failure."""
    import numpy as np
    d = np.logspace(0, 3, 30)

    def wrong(z):
        return 0.5 * np.sum(d * (z - 1.0) ** 2) - 1.0, -d * (z - 1.0)

    result = oracle._lbfgsb(wrong, np.zeros(30), [(None, None)] * 30)
    assert not result.success and "ABNORMAL" in str(result.message)


OWN_THREADS = """
import json, sys
from membrane import Membrane
from membrane.verification import energy_oracle as oracle
m = Membrane()
levels = oracle.minimise_refined(1.5e3 / m.pressure_scale, 0.981 / m.force_scale, 5015 / 8045,
                                 levels=(100, 200), h_guess=0.05)
print(json.dumps([[h0, bool(r.success), str(r.message)] for h0, _, r in levels]))
"""


@pytest.mark.slow
def test_the_minimum_does_not_depend_on_blas_threads():
    """The thin-annulus state (1.5 kPa under 100 g) on one OpenBLAS thread and on two: the
    minimiser's last iterations round differently, and on two threads its line search was
    measured to give up at the floor where on one it stopped on its reduction test. Either
    way each level is a success, at the same height to 5e-5, the bound the convergence test
    above puts on the oracle's finest answer (the spread measured: 1.6e-5 at 100 elements,
    where the thin annulus leaves the energy flat in the height, 2e-7 at 200; the mesh's own
    error there is 1.4e-4 and 2.4e-5)."""
    import json
    import os
    import subprocess
    import sys
    runs = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads)
        out = subprocess.run([sys.executable, "-c", OWN_THREADS], capture_output=True,
                             text=True, env=env, timeout=300, check=True)
        runs.append(json.loads(out.stdout))
    for one, two in zip(*runs):
        assert one[1] and two[1], (one, two)
        assert two[0] == pytest.approx(one[0], rel=5e-5), (one, two)
