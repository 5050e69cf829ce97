"""Document objects: the Mesostructure FeaturePython, its outputs, transactions, the API, errors."""

import json
import os

import numpy as np
import pytest

import FreeCAD

from lattice import lattice

from freecad.mesopack import api
from freecad.mesopack.core import MesostructureError, MixError, PackCancelled, load_mix
from freecad.mesopack.objects.mesostructure import make_mesostructure, outputs


def small_mix(examples, **packing):
    """Example 5.2 (spheres) in a 40 mm cube at a low fraction: packs in well under a second."""
    m = load_mix(os.path.join(examples, "paper_5_2.toml"))
    d = m.to_dict()
    d["specimen"]["size"] = [40.0, 40.0, 40.0]
    d["packing"]["volume_fraction"] = 0.12
    d["packing"].update(packing)
    return d


def test_make_mesostructure_mix_round_trip(doc, examples):
    mix = small_mix(examples)
    obj = make_mesostructure(doc, mix, seed=7)
    assert obj.Seed == 7
    got = obj.Proxy.get_mix(obj)
    want = load_mix(os.path.join(examples, "paper_5_2.toml")).to_dict()
    want["specimen"]["size"] = [40.0, 40.0, 40.0]
    want["packing"]["volume_fraction"] = 0.12
    want["packing"]["seed"] = 7
    assert got == want
    # properties carry units
    assert str(obj.Length.Unit) == str(FreeCAD.Units.Length) or obj.Length.Unit == FreeCAD.Units.Quantity("1 mm").Unit
    assert obj.getTypeIdOfProperty("MinGap") == "App::PropertyDistance"  # (a Length clamps -1 to 0)
    assert obj.getTypeIdOfProperty("VolumeFraction") == "App::PropertyFloatConstraint"
    assert obj.getTypeIdOfProperty("Boundary") == "App::PropertyEnumeration"
    # set_mix validates
    bad = dict(mix)
    bad["packing"] = dict(mix["packing"], volume_fraction=0.95)
    with pytest.raises(MixError):
        obj.Proxy.set_mix(obj, bad)
    assert obj.Proxy.get_mix(obj) == want


def test_generate_builds_outputs_and_recompute_does_not_repack(doc, examples):
    seen = []
    meso = api.generate(doc, small_mix(examples), seed=3, progress=lambda d, m: seen.append(d))
    assert seen and seen[-1] == 1.0
    out = outputs(meso)
    assert out["matrix"] is not None and out["fem"] is not None and out["aggregates"]
    s = api.shapes(meso)
    assert s["matrix"].ShapeType == "Solid"
    assert len(s["aggregates"].Solids) == meso.NumberOfAggregates == meso.NumberOfInclusions > 0
    assert len(s["fem"].Solids) == meso.NumberOfAggregates + 1
    box = 40.0 ** 3
    assert (s["matrix"].Volume + sum(a.Volume for a in s["aggregates"].Solids)) / box == pytest.approx(1, abs=1e-6)
    # one compound per class, with the class diameter
    classes = sorted(out["aggregates"], reverse=True)
    got = sorted({float(x["sieve"]) for x in json.loads(meso.Packing)["inclusions"]}, reverse=True)
    assert classes == got
    assert sum(len(o.Shape.Solids) for o in out["aggregates"].values()) == meso.NumberOfAggregates
    packing = meso.Packing
    meso.touch()
    doc.recompute()
    assert meso.Packing == packing  # no re-packing
    assert "Invalid" not in meso.State
    # changing the mix makes a recompute re-pack
    meso.Seed = 4
    doc.recompute()
    assert meso.Packing != packing
    assert len(outputs(meso)["fem"].Shape.Solids) == meso.NumberOfAggregates + 1


def test_cancel_leaves_document_unchanged(doc, examples):
    meso = api.generate(doc, small_mix(examples), seed=3)
    names = sorted(o.Name for o in doc.Objects)
    packing = meso.Packing
    vol = outputs(meso)["matrix"].Shape.Volume
    meso.Seed = 11
    calls = {"n": 0}

    def cancel():
        calls["n"] += 1
        return calls["n"] > 1

    with pytest.raises(PackCancelled):
        meso.Proxy.run(meso, cancel=cancel)
    assert sorted(o.Name for o in doc.Objects) == names
    assert meso.Packing == packing
    assert outputs(meso)["matrix"].Shape.Volume == vol
    # a failing write step is rolled back as well (outputs' shapes included)
    meso.Seed = 5
    orig = meso.Proxy.apply

    def broken(*a, **k):
        orig(*a, **k)
        raise RuntimeError("boom")

    meso.Proxy.apply = broken
    try:
        with pytest.raises(RuntimeError, match="boom"):
            meso.Proxy.run(meso)
    finally:
        del meso.Proxy.apply
    assert sorted(o.Name for o in doc.Objects) == names
    assert meso.Packing == packing
    assert outputs(meso)["matrix"].Shape.Volume == vol
    assert len(outputs(meso)["fem"].Shape.Solids) == meso.NumberOfAggregates + 1
    # generate that is cancelled adds nothing
    with pytest.raises(PackCancelled):
        api.generate(doc, small_mix(examples), cancel=lambda: True)
    assert sorted(o.Name for o in doc.Objects) == names


def test_build_from_file_and_bad_files(doc, tmp_path):
    m = lattice(2)
    p = tmp_path / "lat.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    assert meso.NumberOfAggregates == 8
    assert json.loads(meso.Packing)["inclusions"] == json.loads(m.to_json())["inclusions"]
    n = len(doc.Objects)
    bad = json.loads(m.to_json())
    bad["inclusions"][0]["semi_axes"] = [1.0, 2.0, 3.0]  # not sorted: contract violation
    q = tmp_path / "bad.json"
    q.write_text(json.dumps(bad))
    with pytest.raises(MesostructureError, match="inclusion 0"):
        api.build(doc, str(q))
    q.write_text("{not json")
    with pytest.raises(MesostructureError, match="JSON"):
        api.build(doc, str(q))
    with pytest.raises(MesostructureError, match="not found"):
        api.build(doc, str(tmp_path / "missing.json"))
    assert len(doc.Objects) == n


def test_export_step_brep_json(doc, tmp_path):
    m = lattice(2)
    p = tmp_path / "lat.json"
    m.save(str(p))
    meso = api.build(doc, str(p))
    import Part
    for ext in ("step", "brep"):
        f = api.export(meso, str(tmp_path / f"out.{ext}"))
        s = Part.read(f)
        assert len(s.Solids) == 9
        assert sum(x.Volume for x in s.Solids) == pytest.approx(1e6, rel=1e-6)
    f = api.export(meso, str(tmp_path / "again.json"))
    from freecad.mesopack.core import load_mesostructure
    assert np.array_equal(load_mesostructure(f).centers, m.centers)
    with pytest.raises(ValueError, match="cannot export"):
        api.export(meso, str(tmp_path / "out.xyz"))


OLD_DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "gui", "fixtures",
                       "old_view_provider.FCStd")


def test_object_layer_imports_no_gui_and_no_fem():
    """Making, running and reopening objects imports nothing of MesoPack's GUI or FEM layer; the old view-provider
    names resolve only once the GUI has registered its classes; objects no longer re-exports make_fem_analysis."""
    import subprocess
    import sys
    code = r"""
import json, sys
import FreeCAD
at_start = set(sys.modules)  # (FreeCAD runs the Init.py of installed addons: MesoPack's imports fem.fastrefs)
import freecad.mesopack.objects as objects
from freecad.mesopack.objects import mesostructure as ms
from freecad.mesopack import api
doc = FreeCAD.newDocument("NoGui")
meso = api.build(doc, sys.argv[1])
old = FreeCAD.openDocument(sys.argv[2])
restored = [o for o in old.Objects if ms.is_mesostructure(o)]
try:
    ms.ViewProviderMesostructure
    vp = "resolved"
except AttributeError:
    vp = "AttributeError"
print("RESULT " + json.dumps({
    "loaded": sorted(m for m in set(sys.modules) - at_start if m.startswith("freecad.mesopack")),
    "gui": sorted(m for m in sys.modules if m.startswith("freecad.mesopack.gui")),
    "n": meso.NumberOfAggregates, "restored": [o.Proxy.get_mix(o)["packing"]["seed"] for o in restored],
    "vp": vp, "reexport": hasattr(objects, "make_fem_analysis"), "registered": sorted(ms.VIEW_PROVIDERS)}))
"""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        p = os.path.join(tmp, "lat.json")
        lattice(2).save(p)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
        r = subprocess.run([sys.executable, "-c", code, p, OLD_DOC], capture_output=True, text=True, env=env,
                           timeout=300, cwd=tmp)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(next(ln for ln in r.stdout.splitlines() if ln.startswith("RESULT "))[7:])
    assert res["n"] == 8 and res["restored"] == [3], res
    gui_or_fem = [m for m in res["loaded"] if m.startswith(("freecad.mesopack.gui", "freecad.mesopack.fem"))]
    assert not gui_or_fem and not res["gui"], f"the object layer imported {gui_or_fem + res['gui']}"
    assert res["vp"] == "AttributeError" and res["registered"] == [], res
    assert res["reexport"] is False


def test_moved_view_provider_names_resolve_to_the_registered_classes():
    """What FreeCAD does for a view provider saved as module=objects.mesostructure, class=ViewProviderX:
    getattr(module, class) -> the class the GUI layer registered for that object type."""
    from freecad.mesopack.objects import mesostructure as ms
    saved = dict(ms.VIEW_PROVIDERS)

    class VPMeso:
        pass

    class VPOut:
        pass

    try:
        ms.register_view_provider(ms.TYPE, VPMeso)
        ms.register_view_provider(ms.OUTPUT_TYPE, VPOut)
        assert ms.ViewProviderMesostructure is VPMeso
        assert ms.ViewProviderOutput is VPOut
        with pytest.raises(AttributeError):
            _ = ms.ViewProviderSomethingElse
    finally:
        ms.VIEW_PROVIDERS.clear()
        ms.VIEW_PROVIDERS.update(saved)


# ------------------------------------------------------------------------------------------------------------
# issue 8: mix properties validated on set, one transaction per run, a GUI recompute that does not pack

def test_broken_property_keeps_the_last_valid_mix(doc, examples):
    meso = api.generate(doc, small_mix(examples), seed=3)
    proxy = meso.Proxy
    mix, mixjson, packing = proxy.get_mix(meso), meso.MixJSON, meso.Packing
    assert meso.Status == "Up to date"
    meso.Grading = meso.Grading[:-2]  # broken JSON
    assert meso.MixJSON == mixjson
    assert meso.Status.startswith("Invalid mix: 'Grading' is not valid JSON")
    d, err = proxy.check_mix(meso)
    assert d is None and "'Grading' is not valid JSON" in err and "\n" not in err
    assert proxy.last_valid_mix(meso) == mix
    assert isinstance(proxy.get_mix(meso)["grading"], str)  # what is there, no exception
    doc.recompute()  # headless: the object is marked invalid, nothing is rebuilt
    assert "Invalid" in meso.State and meso.Packing == packing
    with pytest.raises(MixError, match="not valid JSON"):
        proxy.run(meso)
    assert meso.Packing == packing
    proxy.set_mix(meso, mix)
    assert proxy.check_mix(meso) == (mix, "") and meso.Status == "Up to date"
    # a value that parses but is not a valid mix: named, the mix kept; fixed again: valid and current
    meso.Shapes = json.dumps([{"class": "all", "ratios": [1, 1, 1], "share": 0.5}])
    assert meso.Status.startswith("Invalid mix") and meso.MixJSON == mixjson
    proxy.set_mix(meso, mix)
    meso.VolumeFraction = 0.1
    assert json.loads(meso.MixJSON)["packing"]["volume_fraction"] == 0.1
    assert meso.Status.startswith("Re-pack needed")
    meso.VolumeFraction = 0.12
    assert meso.MixJSON == mixjson and meso.Status == "Up to date"


def test_run_with_a_mix_is_one_undo_step(doc, examples):
    doc.UndoMode = 1
    meso = api.generate(doc, small_mix(examples), seed=3)
    proxy = meso.Proxy
    mix0, p0 = proxy.get_mix(meso), meso.Packing
    n0 = len(doc.UndoNames)
    mix1 = small_mix(examples, volume_fraction=0.1, seed=4)
    calls = {"n": 0}

    def cancel():
        calls["n"] += 1
        return calls["n"] > 1

    with pytest.raises(PackCancelled):  # a cancelled run: nothing set, no undo step
        proxy.run(meso, mix=mix1, cancel=cancel)
    assert proxy.get_mix(meso) == mix0 and meso.Packing == p0 and len(doc.UndoNames) == n0
    proxy.run(meso, mix=mix1)
    assert proxy.get_mix(meso) == load_mix_dict(mix1) and meso.Packing != p0
    assert len(doc.UndoNames) == n0 + 1 and doc.UndoNames[0] == "MesoPack: pack and build"
    p1 = meso.Packing
    doc.undo()
    assert proxy.get_mix(meso) == mix0 and meso.Packing == p0 and not proxy.is_stale(meso)
    doc.recompute()
    assert meso.Packing == p0  # no re-pack after the undo
    doc.redo()
    assert meso.Packing == p1 and not proxy.is_stale(meso)


def load_mix_dict(d):
    from freecad.mesopack.core import mix_from_dict
    return mix_from_dict(d).to_dict()


def test_gui_recompute_leaves_the_repack_to_the_handler(doc, examples, monkeypatch):
    """With the GUI up (simulated) execute calls the registered handler instead of packing; without a handler or
    headless it packs as before."""
    from freecad.mesopack.objects import mesostructure as ms
    meso = api.generate(doc, small_mix(examples), seed=3)
    packing = meso.Packing
    calls = []
    monkeypatch.setattr(FreeCAD, "GuiUp", True, raising=False)
    saved = list(ms._GUI_HANDLER)
    try:
        ms.register_gui_handler(lambda kind, obj, info: calls.append((kind, info)) or "Re-pack needed: test")
        meso.Seed = 4
        doc.recompute()
        assert meso.Packing == packing and meso.Status == "Re-pack needed: test"
        assert calls and calls[-1][0] == "stale" and calls[-1][1] == meso.Proxy.estimate_inclusions(
            meso.Proxy.get_mix(meso))
        meso.Grading = "{"
        doc.recompute()
        assert calls[-1][0] == "invalid" and "not valid JSON" in calls[-1][1]
        assert "Invalid" not in meso.State and meso.Packing == packing  # no exception, nothing rebuilt
        meso.Grading = json.dumps(json.loads(meso.MixJSON)["grading"], sort_keys=True)
        ms.register_gui_handler(None)
        doc.recompute()  # no handler: packs synchronously
        assert meso.Packing != packing and meso.Status == "Up to date"
    finally:
        ms._GUI_HANDLER[:] = saved


# ------------------------------------------------------------------ bad property values, undo, delete (issue 10)
def _output_state(meso):
    return sorted((o.Name, len(o.Shape.Solids)) for o in meso.Group)


@pytest.mark.parametrize("prop, value, key", [
    ("VolumeFraction", 2.0, "packing.volume_fraction"),
    ("VolumeFraction", -0.5, "packing.volume_fraction"),
    ("VolumeFraction", float("nan"), "packing.volume_fraction"),
    ("MinGap", -1.0, "packing.min_gap"),
    ("WallGap", -0.5, "packing.wall_gap"),
    ("Length", -10.0, "specimen.size"),
    ("VolumeFraction", float("inf"), "packing.volume_fraction"),
    pytest.param("Grading", "[" * 100000 + "]" * 100000, "Grading", id="Grading-nested"),  # tools/hostile.py
    pytest.param("Shapes", "[" * 100000 + "]" * 100000, "Shapes", id="Shapes-nested"),       # (RecursionError)
])
def test_bad_property_value_is_refused_not_clamped(doc, examples, prop, value, key):
    """Issue 10: VolumeFraction = 2 re-packed at 0.77 (clamped by the constraint; unbounded time on a real box),
    -0.5 became 0.001 and a negative gap 0 mm, each re-packed without a word. Now the value stays what was set,
    the mix check names the key, and the recompute fails in one line, keeping the packing and the outputs."""
    import math
    import time
    meso = api.generate(doc, small_mix(examples), seed=3)
    packing, mixjson, out0 = meso.Packing, meso.MixJSON, _output_state(meso)
    setattr(meso, prop, value)
    if not isinstance(value, str):
        got = float(getattr(getattr(meso, prop), "Value", getattr(meso, prop)))
        assert got == value or (math.isnan(value) and math.isnan(got)), f"{prop} = {value} was changed to {got}"
    assert meso.Status.startswith("Invalid mix: ") and f"'{key}'" in meso.Status and "\n" not in meso.Status
    assert meso.MixJSON == mixjson
    t = time.perf_counter()
    doc.recompute()
    assert time.perf_counter() - t < 20.0
    assert "Invalid" in meso.State and f"'{key}'" in meso.getStatusString()
    assert meso.Packing == packing and _output_state(meso) == out0
    with pytest.raises(MixError, match=key):
        meso.Proxy.run(meso)
    assert meso.Packing == packing and _output_state(meso) == out0
    # set back: valid and current again, no re-pack
    meso.Proxy.set_mix(meso, json.loads(mixjson))
    doc.recompute()
    assert meso.Status == "Up to date" and meso.Packing == packing and "Invalid" not in meso.State


def test_gap_properties_of_old_documents_are_migrated(doc, examples):
    """Documents made before hold the sizes and gaps as App::PropertyLength: restored, they become
    PropertyDistance with the same value (and the mix is unchanged)."""
    meso = api.generate(doc, small_mix(examples, min_gap=0.25, wall_gap=0.5), seed=3)
    mix = meso.Proxy.get_mix(meso)
    for name, v in (("MinGap", 0.25), ("WallGap", 0.5), ("Length", 40.0), ("Height", 40.0)):
        group, text = meso.getGroupOfProperty(name), meso.getDocumentationOfProperty(name)
        meso.removeProperty(name)
        meso.addProperty("App::PropertyLength", name, group, text)
        setattr(meso, name, v)
    meso.Proxy.onDocumentRestored(meso)
    assert meso.getTypeIdOfProperty("MinGap") == meso.getTypeIdOfProperty("WallGap") == "App::PropertyDistance"
    assert meso.getTypeIdOfProperty("Length") == meso.getTypeIdOfProperty("Height") == "App::PropertyDistance"
    assert meso.MinGap.Value == 0.25 and meso.WallGap.Value == 0.5 and meso.Length.Value == 40.0
    assert meso.Proxy.get_mix(meso) == mix and not meso.Proxy.is_stale(meso)
    meso.MinGap = -1.0
    assert meso.MinGap.Value == -1.0 and "'packing.min_gap'" in meso.Status


@pytest.mark.parametrize("text, why", [
    ("{garbage", "not a JSON mesostructure"),
    (json.dumps({"format": "x"}), "not a mesostructure file"),
    ("[]", "must be a JSON object"),
])
def test_corrupt_packing_is_named_in_one_line(doc, examples, text, why):
    meso = api.generate(doc, small_mix(examples), seed=3)
    out0 = _output_state(meso)
    meso.Packing = text
    meso.touch()
    doc.recompute()
    msg = meso.getStatusString()
    assert "Invalid" in meso.State
    assert "'Packing'" in msg and why in msg and "\n" not in msg and "Error" not in msg.split(":")[0]
    assert meso.Status.startswith("Corrupt packing: ") and why in meso.Status
    assert _output_state(meso) == out0 and meso.Packing == text
    meso.Proxy.run(meso)  # packing again mends it
    assert meso.Status == "Up to date" and meso.Proxy.mesostructure(meso) is not None


def test_undo_after_generate_removes_it_all(doc, examples):
    """api.generate is one transaction: one Undo removes the Mesostructure with its outputs (before: the
    Mesostructure stayed, unpacked, and the next recompute re-packed it); Redo brings it back packed."""
    doc.UndoMode = 1
    n0 = len(doc.UndoNames)
    meso = api.generate(doc, small_mix(examples), seed=3)
    name, packing, names = meso.Name, meso.Packing, sorted(o.Name for o in doc.Objects)
    assert len(doc.UndoNames) == n0 + 1 and doc.UndoNames[0] == "MesoPack: generate"
    doc.undo()
    assert [o.Name for o in doc.Objects] == []
    doc.recompute()
    assert [o.Name for o in doc.Objects] == []
    doc.redo()
    assert sorted(o.Name for o in doc.Objects) == names
    meso = doc.getObject(name)
    assert meso.Packing == packing and not meso.Proxy.is_stale(meso)
    doc.recompute()
    assert meso.Packing == packing and "Invalid" not in meso.State


def test_failed_generate_leaves_no_undo_step(doc, examples):
    doc.UndoMode = 1
    with pytest.raises(PackCancelled):
        api.generate(doc, small_mix(examples), seed=3, cancel=lambda: True)
    assert list(doc.Objects) == [] and len(doc.UndoNames) == 0


def test_delete_removes_the_outputs(doc, examples):
    meso = api.generate(doc, small_mix(examples), seed=3)
    other = api.generate(doc, small_mix(examples), seed=4, name="Other")
    others = sorted(o.Name for o in [other] + list(other.Group))
    assert len(meso.Group) >= 3
    doc.removeObject(meso.Name)
    assert sorted(o.Name for o in doc.Objects) == others  # the other Mesostructure is untouched


def test_delete_keeps_outputs_other_objects_use(doc, examples):
    meso = api.generate(doc, small_mix(examples), seed=3)
    fem = outputs(meso)["fem"]
    user = doc.addObject("App::FeaturePython", "User")
    user.addProperty("App::PropertyLink", "Source", "Base", "uses the FEM compound")
    user.Source = fem
    doc.removeObject(meso.Name)
    assert sorted(o.Name for o in doc.Objects) == sorted([fem.Name, "User"]) and user.Source == fem


def test_delete_with_undo_is_one_step(doc, examples):
    doc.UndoMode = 1
    meso = api.generate(doc, small_mix(examples), seed=3)
    names = sorted(o.Name for o in doc.Objects)
    doc.openTransaction("Delete")
    doc.removeObject(meso.Name)
    doc.commitTransaction()
    assert list(doc.Objects) == []
    doc.undo()
    assert sorted(o.Name for o in doc.Objects) == names
    meso = doc.getObject("Mesostructure")
    assert len(meso.Group) == len(names) - 1


def test_delete_through_the_view_provider_spares_selected_outputs(doc, examples, monkeypatch):
    """The GUI's Delete: ViewProviderMesostructure.onDelete, then removeObject of each selected object. Outputs
    selected with the Mesostructure are left to the command (removing them first would make it find them gone);
    the others go with the Mesostructure. FreeCADGui is replaced by a stand-in giving the selection."""
    import sys
    import types
    from freecad.mesopack.objects import mesostructure as ms
    saved_vp, saved_handler = dict(ms.VIEW_PROVIDERS), list(ms._GUI_HANDLER)
    try:
        from freecad.mesopack.gui.view_providers import ViewProviderMesostructure
        meso = api.generate(doc, small_mix(examples), seed=3)
        matrix = outputs(meso)["matrix"]
        gui = types.ModuleType("FreeCADGui")
        gui.Selection = types.SimpleNamespace(getSelection=lambda name=None: [meso, matrix])
        monkeypatch.setitem(sys.modules, "FreeCADGui", gui)
        vp = ViewProviderMesostructure()
        assert vp.onDelete(types.SimpleNamespace(Object=meso), []) is True
        doc.removeObject(meso.Name)
        assert [o.Name for o in doc.Objects] == [matrix.Name]  # the command removes it next
        doc.removeObject(matrix.Name)
        assert list(doc.Objects) == []
    finally:
        ms.VIEW_PROVIDERS.clear()
        ms.VIEW_PROVIDERS.update(saved_vp)
        ms._GUI_HANDLER[:] = saved_handler


def test_old_document_gets_distance_properties_with_its_values():
    """A document saved before (tests/gui/fixtures/old_view_provider.FCStd: sizes and gaps as PropertyLength):
    reopened, the properties are PropertyDistance with the values the document stored (its MixJSON)."""
    old = FreeCAD.openDocument(OLD_DOC)
    try:
        from freecad.mesopack.objects.mesostructure import is_mesostructure
        meso = next(o for o in old.Objects if is_mesostructure(o))
        stored = json.loads(meso.MixJSON)
        for name in ("Length", "Width", "Height", "MinGap", "WallGap"):
            assert meso.getTypeIdOfProperty(name) == "App::PropertyDistance", name
        assert [meso.Length.Value, meso.Width.Value, meso.Height.Value] == pytest.approx(stored["specimen"]["size"])
        assert meso.MinGap.Value == pytest.approx(stored["packing"]["min_gap"])
        assert meso.WallGap.Value == pytest.approx(stored["packing"]["wall_gap"])
        assert meso.Proxy.check_mix(meso)[1] == "" and not meso.Proxy.is_stale(meso)
    finally:
        FreeCAD.closeDocument(old.Name)
