"""Uniform grid over the box: which placed inclusions may be near a point (the take-and-place neighbour search).

Each inclusion is registered in every cell its bounding sphere touches (cells of edge about the smallest
inclusion's diameter plus the gap); a query returns the inclusions registered in the cells its own bounding sphere
touches. Cells hold a fixed number of slots (grown when full). With periodic boundaries cell indices wrap.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Grid"]


class Grid:
    """Uniform grid over the box; each inclusion is registered in every cell its bounding box touches."""

    def __init__(self, origin, size, h, periodic, cap=16):
        self.origin = np.asarray(origin, float)
        self.size = np.asarray(size, float)
        self.n = np.maximum(1, np.floor(self.size / h)).astype(np.int64)
        self.h = self.size / self.n
        self.periodic = periodic
        self.ncell = int(np.prod(self.n))
        self.cells = np.full((self.ncell, cap), -1, dtype=np.int32)
        self.cnt = np.zeros(self.ncell, dtype=np.int32)

    def cells_of(self, centers, radius):
        """(m, S) flat cell indices touched by spheres (centre, radius); -1 where unused."""
        centers = np.atleast_2d(centers)
        radius = np.broadcast_to(np.asarray(radius, float), (len(centers),))
        rel = centers - self.origin
        lo = np.floor((rel - radius[:, None]) / self.h).astype(np.int64)
        hi = np.floor((rel + radius[:, None]) / self.h).astype(np.int64)
        if not self.periodic:  # only the cells inside the grid (a span clipped to n must start at a real cell)
            lo = np.clip(lo, 0, self.n - 1)
            hi = np.clip(hi, 0, self.n - 1)
        span = np.minimum((hi - lo).max(axis=0) + 1, self.n) if len(centers) else np.ones(3, np.int64)
        off = np.stack(np.meshgrid(*[np.arange(s) for s in span], indexing="ij"), -1).reshape(-1, 3)
        idx = lo[:, None, :] + off[None, :, :]  # (m, S, 3)
        valid = np.all(idx <= np.maximum(hi, lo + 0)[:, None, :], axis=2)
        if self.periodic:
            idx %= self.n
            # a span clipped to n already covers every cell once
        else:
            valid &= np.all((idx >= 0) & (idx < self.n), axis=2)
        flat = (idx[..., 0] * self.n[1] + idx[..., 1]) * self.n[2] + idx[..., 2]
        return np.where(valid, flat, -1)

    def _groups(self, radius):
        """Index groups of like reach (cells_of pads every row to the largest span of its batch)."""
        radius = np.asarray(radius, float)
        span = np.ceil(2.0 * radius / self.h.min()).astype(np.int64)
        if len(span) == 0 or span.min() == span.max():
            return [np.arange(len(span))]
        order = np.argsort(span, kind="stable")
        cuts = np.flatnonzero(np.diff(span[order])) + 1
        return np.split(order, cuts)

    def insert(self, ids, centers, radius):
        if len(ids) == 0:
            return
        radius = np.broadcast_to(np.asarray(radius, float), (len(ids),))
        groups = self._groups(radius)
        if len(groups) > 1:
            ids = np.asarray(ids)
            for g in groups:
                self.insert(ids[g], centers[g], radius[g])
            return
        cells = self.cells_of(centers, radius)
        owner = np.repeat(np.asarray(ids, np.int32), cells.shape[1])
        flat = cells.reshape(-1)
        keep = flat >= 0
        flat, owner = flat[keep], owner[keep]
        order = np.argsort(flat, kind="stable")
        flat, owner = flat[order], owner[order]
        start = np.r_[0, np.flatnonzero(np.diff(flat)) + 1]
        counts = np.diff(np.r_[start, len(flat)])
        rank = np.arange(len(flat)) - np.repeat(start, counts)
        pos = self.cnt[flat] + rank
        need = int(pos.max()) + 1 if len(pos) else 0
        if need > self.cells.shape[1]:
            grow = np.full((self.ncell, max(need, 2 * self.cells.shape[1])), -1, dtype=np.int32)
            grow[:, : self.cells.shape[1]] = self.cells
            self.cells = grow
        self.cells[flat, pos] = owner
        self.cnt[flat[start]] += counts.astype(np.int32)

    def remove(self, ids, centers, radius):
        """Remove inclusions ``ids`` registered at ``centers`` with ``radius`` (their cells are recomputed)."""
        ids = np.asarray(ids, np.int32)
        if len(ids) == 0:
            return
        rows = np.unique(self.cells_of(centers, radius))
        rows = rows[rows >= 0]
        for r in rows:
            row = self.cells[r]
            keep = row[(row >= 0) & ~np.isin(row, ids)]
            row[:] = -1
            row[: len(keep)] = keep
            self.cnt[r] = len(keep)

    def candidates(self, centers, radius):
        """Pairs (k, j): query k's cells hold inclusion j. Unique pairs, sorted by k then j."""
        centers = np.atleast_2d(centers)
        radius = np.broadcast_to(np.asarray(radius, float), (len(centers),))
        groups = self._groups(radius)
        if len(groups) > 1:
            ks, js = [], []
            for g in groups:
                k, j = self.candidates(centers[g], radius[g])
                ks.append(g[k])
                js.append(j)
            k, j = np.concatenate(ks), np.concatenate(js)
            o = np.lexsort((j, k))
            return k[o], j[o]
        cells = self.cells_of(centers, radius)
        m, s = cells.shape
        safe = np.where(cells >= 0, cells, 0)
        ids = self.cells[safe]  # (m, S, K)
        ids = np.where((cells >= 0)[..., None], ids, -1)
        k = np.broadcast_to(np.arange(m)[:, None, None], ids.shape)
        mask = ids >= 0
        key = k[mask].astype(np.int64) * (1 << 31) + ids[mask]
        key = np.unique(key)
        return (key >> 31).astype(np.int64), (key & ((1 << 31) - 1)).astype(np.int64)
