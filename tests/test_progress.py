"""Long work shows a progress bar (tqdm, on stderr) where a person watches:
on a terminal, not in a pipe, not under --json."""
from cli_helpers import run_cli, run_on_a_terminal as _on_a_terminal

SHORT_SCENE = """
[run]
name = "short"
rate_hz = 20
trials = 1
settle_s = 1
[trajectory]
trial_s = 6
[targets]
force_n = [1.0]
"""


def test_replay_shows_its_ticks_on_a_terminal_only(tmp_path):
    scene = tmp_path / "short.toml"
    scene.write_text(SHORT_SCENE)
    shown = _on_a_terminal("replay", "--scene", scene, "--out", tmp_path / "a")
    assert "tick/s" in shown or "s/tick" in shown  # tqdm's rate field: the bar
    quiet = run_cli("replay", "--scene", scene, "--out", tmp_path / "b")
    assert quiet.returncode == 0 and "tick/s" not in quiet.stderr and "%|" not in quiet.stderr


def test_design_shows_its_grid_and_confirmations_not_under_json(tmp_path):
    args = ("design", "--mass-g", 50, "--stroke-mm", 8, "--p-max-kpa", 10)
    shown = _on_a_terminal(*args)
    assert "design grid" in shown and "confirming" in shown
    assert "design grid" not in _on_a_terminal(*args, "--json")  # (in a pipe: test_replay's)


def test_stream_shows_a_live_line_on_a_terminal_and_draws_its_log(tmp_path):
    from sim_helpers import regulator_sim
    heights = tmp_path / "h.csv"
    heights.write_text("t_s,height_mm\n0,5\n1,12\n2,5\n")
    with regulator_sim("--ideal") as (port, proc):
        shown = _on_a_terminal("stream", "--port", port, "--force-n", 1, "--heights", heights,
                               "--plot", tmp_path / "run.png")
        quiet = run_cli("stream", "--port", port, "--force-n", 1, "--heights", heights)
    lines = [seg for seg in shown.split("\r") if "p set" in seg]
    assert len(lines) >= 4, shown  # about four a second over the 2 s
    import re
    seen = [float(x) for x in re.findall(r" h +([\d.]+) mm", shown)]
    assert 5.0 <= min(seen) < 7.0 and 10.0 < max(seen) <= 12.0, seen  # the trajectory, live
    assert "streamed" in shown and (tmp_path / "run.png").read_bytes()[:4] == b"\x89PNG"
    assert quiet.returncode == 0 and "p set" not in quiet.stderr  # not in a pipe


def test_crosscheck_counts_its_fe_solves_on_a_terminal():
    import pytest
    pytest.importorskip("felupe", reason='felupe not installed: pip install -e ".[fe]"')
    shown = _on_a_terminal("crosscheck", "--pressure-kpa", 8, "--mass-g", 100,
                           "--elements-through-thickness", 2)
    assert "solid FE, 2 through" in shown and "solid FE, 1 through" in shown
    assert "FE solve/s" in shown or "s/FE solve" in shown


def test_a_fit_to_inflation_data_counts_its_evaluations(tmp_path):
    """Each evaluation of an inflation fit solves the membrane at every data
    point: its count shows on a terminal; a homogeneous fit shows none."""
    import numpy as np
    import pandas as pd
    from membrane import Membrane
    m = Membrane()
    rows = [(p, F, m.solve(p, F).height) for p in (5e3, 8e3, 11e3) for F in (0.2, 1.0)]
    path = tmp_path / "inflation.csv"
    pd.DataFrame(np.array(rows), columns=["pressure_pa", "force_n", "height_m"]).to_csv(
        path, index=False)
    shown = _on_a_terminal("fit", "--law", "mooney-rivlin", "--inflation", path)
    assert "fitting" in shown and ("evaluation/s" in shown or "s/evaluation" in shown)
    assert "fitting" not in _on_a_terminal("fit", "--law", "gent", "--uniaxial",
                                           "ecoflex0030_uniaxial")


def test_a_large_homogeneous_fit_shows_progress(tmp_path):
    """Over 100,000 test points a fit takes seconds: it counts its evaluations."""
    import numpy as np
    import pandas as pd
    from membrane.applications.fitting import nominal_stress
    from membrane.materials import NeoHookean
    stretch = np.linspace(1.01, 3.0, 120_000)
    frame = pd.DataFrame({"stretch": stretch,
                          "stress_pa": nominal_stress(NeoHookean(8045.0), "uniaxial", stretch)})
    path = tmp_path / "large.csv"
    frame.to_csv(path, index=False)
    shown = _on_a_terminal("fit", "--law", "neo-hookean", "--uniaxial", path)
    assert "fitting" in shown and ("evaluation/s" in shown or "s/evaluation" in shown)
