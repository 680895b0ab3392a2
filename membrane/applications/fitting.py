"""Material constants from a user's own test data (``cli.py fit``).

Data sets, each a DataFrame:

- homogeneous tests with columns ``stretch, stress_pa`` (nominal stress: force
  over undeformed area, as testing machines export it), incompressible:
  ``uniaxial`` (l1 = l, l2 = l3 = l^-1/2), ``equibiaxial`` (l1 = l2 = l) and
  ``planar`` (pure shear: l1 = l, l2 = 1). With the plane-stress energy
  w(l1, l2) of the material interface (l3 = 1/(l1 l2) eliminated, sigma3 = 0)
  the nominal stress is P = modulus * dw/dl1 at (l, l2) in all three: for
  uniaxial, dw/dl2 vanishes at l2 = l^-1/2 by symmetry, so no lateral load.
- ``inflation``: columns ``pressure_pa, force_n, height_m``, the actuator
  measured directly (h0 against p under a load, the paper's Experiment 1),
  for a membrane of given radius and thickness. The forward model is the
  membrane solver: the pressure that holds each load at its height
  (``Membrane.pressure_for``), warm-started along the data sorted by load and
  height, so every residual is in Pa like the tests'.

The fit is scipy.optimize.least_squares inside each law's admissible bounds.
Weighting "relative" (the default) divides each residual by the larger of
the data's |value| and 1 % of the data set's largest |value|, so the
small-strain region, where stresses are small but the modulus is decided,
counts as much as the large stretches; "absolute" fits the stress in Pa.
"""
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import InvalidInputError, MembraneError
from ..materials import NeoHookean, law_factory
from ..materials.law import i1_excess

HOMOGENEOUS = ("uniaxial", "equibiaxial", "planar")
KINDS = HOMOGENEOUS + ("inflation",)
COLUMNS: dict[str, tuple[str, ...]] = {k: ("stretch", "stress_pa") for k in HOMOGENEOUS}
COLUMNS["inflation"] = ("pressure_pa", "force_n", "height_m")
WEIGHTINGS = ("relative", "absolute")
RELATIVE_FLOOR = 0.01  # of a data set's largest |value|: the relative weighting's floor
STDERR_WARN = 0.5  # relative standard error above which a parameter is "not determined"
BAD_RESIDUAL = 10.0  # relative residual of a point the forward model cannot solve
LARGE_FIT_POINTS = 100_000  # homogeneous points past which a fit takes seconds: it shows progress
R2_WARN = 0.9  # a fit below this explains too little of the data to be used without a look
STRESS_MAX = 1e9  # Pa: a test stress beyond 1 GPa is no elastomer's (they tear below 0.1 GPa)


@dataclass
class FitResult:
    """What ``fit`` found.

    parameters and stderr are keyed by the law's spec keys (moduli in Pa); r2 and rms_pa are of
    the unweighted residuals in Pa over every point; curves holds, per data set, the data and
    the fit.
    """

    law: str
    material: object
    parameters: dict
    stderr: dict
    r2: float
    rms_pa: float
    n_points: int
    n_fitted: int = 0  # the points r2 and rms are over (with an equilibrium)
    warnings: list = field(default_factory=list)
    curves: dict = field(default_factory=dict)
    covariance: list = field(default_factory=list)  # rows and columns in parameters' order

    def to_json(self):
        """Give the fit as JSON-ready values."""
        return {"law": self.law, "parameters": self.parameters, "stderr": self.stderr,
                "covariance": self.covariance,
                "r2": self.r2, "rms_pa": self.rms_pa, "n_points": self.n_points,
                "n_fitted": self.n_fitted,
                "warnings": list(self.warnings)}


# --------------------------------------------------------------- data
def check_data(kind: str, frame, source: str = "data"):
    """Return the data set's columns as float arrays, checked.

    One InvalidInputError naming the file and the offending value otherwise.
    """
    if kind not in KINDS:
        raise InvalidInputError(f"{source}: unknown data kind {kind!r} (one of {', '.join(KINDS)})")
    need = COLUMNS[kind]
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise InvalidInputError(f"{source}: missing column(s) {', '.join(missing)}; a {kind} "
                                f"file has columns {','.join(need)}")
    out = {}
    for c in need:
        values = pd.to_numeric(frame[c], errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            cell = frame[c].iloc[bad[0]]
            cell = cell.item() if isinstance(cell, np.generic) else cell  # not np.float64(nan)
            raise InvalidInputError(f"{source}: row {bad[0] + 1}, {c} = {cell!r}: "
                                    "not a finite number")
        out[c] = values
    checks = {"stretch": ("> 0", lambda v: v > 0),
              "stress_pa": (f"at most {STRESS_MAX:g} Pa in size (an elastomer's stresses are "
                            "MPa at most: is the unit Pa?)", lambda v: np.abs(v) <= STRESS_MAX),
              "pressure_pa": (">= 0", lambda v: v >= 0),
              "force_n": (">= 0", lambda v: v >= 0), "height_m": (">= 0", lambda v: v >= 0)}
    for c, (rule, ok) in checks.items():
        if c in out:
            bad = np.flatnonzero(~ok(out[c]))
            if bad.size:
                raise InvalidInputError(f"{source}: row {bad[0] + 1}, {c} = {float(out[c][bad[0]])!r}: "
                                        f"must be {rule}")
    if not len(out[need[0]]):
        raise InvalidInputError(f"{source}: no rows")
    return out


def read_data(kind: str, path):
    """Return a data set from a CSV file (columns as in COLUMNS[kind])."""
    import io
    import os

    from ..io import TABLE_TEXT_LIMIT, read_limited
    if not os.path.exists(path):
        raise InvalidInputError(f"--{kind} {str(path)!r}: no such file")
    data = read_limited(path, TABLE_TEXT_LIMIT, InvalidInputError, f"--{kind}")
    try:
        frame = pd.read_csv(io.BytesIO(data), comment="#", skipinitialspace=True)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise InvalidInputError(f"--{kind} {str(path)!r}: not a readable CSV ({exc})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return check_data(kind, frame, f"--{kind} {str(path)!r}")


def homogeneous_stretches(kind: str, stretch):
    """(l1, l2) of a homogeneous test at stretch l."""
    if kind == "uniaxial":
        return stretch, stretch ** -0.5
    if kind == "equibiaxial":
        return stretch, stretch
    return stretch, np.ones_like(stretch)


def nominal_stress(material, kind: str, stretch):
    """Return the law's nominal stress (Pa) of a homogeneous test at stretch l."""
    l1, l2 = homogeneous_stretches(kind, np.asarray(stretch, float))
    return material.modulus * np.asarray(material.reduced_energy(l1, l2)[1], float)


# --------------------------------------------------------------- fit
def _i1_excess(kind, stretch):
    return i1_excess(*homogeneous_stretches(kind, stretch))


class _Model:
    """The residuals of every data set for a parameter vector."""

    def __init__(self, data, weighting, geometry) -> None:
        self.data = data
        self.weighting = weighting
        self.geometry = geometry
        self.observed = np.concatenate([self._observed(k, d) for k, d in data])
        scales = []
        for kind, d in data:
            y = self._observed(kind, d)
            floor = RELATIVE_FLOOR * max(np.max(np.abs(y)), 1e-300)
            scales.append(np.maximum(np.abs(y), floor) if weighting == "relative"
                          else np.ones_like(y))
        self.scale = np.concatenate(scales)
        self._guesses: dict = {}
        # the points with an equilibrium at some constants the fit tried
        self.ever_solved = np.zeros(self.observed.shape, dtype=bool)

    @staticmethod
    def _observed(kind, d):
        return d["pressure_pa"] if kind == "inflation" else d["stress_pa"]

    def predict(self, material, kind: str, d):
        if kind != "inflation":
            return nominal_stress(material, kind, d["stretch"])
        return self._inflation(material, d)

    def _inflation(self, material, d):
        from ..model import Membrane
        radius, thickness = self.geometry
        membrane = Membrane(radius, thickness, material)
        order = np.lexsort((d["height_m"], d["force_n"]))
        out = np.full(len(order), np.nan)
        prev = None
        for i in order:
            try:
                eq = membrane.pressure_for(d["height_m"][i], d["force_n"][i], guess=prev,
                                           warn=False)
            except MembraneError:
                prev = None
                continue
            out[i] = eq.pressure
            prev = eq if eq.lifted else None
        return out

    def predictions(self, material):
        return np.concatenate([self.predict(material, k, d) for k, d in self.data])

    def residuals(self, material):
        r = (self.predictions(material) - self.observed) / self.scale
        bad = ~np.isfinite(r)
        self.ever_solved |= ~bad
        if bad.any():  # a point the law cannot reach: a large, finite penalty
            r[bad] = BAD_RESIDUAL * (1.0 if self.weighting == "relative" else np.max(self.scale))
        return r


def _neo_hookean_c1(data, geometry):
    """Return the least-squares c1 of a neo-Hookean law (its stress is linear in c1)."""
    num = den = 0.0
    unit = NeoHookean(1.0)
    for kind, d in data:
        if kind == "inflation":
            continue
        s = nominal_stress(unit, kind, d["stretch"])
        num += float(np.dot(s, d["stress_pa"]))
        den += float(np.dot(s, s))
    if den > 0.0 and num > 0.0:
        return num / den
    if not any(kind == "inflation" for kind, _ in data):
        raise InvalidInputError(
            "the test data carry no tension: every stress is 0, or of the opposite sign to "
            "the strain (a test in tension has stress > 0 at stretches > 1); check the "
            "stretch and stress_pa columns")
    # inflation only: scale the paper's Ecoflex modulus by the pressures
    model = _Model([(k, d) for k, d in data if k == "inflation"], "relative", geometry)
    predicted = model.predictions(NeoHookean(8045.0))
    ok = np.isfinite(predicted) & (predicted > 0)
    if not ok.any():
        return 8045.0
    return 8045.0 * float(np.median(model.observed[ok] / predicted[ok]))


def fit(law, data, weighting: str = "relative", max_stretch: float | None = None, terms: int = 2,
        geometry=None,
        progress: bool | None = False):
    """Fit law (one of membrane.materials.law_names()) to data.

    A list of (kind, arrays) pairs as check_data returns them. max_stretch: use homogeneous
    points up to this stretch only. terms: Ogden terms (1 to 3). geometry: (radius, thickness)
    in m of the membrane the inflation data come from (default: the paper's). Returns a
    FitResult; raises InvalidInputError on unusable input. progress: with inflation data, where
    each evaluation solves the membrane, a count of the evaluations on stderr (None: if stderr
    is a terminal); a fit to homogeneous tests alone takes milliseconds and shows none.
    """
    from scipy.optimize import least_squares

    from ..model import DEFAULT_RADIUS, DEFAULT_THICKNESS
    factory = law_factory(law, f"law {law!r}")
    if weighting not in WEIGHTINGS:
        raise InvalidInputError(f"weighting {weighting!r}: one of {', '.join(WEIGHTINGS)}")
    if not data:
        raise InvalidInputError("no data: give at least one data set")
    geometry = geometry or (DEFAULT_RADIUS, DEFAULT_THICKNESS)
    data = _within_stretch(data, max_stretch)
    i1_max = max([float(np.max(_i1_excess(k, d["stretch"]))) for k, d in data
                  if k != "inflation"] + [0.0])
    spec = factory.fit_space(terms=terms, i1_max=i1_max)
    n_points = sum(len(next(iter(d.values()))) for _, d in data)
    n_par = len(spec.keys)
    if n_points < n_par + 1:
        raise InvalidInputError(f"{n_points} data point(s) for the {n_par} parameter(s) of "
                                f"{law}: need at least {n_par + 1}")
    model = _Model(data, weighting, geometry)
    c1 = _neo_hookean_c1(data, geometry)
    x0 = np.clip(spec.start(c1), np.array(spec.lower) + 1e-12 * c1, np.array(spec.upper))
    x0 = np.where(np.isfinite(x0), x0, 1.0)
    # parameters on their own scales: moduli by c1, the dimensionless as they are
    x_scale = np.array([1.0 if k in spec.dimensionless else c1 for k in spec.keys])

    from ..progress import bar
    large = any(kind == "inflation" for kind, _ in data) or n_points > LARGE_FIT_POINTS
    with bar(None, "evaluation", progress if large else False, desc="fitting") as evaluated:
        def residuals(v):
            evaluated.update()
            return model.residuals(spec.build(v))

        sol = least_squares(residuals, x0, bounds=(spec.lower, spec.upper), x_scale=x_scale,
                            method="trf", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
    material = spec.build(sol.x)
    warnings = []
    if not sol.success:
        warnings.append(f"the optimiser stopped without converging: {sol.message}")
    _refuse_unreachable(model, data)
    predicted = model.predictions(material)
    absolute = predicted - model.observed
    fitted = np.isfinite(absolute)
    if not fitted.all():
        warnings.append(f"{int((~fitted).sum())} inflation point(s) have no equilibrium with "
                        "the fitted constants: r2 and rms are over the other "
                        f"{int(fitted.sum())}")
    ss_res = float(np.sum(absolute[fitted] ** 2))
    observed = model.observed[fitted]
    ss_tot = float(np.sum((observed - observed.mean()) ** 2)) if fitted.any() else 0.0
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    if math.isfinite(r2) and r2 < R2_WARN:
        warnings.append(f"a poor fit (r2 = {r2:.3g}, below {R2_WARN:g}): check that the "
                        "stretch column holds stretches (1 at rest, not strains) and the "
                        "stresses are nominal, in Pa")
    covariance = _covariance(sol, n_points)
    stderr = np.sqrt(np.diag(covariance))
    warnings += _parameter_warnings(spec, sol.x, stderr, x_scale)
    warnings += _stability_warnings(material, data)
    curves: dict = {}
    offset = 0
    for kind, d in data:
        n = len(next(iter(d.values())))
        curves.setdefault(kind, []).append({**d, "fit": predicted[offset:offset + n]})
        offset += n
    return FitResult(
        law=law, material=material,
        parameters={k: float(v) for k, v in zip(spec.keys, sol.x)},
        stderr={k: float(v) for k, v in zip(spec.keys, stderr)},
        r2=r2, rms_pa=math.sqrt(ss_res / max(int(fitted.sum()), 1)), n_points=n_points,
        n_fitted=int(fitted.sum()), warnings=warnings, curves=curves,
        covariance=[[float(v) for v in row] for row in covariance])


def _stability_warnings(material, data):
    """Return warnings where a fitted law is not Drucker stable.

    Return a fitted law that is not Drucker stable where a membrane or the data take it is
    named (a negative Yeoh c2 or Ogden term can make one).
    """
    from ..materials.stability import STRETCH_RANGE, drucker_violation, unstable_message
    top = max([STRETCH_RANGE] + [float(np.max(d["stretch"])) for k, d in data
                                 if k != "inflation"])
    where = drucker_violation(material, top)
    return [] if where is None else [unstable_message(material, where, top) + "; do not use "
                                     "it there (fit fewer terms, or up to --max-stretch)"]


def _refuse_unreachable(model, data):
    """Most inflation points without an equilibrium at every constant the fit tried.

    Not a fit but a unit mistake, most likely (heights in mm for m).
    """
    offset, never = 0, 0
    total = 0
    for kind, d in data:
        n = len(next(iter(d.values())))
        if kind == "inflation":
            never += int((~model.ever_solved[offset:offset + n]).sum())
            total += n
        offset += n
    if total and never > total / 2:
        raise InvalidInputError(
            f"{never} of {total} inflation points have no equilibrium at any constants the fit "
            "tried: are height_m in metres and force_n in newtons (a height of 10 mm is "
            "0.01)? The pressures in Pa?")


def _within_stretch(data, max_stretch):
    """Return the data sets without homogeneous points above ``max_stretch``.

    Return the data sets with homogeneous points above max_stretch left out (a set left empty
    is dropped); inflation data are kept whole.
    """
    if max_stretch is None:
        return data
    if not (math.isfinite(max_stretch) and max_stretch > 1.0):
        raise InvalidInputError(f"max stretch {max_stretch!r}: must be a number > 1")
    kept = []
    for kind, d in data:
        if kind != "inflation":
            mask = d["stretch"] <= max_stretch
            d = {k: v[mask] for k, v in d.items()}
            if not mask.any():
                continue
        kept.append((kind, d))
    return kept


def _parameter_warnings(spec, x, stderr, x_scale):
    """Warn of parameters the fit did not determine.

    A parameter at one of its bounds is constrained there, not fitted; one whose
    standard error is large against it is not determined.
    """
    warnings = []
    for i, key in enumerate(spec.keys):
        at_bound = False
        for bound, word in ((spec.lower[i], "lower"), (spec.upper[i], "upper")):
            if math.isfinite(bound) and abs(x[i] - bound) <= 1e-6 * max(abs(bound), x_scale[i]):
                hint = f" ({spec.bound_hints[key]})" if key in spec.bound_hints else ""
                warnings.append(f"{key} = {x[i]:.6g} sits at its {word} bound {bound:g}"
                                f"{hint}: the law is constrained there, not fitted")
                at_bound = True
        rel = stderr[i] / abs(x[i]) if x[i] != 0 else math.inf
        if not at_bound and (not math.isfinite(stderr[i]) or rel > STDERR_WARN):
            warnings.append(f"{key} is not determined by the data (standard error "
                            f"{stderr[i]:.3g} against {x[i]:.6g})")
    return warnings


def _covariance(sol, n_points):
    """Return the parameters' covariance from the Jacobian at the solution.

    S^2 (J^T J)^-1 with s^2 the weighted residual variance (Gauss-Newton linearisation), by the
    singular values of J, V diag(1/sv^2) V^T, so that a combination the data cannot see
    (Mooney-Rivlin's C1 and C2 in planar tension, where only C1 + C2 enters) gets an enormous
    variance rather than the zero a pseudo-inverse would give it. Symmetric and positive
    semi-definite by construction; its diagonal is the squared standard errors.
    """
    j = sol.jac
    dof = max(n_points - j.shape[1], 1)
    s2 = 2.0 * sol.cost / dof
    _, sv, vt = np.linalg.svd(j, full_matrices=False)
    floor = max(sv.max(initial=0.0), 1e-300) * 1e-15
    inv = 1.0 / np.maximum(sv, floor) ** 2
    cov = (vt.T * (inv * s2)) @ vt
    return 0.5 * (cov + cov.T)  # symmetric to the last bit
