"""Issue 10, item 13: a guess may only ever speed a solve up, never change its
answer or break it. Guesses come from anywhere: a neighbouring state, another
load, another membrane, the flat state."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from membrane import Membrane, MembraneError

M = Membrane()
OTHER = Membrane(radius=0.005, thickness=0.0005)
# solution tolerance: the solver's rtol 1e-9 gives h0 and p0 to about 1e-9
# relative (tests/test_accuracy.py); two starts of the same root differ by
# no more than that, so 1e3 rtol leaves room without hiding a different root
REL = 1e3 * M.rtol


def _guess(source, h, F):
    try:
        return source.pressure_for(h, F)
    except MembraneError:
        return None


def _outcome(call):
    try:
        return call()
    except MembraneError as exc:
        return type(exc)


heights = st.floats(0.0005, 0.020)
forces = st.floats(0.0, 4.0)
guesses = st.tuples(st.sampled_from([M, OTHER]), heights, forces)


def _cold_and_warm(mode, args, source_h_f):
    """The outcomes of a mode without and with a guess from (membrane, h, F),
    the guess's state scaled to that membrane; the same exception if any."""
    source, gh, gF = source_h_f
    guess = _guess(source, gh * source.radius / M.radius, gF * source.force_scale / M.force_scale)
    call = getattr(M, mode)
    cold, warm = _outcome(lambda: call(*args)), _outcome(lambda: call(*args, guess=guess))
    if isinstance(cold, type):
        assert warm is cold
        return None, None
    return cold, warm


@settings(max_examples=40)
@given(heights, forces, guesses)
def test_a_guess_never_changes_pressure_for(h, F, g):
    cold, warm = _cold_and_warm("pressure_for", (h, F), g)
    if cold is not None:
        assert warm.pressure == pytest.approx(cold.pressure, rel=REL)
        assert warm.height == pytest.approx(h, rel=REL)


@settings(max_examples=30)
@given(heights, st.floats(2e3, 15e3), guesses)
def test_a_guess_never_changes_force_for(h, p, g):
    cold, warm = _cold_and_warm("force_for", (h, p), g)
    if cold is not None:
        assert warm.in_contact == cold.in_contact
        assert warm.force == pytest.approx(cold.force, rel=REL, abs=1e-9)


@settings(max_examples=30)
@given(st.floats(1e3, 15e3), forces, guesses)
def test_a_guess_never_changes_solve(p, F, g):
    cold, warm = _cold_and_warm("solve", (p, F), g)
    if cold is not None:
        assert warm.height == pytest.approx(cold.height, rel=REL, abs=1e-12)


def test_the_reported_cases():
    """pressure_for(0.5 mm, 0.1 N) from the 0.05 N state raised ZeroDivisionError."""
    near = M.pressure_for(0.0005, 0.05)
    assert M.pressure_for(0.0005, 0.1, guess=near).pressure == pytest.approx(
        M.pressure_for(0.0005, 0.1).pressure, rel=REL)
    far = OTHER.pressure_for(0.004, 0.5)
    for call in (lambda g: M.pressure_for(0.01, 1.0, guess=g),
                 lambda g: M.force_for(0.01, 9000, guess=g), lambda g: M.solve(9000, 1.0, guess=g)):
        assert call(far).height == pytest.approx(call(None).height, rel=REL)
