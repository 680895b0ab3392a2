"""Time per solve: the numba shooting against the ordinary Python route.

The baseline is what one would write with scipy: the same equations (angle
form, issue 2) integrated by scipy.integrate.solve_ivp (RK45) inside
scipy.optimize.brentq on the contact stretch, nested for the inverse modes.
Equal accuracy: at the same rtol scipy's answer is a little more accurate
(its state and tolerances differ), so it is given the loosest rtol (from 1x
to 8x ours) whose error against an rtol = 1e-13 reference is still no larger
than ours; both errors are printed. Both routes run in the same process, so
the ratios do not depend on how loaded this shared machine is.

Then the working range of issue 16 (300 random states): integrations and
time per cold and per warm load-control solve, with the cold-start surface
and with the bracketed search alone, against the tighter scipy route that
issue names, with every route's largest h0 error.

    python benchmarks/solve.py            # about two minutes
    python benchmarks/solve.py --quick    # fewer repetitions

Then the inverse modes over issue 40's working range (40 states): integrations per cold
solve by Newton from the cold-start surface and by the nested searches, time against the
scipy route (nested brentq).

Then force_for along a path, as a replay's plant asks it tick after tick (ForceTrack,
starting each tick from the surface's error extrapolated), on a smooth path and on a noisy
one, against force_for warm from the last tick: integrations and time a tick.

Then Mooney-Rivlin's shot as the default's named tuple against the same law as a plain array
(the shared compile of the searches every other pairing runs, whose integrator is the law's
own chosen by id once an integration: what that choice costs a shot).

Then one row per material law: each law fitted (membrane.applications.fitting, relative
weighting) to the uniaxial and equibiaxial curves of the paper's Ecoflex
00-50 Mooney-Rivlin constants up to stretch 3 (the same silicone in each
law's form), timed over nine working-range states (p 4, 8, 12 kPa x F 0.2,
1, 2 N) in each mode, as a ratio to Mooney-Rivlin on the same states; and the shot alone
(the compiled kernel at each state's converged unknowns, no Python between shots), time a
shot and an RK step as a ratio to Mooney-Rivlin's.
"""
import argparse
import math
import os
import platform
import sys
import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from membrane import DEFAULT_RTOL, Membrane, MembraneError, MooneyRivlin, cold_start  # noqa: E402
from membrane.errors import MembraneWarning  # noqa: E402
from membrane.applications.fitting import fit, nominal_stress  # noqa: E402
from _timing import per_call  # noqa: E402

X_POLE = 1e-5


# ------------------------------------------------------ the scipy route
def _t1(l1, l2, a):
    return (l1 / l2 - 1 / (l1 ** 3 * l2 ** 3)) * (1 + a * l2 ** 2)


def _rhs(x, y, P, a):
    l1, l2, th, _, _ = y
    t1, t2 = _t1(l1, l2, a), _t1(l2, l1, a)
    inv = 1 / (l1 ** 3 * l2 ** 3)
    d1 = (1 / l2 + 3 * inv / l1) * (1 + a * l2 ** 2)
    d2 = (-l1 / l2 ** 2 + 3 * inv / l2) * (1 + a * l2 ** 2) + (l1 / l2 - inv) * 2 * a * l2
    rho = x * l2
    dl2 = (l1 * math.cos(th) - l2) / x
    dl1 = ((t2 - t1) * l1 * math.cos(th) / rho - d2 * dl2) / d1
    dth = l1 * (P - t2 * math.sin(th) / rho) / t1
    s = l1 * math.sin(th)
    return [dl1, dl2, dth, s, math.pi * rho * rho * s]


def _curled(x, y, P, a):
    return min(math.pi - y[2], y[1], y[0] - 1.0)


_curled.terminal = True


def scipy_shot(l0, P, rho_g, a, rtol, atol=None):
    xg = rho_g / l0
    if xg >= X_POLE:
        x0, th0 = xg, 0.0
    else:
        x0 = X_POLE
        th0 = math.asin(min(1.0, P * l0 * (x0 ** 2 - xg ** 2) / (2 * x0 * _t1(l0, l0, a))))
    sol = solve_ivp(_rhs, (x0, 1.0), [l0, l0, th0, 0.0, 0.0], method="RK45", args=(P, a),
                    rtol=rtol, atol=rtol * 1e-3 if atol is None else atol, events=_curled)
    if sol.status != 0:
        return -1.0, math.nan
    return sol.y[1, -1] - 1.0, sol.y[3, -1]


def scipy_load(P, f, a, rtol, atol=None, xtol=1e-13, raise_lo=False):
    """l0 and h0 by brentq on l0 over [1 + 1e-6, hi], hi from 1.5 expanding
    by 1.5 until the residual is positive; raise_lo: a hi that fell short
    becomes the low end (a narrower bracket, one or two fewer shots)."""
    rho_g = math.sqrt(f / (math.pi * P)) if f > 0 else 0.0
    lo = max(1.0, rho_g) + 1e-6
    hi = 1.5
    while scipy_shot(hi, P, rho_g, a, rtol, atol)[0] < 0:
        lo, hi = (hi if raise_lo else lo), hi * 1.5
    l0 = brentq(lambda l: scipy_shot(l, P, rho_g, a, rtol, atol)[0], lo, hi, xtol=xtol)
    return l0, scipy_shot(l0, P, rho_g, a, rtol, atol)[1]


def scipy_pressure_at_stretch(l0, f, a, rtol):
    def resid(P):
        rho_g = math.sqrt(f / (math.pi * P)) if f > 0 else 0.0
        return scipy_shot(l0, P, rho_g, a, rtol)[0]
    lo = f / (math.pi * l0 ** 2) * (1 + 1e-9) if f > 0 else 1e-6
    hi = 2 * lo + 1.0
    while resid(hi) > 0:
        hi *= 2
    P = brentq(resid, lo, hi, xtol=1e-13)
    rho_g = math.sqrt(f / (math.pi * P)) if f > 0 else 0.0
    return P, scipy_shot(l0, P, rho_g, a, rtol)[1]


def scipy_pressure_for(H, f, a, rtol):
    l0 = brentq(lambda l: scipy_pressure_at_stretch(l, f, a, rtol)[1] - H, 1.0 + 1e-4, 4.0,
                xtol=1e-13)
    return scipy_pressure_at_stretch(l0, f, a, rtol)[0]


def scipy_force_for(H, P, a, rtol):
    def resid(rho_g):
        return scipy_load(P, math.pi * P * rho_g ** 2, a, rtol)[1] - H
    rho_g = brentq(resid, 1e-3, 1.0 - 1e-3, xtol=1e-13)
    return math.pi * P * rho_g ** 2


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    # a state's validity warnings (a thick sheet's narrow ring) are the model's answer, not
    # the timing's: one line a state and mode buried the tables
    warnings.filterwarnings("ignore", category=MembraneWarning)
    reps = 20 if args.quick else 200
    m = Membrane()
    m.prepare_cold_start()  # built once here, not in the middle of a timing
    ref = Membrane(rtol=1e-13)
    a = m.material.ratio
    rtol = DEFAULT_RTOL
    p, F = 6e3, 1.0
    P, f = p / m.pressure_scale, F / m.force_scale
    eq = m.solve(p, F)
    h = eq.height
    near = m.solve(p * 1.01, F)  # the neighbour a continuation would start from
    near_h = m.pressure_for(h * 1.01, F)
    near_f = m.force_for(h * 1.01, p)
    h_ref = ref.solve(p, F).height
    p_ref = ref.pressure_for(h, F).pressure
    f_ref = ref.force_for(h, p).force

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; case p = {p / 1e3:g} kPa, F = {F:g} N, "
          f"h0 = {h * 1e3:.4f} mm; numba RK45 rtol = {rtol:g} (the default)")
    e_load = abs(eq.height / h_ref - 1)
    e_pres = abs(m.pressure_for(h, F).pressure / p_ref - 1)
    e_force = abs(m.force_for(h, p).force / f_ref - 1)
    sp_rtol = rtol
    for factor in (8.0, 4.0, 2.0, 1.0):  # loosest scipy rtol as accurate as ours
        if abs(scipy_load(P, f, a, rtol * factor)[1] * m.radius / h_ref - 1) <= e_load:
            sp_rtol = rtol * factor
            break
    rows = []
    t_sp = per_call(lambda: scipy_load(P, f, a, sp_rtol), 2 if args.quick else 5)
    sp_h = scipy_load(P, f, a, sp_rtol)[1] * m.radius
    rows.append(("solve (load control)", per_call(lambda: m.solve(p, F), reps),
                 per_call(lambda: m.solve(p, F, guess=near), reps), t_sp,
                 e_load, abs(sp_h / h_ref - 1)))
    t_sp = per_call(lambda: scipy_pressure_for(h / m.radius, f, a, sp_rtol), 1)
    sp_p = scipy_pressure_for(h / m.radius, f, a, sp_rtol) * m.pressure_scale
    rows.append(("pressure_for (h, F)", per_call(lambda: m.pressure_for(h, F), reps // 4),
                 per_call(lambda: m.pressure_for(h, F, guess=near_h), reps // 4), t_sp,
                 e_pres, abs(sp_p / p_ref - 1)))
    t_sp = per_call(lambda: scipy_force_for(h / m.radius, P, a, sp_rtol), 1)
    sp_f = scipy_force_for(h / m.radius, P, a, sp_rtol) * m.force_scale
    rows.append(("force_for (h, p)", per_call(lambda: m.force_for(h, p), reps // 4),
                 per_call(lambda: m.force_for(h, p, guess=near_f), reps // 4), t_sp,
                 e_force, abs(sp_f / f_ref - 1)))
    print(f"scipy route at rtol = {sp_rtol:g} (the loosest as accurate as ours in h0)")
    print(f"{'mode':22s} {'numba cold':>11s} {'numba warm':>11s} {'scipy':>10s} "
          f"{'ratio cold':>10s} {'ratio warm':>10s} {'err numba':>10s} {'err scipy':>10s}")
    for name, cold, warm, sp, e_nb, e_sp in rows:
        print(f"{name:22s} {cold * 1e3:9.3f}ms {warm * 1e3:9.3f}ms {sp * 1e3:8.1f}ms "
              f"{sp / cold:9.0f}x {sp / warm:9.0f}x {e_nb:10.1e} {e_sp:10.1e}")
    one = per_call(lambda: m.solve(p, F, guess=near), reps)
    print(f"forward solve (warm-started load control): {one * 1e6:.0f} us")
    working_range(args.quick)
    inverse_modes(args.quick)
    shared_compile_cost()
    law_rows(max(reps // 20, 2))


# ------------------------------------------- the working range (issue 16)
# the scipy route issue 16 names: tighter than the equal-accuracy one above
ISSUE_SCIPY = {"rtol": 1e-8, "atol": 1e-10, "xtol": 1e-12}
WARM_STEP = 1e-3  # a warm solve starts from the state 0.1 % lower in pressure


def _route(m, states, near, refs, reps):
    """Mean integrations, mean seconds and largest relative h0 error (against
    refs) of cold and of warm solves over the states."""
    cold = [m.solve(p, F) for p, F in states]
    warm = [m.solve(p, F, guess=g) for (p, F), g in zip(states, near)]
    t_cold = per_call(lambda: [m.solve(p, F) for p, F in states], reps) / len(states)
    t_warm = per_call(lambda: [m.solve(p, F, guess=g) for (p, F), g in zip(states, near)],
                      reps) / len(states)
    err = lambda eqs: max(abs(e.height / r - 1) for e, r in zip(eqs, refs))  # noqa: E731
    return ({"it": np.mean([e.integrations for e in cold]), "t": t_cold, "err": err(cold)},
            {"it": np.mean([e.integrations for e in warm]), "t": t_warm, "err": err(warm)})


def working_range(quick):
    """Integrations and time per load-control solve over the working range,
    cold and warm, with the cold-start surface and without (the bracketed
    search), against issue 16's scipy route on the same states."""
    m = Membrane()
    n = 60 if quick else 300
    states = cold_start.working_states(m, n)
    near = [m.solve(p * (1 - WARM_STEP), F) for p, F in states]
    ref = Membrane(rtol=1e-13)
    refs = [ref.solve(p, F).height for p, F in states]
    reps = 1 if quick else 3
    with cold_start.disabled():
        old = _route(m, states, near, refs, reps)
    t = per_call(lambda: cold_start.build_for(m), 1, 1)
    m.prepare_cold_start()
    new = _route(m, states, near, refs, reps)
    a = m.material.ratio
    sub = states  # the same states: the ratio is of like with like

    def scipy_pass(raise_lo):
        """(seconds per solve, largest h0 error): one pass over the states
        (about 5 s; a pass averages the machine's noise over 300 solves)"""
        t = time.perf_counter()
        hs = [scipy_load(p / m.pressure_scale, F / m.force_scale, a, raise_lo=raise_lo,
                         **ISSUE_SCIPY)[1] * m.radius for p, F in sub]
        t = (time.perf_counter() - t) / len(sub)
        return t, max(abs(h / r - 1) for h, r in zip(hs, refs))
    (t_sp, e_sp), (t_sp_narrow, _) = scipy_pass(False), scipy_pass(True)
    print(f"\nworking range: {n} states, F log-uniform 0.05-4 N, p uniform (p_min, 15 kPa]; "
          f"warm = from the state {WARM_STEP:.1%} lower in pressure; h0 error against rtol "
          f"1e-13. scipy route (issue 16): solve_ivp RK45 rtol {ISSUE_SCIPY['rtol']:g} atol "
          f"{ISSUE_SCIPY['atol']:g}, brentq xtol {ISSUE_SCIPY['xtol']:g} from l0 = 1.5 "
          f"expanding, on the same states: {t_sp * 1e3:.1f} ms per solve, h0 error up "
          f"to {e_sp:.1e}")
    print(f"cold-start surface: built in {t:.2f} s (once per material and process; the "
          "default material's is shipped)")
    print(f"(with the low end raised as the bracket expands, scipy takes "
          f"{t_sp_narrow * 1e3:.1f} ms: the last column)")
    print(f"{'route':28s} {'integrations':>12s} {'per solve':>10s} {'vs scipy':>9s} "
          f"{'h0 error':>9s} {'vs narrower':>11s}")
    for name, (c, w) in (("bracketed (no surface)", old), ("cold-start surface", new)):
        for kind, r in (("cold", c), ("warm", w)):
            print(f"{name + ', ' + kind:28s} {r['it']:12.2f} {r['t'] * 1e6:8.0f}us "
                  f"{t_sp / r['t']:8.0f}x {r['err']:9.1e} {t_sp_narrow / r['t']:10.0f}x")
    saved = old[0]["t"] - new[0]["t"]
    if saved > 0:
        print(f"the surface pays for its build after {t / saved:.0f} cold solves")


# ------------------------------------------- the inverse modes (issue 40)
def inverse_states(n=40, seed=40):
    """Issue 40's working range: h0 uniform on 3-20 mm, F log-uniform on 0.05-3 N."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(3e-3, 20e-3), math.exp(rng.uniform(math.log(0.05), math.log(3.0))))
            for _ in range(n)]


def _inverse_route(m, states, reps):
    """Integrations (median, mean, max) and seconds per call of both inverse modes, cold."""
    pf = [m.pressure_for(h, F, warn=False) for h, F in states]
    ff = [m.force_for(h, e.pressure, warn=False) for (h, _), e in zip(states, pf)]
    t_p = per_call(lambda: [m.pressure_for(h, F, warn=False) for h, F in states], reps) / len(states)
    t_f = per_call(lambda: [m.force_for(h, e.pressure, warn=False) for (h, _), e in zip(states, pf)],
                   reps) / len(states)

    def counts(eqs):
        its = [e.integrations for e in eqs]
        return np.median(its), np.mean(its), max(its)
    return {"pressure_for": (counts(pf), t_p, pf), "force_for": (counts(ff), t_f, ff)}


def inverse_modes(quick):
    """Integrations and time per cold inverse solve over issue 40's working range: Newton on
    both unknowns from the cold-start surface against the nested searches it replaces (the
    same code with no surface) and against the scipy route (nested brentq) on a subset;
    with the largest difference between the two routes' answers."""
    m = Membrane()
    states = inverse_states()
    reps = 1 if quick else 3
    with cold_start.disabled():
        nested = _inverse_route(m, states, reps)
    newton = _inverse_route(m, states, reps)
    a = m.material.ratio
    sub = states[:2 if quick else 5]
    t0 = time.perf_counter()
    for h, F in sub:
        scipy_pressure_for(h / m.radius, F / m.force_scale, a, DEFAULT_RTOL)
    t_sp_p = (time.perf_counter() - t0) / len(sub)
    t0 = time.perf_counter()
    for (h, _), e in zip(sub, newton["pressure_for"][2]):
        scipy_force_for(h / m.radius, e.pressure / m.pressure_scale, a, DEFAULT_RTOL)
    t_sp_f = (time.perf_counter() - t0) / len(sub)
    print(f"\ninverse modes, cold, over {len(states)} states (h0 3-20 mm, F 0.05-3 N; "
          f"force_for at the pressure pressure_for found); scipy (solve_ivp RK45 inside "
          f"nested brentq, rtol {DEFAULT_RTOL:g}) on {len(sub)} of them")
    print(f"{'mode':14s} {'route':24s} {'integrations med/mean/max':>26s} {'per solve':>10s} "
          f"{'vs scipy':>9s}")
    for mode, t_sp in (("pressure_for", t_sp_p), ("force_for", t_sp_f)):
        for name, route in (("nested searches", nested), ("surface Newton", newton)):
            (med, mean, top), t, _ = route[mode]
            print(f"{mode:14s} {name:24s} {med:10.1f} {mean:7.2f} {top:6d} {t * 1e6:8.0f}us "
                  f"{t_sp / t:8.0f}x")
    worst = max(abs(x.pressure / y.pressure - 1) for x, y in
                zip(nested["pressure_for"][2], newton["pressure_for"][2]))
    print(f"largest relative pressure difference between the routes: {worst:.1e}")
    beyond_range(m)
    along_a_path(m, quick)


def along_a_path(m, quick):
    """force_for tick after tick as a replay's plant asks it (membrane.tracking.ForceTrack),
    against force_for warm from the last tick's state (the plant before ForceTrack), on a
    smooth path (the plate through 5-15 mm and back, the pressure about what holds 1 N) and
    on the same path with 30 Pa of supply noise a tick (exp2_paper's): integrations a tick,
    time a tick and that time over one integration's, measured here."""
    from membrane._results import buffers
    from membrane.kernels import shooting as K
    from membrane.tracking import ForceTrack
    n = 1000 if quick else 4000
    t = np.linspace(0.0, 1.0, n)
    h = 10e-3 - 5e-3 * np.cos(2 * np.pi * t)
    # the pressure that holds 1 N there, 2 % off and lagging as a regulator's would
    lag = np.roll(h, n // 50)
    smooth = np.array([m.pressure_for(float(x), 1.0, warn=False).pressure for x in lag]) * (
        1.0 + 0.02 * np.sin(2 * np.pi * t))
    noisy = smooth + np.random.default_rng(24).normal(0.0, 30.0, n)
    eq = m.force_for(float(h[n // 2]), float(smooth[n // 2]))
    stats, res = buffers()
    shot = (*eq.shot, m.kernels.mat, m.kernels.contact, m.rtol, stats, res, K.PROBLEM_MEMBRANE)
    one = per_call(lambda: K.shoot(*shot), 200)
    print(f"\nforce_for along a path of {n} ticks; one integration {one * 1e6:.1f} us")
    print(f"{'path':8s} {'route':34s} {'integrations/tick':>17s} {'per tick':>9s} "
          f"{'/ integration':>13s}")
    for name, ps in (("smooth", smooth), ("noisy", noisy)):
        guess, warm_its = None, 0
        t0 = time.process_time()
        for hk, pk in zip(h, ps):
            guess = m.force_for(float(hk), float(pk), guess=guess, warn=False)
            warm_its += guess.integrations
        t_warm = (time.process_time() - t0) / n
        track = ForceTrack(m)
        t0 = time.process_time()
        for hk, pk in zip(h, ps):
            track.force(float(hk), float(pk))
        t_track = (time.process_time() - t0) / n
        track_its = track._stats[K.ST_INTEGRATIONS] / max(track.fast_ticks, 1)
        kernel_route = f"ForceTrack ({track.fast_ticks} kernel ticks)"
        for route, its, per in (("force_for, warm from the last tick", warm_its / n, t_warm),
                                (kernel_route, track_its, t_track)):
            print(f"{name:8s} {route:34s} {its:17.2f} {per * 1e6:7.1f}us {per / one:13.2f}")


def beyond_range(m):
    """pressure_for by both routes on a grid beyond the working range (heights 0.3-30 mm,
    loads 0 to 9 N): the largest difference in the log variables, and where the routes
    differ by more than twice the root tolerance, the Newton step from each answer's own
    shot (how far each lies from its root)."""
    from membrane._results import buffers
    from membrane.kernels import inverse_surface as inv
    from membrane.kernels.shot import ROOT_XTOL
    surf = cold_start.surface_for(m._key, m._make_surface)

    def logs(e):
        P, d, rg, omr = e.shot
        return np.array([math.log(P), math.log(d), math.log(omr)])

    def step(e, F, h):
        stats, res = buffers()
        return inv.step_from_state(surf, inv.MODE_PRESSURE, F / m.force_scale, h / m.radius,
                                   *e.shot, m.kernels.mat, m.kernels.contact, m.rtol, stats,
                                   res)
    n, worst, apart = 0, 0.0, []
    for h in (0.3e-3, 0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3, 20e-3, 25e-3, 30e-3):
        for F in (0.0, 1e-6, 1e-3, 0.05, 1.0, 5.0, 9.0):
            try:
                new = m.pressure_for(h, F, warn=False)
                with cold_start.disabled():
                    old = m.pressure_for(h, F, warn=False)
            except MembraneError:
                continue
            n += 1
            d = float(np.abs(logs(new) - logs(old)).max())
            worst = max(worst, d)
            if d > 2 * ROOT_XTOL * m.rtol:
                apart.append((h, F, d, step(new, F, h), step(old, F, h)))
    print(f"beyond the working range, {n} states: largest log-variable difference {worst:.1e}; "
          f"{len(apart)} differ by more than {2 * ROOT_XTOL * m.rtol:.0e}:")
    for h, F, d, s_new, s_old in apart:
        print(f"  h0 {h * 1e3:g} mm, F {F:g} N: {d:.1e} apart; Newton step from the surface "
              f"route's answer {s_new:.1e}, from the nested searches' {s_old:.1e}")


LAW_STATES = [(p, F) for p in (4e3, 8e3, 12e3) for F in (0.2, 1.0, 2.0)]


def ecoflex_in_each_law():
    """{law: material} fitted to the Ecoflex 00-50 Mooney-Rivlin curves."""
    stretch = np.linspace(1.01, 3.0, 60)
    mr = MooneyRivlin()
    data = [(k, {"stretch": stretch, "stress_pa": nominal_stress(mr, k, stretch)})
            for k in ("uniaxial", "equibiaxial")]
    out = {"mooney-rivlin": mr}
    for law, terms in (("gent", 1), ("yeoh", 1), ("ogden", 2)):
        out[law] = fit(law, data, terms=terms).material
    return out


def _mode_times(m, reps):
    """Mean seconds per solve over LAW_STATES in each mode (cold, and load
    control warm from a state 1 % away), and the mean integrations."""
    m.prepare_cold_start()
    states = []
    for p, F in LAW_STATES:
        eq = m.solve(p, F)
        states.append((p, F, eq, m.solve(p * 1.01, F)))
    calls = {
        "solve": [lambda p=p, F=F: m.solve(p, F) for p, F, _, _ in states],
        "solve warm": [lambda p=p, F=F, g=g: m.solve(p, F, guess=g) for p, F, _, g in states],
        "pressure_for": [lambda eq=eq, F=F: m.pressure_for(eq.height, F)
                         for _, F, eq, _ in states],
        "force_for": [lambda eq=eq, p=p: m.force_for(eq.height, p) for p, _, eq, _ in states],
    }
    times = {k: sum(per_call(c, reps) for c in cs) / len(cs) for k, cs in calls.items()}
    its = {k: sum(c().integrations for c in cs) / len(cs) for k, cs in calls.items()}
    return times, its


def _shot_at(m, h, F, mat=None, contact=None):
    """(shot, RK steps a shot): one shot of m's kernels (or of mat, contact given) at the
    converged unknowns of pressure_for(h, F), as a call with no Python around the kernel."""
    from membrane.kernels import shooting as K
    P, delta, rho_g, omr = m.pressure_for(h, F).shot
    mat = m.kernels.mat if mat is None else mat
    contact = m.kernels.contact if contact is None else contact
    stats, res = np.zeros(K.N_SOLVE_STATS), np.zeros(K.N_RESULT)
    args = (P, delta, rho_g, omr, mat, contact, m.rtol, stats, res, K.PROBLEM_MEMBRANE)

    def shot():
        K.shoot(*args)
    shot()
    return shot, stats[K.ST_RK_ACCEPTED] / stats[K.ST_INTEGRATIONS]


def _best_times(shots, repeats=200, rounds=5):
    """Seconds a call of each of ``shots``, timed in alternate rounds (the best of each)."""
    import time
    best = [float("inf")] * len(shots)
    for _ in range(rounds):
        for i, shot in enumerate(shots):
            t = time.perf_counter()
            for _ in range(repeats):
                shot()
            best[i] = min(best[i], (time.perf_counter() - t) / repeats)
    return best


def shared_compile_cost():
    """One shot at the same state by the default pairing's named tuple and by the same law as
    a plain array (the shared compile every other law and every friction law runs on, its
    integrator chosen by the law's id): the ratio of their times is what that choice costs."""
    from membrane.kernels import integrator
    m = Membrane()
    array = np.asarray(m.kernels.mat, float)
    integrator.ensure(array)
    tuple_shot, _ = _shot_at(m, 0.010, 1.0)
    array_shot, _ = _shot_at(m, 0.010, 1.0, array, np.asarray(m.kernels.contact, float))
    named, plain = _best_times([tuple_shot, array_shot], repeats=1000)
    print(f"\nMooney-Rivlin, one shot at h0 = 10 mm, F = 1 N: {named * 1e6:.1f} us as the "
          f"default's named tuple, {plain * 1e6:.1f} us as a plain array (the shared compile, "
          f"the law's integrator by id): {plain / named:.2f}x")


def law_rows(reps):
    """Per law: time per solve in each mode as a ratio to Mooney-Rivlin on the
    same states, with integrations per solve; and the kernel's own cost, time
    per integration of a cold load-control solve against Mooney-Rivlin's
    (what the law's tension costs, apart from how many shots its physics
    needs: a path that turns under the load makes load control scan it)."""
    mats = ecoflex_in_each_law()
    base_membrane = Membrane()
    base, base_its = _mode_times(base_membrane, reps)
    print("\nper law (each fitted to Ecoflex 00-50's Mooney-Rivlin curves; mean over 9 "
          "working-range states; ratio to Mooney-Rivlin in this run; integrations per solve)")
    modes = list(base)
    print(f"{'law':15s} " + " ".join(f"{k:>18s}" for k in modes)
          + f" {'per integration':>16s} {'a shot':>7s} {'a step':>7s}  material")
    for law, mat in mats.items():
        try:
            times, its = _mode_times(Membrane(material=mat), reps)
        except MembraneError as exc:
            print(f"{law:15s} failed: {exc}")
            continue
        cells = " ".join(f"{times[k] / base[k]:7.2f}x ({its[k]:5.1f} it)" for k in modes)
        kernel = (times["solve"] / its["solve"]) / (base["solve"] / base_its["solve"])
        shot, step = _shot_ratios(Membrane(material=mat), base_membrane)
        print(f"{law:15s} {cells} {kernel:15.2f}x {shot:6.2f}x {step:6.2f}x  {mat.spec()}")


def _shot_ratios(m, base):
    """A shot's time and an RK step's, m's law against base's (Mooney-Rivlin's): the kernel
    alone at each of three working-range states' converged unknowns, the two laws' shots
    timed in alternate rounds (best of each), the ratios' mean."""
    shot_ratios, step_ratios = [], []
    for h, F in ((0.010, 1.0), (0.008, 2.0), (0.012, 0.5)):
        (law_shot, law_steps), (base_shot, base_steps) = _shot_at(m, h, F), _shot_at(base, h, F)
        law_time, base_time = _best_times([law_shot, base_shot])
        shot_ratios.append(law_time / base_time)
        step_ratios.append(shot_ratios[-1] * base_steps / law_steps)
    return float(np.mean(shot_ratios)), float(np.mean(step_ratios))


if __name__ == "__main__":
    main()
