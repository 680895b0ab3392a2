"""What a material law supplies, and the registry of laws.

What a material law supplies, and the registry every part of the package reads laws from.



A law is a frozen dataclass deriving from :class:`Material` and registered
with :func:`register`. It supplies (checked when it registers):

- ``name``: the registry key and spec name (``"mooney-rivlin"``);
- :meth:`~Material.parameters`: the kernels' array ``[law id, dimensionless
  parameters...]`` (the id selects a branch in
  :mod:`membrane.kernels.materials`);
- ``modulus``: the small-strain modulus scale in Pa; tensions scale with
  ``2 h modulus`` and the non-dimensional problem with it;
- :meth:`~Material.dimensionless`: the dimensionless parameters (a
  non-dimensional table serves every material with the same ones);
- :meth:`~Material.metadata` and :meth:`~Material.from_metadata`: the round
  trip through a table's metadata;
- ``spec_keys`` (and :meth:`~Material.spec`, :meth:`~Material.from_spec`):
  the CLI and scene form, ``"mooney-rivlin:c1=8045,c2=5015"``;
- :meth:`~Material.reduced_energy`: a plain-numpy strain energy
  w = W / modulus and its derivatives in l1, l2 (l3 = 1 / (l1 l2)), written
  from the energy alone, for oracles, fitting and tests;
- ``may_have_limit_point``: whether the pressure-stretch path may turn, so
  load control needs the scanning solve (None: decide by scanning the free
  inflation path once, which Membrane does);
- ``limit_stretch``: the equibiaxial stretch from which the law no longer
  holds (Gent's locking), or None;
- :meth:`~Material.guess_coefficients`: the cold-start guess of the contact
  stretch (coefficients of :func:`membrane.kernels.shooting.stretch_guess`);
- :meth:`~Material.fit_space`: the parameters ``cli.py fit`` fits, their
  bounds, a starting point and how a vector becomes the law;
- :meth:`~Material.solid_form`: the law as a felupe hyperelastic material
  for the solid FE cross-check;
- :meth:`~Material.example`: instances for the tests that loop over every
  registered law.

Adding a law is its file in this folder (imported by the folder's
``__init__``) and its branch in :mod:`membrane.kernels.materials`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Callable, ClassVar

import numpy as np

from ..errors import InvalidInputError

Stretches = float | np.ndarray  # one stretch or an array of them (the energies are elementwise)

ECOFLEX_00_50_C1 = 8045.0  # Pa, the source paper's Ecoflex 00-50 fit
ECOFLEX_00_50_C2 = 5015.0  # Pa

# the default cold-start guess, fitted to Ecoflex (C2/C1 = 0.62); see shooting.GUESS
ECOFLEX_GUESS = (-2.227438, 0.7785151, 0.80248873, 0.16783698, 0.43791528, -0.99689844,
                 0.03291991, 0.16161441, -0.02986167, -0.34094863)
# laws scaled by mu/2 read it at the Ecoflex pressure of the same small-strain
# shear modulus (Mooney-Rivlin's mu/2 is C1 + C2): log P shifted by this
MU_SCALE_SHIFT = math.log1p(ECOFLEX_00_50_C2 / ECOFLEX_00_50_C1)

MODULUS_MIN = 1e-3  # Pa: the open lower bound of a fitted modulus, as a closed one
MPA = 1e-6  # felupe's solid model works in mm, N and MPa


@dataclass(frozen=True)
class FitSpace:
    """What ``cli.py fit`` fits for one law.

    The spec keys it varies, their bounds, a starting point from the best neo-Hookean c1, and
    the law a parameter vector makes. ``dimensionless`` are the keys not scaled by the modulus;
    ``bound_hints`` say what a parameter stuck at a bound means.
    """

    keys: tuple
    lower: tuple
    upper: tuple
    start: Callable[[float], list]
    build: Callable[[np.ndarray], "Material"]
    dimensionless: frozenset = frozenset()
    bound_hints: dict = field(default_factory=dict)


def check_modulus(name: str, value, allow_zero):
    """Refuse a modulus ``value`` that is not finite and > 0 (>= 0 with ``allow_zero``)."""
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(f"{name} = {value!r} Pa: must be finite and {bound}")


def modulus(name: str, value):
    """Value as a float, checked finite and > 0 (a modulus in Pa)."""
    value = float(value)
    check_modulus(name, value, allow_zero=False)
    return value


def take(params, law, keys):
    """Return the spec's values for keys (all required), removed from params."""
    missing = [k for k in keys if k not in params]
    if missing:
        raise InvalidInputError(f"{law}: missing {', '.join(missing)}")
    return [params.pop(k) for k in keys]


def i1_excess(l1: Stretches, l2: Stretches) -> Stretches:
    """I1 - 3 of the incompressible state (l1, l2, 1 / (l1 l2))."""
    return l1 ** 2 + l2 ** 2 + 1.0 / (l1 ** 2 * l2 ** 2) - 3.0


def i1_excess_derivatives(l1: Stretches, l2: Stretches) -> tuple[Stretches, Stretches]:
    """Give I1 - 3 and its derivatives in ``l1`` and ``l2``."""
    return 2 * l1 - 2 / (l1 ** 3 * l2 ** 2), 2 * l2 - 2 / (l2 ** 3 * l1 ** 2)


class Material:
    """Base of the material laws; the module docstring lists what a law supplies."""

    name: ClassVar[str] = ""
    spec_keys: ClassVar[tuple] = ()  # the spec's keys, in order (moduli in Pa)
    @property
    def dimensionless_labels(self) -> dict:
        """Give the display names of the dimensionless parameters, by key."""
        return {}

    @property
    def limit_stretch(self) -> float | None:
        """Give the equibiaxial stretch from which the law no longer holds (None: no limit)."""
        return None

    def parameters(self) -> tuple:
        """Return the kernels' parameters.

        Returns
        -------
        tuple
            A named tuple of floats, ``(law id, dimensionless parameters...)``,
            whose type selects the law's compiled code.
        """
        raise NotImplementedError

    @property
    def modulus(self) -> float:
        """The small-strain modulus scale in Pa.

        Tensions scale with ``2 h modulus``, and pressures with ``modulus h / r0``.
        """
        raise NotImplementedError

    @property
    def may_have_limit_point(self) -> bool | None:
        """Whether the pressure-stretch path of free inflation may turn.

        So that load control needs the scanning solve; None when only a scan of the free
        path can tell (Membrane does it once).
        """
        raise NotImplementedError

    def dimensionless(self) -> dict:
        """Return the law's dimensionless parameters, by key.

        Return the law's dimensionless parameters, by key (one non-dimensional table serves
        every material with the same ones).

        Returns
        -------
        dict
            ``{key: float}``; keys are named in ``dimensionless_labels``.
        """
        raise NotImplementedError

    def metadata(self) -> dict:
        """Return the law as a table's metadata.

        JSON-ready, and read back by :meth:`from_metadata`.


        Returns
        -------
        dict
            ``material`` (the class name), ``law`` (the spec name), the
            parameters in SI units and the dimensionless ones.
        """
        raise NotImplementedError

    @classmethod
    def from_metadata(cls, meta: dict) -> Material:
        """Return the law from its :meth:`metadata`.

        Parameters
        ----------
        meta : dict
            A table's material metadata.

        Returns
        -------
        Material
        """
        raise NotImplementedError

    def spec(self) -> str:
        """Return the law as the CLI and scenes write it.

        Returns
        -------
        str
            ``law:key=value,...`` with every key, exact (17 significant
            digits): :func:`membrane.materials.spec.parse_material` gives the
            same law back.
        """
        return f"{self.name}:" + ",".join(f"{k}={getattr(self, k):.17g}" for k in self.spec_keys)

    @classmethod
    def from_spec(cls, params: dict) -> Material:
        """Return the law from a spec's parameters.

        Parameters
        ----------
        params : dict
            ``{key: float}`` of the spec; every one of ``spec_keys`` is
            required, and the ones used are removed (what is left over is the
            caller's to refuse).

        Returns
        -------
        Material
        """
        return cls(*take(params, cls.name, cls.spec_keys))

    def reduced_energy(self, l1: Stretches,
                       l2: Stretches) -> tuple[Stretches, Stretches, Stretches]:
        """Return the strain energy in units of the modulus, in plain numpy.

        From the energy alone (for oracles, fitting and tests, not the kernels).

        Parameters
        ----------
        l1, l2 : float or ndarray
            Principal in-plane stretches; the third is ``1 / (l1 l2)``.

        Returns
        -------
        w, dw_dl1, dw_dl2 : float or ndarray
            ``W / modulus`` and its derivatives in l1 and l2.
        """
        raise NotImplementedError

    def strain_energy(self, l1: Stretches, l2: Stretches) -> Stretches:
        """Return the strain energy W in Pa (J/m^3 of reference volume).

        Parameters
        ----------
        l1, l2 : float or ndarray
            Principal in-plane stretches; the third is ``1 / (l1 l2)``.
        """
        return self.modulus * self.reduced_energy(l1, l2)[0]

    def guess_coefficients(self) -> np.ndarray:
        """Return the cold-start guess (membrane.kernels.shooting.stretch_guess's form).

        A law scaled by its small-strain modulus mu/2 reads the Ecoflex fit at the pressure
        of the Ecoflex sheet with the same mu.
        """
        return np.array(ECOFLEX_GUESS + (MU_SCALE_SHIFT,))

    @classmethod
    def fit_space(cls, terms: int, i1_max: float) -> FitSpace:
        """Return what ``membrane-actuator fit`` varies for this law.

        Parameters
        ----------
        terms : int
            Ogden's number of terms (other laws ignore it).
        i1_max : float
            The largest I1 - 3 in the homogeneous test data (Gent's Jm must
            lie beyond it).

        Returns
        -------
        FitSpace
        """
        raise NotImplementedError

    def solid_form(self, fem: ModuleType, tm: ModuleType) -> tuple[Any, float]:
        """Return the law as a felupe material, for the solid FE cross-check.

        Parameters
        ----------
        fem : module
            felupe, passed in so that only
            ``membrane.applications.solid_fe`` imports it (GPL, the ``fe``
            extra).
        tm : module
            tensortrax.math, likewise.

        Returns
        -------
        law, shear_modulus_mpa
            A felupe ``Hyperelastic`` isochoric material in MPa (felupe's
            model is in mm, N and MPa) and its small-strain shear modulus in
            MPa.
        """
        raise NotImplementedError

    def describe(self) -> str:
        """One line for people, with the parameters and their units."""
        return self.spec()

    @classmethod
    def example(cls) -> list:
        """Instances of the law for the tests that loop over every registered law.

        The defaults first, then harder cases.
        """
        raise NotImplementedError


MATERIALS: dict = {}  # every registered law, by name
ALIASES: dict = {}  # spec names that build a registered law (neo-hookean), by name
REQUIRED = ("parameters", "modulus", "may_have_limit_point", "dimensionless", "metadata",
            "from_metadata", "reduced_energy", "fit_space", "solid_form", "example")


def _defined_in(cls, name):
    return next(klass for klass in cls.__mro__ if name in klass.__dict__)


def register(cls):
    """Class decorator.

    Add a law to MATERIALS, checking that it supplies every part of the interface (a forgotten
    method fails at import, not in the middle of a fit or a cross-check).
    """
    missing = [n for n in REQUIRED if _defined_in(cls, n) is Material]
    if missing or not cls.name or not cls.spec_keys:
        raise TypeError(f"material law {cls.__name__}: does not supply "
                        f"{', '.join(missing) or 'name and spec_keys'}")
    MATERIALS[cls.name] = cls
    return cls


def register_alias(alias):
    """Add a spec name that builds a registered law.

    Add a spec name that builds a registered law (an object with name, spec_keys, from_spec and
    fit_space).
    """
    ALIASES[alias.name] = alias
    return alias


def law_names() -> tuple:
    """Every name --material, [material] law and fit --law accept, sorted."""
    return tuple(sorted(set(MATERIALS) | set(ALIASES)))


def law_factory(name: str, what: str = "material"):
    """Return the class (or alias) that builds law `name` from its spec's keys."""
    factory = MATERIALS.get(name) or ALIASES.get(name)
    if factory is None:
        raise InvalidInputError(f"{what}: unknown law {name!r}; known: {', '.join(law_names())}")
    return factory
