"""Which packings the old "reached" rule (shortfall <= 0.005 absolute) accepted that the new one (every inclusion
placed) does not, and the bulk fraction beside the box fraction.

Run: /usr/bin/python3 bench/bench_reached.py [--seeds 1 2 ...] [--quick]

Prints one row per mix and seed: inclusions placed of the target, the fraction against the target, the shortfall,
the old verdict and the new, the bulk fraction (Dmax or more from every wall) and the first wall band's fraction,
the sampling error of the grid (box fraction on it minus the exact one), and the time; then the rows where the
verdict changed.
"""

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from compaction_mixes import bolomey, fuller, needle_plate  # noqa: E402

from freecad.mesopack.core import mix_from_dict, pack  # noqa: E402
from freecad.mesopack.core.verify import check_mesostructure  # noqa: E402

OLD_TOL = 0.005  # the rule before: reached when the shortfall is at most this


def narrow_spheres(edge=60.0, phi=0.55, seed=1):
    """Narrow-graded spheres (8-12.5 mm, three classes) at 0.55: the kind of mix that jams near its target."""
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
        "grading": {"type": "fuller", "dmax": 12.5, "size_range": [8.0, 12.5], "classes": [11.2, 10.0, 8.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}],
    })


CASES = {
    "narrow spheres 0.55, 60 mm": lambda s: narrow_spheres(seed=s),
    "Fuller 5-20 ellipsoids 0.65, 60 mm": lambda s: fuller(edge=60.0, phi=0.65, seed=s),
    "needles/plates 0.45, 60 mm": lambda s: needle_plate(edge=60.0, phi=0.45, seed=s),
    "Bolomey mixed shapes 0.45, 100 mm": lambda s: bolomey(edge=100.0, phi=0.45, seed=s),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--quick", action="store_true", help="the first two mixes only")
    args = ap.parse_args()
    names = list(CASES)[:2] if args.quick else list(CASES)
    print(f"{'mix':<36} {'seed':>4} {'placed':>13} {'fraction':>8} {'target':>6} {'short':>7} {'old':>5} {'new':>5} "
          f"{'bulk':>6} {'band 1':>6} {'grid err':>8} {'check':>5} {'s':>6}", flush=True)
    changed, rows = [], 0
    for name in names:
        for seed in args.seeds:
            t = time.perf_counter()
            res = pack(CASES[name](seed))
            dt = time.perf_counter() - t
            st, b = res.stats, res.stats["bulk"]
            chk = check_mesostructure(res.meso)
            bad = len(chk["pairs"]) + len(chk["walls"])
            old = st["shortfall"] <= OLD_TOL
            bulk = f"{b['bulk_fraction']:6.4f}" if b.get("bulk_fraction") is not None else f"{'-':>6}"
            band = f"{b['profile'][0]['fraction']:6.4f}" if b.get("profile") else f"{'-':>6}"
            err = b["box_sampled"] - b["box_exact"] if "box_sampled" in b else float("nan")
            print(f"{name:<36} {seed:4d} {st['n_placed']:>6}/{st['n_target']:<6} {st['achieved_fraction']:8.4f} "
                  f"{st['target_fraction']:6.3f} {st['shortfall']:7.4f} {'yes' if old else 'NO':>5} "
                  f"{'yes' if res.ok else 'NO':>5} {bulk} {band} {err:+8.4f} {bad:5d} {dt:6.1f}", flush=True)
            rows += 1
            if old != res.ok:
                changed.append((name, seed, st["missing"], st["shortfall"]))
    print(f"\n{len(changed)} of {rows} packings were 'reached' by the old rule and are 'NOT reached' now:")
    for name, seed, missing, short in changed:
        print(f"  {name}, seed {seed}: {missing} inclusions not placed, short by {short:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
