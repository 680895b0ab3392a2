"""Where the shipped data (the default table, the scenes, the device
profiles) and the user's own data live. The lower floors never guess a
file: they take paths, and the commands and reports resolve them here.

In a checkout (an editable install included) the data are the folders
``tables/``, ``scenes/`` and ``devices/`` beside the packages. An installed
wheel carries them as package data under ``membrane_actuator/data/`` and
never writes there: what the package makes for the user (a regenerated default table)
goes to the per-user data folder, ``$MEMBRANE_ACTUATOR_DATA`` if set, else
``$XDG_DATA_HOME/membrane-actuator`` (``~/.local/share/membrane-actuator``),
which is also searched first for the default table.
"""
import os

SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE_DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
DEFAULT_TABLE_NAME = "default.parquet"
DEFAULT_SCENE_NAME = "exp2_paper.toml"
DEFAULT_DEVICE_PROFILE = "generic_ao.toml"


def is_checkout():
    """True when running from the source tree (not from an installed wheel)."""
    return os.path.exists(os.path.join(SOURCE_ROOT, "pyproject.toml"))


def shipped(kind, name=""):
    """Path of a shipped data file (kind: 'tables', 'scenes' or 'devices')."""
    base = SOURCE_ROOT if is_checkout() else PACKAGE_DATA
    return os.path.join(base, kind, name)


def user_data_dir():
    explicit = os.environ.get("MEMBRANE_ACTUATOR_DATA")
    if explicit:
        return explicit
    xdg = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                          "share")
    return os.path.join(xdg, "membrane-actuator")


def inside_installation(path):
    """True if path lies inside the installed package's own files, where
    nothing may be written."""
    if is_checkout():
        return False
    here = os.path.realpath(PACKAGE_DATA)
    return os.path.realpath(os.path.abspath(path)).startswith(here + os.sep)


def default_table_path():
    """The table the controller uses when none is named: in a checkout
    tables/default.parquet; installed, the user's own regenerated one if it
    exists, else the shipped one."""
    if not is_checkout():
        mine = os.path.join(user_data_dir(), DEFAULT_TABLE_NAME)
        if os.path.exists(mine):
            return mine
    return shipped("tables", DEFAULT_TABLE_NAME)


def default_table_output():
    """Where `table` writes the default table: never into an installation."""
    if is_checkout():
        return shipped("tables", DEFAULT_TABLE_NAME)
    return os.path.join(user_data_dir(), DEFAULT_TABLE_NAME)


def writable(path):
    """path itself, or for a path inside the installation the same file name
    in the user data folder."""
    if inside_installation(path):
        return os.path.join(user_data_dir(), os.path.basename(path))
    return path


def scene_path(name):
    return shipped("scenes", name)


def device_profile_path(path=None):
    """path, or the shipped generic module's register map."""
    return path or shipped("devices", DEFAULT_DEVICE_PROFILE)


def default_table(membrane=None, log=print):
    """The default table's path, made first if it is missing (a checkout
    whose tables/default.parquet was removed): for membrane (default: the
    paper's), written where the user's data go, never into an installation."""
    path = default_table_path()
    if not os.path.exists(path):
        from membrane import Membrane
        from membrane import tables as tb
        path = writable(path)
        log(f"making the default table {path} first (python cli.py table)")
        frame, spec, seconds, _ = tb.generate(membrane or Membrane())
        tb.write_table(frame, spec, path, seconds)
    return path
