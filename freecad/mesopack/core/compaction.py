"""Compaction by growth and force-biased relaxation with rotations (the packer's stage 4, issue 11).

What is waiting after take-and-place is put in at a reduced size; then every inclusion goes back to its full size
at once and a collective relaxation that moves *and turns* the inclusions removes the overlaps:

* **Sizes.** Inclusion i has its own scale ``sig[i]`` (semi-axes ``sig[i] * L0[i]``). The placed ones are shrunk by
  one common factor ``s = 0.98 (phi_placed / phi_target)^(1/3)`` (which keeps them disjoint); the waiting ones are
  put in at ``s`` by take-and-place (20 trials each), and those that still do not fit at ever smaller scales of
  their own (0.9 s, 0.8 s, ..., 0.1 s); a class gives up a scale once its trials there succeed at less than
  0.5 % (``INSERT_MIN_RATE``). Then all scales are set to 1.
* **Overlap measure.** The Perram-Wertheim contact function F of every neighbour pair, on *working shapes*: the
  shapes themselves when the minimum gap is 0, else their outer bounds ``sig l + (gap / 2) l / c`` (which contain
  the gap/2 parallel bodies, so F >= 1 of the working shapes implies a distance >= gap). F(k r) = k^2 F(r), and for
  a pair grown by the same factor g, F -> F / g^2 exactly. Pairs whose bounding spheres are apart keep the sphere
  bound ``(d / (rho_a + rho_b))^2 <= F`` instead of F (no PW iteration; the bound scales the same way).
* **Relaxation sweep (vectorised over all overlapping pairs).** Each pair with F < F_T is pushed apart along its
  centre line by the amount that separates it, ``|r| (sqrt(F_push / F) - 1)``, shared in inverse proportion to the
  sizes; part of that push is done by turning each member about its centre so that its contact point (the PW
  touching point ``p = c_a + (1 - lam) Q_a x = c_b - lam Q_b x``, ``x = G(lam)^-1 r``) moves away along the contact
  normal ``x / |x|``. The share done by turning is ``beta sin^2`` of the angle between lever arm and normal (0 for
  spheres, where turning does nothing). Turns are Rodrigues rotations (at most 0.05 rad a sweep), frames stay
  orthonormal (and are re-orthonormalised at the end). Walls are hard constraints: centres are clamped with the
  exact extents after turning; a wall's push turns an inclusion as a pair's does (about its contact point on the
  wall, ``WALL_BETA``), so that elongated inclusions lie down on walls as at hard walls instead of being stood up
  by the clamp (issue 24). Only pairs with a member that moved are evaluated again.
* **Neighbour list (Verlet).** Every live pair whose bounding spheres at full size, at the inclusions' reference
  positions ``c0``, are within a skin (1.0 x the median bounding radius), from k-d tree queries per pair of
  radius groups. When the two largest moves since ``c0`` add up to more than the skin, the inclusions that moved
  more than skin / 2 get new reference positions and their new pairs are appended (a partial update; a full build
  when they are more than 10 %). Turning and growing never invalidate it.
* **Skipping resolved pairs.** A resolved pair is evaluated again only when its members have moved and turned
  (sums of step lengths and angles) by more than the slack its last evaluation left (see :meth:`_Grow._stale`):
  rigorous, so a skipped pair still has F >= F_T.
* **Jams.** 200 sweeps without a 5 % drop of the number of overlapping pairs: the smaller member of overlapping
  pairs (those in most overlaps first, at most 1 % of the inclusions) is taken out and the relaxation goes on;
  what was taken out gets free-space take-and-place trials at full size at the end (else it is the shortfall).

Every state the relaxation calls resolved has all working-shape pairs at F >= F_T > 1 and all inclusions inside
the walls; the packer's exact final check (and fix-up) still runs on the result. The time budget (``max_time``)
and ``cancel`` are honoured between sweeps; on either, the packer keeps what fits at full size.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial import cKDTree

from .overlap import _CHUNK, _pw, _sym6, _vec3, centre_line_bound, half_extents
from .rotations import shape_matrices

__all__ = ["grow_compaction", "neighbour_pairs"]

#: trials per waiting inclusion at each insertion scale (those that fail go on at a smaller scale of their own)
N_INSERT = 20

#: an insertion scale is given up for a class once its trials succeed at less than this rate over
#: ``INSERT_WINDOW`` trials (the class goes on at the next scale): the large waiting inclusions fail nearly every
#: trial at the first scales
INSERT_MIN_RATE = 0.005
INSERT_WINDOW = 1024

#: the scales (relative to the common one) at which the waiting inclusions that did not fit get their trials
TAIL_SCALES = (0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)
#: Verlet skin, relative to the median bounding radius
SKIN = 1.0

#: a neighbour-list update is partial (only the inclusions that moved more than skin / 2) while they are at most
#: this share of all
PARTIAL = 0.1

#: the partial updates' k-d trees are built again when the inclusions moved since they were built are more than
#: this share of all
REFRESH_TREES = 0.25

#: the neighbour list's radius groups: radii within this factor share a k-d tree
GROUP = 1.5

#: relaxation sweeps without a 5 % drop of the overlapping pairs' count before the packing counts as jammed
PATIENCE = 200
#: at most this many sweeps in all; then every inclusion still overlapping is taken out
MAX_SWEEPS = 20000


def _tree_points(c, origin, size, periodic):
    """Centres as k-d tree points: relative to ``origin``, wrapped into [0, size) when periodic."""
    pts = c - origin
    if periodic:
        pts = np.mod(pts, size)
        pts = np.minimum(pts, np.nextafter(size, 0))
    return pts


def _radius_groups(rad):
    """Index groups of ``rad`` whose radii are within a factor ``GROUP`` of each other (from the smallest up)."""
    gid = np.floor(np.log(rad / float(rad.min())) / math.log(GROUP)).astype(np.int64)
    return [np.flatnonzero(gid == g) for g in np.unique(gid)]


def neighbour_pairs(c, rad, skin, origin, size, periodic):
    """Index pairs (a < b) whose spheres (centres ``c``, radii ``rad``) are closer than ``skin``; sorted.

    The inclusions are grouped by radius (a factor of 1.5 per group) and every pair of groups is searched with
    one k-d tree query at the reach of the group's largest radii, so that small inclusions are not searched at
    the reach of the largest."""
    n = len(c)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pts = _tree_points(c, origin, size, periodic)
    groups = _radius_groups(rad)
    trees = [cKDTree(pts[g], boxsize=size if periodic else None) for g in groups]
    gmax = [float(rad[g].max()) for g in groups]
    out_a, out_b = [], []
    for x in range(len(groups)):
        for y in range(x, len(groups)):
            m = trees[x].sparse_distance_matrix(trees[y], gmax[x] + gmax[y] + skin, output_type="ndarray")
            i, j = groups[x][m["i"]], groups[y][m["j"]]
            out_a.append(np.minimum(i, j))
            out_b.append(np.maximum(i, j))
    a, b = np.concatenate(out_a), np.concatenate(out_b)
    keep = a < b
    a, b = a[keep], b[keep]
    r = c[b] - c[a]
    if periodic:
        r = r - size * np.round(r / size)
    d2 = np.einsum("ij,ij->i", r, r)
    keep = d2 < ((rad[a] + rad[b] + skin) * (1.0 + 1e-9)) ** 2   # a margin: touching spheres stay in
    a, b = a[keep], b[keep]
    key = np.unique(a * n + b)      # one of each (a pair of one group is found twice), sorted
    return key // n, key % n


def _contact(r, Q1, Q2, lam0, resolved):
    """:func:`overlap.contact_function`, warm-started at ``lam0`` where it is finite (the pair's last optimum,
    which moves little between sweeps; Newton then needs a step or two instead of several). A pair stops as soon
    as its current F(lam) is above ``resolved`` (then F is that lower bound, and lam not the optimum); pairs below
    converge (their F and lam are the pushes')."""
    n = len(r)
    F = np.empty(n)
    lam = np.empty(n)
    cold = ~np.isfinite(lam0)
    with np.errstate(divide="ignore", invalid="ignore"):
        for part, start in ((np.flatnonzero(cold), False), (np.flatnonzero(~cold), True)):
            for s in range(0, len(part), _CHUNK):
                j = part[s:s + _CHUNK]
                F[j], lam[j] = _pw(_vec3(r[j]), _sym6(Q1[j]), _sym6(Q2[j]),
                                   lam0=np.clip(lam0[j], 1e-6, 1.0 - 1e-6) if start else None,
                                   decide=resolved, below=False)
    return F, lam


def _scatter(n, a, va, b, vb):
    """(n, 3): sums of the rows va at indices a and vb at indices b (np.add.at, by bincount)."""
    idx = np.r_[a, b]
    v = np.r_[va, vb]
    return np.stack([np.bincount(idx, weights=v[:, k], minlength=n) for k in range(3)], 1)


def _rodrigues(w):
    """(n, 3, 3) rotation matrices for rotation vectors ``w`` (angle |w| about w / |w|): Rodrigues' formula
    ``cos t I + sin t [k]x + (1 - cos t) k k^T``, entry by entry."""
    th = np.sqrt(np.einsum("ij,ij->i", w, w))
    safe = np.where(th > 0, th, 1.0)
    kx, ky, kz = (w / safe[:, None]).T
    s, c = np.sin(th), np.cos(th)
    c1 = 1.0 - c
    M = np.empty((len(w), 3, 3))
    M[:, 0, 0], M[:, 1, 1], M[:, 2, 2] = c + c1 * kx * kx, c + c1 * ky * ky, c + c1 * kz * kz
    M[:, 0, 1], M[:, 1, 0] = c1 * kx * ky - s * kz, c1 * kx * ky + s * kz
    M[:, 0, 2], M[:, 2, 0] = c1 * kx * kz + s * ky, c1 * kx * kz - s * ky
    M[:, 1, 2], M[:, 2, 1] = c1 * ky * kz - s * kx, c1 * ky * kz + s * kx
    return M


def _orthonormalise(R):
    u, _s, vt = np.linalg.svd(R)
    out = np.einsum("nij,njk->nik", u, vt)
    flip = np.linalg.det(out) < 0  # cannot happen for frames that are rotations; kept right-handed anyway
    if np.any(flip):
        out[flip, 2] *= -1.0
    return out


class _Grow:
    """The state of the growth relaxation for the inclusions ``ids`` of a packer ``pk``."""

    F_T = (1.0 + 2e-4) ** 2       # a pair counts as resolved at F >= F_T (margin above the exact F >= 1)
    F_PUSH = 1.035                # pushes aim past F_T (so that pairs land clear of it, not just at it)
    RELAX = 1.0                   # relaxation of a sweep's moves
    BETA = 0.8                    # at most this share of a pair's push is done by turning
    WALL_BETA = 0.8               # the same for a wall's push (0: walls only clamp, as before issue 24)
    MAX_TURN = 0.05               # rad, largest turn of one inclusion in one sweep
    SQ_T = math.sqrt(F_T)

    def __init__(self, pk, ids, sig):
        self.pk = pk
        self.ids = np.asarray(ids, np.int64)
        self.n = len(self.ids)
        self.L0 = pk.L0[self.ids]
        self.C = pk.C[self.ids].copy()
        self.R = pk.R[self.ids].copy()
        self.sig = np.asarray(sig, float).copy()    # current target scales
        self.alive = np.ones(self.n, bool)
        self.t = 0.5 * pk.gap
        self.origin, self.size, self.periodic = pk.origin, pk.size, pk.periodic
        self.rad = self.L0[:, 0] * (1.0 + self.t / self.L0[:, 2])   # bounding radius of the working shape at 1
        self.skin = SKIN * float(np.median(self.rad)) if self.n else 0.0
        self.m = self.L0[:, 0]                        # moves shared in inverse proportion to size
        self.sweeps = 0
        self.rebuilds = 0
        self.evaluations = 0
        self.bounded = 0
        self.turns = 0
        self.skipped = 0
        self.refreshes = 0
        # how far each inclusion has moved and turned in all (sums of the sweeps' steps and angles): a pair's
        # value stays valid while its members' motion since it was evaluated is within the pair's slack
        self.moved_len = np.zeros(self.n)
        self.turned = np.zeros(self.n)
        self._set_rho()
        self.Qw = self._qw(np.arange(self.n))
        self._rebuild()

    # ---------------------------------------------------------------- shapes, walls, pairs
    def _set_rho(self):
        """Bounding radius and smallest semi-axis of the working shapes at the current scales."""
        self.rho = self.sig * self.L0[:, 0] + self.t * self.L0[:, 0] / self.L0[:, 2]
        self.cmin = self.sig * self.L0[:, 2] + self.t

    def _lw(self, k):
        l = self.sig[k, None] * self.L0[k]
        if self.t > 0:
            l = l + self.t * self.L0[k] / self.L0[k, 2:3]
        return l

    def _qw(self, k):
        return shape_matrices(self.R[k], self._lw(k))

    def _bounds(self, k):
        """Centre bounds (lo, hi) of inclusions k at their target scale (exact extents of the true shapes)."""
        l = self.sig[k, None] * self.L0[k]
        ext = half_extents(self.R[k], l) + self.pk.eps_len
        return self.origin + self.pk.wall + ext, self.origin + self.size - self.pk.wall - ext

    def _wall_turns(self, k, c):
        """Rotation vectors (len(k), 3) that a wall's push gives inclusions ``k`` moved to centres ``c``: as a pair
        contact does, the wall pushes at its contact point (the support point ``p = c + Q o / sqrt(o^T Q o)``
        in the outward normal ``o``), and ``WALL_BETA sin^2`` (lever arm, normal) of the overshoot is done by
        turning about ``(p - c) x (-o)``, which moves ``p`` away from the wall; the clamp does the rest. So an
        elongated inclusion pressed against a wall lies down on it instead of being held standing."""
        w = np.zeros((len(k), 3))
        if self.WALL_BETA <= 0 or len(k) == 0:
            return w
        l = self.sig[k, None] * self.L0[k]
        lo, hi = self._bounds(k)
        Q = shape_matrices(self.R[k], l)
        cyl = self.pk.cyl
        for ax in range(3) if cyl is None else (2,):   # a cylinder: its ends here, its mantle below
            for sign, over in ((1.0, c[:, ax] - hi[:, ax]), (-1.0, lo[:, ax] - c[:, ax])):
                sel = np.flatnonzero(over > 0)
                if len(sel) == 0:
                    continue
                o = np.zeros((len(sel), 3))
                o[:, ax] = sign
                self._wall_turn(w, sel, Q[sel], o, over[sel])
        if cyl is not None:  # (how far the shadow reaches beyond the mantle's bound: no clamp needed here)
            sel, o, over = cyl.mantle_contacts(c, Q, self.pk.wall + self.pk.eps_len)
            if len(sel):
                self._wall_turn(w, sel, Q[sel], o, over)
        return w

    def _wall_turn(self, w, sel, Q, o, over):
        """Add to ``w[sel]`` the turns of the wall contacts of shapes ``Q`` with outward normals ``o``, pushed in
        by ``over`` (see :meth:`_wall_turns`)."""
        qo = np.einsum("nij,nj->ni", Q, o)
        arm = qo / np.sqrt(np.maximum(np.einsum("ni,ni->n", o, qo), 1e-300))[:, None]
        t = np.cross(arm, -o)
        st = np.einsum("ij,ij->i", t, t)
        f = self.WALL_BETA * st / np.maximum(np.einsum("ij,ij->i", arm, arm), 1e-300)
        w[sel] += ((f * over) / np.maximum(st, 1e-300))[:, None] * t

    def _clamp(self, k):
        if self.periodic or len(k) == 0:
            return
        if self.pk.cyl is not None:
            Q = shape_matrices(self.R[k], self.sig[k, None] * self.L0[k])
            self.C[k] = self.pk.cyl.clamp(self.C[k], Q, self.pk.wall, self.pk.eps_len)[0]
            return
        lo, hi = self._bounds(k)
        self.C[k] = np.minimum(np.maximum(self.C[k], lo), hi)

    def _r(self, a, b):
        r = self.C[b] - self.C[a]
        if self.periodic:
            r = r - self.size * np.round(r / self.size)
        return r

    def _eval(self, idx):
        """F of pairs ``idx`` (working shapes), or a lower bound of it where that already shows F >= F_T: the
        bounding spheres' (d / (rho_a + rho_b))^2, else the centre line's (d / (h_a(u) + h_b(u)))^2
        (:func:`.overlap.centre_line_bound`); both follow growth the same way (F / g^2)."""
        a, b = self.pa[idx], self.pb[idx]
        r = self._r(a, b)
        d2 = np.einsum("ij,ij->i", r, r)
        dist = np.sqrt(d2)
        rs = self.rho[a] + self.rho[b]
        fb = d2 / rs ** 2
        near = np.flatnonzero(fb < self.F_T)
        F = fb
        lam = np.full(len(idx), 0.5)
        exact = np.zeros(len(idx), bool)
        # the slack of a resolved pair (see _stale): bounding spheres apart by more than sqrt(F_T) times theirs
        slack = dist - self.SQ_T * rs
        kc = np.ones(len(idx))
        wr = np.zeros(len(idx))
        if len(near):
            # the tighter centre-line bound (d / (h_a(u) + h_b(u)))^2 <= F, which follows growth alike
            d, hs = centre_line_bound(r[near], self.Qw[a[near]], self.Qw[b[near]])
            fl = d * d / np.maximum(hs * hs, 1e-300)
            F[near] = np.maximum(F[near], fl)
            # h(u) moves by at most rho |du| (|du| <= 2 |dr| / d) and rho * angle under a turn
            slack[near] = d - self.SQ_T * hs
            kc[near] = 1.0 + 2.0 * self.SQ_T * rs[near] / np.maximum(d, 1e-300)
            wr[near] = self.SQ_T
            near = near[fl < self.F_T]
            self.bounded += len(fl) - len(near)
        if len(near):
            a, b = a[near], b[near]
            warm = self.exact[idx[near]]
            lam0 = np.where(warm, self.lam[idx[near]], np.nan)
            F[near], lam[near] = _contact(r[near], self.Qw[a], self.Qw[b], lam0, self.F_T)
            exact[near] = True
            # the working shapes grown by sqrt(F_T) are apart by at least (sqrt(F / F_T) - 1) sqrt(F_T) (c_a + c_b)
            # (mu E contains E plus a ball of (mu - 1) c)
            slack[near] = ((np.sqrt(np.maximum(F[near], 0.0) / self.F_T) - 1.0) * self.SQ_T
                           * (self.cmin[a] + self.cmin[b]))
            kc[near] = 1.0
            wr[near] = self.SQ_T
        a, b = self.pa[idx], self.pb[idx]
        dead = ~(self.alive[a] & self.alive[b])
        F[dead] = np.inf
        slack[dead] = np.inf
        slack -= 1e-9 * (dist + rs)   # rounding
        self.F[idx], self.lam[idx], self.exact[idx] = F, lam, exact
        self.kc[idx], self.wr[idx] = kc, wr
        # the slack as a budget of the members' total motion (see _stale)
        self.budget[idx] = (slack + kc * (self.moved_len[a] + self.moved_len[b])
                            + wr * (self.rho[a] * self.turned[a] + self.rho[b] * self.turned[b]))
        self.evaluations += len(near)

    def _stale(self, idx):
        """The pairs of ``idx`` that must be evaluated again: overlapping ones, and resolved ones whose members
        moved or turned by more than the slack left when they were last evaluated. A translation by s moves a
        shape's points by s, a turn by angle w by at most rho w; the centre-line bound's support values also
        follow the change of direction of the centre line (kc). Rigorous: a pair skipped here still has
        F >= F_T."""
        a, b = self.pa[idx], self.pb[idx]
        # motion used since the last evaluation < slack, i.e. the members' total motion (weighted) < the budget
        # stored then (slack + the total at that time); the rounding of these sums is far below the slack's margin
        ml, tr = self.moved_len, self.rho * self.turned
        total = self.kc[idx] * (ml[a] + ml[b]) + self.wr[idx] * (tr[a] + tr[b])
        stale = (self.F[idx] < self.F_T) | ~(total < self.budget[idx])
        self.skipped += int(len(idx) - stale.sum())
        return idx[stale]

    #: the per-pair arrays (views of buffers with room to append)
    _PAIR = (("pa", np.int64), ("pb", np.int64), ("F", float), ("lam", float), ("exact", bool),
             ("budget", float), ("kc", float), ("wr", float))

    def _set_pairs(self, vals):
        """The pair arrays from ``vals`` (name -> array), in buffers with room for more."""
        p = len(vals["pa"])
        cap = p + max(1024, p // 2)
        self._buf = {}
        for k, dt in self._PAIR:
            buf = np.empty(cap, dt)
            buf[:p] = vals[k]
            self._buf[k] = buf
            setattr(self, k, buf[:p])

    def _append_pairs(self, vals):
        """Append pairs (name -> array) to the pair arrays; returns their indices."""
        p, m = len(self.pa), len(vals["pa"])
        if p + m > len(self._buf["pa"]):
            self._set_pairs({k: np.r_[getattr(self, k), vals[k]] for k, _ in self._PAIR})
        else:
            for k, _ in self._PAIR:
                self._buf[k][p:p + m] = vals[k]
                setattr(self, k, self._buf[k][:p + m])
        return np.arange(p, p + m)

    def _rebuild(self, moved=None):
        """New neighbour list. ``moved`` (n,) bool: inclusions changed since their pairs were last evaluated; the
        values (and slacks) of pairs already listed are kept, new pairs and stale moved ones are evaluated."""
        live = np.flatnonzero(self.alive)
        a, b = neighbour_pairs(self.C[live], self.rad[live], self.skin, self.origin, self.size, self.periodic)
        pa, pb = live[a], live[b]
        vals = {k: np.zeros(len(pa), dt) for k, dt in self._PAIR}
        vals["pa"], vals["pb"] = pa, pb
        todo = np.arange(len(pa))
        kept_moved = np.zeros(0, np.int64)
        if moved is not None and len(self.pa) and len(pa):
            old = self.pa * self.n + self.pb                # in list order (partial updates append)
            order = np.argsort(old, kind="stable")
            old = old[order]
            new = pa * self.n + pb
            pos = np.minimum(np.searchsorted(old, new), len(old) - 1)
            keep = old[pos] == new
            src = order[pos[keep]]
            for k, _ in self._PAIR[2:]:
                vals[k][keep] = getattr(self, k)[src]
            todo = np.flatnonzero(~keep)
            kept_moved = np.flatnonzero(keep & (moved[pa] | moved[pb]))
        self._set_pairs(vals)
        self.c0 = self.C.copy()
        self._trees = None              # the partial updates' k-d trees of c0 (built when first needed)
        self.rebuilds += 1
        if len(kept_moved):
            mask = np.zeros(len(pa), bool)
            mask[todo] = True
            mask[self._stale(kept_moved)] = True
            todo = np.flatnonzero(mask)
        self._eval(todo)

    def _maybe_rebuild(self, moved):
        d = self.C - self.c0
        if self.periodic:
            d = d - self.size * np.round(d / self.size)
        d2 = np.einsum("ij,ij->i", d, d)
        if len(d2) < 2:
            return False
        # a pair not listed can only come within reach when its two members moved by more than the skin together
        top = np.sqrt(np.partition(d2, len(d2) - 2)[-2:])
        if top.sum() <= self.skin:
            return False
        fast = np.flatnonzero((d2 > (0.5 * self.skin) ** 2) & self.alive)
        if moved is not None and len(fast) <= PARTIAL * self.n:
            self._refresh(fast)
            return False
        self._rebuild(moved)
        return True

    def _refresh(self, fast):
        """Partial rebuild: the inclusions ``fast`` (moved by more than skin / 2 since their reference positions
        ``c0``) get new reference positions, and their pairs within reach of those that are not listed yet are
        appended and evaluated. The others have moved by at most skin / 2, so the list keeps every live pair
        whose reference positions are within reach (|c0_a - c0_b| < rho_a + rho_b + skin); pairs that left reach
        stay listed until the next full build (harmless: they are evaluated or skipped like any other)."""
        self.refreshes += 1
        self.c0[fast] = self.C[fast]
        box = self.size if self.periodic else None

        def tree(k):
            return cKDTree(_tree_points(self.c0[k], self.origin, self.size, self.periodic), boxsize=box)

        # k-d trees of c0 per radius group, kept from one partial update to the next: only the inclusions whose
        # c0 changed since they were built ("dirty") are searched in a tree of their own
        if self._trees is None or self._dirty.sum() + len(fast) > REFRESH_TREES * self.n:
            live = np.flatnonzero(self.alive)
            self._trees = [(live[g], tree(live[g]), float(self.rad[live[g]].max()))
                           for g in _radius_groups(self.rad[live])]
            self._dirty = np.zeros(self.n, bool)
        else:
            self._dirty[fast] = True
        dirty = np.flatnonzero(self._dirty & self.alive)
        groups = list(self._trees)
        if len(dirty):
            groups.append((dirty, tree(dirty), float(self.rad[dirty].max())))
        ftree = tree(fast)
        rf = float(self.rad[fast].max())
        ii, jj = [], []
        for x, (mem, t, rmax) in enumerate(groups):
            m = ftree.sparse_distance_matrix(t, (rf + rmax + self.skin) * (1.0 + 1e-9), output_type="ndarray")
            j = mem[m["j"]]
            ok = self.alive[j] if x == len(self._trees) else self.alive[j] & ~self._dirty[j]
            ii.append(fast[m["i"]][ok])
            jj.append(j[ok])
        i, j = np.concatenate(ii), np.concatenate(jj)
        r = self.c0[j] - self.c0[i]
        if self.periodic:
            r = r - self.size * np.round(r / self.size)
        near = (i != j) & (np.einsum("ij,ij->i", r, r)
                           < ((self.rad[i] + self.rad[j] + self.skin) * (1.0 + 1e-9)) ** 2)
        new = np.unique(np.minimum(i, j)[near] * self.n + np.maximum(i, j)[near])
        isf = np.zeros(self.n, bool)
        isf[fast] = True
        mine = np.flatnonzero(isf[self.pa] | isf[self.pb])
        new = new[~np.isin(new, self.pa[mine] * self.n + self.pb[mine])]
        if len(new) == 0:
            return
        vals = {k: np.zeros(len(new), dt) for k, dt in self._PAIR}
        vals["pa"], vals["pb"] = new // self.n, new % self.n
        self._eval(self._append_pairs(vals))

    # ---------------------------------------------------------------- growth
    def grow_to(self, new_sig):
        """Set the target scales; F follows exactly (by g^-2 where both grew alike, else evaluated)."""
        new_sig = np.minimum(new_sig, 1.0)
        g = new_sig / self.sig
        self.sig = new_sig
        changed = np.flatnonzero(g != 1.0)
        if len(changed) == 0:
            return
        self.Qw[changed] = self._qw(changed)
        self._set_rho()
        ga, gb = g[self.pa], g[self.pb]
        if self.t == 0:
            same = (ga == gb) & (ga != 1.0)
            self.F[same] /= ga[same] ** 2
            self.budget[same] = -np.inf   # evaluated again as soon as a member moves
            redo = np.flatnonzero(ga != gb)
        else:
            redo = np.flatnonzero((ga != 1.0) | (gb != 1.0))
        before = self.C[changed].copy()
        self._clamp(changed)
        moved = np.zeros(self.n, bool)
        moved[changed[np.any(self.C[changed] != before, axis=1)]] = True
        if moved.any():
            redo = np.union1d(redo, np.flatnonzero(moved[self.pa] | moved[self.pb]))
        # sphere bounds scaled below F_T say nothing any more: evaluate those pairs
        redo = np.union1d(redo, np.flatnonzero(~self.exact & (self.F < self.F_T)))
        # a new list (when the walls pushed some far) keeps the values of the pairs of inclusions that neither
        # grew nor moved; the others are evaluated again (budget -inf: stale)
        self.budget[redo] = -np.inf
        moved[changed] = True
        if not self._maybe_rebuild(moved) and len(redo):
            self._eval(redo)

    # ---------------------------------------------------------------- relaxation
    def overlapping(self):
        return np.flatnonzero(self.F < self.F_T)

    def sweep(self, rng):
        """One relaxation sweep. Returns the number of overlapping pairs before it (0: resolved, nothing done)."""
        over = self.overlapping()
        if len(over) == 0:
            return 0
        self.sweeps += 1
        a, b = self.pa[over], self.pb[over]
        F, lam = self.F[over], self.lam[over]
        r = self._r(a, b)
        dz = np.maximum(np.sqrt(np.einsum("ij,ij->i", r, r)), 1e-12)
        push = dz * (np.sqrt(self.F_PUSH / np.maximum(F, 1e-12)) - 1.0) + 1e-9
        u = r / dz[:, None]
        wa = self.m[b] / (self.m[a] + self.m[b])
        # contact point and normal at the PW optimum: x = G^-1 r, p = c_a + (1 - lam) Q_a x = c_b - lam Q_b x
        Qa, Qb = self.Qw[a], self.Qw[b]
        G = (1.0 - lam)[:, None, None] * Qa + lam[:, None, None] * Qb
        x = np.linalg.solve(G, r[:, :, None])[:, :, 0]
        nrm = x / np.maximum(np.linalg.norm(x, axis=1), 1e-300)[:, None]
        rho_a = (1.0 - lam)[:, None] * np.einsum("nij,nj->ni", Qa, x)
        rho_b = -lam[:, None] * np.einsum("nij,nj->ni", Qb, x)
        ta = np.cross(rho_a, -nrm)      # turning a about ta moves its contact point along -n
        tb = np.cross(rho_b, nrm)
        sa = np.einsum("ij,ij->i", ta, ta)
        sb = np.einsum("ij,ij->i", tb, tb)
        ra2 = np.einsum("ij,ij->i", rho_a, rho_a)
        rb2 = np.einsum("ij,ij->i", rho_b, rho_b)
        # share of the push done by turning: beta sin^2(lever, normal), i.e. 0 for spheres
        fa = self.BETA * sa / np.maximum(ra2, 1e-300)
        fb = self.BETA * sb / np.maximum(rb2, 1e-300)
        da = push * wa
        db = push * (1.0 - wa)
        disp = _scatter(self.n, a, -((1.0 - fa) * da)[:, None] * u, b, ((1.0 - fb) * db)[:, None] * u)
        turn = _scatter(self.n, a, ((fa * da) / np.maximum(sa, 1e-300))[:, None] * ta,
                        b, ((fb * db) / np.maximum(sb, 1e-300))[:, None] * tb)
        moved = np.flatnonzero(np.any(disp != 0, axis=1))
        c_old = self.C[moved].copy()
        self.C[moved] += self.RELAX * disp[moved]
        self.C[moved] += 1e-4 * self.skin * rng.standard_normal((len(moved), 3))
        w = self.RELAX * turn[moved]
        if not self.periodic:
            w += self._wall_turns(moved, self.C[moved])
        th = np.sqrt(np.einsum("ij,ij->i", w, w))
        w *= (np.minimum(th, self.MAX_TURN) / np.where(th > 0, th, 1.0))[:, None]
        rot = th > 0
        if np.any(rot):
            k = moved[rot]
            self.turns += len(k)
            M = _rodrigues(w[rot])
            self.R[k] = np.matmul(self.R[k], np.swapaxes(M, 1, 2))   # R' = R M^T: rows (axes) turned by M
            self.Qw[k] = self._qw(k)
        if self.periodic:
            step = self.C[moved] - c_old
            self.C[moved] = self.origin + np.mod(self.C[moved] - self.origin, self.size)
        else:
            self._clamp(moved)
            step = self.C[moved] - c_old
        self.moved_len[moved] += np.sqrt(np.einsum("ij,ij->i", step, step))
        if np.any(rot):
            self.turned[moved[rot]] += np.minimum(th[rot], self.MAX_TURN)
        mv = np.zeros(self.n, bool)
        mv[moved[np.any(self.C[moved] != c_old, axis=1) | rot]] = True
        if not self._maybe_rebuild(mv):
            self._eval(self._stale(np.flatnonzero(mv[self.pa] | mv[self.pb])))
        return len(over)

    def evict(self, limit):
        """Take out the smaller member of overlapping pairs (those in most overlaps first), at most ``limit``."""
        over = self.overlapping()
        a, b = self.pa[over], self.pb[over]
        vol = np.prod(self.L0, axis=1)
        small = np.where(vol[a] < vol[b], a, np.where(vol[b] < vol[a], b, np.minimum(a, b)))
        hits = np.bincount(np.r_[a, b], minlength=self.n)
        cand = np.unique(small)
        order = np.lexsort((cand, vol[cand], -hits[cand]))
        out = cand[order[:limit]]
        self.alive[out] = False
        gone = ~(self.alive[self.pa] & self.alive[self.pb])
        self.F[gone] = np.inf
        return out

    def finish(self):
        """Write the state back into the packer (frames re-orthonormalised)."""
        pk = self.pk
        if self.n == 0:
            return
        R = _orthonormalise(self.R)
        pk.C[self.ids] = self.C
        pk.R[self.ids] = R
        pk.placed[self.ids[~self.alive]] = False


def grow_compaction(pk, waiting):
    """Stage 4 of the packer: shrink, put the waiting inclusions in, grow back with relaxation. Returns the ids
    still waiting (taken out when jammed and not put back by the final free-space insertion)."""
    t_budget = pk.max_time if pk.max_time > 0 else math.inf
    waiting = np.asarray(waiting, np.int64)
    box = float(pk.cyl.volume if pk.cyl is not None else np.prod(pk.size))
    phi_now = pk._placed_volume() / box
    phi_t = pk.vtarget / box
    # one common scale at which the placed and the waiting together are about as dense as take-and-place got
    s_all = float(np.clip(0.98 * (phi_now / phi_t) ** (1.0 / 3.0), 0.5, 0.98))
    pk._set_scale(s_all)
    sig = np.full(pk.N, s_all)
    pk.attempts[waiting] = 0
    waiting = pk._place_by_class(waiting, N_INSERT, f"compaction (scale {s_all:.3f})", min_rate=INSERT_MIN_RATE,
                                 window=INSERT_WINDOW)
    # the rest at smaller scales of their own
    for f in TAIL_SCALES:
        if len(waiting) == 0:
            break
        s = f * s_all
        pk.L[waiting] = s * pk.L0[waiting]
        sig[waiting] = s
        pk._fm = None
        waiting = pk._place_by_class(waiting, N_INSERT, f"compaction (scale {s:.3f})",
                                     min_rate=INSERT_MIN_RATE if f != TAIL_SCALES[-1] else 0.0,
                                     window=INSERT_WINDOW)
    pk._say(f"compaction: placed at scale {s_all:.3f}, {int((sig[pk.placed] < s_all).sum())} of them smaller"
            + (f"; {len(waiting)} did not fit at all" if len(waiting) else ""))
    ids = np.flatnonzero(pk.placed)
    st = _Grow(pk, ids, sig[ids])
    rng = pk.rng
    evicted = []
    ok = False
    # everything to full size at once; the relaxation removes the overlaps that this makes
    st.grow_to(np.ones(st.n))
    n0 = best = max(1, len(st.overlapping()))
    pk._stage_start(0.95)
    since = 0
    while True:
        if time.perf_counter() - pk.t0 > t_budget:
            pk._say(f"compaction: time budget of {t_budget:g} s reached")
            break
        n_over = st.sweep(rng)
        if n_over == 0:
            ok = True
            break
        if n_over < 0.95 * best:
            best, since = n_over, 0
        else:
            since += 1
        if since >= PATIENCE or st.sweeps >= MAX_SWEEPS:
            # jammed: take out the smaller member of overlapping pairs (1 % at most), go on with the rest
            out = st.evict(st.n if st.sweeps >= MAX_SWEEPS else max(1, st.n // 100))
            evicted.append(st.ids[out])
            pk._say(f"compaction: jammed after {st.sweeps} sweeps with {n_over} overlapping pairs; "
                    f"{len(out)} inclusions taken out")
            best, since = max(1, len(st.overlapping())), 0
        if st.sweeps % 5 == 0:
            pk._poll_stage(1.0 - min(n_over, n0) / n0,
                     f"compaction: {n_over} overlapping pairs ({int(st.alive.sum())} inclusions)")
    pk.counters["compaction_steps"] += 1
    pk.counters["relax_iterations"] += st.sweeps
    pk.counters["neighbour_rebuilds"] = pk.counters.get("neighbour_rebuilds", 0) + st.rebuilds
    pk.counters["neighbour_refreshes"] = pk.counters.get("neighbour_refreshes", 0) + st.refreshes
    pk.counters["pairs_skipped"] = pk.counters.get("pairs_skipped", 0) + st.skipped
    pk.counters["contact_evaluations"] = pk.counters.get("contact_evaluations", 0) + st.evaluations
    pk.counters["turns"] = pk.counters.get("turns", 0) + st.turns
    pk.counters["centre_line_bounds"] = pk.counters.get("centre_line_bounds", 0) + st.bounded
    pk._say(f"compaction: {'resolved' if ok else 'NOT resolved'} at full size after {st.sweeps} relaxation sweeps, "
            f"{st.rebuilds} neighbour-list builds, {st.refreshes} partial updates")
    st.finish()
    waiting = np.concatenate([waiting] + evicted) if evicted else waiting
    pk._set_scale(1.0)
    if not ok:
        # keep what fits at full size: take out the smaller offenders
        waiting = np.r_[waiting, pk._evict_overlaps(np.flatnonzero(pk.placed))]
    if len(waiting):
        pk._set_scale(1.0)
        waiting = pk._place_by_class(np.unique(waiting), pk.n_max, "final insertion", free_space=True)
    return waiting
