"""FEM: the analysis objects, Gmsh meshing of the conforming compound (shared interface nodes, no inverted
elements), mesh export, and saved documents reopened in a fresh freecadcmd."""

import hashlib
import json
import os
import re

import numpy as np
import pytest

import FreeCAD

from lattice import ROOT, installed, lattice

from freecad.mesopack import api
from freecad.mesopack.fem.analysis import mesh_shape
from freecad.mesopack.fem.gmsh import mesh as gmsh_mesh
from freecad.mesopack.fem.gmsh import mesh_quality, parse_gmsh_log
from freecad.mesopack.objects.mesostructure import outputs


def by_suffix(d):
    """{"Matrix": v, "Aggregates": v} from a dict keyed by group names "<material Name>_Matrix" etc."""
    return {k.rsplit("_", 1)[-1]: v for k, v in d.items()}


def test_analysis_objects(built):
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=12)
    doc = meso.Document
    assert an.isDerivedFrom("Fem::FemAnalysis")
    mesh = [o for o in an.Group if o.isDerivedFrom("Fem::FemMeshObject")][0]
    fem = outputs(meso)["fem"]
    assert mesh_shape(mesh) == fem
    groups = {g.Label: g for g in mesh.MeshGroupList}
    assert set(groups) == {"Matrix", "Aggregates"}
    assert groups["Matrix"].References == [(fem, ("Solid1",))]
    assert list(groups["Aggregates"].References[0][1]) == [f"Solid{k}" for k in range(2, len(m) + 2)]
    mats = [o for o in an.Group if o.isDerivedFrom("App::MaterialObjectPython")]
    assert len(mats) == 2
    by = {o.Name.rsplit("_", 1)[-1]: o for o in mats}
    assert by["Mortar"].References == [(fem, ("Solid1",))]
    assert len(by["Aggregate"].References[0][1]) == len(m)
    assert by["Mortar"].Material["YoungsModulus"] == "25000 MPa"
    assert FreeCAD.Units.Quantity(by["Aggregate"].Material["YoungsModulus"]).getValueAs("MPa") == 60000
    # editable: a second analysis with other cards
    an2 = api.make_fem_analysis(meso, mortar={"YoungsModulus": "30000 MPa", "PoissonRatio": "0.18"})
    m2 = [o for o in an2.Group if o.Name.endswith("_Mortar")][0]
    assert m2.Material["YoungsModulus"] == "30000 MPa" and m2.Material["PoissonRatio"] == "0.18"
    assert len([o for o in doc.Objects if o.isDerivedFrom("Fem::FemAnalysis")]) == 2


def test_gmsh_mesh_is_conforming_and_not_inverted(built, tmp_path):
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=12, order="1st")
    res = gmsh_mesh(an, working_dir=str(tmp_path / "gmsh"), check=True)
    assert res["volumes"] > 0 and res["tetras"] == res["volumes"]
    assert res["gmsh"]["negative_jacobians"] == 0 and res["gmsh"]["errors"] == 0
    q = res["quality"]
    assert q["inverted"] == 0 and q["degenerate"] == 0
    # the physical groups came through, and they fill the box
    gv = by_suffix(q["group_volumes"])
    assert set(gv) == {"Matrix", "Aggregates"}
    assert q["total_volume"] == pytest.approx(1e6, rel=1e-9)
    agg = sum(a.Volume for a in api.shapes(meso)["aggregates"].Solids)
    assert gv["Aggregates"] == pytest.approx(agg, rel=0.08)  # straight chords cut the curved surfaces
    assert gv["Matrix"] + gv["Aggregates"] == pytest.approx(1e6, rel=1e-9)
    # MesoPack's own report (exact volumes from the .msh) agrees with the FemMesh
    ph = by_suffix(res["phases"])
    assert ph["Aggregates"]["volume"] == pytest.approx(gv["Aggregates"], rel=1e-9)
    assert ph["Aggregates"]["cad_volume"] == pytest.approx(agg, rel=1e-9)
    assert res["inverted"] == 0 and 0 < res["gamma_min"] <= res["gamma_mean"] <= 1
    # node to node: with CoherenceMesh off, matrix and aggregate elements share the interface nodes
    assert list(q["shared_nodes"].values())[0] > 50 * len(m)
    # nothing was fragmented: the .geo merges the BREP and meshes it, no Boolean; one Gmsh thread
    geo = open(res["geo"]).read()
    assert "BooleanFragments" not in geo and "Coherence" not in geo.replace("// remove duplicate", "")
    mortar = [o for o in an.Group if o.Name.endswith("_Mortar")][0]
    assert f'Physical Volume("{mortar.Name}_Matrix") = {{1}};' in geo
    assert "General.NumThreads = 1;" in geo
    # the curve-integration tolerance and the periodic box faces, set before Gmsh meshes
    from freecad.mesopack.fem.gmshpatch import LC_INTEGRATION
    mesh_at = re.search(r"^Mesh\s+3;", geo, re.M).start()
    assert 0 <= geo.find(f"Mesh.LcIntegrationPrecision = {LC_INTEGRATION:g};") < mesh_at
    assert 0 <= geo.find("Periodic Surface") < mesh_at


def test_second_order_default_and_plain_gmshtools(built):
    """The FEM workbench's own GmshTools meshes the analysis as it is (2nd order, curved mid-side nodes; those
    that would make an element invalid are moved back, so Gmsh's own count of negative Jacobians is at most
    MesoPack's count before the repair, and none is left after it)."""
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=15)
    mesh = [o for o in an.Group if o.isDerivedFrom("Fem::FemMeshObject")][0]
    from femmesh.gmshtools import GmshTools
    err = GmshTools(mesh).create_mesh()
    log = parse_gmsh_log(err or "")
    assert log["errors"] == 0, err
    from freecad.mesopack.fem.gmshpatch import report
    rep = report(mesh)
    assert rep["inverted"] == 0
    assert rep["repair"]["invalid_before"] >= log["negative_jacobians"]
    fm = mesh.FemMesh
    assert fm.VolumeCount > 0 and fm.NodeCount > fm.VolumeCount  # 10-node tetrahedra
    q = mesh_quality(fm)
    assert q["inverted"] == 0
    names = {fm.getGroupName(g) for g in fm.Groups}
    assert {g.Name for g in mesh.MeshGroupList} <= names  # the groups as FEM's CalculiX writer looks them up
    assert {n.rsplit("_", 1)[-1] for n in names} >= {"Matrix", "Aggregates"}


def test_export_mesh_inp_unv(built, tmp_path):
    meso, m = built
    api.make_fem_analysis(meso, characteristic_length=15, order="1st")
    inp = api.export(meso, str(tmp_path / "m.inp"))
    unv = api.export(meso, str(tmp_path / "m.unv"))
    text = open(inp).read()
    assert "_Aggregates" in text and "ELSET" in text.upper()
    assert "C3D4" in text
    import Fem
    back = Fem.read(unv)
    assert back.VolumeCount > 0


def test_reopen_in_fresh_freecadcmd(built, tmp_path, fc_run):
    """Save, then open the .FCStd in a new freecadcmd and check every object, property and volume."""
    if not installed():
        pytest.fail("the addon must be installed into a FreeCAD Mod folder to reopen documents: run `make install`")
    meso, m = built
    doc = meso.Document
    an = api.make_fem_analysis(meso, characteristic_length=15, order="1st")
    res = gmsh_mesh(an)
    path = str(tmp_path / "saved.FCStd")
    doc.saveAs(path)
    mesh = [o for o in an.Group if o.isDerivedFrom("Fem::FemMeshObject")][0]
    agg_mat = [o for o in an.Group if o.Name.endswith("_Aggregate")][0]
    exp = {
        "objects": [o.Name for o in doc.Objects],
        "meso": meso.Name,
        "packing_sha1": hashlib.sha1(meso.Packing.encode()).hexdigest(),
        "mix": meso.Proxy.get_mix(meso),
        "props": {"NumberOfAggregates": meso.NumberOfAggregates, "NumberOfInclusions": meso.NumberOfInclusions,
                  "Boundary": meso.Boundary, "Seed": meso.Seed, "Length": float(meso.Length.Value),
                  "MinGap": float(meso.MinGap.Value), "VolumeFraction": float(meso.VolumeFraction)},
        "shapes": {o.Name: {"role": o.Role, "solids": len(o.Shape.Solids), "volume": o.Shape.Volume,
                            "check_valid": True} for o in meso.Group},
        "fem_objects": [o.Name for o in an.Group] + [g.Name for g in mesh.MeshGroupList],
        "mesh": {"name": mesh.Name, "volumes": res["volumes"], "material_aggregate": agg_mat.Name,
                 "n_aggregates": len(m)},
        "recompute": True,
    }
    ep = str(tmp_path / "expected.json")
    with open(ep, "w") as f:
        json.dump(exp, f)
    r = fc_run(os.path.join(ROOT, "tests", "app", "scripts", "check_reopen.py"), path, ep)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "MESOPACK_REOPEN_OK" in r.stdout


def test_fc_run_reports_failures(tmp_path, fc_run):
    bad = tmp_path / "bad.py"
    bad.write_text("raise ValueError('expected failure')\n")
    r = fc_run(str(bad))
    assert r.returncode == 1 and "expected failure" in r.stderr
    good = tmp_path / "good.py"
    good.write_text("import FreeCAD\nprint('fine', FreeCAD.Version()[0])\n")
    assert fc_run(str(good)).returncode == 0


def test_periodic_trimmed_compound_meshes_conforming(doc, tmp_path):
    """Aggregates trimmed by the box faces (periodic): the cut faces are shared too, Gmsh meshes it node to node."""
    m = lattice(2, boundary="periodic", shift=0.5, seed=6)
    p = tmp_path / "per.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    assert meso.NumberOfAggregates > len(m)  # periodic images
    an = api.make_fem_analysis(meso, characteristic_length=6, order="1st")
    res = gmsh_mesh(an, working_dir=str(tmp_path / "gmsh"), check=True)
    q = res["quality"]
    assert q["inverted"] == 0 and q["degenerate"] == 0
    assert q["total_volume"] == pytest.approx(1e6, rel=1e-9)
    assert list(q["shared_nodes"].values())[0] > 20 * meso.NumberOfAggregates
    agg = sum(a.Volume for a in api.shapes(meso)["aggregates"].Solids)
    assert by_suffix(q["group_volumes"])["Aggregates"] == pytest.approx(agg, rel=0.08)


@pytest.mark.parametrize("seed", [1, 2, 5])
def test_periodic_trimmed_aggregates_mesh_at_the_coarse_setting(doc, tmp_path, seed):
    """Aggregates cut by the box faces and edges, coarse setting: with FreeCAD's "Automatic" 2D algorithm
    (MeshAdapt on curved surfaces) Gmsh failed on these three ("PLC Error: A segment and a facet intersect");
    MesoPack's mesh objects use Frontal-Delaunay, and the box faces are meshed periodically."""
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    from freecad.mesopack.fem.sizing import ALGORITHM_2D
    m = lattice(2, boundary="periodic", shift=0.5, seed=seed)
    p = tmp_path / "per.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15, order="1st")
    assert gmsh_mesh_of(an).Algorithm2D == ALGORITHM_2D
    res = gmsh_mesh(an, working_dir=str(tmp_path / "gmsh"))
    assert res["gmsh"]["errors"] == 0 and res["elements"] > 10000 and res["inverted"] == 0
    assert abs(by_suffix(res["phases"])["Aggregates"]["volume_error"]) < 0.1  # straight elements, coarse


def test_paper_5_1_mix_packed_built_and_meshed(doc, examples):
    """Example 5.1's mix (its grading and its three ellipsoid shapes per class) in a 40 mm cube at 25 %:
    pack, build, analysis, Gmsh mesh -- the whole chain on a packing made by the core packer."""
    from freecad.mesopack.core import load_mix
    mix = load_mix(os.path.join(examples, "paper_5_1.toml")).to_dict()
    mix["specimen"]["size"] = [40.0, 40.0, 40.0]
    mix["packing"]["volume_fraction"] = 0.25
    meso = api.generate(doc, mix, seed=2)
    assert meso.NumberOfAggregates > 30
    an = api.make_fem_analysis(meso, size="coarse")  # curved second-order elements, repaired where invalid
    res = gmsh_mesh(an, check=True)
    q = res["quality"]
    assert res["gmsh"]["errors"] == 0
    assert res["inverted"] == 0 and q["inverted"] == 0 and q["degenerate"] == 0
    assert q["total_volume"] == pytest.approx(40.0 ** 3, rel=1e-9)  # corners: the box exactly
    assert list(q["shared_nodes"].values())[0] > 20 * meso.NumberOfAggregates
    agg = sum(a.Volume for a in api.shapes(meso)["aggregates"].Solids)
    assert agg == pytest.approx(meso.AchievedFraction * 40.0 ** 3, rel=1e-6)
    ph = by_suffix(res["phases"])
    # curved elements: the exact mesh volumes add up to the box and are much closer to the CAD volumes than the
    # straight corner tetrahedra
    assert ph["Aggregates"]["volume"] + ph["Matrix"]["volume"] == pytest.approx(40.0 ** 3, rel=1e-9)
    straight_err = abs(by_suffix(q["group_volumes"])["Aggregates"] / agg - 1)
    assert abs(ph["Aggregates"]["volume_error"]) < 0.05 < straight_err
    # the estimate made before meshing is close
    assert 0.6 < res["elements"] / api.estimate_mesh(meso)["elements"] < 1.5


def test_periodic_block_dropped_when_gmsh_cannot_pair(tmp_path):
    """Gmsh's "Periodic meshing of surface ... has 4 vertices, whereas correspondant ... has 3" (seen on a
    periodic packing of spheres): the block is taken out of the .geo and Gmsh runs again, with a warning."""
    from freecad.mesopack.fem import gmshpatch
    geo = tmp_path / "shape2mesh.geo"
    block = gmshpatch.periodic_block((0, 0, 0), (30, 30, 30))
    geo.write_text('Merge "x.brep";\nMesh.Algorithm = 6;\n' + block + "Mesh  3;\n")

    class Tools:
        temp_file_geo = str(geo)
    runs = []
    log = ("Error   : Periodic meshing of surface 5 with surface 24: curve 281 has 4 vertices, whereas "
           "correspondant 475 has 3\n")
    assert gmshpatch.retry_without_periodic(Tools, "Warning : nothing periodic\n", lambda: runs.append(1)) is None
    assert gmshpatch.retry_without_periodic(Tools, log, lambda: runs.append(1) or "second run") == "second run"
    text = geo.read_text()
    assert runs == [1] and "Periodic Surface" not in text and "Mesh  3;" in text and "Mesh.Algorithm = 6;" in text
    assert Tools._mesopack_periodic is False
    # nothing left to drop: no third run
    assert gmshpatch.retry_without_periodic(Tools, log, lambda: runs.append(1)) is None and runs == [1]


def test_periodic_packing_with_a_shallow_cut_cap_meshes(doc, tmp_path):
    """A periodic packing of spheres (Fuller 5-10 mm, 20 %, 30 mm cube, seed 1) where the box cuts shallow caps
    off spheres: at the coarse setting Gmsh meshed such a cap (then 0.59 mm deep on a 2.5 mm sphere) with its
    boundary vertices only, on the cut face's triangles, and failed ("Invalid boundary mesh (overlapping
    facets)"). MesoPack sizes the faces cut out of aggregates by their own extent (gmshpatch.cut_faces_block).
    Today's seed-1 packing cuts a cap 4.7 um deep off a 2.5 mm sphere: its elements, about 5e-4 mm across and
    1e-11 of the mean volume, are well shaped for their size and must not count as flat (tetmesh.invalid)."""
    from freecad.mesopack.fem import gmshpatch
    mix = {"specimen": {"size": [30.0] * 3, "boundary": "periodic"},
           "packing": {"volume_fraction": 0.2, "min_gap": 0.1, "wall_gap": 0.1, "seed": 1},
           "grading": {"type": "fuller", "dmax": 10.0, "size_range": [5.0, 10.0], "class_step": 1.0},
           "shapes": [{"prototypes": [{"ratios": [1, 1, 1], "share": 1.0}]}]}
    meso = api.generate(doc, mix)
    m = meso.Proxy.mesostructure(meso)
    d = np.abs(np.concatenate([m.centers - m.origin, m.origin + m.size - m.centers], axis=1))
    depth = (m.semi_axes[:, :1] - d)[d < m.semi_axes[:, :1]]  # the caps that the box faces cut off the spheres
    assert 0 < depth.min() < 0.6  # the case of this test: a shallow cap
    an = api.make_fem_analysis(meso, size="coarse", order="1st")  # the surface meshes failed: any order
    res = api.mesh(an)
    assert res["elements"] > 10000 and res["inverted"] == 0
    ph = by_suffix(res["phases"])
    assert ph["Aggregates"]["volume"] + ph["Matrix"]["volume"] == pytest.approx(30.0 ** 3, rel=1e-9)
    assert abs(ph["Aggregates"]["volume_error"]) < 0.2  # straight coarse tetrahedra on 2.5 mm spheres: -13 %
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    rep = gmshpatch.report(gmsh_mesh_of(an))
    geo = open(os.path.join(os.path.dirname(rep["gmsh_file"]), "shape2mesh.geo")).read()
    assert gmshpatch.CUT_BEGIN in geo and "MeshSize { PointsOf" in geo


def test_cut_faces_block_sizes_only_small_faces_on_the_box(tmp_path):
    """The .geo block: the six face slabs of the box, a size from each small surface's extent; Gmsh takes it
    (a box with one cut face: its points get 0.25 x its extent, the box's own points keep theirs)."""
    import subprocess
    from freecad.mesopack.fem import gmshpatch
    block = gmshpatch.cut_faces_block((0, 0, 0), (10, 10, 10))
    assert block.count("Surface In BoundingBox") == 6 and "0.25 * mpD" in block and "If (mpD < 5)" in block
    geo = tmp_path / "t.geo"
    geo.write_text('SetFactory("OpenCASCADE");\nBox(1) = {0, 0, 0, 10, 10, 10};\nSphere(2) = {0, 5, 5, 1};\n'
                   "BooleanFragments{ Volume{1}; Delete; }{ Volume{2}; Delete; }\n" + block)
    out = subprocess.run(["gmsh", "-0", str(geo)], capture_output=True, text=True, timeout=120).stdout
    assert "MesoPack: 1 faces cut out of aggregates by the box sized" in out, out[-500:]
