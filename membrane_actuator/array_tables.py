"""Each array channel's table: named in its profile, or made for its membrane on first use.

A channel's ``table`` is a shipped name or a path; without one it is the
default table where the channel's membrane is the default's, and otherwise
a table made for its membrane the first time it is needed (as the default
table is, data_paths.default_table), over the default's grid scaled by the
channel's radius (heights and forces both scale with r0 at one thickness and
material: the same nodes, non-dimensionally), kept in the user's data folder
under a name from the membrane's description, so the next run finds it.
Every table is loaded for its channel's membrane: one made for another sheet
is refused, naming the channel.
"""
from __future__ import annotations

import hashlib
import json
import os

from controller.errors import InvalidSetting

from . import data_paths

REFERENCE_RADIUS_M = 0.015  # the default table's membrane and grid (0-20 mm x 0-4 N)


def _made_path(membrane) -> str:
    from membrane.tables import membrane_metadata
    key = json.dumps(membrane_metadata(membrane), sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return os.path.join(data_paths.user_data_dir(), "tables", f"channel-{digest}.parquet")


def _is_default(membrane) -> bool:
    from membrane import Membrane
    from membrane.tables import membrane_metadata
    return membrane_metadata(membrane) == membrane_metadata(Membrane())


def channel_table(channel, log=print) -> str:
    """Return the path of ``channel``'s table, made first where it is missing.

    InvalidSetting naming the channel where a named table does not exist.
    """
    if channel.table is not None:
        path = data_paths.find(channel.table, "tables")
        if not os.path.isfile(path):
            raise InvalidSetting(f"channel {channel.name!r}: table {channel.table!r}: no such "
                                 "file")
        return path
    membrane = channel.membrane.membrane()
    if _is_default(membrane):
        return data_paths.default_table(membrane, log)
    path = _made_path(membrane)
    if not os.path.exists(path):
        from membrane import tables as tb
        scale = membrane.radius / REFERENCE_RADIUS_M
        grid = dict(h_max=tb.DEFAULT_INVERSE["h_max"] * scale,
                    f_max=tb.DEFAULT_INVERSE["f_max"] * scale)
        log(f"making the table of channel {channel.name!r} first, for its membrane "
            f"({membrane.radius * 1e3:g} mm): {path}")
        frame, spec, seconds, _ = tb.generate(membrane, **grid)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tb.write_table(frame, spec, path, seconds)
    return path


def channel_controllers(array, clamp: bool = False, log=print):
    """Return every channel's ForceController (its table loaded for its membrane) and paths."""
    from controller import ForceController
    from controller.errors import TableMismatch
    from membrane import MembraneError, load_table
    out, paths = [], []
    for c in array.channels:
        path = channel_table(c, log)
        try:
            table = load_table(path, c.membrane.membrane())
            out.append(ForceController(table, clamp=clamp))
        except (TableMismatch, MembraneError) as exc:
            raise InvalidSetting(f"channel {c.name!r}: table {path}: {exc}") from None
        paths.append(path)
    return out, paths


def check_schedule(array, schedule, controllers, clamp=None) -> None:
    """Refuse a schedule that leaves a channel's table (InvalidSetting naming the column).

    A target force above the table's, or a scheduled height outside its heights (unless
    ``clamp``; None: the command has no --clamp to offer).
    """
    for c, fc in zip(array.channels, controllers):
        lo, hi = fc.f_range
        top = float(schedule.forces[c.name].max())
        if top > hi:
            raise InvalidSetting(f"column {c.name}_force_n reaches {top:g} N, beyond channel "
                                 f"{c.name!r}'s table ({lo:g} to {hi:g} N)")
        if c.name not in schedule.heights or clamp:
            continue
        h = schedule.heights[c.name]
        if h.min() < fc.h_range[0] or h.max() > fc.h_range[1]:
            raise InvalidSetting(f"column {c.name}_height_mm: {h.min() * 1e3:g} to "
                                 f"{h.max() * 1e3:g} mm leave channel {c.name!r}'s table's "
                                 f"{fc.h_range[0] * 1e3:g} to {fc.h_range[1] * 1e3:g} mm"
                                 + (" (--clamp clamps, logged)" if clamp is False else ""))
