"""Tetrahedral-mesh kernels (no FreeCAD): exact volumes of curved quadratic tetrahedra against an independent
quadrature, the Bernstein validity test against dense sampling, the repair, gamma, the .msh reader and the
element-count model against closed forms."""

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from freecad.mesopack.core import tetmesh as tm
from freecad.mesopack.core.meshsize import estimate_elements, surface_triangles

REF = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def quadratic(corners, rng=None, amp=0.0):
    """10-node tetrahedron on ``corners`` with mid-side nodes at the edge midpoints plus a random offset."""
    p = np.zeros((10, 3))
    p[:4] = corners
    for k, (a, b) in enumerate(tm.EDGES10):
        p[4 + k] = 0.5 * (corners[a] + corners[b])
    if rng is not None:
        p[4:] += amp * rng.normal(size=(6, 3))
    return p


def duffy_volume(p, n=12):
    """Integral of det J over the reference tetrahedron by collapsed (Duffy) Gauss-Legendre quadrature:
    independent of the Bernstein route."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1), 0.5 * w
    total = 0.0
    for (a, wa), (b, wb), (c, wc) in itertools.product(zip(x, w), repeat=3):
        r = a
        s = b * (1 - a)
        t = c * (1 - a) * (1 - b)
        jac_duffy = (1 - a) ** 2 * (1 - b)
        lam = np.array([1 - r - s - t, r, s, t])
        g = tm._shape_gradients(lam)
        total += wa * wb * wc * jac_duffy * np.linalg.det(p.T @ g)
    return total


def test_curved_volume_matches_independent_quadrature():
    rng = np.random.default_rng(3)
    for _ in range(20):
        corners = REF + 0.2 * rng.normal(size=(4, 3))
        if tm.linear_volumes(corners[None])[0] <= 0.05:
            continue
        p = quadratic(corners, rng, 0.05)
        assert_allclose(tm.element_volumes(p[None])[0], duffy_volume(p), rtol=1e-10)
    # straight mid-side nodes: the corner volume
    p = quadratic(REF)
    assert_allclose(tm.element_volumes(p[None])[0], 1 / 6, rtol=1e-12)


def test_bernstein_validity_against_dense_sampling():
    rng = np.random.default_rng(7)
    lattice = [np.array(a, float) / 12 for a in itertools.product(range(13), repeat=4) if sum(a) == 12]
    grads = np.stack([tm._shape_gradients(l) for l in lattice])
    n_bad = n_good = 0
    for amp in (0.02, 0.1, 0.2, 0.3):
        p = np.stack([quadratic(REF, rng, amp) for _ in range(60)])
        bad = tm.invalid(p)
        dets = np.linalg.det(np.einsum("enx,pnk->epxk", p, grads))
        sampled_bad = dets.min(axis=1) <= 0
        assert not (sampled_bad & ~bad).any()  # never called valid where a sample is negative
        n_bad += int(sampled_bad.sum())
        n_good += int((~bad).sum())
        # proved valid: every sample positive
        assert (dets[~bad] > 0).all()
    assert n_bad > 10 and n_good > 50  # both cases occur


def test_validity_is_relative_to_each_element_not_to_the_mesh():
    """A well-shaped element 10,000 times smaller than the others (a mesh refined on a small cut face) is
    valid; a flat one is invalid at any size; the verdicts do not change when the whole mesh is scaled."""
    nodes, tets = cube_mesh(2)
    p = nodes[tets]
    tiny = 1e-4 * (p[:1] - p[0, 0]) + p[0, 0]  # the first element shrunk 10,000 x about its first corner
    flat = p[1:2].copy()
    flat[0, 3] = flat[0, :3].mean(axis=0) + 1e-11 * np.cross(flat[0, 1] - flat[0, 0], flat[0, 2] - flat[0, 0])
    flat[0, 4:] = [0.5 * (flat[0, a] + flat[0, b]) for a, b in tm.EDGES10]
    q = np.concatenate([tiny, flat, p[2:]])
    for order in (4, 10):
        for s in (1e-4, 1.0, 1e3):
            bad = tm.invalid(s * q[:, :order])
            assert not bad[0] and bad[1] and not bad[2:].any(), (order, s)


def cube_mesh(n=3, seed=0):
    """Kuhn tetrahedra of an n^3 grid of unit cubes with shared 10-node mid-side nodes."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n + 1.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    g[:, :] += 0.1 * rng.normal(size=g.shape) * ((g > 0) & (g < n)).all(axis=1)[:, None]
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k  # noqa: E731
    tets = []
    for i, j, k in itertools.product(range(n), repeat=3):
        c = [idx(i + a, j + b, k + d) for a, b, d in itertools.product((0, 1), repeat=3)]
        for perm in itertools.permutations(range(3)):
            path = [0]
            cur = [0, 0, 0]
            for ax in perm:
                cur[ax] = 1
                path.append(cur[0] * 4 + cur[1] * 2 + cur[2])
            tets.append([c[q] for q in path])
    tets = np.array(tets)
    v = tm.linear_volumes(g[tets])
    tets[v < 0] = tets[v < 0][:, [1, 0, 2, 3]]
    nodes = list(g)
    mid = {}
    t10 = []
    for t in tets:
        row = list(t)
        for a, b in tm.EDGES10:
            key = tuple(sorted((t[a], t[b])))
            if key not in mid:
                mid[key] = len(nodes)
                nodes.append(0.5 * (g[t[a]] + g[t[b]]))
            row.append(mid[key])
        t10.append(row)
    return np.array(nodes), np.array(t10)


def test_repair_makes_every_element_valid_and_moves_only_midnodes():
    nodes, tets = cube_mesh()
    rng = np.random.default_rng(11)
    n_corner = tets[:, :4].max() + 1
    curved = nodes.copy()
    curved[n_corner:] += 0.35 * rng.normal(size=(len(nodes) - n_corner, 3))
    assert tm.invalid(curved[tets]).sum() > 10
    fixed = curved.copy()
    r = tm.repair_curved(fixed, tets)
    assert r["invalid_before"] > 10 and r["invalid_after"] == 0
    assert not tm.invalid(fixed[tets]).any()
    assert_allclose(fixed[:n_corner], curved[:n_corner], atol=0)  # corners untouched
    moved = np.any(fixed != curved, axis=1)
    assert 0 < moved.sum() < len(nodes) - n_corner  # some, not all, mid-side nodes moved
    # moved only along their curved offset, towards the edge midpoint
    base = nodes  # the straight positions
    for m in np.flatnonzero(moved)[:50]:
        off_old, off_new = curved[m] - base[m], fixed[m] - base[m]
        t = np.dot(off_new, off_old) / np.dot(off_old, off_old)
        assert -1e-12 <= t < 1 and np.allclose(off_new, t * off_old, atol=1e-12)
    # a valid mesh is left alone
    again = fixed.copy()
    assert tm.repair_curved(again, tets)["moved"] == 0 and np.array_equal(again, fixed)


def test_gamma_regular_and_flat():
    reg = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 1e-9]])
    assert_allclose(tm.gamma(reg[None]), [1.0], rtol=1e-12)
    assert tm.gamma(flat[None])[0] < 1e-7


def test_summary_phases():
    nodes, tets = cube_mesh(2)
    phases = np.where(np.arange(len(tets)) % 2 == 0, 1, 2)
    s = tm.summary(nodes, tets, phases, {1: "A", 2: "B"})
    assert s["elements"] == len(tets) and s["order"] == 2 and s["inverted"] == 0
    assert_allclose(s["volume"], 8.0, rtol=1e-12)
    assert_allclose(s["phases"]["A"]["volume"] + s["phases"]["B"]["volume"], 8.0, rtol=1e-12)


def test_read_msh2(tmp_path):
    p = tmp_path / "t.msh"
    p.write_text(
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n3 1 \"M_Matrix\"\n3 2 \"A_Aggregates\"\n"
        "$EndPhysicalNames\n$Nodes\n5\n1 0 0 0\n2 1 0 0\n3 0 1 0\n7 0 0 1\n9 1 1 1\n$EndNodes\n"
        "$Elements\n3\n1 2 2 1 1 1 2 3\n2 4 2 1 1 1 2 3 7\n3 4 2 2 2 2 3 7 9\n$EndElements\n")
    tags, nodes, tets, phys, names = tm.read_msh2_tets(str(p), names=True)
    assert list(tags) == [1, 2, 3, 7, 9] and tets.shape == (2, 4)
    assert list(phys) == [1, 2] and names == {1: "M_Matrix", 2: "A_Aggregates"}
    assert_allclose(tm.linear_volumes(nodes[tets]), [1 / 6, tm.linear_volumes(nodes[tets])[1]])
    assert_allclose(nodes[tets[1]], [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])


def test_surface_triangles_closed_forms():
    # a sphere: size 2 pi R / n everywhere -> area / (sqrt(3)/4 h^2) = 4 n^2 / (sqrt(3) pi), for any R
    for r in (1.0, 7.5):
        for n in (6, 12):
            assert_allclose(surface_triangles([[r, r, r]], n)[0], 4 * n * n / (np.sqrt(3) * np.pi), rtol=1e-3)
    # capped by max_size: area / (sqrt(3)/4 h^2)
    assert_allclose(surface_triangles([[5.0, 5.0, 5.0]], 12, max_size=1.0)[0],
                    4 * np.pi * 25 / (np.sqrt(3) / 4), rtol=1e-3)
    # a flatter ellipsoid of the same volume needs more triangles (its rim is sharper)
    assert surface_triangles([[2.0, 2.0, 0.5]], 12)[0] > surface_triangles([[1.26, 1.26, 1.26]], 12)[0]
    e = estimate_elements([[5.0, 5.0, 5.0]] * 10, 1e5, 12, 0, 5)
    assert e["elements"] > e["bulk"] > 0
    assert e["surface_triangles"] == pytest.approx(10 * 4 * 144 / (np.sqrt(3) * np.pi), rel=1e-3)


def test_read_msh2_without_nodes(tmp_path):
    """Gmsh failed (it still saves an empty mesh): no tetrahedra, not a numpy error."""
    p = tmp_path / "empty.msh"
    p.write_text("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n0\n$EndNodes\n$Elements\n0\n$EndElements\n")
    tags, nodes, tets, phys = tm.read_msh2_tets(str(p))
    assert len(tags) == 0 and nodes.shape == (0, 3) and tets.shape == (0, 4) and len(phys) == 0


def two_phase_curved(seed=5, amp=0.4, n=4):
    """The cube mesh in two phases (x below / above the middle plane of the grid) whose interface mid-side nodes
    are moved along x onto a smooth wavy surface (one bump into each phase), as Gmsh curves them; all other
    mid-side nodes straight."""
    nodes, tets = cube_mesh(n=n, seed=seed)
    n_corner = tets[:, :4].max() + 1
    centre = nodes[tets[:, :4]].mean(axis=1)
    phases = np.where(centre[:, 0] < n / 2, 1, 2)
    outer = tm.boundary_midnodes(tets)
    iface = np.flatnonzero(tm.boundary_midnodes(tets, phases) & ~outer)
    y, z = nodes[iface, 1], nodes[iface, 2]
    curved = nodes.copy()
    curved[iface, 0] += amp * np.sin(np.pi * y / n) * np.sin(np.pi * z / n) * np.sign(np.sin(2 * np.pi * y / n) + 1e-4)
    return curved, tets, phases, n_corner, iface, outer


def phase_volumes(nodes, tets, phases):
    v = tm.element_volumes(nodes[tets])
    return np.array([v[phases == k].sum() for k in (1, 2)])


def test_boundary_midnodes_are_those_on_outer_and_interface_faces():
    nodes, tets = cube_mesh(n=3, seed=1)
    outer = tm.boundary_midnodes(tets)
    # on the outer boundary of the 3 x 3 x 3 grid: the mid-side nodes whose straight position lies on a cube
    # face (the jitter moves only the inner corners, and an edge on a face joins two face corners)
    g = nodes[outer]
    on_face = np.isclose(g, 0.0) | np.isclose(g, 3.0)
    assert on_face.any(axis=1).all()
    n_corner = tets[:, :4].max() + 1
    inside = np.flatnonzero(~outer)
    inside = inside[inside >= n_corner]
    assert len(inside) and not (np.isclose(nodes[inside], 0.0) | np.isclose(nodes[inside], 3.0)).all(axis=1).any()
    # an interface adds the mid-side nodes on the faces between the phases, and only those
    centre = nodes[tets[:, :4]].mean(axis=1)
    phases = np.where(centre[:, 0] < 1.0, 1, 2)
    both = tm.boundary_midnodes(tets, phases)
    assert (both >= outer).all() and both.sum() > outer.sum()


def test_relax_interior_keeps_phase_volumes_and_boundary_nodes():
    curved, tets, phases, n_corner, iface, outer = two_phase_curved()
    bad0 = tm.invalid(curved[tets]).sum()
    assert bad0 > 5
    relaxed = curved.copy()
    r = tm.relax_interior(relaxed, tets, phases)
    assert r["invalid_before"] == bad0 and r["relaxed"] > 0
    assert r["invalid_after"] < bad0  # it helps
    assert r["invalid_after"] == tm.invalid(relaxed[tets]).sum()
    moved = np.flatnonzero(np.any(relaxed != curved, axis=1))
    assert len(moved) == r["relaxed"] or len(moved) <= r["relaxed"]
    assert (moved >= n_corner).all()  # no corner
    assert not np.isin(moved, iface).any() and not outer[moved].any()  # no interface or outer node
    # the phase volumes (exact, curved) do not change: they depend on the phase boundaries only
    assert_allclose(phase_volumes(relaxed, tets, phases), phase_volumes(curved, tets, phases), rtol=1e-12)


def test_repair_with_relaxation_changes_phase_volumes_less():
    curved, tets, phases, *_ = two_phase_curved()
    exact = phase_volumes(curved, tets, phases)
    plain, relaxed = curved.copy(), curved.copy()
    r0 = tm.repair_curved(plain, tets, relax=False)
    r1 = tm.repair_curved(relaxed, tets, phases=phases)
    for nodes, r in ((plain, r0), (relaxed, r1)):
        assert r["invalid_after"] == 0 and not tm.invalid(nodes[tets]).any()
        assert_allclose(phase_volumes(nodes, tets, phases).sum(), exact.sum(), rtol=1e-12)  # the box
    err0 = np.abs(phase_volumes(plain, tets, phases) - exact).sum()
    err1 = np.abs(phase_volumes(relaxed, tets, phases) - exact).sum()
    assert r1["relaxed"] > 0 and r1["invalid_relaxed"] < r1["invalid_before"]
    assert err1 < err0
    assert r1["moved"] < r0["moved"]

