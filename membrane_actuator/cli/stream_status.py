"""What a stream says: its live status line on a terminal, its link's discards, its plot."""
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


def draw_plot(args, frame, force) -> None:
    """Draw --plot from the ticks logged, however the stream ended (none: nothing to draw)."""
    if not args.plot or frame is None or len(frame) == 0:
        return
    from membrane_actuator.plots.stream import stream_figure
    stream_figure(frame, args.plot, force if force is not None else
                  float(frame.force_target_n.iloc[0]))
    print(f"plot         {args.plot}", file=sys.stdout)


def link_line(counts) -> str:
    """Return what the link discarded, if anything: late replies, stray frames."""
    if not counts or not (counts["late"] or counts["discarded"] or counts["garbage_bytes"]):
        return ""
    return (f"; link: {counts['late']} late replies, {counts['discarded']} stray frames and "
            f"{counts['garbage_bytes']} bytes of noise discarded, never used")
