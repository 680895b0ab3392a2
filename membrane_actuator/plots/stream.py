"""A stream's log drawn at its end (stream --plot).

The plate's height, and the setpoint sent with the pressure the regulator read back, against time.
"""
from .figure import legend, save_figure, subplots


def stream_figure(log, path, force_n: float) -> None:
    """log: the stream's tick log (LOG_COLUMNS); written to path (PNG)."""
    fig, (top, bottom) = subplots(2, 1, figsize=(7.0, 4.2), sharex=True)
    top.plot(log.t_s, log.height_m * 1e3, color="k", lw=1)
    top.set_ylabel("h0 (mm), mid-surface")
    top.set_title(f"stream: {force_n:g} N held, {len(log)} ticks, {int(log.late.sum())} late",
                  fontsize=9)
    bottom.plot(log.t_s, log.pressure_setpoint_pa * 1e-3, lw=1, label="setpoint sent")
    bottom.plot(log.t_s, log.pressure_readback_pa * 1e-3, lw=1, ls="--", label="read back")
    late = log[log.late]
    if len(late):
        bottom.plot(late.t_s, late.pressure_setpoint_pa * 1e-3, "x", color="tab:red", ms=4,
                    label="late tick")
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("pressure (kPa)")
    legend(bottom, fontsize=8, frameon=False)
    fig.tight_layout()
    save_figure(fig, path)
