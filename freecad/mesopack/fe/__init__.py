"""MesoPack's own elastic solve engine (FreeCAD-free: numpy, scipy, optionally petsc4py).

:func:`solve` solves the linear-elastic system that :mod:`..fem.elastic` has CalculiX solve (the same C3D4 /
C3D10 elements, materials and boundary conditions: uniaxial, KUBC, PBC) in memory, with one factorisation for
all load cases, and returns the same result keys as :func:`..fem.elastic.solve`.

* :mod:`.element`: the elements (vectorised numpy),
* :mod:`.static`: assembly, constraint elimination (``u = T r + g``), results,
* :mod:`.engines`: the linear solvers (scipy SuperLU / CG, PETSc MUMPS / GAMG).
"""

from .engines import ENGINES, available
from .static import FEError, assemble, constraints, memory_limit_mb, solve

__all__ = ["solve", "FEError", "assemble", "constraints", "available", "ENGINES", "memory_limit_mb"]
