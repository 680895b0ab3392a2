"""Where the shipped data and the user's own data live.

Where the shipped data (the default table, the scenes, the device profiles) and the user's own data
live. The lower floors never guess a file: they take paths, and the commands and reports resolve
them here.

In a checkout (an editable install included) the data are the folders
``tables/``, ``scenes/``, ``examples/`` and ``devices/`` beside the packages. An installed
wheel carries them as package data under ``membrane_actuator/data/``. No command writes a
shipped file. The default table is the shipped one unless the user sets their own with
``table --as-default``, which writes it to the per-user data folder,
``$MEMBRANE_ACTUATOR_DATA`` if set, else ``$XDG_DATA_HOME/membrane-actuator``
(``~/.local/share/membrane-actuator``); that file, where it exists, is then every command's
default, in a checkout and from a wheel alike (``table-info default`` and ``data`` say which
is in use and where).
"""
import os

SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE_DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
DEFAULT_TABLE_NAME = "default.parquet"
DEFAULT_SCENE_NAME = "exp2_paper.toml"
DEFAULT_DEVICE_PROFILE = "generic_ao.toml"
# what ships, by folder, and the extensions a name may leave out
KINDS = {"scenes": (".toml",), "tables": (".parquet",), "examples": (".csv", ".toml"),
         "devices": (".toml",)}
# a line for the files whose own first lines do not describe them
DESCRIPTIONS = {
    "default.parquet": "the controller's table: (h0, F) -> p for the paper's Ecoflex 00-50 "
                       "membrane, 0-20 mm x 0-4 N, 201 x 161 nodes",
    "ecoflex0030_gent.toml": "Ecoflex 00-30 in Gent's form, fitted to ecoflex0030_uniaxial: "
                             "a --material-file",
    "exp2_heights.csv": "Experiment 2's plate trajectory, 5 -> 15 -> 5 mm (t_s, height_mm), "
                        "for stream --heights",
    "gripper3_grasp.csv": "a three-finger grasp: each finger's target force and plate height "
                          "over 8 s, for stream --array's --schedule",
}


def is_checkout():
    """Return True when running from the source tree (not from an installed wheel)."""
    return os.path.exists(os.path.join(SOURCE_ROOT, "pyproject.toml"))


def shipped(kind: str, name: str = ""):
    """Path of a shipped data file (kind: a key of KINDS)."""
    base = SOURCE_ROOT if is_checkout() else PACKAGE_DATA
    return os.path.join(base, kind, name)


def user_data_dir():
    """Give the per-user data folder ($MEMBRANE_ACTUATOR_DATA, else XDG's)."""
    explicit = os.environ.get("MEMBRANE_ACTUATOR_DATA")
    if explicit:
        return explicit
    xdg = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                          "share")
    return os.path.join(xdg, "membrane-actuator")


def is_shipped(path) -> bool:
    """Return True if ``path`` is, or lies in, one of the shipped data folders.

    (Or inside the installed package.) No command writes there.
    """
    real = os.path.realpath(os.path.abspath(path))
    roots = [os.path.realpath(shipped(kind)) for kind in KINDS]
    roots.append(os.path.realpath(os.path.dirname(os.path.abspath(__file__))))
    return any(real == root or real.startswith(root + os.sep) for root in roots)


def inside_installation(path):
    """Return True if path lies inside the installed package's own files, where nothing may be written."""
    if is_checkout():
        return False
    here = os.path.realpath(PACKAGE_DATA)
    return os.path.realpath(os.path.abspath(path)).startswith(here + os.sep)


def user_default_table() -> str:
    """Return where ``table --as-default`` writes the user's own default table."""
    return os.path.join(user_data_dir(), DEFAULT_TABLE_NAME)


def default_table_path() -> str:
    """Return the table the controller uses when none is named.

    The user's own (``table --as-default``) where it exists, else the shipped one.
    """
    mine = user_default_table()
    if os.path.exists(mine):
        return mine
    return shipped("tables", DEFAULT_TABLE_NAME)


def default_table_origin(path: str) -> str | None:
    """Say which default table ``path`` is: "shipped", "user" (``--as-default``) or None."""
    real = os.path.realpath(path)
    if real == os.path.realpath(shipped("tables", DEFAULT_TABLE_NAME)):
        return "shipped"
    if real == os.path.realpath(user_default_table()):
        return "user"
    return None


def writable(path):
    """Give ``path``, or for a path inside the installation the user data folder's.

    Path itself, or for a path inside the installation the same file name in the user data
    folder.
    """
    if inside_installation(path):
        return os.path.join(user_data_dir(), os.path.basename(path))
    return path


def scene_path(name: str):
    """Give the path of scene ``name`` (a shipped scene's name, or a path)."""
    return shipped("scenes", name)


def device_profile_path(path=None):
    """path, or the shipped generic module's register map."""
    return path or shipped("devices", DEFAULT_DEVICE_PROFILE)


def default_table(membrane=None, log=print):
    """Return the default table's path, made first if it is missing.

    Return the default table's path, made first if it is missing (a checkout whose
    tables/default.parquet was removed): for membrane (default: the paper's), written where the
    user's data go, never into an installation.
    """
    path = default_table_path()
    if not os.path.exists(path):
        from membrane import Membrane
        from membrane import tables as tb
        path = writable(path)
        log(f"making the default table {path} first (the table command)")
        frame, spec, seconds, _ = tb.generate(membrane or Membrane())
        tb.write_table(frame, spec, path, seconds)
    return path


def find(value, *kinds):
    """Return a data file the user named.

    Value itself where a file of that path exists; else, for a bare name (``exp2_ideal``,
    ``exp2_ideal.toml``) or a path under a kind's own folder as the docs write them
    (``scenes/exp2_ideal.toml``), the shipped file of that name among kinds; else value
    unchanged, for the reader to say it does not exist.
    """
    if value is None or os.path.exists(value):
        return value
    folder, base = os.path.split(os.path.normpath(str(value)))
    stem, ext = os.path.splitext(base)
    for kind in kinds:
        if folder not in ("", kind):
            continue
        for suffix in KINDS[kind]:
            if ext not in ("", suffix):
                continue
            name = stem + suffix
            path = default_table_path() if (kind, name) == ("tables", DEFAULT_TABLE_NAME) \
                else shipped(kind, name)
            if os.path.isfile(path):
                return path
    return value


def describe(path):
    """One line about a shipped file: its leading comment's first sentence."""
    name = os.path.basename(path)
    if name in DESCRIPTIONS:
        return DESCRIPTIONS[name]
    words = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            words += line.lstrip("#").split()
    text = " ".join(words)
    if ". " in text:
        text = text[:text.index(". ")]
    text = text.rstrip(".")
    return text if len(text) <= 90 else text[:87].rsplit(" ", 1)[0] + " ..."


def listing():
    """[(kind, name, path)] of every shipped data file, by kind and name."""
    rows = []
    for kind, suffixes in KINDS.items():
        folder = shipped(kind)
        names = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
        rows += [(kind, os.path.splitext(n)[0], os.path.join(folder, n)) for n in names
                 if n.endswith(suffixes)]
    return rows
