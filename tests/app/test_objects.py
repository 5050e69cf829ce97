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
    assert obj.getTypeIdOfProperty("MinGap") == "App::PropertyLength"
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
