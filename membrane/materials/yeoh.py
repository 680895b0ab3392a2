"""Yeoh: a cubic in I1 - 3, the usual choice for filled and soft silicones."""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..kernels.materials import YEOH, YeohParameters
from .law import (Stretches, MODULUS_MIN, MPA, FitSpace, Material, i1_excess, i1_excess_derivatives,

                  modulus, register)


@register
@dataclass(frozen=True)
class Yeoh(Material):
    """Yeoh, W = c1 X + c2 X^2 + c3 X^3, X = I1 - 3.

    Parameters
    ----------
    c1, c2, c3 : float
        Pa; c1 > 0, c3 >= 0 (so W grows without bound), c2 of either sign.

    Examples
    --------
    >>> Yeoh(13871.8, -1132.6, 125.8).parameters()[0] == YEOH
    True
    """

    c1: float
    c2: float = 0.0
    c3: float = 0.0
    name = "yeoh"
    spec_keys = ("c1", "c2", "c3")
    dimensionless_labels = {"c2_over_c1": "c2/c1", "c3_over_c1": "c3/c1"}
    may_have_limit_point = None  # a soft Yeoh (c2 < 0) can turn

    def __post_init__(self):
        """Check c1, c2 and c3."""
        object.__setattr__(self, "c1", modulus("c1", self.c1))
        c2, c3 = float(self.c2), float(self.c3)
        if not math.isfinite(c2):
            raise InvalidInputError(f"c2 = {self.c2!r} Pa: must be finite")
        if not (math.isfinite(c3) and c3 >= 0):
            raise InvalidInputError(f"c3 = {self.c3!r} Pa: must be finite and >= 0")
        object.__setattr__(self, "c2", c2)
        object.__setattr__(self, "c3", c3)

    @property
    def modulus(self) -> float:
        """Give the modulus scale, c1, in Pa."""
        return self.c1

    def parameters(self) -> YeohParameters:
        """Give the kernels' parameters: the law id, c2/c1 and c3/c1."""
        return YeohParameters(float(YEOH), self.c2 / self.c1, self.c3 / self.c1)

    def dimensionless(self) -> dict:
        """Give c2/c1 and c3/c1, the law's dimensionless parameters."""
        return {"c2_over_c1": self.c2 / self.c1, "c3_over_c1": self.c3 / self.c1}

    def metadata(self) -> dict:
        """Give the law as a table's metadata."""
        return {"material": "Yeoh", "law": self.name, "c1_pa": self.c1, "c2_pa": self.c2,
                "c3_pa": self.c3}

    @classmethod
    def from_metadata(cls, meta: dict) -> Yeoh:
        """Give the law of a table's metadata ``meta``."""
        return cls(meta["c1_pa"], meta["c2_pa"], meta["c3_pa"])

    def reduced_energy(self, l1: Stretches,
                       l2: Stretches) -> tuple[Stretches, Stretches, Stretches]:
        """Give the energy over c1 at stretches ``l1``, ``l2``."""
        b2, b3 = self.c2 / self.c1, self.c3 / self.c1
        x = i1_excess(l1, l2)
        d1, d2 = i1_excess_derivatives(l1, l2)
        slope = 1.0 + 2.0 * b2 * x + 3.0 * b3 * x * x
        return x + b2 * x * x + b3 * x ** 3, slope * d1, slope * d2

    @classmethod
    def fit_space(cls, terms: int, i1_max: float) -> FitSpace:
        """Give the fit's parameter space (``terms`` unused; ``i1_max`` for the bounds)."""
        return FitSpace(keys=("c1", "c2", "c3"), lower=(MODULUS_MIN, -np.inf, 0.0),
                        upper=(np.inf, np.inf, np.inf), start=lambda c1: [c1, 0.0, 0.01 * c1],
                        build=lambda v: cls(v[0], v[1], v[2]))

    def solid_form(self, fem: ModuleType, tm: ModuleType) -> tuple[Any, float]:
        """Give felupe's form of the law for ``fem`` with ``tm`` (tensortrax)."""
        law = fem.Hyperelastic(fem.yeoh, C10=self.c1 * MPA, C20=self.c2 * MPA,
                               C30=self.c3 * MPA)
        return law, 2.0 * self.c1 * MPA

    def describe(self) -> str:
        """Give one line for people."""
        return f"Yeoh (c1 = {self.c1:g} Pa, c2 = {self.c2:g} Pa, c3 = {self.c3:g} Pa)"

    @classmethod
    def example(cls) -> list:
        """Give examples for the tests."""
        return [cls(4e3, -100.0, 10.0), cls(8045.0)]
