"""The command line as a package: every command's help has a description, its
defaults said one way and a runnable example; --version prints the one
version; the program is named as the user typed it; the entry point at the
root stays thin."""
import os
import re
import subprocess
import sys

import pytest

from cli_helpers import ROOT, run_cli

pytestmark = pytest.mark.nojit


def _version():
    text = open(os.path.join(ROOT, "membrane", "_version.py")).read()
    return re.search(r'__version__ = "([^"]+)"', text).group(1)


def _subparsers(parser):
    import argparse
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_command_has_a_description_and_examples():
    from membrane_actuator.cli.main import COMMANDS, build_parser
    subs = _subparsers(build_parser("membrane-actuator"))
    assert set(subs) == {m.NAME for m in COMMANDS}
    for name, p in subs.items():
        text = p.format_help()
        assert p.description and len(p.description) > 40, name
        examples = text.split("examples:\n", 1)[1].strip().splitlines()
        assert examples and all(line.strip().startswith(f"membrane-actuator {name}")
                                for line in examples), (name, examples)
        # no reStructuredText markup
        assert "``" not in text and ":mod:" not in text and ":func:" not in text, name


def test_examples_parse():
    """Each example is a valid command line for its command (parsed, not run)."""
    import shlex

    from membrane_actuator.cli.main import COMMANDS, build_parser
    parser = build_parser("cli.py")
    for module in COMMANDS:
        for line in module.EXAMPLES.strip().splitlines():
            args = parser.parse_args(shlex.split(line))
            assert args.command == module.NAME, line


def test_defaults_are_shown_the_same_way():
    from membrane_actuator.cli.main import build_parser
    text = _subparsers(build_parser("x"))["stream"].format_help()
    text = " ".join(text.split())
    assert "(default: 100)" in text and "(default: 20)" in text  # --rate-hz, --ceiling-kpa
    assert "(default: 50)" in text and "(default: 2)" in text  # --timeout-ms, --retries


def test_version_and_program_name():
    out = run_cli("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"cli.py {_version()}"
    out = subprocess.run([sys.executable, "-m", "membrane_actuator", "--version"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == f"python -m membrane_actuator {_version()}"
    bad = run_cli("solve", "--pressure-kpa", "-1", "--mass-g", "1")
    assert bad.returncode == 2 and bad.stderr.startswith("cli.py solve: error: --pressure-kpa")


def test_the_house_stays_small():
    """cli.py is a few lines; no module of the command line is over 300."""
    assert len(open(os.path.join(ROOT, "cli.py")).read().splitlines()) <= 10
    folder = os.path.join(ROOT, "membrane_actuator", "cli")
    long = {f: n for f in os.listdir(folder) if f.endswith(".py")
            for n in [len(open(os.path.join(folder, f)).read().splitlines())] if n > 300}
    assert not long


def test_help_imports_no_model():
    """Building the parser and printing help imports no compiler, pandas or
    pyserial: `--help` answers at once."""
    code = ("import sys; from membrane_actuator.cli.main import build_parser; "
            "p = build_parser('x'); p.format_help(); "
            "print(sorted(m for m in ('numba', 'pandas', 'serial', 'matplotlib', 'scipy') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr



# records OPENBLAS_NUM_THREADS as numpy starts to load (OpenBLAS reads it then, once)
_NUMPY_SPY = """
import os, sys
seen = []
class Spy:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and not seen:
            seen.append(os.environ.get("OPENBLAS_NUM_THREADS"))
sys.meta_path.insert(0, Spy())
from membrane_actuator.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print(seen)
"""


@pytest.mark.parametrize("argv, threads", [
    (["solve", "--pressure-kpa", "5", "--mass-g", "100"], "1"),
    (["--debug", "table-info", "--help"], "1"),
    (["crosscheck", "--help"], None),  # MANY_THREADS: its FE linear algebra may use them
])
def test_numpy_loads_with_one_blas_thread_but_for_the_fe_command(argv, threads):
    """OpenBLAS's thread pool only spins under the commands' scalar kernels (0.2 s of a warm
    solve's CPU): the variable is set before numpy loads, which building the parser already
    does (the contact laws' options), and left alone for crosscheck."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", _NUMPY_SPY.format(argv=argv)], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == repr([threads]), out.stdout + out.stderr


def test_no_option_takes_pascals_and_old_names_still_work(capsys):
    """Every pressure option is in kPa (issue 39): no --help names an option
    ending in -pa; an old name (--dead-band-pa, table's --workers) still
    works for one release, converted, with a notice, and is not in --help."""
    import re

    from membrane_actuator.cli.main import build_parser
    parser = build_parser("x")
    helps = {name: p.format_help() for name, p in _subparsers(parser).items()}
    assert not [(n, o) for n, h in helps.items() for o in re.findall(r"--[\w-]+-pa(?![\w-])", h)]
    args = parser.parse_args(["regulator-sim", "--dead-band-pa", "50", "--hysteresis-pa", "150"])
    assert args.dead_band_kpa == 0.05 and args.hysteresis_kpa == 0.15
    err = capsys.readouterr().err
    assert "--dead-band-pa is the old name of --dead-band-kpa" in err and "x 0.001" in err
    assert parser.parse_args(["table", "--workers", "3"]).threads == 3
    step = parser.parse_args(["step", "--from-kpa", "5", "--to-n", "2"])
    assert step.from_pressure_kpa == 5.0 and step.to_force_n == 2.0
    assert "--workers" not in helps["table"] and "--threads" in helps["table"]


def test_effect_names_take_hyphens(capsys):
    """--effects dead-band, as every typed name; the old dead_band still works,
    with a notice; an unknown one is named with hyphens."""
    from membrane_actuator.cli.errors import UsageError
    from membrane_actuator.cli.link_options import regulator_effects
    assert regulator_effects("lag,dead-band") == ("lag", "dead_band")
    assert capsys.readouterr().err == ""
    assert regulator_effects("dead_band", "x") == ("dead_band",)
    assert "type dead-band" in capsys.readouterr().err
    with pytest.raises(UsageError, match=r"unknown \['dead-zone'\]; known: lag,dead-band"):
        regulator_effects("dead-zone")
