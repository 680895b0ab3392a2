#!/usr/bin/env python3
"""Command line for the membrane model: ``python cli.py solve ...``.

Options carry their unit in the name (``--pressure-kpa``, ``--height-mm``,
``--force-n``, ``--mass-g``, ``--radius-mm``); everything inside is SI. Bad
input gets one line on stderr and exit status 2, never a traceback.
"""
import argparse
import json
import math
import os
import signal
import sys
import traceback

# exit statuses (the table in docs/cli.md)
EXIT_OK = 0
EXIT_DEVICE = 1  # the regulator stopped answering properly (or a stream had to stop)
EXIT_USAGE = 2  # bad input: one line naming the value
EXIT_INTERNAL = 3  # a bug: one line, the traceback with --debug
EXIT_SIGINT = 130  # Ctrl-C (128 + SIGINT)
EXIT_SIGTERM = 143  # SIGTERM (128 + SIGTERM)


class UsageError(Exception):
    """Bad input at the command line: one line on stderr, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2 (argparse's own contract)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _nonneg(args, name):
    """The option's value, checked finite and >= 0 (None if not given)."""
    value = getattr(args, name)
    if value is None:
        return None
    flag = "--" + name.replace("_", "-")
    if not math.isfinite(value) or value < 0.0:
        raise UsageError(f"{flag} {value!r}: must be a finite number >= 0")
    return value


def _positive(args, name):
    value = _nonneg(args, name)
    if value is not None and value == 0.0:
        raise UsageError(f"--{name.replace('_', '-')} {value!r}: must be > 0")
    return value


def add_membrane_options(p):
    g = p.add_argument_group("membrane (default: the paper's Ecoflex 00-50 membrane)")
    g.add_argument("--radius-mm", type=float, default=15.0, help="clamp radius r0 (15)")
    g.add_argument("--thickness-mm", type=float, default=2.0, help="thickness h (2)")
    g.add_argument("--c1", type=float, default=None, help="Mooney-Rivlin C1 in Pa (8045)")
    g.add_argument("--c2", type=float, default=None, help="Mooney-Rivlin C2 in Pa (5015)")
    g.add_argument("--material", metavar="SPEC", default=None,
                   help="any law, moduli in Pa: mooney-rivlin:c1=..,c2=.. | neo-hookean:c1=.. | "
                        "gent:mu=..,jm=.. | yeoh:c1=..,c2=..,c3=.. | "
                        "ogden:mu1=..,alpha1=..[,mu2=..,alpha2=..[,mu3=..,alpha3=..]] "
                        "(instead of --c1/--c2)")
    g.add_argument("--material-file", metavar="FILE.toml", default=None,
                   help="a [material] table with law = \"gent\" and the same keys "
                        "(as cli.py fit --out writes)")
    g.add_argument("--rtol", type=float, default=None,
                   help="RK45 relative tolerance (default 1e-9)")
    c = p.add_argument_group("contact (default: a frictionless plate)")
    c.add_argument("--friction", metavar="MU", type=float, default=None,
                   help="Coulomb friction at the plate, full slip (with --sliding)")
    c.add_argument("--sliding", choices=("outward", "inward"), default=None,
                   help="the contact disc's sense of sliding: outward (inflating, the plate "
                        "rising) or inward")
    c.add_argument("--bonded-disc-mm", metavar="R", type=float, default=None,
                   help="a rigid disc of radius R bonded to the sheet carries the load")


def material_from_args(args):
    """--material SPEC or --material-file FILE (any registered law), or
    Mooney-Rivlin from --c1/--c2."""
    from membrane import MembraneError, MooneyRivlin
    from membrane.materials import ECOFLEX_00_50_C1, ECOFLEX_00_50_C2, parse_material, \
        read_material_file
    spec, path = args.material, getattr(args, "material_file", None)
    given = [flag for flag, value in (("--material", spec), ("--material-file", path),
                                      ("--c1", args.c1), ("--c2", args.c2)) if value is not None]
    if spec is not None or path is not None:
        if len(given) > 1:
            raise UsageError(f"give one of --material, --material-file or --c1/--c2, not "
                             f"{' and '.join(given)}")
        try:
            return parse_material(spec) if spec is not None else read_material_file(path)
        except MembraneError as exc:
            raise UsageError(f"{given[0]}: {exc}") from None
    c1 = ECOFLEX_00_50_C1 if args.c1 is None else _positive(args, "c1")
    c2 = ECOFLEX_00_50_C2 if args.c2 is None else _nonneg(args, "c2")
    return MooneyRivlin(c1, c2)


def contact_from_args(args, r0_mm):
    """--friction MU --sliding SENSE, or --bonded-disc-mm R, or the frictionless plate."""
    from membrane.contact import BondedDisc, Frictionless, SlidingFriction
    mu, sliding, disc = args.friction, args.sliding, args.bonded_disc_mm
    if disc is not None and (mu is not None or sliding is not None):
        raise UsageError("give --bonded-disc-mm or --friction/--sliding, not both (a bonded "
                         "disc does not slide)")
    if (mu is None) != (sliding is None):
        raise UsageError("give --friction MU and --sliding outward|inward together"
                         + (f" (got --friction {mu!r} alone)" if sliding is None
                            else f" (got --sliding {sliding} alone)"))
    if mu is not None:
        if not (math.isfinite(mu) and mu >= 0.0):
            raise UsageError(f"--friction {mu!r}: must be finite and >= 0")
        return SlidingFriction(mu, sliding)
    if disc is not None:
        if not (math.isfinite(disc) and 0.0 < disc < r0_mm):
            raise UsageError(f"--bonded-disc-mm {disc!r}: must be > 0 and smaller than the "
                             f"membrane's radius {r0_mm:g} mm")
        return BondedDisc(disc * 1e-3)
    return Frictionless()


def membrane_from_args(args):
    from membrane import DEFAULT_RTOL, Membrane
    r0 = _positive(args, "radius_mm")
    h = _positive(args, "thickness_mm")
    material = material_from_args(args)
    contact = contact_from_args(args, r0)
    rtol = DEFAULT_RTOL if args.rtol is None else args.rtol
    if not (math.isfinite(rtol) and 1e-14 <= rtol <= 1e-3):
        raise UsageError(f"--rtol {rtol!r}: must lie in [1e-14, 1e-3]")
    return Membrane(r0 * 1e-3, h * 1e-3, material, rtol=rtol, contact=contact)


# ------------------------------------------------------------------ outputs
def _nearest_existing(path):
    folder = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    return folder


def check_outputs(outputs, inputs=()):
    """Refuse, before any work starts, an output that would overwrite an
    input, or that cannot be written. outputs: (flag, path, is_folder)."""
    inputs = [p for p in inputs if p]
    for flag, path, is_folder in outputs:
        real = os.path.realpath(path)
        for given in inputs:
            same = os.path.realpath(given) == real or (
                os.path.exists(given) and os.path.exists(path) and os.path.samefile(given, path))
            if same:
                raise UsageError(f"{flag} {path!r} is also an input ({given!r}): refusing to "
                                 "overwrite it")
        if os.path.exists(path):
            if os.path.isdir(path) != is_folder:
                kind = "a folder" if os.path.isdir(path) else "a file"
                raise UsageError(f"{flag} {path!r}: is {kind}")
            if not os.access(path, os.W_OK | (os.X_OK if is_folder else 0)):
                raise UsageError(f"{flag} {path!r}: cannot be written (no permission)")
            continue
        parent = _nearest_existing(path)
        if not os.path.isdir(parent):
            raise UsageError(f"{flag} {path!r}: cannot be written ({parent!r} is a file, "
                             "not a folder)")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise UsageError(f"{flag} {path!r}: cannot be written (no permission in "
                             f"{parent!r})")


def folder_outputs(flag, folder, names):
    """The files a folder output will hold, for check_outputs."""
    return [(flag, folder, True)] + [(flag, os.path.join(folder, n), False) for n in names]


# ------------------------------------------------------------------ solve
def equilibrium_json(eq):
    return {
        "height_mm": eq.height * 1e3,
        "plate_height_mm": eq.plate_height * 1e3,
        "pressure_kpa": eq.pressure * 1e-3,
        "force_n": eq.force,
        "stretch0": eq.stretch0,
        "contact_radius_mm": eq.contact_radius * 1e3,
        "contact_radius_deformed_mm": eq.contact_radius_deformed * 1e3,
        "volume_mm3": eq.volume * 1e9,
        "lifted": bool(eq.lifted),
        "material": eq.membrane.material.spec(),
        "contact": eq.membrane.contact.describe(),
        "warnings": eq.warnings,
    }


def equilibrium_summary(eq, membrane):
    lines = [
        f"membrane     r0 = {membrane.radius * 1e3:g} mm, h = {membrane.thickness * 1e3:g} mm, "
        f"{membrane.material.describe()}, {membrane.contact.describe()}",
        f"pressure     {eq.pressure * 1e-3:.6g} kPa",
        f"force        {eq.force:.6g} N",
        f"height h0    {eq.height * 1e3:.6g} mm (mid-surface); plate "
        f"{eq.plate_height * 1e3:.6g} mm above the undeformed top surface",
        f"stretch l0   {eq.stretch0:.8g}",
        f"contact      xG = {eq.contact_radius * 1e3:.6g} mm (reference), "
        f"rhoG = {eq.contact_radius_deformed * 1e3:.6g} mm (deformed)",
        f"volume       {eq.volume * 1e9:.6g} mm^3",
        f"state        {'lifted' if eq.lifted else 'flat (not lifted)'}, "
        f"{'in contact' if eq.in_contact else 'no contact'}; {eq.branch}",
        f"solver       {eq.iterations} iterations, {eq.integrations} integrations, "
        f"{eq.rk_steps} RK steps, residual {eq.residual:.2e}",
    ] + [f"warning      {w}" for w in eq.warnings]
    return "\n".join(lines)


def write_profile(frame, path):
    from membrane.io import atomic_write
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".csv", ".parquet"):
        raise UsageError(f"--profile {path!r}: the file must end in .csv or .parquet")
    if ext == ".csv":
        atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))
    else:
        atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def cmd_solve(args):
    from membrane import GRAVITY
    pressure = _nonneg(args, "pressure_kpa")
    force = _nonneg(args, "force_n")
    mass = _nonneg(args, "mass_g")
    height = _nonneg(args, "height_mm")
    if force is not None and mass is not None:
        raise UsageError("give --force-n or --mass-g, not both")
    if mass is not None:
        force = mass * 1e-3 * GRAVITY
    given = [name for name, v in (("--pressure-kpa", pressure), ("--force-n/--mass-g", force),
                                  ("--height-mm", height)) if v is not None]
    if len(given) != 2:
        raise UsageError("give exactly two of --pressure-kpa, --force-n (or --mass-g), "
                         f"--height-mm; got {len(given)}" + (f" ({', '.join(given)})" if given else ""))
    if args.profile_points < 4:
        raise UsageError(f"--profile-points {args.profile_points}: need at least 4")
    if args.profile:
        check_outputs([("--profile", args.profile, False)])
    m = membrane_from_args(args)
    if height is None:
        eq = m.solve(pressure * 1e3, force)
    elif pressure is None:
        eq = m.pressure_for(height * 1e-3, force)
    else:
        eq = m.force_for(height * 1e-3, pressure * 1e3)
    if args.profile:
        write_profile(eq.profile(args.profile_points), args.profile)
    if args.json:
        print(json.dumps(equilibrium_json(eq)))
    else:
        print(equilibrium_summary(eq, m))
    return 0


# ------------------------------------------------------------------ tables
def cmd_table(args):
    from membrane import tables
    m = membrane_from_args(args)
    mine, theirs = (("h_max_mm", "h_count"), ("p_max_kpa", "p_count"))[::1 if args.kind ==
                                                                       "inverse" else -1]
    for name in theirs:
        if getattr(args, name) is not None:
            raise UsageError(f"--{name.replace('_', '-')} applies to --kind "
                             f"{'forward' if args.kind == 'inverse' else 'inverse'} tables, "
                             f"not --kind {args.kind}")
    for name, default in zip(mine, (20.0, 201) if args.kind == "inverse" else (15.0, 151)):
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.kind == "inverse":
        h_max = _positive(args, "h_max_mm")
        grid = dict(h_max=h_max * 1e-3, h_count=args.h_count)
        counts = {"--h-count": args.h_count}
    else:
        p_max = _positive(args, "p_max_kpa")
        grid = dict(p_max=p_max * 1e3, p_count=args.p_count)
        counts = {"--p-count": args.p_count}
    counts["--f-count"] = args.f_count
    for flag, value in counts.items():
        if value < 2:
            raise UsageError(f"{flag} {value}: need at least 2 nodes")
    grid.update(f_max=_positive(args, "f_max_n"), f_count=args.f_count, f_grading=args.f_grading)
    nodes = args.f_count * (args.h_count if args.kind == "inverse" else args.p_count)
    if nodes > tables.NODES_MAX and not args.allow_large:
        from membrane.limits import duration
        raise UsageError(f"{nodes} nodes: above the {tables.NODES_MAX} a table may have without "
                         f"--allow-large (about {duration(nodes * 40e-6 / 2)} on 2 cores)")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if args.chunk_columns < 1:
        raise UsageError(f"--chunk-columns {args.chunk_columns}: must be >= 1")
    out = args.out or (tables.default_table_output() if args.kind == "inverse" and not args.nondim
                       else f"tables/{args.kind}{'-nondim' if args.nondim else ''}.parquet")
    if not out.endswith(".parquet"):
        raise UsageError(f"--out {out!r}: the table file must end in .parquet")
    checkpoint = args.checkpoint or out + ".chunks"
    if args.resume and not os.path.isdir(checkpoint):
        raise UsageError(f"--resume: no checkpoint folder {checkpoint!r} to resume from")
    check_outputs([("--out", out, False), ("--checkpoint", checkpoint, True)])
    notes = []
    frame, spec, seconds, reused = tables.generate(
        m, kind=args.kind, nondim=args.nondim, workers=args.workers, checkpoint=checkpoint,
        resume=args.resume, chunk_columns=args.chunk_columns, notes=notes, protect=(out,),
        **grid)
    meta = tables.write_table(frame, spec, out, seconds)
    tables.remove_checkpoint(checkpoint)
    for note in notes:
        print(f"cli.py table: note: {note}", file=sys.stderr)
    counts = ", ".join(f"{k} {v}" for k, v in meta["status_counts"].items())
    resumed = f"; resumed {reused} finished chunks" if args.resume else ""
    print(f"wrote {out}: {meta['rows']} nodes ({counts}) in {seconds:.2f} s{resumed}")
    return 0


def cmd_table_info(args):
    from membrane import tables
    meta = tables.load_table(args.file).metadata
    if args.json:
        print(json.dumps(meta, indent=2))
        return 0
    m, g = meta["membrane"], meta["grid"]
    print(f"file          {args.file}")
    print(f"kind          {meta['kind']}{' (non-dimensional)' if meta['nondimensional'] else ''}")
    from membrane.materials import material_from_metadata
    contact = (m.get("contact") or {}).get("law", "frictionless")
    print(f"membrane      r0 = {m['radius_m'] * 1e3:g} mm, h = {m['thickness_m'] * 1e3:g} mm, "
          f"{material_from_metadata(m).describe()}, {contact} contact")
    print(f"grid          force 0 to {g['force']['max']:g} N x {g['force']['count']}, "
          f"{g['inner']['name']} 0 to {g['inner']['max']:g} {g['inner']['unit']} x "
          f"{g['inner']['count']}")
    print(f"solver        rtol {meta['solver']['rtol']:g}; {meta['solver']['method']}")
    counts = ", ".join(f"{k} {v}" for k, v in meta["status_counts"].items())
    print(f"nodes         {meta['rows']} ({counts})")
    print(f"made          {meta['created_utc']} by version {meta['package_version']}, "
          f"commit {meta['source_commit'] or 'unknown'}, in {meta['generation_seconds']} s")
    thick = meta.get("thick_sheet")
    if thick:
        print(f"thick sheet   {thick['unreliable_nodes']} of {thick['solved_nodes']} solved nodes "
              f"({100 * thick['fraction_unreliable']:.1f} %) where membrane theory is "
              f"unreliable: {thick['criterion']}")
    print(f"content hash  sha256 {meta['content_sha256']} (checked)")
    if meta.get("metadata_sha256"):
        print(f"metadata hash sha256 {meta['metadata_sha256']} (checked)")
    else:
        print(f"metadata hash none: a format-{meta['format_version']} file, whose description "
              "is not protected (python cli.py table makes a new one)")
    return 0


# ------------------------------------------------------------ controller
class DeviceFault(Exception):
    """The regulator stopped answering properly: exit status 1."""


def cmd_regulator_sim(args):
    from controller import regulator_sim
    try:
        return regulator_sim.run(args)
    except regulator_sim.SimUsageError as exc:
        raise UsageError(str(exc)) from None


STREAM_RATE_HZ = (0.01, 1000.0)
TIMEOUT_MS = (0.1, 60e3)  # a reply later than a minute is no reply
STREAM_MAX_S = 24 * 3600.0  # a documented limit on a stream's length; --allow-long lifts it


def _within(args, name, bounds):
    """The option's value, checked finite and inside bounds (None if not given)."""
    value = _positive(args, name)
    if value is not None and not bounds[0] <= value <= bounds[1]:
        raise UsageError(f"--{name.replace('_', '-')} {value!r}: must lie in "
                         f"[{bounds[0]:g}, {bounds[1]:g}]")
    return value


def cmd_stream(args):
    from controller import (K8P, ForceController, HeightSource, OutOfTableError, SetpointChain,
                            StreamAborted, run_stream)
    from controller.errors import ProtocolError, StreamStopped, TableMismatch
    from controller.link import open_regulator
    from membrane import load_table
    force = _nonneg(args, "force_n")
    if (args.heights is None) == (args.scene is None):
        raise UsageError("give exactly one of --heights FILE and --scene FILE")
    scene = None
    if args.scene is not None:
        from controller.scene import SceneError, load_scene
        try:
            scene = load_scene(args.scene)
        except SceneError as exc:
            raise UsageError(str(exc)) from None
        if force is None:
            force = scene["targets"]["force_n"][0]
    if force is None:
        raise UsageError("--force-n is required (or a --scene with targets)")
    rate = _within(args, "rate_hz", STREAM_RATE_HZ)
    ceiling = _within(args, "ceiling_kpa", (1e-6, K8P.full_scale_pa * 1e-3))
    rate_limit = _within(args, "rate_limit_kpa_s", (1e-6, 1e9))
    timeout = _within(args, "timeout_ms", TIMEOUT_MS)
    if not 0 <= args.retries <= 100:
        raise UsageError(f"--retries {args.retries}: must be 0 to 100")
    if args.log and not args.log.endswith(".parquet"):
        raise UsageError(f"--log {args.log!r}: the log file must end in .parquet")
    if args.log:
        from membrane.tables import default_table_path as _default
        check_outputs([("--log", args.log, False)],
                      inputs=(args.table or _default(), args.heights, args.scene))
    try:
        if scene is not None:
            from controller.replay import trajectory
            heights = HeightSource(*trajectory(scene))  # one trial of the scene's plate motion
        else:
            heights = HeightSource.from_csv(args.heights)
    except ValueError as exc:
        raise UsageError(f"--{'scene' if scene is not None else 'heights'}: {exc}") from None
    ticks = heights.duration * rate
    if heights.duration > STREAM_MAX_S and not args.allow_long:
        from membrane.limits import duration
        raise UsageError(f"the trajectory lasts {duration(heights.duration)}: longer than the "
                         f"{duration(STREAM_MAX_S)} a stream may run without --allow-long")
    from membrane.limits import check_memory
    try:
        check_memory(f"a log of {ticks:.3g} ticks", ticks * 64)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    from membrane.tables import default_table_path
    try:
        controller = ForceController(load_table(args.table or default_table_path()),
                                     clamp=args.clamp)
    except TableMismatch as exc:
        raise UsageError(f"--table: {exc}") from None
    lo, hi = controller.h_range
    if not args.clamp and (heights.h.min() < lo or heights.h.max() > hi):
        raise UsageError(f"--heights {args.heights or args.scene!r}: heights "
                         f"{heights.h.min() * 1e3:g} to "
                         f"{heights.h.max() * 1e3:g} mm leave the table's {lo * 1e3:g} to "
                         f"{hi * 1e3:g} mm (use --clamp to clamp, logged)")
    try:
        controller.pressure(lo, force)
    except OutOfTableError as exc:
        raise UsageError(f"--force-n {force!r}: {exc}") from None
    if args.protocol == "ascii" and (args.unit_id is not None or args.device_profile):
        raise UsageError("--unit-id and --device-profile are for --protocol modbus")
    device = None
    if args.protocol == "modbus":
        from controller.device_profile import profile_for_options
        from controller.errors import InvalidSetting
        try:
            device = profile_for_options(args.device_profile, args.unit_id)[0]
        except InvalidSetting as exc:
            raise UsageError(str(exc)) from None
    try:
        with open_regulator(args.port, args.protocol, profile=K8P, timeout_s=timeout * 1e-3,
                            retries=args.retries, unit_id=args.unit_id,
                            device_profile=device) as driver:
            # the chain for the device as the link reaches it (through a module:
            # its counts and scaling)
            chain = SetpointChain.for_profile(driver.profile, ceiling_pa=ceiling * 1e3,
                                              rate_kpa_s=rate_limit)
            identity = driver.identify()
            report = run_stream(driver, controller, chain, heights, force, rate_hz=rate,
                                log_path=args.log)
    except (StreamAborted, ProtocolError) as exc:
        raise DeviceFault(str(exc)) from None
    except StreamStopped as exc:
        print(f"cli.py stream: {exc}" + (f"; log {args.log}" if args.log else ""),
              file=sys.stderr)
        return EXIT_SIGTERM if exc.terminated else EXIT_SIGINT
    limited = ", ".join(f"{k} {v}" for k, v in report.limited.items() if v) or "none"
    print(f"streamed {report.ticks} ticks at {rate:g} Hz to {identity.split(',')[0]} on "
          f"{args.port}: {report.late} late ({report.late_fraction * 100:.2f} %"
          + (f", {report.skipped} skipped after a hiccup" if report.skipped else "") + "), worst "
          f"{report.max_lateness_s * 1e3:.2f} ms over; limited: {limited}"
          + (f"; log {args.log}" if args.log else ""))
    return 0


# ---------------------------------------------------------------- replay
DEFAULT_SCENE_NAME = "exp2_paper.toml"
REPLAY_OUTPUTS = ("timeseries.parquet", "summary.json", "force_time.png",
                  "force_displacement.png", "pressure_displacement.png")


def cmd_replay(args):
    from controller.replay import run_replay, summary_table, write_outputs
    from controller.scene import SceneError, load_scene
    try:
        from membrane.data import scene_path
        scene = load_scene(args.scene or scene_path(DEFAULT_SCENE_NAME))
    except SceneError as exc:
        raise UsageError(str(exc)) from None
    out = args.out or os.path.join("out", scene["run"]["name"])
    check_outputs(folder_outputs("--out", out, REPLAY_OUTPUTS),
                  inputs=(scene.get("source"), scene["membrane"].get("table")))
    from controller.replay import ReplayStopped
    try:
        frame, summary = run_replay(scene, log=lambda msg: print(msg, file=sys.stderr))
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    except ReplayStopped as stop:
        if stop.summary is not None:
            write_outputs(stop.frame, stop.summary, out)
        print(f"cli.py replay: {'terminated (SIGTERM)' if stop.terminated else 'interrupted'}"
              f" after {len(stop.frame)} ticks; the regulator vented"
              + (f"; the ticks so far in {out}" if stop.summary is not None else ""),
              file=sys.stderr)
        return EXIT_SIGTERM if stop.terminated else EXIT_SIGINT
    write_outputs(frame, summary, out)
    print(summary_table(summary))
    print(f"wrote {out}/timeseries.parquet, summary.json, force_time.png, "
          "force_displacement.png, pressure_displacement.png")
    return 0


# ----------------------------------------------------------------- stack
def cmd_stack(args):
    from membrane.stack import Stack
    try:
        masses = [float(m) for m in args.masses_g.split(",")]
    except ValueError:
        raise UsageError(f"--masses-g {args.masses_g!r}: a comma list of masses in g") from None
    for m in masses:
        if not (math.isfinite(m) and m >= 0):
            raise UsageError(f"--masses-g {args.masses_g!r}: mass {m!r} g must be finite and >= 0")
    pressure = _nonneg(args, "pressure_kpa")
    if pressure is None:
        raise UsageError("--pressure-kpa is required")
    stack = Stack.from_masses([m * 1e-3 for m in masses], membrane_from_args(args))
    state = stack.solve(pressure * 1e3)
    if args.json:
        print(json.dumps({"pressure_kpa": pressure, "masses_g": masses,
                          "heights_mm": [h * 1e3 for h in state.heights],
                          "total_height_mm": state.total_height * 1e3,
                          "plate_heights_mm": [h * 1e3 for h in state.plate_heights],
                          "total_plate_height_mm": state.total_plate_height * 1e3}))
        return 0
    print(f"stack of {len(masses)} at {pressure:g} kPa (stages from the top):")
    for k, (m, eq) in enumerate(zip(masses, state.stages), 1):
        print(f"  stage {k}: load {m:g} g, h0 = {eq.height * 1e3:.4f} mm"
              + ("" if eq.lifted else " (not lifted)"))
    print(f"total height {state.total_height * 1e3:.4f} mm (mid-surfaces), "
          f"{state.total_plate_height * 1e3:.4f} mm (plates above the undeformed top surfaces); "
          "first stage lifts at "
          f"{stack.p_min() / 1e3:.4g} kPa")
    return 0


# ---------------------------------------------------------------- crosscheck
def _force_from_args(args):
    from membrane import GRAVITY
    force, mass = _nonneg(args, "force_n"), _nonneg(args, "mass_g")
    if force is not None and mass is not None:
        raise UsageError("give --force-n or --mass-g, not both")
    if force is None and mass is None:
        raise UsageError("give --force-n or --mass-g")
    return force if mass is None else mass * 1e-3 * GRAVITY


def cmd_crosscheck(args):
    """The state by membrane theory and by a solid FE model (felupe, optional)."""
    pressure = _positive(args, "pressure_kpa")
    if pressure is None:
        raise UsageError("--pressure-kpa is required")
    force = _force_from_args(args)
    if force == 0.0:
        raise UsageError("--force-n/--mass-g: the cross-check needs a load > 0 (the plate "
                         "must touch the sheet)")
    n = args.elements_through_thickness
    if not 2 <= n <= 32:
        raise UsageError(f"--elements-through-thickness {n}: an integer from 2 to 32 (the "
                         "check also solves n/2)")
    m = membrane_from_args(args)
    from membrane import solid_fe
    solid_fe.require_felupe()  # before any solve: the install hint, exit 2
    eq, fine, coarse = solid_fe.crosscheck(m, pressure * 1e3, force, n)
    out = solid_fe.crosscheck_json(eq, fine, coarse)
    if args.json:
        print(json.dumps(out))
        return 0
    conv = out["convergence"]
    print(f"membrane     r0 = {m.radius * 1e3:g} mm, h = {m.thickness * 1e3:g} mm, "
          f"{m.material.describe()}; {pressure:g} kPa, {force:.4g} N")
    print(f"{'':13}{'solid FE':>12}{'membrane':>12}{'difference':>12}")
    for label, fe, mem, rel in (
            ("mid-surface", out["fe_mid_height_mm"], out["membrane_height_mm"],
             out["relative_difference_mid"]),
            ("plate", out["fe_plate_height_mm"], out["membrane_plate_height_mm"],
             out["relative_difference_plate"])):
        print(f"{label:13}{fe:>9.4f} mm{mem:>9.4f} mm{100 * rel:>+11.2f}%")
    print(f"mesh         {fine.elements_through_thickness} x {fine.elements_radial} quad9 "
          f"(through x radial); halved: mid {100 * conv['mid_height_change']:.2f} %, plate "
          f"{100 * conv['plate_height_change']:.2f} % change")
    for w in out["warnings"]:
        print(f"warning      {w}")
    return 0


# ---------------------------------------------------------------- design
EXIT_NO_DESIGN = 1  # valid input, but no design meets it


def _mm_range(args, name, default_m):
    text = getattr(args, name)
    flag = "--" + name.replace("_", "-")
    if text is None:
        return default_m
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{flag} {text!r}: two numbers A,B in mm") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise UsageError(f"{flag} {text!r}: need 0 < A < B (an empty or negative range)")
    return lo * 1e-3, hi * 1e-3


def cmd_design(args):
    from membrane.design import DEFAULT_MAX_STRETCH, DEFAULT_RADIUS_RANGE, \
        DEFAULT_THICKNESS_RANGE, design
    force = _force_from_args(args)
    if force == 0.0:
        raise UsageError("--force-n/--mass-g: the load must be > 0")
    stroke = _positive(args, "stroke_mm")
    p_max = _positive(args, "p_max_kpa")
    if stroke is None or p_max is None:
        raise UsageError("--stroke-mm and --p-max-kpa are required")
    limit = DEFAULT_MAX_STRETCH if args.max_stretch is None else args.max_stretch
    if not (math.isfinite(limit) and limit > 1.0):
        raise UsageError(f"--max-stretch {limit!r}: must be a finite number > 1")
    radii = _mm_range(args, "radius_mm_range", DEFAULT_RADIUS_RANGE)
    thicknesses = _mm_range(args, "thickness_mm_range", DEFAULT_THICKNESS_RANGE)
    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise UsageError(f"--plot {args.plot!r}: the file must end in .png")
        check_outputs([("--plot", args.plot, False)])
    material = material_from_args(args)
    result = design(force, stroke * 1e-3, p_max * 1e3, material=material, radius_range=radii,
                    thickness_range=thicknesses, max_stretch=limit)
    if args.plot:
        from reports.design_plot import design_plot
        design_plot(result, args.plot)
    if result.best is None:
        miss = result.nearest_miss
        text = (f"cli.py design: no design among {result.evaluated} lifts {force:.4g} N by "
                f"{stroke:g} mm within {p_max:g} kPa and a stretch of {result.inputs['max_stretch']:g}")
        if miss is not None:
            need = (f"p_min {miss['p_min_kpa']:.4g} kPa" if miss["reason"] == "p_min above budget"
                    else f"{miss['pressure_kpa']:.4g} kPa" if miss["reason"] == "pressure budget"
                    else f"a stretch of {miss['max_stretch']:.3g}")
            text += (f"; the nearest miss, r0 = {miss['radius_mm']:.3g} mm and h = "
                     f"{miss['thickness_mm']:.3g} mm, would need {need} ({miss['reason']})")
        print(text, file=sys.stderr)
        if args.json:
            print(json.dumps({"best": None, "feasible": [], "evaluated": result.evaluated,
                              "nearest_miss": miss}))
        return EXIT_NO_DESIGN
    if args.json:
        print(json.dumps({"best": result.best,
                          "feasible": result.feasible.to_dict(orient="records"),
                          "evaluated": result.evaluated}))
        return 0
    b = result.best
    print(f"best design   r0 = {b['radius_mm']:.4g} mm, h = {b['thickness_mm']:.4g} mm "
          f"({material.describe()})")
    print(f"              reaches {stroke:g} mm under {force:.4g} N at {b['pressure_kpa']:.4g} kPa "
          f"(budget {p_max:g}); p_min {b['p_min_kpa']:.4g} kPa; largest stretch "
          f"{b['max_stretch']:.3g} (limit {result.inputs['max_stretch']:g})")
    counts = result.table.reason.value_counts()
    print(f"evaluated     {result.evaluated} designs: " + ", ".join(
        f"{k} {int(v)}" for k, v in counts.items()) + "; every feasible one confirmed by a "
        "direct solve")
    return 0


# ---------------------------------------------------------------- figures
def cmd_figures(args):
    from controller.replay import run_replay
    from controller.scene import load_scene
    from membrane.data import scene_path
    from reports.figures import FIGURES, make_figures
    check_outputs(folder_outputs("--out", args.out, FIGURES) + [("--doc", args.doc, False)])
    summaries = {}
    for name in ("exp2_ideal", "exp2_paper", "exp2_closed_loop"):
        scene = load_scene(scene_path(f"{name}.toml"))
        if args.quick:
            scene["run"]["trials"] = 1
            scene["trajectory"]["trial_s"] = 20.0
        summaries[name] = run_replay(scene, log=lambda m: print(m, file=sys.stderr))[1]
    make_figures(args.out, args.doc, summaries, quick=args.quick)
    print(f"wrote {args.doc} and the figures in {args.out}")
    return 0


def cmd_bench(args):
    from reports.accuracy import OUTPUTS, report
    check_outputs(folder_outputs("--out", args.out, OUTPUTS))
    report(args.out, quick=args.quick)
    print(f"wrote {args.out}/report.md, solver_pareto.png, table_pareto.png")
    return 0


# ------------------------------------------------------------------ fit
def cmd_fit(args):
    from membrane.fitting import fit, read_data
    from membrane.io import atomic_write
    from membrane.materials import material_toml
    sets = [(kind, path) for kind in ("uniaxial", "equibiaxial", "planar", "inflation")
            for path in (getattr(args, kind) or [])]
    if not sets:
        raise UsageError("give at least one data set: --uniaxial, --equibiaxial, --planar or "
                         "--inflation CSV")
    if args.max_stretch is not None and not (math.isfinite(args.max_stretch)
                                             and args.max_stretch > 1.0):
        raise UsageError(f"--max-stretch {args.max_stretch!r}: must be a number > 1")
    if not 1 <= args.terms <= 3:
        raise UsageError(f"--terms {args.terms}: Ogden takes one to three terms")
    r0 = _positive(args, "radius_mm")
    h = _positive(args, "thickness_mm")
    outputs = [(flag, path, False) for flag, path in (("--out", args.out), ("--plot", args.plot))
               if path]
    check_outputs(outputs, inputs=[path for _, path in sets])
    data = [(kind, read_data(kind, path)) for kind, path in sets]
    result = fit(args.law, data, weighting=args.weighting, max_stretch=args.max_stretch,
                 terms=args.terms, geometry=(r0 * 1e-3, h * 1e-3))
    if args.out:
        note = (f"fitted by cli.py fit --law {args.law} ({args.weighting} weighting) to "
                + ", ".join(f"{k} {os.path.basename(p)}" for k, p in sets)
                + f"\nr2 = {result.r2:.6f}, rms = {result.rms_pa:.4g} Pa, {result.n_points} points")
        text = material_toml(result.material, note)
        atomic_write(args.out, lambda tmp: open(tmp, "w").write(text), suffix=".toml")
    if args.plot:
        from reports.fit_plot import plot_fit
        plot_fit(result, args.plot)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(f"law          {args.law}: {result.material.describe()}")
        for key, value in result.parameters.items():
            print(f"  {key:<10} {value:.6g} +- {result.stderr[key]:.3g}")
        print(f"fit          r2 = {result.r2:.6f}, rms = {result.rms_pa:.4g} Pa over "
              f"{result.n_points} points ({args.weighting} weighting)")
        for w in result.warnings:
            print(f"warning      {w}")
        if args.out:
            print(f"wrote        {args.out} (use it with --material-file)")
    return 0


def build_parser():
    parser = _Parser(prog="cli.py", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error, print the traceback")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="on an internal error, print the traceback")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add = sub.add_parser
    sub.add_parser = lambda *a, **k: _add(*a, parents=[common], **k)
    p = sub.add_parser("solve", help="one equilibrium from two of pressure, force, height",
                       description="Solve one equilibrium. Give exactly two of --pressure-kpa, "
                                   "--force-n (or --mass-g), --height-mm: (pressure, force) is "
                                   "load control, (height, force) finds the pressure, (height, "
                                   "pressure) the force on a plate held at that height.")
    p.add_argument("--pressure-kpa", type=float, help="inflation pressure p0")
    p.add_argument("--force-n", type=float, help="force F on the plate")
    p.add_argument("--mass-g", type=float, help="load mass m (F = m * 9.81 m/s^2)")
    p.add_argument("--height-mm", type=float, help="plate height h0")
    add_membrane_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--profile", metavar="FILE", help="write the deformed shape (.csv or .parquet)")
    p.add_argument("--profile-points", type=int, default=201, help="rows of --profile (201)")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("table", help="generate a dense lookup table (Parquet)",
                       description="Solve every node of a rectangular grid. --kind inverse "
                                   "(default): (h0, F) -> p0 over heights 0..--h-max-mm and "
                                   "forces 0..--f-max-n; --kind forward: (p0, F) -> h0 over "
                                   "pressures 0..--p-max-kpa.")
    p.add_argument("--kind", choices=("inverse", "forward"), default="inverse")
    p.add_argument("--h-max-mm", type=float, default=None, help="inverse: largest height (20)")
    p.add_argument("--h-count", type=int, default=None, help="inverse: heights (201)")
    p.add_argument("--p-max-kpa", type=float, default=None,
                   help="forward: largest pressure (15)")
    p.add_argument("--p-count", type=int, default=None, help="forward: pressures (151)")
    p.add_argument("--allow-large", action="store_true",
                   help="allow more than 20 million nodes (memory is still checked)")
    p.add_argument("--f-max-n", type=float, default=4.0, help="largest force (4)")
    p.add_argument("--f-count", type=int, default=161, help="forces (161)")
    p.add_argument("--f-grading", choices=("quadratic", "uniform"), default="quadratic",
                   help="force nodes: quadratic, F_k = F_max (k/(n-1))^2, dense towards 0 "
                        "(default), or uniform")
    p.add_argument("--out", metavar="FILE", help="output (default tables/default.parquet)")
    p.add_argument("--nondim", action="store_true",
                   help="store P = p r0/(2 h C1), F/(2 h C1 r0), h0/r0 (one C2/C1 serves all)")
    p.add_argument("--workers", type=int, default=None, help="threads (default: all cores)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint folder")
    p.add_argument("--checkpoint", metavar="DIR", help="checkpoint folder (default FILE.chunks)")
    p.add_argument("--chunk-columns", type=int, default=8, help="force columns per chunk (8)")
    add_membrane_options(p)
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("regulator-sim", help="run a simulated K8P regulator on a port",
                       description="Serve a simulated Camozzi K8P behind the serial bridge "
                                   "protocol. Prints the port as the first line of standard "
                                   "output, then serves until interrupted.")
    from controller.regulator_sim import add_arguments
    add_arguments(p)
    p.set_defaults(func=cmd_regulator_sim)

    p = sub.add_parser("stream", help="stream force-control setpoints to a regulator",
                       description="Stream p0 = f(h0(t), F) to a regulator at a fixed rate, "
                                   "read the pressure back, log every tick.")
    p.add_argument("--port", required=True, help="serial device, pty path or pyserial URL")
    p.add_argument("--protocol", choices=("ascii", "modbus"), default="ascii",
                   help="ascii (the serial bridge, default) or modbus (Modbus RTU to an "
                        "analogue-output module driving the K8P)")
    p.add_argument("--unit-id", type=int, help="modbus: the module's unit id (the profile's)")
    p.add_argument("--device-profile", metavar="FILE.toml",
                   help="modbus: the module's register map (default devices/generic_ao.toml)")
    p.add_argument("--force-n", type=float, help="force to hold")
    p.add_argument("--heights", metavar="FILE", help="CSV with t_s, height_mm")
    p.add_argument("--scene", metavar="FILE", help="or a replay scene: one trial of its "
                                                   "trajectory (and its first target force)")
    p.add_argument("--log", metavar="FILE.parquet", help="tick log (Parquet)")
    p.add_argument("--rate-hz", type=float, default=100.0, help="control rate (100, max 1000)")
    p.add_argument("--table", default=None, help="(h0, F) table (default tables/default.parquet)")
    p.add_argument("--ceiling-kpa", type=float, default=20.0, help="safety ceiling (20)")
    p.add_argument("--rate-limit-kpa-s", type=float, default=None, help="setpoint rate limit")
    p.add_argument("--timeout-ms", type=float, default=50.0, help="reply timeout (50)")
    p.add_argument("--retries", type=int, default=2, help="retries per request (2)")
    p.add_argument("--clamp", action="store_true",
                   help="clamp heights outside the table (logged) instead of refusing")
    p.add_argument("--allow-long", action="store_true",
                   help="allow a trajectory longer than 24 h (memory is still checked)")
    p.set_defaults(func=cmd_stream)

    p = sub.add_parser("replay", help="replay the paper's Experiment 2 from a scene",
                       description="Replay Experiment 2 (open-loop force control) from a TOML "
                                   "scene; with no arguments, scenes/exp2_paper.toml.")
    p.add_argument("--scene", metavar="FILE", help="scene (default scenes/exp2_paper.toml)")
    p.add_argument("--out", metavar="DIR", help="output folder (default out/<scene name>)")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("stack", help="a stack of actuators under one pressure (Exp. 3)")
    p.add_argument("--masses-g", required=True, help="load on each stage from the top, e.g. "
                                                     "200,220,240")
    p.add_argument("--pressure-kpa", type=float, help="the pressure in every stage")
    p.add_argument("--json", action="store_true", help="one JSON object")
    add_membrane_options(p)
    p.set_defaults(func=cmd_stack)

    p = sub.add_parser("crosscheck", help="the same state by a solid FE model (felupe, "
                       "optional: pip install -e \".[fe]\")")
    p.add_argument("--pressure-kpa", type=float, help="inflation pressure p0")
    p.add_argument("--force-n", type=float, help="force F on the plate")
    p.add_argument("--mass-g", type=float, help="load mass m (F = m * 9.81 m/s^2)")
    p.add_argument("--elements-through-thickness", type=int, default=8,
                   help="quad9 elements through the sheet (8); the check also solves half")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_membrane_options(p)
    p.set_defaults(func=cmd_crosscheck)

    p = sub.add_parser("design", help="the membrane (radius, thickness) for a load, a "
                       "stroke and a pressure budget")
    p.add_argument("--force-n", type=float, help="the load F")
    p.add_argument("--mass-g", type=float, help="or its mass m (F = m * 9.81 m/s^2)")
    p.add_argument("--stroke-mm", type=float, help="the height the load must be lifted by")
    p.add_argument("--p-max-kpa", type=float, help="the pressure budget (the regulator's)")
    p.add_argument("--radius-mm-range", metavar="A,B", help="candidate radii (5,50)")
    p.add_argument("--thickness-mm-range", metavar="A,B", help="candidate thicknesses (0.5,5)")
    p.add_argument("--max-stretch", type=float, default=None,
                   help="largest principal stretch allowed anywhere in the sheet (3, assumed: "
                        "docs/design.md)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="the design space, by reason")
    g = p.add_argument_group("material (default: the paper's Ecoflex 00-50)")
    g.add_argument("--c1", type=float, default=None, help="Mooney-Rivlin C1 in Pa (8045)")
    g.add_argument("--c2", type=float, default=None, help="Mooney-Rivlin C2 in Pa (5015)")
    g.add_argument("--material", metavar="SPEC", default=None, help="any law (as for solve)")
    g.add_argument("--material-file", metavar="FILE.toml", default=None,
                   help="a [material] table (as cli.py fit --out writes)")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("figures", help="the paper's figures and docs/validation.md")
    p.add_argument("--out", default="docs/figures", help="figure folder (docs/figures)")
    p.add_argument("--doc", default="docs/validation.md", help="report (docs/validation.md)")
    p.add_argument("--quick", action="store_true", help="coarser curves, short replays")
    p.set_defaults(func=cmd_figures)

    p = sub.add_parser("bench", help="what accuracy costs in time (report folder)")
    p.add_argument("what", choices=("accuracy",))
    p.add_argument("--out", default="out/bench-accuracy", help="report folder")
    p.add_argument("--quick", action="store_true", help="fewer tolerances and densities")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("fit", help="material constants from your own test data",
                       description="Fit a material law to tensile-test data (CSV columns "
                                   "stretch,stress_pa; nominal stress) and/or inflation data "
                                   "(CSV columns pressure_pa,force_n,height_m of the membrane "
                                   "given by --radius-mm/--thickness-mm).")
    p.add_argument("--law", required=True,
                   choices=("mooney-rivlin", "neo-hookean", "gent", "yeoh", "ogden"))
    for kind, what in (("uniaxial", "uniaxial tension"), ("equibiaxial", "equibiaxial tension"),
                       ("planar", "planar tension (pure shear)")):
        p.add_argument(f"--{kind}", metavar="CSV", action="append",
                       help=f"{what}: columns stretch,stress_pa (repeatable)")
    p.add_argument("--inflation", metavar="CSV", action="append",
                   help="inflation of the membrane: columns pressure_pa,force_n,height_m")
    p.add_argument("--weighting", choices=("relative", "absolute"), default="relative",
                   help="residuals relative to the data (default: small strains count) or in Pa")
    p.add_argument("--max-stretch", type=float, help="fit test points up to this stretch only")
    p.add_argument("--terms", type=int, default=2, help="Ogden terms, 1 to 3 (2)")
    g = p.add_argument_group("membrane of the inflation data")
    g.add_argument("--radius-mm", type=float, default=15.0, help="clamp radius r0 (15)")
    g.add_argument("--thickness-mm", type=float, default=2.0, help="thickness h (2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE.toml", help="write a material file (--material-file)")
    p.add_argument("--plot", metavar="FILE.png", help="data and fit per data set")
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser("table-info", help="print and check a table's metadata")
    p.add_argument("file")
    p.add_argument("--json", action="store_true", help="the metadata as JSON")
    p.set_defaults(func=cmd_table_info)
    return parser


def _on_sigterm(signum, frame):
    from controller.errors import Terminated  # every `finally` runs: vents, logs, children
    from controller.loop import note_signal
    note_signal(Terminated)  # raised again at the next tick if this raise is lost
    raise Terminated()


def _on_sigint(signum, frame):
    from controller.loop import note_signal
    note_signal(KeyboardInterrupt)  # raised again at the next tick if this raise is lost
    raise KeyboardInterrupt


def _clear_signal():
    from controller.loop import note_signal
    note_signal(None)


def main(argv=None):
    args = build_parser().parse_args(argv)
    from controller.errors import ControllerError, ProtocolError, Terminated
    from membrane import MembraneError
    name = f"cli.py {args.command}"
    if args.command != "regulator-sim":  # the simulator sets its own
        signal.signal(signal.SIGTERM, _on_sigterm)
        signal.signal(signal.SIGINT, _on_sigint)
    try:
        try:
            return args.func(args)
        except (DeviceFault, ProtocolError) as exc:
            print(f"{name}: device fault: {exc}", file=sys.stderr)
            return EXIT_DEVICE
        except (UsageError, MembraneError, OSError) as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except ControllerError as exc:
            if isinstance(exc, ValueError):
                print(f"{name}: error: {exc}", file=sys.stderr)
                return EXIT_USAGE
            print(f"{name}: device fault: {exc}", file=sys.stderr)
            return EXIT_DEVICE
        except Terminated:
            print(f"{name}: terminated (SIGTERM)", file=sys.stderr)
            return EXIT_SIGTERM
        except KeyboardInterrupt:
            print(f"{name}: interrupted (Ctrl-C)", file=sys.stderr)
            return EXIT_SIGINT
        except Exception as exc:  # the last guard: one line, the traceback only on request
            if getattr(args, "debug", False):
                traceback.print_exc()
            print(f"{name}: internal error: {type(exc).__name__}: {exc}"
                  + ("" if getattr(args, "debug", False) else " (--debug shows the traceback)"),
                  file=sys.stderr)
            return EXIT_INTERNAL
    finally:
        _clear_signal()  # a signal handled here is not pending for a later loop


if __name__ == "__main__":
    sys.exit(main())
