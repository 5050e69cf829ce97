"""Cylinder specimens (issue 23): the conforming FEM compound of a cast cylinder, its named faces (bottom, top,
mantle), the document object through ``api``, the Gmsh mesh, and the box-only features refused in one line.

The packing is small on purpose (D = 12 mm, H = 24 mm, 43 inclusions): OCCT's ``isValid`` of a matrix with n voids
grows about as n^2 (64 voids 10 s, 238 voids 105 s on a 2-core machine), and the checks here are the same for any
count."""

import math

import numpy as np
import pytest

import FreeCAD
import Part

from lattice import lattice

from freecad.mesopack import api
from freecad.mesopack.core import Mesostructure, mix_from_dict, pack
from freecad.mesopack.geometry import (
    GeometryError, boundary_names, build_geometry, cylinder_boundary_names, shared_face_count,
    specimen_boundary_names, sub_shapes,
)

D, H = 12.0, 24.0
R = 0.5 * D
VOLUME = math.pi * R * R * H


def _mix(diameter=D, height=H, fraction=0.3, origin=(0.0, 0.0, 0.0)):
    return {"specimen": {"shape": "cylinder", "diameter": diameter, "height": height, "origin": list(origin)},
            "packing": {"volume_fraction": fraction, "wall_gap": 0.2, "min_gap": 0.1, "seed": 1},
            "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "classes": [6.0, 4.0]},
            "shapes": [{"prototypes": [{"ratios": [2, 1.5, 1], "share": 1.0}]}]}


def _analytic(semi):
    return 4.0 / 3.0 * math.pi * float(np.prod(semi))


@pytest.fixture(scope="module")
def packed():
    r = pack(mix_from_dict(_mix()))
    assert r.ok and r.meso.shape == "cylinder" and len(r.meso) > 20
    return r.meso


@pytest.fixture(scope="module")
def geo(packed):
    return build_geometry(packed)


@pytest.fixture(scope="module")
def cyl_obj():
    """A Mesostructure document object of the cylinder mix, packed and built through ``api.generate``."""
    doc = FreeCAD.newDocument("MesoPackCylinder")
    try:
        yield api.generate(doc, _mix())
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_cylinder_conforming_compound(packed, geo):
    m, g = packed, geo
    assert g.shape == "cylinder" and g.method == "brep" and g.pockets == []
    assert len(g.aggregates) == len(m) and not g.trimmed.any()
    # the specimen solid is the cylinder: axis through origin + D/2, bottom at z0, top at z0 + H
    assert len(g.box.Faces) == 3 and g.box.Volume == pytest.approx(VOLUME, rel=1e-12)
    bb = g.box.BoundBox
    assert np.allclose([bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax], [0, 0, 0, D, D, H], atol=1e-9)
    assert g.matrix.isValid() and all(a.isValid() for a in g.aggregates) and g.fem.isValid()
    # FreeCAD's own volumes: matrix + aggregates = the cylinder; each aggregate its ellipsoid
    va = [a.Volume for a in g.aggregates]
    assert (g.matrix.Volume + sum(va)) / VOLUME == pytest.approx(1.0, abs=1e-6)
    for v, i in zip(va, g.source):
        assert v == pytest.approx(_analytic(m.semi_axes[i]), rel=1e-6)
    assert g.matrix.Volume == pytest.approx(VOLUME - m.volumes().sum(), rel=1e-8)
    # conforming: every aggregate face is a matrix face (nothing is cut: no caps), none shared by two aggregates
    assert g.fem.ShapeType == "Compound" and len(g.fem.Solids) == len(m) + 1 and g.fem.Solids[0].isSame(g.matrix)
    for a in g.aggregates:
        assert shared_face_count(a, g.matrix) == len(a.Faces)
    assert len(Part.Compound(g.aggregates).Faces) == sum(len(a.Faces) for a in g.aggregates)
    # the cylinder's shell plus one void per aggregate
    assert len(g.matrix.Shells) == 1 + len(m)
    assert list(g.sieve) == sorted(g.sieve, reverse=True)
    # every aggregate lies in the cylinder (points of its triangulated faces)
    for a in g.aggregates:
        p = np.array([[q.x, q.y, q.z] for q in a.tessellate(0.1)[0]])
        assert np.hypot(p[:, 0] - R, p[:, 1] - R).max() <= R + 1e-6
        assert p[:, 2].min() >= -1e-6 and p[:, 2].max() <= H + 1e-6


def test_cylinder_boundary_names(packed, geo):
    names = specimen_boundary_names(geo.fem, packed)
    assert set(names) == {"bottom", "top", "mantle"}
    assert names == cylinder_boundary_names(geo.fem, packed.origin, D, H, fast=False)  # every face tested
    assert len(names["bottom"]) == len(names["top"]) == 1 and names["mantle"]
    k = {key: [int(n[4:]) for n in v] for key, v in names.items()}
    for key, z in (("bottom", 0.0), ("top", H)):
        face = sub_shapes(geo.fem, "Face", k[key])[0]
        assert face.Surface.__class__.__name__ == "Plane"
        assert abs(face.BoundBox.ZMin - z) < 1e-9 and abs(face.BoundBox.ZMax - z) < 1e-9
        assert face.Area == pytest.approx(math.pi * R * R, rel=1e-6)  # cast: no aggregate cuts it
    mantle = sub_shapes(geo.fem, "Face", k["mantle"])
    assert sum(f.Area for f in mantle) == pytest.approx(2.0 * math.pi * R * H, rel=1e-6)
    # the named faces are the matrix's outer shell
    outer = geo.matrix.Shells[0].Faces
    named = sub_shapes(geo.fem, "Face", sorted(i for v in k.values() for i in v))
    assert len(named) == len(outer) and all(any(f.isSame(o) for o in outer) for f in named)
    # a box is named as before
    m2 = lattice(2, seed=4)
    g2 = build_geometry(m2)
    assert specimen_boundary_names(g2.fem, m2) == boundary_names(g2.fem, m2.origin, m2.size)


def test_cylinder_away_from_the_origin():
    """The cylinder and its names follow the mix's origin (the axis through origin + D/2)."""
    origin = (5.0, -3.0, 2.0)
    m = pack(mix_from_dict(_mix(10.0, 10.0, 0.1, origin))).meso
    g = build_geometry(m)
    assert len(g.aggregates) == len(m) > 0
    bb = g.box.BoundBox
    assert np.allclose([bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax], [5, -3, 2, 15, 7, 12], atol=1e-9)
    assert (g.matrix.Volume + sum(a.Volume for a in g.aggregates)) / (math.pi * 250.0) == pytest.approx(1.0,
                                                                                                         abs=1e-6)
    names = specimen_boundary_names(g.fem, m)
    assert names == specimen_boundary_names(g.fem, m, fast=False)
    bottom, top = (sub_shapes(g.fem, "Face", [int(names[k][0][4:])])[0] for k in ("bottom", "top"))
    assert abs(bottom.BoundBox.ZMax - 2.0) < 1e-9 and abs(top.BoundBox.ZMin - 12.0) < 1e-9
    assert sum(f.Area for f in sub_shapes(g.fem, "Face", [int(n[4:]) for n in names["mantle"]])) == \
        pytest.approx(2.0 * math.pi * 5.0 * 10.0, rel=1e-6)


def test_inclusion_out_of_the_cylinder_is_refused(packed):
    m = Mesostructure.from_json(packed.to_json())
    m.centers = m.centers.copy()
    m.centers[0, :2] = [R + R - 0.5 * float(m.semi_axes[0].min()), R]  # through the mantle
    with pytest.raises(GeometryError, match="sticks out of the cylinder"):
        build_geometry(m)


def test_cylinder_document_object_and_gmsh_mesh(cyl_obj, tmp_path):
    obj = cyl_obj
    assert obj.SpecimenShape == "cylinder" and obj.Diameter.Value == D and obj.Height.Value == H
    assert obj.Proxy.get_mix(obj)["specimen"] == mix_from_dict(_mix()).to_dict()["specimen"]
    assert obj.Status == "Up to date" and not obj.Proxy.is_stale(obj)
    fem = api.shapes(obj)["fem"]
    assert (sum(s.Volume for s in fem.Solids)) / VOLUME == pytest.approx(1.0, abs=1e-6)
    from freecad.mesopack.objects.mesostructure import outputs
    assert set(dict(outputs(obj)["fem"].Boundaries)) == {"bottom", "top", "mantle"}
    packing = obj.Packing
    obj.Document.recompute()
    assert obj.Packing == packing and obj.Status == "Up to date"  # not re-packed
    # api.mesh makes the analysis (without the box's uniaxial constraints) and meshes it with Gmsh
    res = api.mesh(obj, size="coarse", working_dir=str(tmp_path / "gmsh"), check=True)
    an = obj.Document.getObject(res["analysis"])
    assert not [o for o in an.Group if str(getattr(o, "MesoPackRole", "")).startswith("load")]
    assert res["volumes"] > 0 and res["inverted"] == 0 and res["gmsh"]["errors"] == 0
    assert res["quality"]["inverted"] == 0 and res["quality"]["degenerate"] == 0
    # curved second-order elements: the mesh fills the cylinder up to the discretisation
    ph = res["phases"]
    assert sum(p["volume"] for p in ph.values()) == pytest.approx(VOLUME, rel=2e-3)
    # the CAD volumes partition the cylinder (the matrix's is the cylinder minus the aggregates)
    assert sum(p["cad_volume"] for p in ph.values()) == pytest.approx(VOLUME, rel=1e-9)
    agg = [p for name, p in ph.items() if name.endswith("_Aggregates")][0]
    assert agg["cad_volume"] == pytest.approx(sum(s.Volume for s in fem.Solids[1:]), rel=1e-9)
    geo = open(res["geo"]).read()
    assert "MesoPack periodic mesh" not in geo and "MesoPack cut faces" not in geo  # box faces only
    # the mantle's size keeps its flat triangles within half the wall gap (a Ø20 mm cylinder failed without it)
    from freecad.mesopack.fem.gmshpatch import mantle_size
    assert f"= {mantle_size(R, 0.2):.12g};" in geo.split("MesoPack cylinder mantle: begin")[1]


def test_box_only_features_refused_for_a_cylinder(cyl_obj):
    from freecad.mesopack.fem.elastic import ElasticError
    doc = cyl_obj.Document
    before = sorted(o.Name for o in doc.Objects)
    with pytest.raises(ValueError, match="not available for cylinder specimens"):
        api.make_fem_analysis(cyl_obj, load="uniaxial")
    for bc in ("kubc", "pbc"):
        with pytest.raises(ElasticError, match="a cylinder is tested in uniaxial compression, bc='uniaxial'"):
            api.solve_elastic(cyl_obj, bc=bc)
    assert sorted(o.Name for o in doc.Objects) == before  # nothing was added


def test_cylinder_uniaxial_compression(cyl_obj, tmp_path):
    """The cylinder between frictionless platens, on the mesh of the test above: MesoPack's solver and CalculiX
    (SPOOLES) give the same E and nu; E lies between the Reuss and Voigt averages at the mesh's fraction, and the
    result object is FEM's."""
    agg = {"E": 70000.0, "nu": 0.2}
    mor = {"E": 25000.0, "nu": 0.2}
    own = api.solve_elastic(cyl_obj, bc="uniaxial", mortar=mor, aggregate=agg, engine="auto",
                            work_dir=str(tmp_path / "own"))
    ccx = api.solve_elastic(cyl_obj, bc="uniaxial", mortar=mor, aggregate=agg, engine="calculix", solver="SPOOLES",
                            work_dir=str(tmp_path / "ccx"), results=False)
    assert own["E"] == pytest.approx(ccx["E"], rel=1e-6) and own["nu"] == pytest.approx(ccx["nu"], rel=1e-6)
    f = own["fraction"]
    m = cyl_obj.Proxy.mesostructure(cyl_obj)
    assert f == pytest.approx(m.volume_fraction(), rel=5e-3)  # the aggregates' mesh volume over pi R^2 H
    voigt = (1 - f) * mor["E"] + f * agg["E"]
    reuss = 1 / ((1 - f) / mor["E"] + f / agg["E"])
    assert reuss < own["E"] < voigt and 0.18 < own["nu"] < 0.22
    res = [cyl_obj.Document.getObject(n) for n in own["results"]]
    assert len(res) == 1 and res[0].TypeId == "Fem::FemResultObjectPython"


def test_cylinder_with_air_voids():
    """Air voids are cavities of the matrix with no solid: matrix + aggregates = the cylinder minus the voids
    (FreeCAD's volumes), one matrix shell per aggregate and per void."""
    d = _mix(fraction=0.25)
    d["voids"] = {"fraction": 0.03, "size_range": [1.0, 2.0]}
    m = pack(mix_from_dict(d)).meso
    nv = int(m.is_void.sum())
    assert nv >= 5 and len(m) - nv >= 5
    g = build_geometry(m)
    assert g.n_voids == nv and len(g.aggregates) == len(m) - nv
    assert g.matrix.countElement("Shell") == 1 + len(m)
    v_void = float(m.volumes()[m.is_void].sum())
    assert (g.matrix.Volume + sum(a.Volume for a in g.aggregates)) == pytest.approx(VOLUME - v_void, rel=1e-6)
    assert g.matrix.Volume == pytest.approx(VOLUME - float(m.volumes().sum()), rel=1e-6)
    assert all(not m.is_void[i] for i in g.source)


def test_box_with_air_voids():
    """The same for a box: voids are cavities (the box path's inner inclusions), the volumes balance."""
    d = _mix(fraction=0.25)
    d["specimen"] = {"size": [12.0, 12.0, 20.0]}
    d["voids"] = {"fraction": 0.03, "size_range": [1.0, 2.0]}
    m = pack(mix_from_dict(d)).meso
    nv = int(m.is_void.sum())
    g = build_geometry(m)
    assert nv >= 5 and g.n_voids == nv and len(g.aggregates) == len(m) - nv and g.shape == "box"
    assert g.matrix.countElement("Shell") == 1 + len(m)
    assert g.matrix.Volume == pytest.approx(12.0 * 12.0 * 20.0 - float(m.volumes().sum()), rel=1e-6)


def test_voids_through_the_document_object():
    """A mix with [voids] through api.generate: the object keeps them (property Voids, JSON), the packing has
    them, the FEM compound has the cavities; an empty Voids property means none."""
    d = _mix(fraction=0.25)
    d["voids"] = {"fraction": 0.03, "size_range": [1.0, 2.0]}
    doc = FreeCAD.newDocument("MesoPackVoids")
    try:
        obj = api.generate(doc, d)
        assert obj.Proxy.get_mix(obj)["voids"] == mix_from_dict(d).to_dict()["voids"]
        m = obj.Proxy.mesostructure(obj)
        assert m.is_void.sum() >= 5
        fem = api.shapes(obj)["fem"]
        assert len(fem.Solids) == 1 + int((~m.is_void).sum())
        assert sum(s.Volume for s in fem.Solids) == pytest.approx(VOLUME - float(m.volumes()[m.is_void].sum()),
                                                                 rel=1e-6)
        obj.Voids = ""
        assert "voids" not in obj.Proxy.get_mix(obj)
    finally:
        FreeCAD.closeDocument(doc.Name)
