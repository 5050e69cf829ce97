"""MesoPack's own elastic solver (freecad.mesopack.fe), without FreeCAD: the patch test under the three boundary
conditions (the material's E, nu and C exactly), linear fields reproduced at every node, periodic ties
satisfied, equilibrium and the two routes to the mean stress, the engines agreeing, the memory guard and
clear errors."""

import itertools

import numpy as np
import pytest

from freecad.mesopack import fe
from freecad.mesopack.core.micromech import iso_stiffness
from freecad.mesopack.fem.elastic import VOIGT

KUHN = [(0, 1, 3, 7), (0, 1, 5, 7), (0, 2, 3, 7), (0, 2, 6, 7), (0, 4, 5, 7), (0, 4, 6, 7)]
E0, NU0 = 30000.0, 0.2


def box(n=3, size=(2.0, 3.0, 4.0), origin=(1.0, -1.0, 0.5), quadratic=False, jitter=0.2, seed=0):
    """Mesh arrays of a box (n^3 cubes of 6 tets; interior corner nodes moved by ``jitter`` times the cell,
    straight mid-side nodes for ``quadratic``), two groups (x below / above the middle), and origin, size."""
    o, L = np.asarray(origin, float), np.asarray(size, float)
    g = np.stack(np.meshgrid(*[np.arange(n + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    inner = np.all((g > 0) & (g < n), axis=1)
    rng = np.random.default_rng(seed)
    nodes = o + (g + inner[:, None] * rng.uniform(-jitter, jitter, g.shape)) / n * L
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k  # noqa: E731
    tets = []
    for i, j, k in itertools.product(range(n), repeat=3):
        c = [idx(i + a, j + b, k + d) for a, b, d in itertools.product((0, 1), repeat=3)]
        tets += [[c[v] for v in t] for t in KUHN]
    tets = np.array(tets)
    a, b, c, d = (nodes[tets[:, k]] for k in range(4))
    neg = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    if quadratic:
        edges = [(0, 1), (1, 2), (0, 2), (0, 3), (2, 3), (1, 3)]  # Gmsh's 10-node order
        key = np.sort(np.concatenate([tets[:, e] for e in edges]), axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        nodes = np.vstack([nodes, 0.5 * (nodes[uniq[:, 0]] + nodes[uniq[:, 1]])])
        tets = np.column_stack([tets, (len(nodes) - len(uniq) + inv.ravel()).reshape(len(edges), -1).T])
    centre = nodes[tets[:, :4]].mean(axis=1)
    phys = np.where(centre[:, 0] < o[0] + 0.5 * L[0], 1, 2)
    arrays = {"tags": np.arange(1, len(nodes) + 1) * 3, "nodes": nodes, "tets": tets, "phys": phys,
              "names": {1: "Aggregates", 2: "Matrix"}}
    return arrays, o, L


SAME = {"Aggregates": (E0, NU0), "Matrix": (E0, NU0)}
TWO = {"Aggregates": (70000.0, 0.2), "Matrix": (25000.0, 0.2)}


def strain_tensor(case, strain=1e-4):
    i, j = VOIGT[case]
    e = np.zeros((3, 3))
    e[i, j] = e[j, i] = strain if i == j else 0.5 * strain
    return e


@pytest.mark.parametrize("quadratic", [False, True], ids=["tet4", "tet10"])
@pytest.mark.parametrize("bc", ["uniaxial", "kubc", "pbc"])
def test_homogeneous_gives_the_material(bc, quadratic):
    """The patch test: one material everywhere gives its E and nu (and C) to rounding, under every boundary
    condition, on a mesh with moved interior nodes."""
    arrays, o, L = box(3, quadratic=quadratic)
    r = fe.solve(arrays, SAME, o, L, bc=bc, engine="scipy-direct")
    assert r["E"] == pytest.approx(E0, rel=1e-9) and r["nu"] == pytest.approx(NU0, rel=1e-9)
    assert set(r["times"]) >= {"assembly", "setup", "solve", "results"} and r["bc"] == bc and not r.get("warnings")
    if bc == "uniaxial":
        assert r["C"] is None and r["stresses"] == [[0, 0, pytest.approx(E0 * 1e-4, rel=1e-9), 0, 0, 0]]
    else:
        C = np.array(r["C"])
        assert np.abs(C - iso_stiffness(E0, NU0)).max() < 1e-9 * E0
        assert r["isotropic"]["anisotropy"] < 1e-12
        np.testing.assert_allclose(np.array(r["stresses"]), 1e-4 * iso_stiffness(E0, NU0), atol=1e-9 * E0 * 1e-4)


@pytest.mark.parametrize("bc", ["kubc", "pbc"])
def test_linear_fields_reproduced(bc):
    """Homogeneous material, quadratic elements: every node moves as eps . x (interior and tied nodes too), and
    every element's strain is the imposed one and its stress C eps."""
    arrays, o, L = box(3, quadratic=True)
    r = fe.solve(arrays, SAME, o, L, bc=bc, engine="scipy-direct", displacements=True)
    U = r["displacements"]
    x = arrays["nodes"] - (o + 0.5 * L if bc == "kubc" else o)
    C = iso_stiffness(E0, NU0)
    ccx = [0, 1, 2, 5, 4, 3]  # Voigt -> xx yy zz xy xz yz
    for case in range(6):
        e = strain_tensor(case)
        want = x @ e.T
        if bc == "pbc":
            want -= want[np.argmin(np.linalg.norm(x, axis=1))]  # c0 fixed
        np.testing.assert_allclose(U[case], want, atol=1e-12 * np.abs(want).max())
        f = r["element_fields"][case]
        tensor = np.array([e[0, 0], e[1, 1], e[2, 2], e[0, 1], e[0, 2], e[1, 2]])
        np.testing.assert_allclose(f["strain"], np.broadcast_to(tensor, f["strain"].shape), atol=1e-15)
        np.testing.assert_allclose(f["stress"], np.broadcast_to((C[:, case] * 1e-4)[ccx], f["stress"].shape),
                                   atol=1e-10)
        assert f["volume"].sum() == pytest.approx(L.prod(), rel=1e-12)


@pytest.mark.parametrize("quadratic", [False, True], ids=["tet4", "tet10"])
def test_pbc_ties_satisfied_and_bounds(quadratic):
    """Two phases: every periodic tie holds in every load case, c0 stays fixed; the moduli are ordered
    Reuss < PBC <= KUBC < Voigt."""
    from freecad.mesopack.core.pbc import periodic_ties
    arrays, o, L = box(3, quadratic=quadratic)
    p = fe.solve(arrays, TWO, o, L, bc="pbc", engine="scipy-direct", displacements=True)
    ties = periodic_ties(arrays["nodes"], arrays["tets"], o, L)
    assert p["ties"] == len(ties["ties"]) > 0 and p["ties_interpolated"] == 0
    for U in p["displacements"]:
        for s, idx, w in ties["ties"]:
            np.testing.assert_allclose(w @ U[idx], U[s], atol=1e-13)
        assert np.abs(U[ties["corners"]["c0"]]).max() == 0.0
    k = fe.solve(arrays, TWO, o, L, bc="kubc", engine="scipy-direct")
    f = 0.5
    assert 1 / ((1 - f) / 25000 + f / 70000) < p["E"] <= k["E"] < (1 - f) * 25000 + f * 70000


@pytest.mark.parametrize("bc", ["uniaxial", "kubc", "pbc"])
def test_mean_stress_two_ways_and_equilibrium(bc):
    """Two phases: the phase averages of the integration-point stresses add up to the stress derived from the
    boundary forces (equilibrium and the divergence theorem: two independent computations), and the phase
    volumes to the box."""
    arrays, o, L = box(3, quadratic=True)
    r = fe.solve(arrays, TWO, o, L, bc=bc, engine="scipy-direct")
    ph = r["phases"]
    assert set(ph) == {"Aggregates", "Matrix"}
    V = sum(ph[k][0]["volume"] for k in ph)
    assert V == pytest.approx(L.prod(), rel=1e-12)
    ccx = [0, 1, 2, 5, 4, 3]
    for case, s in enumerate(r["stresses"]):
        mean = sum(np.array(ph[k][case]["stress"]) * ph[k][case]["volume"] for k in ph) / V
        if bc == "uniaxial":  # the sides are free: only the mean zz stress is fixed by the top force
            assert mean[2] == pytest.approx(s[2], rel=1e-9)
        else:
            np.testing.assert_allclose(mean[ccx], s, atol=1e-9 * np.abs(s).max())
    assert ph["Aggregates"][0]["stress"][0] > ph["Matrix"][0]["stress"][0] > 0 or bc == "uniaxial"


def test_engines_agree():
    """Every engine available here gives the same stiffness (the iterative ones to their tolerance)."""
    arrays, o, L = box(3, quadratic=True)
    ref = np.array(fe.solve(arrays, TWO, o, L, bc="kubc", engine="scipy-direct", phase_averages=False)["C"])
    assert set(fe.available()) >= {"scipy-direct", "scipy-cg"}
    for eng in fe.available() + ["auto", "scipy"]:
        r = fe.solve(arrays, TWO, o, L, bc="kubc", engine=eng, phase_averages=False)
        np.testing.assert_allclose(np.array(r["C"]), ref, atol=1e-8 * np.abs(ref).max(), err_msg=eng)
        assert r["solver"] and r["engine"] in fe.ENGINES


def test_element_weights_are_calculix_quadrature():
    """The quadrature weights are CalculiX's (fields.ip_weights); the element matrices are symmetric with the six
    rigid-body motions in their null space."""
    from freecad.mesopack.fe import element
    from freecad.mesopack.fem.fields import ip_weights
    arrays, _, _ = box(2, quadratic=True, jitter=0.3)
    conn = element.to_ccx(arrays["tets"])
    G, w = element.gradients(arrays["nodes"], conn)
    np.testing.assert_allclose(w, ip_weights(arrays["nodes"], conn), rtol=1e-13)
    lam, mu = element.lame(np.full(len(conn), E0), np.full(len(conn), NU0))
    Ke = element.stiffness(G, w, lam, mu)
    np.testing.assert_allclose(Ke, Ke.transpose(0, 2, 1), atol=1e-9 * np.abs(Ke).max())
    x = arrays["nodes"][conn]
    skew = [np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0.0]]), np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0.0]])]
    for u in [np.broadcast_to(t, x.shape) for t in np.eye(3)] + [x @ W.T for W in skew]:
        u = u.reshape(len(conn), -1)
        assert np.abs(np.einsum("mij,mj->mi", Ke, u)).max() < 1e-11 * np.abs(Ke).max() * np.abs(u).max()


def test_memory_guard_and_fallback():
    """A direct solve whose estimate exceeds the limit is a clear error naming the ways out; "auto" then takes an
    iterative engine (with a warning) when that fits."""
    arrays, o, L = box(2, quadratic=True)
    with pytest.raises(fe.FEError, match=r"^the scipy-direct solve of 81 unknowns would need about .* MB, more than "
                                         r"the memory limit of 0.0001 MB: use a coarser mesh or an iterative engine"):
        fe.solve(arrays, SAME, o, L, bc="kubc", engine="scipy-direct", memory_limit=1e-4)
    with pytest.raises(fe.FEError, match="use a coarser mesh$"):
        fe.solve(arrays, SAME, o, L, bc="kubc", engine="scipy-cg", memory_limit=1e-9)
    direct = fe.solve(arrays, SAME, o, L, bc="kubc", engine="auto")
    assert direct["engine"] in ("scipy-direct", "petsc-mumps") and not direct.get("warnings")
    it = "petsc-pmg" if "petsc-pmg" in fe.available() else "scipy-cg"  # a second-order mesh: the two-grid engine
    need = fe.solve(arrays, SAME, o, L, bc="kubc", engine=it)["memory_estimate_mb"]
    assert need < direct["memory_estimate_mb"]
    limit = (need * direct["memory_estimate_mb"]) ** 0.5
    r = fe.solve(arrays, SAME, o, L, bc="kubc", engine="auto", memory_limit=limit)
    assert r["engine"] == it and "solved with the iterative engine" in r["warnings"][0]
    assert r["E"] == pytest.approx(E0, rel=1e-8)


def test_progress_cancel_and_errors():
    arrays, o, L = box(2)
    seen = []
    fe.solve(arrays, SAME, o, L, bc="kubc", progress=lambda d, m: seen.append((d, m)))
    assert seen[0][0] == 0.0 and seen[-1] == (1.0, "done") and all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))
    assert any("load case 6 of 6" in m for _, m in seen)
    with pytest.raises(fe.FEError, match="^cancelled$"):
        fe.solve(arrays, SAME, o, L, bc="kubc", cancel=lambda: len(seen) > 3, progress=lambda d, m: seen.append(d))
    with pytest.raises(fe.FEError, match="no material for the mesh group Matrix"):
        fe.solve(arrays, {"Aggregates": (E0, NU0)}, o, L)
    with pytest.raises(fe.FEError, match="unknown boundary condition 'periodic-ish'"):
        fe.solve(arrays, SAME, o, L, bc="periodic-ish")
    with pytest.raises(fe.FEError, match="unknown engine 'fast'"):
        fe.solve(arrays, SAME, o, L, engine="fast")
    moved = dict(arrays, nodes=arrays["nodes"] + [0.0, 0.0, 0.01])  # no node at the box corners any more
    with pytest.raises(fe.FEError, match="periodic boundary conditions: no mesh node at the box corner"):
        fe.solve(moved, SAME, o, L, bc="pbc")


def _quadratic_field(x):
    """A quadratic displacement field (C3D10 with straight edges holds it exactly) and its strain (n, 3, 3)."""
    a = np.array([[1.0, -0.5, 0.3], [0.2, 0.7, -0.4], [-0.6, 0.1, 0.9]]) * 1e-4
    b = np.array([0.5, -0.3, 0.8]) * 1e-5
    u = x @ a.T + b[None, :] * (x[:, 0] * x[:, 1] + x[:, 2] ** 2)[:, None]
    # du_i/dx_j = a_ij + b_i d(xy + z^2)/dx_j
    grad = a[None] + b[None, :, None] * np.stack([x[:, 1], x[:, 0], 2 * x[:, 2]], axis=1)[:, None, :]
    return u, 0.5 * (grad + grad.transpose(0, 2, 1))


def test_nodal_fields_are_the_extrapolated_field():
    """The nodal fields (``fields=True``, what the FEM result objects show): a quadratic displacement field has a
    linear strain, which each C3D10 element's extrapolation from its 4 integration points reproduces exactly at
    its corners, and its midside nodes as the mean of their corners; so every node gets the analytic strain, and
    with two materials the plain mean of the two stresses over the elements that hold it (CalculiX's rule,
    across phases). Fails with CalculiX's five-decimal ``a4`` (1e-5), a wrong point or midside order, or a
    volume-weighted mean."""
    from freecad.mesopack.fe import element as el
    from freecad.mesopack.fe.static import result_fields
    arrays, o, L = box(3, quadratic=True)
    nodes, tets = arrays["nodes"], arrays["tets"]
    u, eps = _quadratic_field(nodes)
    U = u.reshape(-1, 1)
    set_of = (arrays["phys"] - 1).astype(int)
    E = np.where(set_of == 0, 70000.0, 25000.0)
    lam, mu = el.lame(E, 0.2)
    elements, steps = result_fields(nodes, tets, lam, mu, U, set_of, ["AGG", "MAT"], tags=arrays["tags"])
    (s,) = steps
    assert np.array_equal(s["nodes"], arrays["tags"]) and np.array_equal(s["U"], u)
    pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    want = np.stack([eps[:, i, j] for i, j in pairs], axis=1)
    np.testing.assert_allclose(s["E"], want, rtol=0, atol=1e-12 * np.abs(want).max())
    # stress: the mean over the elements at the node of each element's C eps(x)
    count = np.zeros(len(nodes))
    acc = np.zeros((len(nodes), 6))
    for k, row in enumerate(tets):
        lk, mk = el.lame(E[k], 0.2)
        e = eps[row]
        sig = 2 * mk * e + lk * np.trace(e, axis1=1, axis2=2)[:, None, None] * np.eye(3)
        acc[row] += np.stack([sig[:, i, j] for i, j in pairs], axis=1)
        count[row] += 1
    np.testing.assert_allclose(s["S"], acc / count[:, None], rtol=0, atol=1e-12 * np.abs(acc).max())
    assert np.any((count > 0) & ~np.isclose(s["S"][:, 0], 2 * 25000 / 2.4 * eps[:, 0, 0]))  # interfaces exist
    # linear elements: the element's constant value at its nodes, meaned
    lin = tets[:, :4]
    used = np.unique(lin)
    e4, s4 = result_fields(nodes, lin, lam, mu, U, set_of, ["AGG", "MAT"], tags=arrays["tags"])
    f = e4[0]["strain"]
    want = np.zeros((len(nodes), 6))
    np.add.at(want, lin.ravel(), np.repeat(f, 4, axis=0))
    want = want[used] / np.bincount(lin.ravel())[used][:, None]
    assert np.array_equal(s4[0]["nodes"], arrays["tags"][used])
    np.testing.assert_allclose(s4[0]["E"], want, rtol=0, atol=1e-15)


@pytest.mark.parametrize("bc", ["uniaxial", "kubc", "pbc"])
def test_solve_gives_nodal_fields(bc):
    """``solve(..., fields=True)``: one step per load case, the displacements those of ``displacements=True``,
    and in the homogeneous patch test the material's stress C eps at every node."""
    arrays, o, L = box(3, quadratic=True)
    r = fe.solve(arrays, SAME, o, L, bc=bc, engine="scipy-direct", fields=True, displacements=True)
    steps = r["fields"]
    assert len(steps) == (1 if bc == "uniaxial" else 6)
    C = iso_stiffness(E0, NU0)
    ccx = [0, 1, 2, 5, 4, 3]
    for k, s in enumerate(steps):
        np.testing.assert_array_equal(s["U"], r["displacements"][k])
        if bc != "uniaxial":
            want = (C[:, k] * 1e-4)[ccx]
            np.testing.assert_allclose(s["S"], np.broadcast_to(want, s["S"].shape), rtol=0, atol=1e-9)
    assert "fields" not in fe.solve(arrays, SAME, o, L, bc=bc, engine="scipy-direct")


def test_solve_in_a_child_process():
    """``fe.worker.solve``: the same result as the solve in this process, the progress passed on in order, a
    cancel that stops the child at once, and the child's error raised here."""
    import time

    from freecad.mesopack.fe import worker
    assert worker.python() is not None
    arrays, o, L = box(3, quadratic=True)
    here = fe.solve(arrays, TWO, o, L, bc="kubc", engine="scipy-direct", fields=True)
    marks = []
    there = worker.solve(arrays, TWO, o, L, bc="kubc", engine="scipy-direct", fields=True,
                         progress=lambda d, m: marks.append((d, m)))
    assert there["C"] == here["C"] and there["engine"] == "scipy-direct"
    for f, g in zip(there["fields"], here["fields"]):
        assert np.array_equal(f["nodes"], g["nodes"]) and np.array_equal(f["S"], g["S"])
    assert marks and marks[-1] == (1.0, "done") and all(a[0] <= b[0] for a, b in zip(marks, marks[1:]))
    seen = []
    with pytest.raises(fe.FEError, match="cancelled"):  # cancelled at the first progress line
        worker.solve(arrays, TWO, o, L, bc="kubc", engine="scipy-direct",
                     progress=lambda d, m: seen.append(time.monotonic()), cancel=lambda: bool(seen))
    assert len(seen) == 1 and time.monotonic() - seen[0] < 2.0
    with pytest.raises(fe.FEError, match="no material for the mesh group Matrix"):
        worker.solve(arrays, {"Aggregates": (E0, NU0)}, o, L, bc="kubc", engine="scipy-direct")


@pytest.mark.parametrize("bc", ["uniaxial", "kubc", "pbc"])
def test_two_grid_engine(bc):
    """``petsc-pmg``: its prolongation gives a linear field's values at the midside nodes from the corners' (and
    maps the constrained unknowns as T does), and the engine gives the direct solve's numbers under every boundary
    condition (the base's prescribed unknowns under uniaxial load too)."""
    from freecad.mesopack.fe.static import constraints, corner_prolongation
    if "petsc-pmg" not in fe.available():
        pytest.skip("petsc4py is not installed")
    arrays, o, L = box(4, quadratic=True)
    nodes, tets = arrays["nodes"], arrays["tets"]
    con = constraints(nodes, tets, o, L, "kubc", 1e-4)  # kept: the interior nodes, no ties
    P = corner_prolongation(tets, len(nodes), con["T"], con["kept"])
    kept = con["kept"]
    corner = np.zeros(len(nodes), bool)
    corner[np.unique(tets[:, :4])] = True
    kc = kept[corner[kept]]
    f = nodes @ np.array([[1.0, 2.0, -1.0], [0.5, -0.3, 0.2], [0.1, 0.4, 0.7]])  # a linear field (n, 3)
    fine = P @ f[kc].ravel()
    inner = np.isin(np.arange(len(nodes)), tets[np.all(np.isin(tets[:, :4], kept), axis=1)].ravel())[kept]
    np.testing.assert_allclose(fine.reshape(-1, 3)[inner], f[kept][inner], atol=1e-12)  # midsides between kept corners
    assert corner_prolongation(tets[:, :4], len(nodes), con["T"], kept) is None
    ref = fe.solve(arrays, TWO, o, L, bc=bc, engine="scipy-direct", phase_averages=False)
    r = fe.solve(arrays, TWO, o, L, bc=bc, engine="petsc-pmg", phase_averages=False)
    assert r["engine"] == "petsc-pmg" and r["solver_info"]["coarse_unknowns"] > 0 and r["solver_info"]["iterations"]
    assert r["E"] == pytest.approx(ref["E"], rel=1e-8) and r["nu"] == pytest.approx(ref["nu"], rel=1e-7)
    if bc != "uniaxial":
        np.testing.assert_allclose(np.array(r["C"]), np.array(ref["C"]), atol=1e-8 * np.abs(ref["C"]).max())
    lin = dict(arrays, tets=tets[:, :4])
    assert fe.solve(lin, TWO, o, L, bc=bc, engine="petsc-pmg", phase_averages=False)["solver"] == "petsc-gamg (CG)"


def test_mpi_two_processes():
    """``fe.worker.solve(processes=2)``: the PETSc engines under ``mpirun -n 2`` (each process its block of rows)
    give the direct solve's stiffness, and the result says two processes solved it."""
    from freecad.mesopack.fe import worker
    have = [e for e in ("petsc-mumps", "petsc-gamg", "petsc-pmg") if e in fe.available()]
    if not have or worker.mpirun() is None:
        pytest.skip("petsc4py or an MPI launcher is not installed")
    arrays, o, L = box(4, quadratic=True)
    ref = np.array(fe.solve(arrays, TWO, o, L, bc="pbc", engine="scipy-direct", phase_averages=False)["C"])
    for eng in have:
        r = worker.solve(arrays, TWO, o, L, bc="pbc", engine=eng, processes=2, phase_averages=False)
        assert r["processes"] == 2 and r["engine"] == eng
        np.testing.assert_allclose(np.array(r["C"]), ref, atol=1e-8 * np.abs(ref).max(), err_msg=eng)


# ------------------------------------------------------------------------------------------------ cylinders
def cylinder(n=4, radius=5.0, height=12.0, origin=(2.0, -3.0, 1.0), quadratic=False):
    """Mesh arrays of a cylinder (axis z through origin + R): the box mesh of [-1, 1]^2 x [0, H] mapped onto the
    disc by the elliptical grid map (u, v) -> (u sqrt(1 - v^2 / 2), v sqrt(1 - u^2 / 2)), which puts the square's
    boundary on the circle (mid-side nodes too: the quadratic elements' mantle edges are curved), and its
    specimen dict."""
    arrays, _o, _L = box(n, size=(2.0, 2.0, height), origin=(-1.0, -1.0, 0.0), quadratic=quadratic)
    u, v, z = arrays["nodes"].T
    o = np.asarray(origin, float)
    x = u * np.sqrt(1.0 - 0.5 * v * v)
    y = v * np.sqrt(1.0 - 0.5 * u * u)
    arrays["nodes"] = np.column_stack([o[0] + radius * (1.0 + x), o[1] + radius * (1.0 + y), o[2] + z])
    spec = {"shape": "cylinder", "diameter": 2.0 * radius, "height": height}
    return arrays, o, np.array([2.0 * radius, 2.0 * radius, height]), spec


def test_cylinder_uniaxial_homogeneous_is_exact():
    """One material, linear elements: the uniform strain (eps_zz = eps, eps_rr = -nu eps) is the exact answer of
    the polygonal cylinder the mesh is, so E comes out as E0 times the mesh's top area over pi R^2 (the nominal
    area the test divides by) and nu exactly."""
    from freecad.mesopack.fem.elastic import _face_triangles, specimen_faces
    arrays, o, L, spec = cylinder(4)
    r = fe.solve(arrays, SAME, o, L, bc="uniaxial", engine="scipy-direct", specimen=spec)
    nodes = arrays["nodes"]
    faces = specimen_faces(nodes, o, L, spec)
    assert len(faces["mantle"]) == 16 * 5 and len(faces["z1"]) == 25   # the ring of 4 x 4 cells, 5 levels
    on = np.zeros(len(nodes), bool)
    on[faces["z1"]] = True
    tri, _ = _face_triangles(arrays["tets"], on)
    area = 0.5 * np.linalg.norm(np.cross(nodes[tri[:, 1]] - nodes[tri[:, 0]], nodes[tri[:, 2]] - nodes[tri[:, 0]]),
                                axis=1).sum()
    assert area < np.pi * 25.0
    assert r["E"] == pytest.approx(E0 * area / (np.pi * 25.0), rel=1e-9)
    assert r["nu"] == pytest.approx(NU0, rel=1e-9)
    assert r["stresses"][0][2] == pytest.approx(r["E"] * 1e-4, rel=1e-12)


def test_cylinder_only_uniaxial():
    arrays, o, L, spec = cylinder(2)
    for bc in ("kubc", "pbc"):
        with pytest.raises(fe.FEError, match="a cylinder is tested in uniaxial compression"):
            fe.solve(arrays, SAME, o, L, bc=bc, engine="scipy-direct", specimen=spec)


@pytest.mark.skipif(not __import__("shutil").which("ccx"), reason="CalculiX (ccx) not installed")
@pytest.mark.parametrize("quadratic", [False, True], ids=["tet4", "tet10"])
def test_cylinder_uniaxial_against_calculix(quadratic, tmp_path):
    """Two phases, curved quadratic elements: MesoPack's engine and CalculiX (SPOOLES) on the same mesh and the same
    supports give the same E and nu."""
    from freecad.mesopack.fem import elastic
    arrays, o, L, spec = cylinder(3, quadratic=quadratic)
    mine = fe.solve(arrays, TWO, o, L, bc="uniaxial", engine="scipy-direct", specimen=spec)
    ccx = elastic.solve(arrays, TWO, o, L, bc="uniaxial", work_dir=str(tmp_path), solver="SPOOLES",
                        specimen=spec)
    assert mine["E"] == pytest.approx(ccx["E"], rel=1e-6) and mine["nu"] == pytest.approx(ccx["nu"], rel=1e-6)
    assert 25000.0 < mine["E"] < 70000.0 and 0.19 < mine["nu"] < 0.21
