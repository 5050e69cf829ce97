"""Periodic boundary conditions on a tetrahedral mesh of a box: the linear ties between opposite faces.

Pure numpy/scipy. Used by :mod:`freecad.mesopack.fem.elastic` to write CalculiX ``*EQUATION`` constraints.

For a box ``[o, o + L]`` and a macroscopic strain ``E``, periodic boundary conditions ask
``u(x + L_a e_a) = u(x) + E . (L_a e_a)`` on every pair of opposite faces. Four corner nodes carry the
macroscopic strain: ``c0`` (the corner at ``o``, held fixed) and ``cx``, ``cy``, ``cz`` (the corners at
``o + L_a e_a``), whose displacements are prescribed as ``E . (L_a e_a)``; their reaction forces give the
volume-averaged stress, ``V sigma_ia = L_a RF_i(c_a)``.

Every other node ``s`` on a "+" face (x = o_x + L_x, and so on; on edges and corners several at once) is tied
to the point ``q`` = ``s`` shifted back by ``L_a`` along each of those axes, which lies on a "-" face:

    u(s) = sum_k N_k(q) u(k) + sum_a (u(c_a) - u(c0))

with ``N_k`` the shape functions of the "-" face's triangle that contains ``q`` (6-node triangles: the
isoparametric map inverted by Newton's method, so that curved triangles are exact too). The meshes of
opposite faces need not match: where they do (a periodic mesh), each tie is one node with weight 1. A
triangle node that is itself tied (it lies on an edge of a "-" face that is also a "+" face) is replaced by
its own tie, so every tied node appears only as the dependent term of its own equations, as CalculiX
requires. Linear displacement fields satisfy every tie exactly (tested).

Where the face meshes do not match, the fluctuation is periodic at the tied nodes only, not along the whole
face, and a homogeneous specimen is then a little too soft (E 0.7 % low on a 3 x 3 x 3 test mesh whose "+"
faces were shuffled); MesoPack therefore meshes opposite faces alike (``fem.gmshpatch.periodic_block``) and
reports how many ties were interpolated.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PeriodicError", "periodic_ties", "corner_nodes", "face_triangles"]


class PeriodicError(ValueError):
    """The mesh cannot carry periodic boundary conditions (one line naming why)."""


def corner_nodes(nodes, origin, size, tol):
    """Node indices of the corners ``c0`` (at ``origin``) and ``cx``, ``cy``, ``cz``."""
    o, L = np.asarray(origin, float), np.asarray(size, float)
    out = {}
    for key, shift in (("c0", (0, 0, 0)), ("cx", (1, 0, 0)), ("cy", (0, 1, 0)), ("cz", (0, 0, 1))):
        p = o + L * np.asarray(shift, float)
        d = np.linalg.norm(nodes - p, axis=1)
        k = int(np.argmin(d))
        if d[k] > tol:
            raise PeriodicError(f"no mesh node at the box corner {tuple(np.round(p, 6))} (nearest {d[k]:.3g} mm away)")
        out[key] = k
    return out


_FACES = ((0, 1, 2), (0, 1, 3), (1, 2, 3), (0, 2, 3))
_MIDS = {(0, 1): 4, (1, 2): 5, (0, 2): 6, (0, 3): 7, (2, 3): 8, (1, 3): 9}


def face_triangles(tets, on_face):
    """Triangles (n, 3) or (n, 6) (corners, then mid-sides 01, 12, 02) of the tets (4 or 10 nodes, Gmsh's
    order) that have all three corners of a face on a plane (``on_face``: bool per node)."""
    quad = tets.shape[1] == 10
    out = []
    for f in _FACES:
        sel = on_face[tets[:, list(f)]].all(axis=1)
        if not sel.any():
            continue
        cols = list(f)
        if quad:
            cols += [_MIDS[tuple(sorted(p))] for p in ((f[0], f[1]), (f[1], f[2]), (f[0], f[2]))]
        out.append(tets[sel][:, cols])
    return np.concatenate(out) if out else np.zeros((0, 6 if quad else 3), int)


def _shape(l1, l2):
    """Shape functions of the 6-node triangle at (l1, l2) (l3 = 1 - l1 - l2) and their derivatives."""
    l3 = 1.0 - l1 - l2
    n = np.stack([l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), l3 * (2 * l3 - 1), 4 * l1 * l2, 4 * l2 * l3, 4 * l1 * l3], -1)
    d1 = np.stack([4 * l1 - 1, 0 * l1, -(4 * l3 - 1), 4 * l2, -4 * l2, 4 * (l3 - l1)], -1)
    d2 = np.stack([0 * l1, 4 * l2 - 1, -(4 * l3 - 1), 4 * l1, 4 * (l3 - l2), -4 * l1], -1)
    return n, d1, d2


def _locate(q2, tri, xy, tol):
    """For each point of ``q2`` (m, 2): the triangle of ``tri`` that contains it and the weights of the
    triangle's nodes. ``xy``: node coordinates in the plane (n, 2)."""
    from scipy.spatial import cKDTree
    corners = xy[tri[:, :3]]
    cen = corners.mean(axis=1)
    tree = cKDTree(cen)
    m = len(q2)
    best_t = np.full(m, -1)
    best_l = np.zeros((m, 3))
    best_min = np.full(m, -np.inf)
    todo = np.arange(m)
    for k in (8, 32, 128):
        if not len(todo):
            break
        kk = min(k, len(tri))
        _, cand = tree.query(q2[todo], k=kk)
        cand = np.asarray(cand).reshape(len(todo), kk)
        a, b, c = corners[cand, 0], corners[cand, 1], corners[cand, 2]
        v0, v1, v2 = b - a, c - a, q2[todo][:, None, :] - a
        den = v0[..., 0] * v1[..., 1] - v0[..., 1] * v1[..., 0]
        l2 = (v2[..., 0] * v1[..., 1] - v2[..., 1] * v1[..., 0]) / den
        l3 = (v0[..., 0] * v2[..., 1] - v0[..., 1] * v2[..., 0]) / den
        lam = np.stack([1 - l2 - l3, l2, l3], -1)
        mins = lam.min(axis=-1)
        j = np.argmax(mins, axis=1)
        r = np.arange(len(todo))
        better = mins[r, j] > best_min[todo]
        idx = todo[better]
        best_min[idx] = mins[r, j][better]
        best_t[idx] = cand[r, j][better]
        best_l[idx] = lam[r, j][better]
        todo = todo[best_min[todo] < -tol]
    if len(todo):
        raise PeriodicError(f"{len(todo)} points of a '+' face have no triangle on the opposite face "
                            f"(first at {tuple(np.round(q2[todo[0]], 6))} in the face's plane)")
    if tri.shape[1] == 3:
        return best_t, best_l
    # 6-node triangles: invert the isoparametric map (Newton), from the straight triangle's coordinates
    X = xy[tri[best_t]]  # (m, 6, 2)
    l1, l2 = best_l[:, 0].copy(), best_l[:, 1].copy()
    for _ in range(8):
        n, d1, d2 = _shape(l1, l2)
        r = np.einsum("mk,mkd->md", n, X) - q2
        j1, j2 = np.einsum("mk,mkd->md", d1, X), np.einsum("mk,mkd->md", d2, X)
        det = j1[:, 0] * j2[:, 1] - j1[:, 1] * j2[:, 0]
        dl1 = (r[:, 0] * j2[:, 1] - r[:, 1] * j2[:, 0]) / det
        dl2 = (j1[:, 0] * r[:, 1] - j1[:, 1] * r[:, 0]) / det
        l1, l2 = l1 - dl1, l2 - dl2
        if max(np.abs(dl1).max(), np.abs(dl2).max()) < 1e-13:
            break
    n, _, _ = _shape(l1, l2)
    return best_t, n


def periodic_ties(nodes, tets, origin, size, tol=None):
    """The ties of periodic boundary conditions on a tetrahedral mesh (4- or 10-node) of the box.

    Returns ``{"corners": {"c0", "cx", "cy", "cz": node index}, "ties": [(s, idx (k,), w (k,)), ...],
    "interpolated": n}``: ``u(s) = sum w * u(idx)`` for every tied node ``s`` (the corner terms included, see
    the module text), in node-index order; no ``idx`` is itself a tied node; ``interpolated``: how many tied
    nodes have no node at their image point (0 on a periodic mesh)."""
    from scipy.spatial import cKDTree
    nodes = np.asarray(nodes, float)
    tets = np.asarray(tets)
    o, L = np.asarray(origin, float), np.asarray(size, float)
    tol = 1e-6 * float(L.max()) if tol is None else float(tol)
    corners = corner_nodes(nodes, o, L, tol)
    ref = {0: corners["cx"], 1: corners["cy"], 2: corners["cz"]}
    plus = np.abs(nodes - (o + L)) <= tol  # (n, 3): on the "+" face of each axis
    minus = np.abs(nodes - o) <= tol
    tied = np.flatnonzero(plus.any(axis=1))
    tied = tied[~np.isin(tied, list(ref.values()))]
    rows = {}
    matched = np.zeros(len(tied), bool)
    # the master point of each tied node, on the "-" face of its first "+" axis
    q = nodes[tied] - plus[tied] * L
    first = np.argmax(plus[tied], axis=1)
    for a in range(3):
        sel = np.flatnonzero(first == a)
        if not len(sel):
            continue
        tri = face_triangles(tets, minus[:, a])
        if not len(tri):
            raise PeriodicError(f"no mesh triangles on the box face {'xyz'[a]}0")
        other = [k for k in range(3) if k != a]
        # a node at the image point (a periodic mesh): tied to it alone; the others interpolated
        face_nodes = np.flatnonzero(minus[:, a])
        dist, near = cKDTree(nodes[face_nodes]).query(q[sel])
        hit = dist <= tol
        matched[sel[hit]] = True
        t, w = _locate(q[sel][~hit][:, other], tri, nodes[:, other], 1e-7) if (~hit).any() else ([], [])
        parts = [([int(face_nodes[k])], [1.0]) for k in near[hit]]
        parts += [(tri[tt], ww) for tt, ww in zip(t, w)]
        order = np.concatenate([np.flatnonzero(hit), np.flatnonzero(~hit)])
        for s, (ks, ws) in zip(tied[sel][order], parts):
            row = {}
            for k, wk in zip(ks, ws):
                if abs(wk) > 1e-12:
                    row[int(k)] = row.get(int(k), 0.0) + float(wk)
            for b in np.flatnonzero(plus[s]):
                row[ref[b]] = row.get(ref[b], 0.0) + 1.0
                row[corners["c0"]] = row.get(corners["c0"], 0.0) - 1.0
            rows[int(s)] = row
    # substitute tied nodes that appear on the right-hand side by their own ties
    for _ in range(8):
        changed = False
        for s, row in rows.items():
            if not any(k in rows for k in row):
                continue
            new = {}
            for k, wk in row.items():
                if k in rows:
                    if k == s:
                        raise PeriodicError(f"node {s} is tied to itself")
                    for k2, w2 in rows[k].items():
                        new[k2] = new.get(k2, 0.0) + wk * w2
                else:
                    new[k] = new.get(k, 0.0) + wk
            rows[s] = {k: w for k, w in new.items() if abs(w) > 1e-12}
            changed = True
        if not changed:
            break
    else:
        raise PeriodicError("the periodic ties do not resolve (a cycle between tied nodes)")
    ties = [(s, np.array(list(r.keys()), dtype=int), np.array(list(r.values()))) for s, r in sorted(rows.items())]
    return {"corners": corners, "ties": ties, "interpolated": int((~matched).sum()) if len(tied) else 0}
