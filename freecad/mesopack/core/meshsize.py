"""MesoPack's mesh-size model and the element count it gives, before any meshing. Pure numpy.

The size model (what Gmsh is told, see ``fem.sizing``):

* ``curvature`` n: on every aggregate surface the element size is 2 pi R / n, R the smallest principal radius
  of curvature at that point (Gmsh's ``MeshSizeFromCurvature``): n elements per full turn of the surface;
* ``max_size`` (``CharacteristicLengthMax``): no element larger, in the matrix far from the aggregates too;
* ``min_size`` (``CharacteristicLengthMin``): no element smaller;
* the volume grows from the surface sizes (Gmsh's default), so refinement is where the interfaces are.

:func:`estimate_elements` integrates that size over every aggregate surface (the exact curvature of each
ellipsoid) to get the number of surface triangles T, and counts tetrahedra as ``K_TRI * T`` (the layers of
tetrahedra on both sides of each interface triangle) plus ``K_BULK * V_matrix / max_size^3`` (the matrix
away from the interfaces). The two constants were fitted (relative least squares) on Gmsh 4.8 meshes of
Example 5.1's mix in a 40 mm cube at curvature 0, 6, 8 and 12 and of Example 5.2 at curvature 6, all with
max_size 5 mm (second order has the same tetrahedra as first order); the fit is within -20 % / +32 % of
those counts. Those meshes used FreeCAD's "Automatic" 2D algorithm; with the Frontal-Delaunay surfaces that
MesoPack's mesh objects now use, the estimate is +30 % (Ex. 5.2, coarse), +17 % (5.2, default) and -19 %
(5.1, coarse) off; a refit on those three gives a negative bulk constant, so the constants stay.
``bench/bench_mesh.py`` prints estimate and count side by side for the paper's examples.
"""

from __future__ import annotations

import numpy as np

__all__ = ["surface_triangles", "estimate_elements", "K_TRI", "K_BULK"]

#: tetrahedra per surface triangle (fitted, see the module docstring)
K_TRI = 6.8
#: tetrahedra per max_size^3 of matrix volume (fitted; a regular tetrahedron of edge h has h^3 / 8.5)
K_BULK = 15.0

_NT, _NP = 24, 48


def _grid():
    # midpoint rule in (cos theta, phi): uniform in area on the unit sphere
    u = (np.arange(_NT) + 0.5) / _NT * 2.0 - 1.0
    phi = (np.arange(_NP) + 0.5) / _NP * 2.0 * np.pi
    uu, pp = np.meshgrid(u, phi, indexing="ij")
    s = np.sqrt(1.0 - uu ** 2)
    return np.stack([s * np.cos(pp), s * np.sin(pp), uu], axis=-1).reshape(-1, 3), 4.0 * np.pi / (_NT * _NP)


_DIRS, _W = _grid()


def _surface_integrand(abc, curvature, min_size, max_size):
    """Triangles on one ellipsoid with semi-axes abc (3,)."""
    a, b, c = (float(x) for x in abc)
    x = _DIRS * np.array([a, b, c])  # points on the ellipsoid (x_i = a_i * n_i)
    g = x / np.array([a * a, b * b, c * c])  # gradient / 2
    gn = np.linalg.norm(g, axis=1)
    k_gauss = 1.0 / ((a * b * c) ** 2 * gn ** 4)
    k_mean = np.abs((x ** 2).sum(axis=1) - a * a - b * b - c * c) / (2.0 * (a * b * c) ** 2 * gn ** 3)
    k_max = k_mean + np.sqrt(np.maximum(k_mean ** 2 - k_gauss, 0.0))
    h = 2.0 * np.pi / (curvature * k_max) if curvature > 0 else np.full(len(x), np.inf)
    h = np.clip(h, min_size if min_size > 0 else 0.0, max_size if max_size > 0 else np.inf)
    # area element of the map from the unit sphere: dA = abc * |g| dOmega
    dA = a * b * c * gn * _W
    return float((dA / (np.sqrt(3.0) / 4.0 * h ** 2)).sum())


def surface_triangles(semi_axes, curvature, min_size=0.0, max_size=0.0):
    """Expected surface triangles on each ellipsoid. semi_axes (n, 3). Returns (n,)."""
    semi_axes = np.asarray(semi_axes, dtype=float)
    keys, inv = np.unique(np.round(semi_axes, 9), axis=0, return_inverse=True)
    per = np.array([_surface_integrand(k, curvature, min_size, max_size) for k in keys])
    return per[np.asarray(inv).ravel()]


def estimate_elements(semi_axes, box_volume, curvature, min_size=0.0, max_size=0.0):
    """Expected number of tetrahedra of a MesoPack mesh (matrix and aggregates).

    Parameters
    ----------
    semi_axes : (n, 3) float, the aggregates' semi-axes (mm)
    box_volume : float, the specimen volume (mm^3)
    curvature, min_size, max_size : the size model (module docstring)

    Returns
    -------
    dict: ``elements`` (int), ``surface_triangles`` (int), ``bulk`` (int, tetrahedra of the matrix bulk)."""
    semi_axes = np.asarray(semi_axes, dtype=float).reshape(-1, 3)
    tri = surface_triangles(semi_axes, curvature, min_size, max_size) if len(semi_axes) else np.zeros(0)
    v_agg = float((4.0 / 3.0 * np.pi * semi_axes.prod(axis=1)).sum())
    bulk = K_BULK * max(box_volume - v_agg, 0.0) / max_size ** 3 if max_size > 0 else 0.0
    tets = K_TRI * float(tri.sum())
    return {"elements": int(round(tets + bulk)), "surface_triangles": int(round(tri.sum())),
            "bulk": int(round(bulk))}
