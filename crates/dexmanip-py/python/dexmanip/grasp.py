"""The grasp frame of three contacts (Eq. 7 of the paper), the contact triangle and its virtual
radius, and Alg. 1's POM transforms. Points are 3-vectors, poses 4 x 4 homogeneous matrices in the
palm frame, lengths in metres.

>>> import numpy as np
>>> from dexmanip import grasp
>>> p = np.array([[0.03, 0.0, 0.1], [-0.02, 0.03, 0.1], [-0.02, -0.03, 0.1]])
>>> X = grasp.grasp_frame(p)
>>> X.shape
(4, 4)
"""

import numpy as np

from . import _native

__all__ = ["grasp_frame", "contact_triangle", "virtual_radius", "calc_trans", "inv_trans"]


def _f64(a, name):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"{name}: expected a 2-D array, got {a.ndim}-D")
    return a


def grasp_frame(contacts):
    """The grasp frame X of three contacts (a 3 x 3 array, one contact per row), as a 4 x 4 pose.

    Raises ``ValueError`` for coincident or collinear contacts."""
    return _native.grasp_frame(_f64(contacts, "contacts"))


def contact_triangle(contacts):
    """The contact triangle T of three contacts: ``(sides, virtual_radius)``, sides
    ``[|p1p2|, |p2p3|, |p3p1|]``."""
    sides, radius = _native.contact_triangle(_f64(contacts, "contacts"))
    return np.array(sides), radius


def virtual_radius(t12, t23, t31):
    """The virtual radius of the triangle with these sides (m)."""
    return _native.triangle_from_sides(float(t12), float(t23), float(t31))


def calc_trans(frame, pom):
    """Alg. 1 ``calcTrans``: t, the POM in grasp-frame coordinates, with M = X t."""
    return _native.calc_trans(_f64(frame, "frame"), _f64(pom, "pom"))


def inv_trans(transform, pom):
    """Alg. 1 ``invTrans``: the grasp frame X = M t^-1 that puts the POM at M."""
    return _native.inv_trans(_f64(transform, "transform"), _f64(pom, "pom"))
