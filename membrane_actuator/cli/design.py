"""``design``: the membrane (radius, thickness) for a load, a stroke and a pressure budget."""
import argparse
import json
import math
import sys

from .errors import EXIT_NO_DESIGN, UsageError
from .options import (add_json, add_load, add_material_options, check_outputs,
                      ends_with, flag, force_from_args, material_from_args, number)

NAME = "design"
HELP = "the membrane (radius, thickness) for a load, a stroke and a pressure budget"
DESCRIPTION = ("Search radii and thicknesses of one material for the membranes that lift a "
               "load by a stroke within a pressure budget and a largest stretch; every "
               "feasible design is confirmed by direct solves and the smallest is printed. "
               "Exit status 4 when no design meets the demands (the nearest miss is named).")
EXAMPLES = """
design --mass-g 200 --stroke-mm 15 --p-max-kpa 15
design --force-n 2 --stroke-mm 10 --p-max-kpa 20 --radius-mm-range 10,30 --json
design --mass-g 100 --stroke-mm 12 --p-max-kpa 10 --material gent:mu=14332,jm=50 --plot d.png
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    add_load(p, pressure=False, force_help="the load F")
    p.add_argument("--stroke-mm", type=float, help="the height the load must be lifted by")
    p.add_argument("--p-max-kpa", type=float, help="the pressure budget (the regulator's)")
    p.add_argument("--radius-mm-range", metavar="A,B", help="candidate radii (default: 5,50)")
    p.add_argument("--thickness-mm-range", metavar="A,B",
                   help="candidate thicknesses (default: 0.5,5)")
    p.add_argument("--max-stretch", type=float, default=None,
                   help="largest principal stretch allowed anywhere in the sheet (default: 3, "
                        "assumed: docs/design.md)")
    p.add_argument("--rise-ms", type=float,
                   help="only designs whose force rises from 0 to the load within this, the "
                        "plate held at the stroke (10-90 %%; the pneumatics of "
                        "devices/pneumatics_k8p.toml)")
    add_json(p)
    p.add_argument("--plot", metavar="FILE.png", help="the design space, by reason")
    add_material_options(p)


def mm_range(args: argparse.Namespace, name: str, default_m: tuple[float, float]):
    """A,B in mm from an option, as metres; the default if not given."""
    text = getattr(args, name)
    if text is None:
        return default_m
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{flag(name)} {text!r}: two numbers A,B in mm") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise UsageError(f"{flag(name)} {text!r}: need 0 < A < B (an empty or negative range)")
    return lo * 1e-3, hi * 1e-3


def _demands(args):
    from membrane.applications.design import DEFAULT_MAX_STRETCH
    force = force_from_args(args)
    if force == 0.0:
        raise UsageError("--force-n/--mass-g: the load must be > 0")
    stroke = number(args, "stroke_mm", positive=True)
    p_max = number(args, "p_max_kpa", positive=True)
    if stroke is None or p_max is None:
        raise UsageError("--stroke-mm and --p-max-kpa are required")
    limit = DEFAULT_MAX_STRETCH if args.max_stretch is None else args.max_stretch
    if not (math.isfinite(limit) and limit > 1.0):
        raise UsageError(f"--max-stretch {limit!r}: must be a finite number > 1")
    return force, stroke, p_max, limit


def run(args: argparse.Namespace):
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane.applications.design import (DEFAULT_RADIUS_RANGE, DEFAULT_THICKNESS_RANGE,
                                              design)
    force, stroke, p_max, limit = _demands(args)
    radii = mm_range(args, "radius_mm_range", DEFAULT_RADIUS_RANGE)
    thicknesses = mm_range(args, "thickness_mm_range", DEFAULT_THICKNESS_RANGE)
    if args.plot:
        ends_with("--plot", args.plot, ".png")
        check_outputs([("--plot", args.plot, False)])
    material = material_from_args(args)
    result = design(force, stroke * 1e-3, p_max * 1e3, material=material, radius_range=radii,
                    thickness_range=thicknesses, max_stretch=limit,
                    progress=False if args.json else None)
    rise = number(args, "rise_ms", positive=True, bounds=(1e-3, 1e6))
    if rise is not None and result.best is not None:
        _within_rise(result, material, force, stroke * 1e-3, rise * 1e-3)
    if args.plot:
        from membrane_actuator.plots.design import design_plot
        design_plot(result, args.plot)
    if result.best is None:
        return _no_design(args, result, force, stroke, p_max)
    if args.json:
        print(json.dumps({"best": result.best,
                          "feasible": result.feasible.to_dict(orient="records"),
                          "evaluated": result.evaluated}))
        return 0
    b = result.best
    print(f"best design   r0 = {b['radius_mm']:.4g} mm, h = {b['thickness_mm']:.4g} mm "
          f"({material.describe()})" + (f"; the force rises in {b['rise_ms']:.3g} ms"
                                        if "rise_ms" in b else ""))
    print(f"              reaches {stroke:g} mm under {force:.4g} N at {b['pressure_kpa']:.4g} kPa "
          f"(budget {p_max:g}); p_min {b['p_min_kpa']:.4g} kPa; largest stretch "
          f"{b['max_stretch']:.3g} (limit {result.inputs['max_stretch']:g})")
    counts = result.table.reason.value_counts()
    print(f"evaluated     {result.evaluated} designs: " + ", ".join(
        f"{k} {int(v)}" for k, v in counts.items()) + "; every feasible one confirmed by a "
        "direct solve")
    return 0


RISE_CANDIDATES = 30  # feasible designs tried, smallest first, for a rise time


def _within_rise(result, material, force, stroke, rise_s) -> None:
    """Make the best design the smallest whose force step rises within ``rise_s``.

    Return the best design becomes the smallest feasible one (radius, then thickness; grid
    designs, not refined) whose force step rises within rise_s, tried smallest first (each is a
    step simulation: at most RISE_CANDIDATES); those that do not are marked "rise time", and
    the feasible list is the one found. None rises in time: no design, the nearest miss the
    fastest tried.
    """
    from controller.plant.step_response import force_rise_s
    from membrane import Membrane
    from membrane_actuator.data_paths import find
    from .step import load_pneumatics
    par = load_pneumatics(find("pneumatics_k8p", "devices"))
    rows = result.feasible.sort_values(["radius_mm", "thickness_mm"]).head(RISE_CANDIDATES)
    fastest = None
    for row in rows.itertuples(index=False):
        m = Membrane(row.radius_mm * 1e-3, row.thickness_mm * 1e-3, material)
        took = force_rise_s(m, par, stroke, force)
        record = {**row._asdict(), "rise_ms": took * 1e3}
        if took <= rise_s:
            result.best = record
            import pandas as pd
            result.feasible = pd.DataFrame([record])  # the one checked that meets them all
            return
        mask = (result.table.radius_mm == row.radius_mm) & \
            (result.table.thickness_mm == row.thickness_mm)
        result.table.loc[mask, "reason"] = "rise time"
        if fastest is None or took < fastest["rise_ms"] * 1e-3:
            fastest = {**record, "reason": "rise time"}
    result.best = None
    result.feasible = result.feasible.iloc[0:0]
    result.nearest_miss = fastest


def _no_design(args, result, force, stroke, p_max):
    miss = result.nearest_miss
    text = (f"{args.prog_name}: no design among {result.evaluated} lifts {force:.4g} N by "
            f"{stroke:g} mm within {p_max:g} kPa and a stretch of "
            f"{result.inputs['max_stretch']:g}")
    if miss is not None:
        need = (f"p_min {miss['p_min_kpa']:.4g} kPa" if miss["reason"] == "p_min above budget"
                else f"{miss['pressure_kpa']:.4g} kPa" if miss["reason"] == "pressure budget"
                else f"{miss['rise_ms']:.3g} ms to rise" if miss["reason"] == "rise time"
                else f"a stretch of {miss['max_stretch']:.3g}")
        text += (f"; the nearest miss, r0 = {miss['radius_mm']:.3g} mm and h = "
                 f"{miss['thickness_mm']:.3g} mm, would need {need} ({miss['reason']})")
    print(text, file=sys.stderr)
    if args.json:
        print(json.dumps({"best": None, "feasible": [], "evaluated": result.evaluated,
                          "nearest_miss": miss}))
    return EXIT_NO_DESIGN
