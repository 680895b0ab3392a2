"""Options of the commands that talk to a device.

The protocol (from the registry, controller.link.protocols), the Modbus module's register map and
unit id, a rig's sensors and the simulated regulator's effects.
"""
import argparse
import math
import sys

from .data_files import data_file
from .errors import UsageError


def add_link_options(p: argparse.ArgumentParser) -> None:
    """--protocol, and the Modbus module's --device-profile and --unit-id."""
    from controller.link.protocols import PROTOCOLS, info, with_sensors
    sensing = " or ".join(with_sensors())
    p.add_argument("--protocol", choices=tuple(PROTOCOLS), default=None,
                   help="; ".join(f"{name}: {info(name).summary}" for name in PROTOCOLS)
                   + f" (default: {sensing} where the sensors or a --device-profile are asked "
                     "for, else ascii)")
    p.add_argument("--device-profile", metavar="FILE.toml", type=data_file("devices"),
                   help="modbus: the module's register map (default: devices/generic_ao.toml; "
                        "on a rig, with the sensors, devices/generic_aio_rig.toml)")
    p.add_argument("--unit-id", type=int, help="modbus: the module's unit id (default: the "
                                               "profile's)")


def implied_protocol(args: argparse.Namespace, needs_sensors: bool = False) -> str:
    """Give --protocol, set to what the options imply where it was not given.

    The protocol whose devices carry sensors where they are needed (``calibrate``,
    ``--sensors``, ``--rig``), or the one that reads a register map where one is named;
    else ``ascii`` (where a ``--unit-id`` alone is refused, naming the protocol it needs).
    """
    from controller.link.protocols import PROTOCOLS, info, with_sensors
    if args.protocol is None:
        takes = with_sensors() if needs_sensors else [
            n for n in PROTOCOLS if "device_profile" in info(n).options
        ] if args.device_profile else []
        args.protocol = takes[0] if takes else "ascii"
    return args.protocol


def sensors_protocol(args: argparse.Namespace, what: str, sensors: str = "the sensors"):
    """Refuse ``what`` (an option) unless --protocol's devices carry ``sensors``.

    An unset --protocol becomes the one whose devices carry them.
    """
    from controller.link.protocols import info, with_sensors
    implied_protocol(args, needs_sensors=True)
    if not info(args.protocol).sensors:
        where = " or ".join(f"{info(n).device} (--protocol {n})" for n in with_sensors())
        raise UsageError(f"{what}: {sensors} are on {where}")


def device_profile_from_args(args: argparse.Namespace):
    """(register map path or None, unit id or None) of --protocol modbus.

    The map checked (the shipped one if none is named).
    """
    from controller.link.protocols import PROTOCOLS, info
    implied_protocol(args)
    if "device_profile" not in info(args.protocol).options:
        if args.unit_id is not None or args.device_profile:
            takes = [n for n in PROTOCOLS if "device_profile" in info(n).options]
            raise UsageError("--unit-id and --device-profile are for --protocol "
                             f"{' or '.join(takes)}")
        return None, None
    from controller.errors import InvalidSetting
    from controller.link.register_map import profile_for_options
    from membrane_actuator.data_paths import device_profile_path
    path = device_profile_path(args.device_profile)
    try:
        profile_for_options(path, args.unit_id)
    except InvalidSetting as exc:
        raise UsageError(str(exc)) from None
    return path, args.unit_id


def regulator_effects(text: str, prog: str = "") -> tuple[str, ...]:
    """Return the --effects comma list, each a known regulator effect (the registry's name).

    Typed with hyphens (``dead-band``), as every name a user types; the registry's
    underscores (``dead_band``) still work for one release, with a notice.
    """
    from controller.link.sim.regulator import ALL_EFFECTS
    typed = tuple(e for e in text.split(",") if e)
    old = [e for e in typed if "_" in e]
    if old:
        print(f"{prog or 'membrane-actuator'}: --effects {','.join(old)}: the names with "
              "underscores go in the next release; type "
              f"{','.join(e.replace('_', '-') for e in old)}", file=sys.stderr)
    effects = tuple(e.replace("-", "_") for e in typed)
    unknown = set(effects) - set(ALL_EFFECTS)
    if unknown:
        raise UsageError(f"--effects {text!r}: unknown "
                         f"{sorted(e.replace('_', '-') for e in unknown)}; known: "
                         f"{','.join(e.replace('_', '-') for e in ALL_EFFECTS)}")
    return effects


def line_rate_hz(path, sensors: bool, port: str = "") -> float | None:
    """Give the most ticks a second the module's RS-485 line carries (None over Modbus TCP).

    A tick's exchange (the command, its read-back and, with ``sensors``, the
    sensors' registers) at the line's baud rate, from the register map ``path``.
    """
    from controller.errors import InvalidSetting
    from controller.link.register_map import load_profile
    if port.startswith("tcp://"):
        return None
    try:
        return 1.0 / load_profile(path).exchange_time_s(sensors)
    except InvalidSetting as exc:
        raise UsageError(f"--device-profile: {exc}") from None


def check_module(path, ceiling_pa: float, rate_hz: float, sensors: bool = False, port: str = ""):
    """Refuse a module that cannot carry the stream, before any port is opened.

    One that cannot command up to the ceiling ``ceiling_pa``, or only coarsely; one without
    both sensors where ``sensors``; or one whose RS-485 line cannot carry a tick's exchange
    within a tick at ``rate_hz`` (Modbus TCP, a ``port`` of tcp://, has no such line).
    ``path`` is the module's register map.
    """
    from controller.errors import InvalidSetting
    from controller.link.register_map import check_reach, load_profile
    try:
        device = load_profile(path)
        check_reach(device, ceiling_pa)
    except InvalidSetting as exc:
        raise UsageError(f"--device-profile: {exc} (--ceiling-kpa "
                         f"{ceiling_pa * 1e-3:g})") from None
    missing = [name for name in ("height", "force") if device.sensor(name) is None]
    if sensors and missing:
        raise UsageError(f"--sensors: {device.path} has no [inputs.{missing[0]}] (the shipped "
                         "generic_aio_rig has both)")
    exchange = device.exchange_time_s(sensors)
    if exchange > 1.0 / rate_hz and not port.startswith("tcp://"):
        raise UsageError(f"--rate-hz {rate_hz:g}: a tick's exchange takes {exchange * 1e3:.3g} ms "
                         f"on the module's {device.baud}-baud line ({device.path}), longer "
                         f"than the {1e3 / rate_hz:.3g} ms tick: at most "
                         f"{math.floor(1.0 / exchange):g} Hz")
