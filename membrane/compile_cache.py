"""Whether compiled kernels are in numba's cache for this processor yet.

A command about to compile for half a minute says so first.
"""
import numpy as np

from .kernels.cache import in_cache  # noqa: F401 (where it lives: the kernels' floor)


def solver_cached(material, contact=None, radius: float = 0.015) -> bool:
    """Return True if the shooting of this material and contact law is compiled already.

    Return True if the shooting of this material on this contact law (default: a frictionless
    plate), the core of every solve, is compiled for this processor already. Asked before a
    Membrane is made: making one may compile (a law whose free path is scanned for a limit
    point).
    """
    from .contact import Frictionless
    from .kernels import shooting
    from .model import kernel_parameters
    buffer = np.empty(1)
    contact = Frictionless() if contact is None else contact
    mat, law = kernel_parameters(material.parameters(), contact.parameters(radius))
    return in_cache(shooting.shoot, 0.0, 0.0, 0.0, 0.0, mat, law, 0.0, buffer, buffer,
                    shooting.PROBLEM_MEMBRANE)
