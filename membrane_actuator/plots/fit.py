"""The figure of ``cli.py fit --plot``: each data set beside its fit."""
import numpy as np

from .figure import save_figure

TITLES = {"uniaxial": "uniaxial tension", "equibiaxial": "equibiaxial tension",
          "planar": "planar tension (pure shear)", "inflation": "inflation"}


def plot_fit(result, path) -> None:
    """Draw each data set of ``result`` beside its fit to ``path`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kinds = list(result.curves)
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.6 * len(kinds), 3.8), squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        for i, d in enumerate(result.curves[kind]):
            label = "data" if i == 0 else None
            if kind == "inflation":
                for force in np.unique(d["force_n"]):
                    m = d["force_n"] == force
                    o = np.argsort(d["height_m"][m])
                    h = d["height_m"][m][o] * 1e3
                    ax.plot(d["pressure_pa"][m][o] * 1e-3, h, "o", ms=3, mfc="none",
                            label=f"data, {force:.3g} N")
                    ax.plot(d["fit"][m][o] * 1e-3, h, "-", lw=1.2)
                ax.set_xlabel("pressure p0 (kPa)")
                ax.set_ylabel("height h0 (mm)")
            else:
                o = np.argsort(d["stretch"])
                ax.plot(d["stretch"][o], d["stress_pa"][o] * 1e-3, "o", ms=3, mfc="none",
                        label=label)
                ax.plot(d["stretch"][o], d["fit"][o] * 1e-3, "-", lw=1.2,
                        label="fit" if i == 0 else None)
                ax.set_xlabel("stretch")
                ax.set_ylabel("nominal stress (kPa)")
        ax.set_title(TITLES[kind])
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{result.material.describe()}: r2 = {result.r2:.5f}, "
                 f"rms {result.rms_pa:.3g} Pa", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
