"""MesoPack's own elastic solver (freecad.mesopack.fe) against CalculiX (fem.elastic.solve, SPOOLES) on the same
mesh arrays and materials (mortar 25000 / 0.2, aggregates 70000 / 0.2): E, nu, C, the homogenised stresses, the
phase averages and the element fields agree to 1e-6 relative, and the nodal fields to the .frd's precision, under
uniaxial load, KUBC (quadratic mesh) and PBC (periodic linear mesh), with every engine available here but SuperLU.

CalculiX prints its results with 7 significant digits (``1.234567E+04``); the differences measured here were
2.6e-8 (E, uniaxial: from the printed total force), 1.2e-8 (C, KUBC), 9.4e-9 (C, PBC), 1e-7 (single elements'
stresses, from the printed integration-point values), so 1e-6 holds with a margin."""

import shutil

import numpy as np
import pytest

from lattice import lattice

import FreeCAD
from freecad.mesopack import api, fe
from freecad.mesopack.fem import elastic
from freecad.mesopack.fem.analysis import gmsh_mesh_of
from freecad.mesopack.fem.gmshpatch import mesh_arrays

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")

MATERIALS = {"matrix": (25000.0, 0.2), "aggregates": (70000.0, 0.2)}
RTOL = 1e-6


def _specimen(tmp_path_factory, periodic):
    doc = FreeCAD.newDocument("MesoPackFE")
    folder = tmp_path_factory.mktemp("fe")
    m = lattice(2, boundary="periodic", shift=0.5, seed=12) if periodic else lattice(2, seed=5)
    m.save(str(folder / "lat.json"))
    meso = api.build(doc, str(folder / "lat.json"))
    kw = {"order": "1st"} if periodic else {}
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15, **kw)
    api.mesh(an)
    mesh_obj = gmsh_mesh_of(an)
    arrays = mesh_arrays(mesh_obj)
    roles = {g.Name: getattr(g, "MesoPackRole", "") for g in mesh_obj.MeshGroupList}
    materials = {name: MATERIALS[roles[name]] for name in set(arrays["names"].values())}
    spec = meso.Proxy.mesostructure(meso)
    out = {"arrays": arrays, "materials": materials, "origin": spec.origin, "size": spec.size, "folder": folder}
    FreeCAD.closeDocument(doc.Name)
    return out


@pytest.fixture(scope="module")
def quadratic(tmp_path_factory):
    return _specimen(tmp_path_factory, periodic=False)


@pytest.fixture(scope="module")
def periodic(tmp_path_factory):
    return _specimen(tmp_path_factory, periodic=True)


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / np.abs(b).max())


def _compare(r, c):
    """Every number of ``r`` (fe) against ``c`` (CalculiX), relative to the largest of its kind."""
    assert r["E"] == pytest.approx(c["E"], rel=RTOL) and r["nu"] == pytest.approx(c["nu"], rel=RTOL)
    assert (r["C"] is None) == (c["C"] is None)
    if c["C"] is not None:
        assert _rel(r["C"], c["C"]) < RTOL
        assert r["isotropic"]["E"] == pytest.approx(c["isotropic"]["E"], rel=RTOL)
    assert len(r["stresses"]) == len(c["stresses"]) and _rel(r["stresses"], c["stresses"]) < RTOL
    assert set(r["phases"]) == set(c["phases"])
    for name, steps in c["phases"].items():
        assert len(r["phases"][name]) == len(steps)
        for p, q in zip(r["phases"][name], steps):
            assert p["volume"] == pytest.approx(q["volume"], rel=1e-12)
            assert _rel(p["stress"], q["stress"]) < RTOL and _rel(p["strain"], q["strain"]) < RTOL
    for f, g in zip(r["element_fields"], c["element_fields"]):
        assert np.array_equal(f["ids"], g["ids"]) and f["sets"] == g["sets"] and np.array_equal(f["set"], g["set"])
        np.testing.assert_allclose(f["volume"], g["volume"], rtol=1e-12)
        assert _rel(f["stress"], g["stress"]) < RTOL and _rel(f["strain"], g["strain"]) < RTOL


def _compare_nodal(ours, frd):
    """The nodal fields of ``fe.solve(fields=True)`` (what the FEM result objects show) against CalculiX's .frd:
    the same nodes, displacements, stresses and strains. The .frd holds 6 significant digits (``1.23456E+01``)
    and CalculiX extrapolates with five-decimal coefficients (its nodal values 1e-5 low), so 2e-5 of the largest
    value is asserted."""
    assert len(ours) == len(frd)
    for f, g in zip(ours, frd):
        assert np.array_equal(f["nodes"], g["nodes"])
        for key in ("U", "S", "E"):
            assert _rel(f[key], g[key]) < 2e-5, key


@pytest.mark.parametrize("bc", ["uniaxial", "kubc", "pbc"])
def test_fe_agrees_with_calculix(bc, quadratic, periodic):
    s = periodic if bc == "pbc" else quadratic
    a = s["arrays"]
    assert a["tets"].shape[1] == (4 if bc == "pbc" else 10)
    c = elastic.solve(a, s["materials"], s["origin"], s["size"], bc=bc, work_dir=str(s["folder"] / bc),
                      phase_averages=True, solver="SPOOLES", fields=True)
    # scipy-direct (SuperLU) is left out: the same direct solution as MUMPS, 20 to 45 s on these meshes (its
    # numbers are tested on small meshes in tests/core/test_fe.py)
    for engine in ["auto"] + [e for e in fe.available() if e != "scipy-direct"]:
        r = fe.solve(a, s["materials"], s["origin"], s["size"], bc=bc, engine=engine, fields=engine == "auto")
        assert r["bc"] == bc and r["strain"] == c["strain"] and not r.get("warnings"), engine
        _compare(r, c)
        if engine == "auto":
            _compare_nodal(r["fields"], c["fields"])
        if bc == "pbc":
            assert r["ties"] == c["ties"] and r["ties_interpolated"] == c["ties_interpolated"] == 0

