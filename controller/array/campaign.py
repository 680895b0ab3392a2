"""Campaigns of an array's replays (issue 41): ``sweep`` over arrays.

An array campaign (TOML) names an array profile and its schedule where a replay campaign
names a scene (replay/campaign.py)::

    array = "gripper3_rig"                 # the array profile: a path or a shipped name
    schedule = "gripper3_grasp"            # its schedule: a path or a shipped name
    mode = "closed-loop"                   # optional: open-loop (default) or closed-loop
    seeds = 2                              # runs per grid point: the regulators' draws 0..N-1
    regulator_effects = ["lag", "dead_band"]   # optional: the K8P's (default: all of them)
    [effects.shared_supply]                # optional: the effect on, its figures (defaults:
    conductance_dm3_s_bar = 0.1            #   the effect's own), as a scene names an effect
    [vary]                                 # a grid: the product of every list
    "effects.shared_supply.conductance_dm3_s_bar" = [0.02, 0.1]
    "mode" = ["open-loop", "closed-loop"]

The keys a grid may vary: ``mode`` and ``effects.shared_supply.<figure>``. Every run is one array
replay (array/replay.py), keyed by everything it depends on (the profile's, the schedule's
and the tables' contents, the varied values, the seed); each grid point is checked before
any run starts. A run's row: the varied values, ``seed``, and every channel's figures with
its name before each key (``thumb_max_rel_error``), as the array replay's summary gives them.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import tomllib

from ..errors import SceneError
from ..replay.campaign import MAX_RUNS, Run, read_limited_text

KEYS = {"array": str, "schedule": str, "mode": str, "seeds": int, "regulator_effects": list,
        "effects": dict, "vary": dict}
SUPPLY = "effects.shared_supply."  # the grid's prefix of the shared supply's figures
MODES = ("open-loop", "closed-loop")
RATE_HZ = 100.0  # the replay's simulated ticks (membrane_actuator/cli/replay_array.py's)


def is_array_campaign(text: str) -> bool:
    """Whether a campaign's TOML names an array (``array = ...``) rather than a scene."""
    try:
        return "array" in tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False


class ArrayCampaign:
    """A parsed array campaign: the profile, the schedule, the grid and the seeds.

    Parameters
    ----------
    text : str
        The campaign's TOML.
    source : str
        Its path (paths in it are read from its folder first).
    find : callable, optional
        ``find(name, kind)``: a shipped file's path by name (membrane_actuator.data_paths).
    tables : callable
        ``tables(array) -> list of paths``: each channel's table, made where missing.
    """

    def __init__(self, text: str, source: str = "campaign", find=None, tables=None) -> None:
        from ..errors import InvalidSetting
        from .profile import load_array
        from .schedule import load_schedule
        self.source = source
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{source}: not a readable campaign: {exc}") from None
        for key, value in raw.items():
            if key not in KEYS:
                raise SceneError(f"{source}: {key}: unknown key; known: {', '.join(KEYS)}")
            if not isinstance(value, KEYS[key]) or isinstance(value, bool):
                raise SceneError(f"{source}: {key} = {value!r}: must be "
                                 f"{KEYS[key].__name__}")
        for key in ("array", "schedule"):
            if key not in raw:
                raise SceneError(f"{source}: {key}: missing (an array campaign names its "
                                 "array profile and its schedule)")
        self.array_path = self._path(raw["array"], find, "devices")
        self.schedule_path = self._path(raw["schedule"], find, "examples")
        self.scene_path = self.array_path  # (what sweep's marker names)
        try:
            self.array = load_array(self.array_path)
            self.schedule = load_schedule(self.schedule_path, self.array,
                                                   needs_height=list(self.array.names))
        except InvalidSetting as exc:
            raise SceneError(f"{source}: {exc}") from None
        self.seeds = raw.get("seeds", 1)
        if not 1 <= self.seeds <= MAX_RUNS:
            raise SceneError(f"{source}: seeds = {self.seeds}: 1 to {MAX_RUNS}")
        from ..link.sim.regulator import ALL_EFFECTS
        self.effects, supply = _effects(raw, source, ALL_EFFECTS)
        self.base = {"mode": raw.get("mode", "open-loop"), "shared_supply": supply}
        self.vary = self._grid(raw.get("vary", {}))
        total = self.seeds
        for values in self.vary.values():
            total *= len(values)
        if total > MAX_RUNS:
            raise SceneError(f"{source}: {total} runs: at most {MAX_RUNS}")
        self.refused, self.materials = None, [(None, None)]
        self.table_paths = list(tables(self.array)) if tables is not None else []
        self.runs = self._runs()
        seen = set()
        for run in self.runs:  # every grid point checked before any run starts
            point = json.dumps(run.values, sort_keys=True)
            if point not in seen:
                seen.add(point)
                self.scene(run)

    def _path(self, name, find, kind):
        folder = os.path.dirname(os.path.abspath(self.source))
        beside = os.path.join(folder, name)
        if os.path.exists(beside):
            return beside
        found = find(name, kind) if find is not None else name
        if not os.path.exists(found):
            raise SceneError(f"{self.source}: {name!r}: no such file, nor a shipped one")
        return found

    def _grid(self, vary):
        out = {}
        for key, values in vary.items():
            if key != "mode" and not key.startswith(SUPPLY):
                raise SceneError(f"{self.source}: vary.{key!r}: an array campaign varies "
                                 f"\"mode\" and \"{SUPPLY}<figure>\"")
            if not isinstance(values, list) or not values:
                raise SceneError(f"{self.source}: vary.{key!r}: a non-empty list of values")
            out[key] = values
        return out

    def _runs(self):
        digest = self._digest([read_limited_text(p, "the campaign's files")
                               for p in (self.array_path, self.schedule_path)])
        context = f"{digest}:{self._digest(self._table_hashes())}:{self.effects}"
        keys = list(self.vary)
        return [Run(dict(zip(keys, combo)), k, None, None, context)
                for combo in itertools.product(*(self.vary[k] for k in keys))
                for k in range(self.seeds)]

    def _table_hashes(self):
        from membrane.tables import read_metadata
        return [read_metadata(p).get("content_sha256") for p in self.table_paths]

    @staticmethod
    def _digest(value):
        return hashlib.sha256(json.dumps(value, sort_keys=True, default=str)
                              .encode()).hexdigest()[:20]

    def scene(self, run):
        """Return the run's settings (mode, shared supply, seed), checked (SceneError)."""
        from ..plant.effects import EFFECTS
        mode = run.values.get("mode", self.base["mode"])
        if mode not in MODES:
            raise SceneError(f"{self.source}: mode = {mode!r}: one of {', '.join(MODES)}")
        supply = self.base["shared_supply"]
        varied = {k[len(SUPPLY):]: v for k, v in run.values.items() if k.startswith(SUPPLY)}
        if supply is not None or varied:
            supply = EFFECTS["shared_supply"].check("shared_supply",
                                                    {**(supply or {}), **varied}, SceneError)
        return {"array": self.array_path, "schedule": self.schedule_path, "mode": mode,
                "shared_supply": supply, "seed": run.seed, "effects": self.effects,
                "rate_hz": RATE_HZ}

    def table(self, run):
        """Return each channel's table (paths), the same for every run."""
        return self.table_paths

    @property
    def identity(self):
        """Give what the runs depend on, each part a hash (sweep's --resume check)."""
        return {"scene": self._digest([read_limited_text(p, "the campaign's files")
                                       for p in (self.array_path, self.schedule_path)]),
                "tables": self._digest(self._table_hashes()),
                "runs": self._digest([r.to_json() for r in self.runs])}

    @staticmethod
    def run_row(campaign_run, settings, tables):
        """Return one run's row (the module docstring's)."""
        return array_run_row(campaign_run, settings, tables)


def _effects(raw, source, regulator):
    """Give a campaign's regulator effects and its shared supply's figures (or None)."""
    effects = tuple(raw.get("regulator_effects", regulator))
    unknown = sorted(set(effects) - set(regulator))
    if unknown:
        raise SceneError(f"{source}: regulator_effects: {unknown[0]!r}: one of "
                         f"{', '.join(regulator)}")
    tables = raw.get("effects", {})
    other = sorted(set(tables) - {"shared_supply"})
    if other:
        raise SceneError(f"{source}: effects.{other[0]}: an array campaign's effect is "
                         "shared_supply (its regulators' are regulator_effects)")
    if not isinstance(tables.get("shared_supply", {}), dict):
        raise SceneError(f"{source}: effects.shared_supply: must be a table of figures")
    return effects, tables.get("shared_supply")


def array_run_row(campaign_run, settings, tables):
    """One array replay's row: the varied values, ``seed``, every channel's figures."""
    import math

    from controller import ForceController, SetpointChain
    from membrane import load_table
    from .controller import ArrayController
    from .driver import regulator_profile
    from .profile import load_array
    from .replay import FLAT_KEYS, run_array_replay
    from .schedule import load_schedule
    array = load_array(settings["array"])
    schedule = load_schedule(settings["schedule"], array,
                                      needs_height=list(array.names))
    controllers = [ForceController(load_table(p, c.membrane.membrane()))
                   for p, c in zip(tables, array.channels)]
    ac = ArrayController(controllers, array.names)
    chains = [SetpointChain.for_profile(regulator_profile(c.device), ceiling_pa=20e3)
              for c in array.channels]
    _, summary = run_array_replay(array, ac, chains, schedule, settings["rate_hz"],
                                  closed_loop=settings["mode"] == "closed-loop",
                                  effects=settings["effects"], seed=settings["seed"],
                                  shared_supply=settings["shared_supply"])
    row = dict(campaign_run.values)
    row["seed"] = campaign_run.seed
    for name in array.names:
        for key in FLAT_KEYS:
            value = summary[f"{name}_{key}"]
            row[f"{name}_{key}"] = None if value is None or (isinstance(value, float)
                                                              and not math.isfinite(value)) \
                else value
    row["run_key"] = campaign_run.key
    return row
