"""``replay``: the paper's Experiment 2 from a scene, with its figures."""
import argparse
import os
import sys

from .errors import EXIT_SIGINT, EXIT_SIGTERM, UsageError
from .data_files import data_file
from .options import check_outputs, folder_outputs
from .view_options import check_html

NAME = "replay"
HELP = "replay the paper's Experiment 2 from a scene"
DESCRIPTION = ("Replay Experiment 2 from a TOML scene: the plate moves along the scene's "
               "trajectory while the controller holds each target force through a simulated "
               "regulator and sensors; prints the force errors and hysteresis and writes the "
               "time series, summary.json and three figures. With no scene, the paper-like "
               "scenes/exp2_paper.toml.")
EXAMPLES = """
replay
replay --scene scenes/exp2_ideal.toml
replay --scene scenes/exp2_closed_loop.toml --out out/closed
replay --array gripper3_rig --schedule gripper3_grasp --mode closed-loop --shared-supply
replay --scene exp2_closed_loop_short --html run.html
"""
DATA_OUTPUTS = ("timeseries.parquet", "summary.json")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--scene", metavar="FILE", type=data_file("scenes"),
                   help="scene, a file or a shipped name (default: exp2_paper)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<the scene's name>)")
    p.add_argument("--html", metavar="FILE.html",
                   help="also write the run as one self-contained page: its figures, summary, "
                        "scene and versions (opens offline, travels by mail)")
    from .replay_array import add_array_replay_arguments
    add_array_replay_arguments(p)


def load(path):
    """Return a scene file (default: the shipped paper-like one), or UsageError."""
    from controller.errors import SceneError
    from controller.replay import load_scene
    from membrane_actuator.data_paths import DEFAULT_SCENE_NAME, scene_path
    try:
        return load_scene(path or scene_path(DEFAULT_SCENE_NAME))
    except SceneError as exc:
        raise UsageError(str(exc)) from None


def table_for(scene, log):
    """Return the scene's table (a file or a shipped name).

    Or the shipped default table (made first if missing).
    """
    from controller.replay import scene_membrane
    from membrane_actuator.data_paths import default_table, find
    named = scene.membrane.table
    return find(named, "tables") if named else default_table(scene_membrane(scene), log)


def write_run(frame, summary, out) -> None:
    """Write a replay's ``frame`` and ``summary`` into the folder ``out``."""
    from controller.replay import write_outputs
    from membrane_actuator.plots.replay import replay_figures
    write_outputs(frame, summary, out)
    replay_figures(frame, out)


def run(args: argparse.Namespace):
    """Run the command with the parsed ``args``; give its exit status."""
    from controller.replay import ReplayStopped, run_replay, summary_table
    from membrane_actuator.plots.replay import CAPTIONS, FIGURES
    if args.array is not None:
        from .replay_array import run_array_replay_command
        return run_array_replay_command(args)
    for flag, value in (("--schedule", args.schedule), ("--shared-supply", args.shared_supply),
                        ("--ideal", args.ideal), ("--mode", args.mode != "open-loop")):
        if value:
            raise UsageError(f"{flag} is for an array's replay (--array ARRAY.toml); a scene "
                             "gives its own")
    scene = load(args.scene)
    out = args.out or os.path.join("out", scene.run.name)
    check_outputs(folder_outputs("--out", out, DATA_OUTPUTS + FIGURES),
                  inputs=(scene.source, scene.membrane.table))
    check_html(args, scene.source, scene.membrane.table)

    def log(msg) -> None:
        print(msg, file=sys.stderr)
    try:
        frame, summary = run_replay(scene, log=log, table=table_for(scene, log), progress=None)
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    except ReplayStopped as stop:
        if stop.summary is not None:
            write_run(stop.frame, stop.summary, out)
        print(f"{args.prog_name}: {'terminated (SIGTERM)' if stop.terminated else 'interrupted'}"
              f" after {len(stop.frame)} ticks; the regulator vented"
              + (f"; the ticks so far in {out}" if stop.summary is not None else ""),
              file=sys.stderr)
        return EXIT_SIGTERM if stop.terminated else EXIT_SIGINT
    write_run(frame, summary, out)
    print(summary_table(summary))
    print(f"wrote {out}/{', '.join(DATA_OUTPUTS + FIGURES)}")
    if args.html:
        from membrane_actuator.view.report import replay_rows, table, write_page
        figures = []
        for name in FIGURES:
            with open(os.path.join(out, name), "rb") as fh:
                figures.append((CAPTIONS[name], fh.read()))
        write_page(args.html, f"replay: {scene.run.name}", table(replay_rows(summary)),
                   figures, [("The scene", scene.source)], summary,
                   what=summary_table(summary).splitlines()[0])
        print(f"wrote {args.html}")
    return 0
