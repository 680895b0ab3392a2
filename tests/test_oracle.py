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
