"""Contact laws between the sheet and the plate, as data for the kernels.

A law is a small frozen object with a ``name``, the kernels' parameter array
(:meth:`parameters`: ``[law id, non-dimensional parameters...]``, see
:mod:`membrane.kernels.contact`) and a metadata form for tables. The shooting only
calls the compiled ``edge_state`` and ``flat_contact`` of its law, and the
profile its compiled ``disc_profile``.

Adding a law is an id and a branch in kernels/contact.py plus a class here
registered in ``CONTACTS``.
"""
import math
from dataclasses import dataclass


from .kernels.contact import (BONDED_DISC, FRICTIONLESS, SLIDING_FRICTION, BondedDiscParameters,
                              FrictionlessParameters, SlidingFrictionParameters)
from .errors import InvalidInputError

SLIDING_SENSES = ("outward", "inward")


class ContactLaw:
    """Base of the contact laws; the module docstring says what one supplies."""

    name = ""

    def parameters(self, radius):
        """The kernels' parameters.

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

    def metadata(self):
        """The law as a table's metadata (JSON-ready), read back by
        :func:`contact_from_metadata`.

        Returns
        -------
        dict
            ``law`` (the law's name) and its parameters in SI units.
        """
        return {"law": self.name}

    def describe(self):
        """One line for people, with the parameters and their units."""
        return self.name

    def check(self, radius):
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
    """A rigid, flat, frictionless plate: the contact disc carries the contact
    pressure p without shear, so it is stretched uniformly and equibiaxially
    (l1 = l2 = l0) and the load is F = p pi rhoG^2."""

    name = "frictionless"

    def parameters(self, radius=None):
        return FrictionlessParameters(float(FRICTIONLESS))


@dataclass(frozen=True)
class SlidingFriction(ContactLaw):
    """A rigid, flat plate with Coulomb friction, the contact disc sliding
    over it in full slip: outward (the disc being stretched further, as when
    the sheet inflates and the plate rises under a constant load) or inward
    (deflating). The shear traction mu p opposes the sliding, so the disc is
    no longer uniformly stretched: its tension grows towards the edge sliding
    outward and falls sliding inward. F = p pi rhoG^2 still holds (friction
    is horizontal).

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

    def __post_init__(self):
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
    def sign(self):
        """+1 sliding outward, -1 inward: the sign of the shear traction."""
        return 1.0 if self.sliding == "outward" else -1.0

    def parameters(self, radius=None):
        return SlidingFrictionParameters(float(SLIDING_FRICTION), self.sign * self.mu)

    def metadata(self):
        return {"law": self.name, "mu": self.mu, "sliding": self.sliding}

    def describe(self):
        return f"sliding friction mu={self.mu:g} {self.sliding}"


@dataclass(frozen=True)
class BondedDisc(ContactLaw):
    """A rigid disc of reference radius ``radius`` (m) bonded to the sheet's
    centre carries the load: the sheet under it is unstrained, the free
    annulus starts at its edge with l2 = 1, and the disc's vertical balance
    p pi Rc^2 = F + 2 pi Rc T1 sin(theta) sets the angle there.

    Parameters
    ----------
    radius : float
        The disc's radius in m, > 0 and smaller than the sheet's.
    """

    radius: float
    name = "bonded disc"

    def __post_init__(self):
        try:
            r = float(self.radius)
        except (TypeError, ValueError):
            raise InvalidInputError(f"bonded disc radius = {self.radius!r}: must be a number "
                                    "> 0 (m)") from None
        if not (math.isfinite(r) and r > 0.0):
            raise InvalidInputError(f"bonded disc radius = {self.radius!r} m: must be finite "
                                    "and > 0")
        object.__setattr__(self, "radius", r)

    def check(self, radius):
        if not self.radius < radius:
            raise InvalidInputError(f"bonded disc radius = {self.radius!r} m: must be smaller "
                                    f"than the membrane's radius {radius!r} m")

    def parameters(self, radius):
        return BondedDiscParameters(float(BONDED_DISC), self.radius / radius)

    def metadata(self):
        return {"law": self.name, "radius_m": self.radius}

    def describe(self):
        return f"bonded disc {self.radius * 1e3:g} mm"


CONTACTS = {law.name: law for law in (Frictionless, SlidingFriction, BondedDisc)}


def contact_from_metadata(meta):
    """The contact law of a table's metadata (absent: frictionless, the only
    law before the key was recorded)."""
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
