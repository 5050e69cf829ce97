"""The mesostructure file contract: what breaks it is refused with a message naming the problem."""

import copy
import json

import numpy as np
import pytest

from freecad.mesopack.core import Mesostructure, MesostructureError


def good():
    r = np.eye(3)
    return {"format": "mesopack.mesostructure", "version": 1, "units": "mm",
            "domain": {"origin": [0, 0, 0], "size": [20, 20, 20], "boundary": "inside"},
            "min_gap": 0.1, "wall_gap": 0.0,
            "target": {"volume_fraction": 0.1, "size_range": [4, 8], "grading": [[4, 50], [8, 100]],
                       "interpolation": "linear"},
            "inclusions": [{"sieve": 4.0, "center": [5, 5, 5], "semi_axes": [3, 2, 1], "axes": r.tolist()},
                           {"sieve": 4.0, "center": [14, 14, 14], "semi_axes": [2, 2, 2], "axes": r.tolist()}]}


def test_good_reads_and_round_trips():
    m = Mesostructure.from_dict(good())
    m2 = Mesostructure.from_json(m.to_json())
    assert np.array_equal(m.centers, m2.centers) and m2.boundary == "inside"
    np.testing.assert_allclose(m.volumes(), [4 / 3 * np.pi * 6, 4 / 3 * np.pi * 8])


def broken(path, value):
    d = copy.deepcopy(good())
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize("path, value, msg", [
    (("format",), "other", "not a mesostructure file"),
    (("version",), 3, "unsupported mesostructure version"),
    (("domain", "shape"), "cylinder", "domain.shape needs version 2"),
    (("units",), "in", "units must be 'mm'"),
    (("domain", "boundary"), "open", "'inside' or 'periodic'"),
    (("domain", "size"), [20, 20], "three numbers"),
    (("inclusions", 0, "semi_axes"), [1, 2, 3], "sorted a >= b >= c"),
    (("inclusions", 0, "semi_axes"), [3, 2, -1], "must be positive"),
    (("inclusions", 0, "axes"), [[1, 0, 0], [0, 1, 0], [0, 1, 0]], "not orthonormal"),
    (("inclusions", 0, "axes"), [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "not right-handed"),
    (("inclusions", 0, "center"), [1, 5, 5], "sticks out of the box"),
    (("inclusions", 1, "center"), "x", "must be numbers"),
    (("inclusions", 1, "axes"), KeyError, "missing key 'axes'"),
    (("target",), KeyError, "missing key 'target'"),
])
def test_contract_violations(path, value, msg):
    with pytest.raises(MesostructureError, match=msg):
        Mesostructure.from_dict(broken(path, value))


def test_not_json():
    with pytest.raises(MesostructureError, match="not a JSON"):
        Mesostructure.from_json("{oops")
    with pytest.raises(MesostructureError, match="JSON object"):
        Mesostructure.from_dict(json.loads("[1, 2]"))
