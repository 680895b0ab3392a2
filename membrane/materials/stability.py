"""Drucker stability.

Whether a law's stress grows with its strain over the range of stretches a membrane uses.

For an incompressible sheet under plane stress, with W(l1, l2) the energy
at l3 = 1 / (l1 l2), the true stresses are s_i = l_i dW/dl_i and the
logarithmic strains e_i = ln l_i. Drucker's postulate, ds : de > 0 for
every increment, asks the tangent D_ij = ds_i / de_j = l_i l_j W_ij +
delta_ij l_i W_i to be positive definite (the check hyperelastic fitting
tools make, Abaqus's among them). Where it is not, a state may have no
stable equilibrium, and a shooting fails without saying why: a fitted Yeoh
law with a negative c2 (yeoh:c1=10000,c2=-3000,c3=10) loses it at I1 - 3
of about 1.7. The check is numeric and law-agnostic: the Hessian W_ij by
central differences of each law's own ``reduced_energy`` gradient, on a
grid of biaxial stretches.
"""
from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError

# The stretches a membrane of this package uses: both principal stretches
# from 1 (the clamp, the free annulus's hoop direction) to STRETCH_RANGE
# (assumed: the paper's sheet reaches l0 = 2.2 at 10 kPa, and silicone
# actuators are driven to 2-3; a law used beyond is checked beyond by fit).
STRETCH_RANGE = 3.0
GRID = 25  # points a stretch: a loss of stability narrower than 1/12 of a stretch passes
STEP = 1e-5  # relative central-difference step of the Hessian


def drucker_violation(material, stretch_max: float = STRETCH_RANGE, grid: int = GRID):
    """Return the first stretches where ``material`` is not Drucker stable, or None.

    Return the first (l1, l2) on a grid of [1, stretch_max]^2 where material is not Drucker
    stable, or None if it is stable there (for a law with a locking stretch, up to just below
    it).
    """
    top = float(stretch_max)
    limit = getattr(material, "limit_stretch", None)
    if limit is not None:
        top = min(top, 1.0 + 0.98 * (limit - 1.0))  # the locking's own blow-up is convex
    values = np.linspace(1.0, top, grid)
    l1, l2 = (a.ravel() for a in np.meshgrid(values, values, indexing="ij"))
    d1, d2 = STEP * l1, STEP * l2
    _, g1p, g2p = material.reduced_energy(l1 + d1, l2)
    _, g1m, g2m = material.reduced_energy(l1 - d1, l2)
    _, h1p, h2p = material.reduced_energy(l1, l2 + d2)
    _, h1m, h2m = material.reduced_energy(l1, l2 - d2)
    _, w1, w2 = material.reduced_energy(l1, l2)
    w11 = (np.asarray(g1p) - g1m) / (2 * d1)
    w22 = (np.asarray(h2p) - h2m) / (2 * d2)
    w12 = 0.5 * ((np.asarray(g2p) - g2m) / (2 * d1) + (np.asarray(h1p) - h1m) / (2 * d2))
    # the tangent of true stress in logarithmic strain
    t11 = l1 * l1 * w11 + l1 * np.asarray(w1)
    t22 = l2 * l2 * w22 + l2 * np.asarray(w2)
    t12 = l1 * l2 * w12
    scale = np.maximum(np.abs(t11) + np.abs(t22), 1e-300)
    bad = (t11 <= 0) | (t22 <= 0) | (t11 * t22 - t12 ** 2 <= 1e-9 * scale ** 2)
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    return float(l1[i]), float(l2[i])


def check_stable(material, stretch_max: float = STRETCH_RANGE):
    """material, if Drucker stable up to stretch_max.

    InvalidInputError naming where it is not otherwise.
    """
    where = drucker_violation(material, stretch_max)
    if where is not None:
        raise InvalidInputError(unstable_message(material, where, stretch_max))
    return material


def unstable_message(material, where, stretch_max: float = STRETCH_RANGE) -> str:
    """Give the message for a law not Drucker stable at ``where`` (up to ``stretch_max``)."""
    l1, l2 = where
    return (f"{material.describe()} is not a stable material at stretches up to "
            f"{stretch_max:g} (Drucker): at l1 = {l1:.3g}, l2 = {l2:.3g} its stress stops "
            "growing with its strain")
