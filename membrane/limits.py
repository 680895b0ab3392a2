"""The working range of the model and the machine's size, in one place.

Inputs outside these bounds are refused with one message naming the value,
before any compiled code runs (where a division by zero is an exception and
an overflow a silent inf). The bounds are generous: every physical
actuator lies far inside them.
"""
import math
import os

from .errors import InvalidInputError, NoEquilibriumError, UnreachableError

# Plausible sizes of a membrane actuator (assumed: the field's range with room to spare,
# from MEMS diaphragms of tens of micrometres to sheets of a metre). A value outside is
# far more likely a unit slip (a radius of 15 given in mm as m) than a real membrane.
RADIUS_RANGE = (1e-5, 1.0)  # m
THICKNESS_RANGE = (1e-6, 0.1)  # m
MODULUS_RANGE = (1e-6, 1e15)  # Pa: any solid's small-strain modulus lies inside
# Non-dimensional bounds (P = p r0 / (2 h C1), f = F / (2 h C1 r0), H = h0 / r0).
# With contact stretches up to L0_MAX = 20 the equilibrium path stays far
# below these (measured, free inflation of the clamped disc: P = 27 at
# l0 = 10.4 for the Ecoflex ratio C2/C1 = 0.62, 82 for C2/C1 = 2, growing about
# like (C2/C1) l0; no height above about 12 r0 is reached), so they refuse only
# states that cannot exist in the searched range, before a kernel overflows.
P_MAX = 1e6
F_MAX = 1e6
H_MAX = 40.0
PROFILE_POINTS_MAX = 10000  # each output point is an integrator step end (MAX_STEPS 20000)


def in_range(name: str, value, bounds, unit: str):
    """Refuse ``value`` outside ``bounds``, naming ``name`` and ``unit``."""
    lo, hi = bounds
    if not (lo <= value <= hi):
        raise InvalidInputError(f"{name} = {value!r} {unit}: outside the range this model "
                                f"computes in [{lo:g}, {hi:g}] {unit}")
    return value


def plausible(name: str, value: float, bounds: tuple[float, float], unit: str) -> float:
    """Refuse ``value`` outside the plausible ``bounds``, naming the unit (a likely slip)."""
    lo, hi = bounds
    if not (lo <= value <= hi):
        raise InvalidInputError(f"{name} = {value!r} {unit}: outside the plausible {lo:g} to "
                                f"{hi:g} {unit} of a membrane actuator (the API takes SI "
                                f"units: a value in mm given as {unit}?)")
    return value


def check_nondimensional(membrane, P: float | None = None, f: float | None = None, H=None,
                         what: str = ""):
    """Refuse values far beyond the membrane's scales.

    Refuse a pressure, load or height so far beyond the membrane's scales that no equilibrium
    with contact stretches up to 20 can hold it.
    """
    if P is not None and P > P_MAX:
        raise NoEquilibriumError(
            f"{what}: the pressure is {P:.3g} times the membrane's scale 2 h C1 / r0 = "
            f"{membrane.pressure_scale:.4g} Pa, beyond the working bound {P_MAX:g}: no "
            "equilibrium with stretches up to 20 holds it")
    if f is not None and f > F_MAX:
        raise UnreachableError(
            f"{what}: the load is {f:.3g} times the membrane's scale 2 h C1 r0 = "
            f"{membrane.force_scale:.4g} N, beyond the working bound {F_MAX:g}: no "
            "equilibrium with stretches up to 20 carries it")
    if H is not None and H > H_MAX:
        raise UnreachableError(
            f"{what}: a height of {H:.3g} clamp radii is out of reach: a membrane stretched "
            f"up to 20 times rises far less (the working bound is {H_MAX:g} r0)")


def available_memory():
    """Bytes of memory available now (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(what: str, needed_bytes):
    """Refuse, with the estimate, work that needs more memory than is available."""
    available = available_memory()
    if available is not None and needed_bytes > 0.8 * available:
        raise InvalidInputError(f"{what} needs about {_size(needed_bytes)} of memory; this "
                                f"machine has {_size(available)} available")


def _size(n) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} B"


def duration(seconds) -> str:
    """Give ``seconds`` as people read a duration."""
    if not math.isfinite(seconds):
        return "forever"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"
