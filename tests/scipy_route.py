"""An independent route to the membrane's equilibria: the paper's equations
(angle form, docs/physics.md) integrated by scipy.integrate.solve_ivp inside
scipy.optimize.brentq, with each law's strain energy written here from its
textbook form. It shares no code with the package's kernels: only the laws'
constants are read off the package's material objects.

Tensions per deformed length, per unit of 2 h M (any M > 0; this file takes
M = 1 Pa):

    t1 = (1 / (2 M l2)) dW/dl1,   t2 = (1 / (2 M l1)) dW/dl2,   l3 = 1 / (l1 l2)

their derivatives by complex step (each dW/dl is written so that a complex
stretch goes through), and, over the reference radius x in [xG, 1]:

    l2' = (l1 cos(th) - l2) / x
    l1' = ((t2 - t1) l1 cos(th) / rho - dt1/dl2 l2') / (dt1/dl1),  rho = x l2
    th' = l1 (P - t2 sin(th) / rho) / t1
    h0' = l1 sin(th)

from th = 0, l1 = l2 = l0 at the contact edge xG = rhoG / l0 (rhoG^2 = F /
(pi p)), to rho(1) = 1 at the clamp: one unknown, l0. Free inflation starts
1e-5 off the axis from the series. Coulomb friction in full slip adds the
disc's own integration over the deformed radius r (docs/physics.md,
"Contact laws"):

    dt1/dr = (t2 - t1) / r + s mu P,   dx/dr = 1 / l1,   dl2/dr = (l1 - l2) / (l1 x)

from the pole series (l1 = l2 = l0, first-order terms e1 = a r, e2 = a r / 2,
a = 2 s mu P / (3 dt1/dl1)) to the disc's edge r = rhoG.
"""
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

X_POLE = 1e-5
STEP = 1e-30  # complex step: exact derivatives to rounding


# ------------------------------------------------------------- the laws' dW/dl1
def _invariants_derivatives(l1, l2):
    """I1, I2 and their derivatives in l1 (l3 = 1 / (l1 l2))."""
    i1 = l1 ** 2 + l2 ** 2 + 1 / (l1 * l2) ** 2
    i2 = 1 / l1 ** 2 + 1 / l2 ** 2 + (l1 * l2) ** 2
    di1 = 2 * l1 - 2 / (l1 ** 3 * l2 ** 2)
    di2 = -2 / l1 ** 3 + 2 * l1 * l2 ** 2
    return i1, i2, di1, di2


def dw_dl1(material, l1, l2):
    """dW/dl1 (Pa) of the package's material object, from the law's textbook
    strain energy."""
    name = type(material).__name__
    if name == "Ogden":
        l3 = 1 / (l1 * l2)
        return sum(m * (l1 ** (a - 1) - l3 ** a / l1)
                   for m, a in zip(material.mu, material.alpha))
    i1, i2, di1, di2 = _invariants_derivatives(l1, l2)
    x = i1 - 3
    if name in ("MooneyRivlin", "NeoHookean"):
        w1, w2 = material.c1, getattr(material, "c2", 0.0)
    elif name == "Gent":
        w1, w2 = material.mu / 2 / (1 - x / material.jm), 0.0
    elif name == "Yeoh":
        w1, w2 = material.c1 + 2 * material.c2 * x + 3 * material.c3 * x ** 2, 0.0
    else:
        raise ValueError(f"no textbook energy here for {name}")
    return w1 * di1 + w2 * di2


def tensions(material, l1, l2):
    """(t1, t2) per unit of 2 h (M = 1 Pa)."""
    return (dw_dl1(material, l1, l2) / (2 * l2), dw_dl1(material, l2, l1) / (2 * l1))


def _dt1(material, l1, l2):
    """dt1/dl1 and dt1/dl2 by complex step."""
    def t1(a, b):
        return dw_dl1(material, a, b) / (2 * b)
    d1 = t1(l1 + 1j * STEP, l2).imag / STEP
    d2 = t1(l1, l2 + 1j * STEP).imag / STEP
    return d1, d2


# ------------------------------------------------------------- the free region
def _rhs(material, P):
    def rhs(x, y):
        l1, l2, th, _ = y
        t1, t2 = tensions(material, l1, l2)
        d1, d2 = _dt1(material, l1, l2)
        rho = x * l2
        dl2 = (l1 * math.cos(th) - l2) / x
        dl1 = ((t2 - t1) * l1 * math.cos(th) / rho - d2 * dl2) / d1
        dth = l1 * (P - t2 * math.sin(th) / rho) / t1
        return [dl1, dl2, dth, l1 * math.sin(th)]
    return rhs


def _curled(x, y):
    """A shot that has left the physical states: the meridian turned past
    its downward vertical, or a stretch through zero (a heavy load's sheet
    may curl back past the horizontal, theta > pi, before the clamp)."""
    return min(1.5 * math.pi - y[2], y[1], y[0])


_curled.terminal = True


def _free(material, P, x0, l1, l2, th0, rtol):
    """(l2(1) - 1, h0) from the free region's start."""
    sol = solve_ivp(_rhs(material, P), (x0, 1.0), [l1, l2, th0, 0.0], method="RK45",
                    rtol=rtol, atol=rtol * 1e-3, events=_curled)
    if sol.status != 0:
        return -1.0, math.nan
    return sol.y[1, -1] - 1.0, sol.y[3, -1]


# ------------------------------------------------------------- the disc under friction
def _disc(material, P, l0, rho_g, mu, sense, rtol):
    """(x, l1, l2) at the disc's edge r = rho_g, sliding in full slip."""
    d1, _ = _dt1(material, l0, l0)
    a = 2 * sense * mu * P / (3 * d1)
    r0 = X_POLE * l0
    if rho_g <= r0:
        return rho_g / l0, l0, l0

    def rhs(r, y):
        x, l1, l2 = y
        t1, t2 = tensions(material, l1, l2)
        g1, g2 = _dt1(material, l1, l2)
        dl2 = (l1 - l2) / (l1 * x)
        dt1 = (t2 - t1) / r + sense * mu * P
        return [1 / l1, (dt1 - g2 * dl2) / g1, dl2]
    y0 = [r0 / (l0 + a * r0 * 0.5), l0 + a * r0, l0 + a * r0 / 2]
    sol = solve_ivp(rhs, (r0, rho_g), y0, method="RK45", rtol=rtol, atol=rtol * 1e-3)
    return sol.y[0, -1], sol.y[1, -1], sol.y[2, -1]


# ------------------------------------------------------------- a shot and a solve
def shot(material, P, f, l0, rtol, friction=None):
    """(l2(1) - 1, h0) for the stretch l0 at the pole or on the disc, at
    non-dimensional pressure P and load f (M = 1 Pa, lengths / r0)."""
    rho_g = math.sqrt(f / (math.pi * P)) if f > 0 else 0.0
    if friction is not None and rho_g > 0:
        xg, l1, l2 = _disc(material, P, l0, rho_g, *friction, rtol)
        return _free(material, P, xg, l1, l2, 0.0, rtol)
    xg = rho_g / l0
    if xg >= X_POLE:
        return _free(material, P, xg, l0, l0, 0.0, rtol)
    t1 = tensions(material, l0, l0)[0]
    th0 = math.asin(min(1.0, P * l0 * (X_POLE ** 2 - xg ** 2) / (2 * X_POLE * t1)))
    return _free(material, P, X_POLE, l0, l0, th0, rtol)


def height_at(membrane, pressure, force, l0_hint, rtol=1e-11, width=1e-4, friction=None):
    """h0 in m of the equilibrium at ``pressure`` (Pa) and ``force`` (N) whose
    stretch l0 lies within ``width`` (relative) of ``l0_hint``: brentq on the
    clamp residual in that bracket (ValueError if it holds no root, as when
    the hint is another method's wrong answer)."""
    r0, h = membrane.radius, membrane.thickness
    P, f = pressure * r0 / (2 * h), force / (2 * h * r0)
    lo, hi = l0_hint * (1 - width), l0_hint * (1 + width)

    def resid(l0):
        return shot(membrane.material, P, f, l0, rtol, friction)[0]
    l0 = brentq(resid, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps)
    return shot(membrane.material, P, f, l0, rtol, friction)[1] * r0
