"""Brent's method in reverse-communication form, compiled with numba.

The caller owns the function: it calls :func:`brent_propose` for the next
abscissa, evaluates there and hands the value back with :func:`brent_accept`.
This lets the shooting nest root solves (outer stretch, inner pressure) inside
one compiled loop without recursion or function arguments, which numba can
neither cache nor compile well. The algorithm is scipy's brentq (Brent 1973):
inverse quadratic or secant steps inside the bracket, bisection when they fail.
"""
import math

from numba import njit

from .typed_booleans import FALSE

# state layout
X_PRE, X_CUR, X_BLK, F_PRE, F_CUR, F_BLK, S_PRE, S_CUR, X_TOL, R_TOL = range(10)
N_BRENT = 10


@njit(cache=True)
def brent_start(st, a, fa, b, fb, xtol, rtol):
    """Start from a bracket: fa and fb must have opposite signs (or one be 0)."""
    st[X_PRE] = a
    st[F_PRE] = fa
    st[X_CUR] = b
    st[F_CUR] = fb
    st[X_BLK] = 0.0
    st[F_BLK] = 0.0
    st[S_PRE] = 0.0
    st[S_CUR] = 0.0
    st[X_TOL] = xtol
    st[R_TOL] = rtol
    if fa == 0.0:  # the left end is the root: make it the current point
        st[X_CUR] = a
        st[F_CUR] = 0.0


@njit(cache=True)
def brent_propose(st):
    """Return (converged, x).

    If converged, x is the root estimate (where the function was last accepted); otherwise
    evaluate at x and call brent_accept.
    """
    xpre, xcur, xblk = st[X_PRE], st[X_CUR], st[X_BLK]
    fpre, fcur, fblk = st[F_PRE], st[F_CUR], st[F_BLK]
    spre, scur = st[S_PRE], st[S_CUR]
    if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
        xblk = xpre
        fblk = fpre
        spre = xcur - xpre
        scur = spre
    if abs(fblk) < abs(fcur):
        xpre = xcur
        xcur = xblk
        xblk = xpre
        fpre = fcur
        fcur = fblk
        fblk = fpre
    delta = 0.5 * (st[X_TOL] + st[R_TOL] * abs(xcur))
    sbis = 0.5 * (xblk - xcur)
    if fcur == 0.0 or abs(sbis) < delta:
        st[X_PRE], st[X_CUR], st[X_BLK] = xpre, xcur, xblk
        st[F_PRE], st[F_CUR], st[F_BLK] = fpre, fcur, fblk
        st[S_PRE], st[S_CUR] = spre, scur
        return True, xcur
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:
            stry = -fcur * (xcur - xpre) / (fcur - fpre)  # secant
        else:
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
            spre = scur
            scur = stry
        else:
            spre = sbis
            scur = sbis
    else:
        spre = sbis
        scur = sbis
    xpre = xcur
    fpre = fcur
    if abs(scur) > delta:
        xcur += scur
    else:
        xcur += delta if sbis > 0.0 else -delta
    st[X_PRE], st[X_CUR], st[X_BLK] = xpre, xcur, xblk
    st[F_PRE], st[F_CUR], st[F_BLK] = fpre, math.nan, fblk
    st[S_PRE], st[S_CUR] = spre, scur
    return False, xcur


@njit(cache=True)
def brent_accept(st, fx):
    """Hand back the function value at the abscissa brent_propose returned."""
    st[F_CUR] = fx


# ----------------------------------------------------- bracket, then Brent
# A root search over a variable x in [x_min, x_max] for a residual that
# changes sign once, increasing (sign = +1) or decreasing (sign = -1) in x:
# march from x0 in steps that double until the residual changes sign, then
# Brent inside the bracket. Reverse communication again: the caller evaluates
# at the abscissa search_next gives and hands the residual to search_accept,
# so every solve mode shares this one driver and owns only its evaluation.
# Brent is fed sign * residual; brentq's steps are invariant under f -> -f
# (and negation is exact), so the sign changes nothing but the bracketing.
(SR_ACTION, SR_X, SR_PHASE, SR_STEP, SR_LO, SR_FLO, SR_HI, SR_FHI, SR_LAST, SR_X_MIN,
 SR_X_MAX, SR_SIGN, SR_CLAMP, SR_PROPOSALS, SR_MAX_PROPOSALS) = range(15)
N_SEARCH = 15 + N_BRENT  # the Brent state follows

# what search_next asks for
SEARCH_EVAL = 0  # evaluate at x, then search_accept
SEARCH_FINAL = 1  # evaluate at x, then search_accept: x is the root
SEARCH_DONE = 2  # the root is where the last evaluation was
SEARCH_ABOVE = 3  # marching up passed x_max without a sign change
SEARCH_BELOW = 4  # marching down passed x_min without a sign change
SEARCH_CAPPED = 5  # (clamped upper end) the residual is still negative at x_max
SEARCH_EXHAUSTED = 6  # Brent's iteration limit

_FIRST, _UP, _DOWN, _BRENT = 0.0, 1.0, 2.0, 3.0


@njit(cache=True)
def search_start(sr, x0, step, sign, x_min, x_max, clamp_max, xtol, rtol, max_proposals):
    """Start a search at x0 with a first bracket step.

    clamp_max: the upper end is a physical limit to clamp at (and report SEARCH_CAPPED there)
    rather than a search range to give up beyond (SEARCH_ABOVE).
    """
    sr[SR_ACTION], sr[SR_X], sr[SR_PHASE], sr[SR_STEP] = SEARCH_EVAL, x0, _FIRST, step
    sr[SR_X_MIN], sr[SR_X_MAX], sr[SR_SIGN] = x_min, x_max, sign
    sr[SR_CLAMP] = 1.0 if clamp_max else 0.0
    sr[SR_PROPOSALS], sr[SR_MAX_PROPOSALS] = 0.0, max_proposals
    sr[N_SEARCH - N_BRENT + X_TOL] = xtol
    sr[N_SEARCH - N_BRENT + R_TOL] = rtol


@njit(cache=True)
def search_start_bracket(sr, lo, rlo, hi, rhi, sign, xtol, rtol, max_proposals):
    """Start a search from a known bracket (residuals rlo, rhi of opposite sign).

    The last evaluation being at hi.
    """
    search_start_bracket_at(sr, lo, rlo, hi, rhi, hi, sign, xtol, rtol, max_proposals)


@njit(cache=True)
def search_start_bracket_at(sr, lo, rlo, hi, rhi, last, sign, xtol, rtol, max_proposals):
    """search_start_bracket with the last evaluation at `last` (lo, hi or elsewhere).

    A root Brent finds at once is re-evaluated unless it is there.
    """
    search_start(sr, hi, 0.0, sign, lo, hi, FALSE, xtol, rtol, max_proposals)
    sr[SR_LAST] = last
    _begin_brent(sr, lo, sign * rlo, hi, sign * rhi)


@njit(cache=True)
def search_next(sr):
    """Return (action, x): see the SEARCH_* codes."""
    return int(sr[SR_ACTION]), sr[SR_X]


@njit(cache=True)
def search_wants(sr):
    """Return True while the search asks for an evaluation."""
    return sr[SR_ACTION] <= SEARCH_FINAL


@njit(cache=True)
def search_bracketed(sr):
    """Return True once the bracket is closed around a sign change (Brent's phase)."""
    return sr[SR_PHASE] == _BRENT


@njit(cache=True)
def search_accept(sr, r):
    """Hand back the residual at the abscissa search_next gave."""
    x = sr[SR_X]
    if sr[SR_ACTION] == SEARCH_FINAL:
        sr[SR_ACTION] = SEARCH_DONE
        return
    g = sr[SR_SIGN] * r
    phase = sr[SR_PHASE]
    capped = sr[SR_CLAMP] != 0.0 and x >= sr[SR_X_MAX]
    if phase == _FIRST:
        if g < 0.0:
            sr[SR_PHASE] = _UP
            sr[SR_LO], sr[SR_FLO] = x, g
            if capped:
                sr[SR_ACTION] = SEARCH_CAPPED
                return
        else:
            sr[SR_PHASE] = _DOWN
            sr[SR_HI], sr[SR_FHI] = x, g
        _bracket_step(sr)
    elif phase == _UP:
        if g >= 0.0:
            sr[SR_LAST] = x
            _begin_brent(sr, sr[SR_LO], sr[SR_FLO], x, g)
        elif capped:
            sr[SR_ACTION] = SEARCH_CAPPED
        else:
            sr[SR_LO], sr[SR_FLO] = x, g
            sr[SR_STEP] *= 2.0
            _bracket_step(sr)
    elif phase == _DOWN:
        if g < 0.0:
            sr[SR_LAST] = x
            _begin_brent(sr, x, g, sr[SR_HI], sr[SR_FHI])
        else:
            sr[SR_HI], sr[SR_FHI] = x, g
            sr[SR_STEP] *= 2.0
            _bracket_step(sr)
    else:
        brent_accept(sr[N_SEARCH - N_BRENT:], g)
        sr[SR_LAST] = x
        _brent_next(sr)


@njit(cache=True)
def _bracket_step(sr):
    if sr[SR_PHASE] == _UP:
        x = sr[SR_LO] + sr[SR_STEP]
        if sr[SR_CLAMP] != 0.0:
            x = min(x, sr[SR_X_MAX])
        elif x > sr[SR_X_MAX]:
            if sr[SR_LO] >= sr[SR_X_MAX]:
                sr[SR_ACTION] = SEARCH_ABOVE
                return
            # the doubled step overshoots the range: try its end before giving
            # up (a slowly rising residual has its root between the two)
            x = sr[SR_X_MAX]
    else:
        x = sr[SR_HI] - sr[SR_STEP]
        if x < sr[SR_X_MIN]:
            sr[SR_ACTION] = SEARCH_BELOW
            return
    sr[SR_ACTION] = SEARCH_EVAL
    sr[SR_X] = x


@njit(cache=True)
def _begin_brent(sr, lo, glo, hi, ghi):
    st = sr[N_SEARCH - N_BRENT:]
    brent_start(st, lo, glo, hi, ghi, st[X_TOL], st[R_TOL])
    sr[SR_PHASE] = _BRENT
    _brent_next(sr)


@njit(cache=True)
def _brent_next(sr):
    if sr[SR_PROPOSALS] >= sr[SR_MAX_PROPOSALS]:
        sr[SR_ACTION] = SEARCH_EXHAUSTED
        return
    sr[SR_PROPOSALS] += 1.0
    done, x = brent_propose(sr[N_SEARCH - N_BRENT:])
    if done:
        sr[SR_ACTION] = SEARCH_DONE if x == sr[SR_LAST] else SEARCH_FINAL
    else:
        sr[SR_ACTION] = SEARCH_EVAL
    sr[SR_X] = x
