"""How elongated inclusions lie at the walls (issue 24): with the walls' turning (``_Grow.WALL_BETA``, the default)
and without it (walls that only clamp, as before), for short and long compactions, beside a slow low-fraction
reference (take-and-place alone, no compaction: what hard walls give without any pushing).

Run: /usr/bin/python3 bench/bench_walls.py [--seeds 1 2 3] [--quick]

Per mix and setting: the fraction reached, the share of wall-touching needles whose long axis is within 26 degrees
of the wall normal (10.1 % for uniform directions), the share of wall-touching plates lying flat (short axis within
26 degrees of the normal), the mean |e1 . n| of the elongated inclusions whose centre is within their long
semi-axis of a wall (0.5 uniform), the exact check, and the time; summed over the seeds.
"""

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from compaction_mixes import fuller, needle_plate  # noqa: E402

from freecad.mesopack.core import compaction, mix_from_dict, pack  # noqa: E402
from freecad.mesopack.core.report import wall_orientation  # noqa: E402
from freecad.mesopack.core.verify import check_mesostructure  # noqa: E402


def reference(mix, phi=0.15):
    """Take-and-place alone (no dislocation, no compaction) at a low fraction: the hard walls' own effect."""
    d = mix.to_dict()
    d["packing"].update(volume_fraction=phi, densify=False, dislocation=False)
    return mix_from_dict(d)


def run(mix, seeds, wall_beta):
    old = compaction._Grow.WALL_BETA
    compaction._Grow.WALL_BETA = wall_beta
    try:
        agg = {"nt": 0, "ns": 0.0, "pt": 0, "pf": 0.0, "bc": 0, "bs": 0.0, "phi": [], "bad": 0, "t": 0.0,
               "reached": 0}
        for seed in seeds:
            t = time.perf_counter()
            res = pack(mix, seed=seed)
            agg["t"] += time.perf_counter() - t
            w = wall_orientation(res.meso)
            chk = check_mesostructure(res.meso)
            agg["bad"] += len(chk["pairs"]) + len(chk["walls"])
            agg["phi"].append(res.stats["achieved_fraction"])
            agg["reached"] += int(res.ok)
            agg["nt"] += w["needles_touching"]
            agg["ns"] += (w["needles_standing"] or 0.0) * w["needles_touching"]
            agg["pt"] += w["plates_touching"]
            agg["pf"] += (w["plates_flat"] or 0.0) * w["plates_touching"]
            agg["bc"] += w["band_count"]
            agg["bs"] += (w["band_mean_cos"] or 0.0) * w["band_count"]
        return agg
    finally:
        compaction._Grow.WALL_BETA = old


def row(name, setting, a, seeds):
    pct = lambda x, n: f"{100 * x / n:6.1f} %" if n else f"{'-':>8}"  # noqa: E731
    phi = sum(a["phi"]) / len(a["phi"])
    print(f"{name:<34} {setting:<22} {phi:8.4f} {a['reached']:>3}/{len(seeds):<3} {a['nt']:>6} "
          f"{pct(a['ns'], a['nt'])} {a['pt']:>6} {pct(a['pf'], a['pt'])} "
          f"{(a['bs'] / a['bc'] if a['bc'] else float('nan')):7.3f} {a['bad']:>5} {a['t']:7.1f}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--quick", action="store_true", help="the short compaction only")
    args = ap.parse_args()
    mixes = [("needles 4:1:1 / plates 4:4:1, 0.45", needle_plate(edge=60.0, phi=0.45, needle=4.0))]
    if not args.quick:
        mixes += [("needles 4:1:1 / plates 4:4:1, 0.52", needle_plate(edge=60.0, phi=0.52, needle=4.0)),
                  ("Fuller 5-20 2:1.5:1, 0.65", fuller(edge=60.0, phi=0.65))]
    print(f"{'mix':<34} {'setting':<22} {'fraction':>8} {'ok':>7} {'needles':>6} {'standing':>8} {'plates':>6} "
          f"{'flat':>8} {'|e1.n|':>7} {'check':>5} {'s':>7}   (needles/plates touching a wall; "
          f"uniform: 10.1 % standing, 10.1 % flat, |e1.n| 0.5)", flush=True)
    for name, mix in mixes:
        row(name, "reference 0.15 (RSA)", run(reference(mix), args.seeds, compaction._Grow.WALL_BETA), args.seeds)
        row(name, "walls clamp only", run(mix, args.seeds, 0.0), args.seeds)
        row(name, f"walls turn ({compaction._Grow.WALL_BETA:g})", run(mix, args.seeds, compaction._Grow.WALL_BETA),
            args.seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
