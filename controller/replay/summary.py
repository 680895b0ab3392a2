"""What a replay gives.

Errors per target, stage and trial, and hysteresis, from the time series; and the same as a table
to print.
"""
import numpy as np

from ..control.law import OpenLoop


def law_record(law):
    """Give a law's kind and gains for the summary."""
    if law is None or isinstance(law, OpenLoop):
        return {"mode": "open-loop"}
    return {"mode": "closed-loop", "kp_pa_per_n": law.kp, "ki_pa_per_n_s": law.ki,
            "force_filter_hz": law.filter_hz, "integrator_held_ticks": law.held}


def summarise(frame, scene, control=None):
    """Errors per target, stage and trial (fractions), and hysteresis.

    The largest gap between the unloading and loading force at equal displacement, over the
    trials, as a fraction of the target. A frame without ``force_exerted_n`` (a stream's, which
    measures only) gives the measured force's figures alone.
    """
    targets = []
    exerted = "force_exerted_n" in frame
    for F, g in frame.groupby("force_target_n", observed=True):
        rel = (g.force_measured_n - F).abs() / F
        per = []
        hyst = hyst_exerted = 0.0
        for trial, gt in g.groupby("trial"):
            for stage, gs in gt.groupby("stage", observed=True):
                r = (gs.force_measured_n - F).abs() / F
                per.append({"trial": int(trial), "stage": str(stage),
                            "mean_rel_error": float(r.mean()), "max_rel_error": float(r.max()),
                            "pressure_min_pa": float(gs.pressure_pa.min()),
                            "pressure_max_pa": float(gs.pressure_pa.max())})
            hyst = max(hyst, _hysteresis(gt) / F)
            if exerted:
                hyst_exerted = max(hyst_exerted, _hysteresis(gt, "force_exerted_n") / F)
        target = {"force_n": float(F), "mean_rel_error": float(rel.mean()),
                  "max_rel_error": float(rel.max()), "hysteresis": float(hyst)}
        if exerted:
            rel_exerted = (g.force_exerted_n - F).abs() / F
            target.update({"exerted_mean_rel_error": float(rel_exerted.mean()),
                           "exerted_max_rel_error": float(rel_exerted.max()),
                           "exerted_hysteresis": float(hyst_exerted)})
        target.update({"control": law_record((control or {}).get(float(F))),
                       "pressure_min_pa": float(g.pressure_pa.min()),
                       "pressure_max_pa": float(g.pressure_pa.max()), "stages": per})
        targets.append(target)
    return {"scene": scene.run.name, "effects": sorted(scene.effects),
            "height": scene.control.height, "mode": scene.control.mode,
            "seed": scene.run.seed, "rate_hz": scene.run.rate_hz,
            "trials": scene.run.trials, "targets": targets}


HYSTERESIS_BINS = 50  # height bins over the overlap of the two stages


def _hysteresis(g, column: str = "force_measured_n"):
    """Largest gap between the unloading and the loading force at equal displacement.

    The mean measured force of each stage in HYSTERESIS_BINS height bins (so that sensor noise
    does not pose as hysteresis), then the largest difference over the bins both stages visit.
    """
    up = g[g.stage == "unloading"]
    down = g[g.stage == "loading"]
    if len(up) < 2 or len(down) < 2:
        return 0.0
    lo = max(up.height_m.min(), down.height_m.min())
    hi = min(up.height_m.max(), down.height_m.max())
    if hi <= lo:
        return 0.0
    edges = np.linspace(lo, hi, HYSTERESIS_BINS + 1)

    def binned(stage):
        idx = np.clip(np.digitize(stage.height_m, edges) - 1, 0, HYSTERESIS_BINS - 1)
        inside = (stage.height_m >= lo) & (stage.height_m <= hi)
        sums = np.bincount(idx[inside], weights=stage[column][inside],
                           minlength=HYSTERESIS_BINS)
        counts = np.bincount(idx[inside], minlength=HYSTERESIS_BINS)
        with np.errstate(invalid="ignore", divide="ignore"):
            return sums / counts

    gap = np.abs(binned(up) - binned(down))
    return float(np.nanmax(gap)) if np.isfinite(gap).any() else 0.0


def summary_table(summary):
    """Give the summary's targets as a printable table."""
    lines = [f"scene {summary['scene']}: effects {', '.join(summary['effects']) or 'none'}; "
             f"{summary['trials']} trials at {summary['rate_hz']:g} Hz; {summary['mode']}",
             f"{'target':>8} {'trial':>5} {'stage':>10} {'mean err':>9} {'max err':>9} "
             f"{'p range kPa':>14}"]
    for t in summary["targets"]:
        for s in t["stages"]:
            lines.append(f"{t['force_n']:7.2f}N {s['trial']:5d} {s['stage']:>10} "
                         f"{s['mean_rel_error'] * 100:8.2f}% {s['max_rel_error'] * 100:8.2f}% "
                         f"{s['pressure_min_pa'] / 1e3:6.2f}-{s['pressure_max_pa'] / 1e3:<6.2f}")
        lines.append(f"{t['force_n']:7.2f}N   all        all {t['mean_rel_error'] * 100:8.2f}% "
                     f"{t['max_rel_error'] * 100:8.2f}%  hysteresis {t['hysteresis'] * 100:.2f}%"
                     " (measured force)")
        if "exerted_hysteresis" in t:
            lines.append(f"{'':8} {'':5} {'exerted':>10} "
                         f"{t['exerted_mean_rel_error'] * 100:8.2f}% "
                         f"{t['exerted_max_rel_error'] * 100:8.2f}%  hysteresis "
                         f"{t['exerted_hysteresis'] * 100:.2f}% (the force the membrane exerts)")
        c = t.get("control") or {}
        if c.get("mode") == "closed-loop":
            filt = c["force_filter_hz"]
            lines.append(f"{'':8} closed loop: kp {c['kp_pa_per_n']:.4g} Pa/N, ki "
                         f"{c['ki_pa_per_n_s']:.4g} Pa/(N s), force filter "
                         f"{'none' if filt is None else f'{filt:g} Hz'}, integrator held "
                         f"{c['integrator_held_ticks']} ticks")
    return "\n".join(lines)
