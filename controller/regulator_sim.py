"""``regulator-sim``: a simulated K8P on a port, as its own process.

    python -m controller.regulator_sim [--port pty|socket://HOST:PORT] ...
    python cli.py regulator-sim ...          (the same, from the command line)

Prints the port as the first line of standard output, then serves until
interrupted (SIGINT or SIGTERM). Bad options: one line, exit status 2.
"""
import argparse
import dataclasses
import math
import signal
import sys

from .profile import K8P
from .simulator import ALL_EFFECTS, RegulatorModel, RegulatorServer, listen_socket, open_pty, \
    serve_pty, serve_socket


class SimUsageError(ValueError):
    """A bad option: one line, exit status 2."""


def add_arguments(p):
    p.add_argument("--port", default="pty",
                   help="'pty' (a new pseudo-terminal, default) or socket://HOST:PORT")
    p.add_argument("--protocol", choices=("ascii", "modbus"), default="ascii",
                   help="ascii (the serial bridge's wire format, default) or modbus (an RTU "
                        "analogue-output module with the K8P behind it, pymodbus's server)")
    p.add_argument("--device-profile", metavar="FILE.toml",
                   help="modbus: the module's register map (default devices/generic_ao.toml)")
    p.add_argument("--unit-id", type=int, help="modbus: the module's unit id (the profile's)")
    p.add_argument("--ideal", action="store_true", help="no device effects: output = command")
    p.add_argument("--effects", help="comma list of lag,dead_band,hysteresis,repeatability")
    p.add_argument("--seed", type=int, default=0, help="repeatability noise seed (0)")
    p.add_argument("--watchdog-s", type=float, default=None,
                   help="vent after this long without a valid setpoint (0.5; modbus: the "
                        "module's watchdog, the profile's)")
    p.add_argument("--time-constant-s", type=float, help="override the profile's response time")
    p.add_argument("--dead-band-pa", type=float, help="override the profile's dead band")
    p.add_argument("--hysteresis-pa", type=float, help="override the profile's hysteresis")
    p.add_argument("--garble-after", type=int, help="fault: corrupt replies after N requests")
    p.add_argument("--stall-after", type=int, help="fault: stop replying after N requests")
    p.add_argument("--exit-after", type=int, help="fault: quit after N requests")


def _number(args, name, positive):
    value = getattr(args, name)
    if value is None:
        return None
    flag = "--" + name.replace("_", "-")
    if not math.isfinite(value) or value < 0.0 or (positive and value == 0.0):
        raise SimUsageError(f"{flag} {value!r}: must be a finite number "
                            f"{'> 0' if positive else '>= 0'}")
    return value


def build_server(args):
    effects = () if args.ideal else tuple(ALL_EFFECTS)
    if args.effects is not None:
        effects = tuple(e for e in args.effects.split(",") if e)
        unknown = set(effects) - set(ALL_EFFECTS)
        if unknown:
            raise SimUsageError(f"--effects {args.effects!r}: unknown {sorted(unknown)}; "
                                f"known: {','.join(ALL_EFFECTS)}")
    for name in ("garble_after", "stall_after", "exit_after"):
        value = getattr(args, name)
        if value is not None and value < 0:
            raise SimUsageError(f"--{name.replace('_', '-')} {value}: must be >= 0")
    watchdog = _number(args, "watchdog_s", positive=True)
    if args.protocol == "ascii" and (args.device_profile or args.unit_id is not None):
        raise SimUsageError("--device-profile and --unit-id are for --protocol modbus")
    if args.seed < 0:
        raise SimUsageError(f"--seed {args.seed}: must be >= 0")
    profile = K8P
    for flag, field in (("time_constant_s", "response_time_s"), ("dead_band_pa", "dead_band_pa"),
                        ("hysteresis_pa", "hysteresis_pa")):
        # a time constant of 0 would divide by zero: no lag is --effects without lag
        value = _number(args, flag, positive=flag == "time_constant_s")
        if value is not None:
            profile = dataclasses.replace(profile, **{field: value})
    model = RegulatorModel(profile, effects, seed=args.seed)
    if args.protocol == "modbus":
        return _modbus_module(args, model, watchdog)
    return RegulatorServer(model, watchdog_s=0.5 if watchdog is None else watchdog,
                           garble_after=args.garble_after, stall_after=args.stall_after,
                           exit_after=args.exit_after)


def _modbus_module(args, model, watchdog):
    from .device_profile import profile_for_options
    from .errors import InvalidSetting
    from .modbus import regulator_profile
    from .modbus_sim import build_module
    try:
        device = profile_for_options(args.device_profile, args.unit_id)[0]
    except InvalidSetting as exc:
        raise SimUsageError(str(exc)) from None
    # the K8P behind the module: its range is the module's scaling
    model.profile = dataclasses.replace(model.profile,
                                        full_scale_pa=regulator_profile(device).full_scale_pa)
    return build_module(model, device, unit_id=args.unit_id, watchdog_s=watchdog,
                        garble_after=args.garble_after, stall_after=args.stall_after,
                        exit_after=args.exit_after)


def run(args):
    """Serve until interrupted; returns the exit status."""
    server = build_server(args)
    signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
    if args.protocol == "modbus":
        return _run_modbus(server, args.port)
    if args.port == "pty":
        master, slave, path = open_pty()
        print(path, flush=True)
        serve = lambda: serve_pty(server, master, slave)  # noqa: E731
    elif args.port.startswith("socket://"):
        host, _, port = args.port[len("socket://"):].rpartition(":")
        try:
            number = int(port)
            if not 0 <= number <= 65535:
                raise ValueError(f"port {number} is not in 0 to 65535")
            sock, url = listen_socket(host or "127.0.0.1", number)
        except (ValueError, OSError, OverflowError) as exc:
            raise SimUsageError(f"--port {args.port!r}: cannot listen there: {exc}") from None
        print(url, flush=True)
        serve = lambda: serve_socket(server, sock)  # noqa: E731
    else:
        raise SimUsageError(f"--port {args.port!r}: 'pty' or socket://HOST:PORT (a separate "
                            "process cannot serve loop://; use controller.RegulatorServer "
                            "in-process)")
    try:
        serve()
    except KeyboardInterrupt:
        pass
    return 0


def _run_modbus(module, port):
    from .modbus_sim import serve
    if port != "pty":
        host, _, number = port[len("socket://"):].rpartition(":") if port.startswith(
            "socket://") else ("", "", "x")
        try:
            if not 0 <= int(number) <= 65535:
                raise ValueError
        except ValueError:
            raise SimUsageError(f"--port {port!r}: 'pty' or socket://HOST:PORT") from None
    try:
        serve(module, port, announce=lambda url: print(url, flush=True))
    except KeyboardInterrupt:
        pass
    except OSError as exc:
        raise SimUsageError(f"--port {port!r}: cannot serve there: {exc}") from None
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="regulator-sim", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except SimUsageError as exc:
        print(f"regulator-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
