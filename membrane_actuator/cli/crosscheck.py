"""``crosscheck``: the same state by membrane theory and a solid FE model."""
import argparse
import json

from .errors import UsageError
from .options import add_json, add_load, add_membrane_options, force_from_args, integer, \
    membrane_from_args, number

NAME = "crosscheck"
HELP = "the same state by a solid FE model (felupe, the optional fe extra)"
DESCRIPTION = ("Solve the state (pressure and load) by membrane theory and by an axisymmetric "
               "solid finite-element model of the sheet (felupe, GPL-3.0-or-later: install "
               "the package's optional fe extra, e.g. pip install 'membrane-actuator[fe]'), "
               "on two meshes, and print both heights and their difference. The solid plate "
               "is frictionless.")
EXAMPLES = """
crosscheck --pressure-kpa 8 --mass-g 100
crosscheck --pressure-kpa 12 --force-n 1.962 --json --elements-through-thickness 8
"""
ELEMENTS = (2, 32)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    add_load(p)
    p.add_argument("--elements-through-thickness", type=int, default=8,
                   help="quad9 elements through the sheet; the check also solves half as many")
    add_json(p)
    add_membrane_options(p)


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    pressure = number(args, "pressure_kpa", positive=True)
    if pressure is None:
        raise UsageError("--pressure-kpa is required")
    force = force_from_args(args)
    if force == 0.0:
        raise UsageError("--force-n/--mass-g: the cross-check needs a load > 0 (the plate "
                         "must touch the sheet)")
    n = integer(args, "elements_through_thickness", *ELEMENTS,
                "an integer from 2 to 32 (the check also solves n/2)")
    m = membrane_from_args(args)
    from membrane.applications import solid_fe
    solid_fe.require_felupe()  # before any solve: the install hint, exit 2
    eq, fine, coarse = solid_fe.crosscheck(m, pressure * 1e3, force, n,
                                           progress=False if args.json else None)
    out = solid_fe.crosscheck_json(eq, fine, coarse)
    if args.json:
        print(json.dumps(out))
        return 0
    conv = out["convergence"]
    print(f"membrane     r0 = {m.radius * 1e3:g} mm, h = {m.thickness * 1e3:g} mm, "
          f"{m.material.describe()}; {pressure:g} kPa, {force:.4g} N")
    print(f"{'':13}{'solid FE':>12}{'membrane':>12}{'difference':>12}")
    for label, fe, mem, rel in (
            ("mid-surface", out["fe_mid_height_mm"], out["membrane_height_mm"],
             out["relative_difference_mid"]),
            ("plate", out["fe_plate_height_mm"], out["membrane_plate_height_mm"],
             out["relative_difference_plate"])):
        print(f"{label:13}{fe:>9.4f} mm{mem:>9.4f} mm{100 * rel:>+11.2f}%")
    print(f"mesh         {fine.elements_through_thickness} x {fine.elements_radial} quad9 "
          f"(through x radial); halved: mid {100 * conv['mid_height_change']:.2f} %, plate "
          f"{100 * conv['plate_height_change']:.2f} % change")
    for w in out["warnings"]:
        print(f"warning      {w}")
    return 0
