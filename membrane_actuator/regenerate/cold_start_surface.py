"""Regenerate the shipped cold-start surface of the default membrane.

Regenerate the shipped cold-start surface of the default membrane (membrane/cold_start_default.npz:
Ecoflex 00-50 on a frictionless plate).

    python -m membrane_actuator.regenerate.cold_start_surface [--out FILE]     # about 1.5 s
"""
import argparse
import sys

from membrane import Membrane, cold_start


def main(argv=None) -> int:
    """Regenerate the surface (``argv``: --out FILE)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=cold_start.SHIPPED, help="where to write it "
                    "(default: the shipped file)")
    args = ap.parse_args(argv)
    solved, n = cold_start.write_default(Membrane(), args.out)
    print(f"wrote {args.out}: {solved} of {n} nodes solved (the rest have no equilibrium "
          "with stretches up to 20)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
