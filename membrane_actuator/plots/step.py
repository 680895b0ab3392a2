"""A step's three traces (step --plot).

The pressure, the force or height, and the air's flow, against time.
"""
from .figure import save_figure, subplots


def step_figure(result, path) -> None:
    """Draw the step ``result``'s traces to ``path`` (PNG)."""
    fig, axes = subplots(3, 1, figsize=(6.5, 6.0), sharex=True)
    t = result.t * 1e3
    axes[0].plot(t, result.pressure * 1e-3, color="k", lw=1)
    axes[0].set_ylabel("pressure (kPa)")
    scale, unit = (1.0, "N") if result.output_name == "force" else (1e3, "mm")
    axes[1].plot(t, result.output * scale, lw=1)
    axes[1].set_ylabel(f"{result.output_name} ({unit})")
    axes[2].plot(t, result.flow * 1e3, lw=1)
    axes[2].set_ylabel("flow in (g/s)")
    axes[2].set_xlabel("time (ms)")
    axes[0].set_title(f"step {result.p_from * 1e-3:g} -> {result.p_to * 1e-3:g} kPa; time "
                      f"constant {result.time_constant_s * 1e3:.3g} ms", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
