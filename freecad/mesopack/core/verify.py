"""An independent check of a mesostructure: overlaps, minimum gap and walls.

It shares nothing with the packer's search: neighbours come from one k-d tree per size class (scipy's cKDTree,
periodic images through ``boxsize``), every pair within reach of its bounding spheres is tested with the public
:func:`ellipsoids_overlap`, and the walls with the exact extents sqrt(Q_kk) (a cylinder's mantle with the exact
reach of :func:`.specimen.mantle_reach`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .overlap import ellipsoids_overlap

__all__ = ["check_mesostructure"]


def check_mesostructure(meso, gap=None):
    """Return a dict: ``pairs`` (k, 2) violating the gap (or overlapping), ``walls`` (indices outside the box or
    closer than wall_gap to a face; 'inside' only), and ``pairs_tested``. ``gap`` defaults to ``meso.min_gap``."""
    gap = meso.min_gap if gap is None else float(gap)
    n = len(meso)
    c = meso.centers
    rad = meso.semi_axes[:, 0]
    periodic = meso.boundary == "periodic"
    if periodic:
        pts = np.mod(c - meso.origin, meso.size)
        pts = np.minimum(pts, np.nextafter(meso.size, 0))
    else:
        pts = c
    # group by bounding radius, one tree per group
    groups = {}
    for i, r in enumerate(rad):
        groups.setdefault(float(r), []).append(i)
    keys = sorted(groups)
    trees = {k: cKDTree(pts[groups[k]], boxsize=meso.size if periodic else None) for k in keys}
    found = []
    for ai, ka in enumerate(keys):
        for kb in keys[ai:]:
            ia, ib = np.array(groups[ka]), np.array(groups[kb])
            sdm = trees[ka].sparse_distance_matrix(trees[kb], ka + kb + gap, output_type="ndarray")
            i, j = ia[sdm["i"]], ib[sdm["j"]]
            found.append(np.stack([np.minimum(i, j), np.maximum(i, j)], 1)[i != j])
    pairs = np.unique(np.concatenate(found), axis=0) if found else np.zeros((0, 2), np.int64)
    bad = np.zeros(len(pairs), bool)
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        cj = c[j]
        if periodic:
            r = cj - c[i]
            cj = c[i] + (r - meso.size * np.round(r / meso.size))
        bad = ellipsoids_overlap(c[i], meso.axes[i], meso.semi_axes[i], cj, meso.axes[j], meso.semi_axes[j], gap=gap)
    walls = np.zeros(0, np.int64)
    if not periodic and n and meso.shape != "box":
        gaps = meso.region().wall_gaps(meso.centers, meso.shape_matrices())
        walls = np.flatnonzero(gaps < meso.wall_gap - 1e-9 * float(meso.size.max()))
    elif not periodic and n:
        ext = meso.half_extents()
        lo = c - ext - meso.origin
        hi = meso.origin + meso.size - c - ext
        tol = 1e-9 * float(meso.size.max())
        walls = np.flatnonzero((np.minimum(lo, hi) < meso.wall_gap - tol).any(axis=1))
    return {"pairs": pairs[bad], "walls": walls, "pairs_tested": int(len(pairs))}
