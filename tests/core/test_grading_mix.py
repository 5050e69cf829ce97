"""Grading curves, mix files and the per-class volumes and counts."""

import math
import os
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from freecad.mesopack.core import Bolomey, Fuller, MixError, SieveTable, ShapeWarning, load_mix, mix_from_dict
from freecad.mesopack.core.grading import GradingError

from core_common import ROOT

EX = os.path.join(ROOT, "examples")


def base_mix(**over):
    d = {
        "specimen": {"size": [60.0, 60.0, 60.0], "boundary": "inside"},
        "packing": {"volume_fraction": 0.3, "min_gap": 0.1, "wall_gap": 0.1, "n_max": 50, "seed": 3},
        "grading": {"type": "fuller", "dmax": 16.0, "size_range": [4.0, 16.0], "classes": [12.0, 8.0, 4.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 0.5},
                                   {"ratios": [2.0, 1.5, 1.0], "share": 0.5}]}],
    }
    for k, v in over.items():
        sect, key = k.split("__")
        if v is None:
            d[sect].pop(key, None)
        else:
            d[sect][key] = v
    return d


# ------------------------------------------------------------------ curves
def test_fuller_and_bolomey_equations():
    f = Fuller(20.0)
    assert_allclose(f.passing([5.0, 20.0, 0.0]), [50.0, 100.0, 0.0])
    b = Bolomey(22.4, 12.0)
    d = np.array([0.08, 6.3, 22.4])
    assert_allclose(b.passing(d), 12.0 + 88.0 * np.sqrt(d / 22.4))


def test_sieve_table_any_order_linear_and_log():
    rows = [[8.0, 40.0], [2.0, 10.0], [4.0, 20.0]]
    lin = SieveTable(rows, "linear")
    assert_allclose(lin.passing(3.0), 15.0)
    assert_allclose(lin.passing(6.0), 30.0)
    log = SieveTable(rows, "log")
    # halfway in log between 2 and 4 is sqrt(8)
    assert_allclose(log.passing(math.sqrt(8.0)), 15.0)
    assert log.passing(3.0) != lin.passing(3.0)
    assert np.isnan(lin.passing(1.0))  # below the table without a tail


def test_sieve_table_tail_meets_the_table():
    t = SieveTable([[16.0, 100.0], [6.3, 61.4]], "linear", tail=Bolomey(22.4, 12.0))
    b = Bolomey(22.4, 12.0)
    assert_allclose(t.passing(6.3), 61.4)
    assert_allclose(t.passing(5.0), 61.4 * b.passing(5.0) / b.passing(6.3))


@pytest.mark.parametrize("rows, msg", [
    ([[4.0, 50.0], [8.0, 40.0]], "not monotonic"),
    ([[4.0, 50.0], [8.0, 140.0]], "outside 0-100"),
    ([[4.0, -5.0], [8.0, 40.0]], "outside 0-100"),
    ([[4.0, 10.0], [4.0, 40.0]], "appears twice"),
    ([[0.0, 10.0], [4.0, 40.0]], "positive"),
    ([[4.0, 10.0]], "at least two"),
])
def test_sieve_table_errors(rows, msg):
    with pytest.raises(GradingError, match=msg):
        SieveTable(rows)


# ------------------------------------------------------------------ paper Table 2
def test_paper_5_1_class_volumes_match_table_2():
    """Class D_i holds the volume between D_i and the next larger sieve: Table 2's V_i column."""
    m = load_mix(os.path.join(EX, "paper_5_1.toml"))
    v_table2 = np.array([2.7896, 6.636, 9.1344, 10.1748, 9.7572, 7.8816, 3.4924])
    # the paper's own rounding: its last V_i (3.4924) differs from its passing column (53.62 - 50.1 = 3.52)
    assert_allclose(m.class_volume_shares(), v_table2 / v_table2.sum(), atol=6e-4)
    # Table 2 semi-axes of M2 for class 19: 19 x 17 x 7.6 mm
    protos = m.shapes[19.0]
    assert_allclose(2 * protos[2].semi_axes(19.0), [19.0, 17.0, 7.6])
    assert [p.share for p in protos] == [0.5, 0.25, 0.25]


def test_counts_carry_remainders():
    m = load_mix(os.path.join(EX, "paper_5_1.toml"))
    t = m.class_targets()
    want = got = 0.0
    for c in t:
        for p in c["prototypes"]:
            want += p["target_volume"]
            got += p["count"] * p["volume"]
            # cumulative volume (largest first) never off by more than half the latest inclusion
            assert abs(got - want) <= 0.5 * p["volume"] + 1e-6
    assert_allclose(got, 0.55 * 1e6, rtol=1e-3)


def test_examples_load_and_round_trip():
    for f in ("paper_5_1", "paper_5_2", "fuller_5_20_ellipsoids"):
        m = load_mix(os.path.join(EX, f + ".toml"))
        m2 = mix_from_dict(m.to_dict())
        assert m2.to_dict() == m.to_dict()
        assert m2.classes == m.classes
        assert_allclose(m2.class_volume_shares(), m.class_volume_shares())


def test_class_step_and_5_2_tail():
    m = load_mix(os.path.join(EX, "paper_5_2.toml"))
    assert m.classes == [float(x) for x in range(15, 4, -1)]
    assert_allclose(m.grading.passing(5.0), 56.07, atol=0.01)


# ------------------------------------------------------------------ bad mixes
@pytest.mark.parametrize("over, msg", [
    ({"packing__volum_fraction": 0.3}, "unknown key 'packing.volum_fraction'"),
    ({"packing__volume_fraction": 0.95}, "above what any packing"),
    ({"packing__volume_fraction": -0.1}, "must be positive"),
    ({"packing__min_gap": -1.0}, "must not be negative"),
    ({"specimen__size": [60.0, 0.0, 60.0]}, "positive sizes"),
    ({"specimen__size": [10.0, 60.0, 60.0]}, "smaller than the largest inclusion"),
    ({"specimen__boundary": "open"}, "'inside' or 'periodic'"),
    ({"grading__size_range": [16.0, 4.0]}, "must be below dmax"),
    ({"grading__size_range": [4.0, 25.0]}, "outside the curve"),
    ({"grading__classes": [12.0, 20.0, 4.0]}, "outside the size range"),
    ({"grading__classes": [12.0, 8.0]}, "must equal dmin"),
    ({"grading__classes": [12.0, -8.0, 4.0]}, "positive diameters"),
    ({"grading__type": "talbot"}, "'fuller', 'bolomey' or 'sieve'"),
])
def test_bad_mix_messages(over, msg):
    with pytest.raises(MixError, match=msg):
        mix_from_dict(base_mix(**over))


def test_bad_shapes():
    d = base_mix()
    d["shapes"][0]["prototypes"][1]["ratios"] = [2.0, 0.5, 1.0]
    with pytest.raises(MixError, match=r"must each be >= 1"):
        mix_from_dict(d)
    d = base_mix()
    d["shapes"][0]["prototypes"][1]["share"] = 0.4
    with pytest.raises(MixError, match=r"sum to 0.9, not 1"):
        mix_from_dict(d)
    d = base_mix()
    d["shapes"][0]["colour"] = "red"
    with pytest.raises(MixError, match=r"unknown key 'shapes\[0\].colour'"):
        mix_from_dict(d)
    d = base_mix()
    d["shapes"] = [{"classes": [12.0], "prototypes": [{"ratios": [1, 1, 1]}]}]
    with pytest.raises(MixError, match="class 8 mm has no shapes"):
        mix_from_dict(d)


def test_non_cubic_warning():
    d = base_mix()
    d["shapes"][0]["prototypes"][1]["ratios"] = [3.5, 1.5, 1.0]
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        mix_from_dict(d)
    assert any(issubclass(x.category, ShapeWarning) and "L/E = 3.5" in str(x.message) for x in w)


def test_not_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("this is [not toml\n")
    with pytest.raises(MixError, match="not a valid TOML file"):
        load_mix(str(p))
    with pytest.raises(MixError, match="not found"):
        load_mix(str(tmp_path / "missing.toml"))


# ------------------------------------------------------------------ MixError.key (issue 9 item 2)
def _raise_calls(path, cls):
    import ast
    tree = ast.parse(open(os.path.join(ROOT, path)).read())
    return [n for n in ast.walk(tree) if isinstance(n, ast.Raise) and isinstance(n.exc, ast.Call)
            and getattr(n.exc.func, "id", None) == cls]


@pytest.mark.parametrize("path, cls", [("freecad/mesopack/core/mix.py", "MixError"),
                                       ("freecad/mesopack/core/grading.py", "GradingError")])
def test_every_raise_gives_a_key(path, cls):
    calls = _raise_calls(path, cls)
    assert len(calls) > 10
    missing = [n.lineno for n in calls if not any(k.arg == "key" for k in n.exc.keywords)]
    assert missing == [], f"{path}: raise {cls} without key= at lines {missing}"


def _shapes(*protos, classes=None):
    t = {"prototypes": list(protos)}
    if classes is not None:
        t["classes"] = classes
    return [t]


def _sieve_grading(**g):
    d = {"type": "sieve", "sieves": [[4.0, 20.0], [8.0, 45.0], [16.0, 100.0]], "size_range": [4.0, 16.0],
         "classes": [12.0, 8.0, 4.0]}
    d.update(g)
    return d


@pytest.mark.parametrize("over, key", [
    ({"packing__volume_fraction": 0.9}, "packing.volume_fraction"),
    ({"packing__volume_fraction": "0.3"}, "packing.volume_fraction"),
    ({"packing__volume_fraction": 1e-9}, "packing.volume_fraction"),   # no inclusion (check_population)
    ({"packing__min_gap": -1.0}, "packing.min_gap"),
    ({"packing__min_gap": 55.0}, "packing.min_gap"),                  # does not fit in the box (check_box)
    ({"packing__wall_gap": float("nan")}, "packing.wall_gap"),
    ({"packing__n_max": 10 ** 30}, "packing.n_max"),
    ({"packing__seed": 1.5}, "packing.seed"),
    ({"packing__densify": 1}, "packing.densify"),
    ({"packing__bogus": 1}, "packing.bogus"),
    ({"specimen__size": [60.0, -1.0, 60.0]}, "specimen.size"),
    ({"specimen__size": 10.0}, "specimen.size"),                        # smaller than the largest inclusion
    ({"specimen__size": 1e5}, "specimen.size"),                         # too many inclusions
    ({"specimen__boundary": "open"}, "specimen.boundary"),
    ({"specimen__origin": [0, 0]}, "specimen.origin"),
    ({"grading__type": "weibull"}, "grading.type"),
    ({"grading__dmax": 0}, "grading.dmax"),
    ({"grading__interpolation": "cubic"}, "grading.interpolation"),
    ({"grading__size_range": [16.0, 4.0]}, "grading.size_range"),
    ({"grading__size_range": [4.0, 32.0]}, "grading.size_range"),
    ({"grading__classes": [12.0, 10.0]}, "grading.classes"),           # the smallest is not dmin
    ({"grading__classes": [12.0, 8.0, 4.0, 20.0]}, "grading.classes"),
    ({"grading__class_step": 1e-9}, "grading.classes"),                # both given
    ({"grading__classes": None, "grading__class_step": 1e-9}, "grading.class_step"),
    ({"grading__sieves": [[4.0, 20.0]]}, "grading.sieves"),            # only for type = 'sieve'
    ({"shapes__": None}, "shapes"),
])
def test_mix_error_key_names_the_key(over, key):
    d = base_mix()
    for k, v in over.items():
        sect, name = k.split("__")
        if sect == "shapes":
            d.pop("shapes")
        elif v is None:
            d[sect].pop(name)
        else:
            d[sect][name] = v
    with pytest.raises(MixError) as err:
        mix_from_dict(d)
    assert err.value.key == key, str(err.value)


@pytest.mark.parametrize("grading, shapes, key", [
    (_sieve_grading(sieves=[[4.0, 20.0], [8.0, 10.0], [16.0, 100.0]]), None, "grading.sieves"),
    (_sieve_grading(sieves=[[4.0, "x"], [16.0, 100.0]]), None, "grading.sieves"),
    (_sieve_grading(tail={"type": "fuller", "dmax": -1}), None, "grading.tail.dmax"),
    (_sieve_grading(tail={"type": "bolomey", "dmax": 16.0, "a": 120}), None, "grading.tail.a"),
    (_sieve_grading(tail={"type": "x"}), None, "grading.tail.type"),
    (None, _shapes({"ratios": [1.0, 1.0], "share": 1.0}), "shapes[0].prototypes[0].ratios"),
    (None, _shapes({"ratios": [1, 1, 1], "share": 0.5}, {"ratios": [2, 1, 1], "share": 0.2}), "shapes[0]"),
    (None, _shapes({"ratios": [1, 1, 1], "share": 1.0}, classes=[12.0, 5.0]), "shapes[0].classes"),
    (None, _shapes({"ratios": [1, 1, 1], "share": 1.0}, classes=[12.0, 8.0]), "shapes"),  # 4 mm has none
    (None, [{"prototypes": [{"ratios": [1, 1, 1]}], "colour": 1}], "shapes[0].colour"),
])
def test_mix_error_key_grading_and_shapes(grading, shapes, key):
    d = base_mix()
    if grading is not None:
        d["grading"] = grading
    if shapes is not None:
        d["shapes"] = shapes
    with pytest.raises(MixError) as err:
        mix_from_dict(d)
    assert err.value.key == key, str(err.value)


def test_mix_error_key_survives_pickle_and_files(tmp_path):
    import pickle
    e = pickle.loads(pickle.dumps(MixError("'packing.seed' must be a number", key="packing.seed")))
    assert isinstance(e, MixError) and e.key == "packing.seed" and str(e) == "'packing.seed' must be a number"
    assert MixError("x").key is None
    g = pickle.loads(pickle.dumps(GradingError("bad", key="grading.sieves")))
    assert g.key == "grading.sieves"
    p = tmp_path / "bad.toml"
    p.write_text("[specimen\n")
    with pytest.raises(MixError) as err:
        load_mix(str(p))
    assert err.value.key == ""  # the file as a whole


def test_mix_to_toml_round_trips_the_examples_and_refuses_what_toml_cannot_hold(tmp_path):
    import glob
    import tomllib

    from freecad.mesopack.core import load_mix, mix_to_toml, save_mix_toml
    files = sorted(glob.glob(os.path.join(ROOT, "examples", "*.toml")))
    assert len(files) >= 3
    for f in files:
        with open(f, "rb") as fh:
            d = tomllib.load(fh)
        assert tomllib.loads(mix_to_toml(d, header="a\nb")) == d, f
        path = save_mix_toml(d, str(tmp_path / os.path.basename(f)))
        assert load_mix(path).to_dict() == load_mix(f).to_dict()
    odd = {"name": 'q"\\\n\t\x01', "packing": {"seed": 2 ** 63 - 1, "x": [1.5e-300, float("inf")]},
           "k y": {"a b": True}}
    assert tomllib.loads(mix_to_toml(odd)) == odd
    for bad in ({"packing": {"seed": 2 ** 63}}, {"packing": {"seed": None}}, {"packing": {"x": object()}}):
        with pytest.raises(ValueError):
            mix_to_toml(bad)
    target = tmp_path / "kept.toml"
    target.write_text("old")
    with pytest.raises(ValueError):
        save_mix_toml({"packing": {"seed": None}}, str(target))
    assert target.read_text() == "old" and not os.path.exists(str(target) + ".part")
