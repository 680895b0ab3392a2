"""``fit``: material constants from a user's own test data."""
import argparse
import json
import math
import os

from .errors import UsageError
from .data_files import data_file
from .options import LawNames, add_json, check_outputs, ends_with, number

NAME = "fit"
HELP = "material constants from your own test data"
DESCRIPTION = ("Fit a material law to tensile-test data (CSV columns stretch,stress_pa; "
               "nominal stress) and/or inflation data (CSV columns pressure_pa,force_n,height_m "
               "of the membrane given by --radius-mm/--thickness-mm), with warnings where the "
               "law or the data cannot pin a constant down. --out writes a material file for "
               "--material-file.")
EXAMPLES = """
fit --law gent --uniaxial examples/ecoflex0030_uniaxial.csv --out mine.toml
fit --law yeoh --uniaxial examples/ecoflex0030_uniaxial.csv --json
fit --law ogden --terms 1 --uniaxial examples/ecoflex0030_uniaxial.csv --plot fit.png
"""
KINDS = (("uniaxial", "uniaxial tension"), ("equibiaxial", "equibiaxial tension"),
         ("planar", "planar tension (pure shear)"))
OGDEN_TERMS = (1, 3)
OGDEN_DEFAULT_TERMS = 2


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--law", required=True, choices=LawNames(), metavar="LAW",
                   help="the material law: %(choices)s")
    for kind, what in KINDS:
        p.add_argument(f"--{kind}", metavar="CSV", action="append", type=data_file("examples"),
                       help=f"{what}: columns stretch,stress_pa (repeatable)")
    p.add_argument("--inflation", metavar="CSV", action="append", type=data_file("examples"),
                   help="inflation of the membrane: columns pressure_pa,force_n,height_m")
    p.add_argument("--weighting", choices=("relative", "absolute"), default="relative",
                   help="residuals relative to the data (small strains count) or in Pa")
    p.add_argument("--max-stretch", type=float, help="fit test points up to this stretch only")
    p.add_argument("--terms", type=int, help="Ogden terms, 1 to 3 (default 2); for --law "
                                              "ogden only")
    g = p.add_argument_group("membrane of the inflation data")
    g.add_argument("--radius-mm", type=float, default=15.0, help="clamp radius r0")
    g.add_argument("--thickness-mm", type=float, default=2.0, help="thickness h")
    add_json(p)
    p.add_argument("--out", metavar="FILE.toml", help="write a material file (--material-file)")
    p.add_argument("--plot", metavar="FILE.png", help="data and fit per data set")


def _data_sets(args):
    sets = [(kind, path) for kind in ("uniaxial", "equibiaxial", "planar", "inflation")
            for path in (getattr(args, kind) or [])]
    if not sets:
        raise UsageError("give at least one data set: --uniaxial, --equibiaxial, --planar or "
                         "--inflation CSV")
    if args.max_stretch is not None and not (math.isfinite(args.max_stretch)
                                             and args.max_stretch > 1.0):
        raise UsageError(f"--max-stretch {args.max_stretch!r}: must be a number > 1")
    if args.terms is not None and args.law != "ogden":
        raise UsageError(f"--terms {args.terms}: only Ogden has terms (--law {args.law})")
    if args.terms is None:
        args.terms = OGDEN_DEFAULT_TERMS
    if not OGDEN_TERMS[0] <= args.terms <= OGDEN_TERMS[1]:
        raise UsageError(f"--terms {args.terms}: Ogden takes one to three terms")
    ends_with("--plot", args.plot, ".png")
    ends_with("--out", args.out, ".toml")
    return sets


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane.applications.fitting import fit, read_data
    sets = _data_sets(args)
    r0 = number(args, "radius_mm", positive=True)
    h = number(args, "thickness_mm", positive=True)
    outputs = [(f, path, False) for f, path in (("--out", args.out), ("--plot", args.plot))
               if path]
    check_outputs(outputs, inputs=[path for _, path in sets])
    data = [(kind, read_data(kind, path)) for kind, path in sets]
    result = fit(args.law, data, weighting=args.weighting, max_stretch=args.max_stretch,
                 terms=args.terms, geometry=(r0 * 1e-3, h * 1e-3),
                 progress=False if args.json else None)
    if args.out:
        _write_material(args, result, sets)
    if args.plot:
        from membrane_actuator.plots.fit import plot_fit
        plot_fit(result, args.plot)
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    print(f"law          {args.law}: {result.material.describe()}")
    for key, value in result.parameters.items():
        print(f"  {key:<10} {value:.6g} +- {result.stderr[key]:.3g}")
    over = (f"{result.n_points} points" if result.n_fitted == result.n_points
            else f"{result.n_fitted} of {result.n_points} points")
    print(f"fit          r2 = {result.r2:.6f}, rms = {result.rms_pa:.4g} Pa over "
          f"{over} ({args.weighting} weighting)")
    for w in result.warnings:
        print(f"warning      {w}")
    if args.out:
        print(f"wrote        {args.out} (use it with --material-file)")
    return 0


def _write_material(args, result, sets) -> None:
    from membrane.io import atomic_write
    from membrane.materials import material_toml
    note = (f"fitted by cli.py fit --law {args.law} ({args.weighting} weighting) to "
            + ", ".join(f"{k} {os.path.basename(p)}" for k, p in sets)
            + f"\nr2 = {result.r2:.6f}, rms = {result.rms_pa:.4g} Pa, {result.n_points} points")
    text = material_toml(result.material, note)
    atomic_write(args.out, lambda tmp: open(tmp, "w").write(text), suffix=".toml")
