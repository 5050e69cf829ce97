"""The packer: from a mix to a dense, exact, non-overlapping packing of ellipsoids.

Stages (see the README, "How MesoPack packs"):

1. **Population.** The grading curve and the target fraction give the volume of each class and prototype, and
   whole inclusion counts (remainders carried down the classes, so cumulative volumes are off by at most half
   an inclusion).
2. **Take-and-place (the paper's method, batched).** Largest class first. Each round gives every inclusion of the
   class that is still waiting one trial: a random orientation (uniform over SO(3)) and a random centre. Centres
   are drawn from *free space* only: a voxel map marks the voxels whose centre lies inside an already placed
   inclusion grown by the new one's smallest semi-axis plus the gap (no centre there can be feasible), and trial
   centres are drawn uniformly in the remaining voxels. Every trial is checked exactly (walls by the ellipsoid's
   exact extents, neighbours found through a uniform grid, then the exact overlap test with the minimum gap).
   Trials of one round are accepted in order, also against each other. An inclusion gets at most N_max trials.
3. **Dislocation (the paper's step).** An inclusion still not placed after N_max trials keeps its last trial;
   the neighbours it overlaps are shifted away from it along the centre line until the circumscribed spheres
   touch (plus the gap); the move is kept only when no shifted neighbour overlaps anything or leaves the box.
4. **Compaction (beyond the paper), when inclusions are still waiting** (:mod:`.compaction`). All inclusions are
   shrunk about their centres by a common factor s < 1 (which keeps them disjoint), the waiting ones are placed at
   that scale by take-and-place (those that still do not fit at smaller scales of their own), then all go back to
   full size at once and a collective, vectorised relaxation removes the overlaps: each overlapping pair is pushed
   apart by the exact amount given by the Perram-Wertheim contact function (F(k r) = k^2 F(r)), partly by moving
   the centres along the centre line and partly by *turning* both inclusions so that their PW contact points move
   apart along the contact normal; walls are hard constraints; the neighbour list (Verlet skin) is reused over
   many sweeps. A jam takes out the smaller inclusions of the overlapping pairs (1 % at a time), which get
   free-space trials at the end. When compaction follows, the paper's dislocation step is given up after 50 tries
   below 5 % success. The previous stage 4 (rearrangement at full size, fixed orientations) is kept as
   ``COMPACTION = "legacy"``.
5. **Check.** Every output is checked exactly (all pairs within reach, minimum gap, walls); anything left that
   could not be placed is reported as a shortfall.

Everything is driven by one ``numpy.random.Generator`` seeded from the mix (or ``seed``): the same input and
seed give the same output, bit for bit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .compaction import grow_compaction, neighbour_pairs
from .mesostructure import Mesostructure
from .mix import FRACTION_TOL, MAX_FRACTION, Mix, MixError
from .overlap import contact_function, overlap_kernel, separation
from .rotations import box_extents, random_axes, shape_matrices

__all__ = ["pack", "PackCancelled", "PackResult", "population", "FRACTION_TOL"]


#: sphere prefilters keep pairs up to this factor beyond the sum of the bounding radii (exactly touching spheres
#: must reach the exact test: rounding decides whether they overlap)
_REACH = 1.0 + 1e-9

#: Stage 4: "grow" (growth with relaxation and rotations, :mod:`.compaction`) or "legacy" (the rearrangement at
#: full size with fixed orientations, kept for comparison).
COMPACTION = "grow"


class PackCancelled(Exception):
    """The caller's cancel hook asked the packer to stop; nothing is returned."""


@dataclass
class PackResult:
    meso: Mesostructure
    stats: dict
    ok: bool
    log: list = field(default_factory=list)


# ------------------------------------------------------------------------------------------------ population
def population(mix: Mix, fraction=None):
    """Arrays describing every inclusion to place, largest class first: sieve (n,), semi_axes (n, 3)."""
    targets = mix.class_targets(fraction)
    sieve, semi = [], []
    for c in targets:
        for p in c["prototypes"]:
            sieve += [c["sieve"]] * p["count"]
            semi += [p["semi_axes"]] * p["count"]
    return np.array(sieve, dtype=float), np.array(semi, dtype=float).reshape(-1, 3), targets


# ------------------------------------------------------------------------------------------------ grid
class _Grid:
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


# ------------------------------------------------------------------------------------------------ packer
class _Packer:
    def __init__(self, mix, sieve, semi, rng, progress, cancel, n_max, max_time):
        self.mix = mix
        self.rng = rng
        self.progress = progress
        self.cancel = cancel
        self.n_max = n_max
        self.max_time = max_time
        self.t0 = time.perf_counter()
        self.periodic = mix.boundary == "periodic"
        self.origin = np.asarray(mix.origin, float)
        self.size = np.asarray(mix.size, float)
        self.gap = float(mix.min_gap)
        self.wall = float(mix.wall_gap) if not self.periodic else 0.0
        n = len(sieve)
        self.N = n
        self.eps_len = 1e-9 * float(self.size.max())  # clamps land this far inside, clear of rounding
        self.sieve = sieve
        self.L0 = semi  # (n, 3) a >= b >= c, full size
        self.L = semi.copy()  # current size (scaled while compacting)
        self.scale = 1.0
        self.vol = 4.0 / 3.0 * math.pi * np.prod(semi, axis=1)
        self.vtarget = float(self.vol.sum())
        self.C = np.zeros((n, 3))
        self.R = np.zeros((n, 3, 3))
        self.Q = np.zeros((n, 3, 3))
        self.placed = np.zeros(n, bool)
        self.attempts = np.zeros(n, np.int64)
        self.counters = {"trials": 0, "exact_tests": 0, "dislocation_tries": 0, "dislocation_ok": 0,
                         "compaction_steps": 0, "relax_iterations": 0, "fixup_moves": 0}
        self.log = []
        rmin_all = semi[:, 0].min() if n else 1.0
        h = max(2.0 * rmin_all + self.gap, float(self.size.max()) / 160.0)
        self.grid = _Grid(self.origin, self.size, h, self.periodic)

    # ------------------------------------------------------------------ helpers
    def _say(self, msg):
        self.log.append(msg)

    def _poll(self, done, msg):
        if self.cancel is not None and self.cancel():
            raise PackCancelled("packing cancelled")
        if self.progress is not None:
            self.progress(float(min(max(done, 0.0), 1.0)), msg)

    def _placed_volume(self):
        return float(self.vol[self.placed].sum())

    def _min_image(self, r):
        if self.periodic:
            r = r - self.size * np.round(r / self.size)
        return r

    def _wrap(self, c):
        if self.periodic:
            c = self.origin + np.mod(c - self.origin, self.size)
        return c

    def _wall_ok(self, c, q):
        if self.periodic:
            return np.ones(len(c), bool)
        ext = box_extents(q)
        lo = c - ext - self.origin
        hi = self.origin + self.size - c - ext
        return np.all((lo >= self.wall) & (hi >= self.wall), axis=1)

    def _conflicts_with_placed(self, cc, qc, lc, ids_exclude=None):
        """(m,) bool: candidate k conflicts with a placed inclusion (exact, with gap)."""
        m = len(cc)
        bad = np.zeros(m, bool)
        if m == 0 or not self.placed.any():
            return bad
        rad = lc[:, 0] + self.gap / 2.0
        k, j = self.grid.candidates(cc, rad)
        if ids_exclude is not None and len(k):
            keep = ~np.isin(j, ids_exclude)
            k, j = k[keep], j[keep]
        if len(k) == 0:
            return bad
        r = self._min_image(self.C[j] - cc[k])
        d = np.sqrt(np.einsum("ij,ij->i", r, r))
        near = d < (lc[k, 0] + self.L[j, 0] + self.gap) * _REACH  # touching spheres stay in (rounding)
        k, j, r, d = k[near], j[near], r[near], d[near]
        sure = d < lc[k, 2] + self.L[j, 2]  # inscribed spheres overlap
        bad[np.unique(k[sure])] = True
        test = ~sure & ~bad[k]
        if np.any(test):
            k2, j2 = k[test], j[test]
            self.counters["exact_tests"] += len(k2)
            hit = overlap_kernel(r[test], qc[k2], self.Q[j2], lc[k2], self.L[j2], self.gap)
            bad[np.unique(k2[hit])] = True
        return bad

    def _mutual_conflicts(self, cc, qc, lc):
        """Pairs (a, b), a < b, among candidates that conflict (exact)."""
        m = len(cc)
        if m < 2:
            return np.zeros((0, 2), np.int64)
        reach = 2.0 * lc[:, 0].max() + self.gap
        if self.periodic:
            pts = np.mod(cc - self.origin, self.size)
            pts = np.minimum(pts, np.nextafter(self.size, 0))
            tree = cKDTree(pts, boxsize=self.size)
        else:
            tree = cKDTree(cc)
        pairs = tree.query_pairs(reach, output_type="ndarray")
        if len(pairs) == 0:
            return pairs
        a, b = pairs[:, 0], pairs[:, 1]
        r = self._min_image(cc[b] - cc[a])
        d = np.sqrt(np.einsum("ij,ij->i", r, r))
        near = d < (lc[a, 0] + lc[b, 0] + self.gap) * _REACH
        a, b, r, d = a[near], b[near], r[near], d[near]
        sure = d < lc[a, 2] + lc[b, 2]
        hit = sure.copy()
        t = ~sure
        if np.any(t):
            hit[t] = overlap_kernel(r[t], qc[a[t]], qc[b[t]], lc[a[t]], lc[b[t]], self.gap)
        out = np.stack([a[hit], b[hit]], 1)
        return out[np.lexsort((out[:, 1], out[:, 0]))] if len(out) else out

    def _accept(self, ids, cc, rc, qc):
        self.C[ids] = cc
        self.R[ids] = rc
        self.Q[ids] = qc
        self.placed[ids] = True
        self.grid.insert(ids, cc, self.L[ids, 0] + self.gap / 2.0)

    # ------------------------------------------------------------------ free-space sampling
    def _free_map(self):
        """Voxel map for free-space sampling of trial centres (one per scale, updated as inclusions are placed).

        A voxel is blocked when its centre lies inside a placed inclusion grown by the smallest semi-axis of all
        inclusions plus the gap (semi-axes inflated, which stays inside the parallel body): no trial centre can be
        feasible there, so trials are drawn uniformly in the voxels left.
        """
        fm = getattr(self, "_fm", None)
        if fm is not None:
            if fm["stale"]:
                fm["free"] = np.flatnonzero(~fm["blocked"].reshape(-1))
                fm["stale"] = 0
            return fm
        c_new = float(self.L[:, 2].min())
        vox = max(c_new, float(self.size.max()) / 100.0)
        nv = np.maximum(1, np.floor(self.size / vox)).astype(np.int64)
        fm = {"nv": nv, "hv": self.size / nv, "grow": c_new + self.gap, "blocked": np.zeros(tuple(nv), bool)}
        self._mark(fm, np.flatnonzero(self.placed))
        fm["free"] = np.flatnonzero(~fm["blocked"].reshape(-1))
        fm["stale"] = 0
        self._fm = fm
        return fm

    def _mark(self, fm, ids):
        nv, hv, blocked = fm["nv"], fm["hv"], fm["blocked"]
        ids = ids[np.argsort(self.L[ids, 0], kind="stable")]  # chunks of like sizes: like voxel spans
        for chunk in np.array_split(ids, max(1, len(ids) // 128)):
            if len(chunk) == 0:
                continue
            lg = self.L[chunk] + fm["grow"]
            qi = shape_matrices(self.R[chunk], 1.0 / lg)  # inverse of the grown shape matrix
            rad = lg[:, 0]
            rel = self.C[chunk] - self.origin
            lo = np.floor((rel - rad[:, None]) / hv - 0.5).astype(np.int64)
            span = int(np.ceil(2.0 * rad.max() / hv.min())) + 2
            k = np.arange(span)
            # voxel-centre offsets per axis, (m, span); the quadratic form is separable in x, y, z
            dx = [((lo[:, i:i + 1] + k) + 0.5) * hv[i] - rel[:, i:i + 1] for i in range(3)]
            if self.periodic:
                dx = [d - self.size[i] * np.round(d / self.size[i]) for i, d in enumerate(dx)]
            x = dx[0][:, :, None, None]
            y = dx[1][:, None, :, None]
            z = dx[2][:, None, None, :]
            q = (qi[:, 0, 0, None, None, None] * x * x + qi[:, 1, 1, None, None, None] * y * y
                 + qi[:, 2, 2, None, None, None] * z * z + 2.0 * qi[:, 0, 1, None, None, None] * x * y
                 + 2.0 * qi[:, 0, 2, None, None, None] * x * z + 2.0 * qi[:, 1, 2, None, None, None] * y * z)
            p, i, j, l = np.nonzero(q < 1.0)
            ix, iy, iz = lo[p, 0] + i, lo[p, 1] + j, lo[p, 2] + l
            if self.periodic:
                ix, iy, iz = ix % nv[0], iy % nv[1], iz % nv[2]
            else:
                ok = (ix >= 0) & (ix < nv[0]) & (iy >= 0) & (iy < nv[1]) & (iz >= 0) & (iz < nv[2])
                ix, iy, iz = ix[ok], iy[ok], iz[ok]
            blocked[ix, iy, iz] = True
        fm["stale"] = 1

    def _sample_centers(self, m, fm):
        if fm is None:
            return self.origin + self.rng.random((m, 3)) * self.size
        free = fm["free"]
        pick = free[self.rng.integers(0, len(free), m)]
        ijk = np.stack(np.unravel_index(pick, tuple(fm["nv"])), 1)
        return self.origin + (ijk + self.rng.random((m, 3))) * fm["hv"]

    # ------------------------------------------------------------------ stage 2: take-and-place
    def take_and_place(self, ids, n_max, stage="take-and-place", free_space=False):
        """Place inclusions ``ids`` at their current size ``self.L``, up to n_max trials each.

        Returns the ids not placed.
        """
        waiting = np.asarray(ids, np.int64)
        if len(waiting) == 0:
            return waiting
        batch_cap = 4096
        fm = None  # free-space sampling starts once plain uniform trials begin to fail
        if (free_space or getattr(self, "_fm", None) is not None) and self.placed.any():
            fm = self._free_map()
        while len(waiting):
            if fm is not None:
                fm = self._free_map()
                if len(fm["free"]) == 0:
                    break
            now = waiting[:batch_cap]
            # few left: several trials each in one round (vectorised), at most one accepted per inclusion
            rep = int(max(1, min(64, 1024 // len(now), n_max - self.attempts[now].max())))
            self.attempts[now] += rep - 1
            now = np.repeat(now, rep)
            m = len(now)
            rc = random_axes(self.rng, m)
            cc = self._sample_centers(m, fm)
            lc = self.L[now]
            qc = shape_matrices(rc, lc)
            self.attempts[now[::rep]] += 1
            self.counters["trials"] += m
            ok = self._wall_ok(cc, qc)
            cand = np.flatnonzero(ok)
            bad = self._conflicts_with_placed(cc[cand], qc[cand], lc[cand])
            cand = cand[~bad]
            if rep > 1 and len(cand):
                _, first = np.unique(now[cand], return_index=True)
                cand = cand[np.sort(first)]
            if len(cand) > 1:
                pairs = self._mutual_conflicts(cc[cand], qc[cand], lc[cand])
                if len(pairs):
                    take = np.ones(len(cand), bool)
                    later = {}
                    for x, y in pairs.tolist():
                        later.setdefault(y, []).append(x)
                    for y in sorted(later):
                        if any(take[x] for x in later[y]):
                            take[y] = False
                    cand = cand[take]
            acc = now[cand]
            if len(acc):
                self._accept(acc, cc[cand], rc[cand], qc[cand])
                if fm is not None:
                    self._mark(fm, acc)
            if fm is None and len(acc) < 0.5 * m and m >= 64 and self.placed.any():
                fm = self._free_map()
            waiting = waiting[~(self.placed[waiting] | (self.attempts[waiting] >= n_max))]
            self._poll(self._placed_volume() / self.vtarget,
                       f"{stage}: {int(self.placed.sum())} of {self.N} inclusions placed")
        left = np.asarray(ids, np.int64)
        return left[~self.placed[left]]

    # ------------------------------------------------------------------ stage 3: dislocation
    def dislocate(self, i):
        """The paper's dislocation step for inclusion i (one try). True when it was placed."""
        self.counters["dislocation_tries"] += 1
        rc = random_axes(self.rng, 1)
        lc = self.L[i:i + 1]
        qc = shape_matrices(rc, lc)
        # a random centre that satisfies the walls (the last of the trials)
        ext = box_extents(qc)[0]
        lo = self.origin + (0 if self.periodic else self.wall + ext)
        hi = self.origin + self.size - (0 if self.periodic else self.wall + ext)
        if np.any(hi < lo):
            return False
        c = lo + self.rng.random(3) * (hi - lo)
        k, j = self.grid.candidates(c[None], lc[:, 0] + self.gap / 2.0)
        if len(j) == 0:
            self._accept(np.array([i]), c[None], rc, qc)
            return True
        r = self._min_image(self.C[j] - c)
        hit = overlap_kernel(r, np.repeat(qc, len(j), 0), self.Q[j], np.repeat(lc, len(j), 0), self.L[j], self.gap)
        nb = j[hit]
        if len(nb) == 0:
            self._accept(np.array([i]), c[None], rc, qc)
            return True
        rn = r[hit]
        dn = np.linalg.norm(rn, axis=1)
        if np.any(dn == 0):
            return False
        # circumscribed spheres just apart (a margin: exactly touching spheres are an overlap to rounding)
        newc = c + rn / dn[:, None] * ((lc[0, 0] + self.L[nb, 0] + self.gap) * _REACH + self.eps_len)[:, None]
        newc = self._wrap(newc)
        if not np.all(self._wall_ok(newc, self.Q[nb])):
            return False
        # shifted neighbours against everyone else (not themselves), the trial and each other
        bad = self._conflicts_with_placed(newc, self.Q[nb], self.L[nb], ids_exclude=nb)
        if np.any(bad):
            return False
        rr = self._min_image(newc - c)
        if np.any(overlap_kernel(rr, np.repeat(qc, len(nb), 0), self.Q[nb], np.repeat(lc, len(nb), 0),
                                 self.L[nb], self.gap)):
            return False
        if len(nb) > 1 and len(self._mutual_conflicts(newc, self.Q[nb], self.L[nb])):
            return False
        self.grid.remove(nb, self.C[nb], self.L[nb, 0] + self.gap / 2.0)
        self.C[nb] = newc
        self._fm = None  # neighbours moved: the free-space map is rebuilt when next needed
        self.grid.insert(nb, newc, self.L[nb, 0] + self.gap / 2.0)
        self._accept(np.array([i]), c[None], rc, qc)
        self.counters["dislocation_ok"] += 1
        return True

    # ------------------------------------------------------------------ stage 4: compaction
    def _set_scale(self, scale):
        """All inclusions at ``scale`` times their size (grid and exact tests follow)."""
        self.scale = float(scale)
        self.L = self.L0 * self.scale
        self._fm = None
        ids = np.flatnonzero(self.placed)
        self.Q[ids] = shape_matrices(self.R[ids], self.L[ids])
        self.grid = _Grid(self.origin, self.size, self.grid.h.min(), self.periodic, cap=self.grid.cells.shape[1])
        self.grid.insert(ids, self.C[ids], self.L[ids, 0] + self.gap / 2.0)

    def _neighbour_pairs(self, ids, semi, skin):
        """Local index pairs (a < b) of ``ids`` whose bounding spheres (semi-axes ``semi``, + gap) are within skin,
        sorted (k-d trees per radius group, :func:`.compaction.neighbour_pairs`)."""
        rad = semi[:, 0] + self.gap / 2.0
        return neighbour_pairs(self.C[ids], rad, skin, self.origin, self.size, self.periodic)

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
            self._poll(0.5 + 0.45 * (1.0 - min(n_over, n0) / n0),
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

    def _place_by_class(self, ids, n_max, stage, free_space=False):
        """take_and_place class by class, largest first (small ones placed first would shut the large out)."""
        left = []
        ids = np.asarray(ids, np.int64)
        for c in np.unique(self.sieve[ids])[::-1]:
            sel = np.sort(ids[self.sieve[ids] == c])
            self.attempts[sel] = 0
            left.append(self.take_and_place(sel, n_max, stage=stage, free_space=free_space))
        return np.concatenate(left) if left else ids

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

    def _evict_overlaps(self, ids, limit=None):
        """At full size, take out inclusions that overlap (working shapes): the smaller of each overlapping pair.

        ``limit``: take out at most this many, those in the most overlaps first (then the smaller); the others
        are left for the rearrangement to settle. Without a limit, until no overlap is left."""
        ids = np.asarray(ids)
        lw = self.L0[ids] + self.gap / 2.0
        qw = shape_matrices(self.R[ids], lw)
        a, b = self._neighbour_pairs(ids, self.L0[ids], 0.0)
        r = self._min_image(self.C[ids][b] - self.C[ids][a])
        F, _ = contact_function(r, qw[a], qw[b])
        over = F < 1.0
        a, b = a[over], b[over]
        out = ~self._wall_ok(self.C[ids], shape_matrices(self.R[ids], self.L0[ids]))
        vol = self.vol[ids]
        if limit is not None:
            small = np.where(vol[a] < vol[b], a, np.where(vol[b] < vol[a], b, np.minimum(a, b)))
            n_hits = np.bincount(np.r_[a, b], minlength=len(ids))
            cand = np.unique(small)
            order = np.lexsort((cand, vol[cand], -n_hits[cand]))
            out[:] = False
            out[cand[order[:limit]]] = True
        else:
            for x, y in sorted(zip(a.tolist(), b.tolist())):
                if out[x] or out[y]:
                    continue
                out[x if (vol[x], x) < (vol[y], y) else y] = True
        ev = ids[out]
        self.placed[ev] = False
        return ev

    # ------------------------------------------------------------------ stage 5: exact check and fix-up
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
            F, _ = contact_function(r, qa, qb)
            return F < 1.0 + 1e-10
        return overlap_kernel(r, qa, qb, la, lb, self.gap * (1.0 + 1e-10) + 1e-12 * float(self.size.max()))

    def fixup(self, rounds=50):
        """Push apart the (few, tiny) exact-gap violations left by compaction; evict what cannot be fixed."""
        for _ in range(rounds):
            pairs, walls = self.violations()
            if len(pairs) == 0 and len(walls) == 0:
                return np.zeros(0, np.int64)
            if len(walls):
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


# ------------------------------------------------------------------------------------------------ public
def pack(mix, seed=None, fraction=None, progress=None, cancel=None, strict=False):
    """Pack ``mix`` (a :class:`Mix`, a mix dict or a TOML path) into a :class:`PackResult`.

    Parameters
    ----------
    mix : Mix or dict or str
    seed : int, optional
        Overrides the mix's seed. The same mix and seed give a bit-identical result.
    fraction : float, optional
        Overrides the mix's target volume fraction.
    progress : callable(done: float, message: str), optional
    cancel : callable() -> bool, optional
        Polled often; when it returns True, :class:`PackCancelled` is raised.
    strict : bool
        Raise :class:`MixError` when the target fraction is not reached (within FRACTION_TOL).

    Returns
    -------
    PackResult
        ``meso`` (the packing), ``stats`` (achieved vs target, per-class counts and volumes, per-sieve passing
        errors, timings), ``ok`` (target reached).
    """
    from .mix import load_mix, mix_from_dict
    from .report import grading_errors

    if isinstance(mix, str):
        mix = load_mix(mix)
    elif isinstance(mix, dict):
        mix = mix_from_dict(mix)
    if seed is not None:
        mix = mix.replace(seed=int(seed))
    if fraction is not None:
        fraction = float(fraction)
        if not (0.0 < fraction <= MAX_FRACTION):
            raise MixError(f"fraction {fraction:g} must be in (0, {MAX_FRACTION}]")
        mix = mix.replace(volume_fraction=fraction)
    t0 = time.perf_counter()
    rng = np.random.default_rng(mix.seed)
    sieve, semi, targets = population(mix)
    pk = _Packer(mix, sieve, semi, rng, progress, cancel, mix.n_max, mix.max_time)
    pk._poll(0.0, f"packing {len(sieve)} inclusions")
    timings = {}

    waiting = []
    dislocation_off = False
    t = time.perf_counter()
    for c in mix.classes:
        ids = np.flatnonzero(sieve == c)
        left = pk.take_and_place(ids, mix.n_max)
        if mix.dislocation and not dislocation_off:
            for i in left:
                pk.dislocate(int(i))
                pk._poll(pk._placed_volume() / pk.vtarget, f"dislocation: class {c:g} mm")
                tries, good = pk.counters["dislocation_tries"], pk.counters["dislocation_ok"]
                if mix.densify and tries >= 50 and good < 0.05 * tries:
                    # the paper's step hardly ever succeeds here (a dense packing); compaction does the rest
                    dislocation_off = True
                    pk._say(f"dislocation: {good} of {tries} tries succeeded; left to compaction from here")
                    break
            left = left[~pk.placed[left]]
        waiting.extend(left.tolist())
    timings["take_and_place"] = time.perf_counter() - t
    rsa_fraction = pk._placed_volume() / mix.box_volume
    waiting = np.array(waiting, np.int64)
    pk._say(f"take-and-place{' + dislocation' if mix.dislocation else ''}: fraction {rsa_fraction:.4f}, "
            f"{len(waiting)} inclusions waiting")

    t = time.perf_counter()
    snapshot = (pk.C.copy(), pk.R.copy(), pk.placed.copy(), pk._placed_volume())
    if len(waiting) and mix.densify and len(waiting) <= max(10, len(sieve) // 50):
        # a few left: more trials, in free space only, before rearranging everything
        waiting = pk._place_by_class(waiting, 10 * mix.n_max, "take-and-place (free space)", free_space=True)
    if len(waiting) and mix.densify:
        if COMPACTION == "legacy":
            waiting = pk.compaction(waiting)
        else:
            waiting = grow_compaction(pk, waiting)
    timings["compaction"] = time.perf_counter() - t

    t = time.perf_counter()
    evicted = pk.fixup()
    if pk._placed_volume() < snapshot[3]:
        # compaction could not reach the target and ended below take-and-place: keep the better packing
        pk.C, pk.R, pk.placed = snapshot[0], snapshot[1], snapshot[2]
        pk._set_scale(1.0)
        pk._say("compaction ended below take-and-place; the take-and-place packing is kept")
    if len(evicted):
        pk._say(f"check: {len(evicted)} inclusions could not be freed of gap violations and were removed")
    pairs, walls = pk.violations()
    if len(pairs) or len(walls):  # cannot happen after fixup's eviction; never write a bad packing
        raise RuntimeError("internal error: the packing still has overlaps after the final check")
    timings["check"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    ids = np.flatnonzero(pk.placed)
    # deterministic output order: class (descending), then index
    meso = Mesostructure(
        origin=mix.origin, size=mix.size, boundary=mix.boundary, min_gap=mix.min_gap, wall_gap=mix.wall_gap,
        target={"volume_fraction": mix.volume_fraction, "size_range": [mix.dmin, mix.dmax],
                "grading": mix.target_grading_points(), "interpolation": mix.interpolation},
        sieve=sieve[ids], centers=pk._wrap(pk.C[ids]), semi_axes=semi[ids], axes=pk.R[ids],
    )
    achieved = meso.volume_fraction()
    ge = grading_errors(meso)
    per_class = []
    for c in targets:
        sel = meso.sieve == c["sieve"]
        per_class.append({"sieve": c["sieve"], "target_count": int(sum(p["count"] for p in c["prototypes"])),
                          "count": int(sel.sum()), "target_volume": c["target_volume"],
                          "volume": float(meso.volumes()[sel].sum())})
    shortfall = max(0.0, mix.volume_fraction - achieved)
    ok = shortfall <= FRACTION_TOL
    stats = {
        "target_fraction": mix.volume_fraction, "achieved_fraction": achieved, "shortfall": shortfall,
        "reached": ok, "take_and_place_fraction": rsa_fraction, "n_target": int(len(sieve)),
        "n_placed": int(len(ids)), "seed": int(mix.seed), "classes": per_class, "grading": ge,
        "counters": pk.counters, "timings": timings, "log": pk.log,
    }
    meso.extra["mix"] = mix.to_dict()
    meso.extra["stats"] = {k: v for k, v in stats.items() if k != "timings"}
    pk._poll(1.0, f"done: fraction {achieved:.4f} of {mix.volume_fraction:.4f}")
    if strict and not ok:
        raise MixError(f"target fraction {mix.volume_fraction:.4f} not reached: {achieved:.4f} "
                       f"(short by {shortfall:.4f})")
    return PackResult(meso=meso, stats=stats, ok=ok, log=pk.log)
