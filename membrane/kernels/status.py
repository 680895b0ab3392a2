"""The one vocabulary of outcomes that compiled kernels hand to Python.

Every solve mode, every table node and every shot reports one of these
codes; the Python wrappers (membrane.model, membrane.tables) turn them into
exceptions or table statuses. (The integrator's own step codes in rk45 and
the right-hand side's stop codes in equations stay inside the shot.)
"""

OK = 0
NO_EQUILIBRIUM = 1  # no root up to the largest stretch searched
UNRESOLVED = 2  # the root lies below what double precision resolves
INTEGRATION_FAILED = 3  # a shot or an inner solve could not be completed
NOT_CONVERGED = 4  # the search stopped without a resolved root
NO_CONTACT = 5  # force_for: the free membrane stays below the plate
NOT_LIFTED = 6  # a table node at or below p_min: the flat state
CURLED = 7  # a shot whose meridian folds back (too little tension for its pressure)
UNKNOWN_LAW = 8  # a material or contact law id the kernels do not know

NAMES = {
    OK: "ok", NO_EQUILIBRIUM: "no equilibrium", UNRESOLVED: "unresolved",
    INTEGRATION_FAILED: "integration failed", NOT_CONVERGED: "not converged",
    NO_CONTACT: "no contact", NOT_LIFTED: "not lifted", CURLED: "curled",
    UNKNOWN_LAW: "unknown law",
}
