"""Option groups and validators every command shares.

Options carry their unit in the name; a value is checked where it is read,
and a bad one raises UsageError naming the flag and the value. Nothing here
imports the model at module level: building the parser stays cheap.
"""
import argparse
import math
import os
import sys

from .data_files import data_file
from .errors import UsageError

ECOFLEX_00_50 = "the paper's Ecoflex 00-50: C1 = 8045 Pa, C2 = 5015 Pa"
RTOL_BOUNDS = (1e-14, 1e-3)


class HelpFormatter(argparse.HelpFormatter):
    """Descriptions wrap; examples (text of several lines) keep their lines;
    every option with a default says it the same way, "(default: X)" (an
    option whose default depends on others says so in its own help, in the
    same form)."""

    def _fill_text(self, text, width, indent):
        if "\n" in text:
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if ("(default" in text or not action.option_strings or default is None
                or default is False or default is argparse.SUPPRESS):
            return text
        return f"{text} (default: {default:g})" if isinstance(default, float) \
            else f"{text} (default: {default})"


def flag(name):
    return "--" + name.replace("_", "-")


def number(args, name, positive=False, bounds=None):
    """The option's value checked finite and >= 0 (> 0 if positive, inside
    bounds if given); None if the option was not given."""
    value = getattr(args, name)
    if value is None:
        return None
    if not math.isfinite(value) or value < 0.0:
        raise UsageError(f"{flag(name)} {value!r}: must be a finite number >= 0")
    if positive and value == 0.0:
        raise UsageError(f"{flag(name)} {value!r}: must be > 0")
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise UsageError(f"{flag(name)} {value!r}: must lie in [{bounds[0]:g}, {bounds[1]:g}]")
    return value


def integer(args, name, lo, hi, what=""):
    """The integer option checked inside [lo, hi] (None if not given)."""
    value = getattr(args, name)
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"{flag(name)} {value}: {what or f'must be {lo} to {hi}'}")
    return value


def add_json(p, what="print one JSON object"):
    p.add_argument("--json", action="store_true", help=what)


def add_load(p, pressure=True, height=False, force_help="force F on the plate"):
    """--pressure-kpa, --force-n or --mass-g, and --height-mm."""
    if pressure:
        p.add_argument("--pressure-kpa", type=float, help="inflation pressure p0")
    p.add_argument("--force-n", type=float, help=force_help)
    p.add_argument("--mass-g", type=float, help="or the load's mass m (F = m * 9.81 m/s^2)")
    if height:
        p.add_argument("--height-mm", type=float, help="plate height h0")


def force_from_args(args, required=True):
    """The load in N from --force-n or --mass-g (at most one of them)."""
    force, mass = number(args, "force_n"), number(args, "mass_g")
    if force is not None and mass is not None:
        raise UsageError("give --force-n or --mass-g, not both")
    if mass is not None:
        from membrane import GRAVITY
        return mass * 1e-3 * GRAVITY
    if force is None and required:
        raise UsageError("give --force-n or --mass-g")
    return force


class LawNames:
    """The registered material laws' names as argparse choices, read from the
    registry only when argparse asks (a value to check, a usage line to
    print): building the parser imports no law."""

    def _names(self):
        from membrane.materials import law_names
        return law_names()

    def __contains__(self, name):
        return name in self._names()

    def __iter__(self):
        return iter(self._names())


def add_material_options(p, title=f"material (default: {ECOFLEX_00_50})"):
    g = p.add_argument_group(title)
    g.add_argument("--c1", type=float, default=None, help="Mooney-Rivlin C1 in Pa (default: 8045)")
    g.add_argument("--c2", type=float, default=None, help="Mooney-Rivlin C2 in Pa (default: 5015)")
    g.add_argument("--material", metavar="SPEC", default=None,
                   help="any registered law as LAW:KEY=VALUE,..., moduli in Pa, e.g. "
                        "gent:mu=14332,jm=50 (docs/cli.md lists the laws and their keys)")
    g.add_argument("--material-file", metavar="FILE.toml", default=None,
                   type=data_file("examples"),
                   help="a [material] table with law = \"...\" and the same keys (what fit "
                        "--out writes)")
    return g


def add_membrane_options(p, contact=True):
    """The membrane's size, material, solver tolerance and (optionally) contact law."""
    g = p.add_argument_group("membrane (default: the paper's: r0 = 15 mm, h = 2 mm)")
    g.add_argument("--radius-mm", type=float, default=15.0, help="clamp radius r0")
    g.add_argument("--thickness-mm", type=float, default=2.0, help="thickness h")
    g.add_argument("--rtol", type=float, default=None,
                   help="RK45 relative tolerance (default: 1e-9)")
    add_material_options(p)
    if not contact:
        return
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
    from membrane.materials import (ECOFLEX_00_50_C1, ECOFLEX_00_50_C2, check_stable,
                                    parse_material, read_material_file)
    spec, path = args.material, args.material_file
    given = [f for f, v in (("--material", spec), ("--material-file", path), ("--c1", args.c1),
                            ("--c2", args.c2)) if v is not None]
    if spec is not None or path is not None:
        if len(given) > 1:
            raise UsageError(f"give one of --material, --material-file or --c1/--c2, not "
                             f"{' and '.join(given)}")
        try:
            return check_stable(read_material_file(path) if spec is None else parse_material(spec))
        except MembraneError as exc:
            raise UsageError(f"{given[0]}: {exc}") from None
    c1 = ECOFLEX_00_50_C1 if args.c1 is None else number(args, "c1", positive=True)
    c2 = ECOFLEX_00_50_C2 if args.c2 is None else number(args, "c2")
    return MooneyRivlin(c1, c2)


def contact_from_args(args, r0_mm):
    """--friction MU --sliding SENSE, or --bonded-disc-mm R, or the frictionless plate."""
    from membrane import BondedDisc, Frictionless, SlidingFriction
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
    r0 = number(args, "radius_mm", positive=True)
    h = number(args, "thickness_mm", positive=True)
    material = material_from_args(args)
    contact = contact_from_args(args, r0) if hasattr(args, "friction") else None
    rtol = DEFAULT_RTOL if args.rtol is None else args.rtol
    if not (math.isfinite(rtol) and RTOL_BOUNDS[0] <= rtol <= RTOL_BOUNDS[1]):
        raise UsageError(f"--rtol {rtol!r}: must lie in [{RTOL_BOUNDS[0]:g}, {RTOL_BOUNDS[1]:g}]")
    announce_compile(args, material, contact, r0 * 1e-3)
    return Membrane(r0 * 1e-3, h * 1e-3, material, rtol=rtol, contact=contact)


def announce_compile(args, material, contact=None, radius=0.015):
    """One line on stderr when the solver's kernels for this material and
    contact law are not compiled for this processor yet (a new install, a
    new law): the wait that follows is said, once. The estimate is the
    command's (COMPILE_S: benchmarks/startup.py, on 2 cores)."""
    from membrane.compiled import solver_cached
    if not solver_cached(material, contact, radius):
        print(f"{args.prog_name}: compiling the solver for this processor, once: about "
              f"{args.compile_s:g} s", file=sys.stderr, flush=True)


def add_link_options(p):
    """--protocol, and the Modbus module's --device-profile and --unit-id."""
    from controller.link.protocols import PROTOCOLS, info
    p.add_argument("--protocol", choices=tuple(PROTOCOLS), default="ascii",
                   help="; ".join(f"{name}: {info(name).summary}" for name in PROTOCOLS))
    p.add_argument("--device-profile", metavar="FILE.toml", type=data_file("devices"),
                   help="modbus: the module's register map (default: devices/generic_ao.toml)")
    p.add_argument("--unit-id", type=int, help="modbus: the module's unit id (default: the "
                                               "profile's)")


def sensors_protocol(args, what, sensors="the sensors"):
    """Refuse ``what`` (an option) unless --protocol's devices carry ``sensors``."""
    from controller.link.protocols import info, with_sensors
    if not info(args.protocol).sensors:
        where = " or ".join(f"{info(n).device} (--protocol {n})" for n in with_sensors())
        raise UsageError(f"{what}: {sensors} are on {where}")


def device_profile_from_args(args):
    """(register map path or None, unit id or None) of --protocol modbus;
    the map checked (the shipped one if none is named)."""
    from controller.link.protocols import PROTOCOLS, info
    if "device_profile" not in info(args.protocol).options:
        if args.unit_id is not None or args.device_profile:
            takes = [n for n in PROTOCOLS if "device_profile" in info(n).options]
            raise UsageError("--unit-id and --device-profile are for --protocol "
                             f"{' or '.join(takes)}")
        return None, None
    from controller.errors import InvalidSetting
    from controller.link.register_map import profile_for_options
    from membrane_actuator.shipped import device_profile_path
    path = device_profile_path(args.device_profile)
    try:
        profile_for_options(path, args.unit_id)
    except InvalidSetting as exc:
        raise UsageError(str(exc)) from None
    return path, args.unit_id


def regulator_effects(text):
    """The --effects comma list, each a known regulator effect."""
    from controller.link.sim.regulator import ALL_EFFECTS
    effects = tuple(e for e in text.split(",") if e)
    unknown = set(effects) - set(ALL_EFFECTS)
    if unknown:
        raise UsageError(f"--effects {text!r}: unknown {sorted(unknown)}; known: "
                         f"{','.join(ALL_EFFECTS)}")
    return effects


def ends_with(flag_name, path, *extensions):
    """Refuse an output path whose extension is not one of extensions."""
    if path and not path.lower().endswith(extensions):
        raise UsageError(f"{flag_name} {path!r}: the file must end in {' or '.join(extensions)}")
    return path


# ------------------------------------------------------------------ outputs
def _nearest_existing(path):
    folder = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    return folder


def _same_file(a, b):
    return os.path.realpath(a) == os.path.realpath(b) or (
        os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b))


def check_outputs(outputs, inputs=()):
    """Refuse, before any work starts, an output that would overwrite an
    input, or that cannot be written. outputs: (flag, path, is_folder)."""
    inputs = [p for p in inputs if p]
    for name, path, is_folder in outputs:
        for given in inputs:
            if _same_file(given, path):
                raise UsageError(f"{name} {path!r} is also an input ({given!r}): refusing to "
                                 "overwrite it")
        if os.path.exists(path):
            if os.path.isdir(path) != is_folder:
                kind = "a folder" if os.path.isdir(path) else "a file"
                raise UsageError(f"{name} {path!r}: is {kind}")
            if not os.access(path, os.W_OK | (os.X_OK if is_folder else 0)):
                raise UsageError(f"{name} {path!r}: cannot be written (no permission)")
            continue
        parent = _nearest_existing(path)
        if not os.path.isdir(parent):
            raise UsageError(f"{name} {path!r}: cannot be written ({parent!r} is a file, "
                             "not a folder)")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise UsageError(f"{name} {path!r}: cannot be written (no permission in "
                             f"{parent!r})")


def folder_outputs(name, folder, files):
    """The files a folder output will hold, for check_outputs."""
    return [(name, folder, True)] + [(name, os.path.join(folder, f), False) for f in files]
