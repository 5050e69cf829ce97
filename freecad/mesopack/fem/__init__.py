"""FEM helpers: ``make_fem_analysis`` (Analysis, Gmsh mesh, groups, materials, solver) and Gmsh meshing.

Importing this package makes FreeCAD's FEM tools resolve references in linear time (:mod:`.fastrefs`).
"""

from . import fastrefs as _fastrefs

_fastrefs.install_import_hook()


def make_fem_analysis(meso_obj, **kw):
    """See :func:`freecad.mesopack.fem.analysis.make_fem_analysis`."""
    from .analysis import make_fem_analysis as _make
    return _make(meso_obj, **kw)


def mesh(analysis_or_mesh, **kw):
    """See :func:`freecad.mesopack.fem.gmsh.mesh`."""
    from .gmsh import mesh as _mesh
    return _mesh(analysis_or_mesh, **kw)
