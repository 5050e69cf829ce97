"""The packer's stage 5: the exact final check and the fix-up of the (few, tiny) gap violations compaction leaves."""

from __future__ import annotations

import numpy as np

from .overlap import _contact_below, overlap_kernel, separation
from .rotations import box_extents

__all__ = ["FinalCheck"]


class FinalCheck:
    """Mixin of :class:`.packer._Packer` (uses the state and helpers of :class:`.placement.Placement`)."""

    def violations(self, ids=None):
        """Pairs (i, j) violating the exact gap condition, and inclusions violating the walls."""
        ids = np.flatnonzero(self.placed) if ids is None else np.asarray(ids)
        if len(ids) < 2:
            return np.zeros((0, 2), np.int64), ids[~self._wall_ok(self.C[ids], self.Q[ids])]
        a, b = self._neighbour_pairs(ids, self.L[ids], 2e-12 * float(self.size.max()) + 2e-10 * self.gap)
        r = self._min_image(self.C[ids][b] - self.C[ids][a])
        hit = self._too_close(r, self.Q[ids][a], self.Q[ids][b], self.L[ids][a], self.L[ids][b])
        walls = ids[~self._wall_ok(self.C[ids], self.Q[ids])]
        return np.stack([ids[a[hit]], ids[b[hit]]], 1), walls

    def _too_close(self, r, qa, qb, la, lb):
        """The final check's pair test: closer than the gap, or within rounding of it (F < 1 + 1e-10 at no gap,
        distance < gap (1 + 1e-10) + 1e-12 L at a gap), so that an independent exact check, whose shape matrices
        differ in the last bits, cannot find an overlap that this one let through; fix-up pushes such pairs apart
        by at least 1e-9 (1 + |r|)."""
        if not self.gap > 0:
            return _contact_below(r, qa, qb, 1.0 + 1e-10)
        return overlap_kernel(r, qa, qb, la, lb, self.gap * (1.0 + 1e-10) + 1e-12 * float(self.size.max()))

    def fixup(self, rounds=50):
        """Push apart the (few, tiny) exact-gap violations left by compaction; evict what cannot be fixed.
        ``self.checked_clean``: its first check found nothing (the packing is unchanged since and clean)."""
        self.checked_clean = False
        for k in range(rounds):
            pairs, walls = self.violations()
            if len(pairs) == 0 and len(walls) == 0:
                self.checked_clean = k == 0
                return np.zeros(0, np.int64)
            if len(walls) and self.cyl is not None:
                self.C[walls] = self.cyl.clamp(self.C[walls], self.Q[walls], self.wall, self.eps_len)[0]
            elif len(walls):
                # clamp into the box
                q = self.Q[walls]
                ext = box_extents(q) + self.eps_len
                lo = self.origin + self.wall + ext
                hi = self.origin + self.size - self.wall - ext
                self.C[walls] = np.minimum(np.maximum(self.C[walls], lo), hi)
            if len(pairs):
                a, b = pairs[:, 0], pairs[:, 1]
                r = self._min_image(self.C[b] - self.C[a])
                dist, u = separation(r, self.Q[a], self.Q[b])
                d = np.linalg.norm(r, axis=1)
                need = (self.gap - dist) * 1.05 + 1e-9 * (1.0 + d)
                dirn = np.where((dist > 0)[:, None], u, r / np.maximum(d, 1e-12)[:, None])
                wa = self.vol[b] / (self.vol[a] + self.vol[b])
                disp = np.zeros_like(self.C)
                np.add.at(disp, a, -(need * wa)[:, None] * dirn)
                np.add.at(disp, b, (need * (1 - wa))[:, None] * dirn)
                self.C = self._wrap(self.C + disp)
                self.counters["fixup_moves"] += len(pairs)
        pairs, walls = self.violations()
        ev = set(walls.tolist())
        for x, y in pairs.tolist():
            if x not in ev and y not in ev:
                ev.add(x if self.vol[x] < self.vol[y] else y)
        ev = np.array(sorted(ev), np.int64)
        self.placed[ev] = False
        return ev
