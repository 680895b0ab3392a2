"""What accuracy costs in time: `python cli.py bench accuracy`.

Solver: for RK45 tolerances from 1e-3 to 1e-12, the error in h0 (load
control) and in p0 (inverse) against a tight reference (rtol 1e-13, which
the energy oracle of membrane/verification/energy_oracle.py cross-checks), the time per
solve and the RK steps, over cases that include the hard ones. Tables: for
grid densities from 26 to 401 points per axis, the controller's error in p0
at random off-grid points (and in the force it produces, via force_for),
against generation time and file size.
"""
import math
import os
import tempfile
import time

import numpy as np

from membrane import DEFAULT_RTOL, Membrane
from membrane.io import atomic_write

from ..plots.figure import save_figure

from membrane.verification import energy_oracle

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
REFERENCE_RTOL = 1e-13
F100 = 0.1 * 9.81
P_MIN_100 = F100 / (math.pi * 0.015 ** 2)
CASES = [  # (label, pressure Pa, force N)
    ("5 kPa, 100 g", 5e3, F100), ("10 kPa, 2 N", 10e3, 2.0), ("free, 5 kPa", 5e3, 0.0),
    ("near p_min (1e-6)", P_MIN_100 * (1 + 1e-6), F100), ("F -> 0 (1e-9 N)", 5e3, 1e-9),
    ("large, 15 kPa 100 g", 15e3, F100),
]
DENSITIES = (26, 51, 101, 201, 401)
OUTPUTS = ("report.md", "solver_pareto.png", "table_pareto.png")


def _time(fn, min_s: float = 0.05):
    fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed > min_s:
            return elapsed / n


def solver_sweep(rtols=RTOLS):
    """Give the solver's error and time at each tolerance of ``rtols``."""
    ref = Membrane(rtol=REFERENCE_RTOL)
    refs = []
    for _, p, F in CASES:
        eq = ref.solve(p, F)
        refs.append((eq.height, ref.pressure_for(eq.height, F).pressure))
    rows = []
    for rtol in rtols:
        m = Membrane(rtol=rtol)
        for (label, p, F), (h_ref, p_ref) in zip(CASES, refs):
            eq = m.solve(p, F)
            inv = m.pressure_for(h_ref, F)
            rows.append({"rtol": rtol, "case": label,
                         "h0_rel_error": abs(eq.height / h_ref - 1),
                         "p0_rel_error": abs(inv.pressure / p_ref - 1),
                         "solve_s": _time(lambda: m.solve(p, F)),
                         "inverse_s": _time(lambda: m.pressure_for(h_ref, F)),
                         "rk_steps": eq.rk_steps, "integrations": eq.integrations})
    return rows


def table_sweep(densities=DENSITIES, n_points: int = 80, seed: int = 0):
    """Give the table's error and time at each density of ``densities``.

    ``n_points`` random states, drawn with ``seed``.
    """
    from controller import ForceController

    from membrane.tables import generate, load_table, write_table
    m = Membrane()
    rng = np.random.default_rng(seed)
    pts = [(rng.uniform(0.0005, 0.020), rng.uniform(0.1, 4.0)) for _ in range(n_points)]
    direct = [m.pressure_for(h, F).pressure for h, F in pts]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in densities:
            frame, spec, seconds, _ = generate(m, h_count=n, f_count=n, progress=False)
            path = os.path.join(tmp, f"t{n}.parquet")
            write_table(frame, spec, path, seconds)
            fc = ForceController(load_table(path))
            p_err = [abs(fc.pressure(h, F) / d - 1) for (h, F), d in zip(pts, direct)]
            f_err = [abs(m.force_for(h, fc.pressure(h, F)).force - F) / F for h, F in pts]
            rows.append({"points_per_axis": n, "nodes": n * n, "generation_s": seconds,
                         "file_bytes": os.path.getsize(path), "p0_max_rel_error": max(p_err),
                         "p0_median_rel_error": float(np.median(p_err)),
                         "force_max_rel_error": max(f_err)})
    return rows


def _plots(solver_rows, table_rows, out) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for case in dict.fromkeys(r["case"] for r in solver_rows):
        rs = [r for r in solver_rows if r["case"] == case]
        ax.loglog([r["solve_s"] * 1e6 for r in rs],
                  [max(r["h0_rel_error"], 1e-17) for r in rs], "o-", ms=3, label=case)
    ax.set(xlabel="time per solve (us)", ylabel="relative error in h0",
           title="Solver: error against time (rtol 1e-3 .. 1e-12)")
    ax.legend(fontsize=7)
    save_figure(fig, os.path.join(out, "solver_pareto.png"))
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.loglog([r["generation_s"] for r in table_rows], [r["p0_max_rel_error"] for r in table_rows],
              "o-", label="p0, max")
    ax.loglog([r["generation_s"] for r in table_rows],
              [r["force_max_rel_error"] for r in table_rows], "s-", label="force, max")
    for r in table_rows:
        ax.annotate(f"{r['points_per_axis']}^2", (r["generation_s"], r["p0_max_rel_error"]),
                    fontsize=7)
    ax.set(xlabel="table generation (s, all cores)", ylabel="relative error (F >= 0.1 N)",
           title="Tables: interpolation error against generation time")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "table_pareto.png"))


def oracle_check(cases=((5e3, F100, 0.5), (8e3, 0.0, 0.5)), n: int = 200):
    """Check the reference against the independent energy minimisation.

    Return the reference against the independent energy minimisation of
    membrane/verification/energy_oracle.py (shares no code with the solver; its own error is
    O(dx^2), about 1e-5 at 200 elements). Rows of (case, reference h0, oracle h0, relative
    gap).
    """
    ref = Membrane(rtol=REFERENCE_RTOL)
    rows = []
    for p, F, h_guess in cases:
        eq = ref.solve(p, F)
        h_nd, _, _ = energy_oracle.minimise(p / ref.pressure_scale, F / ref.force_scale,
                                            ref.material, n=n, h_guess=h_guess)
        h = h_nd * ref.radius
        rows.append((f"{p / 1e3:g} kPa, {F:.3g} N", eq.height, h, abs(h / eq.height - 1)))
    return rows


def report(out, quick: bool = False):
    """Write the accuracy report to ``out`` (``quick``: fewer points)."""
    os.makedirs(out, exist_ok=True)
    rtols = RTOLS[::3] + (DEFAULT_RTOL,) if quick else RTOLS
    solver_rows = solver_sweep(sorted(set(rtols), reverse=True))
    table_rows = table_sweep((26, 51) if quick else DENSITIES, n_points=20 if quick else 80)
    _plots(solver_rows, table_rows, out)
    checks = oracle_check()
    lines = ["# What accuracy costs in time", "",
             "Generated by `python cli.py bench accuracy`. Reference: rtol = 1e-13, checked "
             "here against the independent energy minimisation of membrane/verification/energy_oracle.py "
             "(200 elements; its own discretisation error is about 1e-5):", "",
             "| case | reference h0 | oracle h0 | gap |", "|---|---|---|---|"]
    lines += [f"| {c} | {h * 1e3:.6f} mm | {o * 1e3:.6f} mm | {g:.1e} |" for c, h, o, g in checks]
    lines += ["",
             "## Solver", "",
             "| rtol | worst h0 error | worst p0 error | mean time per solve | mean inverse "
             "time | mean RK steps |", "|---|---|---|---|---|---|"]
    for rtol in dict.fromkeys(r["rtol"] for r in solver_rows):
        rs = [r for r in solver_rows if r["rtol"] == rtol]
        lines.append(f"| {rtol:g} | {max(r['h0_rel_error'] for r in rs):.1e} | "
                     f"{max(r['p0_rel_error'] for r in rs):.1e} | "
                     f"{np.mean([r['solve_s'] for r in rs]) * 1e6:.0f} us | "
                     f"{np.mean([r['inverse_s'] for r in rs]) * 1e6:.0f} us | "
                     f"{np.mean([r['rk_steps'] for r in rs]):.0f} |")
    lines += ["", "Per case:", "", "| rtol | case | h0 error | p0 error | solve | steps |",
              "|---|---|---|---|---|---|"]
    for r in solver_rows:
        lines.append(f"| {r['rtol']:g} | {r['case']} | {r['h0_rel_error']:.1e} | "
                     f"{r['p0_rel_error']:.1e} | {r['solve_s'] * 1e6:.0f} us | {r['rk_steps']} |")
    lines += ["", "![solver](solver_pareto.png)", "", "## Tables", "",
              "Off-grid points with F >= 0.1 N and h0 from 0.5 to 20 mm (below 0.1 N see the "
              "graded force axis in docs/control.md).", "",
              "| points per axis | nodes | generation | file | max p0 error | median p0 error "
              "| max force error |", "|---|---|---|---|---|---|---|"]
    for r in table_rows:
        lines.append(f"| {r['points_per_axis']} | {r['nodes']} | {r['generation_s']:.2f} s | "
                     f"{r['file_bytes'] / 1e6:.2f} MB | {r['p0_max_rel_error']:.1e} | "
                     f"{r['p0_median_rel_error']:.1e} | {r['force_max_rel_error']:.1e} |")
    at_default = [r for r in solver_rows if r["rtol"] == DEFAULT_RTOL]
    worst = max(r["h0_rel_error"] for r in at_default)
    t_default = np.mean([r["solve_s"] for r in at_default])
    table_201 = [r for r in table_rows if r["points_per_axis"] == 201]
    lines += ["", "![tables](table_pareto.png)", "", "## The defaults", "",
              f"- Solver rtol = {DEFAULT_RTOL:g}: worst h0 error over these cases "
              f"{worst:.1e}, {1e-8 / worst:.0f} times inside the 1e-8 promised, at "
              f"{t_default * 1e6:.0f} us per solve; each further decade of tolerance costs "
              "about 1.5x the time for a tenfold smaller error that no use here needs.",
              "- Tables of 201 x 161 (0 to 20 mm x 0 to 4 N, the default): "
              + (f"at 201 points per axis the worst p0 error is "
                 f"{table_201[0]['p0_max_rel_error']:.1e} and the worst force error "
                 f"{table_201[0]['force_max_rel_error']:.1e} (F >= 0.1 N), made in "
                 f"{table_201[0]['generation_s']:.1f} s, {table_201[0]['file_bytes'] / 1e6:.1f} MB; "
                 if table_201 else "")
              + "coarser grids (26 to 51 points per axis) leave force errors of a few tenths "
              "of a percent to over a percent, finer ones cost time and space for errors "
              "already far below a force sensor's resolution."]
    text = "\n".join(lines) + "\n"

    def write(tmp) -> None:
        with open(tmp, "w") as fh:
            fh.write(text)
    atomic_write(os.path.join(out, "report.md"), write)
    return solver_rows, table_rows, text
