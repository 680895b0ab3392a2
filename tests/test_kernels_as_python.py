"""Kernels run as Python (membrane/kernels/as_python.py): the compiled kernels' answers, and no
compiled callee but those kept."""
import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

from membrane import Gent, Membrane
from membrane.contact import BondedDisc, SlidingFriction
from membrane.kernels import contact as ck
from membrane.kernels import materials
from membrane.kernels.as_python import as_python
from membrane.kernels.layout import N_STATE, N_STATS

from conftest import JIT_DISABLED

KEEP = (ck.friction_disc,)
SHEETS = [("frictionless", Membrane()),
          ("Gent", Membrane(material=Gent(20273.0, 17.7))),
          ("sliding", Membrane(contact=SlidingFriction(0.5))),
          ("bonded", Membrane(contact=BondedDisc(0.004)))]


def _reached(function, keep, seen=None):
    """Every function a Python copy calls through its globals, its callees' in turn."""
    seen = set() if seen is None else seen
    if id(function) in seen:
        return []
    seen.add(id(function))
    out = [function]
    code = getattr(function, "__code__", None)
    if code is None:
        return out
    for name in code.co_names:
        value = function.__globals__.get(name)
        if isinstance(value, Dispatcher):
            out.append(value)
            if value not in keep:
                out.extend(_reached(value.py_func, keep, seen))
        elif callable(value) and getattr(value, "__module__", "").startswith("membrane.kernels"):
            out.extend(_reached(value, keep, seen))
    return out


@pytest.mark.skipif(JIT_DISABLED, reason="no dispatchers without the JIT")
def test_a_copy_calls_no_dispatcher_but_those_kept():
    """The copies a profile reads with reach no compiled kernel through their globals but the
    sliding disc's integration (a call from Python would compile the others)."""
    for kernel in (ck.edge_state_by_id, ck.disc_profile, materials.tension):
        reached = _reached(as_python(kernel, keep=KEEP), frozenset(KEEP))
        assert [f for f in reached if isinstance(f, Dispatcher)] in ([], list(KEEP))
        compiled_first = _reached(getattr(kernel, "py_func", kernel), frozenset())
        assert any(isinstance(f, Dispatcher) for f in compiled_first)  # what the copy avoids
    from membrane import cold_start
    from membrane.kernels import load_control, pressure_control, shooting, shot
    kept = {load_control.pressure_shot, load_control.solve_load}
    reached = _reached(shooting.solve_pressure_from_python, frozenset(kept))
    assert {f for f in reached if isinstance(f, Dispatcher)} == kept
    stretch = pressure_control.solve_pressure_by_stretch_first
    assert shooting.solve_pressure_from_python.__globals__["solve_pressure_by_stretch"] is stretch
    for first, kept in ((stretch, {load_control.pressure_shot}),
                        (cold_start.newton_from_surface, {shot.shoot_to})):
        reached = _reached(first.python, frozenset(kept))
        assert {f for f in reached if isinstance(f, Dispatcher)} == kept


@pytest.mark.parametrize("name, sheet", SHEETS, ids=[n for n, _ in SHEETS])
def test_a_copy_gives_the_compiled_kernels_answer(name, sheet):
    """Edge state and contact disc at a lifted state of each contact law, and a law's tension:
    the Python copy against the compiled kernel (the same operations; numba's math library may
    differ from Python's in the last bit)."""
    eq = sheet.solve(6e3, 0.5, warn=False)
    mat, contact = sheet.kernels.mat, sheet.kernels.contact
    P, delta, rhoG, omr = eq.shot
    args = (contact, P, delta, rhoG, omr, mat, sheet.rtol)
    # (compiled, the dispatch by id takes plain arrays; the copy, a law's named tuple too)
    arrays = (np.asarray(contact, float), P, delta, rhoG, omr, np.asarray(mat, float), sheet.rtol)
    y_py, y_c = np.zeros(N_STATE), np.zeros(N_STATE)
    got = as_python(ck.edge_state_by_id, keep=KEEP)(*args, np.zeros(N_STATS), y_py)
    want = ck.edge_state_by_id(*arrays, np.zeros(N_STATS), y_c)
    assert got[0] == want[0] == 0
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(y_py, y_c, rtol=1e-14, atol=1e-15)
    for a, b in zip(as_python(ck.disc_profile, keep=KEEP)(*args, 9), ck.disc_profile(*args, 9)):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)
    tension = as_python(materials.tension)
    for e1, e2 in ((delta, delta), (0.3, 0.1), (delta, 0.0)):
        np.testing.assert_allclose(tension(mat, e1, e2), materials.tension(mat, e1, e2),
                                   rtol=1e-14)


def test_the_inverse_searches_after_the_stretchs_give_the_compiled_answer_as_python():
    """Heavy loads whose search along the stretch fails (the contact radius's route takes
    them, as 2 rows of the README's design do): the search as Python over its compiled shots
    (shooting.solve_pressure_from_python) gives the compiled search's answer to the bit
    (measured: at all 78 such states of a 13 x 24 grid, f 15-45, H 0.05-1.2)."""
    from membrane._results import buffers
    from membrane.kernels import pressure_control as pc
    from membrane.kernels import shooting
    m = Membrane()
    for f, H in ((37.5, 0.3), (37.5, 0.7), (37.5, 1.2), (40.0, 0.25)):
        guess = shooting.height_stretch_guess(H)
        first = buffers()
        assert pc.solve_pressure_by_stretch(f, H, m._mat, m._contact, m.rtol, guess, 0.0,
                                            False, *first) != 0  # the route after it, then
        py, compiled = buffers(), buffers()
        assert shooting.solve_pressure_from_python(f, H, m._mat, m._contact, m.rtol, guess,
                                                   0.0, False, *py) == 0
        assert pc.solve_pressure(f, H, m._mat, m._contact, m.rtol, guess, 0.0, False,
                                 *compiled) == 0
        np.testing.assert_array_equal(py[1], compiled[1])


def test_the_stretchs_search_as_python_gives_the_compiled_answer():
    """The search along the stretch, which a design's heavy-load rows take, runs as Python over
    its compiled shots for a process's first calls (pressure_control.PYTHON_STRETCH_SOLVES,
    while numba's cache lacks it: as_python.PythonFirst): its status, counts and answer are
    the compiled search's to the bit, cold and warm from a neighbour, where it settles and
    where it fails (the route after it takes those)."""
    from membrane._results import buffers
    from membrane.kernels import pressure_control as pc
    from membrane.kernels import shooting
    m = Membrane()
    python = pc.solve_pressure_by_stretch_first.python
    codes = []
    for f in (2.0, 12.0, 25.0, 37.5):
        for H in (0.1, 0.3, 0.55, 0.8, 1.2):
            guess = shooting.height_stretch_guess(H)
            starts = [(guess, 0.0, False)]
            warm = buffers()
            if pc.solve_pressure_by_stretch(f, H * 0.98, m._mat, m._contact, m.rtol, guess, 0.0,
                                            False, *warm) == 0:
                starts.append((warm[1][shooting.R_DELTA], warm[1][shooting.R_INNER], True))
            for start in starts:
                got, want = buffers(), buffers()
                code = python(f, H, m._mat, m._contact, m.rtol, *start, *got)
                assert code == pc.solve_pressure_by_stretch(f, H, m._mat, m._contact, m.rtol,
                                                            *start, *want), (f, H, start)
                np.testing.assert_array_equal(got[0], want[0])
                np.testing.assert_array_equal(got[1], want[1])
                codes.append(code)
    assert codes.count(0) > 20 and len(set(codes)) > 1  # settled, and failed
