"""The task panel's model without any widget: plain pytest with /usr/bin/python3 (no FreeCAD needed)."""

import os
import sys

import numpy as np
import pytest

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from freecad.mesopack.core import load_mix, mix_from_dict  # noqa: E402
from freecad.mesopack.gui.model import (ALL_CLASSES, PanelModel, achieved_grading, mix_to_toml,  # noqa: E402
                                        parse_number, parse_table_text, save_mix_toml)

EXAMPLES = os.path.join(ROOT, "examples")


def small_fuller():
    m = PanelModel()
    m.values.update(size_x=60.0, size_y=60.0, size_z=60.0, volume_fraction=0.25, grading_type="fuller",
                    dmax=16.0, dmin=8.0, range_max=16.0, classes="12, 8")
    m.shapes = [[ALL_CLASSES, "2", "1.5", "1", "1"]]
    return m


def test_default_model_is_valid():
    r = PanelModel().validate()
    assert r.ok, r.message


def test_fuller_round_trip():
    m = small_fuller()
    r = m.validate()
    assert r.ok, r.message
    d = r.mix.to_dict()
    m2 = PanelModel.from_mix_dict(d)
    assert m2.values["classes"] == "12, 8"
    assert m2.shapes == [[ALL_CLASSES, "2", "1.5", "1", "1"]]
    assert mix_from_dict(m2.to_mix_dict()).to_dict() == d


@pytest.mark.parametrize("name", sorted(f for f in os.listdir(EXAMPLES) if f.endswith(".toml")))
def test_examples_round_trip(name):
    mix = load_mix(os.path.join(EXAMPLES, name))
    d = mix.to_dict()
    m = PanelModel.from_mix_dict(d)
    r = m.validate()
    assert r.ok, r.message
    assert r.mix.to_dict()["grading"] == d["grading"] or r.mix.class_targets() == mix.class_targets()
    assert [t["sieve"] for t in r.mix.class_targets()] == mix.classes
    for a, b in zip(r.mix.class_targets(), mix.class_targets()):
        assert [p["count"] for p in a["prototypes"]] == [p["count"] for p in b["prototypes"]]
    assert r.mix.to_dict()["packing"] == d["packing"]
    assert r.mix.to_dict()["specimen"] == d["specimen"]


def test_paper_table2_layout():
    m = PanelModel.from_mix_dict(load_mix(os.path.join(EXAMPLES, "paper_5_1.toml")).to_dict())
    assert m.shapes[0] == ["22", "22", "22", "16", "1"]
    assert [r[0] for r in m.shapes[1:4]] == ["19"] * 3
    assert m.values["grading_type"] == "sieve" and m.sieves[0] == ["25", "100"]


def test_bad_cells_are_marked():
    m = small_fuller()
    m.values["grading_type"] = "sieve"
    m.values["dmin"], m.values["range_max"] = 8.0, 16.0
    m.sieves = [["16", "100"], ["abc", "50"], ["8", "120"], ["4", "30"]]
    cells = {(c.table, c.row, c.col) for c in m.cell_errors()}
    assert ("sieves", 1, 0) in cells and ("sieves", 2, 1) in cells
    r = m.validate()
    assert not r.ok and "row 2" in r.message


def test_non_monotonic_sieves():
    m = small_fuller()
    m.values["grading_type"] = "sieve"
    m.sieves = [["16", "100"], ["12", "60"], ["8", "70"], ["4", "30"]]
    errs = m.cell_errors()
    assert any(c.row == 1 and c.col == 1 and "fall" in c.reason for c in errs)


def test_shape_shares_must_sum_to_one():
    m = small_fuller()
    m.shapes = [["12", "1", "1", "1", "0.5"], ["12", "2", "1.5", "1", "0.4"], [ALL_CLASSES, "1", "1", "1", "1"]]
    errs = m.cell_errors()
    assert {(c.row, c.col) for c in errs} == {(0, 4), (1, 4)}
    assert "sum to 0.9" in errs[0].reason
    m.shapes[1][4] = "0.5"
    assert m.validate().ok


def test_shape_ratio_and_class_errors():
    m = small_fuller()
    m.shapes = [["13", "1", "1", "1", "1"], ["8", "0.5", "1", "x", "1"], [ALL_CLASSES, "1", "1", "1", "1"]]
    cells = {(c.row, c.col) for c in m.cell_errors()}
    assert cells == {(0, 0), (1, 1), (1, 3)}


def test_missing_shapes_for_a_class_is_a_message():
    m = small_fuller()
    m.shapes = [["12", "1", "1", "1", "1"]]
    r = m.validate()
    assert not r.ok and "8 mm has no shapes" in r.message and r.fields == ["shapes"]


def test_scalar_errors_name_the_field():
    m = small_fuller()
    m.values["volume_fraction"] = 0.9
    r = m.validate()
    assert not r.ok and "volume_fraction" in r.message and r.fields == ["volume_fraction"]
    m = small_fuller()
    m.values["size_x"] = 10.0
    r = m.validate()
    assert not r.ok and r.fields == ["size_x"]
    m = small_fuller()
    m.values["classes"] = "12, x"
    r = m.validate()
    assert not r.ok and r.fields == ["classes"]
    m = small_fuller()
    m.values["classes"] = "12, 10"
    r = m.validate()
    assert not r.ok and "smallest class" in r.message


def test_shape_warning_is_not_an_error():
    m = small_fuller()
    m.shapes = [[ALL_CLASSES, "4", "2", "1", "1"]]
    r = m.validate()
    assert r.ok and r.warnings and "L/E" in r.warnings[0]


def test_parse_number():
    assert parse_number("12,5") == 12.5
    assert parse_number(" 97 % ") == 97.0
    assert parse_number("4 mm") == 4.0
    assert parse_number("1e-1") == 0.1
    assert parse_number("abc") is None and parse_number("") is None and parse_number("nan") is None


def test_parse_pasted_text():
    assert parse_table_text("Sieve\tPassing\n16\t100\n12,5\t88\n\n8\t69.6\n", 2) == [
        ["16", "100"], ["12,5", "88"], ["8", "69.6"]]
    assert parse_table_text("sieve,passing\n16,100\n8,60\n", 2) == [["16", "100"], ["8", "60"]]
    assert parse_table_text("16;100\n8;60,5", 2) == [["16", "100"], ["8", "60,5"]]
    assert parse_table_text("16 100\n8", 2) == [["16", "100"], ["8", ""]]


def test_fill_classes():
    m = small_fuller()
    m.values.update(dmin=5.0, range_max=20.0)
    m.fill_classes(5.0)
    assert m.values["classes"] == "15, 10, 5"


def test_achieved_grading_of_a_pack():
    from freecad.mesopack.core import pack
    mix = small_fuller().validate().mix
    res = pack(mix, seed=1)
    g = achieved_grading(mix, res.meso)
    assert g["sieves"] == [8.0, 12.0, 16.0]
    assert g["achieved"][0] == 0.0 and abs(g["achieved"][-1] - 100.0) < 1e-9
    assert g["target"][0] == 0.0 and abs(g["target"][-1] - 100.0) < 1e-9
    assert sum(c["count"] for c in g["classes"]) == len(res.meso)
    assert 0.0 < g["fraction"] <= 0.26
    # one source of the errors: the panel shows the numbers of the CLI's report and the packer's stats
    from freecad.mesopack.core.report import grading_errors
    assert g["max_error"] == grading_errors(res.meso)["max_error"] == res.stats["grading"]["max_error"]
    assert g["mean_error"] == grading_errors(res.meso)["mean_error"]
    # the target read from the stored curve is the mix's exact curve at the sieves
    assert np.allclose(g["target"], np.atleast_1d(mix.target_passing(g["sieves"])), atol=1e-9)
    # reached, and the bulk fraction, as the packer's stats say (stored in the packing the panel shows)
    assert g["reached"] is res.ok and g["missing"] == res.stats["missing"]
    assert g["bulk_fraction"] == res.stats["bulk"]["bulk_fraction"] or (
        g["bulk_fraction"] is None and res.stats["bulk"]["bulk_fraction"] is None)
    from freecad.mesopack.core import Mesostructure
    m = res.meso
    one_less = Mesostructure.from_dict(m.to_dict())
    one_less.extra["stats"]["n_placed"] -= 1
    g1 = achieved_grading(mix, one_less)
    assert not g1["reached"] and g1["missing"] == 1


# ------------------------------------------------------------------------------------------------------------
# mix files (issue 8 item 7): what the panel saves, core.load_mix reads back as the same mix


@pytest.mark.parametrize("name", sorted(f for f in os.listdir(EXAMPLES) if f.endswith(".toml")))
def test_saved_mix_reads_back_as_the_same_mix(name, tmp_path):
    d = load_mix(os.path.join(EXAMPLES, name)).to_dict()
    path = save_mix_toml(d, str(tmp_path / "saved.toml"), header="saved by a test\nsecond line")
    text = open(path, encoding="utf-8").read()
    assert text.startswith("# saved by a test\n# second line\n")
    assert load_mix(path).to_dict() == d
    # and what the panel shows of it is that mix again
    r = PanelModel.from_mix_dict(load_mix(path).to_dict()).validate()
    assert r.ok, r.message
    assert r.mix.class_targets() == load_mix(os.path.join(EXAMPLES, name)).class_targets()


def test_panel_model_saved_and_loaded():
    m = small_fuller()
    m.values.update(grading_type="bolomey", a=12.0, boundary="periodic", seed=7, min_gap=1e-5)
    m.shapes = [["12", "2", "1.5", "1", "0.25"], ["12", "1", "1", "1", "0.75"], [ALL_CLASSES, "1.6", "1.2", "1", "1"]]
    r = m.validate()
    assert r.ok, r.message
    d = r.mix.to_dict()
    text = mix_to_toml(d)
    assert tomllib.loads(text) == d
    assert mix_from_dict(tomllib.loads(text)).to_dict() == d
    assert "min_gap = 1e-05" in text and 'boundary = "periodic"' in text


def test_toml_text_of_awkward_values():
    d = {"name": 'quote " backslash \\ tab \t newline \n del \x7f bell \x07 µm ü', "description": "",
         "specimen": {"size": [1.0, 2.5, 1e20], "origin": [-0.0, 0.0, 0.0], "boundary": "inside"},
         "packing": {"n_max": 10 ** 12, "dislocation": False, "volume_fraction": 0.1 + 0.2},
         "grading": {"type": "sieve", "sieves": [[16.0, 100.0], [8.0, 1 / 3]], "classes": [],
                     "tail": {"type": "bolomey", "a": 12.0, "dmax": 22.4}},
         "shapes": [{"classes": [8.0], "prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]},
                    {"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}],
         "odd key.with dots": {"x y": 1}}
    back = tomllib.loads(mix_to_toml(d))
    assert back == d
    assert repr(back["packing"]["volume_fraction"]) == repr(0.1 + 0.2)
    with pytest.raises(ValueError):
        mix_to_toml({"packing": {"seed": None}})


def test_failed_save_keeps_the_old_file(tmp_path):
    path = tmp_path / "mix.toml"
    path.write_text("old\n")
    with pytest.raises(ValueError):
        save_mix_toml({"packing": {"seed": object()}}, str(path))
    assert path.read_text() == "old\n" and sorted(os.listdir(tmp_path)) == ["mix.toml"]


def test_cell_messages_are_whole_sentences():
    """The messages built from one translatable sentence each read as before."""
    m = small_fuller()
    m.shapes = [["13", "1", "1", "1", "1"], ["12", "1", "1", "1", "0.5"], ["12", "2", "1.5", "1", "0.4"],
                [ALL_CLASSES, "1", "1", "1", "0.7"]]
    reasons = {(c.row, c.col): c.reason for c in m.cell_errors()}
    assert reasons[(0, 0)] == "not one of the classes (12, 8) or 'all'"
    assert reasons[(1, 4)] == "the shares of 12 mm sum to 0.9, not 1"
    assert reasons[(3, 4)] == "the shares of all classes sum to 0.7, not 1"
    assert m.validate().message == "shapes table, row 1: not one of the classes (12, 8) or 'all'"
    m = small_fuller()
    m.values["grading_type"] = "sieve"
    m.sieves = [["16", "100"], ["12", "60"], ["8", "70"], ["4", "30"]]
    r = m.validate()
    assert r.message == "sieve table, row 2: passing must not fall as the sieve grows (70 % at 8 mm, 60 % at 12 mm)"


def test_cylinder_and_voids_round_trip():
    """A cylinder mix with air voids through the panel's model: the cylinder is the boundary choice "cylinder"
    with its diameter in the length field and its height in the height field, and the voids (no fields of their
    own yet) come back unchanged; a box picked as a cylinder writes shape, diameter and height."""
    d = load_mix(os.path.join(EXAMPLES, "cylinder_100x200.toml")).to_dict()
    d["voids"] = {"fraction": 0.02, "size_range": [1.0, 4.0]}
    want = mix_from_dict(d).to_dict()
    m = PanelModel.from_mix_dict(want)
    assert m.values["boundary"] == "cylinder" and (m.values["size_x"], m.values["size_z"]) == (100.0, 200.0)
    r = m.validate()
    assert r.ok, r.message
    assert mix_from_dict(m.to_mix_dict()).to_dict() == want
    box = small_fuller()
    box.values.update(boundary="cylinder", size_x=50.0, size_z=90.0)
    got = mix_from_dict(box.to_mix_dict())
    assert got.shape == "cylinder" and (got.diameter, got.height) == (50.0, 90.0) and got.boundary == "inside"
