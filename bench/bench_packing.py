"""Packing benchmarks for the issue's figures. Run: /usr/bin/python3 bench/bench_packing.py [--quick]

Prints, for each case: inclusions, achieved vs target fraction, per-sieve passing error (max, mean), the
independent overlap/gap/wall check, and the time. Then the speed comparison with the paper's all-pairs
take-and-place, and the time per inclusion from about 1,000 to about 100,000 inclusions.
"""

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from freecad.mesopack.core import load_mix, mix_from_dict, pack  # noqa: E402
from freecad.mesopack.core.verify import check_mesostructure  # noqa: E402
from naive_paper import naive_pack  # noqa: E402

EX = os.path.join(ROOT, "examples")


def line(name, res, t):
    st = res.stats
    chk = check_mesostructure(res.meso)
    print(f"{name:<34} n={st['n_placed']:>7}/{st['n_target']:<7} phi={st['achieved_fraction']:.4f} "
          f"(target {st['target_fraction']:.3f}, take-and-place alone {st['take_and_place_fraction']:.4f}) "
          f"grading err max {st['grading']['max_error']:.2f} mean {st['grading']['mean_error']:.2f} pp | "
          f"check: {len(chk['pairs'])} overlaps/gap, {len(chk['walls'])} walls, {chk['pairs_tested']} pairs | "
          f"{t:.2f} s", flush=True)
    return chk


def timed(mix, **kw):
    t = time.perf_counter()
    res = pack(mix, **kw)
    return res, time.perf_counter() - t


def fuller_mix(edge, phi, shapes=((1.0, 1.0, 1.0),), dmin=1.25):
    classes = [c for c in (16.0, 12.5, 10.0, 8.0, 6.3, 5.0, 4.0, 3.15, 2.5, 2.0, 1.6, 1.25) if c >= dmin]
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": 1},
        "grading": {"type": "fuller", "dmax": 20.0, "size_range": [dmin, 20.0], "classes": classes},
        "shapes": [{"prototypes": [{"ratios": list(s), "share": 1.0 / len(shapes)} for s in shapes]}],
    })


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the slow cases (fraction search, 100k)")
    args = ap.parse_args()

    print("== examples")
    for name in ("paper_5_1", "paper_5_2", "fuller_5_20_ellipsoids"):
        mix = load_mix(os.path.join(EX, name + ".toml"))
        res, t = timed(mix)
        line(name, res, t)

    print("== speed: fuller_5_20_ellipsoids --fraction 0.40, MesoPack vs the paper's all-pairs take-and-place")
    mix = load_mix(os.path.join(EX, "fuller_5_20_ellipsoids.toml")).replace(volume_fraction=0.40)
    best = None
    for _ in range(3):
        res, t = timed(mix)
        best = t if best is None else min(best, t)
    line("mesopack (best of 3)", res, best)
    nv = naive_pack(mix, seed=1)
    print(f"{'paper all-pairs take-and-place':<34} n={nv['placed']:>7}/{nv['n']:<7} phi={nv['fraction']:.4f} "
          f"| {nv['time']:.2f} s", flush=True)
    print(f"speed-up (time to pack, same run): {nv['time'] / best:.1f}x; the paper's method reaches "
          f"{nv['fraction']:.4f}, MesoPack {res.stats['achieved_fraction']:.4f}", flush=True)

    if args.quick:
        return
    print("== highest fraction, fuller_5_20_ellipsoids (inside the box)")
    base = load_mix(os.path.join(EX, "fuller_5_20_ellipsoids.toml"))
    for phi in (0.61, 0.62, 0.63, 0.64):
        res, t = timed(base.replace(volume_fraction=phi, max_time=600.0))
        line(f"fuller 5-20 ellipsoids phi={phi}", res, t)
        if not res.ok:
            break

    print("== scaling: Fuller 1.25-20 mm spheres, 40 %, sieve-series classes 1.25..16 mm")
    for edge in (33.0, 70.0, 150.0):
        mix = fuller_mix(edge, 0.40)
        res, t = timed(mix)
        line(f"cube {edge:g} mm", res, t)
        print(f"   time per inclusion: {1e6 * t / max(1, res.stats['n_placed']):.1f} us", flush=True)


if __name__ == "__main__":
    main()
