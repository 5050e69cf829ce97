#!/usr/bin/env python3
"""The trim of the inclusions that cross the box faces, on periodic RVEs that made the old trim fail.

    /usr/bin/python3 bench/bench_trim.py [--seeds 1 2 ... 10] [--fractions 0.40 0.50] [--size 30] [--out DIR]

A 30 mm periodic box of 2:1.5:1 ellipsoids, Fuller grading 4-8 mm in 1 mm classes, at each fraction and seed
(the RVE on which one General Fuse of all the crossing inclusions failed on 2 of 3 seeds with "split the matrix
into 2 pieces", at 11.6 GB). Each build runs in a process of its own (its peak memory is that process's).
Prints per build: inclusions, crossing copies, build time (and the trim's share), peak memory, the matrix pockets
merged into an aggregate, the aggregates' volume against the analytic one (every periodic image adds up to the
whole inclusion; pockets added), and the balance matrix + aggregates against the box as OCCT integrates it;
then how many built. Writes DIR/bench_trim.json (default out/bench).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time

from fcpath import ROOT

HERE = os.path.abspath(__file__)


def mix(size, fraction, seed):
    return {"name": "rve_ellipsoids_4_8",
            "specimen": {"size": size, "boundary": "periodic"},
            "packing": {"volume_fraction": fraction, "min_gap": 0.0, "wall_gap": 0.0, "seed": seed},
            "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]}]}


def build_one(path):
    """In a process of its own: build the solids of the packing at ``path``; one JSON line on stdout."""
    import numpy as np

    import FreeCAD  # noqa: F401 - FreeCAD before the geometry layer

    from freecad.mesopack.core import load_mesostructure
    from freecad.mesopack.geometry import build_geometry
    meso = load_mesostructure(path)
    out = {"n": len(meso)}
    t = time.perf_counter()
    try:
        geo = build_geometry(meso)
    except Exception as e:  # noqa: BLE001 - a failed build is a result here
        out.update(ok=False, error=f"{type(e).__name__}: {e}", time=time.perf_counter() - t)
    else:
        box = float(np.prod(meso.size))
        agg = sum(a.Volume for a in geo.aggregates)
        pockets = sum(p["volume"] for p in geo.pockets)
        out.update(ok=True, time=time.perf_counter() - t, trim=geo.timings.get("trim", 0.0),
                   crossing=int(geo.trimmed.sum()), pockets=len(geo.pockets), pocket_volume=pockets,
                   aggregates_vs_analytic=agg / (meso.volumes().sum() + pockets) - 1.0,
                   balance=(geo.matrix.Volume + agg) / box - 1.0)
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print("RESULT " + json.dumps(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.40, 0.50])
    ap.add_argument("--size", type=float, default=30.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--build", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.build:
        return build_one(a.build)
    from freecad.mesopack.core import pack
    os.makedirs(a.out, exist_ok=True)
    rows = []
    print(f"{a.size:g} mm periodic RVE, ellipsoids 2:1.5:1, Fuller 4-8 mm; load average "
          f"{os.getloadavg()[0]:.2f} at the start", flush=True)
    print(f"{'fraction':>8} {'seed':>4} {'n':>5} {'reached':>7} {'crossing':>8} {'build s':>8} {'trim s':>7} "
          f"{'peak MB':>8} {'pockets':>7} {'aggr. vol':>10} {'balance':>10}  result", flush=True)
    for fraction in a.fractions:
        for seed in a.seeds:
            res = pack(mix(a.size, fraction, seed), seed=seed)
            path = os.path.join(a.out, f"trim_{fraction:.2f}_{seed}.json")
            res.meso.save(path)
            p = subprocess.run([sys.executable, HERE, "--build", path], capture_output=True, text=True,
                               timeout=3600)
            line = next((x for x in p.stdout.splitlines() if x.startswith("RESULT ")), None)
            r = json.loads(line[7:]) if line else {"ok": False, "error": (p.stderr or p.stdout)[-300:],
                                                   "n": len(res.meso), "time": 0.0, "peak_mb": 0.0}
            r.update(fraction=fraction, seed=seed, reached=res.stats["achieved_fraction"])
            rows.append(r)
            if r["ok"]:
                print(f"{fraction:8.2f} {seed:4d} {r['n']:5d} {r['reached']:7.4f} {r['crossing']:8d} "
                      f"{r['time']:8.1f} {r['trim']:7.1f} {r['peak_mb']:8.0f} {r['pockets']:7d} "
                      f"{r['aggregates_vs_analytic']:10.1e} {r['balance']:10.1e}  built", flush=True)
            else:
                print(f"{fraction:8.2f} {seed:4d} {r['n']:5d} {r['reached']:7.4f} {'':>8} {r['time']:8.1f} "
                      f"{'':>7} {r['peak_mb']:8.0f}  FAILED: {r['error']}", flush=True)
    ok = [r for r in rows if r["ok"]]
    print(f"built {len(ok)} of {len(rows)}; load average {os.getloadavg()[0]:.2f} at the end", flush=True)
    if ok:
        print(f"worst: build {max(r['time'] for r in ok):.1f} s, peak {max(r['peak_mb'] for r in ok):.0f} MB, "
              f"aggregates vs analytic {max(abs(r['aggregates_vs_analytic']) for r in ok):.1e}, balance "
              f"{max(abs(r['balance']) for r in ok):.1e}; pockets in {sum(1 for r in ok if r['pockets'])} builds",
              flush=True)
    with open(os.path.join(a.out, "bench_trim.json"), "w") as f:
        json.dump(rows, f, indent=1)
    return 0 if len(ok) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
