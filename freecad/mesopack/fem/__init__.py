"""FEM helpers: ``make_fem_analysis`` (Analysis, Gmsh mesh, groups, materials, solver) and Gmsh meshing.

Importing this package puts MesoPack's wrappers of FEM's ``GmshTools`` in place for MesoPack mesh objects
(:mod:`.patches`: linear-time references, the repair and the report; each guarded, and off with a preference)
and keeps the named mesh-size setting of MesoPack mesh objects in step with their size properties
(:mod:`.sizing`).
"""

from . import patches as _patches

_patches.install_import_hook()
try:  # the named mesh-size setting follows edits in the property editor (fem.sizing)
    from .sizing import install_observer as _install_observer
    _install_observer()
except Exception:  # noqa: BLE001 - never break an import (e.g. at FreeCAD's start-up)
    pass


def make_fem_analysis(meso_obj, **kw):
    """See :func:`freecad.mesopack.fem.analysis.make_fem_analysis`."""
    from .analysis import make_fem_analysis as _make
    return _make(meso_obj, **kw)


def mesh(analysis_or_mesh, **kw):
    """See :func:`freecad.mesopack.fem.gmsh.mesh`."""
    from .gmsh import mesh as _mesh
    return _mesh(analysis_or_mesh, **kw)
