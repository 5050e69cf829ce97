"""The elastic solve of a MesoPack mesh without CalculiX: the system :func:`..fem.elastic.write_inp` writes, solved
in memory, with the same results as :func:`..fem.elastic.solve`.

Stages (each timed in ``"times"``; ``progress`` and ``cancel`` are polled between them and between load cases):

1. ``assembly``: the global stiffness K (CalculiX's C3D4 / C3D10 elements, :mod:`.element`), vectorised over
   chunks of elements into a CSR matrix; the constraints as a sparse transformation ``u = T r + g`` (prescribed
   displacements and periodic ties eliminated, not penalised; ``g`` one column per load case); the reduced
   matrix ``A = T^T K T`` (degrees of freedom that a node keeps although they are prescribed, as the base's
   ``uz`` under uniaxial load, get a unit row so that every node keeps its block of three) and the right-hand
   sides ``-T^T K g``.
2. ``setup``: one factorisation or preconditioner for all load cases (:mod:`.engines`), after a memory estimate.
3. ``solve``: the load cases.
4. ``results``: ``u = T r + g``, the nodal forces ``K u`` (CalculiX's RF), the homogenised stresses and moduli
   exactly as :func:`..fem.elastic.solve` derives them, and the element and phase averages of the integration-
   point stresses and strains.
"""

from __future__ import annotations

import time

import numpy as np

from ..fem.elastic import (VOIGT, ElasticError, _phase_averages, _set_name, check_specimen_bc, specimen_faces,
                           uniaxial_moduli, uniaxial_supports)
from . import element as el
from . import engines as en

__all__ = ["FEError", "solve", "assemble", "constraints", "memory_limit_mb", "MEMORY_SHARE"]


class FEError(ElasticError):
    """The elastic solve could not be set up or failed (one line naming the reason). A subclass of
    :class:`..fem.elastic.ElasticError`, so that callers of either solver catch one exception."""


#: default memory limit: this share of the memory available when the solve starts (Linux)
MEMORY_SHARE = 0.9
#: elements per assembly chunk are chosen so that a chunk's element matrices and indices take about this
CHUNK_BYTES = 96 * 2 ** 20
#: "auto" uses PETSc's direct engine (MUMPS) up to this many unknowns, the multigrid above (the two-grid engine on
#: second-order meshes, GAMG on linear ones; MUMPS was 2 to 3 times faster than GAMG for six load cases at 59,000
#: and 111,000 unknowns, bench/bench_fe.py; its memory grows faster: 8.8 GB for the 30 mm RVE's 389,181)
DIRECT_UP_TO = 300_000
#: scipy's direct engine (SuperLU) up to this many unknowns, its conjugate gradients above (SuperLU took 8 s for
#: 26,868 unknowns where CG took 4 s for six load cases, and it grows faster)
SCIPY_DIRECT_UP_TO = 10_000
#: with one load case (uniaxial) the multigrid is faster than MUMPS above this many unknowns (73,308 unknowns:
#: GAMG 4.9 s, MUMPS 8.7 s, bench/bench_fe.py --bc uniaxial)
DIRECT_UP_TO_ONE_CASE = 30_000


def memory_limit_mb(limit=None):
    """The memory limit in MB: ``limit`` if given (0 = none, returns None), else MEMORY_SHARE of MemAvailable
    (None where /proc/meminfo cannot be read)."""
    if limit is not None:
        limit = float(limit)
        return limit if limit > 0 else None
    try:
        with open("/proc/meminfo") as f:
            info = {ln.split(":")[0]: ln.split()[1] for ln in f if ":" in ln}
        return MEMORY_SHARE * int(info["MemAvailable"]) / 1024.0
    except (OSError, KeyError, ValueError, IndexError):
        return None


def _chunks(m, nn):
    per = max(256, int(CHUNK_BYTES // ((3 * nn) ** 2 * 24)))
    return [(k, min(k + per, m)) for k in range(0, m, per)]


def assemble(nodes, tets, lam, mu, check=None):
    """The global stiffness matrix (3 n, 3 n) CSR of the elements ``tets`` (Gmsh's order, 4 or 10 nodes) with
    Lame constants ``lam``, ``mu`` per element. ``check()`` is called between chunks (may raise)."""
    from scipy.sparse import coo_matrix
    conn = el.to_ccx(tets)
    n, (m, nn) = len(nodes), conn.shape
    ndof = 3 * n
    itype = np.int32 if ndof < 2 ** 31 - 1 else np.int64
    K = None
    for a, b in _chunks(m, nn):
        if check is not None:
            check()
        G, w = el.gradients(nodes, conn[a:b])
        Ke = el.stiffness(G, w, lam[a:b], mu[a:b])
        dofs = (3 * conn[a:b, :, None].astype(itype) + np.arange(3, dtype=itype)).reshape(b - a, 3 * nn)
        rows = np.broadcast_to(dofs[:, :, None], Ke.shape).ravel()
        cols = np.broadcast_to(dofs[:, None, :], Ke.shape).ravel()
        Kc = coo_matrix((Ke.ravel(), (rows, cols)), shape=(ndof, ndof)).tocsr()
        del Ke, rows, cols
        K = Kc if K is None else K + Kc
    K.sum_duplicates()
    return K


def _eps(i, j, strain):
    e = np.zeros((3, 3))
    e[i, j] = e[j, i] = strain if i == j else 0.5 * strain  # engineering shear = strain
    return e


def constraints(nodes, tets, origin, size, bc, strain, specimen=None):
    """The constraints of boundary condition ``bc`` as the transformation ``u = T r + g``.

    Returns {"T": (3 n, 3 k) CSR, "g": (3 n, cases), "kept": the k nodes whose displacements are the unknowns
    ``r`` (node-major), "dead": bool (3 k,) the unknowns that are prescribed (their columns of T are zero),
    "faces": :func:`..fem.elastic.specimen_faces`, "boundary": the nodes of all faces, and for "pbc" "ties",
    "interpolated" (see :func:`..core.pbc.periodic_ties`)}. The prescribed values are those of
    :func:`..fem.elastic.write_inp`."""
    from scipy.sparse import coo_matrix
    o, L = np.asarray(origin, float), np.asarray(size, float)
    n = len(nodes)
    faces = specimen_faces(nodes, o, L, specimen)
    boundary = np.unique(np.concatenate(list(faces.values())))
    out = {"faces": faces, "boundary": boundary}
    if bc == "uniaxial":
        kept = np.arange(n)
        g = np.zeros((3 * n, 1))
        dead = np.zeros(3 * n, bool)
        z0 = faces["z0"]
        a, b = uniaxial_supports(nodes, faces, o, L, specimen)
        dead[3 * z0 + 2] = True
        dead[[3 * a, 3 * a + 1, 3 * b + 1]] = True
        dead[3 * faces["z1"] + 2] = True
        g[3 * faces["z1"] + 2, 0] = strain * L[2]
        live = np.flatnonzero(~dead)
        T = coo_matrix((np.ones(len(live)), (live, live)), shape=(3 * n, 3 * n)).tocsr()
    elif bc == "kubc":
        inner = np.ones(n, bool)
        inner[boundary] = False
        kept = np.flatnonzero(inner)
        x = nodes[boundary] - o - 0.5 * L
        g = np.zeros((3 * n, 6))
        for c, (i, j) in enumerate(VOIGT):
            u = x @ _eps(i, j, strain).T
            for d in range(3):
                g[3 * boundary + d, c] = u[:, d]
        dead = np.zeros(3 * len(kept), bool)
        rows = (3 * kept[:, None] + np.arange(3)).ravel()
        T = coo_matrix((np.ones(len(rows)), (rows, np.arange(len(rows)))), shape=(3 * n, len(rows))).tocsr()
    elif bc == "pbc":
        from ..core.pbc import PeriodicError, periodic_ties
        try:
            r = periodic_ties(nodes, tets, o, L)
        except PeriodicError as e:
            raise FEError(f"periodic boundary conditions: {e}") from None
        c = r["corners"]
        fixed = np.array([c["c0"], c["cx"], c["cy"], c["cz"]])
        tied = np.array([s for s, _, _ in r["ties"]], dtype=np.int64)
        free = np.ones(n, bool)
        free[fixed] = False
        free[tied] = False
        kept = np.flatnonzero(free)
        pos = np.full(n, -1, dtype=np.int64)
        pos[kept] = np.arange(len(kept))
        # prescribed nodal values per load case: c0 fixed, u(c_a) = E . (L_a e_a)
        ucorner = np.zeros((n, 3, 6))
        for k, (i, j) in enumerate(VOIGT):
            e = _eps(i, j, strain)
            for a, key in enumerate(("cx", "cy", "cz")):
                ucorner[c[key], :, k] = e[:, a] * L[a]
        g = np.zeros((3 * n, 6))
        for node in fixed:
            g[3 * node:3 * node + 3] = ucorner[node]
        s_all = np.concatenate([np.full(len(idx), s) for s, idx, _ in r["ties"]]) if len(tied) else np.zeros(0, int)
        m_all = np.concatenate([idx for _, idx, _ in r["ties"]]) if len(tied) else np.zeros(0, int)
        w_all = np.concatenate([w for _, _, w in r["ties"]]) if len(tied) else np.zeros(0)
        if np.any(pos[m_all] < 0) and not np.all(np.isin(m_all[pos[m_all] < 0], fixed)):
            raise FEError("periodic boundary conditions: a tie names a tied node on its right-hand side")
        on_kept = pos[m_all] >= 0
        rows = [(3 * kept[:, None] + np.arange(3)).ravel()]
        cols = [np.arange(3 * len(kept))]
        vals = [np.ones(3 * len(kept))]
        for d in range(3):
            rows.append(3 * s_all[on_kept] + d)
            cols.append(3 * pos[m_all[on_kept]] + d)
            vals.append(w_all[on_kept])
            sel = ~on_kept
            np.add.at(g, 3 * s_all[sel] + d, w_all[sel, None] * ucorner[m_all[sel], d, :])
        T = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(3 * n, 3 * len(kept))).tocsr()
        dead = np.zeros(3 * len(kept), bool)
        out.update(ties=len(r["ties"]), interpolated=int(r["interpolated"]))
    else:
        raise FEError(f"unknown boundary condition {bc!r}: use 'uniaxial', 'kubc' or 'pbc'")
    out.update(T=T, g=g, kept=kept, dead=dead)
    return out


def _near_null(nodes, kept, dead):
    """The six rigid-body modes (3 k, 6) on the kept nodes (zero on the dead unknowns)."""
    x = nodes[kept] - nodes[kept].mean(axis=0)
    k = len(kept)
    R = np.zeros((k, 3, 6))
    for d in range(3):
        R[:, d, d] = 1.0
    R[:, 1, 3], R[:, 2, 3] = -x[:, 2], x[:, 1]
    R[:, 0, 4], R[:, 2, 4] = x[:, 2], -x[:, 0]
    R[:, 0, 5], R[:, 1, 5] = -x[:, 1], x[:, 0]
    R = R.reshape(3 * k, 6)
    R[dead] = 0.0
    return R


def corner_prolongation(tets, n, T, kept):
    """The prolongation (3 k, 3 k_c) CSR of the two-grid engine on a C3D10 mesh (``tets`` in Gmsh's order, ``n``
    nodes): from the reduced unknowns (``u = T r``, ``kept`` nodes) of the corner nodes to all reduced unknowns;
    a corner node keeps its value, a midside node gets the mean of its edge's two corners (the linear element's
    field), the constraints as ``T`` says (a tied corner is its master). None for linear meshes."""
    from scipy.sparse import coo_matrix, identity, kron

    from ..core.tetmesh import EDGES10
    if tets.shape[1] != 10:
        return None
    corner = np.unique(tets[:, :4])
    ends = np.stack([tets[:, list(e)] for e in EDGES10], axis=1).reshape(-1, 2)
    mid, first = np.unique(tets[:, 4:].ravel(), return_index=True)
    ends = ends[first]
    rows = np.concatenate([corner, mid, mid])
    cols = np.concatenate([corner, ends[:, 0], ends[:, 1]])
    vals = np.concatenate([np.ones(len(corner)), np.full(2 * len(mid), 0.5)])
    Pn = kron(coo_matrix((vals, (rows, cols)), shape=(n, n)), identity(3), format="csr")
    is_corner = np.zeros(n, bool)
    is_corner[corner] = True
    pos = np.full(n, -1, dtype=np.int64)
    pos[kept] = np.arange(len(kept))
    coarse = (3 * pos[kept[is_corner[kept]]][:, None] + np.arange(3)).ravel()
    kept_dofs = (3 * kept[:, None] + np.arange(3)).ravel()
    P = (Pn @ T.tocsc()[:, coarse]).tocsr()[kept_dofs]
    P.eliminate_zeros()
    return P.tocsr()


def _mb(x):
    return f"{x:,.0f}" if x >= 10 else f"{x:.2g}"


def _choose(engine, n, nnz, limit, warnings, cases=6, quadratic=True):
    """The engine to use and its memory estimate (MB); raises FEError when it would exceed ``limit``."""
    have = en.available()
    scipy_pick = "scipy-direct" if n <= SCIPY_DIRECT_UP_TO else "scipy-cg"
    if engine == "auto":
        if "petsc-mumps" in have:
            direct, iterative = "petsc-mumps", "petsc-pmg" if quadratic else "petsc-gamg"
            pick = direct if n <= (DIRECT_UP_TO if cases > 1 else DIRECT_UP_TO_ONE_CASE) else iterative
        else:
            direct, iterative = "scipy-direct", "petsc-gamg" if "petsc-gamg" in have else "scipy-cg"
            pick = scipy_pick
        need = en.estimate_mb(pick, n, nnz)
        if pick == direct and limit and need > limit:
            warnings.append(f"the direct solve would need about {_mb(need)} MB (limit {_mb(limit)} MB): "
                            f"solved with the iterative engine {iterative}")
            pick = iterative
            need = en.estimate_mb(pick, n, nnz)
    else:
        pick = {"scipy": scipy_pick, "petsc": "petsc-mumps" if "petsc-mumps" in have else "petsc-gamg"}.get(
            engine, engine)
        if pick not in en.ENGINES:
            raise FEError(f"unknown engine {engine!r}: use 'auto', 'scipy', 'petsc' or one of {', '.join(en.ENGINES)}")
        if pick not in have:
            raise FEError(f"the engine {pick} is not available here (petsc4py with MUMPS: Debian's python3-petsc4py)")
        need = en.estimate_mb(pick, n, nnz)
    if limit and need > limit:
        hint = "a coarser mesh" if pick in ("scipy-cg", "petsc-gamg", "petsc-pmg") else \
            "a coarser mesh or an iterative engine (engine='petsc-gamg' or 'scipy-cg')"
        raise FEError(f"the {pick} solve of {n:,} unknowns would need about {_mb(need)} MB, more than the memory "
                      f"limit of {_mb(limit)} MB: use {hint}")
    return pick, need


def solve(arrays, materials, origin, size, bc="kubc", strain=1e-4, engine="auto", progress=None, cancel=None,
          memory_limit=None, phase_averages=True, displacements=False, fields=False, specimen=None):
    """Solve the elastic analysis ``bc`` ("uniaxial", "kubc" or "pbc") of the mesh arrays (see
    :func:`..fem.gmshpatch.mesh_arrays`) with the phase ``materials`` {group name: (E MPa, nu)}.

    Returns the keys of :func:`..fem.elastic.solve`: "E", "nu", "C" (6 x 6 list, Voigt order, or None for
    uniaxial), "isotropic" (kubc, pbc), "stresses" (per load case, Voigt, MPa), "element_fields" and "phases"
    (with ``phase_averages``), "solver", "bc", "strain", "times" ("assembly", "setup", "solve", "results",
    "total"), "warnings" if any; also "engine", "unknowns", "memory_estimate_mb", "memory_limit_mb" and the
    engine's "solver_info" (iterations, factor size); with ``displacements`` "displacements" (cases, n, 3), the
    nodal displacements of every load case. ``specimen``: the mesostructure's specimen dict; a cylinder
    (``{"shape": "cylinder", "diameter", "height"}``) is tested with ``bc="uniaxial"`` only (:func:`constraints`).
    ``engine``: "auto" (the fastest that fits in memory: MUMPS, else the two-grid engine on second-order meshes and
    GAMG on linear ones; without petsc4py SuperLU for small
    systems, else scipy's CG), "scipy" (SuperLU or CG by size), "petsc" (MUMPS), or one of
    :data:`.engines.ENGINES`. ``progress(done 0..1, message)``, ``cancel() -> bool`` (raises FEError
    "cancelled"). ``memory_limit``: MB (default :data:`MEMORY_SHARE` of the memory available; 0 = none)."""
    t_start = time.perf_counter()
    tags, nodes, tets, phys, names = (arrays[k] for k in ("tags", "nodes", "tets", "phys", "names"))
    nodes = np.asarray(nodes, float)
    tets = np.asarray(tets, dtype=np.int64)
    phys = np.asarray(phys)
    if bc not in ("uniaxial", "kubc", "pbc"):
        raise FEError(f"unknown boundary condition {bc!r}: use 'uniaxial', 'kubc' or 'pbc'")
    try:
        check_specimen_bc(specimen, bc)
    except ElasticError as e:
        raise FEError(str(e)) from None
    if tets.ndim != 2 or tets.shape[1] not in (4, 10) or not len(tets):
        raise FEError(f"tetrahedra of 4 or 10 nodes expected, got an array of shape {tets.shape}")
    labels = np.unique(phys)
    lam = np.empty(len(tets))
    mu = np.empty(len(tets))
    set_names = []
    set_of = np.empty(len(tets), dtype=np.int64)
    for k, lab in enumerate(labels):
        name = names.get(int(lab), f"PHASE{int(lab)}")
        if name not in materials:
            raise FEError(f"no material for the mesh group {name}")
        E, nu = (float(v) for v in materials[name])
        sel = phys == lab
        lam[sel], mu[sel] = el.lame(E, nu)
        set_of[sel] = k
        set_names.append(_set_name(name))
    warnings = []
    times = {}

    def check(done, message):
        if cancel is not None and cancel():
            raise FEError("cancelled")
        if progress is not None:
            progress(done, message)

    check(0.0, "assembling the stiffness matrix")
    t = time.perf_counter()
    try:
        K = assemble(nodes, tets, lam, mu, check=lambda: check(0.0, "assembling the stiffness matrix"))
    except ValueError as e:
        raise FEError(f"the mesh: {e}") from None
    con = constraints(nodes, tets, origin, size, bc, strain, specimen)
    T, g, dead = con["T"], con["g"], con["dead"]
    KT = K @ T
    A = (T.T @ KT).tocsr()
    if dead.any():
        from scipy.sparse import diags
        A = A + diags(np.where(dead, K.diagonal().mean(), 0.0))
    A.sum_duplicates()
    A.eliminate_zeros()
    B = -(T.T @ (K @ g))
    times["assembly"] = time.perf_counter() - t

    limit = memory_limit_mb(memory_limit)
    pick, need = _choose(engine, A.shape[0], A.nnz, limit, warnings, B.shape[1], quadratic=tets.shape[1] == 10)
    check(0.2, f"setting up {pick} for {A.shape[0]:,} unknowns")
    t = time.perf_counter()
    null = _near_null(nodes, con["kept"], dead) if pick in ("petsc-gamg", "petsc-pmg") else None
    prolongation = corner_prolongation(tets, len(nodes), T, con["kept"]) if pick == "petsc-pmg" else None
    try:
        solver = en.make(pick, A, bs=3, null=null, prolongation=prolongation)
    except MemoryError:
        raise FEError(f"out of memory setting up {pick} for {A.shape[0]:,} unknowns: use a coarser mesh or an "
                      "iterative engine (engine='petsc-gamg' or 'scipy-cg')") from None
    except RuntimeError as e:
        raise FEError(str(e)) from None
    times["setup"] = time.perf_counter() - t
    t = time.perf_counter()
    cases = B.shape[1]
    R = np.zeros_like(B)
    for k in range(cases):
        check(0.3 + 0.6 * k / cases, f"{solver.name}: load case {k + 1} of {cases}" if cases > 1 else solver.name)
        try:
            R[:, k:k + 1] = solver.solve(B[:, k:k + 1])
        except RuntimeError as e:
            raise FEError(str(e)) from None
    times["solve"] = time.perf_counter() - t
    check(0.9, "deriving the results")
    t = time.perf_counter()
    U = T @ R + g  # (3 n, cases)
    F = K @ U  # internal nodal forces: CalculiX's RF
    L = np.asarray(size, float)
    o = np.asarray(origin, float)
    res = {"bc": bc, "strain": strain, "times": times, "solver": solver.name, "engine": pick,
           "unknowns": int(A.shape[0]), "memory_estimate_mb": float(need), "memory_limit_mb": limit,
           "solver_info": dict(solver.info)}
    if bc == "pbc":
        res["ties"], res["ties_interpolated"] = con["ties"], con["interpolated"]
        if con["interpolated"]:
            warnings.append(f"{con['interpolated']} of {con['ties']} periodic ties are interpolated (the opposite "
                            "faces' meshes do not match): the stiffness is slightly low; remesh with MesoPackPeriodic "
                            "on")
    faces = con["faces"]
    if bc == "uniaxial":
        fz = float(F[3 * faces["z1"] + 2, 0].sum())
        u = U[:, 0].reshape(-1, 3)
        e_app, nu, sig = uniaxial_moduli(nodes, tets, u, fz, faces, o, L, strain, specimen)
        res.update(E=e_app, nu=nu, C=None, stresses=[[0.0, 0.0, sig, 0.0, 0.0, 0.0]])
    else:
        bnd = con["boundary"]
        x = nodes[bnd] - o - 0.5 * L
        C = np.zeros((6, 6))
        for col in range(6):
            rf = F[:, col].reshape(-1, 3)[bnd]
            sig = rf.T @ x / float(L.prod())
            sig = 0.5 * (sig + sig.T)
            C[:, col] = [sig[i, j] for i, j in VOIGT]
        res["stresses"] = C.T.tolist()
        C /= strain
        C = 0.5 * (C + C.T)
        from ..core.micromech import isotropic_fit
        fit = isotropic_fit(C)
        res.update(E=float(fit["E"]), nu=float(fit["nu"]), C=C.tolist(), isotropic=fit)
    if displacements:
        res["displacements"] = U.T.reshape(U.shape[1], -1, 3).copy()
    if phase_averages or fields:
        check(0.92, "element and nodal fields" if fields else "element fields")
        elements, steps = result_fields(nodes, tets, lam, mu, U, set_of, set_names, tags=tags if fields else None)
        if phase_averages:
            res["element_fields"] = elements
            res["phases"] = _phase_averages(elements)
        if fields:
            res["fields"] = steps
    times["results"] = time.perf_counter() - t
    times["total"] = time.perf_counter() - t_start
    if warnings:
        res["warnings"] = warnings
    check(1.0, "done")
    return res


#: CalculiX's component order of the element output (xx, yy, zz, xy, xz, yz)
_CCX_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


#: C3D10's extrapolation of its 4 integration-point values to the corner nodes: the linear field through the
#: points (the inverse of the points' barycentric coordinates; CalculiX's ``a4`` in extrapolate.f is this matrix
#: rounded to five decimals, 1.92705 / -0.30902, whose rows sum to 0.99999: its nodal values are 1e-5 low)
def _a4():
    from ..fem.fields import _GP10
    # the points' barycentric coordinates (rows: points, columns: corners); the inverse maps point values to corners
    return np.linalg.inv(np.column_stack([1.0 - _GP10.sum(axis=1), _GP10]))


_A4 = _a4()


def _mid10():
    from ..core.tetmesh import EDGES10  # Gmsh's midside nodes' corners; CalculiX's order permutes nodes 8 and 9
    return tuple(EDGES10[el.GMSH_TO_CCX10[k] - 4] for k in range(4, 10))


#: the corners of C3D10's midside nodes 4..9 in CalculiX's order
_MID10 = _mid10()


def element_fields(nodes, tets, lam, mu, U, set_of, set_names):
    """Per load case (column of ``U`` (3 n, cases)) the dict of :func:`..fem.elastic._read_elements`: "ids"
    (1-based), "set", "sets", "volume" (the quadrature volume), "stress" and "strain" (m, 6), the exact volume
    averages of the integration-point values (order xx, yy, zz, xy, xz, yz; tensor shear strains)."""
    return result_fields(nodes, tets, lam, mu, U, set_of, set_names)[0]


def result_fields(nodes, tets, lam, mu, U, set_of, set_names, tags=None):
    """The element fields (:func:`element_fields`) and, with ``tags`` (the node numbers, (n,)), the nodal fields of
    every load case as :func:`..fem.fields.read_frd` reads them from CalculiX's .frd: ``{"time", "nodes" (the numbers of
    the nodes that elements use), "U" (n, 3), "S", "E" (n, 6, order xx, yy, zz, xy, xz, yz; tensor shear strains),
    in node-number order}``, made the way CalculiX makes them (extrapolate.f): each element's integration-point
    values extrapolated to its corners (C3D10: the linear field through them, :data:`_A4`; C3D4: the constant
    value), its midside nodes the mean of their corners, and each node the plain mean over the elements that hold it
    (across phases, as CalculiX does). Returns ``(element fields, nodal fields or None)``; one pass over the
    elements."""
    conn = el.to_ccx(tets)
    m, nn = conn.shape
    n = len(nodes)
    cases = U.shape[1]
    vol = np.empty(m)
    stress = np.empty((cases, m, 6))
    strain = np.empty((cases, m, 6))
    nodal = tags is not None
    if nodal:
        count = np.bincount(conn.ravel(), minlength=n).astype(float)
        acc = np.zeros((cases, 2, 6, n))  # stress, strain sums at the nodes
    I, J = (np.array(p) for p in zip(*_CCX_PAIRS))
    for a, b in _chunks(m, nn):
        idx = conn[a:b].ravel()
        G, w = el.gradients(nodes, conn[a:b])
        v = w.sum(axis=1)
        vol[a:b] = v
        for c in range(cases):
            ue = U[:, c].reshape(-1, 3)[conn[a:b]]
            eps = el.ip_strains(G, ue)
            tr = np.trace(eps, axis1=2, axis2=3)
            sig = 2.0 * mu[a:b, None, None, None] * eps
            for d in range(3):
                sig[:, :, d, d] += lam[a:b, None] * tr
            eps6, sig6 = eps[:, :, I, J], sig[:, :, I, J]  # (m, n_ip, 6)
            strain[c, a:b] = np.einsum("mg,mgk->mk", w, eps6) / v[:, None]
            stress[c, a:b] = np.einsum("mg,mgk->mk", w, sig6) / v[:, None]
            if not nodal:
                continue
            for q, vals in enumerate((sig6, eps6)):
                if nn == 10:
                    corner = np.einsum("jl,mlk->mjk", _A4, vals)  # (m, 4, 6)
                    mid = np.stack([0.5 * (corner[:, i] + corner[:, j]) for i, j in _MID10], axis=1)
                    at = np.concatenate([corner, mid], axis=1)  # (m, 10, 6) in CalculiX's node order
                else:
                    at = np.repeat(vals, 4, axis=1)  # one integration point: constant
                for k in range(6):
                    acc[c, q, k] += np.bincount(idx, weights=at[:, :, k].ravel(), minlength=n)
    ids = np.arange(1, m + 1)
    elements = [{"ids": ids, "set": set_of, "sets": list(set_names), "volume": vol, "stress": stress[c],
                 "strain": strain[c]} for c in range(cases)]
    if not nodal:
        return elements, None
    tags = np.asarray(tags)
    used = np.flatnonzero(count > 0)
    used = used[np.argsort(tags[used], kind="stable")]  # by node number, as the .frd lists them
    steps = []
    for c in range(cases):
        s, e = (acc[c, q][:, used] / count[used] for q in (0, 1))
        steps.append({"time": float(c + 1), "nodes": tags[used], "U": U[:, c].reshape(-1, 3)[used], "S": s.T.copy(),
                      "E": e.T.copy()})
    return elements, steps
