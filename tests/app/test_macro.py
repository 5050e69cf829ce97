"""The headless macro of `make demo`, run in a fresh freecadcmd on a small mix: every file it promises exists
and reads back (the document reopens with its objects, the mesh file has elements)."""

import os

import FreeCAD

from lattice import ROOT, installed

import pytest

SMALL = """
[specimen]
size = [40.0, 40.0, 40.0]
[packing]
volume_fraction = 0.2
min_gap = 0.2
wall_gap = 0.2
seed = 3
[grading]
type = "fuller"
dmax = 16.0
size_range = [8.0, 16.0]
classes = [12.0, 8.0]
[[shapes]]
prototypes = [{ratios = [1.0, 1.0, 1.0], share = 0.5}, {ratios = [2.0, 1.5, 1.0], share = 0.5}]
"""


def test_macro_whole_job_headless(tmp_path, fc_run):
    if not installed():
        pytest.fail("the addon must be installed into a FreeCAD Mod folder to reopen documents: run `make install`")
    mix = tmp_path / "small.toml"
    mix.write_text(SMALL)
    out = tmp_path / "out"
    r = fc_run(os.path.join(ROOT, "examples", "macro_paper_5_1.FCMacro"),
               env={"MESOPACK_OUT": str(out), "MESOPACK_MIX": str(mix), "MESOPACK_CL": "8"}, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    for ext in (".FCStd", ".step", ".brep", ".inp", ".json", "_mesh.json"):
        p = out / f"small{ext}"
        assert p.exists() and p.stat().st_size > 0, p
    assert not (out / "small.unv").exists()  # only on request (MESOPACK_UNV=1)
    with open(out / "small.inp") as f:
        text = f.read()
    assert "*ELEMENT" in text.upper() and "C3D" in text.upper()
    doc = FreeCAD.openDocument(str(out / "small.FCStd"))
    try:
        kinds = {o.TypeId for o in doc.Objects}
        assert "Fem::FemAnalysis" in kinds
        meso = [o for o in doc.Objects if hasattr(o, "Packing")]
        assert len(meso) == 1 and meso[0].Packing
    finally:
        FreeCAD.closeDocument(doc.Name)



def test_fresh_freecadcmd_loads_this_checkout(tmp_path, fc_run):
    """The fresh freecadcmd of the app tests loads MesoPack from the checkout under test, through the Mod folder
    link of the tests' private user folder, not the user's own (which another checkout's ``make install`` may
    point elsewhere: the reopen and macro tests then ran another checkout's code)."""
    import pwd
    home = os.environ["HOME"]
    assert os.path.realpath(home) != os.path.realpath(pwd.getpwuid(os.getuid()).pw_dir)
    assert os.path.realpath(os.path.join(home, ".local", "share", "FreeCAD", "Mod", "MesoPack")) == \
        os.path.realpath(ROOT)
    where = tmp_path / "where.txt"
    script = tmp_path / "where.py"
    script.write_text("import os, FreeCAD\nimport freecad.mesopack as m\n"
                      f"open({str(where)!r}, 'w').write(os.path.realpath(m.__file__) + '\\n' + "
                      "FreeCAD.getUserAppDataDir())\n")
    r = fc_run(str(script), timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    module, appdata = where.read_text().splitlines()
    assert module == os.path.realpath(os.path.join(ROOT, "freecad", "mesopack", "__init__.py"))
    assert os.path.realpath(appdata).startswith(os.path.realpath(home) + os.sep)
