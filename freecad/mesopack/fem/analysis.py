"""``make_fem_analysis``: a FEM Analysis on the conforming compound of a Mesostructure.

The analysis holds a Gmsh mesh object whose shape is the Mesostructure's FEM compound (``<Name>_FEM``: Solid1 =
matrix, Solid2.. = aggregates), two mesh groups (labels ``Matrix`` and ``Aggregates``, exported as physical
volumes named after the materials), two solid materials (mortar, aggregate) whose references select the
right solids, a CalculiX solver and (``load="uniaxial"``, the default) four FEM displacement constraints for the
uniaxial test, so that FEM's own solver run solves it as it is. When the Mesostructure is rebuilt, the objects
with a ``MesoPackRole`` get references to the new compound and the mesh is emptied (it needs a remesh). Nothing
is fragmented: the compound already shares every interface face, so Gmsh meshes each interface once, node to
node (``CoherenceMesh`` is off, so a non-conforming geometry would show up as duplicate nodes instead of being
hidden).
"""

from __future__ import annotations

import math

import FreeCAD

__all__ = ["make_fem_analysis", "DEFAULT_MORTAR", "DEFAULT_AGGREGATE", "LOADS", "set_mesh_shape", "mesh_shape",
           "default_characteristic_length", "find_analysis", "gmsh_mesh_of", "activate"]

DEFAULT_MORTAR = {"Name": "Mortar", "YoungsModulus": "25000 MPa", "PoissonRatio": "0.2",
                  "Density": "2100 kg/m^3"}
DEFAULT_AGGREGATE = {"Name": "Aggregate", "YoungsModulus": "60000 MPa", "PoissonRatio": "0.25",
                     "Density": "2650 kg/m^3"}

#: the loads ``make_fem_analysis`` can add (None: no constraints)
LOADS = ("uniaxial", None)

#: the uniaxial test as FEM displacement constraints, MesoPack's own boundary conditions
#: (``fem.elastic.write_inp``, ``bc="uniaxial"``): (MesoPackRole, name suffix, label, {axis: value}); an axis not
#: given is free, "top" is ``strain * Lz`` (mm)
_UNIAXIAL = (
    ("load_base", "LoadBase", "Base (z0): uz = 0", {"z": 0.0}),
    ("load_corner_xy", "LoadCornerXY", "Base corner (x0, y0): ux = uy = 0", {"x": 0.0, "y": 0.0}),
    ("load_corner_y", "LoadCornerY", "Base corner (x1, y0): uy = 0", {"y": 0.0}),
    ("load_top", "LoadTop", "Top (z1): uz = {strain:g} x Lz", {"z": "top"}),
)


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
    """The default maximum element size: the smallest size class D_min (mm), at least 1 mm."""
    from .sizing import _smallest_class
    return _smallest_class(meso_obj)


def _meshes_of(analysis):
    return [m for m in analysis.Group
            if m.isDerivedFrom("Fem::FemMeshObject") and hasattr(m, "CharacteristicLengthMax")]


def find_analysis(meso_obj):
    """The analyses whose Gmsh mesh meshes ``meso_obj``'s FEM compound (oldest first)."""
    from ..objects.mesostructure import outputs
    fem = outputs(meso_obj)["fem"]
    return [o for o in meso_obj.Document.Objects if o.isDerivedFrom("Fem::FemAnalysis") and fem is not None
            and any(mesh_shape(m) == fem for m in _meshes_of(o))]


def gmsh_mesh_of(analysis):
    """The (first) Gmsh mesh object of an analysis, or None."""
    found = _meshes_of(analysis)
    return found[0] if found else None


def _role(obj, role):
    if "MesoPackRole" not in obj.PropertiesList:
        obj.addProperty("App::PropertyString", "MesoPackRole", "MesoPack",
                        "What MesoPack keeps this object's references on when its Mesostructure is rebuilt")
        obj.setEditorMode("MesoPackRole", 1)
    obj.MesoPackRole = role


def _uniaxial_supports(meso_obj, fem, strain):
    """[(role, name suffix, label, element names, {axis: value})] of the uniaxial test on the FEM compound
    ``fem``; raises ValueError when its ``Boundaries`` lack a face side or no corner vertex can be found."""
    from ..objects.mesostructure import LOAD_ROLES, load_ref_names
    m = meso_obj.Proxy.mesostructure(meso_obj)
    if m is not None and m.shape != "box":
        raise ValueError(f"{meso_obj.Label}: the uniaxial test (load='uniaxial': box faces z0, z1 and corners c000, "
                         f"c100) is not available for {m.shape} specimens yet: use load=None")
    box = ([float(v) for v in m.origin], [float(v) for v in m.size])
    out = []
    for role, suffix, label, values in _UNIAXIAL:
        names = load_ref_names(fem, role, box)
        if not names:
            raise ValueError(f"{fem.Label} names no {LOAD_ROLES[role]} (property Boundaries): rerun "
                             f"{meso_obj.Label} (obj.Proxy.run(obj))")
        values = {ax: strain * box[1][2] if v == "top" else v for ax, v in values.items()}
        out.append((role, suffix, label.format(strain=strain), names, values))
    return out


def _make_displacement(doc, name, label, fem, names, values):
    """A FEM displacement constraint on ``names`` of ``fem``: each axis in ``values`` held at its value (mm),
    the others free. FreeCAD 0.20 has ``xFix`` besides ``xFree`` (a fixed axis writes "set, 1"); 1.x only
    ``xFree`` and a Quantity ``xDisplacement``."""
    import ObjectsFem
    c = ObjectsFem.makeConstraintDisplacement(doc, name)
    c.Label = label
    c.References = [(fem, tuple(names))]
    for ax in "xyz":
        v = values.get(ax)
        setattr(c, f"{ax}Free", v is None)
        if f"{ax}Fix" in c.PropertiesList:
            setattr(c, f"{ax}Fix", v == 0.0)
        setattr(c, f"{ax}Displacement", float(v or 0.0))
    return c


def _make_support_points(doc, name, fem, supports):
    """The helper the base-corner supports reference: a Part::Feature of one vertex per corner of the FEM compound
    ``fem`` (at the vertices ``supports`` found, :func:`_uniaxial_supports`; after a rebuild
    :func:`..objects.mesostructure.support_points_shape`), linked to it, role "load_points", hidden."""
    import Part

    from ..objects.mesostructure import CORNER_ROLES, SUPPORT_POINTS_ROLE
    names = {role: n for role, _s, _l, n, _v in supports}
    shape = Part.Compound([Part.Vertex(fem.Shape.getElement(names[r][0]).Point) for r in CORNER_ROLES])
    h = doc.addObject("Part::Feature", name)
    h.Label = "Support points (base corners x0 y0, x1 y0)"
    _role(h, SUPPORT_POINTS_ROLE)
    h.addProperty("App::PropertyLink", "MesoPackCompound", "MesoPack",
                  "The FEM compound whose base corners these vertices are (they follow it when it is rebuilt)")
    h.setEditorMode("MesoPackCompound", 1)
    h.MesoPackCompound = fem
    h.Shape = shape
    if FreeCAD.GuiUp and getattr(h, "ViewObject", None) is not None:
        h.ViewObject.Visibility = False
    return h


def _make_solver(doc, name):
    import ObjectsFem
    for factory in ("makeSolverCalculiXCcxTools", "makeSolverCalculixCcxTools", "makeSolverCalculiX",
                    "makeSolverCalculix"):
        f = getattr(ObjectsFem, factory, None)
        if f is not None:
            return f(doc, name)
    return None


def activate(analysis):
    """Make ``analysis`` the active analysis (GUI only; headless there is none)."""
    if not FreeCAD.GuiUp:
        return False
    try:
        import FemGui
        FemGui.setActiveAnalysis(analysis)
        return True
    except Exception as e:  # noqa: BLE001
        FreeCAD.Console.PrintWarning(f"MesoPack: could not make {analysis.Label} active: {e}\n")
        return False


def make_fem_analysis(meso_obj, name=None, size=None, characteristic_length=None, min_length=None, order=None,
                      curvature=None, curved=None, mortar=None, aggregate=None, solver=True, activate_it=True,
                      load="uniaxial", strain=1e-4):
    """Add a FEM Analysis for the Mesostructure ``meso_obj`` (which must have been run).

    Parameters
    ----------
    meso_obj : the Mesostructure document object
    name : str, optional; default ``<meso name>_Analysis``
    size : "coarse" | "default" | "fine" | dict, optional; the mesh-size setting (:mod:`.sizing`), default
        "default"; ``characteristic_length`` (maximum size, mm), ``min_length`` (mm), ``curvature``
        (elements per 2 pi on the aggregate surfaces), ``order`` ("1st" | "2nd") and ``curved`` (curved
        mid-side nodes for "2nd") override it
    mortar, aggregate : dict, optional; FEM material cards updating :data:`DEFAULT_MORTAR` /
        :data:`DEFAULT_AGGREGATE` (``YoungsModulus``, ``PoissonRatio``, ...)
    solver : bool; add a CalculiX solver object (default True)
    activate_it : bool; make the analysis the active one (GUI)
    load : "uniaxial" | None; "uniaxial" (default; boxes only: a cylinder specimen raises ValueError, use None)
        adds FEM displacement constraints with MesoPack's uniaxial
        boundary conditions (those of ``api.solve_elastic(bc="uniaxial")``): the base (z = z0) held in z, the
        base corner (x0, y0, z0) in x and y, the base corner (x1, y0, z0) in y, the top (z = z1) displaced in z
        by ``strain * Lz``, the sides free; FEM's own CalculiX run then solves the test, and its ``.dat`` holds
        the top's total reaction (``*NODE PRINT ... TOTALS=ONLY``): E = Fz / (Lx Ly) / strain. None adds none.
    strain : float; the uniaxial strain (positive: tension), default 1e-4

    Returns
    -------
    the ``Fem::FemAnalysis`` object. Members: the Gmsh mesh ``<name>_Mesh`` (a MesoPack mesh object: FEM's own
    Gmsh mesh with MesoPack's properties) with the mesh groups ``<name>_Mortar_Matrix`` (label "Matrix") and
    ``<name>_Aggregate_Aggregates`` (label "Aggregates"), named after the materials so that FreeCAD's CalculiX
    writer takes each material's elements from its group instead of searching the geometry; the materials
    ``<name>_Mortar`` and ``<name>_Aggregate``; with ``load="uniaxial"`` the displacement constraints
    ``<name>_LoadBase``, ``<name>_LoadCornerXY``, ``<name>_LoadCornerY`` and ``<name>_LoadTop`` (MesoPackRole
    "load_base", "load_corner_xy", "load_corner_y", "load_top"; the top one keeps the strain in
    ``MesoPackStrain``: when the Mesostructure is rebuilt they reference the new compound's faces and corners and
    the top displacement follows its height); the CalculiX solver ``<name>_CalculiX``.
    """
    import ObjectsFem

    from ..objects.mesostructure import CORNER_ROLES, corner_reference, is_mesostructure, outputs, remove_new_objects
    from . import patches
    from .sizing import add_properties, apply_size

    patches.install()
    if not is_mesostructure(meso_obj):
        raise TypeError(f"{getattr(meso_obj, 'Name', meso_obj)!r} is not a MesoPack Mesostructure")
    out = outputs(meso_obj)
    fem = out["fem"]
    if fem is None or fem.Shape.isNull() or fem.Shape.countElement("Solid") < 1:
        raise ValueError(f"{meso_obj.Label} has no FEM compound yet: run it first (obj.Proxy.run(obj))")
    doc = meso_obj.Document
    name = name or f"{meso_obj.Name}_Analysis"
    n_solids = fem.Shape.countElement("Solid")
    agg_names = tuple(f"Solid{k}" for k in range(2, n_solids + 1))
    size_kw = {"characteristic_length": characteristic_length, "min_length": min_length, "order": order,
               "curvature": curvature, "curved": curved}
    from .sizing import resolve
    resolve(size, meso_obj, **size_kw)  # a bad setting fails before the document is touched
    if load not in LOADS:
        raise ValueError(f"unknown load {load!r}: use 'uniaxial' or None")
    supports = []
    if load == "uniaxial":
        try:
            strain = float(strain)
        except (TypeError, ValueError):
            raise ValueError(f"strain must be a number, got {strain!r}") from None
        if not (math.isfinite(strain) and strain != 0.0):
            raise ValueError(f"strain must be a finite number other than 0, got {strain!r}")
        supports = _uniaxial_supports(meso_obj, fem, strain)

    before = {o.Name for o in doc.Objects}
    doc.openTransaction("MesoPack: FEM analysis")
    try:
        analysis = ObjectsFem.makeAnalysis(doc, name)
        name = analysis.Name  # "<name>001" when the name is taken: the members follow it
        mesh = ObjectsFem.makeMeshGmsh(doc, f"{name}_Mesh")
        set_mesh_shape(mesh, fem)
        add_properties(mesh)
        if "CoherenceMesh" in mesh.PropertiesList:
            mesh.CoherenceMesh = False
        if "OptimizeStd" in mesh.PropertiesList:
            mesh.OptimizeStd = True
        if "GroupsOfNodes" in mesh.PropertiesList:
            # element groups only, as FEM's default before 1.1: with node groups too, FreeCAD 1.1 names the
            # element groups "<group>_Volumes" and the .unv and the FemMesh carry a node set per group
            mesh.GroupsOfNodes = False
        mesh.ElementDimension = "3D"
        analysis.addObject(mesh)

        m_mortar = ObjectsFem.makeMaterialSolid(doc, f"{name}_Mortar")
        card = dict(DEFAULT_MORTAR)
        card.update(mortar or {})
        m_mortar.Material = card
        m_mortar.Label = f"{card['Name']} (matrix)"
        m_mortar.References = [(fem, ("Solid1",))]
        _role(m_mortar, "matrix")
        analysis.addObject(m_mortar)
        # mesh groups named "<material Name>_...": FreeCAD's CalculiX writer takes the material's elements from
        # the FemMesh group of that name (meshtools.get_femelement_sets_from_group_data)
        g_mat = ObjectsFem.makeMeshGroup(doc, mesh, False, f"{m_mortar.Name}_Matrix")
        g_mat.Label = "Matrix"
        g_mat.References = [(fem, ("Solid1",))]
        _role(g_mat, "matrix")
        if agg_names:
            m_agg = ObjectsFem.makeMaterialSolid(doc, f"{name}_Aggregate")
            card = dict(DEFAULT_AGGREGATE)
            card.update(aggregate or {})
            m_agg.Material = card
            m_agg.Label = f"{card['Name']} (aggregates)"
            m_agg.References = [(fem, agg_names)]
            _role(m_agg, "aggregates")
            analysis.addObject(m_agg)
            g_agg = ObjectsFem.makeMeshGroup(doc, mesh, False, f"{m_agg.Name}_Aggregates")
            g_agg.Label = "Aggregates"
            g_agg.References = [(fem, agg_names)]
            _role(g_agg, "aggregates")
        helper = _make_support_points(doc, f"{name}_SupportPoints", fem, supports) if supports else None
        for role, suffix, label, names, values in supports:
            if role in CORNER_ROLES:  # on the helper's vertex (objects.mesostructure.CORNER_ROLES: why)
                ref_obj, names = corner_reference(helper, role)
            else:
                ref_obj = fem
            c = _make_displacement(doc, f"{name}_{suffix}", label, ref_obj, names, values)
            _role(c, role)
            if role == "load_top":
                c.addProperty("App::PropertyFloat", "MesoPackStrain", "MesoPack",
                              "The uniaxial strain: when the Mesostructure is rebuilt, MesoPack sets zDisplacement "
                              "to MesoPackStrain times the new height")
                c.setEditorMode("MesoPackStrain", 1)
                c.MesoPackStrain = strain
            analysis.addObject(c)
        if helper is not None:
            analysis.addObject(helper)
        if solver:
            sol = _make_solver(doc, f"{name}_CalculiX")
            if sol is not None:
                analysis.addObject(sol)
        apply_size(mesh, size, meso_obj, **size_kw)
        doc.recompute()
    except BaseException:
        doc.abortTransaction()
        remove_new_objects(doc, before)
        raise
    doc.commitTransaction()
    if activate_it:
        activate(analysis)
    return analysis
