"""Uniform grid over the box: which placed inclusions may be near a trial (the take-and-place neighbour search).

Each inclusion is registered in every cell its axis-aligned bounding box touches (the box of the exact x/y/z
extents, grown by half the gap: a needle's box is far smaller than its bounding sphere's); a query box returns the
inclusions registered in the cells it touches whose boxes overlap it. Cells hold a fixed number of slots (grown
when full).

Candidates are found without sorting: the (query, cell) list and the (query, cell, slot) list are expanded exactly
from the cell counts (no padding to the fullest cell), and a pair whose cell ranges share several cells is kept
only in one of them, the cell at the componentwise maximum of the two ranges' low corners (the low corner of their
intersection). With periodic boundaries cell indices wrap, and there the duplicates are removed by sorting.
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
        # per slot: bit 0/1/2 set where the cell is the first of the inclusion's range along x/y/z
        self.flags = np.zeros((self.ncell, cap), dtype=np.int8)
        # per registered id: its box (centre, half extents; low corner and minus the high corner)
        self.ext = np.zeros((0, 3))
        self.cen = np.zeros((0, 3))
        self.box = np.zeros((0, 6))

    # ---------------------------------------------------------------- cell ranges
    def ranges(self, centers, ext):
        """Cell ranges (lo, span), each (m, 3), of boxes (centre, half extents ``ext``: (m, 3), (m,) or a
        scalar). Without periodic images the ranges are clipped to the grid; with them a span is at most n (the
        low corner is wrapped into the grid)."""
        centers = np.atleast_2d(np.asarray(centers, float))
        ext = np.broadcast_to(np.asarray(ext, float).reshape(-1, 1) if np.ndim(ext) == 1 else ext,
                              centers.shape)
        rel = centers - self.origin
        lo = np.floor((rel - ext) / self.h).astype(np.int64)
        hi = np.floor((rel + ext) / self.h).astype(np.int64)
        if self.periodic:
            span = np.minimum(hi - lo + 1, self.n)
            lo %= self.n
        else:
            lo = np.clip(lo, 0, self.n - 1)
            hi = np.clip(hi, 0, self.n - 1)
            span = hi - lo + 1
        return lo, span

    def _expand(self, lo, span):
        """The (row, flat cell, first-cell flags) of every cell in the ranges, row by row (exact, no padding).
        Bit 0/1/2 of the flags: the cell is the first of its range along x/y/z."""
        ncq = np.prod(span, axis=1)
        row = np.repeat(np.arange(len(lo)), ncq)
        t = np.arange(len(row)) - np.repeat(np.cumsum(ncq) - ncq, ncq)
        sz = span[row, 2]
        syz = span[row, 1] * sz
        ox, rest = np.divmod(t, syz)
        oy, oz = np.divmod(rest, sz)
        first = (ox == 0) * 1 + (oy == 0) * 2 + (oz == 0) * 4
        ix, iy, iz = lo[row, 0] + ox, lo[row, 1] + oy, lo[row, 2] + oz
        if self.periodic:
            ix, iy, iz = ix % self.n[0], iy % self.n[1], iz % self.n[2]
        flat = (ix * self.n[1] + iy) * self.n[2] + iz
        return row, flat, first.astype(np.int8)

    # ---------------------------------------------------------------- registration
    def _remember(self, ids, lo, ext, centers):
        top = int(ids.max()) + 1
        if top > len(self.cen):
            k = max(top, 2 * len(self.cen))
            self.ext = np.r_[self.ext, np.zeros((k - len(self.ext), 3))]
            self.cen = np.r_[self.cen, np.zeros((k - len(self.cen), 3))]
            self.box = np.r_[self.box, np.zeros((k - len(self.box), 6))]
        self.ext[ids] = ext
        self.cen[ids] = centers
        self.box[ids, :3] = centers - ext
        self.box[ids, 3:] = -(centers + ext)

    @staticmethod
    def _ext(ext, shape):
        ext = np.asarray(ext, float)
        return np.broadcast_to(ext.reshape(-1, 1) if ext.ndim == 1 else ext, shape)

    def insert(self, ids, centers, ext):
        """Register inclusions ``ids`` with boxes (centre, half extents ``ext``: (m, 3), (m,) or a scalar)."""
        ids = np.asarray(ids, np.int64)
        if len(ids) == 0:
            return
        centers = np.atleast_2d(np.asarray(centers, float))
        ext = self._ext(ext, centers.shape)
        lo, span = self.ranges(centers, ext)
        self._remember(ids, lo, ext, centers)
        row, flat, first = self._expand(lo, span)
        owner = ids[row].astype(np.int32)
        order = np.argsort(flat, kind="stable")
        flat, owner, first = flat[order], owner[order], first[order]
        start = np.r_[0, np.flatnonzero(np.diff(flat)) + 1]
        counts = np.diff(np.r_[start, len(flat)])
        rank = np.arange(len(flat)) - np.repeat(start, counts)
        pos = self.cnt[flat] + rank
        need = int(pos.max()) + 1 if len(pos) else 0
        if need > self.cells.shape[1]:
            cap = max(need, 2 * self.cells.shape[1])
            grow = np.full((self.ncell, cap), -1, dtype=np.int32)
            grow[:, : self.cells.shape[1]] = self.cells
            self.cells = grow
            grow = np.zeros((self.ncell, cap), dtype=np.int8)
            grow[:, : self.flags.shape[1]] = self.flags
            self.flags = grow
        self.cells[flat, pos] = owner
        self.flags[flat, pos] = first
        self.cnt[flat[start]] += counts.astype(np.int32)

    def remove(self, ids):
        """Remove inclusions ``ids`` (from the cells they were registered in)."""
        ids = np.asarray(ids, np.int64)
        if len(ids) == 0:
            return
        lo, span = self.ranges(self.cen[ids], self.ext[ids])
        _, flat, _ = self._expand(lo, span)
        for r in np.unique(flat):
            row, fl = self.cells[r], self.flags[r]
            keep = (row >= 0) & ~np.isin(row, ids)
            kr, kf = row[keep], fl[keep]
            row[:] = -1
            fl[:] = 0
            row[: len(kr)] = kr
            fl[: len(kf)] = kf
            self.cnt[r] = len(kr)

    # ---------------------------------------------------------------- queries
    def candidates(self, centers, ext):
        """Pairs (k, j): query box k (centre, half extents ``ext``) overlaps the box of registered inclusion j.
        Each pair once, grouped by k in ascending order (in the periodic case sorted by k, then j)."""
        centers = np.atleast_2d(np.asarray(centers, float))
        ext = self._ext(ext, centers.shape)
        empty = np.zeros(0, np.int64)
        if len(centers) == 0:
            return empty, empty
        lo, span = self.ranges(centers, ext)
        row, flat, first = self._expand(lo, span)
        cnt = self.cnt[flat]
        occupied = cnt > 0
        row, flat, first, cnt = row[occupied], flat[occupied], first[occupied], cnt[occupied]
        if len(cnt) == 0:
            return empty, empty
        csum = np.cumsum(cnt)
        cap = self.cells.shape[1]
        idx = np.repeat(flat * cap - (csum - cnt), cnt) + np.arange(int(csum[-1]))
        j = self.cells.reshape(-1)[idx]
        code = np.repeat(row * 8 + first, cnt)
        if self.periodic:
            key = np.unique((code >> 3) * (1 << 31) + j)
            k, j = key >> 31, key & ((1 << 31) - 1)
            r = self.cen[j] - centers[k]
            r = r - self.size * np.round(r / self.size)
            s = ext[k] + self.ext[j]
            hit = (np.abs(r[:, 0]) <= s[:, 0]) & (np.abs(r[:, 1]) <= s[:, 1]) & (np.abs(r[:, 2]) <= s[:, 2])
            return k[hit], j[hit]
        # the pair's one cell: along each axis the first cell of the query's range or of the inclusion's
        keep = ((code | self.flags.reshape(-1)[idx]) & 7) == 7
        k, j = code[keep] >> 3, j[keep].astype(np.int64)
        # the boxes themselves (cells are coarser): low corners below the other's high corners
        qb = np.concatenate([centers + ext, -(centers - ext)], 1)
        # all six comparisons true: each row of six booleans read as three uint16 of two true bytes (0x0101),
        # twice as fast as all(axis=1)
        le = np.ascontiguousarray(self.box[j] <= qb[k]).view(np.uint16)
        hit = (le[:, 0] == 0x0101) & (le[:, 1] == 0x0101) & (le[:, 2] == 0x0101)
        return k[hit], j[hit]
