"""``solve``: one equilibrium from two of pressure, force and height."""
import argparse
import json
import os

from .errors import UsageError
from .options import (add_json, add_load, add_membrane_options, check_outputs, ends_with,
                      force_from_args, membrane_from_args, number)

NAME = "solve"
HELP = "one equilibrium from two of pressure, force, height"
DESCRIPTION = ("Solve one equilibrium. Give exactly two of --pressure-kpa, --force-n (or "
               "--mass-g), --height-mm: (pressure, force) is load control, (height, force) finds "
               "the pressure, (height, pressure) the force on a plate held at that height.")
EXAMPLES = """
solve --pressure-kpa 5 --mass-g 100
solve --height-mm 10 --force-n 1 --json
solve --height-mm 10 --pressure-kpa 9 --profile shape.csv
solve --pressure-kpa 8 --force-n 1 --plot state.png
solve --material gent:mu=14332,jm=50 --pressure-kpa 3 --force-n 0.5
"""
PROFILE_POINTS_MIN = 4


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    add_load(p, height=True)
    add_membrane_options(p)
    add_json(p)
    p.add_argument("--profile", metavar="FILE", help="write the deformed shape (.csv or .parquet)")
    p.add_argument("--profile-points", type=int, default=201, help="rows of --profile")
    p.add_argument("--plot", metavar="FILE.png", help="draw the state: sheet, plate and clamp "
                                                      "to scale")


def equilibrium_json(eq):
    """Give ``eq`` as the command's JSON object (mm, kPa, N)."""
    return {
        "height_mm": eq.height * 1e3,
        "plate_height_mm": eq.plate_height * 1e3,
        "pressure_kpa": eq.pressure * 1e-3,
        "force_n": eq.force,
        "stretch0": eq.stretch0,
        "contact_radius_mm": eq.contact_radius * 1e3,
        "contact_radius_deformed_mm": eq.contact_radius_deformed * 1e3,
        "volume_mm3": eq.volume * 1e9,
        "lifted": bool(eq.lifted),
        "material": eq.membrane.material.spec(),
        "contact": eq.membrane.contact.describe(),
        "branch": eq.branch,
        "warnings": eq.warnings,
    }


def equilibrium_summary(eq, membrane):
    """Give ``eq`` on ``membrane`` as the command's lines for people."""
    lines = [
        f"membrane     r0 = {membrane.radius * 1e3:g} mm, h = {membrane.thickness * 1e3:g} mm, "
        f"{membrane.material.describe()}, {membrane.contact.describe()}",
        f"pressure     {eq.pressure * 1e-3:.6g} kPa",
        f"force        {eq.force:.6g} N",
        f"height h0    {eq.height * 1e3:.6g} mm (mid-surface); plate "
        f"{eq.plate_height * 1e3:.6g} mm above the undeformed top surface",
        f"stretch l0   {eq.stretch0:.8g}",
        f"contact      xG = {eq.contact_radius * 1e3:.6g} mm (reference), "
        f"rhoG = {eq.contact_radius_deformed * 1e3:.6g} mm (deformed)",
        f"volume       {eq.volume * 1e9:.6g} mm^3",
        f"state        {'lifted' if eq.lifted else 'flat (not lifted)'}, "
        f"{'in contact' if eq.in_contact else 'no contact'}; {eq.branch}",
        f"solver       {eq.iterations} iterations, {eq.integrations} integrations, "
        f"{eq.rk_steps} RK steps, residual {eq.residual:.2e}",
    ] + [f"warning      {w}" for w in eq.warnings]
    return "\n".join(lines)


def write_profile(frame, path) -> None:
    """Write a profile ``frame`` to ``path`` (CSV or Parquet by its suffix), atomically."""
    from membrane.io import atomic_write
    if os.path.splitext(path)[1].lower() == ".csv":
        atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))
    else:
        atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def _two_of(args):
    """(pressure kPa, force N, height mm), exactly two of them given."""
    pressure = number(args, "pressure_kpa")
    force = force_from_args(args, required=False)
    height = number(args, "height_mm")
    given = [name for name, v in (("--pressure-kpa", pressure), ("--force-n/--mass-g", force),
                                  ("--height-mm", height)) if v is not None]
    if len(given) != 2:
        raise UsageError("give exactly two of --pressure-kpa, --force-n (or --mass-g), "
                         f"--height-mm; got {len(given)}"
                         + (f" ({', '.join(given)})" if given else ""))
    return pressure, force, height


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    pressure, force, height = _two_of(args)
    if args.profile_points < PROFILE_POINTS_MIN:
        raise UsageError(f"--profile-points {args.profile_points}: need at least "
                         f"{PROFILE_POINTS_MIN}")
    if args.profile:
        if os.path.splitext(args.profile)[1].lower() not in (".csv", ".parquet"):
            raise UsageError(f"--profile {args.profile!r}: the file must end in .csv or .parquet")
        check_outputs([("--profile", args.profile, False)])
    if args.plot:
        ends_with("--plot", args.plot, ".png")
        check_outputs([("--plot", args.plot, False)])
    m = membrane_from_args(args)
    if height is None:
        eq = m.solve(pressure * 1e3, force)
    elif pressure is None:
        eq = m.pressure_for(height * 1e-3, force)
    else:
        eq = m.force_for(height * 1e-3, pressure * 1e3)
    if args.profile:
        write_profile(eq.profile(args.profile_points), args.profile)
    if args.plot:
        from membrane_actuator.plots.figure import pyplot, save_figure
        pyplot()
        save_figure(eq.plot().figure, args.plot)
    print(json.dumps(equilibrium_json(eq)) if args.json else equilibrium_summary(eq, m))
    return 0
