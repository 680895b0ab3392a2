"""Compiled material laws: membrane tension and its derivatives.

A law's kernel parameters are a named tuple of floats, ``(law id,
dimensionless parameters...)``, one tuple type per law (MooneyRivlinParameters
...). Compiled, :func:`tension` and :func:`tensions` select the law by that
type, so that a kernel compiled for one law holds that law's code alone (a
Mooney-Rivlin solve compiles no Gent, Yeoh or Ogden); run as Python (and for
a plain array ``[law id, ...]``) they select it by the id. Tensions are per
unit *deformed* length and scaled by ``2 h C1`` (``C1`` = the law's
reference modulus), so that the equations in
:mod:`membrane.kernels.equations` are the same for every law.

A plain array's kernels (every pairing but the default) share one compile
of the searches, where the few tension calls outside the integrator choose
the law by id; the integrator itself is each law's own, compiled for the
law's variant that keeps the sliding disc (:func:`with_disc`) and chosen
once an integration (:mod:`membrane.kernels.integrator`).

Adding a law means an id, its parameter type and its kernel here, one row
in ``LAWS`` and one branch in the compiled dispatch by id, and a Python
class in :mod:`membrane.materials`; the integrator and the shooting never
change.
"""
import math
from collections import namedtuple

from numba import njit, types
from numba.extending import overload

MOONEY_RIVLIN = 0  # mat = [MOONEY_RIVLIN, C2/C1]; neo-Hookean is C2/C1 = 0
GENT = 1  # mat = [GENT, jm]; scale mu / 2
GENT_LOCK_MARGIN = 1e-3  # relative room to the locking below which g = jm / (jm - X) is continued
YEOH = 2  # mat = [YEOH, c2/c1, c3/c1]; scale c1
OGDEN = 3  # mat = [OGDEN, n, k1, alpha1, k2, alpha2, k3, alpha3], k_i = mu_i / (2 M),
# M = sum mu_i alpha_i / 4 the scale; unused terms have k = 0

MooneyRivlinParameters = namedtuple("MooneyRivlinParameters", ["law", "c2_over_c1"])
GentParameters = namedtuple("GentParameters", ["law", "jm"])
YeohParameters = namedtuple("YeohParameters", ["law", "c2_over_c1", "c3_over_c1"])
OgdenParameters = namedtuple("OgdenParameters", ["law", "terms", "k1", "alpha1", "k2", "alpha2",
                                                 "k3", "alpha3"])


@njit(cache=True, inline="always")
def _excess(e1, e2):
    """Give l1^4 l2^2 - 1 for l = 1 + e without cancellation.

    l1^4 l2^2 - 1 for l = 1 + e, as A + B + A B with A = (1 + e1)^4 - 1 and B = (1 + e2)^2 - 1
    expanded (Horner), so small strains keep their digits.
    """
    a4 = e1 * (4.0 + e1 * (6.0 + e1 * (4.0 + e1)))
    b2 = e2 * (2.0 + e2)
    return a4 + b2 + a4 * b2


@njit(cache=True, inline="always")
def mooney_rivlin_tension(a, e1, e2):
    """Meridian tension t1 = T1/(2 h C1) of an incompressible Mooney-Rivlin sheet.

    t1 = (l1/l2 - 1/(l1^3 l2^3)) (1 + a l2^2), a = C2/C1 (paper eq. 7), which is
    T1 = (h/l2) dW/dl1 for W = C1 (I1 - 3) + C2 (I2 - 3) with l3 = 1/(l1 l2).
    The hoop tension is the same function with l1 and l2 swapped.

    The stretches come as deviations e = l - 1 so that a barely stretched
    sheet (just above p_min) keeps its digits: l1/l2 - 1/(l1 l2)^3 is written
    (l1^4 l2^2 - 1) / (l1 l2)^3 with l1^4 l2^2 - 1 expanded in e1, e2
    (:func:`_excess`), free of cancellation and of transcendental calls.

    Returns
    -------
    (t1, dt1/dl1, dt1/dl2)
    """
    l1 = 1.0 + e1
    l2 = 1.0 + e2
    inv = 1.0 / (l1 * l1 * l1 * l2 * l2 * l2)
    core = _excess(e1, e2) * inv
    stiff = 1.0 + a * l2 * l2
    dcore_dl1 = 1.0 / l2 + 3.0 * inv / l1
    dcore_dl2 = -l1 / (l2 * l2) + 3.0 * inv / l2
    return core * stiff, dcore_dl1 * stiff, dcore_dl2 * stiff + core * 2.0 * a * l2


@njit(cache=True, inline="always")
def mooney_rivlin_tensions(a, e1, e2):
    """(t1, dt1/dl1, dt1/dl2, t2): both tensions, sharing the logarithms."""
    l1 = 1.0 + e1
    l2 = 1.0 + e2
    inv = 1.0 / (l1 * l1 * l1 * l2 * l2 * l2)
    core1 = _excess(e1, e2) * inv
    core2 = _excess(e2, e1) * inv
    stiff1 = 1.0 + a * l2 * l2
    dcore_dl1 = 1.0 / l2 + 3.0 * inv / l1
    dcore_dl2 = -l1 / (l2 * l2) + 3.0 * inv / l2
    return (core1 * stiff1, dcore_dl1 * stiff1, dcore_dl2 * stiff1 + core1 * 2.0 * a * l2,
            core2 * (1.0 + a * l1 * l1))


@njit(cache=True, inline="always")
def _i1_excess(e1, e2):
    """Give I1 - 3 at stretches (1 + e1, 1 + e2).

    I1 - 3 = l1^2 + l2^2 + 1/(l1 l2)^2 - 3 (its small absolute error, eps e, matters nowhere:
    it enters the laws only as 1 + O(I1 - 3)).
    """
    a2 = e1 * (2.0 + e1)
    b2 = e2 * (2.0 + e2)
    return a2 + b2 - (a2 + b2 + a2 * b2) / ((1.0 + a2) * (1.0 + b2))


@njit(cache=True, inline="always")
def _i1_based(stiff, dstiff, e1, e2):
    """Give the tensions of a law W(I1) from its stiffness factor.

    (t1, dt1/dl1, dt1/dl2, t2) of a law W(I1) whose tension is the neo-Hookean core times
    stiff(I1 - 3) (dstiff its derivative in I1).
    """
    l1 = 1.0 + e1
    l2 = 1.0 + e2
    inv = 1.0 / (l1 * l1 * l1 * l2 * l2 * l2)
    core1 = _excess(e1, e2) * inv
    core2 = _excess(e2, e1) * inv
    di1_dl1 = 2.0 * l1 - 2.0 / (l1 * l1 * l1 * l2 * l2)
    di1_dl2 = 2.0 * l2 - 2.0 / (l1 * l1 * l2 * l2 * l2)
    dcore_dl1 = 1.0 / l2 + 3.0 * inv / l1
    dcore_dl2 = -l1 / (l2 * l2) + 3.0 * inv / l2
    return (core1 * stiff, dcore_dl1 * stiff + core1 * dstiff * di1_dl1,
            dcore_dl2 * stiff + core1 * dstiff * di1_dl2, core2 * stiff)


@njit(cache=True, inline="always")
def gent_tensions(jm, e1, e2):
    """Gent, W = -(mu jm / 2) ln(1 - (I1 - 3)/jm).

    The neo-Hookean core times g = jm / (jm - X), X = I1 - 3.

    g has a pole at the locking X = jm, where no finite tension exists. The
    shooting's trial states cross it freely (a wrong guess of the contact
    stretch, a trial pressure far too high), so within GENT_LOCK_MARGIN of
    the pole g continues along its tangent: finite and ever stiffer, so a
    trial past the locking still tells the search on which side the root
    lies, without a NaN that the searches could not place. An answer that
    lands in that continuation is no Gent state: the Python layer refuses it
    (:meth:`membrane.materials.Gent.past_locking`).
    """
    if e1 <= -1.0 or e2 <= -1.0:  # a wild RK stage: no sheet there
        nan = float("nan")
        return nan, nan, nan, nan
    x = _i1_excess(e1, e2)
    x_c = jm * (1.0 - GENT_LOCK_MARGIN)
    if x <= x_c:
        room = jm - x
        g = jm / room
        return _i1_based(g, g / room, e1, e2)
    slope = 1.0 / (GENT_LOCK_MARGIN * GENT_LOCK_MARGIN * jm)  # dg/dX at x_c
    return _i1_based(1.0 / GENT_LOCK_MARGIN + slope * (x - x_c), slope, e1, e2)


@njit(cache=True, inline="always")
def yeoh_tensions(b2, b3, e1, e2):
    """Yeoh, W = c1 X + c2 X^2 + c3 X^3 with X = I1 - 3 (b2 = c2/c1, b3 = c3/c1).

    The neo-Hookean core times 1 + 2 b2 X + 3 b3 X^2.
    """
    x = _i1_excess(e1, e2)
    return _i1_based(1.0 + x * (2.0 * b2 + 3.0 * b3 * x), 2.0 * b2 + 6.0 * b3 * x, e1, e2)


# Ogden's l1^2a l2^a - 1 through expm1 below this |exponent|; above it the
# power minus one is at least 0.39 in size, so forming it from exponentials
# costs at most a few ulps (and saves a transcendental call per term)
OGDEN_EXPM1_BELOW = 0.5


# (called, not inlined: its loop and two branches per term, copied into each
# of the integrator's inlined stages, doubled the kernels' compile time; in
# Ogden's own integrator, inlined, a shot took the same time: the call costs
# little beside its transcendental calls)
@njit(cache=True)
def ogden_tensions(mat, e1, e2):
    """Ogden, W = sum mu_i / alpha_i (l1^a + l2^a + l3^a - 3), a = alpha_i.

    Per term, t1 = k (l1 l2)^-(a + 1) expm1(a (2 ln l1 + ln l2)) with
    k = mu_i / (2 M) (M the modulus scale): T1 = (h / l2) dW/dl1 written
    without the cancellation of l1^a - l3^a at small strain. t2 is the same
    with l1 and l2 swapped, sharing the factor (l1 l2)^-(a + 1).
    dt1/dl1 = (-(a + 1) t1 + 2 a f (E + 1)) / l1 and dt1/dl2 =
    (-(a + 1) t1 + a f (E + 1)) / l2, with f the shared factor times k and E
    the expm1 term.
    """
    l1 = 1.0 + e1
    l2 = 1.0 + e2
    lg1 = math.log1p(e1)
    lg2 = math.log1p(e2)
    t1 = d1 = d2 = t2 = 0.0
    for i in range(int(mat[1])):
        k = mat[2 + 2 * i]
        a = mat[3 + 2 * i]
        x1 = a * (2.0 * lg1 + lg2)
        x2 = a * (2.0 * lg2 + lg1)
        if min(abs(x1), abs(x2)) >= OGDEN_EXPM1_BELOW:
            # far from the reference state: two exponentials serve the
            # factor and both terms, which lose no digits to the - 1 here
            p1 = math.exp(a * lg1)
            p2 = math.exp(a * lg2)
            f = k / (l1 * l2 * p1 * p2)
            em1 = p1 * p1 * p2 - 1.0
            em2 = p2 * p2 * p1 - 1.0
        else:
            f = k * math.exp(-(a + 1.0) * (lg1 + lg2))
            em1 = math.expm1(x1)
            em2 = math.expm1(x2)
        t = f * em1
        t1 += t
        d1 += (-(a + 1.0) * t + 2.0 * a * f * (em1 + 1.0)) / l1
        d2 += (-(a + 1.0) * t + a * f * (em1 + 1.0)) / l2
        t2 += f * em2
    return t1, d1, d2, t2


# every law's tensions(mat, e1, e2): the dispatched function's own signature
@njit(cache=True, inline="always")
def _mooney_rivlin(mat, e1, e2):
    return mooney_rivlin_tensions(mat[1], e1, e2)


@njit(cache=True, inline="always")
def _gent(mat, e1, e2):
    return gent_tensions(mat[1], e1, e2)


@njit(cache=True, inline="always")
def _yeoh(mat, e1, e2):
    return yeoh_tensions(mat[1], mat[2], e1, e2)


# The one table of laws: (id, parameter type, tensions kernel). The Python
# dispatch by id, the compiled dispatch by type and the integrator's one C
# function a law (integrator.WRAPPERS) are made from it. The compiled dispatch
# by id (below) mirrors it by hand, the one place that must: numba cannot
# loop over functions, and a generated chain of calls cannot be inlined.
LAWS = (
    (MOONEY_RIVLIN, MooneyRivlinParameters, _mooney_rivlin),
    (GENT, GentParameters, _gent),
    (YEOH, YeohParameters, _yeoh),
    (OGDEN, OgdenParameters, ogden_tensions),
)
_KERNEL_OF_ID = {code: kernel for code, _, kernel in LAWS}
PARAMETERS_OF_ID = {code: parameters for code, parameters, _ in LAWS}


@njit(cache=True)
def other_tensions(mat, e1, e2):
    """tensions_by_id() of every law but Mooney-Rivlin's, called rather than inlined.

    Inlined where it was called at the integrator's stages (before each law had an integrator
    of its own), the three laws tripled its compile time (LAWS by hand).
    """
    law = int(mat[0])
    if law == GENT:
        return _gent(mat, e1, e2)
    if law == YEOH:
        return _yeoh(mat, e1, e2)
    if law == OGDEN:
        return ogden_tensions(mat, e1, e2)
    nan = float("nan")
    return nan, nan, nan, nan


@njit(cache=True, inline="always")
def tensions_by_id(mat, e1, e2):
    """tensions() of a plain array [law id, ...]: every law, chosen at run time."""
    if int(mat[0]) == MOONEY_RIVLIN:
        return _mooney_rivlin(mat, e1, e2)
    return other_tensions(mat, e1, e2)


def tensions(mat, e1, e2):
    """Meridian tension with its derivatives, and the hoop tension.

    (t1, dt1/dl1, dt1/dl2, t2) at stretches (1 + e1, 1 + e2). The right-hand side's path: one
    call, shared work. An unknown id gives NaN, which the integrator reports as a non-finite
    state (status code), never as a silent number. (Compiled, the overload below chooses by the
    parameters' type; from Python, this chooses by the id, compiling the one law, and takes a
    law's named tuple as well as an array, which tensions_by_id's call of the other laws
    together could not type.)
    """
    kernel = _KERNEL_OF_ID.get(int(mat[0]))
    if kernel is None:
        nan = float("nan")
        return nan, nan, nan, nan
    return kernel(mat, e1, e2)


@njit(cache=True, inline="always")
def tension_by_id(mat, e1, e2):
    """tension() of a plain array [law id, ...], the law chosen at run time."""
    if int(mat[0]) == MOONEY_RIVLIN:
        return mooney_rivlin_tension(mat[1], e1, e2)
    t1, d1, d2, _ = tensions_by_id(mat, e1, e2)
    return t1, d1, d2


def tension(mat, e1, e2):
    """Tension t1 at stretches (1 + e1, 1 + e2), and dt1/dl1, dt1/dl2.

    For the law in ``mat`` (compiled: the overload below, by the parameters' type).
    """
    if int(mat[0]) == MOONEY_RIVLIN:
        return mooney_rivlin_tension(mat[1], e1, e2)
    t1, d1, d2, _ = tensions(mat, e1, e2)
    return t1, d1, d2


def with_disc(parameters):
    """Give the variant of a law's parameter type whose integrator keeps the sliding disc.

    The same fields and the same law (the compiled dispatch by type takes it for its law's
    own), compiled with the disc's code: the integrator a plain array's law runs on
    (integrator.py). A law's own type leaves the disc out (equations.disc_rhs).
    """
    return _WITH_DISC[parameters]


def _variant(parameters):
    name = f"{parameters.__name__}WithDisc"
    variant = type(name, (parameters,), {"__slots__": (), "__module__": __name__,
                                          "integrates_disc": True, "law_parameters": parameters})
    globals()[name] = variant  # (a module attribute: the integrator's cache pickles it by name)
    return variant


_WITH_DISC = {parameters: _variant(parameters) for _, parameters, _ in LAWS}


def _law_of(mat):
    """Return the law's parameter type (a variant's base), or None for an array (by id)."""
    if not isinstance(mat, types.BaseNamedTuple):
        return None
    cls = mat.instance_class
    return getattr(cls, "law_parameters", cls)


@overload(tensions)
def _tensions_compiled(mat, e1, e2):
    law = _law_of(mat)
    for _, parameters, kernel in LAWS:
        if law is parameters:
            return kernel.py_func
    if isinstance(mat, types.Array):
        return lambda mat, e1, e2: tensions_by_id(mat, e1, e2)
    return None


@overload(tension)
def _tension_compiled(mat, e1, e2):
    law = _law_of(mat)
    if law is MooneyRivlinParameters:
        return lambda mat, e1, e2: mooney_rivlin_tension(mat[1], e1, e2)
    if isinstance(mat, types.Array):
        return lambda mat, e1, e2: tension_by_id(mat, e1, e2)
    if law is None:
        return None

    def impl(mat, e1, e2):
        t1, d1, d2, _ = tensions(mat, e1, e2)
        return t1, d1, d2
    return impl
