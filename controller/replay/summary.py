"""What a replay gives.

Errors per target, stage and trial, and hysteresis, from the time series; and the same as a table
to print.
"""
import math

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

    ``frame``: a DataFrame, or the replay's columns by name (lists or arrays of one length).
    Groups are taken by numpy in the order pandas' groupby takes them (targets and trials
    sorted, stages by name, rows in their order), and each figure is the same sum, division
    or extreme as pandas' own (NaN skipped), to the bit (tests/test_replay_summary.py checks
    it against pandas): a campaign's run summarises without building a DataFrame, a
    twentieth of its run.
    """
    exerted = "force_exerted_n" in frame
    names = ["force_target_n", "trial", "stage", "height_m", "force_measured_n", "pressure_pa"]
    cols = {c: np.asarray(frame[c]) for c in names + (["force_exerted_n"] if exerted else [])}
    targets = []
    target_of = cols["force_target_n"]
    for F in np.unique(target_of[~np.isnan(target_of)]):
        g = _rows(cols, target_of == F)
        F = float(F)
        rel = np.abs(g["force_measured_n"] - F) / F
        per = []
        hyst = hyst_exerted = 0.0
        for trial in np.unique(g["trial"]):
            gt = _rows(g, g["trial"] == trial)
            for stage in sorted(s for s in set(gt["stage"].tolist()) if isinstance(s, str)):
                gs = _rows(gt, gt["stage"] == stage)
                r = np.abs(gs["force_measured_n"] - F) / F
                per.append({"trial": int(trial), "stage": str(stage),
                            "mean_rel_error": _mean(r), "max_rel_error": _extreme(r, np.max),
                            "pressure_min_pa": _extreme(gs["pressure_pa"], np.min),
                            "pressure_max_pa": _extreme(gs["pressure_pa"], np.max)})
            hyst = max(hyst, _hysteresis(gt) / F)
            if exerted:
                hyst_exerted = max(hyst_exerted, _hysteresis(gt, "force_exerted_n") / F)
        target = {"force_n": F, "mean_rel_error": _mean(rel),
                  "max_rel_error": _extreme(rel, np.max), "hysteresis": float(hyst)}
        if exerted:
            rel_exerted = np.abs(g["force_exerted_n"] - F) / F
            target.update({"exerted_mean_rel_error": _mean(rel_exerted),
                           "exerted_max_rel_error": _extreme(rel_exerted, np.max),
                           "exerted_hysteresis": float(hyst_exerted)})
        target.update({"control": law_record((control or {}).get(F)),
                       "pressure_min_pa": _extreme(g["pressure_pa"], np.min),
                       "pressure_max_pa": _extreme(g["pressure_pa"], np.max), "stages": per})
        targets.append(target)
    return {"scene": scene.run.name, "effects": sorted(scene.effects),
            "height": scene.control.height, "mode": scene.control.mode,
            "seed": scene.run.seed, "rate_hz": scene.run.rate_hz,
            "trials": scene.run.trials, "targets": targets}


def _rows(cols, mask):
    """Give the columns' rows where ``mask`` holds, in their order."""
    return {c: v[mask] for c, v in cols.items()}


def _mean(x) -> float:
    """Give the mean of the values that are not NaN, as pandas takes it (NaN where none are).

    The NaNs' places summed as 0, then divided by the count: pandas' nanmean, to the bit.
    """
    x = np.asarray(x, dtype=float)
    nan = np.isnan(x)
    if nan.any():
        count = int(x.size - nan.sum())
        return float(np.where(nan, 0.0, x).sum() / count) if count else math.nan
    return float(x.sum() / x.size) if x.size else math.nan


def _extreme(x, which) -> float:
    """Give the largest or smallest value that is not NaN (NaN where none is), as pandas."""
    x = np.asarray(x, dtype=float)
    x = x[~np.isnan(x)]
    return float(which(x)) if x.size else math.nan


HYSTERESIS_BINS = 50  # height bins over the overlap of the two stages


def _hysteresis(g, column: str = "force_measured_n"):
    """Largest gap between the unloading and the loading force at equal displacement.

    The mean measured force of each stage in HYSTERESIS_BINS height bins (so that sensor noise
    does not pose as hysteresis), then the largest difference over the bins both stages visit.
    ``g``: one trial's columns by name.
    """
    up = _rows(g, g["stage"] == "unloading")
    down = _rows(g, g["stage"] == "loading")
    if len(up["height_m"]) < 2 or len(down["height_m"]) < 2:
        return 0.0
    lo = max(_extreme(up["height_m"], np.min), _extreme(down["height_m"], np.min))
    hi = min(_extreme(up["height_m"], np.max), _extreme(down["height_m"], np.max))
    if not hi > lo:
        return 0.0
    edges = np.linspace(lo, hi, HYSTERESIS_BINS + 1)

    def binned(stage):
        heights = stage["height_m"]
        idx = np.clip(np.digitize(heights, edges) - 1, 0, HYSTERESIS_BINS - 1)
        inside = (heights >= lo) & (heights <= hi)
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
