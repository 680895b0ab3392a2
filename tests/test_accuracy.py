"""The default tolerance converges h0 to 1e-8 relative (issue 2): the same
code at a tight tolerance (rtol 1e-13) as the reference, on ordinary and
hard cases. This is convergence, not correctness: the answers against an
independent route (scipy's, with each law's energy written apart) are
tests/test_independent.py's."""
import math

import pytest

from membrane import DEFAULT_RTOL, Membrane

F1 = 0.981
P_MIN = F1 / (math.pi * 0.015 ** 2)
CASES = [(5e3, F1), (15e3, F1), (5e3, 0.0), (300.0, 0.0), (10e3, 3.0),
         (P_MIN * (1 + 1e-6), F1), (P_MIN * 1.01, F1), (5e3, 1e-9)]


@pytest.fixture(scope="module")
def pair():
    return Membrane(rtol=DEFAULT_RTOL), Membrane(rtol=1e-13)


@pytest.mark.parametrize("p, F", CASES)
def test_default_tolerance_converges_h0_to_1e8(pair, p, F):
    default, reference = pair
    h = default.solve(p, F).height
    h_ref = reference.solve(p, F).height
    assert abs(h / h_ref - 1) < 1e-8


@pytest.mark.parametrize("h_mm, F", [(5.0, 1.0), (15.0, 2.0), (0.01, 1.0), (9.0, 0.0)])
def test_default_tolerance_converges_the_inverse(pair, h_mm, F):
    default, reference = pair
    p = default.pressure_for(h_mm * 1e-3, F).pressure
    p_ref = reference.pressure_for(h_mm * 1e-3, F).pressure
    assert abs(p / p_ref - 1) < 1e-8
