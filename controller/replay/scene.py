"""Scenes: TOML descriptions of an Experiment 2 replay.

Every key is checked; a malformed scene raises SceneError naming the key.
Every effect is off unless the scene names it (see controller/plant/effects.py).

    [run]          name (required), seed (0), rate_hz (20), trials (5), regulator ("in-process" | "pty"),
                   settle_s (5: the controller holds the start height this long, unlogged,
                   before a target's first trial, as an operator waits for the regulator)
    [membrane]     radius_mm, thickness_mm, c1, c2 (default: the Ecoflex membrane), or
                   material = "SPEC" (any registered law, e.g. "neo-hookean:c1=8045")
                   table (the controller's table; the command line's default is the
                   shipped tables/default.parquet, made first if missing)
    [trajectory]   h_start_mm (5), h_turn_mm (15), trial_s (120): unload h_start -> h_turn,
                   then load back; or points = [[t_s, h_mm], ...] (stage by rising/falling)
    [targets]      force_n = [1.0, 2.0] (required)
    [effects.NAME] parameters of each effect switched on
    [control]      friction_feedforward (false): with effects.plate_friction, feed forward
                   from two tables, one per sense of sliding, picked by the plate's motion;
                   height ("mid-surface" | "plate"): what the trajectory's heights and the
                   height sensor mean, the sheet's mid-surface h0 (the default) or the
                   plate's height above the undeformed top surface (a rail's reading);
                   mode ("open-loop" | "closed-loop": the table's feed-forward plus a PI
                   correction on the measured force), kp_pa_per_n, ki_pa_per_n_s (default:
                   derived from the table's slope and the regulator's lag, law.default_gains),
                   force_filter_hz (default: no filter)
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
import types
import warnings
from typing import Any
from collections.abc import Mapping
from dataclasses import dataclass

from membrane import Membrane, MembraneError, MooneyRivlin
from membrane.materials import parse_material

from ..plant.effects import EFFECTS
from ..errors import SceneError  # noqa: F401

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")

_SECTIONS = {
    "run": {"name": str, "seed": int, "rate_hz": float, "trials": int, "regulator": str,
            "settle_s": float},
    "membrane": {"radius_mm": float, "thickness_mm": float, "c1": float, "c2": float,
                 "material": str, "table": str},
    "trajectory": {"h_start_mm": float, "h_turn_mm": float, "trial_s": float, "points": list},
    "targets": {"force_n": list},
    "control": {"friction_feedforward": bool, "height": str, "mode": str,
                "kp_pa_per_n": float, "ki_pa_per_n_s": float, "force_filter_hz": float},
}
REQUIRED = ("run.name", "targets.force_n")
DEFAULTS = {
    "run": {"seed": 0, "rate_hz": 20.0, "trials": 5, "regulator": "in-process",
            "settle_s": 5.0},
    "membrane": {"radius_mm": 15.0, "thickness_mm": 2.0, "c1": 8045.0, "c2": 5015.0},
    "trajectory": {"h_start_mm": 5.0, "h_turn_mm": 15.0, "trial_s": 120.0},
    "targets": {},
    "control": {"friction_feedforward": False, "height": "mid-surface", "mode": "open-loop"},
}
HEIGHTS = ("mid-surface", "plate")
MODES = ("open-loop", "closed-loop")
CLOSED_LOOP_KEYS = ("kp_pa_per_n", "ki_pa_per_n_s", "force_filter_hz")


@dataclass(frozen=True)
class RunSpec:
    """``[run]``: the replay's name, seed, rate, trials, regulator and settling."""

    name: str
    seed: int = 0
    rate_hz: float = 20.0
    trials: int = 5
    regulator: str = "in-process"
    settle_s: float = 5.0

    @property
    def period_s(self) -> float:
        """s, one tick."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class MembraneSpec:
    """``[membrane]``: the sheet (geometry and material) and the table."""

    radius_mm: float = 15.0
    thickness_mm: float = 2.0
    c1: float = 8045.0
    c2: float = 5015.0
    material: str | None = None  # a material spec, in place of c1 and c2
    table: str | None = None  # the controller's table (a path or a shipped name)

    def law(self):
        """Return the material law: ``material``, or Mooney-Rivlin's c1, c2."""
        return parse_material(self.material) if self.material is not None \
            else MooneyRivlin(self.c1, self.c2)

    def membrane(self) -> Membrane:
        """Return the sheet, through the material interface."""
        return Membrane(self.radius_mm * 1e-3, self.thickness_mm * 1e-3, self.law())


@dataclass(frozen=True)
class TrajectorySpec:
    """``[trajectory]``: the plate's path, a rise and fall or ``points``."""

    h_start_mm: float = 5.0
    h_turn_mm: float = 15.0
    trial_s: float = 120.0
    points: tuple | None = None  # ((t_s, h_mm), ...)

    @property
    def duration_s(self) -> float:
        """s, one trial."""
        return self.points[-1][0] if self.points is not None else self.trial_s


@dataclass(frozen=True)
class ControlSpec:
    """``[control]``: the law and what the heights mean."""

    friction_feedforward: bool = False
    height: str = "mid-surface"
    mode: str = "open-loop"
    kp_pa_per_n: float | None = None
    ki_pa_per_n_s: float | None = None
    force_filter_hz: float | None = None


@dataclass(frozen=True)
class Scene:
    """A replay's scene, checked, its defaults filled in (:func:`parse_scene`).

    Attributes
    ----------
    run, membrane, trajectory, control : RunSpec, MembraneSpec, TrajectorySpec, ControlSpec
        Its sections.
    targets : tuple of float
        N, the forces to hold, in turn (``[targets] force_n``).
    effects : Mapping
        Each effect switched on, by name, with its checked parameters.
    source : str or None
        The file it came from.
    """

    run: RunSpec
    membrane: MembraneSpec
    trajectory: TrajectorySpec
    targets: tuple
    control: ControlSpec
    effects: Mapping
    source: str | None = None

    def effect(self, name: str):
        """Return an effect's parameters (a mapping), or None where it is off."""
        return self.effects.get(name)

    @property
    def ticks(self) -> float:
        """How many control ticks the scene runs, all targets together."""
        run = self.run
        return len(self.targets) * (run.settle_s + run.trials * self.trajectory.duration_s) \
            * run.rate_hz

    def replace(self, **changes) -> Scene:
        """Return a copy with sections (or their fields, ``control={"mode": ...}``) replaced."""
        parts = {}
        for name, value in changes.items():
            if isinstance(value, dict) and name != "effects":
                parts[name] = dataclasses.replace(getattr(self, name), **value)
            else:
                parts[name] = value
        return dataclasses.replace(self, **parts)

    def __getitem__(self, section):
        """Return the scene as the dict it used to be (``scene["run"]["rate_hz"]``).

        Kept for one release; the attributes are the interface.
        """
        warnings.warn("indexing a Scene is deprecated: use its attributes "
                      "(scene.run.rate_hz, scene.targets)", DeprecationWarning, stacklevel=2)
        return as_tables(self)[section]


def as_tables(scene: Scene) -> dict:
    """Return the scene as plain tables (each section a dict), as TOML has them."""
    out: dict[str, Any] = {
        name: {k: v for k, v in dataclasses.asdict(getattr(scene, name)).items()
               if v is not None}
        for name in ("run", "membrane", "trajectory", "control")}
    out["targets"] = {"force_n": list(scene.targets)}
    out["effects"] = {name: dict(params) for name, params in scene.effects.items()}
    if scene.source is not None:
        out["source"] = scene.source
    return out


def _typed(key, value, kind):
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if kind is int and isinstance(value, bool):
        raise SceneError(f"{key} = {value!r}: must be an integer")
    if not isinstance(value, kind):
        raise SceneError(f"{key} = {value!r}: must be {kind.__name__}")
    if kind is float and not math.isfinite(value):
        raise SceneError(f"{key} = {value!r}: must be finite")
    return value


def _positive(key, value):
    if value <= 0:
        raise SceneError(f"{key} = {value!r}: must be > 0")
    return value


def parse_scene(text: str, source: str = "scene") -> Scene:
    r"""Return a scene from its TOML text, checked and with its defaults filled in.

    Parameters
    ----------
    text : str
        The scene (docs/replay.md lists every section and key).
    source : str
        Named in the messages (a file's path, say).

    Returns
    -------
    Scene
        The scene: every section, given or defaulted.

    Raises
    ------
    SceneError
        An unknown section or key, a value of the wrong type or out of range,
        naming it.

    Examples
    --------
    >>> from controller import parse_scene
    >>> scene = parse_scene('[run]\nname = "mine"\n[targets]\nforce_n = [1.0]\n')
    >>> scene.run.rate_hz, scene.trajectory.h_turn_mm
    (20.0, 15.0)
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: not valid TOML: {exc}") from None
    return parse_scene_tables(raw, source)


def parse_scene_tables(raw: dict, source: str = "scene") -> Scene:
    """Return a scene from its TOML tables (``tomllib.loads``'s dict).

    Checked and with its defaults filled in, as :func:`parse_scene` does; the tables are not
    changed.
    """
    import copy
    raw = copy.deepcopy(raw)
    tables = _sections(raw, source)
    _check_run(tables["run"])
    _check_membrane(tables["membrane"], raw.get("membrane", {}))
    _check_trajectory(tables["trajectory"], tables["run"])
    _check_targets(tables["targets"])
    effects = _effects(raw.get("effects", {}), tables["run"])
    _check_control(tables["control"], effects)
    traj = dict(tables["trajectory"])
    if "points" in traj:
        traj["points"] = tuple(traj["points"])
    scene = Scene(run=RunSpec(**tables["run"]), membrane=MembraneSpec(**tables["membrane"]),
                  trajectory=TrajectorySpec(**traj),
                  targets=tuple(tables["targets"]["force_n"]),
                  control=ControlSpec(**tables["control"]),
                  effects=types.MappingProxyType(
                      {name: types.MappingProxyType(dict(params))
                       for name, params in effects.items()}))
    if scene.ticks > MAX_TICKS:
        raise SceneError(f"the scene runs {scene.ticks:.3g} ticks (targets x (settle_s + "
                         f"trials x trial_s) x rate_hz), above the {MAX_TICKS:g} a replay may "
                         "run (about 25 min); shorten run.trials, run.settle_s or the "
                         "trajectory")
    return scene


def _sections(raw, source):
    """Every known section with its defaults, each key typed.

    Unknown sections or keys and missing required keys refused.
    """
    unknown = set(raw) - set(_SECTIONS) - {"effects"}
    if unknown:
        raise SceneError(f"{source}: unknown section(s) {sorted(unknown)}")
    scene = {}
    for section, fields in _SECTIONS.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise SceneError(f"{section}: must be a table")
        extra = set(given) - set(fields)
        if extra:
            raise SceneError(f"{section}.{sorted(extra)[0]}: unknown key")
        merged = dict(DEFAULTS.get(section, {}))
        for key, value in given.items():
            merged[key] = _typed(f"{section}.{key}", value, fields[key])
        scene[section] = merged
    for key in REQUIRED:
        section, name = key.split(".")
        if name not in scene[section]:
            raise SceneError(f"{key}: missing (every scene must give it)")
    return scene


def _check_run(run):
    if not NAME.fullmatch(run["name"]) or run["name"] in (".", ".."):
        raise SceneError(f"run.name = {run['name']!r}: a name, not a path (letters, digits, "
                         "'.', '_' and '-'; it names the folder under out/)")
    _positive("run.rate_hz", run["rate_hz"])
    if run["rate_hz"] > 1000:
        raise SceneError(f"run.rate_hz = {run['rate_hz']!r}: at most 1000")
    _positive("run.trials", run["trials"])
    if run["seed"] < 0:
        raise SceneError(f"run.seed = {run['seed']!r}: must be >= 0 (it seeds the effects' "
                         "random generators)")
    if run["settle_s"] < 0:
        raise SceneError(f"run.settle_s = {run['settle_s']!r}: a negative duration")
    if run["regulator"] not in ("in-process", "pty"):
        raise SceneError(f"run.regulator = {run['regulator']!r}: 'in-process' or 'pty'")


def _check_membrane(membrane, given):
    if "material" in given:
        if {"c1", "c2"} & set(given):
            raise SceneError("membrane.material: give it or membrane.c1/c2, not both")
        try:
            parse_material(given["material"])
        except MembraneError as exc:
            raise SceneError(f"membrane.material: {exc}") from None
    for key in ("radius_mm", "thickness_mm", "c1"):
        _positive(f"membrane.{key}", membrane[key])
    if membrane["c2"] < 0:
        raise SceneError(f"membrane.c2 = {membrane['c2']!r}: must be >= 0")


def _check_trajectory(traj, run):
    if "points" in traj:
        traj["points"] = _points(traj["points"], run)
        return
    _positive("trajectory.trial_s", traj["trial_s"])
    if traj["trial_s"] < 2.0 / run["rate_hz"]:
        raise SceneError(f"trajectory.trial_s = {traj['trial_s']!r}: shorter than two "
                         f"ticks at run.rate_hz = {run['rate_hz']!r}")
    for key in ("h_start_mm", "h_turn_mm"):
        if traj[key] < 0:
            raise SceneError(f"trajectory.{key} = {traj[key]!r}: must be >= 0")
    if traj["h_start_mm"] == traj["h_turn_mm"]:
        raise SceneError("trajectory: h_start_mm and h_turn_mm must differ")


def _points(pts, run):
    """trajectory.points as (t_s, h_mm) float pairs, checked."""
    if len(pts) < 2 or not all(isinstance(p, list) and len(p) == 2 for p in pts):
        raise SceneError("trajectory.points: a list of at least two [t_s, h_mm] pairs")
    try:
        pts = [(float(t), float(h)) for t, h in pts]
    except (TypeError, ValueError):
        raise SceneError("trajectory.points: every pair must hold two numbers") from None
    if not all(math.isfinite(t) for t, _ in pts):
        raise SceneError("trajectory.points: times must be finite numbers")
    if pts[0][0] != 0 or any(b[0] <= a[0] for a, b in zip(pts, pts[1:])):
        raise SceneError("trajectory.points: times must start at 0 and increase")
    if any(h < 0 or not math.isfinite(h) for _, h in pts):
        raise SceneError("trajectory.points: heights must be finite and >= 0")
    if pts[-1][0] < 1.0 / run["rate_hz"]:
        raise SceneError(f"trajectory.points: they last {pts[-1][0]!r} s, less than one "
                         f"tick at run.rate_hz = {run['rate_hz']!r}")
    return pts


def _check_targets(targets):
    forces = targets["force_n"]
    if not forces:
        raise SceneError("targets.force_n: at least one force")
    for k, f in enumerate(forces):
        f = _typed(f"targets.force_n[{k}]", f, float)
        if f <= 0:
            raise SceneError(f"targets.force_n[{k}] = {f!r}: must be > 0")
    targets["force_n"] = [float(f) for f in forces]


def _effects(effects, run):
    """Return the [effects.NAME] sections, each checked by its effect."""
    if not isinstance(effects, dict):
        raise SceneError("effects: must be a table of [effects.NAME] sections")
    for name in effects:
        if name not in EFFECTS:
            raise SceneError(f"effects.{name}: unknown effect; known: {', '.join(sorted(EFFECTS))}")
        for other in EFFECTS[name].replaces:
            if other in effects:
                raise SceneError(f"effects.{name} takes the place of effects.{other}: name one "
                                 "of them")
        if EFFECTS[name].array_only:
            raise SceneError(f"effects.{name}: {EFFECTS[name].array_only}")
        if run["regulator"] == "pty" and EFFECTS[name].in_process_only:
            raise SceneError(f"effects.{name}: {EFFECTS[name].in_process_only} (use regulator "
                             "= \"in-process\")")
    checked = {}
    for name, params in effects.items():
        if not isinstance(params, dict):
            raise SceneError(f"effects.{name}: must be a table of parameters")
        checked[name] = EFFECTS[name].check(name, params, SceneError)
    return checked


def _check_control(control, effects):
    if control["friction_feedforward"] and "plate_friction" not in effects:
        raise SceneError("control.friction_feedforward: needs effects.plate_friction (the "
                         "friction coefficient the feed-forward's tables are made with)")
    if control["mode"] not in MODES:
        raise SceneError(f"control.mode = {control['mode']!r}: one of "
                         f"{', '.join(repr(m) for m in MODES)}")
    for key in CLOSED_LOOP_KEYS:
        if key in control and control["mode"] != "closed-loop":
            raise SceneError(f"control.{key}: only with control.mode = \"closed-loop\"")
        if key in control and not control[key] >= (0.0 if key != "force_filter_hz" else 1e-300):
            raise SceneError(f"control.{key} = {control[key]!r}: must be "
                             + (">= 0" if key != "force_filter_hz" else "> 0"))
    if control["height"] not in HEIGHTS:
        raise SceneError(f"control.height = {control['height']!r}: one of "
                         f"{', '.join(repr(h) for h in HEIGHTS)}")
    if control["height"] == "plate" and "plate_friction" in effects:
        raise SceneError("control.height = \"plate\" with effects.plate_friction: a sliding "
                         "disc's plate height is not modelled in the replay (use the "
                         "mid-surface height)")


MAX_TICKS = 5e6  # a documented limit: each tick solves the plant once (~0.3 ms)


def scene_ticks(scene: Scene) -> float:
    """How many control ticks the scene runs, all targets together."""
    return scene.ticks


def scene_material(scene: Scene):
    """Return the scene's material law: membrane.material, or Mooney-Rivlin's c1, c2."""
    return scene.membrane.law()


def scene_membrane(scene: Scene) -> Membrane:
    """Return the scene's membrane, through the material interface."""
    return scene.membrane.membrane()


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and check a scene file (TOML; its keys are in docs/replay.md).

    Parameters
    ----------
    path : str or os.PathLike
        The scene's file, or a shipped scene's name (``exp2_ideal``:
        ``membrane-actuator data`` lists them).

    Returns
    -------
    Scene
        The scene as :func:`parse_scene` gives it, with ``source``: the path.

    Raises
    ------
    SceneError
        The file cannot be read, or a key or value is wrong (named).
    """
    from membrane.io import TEXT_LIMIT, read_limited
    from membrane.shipped_names import resolve
    path = resolve(path, "scenes")
    data = read_limited(path, TEXT_LIMIT, SceneError, "the scene")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: cannot read the scene: {exc}") from None
    return dataclasses.replace(parse_scene(text, source=str(path)), source=str(path))
