"""``stream --sensors``.

Streaming on a rig, its height sensor and load cell read over the module's inputs (issue 27); the
options and the plan of a run.
"""
import argparse
import os

from .errors import UsageError
from .link_options import sensors_protocol
from .options import check_outputs, ends_with, number

RIG_PROFILE = "generic_aio_rig"  # the shipped module with both sensors
MODES = ("open-loop", "closed-loop")
GAIN_MAX = 1e9  # Pa/N, Pa/(N s): far past any membrane's dp/dF


def add_rig_arguments(p: argparse.ArgumentParser) -> None:
    """Add a stream on a rig's options to ``p``."""
    g = p.add_argument_group("on a rig (--sensors: Modbus, a profile with [inputs.height] and "
                             "[inputs.force])")
    g.add_argument("--sensors", action="store_true",
                   help="read the plate's height and the force from the module's inputs each "
                        "tick (default profile: devices/generic_aio_rig.toml)")
    g.add_argument("--mode", choices=MODES, default=None,
                   help="open-loop: the table's feed-forward at the measured height; "
                        "closed-loop: plus replay's PI on the measured force (default: the "
                        "scene's [control] mode; closed-loop with gains given; else open-loop)")
    g.add_argument("--summary", metavar="FILE.json",
                   help="with --scene: the replay summary's figures for the measured force "
                        "(default: the log's path with .summary.json)")
    g.add_argument("--force-limit-n", type=float,
                   help="a measured force above this vents and stops (default: the table's "
                        "largest force)")
    g.add_argument("--duration-s", type=float, help="without --scene: how long to stream")
    g.add_argument("--kp-pa-per-n", type=float, help="closed loop: proportional gain "
                                                     "(default: derived, as replay's)")
    g.add_argument("--ki-pa-per-n-s", type=float, help="closed loop: integral gain "
                                                       "(default: derived, as replay's)")


def check_rig_options(args: argparse.Namespace):
    """Options that need --sensors are refused without it.

    With it, the module, the trajectory and the targets are the rig's and the scene's.
    """
    if not args.sensors:
        for name in ("summary", "force_limit_n", "duration_s", "kp_pa_per_n", "ki_pa_per_n_s"):
            if getattr(args, name) is not None:
                raise UsageError(f"--{name.replace('_', '-')} is for a stream on a rig "
                                 "(--sensors)")
        if args.mode == "closed-loop":
            raise UsageError("--mode closed-loop needs a force sensor (--sensors)")
        return
    sensors_protocol(args, "--sensors")
    if args.heights is not None:
        raise UsageError("--sensors measures the plate's height: give --scene or --duration-s, "
                         "not --heights")
    if args.scene is None and (args.force_n is None or args.duration_s is None):
        raise UsageError("--sensors needs --scene FILE, or --force-n and --duration-s")
    if args.scene is not None and args.duration_s is not None:
        raise UsageError("--duration-s: the scene gives the timing (drop one of them)")
    if args.summary is not None and args.scene is None:
        raise UsageError("--summary needs --scene (the targets and trials it scores)")
    if args.summary:
        ends_with("--summary", args.summary, ".json")
    if not args.device_profile:
        from membrane_actuator.data_paths import find
        args.device_profile = find(RIG_PROFILE, "devices")


def summary_path(args: argparse.Namespace):
    """Where the summary goes.

    --summary, else the log's path with .summary.json, else nowhere (the table is still
    printed).
    """
    if args.summary:
        return args.summary
    if args.log and args.scene is not None:
        return os.path.splitext(args.log)[0] + ".summary.json"
    return None


def resolve_mode(args: argparse.Namespace, scene, kp: float, ki: float):
    """(mode, where it came from).

    --mode; else the scene's [control] mode; else closed loop where gains are given, open loop
    otherwise. Gains with --mode open-loop (or a scene's open loop) would be dropped: refused.
    """
    gains = kp is not None or ki is not None
    if args.mode is not None:
        mode, where = args.mode, "--mode"
    elif scene is not None:
        mode, where = scene.control.mode, "the scene's [control] mode"
    elif gains:
        mode, where = "closed-loop", "the gains given"
    else:
        mode, where = "open-loop", "the default"
    if gains and mode != "closed-loop":
        given = ", ".join(f for f, v in (("--kp-pa-per-n", kp), ("--ki-pa-per-n-s", ki))
                          if v is not None)
        raise UsageError(f"{given}: gains are for a closed loop, and the stream is open loop "
                         f"({where}{', open-loop unless it says otherwise' if 'scene' in where else ''}"
                         "): give --mode closed-loop, or drop them")
    return mode, where


def scene_length(scene, seconds: float) -> str:
    """Say how long a scene runs, and of what, before it starts."""
    run, n = scene.run, len(scene.targets)
    minutes = f" ({seconds / 60:.1f} min)" if seconds >= 120 else ""
    return (f"scene {run.name}: {n} target{'s' if n > 1 else ''} x ({run.settle_s:g} s "
            f"settling + {run.trials} trials x {scene.trajectory.trial_s:g} s) = "
            f"{seconds:.0f} s{minutes} at {run.rate_hz:g} Hz")


class RigPlan:
    """What a stream on a rig runs, checked before any port is opened.

    Its ``body(driver, chain, status, view)`` streams once the driver is open.
    """

    def __init__(self, args: argparse.Namespace, scene, force: float, table) -> None:
        from controller import ForceController
        from controller.errors import InvalidSetting, SceneError, TableMismatch
        from membrane import load_table
        self.args, self.scene = args, scene
        kp = number(args, "kp_pa_per_n", bounds=(0.0, GAIN_MAX))
        ki = number(args, "ki_pa_per_n_s", bounds=(0.0, GAIN_MAX))
        self.mode, self.mode_from = resolve_mode(args, scene, kp, ki)
        args.mode = self.mode
        try:
            if scene is not None:
                from controller.replay.assembly import scene_table
                from controller.replay.scene_on_rig import check_scene_table, scene_over_wire
                self.scene, self.base_profile = scene_over_wire(scene, args.mode, kp, ki)
                membrane = self.scene.membrane.membrane()
                self.controller = ForceController(scene_table(self.scene, membrane, table),
                                                  clamp=args.clamp,
                                                  height=self.scene.control.height)
                check_scene_table(self.scene, self.controller)
            else:
                from controller import K8P
                self.base_profile = K8P
                self.controller = ForceController(load_table(table), clamp=args.clamp)
                self.controller.pressure(self.controller.h_range[0], force)
        except (SceneError, TableMismatch, InvalidSetting, FileNotFoundError) as exc:
            raise UsageError(f"--{'scene' if scene is not None else 'table'}: {exc}") from None
        except ValueError as exc:  # the force outside the table's
            raise UsageError(f"--force-n {force!r}: {exc}") from None
        self.force, self.kp, self.ki = force, kp, ki
        f_hi = self.controller.f_range[1]
        self.force_limit = number(args, "force_limit_n", positive=True, bounds=(0.0, 1e6))
        if self.force_limit is None:
            self.force_limit = f_hi
        self.summary = summary_path(args)
        if self.summary:
            check_outputs([("--summary", self.summary, False)],
                          inputs=(table, args.scene, args.log))
        self.control = None

    def body(self, driver, chain, status, view=None):
        """Stream on the open driver (a live ``view`` following it); the report."""
        from controller.link.rig_stream import SteadySchedule, run_sensed_stream
        rate = self.args.rate_hz
        print(f"mode: {self.mode} ({self.mode_from})", flush=True)
        if self.scene is not None:
            from controller.replay.scene_on_rig import scene_laws
            law, self.control, schedule = scene_laws(self.scene, self.controller, chain,
                                                     self.base_profile)
            print(scene_length(self.scene, schedule.ticks / rate), flush=True)
        else:
            law = self._steady_law(chain, driver.profile, 1.0 / rate)
            ticks = int(self.args.duration_s * rate) + 1
            schedule = SteadySchedule(self.force, ticks)
            self.control = {self.force: law}
        return run_sensed_stream(driver, self.controller, law, schedule, rate_hz=rate,
                                 log_path=self.args.log, force_limit_n=self.force_limit,
                                 clamp=self.args.clamp, status=status,
                                 closed_loop=self.mode == "closed-loop",
                                 ceiling_pa=chain.ceiling_pa, view=view)

    def _steady_law(self, chain, profile, period):
        from controller.control.law import ClosedLoop, OpenLoop
        from controller.replay.assembly import closed_loop_gains, operating_height
        if self.mode == "open-loop":
            return OpenLoop(self.controller, chain, self.force)
        # at the table's middle height, as replay's at its trajectory's
        kp, ki = closed_loop_gains(self.controller, operating_height(
            self.controller, self.controller.query_range), self.force, profile.response_time_s,
            period, self.kp, self.ki)
        return ClosedLoop(self.controller, chain, self.force, kp, ki)

    def finish(self, report) -> None:
        """Report the summary (with a scene): printed, and written where it goes."""
        if self.scene is None or not len(report.log):
            return
        from controller.replay.summary import summary_table
        from controller.replay.scene_on_rig import wire_summary
        from membrane.io import atomic_write_json
        summary = wire_summary(report.log, self.scene, self.control)
        print(summary_table(summary))
        if self.summary:
            atomic_write_json(self.summary, summary, indent=2)
            print(f"summary      {self.summary}")
