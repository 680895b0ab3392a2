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
