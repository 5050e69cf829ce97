"""FreeCAD + Part geometry of a mesostructure (no GUI): inclusion solids, box, matrix, conforming FEM compound."""

from .solids import (  # noqa: F401
    GeometryError, MesoGeometry, boundary_names, build_geometry, inclusion_matrix, make_box, make_inclusion,
    periodic_copies, shared_face_count, sub_shapes, unit_sphere,
)
