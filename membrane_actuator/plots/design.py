"""The design space of cli.py design --plot.

Radius against thickness, coloured by the pressure a design needs, the infeasible ones marked by
why.
"""
from .figure import save_figure

MARKERS = {"pressure budget": ("x", "tab:red"), "stretch limit": ("^", "tab:purple"),
           "p_min above budget": ("s", "tab:gray"), "no equilibrium": (".", "k"),
           "rise time": ("v", "tab:orange")}


def design_plot(result, path) -> None:
    """Draw the design space of ``result`` to ``path`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = result.table
    fig, ax = plt.subplots(figsize=(10, 5.5))
    ok = t[t.reason == "feasible"]
    sc = ax.scatter(ok.radius_mm, ok.thickness_mm, c=ok.pressure_kpa, cmap="viridis", s=22,
                    label="feasible")
    fig.colorbar(sc, ax=ax, label="pressure to reach the stroke (kPa)")
    for reason, (marker, color) in MARKERS.items():
        bad = t[t.reason == reason]
        if len(bad):
            ax.scatter(bad.radius_mm, bad.thickness_mm, marker=marker, color=color, s=16,
                       alpha=0.6, label=reason)
    if result.best is not None:
        b = result.best
        ax.scatter([b["radius_mm"]], [b["thickness_mm"]], marker="*", s=260, color="gold",
                   edgecolor="k", zorder=5, label="best")
    i = result.inputs
    ax.set(xscale="log", yscale="log", xlabel="radius r0 (mm)", ylabel="thickness h (mm)",
           title=f"{i['force_n']:.3g} N by {i['stroke_mm']:g} mm within {i['p_max_kpa']:g} kPa, "
                 f"stretch <= {i['max_stretch']:g}")
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.25, 0.5))
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
