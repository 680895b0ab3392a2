"""Issue 10, item 14: heavy loads, where p(h0) is not monotone and a pressure
holds three equilibria (from about 11 N on the default membrane).

The reference is a scan of the equilibrium path by height: pressure_for at
each height of a fine grid (the state at a given height is unique, so every
one must converge), each checked by a round trip through force_for. Where
that curve crosses a pressure three times, load control must return the
lowest crossing (the smallest stretch, on a rising branch: stable under
pressure control) and say that others exist."""
import numpy as np
import pytest

from cli_helpers import run_json, run_cli
from membrane import Membrane
from membrane import tables as tb

M = Membrane()
HEIGHTS = np.geomspace(0.0003, 0.06, 70)  # past the valley: the third branch rises from ~20 mm


@pytest.fixture(scope="module", params=[15.0, 20.0])
def path(request):
    F = request.param
    states = [M.pressure_for(h, F) for h in HEIGHTS]  # must all converge
    return F, np.array([s.pressure for s in states]), states


def test_the_inverse_modes_converge_and_round_trip(path):
    """Each state stands at the height asked for and holds the force asked
    for (force_for at its pressure gives F back); three of them, on both
    sides of the turns, against the independent scipy route at 1e-8
    (tests/test_independent.py says why that bound)."""
    from scipy_route import height_at
    F, pressures, states = path
    for h, s in zip(HEIGHTS[::5], states[::5]):
        assert s.height == pytest.approx(h, rel=1e-9) and s.force == pytest.approx(F, rel=1e-12)
        back = M.force_for(h, s.pressure)
        assert back.force == pytest.approx(F, rel=1e-6)
    for h, s in list(zip(HEIGHTS, states))[12::25]:
        assert height_at(M, s.pressure, F, s.stretch0) == pytest.approx(h, rel=1e-8)
    assert (np.diff(pressures) < 0).any()  # the path turns: this is a heavy load


def test_load_control_returns_the_lowest_stable_crossing(path):
    F, pressures, _ = path
    falling = np.diff(pressures) < 0
    i_peak = int(np.argmax(falling))  # the first local maximum, then the valley after it
    i_valley = i_peak + int(np.argmax(~falling[i_peak:]))
    # between the turns (and above p_min, below which the load rests on the
    # flat sheet): three crossings
    p = 0.5 * (pressures[i_peak] + max(pressures[i_valley], M.p_min(F)))
    crossings = np.nonzero(np.diff(np.sign(pressures - p)))[0]
    assert len(crossings) == 3
    k = crossings[0]
    h_lowest = np.interp(p, pressures[k:k + 2], HEIGHTS[k:k + 2])
    eq = M.solve(p, F)
    assert eq.height == pytest.approx(h_lowest, rel=2e-2)  # linear interpolation of the scan
    assert M.pressure_for(eq.height, F).pressure == pytest.approx(p, rel=1e-7)
    assert "3 equilibria" in eq.branch and eq.stable


def test_the_reported_cases_from_the_command_line():
    low = run_json("solve", "--pressure-kpa", 23.317622, "--force-n", 15)
    assert low["height_mm"] == pytest.approx(1.28, abs=0.01)
    text = run_cli("solve", "--pressure-kpa", 23.317622, "--force-n", 15).stdout
    assert "of 3 equilibria" in text
    high = run_json("solve", "--height-mm", 20, "--force-n", 15)
    assert high["pressure_kpa"] == pytest.approx(23.3176, rel=1e-4)
    out = run_json("solve", "--height-mm", 10, "--force-n", 20)
    assert out["force_n"] == 20 and out["pressure_kpa"] > 20


def test_a_table_to_20_n_has_no_failed_node():
    frame, _, _, _ = tb.generate(M, h_max=0.020, h_count=21, f_max=20.0, f_count=11,
                                 progress=False)
    assert set(frame.status.astype(str)) <= {"ok", "not_lifted"}
    heavy = frame[(frame.force_n == 20.0) & (frame.status == "ok")]
    for row in heavy.iloc[::4].itertuples():
        assert M.force_for(row.height_m, row.pressure_pa).force == pytest.approx(20.0, rel=1e-6)


def test_below_the_heavy_loads_the_fast_search_is_kept():
    """The turning load is found per material, once: for the default membrane
    the path turns above 4 N, so the tables and the controller's range take
    the fast search (and their answers did not change)."""
    assert 4.0 < M.heavy_load() * M.force_scale < 12.0
