"""Inflation of a clamped circular elastic membrane under a rigid load.

Public API::

    from membrane import Membrane, MooneyRivlin
    eq = Membrane().solve(pressure=5e3, force=0.981)
    eq.height, eq.contact_radius, eq.profile(201)

The names below load their module on first use (PEP 562), so that importing
one part of the package (the material laws, say) does not import the rest.
"""
from ._version import __version__
from .exports import lazy_exports

_WHERE = {
    "MembraneError": "errors", "InvalidInputError": "errors",
    "NoEquilibriumError": "errors", "SolverError": "errors", "UnreachableError": "errors",
    "InputTypeError": "errors", "MembraneWarning": "errors", "ThickSheetWarning": "errors",
    "NotLiftedWarning": "errors",
    "Frictionless": "contact", "SlidingFriction": "contact", "BondedDisc": "contact",
    "MooneyRivlin": "materials", "NeoHookean": "materials", "Gent": "materials",
    "Yeoh": "materials", "Ogden": "materials",
    "Membrane": "model", "Equilibrium": "model", "DEFAULT_RADIUS": "model",
    "DEFAULT_THICKNESS": "model", "DEFAULT_RTOL": "model", "GRAVITY": "constants",
    "PAPER_GRAVITY": "constants",
    "Table": "tables", "TableError": "tables", "load_table": "tables",
    "sweep_channels": "sweep",
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _WHERE)
__all__ = __all__ + ["__version__"]
