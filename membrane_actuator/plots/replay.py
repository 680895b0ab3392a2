"""The figures of a replay's output folder.

Force over time (the paper's Fig. 5a), force and pressure against the plate's displacement (Fig.
5b).
"""
import os

from .figure import legend, png_bytes, save_figure, subplots

FIGURES = ("force_time.png", "force_displacement.png", "pressure_displacement.png")
CAPTIONS = {"force_time.png": "force over time",  # a page's words for each (replay --html)
            "force_displacement.png": "force against displacement",
            "pressure_displacement.png": "pressure against displacement"}


def replay_figures(frame, out_dir) -> None:
    """Draw the replay's time series into ``out_dir``.

    Draw the replay's time series (controller.replay.run_replay's frame) into out_dir as
    FIGURES.
    """
    fig, ax = subplots(figsize=(9, 4))
    for F, g in frame.groupby("force_target_n", observed=True):
        ax.plot(g.t_s, g.force_measured_n, lw=0.6, label=f"measured, target {F:g} N")
        ax.plot(g.t_s, g.force_target_n, "k--", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="force (N)", title="Force over time (cf. Fig. 5a)")
    legend(ax, fontsize=8)
    save_figure(fig, os.path.join(out_dir, FIGURES[0]))
    for name, col, ylabel, title in (
            (FIGURES[1], "force_measured_n", "force (N)",
             "Force against displacement (cf. Fig. 5b)"),
            (FIGURES[2], "pressure_pa", "pressure (kPa)", "Pressure against displacement")):
        fig, ax = subplots(figsize=(6, 4.5))
        for (F, stage), g in frame.groupby(["force_target_n", "stage"], observed=True):
            y = g[col] / (1e3 if col == "pressure_pa" else 1.0)
            ax.plot(g.height_m * 1e3, y, ".", ms=1.5, label=f"{F:g} N, {stage}")
        ax.set(xlabel="h0, the mid-surface under the plate (mm)", ylabel=ylabel, title=title)
        legend(ax, fontsize=8, markerscale=6)
        save_figure(fig, os.path.join(out_dir, name))


def array_figure(frame, names) -> bytes:
    """Give an array run's figure as PNG bytes (a page embeds it).

    Each channel's force and target, and its pressures set and read back, over time.
    """
    fig, axes = subplots(len(names), 2, figsize=(11, 2.4 * len(names)), squeeze=False,
                             sharex=True)
    t = frame["t_s"].to_numpy()
    for row, name in zip(axes, names):
        a, b = row
        a.plot(t, frame[f"{name}_force_n"], lw=1, label="force")
        a.plot(t, frame[f"{name}_force_target_n"], lw=1, ls="--", label="target")
        a.set_ylabel(f"{name}\nforce (N)")
        b.plot(t, frame[f"{name}_pressure_setpoint_pa"] / 1e3, lw=1, label="set")
        b.plot(t, frame[f"{name}_pressure_readback_pa"] / 1e3, lw=1, label="read back")
        b.set_ylabel("pressure (kPa)")
    axes[0][0].legend(loc="upper right", fontsize=8)
    axes[0][1].legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    return png_bytes(fig)
