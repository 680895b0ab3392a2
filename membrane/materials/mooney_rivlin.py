"""Mooney-Rivlin, and neo-Hookean as its C2 = 0 case (the source paper's law)."""
from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ..kernels.materials import MOONEY_RIVLIN, MooneyRivlinParameters
from .law import (Stretches, ECOFLEX_00_50_C1, ECOFLEX_00_50_C2, ECOFLEX_GUESS, MODULUS_MIN, MPA, FitSpace,

                  Material, check_modulus, register, register_alias, take)

# Below this C2/C1 the pressure-stretch path of free inflation may turn (a
# limit point): the thin sphere has one for C2/C1 < 0.214 (Needleman 1977); the
# clamped disc is checked in tests/test_hard_cases.py. Such materials take the
# scanning solve, which finds the stable branch.
LIMIT_POINT_RATIO = 0.3


@register
@dataclass(frozen=True)
class MooneyRivlin(Material):
    """Incompressible Mooney-Rivlin solid, W = C1 (I1 - 3) + C2 (I2 - 3).

    Parameters
    ----------
    c1, c2 : float
        Material constants in Pa (defaults: the paper's Ecoflex 00-50).
        c2 = 0 is the neo-Hookean solid.

    Examples
    --------
    >>> MooneyRivlin(8045, 5015).spec()
    'mooney-rivlin:c1=8045,c2=5015'
    """

    c1: float = ECOFLEX_00_50_C1
    c2: float = ECOFLEX_00_50_C2
    name = "mooney-rivlin"
    spec_keys = ("c1", "c2")
    spec_defaults = {"c1": ECOFLEX_00_50_C1, "c2": ECOFLEX_00_50_C2}  # the bare name
    dimensionless_labels = {"c2_over_c1": "C2/C1"}

    def __post_init__(self) -> None:
        """Check C1 and C2."""
        object.__setattr__(self, "c1", float(self.c1))
        object.__setattr__(self, "c2", float(self.c2))
        check_modulus("C1", self.c1, allow_zero=False)
        check_modulus("C2", self.c2, allow_zero=True)

    def guess_coefficients(self) -> np.ndarray:
        """Return the Ecoflex fit in its own variable (P in units of C1)."""
        return np.array(ECOFLEX_GUESS + (0.0,))

    @property
    def modulus(self) -> float:
        """Reference modulus in Pa: tensions scale with 2 h modulus."""
        return self.c1

    @property
    def ratio(self) -> float:
        """C2 / C1, the only parameter of the non-dimensional problem."""
        return self.c2 / self.c1

    @property
    def may_have_limit_point(self) -> bool:
        """Say whether the free path may turn: False (it rises for C1, C2 >= 0)."""
        return self.ratio < LIMIT_POINT_RATIO

    def parameters(self) -> MooneyRivlinParameters:
        """Return the kernels' parameters: (law id, C2/C1)."""
        return MooneyRivlinParameters(float(MOONEY_RIVLIN), self.ratio)

    def dimensionless(self) -> dict:
        """Give C2/C1, the law's dimensionless parameter."""
        return {"c2_over_c1": self.ratio}

    def metadata(self) -> dict:
        """Give the law as a table's metadata."""
        return {"material": "MooneyRivlin", "law": self.name, "c1_pa": self.c1,
                "c2_pa": self.c2, "c2_over_c1": self.ratio}

    @classmethod
    def from_metadata(cls, meta: dict) -> MooneyRivlin:
        """Give the law of a table's metadata ``meta``."""
        return cls(meta["c1_pa"], meta["c2_pa"])

    def reduced_energy(self, l1: Stretches,
                       l2: Stretches) -> tuple[Stretches, Stretches, Stretches]:
        """W = W / C1 = (I1 - 3) + (C2/C1)(I2 - 3) and dw/dl1, dw/dl2 at the stretches l1.

        L2 (l3 = 1/(l1 l2)).
        """
        a = self.ratio
        i1 = l1 ** 2 + l2 ** 2 + 1.0 / (l1 ** 2 * l2 ** 2)
        i2 = 1.0 / l1 ** 2 + 1.0 / l2 ** 2 + l1 ** 2 * l2 ** 2
        w = (i1 - 3.0) + a * (i2 - 3.0)
        dw1 = (2 * l1 - 2 / (l1 ** 3 * l2 ** 2)) + a * (-2 / l1 ** 3 + 2 * l1 * l2 ** 2)
        dw2 = (2 * l2 - 2 / (l2 ** 3 * l1 ** 2)) + a * (-2 / l2 ** 3 + 2 * l2 * l1 ** 2)
        return w, dw1, dw2

    @classmethod
    def fit_space(cls, terms: int, i1_max: float) -> FitSpace:
        """Give the fit's parameter space (``terms`` unused; ``i1_max`` unused)."""
        return FitSpace(
            keys=("c1", "c2"), lower=(MODULUS_MIN, 0.0), upper=(np.inf, np.inf),
            start=lambda c1: [0.8 * c1, 0.2 * c1], build=lambda v: cls(v[0], v[1]),
            bound_hints={"c2": "the data want a negative c2, which Mooney-Rivlin with c2 >= 0 "
                               "cannot give; try yeoh or ogden"})

    def solid_form(self, fem: ModuleType, tm: ModuleType) -> tuple[Any, float]:
        """Give felupe's form of the law for ``fem`` with ``tm`` (tensortrax)."""
        law = fem.Hyperelastic(fem.mooney_rivlin, C10=self.c1 * MPA, C01=self.c2 * MPA)
        return law, 2.0 * (self.c1 + self.c2) * MPA

    def spec(self) -> str:
        """Give the law's spec, by the name the user knows it by.

        ``mooney-rivlin:c1=...,c2=...``, or ``neo-hookean:c1=...`` when C2 = 0 (the same
        law, by the name the user knows it by).
        """
        if self.c2 == 0.0:
            return f"neo-hookean:c1={self.c1:.17g}"
        return super().spec()

    def describe(self) -> str:
        """Give one line for people."""
        if self.c2 == 0.0:
            return f"neo-Hookean (C1 = {self.c1:g} Pa)"
        return f"Mooney-Rivlin (C1 = {self.c1:g} Pa, C2 = {self.c2:g} Pa)"

    @classmethod
    def example(cls) -> list:
        """Give examples for the tests."""
        return [cls(), cls(8045.0, 0.0), cls(1.0e5, 2.0e5)]


def NeoHookean(c1: float = ECOFLEX_00_50_C1) -> MooneyRivlin:
    """Neo-Hookean solid W = C1 (I1 - 3): Mooney-Rivlin with C2 = 0.

    Parameters
    ----------
    c1 : float
        C1 in Pa (default: the paper's Ecoflex 00-50).

    Returns
    -------
    MooneyRivlin

    Examples
    --------
    >>> NeoHookean(8045).describe()
    'neo-Hookean (C1 = 8045 Pa)'
    """
    return MooneyRivlin(c1, 0.0)


@register_alias
class NeoHookeanSpec:
    """``neo-hookean:c1=...``: the spec and fit name of Mooney-Rivlin with C2 = 0."""

    name = "neo-hookean"
    spec_keys = ("c1",)
    spec_defaults = {"c1": ECOFLEX_00_50_C1}

    @staticmethod
    def from_spec(params):
        """Give the neo-Hookean law of spec ``params`` (c1)."""
        return NeoHookean(*take(params, "neo-hookean", ("c1",)))

    @staticmethod
    def fit_space(terms: int, i1_max):
        """Give the neo-Hookean fit's parameter space (``terms``, ``i1_max`` unused)."""
        return FitSpace(keys=("c1",), lower=(MODULUS_MIN,), upper=(np.inf,),
                        start=lambda c1: [c1], build=lambda v: NeoHookean(v[0]))
