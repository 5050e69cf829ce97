"""Random rotations, uniform over SO(3) (Haar measure). ``shape_matrices`` and ``box_extents`` are
:mod:`.overlap`'s, re-exported here for the modules that import them from this one."""

from __future__ import annotations

import numpy as np

from .overlap import box_extents, shape_matrices

__all__ = ["random_axes", "shape_matrices", "box_extents"]


def random_axes(rng, n):
    """(n, 3, 3) right-handed orthonormal frames, uniform over all rotations.

    A unit quaternion from four independent normals is uniform on S^3, and so gives a rotation uniform over
    SO(3) (Shoemake, Graphics Gems III, 1992); uniform Euler angles would not. Row k of a frame is the unit
    direction of semi-axis k.
    """
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    m = np.empty((n, 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - z * w)
    m[:, 0, 2] = 2 * (x * z + y * w)
    m[:, 1, 0] = 2 * (x * y + z * w)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - x * w)
    m[:, 2, 0] = 2 * (x * z - y * w)
    m[:, 2, 1] = 2 * (y * z + x * w)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    # columns of m are the rotated basis vectors; rows of the frame are those columns
    return np.ascontiguousarray(m.transpose(0, 2, 1))
