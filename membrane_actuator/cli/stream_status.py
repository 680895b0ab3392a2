"""The live status line of a stream, for a person watching it on a terminal."""
import math
import sys


def status_text(s) -> str:
    """Give one status line of a :class:`~controller.link.stream.TickStatus`.

    The time and what is left, the trial and stage (on a rig), the target and the measured
    force, the pressure set and read back, the height, the late ticks.
    """
    parts = [f"t {s.t:6.1f}/{s.duration:.0f} s ({max(s.duration - s.t, 0.0):5.1f} s left)"]
    if s.trial is not None:
        parts.append(f"trial {s.trial}" + (f" {s.stage}" if s.stage else "")
                     + (" (settling)" if s.trial == 0 else ""))
    if math.isfinite(s.force):
        parts.append(f"force {s.force:6.3f} N of {s.target:.3g}")
    elif math.isfinite(s.target):
        parts.append(f"target {s.target:.3g} N")
    parts += [f"p set {s.setpoint * 1e-3:6.3f} read {s.readback * 1e-3:6.3f} kPa",
              f"h {s.height * 1e3:5.2f} mm", f"late {s.late}"]
    return "  ".join(parts)


def status_line():
    """Return a live line on stderr for a person watching (a terminal only)."""
    if not sys.stderr.isatty():
        return None

    def status(tick) -> None:
        sys.stderr.write("\r  " + status_text(tick) + "   ")
        sys.stderr.flush()
    return status
