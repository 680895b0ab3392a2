"""An array's schedule: every channel's target force (and height) over time.

A CSV with ``t_s`` and one ``<name>_force_n`` column per channel, and a
``<name>_height_mm`` column for every channel without a height sensor (its
plate's height: a gripper's finger at the object's surface; a haptic cell
under a fingertip). Between rows the force and the height are linear in
time; ``t_s`` starts at 0 and increases strictly. A channel with no force
column, or without a height sensor and no height column, is refused, naming
the column.

Or a scene per channel (``ArraySchedule.from_scenes``): a TOML file whose
``[scenes]`` table gives each channel a scene, by name or path (a shipped
scene's name, or a path beside the file) or written out there as its own
tables (``[scenes.index.run]``, ``[scenes.index.targets]``, ...). Each
channel takes its scene's targets in turn, its trajectory as its plate's
height and its timing (settling, trials), sampled at the scene's rate: what
the scene's own replay runs on (replay/timeline.py's SceneTimeline). The
scene's membrane, effects and control are not the channel's: the array's
profile and the stream's options are. A channel whose scene ends before
another's holds its last target and height.
"""
from __future__ import annotations

import io
import math
import os

import numpy as np

from ..errors import InvalidSetting


class ArraySchedule:
    """Targets and heights of an array's channels, linear between the rows of a CSV.

    Parameters
    ----------
    t_s : array_like
        s, from 0, strictly increasing.
    forces : dict
        ``{channel name: N at each t_s}``.
    heights : dict
        ``{channel name: m at each t_s}``, for the channels that have one.
    source : str
        Where it came from (for messages).
    """

    def __init__(self, t_s, forces: dict, heights: dict, source: str = "schedule") -> None:
        t = np.asarray(t_s, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise InvalidSetting(f"{source}: needs at least two rows")
        if not np.isfinite(t).all() or t[0] != 0.0 or not (np.diff(t) > 0).all():
            raise InvalidSetting(f"{source}: t_s must start at 0 and increase strictly")
        self.t, self.source = t, source
        self.forces = {k: self._column(f"{k}_force_n", v, t, source) for k, v in forces.items()}
        self.heights = {k: self._column(f"{k}_height_mm", v, t, source)
                        for k, v in heights.items()}
        self.duration = float(t[-1])

    @staticmethod
    def _column(name, values, t, source):
        v = np.asarray(values, dtype=float)
        if v.shape != t.shape:
            raise InvalidSetting(f"{source}: column {name}: {v.size} values for {t.size} times")
        if not np.isfinite(v).all():
            raise InvalidSetting(f"{source}: column {name}: NaN or infinite values")
        if (v < 0).any():
            raise InvalidSetting(f"{source}: column {name}: a negative value "
                                 f"({float(v.min())!r})")
        return v

    @classmethod
    def from_csv(cls, path: str | os.PathLike, array, needs_height=None) -> ArraySchedule:
        """Read an array's schedule for ``array`` (an ArrayProfile).

        ``needs_height``: the channels whose height the schedule must give (default: those
        without a height sensor); a rig simulator's stages need every channel's.
        """
        import pandas as pd

        from membrane.io import TABLE_TEXT_LIMIT, read_limited
        data = read_limited(path, TABLE_TEXT_LIMIT, InvalidSetting, "the schedule CSV")
        try:
            frame = pd.read_csv(io.BytesIO(data))
        except (OSError, ValueError) as exc:
            raise InvalidSetting(f"{path}: cannot read the schedule CSV: {exc}") from None
        where = os.fspath(path)
        if "t_s" not in frame.columns:
            raise InvalidSetting(f"{where}: no t_s column (a schedule has t_s and "
                                 "<channel>_force_n for each channel)")
        if needs_height is None:
            needs_height = [c.name for c in array.channels if not c.senses_height]
        forces, heights = {}, {}
        for c in array.channels:
            column = f"{c.name}_force_n"
            if column not in frame.columns:
                raise InvalidSetting(f"{where}: no column {column}: channel {c.name!r} has no "
                                     "schedule (every channel needs its <name>_force_n)")
            forces[c.name] = _numbers(frame, column, where)
            column = f"{c.name}_height_mm"
            if column in frame.columns:
                heights[c.name] = _numbers(frame, column, where) * 1e-3
            elif c.name in needs_height:
                why = "its stage's height on the simulated rig" if c.senses_height else \
                    "it has no height sensor, so the schedule gives its plate's height"
                raise InvalidSetting(f"{where}: no column {column}: channel {c.name!r} needs "
                                     f"it ({why})")
        known = {"t_s"} | {f"{n}_{s}" for n in array.names for s in ("force_n", "height_mm")}
        extra = sorted(set(frame.columns) - known)
        if extra:
            raise InvalidSetting(f"{where}: column {extra[0]}: not a channel's (the array's "
                                 f"channels: {', '.join(array.names)})")
        return cls(_numbers(frame, "t_s", where), forces, heights, where)

    @classmethod
    def from_scenes(cls, path: str | os.PathLike, array) -> ArraySchedule:
        """Read a scene a channel (the module's docstring) for ``array`` (an ArrayProfile)."""
        import tomllib

        from membrane.io import TEXT_LIMIT, read_limited
        from ..replay.scene import SceneError, load_scene, parse_scene_tables
        from ..replay.timeline import SceneTimeline
        where = os.fspath(path)
        data = read_limited(path, TEXT_LIMIT, InvalidSetting, "the schedule")
        try:
            raw = tomllib.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise InvalidSetting(f"{where}: cannot read the schedule: {exc}") from None
        extra = sorted(set(raw) - {"scenes"})
        if extra or not isinstance(raw.get("scenes"), dict):
            raise InvalidSetting(f"{where}: " + (f"[{extra[0]}]: not a schedule's table (a "
                                                 if extra else "no [scenes] table (")
                                 + "scene schedule has one: [scenes], a scene a channel)")
        scenes = raw["scenes"]
        unknown = sorted(set(scenes) - set(array.names))
        if unknown:
            raise InvalidSetting(f"{where}: scenes.{unknown[0]}: not a channel's (the array's "
                                 f"channels: {', '.join(array.names)})")
        timelines = {}
        for name in array.names:
            if name not in scenes:
                raise InvalidSetting(f"{where}: no scenes.{name}: channel {name!r} has no "
                                     "schedule (every channel needs a scene)")
            given = scenes[name]
            try:
                if isinstance(given, str):
                    beside = os.path.join(os.path.dirname(where), given)
                    scene = load_scene(beside if os.path.exists(beside) else given)
                elif isinstance(given, dict):
                    scene = parse_scene_tables(given, source=f"{where}: scenes.{name}")
                else:
                    raise InvalidSetting(f"{where}: scenes.{name} = {given!r}: a scene's name "
                                         "or path, or its tables")
            except SceneError as exc:
                raise InvalidSetting(f"channel {name!r}: {exc}") from None
            timelines[name] = SceneTimeline(scene)
        step = min(tl.period for tl in timelines.values())
        end = max(tl.duration_s for tl in timelines.values())
        t = np.arange(max(int(math.floor(end / step + 1e-9)), 2)) * step  # each tick's start
        forces, heights = {}, {}
        for name, tl in timelines.items():
            k = np.minimum(np.floor(t / tl.period + 1e-9).astype(int), tl.ticks - 1)
            forces[name] = np.array([tl.targets[tl.tick(int(j))[0]] for j in k])
            heights[name] = np.array([tl.height(min(x, (tl.ticks - 1) * tl.period))
                                      for x in t])
        return cls(t, forces, heights, where)

    def force(self, name: str, t: float) -> float:
        """N, channel ``name``'s target at ``t`` (s)."""
        return float(np.interp(t, self.t, self.forces[name]))

    def height(self, name: str, t: float) -> float:
        """m, channel ``name``'s scheduled plate height at ``t`` (s)."""
        return float(np.interp(t, self.t, self.heights[name]))

    def ticks(self, rate_hz: float) -> int:
        """Give the ticks a stream of the schedule sends at ``rate_hz``."""
        return int(math.floor(self.duration * rate_hz + 1e-9)) + 1


def load_schedule(path: str | os.PathLike, array, needs_height=None) -> ArraySchedule:
    """Read an array's schedule: a CSV (``from_csv``) or a scene a channel (a .toml)."""
    if os.fspath(path).lower().endswith(".toml"):
        return ArraySchedule.from_scenes(path, array)
    return ArraySchedule.from_csv(path, array, needs_height)


def _numbers(frame, column, where):
    import pandas as pd
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy(float)
    if np.isnan(values).any():
        row = int(np.flatnonzero(np.isnan(values))[0])
        raise InvalidSetting(f"{where}: column {column}, row {row + 1}: "
                             f"{frame[column].iloc[row]!r} is not a number")
    return values
