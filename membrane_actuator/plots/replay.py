"""The figures of a replay's output folder.

Force over time (the paper's Fig. 5a), force and pressure against the plate's displacement (Fig.
5b).
"""
import os

from .figure import pyplot, save_figure

FIGURES = ("force_time.png", "force_displacement.png", "pressure_displacement.png")


def replay_figures(frame, out_dir) -> None:
    """Draw the replay's time series into ``out_dir``.

    Draw the replay's time series (controller.replay.run_replay's frame) into out_dir as
    FIGURES.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4))
    for F, g in frame.groupby("force_target_n", observed=True):
        ax.plot(g.t_s, g.force_measured_n, lw=0.6, label=f"measured, target {F:g} N")
        ax.plot(g.t_s, g.force_target_n, "k--", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="force (N)", title="Force over time (cf. Fig. 5a)")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out_dir, FIGURES[0]))
    for name, col, ylabel, title in (
            (FIGURES[1], "force_measured_n", "force (N)",
             "Force against displacement (cf. Fig. 5b)"),
            (FIGURES[2], "pressure_pa", "pressure (kPa)", "Pressure against displacement")):
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for (F, stage), g in frame.groupby(["force_target_n", "stage"], observed=True):
            y = g[col] / (1e3 if col == "pressure_pa" else 1.0)
            ax.plot(g.height_m * 1e3, y, ".", ms=1.5, label=f"{F:g} N, {stage}")
        ax.set(xlabel="h0, the mid-surface under the plate (mm)", ylabel=ylabel, title=title)
        ax.legend(fontsize=8, markerscale=6)
        save_figure(fig, os.path.join(out_dir, name))
