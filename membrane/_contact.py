"""Compiled contact laws: how the sheet meets the plate, and where the free
region's integration starts.

A law is selected by an integer id in ``contact[0]``; its parameters follow
in ``contact[1:]`` (the same scheme as the materials in _materials.py). The
shooting asks a law for two things only:

- :func:`edge_state`: given the pressure P, the contact stretch 1 + delta
  (the shooting unknown) and the contact radius rhoG = sqrt(f / (pi P))
  (with 1 - rhoG given exactly), the state at which the free region begins,
  its reference abscissa xG and the free annulus w = 1 - xG;
- :func:`flat_contact`: the reference and deformed contact radius of the
  flat (not lifted) state under a load.

Adding a law (friction at the plate, a bonded disc) is an id, a branch in
each of these and a class in membrane/contact.py.
"""
import math

from numba import njit

from . import _status as S
from ._equations import Y_DISP, Y_E1, Y_HEIGHT, Y_THETA, Y_VOLUME
from ._materials import tension

FRICTIONLESS = 0  # contact = [FRICTIONLESS]

X_POLE = 1e-5  # free inflation starts this far (in r0) off the singular pole, from the series


@njit(cache=True)
def frictionless_start(P, delta, xG, mat, y):
    """Initial free-region state of a frictionless plate; returns s0 = x0 - xG.

    The frictionless disc under contact pressure p is stretched uniformly and
    equibiaxially, so with a contact disc wider than X_POLE the free region
    starts at its edge: theta = 0, l1 = l2 = l0. Otherwise (free inflation,
    or a contact disc too small to resolve) it starts at x = X_POLE from the
    leading terms of the series about the pole: l1 = l2 = l0 + O(x^2), and
    theta from the vertical force balance 2 pi rho T1 sin(theta) =
    p pi (rho^2 - rhoG^2), with h and V the integrals of that series.
    """
    l0 = 1.0 + delta
    y[Y_E1] = delta
    if xG >= X_POLE:
        y[Y_DISP] = xG * delta  # rhoG - xG
        y[Y_THETA] = 0.0
        y[Y_HEIGHT] = 0.0
        y[Y_VOLUME] = 0.0
        return 0.0
    t0 = tension(mat, delta, delta)[0]
    xs = X_POLE
    xg2 = xG * xG
    y[Y_DISP] = xs * delta
    y[Y_THETA] = math.asin(min(1.0, P * l0 * (xs * xs - xg2) / (2.0 * xs * t0)))
    log_term = xg2 * math.log(xs / xG) if xG > 0.0 else 0.0
    y[Y_HEIGHT] = P * l0 * l0 / (2.0 * t0) * (0.5 * (xs * xs - xg2) - log_term)
    y[Y_VOLUME] = (math.pi * P * l0 ** 4 / (2.0 * t0)
                   * (0.25 * (xs ** 4 - xg2 * xg2) - 0.5 * xg2 * (xs * xs - xg2)))
    return xs - xG


@njit(cache=True)
def edge_state(contact, P, delta, rhoG, omr, mat, y):
    """(status, xG, w, s0): the free region runs from x = xG + s0 to the clamp,
    w = 1 - xG wide, from the state written into y."""
    if int(contact[0]) == FRICTIONLESS:
        l0 = 1.0 + delta
        xG = rhoG / l0
        w = (delta + omr) / l0  # 1 - xG without cancellation
        return S.OK, xG, w, frictionless_start(P, delta, xG, mat, y)
    return S.UNKNOWN_LAW, math.nan, math.nan, 0.0


@njit(cache=True)
def flat_contact(contact, f):
    """(xG, rhoG) of the flat state under load f: the plate rests on the whole
    sheet (or, without a load, touches nothing)."""
    if f > 0.0:
        return 1.0, 1.0
    return 0.0, 0.0
