"""What a solve returns: an :class:`Equilibrium`, its shape and its profile."""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from ._results import buffers, read_shot
from .errors import InvalidInputError, SolverError
from .kernels import shooting
from .kernels import status
from .kernels import contact as contact_kernels
from .kernels import materials
from .kernels.as_python import as_python
from .kernels.contact import X_POLE
from .kernels.layout import N_STATE, N_STATS, Y_DISP, Y_E1, Y_HEIGHT, Y_THETA
from .limits import PROFILE_POINTS_MAX
from .validity import warnings_for

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes

# A profile's contact edge, its disc and its tensions, read once per state, as Python: compiled
# from Python they cost a design about 0.8 s of compile for microseconds of arithmetic
# (kernels/as_python.py). The sliding disc's own integration stays compiled.
edge_state = as_python(contact_kernels.edge_state_by_id, keep=(contact_kernels.friction_disc,))
disc_profile = as_python(contact_kernels.disc_profile, keep=(contact_kernels.friction_disc,))
tension = as_python(materials.tension)


@dataclass(frozen=True)
class Equilibrium:
    """One equilibrium of the membrane under a rigid plate (SI units).

    Attributes
    ----------
    pressure, force : float
        Pa, N (force on the plate; 0 without contact).
    height : float
        m, height h0 of the sheet's mid-surface under the plate (or at the
        free apex) above the clamp plane: what the membrane theory solves.
    plate_height : float
        m, the plate's height above the sheet's undeformed top surface, as a
        rail or a position sensor on the plate sees it: h0 - (h - h_c) / 2,
        with h_c = h / (l1 l2) the incompressible thickness where the plate
        rests on the sheet (docs/physics.md, "The plate height").
    stretch0 : float
        l0, the uniform equibiaxial stretch of the contact disc (or the pole);
        with friction the pole's; for a bonded disc l1 at its edge.
    contact_radius, contact_radius_deformed : float
        m, xG (reference) and rhoG = l0 xG (deformed) of the contact disc.
    volume : float
        m^3 enclosed between the membrane and the clamp plane.
    lifted : bool
        The membrane has left the flat state (h0 > 0).
    in_contact : bool
        The plate touches the membrane (force > 0).
    stable : bool
        Stable under pressure control (always True for what solve returns).
    branch : str
        Which equilibrium this is when more than one exists.
    iterations, integrations, rk_steps, rk_rejected : int
        Root-finder evaluations, RK45 integrations, accepted and rejected steps.
    residual : float
        rho(r0)/r0 - 1 at the returned shot (the shooting condition); for
        an answer moved to its root from one shot (the cold-start surface,
        membrane/kernels/cold_start.py), the bound on it there, with the
        shot's sign.
    warnings : list of str
        Why not to trust this state on this sheet, if anything: empty unless
        it lies where the solid FE map finds membrane theory unreliable
        (:mod:`membrane.validity`).
    """

    pressure: float
    force: float
    height: float
    stretch0: float
    contact_radius: float
    contact_radius_deformed: float
    volume: float
    lifted: bool
    in_contact: bool
    plate_height: float = 0.0
    stable: bool = True
    branch: str = "unique"
    iterations: int = 0
    integrations: int = 0
    rk_steps: int = 0
    rk_rejected: int = 0
    residual: float = 0.0
    # the Membrane that solved it (Any: membrane.model imports this module, not the reverse)
    membrane: Any = field(default=None, repr=False, compare=False)
    _shot: tuple | None = field(default=None, repr=False, compare=False)
    # what the solve itself noticed (a pressure below lift-off): (warning class, text)
    _notes: tuple = field(default=(), repr=False, compare=False)

    @property
    def shot(self) -> tuple | None:
        """The non-dimensional shot behind this state, ``(P, delta, rho_g, 1 - rho_G)``.

        For warm starts and the cold-start surface; ``None`` for a flat state, which
        no shot produced.
        """
        return self._shot

    @property
    def warnings(self) -> list[str]:
        """Why not to trust this state, or what it likely means, one sentence each.

        A pressure below the lift-off pressure of its load (the plate rests: a
        pressure meant in kPa given in Pa?), and a state where the solid FE map
        finds membrane theory unreliable (:mod:`membrane.validity`). The API's
        solves also issue each through :func:`warnings.warn`
        (:class:`~membrane.errors.MembraneWarning` and its subclasses).
        """
        return [text for _, text in self.warning_items()]

    def warning_items(self) -> list[tuple[type[Warning], str]]:
        """Give :attr:`warnings` with each one's warning class."""
        from .errors import ThickSheetWarning
        return list(self._notes) + [(ThickSheetWarning, w) for w in warnings_for(self)]

    def issue_warnings(self, stacklevel: int = 2) -> Equilibrium:
        """Issue every one of :attr:`warnings` through :func:`warnings.warn`; give self.

        Parameters
        ----------
        stacklevel : int
            As :func:`warnings.warn`'s, counted from the caller of this method.
        """
        import warnings
        for category, text in self.warning_items():
            warnings.warn(text, category, stacklevel=stacklevel + 1)
        return self

    def __repr__(self) -> str:
        """Give the state in one line, in mm and kPa-sized units."""
        state = ", ".join(w for w, on in (("lifted", self.lifted), ("in contact", self.in_contact))
                          if on) or "flat, no contact"
        return (f"Equilibrium(p={self.pressure:.6g} Pa, F={self.force:.6g} N, "
                f"h0={self.height * 1e3:.6g} mm, l0={self.stretch0:.6g}, "
                f"contact radius={self.contact_radius_deformed * 1e3:.4g} mm (deformed), "
                f"V={self.volume * 1e9:.5g} mm^3, {state}, {_first_clause(self.branch)})")

    def to_dict(self) -> dict:
        """Return the public fields and the warnings as plain Python values.

        Return the public fields and the warnings, as plain Python values (what
        ``json.dumps`` takes; SI units, the fields' names).

        Examples
        --------
        >>> from membrane import Membrane
        >>> d = Membrane().solve(5e3, 0.981).to_dict()
        >>> round(d["height"] * 1e3, 3), d["lifted"], d["branch"]
        (5.012, True, 'unique')
        """
        out = {}
        for f in fields(self):
            if f.name.startswith("_") or f.name == "membrane":
                continue
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)):
                value = bool(value)
            elif isinstance(value, (int, np.integer)):
                value = int(value)
            elif isinstance(value, (float, np.floating)):
                value = float(value)
            out[f.name] = value
        out["warnings"] = self.warnings
        return out

    def profile(self, n: int = 201) -> pd.DataFrame:
        """Return the deformed shape, from the pole to the clamp.

        Parameters
        ----------
        n : int
            About how many rows, shared between the contact disc and the free
            region in proportion to their reference widths (4 to the limit).

        Returns
        -------
        pandas.DataFrame
            Columns x (reference radius, m), rho, eta (deformed radius and
            height, m), l1, l2 (meridian and hoop stretch), T1, T2 (tensions,
            N/m), theta (angle of the meridian below the horizontal, rad).

        Examples
        --------
        >>> from membrane import Membrane
        >>> shape = Membrane().solve(5e3, 0.981).profile(101)
        >>> round(float(shape.rho.iloc[-1]), 6), round(float(shape.eta.iloc[-1]), 12)  # clamp
        (0.015, 0.0)
        """
        return profile_frame(self, _profile_points("profile", n))

    def plot(self, ax: Axes | None = None, n: int = 201) -> Axes:
        """Draw this state to scale.

        The sheet in section, the plate and the clamp, the plate's height marked
        (:func:`membrane.plotting.plot_profile`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw (default: a new figure's).
        n : int
            The profile's points (as :meth:`profile`).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from .plotting import plot_profile
        return plot_profile(self, ax=ax, n=n)

    def largest_stretch(self, n: int = 201) -> float:
        """Return the largest principal stretch anywhere in the sheet.

        Return the largest principal stretch anywhere in the sheet (meridian or hoop,
        contact disc or free ring): what a silicone's working limit is checked against.

        Parameters
        ----------
        n : int
            The profile's points it is taken over (as :meth:`profile`).

        Returns
        -------
        float
            The stretch; 1.0 when flat.

        Examples
        --------
        >>> from membrane import Membrane
        >>> round(Membrane().solve(8e3, 0.5).largest_stretch(), 3)
        1.407
        """
        if not self.lifted:
            return 1.0
        _, e1, e2, _, _ = shape(self, _profile_points("largest_stretch", n))
        return float(max((1.0 + e1).max(), (1.0 + e2).max(), self.stretch0))


def _profile_points(what, n):
    """n, the points of a profile, checked."""
    n = int(n)
    if not 4 <= n <= PROFILE_POINTS_MAX:
        raise InvalidInputError(f"{what} n = {n}: need at least 4 points and at most "
                                f"{PROFILE_POINTS_MAX} (each is a step of the integrator)")
    return n


def _first_clause(text, most: int = 56):
    """Return a branch's description up to its first ':' or ';', at most most characters."""
    short = text.split(";")[0].split(":")[0].strip()
    return short if len(short) <= most else short[:most - 3].rsplit(" ", 1)[0] + " ..."


_EQ_DEFAULTS = {f.name: f.default for f in fields(Equilibrium)
                if f.default is not MISSING}
EQ_NAMES = frozenset(f.name for f in fields(Equilibrium))


def new_equilibrium(**values):
    """Equilibrium(**values) for the hot path.

    A frozen dataclass's __init__ sets each field through object.__setattr__, a measurable
    share of a one-shot solve (docs/accuracy-and-speed.md); this fills the instance's dict at
    once (the same object: tests compare; its one caller passes only field names, which
    tests/test_cold_start.py checks against EQ_NAMES).
    """
    eq = object.__new__(Equilibrium)
    eq.__dict__.update(_EQ_DEFAULTS)
    eq.__dict__.update(values)
    return eq


def profile_frame(eq, n: int):
    """Return the profile of ``eq`` at ``n`` points as a DataFrame (Equilibrium.profile)."""
    m = eq.membrane
    r0 = m.radius
    import pandas as pd  # (only a profile needs it: a solve does not import it)
    if eq.shot is None:  # flat
        x = np.linspace(0.0, r0, n)
        one = np.ones(n)
        zero = np.zeros(n)
        return pd.DataFrame({"x": x, "rho": x, "eta": zero, "l1": one, "l2": one,
                             "T1": zero, "T2": zero, "theta": zero})
    x, e1, e2, eta, theta = shape(eq, n)
    t1 = np.array([tension(m.kernels.mat, a, b)[0] for a, b in zip(e1, e2)])
    t2 = np.array([tension(m.kernels.mat, b, a)[0] for a, b in zip(e1, e2)])
    return pd.DataFrame({
        "x": x * r0, "rho": x * (1.0 + e2) * r0, "eta": eta * r0,
        "l1": 1.0 + e1, "l2": 1.0 + e2,
        "T1": t1 * m.tension_scale, "T2": t2 * m.tension_scale, "theta": theta,
    })

def shape(eq, n: int):
    """(x, e1, e2, eta, theta), non-dimensional, from the pole to the clamp, of a lifted state.

    The profile's geometry and strains without its tensions.
    """
    m = eq.membrane
    mat, contact = m.kernels.mat, m.kernels.contact
    P, delta, rhoG, omr = eq.shot
    y0 = np.zeros(N_STATE)
    _, xG, w, s0 = edge_state(contact, P, delta, rhoG, omr, mat, m.rtol,
                              np.zeros(N_STATS), y0)
    n_contact = int(round(n * xG)) if xG > 0.0 else 0
    n_contact = max(n_contact, 2) if xG >= X_POLE else 1  # (1: the pole)
    n_free = max(n - n_contact, 3)
    out_s = np.linspace(s0, w, n_free)[1:]
    out_y = np.zeros((out_s.size, N_STATE))
    stats, res = buffers()
    code = shooting.shoot_to(P, delta, rhoG, omr, mat, contact, m.rtol, out_s, out_y, stats, res,
                            shooting.PROBLEM_MEMBRANE)
    if code != status.OK:
        raise SolverError(f"profile integration failed at pressure {eq.pressure!r} Pa")
    h0 = read_shot(res).height
    s_all = np.concatenate(([s0], out_s))
    y_all = np.vstack((y0, out_y))
    x_free = xG + s_all
    x_c, e1_c, e2_c = disc_profile(contact, P, delta, rhoG, omr, mat, m.rtol,
                                   n_contact)
    eta_c, theta_c = np.full(x_c.size, h0), np.zeros(x_c.size)
    x = np.concatenate((x_c, x_free))
    e1 = np.concatenate((e1_c, y_all[:, Y_E1]))
    e2 = np.concatenate((e2_c, y_all[:, Y_DISP] / x_free))
    eta = np.concatenate((eta_c, h0 - y_all[:, Y_HEIGHT]))
    theta = np.concatenate((theta_c, y_all[:, Y_THETA]))
    return x, e1, e2, eta, theta
