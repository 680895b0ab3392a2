"""Compiled shooting for the loaded membrane (non-dimensional: docs/physics.md).

Lengths are in r0, tensions in 2 h C1, P = p r0 / (2 h C1), f = F / (2 h C1 r0).
For a contact disc of deformed radius rhoG the load is f = pi P rhoG^2, so for
given (P, f) the only unknown is the contact stretch l0: the contact law
(contact.py) gives the state at the edge of the contact region, the free
region is integrated from there to the clamp, and rho(1) = 1 is required. The
unknown is carried as delta = l0 - 1 and the free annulus as w = 1 - xG, both
computed without cancellation so that a thin annulus just above p_min keeps
its precision.

Residual R = rho(1) - 1 >= -1. A shot whose meridian folds back (curls) has too
little tension for its pressure; it is given R = -1, which has the right sign
for every search below (tension too small <=> l0 too small <=> P too large).

Every mode is one search of roots.py (bracket, then Brent) over its own
variable, with its own evaluation; each returns a status code of status.py
and leaves its root's shot in res (read in Python by membrane._results):
  solve_load       (P, f)  -> l0            load control, monotone path
  solve_load_scan  (P, f)  -> l0            paths with a limit point: the
                                            smallest-stretch stable root
  solve_pressure   (h, f)  -> (P, l0)       outer l0, inner P at fixed l0
  solve_force      (h, P)  -> (f, l0)       outer contact radius, inner l0
With the cold-start surface, the inverse modes first take Newton on both
unknowns at once from it (inverse_surface.py: two shots for most states),
and these nested searches only where that cannot be trusted or fails.
A root is accepted the same way in every mode: the search closed its bracket
(or a shot already sits at the integration's noise) and the root's residual
is resolved (:func:`converged`, or the log-height residual for the outer
searches).

This module gathers them; each lives in the module of what it does:
shot.py (one shot, the shared search pieces and first guesses),
load_control.py, pressure_control.py (the inverse mode), force_control.py
(displacement control), heavy_loads.py (past the path's first turning
point), and layout.py (the arrays' named slots).
"""
from .equations import PROBLEM_MEMBRANE, PROBLEM_MEMBRANE_FOLDING
from .force_control import (NEWTON_FD, NEWTON_ITERS, solve_force, solve_force_by_radius,
                            solve_force_newton, solve_load_any)
from .heavy_loads import (HUMP_BAND, N_CONTACT_SCAN, V_SCAN_HI, V_SCAN_LO, Y_LOAD_MAX, free_path,
                          golden_path_extreme, path_is_monotone, path_pressure, sample_path,
                          solve_force_by_load, solve_force_by_load_control, solve_load_by_contact)
from .layout import (N_RESULT, N_SOLVE_STATS, R_DELTA, R_FIRST_MAX, R_HEIGHT, R_INNER, R_L1_END,
                     R_N_ROOTS, R_OMR, R_P, R_PEAK_P, R_RESIDUAL, R_RHOG, R_SHOT_STATUS,
                     R_THETA_END, R_VOLUME, R_W, R_XG, ST_FEV, ST_INTEGRATIONS, ST_ITERATIONS,
                     ST_RK_ACCEPTED, ST_RK_REJECTED)
from .load_control import (HUMP_STEP, crossings, first_maximum, march_below, pressure_guess,
                           pressure_shot, pressure_variable, run_load_search, scan_pressure,
                           solve_load, solve_load_below, solve_load_scan,
                           solve_pressure_at_stretch, top_residual, valley_roots)
from .pressure_control import (Z_MIN, load_control_residual, log_height_resolved, solve_pressure,
                               solve_pressure_from_python,
                               solve_pressure_by_contact, solve_pressure_by_load,
                               solve_pressure_by_stretch, stretch_at_contact)
from .shot import (ATOL_ANGLE, BRENT_MAX, BRENT_RTOL, DELTA_MIN, E_MIN, GOLDEN_ITERS, GUESS,
                   GUESS_LOG_P_HI, GUESS_LOG_P_LO, L0_MAX, LOG_DELTA_MAX, LOG_DELTA_MIN,
                   LOG_E_MIN, N_SCAN, RESIDUAL_FACTOR, RESIDUAL_STOP, ROOT_XTOL, SCAN_DELTA_LO,
                   STEP_COLD, STEP_WARM, UNREACHABLE_RESIDUAL, V_MAX, converged, copy_into,
                   finish, height_stretch_guess, residual_scale, settled, settled_at, shoot,
                   shoot_to, start, stretch_guess)

__all__ = ["PROBLEM_MEMBRANE", "PROBLEM_MEMBRANE_FOLDING", "NEWTON_FD", "NEWTON_ITERS",
           "solve_force", "solve_force_by_radius", "solve_force_newton", "solve_load_any",
           "HUMP_BAND", "N_CONTACT_SCAN", "V_SCAN_HI", "V_SCAN_LO", "Y_LOAD_MAX", "free_path",
           "golden_path_extreme", "path_is_monotone", "path_pressure", "sample_path",
           "solve_force_by_load", "solve_force_by_load_control", "solve_load_by_contact",
           "N_RESULT", "N_SOLVE_STATS", "R_DELTA", "R_FIRST_MAX", "R_HEIGHT", "R_INNER",
           "R_L1_END", "R_N_ROOTS", "R_OMR", "R_P", "R_PEAK_P", "R_RESIDUAL", "R_RHOG",
           "R_SHOT_STATUS", "R_THETA_END", "R_VOLUME", "R_W", "R_XG", "ST_FEV", "ST_INTEGRATIONS",
           "ST_ITERATIONS", "ST_RK_ACCEPTED", "ST_RK_REJECTED", "HUMP_STEP", "crossings",
           "first_maximum", "march_below", "pressure_guess", "pressure_shot", "pressure_variable",
           "run_load_search", "scan_pressure", "solve_load", "solve_load_below",
           "solve_load_scan", "solve_pressure_at_stretch", "top_residual", "valley_roots",
           "Z_MIN", "load_control_residual", "log_height_resolved", "solve_pressure",
           "solve_pressure_from_python",
           "solve_pressure_by_contact", "solve_pressure_by_load", "solve_pressure_by_stretch",
           "stretch_at_contact", "ATOL_ANGLE", "BRENT_MAX", "BRENT_RTOL", "DELTA_MIN", "E_MIN",
           "GOLDEN_ITERS", "GUESS", "GUESS_LOG_P_HI", "GUESS_LOG_P_LO", "L0_MAX", "LOG_DELTA_MAX",
           "LOG_DELTA_MIN", "LOG_E_MIN", "N_SCAN", "RESIDUAL_FACTOR", "RESIDUAL_STOP",
           "ROOT_XTOL", "SCAN_DELTA_LO", "STEP_COLD", "STEP_WARM", "UNREACHABLE_RESIDUAL",
           "V_MAX", "converged", "copy_into", "finish", "height_stretch_guess", "residual_scale",
           "settled", "settled_at", "shoot", "shoot_to", "start", "stretch_guess"]
