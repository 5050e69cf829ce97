"""Specimen shapes other than the box: the cast cylinder (issue 23), and the exact containment of ellipsoids in it.

A cylinder specimen stands on its axis along z. Its bounding box is the mix's ``origin`` and ``size`` =
``(D, D, H)``: the axis passes through ``origin + (D/2, D/2)``, the bottom face lies at ``z = origin_z`` and the
top at ``origin_z + H``. A *cast* specimen holds every inclusion wholly inside, at least the wall gap from the
mantle and both ends.

Containment is decided exactly:

* **Ends.** The support function of an ellipsoid with shape matrix ``Q`` (``x^T Q^-1 x <= 1`` about its centre)
  in the direction ``e_z`` is ``sqrt(Q_zz)``, so the gaps to the ends are ``c_z - z0 - sqrt(Q_zz)`` and
  ``z1 - c_z - sqrt(Q_zz)``.
* **Mantle.** The points of the ellipsoid farthest from the axis are those of its shadow on the xy plane, the
  ellipse with the 2x2 block ``Q_xy`` about the centre's offset ``p`` from the axis. Its farthest point from the
  origin, ``y = p + z``, satisfies ``p + z = mu Q_xy^-1 z``: in the eigenbasis of ``Q_xy`` (``q1 >= q2``)
  ``z_i = p_i q_i / (mu - q_i)`` with ``mu > q1`` the root of the secular equation
  ``sum_i p_i^2 q_i / (mu - q_i)^2 = 1``, which decreases from infinity to 0 on ``(q1, inf)`` and has its root
  at most ``|p| sqrt(q1)`` above ``q1`` (:func:`mantle_reach`, by bisection to rounding). When ``p`` has no
  component along the major axis (the "hard case") the root sits at ``mu = q1`` and the major component
  follows from the constraint; the code takes it from the constraint always, which covers both.
  The mantle gap is ``R - |y|``.

The reach ``t -> |y(t p_hat)|`` along a radial line is convex (a maximum of convex functions), so the clamp of a
centre onto the mantle's bound (:meth:`Cylinder.clamp`) is Newton's method on it from the outside, which stays
outside and converges; the clamped centre is then moved inside by a margin.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Box", "Cylinder", "SHAPES", "make_specimen", "mantle_reach"]

#: specimen shapes of the mix (``[specimen] shape``)
SHAPES = ("box", "cylinder")

_BISECT = 80  # bisection steps of the secular equation (each halves an interval of at most |p| sqrt(q1))


def _eig2(a, b, d):
    """Eigenvalues q1 >= q2 and the unit eigenvector (v1x, v1y) of q1 of symmetric 2x2 matrices [[a, b], [b, d]]."""
    m = 0.5 * (a + d)
    r = np.hypot(0.5 * (a - d), b)
    q1, q2 = m + r, np.maximum(m - r, 0.0)
    # the eigenvector of q1: (b, q1 - a) or (q1 - d, b), whichever is the longer (both when r = 0: any)
    u = np.stack([b, q1 - a], -1)
    w = np.stack([q1 - d, b], -1)
    nu = np.einsum("...i,...i->...", u, u)
    nw = np.einsum("...i,...i->...", w, w)
    v = np.where((nu >= nw)[..., None], u, w)
    nv = np.sqrt(np.maximum(nu, nw))
    v = np.where((nv > 0)[..., None], v / np.where(nv > 0, nv, 1.0)[..., None], np.array([1.0, 0.0]))
    return q1, q2, v


def mantle_reach(p, Q2):
    """The farthest distance from the origin of the ellipses ``{p + z : z^T Q2^-1 z <= 1}`` and their farthest
    points.

    Parameters
    ----------
    p : (n, 2) float
        Ellipse centres (relative to the cylinder's axis).
    Q2 : (n, 2, 2) float
        Symmetric positive definite shape matrices (the xy block of the ellipsoids' ``Q``).

    Returns
    -------
    reach : (n,) float
    y : (n, 2) float
        The farthest points (``|y| = reach``).

    Examples
    --------
    >>> import numpy as np
    >>> r, y = mantle_reach(np.array([[3.0, 0.0], [0.0, 1.0]]), np.array([np.diag([4.0, 1.0])] * 2))
    >>> np.round(r, 10).tolist()   # along the major axis: 3 + 2; across it the hard case: sqrt(4 + 4/3)
    [5.0, 2.3094010768]
    """
    p = np.asarray(p, float).reshape(-1, 2)
    Q2 = np.asarray(Q2, float).reshape(-1, 2, 2)
    q1, q2, v = _eig2(Q2[:, 0, 0], 0.5 * (Q2[:, 0, 1] + Q2[:, 1, 0]), Q2[:, 1, 1])
    vp = np.stack([-v[:, 1], v[:, 0]], -1)                 # the eigenvector of q2
    p1 = np.einsum("ij,ij->i", p, v)
    p2 = np.einsum("ij,ij->i", p, vp)
    delta = q1 - q2
    # s = mu - q1 in (0, |p| sqrt(q1)]: g(s) = p1^2 q1 / s^2 + p2^2 q2 / (s + delta)^2 decreases through 1
    lo = np.zeros_like(q1)
    hi = np.hypot(p1, p2) * np.sqrt(q1) * (1.0 + 1e-12) + 1e-300
    for _ in range(_BISECT):
        s = 0.5 * (lo + hi)
        g = p1 * p1 * q1 / np.maximum(s * s, 1e-300) + p2 * p2 * q2 / np.maximum((s + delta) ** 2, 1e-300)
        big = g > 1.0
        lo = np.where(big, s, lo)
        hi = np.where(big, hi, s)
    s = hi
    z2 = p2 * q2 / np.maximum(s + delta, 1e-300)
    z2 = np.clip(z2, -np.sqrt(q2), np.sqrt(q2))
    # the major component from the constraint z1^2 / q1 + z2^2 / q2 = 1 (the generic and the hard case alike)
    z1 = np.sqrt(np.maximum(q1 * (1.0 - z2 * z2 / np.where(q2 > 0, q2, 1.0)), 0.0))
    z1 = np.where(p1 < 0, -z1, z1)
    y = p + z1[:, None] * v + z2[:, None] * vp
    return np.sqrt(np.einsum("ij,ij->i", y, y)), y


class Box:
    """The rectangular specimen (the packer's own code handles it; this gives the shape-neutral answers)."""

    shape = "box"

    def __init__(self, origin, size):
        self.origin = np.asarray(origin, float).reshape(3)
        self.size = np.asarray(size, float).reshape(3)

    @property
    def volume(self):
        return math.prod(float(x) for x in self.size)

    def to_dict(self):
        return {"shape": "box"}

    def wall_gaps(self, C, Q):
        """(n,) the smallest gap of each ellipsoid (centres ``C``, shape matrices ``Q``) to the walls (negative:
        crossing or outside)."""
        ext = np.sqrt(np.maximum(np.diagonal(Q, axis1=-2, axis2=-1), 0.0))
        return np.minimum(C - ext - self.origin, self.origin + self.size - C - ext).min(axis=1)

    def point_gaps(self, P):
        """(n,) the distance of points ``P`` inside the box to its nearest wall."""
        return np.minimum(P - self.origin, self.origin + self.size - P).min(axis=1)


class Cylinder:
    """A cast cylinder, axis along z, in the bounding box ``origin``, ``(D, D, H)``."""

    shape = "cylinder"

    def __init__(self, origin, diameter, height):
        self.origin = np.asarray(origin, float).reshape(3)
        self.diameter = float(diameter)
        self.height = float(height)
        self.radius = 0.5 * self.diameter
        self.size = np.array([self.diameter, self.diameter, self.height])
        self.axis = self.origin[:2] + self.radius

    @property
    def volume(self):
        return math.pi * self.radius ** 2 * self.height

    def to_dict(self):
        return {"shape": "cylinder", "diameter": self.diameter, "height": self.height}

    # ------------------------------------------------------------------ containment
    def end_gaps(self, C, Q):
        """(n,) the gap of each ellipsoid to the nearer end face."""
        ez = np.sqrt(np.maximum(Q[:, 2, 2], 0.0))
        return np.minimum(C[:, 2] - ez - self.origin[2], self.origin[2] + self.height - C[:, 2] - ez)

    def mantle_gaps(self, C, Q, need=None):
        """(n,) the exact gap of each ellipsoid to the mantle, ``R - reach``. With ``need``, inclusions surely
        farther than ``need`` from the mantle (by the circumscribed circle of the shadow) get that bound instead
        of the exact value (no secular equation for the interior)."""
        p = C[:, :2] - self.axis
        Q2 = Q[:, :2, :2]
        gap = np.empty(len(C))
        if need is None:
            todo = np.arange(len(C))
        else:
            # the shadow lies within |p| + sqrt(q1) of the axis (q1 <= trace)
            bound = self.radius - np.sqrt(np.einsum("ij,ij->i", p, p)) - np.sqrt(Q2[:, 0, 0] + Q2[:, 1, 1])
            sure = bound >= need
            gap[sure] = bound[sure]
            todo = np.flatnonzero(~sure)
        if len(todo):
            gap[todo] = self.radius - mantle_reach(p[todo], Q2[todo])[0]
        return gap

    def wall_gaps(self, C, Q, need=None):
        """(n,) the smallest gap of each ellipsoid to the ends and the mantle (exact where it is below ``need``)."""
        C = np.asarray(C, float).reshape(-1, 3)
        Q = np.asarray(Q, float).reshape(-1, 3, 3)
        return np.minimum(self.end_gaps(C, Q), self.mantle_gaps(C, Q, need))

    def contains(self, C, Q, wall):
        """(n,) bool: each ellipsoid at least ``wall`` from the ends and the mantle (exact)."""
        return self.wall_gaps(C, Q, need=wall) >= wall

    def point_gaps(self, P):
        """(n,) the distance of points ``P`` to the nearest face (ends or mantle; points inside)."""
        P = np.asarray(P, float).reshape(-1, 3)
        rho = np.hypot(P[:, 0] - self.axis[0], P[:, 1] - self.axis[1])
        return np.minimum(np.minimum(P[:, 2] - self.origin[2], self.origin[2] + self.height - P[:, 2]),
                          self.radius - rho)

    def inside_points(self, P):
        """(n,) bool: points ``P`` inside the cylinder."""
        P = np.asarray(P, float).reshape(-1, 3)
        return self.point_gaps(P) >= 0.0

    def random_points(self, rng, n, margin=0.0):
        """``n`` points uniform in the cylinder shrunk by ``margin`` (radius and both ends)."""
        r = max(self.radius - margin, 0.0) * np.sqrt(rng.random(n))
        t = 2.0 * math.pi * rng.random(n)
        z = self.origin[2] + margin + rng.random(n) * max(self.height - 2.0 * margin, 0.0)
        return np.stack([self.axis[0] + r * np.cos(t), self.axis[1] + r * np.sin(t), z], 1)

    # ------------------------------------------------------------------ clamping
    def mantle_contacts(self, C, Q, wall):
        """The ellipsoids closer than ``wall`` to the mantle: ``(sel, normal, over)``, their rows, the outward
        normals (len(sel), 3) at their farthest points from the axis and how far those lie beyond ``R - wall``."""
        C = np.asarray(C, float).reshape(-1, 3)
        Q = np.asarray(Q, float).reshape(-1, 3, 3)
        sel = np.flatnonzero(self.mantle_gaps(C, Q, need=wall) < wall)
        reach, y = mantle_reach(C[sel, :2] - self.axis, Q[sel, :2, :2])
        normal = np.zeros((len(sel), 3))
        normal[:, :2] = y / np.where(reach > 0, reach, 1.0)[:, None]
        return sel, normal, reach - (self.radius - wall)

    def clamp(self, C, Q, wall, eps):
        """Centres ``C`` of ellipsoids ``Q`` moved inside (at least ``wall + eps`` from the ends, along z, and
        from the mantle, along the radius), and the mantle contacts: ``(C_new, sel, normal, over)`` with ``sel``
        the rows moved off the mantle, ``normal`` (len(sel), 3) the outward normals at their farthest points and
        ``over`` how far each was moved. An ellipsoid whose shadow does not fit the disc even on the axis is put
        on the axis (it stays a violation)."""
        C = np.array(C, float).reshape(-1, 3)
        Q = np.asarray(Q, float).reshape(-1, 3, 3)
        ez = np.sqrt(np.maximum(Q[:, 2, 2], 0.0)) + wall + eps
        C[:, 2] = np.minimum(np.maximum(C[:, 2], self.origin[2] + ez), self.origin[2] + self.height - ez)
        rmax = self.radius - wall - eps
        sel, normal, f = self.mantle_contacts(C, Q, wall + eps)
        if len(sel) == 0:
            return C, sel, normal, np.zeros(0)
        p = C[sel, :2] - self.axis
        Q2 = Q[sel, :2, :2]
        t0 = np.sqrt(np.einsum("ij,ij->i", p, p))
        u = p / np.where(t0 > 0, t0, 1.0)[:, None]
        t = t0.copy()
        for _ in range(60):
            # Newton from outside on the convex reach(t u) - rmax: stays outside, converges to the root
            act = np.flatnonzero(f > 1e-12 * self.radius)
            if len(act) == 0:
                break
            r, y = mantle_reach(t[act, None] * u[act], Q2[act])
            f[act] = r - rmax
            slope = np.einsum("ij,ij->i", y, u[act]) / np.where(r > 0, r, 1.0)
            ok = slope > 1e-12
            step = np.where(ok, f[act] / np.where(ok, slope, 1.0), t[act])
            t[act] = np.maximum(t[act] - np.maximum(step, 0.0), 0.0)
            f[act] = np.where(t[act] > 0, f[act], -1.0)
        # one margin further in, then exact: what still reaches out goes in by halves (the convex reach drops)
        t = np.maximum(t - eps, 0.0)
        for _ in range(60):
            r, _y = mantle_reach(t[:, None] * u, Q2)
            out = np.flatnonzero((r > rmax) & (t > 0))
            if len(out) == 0:
                break
            t[out] = np.maximum(t[out] - np.maximum(r[out] - rmax, eps), 0.0)
        C[sel, :2] = self.axis + t[:, None] * u
        return C, sel, normal, t0 - t


def make_specimen(shape, origin, size=None, diameter=None, height=None):
    """A :class:`Box` or :class:`Cylinder` from a mix's or a file's specimen values."""
    if shape == "cylinder":
        return Cylinder(origin, diameter, height)
    return Box(origin, size)
