"""Ogden: one to three terms in powers of the principal stretches."""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..kernels.materials import OGDEN, OgdenParameters
from .law import Stretches, MODULUS_MIN, MPA, FitSpace, Material, register, take


ALPHA_RANGE = (0.05, 30.0)  # |alpha_i| a fitted Ogden term may take
TERMS = (1, 2, 3)


@register
@dataclass(frozen=True)
class Ogden(Material):
    """Ogden, W = sum mu_i / alpha_i (l1^alpha_i + l2^alpha_i + l3^alpha_i - 3).

    Parameters
    ----------
    mu, alpha : tuple of float
        One to three terms, mu_i in Pa, mu_i alpha_i > 0 for each term.

    Examples
    --------
    >>> Ogden(mu=(16090.0, -10030.0), alpha=(2.0, -2.0)).modulus  # C1 + C2 of its Mooney-Rivlin
    13060.0
    """

    mu: tuple
    alpha: tuple
    name = "ogden"
    spec_keys = ("mu1", "alpha1", "mu2", "alpha2", "mu3", "alpha3")
    may_have_limit_point = None

    def __post_init__(self):
        """Check the terms."""
        mu = tuple(float(m) for m in np.atleast_1d(self.mu))
        alpha = tuple(float(a) for a in np.atleast_1d(self.alpha))
        if len(mu) not in TERMS or len(mu) != len(alpha):
            raise InvalidInputError(f"Ogden: mu = {self.mu!r}, alpha = {self.alpha!r}: one to "
                                    "three terms, as many mu as alpha")
        for i, (m, a) in enumerate(zip(mu, alpha), 1):
            if not (math.isfinite(m) and math.isfinite(a) and m * a > 0):
                raise InvalidInputError(f"Ogden term {i}: mu{i} = {m!r} Pa, alpha{i} = {a!r}: "
                                        "both finite with mu alpha > 0")
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "alpha", alpha)

    @property
    def dimensionless_labels(self) -> dict:
        """Give the dimensionless parameters' labels."""
        return {f"k{i}": f"mu{i}/M" for i in range(1, len(self.mu) + 1)}

    @property
    def modulus(self) -> float:
        """Give the modulus scale, sum mu_i alpha_i / 4, in Pa."""
        return sum(m * a for m, a in zip(self.mu, self.alpha)) / 4.0

    def parameters(self) -> OgdenParameters:
        """Give the kernels' parameters: the law id, the number of terms, each k and alpha."""
        out = np.zeros(8)
        out[0], out[1] = float(OGDEN), len(self.mu)
        for i, (m, a) in enumerate(zip(self.mu, self.alpha)):
            out[2 + 2 * i], out[3 + 2 * i] = m / (2.0 * self.modulus), a
        return OgdenParameters(*(float(v) for v in out))

    def dimensionless(self) -> dict:
        """Give the law's dimensionless parameters."""
        d = {}
        for i, (m, a) in enumerate(zip(self.mu, self.alpha), 1):
            d[f"k{i}"], d[f"alpha{i}"] = m / self.modulus, a
        return d

    def metadata(self) -> dict:
        """Give the law as a table's metadata."""
        return {"material": "Ogden", "law": self.name, "mu_pa": list(self.mu),
                "alpha": list(self.alpha)}

    @classmethod
    def from_metadata(cls, meta: dict) -> Ogden:
        """Give the law of a table's metadata ``meta``."""
        return cls(tuple(meta["mu_pa"]), tuple(meta["alpha"]))

    def spec(self) -> str:
        """Give the law's spec."""
        return f"{self.name}:" + ",".join(f"mu{i}={m:.17g},alpha{i}={a:.17g}" for i, (m, a)
                                          in enumerate(zip(self.mu, self.alpha), 1))

    @classmethod
    def from_spec(cls, params: dict) -> Ogden:
        """Give the law of spec ``params`` (mu1, alpha1, ...)."""
        mu: list[float] = []
        alpha: list[float] = []
        for i in TERMS:
            if f"mu{i}" in params or f"alpha{i}" in params:
                if len(mu) != i - 1:  # a term after a gap would be renumbered
                    raise InvalidInputError(f"material ogden: term {i} without term {len(mu) + 1}"
                                            f" (mu{len(mu) + 1}, alpha{len(mu) + 1})")
                m, a = take(params, cls.name, (f"mu{i}", f"alpha{i}"))
                mu.append(m)
                alpha.append(a)
        if not mu:
            raise InvalidInputError("material ogden: missing mu1, alpha1")
        return cls(tuple(mu), tuple(alpha))

    def reduced_energy(self, l1: Stretches,
                       l2: Stretches) -> tuple[Stretches, Stretches, Stretches]:
        """Give the energy over the modulus at stretches ``l1``, ``l2``."""
        l3 = 1.0 / (l1 * l2)
        w = d1 = d2 = 0.0
        for m, a in zip(self.mu, self.alpha):
            w = w + m / a * (l1 ** a + l2 ** a + l3 ** a - 3.0)
            d1 = d1 + m * (l1 ** (a - 1) - l3 ** a / l1)
            d2 = d2 + m * (l2 ** (a - 1) - l3 ** a / l2)
        return w / self.modulus, d1 / self.modulus, d2 / self.modulus

    @classmethod
    def fit_space(cls, terms: int, i1_max: float) -> FitSpace:
        """Give the fit's parameter space for ``terms`` terms (``i1_max`` unused)."""
        if not (isinstance(terms, int) and terms in TERMS):
            raise InvalidInputError(f"Ogden terms = {terms!r}: one to three")
        keys, lower, upper, hints = [], [], [], {}
        for i in range(1, terms + 1):
            # sign pattern: terms 1 and 3 stiffen (mu, alpha > 0), term 2 has
            # mu, alpha < 0 (the Mooney-like I2 behaviour); mu_i alpha_i > 0 always
            keys += [f"mu{i}", f"alpha{i}"]
            if i != 2:
                lower += [MODULUS_MIN, ALPHA_RANGE[0]]
                upper += [np.inf, ALPHA_RANGE[1]]
            else:
                lower += [-np.inf, -ALPHA_RANGE[1]]
                upper += [-MODULUS_MIN, -ALPHA_RANGE[0]]
            if i > 1:
                hints[f"mu{i}"] = hints[f"alpha{i}"] = (
                    f"the data need fewer Ogden terms: try --terms {terms - 1}")

        def start(c1):
            # the modulus sum mu_i alpha_i / 4 = c1, split over the terms
            alphas = [2.0, -2.0, 4.0][:terms]
            share = [0.8, 0.15, 0.05][:terms]
            total = sum(share)
            out = []
            for a, s in zip(alphas, share):
                out += [4.0 * c1 * s / total / a, a]
            return out

        return FitSpace(keys=tuple(keys), lower=tuple(lower), upper=tuple(upper), start=start,
                        build=lambda v: cls(tuple(v[0::2]), tuple(v[1::2])),
                        dimensionless=frozenset(k for k in keys if k.startswith("alpha")),
                        bound_hints=hints)

    def solid_form(self, fem: ModuleType, tm: ModuleType) -> tuple[Any, float]:
        # ours: mu_i / alpha_i (sum l^alpha_i - 3); felupe's: 2 m_i / alpha_i^2 (...)
        """Give felupe's form of the law for ``fem`` with ``tm`` (tensortrax)."""
        m = [mi * ai / 2.0 * MPA for mi, ai in zip(self.mu, self.alpha)]
        return fem.Hyperelastic(fem.ogden, mu=m, alpha=list(self.alpha)), sum(m)

    def describe(self) -> str:
        """Give one line for people."""
        terms = ", ".join(f"mu{i} = {m:g} Pa, alpha{i} = {a:g}" for i, (m, a)
                          in enumerate(zip(self.mu, self.alpha), 1))
        return f"Ogden ({terms})"

    @classmethod
    def example(cls) -> list:
        """Give examples for the tests."""
        return [cls((2 * 8045.0, -2 * 5015.0), (2.0, -2.0)), cls((12e3,), (3.0,)),
                cls((10e3, 50.0, -100.0), (1.5, 5.0, -2.0))]
