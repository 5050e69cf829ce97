"""Exact overlap and distance tests for pairs of ellipsoids (vectorised, pure numpy).

Conventions (see docs/DESIGN.md, "Overlap kernels"): an ellipsoid is given by its centre ``c (3,)``, its
principal directions ``axes (3, 3)`` (row k = unit direction of semi-axis k) and its semi-axes ``l (3,)``
(any order). Its shape matrix is ``Q = R^T diag(l^2) R`` so that the solid is
``{x : (x - c)^T Q^{-1} (x - c) <= 1}`` and its support function is ``h(u) = sqrt(u^T Q u)``.
For a pair, ``r = c2 - c1``.

* :func:`contact_function` -- the Perram-Wertheim contact function ``F``: ``F < 1`` iff the interiors
  intersect, ``F = 1`` iff the solids touch, ``F(k r) = k^2 F(r)``.
* :func:`separation` -- the exact Euclidean distance between two separated ellipsoids and the direction of
  the gap, from the support-function formula ``dist = max_{|u|=1} u.r - h1(u) - h2(u)``.
* :func:`overlap_kernel` -- the unvalidated test used by the packer: "closer than ``gap``".
* :func:`ellipsoids_overlap` -- the validated public test.

The hot loops work on the six independent entries of the symmetric 3x3 matrices, held as separate 1-D arrays,
with closed-form adjugates; no ``numpy.linalg`` call is made per iteration.
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple, Union

import numpy as np

#: anything numpy.asarray turns into a float array of the documented shape
ArrayLike = Union[float, Sequence, np.ndarray]

__all__ = [
    "ellipsoids_overlap",
    "shape_matrices",
    "box_extents",
    "half_extents",
    "contact_function",
    "contact_normal",
    "separation",
    "overlap_kernel",
    "centre_line_bound",
    "centre_line_overlap",
]

_ORTHO_TOL = 1e-6          # accepted max |R R^T - I| for the principal directions
_LAM_TOL = 1e-13           # Newton/bisection tolerance on the PW parameter lambda (in [0, 1])
_LAM_MAXITER = 100         # the bisection safeguard alone reaches 1e-13 in ~45 steps
_SEP_TOL = 1e-12           # Riemannian Newton: stop when the step on the unit sphere is below this
_SEP_MAXITER = 60
_SEP_MAXHALF = 40          # backtracking halvings per Newton step
_EPS = np.finfo(float).eps
_CHUNK = 8192              # pairs per block: keeps the temporaries in cache (about 4x faster than 1e5 at once)

# the six independent entries of a symmetric 3x3 matrix, in this order: a=00 b=11 c=22 d=01 e=02 f=12
_SYM = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


# --------------------------------------------------------------------------- small batched 3x3 helpers
def _sym6(Q):
    """(n, 3, 3) symmetric -> list of 6 contiguous (n,) arrays (a, b, c, d, e, f)."""
    return [np.ascontiguousarray(Q[:, i, j]) for i, j in _SYM]


def _vec3(v):
    return [np.ascontiguousarray(v[:, k]) for k in range(3)]


def _take(arrs, idx):
    return [a[idx] for a in arrs]


def _mv(S, v):
    """Symmetric matrix (6-list) times vector (3-list)."""
    a, b, c, d, e, f = S
    x, y, z = v
    return [a * x + d * y + e * z, d * x + b * y + f * z, e * x + f * y + c * z]


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _adj(S):
    """Adjugate (6-list) and determinant of a symmetric 3x3 matrix (6-list)."""
    a, b, c, d, e, f = S
    c00 = b * c - f * f
    c11 = a * c - e * e
    c22 = a * b - d * d
    c01 = e * f - d * c
    c02 = d * f - b * e
    c12 = d * e - a * f
    det = a * c00 + d * c01 + e * c02
    return [c00, c11, c22, c01, c02, c12], det


def _sym_sqrt_from_l(S, l):
    """U = Q^{1/2} for Q = R^T diag(l^2) R, knowing l, without R.

    Cayley-Hamilton for U (invariants I, II, III of U = elementary symmetric functions of l) gives
    U^3 - I U^2 + II U - III = 0, i.e. U (Q + II) = I Q + III, so U = (I Q + III)(Q + II)^{-1}. The
    eigenvalues of Q + II are l_k^2 + II with II >= lmax lmid, so its condition number is at most
    1 + lmax / lmid: accurate for any semi-axes, repeated ones (spheres) included.
    """
    l0, l1, l2 = l[:, 0], l[:, 1], l[:, 2]
    inv1 = l0 + l1 + l2
    inv2 = l0 * l1 + l1 * l2 + l2 * l0
    inv3 = l0 * l1 * l2
    a, b, c, d, e, f = S
    M = [a + inv2, b + inv2, c + inv2, d, e, f]
    C, det = _adj(M)
    N = [inv1 * a + inv3, inv1 * b + inv3, inv1 * c + inv3, inv1 * d, inv1 * e, inv1 * f]
    # full product N C (symmetric because N and C commute); entries (i, j) from rows of N, columns of C
    na, nb, nc, nd, ne, nf = N
    ca, cb, cc, cd, ce, cf = C
    inv_det = 1.0 / det
    u00 = (na * ca + nd * cd + ne * ce) * inv_det
    u11 = (nd * cd + nb * cb + nf * cf) * inv_det
    u22 = (ne * ce + nf * cf + nc * cc) * inv_det
    u01 = (na * cd + nd * cb + ne * cf) * inv_det
    u02 = (na * ce + nd * cf + ne * cc) * inv_det
    u12 = (nd * ce + nb * cf + nf * cc) * inv_det
    return [u00, u11, u22, u01, u02, u12]


# --------------------------------------------------------------------------- Perram-Wertheim kernel
def _pw(r, S1, S2, want_x=False, lam0=None, tol=_LAM_TOL, max_iter=_LAM_MAXITER, decide=None, below=True):
    """Perram-Wertheim contact function on 1-D component arrays.

    ``r`` is a 3-list, ``S1``/``S2`` are 6-lists of (n,) arrays. Returns ``F, lam`` and, if ``want_x``,
    the 3-list ``x = G(lam)^{-1} r`` (the common normal direction at the optimum, not normalised).
    ``lam0`` (n,), optional: starting values in (0, 1) (e.g. from a slightly inflated pair).

    F(lam) = lam (1 - lam) f(lam), f = r^T G^{-1} r, G = Q1 + lam (Q2 - Q1). With x = G^{-1} r, A = Q2 - Q1:
    f' = -x^T A x, f'' = 2 (A x)^T G^{-1} (A x). F is strictly concave on (0, 1) with F'(0) > 0 > F'(1), so
    its maximiser is the unique root of F', found by Newton's method inside a bisection bracket.

    ``decide`` (a float, optional): only which side of ``decide`` F lies on is wanted. A pair stops as soon as
    its current value F(lam) (a lower bound of the maximum) is above ``decide``, or the tangent at lam over the
    bracket (an upper bound, F being concave) is below it, each by a relative margin of 1e-9; the F returned
    is then that current value, on the same side of ``decide`` as the maximum. Pairs within the margins
    converge as without it. ``below=False``: only pairs above ``decide`` stop early (those below converge; their
    F is the maximum).
    """
    n = r[0].shape[0]
    F = np.zeros(n)
    lam = np.full(n, 0.5)
    X = [np.zeros(n) for _ in range(3)] if want_x else None
    A = [s2 - s1 for s1, s2 in zip(S1, S2)]
    # initial guess, exact for spheres: at the optimum lam / (1 - lam) = h1(n) / h2(n) with n the contact
    # normal; approximate n by r.
    h1 = np.sqrt(_dot(r, _mv(S1, r)))
    h2 = np.sqrt(_dot(r, _mv(S2, r)))
    hs = h1 + h2
    live = hs > 0                                       # r == 0: F = 0 identically
    if lam0 is None:
        lam0 = h1 / hs
    if live.all():
        idx = None                                      # identity: no gather needed
        l = np.array(lam0, dtype=float, copy=True)
        rs, S1s, As = r, S1, A
    else:
        idx = np.flatnonzero(live)
        if idx.size == 0:
            return (F, lam, X) if want_x else (F, lam)
        l = lam0[idx]
        rs, S1s, As = _take(r, idx), _take(S1, idx), _take(A, idx)
    m_act = l.size
    lo = np.zeros(m_act)
    hi = np.ones(m_act)
    fin = np.zeros(m_act, dtype=bool)                   # converged; frozen until the next compaction
    for it in range(max_iter):
        G = [s + l * a for s, a in zip(S1s, As)]
        C, det = _adj(G)
        x = [v / det for v in _mv(C, rs)]               # divisions (not * 1/det): exact in exact cases
        f = _dot(rs, x)
        Ax = _mv(As, x)
        p = _dot(x, Ax)
        q = _dot(Ax, _mv(C, Ax)) / det
        w = l * (1.0 - l)
        m = 1.0 - 2.0 * l
        d1 = m * f - w * p
        d2 = 2.0 * (w * q - f - m * p)
        step = -d1 / d2
        pos = d1 > 0
        lo = np.maximum(lo, l * pos)                    # F' > 0: the root is above l
        hi = np.minimum(hi, l + pos)                    # F' <= 0: the root is at or below l
        # converged: Newton step below tol, F' zero within its rounding error, or bracket collapsed
        fin |= ((np.abs(step) <= tol) | (np.abs(d1) <= 8.0 * _EPS * (np.abs(m * f) + np.abs(w * p)))
                | (hi - lo <= tol))
        if decide is not None:
            Fl = w * f
            up = Fl + d1 * np.where(d1 > 0, hi - l, lo - l)
            margin = 1e-9 * (np.abs(Fl) + np.abs(d1) + abs(decide))
            fin |= (Fl > decide + margin) | ((up < decide - margin) & below)
        new = l + step * ~fin
        bad = ~(fin | ((new >= lo) & (new <= hi) & (d2 < 0)))   # outside the bracket (or nan): bisect
        if bad.any():
            new = np.where(bad, 0.5 * (lo + hi), new)
        ndone = np.count_nonzero(fin)
        last = it == max_iter - 1
        if ndone == l.size or ndone * 8 >= l.size or last:
            done = np.ones(l.size, dtype=bool) if last else fin
            ndone = l.size if last else ndone
            dj = np.flatnonzero(done)
            j = dj if idx is None else idx[dj]
            F[j] = w[dj] * f[dj]
            lam[j] = l[dj]
            if want_x:
                for k in range(3):
                    X[k][j] = x[k][dj]
            if ndone == l.size:
                break
            kj = np.flatnonzero(~done)
            idx = kj if idx is None else idx[kj]
            l, lo, hi = new[kj], lo[kj], hi[kj]
            fin = fin[kj]
            rs, S1s, As = _take(rs, kj), _take(S1s, kj), _take(As, kj)
        else:
            l = new
    return (F, lam, X) if want_x else (F, lam)


# --------------------------------------------------------------------------- distance kernel
def _basis(u):
    """Orthonormal tangent basis (e1, e2) of the unit vectors u (Duff et al. 2017, branchless)."""
    ux, uy, uz = u
    sign = np.where(uz >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + uz)
    b = ux * uy * a
    e1 = [1.0 + sign * ux * ux * a, sign * b, -sign * ux]
    e2 = [b, sign + uy * uy * a, -uy]
    return e1, e2


def _sep_eval(r, S1, S2, u):
    q1 = _mv(S1, u)
    q2 = _mv(S2, u)
    h1 = np.sqrt(_dot(u, q1))
    h2 = np.sqrt(_dot(u, q2))
    return q1, q2, h1, h2, _dot(u, r) - h1 - h2


def _sep(r, S1, S2, u, tol=_SEP_TOL, max_iter=_SEP_MAXITER):
    """Maximise s(u) = u.r - h1(u) - h2(u) over unit u by Riemannian Newton ascent with backtracking.

    ``u`` (3-list of unit (n,) arrays) must have s(u) >= 0 (up to rounding), e.g. the PW contact normal of
    a separated pair. On the tangent plane of u the Hessian of h = sqrt(u^T Q u), (Q - q q^T / h^2) / h with
    q = Q u, is positive definite (Cauchy-Schwarz), so the Riemannian Hessian of s, P H P - (u.grad s) P =
    P H P - s P, is negative definite while s >= 0: every Newton step is an ascent direction, and the
    backtracking keeps s non-decreasing. s is concave and 1-homogeneous, so its superlevel sets
    {s >= c |u|}, c > 0, are convex cones and the local maximum reached is the global one.
    Returns ``dist (n,)`` (= max s, clipped at 0) and ``u``.
    """
    n = r[0].shape[0]
    dist = np.zeros(n)
    U = [np.array(c, dtype=float, copy=True) for c in u]
    if n == 0:
        return dist, U
    idx = None
    rs, S1s, S2s, us = list(r), list(S1), list(S2), list(U)
    q1, q2, h1, h2, s = _sep_eval(rs, S1s, S2s, us)
    for it in range(max_iter):
        e1, e2 = _basis(us)
        ih1, ih2 = 1.0 / h1, 1.0 / h2
        g = [rc - a * ih1 - b * ih2 for rc, a, b in zip(rs, q1, q2)]
        g1 = _dot(e1, g)
        g2 = _dot(e2, g)
        # tangent-plane Hessian of h_i: e_a^T (Q / h - q q^T / h^3) e_b
        Q1e1, Q1e2 = _mv(S1s, e1), _mv(S1s, e2)
        Q2e1, Q2e2 = _mv(S2s, e1), _mv(S2s, e2)
        a1, b1 = _dot(e1, q1), _dot(e2, q1)
        a2, b2 = _dot(e1, q2), _dot(e2, q2)
        ih13, ih23 = ih1 * ih1 * ih1, ih2 * ih2 * ih2
        H11 = -s - (_dot(e1, Q1e1) * ih1 - a1 * a1 * ih13 + _dot(e1, Q2e1) * ih2 - a2 * a2 * ih23)
        H22 = -s - (_dot(e2, Q1e2) * ih1 - b1 * b1 * ih13 + _dot(e2, Q2e2) * ih2 - b2 * b2 * ih23)
        H12 = -(_dot(e1, Q1e2) * ih1 - a1 * b1 * ih13 + _dot(e1, Q2e2) * ih2 - a2 * b2 * ih23)
        det = H11 * H22 - H12 * H12
        v1 = (H12 * g2 - H22 * g1) / det
        v2 = (H12 * g1 - H11 * g2) / det
        ok = (det > 0) & (H11 < 0)
        if not ok.all():
            # only from rounding near s = 0: fall back to a scaled gradient step
            sc = np.abs(H11) + np.abs(H22)
            sc = np.where(sc > 0, sc, 1.0)
            v1 = np.where(ok, v1, g1 / sc)
            v2 = np.where(ok, v2, g2 / sc)
        V = [v1 * a + v2 * b for a, b in zip(e1, e2)]
        vnorm = np.sqrt(v1 * v1 + v2 * v2)
        slack = 4.0 * _EPS * (np.abs(_dot(us, rs)) + h1 + h2)
        # full step first; backtrack (halving) only where s would decrease
        cand = [c + v for c, v in zip(us, V)]
        cn = 1.0 / np.sqrt(_dot(cand, cand))
        cand = [c * cn for c in cand]
        cq1, cq2, ch1, ch2, cs = _sep_eval(rs, S1s, S2s, cand)
        rej = ~(cs >= s - slack)
        step = vnorm
        if rej.any():
            step = vnorm.copy()
            pend = np.flatnonzero(rej)
            tp = np.ones(pend.size)
            for _half in range(_SEP_MAXHALF):
                tp *= 0.5
                sub = [c[pend] + tp * v[pend] for c, v in zip(us, V)]
                sn = 1.0 / np.sqrt(_dot(sub, sub))
                sub = [c * sn for c in sub]
                sq1, sq2, sh1, sh2, ss = _sep_eval(_take(rs, pend), _take(S1s, pend), _take(S2s, pend), sub)
                acc = ss >= s[pend] - slack[pend]
                ia = np.flatnonzero(acc)
                ja = pend[ia]
                for k in range(3):
                    cand[k][ja] = sub[k][ia]
                    cq1[k][ja] = sq1[k][ia]
                    cq2[k][ja] = sq2[k][ia]
                ch1[ja], ch2[ja], cs[ja] = sh1[ia], sh2[ia], ss[ia]
                step[ja] = tp[ia] * vnorm[ja]
                keep = np.flatnonzero(~acc)
                pend, tp = pend[keep], tp[keep]
                if pend.size == 0:
                    break
            else:
                # no ascent even for tiny steps: at the maximum within rounding; stay put
                for k in range(3):
                    cand[k][pend] = us[k][pend]
                    cq1[k][pend] = q1[k][pend]
                    cq2[k][pend] = q2[k][pend]
                ch1[pend], ch2[pend], cs[pend] = h1[pend], h2[pend], s[pend]
                step[pend] = 0.0
        us, q1, q2, h1, h2, s = cand, cq1, cq2, ch1, ch2, cs
        done = step <= tol
        ndone = np.count_nonzero(done)
        last = it == max_iter - 1
        if ndone == s.size or (ndone and ndone * 8 >= s.size) or last:
            if last:
                done[:] = True
                ndone = s.size
            dj = np.flatnonzero(done)
            j = dj if idx is None else idx[dj]
            dist[j] = s[dj]
            for k in range(3):
                U[k][j] = us[k][dj]
            if ndone == s.size:
                break
            kj = np.flatnonzero(~done)
            idx = kj if idx is None else idx[kj]
            rs, S1s, S2s, us = _take(rs, kj), _take(S1s, kj), _take(S2s, kj), _take(us, kj)
            q1, q2 = _take(q1, kj), _take(q2, kj)
            h1, h2, s = h1[kj], h2[kj], s[kj]
    return np.maximum(dist, 0.0), U


# --------------------------------------------------------------------------- array plumbing
def _as_pairs(r, Q1, Q2):
    r = np.asarray(r, dtype=float)
    Q1 = np.asarray(Q1, dtype=float)
    Q2 = np.asarray(Q2, dtype=float)
    if r.shape[-1:] != (3,) or Q1.shape[-2:] != (3, 3) or Q2.shape[-2:] != (3, 3):
        raise ValueError(f"expected r (n, 3), Q1 and Q2 (n, 3, 3); got {r.shape}, {Q1.shape}, {Q2.shape}")
    lead = np.broadcast_shapes(r.shape[:-1], Q1.shape[:-2], Q2.shape[:-2])
    n = int(np.prod(lead)) if lead else 1
    r = np.broadcast_to(r, lead + (3,)).reshape(n, 3)
    Q1 = np.broadcast_to(Q1, lead + (3, 3)).reshape(n, 3, 3)
    Q2 = np.broadcast_to(Q2, lead + (3, 3)).reshape(n, 3, 3)
    return r, Q1, Q2


# --------------------------------------------------------------------------- public kernels
def shape_matrices(axes: ArrayLike, l: ArrayLike) -> np.ndarray:
    """Shape matrices ``Q = R^T diag(l^2) R`` of ellipsoids.

    Parameters
    ----------
    axes : (n, 3, 3) or (3, 3) float
        Row k is the unit direction of semi-axis k.
    l : (n, 3) or (3,) float
        Semi-axes, any order.

    Returns
    -------
    Q : (n, 3, 3) float
        Symmetric positive definite; the ellipsoid is ``{x : (x - c)^T Q^{-1} (x - c) <= 1}``.
        Leading dimensions broadcast; single inputs give shape (1, 3, 3).
    """
    axes = np.asarray(axes, dtype=float)
    l = np.asarray(l, dtype=float)
    Q = np.einsum("...ki,...k,...kj->...ij", axes, l * l, axes)
    Q = 0.5 * (Q + np.swapaxes(Q, -1, -2))              # exactly symmetric
    return Q.reshape(-1, 3, 3)


def box_extents(Q: ArrayLike) -> np.ndarray:
    """Exact half-extents of ellipsoids along x, y, z from their shape matrices.

    The support function at the unit vector ``e_k`` is ``sqrt(Q_kk)``: the ellipsoid's centre lies that far from
    each of its two bounding planes normal to ``x_k``.

    Parameters
    ----------
    Q : (..., 3, 3) float
        Shape matrices (see :func:`shape_matrices`).

    Returns
    -------
    ext : (..., 3) float
    """
    return np.sqrt(np.einsum("...kk->...k", np.asarray(Q, dtype=float)))


def half_extents(axes: ArrayLike, l: ArrayLike) -> np.ndarray:
    """Exact half-extents along x, y, z straight from directions and semi-axes (no shape matrix formed).

    ``ext_j = sqrt(sum_k R_kj^2 l_k^2)``, the same as ``box_extents(shape_matrices(axes, l))`` up to rounding.

    Parameters
    ----------
    axes : (..., 3, 3) float
        Row k is the unit direction of semi-axis k.
    l : (..., 3) float
        Semi-axes.

    Returns
    -------
    ext : (..., 3) float
    """
    axes = np.asarray(axes, dtype=float)
    l = np.asarray(l, dtype=float)
    return np.sqrt(np.einsum("...kj,...k->...j", axes * axes, l * l))


def contact_function(r: ArrayLike, Q1: ArrayLike, Q2: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """Perram-Wertheim contact function of ellipsoid pairs.

    ``F = max_{0 <= lam <= 1} lam (1 - lam) r^T G(lam)^{-1} r`` with ``G = (1 - lam) Q1 + lam Q2``.

    Parameters
    ----------
    r : (n, 3) float
        Centre differences ``c2 - c1``.
    Q1, Q2 : (n, 3, 3) float
        Shape matrices (see :func:`shape_matrices`). Leading dimensions broadcast.

    Returns
    -------
    F : (n,) float
        ``F < 1``: the interiors intersect; ``F = 1``: the solids touch; ``F > 1``: they are disjoint.
        ``sqrt(F)`` is the factor by which both ellipsoids must be scaled about their centres to touch, and
        ``F(k r) = k^2 F(r)``. ``F = 0`` for ``r = 0``.
    lam : (n,) float
        The maximiser, in (0, 1) (0.5 for ``r = 0``).

    Notes
    -----
    F(lam) is strictly concave; its maximiser is found by Newton's method on F'(lam) = 0 safeguarded by a
    bisection bracket, to ``|dlam| <= 1e-13``, with closed-form 3x3 adjugates (no per-iteration linear
    algebra calls). The start ``lam0 = h1(r) / (h1(r) + h2(r))`` is exact for spheres.

    References
    ----------
    .. [1] J. W. Perram, M. S. Wertheim, "Statistical mechanics of hard ellipsoids. I. Overlap algorithm
       and the contact function", J. Comput. Phys. 58 (1985) 409-416.
    """
    r, Q1, Q2 = _as_pairs(r, Q1, Q2)
    n = r.shape[0]
    F = np.empty(n)
    lam = np.empty(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            F[a:b], lam[a:b] = _pw(_vec3(r[a:b]), _sym6(Q1[a:b]), _sym6(Q2[a:b]))
    return F, lam


def contact_normal(r: ArrayLike, Q1: ArrayLike, Q2: ArrayLike, lam: ArrayLike) -> np.ndarray:
    """Unit common normal ``n = x / |x|``, ``x = G(lam)^{-1} r``, at the PW optimum ``lam``.

    At the maximiser of the contact function, the two ellipsoids scaled by ``sqrt(F)`` about their centres
    touch at the point ``c1 + (1 - lam) Q1 x = c2 - lam Q2 x``, where both outward normals are parallel to ``x``;
    ``n`` points from ellipsoid 1 towards ellipsoid 2 (``n . r > 0``). The zero vector is returned for
    ``r = 0``.

    Parameters
    ----------
    r : (n, 3) float
    Q1, Q2 : (n, 3, 3) float
    lam : (n,) float
        As returned by :func:`contact_function`.

    Returns
    -------
    normal : (n, 3) float
    """
    r, Q1, Q2 = _as_pairs(r, Q1, Q2)
    lam = np.broadcast_to(np.asarray(lam, dtype=float).reshape(-1), (r.shape[0],))
    S1, S2 = _sym6(Q1), _sym6(Q2)
    G = [(1.0 - lam) * a + lam * b for a, b in zip(S1, S2)]
    C, det = _adj(G)
    x = np.stack(_mv(C, _vec3(r)), axis=1) / det[:, None]
    norm = np.linalg.norm(x, axis=1)
    out = np.zeros_like(x)
    nz = norm > 0
    out[nz] = x[nz] / norm[nz, None]
    return out


def _separation_chunk(rt, S1, S2, u0):
    n = rt[0].shape[0]
    ustart = np.zeros((n, 3))
    need_pw = np.ones(n, dtype=bool)
    if u0 is not None:
        nrm = np.linalg.norm(u0, axis=1)
        good = nrm > 0
        ustart[good] = u0[good] / nrm[good, None]
        ut = _vec3(ustart)
        s0 = _dot(ut, rt) - np.sqrt(_dot(ut, _mv(S1, ut))) - np.sqrt(_dot(ut, _mv(S2, ut)))
        need_pw = ~(good & (s0 > 0))
    sep = ~need_pw
    j = np.flatnonzero(need_pw)
    if j.size:
        F, _lam, x = _pw(_take(rt, j), _take(S1, j), _take(S2, j), want_x=True)
        xs = np.stack(x, axis=1)
        xn = np.linalg.norm(xs, axis=1)
        ok = xn > 0
        ustart[j[ok]] = xs[ok] / xn[ok, None]
        sep[j[F > 1.0]] = True
    dist = np.zeros(n)
    k = np.flatnonzero(sep)
    if k.size:
        d, uk = _sep(_take(rt, k), _take(S1, k), _take(S2, k), _vec3(ustart[k]))
        dist[k] = d
        ustart[k] = np.stack(uk, axis=1)
    return dist, ustart


def separation(r: ArrayLike, Q1: ArrayLike, Q2: ArrayLike,
               u0: Optional[ArrayLike] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Exact Euclidean distance between the surfaces of separated ellipsoids.

    ``dist = max_{|u| = 1} s(u)``, ``s(u) = u.r - sqrt(u^T Q1 u) - sqrt(u^T Q2 u)`` (the support-function
    formula for the distance of disjoint convex bodies), found by a Riemannian Newton ascent on the unit
    sphere, with backtracking, started from the Perram-Wertheim contact normal (where ``s >= 0``) and run
    until the step is below 1e-12. ``s`` is concave and 1-homogeneous, so the maximum found is global.

    Parameters
    ----------
    r : (n, 3) float
        Centre differences ``c2 - c1``.
    Q1, Q2 : (n, 3, 3) float
        Shape matrices. Leading dimensions broadcast.
    u0 : (n, 3) float, optional
        Starting directions (normalised here). Where ``s(u0) <= 0`` the PW normal is used instead.

    Returns
    -------
    dist : (n,) float
        Distance between the closed solids; 0 when they touch or intersect (``F <= 1``).
    u : (n, 3) float
        Unit direction of the gap (from 1 towards 2): the closest points are
        ``c1 + Q1 u / h1(u)`` and ``c2 - Q2 u / h2(u)``, ``h_i(u) = sqrt(u^T Q_i u)``.
        For touching or intersecting pairs, the PW contact normal.

    References
    ----------
    .. [1] R. Schneider, "Convex Bodies: The Brunn-Minkowski Theory", Cambridge University Press (1993).
    .. [2] P.-A. Absil, R. Mahony, R. Sepulchre, "Optimization Algorithms on Matrix Manifolds",
       Princeton University Press (2008), ch. 6 (Riemannian Newton method).
    """
    r, Q1, Q2 = _as_pairs(r, Q1, Q2)
    n = r.shape[0]
    if u0 is not None:
        u0 = np.broadcast_to(np.asarray(u0, dtype=float), (n, 3))
    dist = np.empty(n)
    u = np.empty((n, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            dist[a:b], u[a:b] = _separation_chunk(_vec3(r[a:b]), _sym6(Q1[a:b]), _sym6(Q2[a:b]),
                                                  None if u0 is None else u0[a:b])
    return dist, u


def centre_line_bound(r: ArrayLike, Q1: ArrayLike, Q2: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """Cheap rigorous bounds from the support functions along the centre line (no iteration).

    Parameters
    ----------
    r : (n, 3) float
        ``c2 - c1``.
    Q1, Q2 : (n, 3, 3) float
        Shape matrices.

    Returns
    -------
    d : (n,) float
        ``|r|``.
    hs : (n,) float
        ``h1(u) + h2(u)`` with ``u = r / |r|`` (0 for ``r = 0``).

    Notes
    -----
    * ``dist >= d - hs``: the planes normal to ``u`` through the two support points separate the solids.
    * ``F >= (d / hs)^2``: at ``lam = h1 / (h1 + h2)``, Cauchy-Schwarz gives ``r^T G^-1 r >= |r|^4 / r^T G r``
      and ``r^T G r = |r|^2 ((1 - lam) h1^2 + lam h2^2)``, so ``F(lam) >= |r|^2 / (h1 + h2)^2``; F is the maximum
      over lam. Exact for spheres. It scales like F (``F(k r) = k^2 F(r)``; both shapes grown by g: ``/ g^2``).
    """
    r = np.asarray(r, dtype=float)
    d2 = np.einsum("ij,ij->i", r, r)
    # r^T Q r as two two-operand contractions (a three-operand einsum takes twice as long)
    q1 = np.einsum("ni,ni->n", r, np.einsum("nij,nj->ni", Q1, r))
    q2 = np.einsum("ni,ni->n", r, np.einsum("nij,nj->ni", Q2, r))
    d = np.sqrt(d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        hs = np.where(d > 0, (np.sqrt(np.maximum(q1, 0.0)) + np.sqrt(np.maximum(q2, 0.0))) / d, 0.0)
    return d, hs


def centre_line_overlap(r: ArrayLike, R1: ArrayLike, l1: ArrayLike, R2: ArrayLike, l2: ArrayLike,
                        gap: float = 0.0) -> np.ndarray:
    """Cheap sufficient test of a conflict along the centre line (no iteration): the dual of
    :func:`centre_line_bound`.

    Parameters
    ----------
    r : (n, 3) float
        ``c2 - c1``.
    R1, R2 : (n, 3, 3) float
        Frames (row k: the direction of semi-axis k).
    l1, l2 : (n, 3) float
        Semi-axes.
    gap : float
        The minimum gap.

    Returns
    -------
    (n,) bool
        True where the solids are surely closer than ``gap`` (they overlap at ``gap = 0``); False says nothing.

    Notes
    -----
    Each solid holds the segment from its centre along ``u = r / |r|`` (towards the other) up to its radial
    extent ``rho(u) = (sum_k (R_k . u)^2 / l_k^2)^(-1/2)``; when ``rho1 + rho2 + gap > |r|`` those two points are
    closer than ``gap``. A relative margin of 1e-9 keeps pairs within rounding of the limit out (they go to the
    exact test).
    """
    r = np.asarray(r, dtype=float)
    d = np.sqrt(np.einsum("ij,ij->i", r, r))
    with np.errstate(divide="ignore", invalid="ignore"):
        v1 = np.einsum("nij,nj->ni", R1, r) / np.asarray(l1, float)
        v2 = np.einsum("nij,nj->ni", R2, r) / np.asarray(l2, float)
        # rho(u) |r| = |r|^2 / |v|: compare rho1 + rho2 + gap with |r| after multiplying through by |r|
        s = d * d * (1.0 / np.sqrt(np.einsum("ij,ij->i", v1, v1)) + 1.0 / np.sqrt(np.einsum("ij,ij->i", v2, v2)))
        return (d > 0) & (s + gap * d > d * d * (1.0 + 1e-9))


def _contact_below(r, Q1, Q2, level):
    """(n,) bool: the Perram-Wertheim F of the pairs is below ``level`` (each pair's iteration stops once its
    side of ``level`` is certain: :func:`_pw` with ``decide``; the same answers as ``contact_function(...)[0] <
    level``)."""
    r = np.asarray(r, dtype=float)
    n = len(r)
    out = np.empty(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            out[a:b] = _pw(_vec3(r[a:b]), _sym6(Q1[a:b]), _sym6(Q2[a:b]), decide=float(level))[0] < level
    return out


def overlap_kernel(r: ArrayLike, Q1: ArrayLike, Q2: ArrayLike, l1: ArrayLike, l2: ArrayLike,
                   gap: float) -> np.ndarray:
    """Unvalidated overlap test used by the packer: are the closed solids closer than ``gap``?

    Parameters
    ----------
    r : (n, 3) float
        ``c2 - c1``.
    Q1, Q2 : (n, 3, 3) float
        Shape matrices (leading dimensions broadcast, e.g. one candidate against many).
    l1, l2 : (n, 3) float
        Their semi-axes (any order), consistent with Q1, Q2 (used only when ``gap > 0``).
    gap : float
        Scalar >= 0.

    Returns
    -------
    overlap : (n,) bool
        ``gap == 0``: ``F < 1`` (interiors intersect; touching is not an overlap).
        ``gap > 0``: ``dist < gap``, exact. Decided first by two cheap rigorous bounds of the parallel bodies
        ``E + B(gap/2)``: an inner ellipsoid (semi-axes ``l + gap/2``; if these overlap, so do the parallel
        bodies) and an outer one (``l (1 + gap/2 / min l)``; if these do not, neither do the parallel
        bodies). Only the pairs left undecided go through the exact :func:`separation`.
    """
    r = np.asarray(r, dtype=float)
    Q1 = np.asarray(Q1, dtype=float)
    Q2 = np.asarray(Q2, dtype=float)
    lead = np.broadcast_shapes(r.shape[:-1], Q1.shape[:-2], Q2.shape[:-2])
    n = int(np.prod(lead)) if lead else 1
    r = np.broadcast_to(r, (n, 3))
    Q1 = np.broadcast_to(Q1, (n, 3, 3))
    Q2 = np.broadcast_to(Q2, (n, 3, 3))
    gap = float(gap)
    out = np.empty(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        if not gap > 0.0:
            for a in range(0, n, _CHUNK):
                b = min(n, a + _CHUNK)
                out[a:b] = _pw(_vec3(r[a:b]), _sym6(Q1[a:b]), _sym6(Q2[a:b]), decide=1.0)[0] < 1.0
            return out
        l1 = np.broadcast_to(np.asarray(l1, dtype=float), (n, 3))
        l2 = np.broadcast_to(np.asarray(l2, dtype=float), (n, 3))
        t = 0.5 * gap
        tt = t * t
        lam = np.empty(n)
        # stage 1, inner bound: semi-axes l + t, i.e. Q + 2 t Q^{1/2} + t^2 I. Its support function is
        # <= h + t (triangle inequality): it lies inside the parallel body E + B_t, so F_inner < 1 implies
        # dist < gap.
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            S1, S2 = _sym6(Q1[a:b]), _sym6(Q2[a:b])
            U1, U2 = _sym_sqrt_from_l(S1, l1[a:b]), _sym_sqrt_from_l(S2, l2[a:b])
            S1i = [s + 2.0 * t * u for s, u in zip(S1, U1)]
            S2i = [s + 2.0 * t * u for s, u in zip(S2, U2)]
            for k in range(3):
                S1i[k] += tt
                S2i[k] += tt
            F, lam[a:b] = _pw(_vec3(r[a:b]), S1i, S2i)
            out[a:b] = F < 1.0
        # stage 2, outer bound: Q (1 + t / min l)^2 (support h (1 + t / min l) >= h + t) contains E + B_t,
        # so F_outer >= 1 implies dist >= gap
        rest = np.flatnonzero(~out)
        amb = []
        for a in range(0, rest.size, _CHUNK):
            j = rest[a:a + _CHUNK]
            k1 = (1.0 + t / l1[j].min(axis=1)) ** 2
            k2 = (1.0 + t / l2[j].min(axis=1)) ** 2
            F, lam[j] = _pw(_vec3(r[j]), [s * k1 for s in _sym6(Q1[j])], [s * k2 for s in _sym6(Q2[j])],
                            lam0=lam[j])
            amb.append(j[F < 1.0])
        # stage 3, exact: the remaining pairs are disjoint or touching (F >= F_inner >= 1); their distance
        # from the support-function ascent started at the PW normal
        amb = np.concatenate(amb) if amb else np.zeros(0, dtype=np.intp)
        for a in range(0, amb.size, _CHUNK):
            j = amb[a:a + _CHUNK]
            rt, S1, S2 = _vec3(r[j]), _sym6(Q1[j]), _sym6(Q2[j])
            F0, _lam, x = _pw(rt, S1, S2, want_x=True, lam0=lam[j])
            touch = F0 <= 1.0
            out[j[touch]] = True
            sj = np.flatnonzero(~touch)
            if sj.size:
                xs = _take(x, sj)
                xn = 1.0 / np.sqrt(_dot(xs, xs))
                dist, _u = _sep(_take(rt, sj), _take(S1, sj), _take(S2, sj), [c * xn for c in xs])
                out[j[sj]] = dist < gap
    return out


# --------------------------------------------------------------------------- validated public test
def _check_side(c, axes, l, side):
    c = np.asarray(c, dtype=float)
    axes = np.asarray(axes, dtype=float)
    l = np.asarray(l, dtype=float)
    if c.ndim not in (1, 2) or c.shape[-1] != 3:
        raise ValueError(f"c{side} must have shape (3,) or (n, 3), got {c.shape}")
    if axes.ndim not in (2, 3) or axes.shape[-2:] != (3, 3):
        raise ValueError(f"axes{side} must have shape (3, 3) or (n, 3, 3), got {axes.shape}")
    if l.ndim not in (1, 2) or l.shape[-1] != 3:
        raise ValueError(f"l{side} must have shape (3,) or (n, 3), got {l.shape}")
    c, axes, l = c.reshape(-1, 3), axes.reshape(-1, 3, 3), l.reshape(-1, 3)
    if not np.all(np.isfinite(c)):
        raise ValueError(f"c{side} must be finite")
    if not np.all(np.isfinite(axes)):
        raise ValueError(f"axes{side} must be finite")
    if not np.all(np.isfinite(l)):
        raise ValueError(f"semi-axes l{side} must be finite")
    if not np.all(l > 0):
        raise ValueError(f"semi-axes l{side} must be positive, got min {l.min()!r}")
    err = np.abs(axes @ np.swapaxes(axes, 1, 2) - np.eye(3))
    if err.size and err.max() > _ORTHO_TOL:
        bad = int(np.argmax(err.reshape(len(axes), -1).max(axis=1)))
        raise ValueError(
            f"axes{side} rows must be orthonormal within {_ORTHO_TOL:g} "
            f"(entry {bad}: max |R R^T - I| = {err.max():.3g})")
    return c, axes, l


def ellipsoids_overlap(c1: ArrayLike, axes1: ArrayLike, l1: ArrayLike, c2: ArrayLike, axes2: ArrayLike,
                       l2: ArrayLike, gap: float = 0.0) -> np.ndarray:
    """Exact test whether pairs of ellipsoids overlap (are closer than ``gap``).

    Parameters
    ----------
    c1, c2 : (n, 3) or (3,) float
        Centres.
    axes1, axes2 : (n, 3, 3) or (3, 3) float
        Row k is the unit direction of semi-axis k; rows orthonormal within 1e-6 (handedness irrelevant).
    l1, l2 : (n, 3) or (3,) float
        Semi-axes, positive and finite, any order.
    gap : float, optional
        Required clearance, finite and >= 0 (default 0).

    Any single-ellipsoid argument is broadcast against the others (e.g. one candidate against many).

    Returns
    -------
    overlap : (n,) bool
        With ``gap = 0``: True iff the interiors intersect (touching solids do *not* overlap), decided by the
        Perram-Wertheim contact function ``F < 1``. With ``gap > 0``: True iff the Euclidean distance between
        the closed solids is below ``gap``; this is exact, not an approximation by inflated semi-axes
        (ellipsoids with semi-axes ``l + gap/2`` are *not* the parallel bodies at distance ``gap/2``).
        ``n = 1`` when every argument describes a single ellipsoid.

    Raises
    ------
    ValueError
        If a shape is wrong or the shapes do not broadcast, a centre or axis is not finite, a semi-axis is not
        positive and finite, the axes are not orthonormal, or ``gap`` is not a finite scalar >= 0.

    See Also
    --------
    contact_function, separation, overlap_kernel

    References
    ----------
    .. [1] J. W. Perram, M. S. Wertheim, "Statistical mechanics of hard ellipsoids. I. Overlap algorithm and
       the contact function", J. Comput. Phys. 58 (1985) 409-416.
    .. [2] A. Donev, S. Torquato, F. H. Stillinger, "Neighbor list collision-driven molecular dynamics
       simulation for nonspherical hard particles. II. Applications to ellipses and ellipsoids",
       J. Comput. Phys. 202 (2005) 765-793.
    .. [3] R. Schneider, "Convex Bodies: The Brunn-Minkowski Theory", Cambridge University Press (1993):
       support functions and distance of convex bodies.

    Examples
    --------
    >>> import numpy as np
    >>> from freecad.mesopack.core.overlap import ellipsoids_overlap
    >>> I = np.eye(3)
    >>> ellipsoids_overlap([0, 0, 0], I, [2, 1, 1], [[3.9, 0, 0], [4.1, 0, 0]], I, [2, 1, 1])
    array([ True, False])
    >>> ellipsoids_overlap([0, 0, 0], I, [2, 1, 1], [4.1, 0, 0], I, [2, 1, 1], gap=0.2)
    array([ True])
    """
    c1, axes1, l1 = _check_side(c1, axes1, l1, 1)
    c2, axes2, l2 = _check_side(c2, axes2, l2, 2)
    if np.ndim(gap) != 0 or isinstance(gap, (bool, np.bool_)):
        raise ValueError(f"gap must be a scalar, got {gap!r}")
    try:
        gap = float(gap)
    except (TypeError, ValueError):
        raise ValueError(f"gap must be a real number, got {gap!r}") from None
    if not np.isfinite(gap) or gap < 0:
        raise ValueError(f"gap must be finite and >= 0, got {gap!r}")
    sizes = {len(c1), len(axes1), len(l1), len(c2), len(axes2), len(l2)} - {1}
    if len(sizes) > 1:
        raise ValueError(
            "input lengths do not broadcast: "
            f"c1 {len(c1)}, axes1 {len(axes1)}, l1 {len(l1)}, c2 {len(c2)}, axes2 {len(axes2)}, l2 {len(l2)}")
    n = sizes.pop() if sizes else 1
    if n == 0:
        return np.zeros(0, dtype=bool)
    Q1 = shape_matrices(axes1, l1)
    Q2 = shape_matrices(axes2, l2)
    r = c2 - c1
    return overlap_kernel(np.broadcast_to(r, (n, 3)), np.broadcast_to(Q1, (n, 3, 3)),
                          np.broadcast_to(Q2, (n, 3, 3)), np.broadcast_to(l1, (n, 3)),
                          np.broadcast_to(l2, (n, 3)), gap)
