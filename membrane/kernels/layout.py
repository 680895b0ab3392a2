"""The compiled kernels' array layouts, named in one place.

A kernel takes and fills plain float arrays (numba's fastest argument); the
slots of each are named here and nowhere else: a solve's statistics (ST_*),
its result (R_*, read in Python by membrane._results), the integrator's
counts (STATS_*), the membrane state (Y_*) and parameters (P_*) of the
equations, and a table node's outputs (O_*). (The cold-start surface's
layout is its file format's: it lives with it, in kernels/cold_start.py.)
"""
# solver statistics
ST_ITERATIONS = 0
ST_INTEGRATIONS = 1
ST_RK_ACCEPTED = 2
ST_RK_REJECTED = 3
ST_FEV = 4
N_SOLVE_STATS = 5

# result layout (the state of the last shot, plus search information); Python
# reads it through membrane._results, never by these indices
R_RESIDUAL = 0
R_HEIGHT = 1
R_VOLUME = 2
R_THETA_END = 3
R_L1_END = 4
R_P = 5
R_DELTA = 6
R_RHOG = 7
R_OMR = 8  # 1 - rhoG
R_XG = 9
R_W = 10  # 1 - xG
R_PEAK_P = 11  # limit-point scan: largest P found on the equilibrium path
R_N_ROOTS = 12  # limit-point scan: equilibria found at this pressure
R_INNER = 13  # inner log variable of the last solve (warm start for the next)
R_SHOT_STATUS = 14
R_FIRST_MAX = 15  # limit-point scan: the path's first local maximum of P (-1: none seen)
R_OFFSET_U = 16  # inverse modes from the surface: the root's (u, z) less the surface's own,
R_OFFSET_Z = 17  # for a caller to start the next, nearby target from
N_RESULT = 18

# membrane parameter layout
P_PRESSURE = 0
P_CONTACT_X = 1  # xG, reference contact radius / r0

P_SLIDING_MU = 1  # the disc problem's s mu: the friction coefficient, signed by the sliding

# membrane state layout
Y_E1 = 0
Y_DISP = 1
Y_THETA = 2
Y_HEIGHT = 3
Y_VOLUME = 4
N_STATE = 5

# the integrator's counts (rk45.integrate's stats)
STATS_ACCEPTED = 0
STATS_REJECTED = 1
STATS_FEV = 2
STATS_STOP_CODE = 3
N_STATS = 4

# a table node's outputs (non-dimensional; kernels/tables.py)
O_PRESSURE = 0
O_DELTA = 1
O_XG = 2
O_RHOG = 3
O_VOLUME = 4
O_HEIGHT = 5
O_SHOTS = 6
N_OUT = 7
