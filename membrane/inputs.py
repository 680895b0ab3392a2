"""A membrane's inputs: the defaults, their validation and the kernels' form.

What :class:`membrane.Membrane` checks before any kernel runs (a value that
is not a finite number >= 0, a law that is not a law, a tolerance outside
its range) and how its laws' parameters reach the compiled kernels.
"""
from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import numpy as np

from .constants import GRAVITY, PAPER_GRAVITY  # noqa: F401 (re-exported)
from .errors import InputTypeError, InvalidInputError
from .limits import MODULUS_RANGE, RADIUS_RANGE, THICKNESS_RANGE, in_range, plausible
from .kernels.contact import FrictionlessParameters
from .kernels.materials import MooneyRivlinParameters

DEFAULT_RADIUS = 0.015  # m, the paper's membrane
DEFAULT_THICKNESS = 0.002  # m
DEFAULT_RTOL = 1e-9  # RK45 relative tolerance: h0 to ~1e-9 relative (tests/test_accuracy.py)
RTOL_RANGE = (1e-14, 1e-3)


def kernel_parameters(mat, contact):
    """Return the kernels' form of a material's and a contact law's parameters.

    The default pairing, Mooney-Rivlin on a frictionless plate (the paper's, and every
    default), keeps its named tuples, whose types select kernels compiled for it alone; any
    other passes plain arrays, which share one compile of the searches choosing the law at
    run time: a compile of its own for every pairing would multiply what a user trying laws,
    and the test suite, wait for (docs/accuracy-and-speed.md, "Time to first result"). Only
    the integrator, where a shot spends its time, is each law's own, chosen once an
    integration (kernels/integrator.py).
    """
    if isinstance(mat, MooneyRivlinParameters) and isinstance(contact, FrictionlessParameters):
        return mat, contact
    return np.asarray(mat, dtype=float), np.asarray(contact, dtype=float)


def as_number(name: str, value, unit: str) -> float:
    """Give ``value`` as a float; anything but a real number is an InputTypeError.

    A string ("5e3"), None, a bool or a sequence is refused, naming the value
    and its type, as numpy and scipy refuse them: nothing is parsed.
    """
    real = isinstance(value, numbers.Real) or (
        isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu")
    if not real or isinstance(value, (bool, np.bool_)):
        raise InputTypeError(f"{name} = {value!r}: must be a number in {unit}, not "
                             f"{type(value).__name__}")
    return float(value)


def finite_nonneg(name: str, value, unit: str) -> float:
    """Give ``value`` as a float, refusing what is not a finite number >= 0 (naming it)."""
    v = as_number(name, value, unit)
    if not math.isfinite(v) or v < 0.0:
        raise InvalidInputError(f"{name} = {v!r} {unit}: must be finite and >= 0")
    return v


class KernelInputs(NamedTuple):
    """What :attr:`Membrane.kernels` returns: the compiled kernels' inputs."""

    mat: np.ndarray
    contact: np.ndarray
    guess: np.ndarray
    key: tuple


def checked_inputs(radius: float, thickness: float, material, contact, rtol: float):
    """Give (radius, thickness, material, contact, rtol) checked, the defaults filled in.

    Raises InvalidInputError naming the first value that is not a finite
    number in its range, or a law that is not one.
    """
    from .contact import ContactLaw, Frictionless
    from .materials import Material, MooneyRivlin
    radius = finite_nonneg("radius", radius, "m")
    thickness = finite_nonneg("thickness", thickness, "m")
    if radius == 0.0 or thickness == 0.0:
        raise InvalidInputError(
            f"radius = {radius!r} m, thickness = {thickness!r} m: both must be > 0")
    plausible("radius", radius, RADIUS_RANGE, "m")
    plausible("thickness", thickness, THICKNESS_RANGE, "m")
    law = MooneyRivlin() if material is None else material
    if not isinstance(law, Material):
        raise InvalidInputError(f"material = {material!r}: must be a membrane.materials "
                                "law (e.g. MooneyRivlin(c1, c2))")
    in_range(f"{law.describe()}: modulus", law.modulus, MODULUS_RANGE, "Pa")
    plate = Frictionless() if contact is None else contact
    if not isinstance(plate, ContactLaw):
        raise InvalidInputError(f"contact = {contact!r}: must be a membrane.contact law "
                                "(e.g. Frictionless())")
    rtol = float(rtol)
    if not (RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]):
        raise InvalidInputError(
            f"rtol = {rtol!r}: must lie in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g}]")
    plate.check(radius)
    return radius, thickness, law, plate, rtol
