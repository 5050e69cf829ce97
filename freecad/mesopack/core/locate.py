"""Which inclusion a point belongs to: the per-element phase split of a mesh (materials per size class, stresses
per class) without a new mesh group per class.

For each point the inclusion with the smallest normalised radius ``rho = |diag(1/l) R (x - c)|`` is returned
(``rho < 1`` inside, ``= 1`` on the surface), over the inclusions whose centre lies within the largest semi-axis
of the point (no other inclusion can contain it), with the minimum image on periodic structures. Pure
numpy/scipy.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["locate"]


def _rho2(meso, idx, d):
    """Squared normalised radius of the offsets ``d`` (m, 3) from inclusions ``idx`` (m,)."""
    y = np.einsum("mkj,mj->mk", meso.axes[idx], d) / meso.semi_axes[idx]
    return np.einsum("mk,mk->m", y, y)


def _offsets(meso, x, idx):
    d = x - meso.centers[idx]
    if meso.boundary == "periodic":
        d -= meso.size * np.round(d / meso.size)
    return d


def locate(meso, points, k=16, chunk=200_000):
    """For ``points`` (m, 3): ``(index, rho)``, the inclusion of least normalised radius among those that could
    contain the point, and that radius (inf, index -1 where no inclusion centre lies within reach)."""
    x = np.asarray(points, float).reshape(-1, 3)
    m = len(x)
    index = np.full(m, -1, dtype=np.int64)
    rho = np.full(m, np.inf)
    n = len(meso)
    if n == 0 or m == 0:
        return index, rho
    reach = float(meso.semi_axes[:, 0].max()) * (1 + 1e-9)
    o = meso.origin
    if meso.boundary == "periodic":
        L = meso.size

        def wrap(p):
            q = np.mod(p - o, L)
            return np.where(q >= L, q - L, q)
        tree = cKDTree(wrap(meso.centers), boxsize=L)
        xq = wrap(x)
    else:
        tree = cKDTree(meso.centers - o)
        xq = x - o
    k = min(k, n)
    for s in range(0, m, chunk):
        e = min(s + chunk, m)
        dist, nb = tree.query(xq[s:e], k=k, distance_upper_bound=reach)
        dist, nb = dist.reshape(e - s, k), nb.reshape(e - s, k)
        found = nb < n
        rows, cols = np.nonzero(found)
        r2 = np.full((e - s, k), np.inf)
        r2[rows, cols] = _rho2(meso, nb[rows, cols], _offsets(meso, x[s + rows], nb[rows, cols]))
        best = np.argmin(r2, axis=1)
        ok = np.isfinite(r2[np.arange(e - s), best])
        index[s:e][ok] = nb[np.arange(e - s), best][ok]
        rho[s:e][ok] = np.sqrt(r2[np.arange(e - s), best][ok])
        # the k nearest centres were all within reach and none contains the point: an inclusion further away
        # (still within reach) might; look at all of them
        full = found.all(axis=1) & (rho[s:e] > 1.0)
        for i in np.nonzero(full)[0]:
            cand = np.asarray(tree.query_ball_point(xq[s + i], reach), dtype=np.int64)
            r2c = _rho2(meso, cand, _offsets(meso, np.repeat(x[s + i][None], len(cand), 0), cand))
            j = int(np.argmin(r2c))
            if np.sqrt(r2c[j]) < rho[s + i]:
                index[s + i], rho[s + i] = cand[j], np.sqrt(r2c[j])
    return index, rho
