"""Elastic analyses with CalculiX on MesoPack meshes: exact on a homogeneous specimen, bounded on composites,
clear errors."""

import shutil

import pytest

from lattice import corner_plate, lattice

from freecad.mesopack import api
from freecad.mesopack.fem.elastic import ElasticError

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")

SAME = {"E": 30000.0, "nu": 0.2}


@pytest.fixture
def meshed(doc, tmp_path):
    m = lattice(2, seed=5)
    p = tmp_path / "lat.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    api.make_fem_analysis(meso, size="coarse", characteristic_length=15)
    return meso


@pytest.mark.parametrize("bc", ["uniaxial", "kubc"])
def test_homogeneous_specimen_gives_the_material(meshed, bc, tmp_path):
    """Both phases of the same material: the apparent E and nu are the material's (the mesh, the boundary
    conditions and the averaging are then exact up to the solver's precision)."""
    r = api.solve_elastic(meshed, bc=bc, mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / bc))
    assert r["E"] == pytest.approx(SAME["E"], rel=5e-3)
    assert r["nu"] == pytest.approx(SAME["nu"], rel=5e-3)
    assert r["elements"] > 1000 and 0 < r["fraction"] < 0.3
    if bc == "kubc":
        import numpy as np
        from freecad.mesopack.core.micromech import iso_stiffness
        np.testing.assert_allclose(np.array(r["C"]), iso_stiffness(SAME["E"], SAME["nu"]), atol=1e-3 * SAME["E"])


def test_composite_within_bounds(meshed, tmp_path):
    """Stiffer aggregates: the apparent moduli lie between the Reuss and Voigt averages at the mesh's own
    fraction (a theorem for these boundary conditions), and close to the Hashin-Shtrikman range (the
    effective modulus; an apparent one of a small specimen may leave it slightly)."""
    agg = {"E": 70000.0, "nu": 0.2}
    mor = {"E": 25000.0, "nu": 0.2}
    u = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "u"))
    k = api.solve_elastic(meshed, bc="kubc", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "k"))
    f = u["fraction"]
    voigt = (1 - f) * mor["E"] + f * agg["E"]
    reuss = 1 / ((1 - f) / mor["E"] + f / agg["E"])
    from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman
    hs = hashin_shtrikman(*bulk_shear(mor["E"], mor["nu"]), *bulk_shear(agg["E"], agg["nu"]), f)
    for r in (u, k):
        assert reuss < r["E"] < voigt, (r["E"], reuss, voigt)
        assert 0.99 * hs["E_lower"] < r["E"] < 1.01 * hs["E_upper"], (r["E"], hs)
    assert k["C"] is not None and u["C"] is None


def test_missing_material_is_a_clear_error(meshed, tmp_path):
    from freecad.mesopack.fem.analysis import find_analysis
    an = find_analysis(meshed)[-1]
    for o in list(an.Group):
        if getattr(o, "MesoPackRole", "") == "aggregates" and hasattr(o, "Material"):
            an.Document.removeObject(o.Name)
    with pytest.raises(ElasticError, match="no material for the aggregates"):
        api.solve_elastic(meshed, bc="uniaxial", work_dir=str(tmp_path / "x"))
    with pytest.raises(ElasticError, match="unknown boundary condition"):
        api.solve_elastic(meshed, bc="periodic-ish", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "y"))


def test_iterative_solver_agrees_with_the_direct_one(meshed, tmp_path):
    agg = {"E": 70000.0, "nu": 0.2}
    mor = {"E": 25000.0, "nu": 0.2}
    d = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate=agg, solver="SPOOLES",
                          work_dir=str(tmp_path / "d"))
    i = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate=agg, solver="ITERATIVE CHOLESKY",
                          work_dir=str(tmp_path / "i"))
    assert d["solver"] == "SPOOLES" and i["solver"] == "ITERATIVE CHOLESKY"
    # CalculiX's CG stops at its own (fixed) tolerance: E agreed to 4e-4 here (0.20 and 1.0); nu, from the small
    # lateral displacements, to 0.55 % on FreeCAD 1.0's mesh (Gmsh 4.13)
    assert i["E"] == pytest.approx(d["E"], rel=1e-3) and i["nu"] == pytest.approx(d["nu"], rel=1e-2)


def test_phase_averages(meshed, tmp_path):
    """KUBC: on a homogeneous specimen every phase's mean strain is the imposed strain; on a composite the
    volume-weighted phase means of the stress add up to the mean stress from the boundary reactions (two
    independent computations), and the aggregates carry more stress than the mortar."""
    import numpy as np
    h = api.solve_elastic(meshed, bc="kubc", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "h"))
    eps = 1e-4
    for role in ("matrix", "aggregates"):
        for case, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))):
            want = np.zeros(6)
            col = {(0, 0): 0, (1, 1): 1, (2, 2): 2, (0, 1): 3, (0, 2): 4, (1, 2): 5}[(i, j)]  # CalculiX order
            want[col] = eps if i == j else eps / 2
            np.testing.assert_allclose(h["phases"][role][case]["strain"], want, atol=2e-3 * eps)
    c = api.solve_elastic(meshed, bc="kubc", mortar={"E": 25000.0, "nu": 0.2}, aggregate={"E": 70000.0, "nu": 0.2},
                          work_dir=str(tmp_path / "c"))
    C = np.array(c["C"])
    V = sum(c["phases"][r][0]["volume"] for r in ("matrix", "aggregates"))
    assert V == pytest.approx(1e6, rel=1e-6)
    ccx_order = [0, 1, 2, 5, 4, 3]  # CalculiX xx yy zz xy xz yz -> Voigt xx yy zz yz xz xy
    for case in range(6):
        mean = sum(np.array(c["phases"][r][case]["stress"]) * c["phases"][r][case]["volume"]
                   for r in ("matrix", "aggregates")) / V
        np.testing.assert_allclose(mean[ccx_order], C[:, case] * eps, rtol=0, atol=1e-6 * abs(C[case, case]) * eps)
    s_agg = c["phases"]["aggregates"][0]["stress"][0]
    s_mor = c["phases"]["matrix"][0]["stress"][0]
    assert s_agg > s_mor > 0


@pytest.fixture
def periodic_meshed(doc, tmp_path):
    """A periodic structure whose aggregates cross the box faces (trimmed, with their periodic images), meshed
    through MesoPack's mesh object: opposite faces meshed alike."""
    m = lattice(2, boundary="periodic", shift=0.5, seed=12)
    p = tmp_path / "per.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    assert meso.NumberOfAggregates > len(m)  # trimmed periodic images
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=15, order="1st")
    api.mesh(an)
    return meso


def test_pbc_homogeneous_exact_and_composite_ordered(periodic_meshed, tmp_path):
    """Periodic boundary conditions: the mesh is periodic (every tie node to node); a homogeneous specimen gives
    the material's stiffness tensor; on the composite the phase-averaged stress equals the stress from the
    boundary forces, and the moduli are ordered KUBC >= PBC, inside the Hashin-Shtrikman bounds."""
    import numpy as np
    from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman, iso_stiffness
    h = api.solve_elastic(periodic_meshed, bc="pbc", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "h"))
    assert h["ties"] > 1000 and h["ties_interpolated"] == 0 and not h.get("warnings")
    import json
    with open(h["json"]) as f:  # the result file
        saved = json.load(f)
    assert saved["E"] == h["E"] and saved["C"] == h["C"] and saved["bc"] == "pbc"
    np.testing.assert_allclose(np.array(h["C"]), iso_stiffness(SAME["E"], SAME["nu"]), atol=1e-4 * SAME["E"])
    mor, agg = {"E": 25000.0, "nu": 0.2}, {"E": 70000.0, "nu": 0.2}
    p = api.solve_elastic(periodic_meshed, bc="pbc", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "p"))
    k = api.solve_elastic(periodic_meshed, bc="kubc", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "k"))
    C = np.array(p["C"])
    V = sum(p["phases"][r][0]["volume"] for r in ("matrix", "aggregates"))
    assert V == pytest.approx(1e6, rel=1e-6)
    ccx_order = [0, 1, 2, 5, 4, 3]
    for case in range(6):
        mean = sum(np.array(p["phases"][r][case]["stress"]) * p["phases"][r][case]["volume"]
                   for r in ("matrix", "aggregates")) / V
        np.testing.assert_allclose(mean[ccx_order], C[:, case] * 1e-4, rtol=0, atol=5e-3 * abs(C[case, case]) * 1e-4)
    hs = hashin_shtrikman(*bulk_shear(mor["E"], mor["nu"]), *bulk_shear(agg["E"], agg["nu"]), p["fraction"])
    assert hs["E_lower"] < p["E"] < hs["E_upper"]
    assert k["E"] > p["E"]


def test_corner_pocket_meshes_periodically_and_solves(doc, tmp_path):
    """A periodic packing whose inclusion cuts a box corner off the matrix (the trim merges it into the
    aggregate): the specimen builds, meshes periodically (every PBC tie node to node) and a homogeneous specimen
    gives the material's stiffness."""
    import numpy as np
    from freecad.mesopack.core.micromech import iso_stiffness
    from freecad.mesopack.geometry import build_geometry
    m = corner_plate()[0]
    assert len(build_geometry(m).pockets) == 1
    p = tmp_path / "corner.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    an = api.make_fem_analysis(meso, size="coarse", characteristic_length=4.0, order="1st")
    api.mesh(an)
    # MesoPack's own engine, which solves CalculiX's system (tests/app/test_fe_vs_calculix.py) in seconds: the rim of
    # the plate makes the mesh fine, and CalculiX took 388 s for the six PBC cases of a thinner plate's mesh
    h = api.solve_elastic(meso, bc="pbc", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "h"), results=False,
                          engine="auto")
    assert h["ties"] > 100 and h["ties_interpolated"] == 0 and not h.get("warnings")
    np.testing.assert_allclose(np.array(h["C"]), iso_stiffness(SAME["E"], SAME["nu"]), atol=1e-4 * SAME["E"])


def test_calculix_output_larger_than_a_pipe_does_not_block(meshed, tmp_path, monkeypatch):
    """CalculiX's iterative solver prints a lot; its output went to a pipe read only after it ended, so on a
    large PBC run (68,900 elements) CalculiX blocked for good once the pipe was full. A CalculiX that first
    prints 1 MB must finish (the wrapper gives up after 120 s, so a regression fails instead of hanging)."""
    import os
    import stat
    from freecad.mesopack.fem import elastic
    real = elastic.ccx_binary()
    wrapper = tmp_path / "ccx_chatty"
    wrapper.write_text("#!/bin/sh\nexec timeout 120 sh -c 'head -c 1000000 /dev/zero | tr \"\\\\000\" x; echo; "
                       f"exec {real} \"$@\"' ccx \"$@\"\n")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setattr(elastic, "ccx_binary", lambda: str(wrapper))
    r = api.solve_elastic(meshed, bc="uniaxial", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "chatty"))
    assert r["E"] == pytest.approx(SAME["E"], rel=5e-3)
    log = open(os.path.join(r["work_dir"], "elastic_uniaxial.log")).read()
    assert log.count("x") >= 1000000  # the whole output is in the log


def test_materials_per_size_class(meshed, tmp_path):
    """Aggregate materials per size class: every class given the aggregate material reproduces the one-material
    run; the class element sets hold the classes' volumes (against the exact ellipsoid volumes); softening one
    class lowers E, and bad keys or materials are clear errors."""
    agg = {"E": 70000.0, "nu": 0.2}
    mor = {"E": 25000.0, "nu": 0.2}
    m = meshed.Proxy.mesostructure(meshed)
    classes = m.classes()
    assert len(classes) >= 2
    one = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "one"))
    per = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate={c: agg for c in classes},
                            work_dir=str(tmp_path / "per"))
    assert per["E"] == pytest.approx(one["E"], rel=1e-9) and per["nu"] == pytest.approx(one["nu"], rel=1e-9)
    assert set(per["phases"]) == {"matrix"} | {f"aggregates {c:g} mm" for c in classes}
    vol = m.volumes()
    total = sum(per["phases"][f"aggregates {c:g} mm"][0]["volume"] for c in classes)
    assert total == pytest.approx(one["phases"]["aggregates"][0]["volume"], rel=1e-9)
    for c in classes:
        assert per["phases"][f"aggregates {c:g} mm"][0]["volume"] == pytest.approx(vol[m.sieve == c].sum(), rel=0.03)
    soft = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate={str(classes[0]): mor},  # a key as text
                             work_dir=str(tmp_path / "soft"))
    assert soft["materials"][f"aggregates {classes[0]:g} mm"] == {"E": mor["E"], "nu": mor["nu"]}
    from FreeCAD import Units
    from freecad.mesopack.fem.analysis import find_analysis
    card = [o.Material for o in find_analysis(meshed)[-1].Group
            if getattr(o, "MesoPackRole", "") == "aggregates" and hasattr(o, "Material")][0]
    assert soft["materials"][f"aggregates {classes[-1]:g} mm"]["E"] == pytest.approx(  # not given: the card's
        Units.Quantity(card["YoungsModulus"]).getValueAs("MPa").Value)
    allmor = api.solve_elastic(meshed, bc="uniaxial", mortar=mor, aggregate=mor, work_dir=str(tmp_path / "mor"))
    assert allmor["E"] < soft["E"] < one["E"]
    with pytest.raises(ElasticError, match="no size class of 999 mm"):
        api.solve_elastic(meshed, bc="uniaxial", aggregate={999: agg}, work_dir=str(tmp_path / "x"))
    with pytest.raises(ElasticError, match="nu must lie in"):
        api.solve_elastic(meshed, bc="uniaxial", aggregate={classes[0]: {"E": 1.0, "nu": 0.5}},
                          work_dir=str(tmp_path / "y"))
    with pytest.raises(ElasticError, match="E must be a positive"):
        api.solve_elastic(meshed, bc="uniaxial", mortar={"E": -1, "nu": 0.2}, work_dir=str(tmp_path / "z"))


def test_direct_solver_out_of_memory_falls_back_to_the_iterative_one(meshed, tmp_path, monkeypatch):
    """A direct solve that runs out of memory is solved again with the iterative solver (solver="auto"), with a
    warning; asked for explicitly, it is a clear error. The stand-in CalculiX fails the way CalculiX 2.20 does
    under an address-space limit (measured: "*ERROR in u_calloc: error allocating memory", exit 16) when the
    input asks for SPOOLES, and runs the real one otherwise; it also records the limit it was started with."""
    import stat
    from freecad.mesopack.fem import elastic
    real = elastic.ccx_binary()
    wrapper = tmp_path / "ccx_small_memory"
    wrapper.write_text("#!/bin/sh\nulimit -v >> limits.txt\n"
                       "if grep -q 'SOLVER=SPOOLES' \"$2.inp\"; then "
                       "echo ' *ERROR in u_calloc: error allocating memory';"
                       f" exit 16; fi\nexec {real} \"$@\"\n")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setattr(elastic, "ccx_binary", lambda: str(wrapper))
    r = api.solve_elastic(meshed, bc="uniaxial", mortar=SAME, aggregate=SAME, memory_limit=3000,
                          work_dir=str(tmp_path / "auto"))
    assert r["solver"] == "ITERATIVE CHOLESKY" and r["memory_limit_mb"] == 3000
    assert any("ran out of memory" in w and "ITERATIVE CHOLESKY" in w for w in r["warnings"])
    assert r["E"] == pytest.approx(SAME["E"], rel=5e-3) and "ccx_direct_failed" in r["times"]
    limits = (tmp_path / "auto" / "limits.txt").read_text().split()
    assert limits == [str(3000 * 1024)] * 2  # both runs under the limit (ulimit -v is in kB)
    with pytest.raises(ElasticError, match="ran out of memory with SPOOLES.*ITERATIVE CHOLESKY"):
        api.solve_elastic(meshed, bc="uniaxial", mortar=SAME, aggregate=SAME, solver="SPOOLES",
                          work_dir=str(tmp_path / "direct"))
    monkeypatch.setenv("MESOPACK_CCX_MEMORY", "lots")
    with pytest.raises(ElasticError, match="MESOPACK_CCX_MEMORY must be a number"):
        api.solve_elastic(meshed, bc="uniaxial", mortar=SAME, aggregate=SAME, work_dir=str(tmp_path / "env"))


def test_memory_limit_default():
    from freecad.mesopack.fem.elastic import MEMORY_FLOOR, memory_limit_mb
    assert memory_limit_mb(0) is None and memory_limit_mb(100) == MEMORY_FLOOR and memory_limit_mb(2048) == 2048
    with open("/proc/meminfo") as f:
        avail = [int(ln.split()[1]) for ln in f if ln.startswith("MemAvailable")][0] / 1024
    assert 0.8 * avail < memory_limit_mb() <= 0.9 * avail * 1.05


def test_own_engine_through_the_api(meshed, tmp_path):
    """``api.solve_elastic(engine="auto")``: MesoPack's own solver on the analysis' mesh gives CalculiX's numbers
    (the same system) and FEM result objects as CalculiX's (the same node numbers, displacements and von Mises
    stresses to the .frd's precision, and MesoPack's properties)."""
    import numpy as np
    mor, agg = {"E": 25000.0, "nu": 0.2}, {"E": 70000.0, "nu": 0.2}
    c = api.solve_elastic(meshed, bc="kubc", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "c"))
    doc = meshed.Document
    ref = {n: (list(doc.getObject(n).NodeNumbers), np.array(doc.getObject(n).vonMises),
               np.array([tuple(v) for v in doc.getObject(n).DisplacementVectors])) for n in c["results"]}
    o = api.solve_elastic(meshed, bc="kubc", mortar=mor, aggregate=agg, work_dir=str(tmp_path / "o"), engine="auto")
    C, Co = np.array(c["C"]), np.array(o["C"])
    np.testing.assert_allclose(Co, C, rtol=0, atol=1e-6 * np.abs(C).max())
    assert o["E"] == pytest.approx(c["E"], rel=1e-6) and o["engine"] != "calculix"
    assert o["statistics"] and o["fraction"] == pytest.approx(c["fraction"])
    assert o["results"] == c["results"]  # the same objects' names: CalculiX's results replaced
    for n in o["results"]:
        r = doc.getObject(n)
        ids, vm, u = ref[n]
        assert list(r.NodeNumbers) == ids
        assert np.abs(np.array(r.vonMises) - vm).max() < 2e-5 * vm.max()
        du = np.array([tuple(v) for v in r.DisplacementVectors]) - u
        assert np.abs(du).max() < 2e-5 * np.abs(u).max()
        assert r.YoungsModulus.getValueAs("MPa").Value == pytest.approx(o["E"], rel=1e-9)
    import json
    assert json.load(open(o["json"]))["E"] == o["E"]
    with pytest.raises(ElasticError, match="unknown engine"):
        api.solve_elastic(meshed, bc="kubc", mortar=mor, aggregate=agg, engine="cholesky")
