"""What limits closed-loop force control on the paper-like scene.

    python -m membrane_actuator.studies.closed_loop          # about a minute

Runs scenes/exp2_closed_loop.toml open and closed loop, first with all its
effects, then with one noise source at a time removed, and prints the
exerted force's max error and hysteresis of each as a Markdown table (the
one in docs/control.md, "Closed loop").
"""
import re

from controller.replay.run import run_replay
from controller.replay.scene import parse_scene
from membrane_actuator.data_paths import scene_path

CASES = (("all effects", ()), ("no supply noise", ("supply_noise",)),
         ("no height-sensor noise", ("position_noise",)),
         ("no force-sensor noise", ("force_noise",)),
         ("no supply or height-sensor noise", ("supply_noise", "position_noise")))


def without(text: str, effects):
    """Give the scene ``text`` without the ``effects`` named."""
    for name in effects:
        text = re.sub(r"\[effects\.%s\][^\[]*" % name, "", text)
    return text


def rows():
    """Give the study's rows, one per case."""
    base = open(scene_path("exp2_closed_loop.toml")).read()
    for label, dropped in CASES:
        text = without(base, dropped)
        out = {}
        for mode in ("open-loop", "closed-loop"):
            scene = parse_scene(text.replace('mode = "closed-loop"', f'mode = "{mode}"'))
            out[mode] = run_replay(scene, log=lambda m: None)[1]["targets"]
        yield label, out


def main() -> None:
    """Run the study and print its table."""
    print("| effects | target | open max | closed max | ratio | open hysteresis | "
          "closed hysteresis | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for label, out in rows():
        for a, b in zip(out["open-loop"], out["closed-loop"]):
            print(f"| {label} | {a['force_n']:g} N | {100 * a['exerted_max_rel_error']:.2f} % | "
                  f"{100 * b['exerted_max_rel_error']:.2f} % | "
                  f"{b['exerted_max_rel_error'] / a['exerted_max_rel_error']:.2f} | "
                  f"{100 * a['exerted_hysteresis']:.2f} % | {100 * b['exerted_hysteresis']:.2f} % | "
                  f"{b['exerted_hysteresis'] / a['exerted_hysteresis']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
