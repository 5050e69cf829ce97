"""FreeCAD + Part geometry of a mesostructure (no GUI): inclusion solids, box or cylinder, matrix, conforming FEM
compound."""

from .solids import (  # noqa: F401
    CYLINDER_BOUNDARIES, GeometryError, MesoGeometry, boundary_names, build_geometry, cylinder_boundary_names,
    inclusion_matrix, make_box, make_cylinder, make_inclusion, make_specimen_solid, periodic_copies,
    shared_face_count, specimen_boundary_names, sub_shapes, unit_sphere,
)
