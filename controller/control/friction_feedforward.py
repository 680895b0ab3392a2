"""Friction-aware feed-forward.

Two interpolants, one per full-slip branch of the plate's friction, picked by the sense of the
plate's motion.

The controller knows the friction coefficient (here the plant's own: the
best case). Each branch's (h0, F) -> p0 table is made for the scene's
membrane with SlidingFriction(mu, "outward") or ("inward") on the grid of the
frictionless table; nodes where the branch has no full-slip state (outward
friction holding a wide contact disc: it sticks) take the frictionless
table's pressure, as the plant's force does there (effects.PlateFriction).
The sense switches when the measured height has moved SWITCH_M the other way
from its last extreme, so sensor noise does not flip it every tick.
"""
from typing import Any

from membrane import SlidingFriction
from membrane import tables as tb
from membrane.tables import Table

from .interpolant import ForceController

SWITCH_M = 0.2e-3  # measured travel that counts as a reversal (assumed: above the sensor noise)
GRID: dict[str, Any] = {"h_count": 81, "f_count": 41}  # a coarser grid than the default table: the branch
# tables are made at every replay that asks for them (about 10 s for both)


def branch_controller(membrane, mu, sliding: str, frictionless, log=print):
    """Return the ForceController of one friction branch.

    On the frictionless controller's height and force ranges.
    """
    m = membrane.with_contact(SlidingFriction(mu, sliding))
    h_max, f_max = frictionless.h_range[1], frictionless.f_range[1]
    log(f"making the {sliding} friction table (mu = {mu:g}) for the feed-forward")
    frame, spec, _, _ = tb.generate(m, h_max=h_max, f_max=f_max, progress=False, **GRID)
    bad = ~frame["status"].astype(str).isin(("ok", "not_lifted")).to_numpy()
    if bad.any():  # no full slip there: the frictionless pressure, as the plant's force
        frame.loc[bad, "pressure_pa"] = frictionless.pressure(
            frame.loc[bad, "height_m"].to_numpy(), frame.loc[bad, "force_n"].to_numpy())
        frame["status"] = frame["status"].astype(str)
        frame.loc[bad, "status"] = "ok"
    meta = dict(spec, columns=list(frame.columns), filled_from_frictionless=int(bad.sum()))
    return ForceController(Table(frame, meta)), int(bad.sum())


class FrictionFeedForward:
    """A ForceController look-alike.

    Pressure(h, F) from the branch of the present sense of the plate's motion as the controller
    measures it.
    """

    def __init__(self, membrane, mu, frictionless, log=print) -> None:
        self.branches = {}
        self.filled = {}
        for sense, name in ((1, "outward"), (-1, "inward")):
            self.branches[sense], self.filled[name] = branch_controller(
                membrane, mu, name, frictionless, log)
        self.h_range, self.f_range = frictionless.h_range, frictionless.f_range
        self.reset()

    def reset(self) -> None:
        """Forget the sense of sliding: the plate starts inflated, sliding outward."""
        self.sense = 1  # inflated to get to the start: sliding outward
        self.extreme: float | None = None

    def pressure(self, height: float, force: float):
        """Give the feed-forward pressure (Pa) at ``height`` (m) under ``force`` (N)."""
        h = float(height)
        if self.extreme is None:
            self.extreme = h
        elif (h - self.extreme) * self.sense > 0.0:
            self.extreme = h  # still moving the same way
        elif abs(h - self.extreme) >= SWITCH_M:
            self.sense, self.extreme = -self.sense, h
        return self.branches[self.sense].pressure(h, force)
