"""``stream --array ARRAY.toml --schedule FILE.csv``: several membranes on one module (issue 41).

Every option is checked before a port is opened; the stream then runs as
controller.array.stream does it (one write and one read a tick for all
channels; any channel's fault vents every channel, each read back, and names
the channel).
"""
import argparse
import math
import os
import sys

from .errors import DeviceFault, EXIT_DEVICE, EXIT_SIGINT, EXIT_SIGTERM, UsageError
from .options import check_outputs, ends_with, integer, number

# a single regulator's options that an array's profile and schedule replace
SINGLE_ONLY = ("heights", "scene", "force_n", "table", "device_profile", "duration_s",
               "summary", "plot")
DEFAULT_RATE_HZ = 100.0
# Assumed: without --rate-hz an array's stream leaves its line a third of each tick spare
# (a pseudo-terminal's relay and the module's turnaround took 1.25 to 1.35 times the line's
# floor, benchmarks/link.py and the gripper's own runs, docs/arrays.md); --rate-hz may go up
# to the floor itself
LINE_SHARE = 2.0 / 3.0


def add_array_arguments(p: argparse.ArgumentParser) -> None:
    """Add an array stream's options to ``p`` (stream's own parser)."""
    from .data_files import data_file
    g = p.add_argument_group("an array of membranes on one module (docs/arrays.md)")
    g.add_argument("--array", metavar="ARRAY.toml", type=data_file("devices"),
                   help="an array profile: the module once, a [[channel]] per membrane "
                        "(the shipped devices/gripper3_rig.toml has three)")
    g.add_argument("--schedule", metavar="FILE", type=data_file("examples"),
                   help="with --array: a CSV of t_s and <channel>_force_n for every channel "
                        "(and <channel>_height_mm for a channel without a height sensor), or a "
                        "TOML of a scene a channel ([scenes]; examples/gripper3_scenes.toml)")


def check_array_options(args: argparse.Namespace) -> None:
    """Refuse what an array stream cannot take (UsageError naming the option)."""
    if args.schedule is not None and args.array is None:
        raise UsageError("--schedule is for an array (--array ARRAY.toml); a single "
                         "regulator follows --heights or --scene")
    if args.array is None:
        return
    if args.schedule is None:
        raise UsageError("--array needs --schedule FILE.csv (each channel's targets)")
    for name in SINGLE_ONLY:
        if getattr(args, name, None) is not None:
            flag = "--" + name.replace("_", "-")
            raise UsageError(f"{flag}: an array's profile and schedule give it (drop {flag} "
                             "with --array)")
    if not args.sensors:
        for name in ("force_limit_n", "kp_pa_per_n", "ki_pa_per_n_s"):
            if getattr(args, name) is not None:
                raise UsageError(f"--{name.replace('_', '-')} is for a stream that reads the "
                                 "channels' sensors (--sensors)")
    if args.protocol not in (None, "modbus"):
        raise UsageError(f"--protocol {args.protocol}: an array is on a Modbus module")
    args.protocol = "modbus"
    if args.log:
        ends_with("--log", args.log, ".parquet")


def _plan(args):
    """(array, schedule, controllers, paths, gains, limits), each checked."""
    from controller.array.profile import load_array
    from controller.array.schedule import load_schedule
    from controller.errors import InvalidSetting
    from membrane_actuator.array_tables import channel_controllers, check_schedule
    try:
        array = load_array(args.array)
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    needs = None if args.sensors else list(array.names)  # without sensors: every height
    try:
        schedule = load_schedule(args.schedule, array, needs_height=needs)
    except InvalidSetting as exc:
        raise UsageError(f"--schedule: {exc}") from None
    try:
        controllers, paths = channel_controllers(array, clamp=args.clamp,
                                                 log=lambda m: print(m, file=sys.stderr))
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    try:
        check_schedule(array, schedule, controllers, clamp=bool(args.clamp))
    except InvalidSetting as exc:
        raise UsageError(f"--schedule: {exc}") from None
    if args.sensors:
        unsensed = [c.name for c in array.channels if not (c.senses_force or c.senses_height)]
        if unsensed:
            raise UsageError(f"--sensors: channel {unsensed[0]!r} has no [inputs.force] or "
                             "[inputs.height] in the array profile")
    return array, schedule, controllers, paths


def _mode(args, array):
    from .rig_options import resolve_mode
    kp = number(args, "kp_pa_per_n", bounds=(0.0, 1e9))
    ki = number(args, "ki_pa_per_n_s", bounds=(0.0, 1e9))
    mode, _ = resolve_mode(args, None, kp, ki)
    if mode == "closed-loop":
        if not args.sensors:
            raise UsageError("--mode closed-loop needs the load cells (--sensors)")
        missing = [c.name for c in array.channels if not c.senses_force]
        if missing:
            raise UsageError(f"--mode closed-loop: channel {missing[0]!r} has no "
                             "[inputs.force] (every channel's loop closes on its load cell)")
    return mode, None if kp is None and ki is None else [(kp, ki)] * len(array.channels)


def _rate(args, array):
    if args.rate_hz is not None:
        rate = number(args, "rate_hz", positive=True, bounds=(0.01, 1000.0))
    else:
        rate = DEFAULT_RATE_HZ
    if args.port.startswith("tcp://"):
        return rate
    exchange = array.exchange_time_s(args.sensors)
    line = 1.0 / exchange
    if args.rate_hz is None and line * LINE_SHARE < rate:
        rate = float(math.floor(line * LINE_SHARE))
        print(f"{args.prog_name}: --rate-hz {rate:g}: two thirds of the {math.floor(line)} Hz "
              f"the module's line carries for {len(array.channels)} channels ({array.path}); "
              "give --rate-hz to choose", file=sys.stderr)
    elif exchange > 1.0 / rate:
        raise UsageError(f"--rate-hz {rate:g}: a tick's exchange for {len(array.channels)} "
                         f"channels takes {exchange * 1e3:.3g} ms at {array.module.baud} baud "
                         f"({array.path}): at most {math.floor(line)} Hz on this line")
    return rate


def run_array(args: argparse.Namespace) -> int:
    """Stream an array's schedule; the exit status."""
    from controller.array.controller import ArrayController
    from controller.errors import InvalidSetting
    array, schedule, controllers, paths = _plan(args)
    mode, gains = _mode(args, array)
    rate = _rate(args, array)
    ceiling = number(args, "ceiling_kpa", positive=True, bounds=(1e-6, 1e3))
    try:
        array.check_reach(ceiling * 1e3)
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc} (--ceiling-kpa {ceiling:g})") from None
    rate_limit = number(args, "rate_limit_kpa_s", positive=True, bounds=(1e-6, 1e9))
    timeout = number(args, "timeout_ms", positive=True, bounds=(0.1, 60e3))
    integer(args, "retries", 0, 100)
    limit = number(args, "force_limit_n", positive=True, bounds=(0.0, 1e6))
    if args.log:
        check_outputs([("--log", args.log, False)], inputs=(args.array, args.schedule, *paths))
    if schedule.duration > 24 * 3600.0 and not args.allow_long:
        raise UsageError("--schedule: longer than the 24 h a stream may run without "
                         "--allow-long")
    ac = ArrayController(controllers, array.names, clamp=args.clamp)
    ac.prepare()  # compiled before the port opens, not inside the first tick
    print(f"array {array.path}: {len(array.channels)} channels ({', '.join(array.names)}), "
          f"mode {mode}, {schedule.duration:g} s at {rate:g} Hz", flush=True)
    from .view_options import LiveViewing
    title = (f"stream on {args.port}: {len(array.channels)} channels ({', '.join(array.names)})"
             f", {os.path.basename(args.schedule)}")
    with LiveViewing(args, title) as viewing:
        viewing.status = _streamed(args, array, ac, schedule, rate, mode, gains, ceiling,
                                   rate_limit, timeout, limit, viewing.view)
    return viewing.status


def _streamed(args, array, ac, schedule, rate, mode, gains, ceiling, rate_limit, timeout, limit,
              view) -> int:
    """Stream the array, then say what it did; the exit status."""
    report = _stream(args, array, ac, schedule, rate, mode, gains, ceiling * 1e3, rate_limit,
                     timeout * 1e-3, limit, view)
    if isinstance(report, int):
        return report
    print(f"streamed {report.ticks} ticks at {rate:g} Hz to {len(array.channels)} channels on "
          f"{args.port}: {report.late} of {report.ticks + report.skipped} late "
          f"({report.late / max(report.ticks + report.skipped, 1) * 100:.2f} %"
          + (f", {report.skipped} skipped after a hiccup" if report.skipped else "") + "), worst "
          f"{report.max_lateness_s * 1e3:.2f} ms over" + (f"; log {args.log}" if args.log else ""))
    for name, s in report.summary.items():
        errors = ("no force read (--sensors reads the load cells)" if not args.sensors else
                  "no load cell") if s["max_rel_error"] is None else \
            (f"held {s['held_ticks']} ticks: max error {s['max_abs_error_n']:.3g} N "
             f"({100 * s['max_rel_error']:.2f} %), mean {s['mean_abs_error_n']:.3g} N")
        print(f"  {name:<10} {errors}")
    return 0


def _stream(args, array, ac, schedule, rate, mode, gains, ceiling_pa, rate_limit, timeout_s,
            limit, view=None):
    from controller import SetpointChain, StreamAborted
    from controller.array.driver import ArrayDriver
    from controller.array.stream import run_array_stream
    from controller.errors import ProtocolError, StreamStopped
    from .stream_status import status_line
    try:
        with ArrayDriver(args.port, array, timeout_s=timeout_s, retries=args.retries,
                         unit_id=args.unit_id) as driver:
            chains = [SetpointChain.for_profile(p, ceiling_pa=ceiling_pa, rate_kpa_s=rate_limit)
                      for p in driver.profiles]
            driver.identify()
            status = status_line()
            try:
                report = run_array_stream(
                    driver, ac, chains, schedule, rate, log_path=args.log,
                    sensors=args.sensors, closed_loop=mode == "closed-loop", gains=gains,
                    force_limit_n=None if limit is None else [limit] * len(array.channels),
                    clamp=args.clamp, status=status, view=view)
            finally:
                if status is not None:
                    sys.stderr.write("\n")
            report.link = driver.link_counts
            return report
    except (StreamAborted, ProtocolError) as exc:
        raise DeviceFault(str(exc)) from None
    except StreamStopped as exc:
        print(f"{args.prog_name}: {exc}" + (f"; log {args.log}" if args.log else ""),
              file=sys.stderr)
        if not exc.vented:
            return EXIT_DEVICE
        return EXIT_SIGTERM if exc.terminated else EXIT_SIGINT
