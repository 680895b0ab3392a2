"""Contact laws between the sheet and the plate, as data for the kernels.

A law is a small frozen object with a ``name``, the kernels' parameter array
(:meth:`parameters`: ``[law id, non-dimensional parameters...]``, see
:mod:`membrane.kernels.contact`) and a metadata form for tables. The shooting only
calls the compiled ``edge_state`` and ``flat_contact`` of its law, and the
profile its compiled ``disc_profile``.

A law also owns what the solver does differently for it (the model and the
tables ask the law, never its type): whether the load lifts at p_min or
rests on a stop until its own lift-off (``rests_on_stop``,
:meth:`lift_pressure`), which contact radius a state reports
(:meth:`contact_edge`), how far the plate sits below the mid-surface
(:meth:`thinning`, :meth:`plate_offsets`), where Gent's locking is checked
(:meth:`past_locking`), why a state may have no solution
(:meth:`unresolved_reason`), whether a heavy load's path is scanned for its
turning (``loose``: the contact edge moves with the load), how the force
at a held height is found (:meth:`force_for`), and whether the inverse modes
may take Newton from the cold-start surface (``inverse_from_surface``: only
where the state at a height is unique).

A law also names the command-line options it is given by (``flags``, and
:meth:`ContactLaw.from_flags` to make it from their values): the command
line adds them and asks the law, as it parses a material's spec.

Adding a law is an id and a branch in kernels/contact.py plus a class here
registered in ``CONTACTS``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

# (the compiled kernels are imported where a law is used, not here: the command
# line reads the laws' options without loading the compiler)
from .kernels.layout import N_STATE, N_STATS, Y_DISP, Y_E1
from .kernels import status as S
from .errors import InvalidInputError

if TYPE_CHECKING:  # the hints' types alone (model.py imports this module)
    from ._results import Shot
    from .equilibrium import Equilibrium
    from .model import Membrane

SLIDING_SENSES = ("outward", "inward")


@dataclass(frozen=True)
class Flag:
    """One command-line option a contact law is given by.

    Attributes
    ----------
    name : str
        The option, e.g. ``"--friction"`` (its unit in the name, if it has one).
    key : str
        The law's field its value sets.
    help : str
        The ``--help`` text.
    metavar : str, optional
        The value's placeholder.
    kind : type
        float or str.
    choices : tuple of str
        The values a str option takes.
    scale : float
        From the option's unit to the field's SI unit (mm to m: 1e-3).
    """

    name: str
    key: str
    help: str
    metavar: str | None = None
    kind: type = float
    choices: tuple = ()
    scale: float = 1.0


class ContactLaw:
    """Base of the contact laws; the module docstring says what one supplies.

    The base's behaviour is a loose plate's: lifted from p_min, its contact edge moving with
    the load.
    """

    name = ""
    flags: tuple = ()  # the command-line options it is given by (none: the default law)
    loose = True  # the contact edge moves with the load (a heavy load's path may turn)
    rests_on_stop = False  # below its own lift-off the load rests on a stop, flat
    # the inverse modes may start from the cold-start surface and take Newton on both
    # unknowns (kernels/inverse_surface.py): true only where the state at a height is
    # unique along the path, so that any converged state is the answer
    inverse_from_surface = False

    @property
    def has_friction(self) -> bool:
        """Whether the contact carries shear (states may then have no full slip)."""
        return False

    def lift_pressure(self, membrane: Membrane, force: float) -> float:
        """Give the pressure from which a load is lifted off the flat sheet.

        Parameters
        ----------
        membrane : Membrane
            The sheet.
        force : float
            N, the load.

        Returns
        -------
        float
            Pa: ``membrane.p_min(force)`` for a plate that rests on the flat
            sheet below it.
        """
        return membrane.p_min(force)

    def flat_branch(self, in_contact: bool) -> tuple[bool, str]:
        """Say whether a state not lifted touches its plate, and its branch.

        Parameters
        ----------
        in_contact : bool
            Whether the state carries a load.

        Returns
        -------
        tuple of (bool, str)
            In contact, and the ``branch`` text of the flat state.
        """
        return in_contact, "flat"

    def contact_edge(self, shot: Shot, in_contact: bool) -> tuple[bool, float]:
        """Give a lifted shot's contact.

        Parameters
        ----------
        shot : Shot
            The kernel's non-dimensional result.
        in_contact : bool
            Whether the state carries a load.

        Returns
        -------
        tuple of (bool, float)
            In contact, and the contact's deformed radius over r0.
        """
        return in_contact, shot.rho_g

    def thinning(self, membrane: Membrane, pressure_nd: float, delta: float, rho_g: float,
                 omr: float) -> float:
        """Give how far the sheet's top surface lies below its mid-surface.

        That is (h - h_c) / 2 under the plate, h_c = h / (l1 l2) at the sheet's
        thickest point there. A flat, frictionless disc is uniform: l1 = l2 = l0.

        Parameters
        ----------
        membrane : Membrane
            The sheet.
        pressure_nd, delta, rho_g, omr : float
            The shot's non-dimensional pressure, pole stretch - 1, deformed
            contact radius and 1 - reference contact radius.

        Returns
        -------
        float
            m, the offset.
        """
        return 0.5 * membrane.thickness * (1.0 - 1.0 / (1.0 + delta) ** 2)

    def plate_offsets(self, membrane: Membrane, pressure_nd: np.ndarray, delta: np.ndarray,
                      rho_g: np.ndarray) -> np.ndarray:
        """Give the thinning (:meth:`thinning`) at a table's nodes.

        Parameters
        ----------
        membrane : Membrane
            The sheet.
        pressure_nd, delta, rho_g : numpy.ndarray
            The nodes' non-dimensional pressure, pole stretch - 1 and deformed
            contact radius.

        Returns
        -------
        numpy.ndarray
            m, NaN where ``delta`` is NaN.
        """
        out = np.full(delta.shape, np.nan)
        good = np.isfinite(delta)
        l0 = 1.0 + delta[good]
        out[good] = 0.5 * membrane.thickness * (1.0 - 1.0 / (l0 * l0))
        return out

    def past_locking(self, l0: float, limit: float) -> bool:
        """Say whether a state lies past a locking material's limit.

        Parameters
        ----------
        l0 : float
            The stretch the locking is checked at (the pole's, equibiaxial).
        limit : float
            Gent's locking stretch.

        Returns
        -------
        bool
        """
        return l0 >= limit

    def unresolved_reason(self, what: str) -> str | None:
        """Say why a state has no resolvable solution, where the law knows.

        Parameters
        ----------
        what : str
            The state's pressure and load, for the message.

        Returns
        -------
        str or None
            The reason; None for the generic one.
        """
        return None

    def force_for(self, membrane: Membrane, height: float, pressure: float) -> Equilibrium | None:
        """Find the state holding the plate at a height, where the law has its own way.

        Parameters
        ----------
        membrane : Membrane
            The sheet.
        height : float
            m, the plate's height.
        pressure : float
            Pa.

        Returns
        -------
        Equilibrium or None
            None: the shared search applies.
        """
        return None

    @classmethod
    def from_flags(cls, given, radius: float):
        """Make the law from its command-line options' values.

        Parameters
        ----------
        given : dict
            ``{flag name: value}`` of the options of ``flags`` that were given
            (at least one).
        radius : float
            m, the sheet's radius (a law with a length checks against it).

        Returns
        -------
        ContactLaw

        Raises
        ------
        InvalidInputError
            A value or a combination the law refuses, naming the option.
        """
        missing = [f.name for f in cls.flags if f.name not in given]
        if missing:
            shown = " and ".join(f"{f.name} {f.metavar or '|'.join(f.choices)}"
                                 for f in cls.flags)
            got = " ".join(f"{k} {v}" for k, v in given.items())
            raise InvalidInputError(f"give {shown} together (got {got} alone)")
        shown = " ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                         for k, v in given.items())
        for f in cls.flags:
            value = given[f.name]
            if f.kind is float and not (math.isfinite(value) and value >= 0.0):
                raise InvalidInputError(f"{f.name} {value:g}: must be finite and >= 0")
        try:
            law = cls(**{f.key: given[f.name] * f.scale if f.kind is float else given[f.name]
                         for f in cls.flags})
            law.check(radius)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{shown}: {exc}") from None
        return law

    def parameters(self, radius: float) -> tuple:
        """Return the kernels' parameters.

        Parameters
        ----------
        radius : float
            The sheet's reference radius in m (laws with a length scale it by
            this; the others ignore it).

        Returns
        -------
        tuple
            A named tuple of floats ``(law id, ...)`` whose type selects the
            law's compiled code.
        """
        raise NotImplementedError

    def metadata(self) -> dict[str, Any]:
        """Return the law as a table's metadata (JSON-ready).

        Read back by :func:`contact_from_metadata`.


        Returns
        -------
        dict
            ``law`` (the law's name) and its parameters in SI units.
        """
        return {"law": self.name}

    def describe(self):
        """One line for people, with the parameters and their units."""
        return self.name

    def check(self, radius: float) -> None:
        """Refuse a sheet this law cannot apply to.

        Parameters
        ----------
        radius : float
            The sheet's reference radius in m.

        Raises
        ------
        InvalidInputError
            If the law cannot apply (a bonded disc as wide as the sheet).
        """


@dataclass(frozen=True)
class Frictionless(ContactLaw):
    """A rigid, flat, frictionless plate.

    The contact disc carries the contact pressure p without shear, so it is stretched uniformly
    and equibiaxially (l1 = l2 = l0) and the load is F = p pi rhoG^2.
    """

    name = "frictionless"
    # below the heavy-load turning the height rises along the path at a fixed load, and
    # the state at (h, P) is unique (kernels/pressure_control.py, force_control.py)
    inverse_from_surface = True

    def parameters(self, radius: float | None = None) -> tuple:
        """Give the kernels' parameters (``radius`` is not used: no length)."""
        from .kernels.contact import FRICTIONLESS, FrictionlessParameters
        return FrictionlessParameters(float(FRICTIONLESS))


@dataclass(frozen=True)
class SlidingFriction(ContactLaw):
    """A rigid, flat plate with Coulomb friction, the contact disc sliding over it in full slip.

    Outward (the disc being stretched further, as when the sheet inflates and the plate rises
    under a constant load) or inward (deflating). The shear traction mu p opposes the sliding,
    so the disc is no longer uniformly stretched: its tension grows towards the edge sliding
    outward and falls sliding inward. F = p pi rhoG^2 still holds (friction is horizontal).

    These full-slip states are the two branches that bound the response: a
    real reversal of the plate's motion passes from one to the other through
    partial sticking, which this law does not model.

    Parameters
    ----------
    mu : float
        Friction coefficient, >= 0 (0 is the frictionless plate).
    sliding : "outward" or "inward"
    """

    mu: float
    sliding: str = "outward"
    name = "sliding friction"
    flags = (Flag("--friction", "mu", "Coulomb friction at the plate, full slip (with --sliding)",
                  "MU"),
             Flag("--sliding", "sliding", "the contact disc's sense of sliding: outward "
                  "(inflating, the plate rising) or inward", kind=str, choices=SLIDING_SENSES))

    def __post_init__(self):
        """Check mu and the sense of sliding."""
        try:
            mu = float(self.mu)
        except (TypeError, ValueError):
            raise InvalidInputError(f"friction mu = {self.mu!r}: must be a number >= 0") from None
        if not (math.isfinite(mu) and mu >= 0.0):
            raise InvalidInputError(f"friction mu = {self.mu!r}: must be finite and >= 0")
        if self.sliding not in SLIDING_SENSES:
            raise InvalidInputError(f"sliding = {self.sliding!r}: must be 'outward' or 'inward'")
        object.__setattr__(self, "mu", mu)

    @property
    def sign(self) -> float:
        """+1 sliding outward, -1 inward: the sign of the shear traction."""
        return 1.0 if self.sliding == "outward" else -1.0

    @property
    def has_friction(self) -> bool:
        """Whether the contact carries shear: mu > 0."""
        return self.mu > 0.0

    def thinning(self, membrane: Membrane, pressure_nd: float, delta: float, rho_g: float,
                 omr: float) -> float:
        """Give the thinning of a sliding disc (see :meth:`ContactLaw.thinning`).

        A sliding disc's stretch varies monotonically from the pole to its edge:
        outward it grows, so the pole is the thickest point; inward the thicker
        of the pole and the edge, found by shooting ``membrane``'s sheet from
        ``pressure_nd``, ``delta``, ``rho_g`` and ``omr`` to the edge.
        """
        l1l2 = (1.0 + delta) ** 2
        if self.sliding == "inward" and rho_g > 0.0:
            kernels = membrane.kernels
            from .kernels.contact import edge_state
            y = np.zeros(N_STATE)
            code, x_g = edge_state(kernels.contact, pressure_nd, delta, rho_g, omr,
                                   kernels.mat, membrane.rtol, np.zeros(N_STATS), y)[:2]
            if code == S.OK and x_g < 1.0:
                l1l2 = min(l1l2, (1.0 + y[Y_E1]) * (1.0 + y[Y_DISP] / x_g))
        return 0.5 * membrane.thickness * (1.0 - 1.0 / l1l2)

    def plate_offsets(self, membrane: Membrane, pressure_nd: np.ndarray, delta: np.ndarray,
                      rho_g: np.ndarray) -> np.ndarray:
        """Give the thinning at a table's nodes; sliding inward, node by node.

        ``membrane``, ``pressure_nd``, ``delta`` and ``rho_g`` as for
        :meth:`ContactLaw.plate_offsets`.
        """
        out = super().plate_offsets(membrane, pressure_nd, delta, rho_g)
        if self.sliding == "inward":
            for i in np.flatnonzero(np.isfinite(delta) & (rho_g > 0.0)):
                out[i] = self.thinning(membrane, pressure_nd[i], delta[i], rho_g[i],
                                       1.0 - rho_g[i])
        return out

    def unresolved_reason(self, what: str) -> str | None:
        """Say why friction leaves a state at ``what`` unresolved: the disc sticks.

        Outward friction needs tension towards the disc's edge that a wide
        disc's sheet may not carry.
        """
        if not self.has_friction:
            return None
        return (f"no full-slip state at {what} with {self.describe()}: the friction over the "
                "contact disc would need more tension than the sheet carries there even "
                "unstretched at its centre, so the disc sticks (partial sticking is not "
                "modelled)")

    def parameters(self, radius: float | None = None) -> tuple:
        """Give the kernels' parameters: the law id and the signed mu (``radius`` unused)."""
        from .kernels.contact import SLIDING_FRICTION, SlidingFrictionParameters
        return SlidingFrictionParameters(float(SLIDING_FRICTION), self.sign * self.mu)

    def metadata(self) -> dict[str, Any]:
        """Give the law as a table's metadata."""
        return {"law": self.name, "mu": self.mu, "sliding": self.sliding}

    def describe(self) -> str:
        """Give one line for people."""
        return f"sliding friction mu={self.mu:g} {self.sliding}"


@dataclass(frozen=True)
class BondedDisc(ContactLaw):
    """A rigid disc bonded to the sheet's centre carries the load.

    A rigid disc of reference radius ``radius`` (m) bonded to the sheet's centre carries the
    load: the sheet under it is unstrained, the free annulus starts at its edge with l2 = 1,
    and the disc's vertical balance p pi Rc^2 = F + 2 pi Rc T1 sin(theta) sets the angle there.

    Parameters
    ----------
    radius : float
        The disc's radius in m, > 0 and smaller than the sheet's.
    """

    radius: float
    name = "bonded disc"
    flags = (Flag("--bonded-disc-mm", "radius", "a rigid disc of radius R bonded to the sheet "
                  "carries the load", "R", scale=1e-3),)
    loose = False  # its edge is fixed: a heavy load's turning is a loose plate's
    rests_on_stop = True  # below its lift-off the free disc would hang below the clamp plane

    def __post_init__(self):
        """Check the disc's radius."""
        try:
            r = float(self.radius)
        except (TypeError, ValueError):
            raise InvalidInputError(f"bonded disc radius = {self.radius!r}: must be a number "
                                    "> 0 (m)") from None
        if not (math.isfinite(r) and r > 0.0):
            raise InvalidInputError(f"bonded disc radius = {self.radius!r} m: must be finite "
                                    "and > 0")
        object.__setattr__(self, "radius", r)

    def check(self, radius: float) -> None:
        """Refuse a disc not smaller than the sheet of ``radius`` (m)."""
        if not self.radius < radius:
            raise InvalidInputError(f"bonded disc radius = {self.radius!r} m: must be smaller "
                                    f"than the membrane's radius {radius!r} m")

    def parameters(self, radius: float) -> tuple:
        """Give the kernels' parameters: the law id and the disc's radius over ``radius``."""
        from .kernels.contact import BONDED_DISC, BondedDiscParameters
        return BondedDiscParameters(float(BONDED_DISC), self.radius / radius)

    def metadata(self) -> dict[str, Any]:
        """Give the law as a table's metadata."""
        return {"law": self.name, "radius_m": self.radius}

    def describe(self) -> str:
        """Give one line for people."""
        return f"bonded disc {self.radius * 1e3:g} mm"

    def lift_pressure(self, membrane: Membrane, force: float) -> float:
        """Give the pressure at which the free disc under ``force`` rises off its stop.

        That is where ``membrane``'s free disc's height is 0, above p_min (at
        p_min the whole annulus still rises outward from the disc).
        """
        return membrane.bonded_lift_pressure(force)

    def flat_branch(self, in_contact: bool) -> tuple[bool, str]:
        """Say that a disc not lifted rests on its stop, whatever ``in_contact`` says."""
        return True, ("not lifted: the bonded disc rests on its stop at the clamp plane (the "
                      "free disc would hang below it at this pressure)")

    def contact_edge(self, shot: Shot, in_contact: bool) -> tuple[bool, float]:
        """Give the disc as the contact, unstrained: its reference radius.

        The ``shot``'s edge, always ``in_contact``.
        """
        return True, shot.x_g

    def thinning(self, membrane: Membrane, pressure_nd: float, delta: float, rho_g: float,
                 omr: float) -> float:
        """Give no offset: the sheet under a bonded disc is unstrained.

        (``membrane``, ``pressure_nd``, ``delta``, ``rho_g`` and ``omr`` as for
        :meth:`ContactLaw.thinning`.)
        """
        return 0.0

    def plate_offsets(self, membrane: Membrane, pressure_nd: np.ndarray, delta: np.ndarray,
                      rho_g: np.ndarray) -> np.ndarray:
        """Give no offset at any node (``membrane``, ``pressure_nd``, ``delta``, ``rho_g``)."""
        return np.where(np.isfinite(delta), 0.0, np.nan)

    def past_locking(self, l0: float, limit: float) -> bool:
        """Say whether the disc's edge lies past locking ``limit``.

        The edge's l1 (``l0``) with l2 = 1: its I1 - 3 against the equibiaxial
        limit's.
        """
        return l0 * l0 + 1.0 / (l0 * l0) - 2.0 >= 2.0 * limit * limit + limit ** -4 - 3.0

    def force_for(self, membrane: Membrane, height: float, pressure: float) -> Equilibrium | None:
        """Find ``membrane``'s state at ``height`` under ``pressure`` by load control.

        A search on the load, each trial a load-controlled solve.
        """
        return membrane.bonded_force_for(height, pressure)


CONTACTS = {law.name: law for law in (Frictionless, SlidingFriction, BondedDisc)}


def contact_from_metadata(meta):
    """Return the contact law of a table's metadata.

    Return the contact law of a table's metadata (absent: frictionless, the only law before the
    key was recorded).
    """
    meta = dict(meta or {})
    name = meta.pop("law", "frictionless")
    if name not in CONTACTS:
        raise InvalidInputError(f"contact law {name!r}: not one this version knows "
                                f"({', '.join(sorted(CONTACTS))})")
    try:
        if name == "bonded disc":
            return BondedDisc(meta["radius_m"])
        if name == "sliding friction":
            return SlidingFriction(meta["mu"], meta["sliding"])
    except KeyError as exc:
        raise InvalidInputError(f"contact law {name!r}: its metadata lacks {exc}") from None
    return Frictionless()
