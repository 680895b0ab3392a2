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
regulator-sim --array gripper3_rig --rig gripper3_grasp --port tcp://127.0.0.1:5021
regulator-sim --array gripper3_rig --rig gripper3_grasp --shared-supply --port tcp://127.0.0.1:5021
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
    p.add_argument("--rig", metavar="SCENE", type=data_file("scenes", "examples"),
                   help="modbus: a rig on the module's inputs, as the scene has it: the stage "
                        "moves the plate along its trajectory from the first setpoint, its "
                        "sensors read the height and the membrane's force (default profile: "
                        "devices/generic_aio_rig.toml); with --array, the stream's schedule "
                        "(a CSV whose <channel>_height_mm columns each channel's stage "
                        "follows, or a scene a channel)")
    p.add_argument("--array", metavar="ARRAY.toml", type=data_file("devices"),
                   help="modbus: the module of an array profile, one simulated K8P a channel "
                        "(docs/arrays.md; the shipped devices/gripper3_rig.toml)")
    p.add_argument("--fault-channel", metavar="NAME",
                   help="with --array: the channel --sensor-fault and --stuck-after act on "
                        "(default: the first)")
    p.add_argument("--shared-supply", action="store_true",
                   help="with --array and --rig: every chamber fills from one manifold (the "
                        "shared_supply effect's assumed figures, docs/arrays.md) in place of "
                        "each regulator's lag")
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


def _array_module(args, settings):
    """Return the simulated module of --array, its rig on --rig SCHEDULE where given."""
    import dataclasses

    from controller.array.profile import load_array
    from controller.array.schedule import load_schedule
    from controller.array.sim import build_array_module
    from controller.errors import InvalidSetting
    from controller.link.modbus_driver import regulator_profile
    from controller.link.sim.regulator import RegulatorModel
    from controller.link.sim.serve import regulator_model
    try:
        array = load_array(args.array)
    except InvalidSetting as exc:
        raise UsageError(f"--array: {exc}") from None
    if args.fault_channel is not None and args.fault_channel not in array.names:
        raise UsageError(f"--fault-channel {args.fault_channel!r}: not a channel of "
                         f"{array.path} ({', '.join(array.names)})")
    if args.fault_channel is not None and args.sensor_fault is None \
            and args.stuck_after is None:
        raise UsageError("--fault-channel: with --sensor-fault or --stuck-after, the fault "
                         "it places")
    schedule = fault = None
    if args.rig is not None:
        try:
            schedule = load_schedule(args.rig, array, needs_height=list(array.names))
        except InvalidSetting as exc:
            raise UsageError(f"--rig: {exc}") from None
        if args.sensor_fault is not None:
            from controller.replay.rig import SensorFaultPlan, out_of_range_counts
            after = number(args, "fault_after_s")
            fault = SensorFaultPlan(args.sensor_fault, 0.0 if after is None else after)
            where = array.channel(args.fault_channel or array.names[0])
            sensor = where.device.sensor(fault.sensor)
            if sensor is None:
                raise UsageError(f"--sensor-fault {args.sensor_fault}: channel {where.name!r} "
                                 f"has no {fault.sensor} sensor")
            if fault.kind == "out-of-range" and out_of_range_counts(sensor) is None:
                raise UsageError(f"--sensor-fault {args.sensor_fault}: the sensor's range "
                                 "covers every count its register can show")
    base = regulator_model(settings)
    supply = None
    effects = base.effects
    if args.shared_supply:
        if schedule is None:
            raise UsageError("--shared-supply: the balance needs each chamber's plate height "
                             "(--rig SCHEDULE)")
        from controller.plant.effects import EFFECTS
        supply = EFFECTS["shared_supply"].check("shared_supply", {}, UsageError)
        effects = tuple(e for e in effects if e != "lag")  # the mass balance replaces it
    models = [RegulatorModel(dataclasses.replace(
        base.profile, full_scale_pa=regulator_profile(c.device).full_scale_pa),
        effects, seed=[settings.seed, k]) for k, c in enumerate(array.channels)]
    return build_array_module(
        array, models, schedule, fault, args.fault_channel, unit_id=settings.unit_id,
        watchdog_s=settings.watchdog_s, garble_after=settings.garble_after,
        stall_after=settings.stall_after, exit_after=settings.exit_after,
        stuck_after=settings.stuck_after, line_echo=settings.line_echo,
        disconnect_vent=settings.disconnect_vent, state_log=settings.state_log,
        seed=settings.seed, shared_supply=supply)


def _check_fault_options(args, options: str, rig: str, *others) -> None:
    """Refuse a rig's fault options without a rig, and a fault's time without a fault."""
    given = [args.sensor_fault, args.fault_after_s, *others]
    if args.rig is None and any(v is not None for v in given):
        raise UsageError(f"{options} are for a rig ({rig})")
    if args.sensor_fault is None and args.fault_after_s is not None:
        raise UsageError("--fault-after-s: without --sensor-fault there is no fault to time")


def _run_array(args):
    from controller.errors import InvalidSetting
    from controller.link.sim.serve import serve
    if args.protocol not in (None, "modbus"):
        raise UsageError(f"--protocol {args.protocol}: an array's module answers Modbus")
    if args.device_profile:
        raise UsageError("--device-profile: the array profile is the module's register map "
                         "(drop one of them)")
    if args.calibration_mass_g is not None:
        raise UsageError("--calibration-mass-g: for a single rig (--rig SCENE without --array)")
    args.protocol = "modbus"
    settings = settings_from_args(args)
    _check_fault_options(args, "--sensor-fault and --fault-after-s", "--rig SCHEDULE")
    try:
        module = _array_module(args, settings)
    except InvalidSetting as exc:
        raise UsageError(str(exc)) from None
    try:
        return serve(module, settings.port, "modbus")
    except InvalidSetting as exc:
        raise UsageError(f"--{exc}") from None


def run(args: argparse.Namespace):
    """Run the command with the parsed ``args``; give its exit status."""
    from controller.errors import InvalidSetting
    from controller.link.sim.serve import build_server, serve
    if args.array is not None:
        return _run_array(args)
    if args.fault_channel is not None:
        raise UsageError("--fault-channel is for an array's module (--array ARRAY.toml)")
    if args.shared_supply:
        raise UsageError("--shared-supply: an array's channels share it (--array ARRAY.toml)")
    settings = settings_from_args(args)  # every option checked before a port is opened
    _check_fault_options(args, "--sensor-fault, --fault-after-s and --calibration-mass-g",
                         "--rig SCENE", args.calibration_mass_g)
    try:
        server = _rig(args, settings) if args.rig else build_server(settings)
    except InvalidSetting as exc:
        raise UsageError(str(exc)) from None
    try:
        return serve(server, settings.port, settings.protocol)
    except InvalidSetting as exc:  # the port: it cannot be served on
        raise UsageError(f"--{exc}") from None
