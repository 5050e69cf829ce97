"""The packer's stage 4 before issue 11 (``packer.COMPACTION = "legacy"``), kept for comparison.

Everything is shrunk until the waiting inclusions fit (scales 0.95 ... 0.2), then all go back to full size at once
and a collective rearrangement with fixed orientations removes the overlaps (Perram-Wertheim pushes along the
centre lines, Verlet neighbour list); stalls relocate the smaller offenders, jams evict 1 % at a time. The
default stage 4 is :func:`.compaction.grow_compaction`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .overlap import contact_function, separation
from .rotations import box_extents, shape_matrices

__all__ = ["LegacyCompaction"]


class LegacyCompaction:
    """Mixin of :class:`.packer._Packer` (uses the state and helpers of :class:`.placement.Placement`)."""

    def _relax(self, ids, scale, iters, ftarget, cache):
        """Collective rearrangement at a fixed scale: (True, 0) when no working-shape overlap is left, else
        (False, number of overlapping pairs at the last sweep).

        Working shapes: semi-axes scale * l + gap / 2, which lie inside the gap/2 parallel body (so a pair whose
        working shapes overlap is certainly closer than the gap). Pairs whose outer shapes l (1 + gap / (2 c))
        (which contain the parallel body) overlap while the inner ones do not get the exact distance; those
        closer than the gap are pushed as their outer shapes. The gap is thus settled exactly.
        """
        lw = scale * self.L0[ids] + self.gap / 2.0
        qw = shape_matrices(self.R[ids], lw)
        if self.gap > 0:
            ls = scale * self.L0[ids]
            qs = shape_matrices(self.R[ids], ls)
            qo = shape_matrices(self.R[ids], ls * (1.0 + 0.5 * self.gap / ls[:, 2:3]))
            lw = np.maximum(lw, ls * (1.0 + 0.5 * self.gap / ls[:, 2:3]))  # bounding radii for the search
        m = self.L0[ids, 0]  # moves shared in inverse proportion to size (volumes would pin the large ones)
        ext = box_extents(shape_matrices(self.R[ids], scale * self.L0[ids])) + self.eps_len
        lo = self.origin + self.wall + ext
        hi = self.origin + self.size - self.wall - ext
        skin = 0.5 * float(np.median(lw[:, 0]))  # Verlet skin: lists hold until some inclusion moved skin / 2
        fpush = ftarget * (1.0 + 1e-3) ** 2
        def pair_f(c, pa, pb):
            """Effective F of pairs (inf when the bounding spheres are apart), with the exact gap settled."""
            r = self._min_image(c[pb] - c[pa])
            d = np.sqrt(np.einsum("ij,ij->i", r, r))
            out = np.full(len(pa), np.inf)
            near = np.flatnonzero(d < lw[pa, 0] + lw[pb, 0])
            if len(near) == 0:
                return out
            a, b, rn = pa[near], pb[near], r[near]
            F, _ = contact_function(rn, qw[a], qw[b])
            if self.gap > 0:
                # inner shapes apart but outer shapes not: settle with the exact distance; a pair closer than
                # the gap is pushed as its outer shapes (which contain the gap/2 parallel bodies)
                Fo, _ = contact_function(rn, qo[a], qo[b])
                amb = np.flatnonzero((F >= ftarget) & (Fo < ftarget))
                if len(amb):
                    dist, _u = separation(rn[amb], qs[a[amb]], qs[b[amb]])
                    k = amb[dist < self.gap * (1.0 + 1e-7)]
                    F[k] = Fo[k]
            out[near] = F
            return out

        for _ in range(iters):
            self.counters["relax_iterations"] += 1
            c = self.C[ids]
            if cache.get("scale") != scale or \
                    np.max(np.abs(self._min_image(c - cache["c0"]))) > skin / 2.0 / math.sqrt(3.0):
                cache["pairs"] = self._neighbour_pairs(ids, lw - self.gap / 2.0, skin)
                cache["c0"] = c.copy()
                cache["scale"] = scale
                cache["F"] = pair_f(c, *cache["pairs"])
            else:
                # only pairs with a member that moved since the last sweep change
                pa, pb = cache["pairs"]
                mv = cache["moved"]
                idx = np.flatnonzero(mv[pa] | mv[pb])
                if len(idx):
                    cache["F"][idx] = pair_f(c, pa[idx], pb[idx])
            pa, pb = cache["pairs"]
            Fall = cache["F"]
            over = np.flatnonzero(Fall < ftarget)
            n_over = len(over)
            if n_over == 0:
                cache["moved"] = np.zeros(len(ids), bool)
                return True, 0
            a, b, F = pa[over], pb[over], Fall[over]
            cache["depth"] = float(np.sum(np.sqrt(ftarget / np.maximum(F, 1e-12)) - 1.0))
            r = self._min_image(c[b] - c[a])
            dz = np.maximum(np.sqrt(np.einsum("ij,ij->i", r, r)), 1e-12)
            # aim past the acceptance threshold so that the under-relaxed iteration lands above it
            push = dz * (np.sqrt(fpush / np.maximum(F, 1e-12)) - 1.0) + 1e-9
            u = r / dz[:, None]
            wa = m[b] / (m[a] + m[b])  # share of the move taken by a: the smaller moves more
            disp = np.zeros_like(c)
            np.add.at(disp, a, -(push * wa)[:, None] * u)
            np.add.at(disp, b, (push * (1.0 - wa))[:, None] * u)
            moved = np.abs(disp).sum(1) > 0
            c_new = c + 0.8 * disp
            c_new[moved] += 1e-4 * skin * self.rng.standard_normal((int(moved.sum()), 3))
            if self.periodic:
                c_new = self._wrap(c_new)
            else:
                c_new = np.minimum(np.maximum(c_new, lo), hi)
            cache["moved"] = np.any(c_new != c, axis=1)
            self.C[ids] = c_new
        return False, n_over

    def compaction(self, waiting):
        """Shrink, insert the waiting inclusions, then rearrange collectively at full size."""
        t_budget = self.max_time if self.max_time > 0 else math.inf
        waiting = np.asarray(waiting, np.int64)
        s = 1.0
        for s_try in (0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2):
            s = s_try
            self._set_scale(s)
            self.attempts[waiting] = 0
            waiting = self._place_by_class(waiting, max(50, self.n_max), f"compaction (scale {s:.2f})")
            if len(waiting) == 0:
                break
        self._say(f"compaction: all inclusions in at scale {s:.2f}" if len(waiting) == 0 else
                  f"compaction: {len(waiting)} inclusions did not fit even at scale {s:.2f}")
        ids = np.flatnonzero(self.placed)
        self._set_scale(1.0)
        ftarget = (1.0 + 2e-4) ** 2
        cache = {}
        ok, n_over = self._relax(ids, 1.0, 1, ftarget, cache)
        n0 = best = max(1, n_over)
        self._stage_start(0.95)
        best_depth = cache.get("depth", math.inf)
        since_best = 0
        sweeps = 0
        evictions = 0
        while not ok:
            if time.perf_counter() - self.t0 > t_budget:
                self._say(f"compaction: time budget of {t_budget:g} s reached")
                break
            ok, n_over = self._relax(ids, 1.0, 25, ftarget, cache)
            sweeps += 25
            self.counters["compaction_steps"] += 1
            depth = cache.get("depth", 0.0)
            if n_over < 0.95 * best or depth < 0.9 * best_depth:
                best, best_depth, since_best = min(best, n_over), min(best_depth, depth), 0
            else:
                since_best += 25
            if not ok and (since_best >= 400 or sweeps >= 500) and n_over > len(ids):
                # a global jam (more overlapping pairs than inclusions after 500 sweeps or 400 without progress):
                # neither relocation nor evicting 1 % at a time gets anywhere in reasonable time
                self._say(f"compaction: stalled (jammed) with {n_over} overlapping pairs after {sweeps} sweeps")
                break
            if not ok and since_best >= 400:
                # stalled: the smaller inclusion of each pair still overlapping tries a place elsewhere
                if self._relocate(ids, 1.0):
                    ok, n_over = self._relax(ids, 1.0, 1, ftarget, cache)
                cache.clear()
                if not ok and (since_best >= (2000 if evictions == 0 else 400) or sweeps >= 30000):
                    if evictions == 0:
                        first_jam = n_over
                    # stalled: 25 evictions, the sweep cap, or evictions that do not thin the jam (three of them
                    # left more than 90 % of the overlapping pairs: a global jam, the rest would take long)
                    if evictions >= 25 or sweeps >= 30000 or (evictions >= 3 and n_over > 0.9 * first_jam):
                        self._say(f"compaction: stalled with {n_over} overlapping pairs after {sweeps} sweeps")
                        break
                    # jammed with this many: take out the smaller inclusion of each overlapping pair, go on
                    ev = self._evict_overlaps(ids, limit=max(1, len(ids) // 100))
                    evictions += 1
                    waiting = np.r_[waiting, ev]
                    ids = np.flatnonzero(self.placed)
                    self._say(f"compaction: jammed with {n_over} overlapping pairs after {sweeps} sweeps; "
                              f"{len(ev)} inclusions taken out")
                    ok, n_over = self._relax(ids, 1.0, 1, ftarget, cache)
                    best, best_depth, since_best = max(1, n_over), cache.get("depth", math.inf), 0
            self._poll_stage(1.0 - min(n_over, n0) / n0,
                       f"compaction: {n_over} overlapping pairs left ({len(ids)} inclusions)")
        self._say(f"compaction: {'resolved' if ok else 'NOT resolved'} after {sweeps} rearrangement sweeps")
        if not ok:
            # keep what fits: take out the smaller offenders
            waiting = np.r_[waiting, self._evict_overlaps(ids)]
        if len(waiting):
            # what is still waiting gets trials in the free space left, at full size
            self._set_scale(1.0)
            waiting = self._place_by_class(np.unique(waiting), self.n_max, "final insertion", free_space=True)
        return waiting


    def _relocate(self, ids, scale):
        """Take the smaller inclusion of every pair still overlapping at ``scale`` out and place it again
        elsewhere (free-space take-and-place at that scale). True when all found a place; else undo."""
        lw = scale * self.L0[ids] + self.gap / 2.0
        qw = shape_matrices(self.R[ids], lw)
        a, b = self._neighbour_pairs(ids, lw - self.gap / 2.0, 0.0)
        r = self._min_image(self.C[ids][b] - self.C[ids][a])
        F, _ = contact_function(r, qw[a], qw[b])
        over = F < 1.0
        a, b = a[over], b[over]
        if len(a) == 0:
            return True
        vol = self.vol[ids]
        movers = np.unique(np.where(vol[a] <= vol[b], a, b))
        if len(movers) > max(8, len(ids) // 20):
            return False
        movers = ids[movers]
        keep_c, keep_r = self.C[movers].copy(), self.R[movers].copy()
        self.placed[movers] = False
        self._set_scale(scale)
        self.attempts[movers] = 0
        back = self._place_by_class(movers, 100, "compaction: relocating")
        self.counters["relocations"] = self.counters.get("relocations", 0) + len(movers)
        if len(back):
            self.placed[movers] = True
            self.C[movers], self.R[movers] = keep_c, keep_r
            self._set_scale(scale)
            return False
        return True
