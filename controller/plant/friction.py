"""The replay's plant.

The force the membrane exerts at the plate's actual height and the regulator's actual pressure
(Membrane.force_for), with or without friction at the plate.
"""
from membrane import NoEquilibriumError, SlidingFriction
from membrane.tracking import ForceTrack


class FrictionlessPlant:
    """The membrane as it is: force_for, warm-started from the last tick (membrane.ForceTrack)."""

    def __init__(self, membrane) -> None:
        self.membrane = membrane
        self.track = ForceTrack(membrane)

    @property
    def guess(self):
        """The last tick's state where force_for made it (None: none, or the track's own)."""
        return self.track.guess

    @guess.setter
    def guess(self, eq) -> None:
        """Start the next tick from ``eq`` (None: cold)."""
        self.track.restart(eq)

    def force(self, h: float, p):
        """Give the force (N) the sheet exerts at height ``h`` (m) under pressure ``p`` (Pa)."""
        return self.track.force(h, p)


class PlateHeightPlant:
    """The frictionless plant driven by the plate's height (a scene's [control] height = "plate").

    The state whose plate sits at h_plate at pressure p, by the fixed point h0 = h_plate + (h0
    - plate_height)(h0) on the model's own states, warm from the last tick (2 to 3 solves a
    tick).
    """

    TOL = 1e-12  # m
    ITERATIONS = 30

    def __init__(self, membrane) -> None:
        self.inner = FrictionlessPlant(membrane)
        self.offset = 0.0

    def force(self, h_plate: float, p):
        """Give the force (N) with the plate at ``h_plate`` (m) under pressure ``p`` (Pa)."""
        h = h_plate + self.offset
        for _ in range(self.ITERATIONS):
            eq = self.inner.membrane.force_for(h, p, guess=self.inner.guess, warn=False)
            self.inner.guess = eq if eq.in_contact else None
            self.offset = eq.height - eq.plate_height
            if abs(h_plate + self.offset - h) <= self.TOL:
                return eq.force
            h = h_plate + self.offset
        raise NoEquilibriumError(f"plate height {h_plate!r} m at {p!r} Pa: the mid-surface "
                                 "height did not settle")


class FrictionPlant:
    """Coulomb friction at the plate, in full slip.

    Coulomb friction at the plate, in full slip on the branch of the present sense of sliding
    (effects.PlateFriction states the rules): +1 outward while the plate rises, -1 inward while
    it falls, outward before the first move (the sheet was inflated to get there). At a
    reversal the force passes linearly from the old branch to the new over stick_m of travel.
    """

    def __init__(self, membrane, mu, stick_m: float) -> None:
        self.stick_m = stick_m
        self.branches = {s: FrictionlessPlant(membrane.with_contact(SlidingFriction(mu, name)))
                         for s, name in ((1, "outward"), (-1, "inward"))}
        self.frictionless = FrictionlessPlant(membrane)
        self.sense = 1
        self.old_sense: int | None = None
        self.h_prev: float | None = None
        self.h_reversal: float | None = None
        self.stuck = 0  # ticks on which a branch had no full-slip state

    def branch_force(self, sense, h: float, p):
        """Give the force (N) on the full-slip branch ``sense`` at ``h`` (m) and ``p`` (Pa)."""
        try:
            return self.branches[sense].force(h, p)
        except NoEquilibriumError:  # no full slip there: the disc sticks
            self.stuck += 1
            self.branches[sense].guess = None
            return self.frictionless.force(h, p)

    def force(self, h: float, p):
        """Give the force (N) at ``h`` (m) and ``p`` (Pa), following the sense of sliding."""
        if self.h_prev is not None and h != self.h_prev:
            sense = 1 if h > self.h_prev else -1
            if sense != self.sense:
                self.old_sense, self.sense, self.h_reversal = self.sense, sense, self.h_prev
        self.h_prev = h
        f_new = self.branch_force(self.sense, h, p)
        if self.h_reversal is None:
            return f_new
        w = abs(h - self.h_reversal) / self.stick_m
        if w >= 1.0:
            self.h_reversal = None
            return f_new
        f_old = self.branch_force(self.old_sense, h, p)
        return f_old + w * (f_new - f_old)
