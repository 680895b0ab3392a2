"""A stack of membrane actuators under one pressure (the paper's Experiment 3).

Stage k (counted from the top) carries the load on it: the payload plus the
actuators and cases above it. Every stage sees the same pressure; the total
height is the sum of the stages' h0.
"""
from dataclasses import dataclass

from ..errors import InvalidInputError
from ..model import GRAVITY, Membrane


@dataclass(frozen=True)
class StackState:
    """A stack of membranes at one pressure: each stage's equilibrium, from the top."""

    pressure: float
    stages: tuple  # Equilibrium per stage, from the top

    @property
    def heights(self):
        """Give each stage's height h0, in m."""
        return [eq.height for eq in self.stages]

    @property
    def total_height(self):
        """Give the stack's height, the stages' sum, in m."""
        return sum(self.heights)

    @property
    def plate_heights(self):
        """Give each stage's plate height, in m."""
        return [eq.plate_height for eq in self.stages]

    @property
    def total_plate_height(self):
        """What the rail sees.

        The stages' plate heights (each above its sheet's undeformed top surface), summed.
        """
        return sum(self.plate_heights)


class Stack:
    """N actuators stacked vertically.

    Parameters
    ----------
    loads : sequence of float
        Force on each stage in N, from the top (e.g. 200, 220, 240 g times g).
    membranes : Membrane or sequence of Membrane
        One for all stages (default: the Ecoflex membrane) or one per stage.
    """

    def __init__(self, loads, membranes=None) -> None:
        loads = [float(f) for f in loads]
        if not loads:
            raise InvalidInputError("a stack needs at least one stage")
        for k, f in enumerate(loads):
            if not (f >= 0.0 and f < float("inf")):
                raise InvalidInputError(f"load of stage {k + 1} = {f!r} N: must be finite and >= 0")
        if membranes is None or isinstance(membranes, Membrane):
            membranes = [membranes or Membrane()] * len(loads)
        membranes = list(membranes)
        if len(membranes) != len(loads):
            raise InvalidInputError(f"{len(membranes)} membranes for {len(loads)} stages")
        self.loads = loads
        self.membranes = membranes

    @classmethod
    def from_masses(cls, masses_kg, membranes=None, gravity: float = GRAVITY):
        """Give the stack of ``masses_kg``, from the top.

        On ``membranes`` (default: the paper's, one per mass); each weighs m ``gravity``
        (standard gravity; the paper's checks pass its 9.81).
        """
        return cls([m * gravity for m in masses_kg], membranes)

    def p_min(self):
        """Pressure at which the first stage (the lightest load) lifts, Pa."""
        return min(m.p_min(f) for m, f in zip(self.membranes, self.loads))

    def solve(self, pressure: float):
        """Every stage at one pressure (Pa): a StackState, stages from the top."""
        stages = tuple(m.solve(pressure, f, warn=False)
                       for m, f in zip(self.membranes, self.loads))
        return StackState(float(pressure), stages)
