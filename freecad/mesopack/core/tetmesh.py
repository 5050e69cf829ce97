"""Tetrahedral meshes as arrays: exact volumes, validity of curved quadratic elements, repair, quality.

Pure numpy. Node order is Gmsh's: 4-node tetrahedra ``(n, 4)``; 10-node tetrahedra ``(n, 10)`` with corners
0-3 then the mid-side nodes of edges (0,1), (1,2), (2,0), (3,0), (3,2), (3,1).

* The Jacobian determinant of a quadratic tetrahedron is a cubic polynomial on the element. Its 20 Bernstein
  coefficients (:func:`jacobian_bernstein`) bound it: all positive proves the element valid everywhere, their
  mean times 1/6 is the exact element volume (each cubic Bernstein basis integrates to 1/20 of the simplex).
* :func:`repair_curved` makes every element provably valid. First :func:`relax_interior` moves only the
  mid-side nodes inside each phase (Gmsh leaves them straight): the curvature of an interface then fades into
  the thin elements behind it. That fixed a quarter (Ex. 5.1) to a half (Ex. 5.2) of the invalid elements and
  changes no phase volume (it depends on the phase boundaries only). The rest lower curved mid-side nodes in small
  steps towards their edge midpoints, as few and as little as needed, and straighten an element only as the
  last resort. A straight-sided element has the (positive) Jacobian of its corners, so the repair always ends
  with a valid mesh when the corner mesh is valid. Shared mid-side nodes keep the mesh conforming.
* :func:`gamma` is Gmsh's shape measure of the corner tetrahedron: 2 sqrt(6) r_in / l_max (1 for the regular
  tetrahedron, 0 for a flat one).
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["EDGES10", "linear_volumes", "jacobian_bernstein", "element_volumes", "invalid", "repair_curved",
           "relax_interior", "boundary_midnodes", "gamma", "summary"]

#: corner pairs of the mid-side nodes 4..9 of a Gmsh 10-node tetrahedron
EDGES10 = ((0, 1), (1, 2), (2, 0), (3, 0), (3, 2), (3, 1))
_CHUNK = 200_000


def linear_volumes(p):
    """Signed volumes of the corner tetrahedra. p: (n, >=4, 3) node coordinates. Returns (n,)."""
    p = np.asarray(p, dtype=float)
    return np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6.0


def _lattice():
    """The 20 multi-indices |a| = 3 (barycentric, 4 components)."""
    return [a for a in itertools.product(range(4), repeat=4) if sum(a) == 3]


def _shape_gradients(lam):
    """d N_k / d(r, s, t) of the 10 quadratic shape functions at barycentric point lam (4,). Returns (10, 3)."""
    dl = np.array([[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    g = np.zeros((10, 3))
    for i in range(4):
        g[i] = (4.0 * lam[i] - 1.0) * dl[i]
    for k, (a, b) in enumerate(EDGES10):
        g[4 + k] = 4.0 * (lam[a] * dl[b] + lam[b] * dl[a])
    return g


def _setup():
    alphas = _lattice()
    pts = [np.array(b, dtype=float) / 3.0 for b in alphas]
    fact = [1, 1, 2, 6]
    basis = np.empty((20, 20))
    for i, lam in enumerate(pts):
        for j, a in enumerate(alphas):
            c = 6.0 / (fact[a[0]] * fact[a[1]] * fact[a[2]] * fact[a[3]])
            basis[i, j] = c * np.prod([lam[k] ** a[k] for k in range(4)])
    grads = np.stack([_shape_gradients(lam) for lam in pts])  # (20 points, 10 nodes, 3)
    return grads, np.linalg.inv(basis)


_GRADS, _TO_BERNSTEIN = _setup()


def _det3(j):
    """Determinants of (..., 3, 3) matrices (explicit: much faster than LU for many small matrices)."""
    return (j[..., 0, 0] * (j[..., 1, 1] * j[..., 2, 2] - j[..., 1, 2] * j[..., 2, 1])
            - j[..., 0, 1] * (j[..., 1, 0] * j[..., 2, 2] - j[..., 1, 2] * j[..., 2, 0])
            + j[..., 0, 2] * (j[..., 1, 0] * j[..., 2, 1] - j[..., 1, 1] * j[..., 2, 0]))


def _jacobians(q, grads):
    """d x / d(r, s, t) of elements q (m, 10, 3) at points with shape gradients grads (..., 10, 3)."""
    g = grads.reshape(-1, 10, 3)
    jac = np.matmul(q.transpose(0, 2, 1)[:, None], g[None])  # (m, points, 3, 3)
    return jac.reshape((len(q),) + grads.shape[:-2] + (3, 3))


def jacobian_bernstein(p):
    """Bernstein coefficients of det J of quadratic tetrahedra. p: (n, 10, 3). Returns (n, 20)."""
    p = np.asarray(p, dtype=float)
    out = np.empty((len(p), 20))
    for s in range(0, len(p), _CHUNK):
        out[s:s + _CHUNK] = _det3(_jacobians(p[s:s + _CHUNK], _GRADS)) @ _TO_BERNSTEIN.T
    return out


def element_volumes(p):
    """Signed element volumes: exact for straight (4 nodes) and curved quadratic (10 nodes) tetrahedra."""
    p = np.asarray(p, dtype=float)
    if p.shape[1] == 4:
        return linear_volumes(p)
    return jacobian_bernstein(p).mean(axis=1) / 6.0


def _subdivide(simplices):
    """Red refinement: each simplex (4, 4) in barycentric coordinates -> 8 children."""
    out = []
    for v in simplices:
        m = {(i, j): 0.5 * (v[i] + v[j]) for i in range(4) for j in range(i + 1, 4)}
        e = lambda i, j, m=m: m[(min(i, j), max(i, j))]  # noqa: E731
        out += [np.array(t) for t in (
            (v[0], e(0, 1), e(0, 2), e(0, 3)), (e(0, 1), v[1], e(1, 2), e(1, 3)),
            (e(0, 2), e(1, 2), v[2], e(2, 3)), (e(0, 3), e(1, 3), e(2, 3), v[3]),
            (e(0, 1), e(0, 2), e(0, 3), e(1, 3)), (e(0, 1), e(0, 2), e(1, 2), e(1, 3)),
            (e(0, 2), e(0, 3), e(1, 3), e(2, 3)), (e(0, 2), e(1, 2), e(1, 3), e(2, 3)))]
    return out


def _level_gradients(depth):
    """Shape-function gradients at the cubic lattice points of every sub-simplex at ``depth``: (s, 20, 10, 3)."""
    simplices = [np.eye(4)]
    for _ in range(depth):
        simplices = _subdivide(simplices)
    alphas = np.array(_lattice(), dtype=float) / 3.0  # (20, 4) weights of the sub-simplex vertices
    return np.stack([np.stack([_shape_gradients(a @ v) for a in alphas]) for v in simplices])


_LEVELS = {}


def _min_bernstein(p, depth):
    """Per element: the smallest Bernstein coefficient of det J over the sub-simplices at ``depth`` and the
    smallest sampled value of det J. p: (n, 10, 3)."""
    g = _LEVELS.get(depth)
    if g is None:
        g = _LEVELS[depth] = _level_gradients(depth)
    bmin = np.full(len(p), np.inf)
    smin = np.full(len(p), np.inf)
    step = max(1, _CHUNK // (20 * len(g)))
    for s in range(0, len(p), step):
        q = p[s:s + step]
        det = _det3(_jacobians(q, g))  # (m, sub, 20)
        bmin[s:s + step] = (det @ _TO_BERNSTEIN.T).min(axis=(1, 2))
        smin[s:s + step] = det.min(axis=(1, 2))
    return bmin, smin


def invalid(p, sign=1.0, rel_tol=1e-9, depth=2, bernstein=None):
    """(n,) bool: elements whose Jacobian is not proved of ``sign`` everywhere, or whose corner tetrahedron is
    flat or of the wrong sign. The proof is the Bernstein bound, sharpened by subdividing the element (up to
    ``depth`` times) where the bound of the whole element is not conclusive.

    "Flat" is relative to each element: volume (or det J / 6) at most ``rel_tol`` times the volume of the regular
    tetrahedron on the element's longest edge. (Relative to the mesh's mean volume, the well-shaped elements of
    a small face, 1e-4 of the mean size, would be called flat.)"""
    p = np.asarray(p, dtype=float)
    v = linear_volumes(p) * sign
    scale = regular_volumes(p)
    bad = v <= rel_tol * scale
    if p.shape[1] == 10:
        tol = rel_tol * 6.0 * scale
        b = jacobian_bernstein(p) if bernstein is None else bernstein
        unsure = (b * sign).min(axis=1) <= tol
        for level in range(1, depth + 1):
            idx = np.flatnonzero(unsure & ~bad)
            if not len(idx):
                break
            bmin, smin = _min_bernstein(p[idx] * sign if sign > 0 else p[idx], level)
            if sign < 0:
                bmin, smin = -bmin, -smin
            bad[idx[smin <= tol[idx]]] = True  # a sampled value that is not positive: invalid for sure
            unsure[idx[bmin > tol[idx]]] = False  # proved valid
        bad |= unsure
    return bad


#: local corner indices of the four faces (face f is opposite corner f) and the mid-side nodes on their edges
_FACES = ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))
_FACE_MIDS = tuple(tuple(k for k, (a, b) in enumerate(EDGES10) if a in f and b in f) for f in _FACES)


def _node_elements(tets):
    """node -> elements lookup: (sorted node keys, their elements) for :func:`_around`."""
    flat = tets.ravel()
    order = np.argsort(flat, kind="stable")
    return flat[order], order // tets.shape[1]


def _around(lookup, ids):
    """The elements (sorted, unique) that contain any of the nodes ``ids``."""
    keys, elems = lookup
    if not len(ids):
        return np.zeros(0, dtype=np.int64)
    lo = np.searchsorted(keys, ids, "left")
    hi = np.searchsorted(keys, ids, "right")
    return np.unique(np.concatenate([elems[x:y] for x, y in zip(lo, hi)]))


def boundary_midnodes(tets, phases=None, n_nodes=None):
    """(m,) bool over the nodes: the mid-side nodes on a face of one element only (the outer boundary) or on a
    face between elements of different ``phases``. tets: (n, 10)."""
    tets = np.asarray(tets)
    n_nodes = int(tets.max()) + 1 if n_nodes is None else n_nodes
    faces = np.sort(tets[:, list(_FACES)].reshape(-1, 3), axis=1)
    order = np.lexsort(faces.T[::-1])
    fs = faces[order]
    shared = np.flatnonzero(np.all(fs[1:] == fs[:-1], axis=1))  # face order[i] == face order[i + 1]
    inner = np.zeros(len(fs), dtype=bool)
    if phases is None:
        same = np.ones(len(shared), dtype=bool)
    else:
        phases = np.asarray(phases)
        same = phases[order[shared] // 4] == phases[order[shared + 1] // 4]
    inner[shared[same]] = True
    inner[shared[same] + 1] = True
    on = order[~inner]
    el, lf = on // 4, on % 4
    out = np.zeros(n_nodes, dtype=bool)
    out[tets[el[:, None], 4 + np.array(_FACE_MIDS)[lf]].ravel()] = True
    return out


def _midpoints(nodes, tets):
    """(m, 3): the edge midpoint at each mid-side node's row, the node itself at the other rows."""
    mids = tets[:, 4:].ravel()
    first = np.full(len(nodes), -1, dtype=np.int64)
    first[mids[::-1]] = np.arange(len(mids))[::-1]
    has = first >= 0
    ea = tets[:, [a for a, _ in EDGES10]].ravel()
    eb = tets[:, [b for _, b in EDGES10]].ravel()
    base = nodes.copy()
    base[has] = 0.5 * (nodes[ea[first[has]]] + nodes[eb[first[has]]])
    return base


def relax_interior(nodes, tets, phases=None, sign=None, iterations=10, bad=None):
    """Fix invalid curved elements by moving only the mid-side nodes inside each phase; the phase volumes do
    not change.

    Gmsh curves only the mid-side nodes on the geometry (the interfaces); inside a phase they stay at the edge
    midpoints. Where a thin element has a curved face (an aggregate surface bulging into a narrow gap), its
    straight inner edges make it invalid although a curved one of the same shape would not be. Around every
    invalid element, the offsets (from the edge midpoint) of the movable mid-side nodes -- not curved, not on
    the outer boundary, not on a face between two phases -- are smoothed (``iterations`` Jacobi sweeps of the
    mean offset of the mid-side nodes they share an element with), so the curvature of the interfaces fades
    into the elements behind them. A phase's volume depends only on its boundary (divergence theorem), and no
    boundary node moves, so every phase keeps its volume exactly; the box faces stay planar and periodic meshes
    periodic.

    nodes (m, 3) float, modified in place; tets (n, 10); phases (n,) element labels (None: one phase); bad:
    the indices of the invalid elements when the caller knows them (else found here).
    Returns dict ``invalid_before``, ``invalid_after``, ``relaxed`` (mid-side nodes moved), and when some
    moved, ``elements`` (the invalid ones after) and ``checked`` (every element that could have changed)."""
    from scipy import sparse

    tets = np.asarray(tets)
    if sign is None:
        v = linear_volumes(nodes[tets[:, :4]])
        sign = 1.0 if (v > 0).sum() >= (v < 0).sum() else -1.0
    bad = np.flatnonzero(invalid(nodes[tets], sign)) if bad is None else np.asarray(bad)
    out = {"invalid_before": int(len(bad)), "invalid_after": int(len(bad)), "relaxed": 0}
    if not len(bad):
        return out
    base = _midpoints(nodes, tets)
    offset = nodes - base
    scale = np.abs(linear_volumes(nodes[tets[bad, :4]])).mean() ** (1.0 / 3.0)
    fixed = np.linalg.norm(offset, axis=1) > 1e-9 * scale
    fixed |= boundary_midnodes(tets, phases, len(nodes))
    lookup = _node_elements(tets)
    patch = _around(lookup, np.unique(tets[bad]))
    m = tets[patch, 4:]
    movable = np.unique(m)
    movable = movable[~fixed[movable]]
    if not len(movable):
        return out
    rows = np.repeat(m, 6, axis=1).ravel()
    cols = np.tile(m, (1, 6)).ravel()
    keep = rows != cols
    adj = sparse.csr_matrix((np.ones(int(keep.sum())), (rows[keep], cols[keep])), shape=(len(nodes),) * 2)
    adj = adj[movable]
    deg = np.asarray(adj.sum(axis=1)).ravel()[:, None]
    d = offset.copy()
    for _ in range(iterations):
        d[movable] = (adj @ d) / deg
    nodes[movable] = base[movable] + d[movable]
    check = np.union1d(_around(lookup, movable), bad)
    still = check[invalid(nodes[tets[check]], sign)]
    out.update(invalid_after=int(len(still)), relaxed=int(len(movable)), elements=still, checked=check)
    return out


def repair_curved(nodes, tets, sign=None, factors=(0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0),
                  max_rounds=200, phases=None, relax=True):
    """Make every quadratic element provably valid, changing the geometry as little as possible.

    1. With ``relax``: :func:`relax_interior` moves mid-side nodes inside the phases only (no volume changes).
    2. Each curved mid-side node has a level: its offset from the edge midpoint is scaled by
       ``factors[level]`` (untouched: 1). In each round, every invalid element lowers by one step the one
       mid-side node whose lowering raises its Jacobian bound most; the elements around the moved nodes are
       checked again. Elements that are still invalid after ``max_rounds`` (or whose nodes are all straight)
       are made straight. A straight-sided element has the (positive) Jacobian of its corners, so the repair
       ends with a valid mesh whenever the corner mesh is valid.
    Shared mid-side nodes keep the mesh conforming; corner nodes never move.

    Parameters
    ----------
    nodes : (m, 3) float, modified in place
    tets : (n, 10) int, indices into ``nodes``
    sign : +1 or -1, the orientation of the valid elements (default: that of most corner tetrahedra)
    phases : (n,) element labels, for step 1 (the faces between phases stay as they are)

    Returns
    -------
    dict: ``invalid_before``, ``invalid_after`` (elements not provably valid), ``relaxed`` (mid-side nodes
    moved inside the phases), ``invalid_relaxed`` (invalid after step 1), ``flattened`` (elements with a
    lowered mid-side node), ``straight`` (elements made fully straight), ``moved`` (mid-side nodes lowered),
    ``rounds``, ``sign``."""
    tets = np.asarray(tets)
    factors = np.asarray(factors, dtype=float)
    top = len(factors) - 1
    if sign is None:
        v = linear_volumes(nodes[tets[:, :4]])
        sign = 1.0 if (v > 0).sum() >= (v < 0).sum() else -1.0
    mids = tets[:, 4:]
    todo = np.flatnonzero(invalid(nodes[tets], sign))
    before = len(todo)
    initially_invalid = todo
    relaxed = 0
    if relax and before:
        r = relax_interior(nodes, tets, phases, sign, bad=todo)
        relaxed = r["relaxed"]
        if relaxed:
            todo = r["elements"]
            initially_invalid = r["checked"]
    after_relax = len(todo)
    # each mid-side node's edge midpoint and offset (from any element that has it: the elements sharing a
    # mid-side node share its edge)
    base = _midpoints(nodes, tets)
    offset = nodes - base
    curved = np.linalg.norm(offset, axis=1) > 0.0
    level = np.full(len(nodes), -1, dtype=np.int64)
    lookup = _node_elements(mids)

    def place(ids):
        f = np.where(level[ids] < 0, 1.0, factors[np.maximum(level[ids], 0)])
        nodes[ids] = base[ids] + f[:, None] * offset[ids]

    rounds = 0
    while len(todo) and rounds < max_rounds:
        rounds += 1
        p = nodes[tets[todo]]
        m = tets[todo, 4:]
        score = np.full((len(todo), 6), -np.inf)
        for k in range(6):
            ids = m[:, k]
            ok = curved[ids] & (level[ids] < top)
            if not ok.any():
                continue
            q = p[ok].copy()
            nxt = factors[level[ids[ok]] + 1]
            q[:, 4 + k] = base[ids[ok]] + nxt[:, None] * offset[ids[ok]]
            score[ok, k] = (jacobian_bernstein(q) * sign).min(axis=1)
        stuck = ~np.isfinite(score).any(axis=1)
        pick = m[np.arange(len(todo)), np.argmax(score, axis=1)][~stuck]
        pick = np.unique(pick)
        level[pick] = np.minimum(level[pick] + 1, top)
        if stuck.any():  # nothing left to lower: straighten what is still curved
            rest = np.unique(m[stuck])
            level[rest] = top
            pick = np.union1d(pick, rest)
        place(pick)
        cand = _around(lookup, pick)
        todo = cand[invalid(nodes[tets[cand]], sign)]
    if len(todo):  # fallback: straight elements
        ids = np.unique(mids[todo])
        level[ids] = top
        place(ids)
    lv = level[mids]
    touched = (lv >= 0).any(axis=1)
    # only elements with a moved node, or invalid from the start, or around a relaxed node can be invalid now
    check = touched.copy()
    check[initially_invalid] = True
    after = int(invalid(nodes[tets[check]], sign).sum())
    straight_el = touched & ((lv == top) | ~curved[mids]).all(axis=1)
    return {"invalid_before": int(before), "invalid_after": after, "relaxed": int(relaxed),
            "invalid_relaxed": int(after_relax), "flattened": int(touched.sum()),
            "straight": int(straight_el.sum()), "moved": int((level >= 0).sum()), "rounds": rounds,
            "sign": sign}


def longest_edges(p):
    """The longest edge of each corner tetrahedron. p: (n, >=4, 3)."""
    p = np.asarray(p, dtype=float)
    lmax = np.zeros(len(p))
    for a, b in itertools.combinations(range(4), 2):
        lmax = np.maximum(lmax, np.linalg.norm(p[:, a] - p[:, b], axis=1))
    return lmax


def regular_volumes(p):
    """The volume of the regular tetrahedron on each element's longest edge: the scale against which an element
    counts as flat (:func:`invalid`). p: (n, >=4, 3)."""
    return longest_edges(p) ** 3 / (6.0 * np.sqrt(2.0))


def gamma(p):
    """Gmsh's gamma of the corner tetrahedra: 2 sqrt(6) * inradius / longest edge. p: (n, >=4, 3)."""
    p = np.asarray(p, dtype=float)[:, :4]
    vol = np.abs(linear_volumes(p))
    area = np.zeros(len(p))
    for a, b, c in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
        area += 0.5 * np.linalg.norm(np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a]), axis=1)
    lmax = longest_edges(p)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 2.0 * np.sqrt(6.0) * (3.0 * vol / area) / lmax
    return np.nan_to_num(g)


def summary(nodes, tets, phases=None, names=None):
    """Counts, exact volumes and quality of a tetrahedral mesh.

    nodes (m, 3); tets (n, 4 | 10) indices; phases (n,) int labels (optional) with ``names`` {label: name}.
    Returns {"elements", "nodes", "order", "inverted" (not provably valid), "gamma_min", "gamma_mean",
    "volume", "phases": {name: {"elements", "volume"}}}."""
    tets = np.asarray(tets)
    p = nodes[tets]
    b = jacobian_bernstein(p) if tets.shape[1] == 10 else None
    vol = b.mean(axis=1) / 6.0 if b is not None else linear_volumes(p)
    sign = 1.0 if (vol > 0).sum() >= (vol < 0).sum() else -1.0
    g = gamma(p)
    out = {"elements": int(len(tets)), "nodes": int(len(np.unique(tets))), "order": 2 if tets.shape[1] == 10 else 1,
           "inverted": int(invalid(p, sign, bernstein=b).sum()),
           "gamma_min": float(g.min()) if len(g) else 0.0, "gamma_mean": float(g.mean()) if len(g) else 0.0,
           "volume": float(np.abs(vol).sum()), "phases": {}}
    if phases is not None:
        phases = np.asarray(phases)
        for lab in np.unique(phases):
            sel = phases == lab
            name = (names or {}).get(int(lab), str(int(lab)))
            out["phases"][name] = {"elements": int(sel.sum()), "volume": float(np.abs(vol[sel]).sum()),
                                   "gamma_min": float(g[sel].min())}
    return out


def _numbers(body, dtype, chunk=1 << 20):
    """All whitespace-separated numbers of ``body`` (bytes), parsed in slices of about ``chunk`` bytes (each
    slice is one short call, so a thread reading a large file lets the others run in between)."""
    parts, start, n = [], 0, len(body)
    while start < n:
        end = body.find(b"\n", min(start + chunk, n))
        end = n if end < 0 else end + 1
        parts.append(np.array(body[start:end].split(), dtype=dtype))
        start = end
    return np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)


def read_msh2_tets(path, names=False):
    """Nodes and tetrahedra (4 or 10 nodes) of an ASCII Gmsh 2.2 file.

    Returns (tags (m,) int, nodes (m, 3), tets (n, k) indices into nodes, phys (n,) physical tags), and with
    ``names`` also {physical tag: name} of the 3D physical groups. Elements other than tetrahedra are
    skipped."""
    with open(path, "rb") as f:
        data = f.read()

    def section(name):
        name = name.encode()
        a = data.index(b"$" + name)
        a = data.index(b"\n", a) + 1
        b = data.index(b"$End" + name, a)
        head = data.index(b"\n", a)
        return int(data[a:head]), data[head + 1:b]

    n_nodes, body = section("Nodes")
    arr = _numbers(body, float).reshape(n_nodes, 4)
    tags = arr[:, 0].astype(np.int64)
    nodes = arr[:, 1:].copy()
    index = np.full(int(tags.max()) + 1 if len(tags) else 1, -1, dtype=np.int64)  # no nodes: Gmsh failed
    index[tags] = np.arange(len(tags))
    n_el, body = section("Elements")
    tets, phys = [], []
    tokens = _numbers(body, np.int64)
    if n_el and len(tokens) % n_el == 0 and len(tokens) // n_el >= 4:
        a = tokens.reshape(n_el, -1)  # one element type and tag count (Mesh.SaveAll = 0 on volumes): vectorised
        if not (np.all(a[:, 1] == a[0, 1]) and np.all(a[:, 2] == a[0, 2])):
            a = None
    else:
        a = None
    if a is not None:
        blocks = [a]
    else:  # mixed element types: line by line
        rows = [ln.split() for ln in body.splitlines() if ln.split()[1:2] in ([b"4"], [b"11"])]
        by = {}
        for r in rows:
            by.setdefault(len(r), []).append(r)
        blocks = [np.array(v, dtype=np.int64) for v in by.values()]
    for a in blocks:
        if not len(a):
            continue
        kind, ntag = int(a[0, 1]), int(a[0, 2])
        nn = {4: 4, 11: 10}.get(kind)
        if nn is None:
            continue
        tets.append(index[a[:, 3 + ntag:3 + ntag + nn]])
        phys.append(a[:, 3] if ntag else np.zeros(len(a), dtype=np.int64))
    pnames = {}
    if names and b"$PhysicalNames" in data:
        _, body = section("PhysicalNames")
        for line in body.decode().splitlines():
            parts = line.split(None, 2)
            if len(parts) == 3 and parts[0] == "3":
                pnames[int(parts[1])] = parts[2].strip().strip('"')
    if not tets:
        out = (tags, nodes, np.zeros((0, 4), dtype=np.int64), np.zeros(0, dtype=np.int64))
    elif len(tets) > 1:
        raise ValueError(f"{path}: mixed linear and quadratic tetrahedra")
    else:
        out = (tags, nodes, tets[0], phys[0])
    return out + (pnames,) if names else out
