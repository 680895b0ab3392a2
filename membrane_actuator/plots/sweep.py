"""A campaign's main figures against its varied values (sweep's DIR/sweep.png).

Per target, the max error and the hysteresis of the measured force, the mean over the other keys'
values and the seeds, with the range of the runs.
"""
from .figure import save_figure, subplots


def sweep_figure(frame, varied, path) -> None:
    """frame: runs.parquet's rows.

    Varied: the campaign's [vary] keys (none: one panel of the figures' spread over seeds or
    materials).
    """
    columns = [c for c in frame.columns if c.startswith(("max_rel_error_", "hysteresis_"))
               or c.endswith("_mean_rel_error")]  # (an array's: each channel's, named first)
    keys = list(varied) or [None]
    fig, axes = subplots(1, len(keys), figsize=(5.0 * len(keys), 3.8), squeeze=False)
    for ax, key in zip(axes[0], keys):
        for column in columns:
            if key is None:
                values = frame[column].dropna() * 100
                ax.plot(range(len(values)), values.sort_values().to_numpy(), "o-", ms=3,
                        label=column)
                ax.set_xlabel("run (sorted)")
                continue
            stats = (frame.groupby(key)[column].agg(["mean", "min", "max"]) * 100).sort_index()
            x = list(stats.index)
            ax.plot(x, stats["mean"], "o-", label=column)
            ax.fill_between(x, stats["min"], stats["max"], alpha=0.15)
            ax.set_xlabel(key)
        ax.set_ylabel("% of the target (measured force)")
        ax.legend(fontsize=7, frameon=False)
    fig.suptitle(f"sweep: {len(frame)} runs", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
