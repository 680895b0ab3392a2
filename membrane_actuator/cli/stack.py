"""``stack``: actuators stacked under one pressure (the paper's Experiment 3)."""
import argparse
import json
import math

from .errors import UsageError
from .options import add_json, add_membrane_options, membrane_from_args, number

NAME = "stack"
HELP = "a stack of actuators under one pressure (Exp. 3)"
DESCRIPTION = ("Stage k from the top carries the payload on it plus the stages above; every "
               "stage sees the same pressure. Prints each stage's height and the stack's "
               "total, mid-surfaces and plates (docs/physics.md, \"The plate height\").")
EXAMPLES = """
stack --masses-g 200,220,240 --pressure-kpa 15
stack --masses-g 100,100 --pressure-kpa 8 --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--masses-g", required=True,
                   help="load on each stage from the top, e.g. 200,220,240")
    p.add_argument("--pressure-kpa", type=float, help="the pressure in every stage")
    add_json(p)
    add_membrane_options(p)


def masses_from_args(args: argparse.Namespace):
    """Give the masses of --masses-g in ``args``, in kg, checked."""
    try:
        masses = [float(m) for m in args.masses_g.split(",")]
    except ValueError:
        raise UsageError(f"--masses-g {args.masses_g!r}: a comma list of masses in g") from None
    for m in masses:
        if not (math.isfinite(m) and m >= 0):
            raise UsageError(f"--masses-g {args.masses_g!r}: mass {m!r} g must be finite and >= 0")
    return masses


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane.applications.stack import Stack
    masses = masses_from_args(args)
    pressure = number(args, "pressure_kpa")
    if pressure is None:
        raise UsageError("--pressure-kpa is required")
    stack = Stack.from_masses([m * 1e-3 for m in masses], membrane_from_args(args))
    state = stack.solve(pressure * 1e3)
    if args.json:
        print(json.dumps({"pressure_kpa": pressure, "masses_g": masses,
                          "heights_mm": [h * 1e3 for h in state.heights],
                          "total_height_mm": state.total_height * 1e3,
                          "plate_heights_mm": [h * 1e3 for h in state.plate_heights],
                          "total_plate_height_mm": state.total_plate_height * 1e3}))
        return 0
    print(f"stack of {len(masses)} at {pressure:g} kPa (stages from the top):")
    for k, (m, eq) in enumerate(zip(masses, state.stages), 1):
        print(f"  stage {k}: load {m:g} g, h0 = {eq.height * 1e3:.4f} mm"
              + ("" if eq.lifted else " (not lifted)"))
    print(f"total height {state.total_height * 1e3:.4f} mm (mid-surfaces), "
          f"{state.total_plate_height * 1e3:.4f} mm (plates above the undeformed top surfaces); "
          f"first stage lifts at {stack.p_min() / 1e3:.4g} kPa")
    return 0
