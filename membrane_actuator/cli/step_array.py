"""``step --array ARRAY.toml``: the shared supply's effect on an array's step (issue 41).

Every channel's regulator steps from --from-pressure-kpa to --to-pressure-kpa with its plate
held at --height-mm, all of them filling from one manifold (the ``shared_supply`` effect,
controller/plant/shared_supply.py): each channel alone (the others holding), then all
together. Prints each channel's 10-90 % rise both ways and the manifold's lowest pressure.
"""
import argparse
import json

from .errors import UsageError
from .options import number

DT_S = 2e-4  # sampled every 0.2 ms: a K8P-sized valve's fill takes tens of ms
T_END_S = 10.0  # a step not over in this long is reported unsettled


def add_array_step_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``step --array``'s options to ``p``."""
    from .data_files import data_file
    g = p.add_argument_group("an array's shared supply (docs/arrays.md)")
    g.add_argument("--array", metavar="ARRAY.toml", type=data_file("devices"),
                   help="step every channel of an array profile at once, against each alone, "
                        "all filling through one supply path (pressures, plate held)")
    g.add_argument("--supply-conductance-dm3-s-bar", type=float,
                   help="with --array: the shared path's ISO 6358 C (default: the "
                        "shared_supply effect's 0.1, assumed)")
    g.add_argument("--manifold-volume-ml", type=float,
                   help="with --array: the manifold's volume (default: 10 ml, assumed)")


def run_array_step(args, par, p_from, p_to, height) -> int:
    """Step the array's channels alone and together; the exit status."""
    from controller.array.profile import load_array
    from controller.errors import InvalidSetting
    from controller.plant.effects import EFFECTS
    from controller.plant.step_response import rise_time as rise_time_s
    from controller.plant.shared_supply import shared_step
    if height is None:
        raise UsageError("--array: the plates held (--height-mm), every channel's")
    try:
        array = load_array(args.array)
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    given = {}
    for name, key in (("supply_conductance_dm3_s_bar", "conductance_dm3_s_bar"),
                      ("manifold_volume_ml", "manifold_volume_ml")):
        value = number(args, name, positive=True)
        if value is not None:
            given[key] = value
    try:
        supply = EFFECTS["shared_supply"].check("shared_supply", given, UsageError)
    except UsageError as exc:
        flag = {"conductance_dm3_s_bar": "--supply-conductance-dm3-s-bar",
                "manifold_volume_ml": "--manifold-volume-ml"}
        text = str(exc)
        for key, option in flag.items():
            text = text.replace(f"effects.shared_supply.{key}", option)
        raise UsageError(text) from None
    if p_to >= par.supply_kpa * 1e3:
        raise UsageError(f"step: supply_kpa = {par.supply_kpa:g}: at or below the step's "
                         f"target {p_to * 1e-3:g} kPa")
    membranes = [c.membrane.membrane() for c in array.channels]
    n = len(membranes)
    for m, c in zip(membranes, array.channels):
        if height > 2.0 * m.radius:
            raise UsageError(f"--height-mm {height * 1e3:g}: beyond channel {c.name!r}'s reach "
                             f"({2 * m.radius * 1e3:g} mm, twice its radius)")
    pars, froms, tos, heights = [par] * n, [p_from] * n, [p_to] * n, [height] * n
    rows = {}
    lowest_alone = []
    for k, c in enumerate(array.channels):
        t, ps, low = shared_step(membranes, pars, froms, tos, heights, supply, {k}, DT_S,
                                 T_END_S)
        rows[c.name] = {"pressure_rise_alone_s": rise_time_s(t, ps[:, k], p_to)}
        lowest_alone.append(low)
    t, ps, low_all = shared_step(membranes, pars, froms, tos, heights, supply, set(range(n)),
                                 DT_S, T_END_S)
    for k, c in enumerate(array.channels):
        alone = rows[c.name]["pressure_rise_alone_s"]
        together = rise_time_s(t, ps[:, k], p_to)
        rows[c.name]["pressure_rise_together_s"] = together
        rows[c.name]["slowdown"] = None if alone is None or together is None \
            else together / alone
    out = {"from_kpa": p_from * 1e-3, "to_kpa": p_to * 1e-3, "height_mm": height * 1e3,
           "channels": rows, "manifold_lowest_alone_kpa": min(lowest_alone) * 1e-3,
           "manifold_lowest_together_kpa": low_all * 1e-3,
           "supply_kpa": par.supply_kpa, "shared_supply": supply}
    if args.json:
        print(json.dumps(out))
        return 0

    def ms(v):
        return "not risen" if v is None else f"{v * 1e3:.3g} ms"
    print(f"step               {p_from * 1e-3:g} -> {p_to * 1e-3:g} kPa on {n} channels, plates "
          f"held at {height * 1e3:g} mm, one supply path (C {supply['conductance_dm3_s_bar']:g} "
          f"dm^3/(s bar), manifold {supply['manifold_volume_ml']:g} ml)")
    for name, r in rows.items():
        slow = "" if r["slowdown"] is None else f" ({r['slowdown']:.2f}x)"
        print(f"  {name:<16} rise alone {ms(r['pressure_rise_alone_s'])}, all together "
              f"{ms(r['pressure_rise_together_s'])}{slow}")
    print(f"manifold           lowest {min(lowest_alone) * 1e-3:.4g} kPa with one channel "
          f"filling, {low_all * 1e-3:.4g} kPa with all (the source {par.supply_kpa:g} kPa)")
    return 0
