"""``replay --array ARRAY.toml --schedule FILE.csv``: an array's stream, simulated (issue 41).

The array's law against one simulated K8P and membrane a channel, in process, on simulated
time (controller/array/replay.py); ``--shared-supply`` fills every chamber from one manifold.
Writes the ticks (the stream's columns) and summary.json (per channel, and flat with the
channel's name before each key) into --out.
"""
import argparse
import os
import sys

from .errors import UsageError
from .options import check_outputs, folder_outputs

OUTPUTS = ("timeseries.parquet", "summary.json")
RATE_HZ = 100.0  # the simulated ticks' rate (no line to share in process)


def add_array_replay_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``replay --array``'s options to ``p``."""
    from .data_files import data_file
    g = p.add_argument_group("an array of membranes (docs/arrays.md)")
    g.add_argument("--array", metavar="ARRAY.toml", type=data_file("devices"),
                   help="replay an array profile's channels against simulated regulators")
    g.add_argument("--schedule", metavar="FILE", type=data_file("examples"),
                   help="with --array: a CSV of t_s, <channel>_force_n and "
                        "<channel>_height_mm for every channel, or a TOML of a scene a channel "
                        "([scenes]; examples/gripper3_scenes.toml)")
    g.add_argument("--mode", choices=("open-loop", "closed-loop"), default="open-loop",
                   help="with --array: the table's feed-forward, or plus each channel's PI on "
                        "its load cell (default: open-loop)")
    g.add_argument("--shared-supply", action="store_true",
                   help="with --array: every chamber fills from one manifold (the "
                        "shared_supply effect's assumed figures) in place of the lag")
    g.add_argument("--ideal", action="store_true",
                   help="with --array: the regulators without effects (output = command)")
    g.add_argument("--seed", type=int, default=0, help="with --array: the regulators' draws")


def run_array_replay_command(args: argparse.Namespace) -> int:
    """Replay an array's schedule; the exit status."""
    import json

    from controller import SetpointChain
    from controller.array.controller import ArrayController
    from controller.array.profile import load_array
    from controller.array.replay import run_array_replay
    from controller.array.schedule import load_schedule
    from controller.errors import InvalidSetting
    from controller.link.sim.regulator import ALL_EFFECTS
    from controller.plant.effects import EFFECTS
    from membrane.io import atomic_write, atomic_write_json
    from membrane_actuator.array_tables import channel_controllers, check_schedule
    if args.scene is not None:
        raise UsageError("--scene: an array replays its --schedule (drop one of them)")
    if args.schedule is None:
        raise UsageError("--array needs --schedule FILE.csv (each channel's targets and "
                         "plate heights)")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    try:
        array = load_array(args.array)
        schedule = load_schedule(args.schedule, array, needs_height=list(array.names))
        controllers, paths = channel_controllers(array, log=lambda m: print(m, file=sys.stderr))
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    try:
        check_schedule(array, schedule, controllers)
    except InvalidSetting as exc:
        raise UsageError(f"--schedule: {exc}") from None
    out = args.out or os.path.join("out", os.path.splitext(os.path.basename(args.array))[0])
    check_outputs(folder_outputs("--out", out, OUTPUTS), inputs=(args.array, args.schedule,
                                                                 *paths))
    from .view_options import check_html
    check_html(args, args.array, args.schedule, *paths)
    ac = ArrayController(controllers, array.names)
    from controller.array.driver import regulator_profile
    chains = [SetpointChain.for_profile(regulator_profile(c.device), ceiling_pa=20e3)
              for c in array.channels]
    supply = EFFECTS["shared_supply"].check("shared_supply", {}, UsageError) \
        if args.shared_supply else None
    effects = () if args.ideal else ALL_EFFECTS
    try:
        frame, summary = run_array_replay(array, ac, chains, schedule, RATE_HZ,
                                          closed_loop=args.mode == "closed-loop",
                                          effects=effects, seed=args.seed,
                                          shared_supply=supply)
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    os.makedirs(out, exist_ok=True)
    atomic_write(os.path.join(out, OUTPUTS[0]),
                 lambda tmp: frame.to_parquet(tmp, index=False), suffix=".parquet")
    atomic_write_json(os.path.join(out, OUTPUTS[1]), summary, indent=2)
    print(f"array {array.path}: {len(array.channels)} channels, {args.mode}, "
          f"{schedule.duration:g} s at {RATE_HZ:g} Hz (simulated)"
          + (", one shared supply" if supply else ""))
    for name, s in summary["channels"].items():
        if s["max_rel_error"] is None:
            print(f"  {name:<10} no load cell")
            continue
        print(f"  {name:<10} held {s['held_ticks']} ticks: max error {s['max_abs_error_n']:.3g} "
              f"N ({100 * s['max_rel_error']:.2f} %), mean {s['mean_abs_error_n']:.3g} N")
    print(f"wrote {out}/{', '.join(OUTPUTS)}")
    if args.html:
        from membrane_actuator.plots.replay import array_figure
        from membrane_actuator.view.report import array_rows, table, write_page
        write_page(args.html, f"replay: {os.path.basename(array.path)}",
                   table(array_rows(summary)),
                   [("every channel's force and pressure over time",
                     array_figure(frame, array.names))],
                   [("The array profile", array.path), ("The schedule", args.schedule)],
                   summary, what=f"{len(array.channels)} channels, {args.mode}, "
                                 f"{schedule.duration:g} s at {RATE_HZ:g} Hz (simulated)"
                                 + (", one shared supply" if supply else ""))
        print(f"wrote {args.html}")
    json.dumps(summary)  # (the summary is plain JSON: what a campaign's rows take)
    return 0
