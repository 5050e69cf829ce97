"""The fields of MesoPack's elastic solves as FEM result objects: FEM's own kind, in the analysis, saved with the
document, and exact (their volume average is the homogenised stress)."""

import json
import os
import shutil

import numpy as np
import pytest

from lattice import lattice

from freecad.mesopack import api
from freecad.mesopack.fem.analysis import find_analysis
from freecad.mesopack.fem.results import CASES, results_of

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")

MORTAR = {"E": 25000.0, "nu": 0.2}
AGG = {"E": 70000.0, "nu": 0.2}


@pytest.fixture
def meshed(doc, tmp_path):
    m = lattice(2, seed=5)
    p = tmp_path / "lat.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    api.make_fem_analysis(meso, size="coarse", characteristic_length=15)
    return meso


def _voigt_mean(obj):
    """The volume average over the 100 mm specimen of a result object's element stress field, Voigt order (xx, yy,
    zz, yz, xz, xy), and the elements' volume (CalculiX's quadrature: to a few 1e-7 the box's on curved
    elements, whose Jacobian is cubic)."""
    s = np.array(obj.ElementStress).reshape(-1, 6)
    v = np.array(obj.ElementVolume)
    return (v @ s / 1e6)[[0, 1, 2, 5, 4, 3]], v.sum()


def test_kubc_results_are_fem_result_objects_with_exact_fields(meshed, tmp_path):
    """Six result objects (one per load case) of FEM's own type in the analysis, on a result mesh with the
    mesh's nodes; nodal fields of the node count; the volume average of each case's element stress field is
    the homogenised stress from the boundary reactions to 1e-6 (relative to its largest component): two
    independent computations (integration points against reaction forces), also on curved elements."""
    r = api.solve_elastic(meshed, bc="kubc", mortar=MORTAR, aggregate=AGG, work_dir=str(tmp_path / "k"))
    an = find_analysis(meshed)[-1]
    objs = results_of(an, "kubc")
    assert [o.Name for o in objs] == r["results"] and len(objs) == 6
    assert [o.LoadCase for o in objs] == list(CASES)
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    mesh_obj = gmsh_mesh_of(an)
    n_nodes = mesh_obj.FemMesh.NodeCount
    C = np.array(r["C"])
    for k, o in enumerate(objs):
        assert o.isDerivedFrom("Fem::FemResultObject") and o.Proxy.Type == "Fem::ResultMechanical"
        assert o in an.Group and o.Mesh is not None and o.Mesh.FemMesh.NodeCount == n_nodes
        assert len(o.NodeNumbers) == n_nodes == len(o.DisplacementVectors) == len(o.vonMises)
        for c in ("XX", "YY", "ZZ", "XY", "XZ", "YZ"):
            assert len(getattr(o, f"NodeStress{c}")) == n_nodes
        # FEM's von Mises from FEM's own formula on one node
        from femresult.resulttools import calculate_von_mises
        i = int(np.argmax(o.vonMises))
        node_s = [getattr(o, f"NodeStress{c}")[i] for c in ("XX", "YY", "ZZ", "XY", "XZ", "YZ")]
        assert o.vonMises[i] == pytest.approx(float(calculate_von_mises(node_s)), rel=1e-9)
        # MesoPack's FEM statistics are FEM's own (a change of FEM's fill_femresult_stats shows here)
        from femresult.resulttools import fill_femresult_stats
        ours = list(o.Stats)
        fill_femresult_stats(o)
        assert ours == pytest.approx(list(o.Stats), rel=1e-12, abs=1e-300)
        mean, vol = _voigt_mean(o)
        assert vol == pytest.approx(1e6, rel=1e-5)
        sig = np.array(o.MacroStress)
        np.testing.assert_allclose(mean, sig, rtol=0, atol=1e-6 * np.abs(sig).max())
        assert sig == pytest.approx(C[:, k] * 1e-4, rel=0.05, abs=1e-3 * np.abs(sig).max())
        eps = np.zeros(6)
        eps[k] = 1e-4
        assert o.MacroStrain == pytest.approx(eps.tolist())
        assert o.YoungsModulus.getValueAs("MPa").Value == pytest.approx(r["E"])
        assert np.array(o.Stiffness).reshape(6, 6) == pytest.approx(C)
        # the displacement field is the imposed one on the boundary: u = eps . x at a corner node
    o = objs[0]
    u = np.array([[v.x, v.y, v.z] for v in o.DisplacementVectors])
    pts = np.array([[n.x, n.y, n.z] for n in (o.Mesh.FemMesh.getNodeById(t) for t in o.NodeNumbers)])
    corner = int(np.argmax(pts.sum(axis=1)))
    assert u[corner, 0] == pytest.approx(1e-4 * (pts[corner, 0] - pts[:, 0].min() - 50.0), rel=1e-6)
    # the statistics: per phase, aggregates carry more von Mises stress than the mortar in case xx
    st = r["statistics"][0]["von_mises"]
    assert st["aggregates"]["mean"] > st["matrix"]["mean"] > 0
    assert sum(st["matrix"]["histogram"]["share"]) == pytest.approx(1.0)
    assert st["matrix"]["p99"] <= st["matrix"]["max"]
    # where the peaks are: the aggregates' inside an aggregate (an element's corners lie in the convex inclusion),
    # the matrix's not deep inside one
    assert st["aggregates"]["peak_rho"] <= 1.0 + 1e-6 and st["matrix"]["peak_rho"] > 0.8
    # per size class too: every aggregate element in one class, the classes' volumes add up to the aggregates'
    classes = meshed.Proxy.mesostructure(meshed).classes()
    per = {k: d for k, d in st.items() if k.startswith("aggregates ")}
    assert set(per) == {f"aggregates {c:g} mm" for c in classes} and len(classes) >= 2
    assert sum(d["volume"] for d in per.values()) == pytest.approx(st["aggregates"]["volume"], rel=1e-12)
    assert max(d["max"] for d in per.values()) == pytest.approx(st["aggregates"]["max"], rel=1e-12)
    assert json.load(open(r["json"]))["results"] == r["results"]


def test_uniaxial_results_replace_their_predecessors_and_survive_reopen(meshed, tmp_path, fc_run):
    """A second uniaxial solve replaces the first's result objects (and result mesh), not the KUBC ones; the
    JSON goes beside the saved document; a fresh FreeCAD reopening the document finds the fields."""
    doc = meshed.Document
    path = tmp_path / "spec.FCStd"
    doc.saveAs(str(path))
    r1 = api.solve_elastic(meshed, bc="uniaxial", mortar=MORTAR, aggregate=AGG)
    assert r1["json"] == str(tmp_path / "spec") + f"_{find_analysis(meshed)[-1].Name}_elastic_uniaxial.json"
    assert os.path.exists(r1["json"])
    r2 = api.solve_elastic(meshed, bc="uniaxial", mortar=MORTAR, aggregate=MORTAR)
    an = find_analysis(meshed)[-1]
    objs = results_of(an, "uniaxial")
    assert [o.Name for o in objs] == r2["results"] and len(objs) == 1
    assert len([o for o in doc.Objects if o.isDerivedFrom("Fem::FemResultObject")]) == 1
    assert len([o for o in doc.Objects if getattr(getattr(o, "Proxy", None), "Type", "") == "Fem::MeshResult"]) == 1
    o = objs[0]
    assert o.YoungsModulus.getValueAs("MPa").Value == pytest.approx(r2["E"])
    assert r2["E"] < r1["E"]
    # the top reaction stress is the modulus times the strain
    assert o.MacroStress[2] == pytest.approx(r2["E"] * 1e-4, rel=1e-9)
    zz = np.array(o.NodeStressZZ)
    assert np.median(zz) == pytest.approx(MORTAR["E"] * 1e-4, rel=0.05)  # homogeneous: szz = E eps
    doc.save()
    script = f"""
import FreeCAD, json
d = FreeCAD.openDocument({str(path)!r})
res = [o for o in d.Objects if o.isDerivedFrom("Fem::FemResultObject")]
o = res[0]
print("RESULT", json.dumps({{"n": len(res), "nodes": len(o.NodeNumbers), "vm": max(o.vonMises),
      "E": o.YoungsModulus.getValueAs("MPa").Value, "mesh": o.Mesh.FemMesh.NodeCount,
      "summary": json.loads(o.Summary)["E"], "names": json.loads(o.Summary)["results"]}}))
"""
    sp = tmp_path / "reopen.py"
    sp.write_text(script)
    run = fc_run(str(sp))
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")][-1]
    got = json.loads(line[len("RESULT"):])
    assert got["n"] == 1 and got["nodes"] == len(o.NodeNumbers) == got["mesh"]
    assert got["E"] == pytest.approx(r2["E"]) and got["summary"] == pytest.approx(r2["E"])
    assert got["names"] == r2["results"]
    assert got["vm"] == pytest.approx(max(o.vonMises))


def test_no_results_when_asked_so(meshed, tmp_path):
    r = api.solve_elastic(meshed, bc="uniaxial", mortar=MORTAR, aggregate=AGG, work_dir=str(tmp_path / "n"),
                          results=False)
    assert "results" not in r and not results_of(find_analysis(meshed)[-1])


def test_fem_vtk_export_and_post_pipeline_take_the_results(meshed, tmp_path):
    """FEM's VTK tools (what FEM's post-processing pipeline loads a result object with) export a MesoPack result
    object with its fields: the von Mises range of the result object. On FreeCAD 1.x FEM's pipeline is made
    from it (on 1.1 also from the six load cases as the steps of one pipeline) and recomputes without error."""
    import Fem
    import ObjectsFem
    if not hasattr(Fem, "writeResult"):
        pytest.skip("this FreeCAD's FEM is built without VTK")
    r = api.solve_elastic(meshed, bc="kubc", mortar=MORTAR, aggregate=AGG, work_dir=str(tmp_path / "p"))
    doc = meshed.Document
    objs = [doc.getObject(n) for n in r["results"]]
    path = str(tmp_path / "xx.vtu")
    Fem.writeResult(path, objs[0])
    vtk = pytest.importorskip("vtkmodules.vtkIOXML")
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    data = reader.GetOutput()
    assert data.GetNumberOfPoints() == len(objs[0].NodeNumbers)
    pd = data.GetPointData()
    names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
    vm = [n for n in names if "mises" in n.lower()]
    assert vm, names
    lo, hi = pd.GetArray(vm[0]).GetRange()
    scale = hi / max(objs[0].vonMises)  # FreeCAD 1.x's VTK export writes SI units (Pa)
    assert scale == pytest.approx(1.0, rel=1e-6) or scale == pytest.approx(1e6, rel=1e-6)
    assert lo == pytest.approx(scale * min(objs[0].vonMises), rel=1e-6)
    if not hasattr(ObjectsFem, "makePostVtkResult"):
        return
    import inspect
    multi = "result_data" in inspect.signature(ObjectsFem.makePostVtkResult).parameters
    pipes = [ObjectsFem.makePostVtkResult(doc, [objs[0]] if multi else objs[0], "MesoPackXX")]
    if multi:
        import FreeCAD
        pipes.append(ObjectsFem.makePostVtkResult(doc, [objs, [float(k) for k in range(1, 7)], FreeCAD.Units.Unit(),
                                                        "load case"], "MesoPackAll"))
    doc.recompute()
    for p in pipes:
        assert "Invalid" not in p.State, (p.Name, p.State)
