"""Issue 40: the inverse modes at the floor. pressure_for and force_for by Newton on both
shooting unknowns from the cold-start surface (membrane/kernels/inverse_surface.py) take a
few integrations where the nested searches took fifty, and give the nested searches'
answer; a guess changes neither the answer nor, beyond the tolerance, its digits.

Agreement is asserted in the solver's own log variables (log P, log(l0 - 1), log(1 - rhoG)):
each route stops within the root tolerance ROOT_XTOL * rtol (1e-10) of the same discrete
root, so two answers lie within twice that of each other. (A force is pi P rhoG^2, so its
relative difference is that in log(1 - rhoG) times 2 (1 - rhoG) / rhoG: larger for a light
load's small contact, which is why forces are not compared directly.)
"""
import math

import numpy as np
import pytest

from membrane import Membrane, SlidingFriction, cold_start
from membrane.kernels.shot import ROOT_XTOL

M = Membrane()
TWO_TOL = 2.0 * ROOT_XTOL * M.rtol


def _states(n=40, seed=40):
    """Issue 40's working range: h0 uniform on 3-20 mm, F log-uniform on 0.05-3 N
    (benchmarks/solve.py draws the same)."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(3e-3, 20e-3), math.exp(rng.uniform(math.log(0.05), math.log(3.0))))
            for _ in range(n)]


STATES = _states()


def _logs(eq):
    P, delta, _, omr = eq.shot
    return np.array([math.log(P), math.log(delta), math.log(omr)])


def _apart(a, b):
    return float(np.abs(_logs(a) - _logs(b)).max())


@pytest.fixture(scope="module")
def both_routes():
    """Each state's answers by the surface's Newton and by the nested searches."""
    out = []
    for h, F in STATES:
        new_p = M.pressure_for(h, F, warn=False)
        new_f = M.force_for(h, new_p.pressure, warn=False)
        with cold_start.disabled():
            old_p = M.pressure_for(h, F, warn=False)
            old_f = M.force_for(h, new_p.pressure, warn=False)
        out.append((new_p, new_f, old_p, old_f))
    return out


def test_the_inverse_modes_take_a_few_integrations(both_routes):
    """Cold: at most 3 integrations at the median and 6 at most, each mode (the nested
    searches: about 50)."""
    for k in (0, 1):
        its = [r[k].integrations for r in both_routes]
        nested = [r[k + 2].integrations for r in both_routes]
        assert np.median(its) <= 3 and max(its) <= 6, its
        assert np.median(nested) > 20  # (the routes differ: the nested searches ran)


def test_the_answer_is_the_nested_searches(both_routes):
    for (h, F), (new_p, new_f, old_p, old_f) in zip(STATES, both_routes):
        assert _apart(new_p, old_p) <= TWO_TOL, (h, F)
        assert _apart(new_f, old_f) <= TWO_TOL, (h, F)
        assert new_p.pressure == pytest.approx(old_p.pressure, rel=TWO_TOL)
        assert new_f.height == pytest.approx(h, rel=1e3 * M.rtol)


@pytest.mark.parametrize("surface", [True, False], ids=["surface", "nested"])
def test_a_guess_leaves_the_digits(surface):
    """Warm from a state 1 % away and cold agree to the root tolerance, with the surface
    and without it (force_for's warm Newton once stopped on the height alone and left the
    stretch 1e-8 off)."""
    with (cold_start.disabled() if not surface else _nothing()):
        for h, F in STATES[:12]:
            cold_p = M.pressure_for(h, F, warn=False)
            near_p = M.pressure_for(h * 1.01, F * 0.99, warn=False)
            warm_p = M.pressure_for(h, F, guess=near_p, warn=False)
            assert _apart(warm_p, cold_p) <= TWO_TOL, (h, F)
            p = cold_p.pressure
            cold_f = M.force_for(h, p, warn=False)
            near_f = M.force_for(h * 1.01, p * 0.99, warn=False)
            warm_f = M.force_for(h, p, guess=near_f, warn=False)
            assert _apart(warm_f, cold_f) <= TWO_TOL, (h, p)
            if surface:
                assert warm_f.integrations <= 6 and warm_p.integrations <= 6


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_out_of_the_surfaces_reach_the_nested_searches_answer():
    """No contact (the plate above the free sheet), a heavy load and a law with friction
    take the nested searches, with their answers as before."""
    free = M.solve(8e3, 0.0)
    above = M.force_for(free.height * 1.1, 8e3, warn=False)
    assert not above.in_contact and above.force == 0.0
    heavy = M.pressure_for(0.012, 0.95 * M.heavy_load() * M.force_scale, warn=False)
    with cold_start.disabled():
        nested = M.pressure_for(0.012, 0.95 * M.heavy_load() * M.force_scale, warn=False)
    assert _apart(heavy, nested) == 0.0 and heavy.integrations > 6
    rough = Membrane(contact=SlidingFriction(mu=0.3))
    assert not rough.contact.inverse_from_surface
    state = rough.pressure_for(0.010, 1.0, warn=False)
    assert state.integrations > 6  # the nested searches
    assert rough.solve(state.pressure, 1.0, warn=False).height == pytest.approx(
        0.010, rel=1e3 * M.rtol)


def test_a_track_answers_as_force_for_does():
    """ForceTrack along a replay-like path (the plate through 4-16 mm and back, the pressure
    following, through a stretch where the plate is above the free sheet) gives force_for's
    forces to the root tolerance, on the fast route and, for a law with friction, on
    force_for's own."""
    from membrane.tracking import ForceTrack
    t = np.linspace(0.0, 1.0, 200)
    hs = 10e-3 + 6e-3 * np.sin(2 * np.pi * t)
    ps = 7e3 + 3e3 * np.sin(2 * np.pi * t + 0.4)
    ps[60:70] = 1e3  # free sheet below the plate: no contact, then contact again
    fast, free = [], []
    for m in (M, Membrane(contact=SlidingFriction(mu=0.3))):
        track, guess = ForceTrack(m), None
        free.append(0)
        for h, p in zip(hs, ps):
            eq = m.force_for(h, p, guess=guess, warn=False)
            guess = eq if eq.in_contact else None
            got = track.force(h, p)
            free[-1] += not eq.in_contact
            if eq.force == 0.0:
                assert got == 0.0
            else:
                # (a force's relative digits: the root tolerance in log(1 - rhoG) times
                # 2 (1 - rhoG) / rhoG, module docstring; rhoG >= 0.1 on this path)
                assert got == pytest.approx(eq.force, rel=20 * TWO_TOL), (h, p)
        fast.append(track.fast_ticks)
    # the frictionless track took the kernel's route on all but the ticks out of contact
    # and the first in it after them (each time: the first tick, and one back in contact);
    # the one with friction never
    assert free[0] > 20 and fast[0] >= len(hs) - free[0] - 3 and fast[1] == 0, (fast, free)


def test_a_smooth_track_takes_one_shot_a_tick():
    """Along a smooth path a tick apart (the plate 9 -> 11 mm in 400 ticks, 5e-4 in log h a
    tick as in exp2_ideal's replay), each tick starts from the surface's error extrapolated
    through the last three (membrane/tracking.py): its first shot is within the root
    tolerance nearly every tick, where the last tick's offset alone takes two. The forces
    stay force_for's to the root tolerance."""
    from membrane.kernels.layout import ST_INTEGRATIONS
    from membrane.tracking import ForceTrack
    n = 400
    hs = np.linspace(9e-3, 11e-3, n)
    ends = [M.pressure_for(h, 1.0, warn=False).pressure for h in (hs[0], hs[-1])]
    ps = np.linspace(*ends, n) * (1.0 + 0.01 * np.sin(np.linspace(0.0, 3.0, n)))
    track = ForceTrack(M)
    for k, (h, p) in enumerate(zip(hs, ps)):
        got = track.force(h, p)
        if k % 40 == 0:
            want = M.force_for(h, p, warn=False).force
            assert got == pytest.approx(want, rel=20 * TWO_TOL), (h, p)
    assert track.fast_ticks == n - 1  # (the first tick is force_for's)
    per_tick = track._stats[ST_INTEGRATIONS] / track.fast_ticks
    assert per_tick <= 1.2, per_tick


def test_a_track_answers_a_repeated_tick_from_its_memo():
    """A path run twice (an ideal scene's trials) takes no shot the second time and gives
    the first time's forces to the bit; ticks off the memo in between still start from the
    offsets the memo's answers carry (one shot a tick) and give force_for's forces."""
    from membrane.kernels.layout import ST_INTEGRATIONS
    from membrane.tracking import ForceTrack
    n = 200
    hs = np.linspace(9e-3, 11e-3, n)
    ends = [M.pressure_for(h, 1.0, warn=False).pressure for h in (hs[0], hs[-1])]
    ps = np.linspace(*ends, n)
    track = ForceTrack(M)
    first = [track.force(h, p) for h, p in zip(hs, ps)]
    again = [track.force(hs[0], ps[0])]  # (the first tick was force_for's: not in the memo)
    shots = track._stats[ST_INTEGRATIONS]
    again += [track.force(h, p) for h, p in zip(hs[1:], ps[1:])]
    assert again[1:] == first[1:] and again[0] == pytest.approx(first[0], rel=20 * TWO_TOL)
    assert track._stats[ST_INTEGRATIONS] == shots and track.memo_ticks == n - 1
    # every fifth tick a hair off the first run's pressure: the memo cannot answer it
    ps_off = ps.copy()
    ps_off[::5] *= 1.0 + 1e-7
    for k, (h, p) in enumerate(zip(hs, ps_off)):
        got = track.force(h, p)
        if k % 5 == 0:
            want = M.force_for(h, p, warn=False).force
            assert got == pytest.approx(want, rel=20 * TWO_TOL), (h, p)
    assert track.memo_ticks == n - 1 + n - n // 5
    per_tick = (track._stats[ST_INTEGRATIONS] - shots) / (n // 5)
    assert per_tick <= 1.2, per_tick


def _newton_step(eq, mode, c, H):
    """The surface Newton's step from a state's own shot, on a fresh shot (kernels only)."""
    from membrane._results import buffers
    from membrane.kernels import inverse_surface as I
    surf = cold_start.surface_for(M._key, M._make_surface)
    stats, res = buffers()
    step = I.step_from_state(surf, mode, c, H, *eq.shot, M.kernels.mat, M.kernels.contact,
                             M.rtol, stats, res)
    assert math.isfinite(step)
    return step


@pytest.mark.parametrize("h", [0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3, 20e-3, 25e-3])
def test_every_answer_is_a_root_to_the_tolerance(h):
    """Far outside the working range too (a micronewton on a 1 mm lift, 25 mm heights): the
    Newton step from each answer's own shot is within the root tolerance (the nested
    searches' answers were measured up to 1.6e-8 off by the same step, at 1 mm under 1 uN:
    there the two routes differ, and it is the nested one that is off)."""
    from membrane.kernels import inverse_surface as I
    checked = 0
    for F in (1e-6, 1e-3, 0.05, 1.0, 5.0):
        eq = M.pressure_for(h, F, warn=False)
        checked += eq.integrations <= 6
        if eq.integrations <= 6:  # (the surface's route: those the nested searches took
            #                        are held to the nested searches' own tolerances)
            assert _newton_step(eq, I.MODE_PRESSURE, F / M.force_scale, h / M.radius) \
                <= 2 * ROOT_XTOL * M.rtol, (h, F)
        for p in (0.8 * eq.pressure, 1.2 * eq.pressure):
            got = M.force_for(h, p, warn=False)
            if got.in_contact and got.integrations <= 6 and got.shot[3] > 0.0:
                assert _newton_step(got, I.MODE_FORCE, math.log(p / M.pressure_scale),
                                    h / M.radius) <= 2 * ROOT_XTOL * M.rtol, (h, p)
    assert checked >= 3  # most of the loads took the surface's route


@pytest.mark.nojit
def test_one_state_each_way_as_plain_python_too():
    """The surface's Newton and the nested searches on one state, each mode, also run with
    NUMBA_DISABLE_JIT=1 (the fast subset): a few integrations, the same root."""
    h, F = 0.010, 1.0
    new_p = M.pressure_for(h, F, warn=False)
    new_f = M.force_for(h, new_p.pressure, warn=False)
    with cold_start.disabled():
        old_p = M.pressure_for(h, F, warn=False)
        old_f = M.force_for(h, new_p.pressure, warn=False)
    assert new_p.integrations <= 3 and new_f.integrations <= 3
    assert old_p.integrations > 20 and old_f.integrations > 20
    assert _apart(new_p, old_p) <= TWO_TOL and _apart(new_f, old_f) <= TWO_TOL
