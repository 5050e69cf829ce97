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


@pytest.mark.parametrize("gap, boundary", [(0.0, "inside"), (0.1, "inside"), (0.0, "periodic")])
def test_pairs_skipped_by_their_slack_are_still_resolved(monkeypatch, gap, boundary):
    """After every relaxation sweep, every listed pair the relaxation counts as resolved (stored F >= F_T: pairs
    evaluated this sweep, and pairs skipped because their members moved and turned by less than the slack left
    at their last evaluation) has a PW contact function >= F_T when evaluated from scratch."""
    from freecad.mesopack.core import compaction
    from freecad.mesopack.core.overlap import contact_function
    seen = {"pairs": 0, "skipped": 0}
    orig = compaction._Grow.sweep

    def sweep(self, rng):
        n = orig(self, rng)
        ok = np.flatnonzero(self.alive[self.pa] & self.alive[self.pb] & (self.F >= self.F_T))
        F, _ = contact_function(self._r(self.pa[ok], self.pb[ok]), self.Qw[self.pa[ok]], self.Qw[self.pb[ok]])
        assert np.all(F >= self.F_T * (1.0 - 1e-12)), (F.min(), self.sweeps)
        seen["pairs"] += len(ok)
        seen["skipped"] = self.skipped
        return n

    monkeypatch.setattr(compaction._Grow, "sweep", sweep)
    res = pack(needle_plate(gap=gap, boundary=boundary, phi=0.42 if gap else 0.45))
    assert res.ok and exact_clean(res.meso)
    assert seen["skipped"] > 1000 and seen["pairs"] > seen["skipped"]


@pytest.mark.parametrize("boundary", ["inside", "periodic"])
def test_neighbour_list_stays_exact_through_partial_updates(monkeypatch, boundary):
    """After every sweep the neighbour list holds every live pair whose reference positions are within reach
    (|c0_a - c0_b| < rho_a + rho_b + skin), each once with a < b, and no two reference positions are off by more
    than the skin together: so every pair that can touch is listed. Partial updates do happen."""
    from freecad.mesopack.core import compaction
    seen = {"refreshes": 0, "sweeps": 0}
    orig = compaction._Grow.sweep

    def sweep(self, rng):
        n = orig(self, rng)
        live = np.flatnonzero(self.alive)
        i, j = np.triu_indices(len(live), 1)
        a, b = live[i], live[j]
        r = self.c0[b] - self.c0[a]
        if self.periodic:
            r -= self.size * np.round(r / self.size)
        d = np.linalg.norm(r, axis=1)
        reach = self.rad[a] + self.rad[b] + self.skin
        listed = self.alive[self.pa] & self.alive[self.pb]
        key = self.pa[listed] * self.n + self.pb[listed]
        allkeys = self.pa * self.n + self.pb
        assert np.all(self.pa < self.pb) and len(np.unique(allkeys)) == len(allkeys)
        want = a * self.n + b
        assert set(want[d < reach * (1 - 1e-9)].tolist()) <= set(key.tolist())
        off = self.C[live] - self.c0[live]
        if self.periodic:
            off -= self.size * np.round(off / self.size)
        off = np.sort(np.linalg.norm(off, axis=1))
        assert off[-1] + off[-2] <= self.skin * (1 + 1e-12)
        seen["refreshes"] = self.refreshes
        seen["sweeps"] = self.sweeps
        if self._trees is not None:  # the kept k-d trees, with inclusions moved since they were built
            seen["dirty"] = max(seen.get("dirty", 0), int(self._dirty.sum()))
        return n

    monkeypatch.setattr(compaction._Grow, "sweep", sweep)
    res = pack(needle_plate(edge=40.0, boundary=boundary, phi=0.45))
    assert res.ok and exact_clean(res.meso)
    assert seen["refreshes"] > 0 and seen.get("dirty", 0) > 0, seen


def test_take_and_place_gives_up_early_only_where_the_compaction_follows():
    """With the compaction to follow, a class's take-and-place stops once its trials hardly ever succeed; in the
    paper's method (densify = false) every inclusion left has had all its n_max trials."""
    mix = needle_plate(edge=60.0, phi=0.45)
    d = mix.to_dict()
    d["packing"].update(densify=False, dislocation=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper = pack(mix_from_dict(d))
    left = paper.stats["n_target"] - paper.stats["n_placed"]
    assert left > 0 and not paper.ok
    assert paper.stats["counters"].get("rate_stops", 0) == 0
    assert paper.stats["counters"]["trials"] >= 100 * left
    res = pack(mix)
    assert res.stats["counters"]["rate_stops"] > 0
    assert res.ok and exact_clean(res.meso)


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
    # and in the right sense: scipy's rotation-vector matrices as the reference
    from scipy.spatial.transform import Rotation
    np.testing.assert_allclose(M, Rotation.from_rotvec(w).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(_rodrigues(np.zeros((2, 3))), np.broadcast_to(np.eye(3), (2, 3, 3)), atol=0)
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


@pytest.mark.parametrize("mode", ["growth", "legacy"])
def test_progress_never_goes_back(monkeypatch, mode):
    """The fraction reported to ``progress`` only grows, from 0 to 1, through take-and-place and compaction
    (take-and-place used to end at up to 70 % and the compaction restart at 50 %: the panel's bar fell back)."""
    if mode == "legacy":
        monkeypatch.setattr(packer, "COMPACTION", "legacy")
    seen = []
    pack(needle_plate(edge=35.0), progress=lambda f, msg: seen.append((f, msg)))
    done = [f for f, _ in seen]
    assert any(m.startswith("compaction:") and "overlapping" in m for _, m in seen)
    assert done[0] == 0.0 and done[-1] == 1.0
    drops = [(a, b) for (a, _), (b, m) in zip(seen, seen[1:]) if b < a]
    assert not drops, drops[:3]
    # the compaction's share of the bar is not empty: it moves while the overlaps are resolved (the legacy stage
    # measures by the count of overlapping pairs, which can stay above its start until the end)
    comp = [f for f, m in seen if m.startswith("compaction:") and "overlapping" in m]
    assert mode == "legacy" or comp[-1] > comp[0]


def test_legacy_compaction_still_reachable(monkeypatch):
    monkeypatch.setattr(packer, "COMPACTION", "legacy")
    d = base_mix(packing__volume_fraction=0.45, packing__n_max=30)
    res = pack(mix_from_dict(d))
    assert res.ok and exact_clean(res.meso)
    assert not any("resolved at full size" in line for line in res.stats["log"])


def test_exactly_touching_spheres_are_fixed_before_output():
    """Two spheres 1.575 and 0.5 mm whose centres are exactly 2.075 mm apart to the last bit (found in a 980,631
    sphere packing, from the dislocation step): F = 1 - 2 ulp, an overlap for the independent check. The final
    check must flag them and the fix-up part them."""
    from freecad.mesopack.core.mesostructure import Mesostructure
    from freecad.mesopack.core.rotations import shape_matrices

    mix = mix_from_dict({
        "specimen": {"size": [240.0, 240.0, 240.0]},
        "packing": {"volume_fraction": 0.001, "seed": 1},
        "grading": {"type": "fuller", "dmax": 16.0, "size_range": [1.0, 16.0], "classes": [3.15, 1.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]})
    c = np.array([[float.fromhex(x) for x in ("0x1.a84f2a4fcee01p+7", "0x1.c514c60c2b3c7p+4", "0x1.e7e3c5116ddb6p+6")],
                  [float.fromhex(x) for x in ("0x1.a62e603448635p+7", "0x1.b0a0b27f4593cp+4", "0x1.e2ed500039163p+6")]])
    R = np.array([[[0.6776629888058658, 0.5785039363698306, -0.45398906287190666],
                   [0.6984760900403986, -0.31326019911466796, 0.6434276954658664],
                   [0.23000875036523727, -0.7531276407457435, -0.6163560103545453]],
                  [[-0.3480564598720943, 0.4259212553960471, -0.8351333935025951],
                   [0.05242594638760864, 0.8982831596670597, 0.43627844916283365],
                   [0.9360065282286596, 0.10806687401983464, -0.3349825814171723]]])
    semi = np.array([[1.575] * 3, [0.5] * 3])
    pk = packer._Packer(mix, np.array([3.15, 1.0]), semi, np.random.default_rng(0), None, None, 10, 0.0)
    pk.C[:], pk.R[:], pk.placed[:] = c, R, True
    pk.Q[:] = shape_matrices(R, semi)

    def meso():
        return Mesostructure(origin=mix.origin, size=mix.size, boundary="inside", min_gap=0.0, wall_gap=0.0,
                             target={"volume_fraction": 0.001, "size_range": [1.0, 16.0], "grading": [[1.0, 0.0]],
                                     "interpolation": "linear"},
                             sieve=np.array([3.15, 1.0]), centers=pk.C.copy(), semi_axes=semi, axes=pk.R.copy())

    assert len(check_mesostructure(meso())["pairs"]) == 1
    pairs, walls = pk.violations()
    assert len(pairs) == 1 and len(walls) == 0
    assert len(pk.fixup()) == 0 and pk.placed.all()
    assert len(pk.violations()[0]) == 0 and len(check_mesostructure(meso())["pairs"]) == 0


def test_a_class_stops_early_only_while_more_than_min_left_wait():
    """take_and_place's rate stop (every window below the rate here): with ``min_left`` at the class's size it
    never stops, and places exactly what plain take-and-place places (the same draws); with ``min_left`` 0 it
    stops after its first window and leaves more waiting."""
    mix = needle_plate(edge=40.0, phi=0.45)

    def run(**kw):
        sieve, semi, _ = packer.population(mix)
        pk = packer._Packer(mix, sieve, semi, np.random.default_rng(5), None, None, mix.n_max, 0.0)
        ids = np.arange(len(sieve))   # all classes at once: the first round cannot place them all
        return pk.take_and_place(ids, mix.n_max, **kw), pk

    plain, pk0 = run()
    never, pk1 = run(min_rate=1.0, window=1, min_left=10 ** 9)
    early, pk2 = run(min_rate=1.0, window=1, min_left=0)
    assert np.array_equal(plain, never) and np.array_equal(pk0.C[pk0.placed], pk1.C[pk1.placed])
    assert pk1.counters.get("rate_stops", 0) == 0 and pk2.counters["rate_stops"] == 1
    assert len(early) > len(plain)


def test_dislocation_only_after_n_max_failed_trials(monkeypatch):
    """The paper's dislocation step comes after N_max failed trials: the inclusions a stopped class left waiting
    get none (here every class stops as soon as its trials succeed at less than half)."""
    from freecad.mesopack.core import placement
    tried = []
    orig = placement.Placement.dislocate

    def dislocate(self, i):
        tried.append(int(self.attempts[i]))
        return orig(self, i)

    monkeypatch.setattr(placement.Placement, "dislocate", dislocate)
    monkeypatch.setattr(packer, "RSA_MIN_RATE", 0.5)
    res = pack(needle_plate(edge=60.0, phi=0.45))
    assert res.stats["counters"]["rate_stops"] > 0 and res.ok and exact_clean(res.meso)
    assert tried and min(tried) >= 100, tried[:5]


# ------------------------------------------------------------------ walls that act like walls (issue 24)
def test_wall_orientation_statistic_against_uniform_directions():
    """``report.wall_orientation`` on needles and plates each touching the wall x = 0 with uniform random
    directions (scipy's uniform rotations): the standing and flat shares are 1 - cos 26 deg within 4 sigma;
    a needle lying on the wall counts as not standing, one standing on it as standing."""
    from scipy.spatial.transform import Rotation

    from freecad.mesopack.core import Mesostructure
    from freecad.mesopack.core.report import wall_orientation

    n = 4000
    R = Rotation.random(2 * n, random_state=7).as_matrix()   # rows: the axes (rotation of the identity frame)
    A = np.array([[4.0, 1.0, 1.0]] * n + [[4.0, 4.0, 1.0]] * n)
    rng = np.random.default_rng(3)
    C = np.c_[np.zeros(2 * n), rng.uniform(30, 970, (2 * n, 2))]
    m = Mesostructure([0, 0, 0], [1000, 1000, 1000], "inside", 0.0, 0.0,
                      {"volume_fraction": 0.01, "size_range": [4, 8], "grading": [[4, 0], [8, 100]]},
                      [8.0] * (2 * n), C, A, R)
    C[:, 0] = m.half_extents()[:, 0]                          # each touching the wall x = 0
    m = Mesostructure(m.origin, m.size, m.boundary, 0.0, 0.0, m.target, m.sieve, C, A, R)
    w = wall_orientation(m)
    p = w["uniform"]
    assert abs(p - (1 - np.cos(np.radians(26)))) < 1e-12
    sd = np.sqrt(p * (1 - p) / n)
    assert w["needles_touching"] == n and w["plates_touching"] == n
    assert abs(w["needles_standing"] - p) < 4 * sd and abs(w["plates_flat"] - p) < 4 * sd
    assert abs(w["band_mean_cos"] - 0.5) < 4 * np.sqrt(1 / 12 / (2 * n))   # |e1 . n| uniform on [0, 1]
    # one needle lying on the wall, one standing on it
    flat = np.eye(3)[[1, 0, 2]] * [[1], [-1], [1]]   # long axis along y
    m2 = Mesostructure([0, 0, 0], [100, 100, 100], "inside", 0.0, 0.0, m.target, [8.0, 8.0],
                       [[1.0, 30, 30], [4.0, 70, 70]], [[4, 1, 1], [4, 1, 1]], [flat, np.eye(3)])
    w2 = wall_orientation(m2)
    assert w2["needles_touching"] == 2 and w2["needles_standing"] == 0.5


def test_walls_lay_needles_down():
    """A wall's push turns an inclusion as a pair contact does: elongated inclusions pressed against the walls of
    a dense packing lie down on them (plates flat, long axes along the wall), where walls that only clamp leave
    them as the pushes happened to stand them (the issue's 25.8 % of needles standing); the packing stays
    exact."""
    from freecad.mesopack.core import compaction
    from freecad.mesopack.core.report import wall_orientation

    mix = needle_plate(edge=50.0, phi=0.50)
    out = {}
    for beta in (0.0, compaction._Grow.WALL_BETA):
        old = compaction._Grow.WALL_BETA
        compaction._Grow.WALL_BETA = beta
        try:
            res = pack(mix)
        finally:
            compaction._Grow.WALL_BETA = old
        assert exact_clean(res.meso)
        out[beta] = wall_orientation(res.meso)
    clamp, turn = out[0.0], out[compaction._Grow.WALL_BETA]
    assert turn["needles_touching"] > 100 and turn["plates_touching"] > 100
    # (seed 1: plates lying flat 12.2 % -> 26.0 %, |e1 . n| near the walls 0.390 -> 0.334, needles standing
    # 6.8 % -> 6.0 %; uniform directions: 10.1 %, 10.1 %, 0.5)
    assert turn["plates_flat"] > clamp["plates_flat"] + 0.05 and turn["plates_flat"] > turn["uniform"]
    assert turn["band_mean_cos"] < clamp["band_mean_cos"] - 0.02
    assert turn["needles_standing"] < turn["uniform"]
