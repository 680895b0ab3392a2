"""``bench``: what accuracy costs in time, as a report folder."""
import argparse
from .options import check_outputs, folder_outputs

NAME = "bench"
HELP = "what accuracy costs in time (report folder)"
DESCRIPTION = ("bench accuracy: the solver's error in h0 and its time per solve for RK45 "
               "tolerances from 1e-3 to 1e-12, and the controller's interpolation error "
               "against table density and size, each against an independent reference; a "
               "report.md and two Pareto figures.")
EXAMPLES = """
bench accuracy --quick
bench accuracy --out docs/accuracy
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("what", choices=("accuracy",), help="the report: accuracy")
    p.add_argument("--out", default="out/bench-accuracy", help="report folder")
    p.add_argument("--quick", action="store_true", help="fewer tolerances and densities")


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane_actuator.studies.accuracy import OUTPUTS, report
    check_outputs(folder_outputs("--out", args.out, OUTPUTS))
    report(args.out, quick=args.quick)
    print(f"wrote {args.out}/report.md, solver_pareto.png, table_pareto.png")
    return 0
