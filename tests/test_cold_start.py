"""Issue 16, part 1: load control from the cold-start surface. The same
answers as the bracketed search (both against a tight reference), in about
one shot instead of six, and the bracketed search wherever the surface is
wrong, absent or off its range."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from membrane import Membrane, MembraneError, MooneyRivlin, Yeoh, cold_start
from membrane.kernels import cold_start as C
from membrane.kernels import shooting as K
from membrane.kernels import status as S
from membrane._results import buffers

M = Membrane()
REF = Membrane(rtol=1e-13)
# h0 at the default rtol 1e-9 converges to about 1e-9 relative of the rtol
# 1e-13 answer (tests/test_accuracy.py; against an independent route,
# tests/test_independent.py); the root tolerance in u (0.1 rtol, the same as
# the bracketed search's) adds at most about dlog(h0)/du * 1e-10 to that
REL = 2 * M.rtol


def working_states(n, seed):
    return cold_start.working_states(M, n, seed)


STATES = working_states(60, seed=160)


@pytest.fixture(scope="module")
def bracketed():
    with cold_start.disabled():
        return [M.solve(p, F) for p, F in STATES]


def test_the_shipped_surface_serves_the_default_membrane():
    assert cold_start.surface_for(M.kernels.key, None, count=False) is not None
    assert cold_start.surface_for(Membrane(radius=0.02, thickness=0.001).kernels.key, None,
                                  count=False) is not None  # any radius, thickness
    other = Membrane(material=MooneyRivlin(8045.0, 3000.0))
    assert cold_start.surface_for(other.kernels.key, None, count=False) is None  # not shipped


def test_same_answers_as_the_bracketed_search(bracketed):
    for (p, F), old in zip(STATES, bracketed):
        new = M.solve(p, F)
        ref = REF.solve(p, F)
        assert new.height == pytest.approx(ref.height, rel=REL), (p, F)
        assert old.height == pytest.approx(ref.height, rel=REL), (p, F)
        assert new.stretch0 == pytest.approx(old.stretch0, rel=REL), (p, F)


def test_about_one_shot_per_solve_cold_and_warm(bracketed):
    """Issue 16's targets, counted (not timed): at most 3 integrations per
    cold solve on average over the working range and at most 1.5 per warm
    one (from a state 0.1 % away in pressure). Measured over 300 states:
    1.13 cold and 1.00 warm with the surface, 6.1 and 4.9 without."""
    cold = [M.solve(p, F).integrations for p, F in STATES]
    warm = [M.solve(p, F, guess=M.solve(p * 0.999, F)).integrations for p, F in STATES]
    assert np.mean(cold) <= 1.4, np.bincount(cold)
    assert np.mean(warm) <= 1.1, np.bincount(warm)
    assert np.mean([e.integrations for e in bracketed]) >= 5.0  # what the surface saves


def _central(values, h):
    """Fourth-order central first difference of values at -2h, -h, h, 2h."""
    f2m, f1m, f1p, f2p = values
    return (8.0 * (f1p - f1m) - (f2p - f2m)) / (12.0 * h)


def test_the_reads_error_estimates_bound_its_errors():
    """At random working-range states the surface's log slope and outputs'
    log-derivatives are within the read's own error estimates of the same
    derivatives measured by shots around the root at rtol 1e-11 (an
    independent measurement: other shots, a tighter rtol, no interpolation).
    Measured over 200 states: the estimate is 1.2 to 30 times the error."""
    surf = cold_start.surface_for(M.kernels.key, None, count=False)
    h = 1e-3
    for p, F in working_states(40, seed=1601):
        P, delta, rho_g, omr = M.solve(p, F).shot
        u = math.log(delta)
        read = np.empty(C.N_READ)
        assert C.surface_read(surf, P, omr, read)
        rows = []
        for k in (-2, -1, 1, 2):
            stats, res = buffers()
            K.shoot(P, math.exp(u + k * h), rho_g, omr, M.kernels.mat, M.kernels.contact, 1e-11, stats, res,
                    K.PROBLEM_MEMBRANE)
            rows.append([res[K.R_RESIDUAL], math.log(res[K.R_HEIGHT]),
                         math.log(res[K.R_VOLUME]), math.log(res[K.R_W])])
        d = _central(np.array(rows), h)
        assert abs(math.log(read[C.O_SLOPE] / d[0])) <= read[C.O_SLOPE_ERR], (p, F)
        for k, o in enumerate((C.O_LH, C.O_LV, C.O_LW)):
            assert abs(read[o] - d[1 + k]) <= read[C.O_DERIV_ERR], (p, F, k)


def test_a_one_shot_answer_is_the_shot_at_its_root():
    """An answer taken from one shot (its outputs moved along the surface's
    log-derivatives to the root the surface's slope puts it at) against a
    fresh shot at that root: the same height, volume and contact radius to
    the integration's rtol, and a residual resolved as a root's."""
    one = 0
    for p, F in STATES:
        eq = M.solve(p, F)
        if eq.integrations != 1:
            continue
        one += 1
        P, delta, rho_g, omr = eq.shot
        stats, res = buffers()
        K.shoot(P, delta, rho_g, omr, M.kernels.mat, M.kernels.contact, M.rtol, stats, res, K.PROBLEM_MEMBRANE)
        assert K.converged(res, M.rtol), (p, F)
        r0 = M.radius
        assert eq.height == pytest.approx(res[K.R_HEIGHT] * r0, rel=REL), (p, F)
        assert eq.volume == pytest.approx(res[K.R_VOLUME] * r0 ** 3, rel=REL), (p, F)
        assert eq.contact_radius == pytest.approx(res[K.R_XG] * r0, rel=REL), (p, F)
    assert one >= 0.7 * len(STATES)


@pytest.mark.parametrize("rtol", [1e-6, 1e-11])
def test_one_shot_answers_keep_to_any_rtol(rtol):
    """The surface is built at rtol 1e-9 whatever the Membrane's; its bounds
    scale with the Membrane's root tolerance (0.1 rtol), so a loose rtol
    takes one shot nearly always and a tight one rarely, and either way the
    answer is as close to the reference as the bracketed search's (measured,
    in units of rtol: 0.55 and 0.20 for both routes at 1e-5 and 1e-11)."""
    m = Membrane(rtol=rtol)
    states = working_states(20, seed=1602)
    new = [m.solve(p, F) for p, F in states]
    with cold_start.disabled():
        old = [m.solve(p, F) for p, F in states]
    for (p, F), a, b in zip(states, new, old):
        ref = REF.solve(p, F)
        assert a.height == pytest.approx(ref.height, rel=2 * rtol), (p, F)
        assert a.stretch0 == pytest.approx(b.stretch0, rel=2 * rtol), (p, F)
    assert np.mean([e.integrations for e in new]) < np.mean([e.integrations for e in old]) - 3


def _kernel_solve(surf, p, F, membrane=M):
    P = p / membrane.pressure_scale
    area = math.pi * membrane.radius ** 2 * p
    rho_g = math.sqrt(F / area)
    omr = (area - F) / area / (1.0 + rho_g)
    stats, res = buffers()
    code = cold_start.solve_load(P, rho_g, omr, membrane.kernels.mat, membrane.kernels.contact,
                                 membrane.rtol, surf, membrane.kernels.guess, math.nan,
                                 math.nan, math.nan, math.nan, stats, res)
    return code, 1.0 + res[K.R_DELTA], stats[K.ST_INTEGRATIONS], res[K.R_HEIGHT]


def _damaged(how):
    surf = cold_start.surface_for(M.kernels.key, None, count=False).copy()
    n = int(surf[C.SF_NA] * surf[C.SF_NB])
    g, s, c, lh = (slice(C.SF_HEAD + k * n, C.SF_HEAD + (k + 1) * n)
                   for k in (C.L_G, C.L_S, C.L_C, C.L_LH))
    noise = np.random.default_rng(16).normal(0.0, 0.05, n)
    if how == "start far too high":
        surf[g] += 1.5
    elif how == "start a little low":
        surf[g] -= 0.2
    elif how == "slope noisy at its nodes":
        surf[s] += noise
    elif how == "curvature of the wrong sign":
        surf[c] *= -3.0
    elif how == "height's derivative noisy at its nodes":
        surf[lh] += noise
    elif how == "no nodes":
        surf[g] = math.nan
    return surf


@pytest.mark.parametrize("how", ["start far too high", "start a little low",
                                 "slope noisy at its nodes", "curvature of the wrong sign",
                                 "height's derivative noisy at its nodes", "no nodes"])
def test_a_wrong_surface_costs_shots_never_the_answer(bracketed, how):
    """Damage the read can see (its start and curvature enter only through
    shots and bounds; noise at the slope's or a derivative's nodes shows in
    its error estimates). A uniformly wrong slope or derivative layer it
    cannot see: a one-shot answer rests on them to first order in its step
    (docs/accuracy-and-speed.md), which is why the shipped file is checked
    against a fresh build and read only for its own key and layout."""
    surf = _damaged(how)
    shots = []
    for (p, F), old in list(zip(STATES, bracketed))[::4]:
        code, l0, n, h0 = _kernel_solve(surf, p, F)
        assert code == S.OK, (how, p, F)
        assert l0 == pytest.approx(old.stretch0, rel=REL), (how, p, F)
        assert h0 * M.radius == pytest.approx(old.height, rel=REL), (how, p, F)
        shots.append(n)
    if how != "curvature of the wrong sign":  # (a small term: costs little)
        assert np.mean(shots) > 1.5  # it did cost shots (the damage was real)


def test_off_the_surface_the_bracketed_search_answers():
    """A small thick sheet at 0.03 Pa: P = 1.9e-6, below the surface's 3.7e-6."""
    small = Membrane(radius=0.005, thickness=0.005)
    P = 0.03 / small.pressure_scale
    assert P < math.exp(cold_start.LOG_P_RANGE[0])
    out = np.empty(C.N_READ)
    surf = cold_start.surface_for(small.kernels.key, None, count=False)
    assert not C.surface_read(surf, P, 0.5, out)
    new = small.solve(0.03, 1e-7)
    with cold_start.disabled():
        old = small.solve(0.03, 1e-7)
    assert new.stretch0 == old.stretch0 and new.integrations == old.integrations


def test_another_material_builds_its_surface_after_enough_cold_solves(monkeypatch):
    """Not shipped: the bracketed search until BUILD_AFTER cold solves, then
    the material's own surface, with the same answers."""
    mat = MooneyRivlin(9000.0, 3000.0)  # (C2/C1 = 1/3: no limit point to scan for)
    m = Membrane(material=mat)
    assert not m._scan
    monkeypatch.setattr(cold_start, "BUILD_AFTER", 3)
    monkeypatch.setitem(cold_start._COLD_SOLVES, m.kernels.key, 0)
    cold_start._SURFACES.pop(m.kernels.key, None)
    states = STATES[:12]
    first = [m.solve(p, F) for p, F in states[:2]]
    assert m.kernels.key not in cold_start._SURFACES
    later = [m.solve(p, F) for p, F in states]  # the first of these builds it
    assert m.kernels.key in cold_start._SURFACES
    assert np.mean([e.integrations for e in later[1:]]) <= 2.5
    with cold_start.disabled():
        old = [m.solve(p, F) for p, F in states]
    for a, b in zip(first + later[2:], old[:2] + old[2:]):
        assert a.stretch0 == pytest.approx(b.stretch0, rel=REL)
    cold_start._SURFACES.pop(m.kernels.key, None)


def test_the_shipped_surface_is_current():
    """A fresh build agrees with the shipped file (a change to the equations
    that moves the roots shows here; the shipped file would only be slower,
    since it only starts the search, but it should be regenerated:
    python -m membrane_actuator.regenerate.cold_start_surface)."""
    fresh = cold_start.build_for(M)
    shipped = cold_start.surface_for(M.kernels.key, None, count=False)
    assert fresh.shape == shipped.shape
    assert np.array_equal(np.isnan(fresh), np.isnan(shipped))
    ok = ~np.isnan(fresh)
    # the nodes are roots to 0.1 rtol in u and slopes from central differences
    # of residuals good to rtol: 1e-6 is far above their noise and far below
    # the interpolation's own error
    np.testing.assert_allclose(fresh[ok], shipped[ok], rtol=0, atol=1e-6)


def test_the_shipped_turning_load_is_the_scans():
    """The default membrane's heavy load ships beside its surface (a default
    solve then compiles no path scan); it is what the scan finds."""
    from membrane import model
    shipped = cold_start.shipped_heavy_load(M.kernels.key)
    assert shipped is not None and math.isfinite(shipped)
    assert shipped == model._first_turning_load(M.kernels.mat, M.kernels.contact)
    assert cold_start.shipped_heavy_load(Membrane(material=MooneyRivlin(8045, 0)).kernels.key) is None


def test_a_surface_of_another_layout_is_not_read(tmp_path, monkeypatch):
    """A shipped file of an older layout (three layers, before the one-shot
    answers) or a damaged one is treated as absent, not read with this
    code's layout (its reads would run past its end)."""
    surf = cold_start.surface_for(M.kernels.key, None, count=False)
    assert cold_start.fits_layout(surf)
    n = cold_start.nodes(surf)
    old = surf[:C.SF_HEAD + 3 * n]
    assert not cold_start.fits_layout(old)
    for name, data in (("old.npz", old), ("bad.npz", None)):
        path = tmp_path / name
        if data is None:
            path.write_bytes(b"PK\x03\x04 not a zip")
        else:
            np.savez(path, mat=M.kernels.mat, contact=M.kernels.contact, surface=data)
        monkeypatch.setattr(cold_start, "SHIPPED", str(path))
        monkeypatch.setattr(cold_start, "_SHIPPED", [])
        monkeypatch.setattr(cold_start, "_SURFACES", {})
        assert cold_start.surface_for(M.kernels.key, None, count=False) is None, name


def test_the_shipped_file_is_written_whole(tmp_path):
    out = tmp_path / "s.npz"
    solved, n = cold_start.write_default(Membrane(), str(out))
    assert solved > 0.9 * n and sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]
    with np.load(out) as z:
        assert np.array_equal(z["mat"], M.kernels.mat)


@pytest.mark.nojit
def test_the_surface_route_runs_as_plain_python():
    """The same kernels without numba (NUMBA_DISABLE_JIT=1 in the nojit run)."""
    for p, F in STATES[:3]:
        new = M.solve(p, F)
        with cold_start.disabled():
            old = M.solve(p, F)
        assert new.stretch0 == pytest.approx(old.stretch0, rel=REL)
        assert new.integrations < old.integrations


def test_the_fast_equilibrium_is_the_dataclass():
    """model._new_equilibrium (the hot path's constructor) builds the same
    frozen object as Equilibrium(...): equal, same repr and hash, frozen."""
    import dataclasses

    from membrane.model import EQ_NAMES, Equilibrium
    eq = M.solve(8e3, 1.0)
    assert set(eq.__dict__) == EQ_NAMES
    same = Equilibrium(**{f.name: getattr(eq, f.name) for f in dataclasses.fields(eq)})
    assert same == eq and repr(same) == repr(eq) and hash(same) == hash(eq)
    with pytest.raises(dataclasses.FrozenInstanceError):
        eq.height = 1.0


def test_a_law_with_heavy_loads_keeps_its_stable_root():
    """Ecoflex in Yeoh's form (benchmarks/solve.py's fit): its path turns
    under loads from 0.9 N, so most working-range states are heavy. Those
    with one equilibrium start from the surface (nodes there may hold any
    branch's root); those inside a window of three take Newton from the
    surface's start below the hump's top, inside the bracket that holds
    only the smallest-stretch root, where the march down from the hump
    took Brent: every answer is the bracketed route's, the stable root."""
    m = Membrane(material=Yeoh(13871.83, -1132.581, 125.8357))
    assert not m._scan and m.heavy_load() * m.force_scale < 1.0
    m.prepare_cold_start()
    states = working_states(60, seed=161)
    new = [m.solve(p, F) for p, F in states]
    with cold_start.disabled():
        old = [m.solve(p, F) for p, F in states]
    heavy = 0
    for (p, F), a, b in zip(states, new, old):
        assert a.stretch0 == pytest.approx(b.stretch0, rel=REL), (p, F)
        assert a.branch == b.branch
        heavy += F >= m.heavy_load() * m.force_scale
    assert heavy >= 15  # (F is log-uniform: about 40 % of states)
    # the states the surface serves: every one outside the windows (the path
    # following inside them takes tens to hundreds of shots either way)
    fast = [(a.integrations, b.integrations) for a, b in zip(new, old) if b.integrations <= 12]
    assert len(fast) >= 30 and np.mean([a for a, _ in fast]) <= 3.0, fast
    cold_start._SURFACES.pop(m.kernels.key, None)


def test_inside_a_window_newton_below_the_hump_finds_the_stable_root():
    """The same Yeoh fit, on states drawn inside its windows of three
    equilibria (as membrane.verification.window_check draws them): Newton from the
    surface's start below the hump's top returns the march's root and
    branch, in fewer shots (measured: 5.9 against 8.9 on these 25 states;
    python -m membrane.verification.window_check, 203 Yeoh states: median 9 to 5)."""
    m = Membrane(material=Yeoh(13871.83, -1132.581, 125.8357))
    m.prepare_cold_start()
    w = m.window_table()
    rng = np.random.default_rng(1603)
    states = []
    while len(states) < 25:
        i = int(rng.integers(1, w.loads.size))
        if math.isnan(w.lows[i]) or math.isnan(w.lows[i - 1]):
            continue
        f = math.exp(rng.uniform(math.log(w.loads[i - 1]), math.log(w.loads[i])))
        lo, hi = max(w.lows[i], w.lows[i - 1]), min(w.highs[i], w.highs[i - 1])
        if not lo < hi or w.hump_top(f) is None:
            continue
        p, F = rng.uniform(lo, hi) * f * m.pressure_scale, f * m.force_scale
        if m.p_min(F) * 1.001 < p < 60e3:  # (a heavy window can reach below p_min)
            states.append((p, F))
    new = [m.solve(p, F) for p, F in states]
    with cold_start.disabled():
        old = [m.solve(p, F) for p, F in states]
    for (p, F), a, b in zip(states, new, old):
        assert a.stretch0 == pytest.approx(b.stretch0, rel=REL), (p, F)
        assert a.branch == b.branch, (p, F)
    short = [(a.integrations, b.integrations) for a, b in zip(new, old) if b.integrations <= 20]
    assert len(short) >= 10, short
    assert np.mean([a for a, _ in short]) < np.mean([b for _, b in short]) - 2, short
    cold_start._SURFACES.pop(m.kernels.key, None)


@settings(max_examples=80, deadline=None)
@given(radius=st.floats(0.005, 0.05), thickness=st.floats(0.0005, 0.005),
       excess=st.floats(1e-9, 30.0), force=st.floats(1e-6, 8.0))
def test_any_sheet_and_state_the_bracketed_answer(radius, thickness, excess, force):
    """Any radius and thickness of the default silicone (one surface serves
    them all, non-dimensionally), any load, from a billionth above p_min to
    thirty times it: the surface's answer is the bracketed search's root and
    as accurate as the default rtol promises, or both refuse the state
    alike. (This found the bracketed search stopping on a residual "at the
    noise" where dR/du is small against the residual's scale, a light load on
    a wide annulus, up to 2e-7 off in u and h0 1e-8 off; it now stops there
    only within the root tolerance by the slope, kernels.shooting.settled_at.)"""
    m = Membrane(radius=radius, thickness=thickness)
    p = m.p_min(force) * (1.0 + excess)

    def outcome():
        try:
            return m.solve(p, force)
        except MembraneError as exc:
            return type(exc)
    new = outcome()
    with cold_start.disabled():
        old = outcome()
    if isinstance(old, type) or isinstance(new, type):
        assert new is old
        return
    assert new.stretch0 == pytest.approx(old.stretch0, rel=REL)
    assert new.height == pytest.approx(old.height, rel=REL)
    assert new.branch == old.branch
    # against the reference, the integration's own error: a few rtol at the
    # extremes drawn here (4.1 rtol measured at f = 64, P = 20.6, 1.6 % above
    # p_min, scaling with rtol: the RK45's, not the root's)
    ref = Membrane(radius=radius, thickness=thickness, rtol=1e-13).solve(p, force)
    assert new.height == pytest.approx(ref.height, rel=10 * M.rtol)


def test_a_settled_solve_leaves_the_bracketed_search_uncompiled():
    """The surface's Newton and the search it hands over to are separate
    kernels: a solve the Newton settles (5 kPa, 1 N: one shot) never makes
    numba compile or load the search, so a first command does not pay for it;
    a state off the surface (60 kPa: log P above its top) takes the search.
    In a process of its own, where nothing else has called them."""
    import subprocess
    import sys
    code = ("import warnings; warnings.simplefilter('ignore')\n"
            "from membrane import Membrane\n"
            "from membrane.kernels import cold_start as C, shooting\n"
            "m = Membrane()\n"
            "eq = m.solve(5e3, 1.0)\n"
            "print(eq.integrations, len(shooting.solve_load.signatures),\n"
            "      len(C.search_after_newton.signatures))\n"
            "m.solve(60e3, 1.0)\n"
            "print(len(shooting.solve_load.signatures))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    settled, off = proc.stdout.split("\n")[:2]
    assert settled.split() == ["1", "0", "0"]
    assert off == "1"


def _newton_args(surf, p, F, near=(math.nan,) * 3, membrane=M):
    """The Newton from the surface's arguments at (p, F), as cold_start.solve_load passes them."""
    P = p / membrane.pressure_scale
    area = math.pi * membrane.radius ** 2 * p
    rho_g = math.sqrt(F / area)
    omr = (area - F) / area / (1.0 + rho_g)
    return (P, rho_g, omr, membrane.kernels.mat, membrane.kernels.contact, membrane.rtol, surf,
            *near)


def _newton(newton, args):
    stats, res = buffers()
    found = np.full(C.N_FOUND, np.nan)
    return newton(*args, stats, res, found), stats, res, found


def test_the_newton_as_python_is_the_compiled_kernels_to_the_bit():
    """A process's first Newtons from the surface run as Python (cold_start.PYTHON_NEWTONS,
    while the compiled kernel is not in numba's cache): the compiled kernel's status, counts,
    answer and what it hands over, to the bit. At 300 working-range states, cold and from a
    neighbour 0.2 % lower in pressure, and on two damaged surfaces, whose Newtons take more
    shots or hand over to the bracketed search."""
    surf = cold_start.surface_for(M.kernels.key, None, count=False)
    states = working_states(300, seed=1225)
    cases = [(surf, p, F, (math.nan,) * 3) for p, F in states]
    for p, F in states[:100]:
        near = M.solve(p * 0.998, F, warn=False)
        if near.lifted:
            cases.append((surf, p, F, cold_start.start_near(near)))
    for how in ("start far too high", "curvature of the wrong sign"):
        cases += [(_damaged(how), p, F, (math.nan,) * 3) for p, F in states[::3]]
    codes = []
    for surface, p, F, near in cases:
        args = _newton_args(surface, p, F, near)
        code, stats, res, found = _newton(cold_start.newton_from_surface.python, args)
        want = _newton(C.newton_from_surface, args)
        assert code == want[0], (p, F, near)
        for got, expected in zip((stats, res, found), want[1:]):
            np.testing.assert_array_equal(got, expected, err_msg=f"{(p, F, near)}")
        codes.append(code)
    assert codes.count(S.OK) > 300 and codes.count(C.HANDED_OVER) > 10  # both ways out


def test_the_newton_runs_as_python_until_it_pays_to_compile(monkeypatch, tmp_path):
    """Python while the compiled Newton is not in numba's cache, until PYTHON_NEWTONS calls
    have run as Python in this process and earlier ones on the cache (the count a process
    leaves beside it); then the compiled kernel, and the compiled kernel at once where the
    cache holds it. Each kind of arguments counts apart in a process (a law's named tuple, a
    plain array)."""
    from membrane.kernels import as_python
    from membrane.kernels.shot import shoot_to
    assert cold_start.newton_from_surface.calls == cold_start.PYTHON_NEWTONS
    args = _newton_args(cold_start.surface_for(M.kernels.key, None, count=False), 5e3, 1.0)
    arrays = args[:3] + (np.asarray(args[3], float),) + args[4:]
    compiled = C.newton_from_surface

    def process(calls, cached=False):
        monkeypatch.setattr(as_python, "in_cache", lambda *a: cached)
        newton = as_python.PythonFirst(compiled, keep=(shoot_to,), calls=5)
        newton.count_file = str(tmp_path / "newton.python-calls")
        routes = ["python" if newton.route(args) is newton.python else "compiled"
                  for _ in range(calls)]
        newton.save_count()  # (as at the process's exit)
        return routes, newton

    assert process(3)[0] == ["python"] * 3
    routes, newton = process(4)  # a later process: 3 on record
    assert routes == ["python"] * 2 + ["compiled"] * 2
    assert newton.route(arrays) is compiled  # (the plain array's kind: 5 on record)
    assert (tmp_path / "newton.python-calls").read_text() == "5\n"
    assert process(2)[0] == ["compiled"] * 2
    (tmp_path / "newton.python-calls").unlink()
    routes, newton = process(6)
    assert routes == ["python"] * 5 + ["compiled"]
    assert newton.route(arrays) is compiled  # (5 on record now)
    (tmp_path / "newton.python-calls").unlink()
    monkeypatch.setattr(as_python, "in_cache", lambda *a: False)
    newton = as_python.PythonFirst(compiled, keep=(shoot_to,), calls=5)
    newton.count_file = str(tmp_path / "newton.python-calls")
    assert [newton.route(args) for _ in range(6)] == [newton.python] * 5 + [compiled]
    assert newton.route(arrays) is newton.python  # its own count in the process
    assert process(3, cached=True)[0] == ["compiled"] * 3
