"""The command line's entry point.

The parser, --version, and how a command ends (exit statuses, one line on stderr, no traceback
without --debug).

Each command is a module of this package with NAME, HELP, DESCRIPTION,
EXAMPLES, add_arguments(parser) and run(args) -> exit status.
"""
import argparse
import os
import signal
import sys
import traceback
from typing import NoReturn

from . import (bench, calibrate, crosscheck, data, design, figures, fit, regulator_sim, replay,
               solve, stack, step, stream, sweep, table, table_info)
from .errors import (EXIT_DEVICE, EXIT_INTERNAL, EXIT_SIGINT, EXIT_SIGTERM, EXIT_USAGE,
                     DeviceFault, UsageError)
from .options import HelpFormatter

COMMANDS = (solve, table, table_info, replay, sweep, stream, regulator_sim, calibrate, step,
            stack, crosscheck, design, fit, figures, bench, data)
# the solid FE cross-check's sparse and dense linear algebra may use BLAS threads
MANY_THREADS = ("crosscheck",)
TAGLINE = ("Inflation of a clamped elastic membrane under a rigid load: solve it, tabulate "
           "it, and control the force it exerts through a pressure regulator.")


class Parser(argparse.ArgumentParser):
    """argparse's parser, each error one line and exit status 2.

    No abbreviations: ``--pressure 5`` is not ``--pressure-kpa 5`` (an option's unit is
    part of its name, and a prefix that works today would stop working, or change
    meaning, when another option is added).
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # one line, status 2 (argparse's own contract)
        """Print ``message`` as one line and exit with status 2."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def program_name(argv0=None):
    """Return the program as the user typed it: cli.py, membrane-actuator, or python -m membrane_actuator."""
    name = os.path.basename(argv0 if argv0 is not None else sys.argv[0])
    return "python -m membrane_actuator" if name in ("__main__.py", "-m", "") else name


def version():
    """Give the package's version."""
    from membrane import __version__
    return __version__


class _Version(argparse.Action):
    """--version without importing the model until it is asked for."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"{parser.prog} {version()}")
        parser.exit(0)


def build_parser(prog: str | None = None):
    """Build the command line's parser, every command in it, named ``prog``."""
    prog = prog or program_name()
    epilog = "commands' own help: " + f"{prog} COMMAND --help; every exit status: docs/cli.md"
    parser = Parser(prog=prog, description=TAGLINE, epilog=epilog,
                    formatter_class=HelpFormatter)
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    debug = "on an internal error, print the traceback"
    parser.add_argument("--debug", action="store_true", help=debug)
    common = Parser(add_help=False)  # --debug after the command's name too
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser,
                                metavar="COMMAND")
    for module in COMMANDS:
        examples = "\n".join(f"  {prog} {line}" for line in module.EXAMPLES.strip().splitlines())
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.DESCRIPTION,
                           epilog="examples:\n" + examples, parents=[common],
                           formatter_class=HelpFormatter)
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


def _on_sigterm(signum, frame):
    from controller.control.loop import note_signal, signal_may_raise
    from controller.errors import Terminated  # every `finally` runs: vents, logs, children
    if signal_may_raise(Terminated):  # not a second signal, nor one during a vent
        note_signal(Terminated)  # raised again at the next tick if this raise is lost
        raise Terminated()


def _on_sigint(signum, frame):
    from controller.control.loop import note_signal, signal_may_raise
    if signal_may_raise(KeyboardInterrupt):
        note_signal(KeyboardInterrupt)  # raised again at the next tick if this raise is lost
        raise KeyboardInterrupt


def command_named(argv) -> str | None:
    """Give the command's name in ``argv`` before any parsing.

    Its first word that is no option (the options before a command, --debug and --version,
    take no value).
    """
    return next((word for word in argv if not word.startswith("-")), None)


def main(argv=None):
    """Run the command line on ``argv`` (default: sys.argv); give the exit status."""
    if command_named(sys.argv[1:] if argv is None else argv) not in MANY_THREADS \
            and "numpy" not in sys.modules:
        # the commands' numerics are scalar kernels: OpenBLAS's thread pool, started when
        # numpy loads, only spins (0.2-0.3 s of CPU a command). Set before the parser is
        # built: the contact laws' options import numpy with membrane.contact.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    name = args.prog_name = f"{parser.prog} {args.command}"
    if args.command != "regulator-sim":  # the simulator sets its own
        signal.signal(signal.SIGTERM, _on_sigterm)
        signal.signal(signal.SIGINT, _on_sigint)
    try:
        return _run(args, name)
    finally:
        if "controller.control.loop" in sys.modules:  # a signal handled here is not
            sys.modules["controller.control.loop"].reset_signals()  # pending for a later one


# The cyclic collector's thresholds for a command's process (Python's are 700, 10, 10). A
# first command's compile makes millions of objects that live to its end: Python's full
# collections walked them 7 times in a cold solve, 0.45 s of its CPU, and its young ones 0.2 s
# more (gc.callbacks, 2026-12-25). A young collection every 50 000 allocations (0.15 s in
# all) and a full one every 1000 of those still collect a long stream's garbage. Peak memory
# (/usr/bin/time -f %M, 2026-12-25): a 90 s stream at 100 Hz 278 MB, a 10 s one 276 MB; a warm
# replay of 24 010 ticks 331-343 MB, 331 MB at Python's thresholds. (Not measured over hours.)
GC_THRESHOLDS = (50_000, 20, 50)


def command_line() -> None:
    """Run :func:`main` as a process's whole life, and exit with its status.

    The entry of ``membrane-actuator``, ``python -m membrane_actuator`` and ``cli.py``. The
    interpreter's last collection at exit walks every object the process made, numba's typing
    registries' most of all: 0.2 s of CPU, a sixth of a warm ``solve``
    (docs/accuracy-and-speed.md, 2026-12-25). The process is ending, so they are frozen out
    of it (``gc.freeze``) and the operating system takes the memory back; the exit handlers,
    the files' flushes and the threads' joins run as always. And while it runs, the
    collector's thresholds are GC_THRESHOLDS. (Neither in main() itself, which tests and
    notebooks call in a process that goes on.)
    """
    import gc
    gc.set_threshold(*GC_THRESHOLDS)
    status = main()
    gc.freeze()
    sys.exit(status)


def _compile_notices_on_stderr(name: str) -> None:
    """Print membrane/compile_notice.py's lines as the command's own, on stderr."""
    import logging
    log = logging.getLogger("membrane.compile")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{name}: %(message)s"))
    log.handlers[:] = [handler]
    log.propagate = False


def _run(args, name):
    import warnings

    from controller.errors import ControllerError, ProtocolError, Terminated
    from membrane import MembraneError
    from membrane.errors import MembraneWarning
    # the commands print a state's warnings in their own words (solve's "warning" lines)
    warnings.simplefilter("ignore", MembraneWarning)
    _compile_notices_on_stderr(name)
    try:
        return args.run(args)
    except (DeviceFault, ProtocolError) as exc:
        print(f"{name}: device fault: {exc}", file=sys.stderr)
        return EXIT_DEVICE
    except (UsageError, MembraneError, OSError) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ControllerError as exc:
        bad_input = isinstance(exc, ValueError)
        print(f"{name}: {'error' if bad_input else 'device fault'}: {exc}", file=sys.stderr)
        return EXIT_USAGE if bad_input else EXIT_DEVICE
    except Terminated:
        print(f"{name}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
    except KeyboardInterrupt:
        print(f"{name}: interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_SIGINT
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # the last guard: one line, the traceback only on request
        if args.debug:
            traceback.print_exc()
        print(f"{name}: internal error: {type(exc).__name__}: {exc}"
              + ("" if args.debug else " (--debug shows the traceback)"), file=sys.stderr)
        return EXIT_INTERNAL
