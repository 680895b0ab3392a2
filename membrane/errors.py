"""Exceptions raised by the membrane model. Every one names the inputs."""


class MembraneError(Exception):
    """Base class: anything the model refuses or cannot do."""


class InvalidInputError(MembraneError, ValueError):
    """An argument is negative, NaN, infinite or out of its range."""


class InputTypeError(MembraneError, TypeError):
    """An argument that should be a number is not one (a string, None, a list)."""


class MembraneWarning(UserWarning):
    """Base class of the model's warnings: filter them with ``warnings.filterwarnings``."""


class ThickSheetWarning(MembraneWarning):
    """A state where the sheet is too thick for membrane theory (:mod:`membrane.validity`)."""


class NotLiftedWarning(MembraneWarning):
    """A pressure below the lift-off pressure for its load: the plate rests, flat.

    Often a pressure meant in kPa given in Pa (the API takes SI units).
    """


class NoEquilibriumError(MembraneError):
    """The requested state has no equilibrium (e.g. above a limit point)."""


class UnreachableError(NoEquilibriumError):
    """A height the membrane cannot reach under the given load."""


class SolverError(MembraneError, RuntimeError):
    """The numerics failed where an equilibrium should exist."""
