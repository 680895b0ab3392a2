"""``calibrate``: a rig's sensors from its own readings, into a copy of the device profile."""
import argparse
import os

from .errors import UsageError
from .link_options import add_link_options, sensors_protocol
from .options import check_outputs, ends_with, integer, number

NAME = "calibrate"
HELP = "calibrate a rig's force and height sensors into a copy of its device profile"
DESCRIPTION = ("With the plate resting and the regulator vented (read back as vented): the "
               "force sensor's zero (--tare), its span from one known mass on the load cell "
               "(--span-mass-g, after a tare), the height sensor's offset from one known "
               "height (--height-mm). Each is the mean of --reads reads. The result is a copy "
               "of the profile (comments kept), written to --out, by default "
               "NAME.calibrated.toml in the current folder: never over the given profile "
               "unless --out names it.")
EXAMPLES = """
calibrate --protocol modbus --port /dev/ttyUSB0 --device-profile rig.toml --tare --height-mm 5
calibrate --protocol modbus --port /dev/ttyUSB0 --device-profile rig.calibrated.toml --span-mass-g 200 --out rig.calibrated.toml
"""
READS = (2, 10000)
MASS_G = (1e-3, 1e6)
HEIGHT_MM = (0.0, 1e3)
SETTLE_S = (0.0, 60.0)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--port", required=True,
                   help="serial device or pty path (Modbus RTU), socket://HOST:PORT (RTU over "
                        "TCP) or, for modbus, tcp://HOST:PORT (Modbus TCP)")
    add_link_options(p)
    p.add_argument("--tare", action="store_true", help="the force sensor's zero: nothing on "
                                                       "the load cell but the resting plate")
    p.add_argument("--span-mass-g", type=float, help="the force sensor's span: this mass "
                                                     "resting on the load cell")
    p.add_argument("--height-mm", type=float, help="the height sensor's offset: the plate at "
                                                   "this height")
    p.add_argument("--reads", type=int, default=20, help="reads averaged per figure")
    p.add_argument("--settle-s", type=float, default=None,
                   help="wait after the vent before reading (default: the regulator's vent time)")
    p.add_argument("--timeout-ms", type=float, default=500.0, help="reply timeout")
    p.add_argument("--out", metavar="FILE.toml", help="the calibrated copy (default: "
                                                      "NAME.calibrated.toml here)")


def _out_path(args, profile):
    if args.out:
        ends_with("--out", args.out, ".toml")
        return args.out
    stem = os.path.splitext(os.path.basename(profile))[0]
    out = os.path.abspath(f"{stem}.calibrated.toml")
    if os.path.abspath(profile) == out:  # the given file itself: only with --out
        out = os.path.abspath(f"{stem}.calibrated-again.toml")
    return out


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    import time

    from controller import open_regulator
    from controller.link.calibration import (G_STANDARD, height_offset, read_counts, rewrite,
                                             span, tare, within_register)
    from controller.link.register_map import load_profile
    from membrane_actuator.data_paths import find
    sensors_protocol(args, "calibrate")
    mass = number(args, "span_mass_g", positive=True, bounds=MASS_G)
    height = number(args, "height_mm", bounds=HEIGHT_MM)
    reads = integer(args, "reads", *READS)
    settle = number(args, "settle_s", bounds=SETTLE_S)
    timeout = number(args, "timeout_ms", positive=True, bounds=(0.1, 60e3))
    if not (args.tare or mass is not None or height is not None):
        raise UsageError("calibrate: give --tare, --span-mass-g or --height-mm (or several)")
    if args.tare and mass is not None:
        raise UsageError("--tare and --span-mass-g: the tare needs the load cell bare, the span "
                         "the mass on it; tare first, then the span from the tared copy")
    path = args.device_profile or find("generic_aio_rig", "devices")
    from controller.errors import InvalidSetting
    try:
        device = load_profile(path)
    except InvalidSetting as exc:
        raise UsageError(f"--device-profile: {exc}") from None
    wanted = (["force"] if args.tare or mass is not None else []) + \
        (["height"] if height is not None else [])
    for name in wanted:
        if device.sensor(name) is None:
            raise UsageError(f"--device-profile {path}: no [inputs.{name}] to calibrate")
    out = _out_path(args, path)
    check_outputs([("--out", out, False)])  # (--out may name the profile itself: it is read first)
    changes, lines = {}, []
    with open_regulator(args.port, args.protocol, timeout_s=timeout * 1e-3, device_profile=device,
                        unit_id=args.unit_id) as driver:
        driver.vent()  # read back as vented: the sheet pushes nothing
        time.sleep(driver.profile.vent_time_s if settle is None else settle)
        force, h = device.sensor("force"), device.sensor("height")
        if args.tare or mass is not None:
            mean, sd = read_counts(driver, force, reads)
            values = within_register(force, tare(force, mean) if args.tare
                                     else span(force, mean, mass * 1e-3, sd))
            changes["inputs.force"] = values
            what = "zero" if args.tare else f"span ({mass:g} g, {mass * 1e-3 * G_STANDARD:.4g} N)"
            lines.append(f"force {what}: {reads} reads, {mean:.2f} counts (sd {sd:.2f}): "
                         + ", ".join(f"{k} {_now(force, k):.6g} -> {v:.6g}"
                                     for k, v in values.items()))
        if height is not None:
            mean, sd = read_counts(driver, h, reads)
            values = within_register(h, height_offset(h, mean, height * 1e-3))
            changes["inputs.height"] = values
            lines.append(f"height at {height:g} mm: {reads} reads, {mean:.2f} counts (sd "
                         f"{sd:.2f}): " + ", ".join(f"{k} {_now(h, k):.6g} -> {v:.6g} m"
                                                    for k, v in values.items()))
    _write(path, out, changes, rewrite)
    for line in lines:
        print(line)
    print(f"wrote {out}")
    return 0


def _now(sensor, key):
    """Return a sensor's present value of a profile key.

    Return a sensor's present value of a profile key (min and max are low, high; nan for a key
    the profile has not set).
    """
    value = getattr(sensor, {"min": "low", "max": "high"}.get(key, key))
    return float("nan") if value is None else value


def _write(source, out, changes, rewrite):
    """Return the calibrated copy, parsed again before it takes its name."""
    import datetime
    import tomllib

    from controller.errors import InvalidSetting
    from controller.link.register_map import parse_profile
    from membrane.io import atomic_write
    with open(source) as fh:
        text = fh.read()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    new = f"# calibrated from {os.path.basename(source)} on {stamp} (calibrate)\n" + \
        rewrite(text, changes)
    try:
        parse_profile(tomllib.loads(new), out)
    except (InvalidSetting, tomllib.TOMLDecodeError) as exc:
        raise UsageError(f"the calibrated profile would not load: {exc}") from None

    def dump(tmp) -> None:
        with open(tmp, "w") as fh:
            fh.write(new)
    atomic_write(out, dump)
