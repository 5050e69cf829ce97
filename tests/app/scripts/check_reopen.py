"""Run under a fresh freecadcmd (tests/fc_run.py): reopen a saved MesoPack document and check every object.

    check_reopen.py DOC.FCStd EXPECTED.json

EXPECTED.json (written by the test that saved the document): object names, roles, solid counts and volumes,
the mix, the packing text hash, the aggregate count. Raises AssertionError on any difference."""

import hashlib
import json
import sys

import FreeCAD

path, expected_path = sys.argv[1], sys.argv[2]
with open(expected_path) as f:
    exp = json.load(f)
doc = FreeCAD.openDocument(path)
try:
    names = sorted(o.Name for o in doc.Objects)
    assert names == sorted(exp["objects"]), f"objects differ: {names} != {sorted(exp['objects'])}"
    meso = doc.getObject(exp["meso"])
    assert meso.Proxy is not None and getattr(meso.Proxy, "Type", None) == "Mesostructure", "proxy not restored"
    assert hashlib.sha1(meso.Packing.encode()).hexdigest() == exp["packing_sha1"], "packing text changed"
    assert meso.Proxy.get_mix(meso) == exp["mix"], "mix properties changed"
    for p, v in exp["props"].items():
        got = getattr(meso, p)
        got = float(getattr(got, "Value", got)) if not isinstance(got, (str, bool, int)) else got
        if isinstance(v, float):  # FreeCAD writes float properties with 16 significant digits
            assert abs(got - v) <= 1e-13 * max(1.0, abs(v)), f"{p}: {got!r} != {v!r}"
        else:
            assert got == v, f"{p}: {got!r} != {v!r}"
    for name, e in exp["shapes"].items():
        o = doc.getObject(name)
        assert o is not None, f"{name} missing"
        assert getattr(o, "Role", None) == e["role"], f"{name}: role {getattr(o, 'Role', None)} != {e['role']}"
        assert len(o.Shape.Solids) == e["solids"], f"{name}: {len(o.Shape.Solids)} solids != {e['solids']}"
        v = o.Shape.Volume
        assert abs(v - e["volume"]) <= 1e-9 * max(1.0, abs(e["volume"])), f"{name}: volume {v} != {e['volume']}"
        assert o.Shape.isValid() if e.get("check_valid") else True, f"{name}: invalid shape"
    # a recompute must not re-pack: the packing text stays the same and the geometry is rebuilt from it
    if exp.get("recompute"):
        meso.touch()
        doc.recompute()
        assert hashlib.sha1(meso.Packing.encode()).hexdigest() == exp["packing_sha1"], "recompute re-packed"
        for name, e in exp["shapes"].items():
            o = doc.getObject(name)
            assert abs(o.Shape.Volume - e["volume"]) <= 1e-6 * max(1.0, abs(e["volume"])), f"{name} after recompute"
    for name in exp.get("fem_objects", []):
        assert doc.getObject(name) is not None, f"FEM object {name} missing"
    if exp.get("mesh"):
        m = doc.getObject(exp["mesh"]["name"])
        assert m.FemMesh.VolumeCount == exp["mesh"]["volumes"], "mesh element count changed"
        refs = doc.getObject(exp["mesh"]["material_aggregate"]).References
        assert len(refs[0][1]) == exp["mesh"]["n_aggregates"], "aggregate material references changed"
    print("MESOPACK_REOPEN_OK")
finally:
    FreeCAD.closeDocument(doc.Name)
