"""api.build checks a mesostructure file exactly before building (issue 10): overlapping inclusions are refused
with the pair named and nothing added; gap and wall violations are built with a warning."""

import json

import numpy as np
import pytest

from freecad.mesopack import api
from freecad.mesopack.core import MesostructureError
from freecad.mesopack.core.mesostructure import Mesostructure


def spheres(tmp_path, centers, boundary="inside", min_gap=0.1, wall_gap=0.0, r=5.0, name="m.json"):
    n = len(centers)
    target = {"volume_fraction": 0.01, "size_range": [10.0, 11.0], "grading": [[10.0, 0.0], [11.0, 100.0]],
              "interpolation": "linear"}
    m = Mesostructure([0, 0, 0], [100.0] * 3, boundary, min_gap, wall_gap, target, [10.0] * n, centers,
                      [[r, r, r]] * n, [np.eye(3)] * n).validate()
    p = tmp_path / name
    m.save(str(p))
    return str(p)


def _objects(doc):
    return sorted(o.Name for o in doc.Objects)


@pytest.mark.parametrize("case, centers, boundary", [
    ("duplicate", [[30, 30, 30], [60, 60, 60], [30, 30, 30]], "inside"),
    ("shifted copy", [[30, 30, 30], [60, 60, 60], [30.5, 30, 30]], "inside"),
    ("through a periodic face", [[2, 50, 50], [60, 60, 60], [97, 50, 50]], "periodic"),
])
def test_overlapping_inclusions_are_refused(doc, tmp_path, case, centers, boundary):
    path = spheres(tmp_path, centers, boundary)
    before = _objects(doc)
    with pytest.raises(MesostructureError, match=r"inclusions 0 and 2 overlap") as e:
        api.build(doc, path)
    assert ("through a periodic face" in str(e.value)) == (boundary == "periodic")
    assert _objects(doc) == before  # nothing added


def warnings_of(monkeypatch):
    """What goes to FreeCAD's Report view as warnings (FreeCAD's console does not write to Python's streams)."""
    import FreeCAD
    seen = []
    monkeypatch.setattr(FreeCAD.Console, "PrintWarning", lambda text: seen.append(text))
    return seen


def test_gap_and_wall_violations_build_with_a_warning(doc, tmp_path, monkeypatch):
    # 10.05 mm apart: 0.05 mm between the surfaces, closer than the gap 0.1 but not overlapping; the third
    # sphere 0.02 mm from the x0 face (wall gap 0.1)
    path = spheres(tmp_path, [[30, 30, 30], [40.05, 30, 30], [5.02, 70, 70]], wall_gap=0.1)
    seen = warnings_of(monkeypatch)
    meso = api.build(doc, path)
    assert meso.NumberOfInclusions == 3
    text = "".join(seen)
    assert "closer than the minimum gap 0.1 mm (first: inclusions 0 and 1)" in text, text[-500:]
    assert "closer than the wall gap 0.1 mm to a box face or outside it (first: inclusion 2)" in text


def test_clean_file_builds_silently(doc, tmp_path, monkeypatch):
    path = spheres(tmp_path, [[30, 30, 30], [60, 60, 60], [30, 70, 30]])
    seen = warnings_of(monkeypatch)
    api.build(doc, path)
    assert not any("built anyway" in t for t in seen), seen
    assert json.loads(open(path).read())["format"] == "mesopack.mesostructure"
