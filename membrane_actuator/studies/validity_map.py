"""Where membrane theory fails on a thick sheet: the solid FE map.

    python -m membrane_actuator.studies.validity_map            # ~5 min on 2 cores, needs felupe
    python -m membrane_actuator.studies.validity_map --quick    # three sheets, four pressures
    python -m membrane_actuator.studies.validity_map --replot   # the figure from the CSV only
    python -m membrane_actuator.studies.validity_map --workers 2            # on dask: a LocalCluster
    python -m membrane_actuator.studies.validity_map --scheduler tcp://HOST:8786   # or a cluster's

With --workers or --scheduler each case (one membrane solve and the solid
model's two meshes) is one task on dask.distributed (the sweep extra), as
`sweep`'s replays are (membrane_actuator/distributed.py); the rows are the
same as the sequential loop's, in the same order.

For sheets of h/r0 = 0.02 to 0.2 (r0 = 15 mm) the load and the pressure are
scaled with the thickness, F = m g (h / 2 mm) and p = p_min (1 + s), so the
non-dimensional membrane problem is the same on every sheet and only h/r0
changes: what moves between rows is thickness alone. Each case is solved
by membrane theory and by the solid model (membrane.applications.solid_fe) on two
meshes. The rows go to docs/validity_map.csv (read by `cli.py figures`
into docs/validation.md and by the tests of the warning threshold) and the
figure to docs/figures/validity_map.png.
"""
import argparse
import os
import time

import pandas as pd

from membrane import PAPER_GRAVITY, Membrane
from membrane.errors import MembraneError
from membrane.io import atomic_write

from ..plots.figure import save_figure
from membrane.validity import ring_width_in_thicknesses

R0 = 0.015
THICKNESSES_MM = (0.3, 0.75, 1.5, 2.0, 3.0)  # h/r0 = 0.02, 0.05, 0.1, 0.133, 0.2
MASSES_G = (100.0, 200.0)  # at h = 2 mm; scaled with h on the other sheets
ABOVE_P_MIN = (0.1, 0.25, 0.5, 1.0, 2.0, 3.5, 5.0)  # s = p / p_min - 1
QUICK = dict(thicknesses=(0.75, 2.0, 3.0), masses=(100.0,), above=(0.1, 0.5, 2.0, 5.0))
# elements through the thickness (the check also solves half as many): 4 on
# the paper's sheets (~0.5 % mesh change), 2 on thin ones, whose radial
# count (square elements) would otherwise reach 200
def elements_for(h_mm: float):
    """Give the elements through the thickness for a sheet ``h_mm`` thick."""
    return 2 if h_mm < 1.0 else 4
CSV = os.path.join("docs", "validity_map.csv")
FIGURE = os.path.join("docs", "figures", "validity_map.png")


def cases(thicknesses=THICKNESSES_MM, masses=MASSES_G, above=ABOVE_P_MIN):
    """Give the map's cases (``thicknesses``, ``masses``, ``above`` p_min)."""
    for h_mm in thicknesses:
        for m_g in masses:
            for s in above:
                yield h_mm, m_g, s


def run_case(h_mm: float, m_g: float, s, elements=None):
    """Run one case: a sheet ``h_mm`` thick, ``m_g`` on it, ``s`` above p_min (``elements``)."""
    from membrane.applications import solid_fe
    membrane = Membrane(R0, h_mm * 1e-3)
    force = m_g * 1e-3 * PAPER_GRAVITY * h_mm / 2.0
    pressure = membrane.p_min(force) * (1.0 + s)
    eq = membrane.solve(pressure, force)
    row = {"h_over_r0": h_mm * 1e-3 / R0, "thickness_mm": h_mm, "mass_g_at_2mm": m_g,
           "force_n": force, "pressure_kpa": pressure * 1e-3, "above_p_min": s,
           "ring_thicknesses": ring_width_in_thicknesses(eq),
           "ring_over_sqrt_hr0": ring_width_in_thicknesses(eq) * (h_mm * 1e-3 / R0) ** 0.5,
           "membrane_height_mm": eq.height * 1e3,
           "membrane_plate_height_mm": eq.plate_height * 1e3}
    elements = elements_for(h_mm) if elements is None else elements
    row["elements_through_thickness"] = elements
    t = time.perf_counter()
    try:
        eq, fine, coarse = solid_fe.crosscheck(membrane, pressure, force, elements)
    except MembraneError as exc:
        row.update(fe_ok=False, fe_error=str(exc))
        return row
    out = solid_fe.crosscheck_json(eq, fine, coarse)
    row.update(fe_ok=True, fe_error="", fe_mid_height_mm=out["fe_mid_height_mm"],
               fe_plate_height_mm=out["fe_plate_height_mm"],
               rel_diff_mid=out["relative_difference_mid"],
               rel_diff_plate=out["relative_difference_plate"],
               mesh_change_mid=out["convergence"]["mid_height_change"],
               mesh_change_plate=out["convergence"]["plate_height_change"],
               seconds=time.perf_counter() - t)
    return row


def measured_ring_scale(frame):
    """Return the widest free ring among mapped cases where the models disagree.

    Return the widest free ring, in sqrt(h r0), among mapped cases where membrane and solid
    disagree by more than RELIABLE_ERROR (or the solid model found no lifted state): what
    membrane.validity.RING_SCALE must exceed.
    """
    from membrane.validity import RELIABLE_ERROR
    bad = ~frame.fe_ok.astype(bool) | (frame.rel_diff_mid.abs() > RELIABLE_ERROR)
    return float(frame.ring_over_sqrt_hr0[bad].max()) if bad.any() else 0.0


def figure(frame, path) -> None:
    """Draw the map of ``frame`` to ``path`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from membrane.validity import RELIABLE_ERROR, RING_SCALE
    ok = frame[frame.fe_ok.astype(bool)]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for (h, m), group in ok.groupby(["h_over_r0", "mass_g_at_2mm"]):
        group = group.sort_values("above_p_min")
        style = "o-" if m == MASSES_G[0] else "s--"
        label = f"h/r0 = {h:.3g}, {m:g} g"
        axes[0].plot(group.above_p_min, 100 * group.rel_diff_mid.abs(), style, label=label)
        axes[2].plot(group.ring_over_sqrt_hr0, 100 * group.rel_diff_mid.abs(), style,
                     label=label)
    for ax in (axes[0], axes[2]):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("|membrane - FE| / FE, mid-surface h0 (%)")
        ax.axhline(100 * RELIABLE_ERROR, color="k", ls=":", lw=0.8)
    axes[0].set_xlabel("p / p_min - 1")
    axes[0].legend(fontsize=6)
    axes[2].set_xlabel("free ring (r0 - rhoG) / sqrt(h r0)")
    axes[2].axvline(RING_SCALE, color="k", ls="--", lw=0.8)
    axes[2].set_title("warnings below the dashed line", fontsize=9)
    for s, group in ok[ok.mass_g_at_2mm == MASSES_G[0]].groupby("above_p_min"):
        group = group.sort_values("h_over_r0")
        axes[1].plot(group.h_over_r0, 100 * group.rel_diff_plate, "o-",
                     label=f"p/p_min - 1 = {s:g}")
    axes[1].axhline(0.0, color="k", lw=0.5)
    axes[1].set_yscale("symlog", linthresh=1.0)
    axes[1].set_xlabel("h / r0")
    axes[1].set_ylabel("(membrane - FE) / FE, plate height (%)")
    axes[1].legend(fontsize=7, title=f"{MASSES_G[0]:g} g at 2 mm", title_fontsize=7,
                   loc="center right")
    fig.suptitle("Membrane theory against the solid FE model (felupe, quad9 u-p-J; "
                 "load and pressure scaled with h)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def distributed_rows(chosen, scheduler=None, workers=None):
    """Return the cases' rows, one task each on dask.distributed, in their order."""
    import tempfile

    from membrane_actuator.distributed import MissingExtra, ResultStore, client, run_keyed
    try:
        with tempfile.TemporaryDirectory(prefix="validity-map-") as folder:
            store = ResultStore(folder)
            keys = [f"h{h:g}mm-m{m:g}g-s{s:g}" for h, m, s in chosen]
            with client(scheduler, workers) as c:
                run_keyed(c, run_case, list(zip(keys, chosen)), store, what="felupe")
            return [store.get(key) for key in keys]
    except MissingExtra as exc:
        import sys
        print(f"validity_map: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def main(argv=None) -> None:
    """Run the map from the command line (``argv``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three sheets, four pressures")
    parser.add_argument("--csv", default=CSV)
    parser.add_argument("--figure", default=FIGURE)
    parser.add_argument("--replot", action="store_true",
                        help="only redraw the figure from the CSV (no FE solves)")
    parser.add_argument("--cases", type=int, default=None, help="the first N cases only")
    parser.add_argument("--workers", type=int, default=None,
                        help="a LocalCluster of N worker processes (dask.distributed)")
    parser.add_argument("--scheduler", default=None, help="an existing dask scheduler's address")
    args = parser.parse_args(argv)
    if args.workers is not None and not 1 <= args.workers <= 1024:
        parser.error(f"--workers {args.workers}: 1 to 1024")
    if args.replot:
        frame = pd.read_csv(args.csv)
        figure(frame, args.figure)
        print(f"widest unreliable ring: {measured_ring_scale(frame):.3g} sqrt(h r0); "
              f"wrote {args.figure}")
        return
    chosen = list(cases(**QUICK) if args.quick else cases())[:args.cases]
    if args.workers is not None or args.scheduler is not None:
        rows = distributed_rows(chosen, args.scheduler, args.workers)
    else:
        rows = [run_case(*case) for case in chosen]
    for (h_mm, m_g, s), row in zip(chosen, rows):
        state = (f"mid {100 * row['rel_diff_mid']:+.2f} %, plate {100 * row['rel_diff_plate']:+.2f} %"
                 if row["fe_ok"] else row["fe_error"])
        print(f"h = {h_mm:g} mm, {m_g:g} g at 2 mm, p/p_min - 1 = {s:g}: ring "
              f"{row['ring_thicknesses']:.2f} h; {state}", flush=True)
    frame = pd.DataFrame(rows)
    atomic_write(args.csv, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.6g"))
    figure(frame, args.figure)
    print(f"widest unreliable ring: {measured_ring_scale(frame):.3g} sqrt(h r0) "
          f"(membrane.validity.RING_SCALE must exceed it)")
    print(f"wrote {args.csv} and {args.figure}")


if __name__ == "__main__":
    main()
