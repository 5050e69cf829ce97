"""Linear solvers for the reduced (symmetric positive definite) elastic system, one set-up for all load cases.

* ``scipy-direct``: SuperLU (``scipy.sparse.linalg.splu``) in symmetric mode with a minimum-degree ordering of
  ``A + A^T``, or CHOLMOD (scikit-sparse) when it is importable.
* ``scipy-cg``: scipy's conjugate gradients with a 3 x 3 block Jacobi preconditioner (the nodes' blocks).
* ``petsc-mumps``: PETSc's Cholesky factorisation by MUMPS (petsc4py).
* ``petsc-gamg``: PETSc's conjugate gradients preconditioned by smoothed-aggregation algebraic multigrid
  (GAMG) with the six rigid-body modes as near-null space.
* ``petsc-pmg``: for second-order meshes, PETSc's conjugate gradients preconditioned by a two-grid cycle: Chebyshev
  (Jacobi) smoothing on the C3D10 system and an exact solve (MUMPS, else GAMG) of its Galerkin projection on the
  corner nodes (the linear elements' space: midside values the mean of their corners). On the 30 mm RVE's
  389,181 unknowns (PBC) 27 iterations of 0.58 s to 1e-8 where GAMG took 106 of 0.25 s. On linear meshes the same
  as ``petsc-gamg``.

Every engine is a class whose constructor does the set-up (factorisation or preconditioner) and whose
``solve(B)`` solves for the columns of ``B``; :func:`available` names the importable ones, :func:`estimate_mb`
the peak memory of a solve (measured models, see ``bench/bench_fe.py``).
"""

from __future__ import annotations

import glob
import os
import sys

import numpy as np

__all__ = ["ENGINES", "available", "estimate_mb", "make", "petsc"]

ENGINES = ("scipy-direct", "scipy-cg", "petsc-mumps", "petsc-gamg", "petsc-pmg")
#: relative residual at which the iterative engines stop (the direct ones reach ~1e-14)
RTOL = 1e-10

_PETSC = []


def petsc():
    """petsc4py's PETSc module, initialised, or None. Debian's python3-petsc4py finds its files through
    ``PETSC_DIR`` or the ``/usr/lib/petsc`` link of the petsc-dev package; without either the real-valued build
    under ``/usr/lib/petscdir`` is used."""
    if _PETSC:
        return _PETSC[0]
    mod = None
    try:
        import petsc4py
    except ImportError:
        found = sorted(glob.glob("/usr/lib/petscdir/petsc*/*-real/lib/python3/dist-packages"))
        if found:
            sys.path.append(found[-1])
            os.environ.setdefault("PETSC_DIR", os.path.dirname(os.path.dirname(os.path.dirname(found[-1]))))
        try:
            import petsc4py
        except ImportError:
            petsc4py = None
    if petsc4py is not None:
        try:
            petsc4py.init([])
            from petsc4py import PETSc
            mod = PETSc
        except Exception:  # noqa: BLE001 - a broken install is "not available"
            mod = None
    _PETSC.append(mod)
    return mod


def _cholmod():
    try:
        from sksparse.cholmod import cholesky
    except ImportError:
        return None
    return cholesky


def available():
    """The engines that can run here, in :data:`ENGINES` order."""
    out = ["scipy-direct", "scipy-cg"]
    P = petsc()
    if P is not None:
        if P.Sys.hasExternalPackage("mumps"):
            out.append("petsc-mumps")
        out += ["petsc-gamg", "petsc-pmg"]
    return out


def estimate_mb(engine, n, nnz):
    """Peak memory (MB) of a solve with engine ``engine`` for ``n`` unknowns and ``nnz`` stored entries of the
    reduced matrix (both triangles): the matrices (K, K T, A), the assembly's chunk and the results, plus the
    engine's own. The direct engines' factors grow like ``n^(4/3)`` on 3D meshes; the constants are fitted to
    measurements on MesoPack's tet10 meshes (bench/bench_fe.py: MUMPS 850 MB peak for 58,830 unknowns, 1,690 MB
    for 110,595) with a margin of about 1.3."""
    base = 100.0 + 64.0 * nnz / 2 ** 20
    if engine == "scipy-direct":  # SuperLU, minimum degree: 26 M entries in L + U for 26,868 unknowns
        return base + 1.5 * 400.0 * n ** (4.0 / 3.0) / 2 ** 20
    if engine == "petsc-mumps":
        return base + 1.3 * 210.0 * n ** (4.0 / 3.0) / 2 ** 20
    if engine == "petsc-gamg":  # the multigrid hierarchy and PETSc's copy of the matrix
        return base + 24.0 * nnz / 2 ** 20
    if engine == "petsc-pmg":  # PETSc's copy, the prolongation, the corner-node system and its factor
        return base + 20.0 * nnz / 2 ** 20 + 1.3 * 210.0 * (n / 8.0) ** (4.0 / 3.0) / 2 ** 20
    return base + 8.0 * n * 12 / 2 ** 20  # scipy-cg: a few vectors and the block inverses


class ScipyDirect:
    """SuperLU (or CHOLMOD) factorisation of the matrix."""

    def __init__(self, A, bs=3, null=None):
        chol = _cholmod()
        if chol is not None:
            self.name = "scipy-direct (CHOLMOD)"
            self._f = chol(A.tocsc())
            self._solve = self._f
        else:
            from scipy.sparse.linalg import splu
            self.name = "scipy-direct (SuperLU)"
            self._f = splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
            self._solve = self._f.solve
        self.info = {}
        if hasattr(self._f, "L"):
            self.info["factor_nnz"] = int(self._f.L.nnz + self._f.U.nnz)

    def solve(self, B):
        return np.asarray(self._solve(np.asarray(B, float)))


class ScipyCG:
    """Conjugate gradients with the inverse 3 x 3 diagonal blocks as preconditioner."""

    def __init__(self, A, bs=3, null=None):
        from scipy.sparse import bsr_matrix, csr_matrix
        self.name = "scipy-cg (block Jacobi)"
        self.A = csr_matrix(A)
        n = A.shape[0]
        nb = n // bs
        d = np.zeros((nb, bs, bs))
        C = self.A.tocoo()
        sel = C.row // bs == C.col // bs
        d[C.row[sel] // bs, C.row[sel] % bs, C.col[sel] % bs] = C.data[sel]
        self.M = bsr_matrix((np.linalg.inv(d), np.arange(nb), np.arange(nb + 1)), shape=A.shape).tocsr()
        self.info = {"iterations": []}

    def solve(self, B):
        from scipy.sparse.linalg import cg
        B = np.asarray(B, float)
        X = np.zeros_like(B)
        for k in range(B.shape[1]):
            b = B[:, k]
            if not np.any(b):
                continue
            count = [0]

            def cb(_x, count=count):
                count[0] += 1
            try:
                x, info = cg(self.A, b, rtol=RTOL, atol=0.0, M=self.M, maxiter=20 * len(b), callback=cb)
            except TypeError:  # scipy < 1.12: tol
                x, info = cg(self.A, b, tol=RTOL, atol=0.0, M=self.M, maxiter=20 * len(b), callback=cb)
            if info != 0:
                raise RuntimeError(f"scipy's conjugate gradients did not converge (info {info})")
            self.info["iterations"].append(count[0])
            X[:, k] = x
        return X


def comm():
    """PETSc's communicator of a solve: all processes when this one runs under MPI with others (``mpirun -n N``:
    every process assembles the whole system, each gives PETSc its block of rows, and every process gets the whole
    solution back), else this process alone."""
    P = petsc()
    return P.COMM_WORLD if P.COMM_WORLD.getSize() > 1 else P.COMM_SELF


def _rows(n, bs, c):
    """This process' rows [r0, r1) of an n-row matrix split in blocks of ``bs`` rows over the communicator ``c``."""
    size, rank = c.getSize(), c.getRank()
    nb = n // bs
    per = [nb // size + (1 if r < nb % size else 0) for r in range(size)]
    r0 = bs * sum(per[:rank])
    return r0, r0 + bs * per[rank]


def _petsc_mat(P, A, bs, c=None, cols=None, spd=True):
    """``A`` (scipy) as a PETSc matrix on communicator ``c`` (default: this process): this process' rows; ``cols``:
    the local column count (default: the local row count, a square matrix's layout)."""
    c = c or P.COMM_SELF
    A = A.tocsr()
    A.sort_indices()
    r0, r1 = _rows(A.shape[0], bs, c)
    if c.getSize() > 1:
        ip = A.indptr[r0:r1 + 1]
        local = (ip - ip[0], A.indices[ip[0]:ip[-1]], A.data[ip[0]:ip[-1]])
    else:
        local = (A.indptr, A.indices, A.data)
    lc = (r1 - r0) if cols is None else cols
    M = P.Mat().createAIJ(size=((r1 - r0, A.shape[0]), (lc, A.shape[1])), bsize=bs if cols is None else 1,
                          csr=(local[0].astype(P.IntType), local[1].astype(P.IntType), local[2]), comm=c)
    if spd:
        M.setOption(P.Mat.Option.SPD, True)
    M.assemble()
    return M


class _Petsc:
    def __init__(self, A, bs=3, null=None, prolongation=None):
        P = petsc()
        if P is None:
            raise RuntimeError("petsc4py is not installed (Debian: apt-get install python3-petsc4py)")
        self.P = P
        self._A = A
        self.comm = comm()
        self.bs = bs if A.shape[0] % bs == 0 else 1
        self.rows = _rows(A.shape[0], self.bs, self.comm)
        self.M = _petsc_mat(P, A, self.bs, self.comm)
        self.ksp = P.KSP().create(comm=self.comm)
        self.ksp.setOperators(self.M)
        self.info = {}
        self.prolongation = prolongation
        self.setup(null)
        self.ksp.setUp()
        self._A = None

    def solve(self, B):
        B = np.asarray(B, float)
        X = np.zeros_like(B)
        x, b = self.M.createVecs()
        r0, r1 = self.rows
        gather = None
        if self.comm.getSize() > 1:
            gather, whole = self.P.Scatter.toAll(x)
        for k in range(B.shape[1]):
            if not np.any(B[:, k]):
                continue
            b.setArray(B[r0:r1, k])
            x.set(0.0)
            self.ksp.solve(b, x)
            if self.ksp.getConvergedReason() <= 0:
                raise RuntimeError(f"PETSc's {self.name} did not converge (reason {self.ksp.getConvergedReason()})")
            self.info.setdefault("iterations", []).append(int(self.ksp.getIterationNumber()))
            if gather is None:
                X[:, k] = x.getArray()
            else:
                gather.scatter(x, whole, addv=self.P.InsertMode.INSERT, mode=self.P.ScatterMode.FORWARD)
                X[:, k] = whole.getArray()
        return X


class PetscMumps(_Petsc):
    """MUMPS Cholesky factorisation through PETSc."""

    name = "petsc-mumps (Cholesky)"

    def setup(self, null):
        self.ksp.setType("preonly")
        pc = self.ksp.getPC()
        pc.setType("cholesky")
        pc.setFactorSolverType("mumps")


class PetscGamg(_Petsc):
    """CG with PETSc's smoothed-aggregation multigrid and the rigid-body modes as near-null space."""

    name = "petsc-gamg (CG)"

    def setup(self, null):
        P = self.P
        self.ksp.setType("cg")
        self.ksp.setTolerances(rtol=RTOL, atol=0.0, max_it=5000)
        pc = self.ksp.getPC()
        pc.setType("gamg")
        # plain aggregation (no prolongator smoothing), no graph threshold: the set-up in a fifth of the time of
        # the defaults (smoothed aggregation) for about as many iterations, measured on MesoPack's tet10 meshes
        prefix = "mesopack_fe_"
        self.ksp.setOptionsPrefix(prefix)
        opts = P.Options()
        settings = {"pc_gamg_type": "agg", "pc_gamg_agg_nsmooths": 0, "pc_gamg_threshold": -1.0,
                    "mg_levels_ksp_type": "chebyshev", "mg_levels_pc_type": "jacobi"}
        for k, v in settings.items():
            opts[prefix + k] = v
        pc.setFromOptions()
        for k in settings:
            del opts[prefix + k]
        if null is not None:  # PETSc wants an orthonormal basis
            vecs = []
            r0, r1 = self.rows
            for col in np.linalg.qr(null)[0].T:
                v = self.M.createVecLeft()
                v.setArray(col[r0:r1])
                vecs.append(v)
            self.M.setNearNullSpace(P.NullSpace().create(vectors=vecs))


class PetscPmg(PetscGamg):
    """CG with a two-grid cycle: Chebyshev/Jacobi smoothing, the corner-node (linear) system solved exactly."""
    name = "petsc-pmg (CG, two-grid C3D10/C3D4)"

    def setup(self, null):
        Pm = self.prolongation
        if Pm is None:  # a linear mesh: no coarser space of its own
            self.name = PetscGamg.name
            return PetscGamg.setup(self, null)
        P = self.P
        from scipy.sparse import diags
        A = self._A
        Ac = (Pm.T @ (A @ Pm)).tocsr()
        d = Ac.diagonal()
        if np.any(d == 0):  # unknowns the constraints took (their rows of the prolongation are zero)
            Ac = (Ac + diags(np.where(d == 0, np.abs(d).mean() or 1.0, 0.0))).tocsr()
        self.info["coarse_unknowns"] = int(Ac.shape[0])
        cbs = 3 if Ac.shape[0] % 3 == 0 else 1
        self._Mc = _petsc_mat(P, Ac, cbs, self.comm)
        c0, c1 = _rows(Ac.shape[0], cbs, self.comm)
        self._Pp = _petsc_mat(P, Pm, self.bs, self.comm, cols=c1 - c0, spd=False)
        self.ksp.setType("cg")
        self.ksp.setTolerances(rtol=RTOL, atol=0.0, max_it=2000)
        pc = self.ksp.getPC()
        pc.setType("mg")
        pc.setMGLevels(2)
        pc.setMGType(P.PC.MGType.MULTIPLICATIVE)
        pc.setMGInterpolation(1, self._Pp)
        prefix = "mesopack_pmg_"
        self.ksp.setOptionsPrefix(prefix)
        opts = P.Options()
        settings = {"mg_levels_ksp_type": "chebyshev", "mg_levels_pc_type": "jacobi", "mg_levels_ksp_max_it": 3,
                    "mg_levels_ksp_chebyshev_esteig": "0,0.1,0,1.1"}
        for k, v in settings.items():
            opts[prefix + k] = v
        self.ksp.setFromOptions()
        for k in settings:
            del opts[prefix + k]
        coarse = pc.getMGCoarseSolve()
        coarse.setOperators(self._Mc)
        coarse.setType("preonly")
        cpc = coarse.getPC()
        if P.Sys.hasExternalPackage("mumps"):
            cpc.setType("cholesky")
            cpc.setFactorSolverType("mumps")
        else:
            cpc.setType("gamg")


_CLASSES = {"scipy-direct": ScipyDirect, "scipy-cg": ScipyCG, "petsc-mumps": PetscMumps, "petsc-gamg": PetscGamg,
            "petsc-pmg": PetscPmg}


def make(engine, A, bs=3, null=None, prolongation=None):
    """Set up engine ``engine`` (one of :data:`ENGINES`) for the matrix ``A`` (scipy sparse, SPD);
    ``null``: the near-null space (n, 6) for the multigrid engines; ``prolongation``: for ``petsc-pmg``, the
    (n, n_c) map from the coarse (corner-node) unknowns to all (None: a linear mesh)."""
    if engine in ("scipy-direct", "scipy-cg"):
        return _CLASSES[engine](A, bs=bs, null=null)
    return _CLASSES[engine](A, bs=bs, null=null, prolongation=prolongation)
