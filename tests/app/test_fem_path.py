"""The FEM workbench's own path on MesoPack analyses: FreeCAD's GmshTools and CalculiX writer, references
resolved without geometric search, the analysis following a rebuilt mesostructure, the mesh report."""

import json
import os

import numpy as np
import pytest



from freecad.mesopack import api
from freecad.mesopack.core import tetmesh
from freecad.mesopack.fem import fastrefs
from freecad.mesopack.fem.analysis import gmsh_mesh_of, mesh_shape
from freecad.mesopack.fem.gmsh import MeshError, check_references
from freecad.mesopack.fem.gmshpatch import report
from freecad.mesopack.objects.mesostructure import outputs


def test_fast_references_give_freecads_answers(built):
    """Every solid and a sample of faces/edges of the FEM compound: the fast functions return exactly what
    FreeCAD's own geometric search returns."""
    meso, m = built
    fem = outputs(meso)["fem"]
    from femtools import geomtools
    orig_find, orig_get = fastrefs.originals()
    assert geomtools.find_element_in_shape is orig_find and geomtools.get_element is orig_get
    with fastrefs.scoped():  # FEM's module has the fast functions for the time of the scope only
        assert geomtools.find_element_in_shape is fastrefs.find_element_in_shape
        with fastrefs.scoped():
            assert geomtools.get_element is fastrefs.get_element
        assert geomtools.get_element is fastrefs.get_element
    assert geomtools.find_element_in_shape is orig_find and geomtools.get_element is orig_get
    shape = fem.Shape
    names = [f"Solid{k}" for k in range(1, len(shape.Solids) + 1)]
    names += [f"Face{k}" for k in range(1, len(shape.Faces) + 1, 5)] + [f"Edge{k}" for k in (1, 7, 20)]
    names += ["Vertex1", "Vertex5"]
    for name in names:
        fast_el, orig_el = fastrefs.get_element(fem, name), orig_get(fem, name)
        assert fast_el.isSame(orig_el), name
        found = fastrefs.find_element_in_shape(shape, fast_el)
        assert found == name
        if not name.startswith(("Edge", "Vertex")):
            assert orig_find(shape, orig_el) == name
        else:  # FreeCAD compares end points only: it may name an earlier edge with the same ends (a seam)
            other = orig_get(fem, orig_find(shape, orig_el))
            assert [v.Point for v in other.Vertexes] == [v.Point for v in orig_el.Vertexes]
    # a sub-shape of another object that is the same entity (a class compound shares the aggregate solids)
    cls = list(outputs(meso)["aggregates"].values())[0]
    sub = cls.Shape.Solids[0]
    assert fastrefs.find_element_in_shape(shape, sub) == orig_find(shape, sub)
    # a geometric copy is not the same entity: FreeCAD's search still decides
    copy = shape.Solids[3].copy()
    assert fastrefs.find_element_in_shape(shape, copy) == orig_find(shape, copy)
    # out of range: FreeCAD's answer (None) for solids
    assert fastrefs.get_element(fem, f"Solid{len(shape.Solids) + 1}") is None


def test_init_hook_wraps_gmshtools_in_fresh_freecadcmd(tmp_path, fc_run):
    """FreeCAD starts, runs MesoPack's Init.py; the FEM workbench's own import of its Gmsh tools then gets
    MesoPack's wrappers (for MesoPack mesh objects), without any MesoPack import by the user; FEM's geomtools
    functions are FreeCAD's own (replaced only while a MesoPack mesh's references are resolved)."""
    script = tmp_path / "hook.py"
    script.write_text(
        "import sys\n"
        "light = {'freecad.mesopack.fem.patches', 'freecad.mesopack.fem.sizing', 'freecad.mesopack.fem.gmshpatch'}\n"
        "assert not any(k.startswith('freecad.mesopack.fem.') and k not in light "
        "for k in sys.modules), sorted(k for k in sys.modules if 'mesopack' in k)\n"
        "from femtools import geomtools\n"
        "from femmesh import gmshtools\n"
        "assert geomtools.find_element_in_shape.__module__ == 'femtools.geomtools', "
        "geomtools.find_element_in_shape.__module__\n"
        "from freecad.mesopack.fem import patches\n"
        "st = patches.status()\n"
        "assert st and all(v == 'wrapped' for k, v in st.items() if k in gmshtools.GmshTools.__dict__), st\n"
        "assert gmshtools.GmshTools.write_geo._mesopack_original is patches.original('write_geo')\n"
        "print('HOOK_OK')\n")
    r = fc_run(str(script))
    assert r.returncode == 0 and "HOOK_OK" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]


def test_analysis_members(built):
    meso, m = built
    an = api.make_fem_analysis(meso, size="coarse")
    mesh = gmsh_mesh_of(an)
    assert mesh_shape(mesh) == outputs(meso)["fem"]
    kinds = [o.TypeId for o in an.Group]
    assert any("Solver" in t or (hasattr(o, "Proxy") and "Solver" in getattr(o.Proxy, "Type", ""))
               for t, o in zip(kinds, an.Group)), kinds
    mats = {o.MesoPackRole: o for o in an.Group if hasattr(o, "MesoPackRole")}
    groups = {g.MesoPackRole: g for g in mesh.MeshGroupList}
    # groups named "<material Name>_...", which FreeCAD's CalculiX writer looks for
    assert groups["matrix"].Name.startswith(mats["matrix"].Name + "_")
    assert groups["aggregates"].Name.startswith(mats["aggregates"].Name + "_")
    assert mesh.MesoPackSize == "coarse" and mesh.MeshSizeFromCurvature == 6
    assert mesh.ElementOrder == "2nd" and mesh.SecondOrderLinear is False
    assert mesh.MesoPackEstimate == api.estimate_mesh(meso)["elements"] > 0
    with pytest.raises(ValueError, match="unknown mesh size"):
        api.make_fem_analysis(meso, size="huge")
    # the property editor: a named setting applies itself, a hand-edited size makes it "custom"
    mesh.MesoPackSize = "fine"
    assert mesh.MeshSizeFromCurvature == 16 and mesh.MesoPackEstimate > api.estimate_mesh(meso, "coarse")["elements"]
    mesh.MeshSizeFromCurvature = 9
    assert mesh.MesoPackSize == "custom" and mesh.MesoPackEstimate == api.estimate_mesh(meso)["elements"]


def test_fem_create_mesh_repairs_and_reports(built, tmp_path):
    """FreeCAD's own GmshTools(mesh).create_mesh(): curved elements, the repair written into what FreeCAD reads,
    the report stored on the mesh object, the same mesh twice."""
    meso, m = built
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15)
    mesh = gmsh_mesh_of(an)
    from femmesh.gmshtools import GmshTools
    tools = GmshTools(mesh)
    tools.create_mesh()
    fm = mesh.FemMesh
    rep = report(mesh)
    assert fm.VolumeCount == rep["elements"] > 0 and rep["order"] == 2 and rep["inverted"] == 0
    # the .msh that MesoPack checked and the FemMesh FreeCAD read hold the same (repaired) nodes
    tags, nodes, tets, phys = tetmesh.read_msh2_tets(rep["gmsh_file"])
    assert not tetmesh.invalid(nodes[tets]).any() or rep["repair"]["invalid_after"] == 0
    if rep.get("repair", {}).get("moved"):
        r = tetmesh.repair_curved(nodes, tets)  # Gmsh's original -> repaired again: same coordinates
        assert r["invalid_after"] == 0
    for k in np.linspace(0, len(tags) - 1, 50).astype(int):
        v = fm.getNodeById(int(tags[k]))
        assert np.allclose([v.x, v.y, v.z], nodes[k], atol=1e-9)
    ph = {k.rsplit("_", 1)[-1]: v for k, v in rep["phases"].items()}
    agg = sum(a.Volume for a in api.shapes(meso)["aggregates"].Solids)
    assert ph["Aggregates"]["cad_volume"] == pytest.approx(agg, rel=1e-9)
    assert ph["Aggregates"]["volume"] + ph["Matrix"]["volume"] == pytest.approx(1e6, rel=1e-9)
    first = json.dumps(rep["phases"], sort_keys=True)
    GmshTools(mesh).create_mesh()
    assert json.dumps(report(mesh)["phases"], sort_keys=True) == first  # deterministic


def test_ccx_writer_takes_materials_from_groups(built, tmp_path, monkeypatch):
    """FreeCAD's CalculiX writer: each material's element set comes from its mesh group (no geometric search),
    and the sets split the elements exactly."""
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=15, order="1st")
    res = api.mesh(an)
    from femtools import ccxtools
    solver = [o for o in an.Group if "Solver" in getattr(getattr(o, "Proxy", None), "Type", "")][0]
    fea = ccxtools.FemToolsCcx(an, solver)
    fea.update_objects()
    fea.setup_working_dir(str(tmp_path / "ccx"))
    from femmesh import meshtools

    def no_search(*args, **kwargs):
        raise AssertionError("the CalculiX writer fell back to searching the geometry")
    monkeypatch.setattr(meshtools, "get_femelement_sets", no_search)
    fea.write_inp_file()
    _check_material_sets(open(fea.inp_file_name).read(), res)


def _check_material_sets(text, res):
    """The material element sets of a CalculiX input split the mesh's elements as the mesh groups do."""
    sets = {}
    cur = None
    for ln in text.splitlines():
        if ln.upper().startswith("*ELSET"):
            cur = ln.split("=", 1)[1].strip()
            sets[cur] = 0
        elif ln.startswith("*"):
            cur = None
        elif cur is not None and ln.strip():
            sets[cur] += len([x for x in ln.split(",") if x.strip()])
    mat_sets = {k: v for k, v in sets.items() if k.startswith("M") and "Solid" in k or k.startswith("MaterialSolid")}
    assert sum(mat_sets.values()) == res["elements"], sets
    assert sorted(mat_sets.values()) == sorted(res["groups"].values())


def test_new_calculix_solver_object_takes_materials_from_groups(built, tmp_path, monkeypatch):
    """FreeCAD 1.1's CalculiX solver object (``ObjectsFem.makeSolverCalculiX``, run by ``CalculiXTools``) on a
    MesoPack analysis: its input writer takes each material's elements from the mesh groups as the CcxTools one
    does (no geometric search)."""
    tools_mod = pytest.importorskip("femsolver.calculix.calculixtools",
                                    reason="FreeCAD without the CalculiX solver object of 1.1")
    import ObjectsFem
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=15, order="1st", solver=False)
    res = api.mesh(an)
    solver = ObjectsFem.makeSolverCalculiX(meso.Document, "NewCalculiX")
    an.addObject(solver)
    solver.WorkingDirectory = str(tmp_path / "ccx_new")
    os.makedirs(solver.WorkingDirectory)
    from femmesh import meshtools

    def no_search(*args, **kwargs):
        raise AssertionError("the CalculiX writer fell back to searching the geometry")
    monkeypatch.setattr(meshtools, "get_femelement_sets", no_search)
    tools = tools_mod.CalculiXTools(solver)
    tools.prepare()
    assert os.path.isfile(tools.model_file), tools.model_file
    _check_material_sets(open(tools.model_file).read(), res)


def test_rebuild_updates_references_and_empties_mesh(doc, tmp_path):
    """Rerun with another fraction: the analysis' groups and materials reference the new compound, the old mesh
    is gone (it needs a remesh), and a user's object with a vanished solid is named."""
    from freecad.mesopack.core import load_mix
    mix = load_mix(os.path.join(os.path.dirname(__file__), "..", "..", "examples", "paper_5_2.toml")).to_dict()
    mix["specimen"]["size"] = [40.0, 40.0, 40.0]
    mix["packing"]["volume_fraction"] = 0.25
    meso = api.generate(doc, mix, seed=3)
    an = api.make_fem_analysis(meso, characteristic_length=10, order="1st")
    api.mesh(an)
    mesh = gmsh_mesh_of(an)
    fem = outputs(meso)["fem"]
    n_old = len(fem.Shape.Solids)
    import ObjectsFem
    user = ObjectsFem.makeMeshGroup(doc, mesh, False, "UserGroup")
    user.References = [(fem, (f"Solid{n_old}",))]
    assert mesh.FemMesh.VolumeCount > 0
    meso.VolumeFraction = 0.12
    meso.Proxy.run(meso)
    n_new = len(fem.Shape.Solids)
    assert n_new < n_old
    mats = {o.MesoPackRole: o for o in an.Group if hasattr(o, "MesoPackRole")}
    for owner in [mats["matrix"], mats["aggregates"]] + [g for g in mesh.MeshGroupList if hasattr(g, "MesoPackRole")]:
        subs = [s for r in owner.References for s in r[1]]
        if owner.MesoPackRole == "matrix":
            assert subs == ["Solid1"]
        else:
            assert subs == [f"Solid{k}" for k in range(2, n_new + 1)]
    assert mesh.FemMesh.VolumeCount == 0 and report(mesh) == {}
    # marked where users look (issue 25): touched in the tree after the run's recompute, and its state says how
    assert "Touched" in mesh.State, mesh.State
    assert mesh.MesoPackState.startswith("Empty: ") and "remesh" in mesh.MesoPackState
    doc.recompute()  # a recompute does not mesh (FEM's Gmsh object clears its mark): the state still says it
    assert mesh.MesoPackState.startswith("Empty: ")
    with pytest.raises(MeshError, match=f"UserGroup.*Solid{n_old}.*stale"):
        check_references(mesh)
    with pytest.raises(MeshError, match="stale"):
        api.mesh(an)
    doc.removeObject(user.Name)
    res = api.mesh(an)
    assert res["elements"] > 0 and sum(res["groups"].values()) == res["elements"]
    assert mesh.MesoPackState == "Up to date"
    doc.recompute()
    assert "Touched" not in mesh.State, mesh.State


def test_recompute_keeps_references(built):
    """A recompute that rebuilds the same shapes leaves the references as they were (FreeCAD 1.x marks the
    references of a reassigned shape missing, "?Solid2") and the analysis still meshes."""
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=15, order="1st")
    mesh = gmsh_mesh_of(an)
    owners = [o for o in an.Group if hasattr(o, "MesoPackRole") and hasattr(o, "References")] + \
        list(mesh.MeshGroupList)
    # the corner supports' helper (a shape, no references): its vertices stay where they were
    helper = [o for o in an.Group if getattr(o, "MesoPackRole", "") == "load_points"][0]

    def points():
        return [tuple(v.Point) for v in helper.Shape.Vertexes]

    before, pts = [list(o.References) for o in owners], points()
    assert len(pts) == 2
    meso.touch()
    meso.Document.recompute()
    assert [list(o.References) for o in owners] == before and points() == pts
    assert api.mesh(an)["elements"] > 0
    # as after reopening a document: the geometry cache is gone, the solids are built anew from the packing
    meso.Proxy._geometry = None
    meso.touch()
    meso.Document.recompute()
    assert [list(o.References) for o in owners] == before and points() == pts
    assert api.mesh(an)["elements"] > 0


def test_named_boundaries(built):
    """The FEM compound names its six box faces and eight corners; the faces are planar, on the box planes,
    and their areas add up to the box faces'."""
    from freecad.mesopack.objects.mesostructure import boundary_elements
    meso, m = built
    fem = outputs(meso)["fem"]
    shape = fem.Shape
    lo, hi = m.origin, m.origin + m.size
    for a, ax in enumerate("xyz"):
        for s, plane in (("0", lo[a]), ("1", hi[a])):
            names = boundary_elements(fem, ax + s)
            assert names, ax + s
            faces = [shape.getElement(n) for n in names]
            area = sum(f.Area for f in faces)
            other = [m.size[b] for b in range(3) if b != a]
            assert area == pytest.approx(other[0] * other[1], rel=1e-9)
            for f in faces:
                assert all(abs([v.X, v.Y, v.Z][a] - plane) < 1e-9 for v in f.Vertexes)
                assert f.Surface.__class__.__name__ == "Plane"
    for i in "01":
        for j in "01":
            for k in "01":
                (v,) = boundary_elements(fem, f"c{i}{j}{k}")
                p = shape.getElement(v).Point
                want = [lo[0] if i == "0" else hi[0], lo[1] if j == "0" else hi[1], lo[2] if k == "0" else hi[2]]
                assert [p.x, p.y, p.z] == pytest.approx(want, abs=1e-9)
