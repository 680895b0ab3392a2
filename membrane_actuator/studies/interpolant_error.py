"""The inverse interpolant's error by force decade, graded and uniform axes.

    python -m membrane_actuator.studies.interpolant_error        # about a minute

For the default table (force axis graded towards 0) and the same grid on a
uniform force axis (made here, about 2 s): the largest relative error in p0
and in the force that p0 produces, at 60 seeded random off-grid points per
region (h0 uniform in 0.5 to 20 mm, F log-uniform), against direct solves.
Prints the Markdown table of docs/control.md.
"""
import math
import os
import tempfile

import numpy as np

from controller import ForceController
from membrane import Membrane, load_table
from membrane import tables as tb
from membrane_actuator.data_paths import default_table

REGIONS = ((0.01, 0.025), (0.025, 0.1), (0.1, 1.0), (1.0, 4.0))
POINTS = 60


def errors(fc, membrane, f_lo, f_hi, seed):
    """Give the interpolant ``fc``'s errors against ``membrane``.

    On loads from ``f_lo`` to ``f_hi``, drawn with ``seed``.
    """
    rng = np.random.default_rng(seed)
    p_err = f_err = 0.0
    for _ in range(POINTS):
        h = rng.uniform(0.0005, 0.020)
        F = math.exp(rng.uniform(math.log(f_lo), math.log(f_hi)))
        p = fc.pressure(h, F)
        p_err = max(p_err, abs(p / membrane.pressure_for(h, F).pressure - 1))
        f_err = max(f_err, abs(membrane.force_for(h, p).force / F - 1))
    return p_err, f_err


def main() -> None:
    """Run the study and print its table."""
    m = Membrane()
    graded = ForceController(load_table(default_table()))
    with tempfile.TemporaryDirectory() as tmp:
        frame, spec = tb.generate(m, kind="inverse", f_grading="uniform")[:2]
        path = os.path.join(tmp, "uniform.parquet")
        tb.write_table(frame, spec, path)
        uniform = ForceController(load_table(path))
    print("| force region | graded: p0 | graded: force | uniform: p0 | uniform: force |")
    print("|---|---|---|---|---|")
    for k, (lo, hi) in enumerate(REGIONS):
        g = errors(graded, m, lo, hi, 10 + k)
        u = errors(uniform, m, lo, hi, 10 + k)
        print(f"| {lo:g} to {hi:g} N | {g[0]:.1e} | {g[1]:.1e} | {u[0]:.1e} | {u[1]:.1e} |",
              flush=True)


if __name__ == "__main__":
    main()
