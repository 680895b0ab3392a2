"""Hysteresis of Experiment 2 against the plate's friction coefficient.

    python -m membrane_actuator.studies.friction_sweep [--mu 0.1,0.2,...] [--trials N]

Replays scenes/exp2_friction.toml (plate friction only: an ideal regulator and
sensors) at each mu and prints the hysteresis at 1 N and 2 N beside the
paper's (12.84 % and 22.47 %), then the mu at which each would be reached,
by linear interpolation between the two neighbouring mu.
"""
import argparse
import re

import numpy as np

from controller.replay.run import run_replay
from controller.replay.scene import parse_scene
from membrane_actuator.data_paths import scene_path

PAPER = {1.0: 0.1284, 2.0: 0.2247}  # the paper's hysteresis, Experiment 2


def hysteresis_at(mu, trials: int):
    """Give the replay's hysteresis per target with friction ``mu`` over ``trials`` trials."""
    text = open(scene_path("exp2_friction.toml")).read()
    text = re.sub(r"(?m)^mu = .*$", f"mu = {mu!r}", text)
    text = re.sub(r"(?m)^trials = .*$", f"trials = {trials}", text)
    _, summary = run_replay(parse_scene(text, "exp2_friction (sweep)"), log=lambda m: None)
    return {t["force_n"]: t["hysteresis"] for t in summary["targets"]}


def main(argv=None) -> None:
    """Run the sweep from the command line (``argv``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", default="0.05,0.15,0.3,0.45,0.6,0.8")
    ap.add_argument("--trials", type=int, default=1, help="trials per replay (1: they repeat)")
    args = ap.parse_args(argv)
    mus = [float(m) for m in args.mu.split(",")]
    rows = [(mu, hysteresis_at(mu, args.trials)) for mu in mus]
    print(f"{'mu':>6} {'hyst 1 N':>9} {'hyst 2 N':>9}")
    for mu, h in rows:
        print(f"{mu:6.3f} {h[1.0] * 100:8.2f}% {h[2.0] * 100:8.2f}%")
    for F, target in PAPER.items():
        hs = np.array([h[F] for _, h in rows])
        above = np.flatnonzero(hs >= target)
        if not above.size or above[0] == 0:
            print(f"{F:g} N: the paper's {target * 100:.2f} % lies outside the swept mu")
            continue
        i = above[0]
        mu = np.interp(target, hs[i - 1:i + 1], [mus[i - 1], mus[i]])
        print(f"{F:g} N: the paper's {target * 100:.2f} % at mu = {mu:.3f}")


if __name__ == "__main__":
    main()
