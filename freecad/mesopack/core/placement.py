"""The packer's state and its placement stages: take-and-place, free-space sampling, the paper's dislocation step.

:class:`Placement` holds the packing being built (centres ``C``, frames ``R``, shape matrices ``Q``, current
semi-axes ``L`` and full-size ones ``L0``, ``placed``), the exact tests against what is placed (through a
:class:`.grid.Grid`), the free-space voxel map, take-and-place (stage 2) and dislocation (stage 3), and the
helpers the compaction stages share (scale, neighbour pairs, eviction). The stages are described in
:mod:`.packer`'s docstring; :class:`.packer._Packer` adds the compaction (:mod:`.legacy_compaction`, and
:mod:`.compaction` as a function of the packer) and the final check (:mod:`.check`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial import cKDTree

from .compaction import neighbour_pairs
from .grid import Grid
from .overlap import centre_line_bound, centre_line_overlap, contact_function, overlap_kernel
from .rotations import box_extents, random_axes, shape_matrices

__all__ = ["Placement", "PackCancelled"]


#: sphere prefilters keep pairs up to this factor beyond the sum of the bounding radii (exactly touching spheres
#: must reach the exact test: rounding decides whether they overlap)
_REACH = 1.0 + 1e-9
#: relative margin of the centre-line plane test (:func:`_apart`), far above rounding and above the final check's
#: own margin (1e-10), so that a pair it lets through is never flagged there
_APART = 1e-9


def _apart(r, qa, qb, gap):
    """(n,) bool: the plane normal to the centre line shows the pair apart by more than ``gap`` (rigorous, with
    a margin; see :func:`.overlap.centre_line_bound`). Pairs it does not decide go to the exact test."""
    d, hs = centre_line_bound(r, qa, qb)
    if gap > 0:
        return d - hs > gap * (1.0 + _APART) + _APART * hs
    return d > hs * (1.0 + _APART)


class PackCancelled(Exception):
    """The caller's cancel hook asked the packer to stop; nothing is returned."""


#: the take-and-place grid's cell edge, relative to the smallest bounding radius (plus the gap)
GRID_CELL = 2.0

#: a new free-space map is built only when at least this many trials per placed inclusion are left
MAP_TRIALS = 3.0

#: where the compaction follows, take-and-place of a class stops once its trials succeed at less than this rate
#: (over a window of ``RATE_WINDOW`` trials): the last inclusions of a class would otherwise use nearly all their
#: ``n_max`` trials in vain (on the needle/plate mix 74 % of the smallest class's trials), and the compaction puts
#: them in for less
RSA_MIN_RATE = 0.02
#: trials over which that rate is measured
RATE_WINDOW = 4096

#: the free-space map's list of free voxels is filtered once more than this share of it has been blocked
FREE_LIST_SLACK = 0.25

#: the share of the progress bar for take-and-place and dislocation (compaction and the check have the rest)
PLACE_SHARE = 0.6


class Placement:
    """The packing being built and the placement stages (see the module docstring)."""

    def __init__(self, mix, sieve, semi, rng, progress, cancel, n_max, max_time):
        self.mix = mix
        self.rng = rng
        self.progress = progress
        self.cancel = cancel
        self._done = 0.0  # the largest fraction reported so far
        self._share = (-math.inf, 0.0)  # (time, placed share of the target volume) last computed for progress
        self._stage = (0.0, 1.0)
        self.n_max = n_max
        self.max_time = max_time
        self.t0 = time.perf_counter()
        self.periodic = mix.boundary == "periodic"
        self.origin = np.asarray(mix.origin, float)
        self.size = np.asarray(mix.size, float)
        self.gap = float(mix.min_gap)
        self.wall = float(mix.wall_gap) if not self.periodic else 0.0
        # a cylinder specimen (issue 23): its exact containment, sampling and clamps; None for the box
        spec = getattr(mix, "specimen", None)
        self.cyl = spec if getattr(spec, "shape", "box") == "cylinder" else None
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
        h = max(GRID_CELL * rmin_all + self.gap, float(self.size.max()) / 160.0)
        self.grid = Grid(self.origin, self.size, h, self.periodic)

    # ------------------------------------------------------------------ helpers
    def _say(self, msg):
        self.log.append(msg)

    def _poll(self, done, msg):
        """Check the cancel hook and report progress; the reported fraction never goes back."""
        if self.cancel is not None and self.cancel():
            raise PackCancelled("packing cancelled")
        self._done = min(max(done, self._done), 1.0)
        if self.progress is not None:
            self.progress(float(self._done), msg)

    def _poll_placed(self, msg):
        """Progress of take-and-place and dislocation: the placed share of the target volume, on the first
        ``PLACE_SHARE`` of the bar (compaction, when it follows, fills the rest). The share is computed again at
        most every 0.05 s (a sum over all inclusions: with a million of them, per dislocation try it took longer
        than the try); the cancel hook is checked on every call."""
        now = time.perf_counter()
        if now - self._share[0] > 0.05:
            self._share = (now, self._placed_volume() / self.vtarget)
        self._poll(PLACE_SHARE * self._share[1], msg)

    def _stage_start(self, end):
        """A later stage (compaction) reports from where the bar is now up to ``end``: see :meth:`_poll_stage`."""
        self._stage = (self._done, float(end))

    def _poll_stage(self, x, msg):
        """Progress ``x`` in [0, 1] of the stage begun with :meth:`_stage_start`."""
        lo, hi = self._stage
        self._poll(lo + (hi - lo) * min(max(x, 0.0), 1.0), msg)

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
        if self.cyl is not None:
            return self.cyl.contains(c, q, self.wall)
        ext = box_extents(q)
        lo = c - ext - self.origin
        hi = self.origin + self.size - c - ext
        return np.all((lo >= self.wall) & (hi >= self.wall), axis=1)

    def _conflicts_with_placed(self, cc, qc, lc, rc, ids_exclude=None):
        """(m,) bool: candidate k (centre ``cc``, shape matrix ``qc``, semi-axes ``lc``, frame ``rc``) conflicts
        with a placed inclusion (exact, with gap)."""
        m = len(cc)
        bad = np.zeros(m, bool)
        if m == 0 or not self.placed.any():
            return bad
        k, j = self.grid.candidates(cc, self._box(qc))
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
        bad[k[sure]] = True
        test = np.flatnonzero(~sure & ~bad[k])
        if len(test):
            # pairs surely in conflict along the centre line (no iteration)
            k, j, r, d = k[test], j[test], r[test], d[test]
            sure = centre_line_overlap(r, rc[k], lc[k], self.R[j], self.L[j], self.gap)
            bad[k[sure]] = True
            test = np.flatnonzero(~sure & ~bad[k])
        if len(test):
            # the pair of each candidate most likely to overlap first (deepest relative to the bounding spheres):
            # a candidate it rejects needs no other test. k comes grouped (Grid.candidates): the minimum of each
            # run of equal k, no sort
            k, j, r, d = k[test], j[test], r[test], d[test]
            depth = d / (lc[k, 0] + self.L[j, 0] + self.gap)
            start = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
            run = np.diff(np.r_[start, len(k)])
            first = depth == np.repeat(np.minimum.reduceat(depth, start), run)
            for sel in (np.flatnonzero(first), np.flatnonzero(~first)):
                sel = sel[~bad[k[sel]]]
                if len(sel) == 0:
                    continue
                k2, j2 = k[sel], j[sel]
                qa, qb = qc[k2], self.Q[j2]
                und = ~_apart(r[sel], qa, qb, self.gap)
                self.counters["plane_tests"] = self.counters.get("plane_tests", 0) + len(sel)
                if not np.any(und):
                    continue
                k2, j2 = k2[und], j2[und]
                self.counters["exact_tests"] += len(k2)
                hit = overlap_kernel(r[sel][und], qa[und], qb[und], lc[k2], self.L[j2], self.gap)
                bad[k2[hit]] = True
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
        t = np.flatnonzero(~sure)
        if len(t):
            t = t[~_apart(r[t], qc[a[t]], qc[b[t]], self.gap)]
        if len(t):
            hit[t] = overlap_kernel(r[t], qc[a[t]], qc[b[t]], lc[a[t]], lc[b[t]], self.gap)
        out = np.stack([a[hit], b[hit]], 1)
        return out[np.lexsort((out[:, 1], out[:, 0]))] if len(out) else out

    def _box(self, q):
        """Half extents of the grid boxes of shapes ``q``: the exact x/y/z extents grown by half the gap, with a
        margin (exactly touching boxes must reach the exact test: rounding decides whether they overlap)."""
        return (box_extents(q) + self.gap / 2.0) * _REACH

    def _accept(self, ids, cc, rc, qc):
        self.C[ids] = cc
        self.R[ids] = rc
        self.Q[ids] = qc
        self.placed[ids] = True
        self.grid.insert(ids, cc, self._box(qc))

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
                # voxels only ever get blocked. The free list is filtered (ascending, as flatnonzero gives it) only
                # once a quarter of it is blocked; until then the samples that fall on blocked voxels are drawn
                # again (_sample_centers), which keeps them uniform over the free voxels
                nb = int(np.count_nonzero(fm["blocked"])) - fm["nb0"]
                if nb > FREE_LIST_SLACK * len(fm["free"]):
                    free = fm["free"]
                    fm["free"] = free[~fm["blocked"].reshape(-1)[free]]
                    fm["nb0"] += nb
                    nb = 0
                fm["n_free"] = len(fm["free"]) - nb
                fm["stale"] = 0
            return fm
        c_new = float(self.L[:, 2].min())
        vox = max(c_new, float(self.size.max()) / 100.0)
        nv = np.maximum(1, np.floor(self.size / vox)).astype(np.int64)
        fm = {"nv": nv, "hv": self.size / nv, "grow": c_new + self.gap, "blocked": np.zeros(tuple(nv), bool)}
        if self.cyl is not None:
            # columns wholly farther from the axis than any feasible centre (an inclusion's shadow holds the disc
            # of its smallest semi-axis about its centre) are blocked
            hv = fm["hv"]
            gx = (np.arange(nv[0]) + 0.5) * hv[0] + self.origin[0] - self.cyl.axis[0]
            gy = (np.arange(nv[1]) + 0.5) * hv[1] + self.origin[1] - self.cyl.axis[1]
            rho = np.hypot(gx[:, None], gy[None, :]) - 0.5 * float(np.hypot(hv[0], hv[1]))
            fm["blocked"][rho > self.cyl.radius - self.wall - c_new] = True
        self._mark(fm, np.flatnonzero(self.placed))
        fm["free"] = np.flatnonzero(~fm["blocked"].reshape(-1))
        fm["nb0"] = int(fm["blocked"].size - len(fm["free"]))  # blocked voxels when the free list was made
        fm["n_free"] = len(fm["free"])                          # voxels free now
        fm["stale"] = 0
        self._fm = fm
        return fm

    def _mark(self, fm, ids):
        """Block the voxels whose centres lie inside inclusions ``ids`` grown by ``fm["grow"]``.

        Column by column: for every (x, y) voxel column within a grown ellipsoid's exact x/y extents, the
        quadratic form along z is a quadratic in z whose roots bound the run of voxel centres inside; the runs are
        expanded exactly (no box of voxels is evaluated)."""
        nv, hv, blocked = fm["nv"], fm["hv"], fm["blocked"]
        for chunk in np.array_split(ids, max(1, len(ids) // 2048)):
            if len(chunk) == 0:
                continue
            lg = self.L[chunk] + fm["grow"]
            qi = shape_matrices(self.R[chunk], 1.0 / lg)  # inverse of the grown shape matrix
            # the (x, y) columns within the grown ellipsoid's exact extents along x and y
            ext = box_extents(shape_matrices(self.R[chunk], lg))
            rel = self.C[chunk] - self.origin
            lo = np.floor((rel[:, :2] - ext[:, :2]) / hv[:2] - 0.5).astype(np.int64)
            hi = np.ceil((rel[:, :2] + ext[:, :2]) / hv[:2] - 0.5).astype(np.int64)
            if not self.periodic:
                lo = np.maximum(lo, 0)
                hi = np.minimum(hi, nv[:2] - 1)
            span = np.maximum(hi - lo + 1, 0)
            ncol = span[:, 0] * span[:, 1]
            p = np.repeat(np.arange(len(chunk)), ncol)
            t = np.arange(len(p)) - np.repeat(np.cumsum(ncol) - ncol, ncol)
            ox, oy = np.divmod(t, span[p, 1])
            ix, iy = lo[p, 0] + ox, lo[p, 1] + oy
            dx = (ix + 0.5) * hv[0] - rel[p, 0]
            dy = (iy + 0.5) * hv[1] - rel[p, 1]
            if self.periodic:
                dx -= self.size[0] * np.round(dx / self.size[0])
                dy -= self.size[1] * np.round(dy / self.size[1])
                ix, iy = ix % nv[0], iy % nv[1]
            q = qi[p]
            a = q[:, 2, 2]
            b = q[:, 0, 2] * dx + q[:, 1, 2] * dy
            c = q[:, 0, 0] * dx * dx + 2.0 * q[:, 0, 1] * dx * dy + q[:, 1, 1] * dy * dy - 1.0
            disc = b * b - a * c     # q(z) = a z^2 + 2 b z + (c + 1) < 1  <=>  z in (-b -+ sqrt(disc)) / a
            inside = disc > 0
            p, ix, iy, a, b, disc = p[inside], ix[inside], iy[inside], a[inside], b[inside], disc[inside]
            sq = np.sqrt(disc)
            zlo, zhi = (-b - sq) / a, (-b + sq) / a
            if self.periodic:  # the nearest image of each voxel only
                zlo = np.maximum(zlo, -0.5 * self.size[2])
                zhi = np.minimum(zhi, 0.5 * self.size[2])
            # voxel centres (l + 0.5) hz - rel_z strictly inside (zlo, zhi)
            l0 = np.floor((rel[p, 2] + zlo) / hv[2] - 0.5).astype(np.int64) + 1
            l1 = np.ceil((rel[p, 2] + zhi) / hv[2] - 0.5).astype(np.int64) - 1
            if not self.periodic:
                l0 = np.maximum(l0, 0)
                l1 = np.minimum(l1, nv[2] - 1)
            run = np.maximum(l1 - l0 + 1, 0)
            base = (ix * nv[1] + iy) * nv[2] + l0
            iz = np.arange(int(run.sum())) - np.repeat(np.cumsum(run) - run, run)
            flat = np.repeat(base, run) + iz
            if self.periodic:
                lz = np.repeat(l0, run) + iz
                flat += np.mod(lz, nv[2]) - lz
            blocked.reshape(-1)[flat] = True
        fm["stale"] = 1

    def _map_pays(self, waiting, n_max):
        """Whether free-space sampling is worth a new map: the trials left (``n_max`` each for ``waiting``) are at
        least ``MAP_TRIALS`` times the inclusions the map would mark (a map costs about a trial per placed
        inclusion; a few inclusions left at a new scale are cheaper to try uniformly)."""
        if getattr(self, "_fm", None) is not None:
            return True
        left = int(np.sum(n_max - self.attempts[waiting]))
        return left >= MAP_TRIALS * int(self.placed.sum())

    def _sample_centers(self, m, fm):
        if fm is None:
            if self.cyl is not None:
                return self.cyl.random_points(self.rng, m, self.wall + float(self.L[:, 2].min()))
            return self.origin + self.rng.random((m, 3)) * self.size
        free, blocked = fm["free"], fm["blocked"].reshape(-1)
        pick = free[self.rng.integers(0, len(free), m)]
        if fm["n_free"] < len(free):
            # the list holds voxels blocked since it was made (at most FREE_LIST_SLACK of it): those draws again
            bad = np.flatnonzero(blocked[pick])
            while len(bad):
                pick[bad] = free[self.rng.integers(0, len(free), len(bad))]
                bad = bad[blocked[pick[bad]]]
        ijk = np.stack(np.unravel_index(pick, tuple(fm["nv"])), 1)
        return self.origin + (ijk + self.rng.random((m, 3))) * fm["hv"]

    # ------------------------------------------------------------------ stage 2: take-and-place
    def take_and_place(self, ids, n_max, stage="take-and-place", free_space=False, min_rate=0.0,
                       window=RATE_WINDOW, min_left=0):
        """Place inclusions ``ids`` at their current size ``self.L``, up to n_max trials each.

        ``min_rate`` > 0: stop early once the trials of a window of at least ``window`` trials succeed at less than
        that rate while more than ``min_left`` are waiting (those left wait for the compaction). Returns the ids
        not placed.
        """
        waiting = np.asarray(ids, np.int64)
        if len(waiting) == 0:
            return waiting
        batch_cap = 4096
        fm = None  # free-space sampling starts once plain uniform trials begin to fail
        win_trials = win_placed = 0
        if (free_space or getattr(self, "_fm", None) is not None) and self.placed.any():
            fm = self._free_map()
        while len(waiting):
            if fm is not None:
                fm = self._free_map()
                if fm["n_free"] == 0:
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
            bad = self._conflicts_with_placed(cc[cand], qc[cand], lc[cand], rc[cand])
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
            waiting = waiting[~(self.placed[waiting] | (self.attempts[waiting] >= n_max))]
            if fm is None and len(acc) < 0.5 * m and m >= 64 and self.placed.any() and self._map_pays(waiting, n_max):
                fm = self._free_map()
            self._poll_placed(f"{stage}: {int(self.placed.sum())} of {self.N} inclusions placed")
            win_trials += m
            win_placed += len(acc)
            if min_rate > 0 and win_trials >= window:
                if win_placed < min_rate * win_trials and len(waiting) > min_left:
                    self.counters["rate_stops"] = self.counters.get("rate_stops", 0) + 1
                    break
                win_trials = win_placed = 0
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
        if self.cyl is not None:
            c[:2] = self.cyl.random_points(self.rng, 1, self.wall + float(lc[0, 2]))[0, :2]
            if not self._wall_ok(c[None], qc)[0]:
                return False
        k, j = self.grid.candidates(c[None], self._box(qc))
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
        bad = self._conflicts_with_placed(newc, self.Q[nb], self.L[nb], self.R[nb], ids_exclude=nb)
        if np.any(bad):
            return False
        rr = self._min_image(newc - c)
        if np.any(overlap_kernel(rr, np.repeat(qc, len(nb), 0), self.Q[nb], np.repeat(lc, len(nb), 0),
                                 self.L[nb], self.gap)):
            return False
        if len(nb) > 1 and len(self._mutual_conflicts(newc, self.Q[nb], self.L[nb])):
            return False
        self.grid.remove(nb)
        self.C[nb] = newc
        self._fm = None  # neighbours moved: the free-space map is rebuilt when next needed
        self.grid.insert(nb, newc, self._box(self.Q[nb]))
        self._accept(np.array([i]), c[None], rc, qc)
        self.counters["dislocation_ok"] += 1
        return True


    # ------------------------------------------------------------------ shared by the compaction stages
    def _set_scale(self, scale):
        """All inclusions at ``scale`` times their size (grid and exact tests follow)."""
        self.scale = float(scale)
        self.L = self.L0 * self.scale
        self._fm = None
        ids = np.flatnonzero(self.placed)
        self.Q[ids] = shape_matrices(self.R[ids], self.L[ids])
        self.grid = Grid(self.origin, self.size, self.grid.h.min(), self.periodic, cap=self.grid.cells.shape[1])
        self.grid.insert(ids, self.C[ids], self._box(self.Q[ids]))

    def _neighbour_pairs(self, ids, semi, skin):
        """Local index pairs (a < b) of ``ids`` whose bounding spheres (semi-axes ``semi``, + gap) are within skin,
        sorted (k-d trees per radius group, :func:`.compaction.neighbour_pairs`)."""
        rad = semi[:, 0] + self.gap / 2.0
        return neighbour_pairs(self.C[ids], rad, skin, self.origin, self.size, self.periodic)


    def _place_by_class(self, ids, n_max, stage, free_space=False, min_rate=0.0, window=RATE_WINDOW):
        """take_and_place class by class, largest first (small ones placed first would shut the large out)."""
        left = []
        ids = np.asarray(ids, np.int64)
        for c in np.unique(self.sieve[ids])[::-1]:
            sel = np.sort(ids[self.sieve[ids] == c])
            self.attempts[sel] = 0
            left.append(self.take_and_place(sel, n_max, stage=stage, free_space=free_space, min_rate=min_rate,
                                            window=window))
        return np.concatenate(left) if left else ids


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
