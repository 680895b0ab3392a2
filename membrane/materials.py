"""Material laws for the membrane: the material interface and its registry.

What a law supplies (every part of the package goes through this, never
through a law's own attributes):

- ``name``: the registry key and spec name (``"mooney-rivlin"``);
- :meth:`parameters`: the kernels' array ``[law id, dimensionless
  parameters...]`` (the id selects a branch in :mod:`membrane._materials`);
- ``modulus``: the small-strain modulus scale in Pa; tensions scale with
  ``2 h modulus`` and the non-dimensional problem with it;
- :meth:`dimensionless`: the dimensionless parameters (a non-dimensional
  table serves every material with the same ones);
- :meth:`metadata` and :meth:`from_metadata`: the round trip through a
  table's metadata;
- :meth:`spec` and :meth:`from_spec`: the CLI/scene form,
  ``"mooney-rivlin:c1=8045,c2=5015"`` (parsed by :func:`parse_material`);
- :meth:`reduced_energy`: a plain-Python (numpy) strain energy
  w = W / modulus and its derivatives in l1, l2 (l3 = 1 / (l1 l2)), written
  from the energy alone, for oracles and tests;
- ``may_have_limit_point``: whether the pressure-stretch path may turn, so
  load control needs the scanning solve (None: decide by scanning the free
  inflation path once, which Membrane does);
- ``limit_stretch``: the equibiaxial stretch from which the law no longer
  holds (Gent's locking), or None; a state whose contact disc or pole is
  stretched that far is refused;
- :meth:`guess_coefficients`: the cold-start guess of the contact stretch
  (coefficients of :func:`membrane._shooting.stretch_guess`);
- :meth:`example` (class method): instances for the tests that loop over
  every registered law.

Adding a law is one kernel branch in _materials.py plus one class here
registered in ``MATERIALS``.
"""
import math
from dataclasses import dataclass

import numpy as np

from ._materials import GENT, GENT_LOCK_MARGIN, MOONEY_RIVLIN, OGDEN, YEOH
from .errors import InvalidInputError

# Below this C2/C1 the pressure-stretch path of free inflation may turn (a
# limit point): the thin sphere has one for C2/C1 < 0.214 (Needleman 1977); the
# clamped disc is checked in tests/test_hard_cases.py. Such materials take the
# scanning solve, which finds the stable branch.
LIMIT_POINT_RATIO = 0.3

ECOFLEX_00_50_C1 = 8045.0  # Pa, the source paper's Ecoflex 00-50 fit
ECOFLEX_00_50_C2 = 5015.0  # Pa

# the default cold-start guess, fitted to Ecoflex (C2/C1 = 0.62); see _shooting.GUESS
_ECOFLEX_GUESS = (-2.227438, 0.7785151, 0.80248873, 0.16783698, 0.43791528, -0.99689844,
                  0.03291991, 0.16161441, -0.02986167, -0.34094863)
# laws scaled by mu/2 read it at the Ecoflex pressure of the same small-strain
# shear modulus (Mooney-Rivlin's mu/2 is C1 + C2): log P shifted by this
MU_SCALE_SHIFT = math.log1p(ECOFLEX_00_50_C2 / ECOFLEX_00_50_C1)


def _check_modulus(name, value, allow_zero):
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(f"{name} = {value!r} Pa: must be finite and {bound}")


class Material:
    """Base of the material laws; see the module docstring for the interface."""

    name = ""
    dimensionless_labels = {}  # display names of the dimensionless parameters

    def parameters(self):
        raise NotImplementedError

    @property
    def modulus(self):
        raise NotImplementedError

    def dimensionless(self):
        raise NotImplementedError

    def metadata(self):
        raise NotImplementedError

    @classmethod
    def from_metadata(cls, meta):
        raise NotImplementedError

    spec_keys = ()  # the spec's keys, in order (moduli in Pa)

    def spec(self):
        """``law:key=value,...`` with every key, exact (17 significant digits)."""
        return f"{self.name}:" + ",".join(f"{k}={getattr(self, k):.17g}" for k in self.spec_keys)

    @classmethod
    def from_spec(cls, params):
        """The law from a spec's parameters (all keys required), removing them."""
        return cls(*_take(params, cls.name, cls.spec_keys))

    def reduced_energy(self, l1, l2):
        raise NotImplementedError

    def strain_energy(self, l1, l2):
        """W(l1, l2) in Pa (J/m^3 of reference volume)."""
        return self.modulus * self.reduced_energy(l1, l2)[0]

    @property
    def may_have_limit_point(self):
        raise NotImplementedError

    limit_stretch = None  # no finite limit (Gent overrides)

    def guess_coefficients(self):
        """The cold-start guess (membrane._shooting.stretch_guess's form). A
        law scaled by its small-strain modulus mu/2 reads the Ecoflex fit at
        the pressure of the Ecoflex sheet with the same mu."""
        return np.array(_ECOFLEX_GUESS + (MU_SCALE_SHIFT,))

    def describe(self):
        return self.spec()

    @classmethod
    def example(cls):
        raise NotImplementedError


@dataclass(frozen=True)
class MooneyRivlin(Material):
    """Incompressible Mooney-Rivlin solid, W = C1 (I1 - 3) + C2 (I2 - 3).

    Parameters
    ----------
    c1, c2 : float
        Material constants in Pa (defaults: the paper's Ecoflex 00-50).
        c2 = 0 is the neo-Hookean solid.
    """

    c1: float = ECOFLEX_00_50_C1
    c2: float = ECOFLEX_00_50_C2
    name = "mooney-rivlin"
    spec_keys = ("c1", "c2")
    spec_defaults = {"c1": ECOFLEX_00_50_C1, "c2": ECOFLEX_00_50_C2}  # the bare name

    def guess_coefficients(self):
        """The Ecoflex fit in its own variable (P in units of C1)."""
        return np.array(_ECOFLEX_GUESS + (0.0,))
    dimensionless_labels = {"c2_over_c1": "C2/C1"}

    def __post_init__(self):
        object.__setattr__(self, "c1", float(self.c1))
        object.__setattr__(self, "c2", float(self.c2))
        _check_modulus("C1", self.c1, allow_zero=False)
        _check_modulus("C2", self.c2, allow_zero=True)

    @property
    def modulus(self):
        """Reference modulus in Pa: tensions scale with 2 h modulus."""
        return self.c1

    @property
    def ratio(self):
        """C2 / C1, the only parameter of the non-dimensional problem."""
        return self.c2 / self.c1

    @property
    def may_have_limit_point(self):
        return self.ratio < LIMIT_POINT_RATIO

    def parameters(self):
        """The kernels' parameter array: [law id, C2/C1]."""
        return np.array([float(MOONEY_RIVLIN), self.ratio])

    def dimensionless(self):
        return {"c2_over_c1": self.ratio}

    def metadata(self):
        return {"material": "MooneyRivlin", "law": self.name, "c1_pa": self.c1,
                "c2_pa": self.c2, "c2_over_c1": self.ratio}

    @classmethod
    def from_metadata(cls, meta):
        return cls(meta["c1_pa"], meta["c2_pa"])

    def reduced_energy(self, l1, l2):
        """w = (I1 - 3) + (C2/C1)(I2 - 3) and dw/dl1, dw/dl2 (l3 = 1/(l1 l2))."""
        a = self.ratio
        i1 = l1 ** 2 + l2 ** 2 + 1.0 / (l1 ** 2 * l2 ** 2)
        i2 = 1.0 / l1 ** 2 + 1.0 / l2 ** 2 + l1 ** 2 * l2 ** 2
        w = (i1 - 3.0) + a * (i2 - 3.0)
        dw1 = (2 * l1 - 2 / (l1 ** 3 * l2 ** 2)) + a * (-2 / l1 ** 3 + 2 * l1 * l2 ** 2)
        dw2 = (2 * l2 - 2 / (l2 ** 3 * l1 ** 2)) + a * (-2 / l2 ** 3 + 2 * l2 * l1 ** 2)
        return w, dw1, dw2

    def describe(self):
        if self.c2 == 0.0:
            return f"neo-Hookean (C1 = {self.c1:g} Pa)"
        return f"Mooney-Rivlin (C1 = {self.c1:g} Pa, C2 = {self.c2:g} Pa)"

    @classmethod
    def example(cls):
        return [cls(), cls(8045.0, 0.0), cls(1.0e5, 2.0e5)]


def NeoHookean(c1=ECOFLEX_00_50_C1):
    """Neo-Hookean solid W = C1 (I1 - 3): Mooney-Rivlin with C2 = 0."""
    return MooneyRivlin(c1, 0.0)


def _modulus(name, value):
    value = float(value)
    _check_modulus(name, value, allow_zero=False)
    return value


def _take(params, law, keys):
    """The spec's values for keys (all required), removed from params."""
    missing = [k for k in keys if k not in params]
    if missing:
        raise InvalidInputError(f"{law}: missing {', '.join(missing)}")
    return [params.pop(k) for k in keys]


def _i1(l1, l2):
    return l1 ** 2 + l2 ** 2 + 1.0 / (l1 ** 2 * l2 ** 2) - 3.0


def _di1(l1, l2):
    return 2 * l1 - 2 / (l1 ** 3 * l2 ** 2), 2 * l2 - 2 / (l2 ** 3 * l1 ** 2)


@dataclass(frozen=True)
class Gent(Material):
    """Gent, W = -(mu jm / 2) ln(1 - (I1 - 3)/jm): neo-Hookean (C1 = mu/2) at
    small strain, locking as I1 - 3 -> jm. mu in Pa, jm > 0 dimensionless."""

    mu: float
    jm: float
    name = "gent"
    spec_keys = ("mu", "jm")
    dimensionless_labels = {"jm": "Jm"}

    def __post_init__(self):
        object.__setattr__(self, "mu", _modulus("mu", self.mu))
        jm = float(self.jm)
        if not (math.isfinite(jm) and jm > 0):
            raise InvalidInputError(f"jm = {self.jm!r}: must be finite and > 0")
        object.__setattr__(self, "jm", jm)

    @property
    def modulus(self):
        return self.mu / 2.0

    may_have_limit_point = None  # a large jm turns (a thin sphere for jm above ~18)

    def parameters(self):
        return np.array([float(GENT), self.jm])

    @property
    def limit_stretch(self):
        """The equibiaxial stretch at which I1 - 3 = jm (1 - GENT_LOCK_MARGIN):
        the kernels continue the law's pole there (see
        membrane._materials.gent_tensions), so a state stretched that far is
        no Gent state and is refused. The stretch peaks at the pole or in the
        contact disc, where it is equibiaxial (checked along profiles in
        tests/test_materials.py)."""
        target = self.jm * (1.0 - GENT_LOCK_MARGIN)
        lo, hi = 1.0, 2.0
        while 2 * hi ** 2 + hi ** -4 - 3 < target:
            hi *= 2.0
        for _ in range(200):  # bisection on 2 l^2 + l^-4 - 3, rising for l > 1
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if 2 * mid ** 2 + mid ** -4 - 3 < target else (lo, mid)
            if hi - lo <= 1e-15 * hi:
                break
        return lo

    def dimensionless(self):
        return {"jm": self.jm}

    def metadata(self):
        return {"material": "Gent", "law": self.name, "mu_pa": self.mu, "jm": self.jm}

    @classmethod
    def from_metadata(cls, meta):
        return cls(meta["mu_pa"], meta["jm"])

    def reduced_energy(self, l1, l2):
        """w = W / (mu/2) = -jm ln(1 - X/jm), X = I1 - 3, and its derivatives.

        Within GENT_LOCK_MARGIN of the locking, w continues as the kernels'
        tension does (dw/dX along its tangent, so w quadratic in X): finite
        and convex, so a minimiser's trial step past the locking is merely
        expensive. States there are refused (limit_stretch); the continuation
        only keeps searches well defined."""
        x = _i1(l1, l2)
        d1, d2 = _di1(l1, l2)
        jm, margin = self.jm, GENT_LOCK_MARGIN
        x_c = jm * (1.0 - margin)
        inside = x <= x_c
        xi = np.where(inside, x, x_c)
        w_in = -jm * np.log1p(-xi / jm)
        g_in = jm / (jm - xi)
        slope = 1.0 / (margin * margin * jm)
        dx = np.where(inside, 0.0, x - x_c)
        w = w_in + g_in * dx + 0.5 * slope * dx * dx
        g = g_in + slope * dx
        return w, g * d1, g * d2

    def describe(self):
        return f"Gent (mu = {self.mu:g} Pa, Jm = {self.jm:g})"

    @classmethod
    def example(cls):
        return [cls(16e3, 40.0), cls(16e3, 5.0), cls(16e3, 200.0)]


@dataclass(frozen=True)
class Yeoh(Material):
    """Yeoh, W = c1 X + c2 X^2 + c3 X^3, X = I1 - 3 (Pa); c1 > 0, c3 >= 0 (so W
    grows without bound), c2 of either sign."""

    c1: float
    c2: float = 0.0
    c3: float = 0.0
    name = "yeoh"
    spec_keys = ("c1", "c2", "c3")
    dimensionless_labels = {"c2_over_c1": "c2/c1", "c3_over_c1": "c3/c1"}

    def __post_init__(self):
        object.__setattr__(self, "c1", _modulus("c1", self.c1))
        c2, c3 = float(self.c2), float(self.c3)
        if not math.isfinite(c2):
            raise InvalidInputError(f"c2 = {self.c2!r} Pa: must be finite")
        if not (math.isfinite(c3) and c3 >= 0):
            raise InvalidInputError(f"c3 = {self.c3!r} Pa: must be finite and >= 0")
        object.__setattr__(self, "c2", c2)
        object.__setattr__(self, "c3", c3)

    @property
    def modulus(self):
        return self.c1

    may_have_limit_point = None  # a soft Yeoh (c2 < 0) can turn

    def parameters(self):
        return np.array([float(YEOH), self.c2 / self.c1, self.c3 / self.c1])

    def dimensionless(self):
        return {"c2_over_c1": self.c2 / self.c1, "c3_over_c1": self.c3 / self.c1}

    def metadata(self):
        return {"material": "Yeoh", "law": self.name, "c1_pa": self.c1, "c2_pa": self.c2,
                "c3_pa": self.c3}

    @classmethod
    def from_metadata(cls, meta):
        return cls(meta["c1_pa"], meta["c2_pa"], meta["c3_pa"])

    def reduced_energy(self, l1, l2):
        b2, b3 = self.c2 / self.c1, self.c3 / self.c1
        x = _i1(l1, l2)
        d1, d2 = _di1(l1, l2)
        slope = 1.0 + 2.0 * b2 * x + 3.0 * b3 * x * x
        return x + b2 * x * x + b3 * x ** 3, slope * d1, slope * d2

    def describe(self):
        return f"Yeoh (c1 = {self.c1:g} Pa, c2 = {self.c2:g} Pa, c3 = {self.c3:g} Pa)"

    @classmethod
    def example(cls):
        return [cls(4e3, -100.0, 10.0), cls(8045.0)]


@dataclass(frozen=True)
class Ogden(Material):
    """Ogden, W = sum mu_i / alpha_i (l1^alpha_i + l2^alpha_i + l3^alpha_i - 3),
    one to three terms, mu_i in Pa, mu_i alpha_i > 0 for each term."""

    mu: tuple
    alpha: tuple
    name = "ogden"
    spec_keys = ("mu1", "alpha1", "mu2", "alpha2", "mu3", "alpha3")

    def __post_init__(self):
        mu = tuple(float(m) for m in np.atleast_1d(self.mu))
        alpha = tuple(float(a) for a in np.atleast_1d(self.alpha))
        if not 1 <= len(mu) <= 3 or len(mu) != len(alpha):
            raise InvalidInputError(f"Ogden: mu = {self.mu!r}, alpha = {self.alpha!r}: one to "
                                    "three terms, as many mu as alpha")
        for i, (m, a) in enumerate(zip(mu, alpha), 1):
            if not (math.isfinite(m) and math.isfinite(a) and m * a > 0):
                raise InvalidInputError(f"Ogden term {i}: mu{i} = {m!r} Pa, alpha{i} = {a!r}: "
                                        "both finite with mu alpha > 0")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "alpha", alpha)

    @property
    def dimensionless_labels(self):
        return {f"k{i}": f"mu{i}/M" for i in range(1, len(self.mu) + 1)}

    @property
    def modulus(self):
        return sum(m * a for m, a in zip(self.mu, self.alpha)) / 4.0

    may_have_limit_point = None

    def parameters(self):
        out = np.zeros(8)
        out[0], out[1] = float(OGDEN), len(self.mu)
        for i, (m, a) in enumerate(zip(self.mu, self.alpha)):
            out[2 + 2 * i], out[3 + 2 * i] = m / (2.0 * self.modulus), a
        return out

    def dimensionless(self):
        d = {}
        for i, (m, a) in enumerate(zip(self.mu, self.alpha), 1):
            d[f"k{i}"], d[f"alpha{i}"] = m / self.modulus, a
        return d

    def metadata(self):
        return {"material": "Ogden", "law": self.name, "mu_pa": list(self.mu),
                "alpha": list(self.alpha)}

    @classmethod
    def from_metadata(cls, meta):
        return cls(tuple(meta["mu_pa"]), tuple(meta["alpha"]))

    def spec(self):
        return f"{self.name}:" + ",".join(f"mu{i}={m:.17g},alpha{i}={a:.17g}" for i, (m, a)
                                          in enumerate(zip(self.mu, self.alpha), 1))

    @classmethod
    def from_spec(cls, params):
        mu, alpha = [], []
        for i in (1, 2, 3):
            if f"mu{i}" in params or f"alpha{i}" in params:
                m, a = _take(params, cls.name, (f"mu{i}", f"alpha{i}"))
                mu.append(m)
                alpha.append(a)
        if not mu:
            raise InvalidInputError("material ogden: missing mu1, alpha1")
        return cls(tuple(mu), tuple(alpha))

    def reduced_energy(self, l1, l2):
        l3 = 1.0 / (l1 * l2)
        w = d1 = d2 = 0.0
        for m, a in zip(self.mu, self.alpha):
            w = w + m / a * (l1 ** a + l2 ** a + l3 ** a - 3.0)
            d1 = d1 + m * (l1 ** (a - 1) - l3 ** a / l1)
            d2 = d2 + m * (l2 ** (a - 1) - l3 ** a / l2)
        return w / self.modulus, d1 / self.modulus, d2 / self.modulus

    def describe(self):
        terms = ", ".join(f"mu{i} = {m:g} Pa, alpha{i} = {a:g}" for i, (m, a)
                          in enumerate(zip(self.mu, self.alpha), 1))
        return f"Ogden ({terms})"

    @classmethod
    def example(cls):
        return [cls((2 * 8045.0, -2 * 5015.0), (2.0, -2.0)), cls((12e3,), (3.0,)),
                cls((10e3, 50.0, -100.0), (1.5, 5.0, -2.0))]


class _NeoHookeanSpec:
    """``neo-hookean:c1=...``: the spec name of Mooney-Rivlin with C2 = 0."""

    spec_keys = ("c1",)
    spec_defaults = {"c1": ECOFLEX_00_50_C1}

    @staticmethod
    def from_spec(params):
        return NeoHookean(*_take(params, "neo-hookean", ("c1",)))


MATERIALS = {"mooney-rivlin": MooneyRivlin, "gent": Gent, "yeoh": Yeoh,
             "ogden": Ogden}  # every registered law, by name
SPEC_ALIASES = {"neo-hookean": _NeoHookeanSpec}


def parse_material(text):
    """A material from its spec, ``NAME`` or ``NAME:key=value,...`` (values in
    Pa for moduli), e.g. ``mooney-rivlin:c1=8045,c2=5015`` or
    ``neo-hookean:c1=8045``. Raises InvalidInputError naming what is wrong."""
    name, _, rest = str(text).strip().partition(":")
    name = name.strip().lower()
    factory = _factory(name, f"material {text!r}")
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip().lower()
        try:
            if not eq:
                raise ValueError
            number = float(value)
        except ValueError:
            raise InvalidInputError(f"material {text!r}: {item!r} is not key=number") from None
        if key in params:
            raise InvalidInputError(f"material {text!r}: {key} given twice")
        params[key] = number
    return _build(factory, name, params, f"material {text!r}")


def _known_laws():
    return ", ".join(sorted(set(MATERIALS) | set(SPEC_ALIASES)))


def _factory(name, what):
    """The class (or alias) that builds law `name` from its spec's keys."""
    factory = MATERIALS.get(name) or SPEC_ALIASES.get(name)
    if factory is None:
        raise InvalidInputError(f"{what}: unknown law {name!r}; known: {_known_laws()}")
    return factory


def _build(factory, name, params, what):
    unknown = sorted(set(params) - set(factory.spec_keys))
    if unknown:
        raise InvalidInputError(f"{what}: unknown parameter(s) {unknown} for {name} (its keys: "
                                f"{', '.join(factory.spec_keys)})")
    if not params and getattr(factory, "spec_defaults", None):
        params = dict(factory.spec_defaults)  # the bare name: the paper's Ecoflex 00-50
    try:
        return factory.from_spec(params)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{what}: {exc}") from None


def material_from_mapping(table, what="[material]"):
    """A material from a mapping with ``law`` and the spec's keys (the
    ``[material]`` table of a material file)."""
    if not isinstance(table, dict):
        raise InvalidInputError(f"{what}: must be a table with law = \"...\" and its keys")
    params = dict(table)
    name = params.pop("law", None)
    if not isinstance(name, str):
        raise InvalidInputError(f"{what}: needs law = \"NAME\" (one of {_known_laws()})")
    name = name.strip().lower()
    factory = _factory(name, what)
    clean = {}
    for key, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidInputError(f"{what}: {key} = {value!r} is not a number")
        clean[str(key).lower()] = float(value)
    return _build(factory, name, clean, what)


def read_material_file(path):
    """The material of a TOML file's ``[material]`` table (``law = "gent"``,
    ``mu = 16000.0``, ``jm = 40.0``: the spec's keys, moduli in Pa), as
    ``cli.py fit --out`` writes it."""
    import tomllib
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except OSError as exc:
        raise InvalidInputError(f"material file {str(path)!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"material file {str(path)!r}: not TOML ({exc})") from None
    if "material" not in raw:
        raise InvalidInputError(f"material file {str(path)!r}: no [material] table")
    return material_from_mapping(raw["material"], f"material file {str(path)!r} [material]")


def material_toml(material, comment=""):
    """The text of a material file for this material (read_material_file's form)."""
    name, _, rest = material.spec().partition(":")
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += ["[material]", f'law = "{name}"']
    for item in rest.split(","):
        key, _, value = item.partition("=")
        lines.append(f"{key} = {float(value)!r}")
    return "\n".join(lines) + "\n"


def material_from_metadata(meta):
    """The material a table's membrane metadata describes (tables made before
    the ``law`` key was recorded are Mooney-Rivlin)."""
    name = meta.get("law")
    if name is None and meta.get("material") == "MooneyRivlin":
        name = "mooney-rivlin"
    if name not in MATERIALS:
        raise InvalidInputError(f"material {meta.get('material')!r} (law {name!r}): not a "
                                f"law this version knows ({', '.join(sorted(MATERIALS))})")
    return MATERIALS[name].from_metadata(meta)
