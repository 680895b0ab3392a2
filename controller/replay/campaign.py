"""Campaigns: many replays of one scene.

A campaign (TOML):

    scene = "scenes/exp2_paper.toml"       # the base scene: a path or a shipped name
    seeds = 6                              # runs per grid point; run k uses the scene's seed + k
    [vary]                                 # a grid: the product of every list
    "trajectory.h_turn_mm" = [12.0, 15.0]  # any scene key, dotted
    "effects.plate_friction.mu" = [0.1, 0.3, 0.5]
    [material]                             # optional: the plant's materials drawn from a fit
    fit = "mine.json"                      # fit --json's output (parameters, covariance)
    samples = 100

Every run is one replay, keyed by everything it depends on: the base scene,
the controller's table (their contents' hashes), the varied values, the seed
and the material (``Run.key``). The campaign's size is computed from the
grid, the seeds and the samples before anything is built, and refused past
MAX_RUNS. Every grid point's scene is built and checked (parse_scene) before
any run starts, so an unknown key, an empty list or a value the scene
refuses is a SceneError naming it. Paths in a campaign (its scene, its fit)
are read from the campaign file's folder first. With ``[material]`` the controller keeps the scene's
membrane and table (what the user's controller believes) and the plant's
material is each draw's: the spread of the errors that the fit's
uncertainty alone causes.
"""
import copy
import hashlib
import itertools
import json
import math
import os
import tomllib

import numpy as np

from ..errors import SceneError

KEYS = {"scene": str, "seeds": int, "vary": dict, "material": dict}
MAX_RUNS = 100_000  # a documented limit: a campaign's runs, all grid points and seeds
MAX_DRAW_FACTOR = 100  # draws per wanted sample before the fit is called unusable


class Run:
    """One replay of a campaign.

    The varied values, the seed offset, the plant's material (a spec, or None for the scene's)
    and what the campaign's runs share (its base scene's and table's hashes).
    """

    def __init__(self, values, seed, material=None, sample=None, context: str = "") -> None:
        self.values, self.seed, self.material, self.sample = dict(values), int(seed), \
            material, sample
        self.context = context

    @property
    def key(self):
        """A run's identity: a hash of its parameters, seed and context."""
        text = json.dumps({"values": self.values, "seed": self.seed,
                           "material": self.material, "context": self.context},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def to_json(self):
        """Give the run's record as JSON-ready values."""
        return {"values": self.values, "seed": self.seed, "material": self.material,
                "sample": self.sample}


def _set(raw, dotted, value, source):
    """Raw with the dotted key set: every section on the way made a table."""
    parts = dotted.split(".")
    if len(parts) < 2 or not all(parts):
        raise SceneError(f"{source}: vary.{dotted!r}: a dotted scene key, e.g. "
                         "\"trajectory.h_turn_mm\"")
    node = raw
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise SceneError(f"{source}: vary.{dotted!r}: {part} is not a table in the scene")
    node[parts[-1]] = value


class Campaign:
    """A parsed campaign.

    A parsed campaign: the base scene's raw tables, the seeds, the grid and the material draws.



    Parameters
    ----------
    text : str
        The campaign's TOML.
    source : str
        Named in the messages.
    find : callable, optional
        ``find(name, kind)``: a shipped file's path from a name and its kind,
        "scenes" or "tables" (``scene = "exp2_paper"``).
    read_fit : callable, optional
        ``fit --json``'s output from a path (default: json from the file).
    table : str, optional
        The controller's table where the scene names none.
    """

    def __init__(self, text: str, source: str = "campaign", find=None, read_fit=None,
                 table=None) -> None:
        raw = self._parse(text, source)
        self.source = source
        self.folder = os.path.dirname(os.path.abspath(source)) if source != "campaign" \
            else os.getcwd()
        self.scene_path = self._path(raw["scene"], find and (lambda n: find(n, "scenes")))
        self.base_text = read_limited_text(self.scene_path, "the campaign's scene")
        try:
            self.base = tomllib.loads(self.base_text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{self.scene_path}: not a readable scene: {exc}") from None
        self.seeds = raw.get("seeds", 1)
        if self.seeds < 1:
            raise SceneError(f"{source}: seeds = {self.seeds!r}: at least 1")
        self.vary = self._grid(raw.get("vary", {}))
        given = raw.get("material")
        samples = given.get("samples", 1) if isinstance(given, dict) else 1
        size = math.prod(len(v) for v in self.vary.values()) * self.seeds * \
            (samples if isinstance(samples, int) and samples > 0 else 1)
        if size > MAX_RUNS:  # counted before anything is built: memory stays bounded
            raise SceneError(f"{source}: {size} runs (the grid's points x seeds x samples), "
                             f"above the {MAX_RUNS} a campaign may hold")
        self.base_seed = self.base.get("run", {}).get("seed", 0)
        self.default_table, self.find = table, find  # the table where the scene names none
        self._tables: dict = {}  # a grid point's table: path, and its contents' hash
        self.refused = None  # draws refused, where materials are drawn from a fit
        self.materials = self._draws(given, read_fit)
        self.runs = self._runs()
        self._check_every_point()

    @staticmethod
    def _parse(text, source):
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{source}: not valid TOML: {exc}") from None
        unknown = sorted(set(raw) - set(KEYS))
        if unknown:
            raise SceneError(f"{source}: {unknown[0]}: unknown key; known: {', '.join(KEYS)}")
        for key, kind in KEYS.items():
            if key in raw and (not isinstance(raw[key], kind) or isinstance(raw[key], bool)):
                raise SceneError(f"{source}: {key} = {raw[key]!r}: must be {kind.__name__}")
        if "scene" not in raw:
            raise SceneError(f"{source}: scene: missing (the base scene: a path or a name)")
        return raw

    def _path(self, name, find=None):
        """Return a path the campaign names.

        Beside the campaign file first, then as given (from the working folder), then a
        shipped name.
        """
        beside = os.path.join(self.folder, name)
        if os.path.exists(beside):
            return beside
        return find(name) if find else name

    def _grid(self, vary):
        grid = {}
        for key, values in vary.items():
            if not isinstance(values, list) or not values:
                raise SceneError(f"{self.source}: vary.{key!r}: a non-empty list of values")
            if key == "run.seed":
                raise SceneError(f"{self.source}: vary.'run.seed': a campaign's seeds are its "
                                 "own (seeds = N runs each point with the scene's seed + 0 to "
                                 "N - 1); vary the scene's seed by seeds, not as a key")
            odd = next((v for v in values if isinstance(v, (dict, list))), None)
            if odd is not None:
                raise SceneError(f"{self.source}: vary.{key!r} = {odd!r}: a value of one key "
                                 "(a number, a string or a boolean); vary a table's keys one "
                                 "by one (\"effects.lag.time_constant_s\")")
            grid[key] = values
        return grid

    def table_of(self, values):
        """(path, contents' hash) of the controller's table at a grid point (its varied values).

        The scene's membrane.table (beside the scene first, then as given, then a shipped
        name), else the caller's default; SceneError where it is not a readable table.
        """
        raw = copy.deepcopy(self.base)
        for key, value in values.items():
            _set(raw, key, value, self.source)
        named = raw.get("membrane", {}).get("table")
        if named is not None and not isinstance(named, str):
            raise SceneError(f"{self.source}: membrane.table = {named!r}: a path or a name")
        path = self.default_table
        if named:
            beside = os.path.join(os.path.dirname(os.path.abspath(self.scene_path)), named)
            path = beside if os.path.exists(beside) else \
                (self.find(named, "tables") if self.find else named)
        if path is None:
            return None, ""
        if path not in self._tables:
            from membrane.tables import read_metadata
            if not os.path.exists(path):
                raise SceneError(f"{self.source}: membrane.table {named or path!r}: no such "
                                 "file")
            if not os.path.isfile(path):
                raise SceneError(f"{self.source}: membrane.table {named or path!r}: not a "
                                 "regular file (a table is a Parquet file)")
            try:
                read_metadata(path)
            except Exception as exc:  # noqa: BLE001 - any way a file is not a table
                raise SceneError(f"{self.source}: membrane.table {named or path!r}: not a "
                                 f"readable table ({type(exc).__name__}: {exc})") from None
            self._tables[path] = file_hash(path)
        return path, self._tables[path]

    def _draws(self, given, read_fit):
        """[(sample, spec)] of the plant's materials, or [(None, None)]."""
        if given is None:
            return [(None, None)]
        extra = sorted(set(given) - {"fit", "samples"})
        if extra:
            raise SceneError(f"{self.source}: material.{extra[0]}: unknown key; known: fit, "
                             "samples")
        path, n = given.get("fit"), given.get("samples")
        if not isinstance(path, str) or not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SceneError(f"{self.source}: [material] needs fit = \"FILE.json\" (fit --json's "
                             "output) and samples = N >= 1")
        fit = (read_fit or _read_fit)(self._path(path))
        specs, self.refused = draw_materials(fit, n, np.random.default_rng(self.base_seed),
                                             f"{self.source}: material.fit {path!r}")
        return list(enumerate(specs))

    def _runs(self):
        keys = list(self.vary)
        scene = hashlib.sha256(self.base_text.encode()).hexdigest()[:20]
        runs = []
        for combo in itertools.product(*(self.vary[k] for k in keys)):
            values = dict(zip(keys, combo))
            context = f"{scene}:{self.table_of(values)[1]}"  # the scene's and the table's
            for sample, spec in self.materials:
                for k in range(self.seeds):
                    runs.append(Run(values, k, spec, sample, context))
        return runs

    def table(self, run):
        """Return the controller's table of a run (a path)."""
        return self.table_of(run.values)[0]

    def raw_scene(self, run):
        """Return the run's scene as raw TOML tables.

        The base, the varied values, the seed (the scene's + k).
        """
        raw = copy.deepcopy(self.base)
        for key, value in run.values.items():
            _set(raw, key, value, self.source)
        raw.setdefault("run", {})["seed"] = self.base_seed + run.seed
        return raw

    def scene(self, run):
        """Return the run's scene, checked (SceneError naming the varied key)."""
        from .scene import parse_scene_tables
        try:
            return parse_scene_tables(self.raw_scene(run), self.scene_path)
        except SceneError as exc:
            values = ", ".join(f"{k} = {v!r}" for k, v in run.values.items())
            raise SceneError(f"{self.source}: the scene with {values or 'no change'}: {exc}") \
                from None

    def _check_every_point(self) -> None:
        seen = set()
        for run in self.runs:
            point = json.dumps(run.values, sort_keys=True)
            if point not in seen:
                seen.add(point)
                self.scene(run)

    @property
    def identity(self):
        """Give what the campaign's runs depend on, each part a hash.

        What the campaign's runs depend on, by part, each a hash (a resumed campaign must
        be the same campaign; the parts say what changed): the base scene, the table, the
        runs.
        """
        def digest(value):
            return hashlib.sha256(json.dumps(value, sort_keys=True, default=str)
                                  .encode()).hexdigest()[:20]
        return {"scene": digest(self.base_text),
                "tables": digest(sorted(self._tables.values())),
                "runs": digest([r.to_json() for r in self.runs])}


def read_limited_text(path, what: str):
    """Return a small text file's contents; SceneError naming it."""
    from membrane.io import TEXT_LIMIT, read_limited
    data = read_limited(path, TEXT_LIMIT, SceneError, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not a readable {what}: {exc}") from None


def file_hash(path):
    """Return a file's contents' SHA-256 (20 hex digits), "" for None."""
    if path is None:
        return ""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()[:20]


def _read_fit(path):
    from membrane.io import TEXT_LIMIT, read_limited
    data = read_limited(path, TEXT_LIMIT, SceneError, "the fit")
    try:
        return json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not fit --json's output: {exc}") from None


def draw_materials(fit, n: int, rng, where: str = "the fit"):
    """(n material specs, draws refused).

    A multivariate normal about fit --json's parameters with its covariance; a draw the law
    refuses or that is not a stable material (Drucker, membrane.materials.check_stable) is
    refused and drawn again.
    """
    from membrane import MembraneError
    from membrane.materials import check_stable, parse_material
    try:
        law, params, cov = fit["law"], fit["parameters"], np.array(fit["covariance"], float)
    except (KeyError, TypeError, ValueError):
        raise SceneError(f"{where}: needs law, parameters and covariance (fit --json's "
                         "output)") from None
    keys = list(params)
    mean = np.array([params[k] for k in keys], float)
    if cov.shape != (len(keys), len(keys)) or not np.isfinite(cov).all():
        raise SceneError(f"{where}: covariance must be a finite {len(keys)} x {len(keys)} "
                         "matrix in the parameters' order")
    specs: list = []
    refused = 0
    for _ in range(MAX_DRAW_FACTOR * n):
        if len(specs) == n:
            break
        x = rng.multivariate_normal(mean, cov, method="eigh")
        spec = f"{law}:" + ",".join(f"{k}={v!r}" for k, v in zip(keys, x.tolist()))
        try:
            check_stable(parse_material(spec))
        except (MembraneError, ValueError):
            refused += 1
            continue
        specs.append(spec)
    if len(specs) < n:
        raise SceneError(f"{where}: {refused} of {refused + len(specs)} draws were not stable "
                         "materials: the fit's uncertainty reaches outside the law's range")
    return specs, refused


def figure_name(target) -> str:
    """Return the column suffix of a target: ``1.0N``."""
    return f"{float(target)!r}N"


FIGURES = ("max_rel_error", "mean_rel_error", "hysteresis")
# A worker's controllers, by what they are built from: the runs of a campaign that share a
# table share its loading and its interpolant's coefficients (a twelfth of a run's time).
_CONTROLLERS: dict = {}
CONTROLLERS_KEPT = 8  # tables a worker keeps built (a campaign's grid points rarely vary more)


def _controller(scene, table, context: str):
    """Give a run's controller: a copy of the one built for the same table and membrane.

    Keyed by the sheet's spec, the table's path, the campaign's hash of the table's contents
    (the run's context) and what a height means; a copy, so no count one run keeps is
    another's.
    """
    from .assembly import scene_controller
    key = (scene.membrane, os.fspath(table) if table is not None else None, context,
           scene.control.height)
    fc = _CONTROLLERS.get(key)
    if fc is None:
        fc = scene_controller(scene, scene.membrane.membrane(), table)
        if len(_CONTROLLERS) >= CONTROLLERS_KEPT:
            _CONTROLLERS.clear()
        _CONTROLLERS[key] = fc
    fresh = copy.copy(fc)
    fresh.clamped = 0
    return fresh


def run_row(campaign_run, scene, table):
    """One run's row.

    The varied values by key, ``seed`` (k: the scene's seed + k), the plant's material where
    drawn, and per target the replay summary's figures (``max_rel_error_1.0N``,
    ``mean_rel_error_1.0N``, ``hysteresis_1.0N``).
    """
    from .run import replay_summary
    from .scene import scene_membrane
    plant = None
    if campaign_run.material is not None:
        from membrane.materials import parse_material
        base = scene_membrane(scene)
        from membrane import Membrane
        plant = Membrane(base.radius, base.thickness, parse_material(campaign_run.material))
    summary = replay_summary(scene, table=table, plant=plant,
                             controller=_controller(scene, table, campaign_run.context))
    row = dict(campaign_run.values)
    row["seed"] = campaign_run.seed
    if campaign_run.material is not None:
        row["sample"] = campaign_run.sample
        row["material"] = campaign_run.material
    for t in summary["targets"]:
        for name in FIGURES:
            value = t[name]
            row[f"{name}_{figure_name(t['force_n'])}"] = value if math.isfinite(value) else None
    row["run_key"] = campaign_run.key
    return row
