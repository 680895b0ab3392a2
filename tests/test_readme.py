"""The README's commands (and those of the reference pages in docs/) run as
written, so the documentation cannot drift."""
import os
import re
import shlex

import pytest

from cli_helpers import ROOT, run_cli


DOCS = ("README.md", "docs/guide.md", "docs/physics.md", "docs/tables.md", "docs/control.md", "docs/replay.md",
        "docs/accuracy-and-speed.md", "docs/design.md")


def _readme_cli_commands(files=("README.md",)):
    text = "\n".join(open(os.path.join(ROOT, f)).read() for f in files)
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    commands = []
    for block in blocks:
        for line in block.splitlines():
            line = line.split("#")[0].strip()
            if line.startswith("python cli.py"):  # in a checkout
                commands.append(shlex.split(line)[2:])
            elif line.startswith("membrane-actuator "):  # the console script: the same program
                commands.append(shlex.split(line)[1:])
    return commands


# regulator-sim serves until interrupted and stream needs it running (two
# terminals): tests/test_stream.py runs that pair as processes instead
INTERACTIVE = ("regulator-sim", "stream")


def _as_run(command):
    """What the test runs of a command: a replay's --out is replaced by a
    temporary folder, and a shipped file is the same file by name or by
    path, so two commands differing only there are one run."""
    from membrane_actuator.data_paths import KINDS, find
    c = list(command)
    if c[0] == "replay" and "--out" in c:
        del c[c.index("--out"):c.index("--out") + 2]
    def same_file(a):
        if os.path.isfile(os.path.join(ROOT, a)):
            return os.path.realpath(os.path.join(ROOT, a))
        found = find(a, *KINDS)
        return os.path.realpath(found) if found != a else a
    return tuple(same_file(a) for a in c)


# a command that two pages both show (or show with another --out, or names a
# shipped file another way) runs once
_FIRST = {}
for _c in _readme_cli_commands(DOCS):
    if _c[0] not in INTERACTIVE:
        _FIRST.setdefault(_as_run(_c), _c)
COMMANDS = list(_FIRST.values())


def test_readme_has_commands():
    assert len(COMMANDS) >= 5
    assert {c[0] for c in _readme_cli_commands(("docs/guide.md",))} >= set(INTERACTIVE)
    assert len(STREAMS) == 2 and sum("modbus" in c for c in STREAMS) == 1


STREAMS = [c for c in _readme_cli_commands(("docs/guide.md",)) if c[0] == "stream"]


@pytest.mark.parametrize("stream", STREAMS, ids=[" ".join(c[:3]) for c in STREAMS])
def test_readme_stream_example_runs(stream, tmp_path):
    """The guide's two-terminal examples (the ASCII bridge, the Modbus
    module), each with the port its simulator prints."""
    from sim_helpers import regulator_sim
    sim = ("--protocol", "modbus") if "modbus" in stream else ()
    with regulator_sim(*sim) as (port, proc):
        args = [port if a.startswith("/dev/pts") else a for a in stream]
        args = [str(tmp_path / a) if a.endswith(".parquet") else a for a in args]
        # the example streams the full 120 s trajectory; 3 s of it is the same code path
        short = tmp_path / "short.csv"
        short.write_text("t_s,height_mm\n0,5\n1.5,15\n3,5\n")
        args[args.index("--heights") + 1] = str(short)
        proc_out = run_cli(*args)
    assert proc_out.returncode == 0, proc_out.stderr
    # 301 ticks sent, less any skipped after a hiccup (a loaded machine, the
    # Modbus line at the edge of its rate)
    sent = int(re.search(r"streamed (\d+) ticks", proc_out.stdout).group(1))
    skipped = re.search(r"(\d+) skipped", proc_out.stdout)
    assert sent + (int(skipped.group(1)) if skipped else 0) == 301, proc_out.stdout


@pytest.mark.parametrize("args", COMMANDS, ids=[" ".join(c) for c in COMMANDS])
def test_readme_command_runs(args, tmp_path, monkeypatch):
    # file outputs (e.g. --profile shape.csv, --out x.parquet) land in a
    # temporary folder, as does `table` without --out (the working folder's)
    if args[0] in ("crosscheck",):  # the solid FE cross-check: the fe extra's
        pytest.importorskip("felupe", reason="crosscheck needs the fe extra "
                                             "(pip install -e '.[fe]')")
    if args[0] == "table-info":
        pass
    else:
        # (a file the checkout ships, e.g. examples/ecoflex0030_uniaxial.csv,
        # is an input and stays)
        args = [str(tmp_path / os.path.basename(a))
                if a.endswith((".csv", ".parquet", ".toml", ".png"))
                and not os.path.exists(os.path.join(ROOT, a)) else a for a in args]
        if args[0] == "figures":  # not over the committed docs/
            args += ["--quick", "--out", str(tmp_path / "figs"), "--doc",
                     str(tmp_path / "validation.md")]
        if args[0] == "bench":
            args = [a for a in args if a not in ("--out", "docs/accuracy")]
            args += ["--quick", "--out", str(tmp_path / "bench")]
        if args[0] == "replay":  # outputs into the temporary folder, not out/
            if "--out" in args:
                args[args.index("--out") + 1] = str(tmp_path / "replay")
            else:
                args += ["--out", str(tmp_path / "replay")]
    proc = run_cli(*args, cwd=tmp_path)  # from a folder of its own, as a wheel user runs them
    assert proc.returncode == 0, proc.stderr


def test_main_command_prints_what_the_readme_says():
    proc = run_cli("solve", "--pressure-kpa", 5, "--mass-g", 100)
    assert "5.01293 mm" in proc.stdout and "1.1341594" in proc.stdout  # 100 g at 9.80665


def test_readme_is_a_first_page():
    """At most 6,000 bytes, the sections a first page needs, no issue
    numbers, no path outside the repository, and a LICENSE beside it."""
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    assert len(text.encode()) <= 6000
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings == ["Install", "Quick start", "The commands people run most", "Tests",
                        "Speed", "Limits", "Documentation", "License and citation"], headings
    assert not re.search(r"\bissues? \d", text) and "../" not in text
    assert "Python 3.11" in text and "Modelling the inflation of an elastic membrane" in text
    assert os.path.exists(os.path.join(ROOT, "LICENSE"))
    for link in re.findall(r"\]\(([^)#]+)\)", text):  # every link into the repository resolves
        assert os.path.exists(os.path.join(ROOT, link)), link


def test_readme_quick_start_runs_and_prints_what_it_says(tmp_path, monkeypatch, capsys):
    """The Python quick start, run as written in an empty folder: it writes
    its figure and prints the numbers the text after it quotes."""
    import matplotlib
    matplotlib.use("Agg")
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    [code] = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert 8 <= len(code.strip().splitlines()) <= 16
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert (tmp_path / "shape.png").stat().st_size > 5000
    h0, radius = re.search(r"h0 = ([\d.]+) mm, contact radius ([\d.]+) mm", out).groups()
    pressure = re.search(r"^(\d+) Pa$", out, flags=re.M).group(1)
    said = text.split("```python", 1)[1].split("```", 2)[1]
    assert f"h0 = {h0} mm" in said and f"contact radius of {radius} mm" in said
    assert f"{pressure} Pa" in said


def test_the_guides_python_runs(monkeypatch, tmp_path):
    """docs/guide.md's Python, from an empty folder (shipped names resolve
    from anywhere; tests/test_wheel.py: from a wheel too)."""
    text = open(os.path.join(ROOT, "docs", "guide.md"), encoding="utf-8").read()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks and 'load_table("default")' in blocks[0]
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "docs/guide.md", "exec"), {})


def test_the_tutorial_runs_and_prints_what_it_says(tmp_path, monkeypatch, capsys):
    """docs/tutorial.md's Python, its blocks in order in one namespace, in
    an empty folder: fit, solve, table, replay, and the numbers it quotes."""
    text = open(os.path.join(ROOT, "docs", "tutorial.md"), encoding="utf-8").read()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 4
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for code in blocks:
        exec(compile(code, "docs/tutorial.md", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 5
    for line in printed:
        assert f"`{line}`" in text, line
    assert (tmp_path / "mine.parquet").exists()
