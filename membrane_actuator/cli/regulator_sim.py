"""``regulator-sim``: a simulated K8P on a port, for ``stream`` (and tests)."""
import argparse
import os

from .data_files import data_file
from .errors import UsageError
from .link_options import (add_link_options, device_profile_from_args, implied_protocol,
                           regulator_effects,
                           sensors_protocol)
from .options import add_renamed, ends_with, integer, number

RIG_PROFILE = "generic_aio_rig"
NAME = "regulator-sim"
HELP = "run a simulated K8P regulator on a port"
DESCRIPTION = ("Serve a simulated Camozzi K8P behind the serial bridge's ASCII protocol, or "
               "(--protocol modbus) behind an analogue I/O module answering Modbus RTU (a pty, "
               "socket://) or Modbus TCP (tcp://). Prints the port as the first line of standard output, then serves "
               "until interrupted.")
EXAMPLES = """
regulator-sim
regulator-sim --ideal --port socket://127.0.0.1:5020
regulator-sim --protocol modbus --effects lag,dead_band
regulator-sim --protocol modbus --port tcp://127.0.0.1:5020 --rig exp2_closed_loop
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--port", default="pty",
                   help="'pty' (a new pseudo-terminal) or socket://HOST:PORT; modbus: "
                        "socket:// is RTU framing over TCP, tcp://HOST:PORT Modbus TCP")
    add_link_options(p)
    p.add_argument("--ideal", action="store_true", help="no device effects: output = command")
    p.add_argument("--effects", help="comma list of lag,dead-band,hysteresis,repeatability "
                                     "(default: all of them)")
    p.add_argument("--seed", type=int, default=0, help="repeatability noise seed")
    p.add_argument("--watchdog-s", type=float, default=None,
                   help="vent after this long without a valid setpoint (default: 0.5; modbus: "
                        "the module's watchdog, the profile's)")
    p.add_argument("--time-constant-s", type=float,
                   help="override the profile's response time (default: the profile's)")
    p.add_argument("--dead-band-kpa", type=float,
                   help="override the profile's dead band (default: the profile's)")
    p.add_argument("--hysteresis-kpa", type=float,
                   help="override the profile's hysteresis (default: the profile's)")
    add_renamed(p, "--dead-band-pa", "--dead-band-kpa", scale=1e-3)
    add_renamed(p, "--hysteresis-pa", "--hysteresis-kpa", scale=1e-3)
    p.add_argument("--rig", metavar="SCENE", type=data_file("scenes"),
                   help="modbus: a rig on the module's inputs, as the scene has it: the stage "
                        "moves the plate along its trajectory from the first setpoint, its "
                        "sensors read the height and the membrane's force (default profile: "
                        "devices/generic_aio_rig.toml)")
    p.add_argument("--calibration-mass-g", type=float,
                   help="with --rig: a mass resting on the load cell (its weight adds to the "
                        "force read), for calibrate --span-mass-g")
    p.add_argument("--line-echo", action="store_true",
                   help="modbus on a pty: the line echoes each request back, as a 2-wire "
                        "RS-485 adapter does (for a profile with [module] echo = true)")
    g = p.add_argument_group("faults, for tests of a controller's error handling")
    g.add_argument("--no-disconnect-vent", action="store_true",
                   help="keep the output when a TCP client goes away (default: vent, as a "
                        "bridge or module does), so that only the controller's vent vents")
    g.add_argument("--state-log", metavar="FILE.jsonl",
                   help="append what raised and what vented the output, and the output at "
                        "exit, as JSON lines (tests that read the device's side)")
    g.add_argument("--sensor-fault", metavar="SENSOR:KIND",
                   help="with --rig: SENSOR height or force, KIND frozen (keeps its reading), "
                        "out-of-range (reads a rail) or dead (Modbus exception 4)")
    g.add_argument("--fault-after-s", type=float,
                   help="with --sensor-fault: from the first setpoint (default: 0)")
    g.add_argument("--garble-after", type=int, help="corrupt replies after N requests")
    g.add_argument("--stall-after", type=int, help="stop replying after N requests")
    g.add_argument("--exit-after", type=int, help="quit after N requests")
    g.add_argument("--stuck-after", type=int, help="after N requests the output holds, "
                                                   "commands and vents notwithstanding")


def settings_from_args(args: argparse.Namespace):
    """Give the SimSettings of the parsed ``args``, every value checked."""
    from controller.link.sim.regulator import ALL_EFFECTS
    from controller.link.sim.serve import SimSettings
    implied_protocol(args, needs_sensors=args.rig is not None)
    effects = () if args.ideal else ALL_EFFECTS
    if args.effects is not None:
        effects = regulator_effects(args.effects, args.prog_name)
    faults = {name: integer(args, name, 0, 2 ** 62, "must be >= 0")
              for name in ("garble_after", "stall_after", "exit_after", "stuck_after")}
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    # a time constant of 0 would divide by zero: no lag is --effects without lag
    overrides = {"time_constant_s": number(args, "time_constant_s", positive=True)}
    for name in ("dead_band", "hysteresis"):  # kPa on the command line, Pa in the settings
        kpa = number(args, f"{name}_kpa")
        overrides[f"{name}_pa"] = None if kpa is None else kpa * 1e3
    device, unit_id = device_profile_from_args(args)
    if args.line_echo and (args.protocol != "modbus" or args.port != "pty"):
        raise UsageError("--line-echo: the echo of an RS-485 line (--protocol modbus on a pty)")
    if args.state_log:
        ends_with("--state-log", args.state_log, ".jsonl")
    return SimSettings(line_echo=args.line_echo, disconnect_vent=not args.no_disconnect_vent,
                       state_log=args.state_log, port=args.port, protocol=args.protocol, effects=tuple(effects),
                       seed=args.seed, watchdog_s=number(args, "watchdog_s", positive=True),
                       device_profile=device, unit_id=unit_id, **faults, **overrides)


def _rig(args, settings):
    """Return the module with a scene's rig on its inputs (--rig SCENE)."""
    import dataclasses

    from controller.errors import SceneError
    from controller.replay.rig import build_rig
    from controller.replay.scene import load_scene
    from membrane_actuator.data_paths import find
    sensors_protocol(args, "--rig", "the rig's sensors")
    if not args.device_profile:
        settings = dataclasses.replace(settings, device_profile=find(RIG_PROFILE, "devices"))
    try:
        scene = load_scene(args.rig)
    except SceneError as exc:
        raise UsageError(f"--rig: {exc}") from None
    named = scene.membrane.table
    if named and not os.path.isfile(find(named, "tables")):  # the rig uses the model, but the
        raise UsageError(f"--rig: membrane.table {named!r}: no such file")  # scene is refused
    fault = None
    if args.sensor_fault is not None:
        from controller.replay.rig import SensorFaultPlan
        after = number(args, "fault_after_s")
        fault = SensorFaultPlan(args.sensor_fault, 0.0 if after is None else after)
    rig = build_rig(scene, settings, fault)
    mass = number(args, "calibration_mass_g", bounds=(0.0, 1e6))
    if mass is not None:
        from controller.link.calibration import G_STANDARD
        rig.rig.extra_force_n = mass * 1e-3 * G_STANDARD
    return rig


def run(args: argparse.Namespace):
    """Run the command with the parsed ``args``; give its exit status."""
    from controller.errors import InvalidSetting
    from controller.link.sim.serve import build_server, serve
    settings = settings_from_args(args)  # every option checked before a port is opened
    if args.rig is None and (args.sensor_fault is not None or args.fault_after_s is not None
                             or args.calibration_mass_g is not None):
        raise UsageError("--sensor-fault, --fault-after-s and --calibration-mass-g are for a rig "
                         "(--rig SCENE)")
    if args.sensor_fault is None and args.fault_after_s is not None:
        raise UsageError("--fault-after-s: without --sensor-fault there is no fault to time")
    try:
        server = _rig(args, settings) if args.rig else build_server(settings)
    except InvalidSetting as exc:
        raise UsageError(str(exc)) from None
    try:
        return serve(server, settings.port, settings.protocol)
    except InvalidSetting as exc:  # the port: it cannot be served on
        raise UsageError(f"--{exc}") from None
