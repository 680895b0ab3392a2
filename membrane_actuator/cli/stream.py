"""``stream``: force-control setpoints to a regulator, at a fixed rate."""
import argparse
import math
import os
import sys

from .errors import EXIT_DEVICE, EXIT_SIGINT, EXIT_SIGTERM, DeviceFault, UsageError
from .data_files import data_file
from .link_options import (add_link_options, check_module, device_profile_from_args,
                           implied_protocol, line_rate_hz)
from .options import check_outputs, ends_with, integer, number
from .rig_options import RigPlan, add_rig_arguments, check_rig_options
from .stream_status import draw_plot, link_line, status_line
from .view_options import LiveViewing, add_view_arguments

NAME = "stream"
HELP = "stream force-control setpoints to a regulator"
DESCRIPTION = ("Stream p0 = f(h0(t), F) to a regulator at a fixed rate, following a plate "
               "trajectory (a CSV of heights, or one trial of a replay scene's), read the "
               "pressure back and log every tick. On a rig (--sensors) the height and the "
               "force are read from the module's inputs each tick, open or closed loop, and a "
               "scene's targets and trials are scored. Every way out leaves the regulator "
               "vented.")
EXAMPLES = """
stream --port /dev/pts/3 --force-n 1 --heights examples/exp2_heights.csv --log run.parquet
stream --protocol modbus --port /dev/pts/4 --force-n 1 --heights examples/exp2_heights.csv
stream --port socket://127.0.0.1:5020 --scene scenes/exp2_ideal.toml --rate-hz 50
stream --port /dev/pts/3 --force-n 1 --heights exp2_heights --plot run.png
stream --protocol modbus --port socket://127.0.0.1:5020 --sensors --scene exp2_closed_loop --mode closed-loop --log rig.parquet
stream --port /dev/pts/4 --array gripper3_rig --schedule gripper3_grasp --sensors --mode closed-loop --log grasp.parquet
stream --protocol modbus --port /dev/pts/4 --sensors --scene exp2_closed_loop_short --view
"""
RATE_HZ = (0.01, 1000.0)
DEFAULT_RATE_HZ = 100.0  # Hz, where the line allows it
TIMEOUT_MS = (0.1, 60e3)  # a reply later than a minute is no reply
RATE_LIMIT_KPA_S = (1e-6, 1e9)
RETRIES = (0, 100)
STREAM_MAX_S = 24 * 3600.0  # a documented limit on a stream's length; --allow-long lifts it
LOG_BYTES_PER_TICK = 64


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--port", required=True,
                   help="serial device or pty path (Modbus RTU), socket://HOST:PORT (RTU over "
                        "TCP) or, for modbus, tcp://HOST:PORT (Modbus TCP)")
    add_link_options(p)
    p.add_argument("--force-n", type=float, help="force to hold")
    p.add_argument("--heights", metavar="FILE", type=data_file("examples"),
                   help="CSV with t_s, height_mm")
    p.add_argument("--scene", metavar="FILE", type=data_file("scenes"), help="or a replay scene: one trial of its "
                                                   "trajectory (and its first target force)")
    p.add_argument("--log", metavar="FILE.parquet", help="tick log (Parquet)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the log at the end: height, "
                                                      "setpoint and read-back against time")
    p.add_argument("--rate-hz", type=float, help="control rate, at most 1000; where a module's "
                                                 "RS-485 line carries less, the most it carries; "
                                                 "on a rig with a scene, the scene's "
                                                 "(default: 100)")
    p.add_argument("--table", default=None, type=data_file("tables"),
                   help="(h0, F) table (default: the default table, table-info default)")
    p.add_argument("--ceiling-kpa", type=float, default=20.0, help="safety ceiling")
    p.add_argument("--rate-limit-kpa-s", type=float, default=None,
                   help="setpoint rate limit (default: none)")
    p.add_argument("--timeout-ms", type=float, default=50.0, help="reply timeout")
    p.add_argument("--retries", type=int, default=2, help="retries per request")
    p.add_argument("--clamp", action="store_true",
                   help="clamp heights outside the table (logged) instead of refusing")
    p.add_argument("--allow-long", action="store_true",
                   help="allow a trajectory longer than 24 h (memory is still checked)")
    add_rig_arguments(p)
    from .stream_array import add_array_arguments
    add_array_arguments(p)
    add_view_arguments(p)


def _scene_and_force(args):
    """(scene or None, force N): the force from --force-n or the scene's first target."""
    force = number(args, "force_n")
    # (on a rig, check_rig_options has checked what it needs instead)
    if not args.sensors and (args.heights is None) == (args.scene is None):
        raise UsageError("give exactly one of --heights FILE and --scene FILE")
    scene = None
    if args.scene is not None:
        from controller.errors import SceneError
        from controller.replay import load_scene
        try:
            scene = load_scene(args.scene)
        except SceneError as exc:
            raise UsageError(str(exc)) from None
        if args.sensors and force is not None:
            raise UsageError("--force-n: the scene gives the targets (drop one of them)")
        if force is None and not args.sensors:
            force = scene.targets[0]
    if force is None and scene is None:
        raise UsageError("--force-n is required (or a --scene with targets)")
    return scene, force


def _heights(args, scene):
    """Return the plate's trajectory: --heights, or one trial of the scene's."""
    from controller import HeightSource
    try:
        if scene is None:
            return HeightSource.from_csv(args.heights)
        from controller.replay import trajectory
        return HeightSource(*trajectory(scene))
    except ValueError as exc:
        raise UsageError(f"--{'scene' if scene is not None else 'heights'}: {exc}") from None


def _check_length(args, seconds, rate):
    from membrane.limits import check_memory, duration
    if seconds > STREAM_MAX_S and not args.allow_long:
        raise UsageError(f"the trajectory lasts {duration(seconds)}: longer than the "
                         f"{duration(STREAM_MAX_S)} a stream may run without --allow-long")
    ticks = seconds * rate
    try:
        check_memory(f"a log of {ticks:.3g} ticks", ticks * LOG_BYTES_PER_TICK)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _table(args, scene, default):
    """Return the controller's table.

    --table; else the scene's membrane.table (a file or a shipped name, refused where it does
    not exist, as replay refuses it); else the shipped default.
    """
    import os
    if args.table is not None:
        return args.table
    named = scene.membrane.table if scene is not None else None
    if not named:
        return default()
    from membrane_actuator.data_paths import find
    path = find(named, "tables")
    if not os.path.isfile(path):
        raise UsageError(f"--scene: membrane.table {named!r}: no such file")
    return path


def _controller(args, table, heights, force):
    """Return the table's ForceController, checked to cover the trajectory and the force."""
    from controller import ForceController, OutOfTableError
    from controller.errors import TableMismatch
    from membrane import load_table
    try:
        controller = ForceController(load_table(table), clamp=args.clamp)
    except TableMismatch as exc:
        raise UsageError(f"--table: {exc}") from None
    lo, hi = controller.h_range
    if not args.clamp and (heights.h.min() < lo or heights.h.max() > hi):
        raise UsageError(f"--heights {args.heights or args.scene!r}: heights "
                         f"{heights.h.min() * 1e3:g} to {heights.h.max() * 1e3:g} mm leave the "
                         f"table's {lo * 1e3:g} to {hi * 1e3:g} mm (use --clamp to clamp, "
                         "logged)")
    try:
        controller.pressure(lo, force)
    except OutOfTableError as exc:
        raise UsageError(f"--force-n {force!r}: {exc}") from None
    return controller


def _rate(args, scene, device):
    """--rate-hz, or on a rig with a scene the scene's rate (its timeline's).

    Without either: 100 Hz, or the most a module's RS-485 line carries where that is
    less (said on stderr).
    """
    if args.sensors and scene is not None:
        if args.rate_hz is not None and args.rate_hz != scene.run.rate_hz:
            raise UsageError(f"--rate-hz {args.rate_hz:g}: the scene runs at "
                             f"{scene.run.rate_hz:g} Hz (its run.rate_hz); drop it")
        args.rate_hz = float(scene.run.rate_hz)
    elif args.rate_hz is None:
        args.rate_hz = DEFAULT_RATE_HZ
        line = None if device is None else line_rate_hz(device, args.sensors, args.port)
        if line is not None and line < DEFAULT_RATE_HZ:
            args.rate_hz = float(math.floor(line))
            args.rate_note = (f"{args.prog_name}: --rate-hz {args.rate_hz:g}: the most the "
                              f"module's line carries ({device}); give --rate-hz to choose")
    return number(args, "rate_hz", positive=True, bounds=RATE_HZ)


def run(args: argparse.Namespace):
    """Run the command with the parsed ``args``; give its exit status."""
    from controller import K8P
    from membrane_actuator.data_paths import default_table_path
    if args.array is not None or args.schedule is not None:
        from .stream_array import check_array_options, run_array
        check_array_options(args)
        return run_array(args)
    implied_protocol(args, needs_sensors=args.sensors)
    check_rig_options(args)
    scene, force = _scene_and_force(args)
    device, unit_id = device_profile_from_args(args)
    rate = _rate(args, scene, device)
    ceiling = number(args, "ceiling_kpa", positive=True, bounds=(1e-6, K8P.full_scale_pa * 1e-3))
    rate_limit = number(args, "rate_limit_kpa_s", positive=True, bounds=RATE_LIMIT_KPA_S)
    timeout = number(args, "timeout_ms", positive=True, bounds=TIMEOUT_MS)
    integer(args, "retries", *RETRIES)
    table = _table(args, scene, default_table_path)
    for flag, path, ext in (("--log", args.log, ".parquet"), ("--plot", args.plot, ".png")):
        if path:
            ends_with(flag, path, ext)
            check_outputs([(flag, path, False)], inputs=(table, args.heights, args.scene))
    if args.sensors:
        plan = RigPlan(args, scene, force, table)
        if scene is None:
            _check_length(args, number(args, "duration_s", positive=True), rate)
        body = plan.body
    else:
        heights = _heights(args, scene)
        _check_length(args, heights.duration, rate)
        controller = _controller(args, table, heights, force)

        def body(driver, chain, status, view=None):
            from controller import run_stream
            return run_stream(driver, controller, chain, heights, force, rate_hz=rate,
                              log_path=args.log, status=status, view=view)
    if device is not None:
        check_module(device, ceiling * 1e3, rate, args.sensors, args.port)
    if getattr(args, "rate_note", None):  # said once every check has passed
        print(args.rate_note, file=sys.stderr)
    what = f"scene {scene.run.name}" if scene is not None else \
        f"{force:g} N along {os.path.basename(args.heights)}" if args.heights else \
        f"{force:g} N"
    with LiveViewing(args, f"stream on {args.port}: {what}") as viewing:
        viewing.status = _run_stream(args, body, plan if args.sensors else None, force, dict(
            rate=rate, ceiling_pa=ceiling * 1e3, rate_limit=rate_limit,
            timeout_s=timeout * 1e-3, device=device, unit_id=unit_id, force=force,
            profile=plan.base_profile if args.sensors else K8P, view=viewing.view))
    return viewing.status


def _run_stream(args, body, plan, force, how) -> int:
    """Stream, then say what it did; the exit status."""
    rate = how["rate"]
    report, identity = _stream(args, body, how)
    if report is None:
        return identity  # stopped by a signal: its exit status
    limited = ", ".join(f"{k} {v}" for k, v in report.limited.items() if v) or "none"
    print(f"streamed {report.ticks} ticks at {rate:g} Hz to {identity.split(',')[0]} on "
          f"{args.port}: {report.late} late ({report.late_fraction * 100:.2f} %"
          + (f", {report.skipped} skipped after a hiccup" if report.skipped else "") + "), worst "
          f"{report.max_lateness_s * 1e3:.2f} ms over; limited: {limited}"
          + link_line(report.link) + (f"; log {args.log}" if args.log else ""))
    if plan is not None:
        plan.finish(report)
    draw_plot(args, report.log, force)
    return 0


def _stream(args, body, how):
    """(report, regulator identity), or (None, exit status) if a signal stopped it."""
    from controller import SetpointChain, StreamAborted, open_regulator
    from controller.errors import ProtocolError, StreamStopped
    opened = False  # a log is written only by a run whose port opened
    try:
        with open_regulator(args.port, args.protocol, profile=how["profile"],
                            timeout_s=how["timeout_s"], retries=args.retries,
                            unit_id=how["unit_id"], device_profile=how["device"]) as driver:
            opened = True
            # the chain for the device as the link reaches it (through a module:
            # its counts and scaling)
            chain = SetpointChain.for_profile(driver.profile, ceiling_pa=how["ceiling_pa"],
                                              rate_kpa_s=how["rate_limit"])
            identity = driver.identify()
            status = status_line()
            try:
                report = body(driver, chain, status, how["view"])
            finally:
                if status is not None:
                    sys.stderr.write("\n")
            report.link = getattr(driver, "link_counts", None)
    except (StreamAborted, ProtocolError) as exc:
        # it stopped before its first tick, the port open: an empty log says so
        # (a port that never opened leaves an earlier log as it was)
        if args.log and opened and not isinstance(exc, StreamAborted):
            if args.sensors:
                from controller.link.rig_stream import write_empty_sensed_log as write_empty_log
            else:
                from controller.link.stream import write_empty_log
            write_empty_log(args.log)
        draw_plot(args, getattr(exc, "log", None), how["force"])
        raise DeviceFault(str(exc)) from None
    except StreamStopped as exc:
        print(f"{args.prog_name}: {exc}" + (f"; log {args.log}" if args.log else ""),
              file=sys.stderr)
        draw_plot(args, exc.log, how["force"])
        if not exc.vented:  # a signal's status would hide a regulator left pressurised
            return None, EXIT_DEVICE
        return None, EXIT_SIGTERM if exc.terminated else EXIT_SIGINT
    return report, identity
