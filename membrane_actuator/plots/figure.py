"""Figures to PNG, for every report and command that draws one.

Matplotlib without a screen (Agg), imported only when a figure is made.
"""
from membrane.io import atomic_write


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
    pyplot().close(fig)
    return buf.getvalue()


def save_figure(fig, path, dpi: int = 110) -> None:
    """Save a matplotlib figure to PNG, atomically, then close it."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"), suffix=".png")
    pyplot().close(fig)
