"""Figures to PNG, for every report and command that draws one.

Matplotlib without a screen (Agg), imported only when a figure is made. The commands' own
figures (replay, stream, sweep, step) are Figures of their own (:func:`subplots`), saved by
their Agg canvas without pyplot, matplotlib's pattern for figures off screen: importing pyplot
and its backend machinery cost a warm replay about 0.15 s of CPU.
"""
import sys

from membrane.io import atomic_write

# pyplot.subplots' keywords that go to the grid of axes, not to the figure
GRID_KEYWORDS = ("sharex", "sharey", "squeeze", "width_ratios", "height_ratios", "subplot_kw",
                 "gridspec_kw")


# Up to this many plotted points in an axes its legend takes matplotlib's "best" place, past it
# the upper right. The best place's search costs time in the points (measured: 0.15 s more
# than a fixed place at 1.2 million, 2026-12-25), and matplotlib warns the user past 1 s of it
# (seen on a loaded machine: a replay stopped after a million ticks). Assumed: a million
# points is where a figure is no longer read point by point and the place matters less.
BEST_LEGEND_POINTS = 1_000_000


def legend(ax, **kwargs):
    """``ax.legend(**kwargs)``, at the best place where the axes' points allow (above)."""
    if "loc" not in kwargs:
        points = sum(len(line.get_xdata()) for line in ax.get_lines())
        kwargs["loc"] = "best" if points <= BEST_LEGEND_POINTS else "upper right"
    return ax.legend(**kwargs)


def subplots(nrows: int = 1, ncols: int = 1, **kwargs):
    """(figure, axes) as matplotlib.pyplot.subplots gives them, on a Figure pyplot never sees."""
    from matplotlib.figure import Figure
    grid = {k: kwargs.pop(k) for k in GRID_KEYWORDS if k in kwargs}
    fig = Figure(**kwargs)
    return fig, fig.subplots(nrows, ncols, **grid)


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def png_bytes(fig, dpi: int = 110) -> bytes:
    """Give a matplotlib figure's PNG bytes (a page embeds them), then close it."""
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _close(fig)
    return buf.getvalue()


def save_figure(fig, path, dpi: int = 110) -> None:
    """Save a matplotlib figure to PNG, atomically, then close it."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"), suffix=".png")
    _close(fig)


def _close(fig) -> None:
    """Let pyplot forget a figure it made (one of :func:`subplots` it never held)."""
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close(fig)
