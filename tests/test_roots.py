"""Reverse-communication Brent against scipy.optimize.brentq."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from membrane.kernels.roots import N_BRENT, brent_accept, brent_propose, brent_start

pytestmark = pytest.mark.nojit

CASES = [
    (lambda x: x ** 3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(x) - 1e3, 0.0, 10.0),
    (lambda x: (x - 0.3) ** 3, -1.0, 1.0),  # multiple root: slow for interpolation
    (lambda x: -1.0 if x < 0.7 else x - 0.5, 0.0, 1.0),  # a jump, like a curled shot
]


def _solve(f, a, b, xtol):
    st = np.empty(N_BRENT)
    brent_start(st, a, f(a), b, f(b), xtol, 4 * np.finfo(float).eps)
    calls = 2
    for _ in range(500):
        done, x = brent_propose(st)
        if done:
            return x, calls
        brent_accept(st, f(x))
        calls += 1
    raise AssertionError("no convergence")


@pytest.mark.parametrize("case", range(len(CASES)))
def test_matches_brentq(case):
    f, a, b = CASES[case]
    x, calls = _solve(f, a, b, 1e-12)
    x_ref, info = brentq(f, a, b, xtol=1e-12, maxiter=500, full_output=True)
    assert x == pytest.approx(x_ref, abs=2e-12)
    assert calls == info.function_calls


def test_jump_converges_to_the_discontinuity():
    # what the shooting's `converged` check exists for: Brent reports a sign
    # change that is not a zero
    f, a, b = CASES[-1]
    x, _ = _solve(f, a, b, 1e-12)
    assert x == pytest.approx(0.7, abs=1e-11)
    assert abs(f(x)) > 0.1


def _run_search(func, x0, sign, x_min=-50.0, x_max=50.0, clamp=False, max_proposals=200):
    """Drive the bracket-and-Brent search over func; (final action, x, evaluations)."""
    from membrane.kernels.roots import (N_SEARCH, search_accept, search_next, search_start,
                                 search_wants)
    sr = np.empty(N_SEARCH)
    search_start(sr, x0, 0.5, sign, x_min, x_max, clamp, 1e-12, 8.9e-16, max_proposals)
    n = 0
    while search_wants(sr):
        _, x = search_next(sr)
        search_accept(sr, func(x))
        n += 1
    action, x = search_next(sr)
    return action, x, n


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("x0", [-7.0, 0.3, 9.0])
def test_search_finds_the_root_from_either_side(sign, x0):
    """Increasing and decreasing residuals, starting below or above the root:
    the same root, to the tolerance, as brentq on the function itself."""
    from membrane.kernels.roots import SEARCH_DONE
    root = math.log(3.0)
    action, x, n = _run_search(lambda x: sign * (math.exp(x) - 3.0), x0, sign)
    assert action == SEARCH_DONE
    assert x == pytest.approx(root, abs=1e-11)
    assert n < 40


def test_search_reports_why_it_stopped():
    from membrane.kernels.roots import (SEARCH_ABOVE, SEARCH_BELOW, SEARCH_CAPPED, SEARCH_DONE,
                                 SEARCH_EXHAUSTED)
    assert _run_search(lambda x: -1.0, 0.0, 1.0, x_max=10.0)[0] == SEARCH_ABOVE
    assert _run_search(lambda x: 1.0, 0.0, 1.0, x_min=-10.0)[0] == SEARCH_BELOW
    # a clamped upper end is evaluated exactly and reported, not passed
    seen = []
    action, x, _ = _run_search(lambda x: seen.append(x) or -1.0, -3.0, 1.0, x_max=0.0,
                               clamp=True)
    assert action == SEARCH_CAPPED and seen[-1] == 0.0 and max(seen) == 0.0
    # a root exactly at the clamp is still found
    assert _run_search(lambda x: x, -3.0, 1.0, x_max=0.0, clamp=True)[0] == SEARCH_DONE
    # Brent's budget is kept: a sign change it cannot close (a jump) ends exhausted
    action, _, n = _run_search(lambda x: 1.0 if x > 0.1 else -1.0, 0.0, 1.0, max_proposals=5)
    assert action == SEARCH_EXHAUSTED and n <= 1 + 1 + 5
