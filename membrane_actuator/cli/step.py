"""``step``: how fast the actuator goes from one pressure or force to another.

From the air's mass balance and the membrane's own volume.
"""
import argparse
import json
from typing import Any

from membrane.constants import GRAVITY

from .data_files import data_file
from .errors import UsageError
from .options import add_json, add_renamed, check_outputs, ends_with, number

NAME = "step"
HELP = "the pressure, force or height response to a step, from the pneumatics"
DESCRIPTION = ("A step of the regulator's setpoint, from --from-pressure-kpa to "
               "--to-pressure-kpa (or from --from-force-n to --to-force-n through the table), "
               "with the plate held at --height-mm or free under --mass-g: the regulator's valve (ISO 6358 flow paths, its own "
               "pressure loop) fills or exhausts the tubing's dead volume and the membrane's "
               "volume, which the model gives at each pressure. Prints the 10-90 % rise and "
               "2 % settling times of the pressure and of the force (plate held) or the height "
               "(plate free), the air moved, the peak flow and the linear time constant.")
EXAMPLES = """
step --from-pressure-kpa 5 --to-pressure-kpa 10 --height-mm 10
step --from-force-n 0.5 --to-force-n 2 --height-mm 10 --json
step --from-pressure-kpa 2 --to-pressure-kpa 8 --mass-g 100 --dead-volume-ml 20 --plot step.png
step --array gripper3_rig --from-pressure-kpa 0 --to-pressure-kpa 10 --height-mm 6
"""
PRESSURE_KPA = (0.0, 100.0)
HEIGHT_MM = (0.0, 1e3)
MASS_G = (0.0, 1e6)
DEAD_ML = (0.0, 1e5)
SETTLE_BAND = 0.02  # the settling time's band: 2 % of the step
SAMPLES_PER_TAU = 50
MAX_TAUS = 400  # a step not settled after this many time constants is reported unsettled


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--from-pressure-kpa", type=float, help="the setpoint before the step")
    p.add_argument("--to-pressure-kpa", type=float, help="the setpoint after it")
    p.add_argument("--from-force-n", type=float,
                   help="or the force before (plate held; the table)")
    p.add_argument("--to-force-n", type=float, help="and after")
    for old, new in (("--from-kpa", "--from-pressure-kpa"), ("--to-kpa", "--to-pressure-kpa"),
                     ("--from-n", "--from-force-n"), ("--to-n", "--to-force-n")):
        add_renamed(p, old, new)  # issue 29's names, for one release
    p.add_argument("--height-mm", type=float,
                   help="the plate held with h0, the mid-surface under it, at this height")
    p.add_argument("--mass-g", type=float, help="or free under this mass")
    p.add_argument("--pneumatics", metavar="FILE.toml", type=data_file("devices"),
                   help="the valve, supply, tubing and gas (default: devices/pneumatics_k8p.toml)")
    p.add_argument("--dead-volume-ml", type=float,
                   help="the tubing's volume, over the file's (default: the file's)")
    p.add_argument("--table", default=None, type=data_file("tables"),
                   help="for --from-force-n/--to-force-n (default: tables/default.parquet)")
    p.add_argument("--plot", metavar="FILE.png", help="the pressure, the force or height and "
                                                      "the flow against time")
    add_json(p)
    from .step_array import add_array_step_arguments
    add_array_step_arguments(p)


def load_pneumatics(path, dead_volume_ml: float | None = None):
    """PneumaticParameters from a profile's [pneumatics] (UsageError naming a bad key)."""
    import dataclasses
    import tomllib

    from controller.plant.pneumatics import PneumaticParameters
    from membrane.io import TEXT_LIMIT, read_limited
    data = read_limited(path, TEXT_LIMIT, UsageError, "the pneumatics profile")
    try:
        raw = tomllib.loads(data.decode("utf-8")).get("pneumatics")
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--pneumatics {path}: not a readable TOML file: {exc}") from None
    fields = {f.name for f in dataclasses.fields(PneumaticParameters)} - {"sources"}
    if not isinstance(raw, dict):
        raise UsageError(f"--pneumatics {path}: needs a [pneumatics] table")
    unknown = sorted(set(raw) - fields)
    if unknown:
        raise UsageError(f"--pneumatics {path}: pneumatics.{unknown[0]}: unknown key; known: "
                         f"{', '.join(sorted(fields))}")
    for key, value in raw.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UsageError(f"--pneumatics {path}: pneumatics.{key} = {value!r}: a number")
    if dead_volume_ml is not None:
        raw["dead_volume_ml"] = dead_volume_ml
    try:
        values: dict[str, Any] = {k: float(v) for k, v in raw.items()}
        return PneumaticParameters(**values).check()
    except ValueError as exc:
        raise UsageError(f"--pneumatics {path}: {exc}") from None


def _setpoints(args, height):
    kpa = (number(args, "from_pressure_kpa", bounds=PRESSURE_KPA),
           number(args, "to_pressure_kpa", bounds=PRESSURE_KPA))
    newtons = number(args, "from_force_n"), number(args, "to_force_n")
    if (None not in kpa) == (None not in newtons) or (None in kpa and None in newtons):
        raise UsageError("give --from-pressure-kpa and --to-pressure-kpa, or --from-force-n "
                         "and --to-force-n")
    if None not in kpa:
        return kpa[0] * 1e3, kpa[1] * 1e3, None
    if height is None:
        raise UsageError("--from-force-n/--to-force-n: force targets need the plate held "
                         "(--height-mm)")
    from controller import ForceController, OutOfTableError
    from membrane import load_table
    from membrane_actuator.data_paths import default_table_path
    fc = ForceController(load_table(args.table or default_table_path()))
    try:
        return fc.pressure(height, newtons[0]), fc.pressure(height, newtons[1]), newtons
    except OutOfTableError as exc:
        raise UsageError(f"--from-force-n/--to-force-n: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane import Membrane
    from membrane_actuator.data_paths import find
    height = number(args, "height_mm", positive=True, bounds=HEIGHT_MM)
    mass = number(args, "mass_g", positive=True, bounds=MASS_G)
    if (height is None) == (mass is None):
        raise UsageError("give the plate held (--height-mm) or free (--mass-g), one of them")
    height = None if height is None else height * 1e-3
    if args.array is None:
        for name in ("supply_conductance_dm3_s_bar", "manifold_volume_ml"):
            if getattr(args, name) is not None:
                raise UsageError(f"--{name.replace('_', '-')}: for an array's shared supply "
                                 "(--array ARRAY.toml)")
    elif args.from_force_n is not None or args.to_force_n is not None or args.plot:
        raise UsageError("--array steps every channel's pressure (--from-pressure-kpa, "
                         "--to-pressure-kpa); --from-force-n, --to-force-n and --plot are a "
                         "single membrane's")
    p_from, p_to, forces = _setpoints(args, height)
    if p_from == p_to:
        raise UsageError(f"the step from {p_from * 1e-3:g} to {p_to * 1e-3:g} kPa is no step")
    dead = number(args, "dead_volume_ml", bounds=DEAD_ML)
    par = load_pneumatics(args.pneumatics or find("pneumatics_k8p", "devices"), dead)
    if args.array is not None:
        from .step_array import run_array_step
        return run_array_step(args, par, p_from, p_to, height)
    if args.plot:
        ends_with("--plot", args.plot, ".png")
        check_outputs([("--plot", args.plot, False)])
    membrane = Membrane()
    force = None if mass is None else mass * 1e-3 * GRAVITY
    from controller.plant.step_response import step_response
    try:
        result = step_response(membrane, par, p_from, p_to, height_m=height, force_n=force,
                               band=SETTLE_BAND, samples_per_tau=SAMPLES_PER_TAU,
                               max_taus=MAX_TAUS)
    except ValueError as exc:
        raise UsageError(f"step: {exc}") from None
    out = result.summary()
    if forces is not None:
        out["from_n"], out["to_n"] = forces
    if args.json:
        print(json.dumps(out))
    else:
        _print(out, height is not None)
    if args.plot:
        from membrane_actuator.plots.step import step_figure
        step_figure(result, args.plot)
        if not args.json:
            print(f"plot               {args.plot}")
    return 0


def _print(out, held) -> None:
    def s(v):
        return "not settled" if v is None else f"{v * 1e3:.3g} ms"
    what, way = ("force" if held else "height"), out["direction"]
    print(f"step               {out['from_kpa']:g} -> {out['to_kpa']:g} kPa, plate "
          f"{'held' if held else 'free'}")
    print(f"pressure           {way} {s(out[f'pressure_{way}_s'])}, settle "
          f"{s(out['pressure_settle_s'])}")
    print(f"{what:<18} {way} {s(out[f'{what}_{way}_s'])}, settle "
          f"{s(out[what + '_settle_s'])}")
    print(f"air moved          {out['air_mass_kg'] * 1e6:.4g} mg, peak flow "
          f"{out['peak_flow_kg_s'] * 1e3:.4g} g/s")
    side = "filling" if way == "rise" else "exhausting"
    tau = out["time_constant_s"]
    print("time constant      " + (f"{tau * 1e3:.3g} ms ({side}, small steps about "
                                    f"{out['to_kpa']:g} kPa)" if tau is not None else
                                    f"none ({side} at {out['to_kpa']:g} kPa passes no air in "
                                    "its linear range: the approach is not exponential)"))
