"""The growth compaction (core/compaction.py): exact results for flat and elongated shapes, turning, uniform
orientations, the neighbour list, determinism, cancel, the legacy switch."""

import warnings

import numpy as np
import pytest
from scipy import stats

from freecad.mesopack.core import PackCancelled, mix_from_dict, pack, packer
from freecad.mesopack.core.compaction import _orthonormalise, _rodrigues, neighbour_pairs
from freecad.mesopack.core.verify import check_mesostructure

from test_grading_mix import base_mix
from test_packer import brute_force_gap_violations


def needle_plate(edge=40.0, phi=0.45, seed=1, gap=0.0, boundary="inside"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # L/E = 3 warns as non-cubic: expected
        return mix_from_dict({
            "specimen": {"size": [edge] * 3, "boundary": boundary},
            "packing": {"volume_fraction": phi, "min_gap": gap, "wall_gap": gap, "n_max": 100, "seed": seed},
            "grading": {"type": "fuller", "dmax": 20.0, "size_range": [5.0, 20.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": [3.0, 1.0, 1.0], "share": 0.5},
                                       {"ratios": [3.0, 3.0, 1.0], "share": 0.5}]}],
        })


def exact_clean(meso):
    chk = check_mesostructure(meso)
    return len(chk["pairs"]) == 0 and len(chk["walls"]) == 0 and chk["pairs_tested"] > 0


@pytest.mark.parametrize("periodic", [False, True])
def test_neighbour_pairs_are_all_pairs_within_reach(periodic):
    rng = np.random.default_rng(4)
    n, edge, skin = 3000, 60.0, 0.7
    c = rng.random((n, 3)) * edge
    rad = 0.5 + 4.5 * rng.random(n) ** 3
    a, b = neighbour_pairs(c, rad, skin, np.zeros(3), np.full(3, edge), periodic)
    i, j = np.triu_indices(n, 1)
    r = c[j] - c[i]
    if periodic:
        r -= edge * np.round(r / edge)
    near = np.linalg.norm(r, axis=1) < rad[i] + rad[j] + skin
    assert np.array_equal(np.stack([a, b], 1), np.stack([i[near], j[near]], 1))


def test_rotations_stay_rotations():
    rng = np.random.default_rng(1)
    w = rng.standard_normal((500, 3)) * 0.3
    M = _rodrigues(w)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", M, M), np.broadcast_to(np.eye(3), M.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(M), 1.0, atol=1e-14)
    # M turns by |w| about w: w itself is fixed
    np.testing.assert_allclose(np.einsum("nij,nj->ni", M, w), w, atol=1e-14)
    np.testing.assert_allclose(np.arccos((np.trace(M, axis1=1, axis2=2) - 1) / 2), np.linalg.norm(w, axis=1),
                               atol=1e-7)
    R = M + 1e-9 * rng.standard_normal(M.shape)
    Ro = _orthonormalise(R)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", Ro, Ro), np.broadcast_to(np.eye(3), M.shape), atol=1e-14)
    assert np.abs(Ro - M).max() < 1e-8


def test_needles_and_plates_exact_and_turned():
    res = pack(needle_plate())
    st = res.stats
    assert res.ok and st["take_and_place_fraction"] < 0.42
    assert st["n_placed"] == st["n_target"]  # the grading is then the population's (whole counts in a small box)
    assert st["counters"]["turns"] > 0
    assert any("resolved at full size" in line for line in st["log"])
    assert exact_clean(res.meso)
    assert brute_force_gap_violations(res.meso) == 0


def test_needles_and_plates_with_gap_and_periodic_images():
    res = pack(needle_plate(gap=0.1, phi=0.42))
    assert res.ok and exact_clean(res.meso) and brute_force_gap_violations(res.meso) == 0
    res = pack(needle_plate(boundary="periodic", phi=0.45))
    assert res.ok and exact_clean(res.meso) and brute_force_gap_violations(res.meso) == 0


def test_orientations_stay_uniform_away_from_the_walls():
    # a dense packing: 0.60 of ellipsoids 2:1.5:1 from take-and-place at about 0.5, most inclusions turned
    d = base_mix(packing__volume_fraction=0.6, packing__min_gap=0.0, packing__wall_gap=0.0,
                 specimen__size=[80.0, 80.0, 80.0])
    d["shapes"] = [{"prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]}]
    d["grading"] = {"type": "fuller", "dmax": 20.0, "size_range": [5.0, 20.0], "class_step": 1.0}
    res = pack(mix_from_dict(d))
    m = res.meso
    assert res.ok and exact_clean(m)
    inner = np.all((m.centers - m.origin > 20.0) & (m.origin + m.size - m.centers > 20.0), axis=1)
    assert inner.sum() > 300
    for k in (0, 2):  # long and short axes: each component of a uniform direction has |x| uniform on [0, 1]
        e = m.axes[inner, k, :]
        for j in range(3):
            assert stats.kstest(np.abs(e[:, j]), "uniform").pvalue > 1e-3


def test_compaction_is_deterministic_and_seeded():
    a = pack(needle_plate(edge=35.0), seed=3).meso.to_json()
    b = pack(needle_plate(edge=35.0), seed=3).meso.to_json()
    c = pack(needle_plate(edge=35.0), seed=4).meso.to_json()
    assert a == b and a != c


def test_cancel_during_compaction():
    seen = []

    def progress(f, msg):
        seen.append(msg)

    def cancel():
        return any(m.startswith("compaction:") and "overlapping" in m for m in seen)

    with pytest.raises(PackCancelled):
        pack(needle_plate(edge=35.0), progress=progress, cancel=cancel)
    assert any("overlapping pairs" in m for m in seen)


def test_legacy_compaction_still_reachable(monkeypatch):
    monkeypatch.setattr(packer, "COMPACTION", "legacy")
    d = base_mix(packing__volume_fraction=0.45, packing__n_max=30)
    res = pack(mix_from_dict(d))
    assert res.ok and exact_clean(res.meso)
    assert not any("resolved at full size" in line for line in res.stats["log"])
