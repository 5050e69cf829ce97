"""Geometry layer: inclusion solids, matrix, conforming FEM compound, trimming at the box faces."""

import math
import os

import numpy as np
import pytest

import FreeCAD
import Part

from lattice import ROOT, corner_plate, lattice

from freecad.mesopack.geometry import build_geometry, make_inclusion, shared_face_count, unit_sphere
from freecad.mesopack.geometry.solids import _InclusionFactory


def _analytic(semi):
    return 4.0 / 3.0 * math.pi * float(np.prod(semi))


def test_unit_sphere_is_closed_valid_and_exact():
    s = unit_sphere()
    assert s.isValid() and s.ShapeType == "Solid"
    assert len(s.Faces) == 8
    assert s.Volume == pytest.approx(4.0 / 3.0 * math.pi, rel=1e-12)
    # no seam: every edge that is not a degenerate pole bounds two different faces. A seam edge bounds one face
    # twice; Part.makeSphere (one face, one seam) fails this, which the test checks too
    assert _seam_edges(s) == 0
    assert _seam_edges(Part.makeSphere(1.0)) == 1


def _seam_edges(shape):
    """Edges of ``shape`` (not degenerated) that do not bound exactly two distinct faces."""
    bad = 0
    for e in shape.Edges:
        if not e.Degenerated and len({f.hashCode() for f in shape.ancestorsOfType(e, Part.Face)}) != 2:
            bad += 1
    return bad


@pytest.mark.parametrize("semi", [(3.0, 2.0, 1.0), (11.0, 11.0, 8.0), (9.5, 8.5, 3.8), (2.5, 2.5, 2.5)])
def test_inclusion_volume_within_0_1_percent(semi):
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[2] *= -1
    c = np.array([40.0, 50.0, 60.0])
    e = make_inclusion(c, semi, q)
    assert e.isValid()
    assert abs(e.Volume / _analytic(semi) - 1) < 1e-3
    # the patches integrate essentially exactly
    assert abs(e.Volume / _analytic(semi) - 1) < 1e-8
    # the surface is the ellipsoid: points of the faces satisfy (x-c)^T Q^-1 (x-c) = 1
    qinv = q.T @ np.diag(1.0 / np.asarray(semi) ** 2) @ q
    for f in e.Faces:
        u0, u1, v0, v1 = f.ParameterRange
        for u in np.linspace(u0, u1, 5):
            for v in np.linspace(v0, v1, 5):
                p = np.array(f.valueAt(u, v)) - c
                assert p @ qinv @ p == pytest.approx(1.0, abs=1e-9)
    # the extent along each axis is sqrt(Q_kk)
    bb = e.optimalBoundingBox()
    ext = np.sqrt(np.diag(q.T @ np.diag(np.asarray(semi) ** 2) @ q))
    assert np.allclose([bb.XLength / 2, bb.YLength / 2, bb.ZLength / 2], ext, rtol=1e-3)


def test_factory_gives_the_same_solid_as_transform_geometry():
    m = lattice(2, distinct=2)
    f = _InclusionFactory()
    for i in range(len(m)):
        a = f(m.centers[i], m.semi_axes[i], m.axes[i])
        b = make_inclusion(m.centers[i], m.semi_axes[i], m.axes[i])
        assert a.Volume == pytest.approx(b.Volume, rel=1e-9)
        assert np.allclose(np.array(a.CenterOfMass), np.array(b.CenterOfMass), atol=1e-7)
        assert a.BoundBox.isInside(b.BoundBox.Center)
        assert abs(a.BoundBox.XLength - b.BoundBox.XLength) < 1e-6 * b.BoundBox.XLength + 1e-5
    assert f.n_scaled <= 2


def _check_conforming(m, g, check_valid, balance=1e-6):
    box_v = float(np.prod(m.size))
    va = [a.Volume for a in g.aggregates]
    # FreeCAD's own volumes: matrix + aggregates = box
    assert (g.matrix.Volume + sum(va)) / box_v == pytest.approx(1.0, abs=balance)
    assert g.fem.ShapeType == "Compound" and len(g.fem.Solids) == len(g.aggregates) + 1
    assert g.fem.Solids[0].isSame(g.matrix)
    # every aggregate face is a matrix face (same TShape), except the caps on the box faces
    caps = sum(1 for a in g.aggregates for f in a.Faces if f.Surface.__class__.__name__ == "Plane")
    n_faces = sum(len(a.Faces) for a in g.aggregates)
    shared = sum(shared_face_count(a, g.matrix) for a in g.aggregates)
    assert shared == n_faces - caps
    # no aggregate shares a face with another aggregate
    comp = Part.makeCompound(g.aggregates)
    assert len(comp.Faces) == n_faces
    # the matrix has the box shell (or the trimmed core shell) plus one void shell per untrimmed aggregate
    assert len(g.matrix.Shells) == 1 + int((~g.trimmed).sum())
    if check_valid:
        assert g.matrix.isValid()
        assert all(a.isValid() for a in g.aggregates)
        assert g.fem.isValid()
    return va


def test_inside_box_conforming_compound():
    m = lattice(3, seed=2)
    g = build_geometry(m)
    assert len(g.aggregates) == len(m) and not g.trimmed.any()
    va = _check_conforming(m, g, check_valid=True)
    # against the analytic volumes of the inclusions they come from
    for v, i in zip(va, g.source):
        assert v == pytest.approx(_analytic(m.semi_axes[i]), rel=1e-6)
    # matrix volume against the analytic value
    assert g.matrix.Volume == pytest.approx(float(np.prod(m.size)) - m.volumes().sum(), rel=1e-8)
    # aggregates sorted by class (descending)
    assert list(g.sieve) == sorted(g.sieve, reverse=True)
    assert sum(len(g.class_compound(c).Solids) for c in g.classes()) == len(g.aggregates)


def test_periodic_trims_aggregates_and_matrix_follows():
    m = lattice(2, boundary="periodic", shift=0.5, seed=4)
    g = build_geometry(m)
    assert g.trimmed.sum() > 0
    _check_conforming(m, g, check_valid=True)
    # the aggregates and their periodic images add up to the inclusions' volume (each one wraps around)
    assert sum(a.Volume for a in g.aggregates) == pytest.approx(m.volumes().sum(), rel=1e-6)
    # every aggregate lies in the box (points of its triangulated faces; B-spline bounding boxes are loose)
    for a in g.aggregates:
        pts = np.array([[p.x, p.y, p.z] for p in a.tessellate(0.2)[0]])
        assert pts.min() >= -1e-4 and pts.max() <= 100 + 1e-4


def test_corner_cut_off_by_one_inclusion_builds():
    """A valid packing in which an inclusion cuts a corner of the matrix off the rest (the General Fuse of all the
    crossing inclusions gave "split the matrix into 2 pieces" on 2 of 3 seeds of a 30 mm periodic RVE): the trim
    merges the tip into that aggregate and reports it; its volume against a Monte Carlo estimate of the tip
    (points of the box on the corner's side of the plate and outside it), the volume balance, validity."""
    m, c, axes, semi = corner_plate()
    g = build_geometry(m)
    assert len(g.pockets) == 1
    pocket = g.pockets[0]
    assert pocket["source"] == 0 and np.allclose(pocket["center"], 0.0, atol=0.6)
    rng = np.random.default_rng(3)
    box = 3.5  # the tip lies in [0, 3.5]^3 (the box edges enter the plate within sqrt(3) d = 3.46 of the corner)
    p = rng.uniform(0.0, box, (1_000_000, 3))
    local = (p - c) @ axes.T / semi
    tip = (np.einsum("ij,ij->i", local, local) > 1.0) & ((p - c) @ axes[2] < 0.0)
    frac = tip.mean()
    mc, sigma = frac * box ** 3, math.sqrt(frac * (1 - frac) / len(p)) * box ** 3
    assert abs(pocket["volume"] - mc) < 4 * sigma, (pocket["volume"], mc, sigma)
    assert pocket["volume"] > 0.05
    # the aggregate holds the corner; the matrix is one solid with one outer shell, valid
    corner = FreeCAD.Vector(0.02, 0.02, 0.02)
    holders = [a for a in g.aggregates if a.isInside(corner, 1e-9, True)]
    assert len(holders) == 1 and not g.matrix.isInside(corner, 1e-9, True)
    assert g.matrix.isValid() and g.fem.isValid() and all(a.isValid() for a in g.aggregates)
    # the periodic images add up to the ellipsoid, plus the tip
    total = sum(a.Volume for a in g.aggregates)
    assert total == pytest.approx(_analytic(semi) + pocket["volume"], rel=1e-6)
    # OCCT integrates a planar face with holes less well than the same boundary as a face of its own (the same
    # edges on the same plane: 1.7e-6 mm^2 apart for a 9 mm^2 cut): the matrix's box faces carry that
    assert g.matrix.Volume + total == pytest.approx(float(np.prod(m.size)), rel=1e-5)
    _check_conforming(m, g, check_valid=True, balance=1e-5)


def test_progress_and_cancel():
    from freecad.mesopack.core import PackCancelled
    m = lattice(3)
    seen = []
    build_geometry(m, progress=lambda d, msg: seen.append(d))
    assert seen and seen[-1] == 1.0 and all(0 <= d <= 1 for d in seen)
    with pytest.raises(PackCancelled):
        build_geometry(m, cancel=lambda: True)


def test_empty_mesostructure_is_the_box():
    m = lattice(1)
    m.sieve, m.centers, m.semi_axes, m.axes = m.sieve[:0], m.centers[:0], m.semi_axes[:0], m.axes[:0]
    g = build_geometry(m)
    assert g.aggregates == [] and g.matrix.Volume == pytest.approx(1e6)


def test_one_pass_assembly_matches_make_solid(monkeypatch):
    """The matrix assembled through BREP text (the fast path) equals OCCT's makeSolid result."""
    from freecad.mesopack.geometry import solids
    m = lattice(3, seed=8)
    fast = build_geometry(m)
    assert fast.method == "brep"
    monkeypatch.setattr(solids, "_assemble_brep", lambda shells, aggs: None)
    slow = build_geometry(m)
    assert slow.method == "makeSolid"
    assert fast.matrix.Volume == pytest.approx(slow.matrix.Volume, rel=1e-12)
    assert len(fast.matrix.Shells) == len(slow.matrix.Shells) == len(m) + 1
    assert [sh.Orientation for sh in fast.matrix.Shells] == [sh.Orientation for sh in slow.matrix.Shells]
    assert len(fast.fem.Faces) == len(slow.fem.Faces)
    for a, b in zip(fast.aggregates, slow.aggregates):
        assert a.Volume == pytest.approx(b.Volume, rel=1e-12)
    _check_conforming(m, slow, check_valid=False)


def test_plain_python_with_only_freecads_lib_folder(tmp_path):
    """A fresh Python that imports FreeCAD from its lib folder alone (no Mod folders on sys.path, as a user's
    script outside freecadcmd does) builds a mesostructure's solids. FreeCAD 1.0 then ends the process without a
    word (exit 1) in the first ``Part.makeCompound``, which needs Mod/Part's modules: the geometry layer puts
    FreeCAD's Mod/Part on sys.path itself."""
    import subprocess
    import sys

    lib = os.path.dirname(FreeCAD.__file__)
    script = tmp_path / "plain.py"
    script.write_text(
        "import sys\n"
        f"sys.path[:0] = [{ROOT!r}]\nsys.path.append({lib!r})\n"
        "sys.path = [p for p in sys.path if not p.rstrip('/').endswith('/Mod/Part')]\n"
        "import FreeCAD\n"
        "from freecad.mesopack.geometry import make_box, unit_sphere\n"
        "from freecad.mesopack.core import mix_from_dict, pack\n"
        "from freecad.mesopack.geometry import build_geometry\n"
        "mix = mix_from_dict({'specimen': {'size': 20.0}, 'packing': {'volume_fraction': 0.1, 'seed': 1},\n"
        "                     'grading': {'type': 'fuller', 'dmax': 8.0, 'classes': [6.0, 4.0]},\n"
        "                     'shapes': [{'prototypes': [{'ratios': [2, 1.5, 1], 'share': 1.0}]}]})\n"
        "geo = build_geometry(pack(mix).meso)\n"
        "print('SOLIDS', len(geo.fem.Solids), flush=True)\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0 and "SOLIDS" in r.stdout, (r.returncode, r.stdout[-500:], r.stderr[-2000:])


@pytest.mark.parametrize("boundary,shift", [("inside", 0.0), ("periodic", 0.5)])
def test_boundary_names_fast_path_matches_every_face(boundary, shift):
    """Naming the box faces and corners by the FEM compound's structure gives what testing every face gives."""
    from freecad.mesopack.geometry import boundary_names
    m = lattice(2, boundary=boundary, shift=shift, seed=4)
    g = build_geometry(m)
    fast = boundary_names(g.fem, m.origin, m.size)
    slow = boundary_names(g.fem, m.origin, m.size, fast=False)
    assert fast == slow
    assert all(fast[f"{ax}{s}"] for ax in "xyz" for s in "01")
    assert sorted(k for k in fast if k.startswith("c")) == sorted(f"c{i}{j}{k}" for i in "01" for j in "01"
                                                                   for k in "01")
    if boundary == "periodic":
        assert max(len(fast[f"{ax}{s}"]) for ax in "xyz" for s in "01") > 1  # the cut faces of trimmed ones
    # a shape that is not such a compound: every face is tested
    box = Part.makeBox(*m.size)
    assert boundary_names(box, m.origin, m.size) == boundary_names(box, m.origin, m.size, fast=False)


def test_sub_shapes_are_the_listed_ones_and_the_compounds_carry_no_element_map():
    """``sub_shapes`` (one sub-shape by index: fast on FreeCAD 1.x, where listing them all is slow) gives the
    sub-shapes FreeCAD lists; the compounds MesoPack makes have no 1.x element map (``Part.makeCompound``'s cost
    0.3 s per 2,400 solids, and everything that lists sub-shapes afterwards paid again)."""
    from freecad.mesopack.geometry import sub_shapes
    m = lattice(2, boundary="periodic", shift=0.5, seed=4)
    g = build_geometry(m)
    for kind, listed in (("Face", g.fem.Faces), ("Vertex", g.fem.Vertexes)):
        idx = [1, 2, len(listed) // 2, len(listed)]
        assert all(a.isSame(listed[k - 1]) for a, k in zip(sub_shapes(g.fem, kind, idx), idx))
    assert sub_shapes(g.matrix, "Shell", [1])[0].isSame(g.matrix.Shells[0])
    assert g.fem.countElement("Solid") == len(g.fem.Solids) == 1 + len(g.aggregates)
    for c in (g.fem, g.class_compound(g.classes()[0]), g.aggregates_compound()):
        assert getattr(c, "ElementMapSize", 0) == 0
