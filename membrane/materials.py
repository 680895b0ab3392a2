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
  load control needs the scanning solve;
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

from ._materials import MOONEY_RIVLIN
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

    def spec(self):
        raise NotImplementedError

    @classmethod
    def from_spec(cls, params):
        raise NotImplementedError

    def reduced_energy(self, l1, l2):
        raise NotImplementedError

    def strain_energy(self, l1, l2):
        """W(l1, l2) in Pa (J/m^3 of reference volume)."""
        return self.modulus * self.reduced_energy(l1, l2)[0]

    @property
    def may_have_limit_point(self):
        raise NotImplementedError

    def guess_coefficients(self):
        return np.array(_ECOFLEX_GUESS)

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

    def spec(self):
        return f"{self.name}:c1={self.c1:g},c2={self.c2:g}"

    @classmethod
    def from_spec(cls, params):
        return cls(params.pop("c1", ECOFLEX_00_50_C1), params.pop("c2", ECOFLEX_00_50_C2))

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


class _NeoHookeanSpec:
    """``neo-hookean:c1=...``: the spec name of Mooney-Rivlin with C2 = 0."""

    @staticmethod
    def from_spec(params):
        return NeoHookean(params.pop("c1", ECOFLEX_00_50_C1))


MATERIALS = {"mooney-rivlin": MooneyRivlin}  # every registered law, by name
SPEC_ALIASES = {"neo-hookean": _NeoHookeanSpec}


def parse_material(text):
    """A material from its spec, ``NAME`` or ``NAME:key=value,...`` (values in
    Pa for moduli), e.g. ``mooney-rivlin:c1=8045,c2=5015`` or
    ``neo-hookean:c1=8045``. Raises InvalidInputError naming what is wrong."""
    name, _, rest = str(text).strip().partition(":")
    name = name.strip().lower()
    factory = MATERIALS.get(name) or SPEC_ALIASES.get(name)
    if factory is None:
        known = ", ".join(sorted(set(MATERIALS) | set(SPEC_ALIASES)))
        raise InvalidInputError(f"material {text!r}: unknown law {name!r}; known: {known}")
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        try:
            if not eq:
                raise ValueError
            params[key.strip().lower()] = float(value)
        except ValueError:
            raise InvalidInputError(f"material {text!r}: {item!r} is not key=number") from None
    material = factory.from_spec(params)
    if params:
        raise InvalidInputError(f"material {text!r}: unknown parameter(s) {sorted(params)} "
                                f"for {name}")
    return material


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
