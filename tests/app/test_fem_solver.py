"""FEM's own CalculiX run on a MesoPack analysis (issue 21, item 1): ``make_fem_analysis(load="uniaxial")`` adds
FEM displacement constraints with MesoPack's uniaxial boundary conditions, FEM's writer puts exactly MesoPack's
node sets into its input, FEM's run gives the E that ``api.solve_elastic(bc="uniaxial")`` gives, and the
constraints follow a rebuilt mesostructure."""

import os
import re
import shutil

import numpy as np
import pytest

import FreeCAD

from lattice import lattice

from freecad.mesopack import api
from freecad.mesopack.fem.analysis import gmsh_mesh_of
from freecad.mesopack.fem.elastic import box_faces
from freecad.mesopack.fem.gmshpatch import mesh_arrays
from freecad.mesopack.objects.mesostructure import (CORNER_ROLES, LOAD_ROLES, SUPPORT_POINTS_ROLE, boundary_elements,
                                                    corner_reference, detach_role_references, follow_fem_compound,
                                                    outputs)

STRAIN = 1e-4
#: the analysis' default material cards (mortar 25000 MPa / 0.2, aggregate 60000 MPa / 0.25)
E_MORTAR, E_AGGREGATE = 25000.0, 60000.0
needs_ccx = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")


def _build(doc, tmp_path, m, name="lat"):
    p = tmp_path / f"{name}.json"
    m.save(str(p))
    return api.build(doc, str(p))


def _loads(an):
    """{MesoPackRole: constraint} of the analysis' displacement constraints."""
    return {o.MesoPackRole: o for o in an.Group if o.isDerivedFrom("Fem::ConstraintDisplacement")}


def _value(q):
    return float(getattr(q, "Value", q))


def _solver(an):
    return [o for o in an.Group if "Solver" in getattr(getattr(o, "Proxy", None), "Type", "")][0]


def _nsets(text):
    """{set name: [node ids]} of the ``*NSET`` blocks of a CalculiX input."""
    sets, cur = {}, None
    for ln in text.splitlines():
        head = ln.replace(" ", "").upper()
        if head.startswith("*NSET,NSET="):
            cur = ln.split("=", 1)[1].strip()
            sets[cur] = []
        elif ln.startswith("*"):
            cur = None
        elif cur is not None and ln.strip():
            sets[cur] += [int(x) for x in ln.split(",") if x.strip()]
    return sets


def _total_force(dat, set_name):
    """The total force (fx, fy, fz) CalculiX printed for ``set_name`` (``*NODE PRINT, TOTALS=ONLY``)."""
    lines = open(dat).read().splitlines()
    for k, ln in enumerate(lines):
        if re.match(rf"\s*total force \(fx,fy,fz\) for set {re.escape(set_name.upper())} and time", ln):
            for nxt in lines[k + 1:k + 4]:
                if len(nxt.split()) == 3:
                    return np.array([float(v) for v in nxt.split()])
    raise AssertionError(f"no total force for {set_name} in {dat}")


def _mesopack_sets(mesh, meso):
    """MesoPack's own uniaxial node sets (``fem.elastic.write_inp``): {role: sorted node tags}."""
    arrays = mesh_arrays(mesh)
    m = meso.Proxy.mesostructure(meso)
    nodes, tags = arrays["nodes"], arrays["tags"]
    faces = box_faces(nodes, m.origin, m.size)
    z0 = faces["z0"]
    o, L = np.asarray(m.origin, float), np.asarray(m.size, float)
    a = z0[np.argmin(np.abs(nodes[z0, 0] - o[0]) + np.abs(nodes[z0, 1] - o[1]))]
    b = z0[np.argmin(np.abs(nodes[z0, 0] - o[0] - L[0]) + np.abs(nodes[z0, 1] - o[1]))]
    return {"load_base": sorted(tags[z0].tolist()), "load_top": sorted(tags[faces["z1"]].tolist()),
            "load_corner_xy": [int(tags[a])], "load_corner_y": [int(tags[b])]}


def _ccxtools(an, work, run=True):
    """FEM's own CcxTools steps on the analysis: (FemToolsCcx, its input text)."""
    from femtools import ccxtools
    fea = ccxtools.FemToolsCcx(an, _solver(an))
    fea.update_objects()
    os.makedirs(work)
    fea.setup_working_dir(work)
    if run:
        fea.setup_ccx()
    message = fea.check_prerequisites()
    assert not message, message
    fea.write_inp_file()
    assert os.path.dirname(fea.inp_file_name) == work
    if run:
        fea.ccx_run()
        fea.load_results()
    return fea, open(fea.inp_file_name).read()


def _fem_modulus(dat, an, size):
    """E from the top constraint's total reaction in FEM's .dat (and the base's, which must balance it)."""
    loads = _loads(an)
    top = _total_force(dat, loads["load_top"].Name)
    base = _total_force(dat, loads["load_base"].Name)
    assert base[2] == pytest.approx(-top[2], rel=1e-6)
    return top[2] / (size[0] * size[1]) / STRAIN


def _check_constraints(an, meso):
    """The four constraints reference the compound's named boundaries and hold MesoPack's directions."""
    fem = outputs(meso)["fem"]
    lz = float(meso.Proxy.mesostructure(meso).size[2])
    loads = _loads(an)
    assert set(loads) == set(LOAD_ROLES)
    held = {"load_base": {"z": 0.0}, "load_corner_xy": {"x": 0.0, "y": 0.0}, "load_corner_y": {"y": 0.0},
            "load_top": {"z": STRAIN * lz}}
    helpers = [o for o in an.Group if getattr(o, "MesoPackRole", "") == SUPPORT_POINTS_ROLE]
    assert len(helpers) == 1 and helpers[0].MesoPackCompound == fem
    for role, c in loads.items():
        if role in CORNER_ROLES:
            # on the helper's vertex (FEM's vertex constraint computes the volume of the shape it references),
            # which lies at the compound's named corner
            assert c.References == [corner_reference(helpers[0], role)], role
            p = helpers[0].Shape.getElement(c.References[0][1][0]).Point
            q = fem.Shape.getElement(boundary_elements(fem, LOAD_ROLES[role])[0]).Point
            assert (p - q).Length == 0.0, (role, p, q)
        else:
            assert c.References == [(fem, boundary_elements(fem, LOAD_ROLES[role]))], role
        for ax in "xyz":
            want = held[role].get(ax)
            assert getattr(c, f"{ax}Free") is (want is None), (role, ax)
            if want is not None:
                assert _value(getattr(c, f"{ax}Displacement")) == pytest.approx(want, rel=1e-12, abs=0), (role, ax)
            if f"{ax}Fix" in c.PropertiesList:  # FreeCAD 0.20
                assert getattr(c, f"{ax}Fix") is (want == 0.0), (role, ax)
    assert loads["load_top"].MesoPackStrain == STRAIN
    return loads


def test_uniaxial_constraints_give_fems_writer_mesopacks_node_sets(built, tmp_path):
    """The constraints, and what FEM's own CalculiX writer makes of them: the node sets of MesoPack's uniaxial
    boundary conditions, exactly (the base and top faces' nodes, the two corner nodes), the top displaced by
    strain * Lz. Writes only (runs without CalculiX)."""
    meso, m = built
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15)
    loads = _check_constraints(an, meso)
    assert [o.Label for o in loads.values()]  # readable labels, not the names
    assert all(o.Label != o.Name for o in loads.values())
    api.mesh(an)
    fea, text = _ccxtools(an, str(tmp_path / "ccx"), run=False)
    sets = _nsets(text)
    ours = _mesopack_sets(gmsh_mesh_of(an), meso)
    for role, c in loads.items():
        assert sorted(sets[c.Name]) == ours[role], role
    assert len(ours["load_base"]) > 100 and len(ours["load_top"]) > 100
    top = loads["load_top"].Name
    assert re.search(rf"^{top},3,3,(0\.01|1(\.0*)?E-0?2)\s*$", text, re.M | re.I), text[text.find(top + ",3"):][:80]
    assert f"*NODE PRINT, NSET={top}, TOTALS=ONLY" in text
    # another strain: the top follows it
    an2 = api.make_fem_analysis(meso, size="coarse", strain=-2.5e-4)
    c2 = _loads(an2)["load_top"]
    assert _value(c2.zDisplacement) == pytest.approx(-2.5e-4 * 100.0, rel=1e-12)
    assert c2.MesoPackStrain == -2.5e-4


@needs_ccx
def test_fem_ccxtools_run_gives_mesopacks_modulus(built, tmp_path):
    """FEM's own CcxTools path (check, write, run, load results) on the analysis as made: a result object with
    every node's displacement and von Mises stress, the top displaced by strain * Lz, and E from the top's total
    reaction in FEM's .dat equal to MesoPack's own uniaxial solve of the same mesh (measured on 0.20.2: 26580.72
    MPa both, the .dat's 7 digits)."""
    meso, m = built
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15)
    api.mesh(an)
    fea, _text = _ccxtools(an, str(tmp_path / "ccx"))
    mesh = gmsh_mesh_of(an)
    n = mesh.FemMesh.NodeCount
    results = [o for o in an.Group if o.isDerivedFrom("Fem::FemResultObject")]
    assert len(results) == 1
    res = results[0]
    assert len(res.DisplacementVectors) == n and len(res.vonMises) == n
    uz = np.array([v.z for v in res.DisplacementVectors])
    assert uz.max() == pytest.approx(STRAIN * 100.0, rel=1e-9)
    assert max(res.vonMises) > 0
    dat = os.path.splitext(fea.inp_file_name)[0] + ".dat"
    e_fem = _fem_modulus(dat, an, (100.0, 100.0))
    e_own = api.solve_elastic(meso, bc="uniaxial", work_dir=str(tmp_path / "own"))["E"]
    print(f"E: FEM's CalculiX run {e_fem:.2f} MPa, solve_elastic {e_own:.2f} MPa")
    assert e_fem == pytest.approx(e_own, rel=5e-3)
    assert e_fem == pytest.approx(e_own, rel=1e-5)  # the same system: the .dat's 7 digits
    assert 1.02 * E_MORTAR < e_fem < E_AGGREGATE  # both materials took part


@needs_ccx
def test_new_calculix_solver_object_runs_the_uniaxial_test(built, tmp_path):
    """FreeCAD 1.1's CalculiX solver object (``makeSolverCalculiX``, ``CalculiXTools``) runs the same
    analysis and gives the same E."""
    tools_mod = pytest.importorskip("femsolver.calculix.calculixtools",
                                    reason="FreeCAD without the CalculiX solver object of 1.1")
    import ObjectsFem
    meso, m = built
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15, solver=False)
    api.mesh(an)
    solver = ObjectsFem.makeSolverCalculiX(meso.Document, "NewCalculiX")
    an.addObject(solver)
    solver.WorkingDirectory = str(tmp_path / "ccx_new")
    os.makedirs(solver.WorkingDirectory)
    tools = tools_mod.CalculiXTools(solver)
    assert tools.run(blocking=True)
    assert tools.process.exitCode() == 0
    # the results were read (the finished signal, emitted while waiting): a pipeline and the .dat text
    assert [r for r in solver.Results if r.isDerivedFrom("Fem::FemPostPipeline")]
    texts = [r for r in solver.Results if r.isDerivedFrom("App::TextDocument")]
    assert texts and "total force" in texts[0].Text
    dats = [f for f in os.listdir(solver.WorkingDirectory) if f.endswith(".dat")]
    assert len(dats) == 1, os.listdir(solver.WorkingDirectory)
    e_fem = _fem_modulus(os.path.join(solver.WorkingDirectory, dats[0]), an, (100.0, 100.0))
    e_own = api.solve_elastic(meso, bc="uniaxial", work_dir=str(tmp_path / "own"))["E"]
    print(f"E: FEM's CalculiX solver object {e_fem:.2f} MPa, solve_elastic {e_own:.2f} MPa")
    assert e_fem == pytest.approx(e_own, rel=1e-5)
    assert 1.02 * E_MORTAR < e_fem < E_AGGREGATE


def test_no_load_and_bad_load(built):
    """``load=None`` adds no constraint; an unknown load or a bad strain is refused before the document is
    touched."""
    meso, m = built
    doc = meso.Document
    an = api.make_fem_analysis(meso, size="coarse", load=None)
    assert not [o for o in an.Group if o.isDerivedFrom("Fem::Constraint")]
    assert not [o for o in doc.Objects if o.isDerivedFrom("Fem::Constraint")]
    before = sorted(o.Name for o in doc.Objects)
    for kw, match in (({"load": "biaxial"}, "unknown load 'biaxial'"), ({"load": "Uniaxial"}, "unknown load"),
                      ({"strain": 0.0}, "strain must be a finite number other than 0"),
                      ({"strain": float("nan")}, "strain must be"), ({"strain": "big"}, "strain must be a number")):
        with pytest.raises(ValueError, match=match):
            api.make_fem_analysis(meso, size="coarse", **kw)
        assert sorted(o.Name for o in doc.Objects) == before, kw


def test_missing_corner_takes_the_nearest_base_vertex(built, monkeypatch):
    """A corner that ``Boundaries`` does not name: the support goes to the base vertex nearest to it, with a
    warning; a missing base face is a clear error, and nothing is added."""
    meso, m = built
    doc = meso.Document
    fem = outputs(meso)["fem"]
    full = dict(fem.Boundaries)
    warnings = []
    monkeypatch.setattr(FreeCAD.Console, "PrintWarning", lambda text: warnings.append(text))
    fem.Boundaries = {k: v for k, v in full.items() if k != "c100"}
    an = api.make_fem_analysis(meso, size="coarse")
    for role, key in (("load_corner_y", "c100"), ("load_corner_xy", "c000")):
        ref = _loads(an)[role].References[0]
        assert ref[0].MesoPackRole == SUPPORT_POINTS_ROLE
        assert (ref[0].Shape.getElement(ref[1][0]).Point - fem.Shape.getElement(full[key]).Point).Length == 0.0
    assert any("no vertex at the corner c100 (100, 0, 0)" in w and full["c100"] in w for w in warnings), warnings
    fem.Boundaries = {k: v for k, v in full.items() if k != "z1"}
    before = sorted(o.Name for o in doc.Objects)
    with pytest.raises(ValueError, match="names no z1 .*rerun"):
        api.make_fem_analysis(meso, size="coarse")
    assert sorted(o.Name for o in doc.Objects) == before


def test_rerun_moves_the_constraints_to_the_new_compound(doc, tmp_path):
    """A rerun with another packing (80 mm, periodic: aggregates cut by the box give the base and top several
    faces): the constraints reference the new compound's named faces and corners, the top displacement follows
    the new height, FEM's writer puts MesoPack's node sets of the remeshed analysis into its input, and (with
    CalculiX) FEM's own run still gives MesoPack's E (linear tetrahedra here: small and fast)."""
    meso = _build(doc, tmp_path, lattice(2, seed=5))
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15, order="1st")
    fem = outputs(meso)["fem"]
    old = {role: list(c.References) for role, c in _loads(an).items()}
    new = lattice(2, size=80.0, boundary="periodic", shift=0.15, fill=0.7, seed=7)
    meso.Proxy.run(meso, meso=new)
    assert outputs(meso)["fem"] is fem
    loads = _check_constraints(an, meso)
    assert len(boundary_elements(fem, "z0")) > 1 and len(boundary_elements(fem, "z1")) > 1
    assert loads["load_base"].References != old["load_base"]
    assert _value(loads["load_top"].zDisplacement) == pytest.approx(STRAIN * 80.0, rel=1e-12)
    assert not any(str(s).startswith("?") for c in loads.values() for r in c.References for s in r[1])
    # what a rebuild does around the shape assignment: the load references come off, and back from Boundaries
    detached = detach_role_references(fem)
    assert {o.MesoPackRole for o, _refs in detached} == {"load_base", "load_top", "matrix", "aggregates"}
    assert all(not c.References for role, c in loads.items() if role not in CORNER_ROLES)
    follow_fem_compound(fem, detached)
    _check_constraints(an, meso)
    api.mesh(an)
    run = shutil.which("ccx") is not None
    fea, text = _ccxtools(an, str(tmp_path / "ccx"), run=run)
    sets = _nsets(text)
    ours = _mesopack_sets(gmsh_mesh_of(an), meso)
    for role, c in loads.items():
        assert sorted(sets[c.Name]) == ours[role], role
    if not run:
        return
    e_fem = _fem_modulus(os.path.splitext(fea.inp_file_name)[0] + ".dat", an, (80.0, 80.0))
    e_own = api.solve_elastic(meso, bc="uniaxial", work_dir=str(tmp_path / "own"))["E"]
    print(f"E after the rerun: FEM's CalculiX run {e_fem:.2f} MPa, solve_elastic {e_own:.2f} MPa")
    assert e_fem == pytest.approx(e_own, rel=1e-5)
    assert 1.02 * E_MORTAR < e_fem < E_AGGREGATE
