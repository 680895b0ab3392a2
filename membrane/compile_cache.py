"""Whether compiled kernels are in numba's cache for this processor yet.

A command about to compile for half a minute says so first.
"""
import numpy as np


def in_cache(kernel, *args) -> bool:
    """Return True if ``kernel`` has these arguments' signature in its on-disk cache.

    Return True if kernel (a numba dispatcher) has these arguments' signature in its on-disk
    cache for this processor; also True when that cannot be told (plain Python under
    NUMBA_DISABLE_JIT, or numba's cache layout changed): the question only decides whether to
    print a line.
    """
    try:
        import numba
        signature = tuple(numba.typeof(a) for a in args)
        index = kernel._cache._cache_file._load_index()
        magic = kernel.targetctx.codegen().magic_tuple()
        return any(key[0] == signature and key[1] == magic for key in index)
    except Exception:  # noqa: BLE001 (any failure means: cannot tell)
        return True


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
