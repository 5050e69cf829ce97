"""Periodic ties (core.pbc): exact for linear fields on matching and non-matching face meshes, one node with
weight 1 where the faces match, no tied node on a right-hand side, clear errors."""

import itertools

import numpy as np
import pytest

from freecad.mesopack.core.pbc import PeriodicError, periodic_ties

KUHN = [(0, 1, 3, 7), (0, 1, 5, 7), (0, 2, 3, 7), (0, 2, 6, 7), (0, 4, 5, 7), (0, 4, 6, 7)]


def box_mesh(n, size=(2.0, 3.0, 4.0), origin=(1.0, -1.0, 0.5), quadratic=False):
    """A structured tet mesh of the box (n^3 cubes of 6 tets each), optionally with straight mid-side nodes."""
    o, L = np.asarray(origin), np.asarray(size)
    g = np.stack(np.meshgrid(*[np.arange(n + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    nodes = o + g / n * L
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k  # noqa: E731
    tets = []
    for i, j, k in itertools.product(range(n), repeat=3):
        c = [idx(i + a, j + b, k + d) for a, b, d in itertools.product((0, 1), repeat=3)]
        tets += [[c[v] for v in t] for t in KUHN]
    tets = np.array(tets)
    a, b, c, d = (nodes[tets[:, k]] for k in range(4))
    neg = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]  # positive volumes (a solver takes the mesh as it is)
    if quadratic:
        edges = [(0, 1), (1, 2), (0, 2), (0, 3), (2, 3), (1, 3)]  # Gmsh's 10-node order
        mid = {}
        extra = []
        cols = []
        for a, b in edges:
            col = []
            for t in tets:
                key = tuple(sorted((t[a], t[b])))
                if key not in mid:
                    mid[key] = len(nodes) + len(extra)
                    extra.append(0.5 * (nodes[key[0]] + nodes[key[1]]))
                col.append(mid[key])
            cols.append(col)
        nodes = np.vstack([nodes, extra])
        tets = np.column_stack([tets, np.array(cols).T])
    return nodes, tets, o, L


def shuffle_plus_faces(nodes, o, L, rng, amount=0.3, h=None):
    """Move the nodes of the '+' faces within their faces (edges: along the edge), so that opposite faces no
    longer match; corners stay."""
    nodes = nodes.copy()
    h = h or L.min() / 4
    plus = np.abs(nodes - (o + L)) < 1e-9
    minus = np.abs(nodes - o) < 1e-9
    on_box = plus | minus
    for s in np.flatnonzero(plus.any(axis=1)):
        free = ~on_box[s]
        if free.sum() == 0:
            continue
        d = rng.uniform(-amount, amount, 3) * h * free
        nodes[s] += d
    return nodes


def check_linear_exact(nodes, tets, o, L, atol=1e-10):
    r = periodic_ties(nodes, tets, o, L)
    tied = {s for s, _, _ in r["ties"]}
    rng = np.random.default_rng(0)
    A, b = rng.normal(size=(3, 3)), rng.normal(size=3)
    u = nodes @ A.T + b
    for s, idx, w in r["ties"]:
        assert not tied.intersection(idx.tolist()), "a tied node on a right-hand side"
        np.testing.assert_allclose(w @ u[idx], u[s], atol=atol)
    return r


@pytest.mark.parametrize("quadratic", [False, True])
def test_matching_faces_tie_node_to_node(quadratic):
    nodes, tets, o, L = box_mesh(3, quadratic=quadratic)
    r = check_linear_exact(nodes, tets, o, L)
    c = r["corners"]
    assert np.allclose(nodes[c["c0"]], o) and np.allclose(nodes[c["cy"]], o + [0, L[1], 0])
    plus = np.abs(nodes - (o + L)) < 1e-9
    n_tied = int(plus.any(axis=1).sum()) - 3
    assert len(r["ties"]) == n_tied and r["interpolated"] == 0
    for s, idx, w in r["ties"]:
        # one partner node with weight 1, plus (cx - c0) per "+" axis
        k = int(plus[s].sum())
        partner = [i for i, x in zip(idx, w) if i not in (c["cx"], c["cy"], c["cz"], c["c0"])]
        assert len(partner) <= 1
        assert len(idx) <= 1 + k + 1
        assert np.isclose(w.sum(), 1.0)


@pytest.mark.parametrize("quadratic", [False, True])
def test_non_matching_faces_are_exact_for_linear_fields(quadratic):
    nodes, tets, o, L = box_mesh(4, quadratic=quadratic)
    rng = np.random.default_rng(3)
    if quadratic:
        # move corner nodes only, then put the mid-side nodes off the straight edges (curved, in-plane)
        n_corner = int(tets[:, :4].max()) + 1
        moved = shuffle_plus_faces(nodes[:n_corner], o, L, rng)
        nodes = nodes.copy()
        nodes[:n_corner] = moved
        for a, b, m in ((0, 1, 4), (1, 2, 5), (0, 2, 6), (0, 3, 7), (2, 3, 8), (1, 3, 9)):
            nodes[tets[:, m]] = 0.5 * (nodes[tets[:, a]] + nodes[tets[:, b]])
        plus = np.abs(nodes - (o + L)) < 1e-9
        mids = np.unique(tets[:, 4:])
        on_face = mids[plus[mids].sum(axis=1) == 1]
        for s in on_face:
            free = ~(plus[s] | (np.abs(nodes[s] - o) < 1e-9))
            nodes[s] += rng.uniform(-0.05, 0.05, 3) * L.min() / 4 * free
    else:
        nodes = shuffle_plus_faces(nodes, o, L, rng)
    r = check_linear_exact(nodes, tets, o, L, atol=1e-9)
    multi = [len(idx) for _, idx, _ in r["ties"]]
    assert max(multi) > 3 and r["interpolated"] > 0  # really interpolated, not node to node


def test_missing_corner_or_face_is_a_clear_error():
    nodes, tets, o, L = box_mesh(2)
    with pytest.raises(PeriodicError, match="box corner"):
        periodic_ties(nodes, tets, o, L * 1.1)
