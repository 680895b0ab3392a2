"""Gent: neo-Hookean at small strain, locking as I1 - 3 approaches jm."""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..kernels.materials import GENT, GENT_LOCK_MARGIN, GentParameters
from .law import (Stretches, MODULUS_MIN, MPA, FitSpace, Material, i1_excess, i1_excess_derivatives,

                  modulus, register)

JM_MAX = 1e6  # the fit's upper bound of jm: far past any elastomer's locking
JM_FIT_ROOM = 1e-3  # a fitted jm lies this far (relative) above the data's largest I1 - 3


@register
@dataclass(frozen=True)
class Gent(Material):
    """Gent, W = -(mu jm / 2) ln(1 - (I1 - 3)/jm).

    Neo-Hookean (C1 = mu/2) at small strain, locking as I1 - 3 -> jm.

    Parameters
    ----------
    mu : float
        Small-strain shear modulus in Pa.
    jm : float
        The locking value of I1 - 3, dimensionless, > 0.

    Examples
    --------
    >>> Gent(mu=16e3, jm=40).describe()
    'Gent (mu = 16000 Pa, Jm = 40)'
    """

    mu: float
    jm: float
    name = "gent"
    spec_keys = ("mu", "jm")
    dimensionless_labels = {"jm": "Jm"}
    may_have_limit_point = None  # a large jm turns (a thin sphere for jm above ~18)

    def __post_init__(self):
        """Check mu and jm."""
        object.__setattr__(self, "mu", modulus("mu", self.mu))
        jm = float(self.jm)
        if not (math.isfinite(jm) and 0 < jm <= JM_MAX):
            raise InvalidInputError(f"jm = {self.jm!r}: must be > 0 and at most {JM_MAX:g} "
                                    "(far past any elastomer's locking)")
        object.__setattr__(self, "jm", jm)

    @property
    def modulus(self) -> float:
        """Give the modulus scale, mu / 2, in Pa."""
        return self.mu / 2.0

    def parameters(self) -> GentParameters:
        """Give the kernels' parameters: the law id and jm."""
        return GentParameters(float(GENT), self.jm)

    @property
    def limit_stretch(self) -> float:
        """The equibiaxial stretch at which I1 - 3 = jm (1 - GENT_LOCK_MARGIN).

        The kernels continue the law's pole there (see
        membrane.kernels.materials.gent_tensions), so a state stretched that far is no Gent
        state and is refused. The stretch peaks at the pole or in the contact disc, where
        it is equibiaxial (checked along profiles in tests/test_materials.py).
        """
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

    def dimensionless(self) -> dict:
        """Give jm, the law's dimensionless parameter."""
        return {"jm": self.jm}

    def metadata(self) -> dict:
        """Give the law as a table's metadata."""
        return {"material": "Gent", "law": self.name, "mu_pa": self.mu, "jm": self.jm}

    @classmethod
    def from_metadata(cls, meta: dict) -> Gent:
        """Give the law of a table's metadata ``meta``."""
        return cls(meta["mu_pa"], meta["jm"])

    def reduced_energy(self, l1: Stretches,
                       l2: Stretches) -> tuple[Stretches, Stretches, Stretches]:
        """W = W / (mu/2) = -jm ln(1 - X/jm), X = I1 - 3, and its derivatives.

        Within GENT_LOCK_MARGIN of the locking, w continues as the kernels'
        tension does (dw/dX along its tangent, so w quadratic in X): finite
        and convex, so a minimiser's trial step past the locking is merely
        expensive. States there are refused (limit_stretch); the continuation
        only keeps searches well defined. At the stretches l1, l2 (l3 =
        1/(l1 l2)); returns w, dw/dl1, dw/dl2.
        """
        x = i1_excess(l1, l2)
        d1, d2 = i1_excess_derivatives(l1, l2)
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

    @classmethod
    def fit_space(cls, terms: int, i1_max: float) -> FitSpace:
        # jm above the data's largest I1 - 3: the data lie below the locking
        """Give the fit's parameter space (``terms`` unused; ``i1_max`` bounds jm from below)."""
        jm_min = max(i1_max * (1.0 + JM_FIT_ROOM) / (1.0 - JM_FIT_ROOM), 1e-3)
        return FitSpace(keys=("mu", "jm"), lower=(MODULUS_MIN, jm_min), upper=(np.inf, JM_MAX),
                        start=lambda c1: [2.0 * c1, max(50.0, 2.0 * jm_min)],
                        build=lambda v: cls(v[0], v[1]), dimensionless=frozenset({"jm"}))

    def solid_form(self, fem: ModuleType, tm: ModuleType) -> tuple[Any, float]:
        """Give felupe's form of the law for ``fem`` with ``tm`` (tensortrax)."""
        def energy(C, mu, jm):
            i1 = tm.linalg.det(C) ** (-1.0 / 3.0) * tm.trace(C)  # (0.29 moved det to linalg)
            return -mu * jm / 2.0 * tm.log(1.0 - (i1 - 3.0) / jm)
        return fem.Hyperelastic(energy, mu=self.mu * MPA, jm=self.jm), self.mu * MPA

    def describe(self) -> str:
        """Give one line for people."""
        return f"Gent (mu = {self.mu:g} Pa, Jm = {self.jm:g})"

    @classmethod
    def example(cls) -> list:
        """Give examples for the tests."""
        return [cls(16e3, 40.0), cls(16e3, 5.0), cls(16e3, 200.0)]
