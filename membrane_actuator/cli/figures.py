"""``figures``: the paper's figures from the model, and docs/validation.md."""
import argparse
import sys

from .options import check_outputs, folder_outputs

NAME = "figures"
HELP = "the paper's figures and docs/validation.md"
DESCRIPTION = ("Draw the source paper's figures from the model (Figs. 3b, 3c, 6b, 6c, the "
               "validity map) and write docs/validation.md, the model beside every number the "
               "paper states, with three replays of Experiment 2.")
EXAMPLES = """
figures
figures --quick --out /tmp/figures --doc /tmp/validation.md
"""
REPLAYS = ("exp2_ideal", "exp2_paper", "exp2_closed_loop")
QUICK_TRIAL_S = 20.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--out", default="docs/figures", help="figure folder")
    p.add_argument("--doc", default="docs/validation.md", help="report")
    p.add_argument("--quick", action="store_true", help="coarser curves, short replays")


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from controller.replay import load_scene, run_replay
    from membrane_actuator.studies.paper_figures import FIGURES, make_figures
    from membrane_actuator.data_paths import default_table, scene_path
    check_outputs(folder_outputs("--out", args.out, FIGURES) + [("--doc", args.doc, False)])

    def log(msg) -> None:
        print(msg, file=sys.stderr)
    summaries = {}
    for name in REPLAYS:
        scene = load_scene(scene_path(f"{name}.toml"))
        if args.quick:
            scene = scene.replace(run={"trials": 1}, trajectory={"trial_s": QUICK_TRIAL_S})
        summaries[name] = run_replay(scene, log=log, table=default_table(log=log),
                                     progress=None)[1]
    make_figures(args.out, args.doc, summaries, quick=args.quick)
    print(f"wrote {args.doc} and the figures in {args.out}")
    return 0
