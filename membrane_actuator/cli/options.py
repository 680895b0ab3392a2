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


class RenamedOption(argparse.Action):
    """An option's old name, kept for one release: its value goes to the new name's.

    Converted by ``scale`` (a unit that changed, Pa to kPa), with a notice on stderr; the
    old name is not in ``--help``.
    """

    def __init__(self, option_strings, dest, new: str = "", scale: float = 1.0, **kw) -> None:
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kw)
        self.new, self.scale = new, scale

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        """Store ``values`` under the new name's destination, saying so."""
        print(f"{parser.prog}: {option_string} is the old name of {self.new} and goes in the "
              f"next release" + (f" (in {self.new}'s unit: x {self.scale:g})"
                                 if self.scale != 1.0 else ""), file=sys.stderr)
        setattr(namespace, self.dest, values * self.scale if self.scale != 1.0 else values)


def add_renamed(p: argparse.ArgumentParser, old: str, new: str, scale: float = 1.0,
                type=float) -> None:
    """Keep ``old`` working as ``new`` (whose destination it fills) for one release."""
    dest = new.lstrip("-").replace("-", "_")
    p.add_argument(old, dest=dest, action=RenamedOption, new=new, scale=scale, type=type)


class HelpFormatter(argparse.HelpFormatter):
    """Descriptions wrap.

    Examples (text of several lines) keep their lines; every option with a default says it the
    same way, "(default: X)" (an option whose default depends on others says so in its own
    help, in the same form).
    """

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


def flag(name: str):
    """Give the command-line flag of an argparse dest ``name``."""
    return "--" + name.replace("_", "-")


def number(args: argparse.Namespace, name: str, positive: bool = False, bounds=None):
    """Return the option's value checked finite and >= 0 (> 0 if positive, inside bounds if given).

    None if the option was not given.
    """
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


def integer(args: argparse.Namespace, name: str, lo, hi, what: str = ""):
    """Return the integer option checked inside [lo, hi] (None if not given)."""
    value = getattr(args, name)
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"{flag(name)} {value}: {what or f'must be {lo} to {hi}'}")
    return value


def add_json(p: argparse.ArgumentParser, what: str = "print one JSON object") -> None:
    """Add --json to ``p``: ``what`` it prints."""
    p.add_argument("--json", action="store_true", help=what)


def add_load(p: argparse.ArgumentParser, pressure: bool = True, height: bool = False,
             force_help: str = "force F on the plate") -> None:
    """--pressure-kpa, --force-n or --mass-g, and --height-mm."""
    if pressure:
        p.add_argument("--pressure-kpa", type=float, help="inflation pressure p0")
    p.add_argument("--force-n", type=float, help=force_help)
    p.add_argument("--mass-g", type=float, help="or the load's mass m (F = m * 9.80665 m/s^2, standard gravity)")
    if height:
        p.add_argument("--height-mm", type=float,
                       help="h0, the sheet's mid-surface under the plate (the output's plate "
                            "height is the plate's face)")


def force_from_args(args: argparse.Namespace, required: bool = True):
    """Return the load in N from --force-n or --mass-g (at most one of them)."""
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
    """The registered material laws' names as argparse choices.

    Read from the registry only when argparse asks (a value to check, a usage line to print):
    building the parser imports no law.
    """

    def _names(self):
        from membrane.materials import law_names
        return law_names()

    def __contains__(self, name: str) -> bool:
        """Say whether ``name`` is a registered law."""
        return name in self._names()

    def __iter__(self):
        """Iterate over the registered laws' names."""
        return iter(self._names())


def add_material_options(p: argparse.ArgumentParser,
                         title: str = f"material (default: {ECOFLEX_00_50})"):
    """Add the material's options to ``p`` under ``title``."""
    g = p.add_argument_group(title)
    g.add_argument("--c1", type=float, default=None, help="Mooney-Rivlin C1 in Pa (default: 8045)")
    g.add_argument("--c2", type=float, default=None, help="Mooney-Rivlin C2 in Pa (default: 5015)")
    g.add_argument("--material", metavar="SPEC", default=None,
                   help="any registered law as LAW:KEY=VALUE,..., moduli in Pa, e.g. "
                        "gent:mu=14332,jm=50 (docs/cli.md lists the laws and their keys; "
                        "default: the paper's Mooney-Rivlin, --c1 and --c2)")
    g.add_argument("--material-file", metavar="FILE.toml", default=None,
                   type=data_file("examples"),
                   help="a [material] table with law = \"...\" and the same keys (what fit "
                        "--out writes)")
    return g


def add_membrane_options(p: argparse.ArgumentParser, contact: bool = True) -> None:
    """Add the membrane's options: size, material, solver tolerance and (optionally) contact law."""
    g = p.add_argument_group("membrane (default: the paper's: r0 = 15 mm, h = 2 mm)")
    g.add_argument("--radius-mm", type=float, default=15.0, help="clamp radius r0")
    g.add_argument("--thickness-mm", type=float, default=2.0, help="thickness h")
    g.add_argument("--rtol", type=float, default=None,
                   help="RK45 relative tolerance (default: 1e-9)")
    add_material_options(p)
    if not contact:
        return
    from membrane.contact import CONTACTS
    c = p.add_argument_group("contact (default: a frictionless plate)")
    for law in CONTACTS.values():  # each law's own options
        for f in law.flags:
            c.add_argument(f.name, metavar=f.metavar, type=f.kind, default=None,
                           choices=f.choices or None, help=f.help)


def material_from_args(args: argparse.Namespace):
    """--material SPEC or --material-file FILE (any registered law).

    Or Mooney-Rivlin from --c1/--c2.
    """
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


def _flag_dest(name):
    return name.lstrip("-").replace("-", "_")


def contact_from_args(args: argparse.Namespace, r0_mm: float):
    """Return the contact law whose options were given (each law's ``flags``), or the frictionless plate."""
    from membrane import Frictionless, MembraneError
    from membrane.contact import CONTACTS
    chosen = {}
    for law in CONTACTS.values():
        given = {f.name: getattr(args, _flag_dest(f.name)) for f in law.flags}
        given = {k: v for k, v in given.items() if v is not None}
        if given:
            chosen[law] = given
    if len(chosen) > 1:
        names = " or ".join("/".join(f.name for f in law.flags) for law in chosen)
        raise UsageError(f"give {names}, not both (one contact law at a time)")
    if not chosen:
        return Frictionless()
    (law, given), = chosen.items()
    try:
        return law.from_flags(given, r0_mm * 1e-3)
    except MembraneError as exc:
        raise UsageError(str(exc)) from None


def membrane_from_args(args: argparse.Namespace):
    """Give the Membrane of the parsed ``args``, every value checked."""
    from membrane import DEFAULT_RTOL, Membrane
    r0 = number(args, "radius_mm", positive=True)
    h = number(args, "thickness_mm", positive=True)
    material = material_from_args(args)
    contact = contact_from_args(args, r0) if hasattr(args, "sliding") else None
    rtol = DEFAULT_RTOL if args.rtol is None else args.rtol
    if not (math.isfinite(rtol) and RTOL_BOUNDS[0] <= rtol <= RTOL_BOUNDS[1]):
        raise UsageError(f"--rtol {rtol!r}: must lie in [{RTOL_BOUNDS[0]:g}, {RTOL_BOUNDS[1]:g}]")
    return Membrane(r0 * 1e-3, h * 1e-3, material, rtol=rtol, contact=contact)


def ends_with(flag_name: str, path, *extensions):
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
    """Refuse, before any work starts, an output that would overwrite an input.

    Or that cannot be written. outputs: (flag, path, is_folder).
    """
    from membrane_actuator.data_paths import is_shipped
    inputs = [p for p in inputs if p]
    for name, path, is_folder in outputs:
        if is_shipped(path):
            raise UsageError(f"{name} {path!r}: lies among the files the package ships, which "
                             "no command writes (name a file elsewhere)")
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


def folder_outputs(name: str, folder, files):
    """Return the files a folder output will hold, for check_outputs."""
    return [(name, folder, True)] + [(name, os.path.join(folder, f), False) for f in files]
