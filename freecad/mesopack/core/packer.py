"""The packer: from a mix to a dense, exact, non-overlapping packing of ellipsoids.

Stages (see the README, "How MesoPack packs"):

1. **Population.** The grading curve and the target fraction give the volume of each class and prototype, and
   whole inclusion counts (remainders carried down the classes, so cumulative volumes are off by at most half
   an inclusion).
2. **Take-and-place (the paper's method, batched).** Largest class first. Each round gives every inclusion of the
   class that is still waiting one trial: a random orientation (uniform over SO(3)) and a random centre. Centres
   are drawn from *free space* only: a voxel map marks the voxels whose centre lies inside an already placed
   inclusion grown by the new one's smallest semi-axis plus the gap (no centre there can be feasible), and trial
   centres are drawn uniformly in the remaining voxels. Every trial is checked exactly (walls by the ellipsoid's
   exact extents, neighbours found through a uniform grid of bounding boxes, then cheap sufficient tests either
   way along the centre line and the exact overlap test with the minimum gap).
   Trials of one round are accepted in order, also against each other. An inclusion gets at most N_max trials.
3. **Dislocation (the paper's step).** An inclusion still not placed after N_max trials keeps its last trial;
   the neighbours it overlaps are shifted away from it along the centre line until the circumscribed spheres
   touch (plus the gap); the move is kept only when no shifted neighbour overlaps anything or leaves the box.
4. **Compaction (beyond the paper), when inclusions are still waiting** (:mod:`.compaction`). All inclusions are
   shrunk about their centres by a common factor s < 1 (which keeps them disjoint), the waiting ones are placed at
   that scale by take-and-place (those that still do not fit at smaller scales of their own), then all go back to
   full size at once and a collective, vectorised relaxation removes the overlaps: each overlapping pair is pushed
   apart by the exact amount given by the Perram-Wertheim contact function (F(k r) = k^2 F(r)), partly by moving
   the centres along the centre line and partly by *turning* both inclusions so that their PW contact points move
   apart along the contact normal; walls are hard constraints; the neighbour list (Verlet skin) is reused over
   many sweeps. A jam takes out the smaller inclusions of the overlapping pairs (1 % at a time), which get
   free-space trials at the end. When compaction follows, the paper's dislocation step is given up after 50 tries
   below 5 % success. The previous stage 4 (rearrangement at full size, fixed orientations) is kept as
   ``COMPACTION = "legacy"``.
5. **Check.** Every output is checked exactly (all pairs within reach, minimum gap, walls); anything left that
   could not be placed is reported as a shortfall.

Everything is driven by one ``numpy.random.Generator`` seeded from the mix (or ``seed``): the same input and
seed give the same output, bit for bit.

Where the code is: this module (population, the stages in order: :func:`pack`); :mod:`.placement` (the packing
being built, stages 2 and 3, free-space map); :mod:`.grid` (the uniform grid of bounding boxes behind stage 2's
neighbour search); :mod:`.compaction` (stage 4) and :mod:`.legacy_compaction` (the old stage 4); :mod:`.check`
(stage 5). The packer object :class:`_Packer` is :class:`.placement.Placement` plus the legacy stage 4 and the
final check.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Union

import numpy as np

from .check import FinalCheck
from .compaction import grow_compaction
from .grid import Grid
from .legacy_compaction import LegacyCompaction
from .mesostructure import AGGREGATE, VOID, Mesostructure
from .mix import MAX_FRACTION, Mix, MixError
from .placement import RSA_MIN_RATE, PackCancelled, Placement

__all__ = ["pack", "PackCancelled", "PackResult", "population"]


#: Stage 4: "grow" (growth with relaxation and rotations, :mod:`.compaction`) or "legacy" (the rearrangement at
#: full size with fixed orientations, kept for comparison).
COMPACTION = "grow"


@dataclass
class PackResult:
    """What :func:`pack` returns.

    Attributes
    ----------
    meso : Mesostructure
        The packing (``meso.save(path)`` writes the mesostructure file).
    stats : dict
        ``target_fraction``, ``achieved_fraction``, ``shortfall``, ``reached``, ``missing`` (inclusions not
        placed), ``take_and_place_fraction``, ``n_target``, ``n_placed``, ``seed``, ``classes`` (per class: sieve,
        target_count, count, target_volume, volume), ``grading`` (:func:`.report.grading_errors`), ``bulk``
        (:func:`.report.wall_profile`: the fraction away from the walls and near them), ``counters``, ``timings``
        (s per stage), ``log``.
    ok : bool
        The target fraction was reached: every inclusion of the population is placed (:func:`.report.reached`; the
        population's volume is the target's to within half of its smallest inclusion).
    log : list of str
        What the stages did, one line each.
    """

    meso: Mesostructure
    stats: dict
    ok: bool
    log: list = field(default_factory=list)


# ------------------------------------------------------------------------------------------------ population
def population(mix: Mix, fraction=None):
    """Arrays describing every inclusion to place, largest class first: sieve (n,), semi_axes (n, 3)."""
    targets = mix.class_targets(fraction)
    sieve, semi = [], []
    for c in targets:
        for p in c["prototypes"]:
            sieve += [c["sieve"]] * p["count"]
            semi += [p["semi_axes"]] * p["count"]
    return np.array(sieve, dtype=float), np.array(semi, dtype=float).reshape(-1, 3), targets


_Grid = Grid  # the old name (tests, scripts)


class _Packer(FinalCheck, LegacyCompaction, Placement):
    """The packing being built (:class:`.placement.Placement`: state, take-and-place, dislocation), the legacy
    stage 4 (:class:`.legacy_compaction.LegacyCompaction`) and the final check (:class:`.check.FinalCheck`); the
    default stage 4 is :func:`.compaction.grow_compaction` (a function of the packer)."""


# ------------------------------------------------------------------------------------------------ public
def pack(mix: Union[Mix, dict, str], seed: Optional[int] = None, fraction: Optional[float] = None,
         progress: Optional[Callable[[float, str], None]] = None, cancel: Optional[Callable[[], bool]] = None,
         strict: bool = False) -> PackResult:
    """Pack ``mix`` (a :class:`Mix`, a mix dict or a TOML path) into a :class:`PackResult`.

    Parameters
    ----------
    mix : Mix or dict or str
        The mix, its dict form (:func:`.mix.mix_from_dict`) or the path of a TOML mix file.
    seed : int, optional
        Overrides the mix's seed. The same mix and seed give a bit-identical result.
    fraction : float, optional
        Overrides the mix's target volume fraction.
    progress : callable(done: float, message: str), optional
    cancel : callable() -> bool, optional
        Polled often; when it returns True, :class:`PackCancelled` is raised.
    strict : bool
        Raise :class:`MixError` when the target fraction is not reached (an inclusion is not placed).

    Returns
    -------
    PackResult
        ``meso`` (the packing), ``stats`` (achieved vs target, per-class counts and volumes, per-sieve passing
        errors, timings), ``ok`` (target reached).

    Raises
    ------
    MixError
        A mix that cannot be packed (named key), or ``strict`` and the target not reached.
    PackCancelled
        ``cancel`` returned True.

    Examples
    --------
    >>> from freecad.mesopack.core import pack
    >>> mix = {"specimen": {"size": 30.0}, "packing": {"volume_fraction": 0.2, "seed": 1},
    ...        "grading": {"type": "fuller", "dmax": 10.0, "classes": [8.0, 5.0]},
    ...        "shapes": [{"prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]}]}
    >>> res = pack(mix)
    >>> res.ok, len(res.meso) == res.stats["n_placed"], abs(res.stats["achieved_fraction"] - 0.2) < 0.005
    (True, True, True)
    """
    from .mix import load_mix, mix_from_dict
    from .report import grading_errors, wall_profile

    if isinstance(mix, str):
        mix = load_mix(mix)
    elif isinstance(mix, dict):
        mix = mix_from_dict(mix)
    if seed is not None:
        mix = mix.replace(seed=int(seed))
    if fraction is not None:
        fraction = float(fraction)
        if not (0.0 < fraction <= MAX_FRACTION):
            raise MixError(f"fraction {fraction:g} must be in (0, {MAX_FRACTION}]")
        mix = mix.replace(volume_fraction=fraction)
    t0 = time.perf_counter()
    rng = np.random.default_rng(mix.seed)
    sieve, semi, targets = population(mix)
    voids = mix.void_targets()
    phase = np.zeros(len(sieve), np.int8)
    if voids:
        # air voids (issue 23): empty inclusions packed with the aggregates under the same rules
        vs = [v["sieve"] for v in voids for _ in range(v["count"])]
        va = [v["semi_axes"] for v in voids for _ in range(v["count"])]
        phase = np.r_[phase, np.full(len(vs), VOID, np.int8)]
        sieve = np.r_[sieve, np.array(vs, float)]
        semi = np.r_[semi, np.array(va, float).reshape(-1, 3)]
    # the classes in packing order, largest first: (diameter, phase), aggregates before voids of the same size
    order = sorted([(c, AGGREGATE) for c in mix.classes] + [(v["sieve"], VOID) for v in voids],
                   key=lambda t: (-t[0], t[1]))
    pk = _Packer(mix, sieve, semi, rng, progress, cancel, mix.n_max, mix.max_time)
    pk._poll(0.0, f"packing {len(sieve)} inclusions")
    timings = {}

    waiting = []
    dislocation_off = False
    few = max(10, len(sieve) // 50)  # this many left after take-and-place get free-space trials before compaction
    t = time.perf_counter()
    for c, ph in order:
        ids = np.flatnonzero((sieve == c) & (phase == ph))
        # once the compaction is sure to follow (more than a few waiting), a class stops when its trials hardly
        # ever succeed (placement.RSA_MIN_RATE): the compaction puts the rest in for less
        left = pk.take_and_place(ids, mix.n_max, min_rate=RSA_MIN_RATE if mix.densify else 0.0,
                                 min_left=few - len(waiting))
        if mix.dislocation and not dislocation_off:
            # the paper's step comes after N_max failed trials: not for those a stopped class left waiting
            for i in left[pk.attempts[left] >= mix.n_max]:
                pk.dislocate(int(i))
                pk._poll_placed(f"dislocation: {'class' if ph == AGGREGATE else 'voids'} {c:g} mm")
                tries, good = pk.counters["dislocation_tries"], pk.counters["dislocation_ok"]
                if mix.densify and tries >= 50 and good < 0.05 * tries:
                    # the paper's step hardly ever succeeds here (a dense packing); compaction does the rest
                    dislocation_off = True
                    pk._say(f"dislocation: {good} of {tries} tries succeeded; left to compaction from here")
                    break
            left = left[~pk.placed[left]]
        waiting.extend(left.tolist())
    timings["take_and_place"] = time.perf_counter() - t
    rsa_fraction = float(pk.vol[pk.placed & (phase == AGGREGATE)].sum()) / mix.box_volume
    waiting = np.array(waiting, np.int64)
    pk._say(f"take-and-place{' + dislocation' if mix.dislocation else ''}: fraction {rsa_fraction:.4f}, "
            f"{len(waiting)} inclusions waiting")

    t = time.perf_counter()
    snapshot = (pk.C.copy(), pk.R.copy(), pk.placed.copy(), pk._placed_volume())
    if len(waiting) and mix.densify and len(waiting) <= few:
        # a few left: more trials, in free space only, before rearranging everything
        waiting = pk._place_by_class(waiting, 10 * mix.n_max, "take-and-place (free space)", free_space=True)
    if len(waiting) and mix.densify:
        if COMPACTION == "legacy":
            waiting = pk.compaction(waiting)
        else:
            waiting = grow_compaction(pk, waiting)
    timings["compaction"] = time.perf_counter() - t

    t = time.perf_counter()
    evicted = pk.fixup()
    clean = pk.checked_clean
    if pk._placed_volume() < snapshot[3]:
        # compaction could not reach the target and ended below take-and-place: keep the better packing
        pk.C, pk.R, pk.placed = snapshot[0], snapshot[1], snapshot[2]
        pk._set_scale(1.0)
        pk._say("compaction ended below take-and-place; the take-and-place packing is kept")
        clean = False
    if len(evicted):
        pk._say(f"check: {len(evicted)} inclusions could not be freed of gap violations and were removed")
    if not clean:  # (fixup's first check found nothing and nothing changed since: the same check again is skipped)
        pairs, walls = pk.violations()
        if len(pairs) or len(walls):  # cannot happen after fixup's eviction; never write a bad packing
            raise RuntimeError("internal error: the packing still has overlaps after the final check")
    timings["check"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    ids = np.flatnonzero(pk.placed)
    # deterministic output order: class (descending), then index
    meso = Mesostructure(
        origin=mix.origin, size=mix.size, boundary=mix.boundary, min_gap=mix.min_gap, wall_gap=mix.wall_gap,
        target={"volume_fraction": mix.volume_fraction, "size_range": [mix.dmin, mix.dmax],
                "grading": mix.target_grading_points(), "interpolation": mix.interpolation},
        sieve=sieve[ids], centers=pk._wrap(pk.C[ids]), semi_axes=semi[ids], axes=pk.R[ids],
        specimen=mix.specimen.to_dict(), phase=phase[ids],
    )
    achieved = meso.volume_fraction()
    ge = grading_errors(meso)
    per_class = []
    agg = meso.phase == AGGREGATE
    for c in targets:
        sel = (meso.sieve == c["sieve"]) & agg
        per_class.append({"sieve": c["sieve"], "target_count": int(sum(p["count"] for p in c["prototypes"])),
                          "count": int(sel.sum()), "target_volume": c["target_volume"],
                          "volume": float(meso.volumes()[sel].sum())})
    per_void = []
    for v in voids:
        sel = (meso.sieve == v["sieve"]) & ~agg
        per_void.append({"sieve": v["sieve"], "target_count": v["count"], "count": int(sel.sum()),
                         "target_volume": v["target_volume"], "volume": float(meso.volumes()[sel].sum())})
    shortfall = max(0.0, mix.volume_fraction - achieved)
    missing = int(len(sieve)) - int(len(ids))
    ok = missing == 0
    t = time.perf_counter()
    bulk = wall_profile(meso)
    timings["wall_profile"] = time.perf_counter() - t
    stats = {
        "target_fraction": mix.volume_fraction, "achieved_fraction": achieved, "shortfall": shortfall,
        "reached": ok, "missing": missing, "take_and_place_fraction": rsa_fraction, "n_target": int(len(sieve)),
        "n_placed": int(len(ids)), "seed": int(mix.seed), "classes": per_class, "grading": ge, "bulk": bulk,
        "void_target": mix.void_fraction, "void_fraction": meso.void_fraction(), "voids": per_void,
        "counters": pk.counters, "timings": timings, "log": pk.log,
    }
    meso.extra["mix"] = mix.to_dict()
    meso.extra["stats"] = {k: v for k, v in stats.items() if k != "timings"}
    pk._poll(1.0, f"done: fraction {achieved:.4f} of {mix.volume_fraction:.4f}")
    if strict and not ok:
        raise MixError(f"target fraction {mix.volume_fraction:.4f} not reached: {achieved:.4f} "
                       f"(short by {shortfall:.4f}, {missing} inclusions not placed)")
    return PackResult(meso=meso, stats=stats, ok=ok, log=pk.log)
