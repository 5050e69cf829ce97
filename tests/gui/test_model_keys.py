"""The panel marks the field a MixError is about from its ``key``, not from the English message (issue 9 item 2).
Plain pytest with /usr/bin/python3 (no FreeCAD needed)."""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from freecad.mesopack.core import mix as mixmod  # noqa: E402
from freecad.mesopack.gui.model import FIELD_KEYS, PanelModel  # noqa: E402


@pytest.mark.parametrize("key, fields", [
    ("packing.volume_fraction", ["volume_fraction"]), ("specimen.size", ["size_x"]),
    ("grading.tail.dmax", ["tail_dmax"]), ("grading.tail.type", ["tail_type"]), ("grading.tail", ["tail_type"]),
    ("grading.classes", ["classes"]), ("grading.size_range", ["dmin"]), ("grading.sieves", ["sieves"]),
    ("shapes[2].prototypes[0].ratios", ["shapes"]), ("shapes", ["shapes"]),
    ("packing.max_time", []), ("", []), (None, []), ("grading.dmaxx", []),
])
def test_fields_of_key(key, fields):
    assert PanelModel.fields_of_key(key) == fields
    assert all(f in FIELD_KEYS or f in ("sieves", "shapes") for f in fields)


def test_the_field_comes_from_the_key_not_the_wording(monkeypatch):
    """A message that names one key while ``err.key`` names another: the field follows the key."""
    def fake(d):
        raise mixmod.MixError("'packing.volume_fraction' wording that names another key", key="packing.seed")
    monkeypatch.setattr(mixmod, "mix_from_dict", fake)
    r = PanelModel().validate()
    assert not r.ok and r.fields == ["seed"]

    def no_key(d):
        raise mixmod.MixError("'packing.volume_fraction' is bad (no key given)")
    monkeypatch.setattr(mixmod, "mix_from_dict", no_key)
    assert PanelModel().validate().fields == []
