"""Shipped names for the Python API, as the command line takes them.

``load_table("default")``, ``load_scene("exp2_ideal")`` and
``load_profile("generic_aio_rig")`` take the names ``membrane-actuator data``
lists. Which files ship, and where an installation keeps them, is the
command-line package's knowledge, a floor above the model's: it declares an
entry point in the group ``membrane_actuator.data`` (``pyproject.toml``),
``find(name, kind)``, and this module asks it. A path that exists is always
taken as given; nothing is looked up then.
"""
from __future__ import annotations

import os

GROUP = "membrane_actuator.data"
_FINDERS: list | None = None


def _finders() -> list:
    """Give the installed ``find`` functions of GROUP (loaded once)."""
    global _FINDERS
    if _FINDERS is None:
        from importlib.metadata import entry_points
        _FINDERS = [ep.load() for ep in entry_points(group=GROUP) if ep.name == "find"]
    return _FINDERS


def resolve(path: str | os.PathLike, kind: str) -> str | os.PathLike:
    """Give ``path`` itself where it exists, else the shipped file of that name.

    Parameters
    ----------
    path : str or os.PathLike
        A file, or a shipped name (``default``, ``tables/default.parquet``,
        ``exp2_ideal``).
    kind : str
        The shipped folder a name is looked up in: ``tables``, ``scenes``,
        ``devices`` or ``examples``.

    Returns
    -------
    str or os.PathLike
        A path; ``path`` unchanged where nothing of that name ships (the
        caller then says the file does not exist).
    """
    if path is None or os.path.exists(path):
        return path
    for find in _finders():
        found = find(os.fspath(path), kind)
        if found is not None and os.path.isfile(found):
            return found
    return path
