"""``make_fem_analysis``: a FEM Analysis on the conforming compound of a Mesostructure.

The analysis holds a Gmsh mesh object whose shape is the Mesostructure's FEM compound (``<Name>_FEM``: Solid1 =
matrix, Solid2.. = aggregates), two mesh groups (``Matrix``, ``Aggregates``, exported as physical volumes) and two
solid materials (mortar, aggregate) whose references select the right solids. Nothing is fragmented: the
compound already shares every interface face, so Gmsh meshes each interface once, node to node
(``CoherenceMesh`` is off, so a non-conforming geometry would show up as duplicate nodes instead of being
hidden).
"""

from __future__ import annotations

import FreeCAD

__all__ = ["make_fem_analysis", "DEFAULT_MORTAR", "DEFAULT_AGGREGATE", "set_mesh_shape", "mesh_shape",
           "default_characteristic_length", "find_analysis"]

DEFAULT_MORTAR = {"Name": "Mortar", "YoungsModulus": "25000 MPa", "PoissonRatio": "0.2",
                  "Density": "2100 kg/m^3"}
DEFAULT_AGGREGATE = {"Name": "Aggregate", "YoungsModulus": "60000 MPa", "PoissonRatio": "0.25",
                     "Density": "2650 kg/m^3"}


def set_mesh_shape(mesh, part_obj):
    """Link the shape to mesh: ``.Part`` on FreeCAD 0.20, ``.Shape`` on 1.0+."""
    if "Shape" in mesh.PropertiesList and mesh.getTypeIdOfProperty("Shape") in ("App::PropertyLink",
                                                                                 "App::PropertyLinkGlobal"):
        mesh.Shape = part_obj
    else:
        mesh.Part = part_obj


def mesh_shape(mesh):
    """The object a Gmsh mesh object meshes (0.20 ``.Part``, 1.0+ ``.Shape``)."""
    if "Part" in mesh.PropertiesList:
        return mesh.Part
    return mesh.Shape


def default_characteristic_length(meso_obj):
    """A sensible maximum element size: the smallest size class D_min (mm), at least 1 mm (Example 5.1: 5 mm).
    Gmsh refines by curvature and in the gaps on its own."""
    from ..objects.mesostructure import outputs
    sieves = list(outputs(meso_obj)["aggregates"].keys())
    if not sieves:
        return 5.0
    return max(1.0, min(sieves))


def find_analysis(meso_obj):
    """The analyses whose Gmsh mesh meshes ``meso_obj``'s FEM compound (newest last)."""
    from ..objects.mesostructure import outputs
    fem = outputs(meso_obj)["fem"]
    found = []
    for o in meso_obj.Document.Objects:
        if o.isDerivedFrom("Fem::FemAnalysis"):
            for m in o.Group:
                if m.isDerivedFrom("Fem::FemMeshObject") and hasattr(m, "CharacteristicLengthMax"):
                    if fem is not None and mesh_shape(m) == fem:
                        found.append(o)
                        break
    return found


def _gmsh_mesh_of(analysis):
    for m in analysis.Group:
        if m.isDerivedFrom("Fem::FemMeshObject") and hasattr(m, "CharacteristicLengthMax"):
            return m
    return None


def make_fem_analysis(meso_obj, name=None, characteristic_length=None, min_length=0.0, order="2nd",
                      mortar=None, aggregate=None, curvature=12):
    """Add a FEM Analysis for the Mesostructure ``meso_obj`` (which must have been run).

    Parameters
    ----------
    meso_obj : the Mesostructure document object
    name : str, optional; default ``<meso name>_Analysis``
    characteristic_length : float (mm), optional; Gmsh ``CharacteristicLengthMax`` (default: the smallest
        class, :func:`default_characteristic_length`)
    min_length : float (mm); ``CharacteristicLengthMin``
    order : "1st" | "2nd"; second-order elements get straight (linear) mid-side nodes, so that curving them on
        the inclusion surfaces cannot invert elements in the thin gaps
    mortar, aggregate : dict, optional; FEM material cards updating :data:`DEFAULT_MORTAR` /
        :data:`DEFAULT_AGGREGATE` (``YoungsModulus``, ``PoissonRatio``, ...)
    curvature : int; Gmsh ``MeshSizeFromCurvature`` (elements per 2 pi; 0 = off)

    Returns
    -------
    the ``Fem::FemAnalysis`` object; its members: the Gmsh mesh (``<name>_Mesh``, groups ``Matrix`` and
    ``Aggregates``), ``<name>_Mortar`` and ``<name>_Aggregate`` materials.
    """
    import ObjectsFem

    from ..objects.mesostructure import is_mesostructure, outputs, remove_new_objects

    if not is_mesostructure(meso_obj):
        raise TypeError(f"{getattr(meso_obj, 'Name', meso_obj)!r} is not a MesoPack Mesostructure")
    out = outputs(meso_obj)
    fem = out["fem"]
    if fem is None or fem.Shape.isNull() or len(fem.Shape.Solids) < 1:
        raise ValueError(f"{meso_obj.Label} has no FEM compound yet: run it first (obj.Proxy.run(obj))")
    doc = meso_obj.Document
    name = name or f"{meso_obj.Name}_Analysis"
    n_solids = len(fem.Shape.Solids)
    agg_names = tuple(f"Solid{k}" for k in range(2, n_solids + 1))
    clmax = float(characteristic_length) if characteristic_length else default_characteristic_length(meso_obj)
    if order not in ("1st", "2nd"):
        raise ValueError("order must be '1st' or '2nd'")

    before = {o.Name for o in doc.Objects}
    doc.openTransaction("MesoPack: FEM analysis")
    try:
        analysis = ObjectsFem.makeAnalysis(doc, name)
        name = analysis.Name  # "<name>001" when the name is taken: the members follow it
        mesh = ObjectsFem.makeMeshGmsh(doc, f"{name}_Mesh")
        set_mesh_shape(mesh, fem)
        mesh.CharacteristicLengthMax = clmax
        mesh.CharacteristicLengthMin = float(min_length)
        mesh.ElementOrder = order
        if "SecondOrderLinear" in mesh.PropertiesList:
            mesh.SecondOrderLinear = True
        if "MeshSizeFromCurvature" in mesh.PropertiesList:
            mesh.MeshSizeFromCurvature = int(curvature)
        if "CoherenceMesh" in mesh.PropertiesList:
            mesh.CoherenceMesh = False
        if "OptimizeStd" in mesh.PropertiesList:
            mesh.OptimizeStd = True
        mesh.ElementDimension = "3D"
        analysis.addObject(mesh)

        g_mat = ObjectsFem.makeMeshGroup(doc, mesh, True, f"{name}_GroupMatrix")
        g_mat.Label = "Matrix"
        g_mat.References = [(fem, ("Solid1",))]
        if agg_names:
            g_agg = ObjectsFem.makeMeshGroup(doc, mesh, True, f"{name}_GroupAggregates")
            g_agg.Label = "Aggregates"
            g_agg.References = [(fem, agg_names)]

        m_mortar = ObjectsFem.makeMaterialSolid(doc, f"{name}_Mortar")
        card = dict(DEFAULT_MORTAR)
        card.update(mortar or {})
        m_mortar.Material = card
        m_mortar.Label = f"{card['Name']} (matrix)"
        m_mortar.References = [(fem, ("Solid1",))]
        analysis.addObject(m_mortar)
        if agg_names:
            m_agg = ObjectsFem.makeMaterialSolid(doc, f"{name}_Aggregate")
            card = dict(DEFAULT_AGGREGATE)
            card.update(aggregate or {})
            m_agg.Material = card
            m_agg.Label = f"{card['Name']} (aggregates)"
            m_agg.References = [(fem, agg_names)]
            analysis.addObject(m_agg)
        doc.recompute()
    except BaseException:
        doc.abortTransaction()
        remove_new_objects(doc, before)
        raise
    doc.commitTransaction()
    return analysis
