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
