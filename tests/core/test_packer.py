"""The packer: exact non-overlap (checked independently), walls, periodic images, determinism, hooks."""

import json
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from freecad.mesopack.core import MixError, PackCancelled, load_mix, mix_from_dict, pack
from freecad.mesopack.core.rotations import random_axes
from freecad.mesopack.core.verify import check_mesostructure

from core_common import ROOT
from test_grading_mix import base_mix

EX = os.path.join(ROOT, "examples")


def surface_points(meso, k=200, seed=0):
    """Points on each inclusion's surface: (n, k, 3)."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((k, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    local = u[None] * meso.semi_axes[:, None, :]
    return meso.centers[:, None, :] + np.einsum("nkj,nji->nki", local, meso.axes)


def brute_force_gap_violations(meso):
    """All pairs (no spatial index at all), with periodic images, by the public exact test."""
    from freecad.mesopack.core import ellipsoids_overlap

    n = len(meso)
    i, j = np.triu_indices(n, 1)
    ci, cj = meso.centers[i], meso.centers[j]
    bad = np.zeros(len(i), bool)
    shifts = [np.zeros(3)]
    if meso.boundary == "periodic":
        g = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
        shifts = list(g * meso.size)
    for s in shifts:
        d = np.linalg.norm(cj + s - ci, axis=1)
        near = d < meso.semi_axes[i, 0] + meso.semi_axes[j, 0] + meso.min_gap
        if np.any(near):
            bad[near] |= ellipsoids_overlap(ci[near], meso.axes[i[near]], meso.semi_axes[i[near]],
                                            cj[near] + s, meso.axes[j[near]], meso.semi_axes[j[near]],
                                            gap=meso.min_gap)
    return int(bad.sum())


def test_rotations_uniform_over_so3():
    rng = np.random.default_rng(5)
    r = random_axes(rng, 20000)
    assert_allclose(np.einsum("nij,nkj->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    # a fixed axis maps to a uniform direction: its z component is uniform on [-1, 1]
    assert stats.kstest(r[:, 0, 2], "uniform", args=(-1, 2)).pvalue > 1e-3
    # Haar measure: rotation angle density (1 - cos t) / pi on [0, pi]
    ang = np.arccos(np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1, 1))
    cdf = lambda t: (t - np.sin(t)) / np.pi  # noqa: E731
    assert stats.kstest(ang, cdf).pvalue > 1e-3
    # uniform Euler angles would fail the same test
    e = rng.random((20000, 3)) * [2 * np.pi, np.pi, 2 * np.pi]
    tr = np.cos(e[:, 1]) + (1 + np.cos(e[:, 1])) * np.cos(e[:, 0] + e[:, 2])
    ang_e = np.arccos(np.clip((tr - 1) / 2, -1, 1))
    assert stats.kstest(ang_e, cdf).pvalue < 1e-6


def test_take_and_place_exact_and_inside():
    res = pack(mix_from_dict(base_mix()))
    m = res.meso
    assert res.ok and len(m) == res.stats["n_target"]
    assert brute_force_gap_violations(m) == 0
    chk = check_mesostructure(m)
    assert len(chk["pairs"]) == 0 and len(chk["walls"]) == 0 and chk["pairs_tested"] > 0
    # independent wall check from surface points
    p = surface_points(m)
    assert p.min() >= m.origin.min() + m.wall_gap - 1e-9
    assert p.max() <= (m.origin + m.size).max() - m.wall_gap + 1e-9


def test_compaction_reaches_a_fraction_beyond_take_and_place():
    d = base_mix(packing__volume_fraction=0.5, packing__n_max=30)
    res = pack(mix_from_dict(d))
    st = res.stats
    assert st["take_and_place_fraction"] < 0.48  # the random trials alone saturate
    assert res.ok and abs(st["achieved_fraction"] - 0.5) < 0.005
    assert st["grading"]["max_error"] <= 1.0
    assert brute_force_gap_violations(res.meso) == 0
    assert len(check_mesostructure(res.meso)["walls"]) == 0


def test_periodic_images():
    d = base_mix(specimen__boundary="periodic", packing__volume_fraction=0.45)
    res = pack(mix_from_dict(d))
    m = res.meso
    assert res.ok
    assert np.all(m.centers >= m.origin) and np.all(m.centers < m.origin + m.size)
    # some inclusions cross a face (otherwise the test proves nothing about images)
    ext = np.sqrt(np.einsum("nkk->nk", m.shape_matrices()))
    crossing = np.any((m.centers - ext < m.origin) | (m.centers + ext > m.origin + m.size), axis=1)
    assert crossing.sum() > 5
    assert brute_force_gap_violations(m) == 0
    assert len(check_mesostructure(m)["pairs"]) == 0


def test_deterministic_bytes_and_seed():
    mix = mix_from_dict(base_mix(packing__volume_fraction=0.4))
    a = pack(mix, seed=7).meso.to_json()
    b = pack(mix, seed=7).meso.to_json()
    c = pack(mix, seed=8).meso.to_json()
    assert a == b
    assert a != c


def test_progress_and_cancel():
    mix = mix_from_dict(base_mix(packing__volume_fraction=0.4))
    seen = []
    pack(mix, progress=lambda f, msg: seen.append((f, msg)))
    assert seen and all(0.0 <= f <= 1.0 for f, _ in seen) and seen[-1][0] == 1.0
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(PackCancelled):
        pack(mix, cancel=cancel)


def test_shortfall_is_reported_and_strict_raises():
    # no compaction, big inclusions: take-and-place alone cannot reach 0.6
    d = base_mix(packing__volume_fraction=0.6, packing__n_max=5)
    d["packing"]["densify"] = False
    d["packing"]["dislocation"] = False
    res = pack(mix_from_dict(d))
    assert not res.ok
    assert res.stats["shortfall"] > 0.05
    assert_allclose(res.stats["achieved_fraction"] + res.stats["shortfall"], 0.6)
    assert brute_force_gap_violations(res.meso) == 0
    with pytest.raises(MixError, match="not reached"):
        pack(mix_from_dict(d), strict=True)


def test_dislocation_step_is_exact():
    d = base_mix(packing__volume_fraction=0.45, packing__n_max=3)
    d["packing"]["densify"] = False
    res = pack(mix_from_dict(d))
    c = res.stats["counters"]
    assert c["dislocation_tries"] > 0 and c["dislocation_ok"] > 0
    assert brute_force_gap_violations(res.meso) == 0


def test_output_reads_back_bit_for_bit(tmp_path):
    from freecad.mesopack.core import load_mesostructure

    res = pack(mix_from_dict(base_mix()))
    p = tmp_path / "out.json"
    res.meso.save(str(p))
    m = load_mesostructure(str(p))
    assert np.array_equal(m.centers, res.meso.centers) and np.array_equal(m.axes, res.meso.axes)
    d = json.loads(p.read_text())
    assert d["format"] == "mesopack.mesostructure" and d["version"] == 1 and d["units"] == "mm"
    inc = d["inclusions"][0]
    assert set(inc) >= {"sieve", "center", "semi_axes", "axes"}
    assert d["target"]["interpolation"] == "linear"
    a, b, cc = inc["semi_axes"]
    assert a >= b >= cc


@pytest.mark.parametrize("name, phi", [("paper_5_1", 0.55), ("paper_5_2", 0.263)])
def test_paper_examples_reach_target(name, phi):
    res = pack(load_mix(os.path.join(EX, name + ".toml")))
    st = res.stats
    assert abs(st["achieved_fraction"] - phi) <= 0.005
    assert st["grading"]["max_error"] <= 1.0
    chk = check_mesostructure(res.meso)
    assert len(chk["pairs"]) == 0 and len(chk["walls"]) == 0


def test_unreachable_target_keeps_the_best_valid_packing():
    """Compaction that cannot reach the target (budget cut short) never ends below take-and-place, and what it
    writes is exact."""
    d = base_mix(packing__volume_fraction=0.7, packing__n_max=20)
    d["packing"]["max_time"] = 8.0
    res = pack(mix_from_dict(d))
    st = res.stats
    assert not res.ok and st["shortfall"] > 0.005
    assert st["achieved_fraction"] >= st["take_and_place_fraction"] - 1e-12
    assert brute_force_gap_violations(res.meso) == 0
    assert len(check_mesostructure(res.meso)["walls"]) == 0


@pytest.mark.parametrize("periodic", [False, True])
def test_grid_candidates_are_exactly_the_overlapping_boxes(periodic):
    """Grid.candidates against all pairs of boxes: every registered box that overlaps a query box (periodic:
    in its nearest image) is returned once and nothing else, grouped by query; also boxes reaching beyond the
    box by more than the grid has cells (a span clipped from the outside end used to miss the cells inside), and
    after removals (the first-cell flags of the slots move with them)."""
    from freecad.mesopack.core.grid import Grid
    rng = np.random.default_rng(4)
    size = np.full(3, 10.0)
    g = Grid([0.0, 0.0, 0.0], size, 1.0, periodic, cap=2)
    n = 500
    cen = rng.uniform(-3, 13, (n, 3)) if not periodic else rng.uniform(0, 10, (n, 3))
    ext = rng.uniform(0.05, 1.5, (n, 3)) * rng.choice([1.0, 4.0], (n, 1))
    g.insert(np.arange(300), cen[:300], ext[:300])
    g.insert(np.arange(300, n), cen[300:], ext[300:])
    gone = rng.choice(n, 80, replace=False)
    g.remove(gone)
    live = np.setdiff1d(np.arange(n), gone)
    m = 300
    qc = rng.uniform(-8, 18, (m, 3)) if not periodic else rng.uniform(0, 10, (m, 3))
    qe = rng.uniform(0.1, 2.0, (m, 3)) * rng.choice([1.0, 6.0], (m, 1))
    k, j = g.candidates(qc, qe)
    assert np.all(np.diff(k) >= 0)
    got = set(zip(k.tolist(), j.tolist()))
    assert len(got) == len(k)   # each pair once
    r = cen[None, live, :] - qc[:, None, :]
    if periodic:
        r -= size * np.round(r / size)
    hit = np.all(np.abs(r) <= qe[:, None, :] + ext[None, live, :], axis=2)
    kk, jj = np.nonzero(hit)
    want = set(zip(kk.tolist(), live[jj].tolist()))
    assert len(want) > 1000
    assert got == want, (sorted(want - got)[:5], sorted(got - want)[:5])


# ------------------------------------------------------------------ the cheap prefilters (issue 11)
def random_pairs(n, seed, spread=3.0, frames=False):
    """Random pairs of needles, plates, spheres and general ellipsoids at distances around contact (and their
    frames, with ``frames``)."""
    from freecad.mesopack.core.rotations import shape_matrices
    rng = np.random.default_rng(seed)
    shapes = np.array([[3.0, 1.0, 1.0], [3.0, 3.0, 1.0], [1.0, 1.0, 1.0], [2.0, 1.5, 1.0], [4.0, 1.0, 1.0]])
    l1 = shapes[rng.integers(0, len(shapes), n)] * rng.uniform(0.5, 4.0, (n, 1))
    l2 = shapes[rng.integers(0, len(shapes), n)] * rng.uniform(0.5, 4.0, (n, 1))
    R1, R2 = random_axes(rng, n), random_axes(rng, n)
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = u * (rng.uniform(0.0, spread, (n, 1)) * (l1[:, :1] + l2[:, :1]))
    if frames:
        return r, shape_matrices(R1, l1), shape_matrices(R2, l2), l1, l2, R1, R2
    return r, shape_matrices(R1, l1), shape_matrices(R2, l2), l1, l2


def test_centre_line_bound_is_a_lower_bound_of_the_contact_function_and_of_the_distance():
    """F >= (d / hs)^2 and dist >= d - hs against the PW contact function and the exact distance (independent
    iterative solvers); equality for spheres."""
    from freecad.mesopack.core.overlap import centre_line_bound, contact_function, separation
    r, Q1, Q2, l1, l2 = random_pairs(4000, 7)
    d, hs = centre_line_bound(r, Q1, Q2)
    F, _ = contact_function(r, Q1, Q2)
    fl = (d / hs) ** 2
    assert np.all(fl <= F * (1.0 + 1e-12) + 1e-300)
    assert np.mean(fl < 0.99 * F) > 0.3   # not trivially equal: the bound is loose for elongated shapes
    dist, _ = separation(r, Q1, Q2)
    sep = F > 1.0
    assert np.all(dist[sep] >= (d - hs)[sep] - 1e-9 * hs[sep])
    sph = (l1.max(1) == l1.min(1)) & (l2.max(1) == l2.min(1))
    assert sph.sum() > 50
    assert_allclose(fl[sph], F[sph], rtol=1e-12)


@pytest.mark.parametrize("gap", [0.0, 0.3])
def test_plane_prefilter_never_passes_an_overlapping_pair(gap):
    """Pairs the centre-line plane calls apart are not overlapping for the exact test, also pairs scaled to exact
    contact (F = 1, the hardest case) and to exactly the gap."""
    from freecad.mesopack.core.overlap import contact_function, overlap_kernel
    from freecad.mesopack.core.placement import _apart
    r, Q1, Q2, l1, l2 = random_pairs(4000, 11)
    F, _ = contact_function(r, Q1, Q2)
    live = F > 0
    r, Q1, Q2, l1, l2, F = r[live], Q1[live], Q2[live], l1[live], l2[live], F[live]
    rt = r / np.sqrt(F)[:, None]          # touching
    for rr in (r, rt, rt * (1.0 + 1e-12), rt * (1.0 + gap / 10.0)):
        apart = _apart(rr, Q1, Q2, gap)
        hit = overlap_kernel(rr, Q1, Q2, l1, l2, gap)
        assert not np.any(apart & hit)
    assert _apart(r, Q1, Q2, gap).mean() > 0.2   # and it does decide many


@pytest.mark.parametrize("gap", [0.0, 0.3])
def test_centre_line_overlap_never_calls_a_free_pair_in_conflict(gap):
    """The sufficient conflict test along the centre line against the exact test, also on pairs scaled to exact
    contact (F = 1) and just beyond it and the gap; it decides many of the overlapping pairs."""
    from freecad.mesopack.core.overlap import centre_line_overlap, contact_function, overlap_kernel
    r, Q1, Q2, l1, l2, R1, R2 = random_pairs(4000, 13, frames=True)
    F, _ = contact_function(r, Q1, Q2)
    live = F > 0
    r, R1, R2, Q1, Q2, l1, l2, F = r[live], R1[live], R2[live], Q1[live], Q2[live], l1[live], l2[live], F[live]
    rt = r / np.sqrt(F)[:, None]          # touching
    for rr in (r, rt, rt * (1.0 + 1e-12), rt * (1.0 - 1e-12), rt * (1.0 + gap / 10.0)):
        sure = centre_line_overlap(rr, R1, l1, R2, l2, gap)
        hit = overlap_kernel(rr, Q1, Q2, l1, l2, gap)
        assert not np.any(sure & ~hit)
    hit = overlap_kernel(r, Q1, Q2, l1, l2, gap)
    assert centre_line_overlap(r, R1, l1, R2, l2, gap)[hit].mean() > 0.3   # and it decides many


def test_overlap_kernel_decides_like_the_converged_contact_function():
    """overlap_kernel at no gap (and the final check's _contact_below) stops each pair once its side of the level
    is certain (lower bound F(lam) above, or the tangent's upper bound below): the same answers as the converged
    F < level, also at exact contact and 1e-12 either side, and it does stop pairs early."""
    from freecad.mesopack.core import overlap
    r, Q1, Q2, l1, l2 = random_pairs(6000, 17)
    F, _ = overlap.contact_function(r, Q1, Q2)
    live = F > 0
    r, Q1, Q2, l1, l2, F = r[live], Q1[live], Q2[live], l1[live], l2[live], F[live]
    rt = r / np.sqrt(F)[:, None]
    for rr in (r, rt, rt * (1.0 + 1e-12), rt * (1.0 - 1e-12), rt * 1.01, rt * 0.99):
        Fc, _ = overlap.contact_function(rr, Q1, Q2)
        assert np.array_equal(overlap.overlap_kernel(rr, Q1, Q2, l1, l2, 0.0), Fc < 1.0)
        for level in (1.0 + 1e-10, 1.0 + 2e-4):
            assert np.array_equal(overlap._contact_below(rr, Q1, Q2, level), Fc < level)
    S = (overlap._vec3(r), overlap._sym6(Q1), overlap._sym6(Q2))
    Fd, lam_d = overlap._pw(*S, decide=1.0)
    Fx, lam_x = overlap._pw(*S)
    assert np.array_equal(Fd < 1.0, Fx < 1.0) and np.all(Fd <= Fx * (1 + 1e-12))
    assert np.mean(lam_d != lam_x) > 0.3


def random_needles_packer(mix, n, scale, rng):
    """A packer for ``mix`` holding n 3:1:1 ellipsoids (semi-axes times 1..``scale``) at uniform random centres and
    orientations, none placed yet (they may overlap): (packer, semi-axes)."""
    from freecad.mesopack.core import packer
    from freecad.mesopack.core.rotations import shape_matrices
    semi = np.array([3.0, 1.0, 1.0]) * rng.uniform(1.0, scale, (n, 1))
    pk = packer._Packer(mix, np.full(n, 10.0), semi, rng, None, None, 10, 0.0)
    pk.C[:] = pk.origin + rng.random((n, 3)) * pk.size
    pk.R[:] = random_axes(rng, n)
    pk.Q[:] = shape_matrices(pk.R, semi)
    pk.L[:] = semi
    return pk, semi


@pytest.mark.parametrize("periodic", [False, True])
def test_free_space_map_marks_exactly_the_voxels_inside_grown_inclusions(periodic):
    """The voxel map (searched within each grown ellipsoid's exact extents) against every voxel centre tested
    against every placed inclusion, no window at all."""
    from freecad.mesopack.core.rotations import shape_matrices
    mix = mix_from_dict(base_mix(specimen__boundary="periodic" if periodic else "inside"))
    n = 60
    pk, semi = random_needles_packer(mix, n, 6.0, np.random.default_rng(2))
    pk.placed[:] = True
    fm = pk._free_map()
    nv, hv = fm["nv"], fm["hv"]
    ijk = np.stack(np.meshgrid(*[np.arange(x) for x in nv], indexing="ij"), -1).reshape(-1, 3)
    vc = pk.origin + (ijk + 0.5) * hv
    qi = shape_matrices(pk.R, 1.0 / (semi + fm["grow"]))
    want = np.zeros(len(vc), bool)
    for i in range(n):
        dv = vc - pk.C[i]
        if periodic:
            dv -= pk.size * np.round(dv / pk.size)
        want |= np.einsum("ni,ij,nj->n", dv, qi[i], dv) < 1.0
    got = fm["blocked"].reshape(-1)
    assert want.sum() > 0.05 * len(want)
    # voxel centres within rounding of a surface may go either way; nothing else may differ
    diff = np.flatnonzero(got != want)
    assert len(diff) <= 2, len(diff)


def test_free_space_samples_are_uniform_over_the_free_voxels():
    """Trial centres drawn from a map whose free list holds voxels blocked since it was made (it is filtered only
    once a quarter of it is blocked): none falls in a blocked voxel, and the voxels left free are drawn uniformly
    (chi-square over slabs of the map, against the free voxels per slab)."""
    n = 80
    pk, _ = random_needles_packer(mix_from_dict(base_mix()), n, 5.0, np.random.default_rng(3))
    pk.placed[: n // 2] = True
    fm = pk._free_map()
    pk.placed[n // 2:] = True
    pk._mark(fm, np.arange(n // 2, n))
    fm = pk._free_map()
    blocked = fm["blocked"].reshape(-1)
    assert fm["n_free"] < len(fm["free"])          # the list still holds newly blocked voxels
    c = pk._sample_centers(200_000, fm)
    ijk = np.floor((c - pk.origin) / fm["hv"]).astype(np.int64)
    flat = np.ravel_multi_index(ijk.T, tuple(fm["nv"]))
    assert not blocked[flat].any()
    free = ~fm["blocked"]
    expected = free.reshape(fm["nv"][0], -1).sum(1).astype(float)
    got = np.bincount(ijk[:, 0], minlength=fm["nv"][0])
    keep = expected > 0
    p = stats.chisquare(got[keep], expected[keep] / expected.sum() * got.sum()).pvalue
    assert p > 1e-3, p


# ------------------------------------------------------------------ reached, and the fraction away from the walls
def _nine_spheres(edge=21.0, max_time=4.0):
    """Nine 10 mm spheres in a 21 mm box: eight fit (2 x 2 x 2), the ninth would need a box of 21.5 mm (the
    densest packing of nine equal spheres in a cube is body-centred: edge = r (2 + 4 / sqrt 3))."""
    v1 = 4.0 / 3.0 * np.pi * 5.0 ** 3
    return {"specimen": {"size": [edge] * 3, "boundary": "inside"},
            "packing": {"volume_fraction": 9 * v1 / edge ** 3, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 200,
                        "seed": 1, "max_time": max_time},
            "grading": {"type": "sieve", "sieves": [[10.0, 0.0], [12.0, 100.0]], "size_range": [10.0, 12.0],
                        "classes": [10.0]},
            "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}


def test_one_inclusion_short_is_not_reached(tmp_path):
    from freecad.mesopack.core.report import reached, summary

    res = pack(mix_from_dict(_nine_spheres()))
    st = res.stats
    assert st["n_target"] == 9 and st["n_placed"] == 8 and st["missing"] == 1
    # 0.0486 short: the old rule (0.005 absolute) said "not reached" here too; the next case is the one it missed
    assert not res.ok and not st["reached"]
    assert "NOT reached" in summary(res.meso, st)[1] and "1 inclusion not placed" in summary(res.meso, st)[1]
    with pytest.raises(MixError, match="1 inclusions not placed"):
        pack(mix_from_dict(_nine_spheres()), strict=True)
    # a file without the packer's counts: estimated from the fraction
    assert reached(res.meso, None) == (False, 1)


def test_a_small_inclusion_short_of_a_dense_target_is_not_reached():
    """The case the old absolute tolerance (0.005) accepted: one small inclusion missing is a shortfall far below
    0.005, and still not the target."""
    from freecad.mesopack.core import Mesostructure
    from freecad.mesopack.core.report import reached, summary

    res = pack(mix_from_dict(base_mix(packing__volume_fraction=0.3)))
    assert res.ok and reached(res.meso, res.stats) == (True, 0) and reached(res.meso, None) == (True, 0)
    m = res.meso
    keep = np.ones(len(m), bool)
    keep[int(np.argmin(m.volumes()))] = False
    m1 = Mesostructure(m.origin, m.size, m.boundary, m.min_gap, m.wall_gap, m.target, m.sieve[keep],
                       m.centers[keep], m.semi_axes[keep], m.axes[keep])
    short = m.target["volume_fraction"] - m1.volume_fraction()
    assert 0 < short < 0.005
    st = dict(res.stats, n_placed=res.stats["n_placed"] - 1)
    assert reached(m1, st) == (False, 1) and reached(m1, None) == (False, 1)
    assert "NOT reached" in summary(m1, None)[1]


def test_wall_profile_against_analytic_volumes():
    from freecad.mesopack.core import Mesostructure
    from freecad.mesopack.core.report import wall_profile

    tgt = {"volume_fraction": 0.01, "size_range": [5.0, 10.0], "grading": [[5.0, 0.0], [10.0, 100.0]],
           "interpolation": "linear"}
    # a 10 mm sphere in the core of a 60 mm box (at (30, 30, 45); the core: 10 mm or more from every wall, 40^3)
    # and an 8 mm-radius sphere touching the wall x = 0 at (8, 30, 20), its other walls more than 10 mm away: in
    # the first band (0-2.5 mm) it has a cap of height 2.5 mm, its part beyond x = 10 mm is in the core
    m = Mesostructure([0, 0, 0], [60, 60, 60], "inside", 0.0, 0.0, tgt, [9.0, 9.0], [[30, 30, 45], [8, 30, 20]],
                      [[5, 5, 5], [8, 8, 8]], [np.eye(3), np.eye(3)])
    w = wall_profile(m, points=2_000_000)
    h = w["spacing"]

    def tol(area, vol):
        """Four standard deviations of a volume measured by stratified sampling: the error comes from the cells
        the surface (``area``) crosses, variance 1/6 each (relative to ``vol``)."""
        return 4.0 * np.sqrt(area / h ** 2 / 6.0) * h ** 3 / vol

    def cap(r, t):
        return np.pi * t ** 2 * (3 * r - t) / 3

    vc, v8 = 4 / 3 * np.pi * 125, 4 / 3 * np.pi * 512
    assert w["bulk_share"] == pytest.approx(40 ** 3 / 60 ** 3, rel=tol(6 * 40 ** 2, 40 ** 3))
    in_core = vc + cap(8.0, 6.0)
    core_area = 4 * np.pi * 25 + 2 * np.pi * 8 * 6 + np.pi * 28
    assert w["bulk_fraction"] * w["bulk_share"] * 60 ** 3 == pytest.approx(in_core, rel=tol(core_area, in_core))
    band0 = w["profile"][0]
    assert (band0["from"], band0["to"]) == (0.0, 2.5)
    c0 = cap(8.0, 2.5)
    c0_area = 2 * np.pi * 8 * 2.5 + np.pi * (64 - 5.5 ** 2)
    assert band0["fraction"] * band0["share"] * 60 ** 3 == pytest.approx(c0, rel=tol(c0_area, c0))
    near = v8 - cap(8.0, 6.0)
    near_sampled = sum(p["fraction"] * p["share"] for p in w["profile"]) * 60 ** 3
    assert near_sampled == pytest.approx(near, rel=tol(4 * np.pi * 64, near))
    assert w["box_sampled"] == pytest.approx(w["box_exact"], rel=tol(4 * np.pi * (25 + 64), vc + v8))


def test_bulk_is_denser_than_the_wall_zone_and_reported():
    from freecad.mesopack.core.report import summary

    res = pack(mix_from_dict(base_mix(packing__volume_fraction=0.45, packing__min_gap=0.0,
                                      packing__wall_gap=0.0)))
    b = res.stats["bulk"]
    assert abs(b["box_sampled"] - b["box_exact"]) < 0.004
    # the first band (within Dmax/4 of a wall) holds less than the core: the wall effect
    assert b["profile"][0]["fraction"] < b["bulk_fraction"] - 0.05
    assert b["bulk_fraction"] > res.stats["achieved_fraction"]
    text = "\n".join(summary(res.meso, res.stats))
    assert f"{b['bulk_fraction']:.4f}" in text and "by distance to the nearest wall" in text
    # the periodic box has no walls
    rp = pack(mix_from_dict(base_mix(specimen__boundary="periodic")))
    assert rp.stats["bulk"]["bulk_fraction"] == rp.stats["achieved_fraction"] and not rp.stats["bulk"]["profile"]
