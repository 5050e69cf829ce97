"""The FreeCAD functions MesoPack replaces (fem/patches.py): each is the one it was checked against on the running
FreeCAD (this test fails loudly when FreeCAD changes one), applies to MesoPack mesh objects only, and none is
replaced when the preference is off or the method is not the checked one."""

import types

import pytest

from freecad.mesopack.fem import fastrefs, patches


def _cls():
    from femmesh import gmshtools
    return gmshtools.GmshTools


def test_every_replaced_method_is_the_checked_one():
    """FreeCAD's own method (behind the wrapper) has the fingerprint it had when the wrapper was checked on this
    FreeCAD series; every checked method exists. When this fails, FreeCAD changed the method: read the new one,
    check the wrapper against it, and add its fingerprint (tools/fem_fingerprints.py) to patches.CHECKED."""
    patches.install()
    ser = patches.series()
    cls = _cls()
    checked = {name: fps[ser] for name, fps in patches.CHECKED.items() if ser in fps}
    assert checked, f"no wrapper was checked on FreeCAD {ser}: MesoPack meshes there without its repair and report"
    for name in patches.PATCHES:
        present = cls.__dict__.get(name)
        if name not in checked:
            assert present is None or not hasattr(present, "_mesopack_original"), name
            continue
        assert present is not None, f"FreeCAD {ser}'s GmshTools has no {name} any more"
        orig = getattr(present, "_mesopack_original", None)
        assert orig is not None, f"GmshTools.{name} is not wrapped: {patches.status().get(name)}"
        fp = patches.fingerprint(orig)
        assert fp in checked[name], (f"FreeCAD {ser} changed GmshTools.{name} (fingerprint {fp}, checked: "
                                     f"{sorted(checked[name])}): check MesoPack's wrapper against it")
    assert all(patches.status()[n] == "wrapped" for n in checked)


def test_a_changed_method_is_left_alone():
    """A method whose source is not the checked one is not wrapped, and the status says why."""
    class GmshTools:
        def write_geo(self):
            return "FreeCAD's own"

    fake = types.SimpleNamespace(GmshTools=GmshTools)
    try:
        st = patches.install(fake)
        assert "changed" in st["write_geo"]
        assert GmshTools.write_geo(None) == "FreeCAD's own" and not hasattr(GmshTools.write_geo, "_mesopack_original")
        assert st["update_mesh_data"] == "FreeCAD has no such method"
    finally:
        patches.install()  # the real class again (status)


def test_other_mesh_objects_get_freecads_own_path(doc, monkeypatch):
    """A plain FEM Gmsh mesh of a Part box meshes through FreeCAD's own code: MesoPack's scope of fast references,
    its .geo rewrite and its reader are never entered."""
    import ObjectsFem
    import Part
    patches.install()
    from freecad.mesopack.fem import gmshpatch

    def boom(*a, **k):
        raise AssertionError("MesoPack's code ran for a mesh object that is not MesoPack's")
    monkeypatch.setattr(fastrefs, "scoped", boom)
    monkeypatch.setattr(gmshpatch, "rewrite_geo", boom)
    monkeypatch.setattr(gmshpatch, "_before_read", boom)
    box = doc.addObject("Part::Feature", "Box")
    box.Shape = Part.makeBox(10, 10, 10)
    mesh = ObjectsFem.makeMeshGmsh(doc, "BoxMesh")
    from freecad.mesopack.fem.analysis import set_mesh_shape
    set_mesh_shape(mesh, box)
    mesh.CharacteristicLengthMax = 5.0
    doc.recompute()
    from femmesh.gmshtools import GmshTools
    GmshTools(mesh).create_mesh()
    assert mesh.FemMesh.VolumeCount > 0
    assert "MesoPackSize" not in mesh.PropertiesList


def test_uninstall_puts_freecads_methods_back():
    cls = _cls()
    patches.install()
    wrapped = {n: cls.__dict__[n] for n, v in patches.status().items() if v == "wrapped"}
    assert wrapped
    try:
        patches.uninstall()
        for n, w in wrapped.items():
            assert cls.__dict__[n] is w._mesopack_original
    finally:
        patches.install()
    assert all(cls.__dict__[n]._mesopack_original is w._mesopack_original for n, w in wrapped.items())


def test_preference_off_replaces_nothing_in_fresh_freecadcmd(tmp_path, fc_run):
    """With Mod/MesoPack/WrapFemTools off, FEM's import of its Gmsh tools leaves every method FreeCAD's own."""
    script = tmp_path / "off.py"
    script.write_text(
        "import FreeCAD\n"
        f"FreeCAD.ParamGet({patches.PARAMS!r}).SetBool({patches.PREFERENCE!r}, False)\n"
        "from femmesh import gmshtools\n"
        "wrapped = [n for n, f in vars(gmshtools.GmshTools).items() if hasattr(f, '_mesopack_original')]\n"
        "assert not wrapped, wrapped\n"
        "from freecad.mesopack.fem import patches\n"
        "st = patches.install()\n"
        "assert st and all(v == 'off in the preferences' for v in st.values()), st\n"
        "FreeCAD.ParamGet(patches.PARAMS).RemBool(patches.PREFERENCE)\n"
        "print('OFF_OK')\n")
    r = fc_run(str(script))
    assert r.returncode == 0 and "OFF_OK" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]


@pytest.mark.parametrize("name", sorted(patches.PATCHES))
def test_wrapper_keeps_freecads_signature(name):
    """The wrapper is called as FreeCAD's method is (same name and docstring; arguments passed through)."""
    import inspect
    patches.install()
    f = _cls().__dict__.get(name)
    if f is None or not hasattr(f, "_mesopack_original"):
        pytest.skip(f"GmshTools.{name} is not wrapped on FreeCAD {patches.series()}")
    assert f.__name__ == name and f.__doc__ == f._mesopack_original.__doc__
    assert list(inspect.signature(f._mesopack_original).parameters)[0] == "self"


def test_mesopacks_own_meshing_needs_no_wrapper(built):
    """With every wrapper taken out (the preference off), ``api.mesh`` still makes MesoPack's mesh: references by
    identity, the .msh copy, the repair and the report are its own code path's."""
    from freecad.mesopack import api
    from freecad.mesopack.fem.gmshpatch import mesh_arrays, report
    meso, m = built
    an = api.make_fem_analysis(meso, characteristic_length=15)
    patches.uninstall()
    try:
        assert not any(hasattr(f, "_mesopack_original") for f in vars(_cls()).values())
        res = api.mesh(an)
        mesh = [o for o in an.Group if o.isDerivedFrom("Fem::FemMeshObject")][0]
        rep = report(mesh)
        assert res["elements"] > 0 and rep["inverted"] == 0 and "repair" in rep
        assert {k.rsplit("_", 1)[-1] for k in rep["phases"]} == {"Matrix", "Aggregates"}
        assert mesh_arrays(mesh) is not None
    finally:
        patches.install()


GMSH_LOG = """Info    : Done meshing 3D (Wall 0.2s, CPU 0.3s)
Warning : Surface mesh: worst distortion = -1.02541 (avg = 0.9785, 1 elements with jac. < 0); worst gamma = 0.042
Warning : Volume mesh: worst distortion = -1.70065 (avg = 0.963775, 9 elements with jac. < 0)
Warning : ------------------------------
Warning : Mesh generation error summary
Warning :     2 warnings
Warning :     0 errors
Warning : Check the full log for details
"""


def test_jacobian_warnings_are_taken_out_and_answered():
    """Gmsh's negative-Jacobian warnings (the text of Gmsh 4's log) leave what FEM's task panel shows in red, with
    the error summary when nothing else is left; other warnings stay; the answer names the counts and what is
    left after the repair."""
    from freecad.mesopack.fem.gmshpatch import jacobian_note, split_jacobian_warnings
    rest, found = split_jacobian_warnings(GMSH_LOG)
    assert found == [("Surface", 1), ("Volume", 9)]
    assert "jac" not in rest and "summary" not in rest and "Done meshing" in rest
    other = "Warning : Gmsh must be compiled with ANN support for finding closest nodes\n"
    rest, found = split_jacobian_warnings(GMSH_LOG.replace("Info    : Done meshing 3D (Wall 0.2s, CPU 0.3s)\n", other))
    assert rest.startswith(other.strip()) and "summary" in rest  # another warning: the summary stays true
    assert split_jacobian_warnings("Info    : 0 elements\n") == ("Info    : 0 elements\n", [])
    ok = jacobian_note(found, {"inverted": 0, "repair": {"invalid_before": 10, "moved": 31}})
    assert "1 (surface mesh), 9 (volume mesh)" in ok and "none is left" in ok and "31 mid-side nodes" in ok
    bad = jacobian_note(found, {"inverted": 3, "repair": {}})
    assert "3 invalid elements are left" in bad
    assert jacobian_note([], {}) is None


def test_fem_gmsh_run_shows_no_jacobian_alarm_for_a_repaired_mesh(doc, tmp_path):
    """FEM's own GmshTools(mesh).create_mesh() on a MesoPack mesh whose curved elements Gmsh flags: what it
    returns (the task panel's red text) has no negative-Jacobian warning, and the mesh set has no invalid
    element (0.20 and 1.0; 1.1 runs Gmsh through its compute path, which MesoPack leaves as it is)."""
    import FreeCAD
    from femmesh.gmshtools import GmshTools
    from lattice import lattice

    from freecad.mesopack import api
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    from freecad.mesopack.fem.gmshpatch import report
    if patches.series() not in ("0.20", "1.0"):
        pytest.skip(f"FreeCAD {FreeCAD.Version()[0]}.{FreeCAD.Version()[1]} runs Gmsh through compute")
    m = lattice(3, seed=5)
    p = tmp_path / "lat.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    mesh_obj = gmsh_mesh_of(api.make_fem_analysis(meso))
    tools = GmshTools(mesh_obj)
    err = tools.create_mesh()
    flagged = getattr(tools, "_mesopack_jacobian", [])
    assert flagged, "Gmsh flagged no element: this case no longer tests the answer"
    assert "jac. < 0" not in (err or "")
    assert mesh_obj.FemMesh.VolumeCount > 0 and report(mesh_obj)["inverted"] == 0
