"""Contact laws between the sheet and the plate, as data for the kernels.

A law is a small frozen object with a ``name``, the kernels' parameter array
(:meth:`parameters`: ``[law id, parameters...]``, see
:mod:`membrane._contact`), a metadata form for tables, and the shape of the
contact region for profiles (:meth:`disc_profile`). The shooting itself only
calls the compiled ``edge_state`` and ``flat_contact`` of its law.

Adding a law (issue 12: Coulomb friction at the plate, a bonded disc) is an
id and a branch in _contact.py plus a class here registered in ``CONTACTS``.
"""
from dataclasses import dataclass

import numpy as np

from ._contact import FRICTIONLESS
from .errors import InvalidInputError


class ContactLaw:
    name = ""

    def parameters(self):
        raise NotImplementedError

    def metadata(self):
        return {"law": self.name}

    def disc_profile(self, x, delta, h0):
        """(e1, e2, eta, theta) over reference radii x inside the contact region."""
        raise NotImplementedError

    def describe(self):
        return self.name


@dataclass(frozen=True)
class Frictionless(ContactLaw):
    """A rigid, flat, frictionless plate: the contact disc carries the contact
    pressure p without shear, so it is stretched uniformly and equibiaxially
    (l1 = l2 = l0) and the load is F = p pi rhoG^2."""

    name = "frictionless"

    def parameters(self):
        return np.array([float(FRICTIONLESS)])

    def disc_profile(self, x, delta, h0):
        n = np.size(x)
        return np.full(n, delta), np.full(n, delta), np.full(n, h0), np.zeros(n)

    def describe(self):
        return "frictionless plate"


CONTACTS = {"frictionless": Frictionless}


def contact_from_metadata(meta):
    """The contact law of a table's metadata (absent: frictionless, the only
    law before the key was recorded)."""
    name = (meta or {}).get("law", "frictionless")
    if name not in CONTACTS:
        raise InvalidInputError(f"contact law {name!r}: not one this version knows "
                                f"({', '.join(sorted(CONTACTS))})")
    return CONTACTS[name]()
