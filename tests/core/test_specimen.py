"""Cylinder specimens (issue 23): exact containment against independent references, the clamp, packing in a
cast cylinder (checked by Monte Carlo points on every inclusion's surface), the mix keys and the file format."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from freecad.mesopack.core import MixError, mix_from_dict, pack
from freecad.mesopack.core.mesostructure import Mesostructure, MesostructureError
from freecad.mesopack.core.report import wall_profile
from freecad.mesopack.core.rotations import random_axes, shape_matrices
from freecad.mesopack.core.specimen import Cylinder, mantle_reach
from freecad.mesopack.core.verify import check_mesostructure


def _random_ellipsoids(n, seed, lo=0.3, hi=3.0):
    rng = np.random.default_rng(seed)
    R = random_axes(rng, n)
    L = np.sort(rng.uniform(lo, hi, (n, 3)), axis=1)[:, ::-1]
    return rng, R, L, shape_matrices(R, L)


def _sampled_reach(p, Q2, m=20001):
    """max |p + z| over m points of each ellipse's boundary (numpy's eigh; a lower bound, within about
    (pi / m)^2 relative of the maximum)."""
    th = np.linspace(0.0, 2.0 * np.pi, m)
    circ = np.stack([np.cos(th), np.sin(th)])
    out = np.empty(len(p))
    for k in range(len(p)):
        w, V = np.linalg.eigh(Q2[k])
        pts = p[k][:, None] + V @ (np.sqrt(w)[:, None] * circ)
        out[k] = np.sqrt((pts ** 2).sum(axis=0)).max()
    return out


def test_mantle_reach_against_sampled_boundaries():
    _rng, _R, _L, Q = _random_ellipsoids(400, 1)
    rng = np.random.default_rng(2)
    p = rng.normal(0.0, 3.0, (400, 2))
    p[:20] = 0.0            # on the axis: the reach is the major semi-axis
    p[20:40] *= 1e-9        # next to it
    reach, y = mantle_reach(p, Q[:, :2, :2])
    ref = _sampled_reach(p, Q[:, :2, :2])
    assert np.all(reach >= ref * (1.0 - 1e-13))      # a maximum is at least every sampled value
    assert np.all(reach <= ref * (1.0 + 1e-6))       # and no more than the sampling error above them
    assert_allclose(np.linalg.norm(y, axis=1), reach, rtol=1e-14)
    # the farthest points lie on the ellipses
    z = y - p
    Q2i = np.linalg.inv(Q[:, :2, :2])
    assert_allclose(np.einsum("ni,nij,nj->n", z, Q2i, z), 1.0, rtol=1e-9)
    assert_allclose(reach[:20], np.sqrt(np.linalg.eigvalsh(Q[:20, :2, :2])[:, 1]), rtol=1e-12)


def test_mantle_reach_analytic_cases():
    Q2 = np.array([np.diag([4.0, 1.0])] * 4 + [np.eye(2) * 2.25])
    p = np.array([[3.0, 0.0], [0.0, 0.5], [0.0, -3.0], [0.0, 0.0], [1.0, 2.0]])
    reach, _y = mantle_reach(p, Q2)
    # along the major axis 3 + 2. Across it, while |p2| <= (q1 - q2) / sqrt(q2) = 3 (the "hard case"), the farthest
    # points have z2 = p2 q2 / (q1 - q2) and |y|^2 = q1 + p2^2 q1 / (q1 - q2); at |p2| = 3 that is the minor
    # vertex, 3 + 1. On the axis the major semi-axis; a circle: |p| + its radius
    hard = math.sqrt(4.0 + 0.25 * 4.0 / 3.0)
    assert_allclose(reach, [5.0, hard, 4.0, 2.0, math.sqrt(5.0) + 1.5], rtol=1e-12)


def test_cylinder_gaps_against_surface_points():
    """The exact gaps (ends and mantle) against the gaps of 20,000 points on each ellipsoid's surface."""
    rng, R, L, Q = _random_ellipsoids(300, 3, 0.5, 4.0)
    cyl = Cylinder([1.0, -2.0, 3.0], 30.0, 50.0)
    C = cyl.random_points(rng, 300)
    gaps = cyl.wall_gaps(C, Q)
    u = rng.standard_normal((20000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for k in range(0, 300, 7):
        pts = C[k] + (u * L[k]) @ R[k]
        g = cyl.point_gaps(pts).min()
        assert gaps[k] <= g + 1e-12                        # the exact gap is at most every sampled point's
        assert gaps[k] >= g - 2e-3 * L[k, 0]               # and the sampled minimum comes close to it


def test_clamp_moves_inside_and_touches():
    rng, _R, _L, Q = _random_ellipsoids(2000, 4)
    cyl = Cylinder([0.0, 0.0, 0.0], 20.0, 30.0)
    C = np.c_[rng.uniform(-2.0, 22.0, (2000, 2)), rng.uniform(-2.0, 32.0, 2000)]
    wall, eps = 0.5, 1e-9
    before = cyl.wall_gaps(C, Q)
    C2, sel, normal, over = cyl.clamp(C, Q, wall, eps)
    after = cyl.wall_gaps(C2, Q)
    assert np.all(after >= wall)
    moved = np.flatnonzero(np.any(C2 != C, axis=1))
    assert len(moved) > 500 and np.all(before[moved] < wall + eps)
    # moved ones end at the bound (to 1e-7 of the radius), not somewhere deep inside
    assert np.all(after[moved] <= wall + 1e-7 * cyl.radius)
    untouched = np.setdiff1d(np.arange(2000), moved)
    assert np.all(before[untouched] >= wall + eps)
    assert_allclose(np.linalg.norm(normal, axis=1), 1.0, rtol=1e-12)
    assert np.all(normal[:, 2] == 0.0) and np.all(over >= 0.0)


def _cylinder_mix(phi=0.45, seed=1, **specimen):
    sp = {"shape": "cylinder", "diameter": 30.0, "height": 60.0}
    sp.update(specimen)
    return {"specimen": sp,
            "packing": {"volume_fraction": phi, "min_gap": 0.1, "wall_gap": 0.2, "seed": seed},
            "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "classes": [6.0, 4.0]},
            "shapes": [{"prototypes": [{"ratios": [3.0, 1.5, 1.0], "share": 0.5},
                                       {"ratios": [1.0, 1.0, 1.0], "share": 0.5}]}]}


@pytest.fixture(scope="module")
def packed():
    return pack(mix_from_dict(_cylinder_mix(phi=0.50)))


def test_cylinder_packing_reaches_and_is_exact(packed):
    r = packed
    m = r.meso
    assert r.ok and r.stats["reached"] and m.shape == "cylinder"
    # the fraction refers to the cylinder's volume, not its bounding box
    assert_allclose(m.volumes().sum() / (math.pi * 15.0 ** 2 * 60.0), 0.50, atol=2e-3)
    assert_allclose(m.volume_fraction(), r.stats["achieved_fraction"], rtol=1e-12)
    chk = check_mesostructure(m)
    assert len(chk["pairs"]) == 0 and len(chk["walls"]) == 0 and chk["pairs_tested"] > 0
    # independent containment: 4,000 points on every inclusion's surface against the cylinder's faces
    rng = np.random.default_rng(7)
    u = rng.standard_normal((4000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    pts = m.centers[:, None, :] + np.einsum("kj,nji->nki", u, m.semi_axes[:, :, None] * m.axes)
    rho = np.hypot(pts[..., 0] - 15.0, pts[..., 1] - 15.0)
    assert rho.max() <= 15.0 - 0.2 + 1e-9
    assert pts[..., 2].min() >= 0.2 - 1e-9 and pts[..., 2].max() <= 60.0 - 0.2 + 1e-9
    # the packing uses the mantle: some inclusions come within 0.1 mm of the wall gap there
    assert np.sum(15.0 - 0.2 - rho.max(axis=1) < 0.1) >= 20


def test_cylinder_mantle_turns_elongated_inclusions_tangential(packed):
    """A hard mantle makes the needles that touch it lie along it: their long axis is mostly across the radial
    normal (|e1 . n| near 0; uniform directions give a mean of 0.5)."""
    m = packed.meso
    cyl = m.region()
    Q = m.shape_matrices()
    gap = cyl.mantle_gaps(m.centers, Q)
    needle = m.semi_axes[:, 0] / m.semi_axes[:, 1] >= 1.5
    touch = needle & (gap <= 0.2 + 0.05 * m.semi_axes[:, 2]) & (cyl.end_gaps(m.centers, Q) > 2.0)
    assert touch.sum() >= 10
    n = m.centers[touch, :2] - 15.0
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    cos = np.abs(np.einsum("ni,ni->n", m.axes[touch, 0, :2], n))
    assert cos.mean() < 0.42 and np.mean(cos > 0.9) < 0.1   # (without the mantle's turns: 0.49-0.55, 0.12-0.14)


def test_cylinder_file_round_trip_and_version(packed, tmp_path):
    m = packed.meso
    d = json.loads(m.to_json())
    assert d["version"] == 2 and d["domain"]["shape"] == "cylinder"
    assert d["domain"]["diameter"] == 30.0 and d["domain"]["height"] == 60.0 and d["domain"]["size"] == [30, 30, 60]
    m2 = Mesostructure.from_json(m.to_json())
    assert m2.specimen == m.specimen and m2.volume_fraction() == m.volume_fraction()
    box = json.loads(m.to_json())
    box["version"] = 1
    with pytest.raises(MesostructureError, match="needs version 2"):
        Mesostructure.from_dict(box)
    # an inclusion moved through the mantle (still inside the bounding box) is refused on reading
    bad = json.loads(m.to_json())
    k = int(np.argmax(np.hypot(m.centers[:, 0] - 15, m.centers[:, 1] - 15)))
    c = np.array(bad["inclusions"][k]["center"])
    c[:2] = 15.0 + (c[:2] - 15.0) / np.linalg.norm(c[:2] - 15.0) * 14.9
    bad["inclusions"][k]["center"] = c.tolist()
    with pytest.raises(MesostructureError, match="sticks out of the cylinder"):
        Mesostructure.from_dict(bad)


def test_cylinder_wall_profile_is_the_cylinders(packed):
    b = wall_profile(packed.meso)
    # the sampled fraction (points inside the cylinder only) against the exact one: the sampling error of
    # about 250,000 points
    assert abs(b["box_sampled"] - b["box_exact"]) < 0.01
    assert b["bulk_fraction"] is not None and b["profile"]
    assert b["profile"][0]["fraction"] < b["bulk_fraction"]     # the wall effect at the mantle and the ends


@pytest.mark.parametrize("change, match", [
    ({"size": [30, 30, 60]}, "not 'specimen.size'"),
    ({"boundary": "periodic"}, "periodic boundaries are for boxes"),
    ({"diameter": None}, "missing key 'specimen.diameter'"),
    ({"height": -1.0}, "specimen.height"),
    ({"shape": "sphere"}, "'specimen.shape' must be one of"),
])
def test_cylinder_mix_errors(change, match):
    d = _cylinder_mix()
    d["specimen"].update(change)
    d["specimen"] = {k: v for k, v in d["specimen"].items() if v is not None}
    with pytest.raises(MixError, match=match):
        mix_from_dict(d)


def test_box_keys_refused_and_mix_round_trip():
    d = {"specimen": {"size": [40, 40, 40], "diameter": 40.0}, "packing": {"volume_fraction": 0.3},
         "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "classes": [6.0, 4.0]},
         "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}
    with pytest.raises(MixError, match="is for shape = 'cylinder'"):
        mix_from_dict(d)
    mix = mix_from_dict(_cylinder_mix())
    again = mix_from_dict(mix.to_dict())
    assert again.to_dict() == mix.to_dict() and again.shape == "cylinder"
    assert_allclose(again.box_volume, math.pi * 15.0 ** 2 * 60.0, rtol=1e-14)


# ------------------------------------------------------------------------------------------------ air voids
def _void_mix(**voids):
    v = {"fraction": 0.02, "size_range": [1.0, 4.0]}
    v.update(voids)
    d = _cylinder_mix(phi=0.40)
    d["specimen"] = {"shape": "cylinder", "diameter": 30.0, "height": 40.0}
    d["voids"] = {k: x for k, x in v.items() if x is not None}
    return d


def test_void_population_follows_the_mix():
    mix = mix_from_dict(_void_mix())
    assert mix.void_classes == [4.0, 2.0, 1.0]
    assert_allclose(mix.void_shares, [4 / 7, 2 / 7, 1 / 7])     # in proportion to the diameter by default
    t = mix.void_targets()
    got = sum(v["count"] * v["volume"] for v in t)
    assert abs(got - 0.02 * mix.box_volume) <= 0.5 * t[-1]["volume"] + 1e-9
    mix = mix_from_dict(_void_mix(classes=[3.0, 1.5], shares=[0.5, 0.5], ratios=[1.25, 1.25, 1.0]))
    t = mix.void_targets()
    assert [v["sieve"] for v in t] == [3.0, 1.5] and mix.void_ratios == (1.25, 1.25, 1.0)
    assert_allclose(t[0]["semi_axes"], [1.5, 1.5, 1.2])
    again = mix_from_dict(mix.to_dict())
    assert again.to_dict() == mix.to_dict()


@pytest.mark.parametrize("change, match", [
    ({"fraction": 0.3}, "'voids.fraction' = 0.3 is above"),
    ({"ratios": [3.0, 1.0, 1.0]}, "'voids.ratios'"),
    ({"shares": [0.5, 0.4, 0.2]}, "'voids.shares' must be 3"),
    ({"classes": [8.0, 1.0]}, "within 'voids.size_range'"),
    ({"size_range": [4.0, 1.0]}, "dmin < dmax"),
    ({"radius": 1.0}, "voids.radius"),
])
def test_void_mix_errors(change, match):
    with pytest.raises(MixError, match=match):
        mix_from_dict(_void_mix(**change))


@pytest.fixture(scope="module")
def with_voids():
    return pack(mix_from_dict(_void_mix()))


def test_voids_are_packed_exactly_with_the_aggregates(with_voids):
    r = with_voids
    m = r.meso
    assert r.ok and m.is_void.sum() == sum(v["target_count"] for v in r.stats["voids"]) > 100
    V = math.pi * 15.0 ** 2 * 40.0
    assert_allclose(m.void_fraction(), m.volumes()[m.is_void].sum() / V, rtol=1e-12)
    assert abs(m.void_fraction() - 0.02) < 0.5 * (4.0 / 3.0 * math.pi * 0.5 ** 3) / V + 1e-12
    # the aggregates' fraction and grading are the aggregates' alone
    assert_allclose(m.volume_fraction(), m.volumes()[~m.is_void].sum() / V, rtol=1e-12)
    assert abs(r.stats["achieved_fraction"] - 0.40) < 2e-3 and r.stats["grading"]["max_error"] < 1.0
    assert m.classes() == [6.0, 4.0] and len(m.aggregates()) == int((~m.is_void).sum())
    # voids keep the gap from the aggregates, from each other and from the walls (the independent check)
    chk = check_mesostructure(m)
    assert len(chk["pairs"]) == 0 and len(chk["walls"]) == 0
    v, a = np.flatnonzero(m.is_void), np.flatnonzero(~m.is_void)
    d = np.linalg.norm(m.centers[v][:, None] - m.centers[a][None], axis=2)
    assert d.min() > 0.0 and np.any(d - m.semi_axes[v, 0][:, None] - m.semi_axes[a, 0][None] < 0.5)


def test_voids_in_the_file_and_the_report(with_voids):
    from freecad.mesopack.core.report import summary
    m = with_voids.meso
    d = json.loads(m.to_json())
    assert d["version"] == 2
    assert sum(1 for e in d["inclusions"] if e.get("phase") == "void") == int(m.is_void.sum())
    m2 = Mesostructure.from_json(m.to_json())
    assert np.array_equal(m2.phase, m.phase) and m2.void_fraction() == m.void_fraction()
    d["version"] = 1
    d["domain"] = {k: d["domain"][k] for k in ("origin", "size", "boundary")}
    with pytest.raises(MesostructureError, match="'phase' must be"):
        Mesostructure.from_dict(d)
    text = "\n".join(summary(m, with_voids.stats))
    assert f"air voids: {int(m.is_void.sum())} (4, 2, 1 mm), fraction 0.0200 of target 0.0200" in text
