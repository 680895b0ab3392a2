"""Inflation of a clamped circular elastic membrane under a rigid load.

Public API::

    from membrane import Membrane, MooneyRivlin
    eq = Membrane().solve(pressure=5e3, force=0.981)
    eq.height, eq.contact_radius, eq.profile(201)
"""
from .errors import (InvalidInputError, MembraneError, NoEquilibriumError, SolverError,
                     UnreachableError)
from .contact import BondedDisc, Frictionless, SlidingFriction
from .materials import Gent, MooneyRivlin, NeoHookean, Ogden, Yeoh
from .model import DEFAULT_RADIUS, DEFAULT_RTOL, DEFAULT_THICKNESS, GRAVITY, Equilibrium, Membrane
from .tables import Table, TableError, load_table

__version__ = "0.1.0"

__all__ = [
    "Membrane", "Equilibrium", "MooneyRivlin", "NeoHookean", "Gent", "Yeoh", "Ogden",
    "Frictionless", "SlidingFriction", "BondedDisc",
    "MembraneError", "InvalidInputError", "NoEquilibriumError", "UnreachableError",
    "SolverError", "Table", "TableError", "load_table", "DEFAULT_RADIUS", "DEFAULT_THICKNESS", "DEFAULT_RTOL", "GRAVITY",
    "__version__",
]
