#!/usr/bin/env python3
"""RVE-size study on the Dask runner: the scatter of the apparent modulus over seeds shrinks with the size.

    /usr/bin/python3 bench/bench_rve.py [--sizes 20 30 40] [--seeds 1 2 3] [--fraction 0.25] [--workers 2]
                                        [--scheduler ADDR] [--mesh default] [--order 1st] [--pbc] [--out DIR]

Spheres, Fuller grading 4-8 mm in 1 mm classes, target fraction 0.25 (gaps 0.4 mm between spheres and to the
walls), aggregate E = 70 GPa, mortar 25 GPa, nu 0.2 both; cubes of ``--sizes`` mm x ``--seeds`` seeds, one
task each (`freecad.mesopack.study`: a fresh freecadcmd per task, pack -> solids -> Gmsh -> CalculiX) on a
LocalCluster of ``--workers`` single-threaded workers (or a running scheduler). KUBC (u = eps . x on the whole
boundary, six load cases, isotropic fit of the apparent stiffness). The mesh is Gmsh's "default" size setting
with first-order tetrahedra: the same for every size (what a size study needs) and cheap (the 40 mm cube,
~250 spheres, ~115,000 elements: about 45 s); the flat faces of the tetrahedra cut a little of every sphere,
so the mesh's aggregate fraction (column "mean fraction") is about 0.225 for the packed 0.25.
``--pbc``: periodic packings under KUBC and periodic boundary conditions instead (about ten times slower; Gmsh
fails on some periodic structures: such tasks are reported as failed, the others still count).
Prints the table (per size: n, mean E, sample std, CV, mean nu, fraction, time per task) and whether the
coefficient of variation of E decreases with the size; writes DIR/bench_rve.json (default out/bench).
"""

import argparse
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from freecad.mesopack import study  # noqa: E402  (no FreeCAD in this process)
from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman  # noqa: E402

MORTAR = {"E": 25000.0, "nu": 0.2}
AGG = {"E": 70000.0, "nu": 0.2}


def mix(fraction, periodic):
    return {"name": "rve_spheres_4_8",
            "specimen": {"size": 40.0, "boundary": "periodic" if periodic else "inside"},
            "packing": {"volume_fraction": fraction, "min_gap": 0.4, "wall_gap": 0.4, "seed": 1},
            "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--sizes", type=float, nargs="+", default=[20.0, 30.0, 40.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--fraction", type=float, default=0.25)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--mesh", default="default", choices=study.MESH_SIZES)
    ap.add_argument("--order", default="1st", choices=("1st", "2nd"))
    ap.add_argument("--pbc", action="store_true", help="periodic packings, KUBC and PBC")
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    bcs = ["kubc", "pbc"] if a.pbc else ["kubc"]
    tasks = study.tasks(mix(a.fraction, a.pbc), sizes=a.sizes, seeds=a.seeds, bc=bcs, mesh=a.mesh, order=a.order,
                        materials={"mortar": MORTAR, "aggregate": AGG})
    where = a.scheduler or f"a LocalCluster of {a.workers} workers"
    print(f"RVE-size study: {len(tasks)} tasks (sizes {', '.join(f'{s:g}' for s in a.sizes)} mm x seeds "
          f"{' '.join(map(str, a.seeds))}), spheres 4-8 mm at {a.fraction:g}, {'/'.join(bcs).upper()}, mesh "
          f"{a.mesh} {a.order} order, on {where}", flush=True)
    t0 = time.perf_counter()
    results = study.run(tasks, scheduler=a.scheduler, n_workers=None if a.scheduler else a.workers,
                        out_dir=os.path.join(a.out, "rve_tasks"), timeout=a.timeout,
                        progress=lambda f, msg: print(f"  {100 * f:5.1f} %  {msg}", flush=True))
    wall = time.perf_counter() - t0
    rows = study.table(results, by=("size",))
    km, gm = bulk_shear(MORTAR["E"], MORTAR["nu"])
    ka, ga = bulk_shear(AGG["E"], AGG["nu"])
    for r in rows:  # Hashin-Shtrikman bounds at the mesh's mean fraction, for scale
        if r["fraction_mean"] is not None:
            hs = hashin_shtrikman(km, gm, ka, ga, r["fraction_mean"])
            r["HS_lower"], r["HS_upper"] = hs["E_lower"], hs["E_upper"]
    print()
    print(study.format_table(rows, by=("size",)))
    print()
    verdict = {}
    for bc in bcs:
        cv = [(r["size"], r["E_cv"]) for r in rows if r["bc"] == bc]
        known = [c for _, c in cv if c is not None]
        shrinks = len(known) == len(cv) >= 2 and all(b < x for x, b in zip(known, known[1:]))
        verdict[bc] = shrinks
        print(f"{bc.upper()}: CV of E " + ", ".join(f"{s:g} mm {100 * c:.3f} %" if c is not None else f"{s:g} mm -"
                                                   for s, c in cv)
              + f" -> {'shrinks' if shrinks else 'does NOT shrink'} with size")
        hs = [r for r in rows if r["bc"] == bc and "HS_lower" in r]
        print(f"{bc.upper()}: mean E against Hashin-Shtrikman at the mesh fraction: " + ", ".join(
            f"{r['size']:g} mm {r['E_mean']:.0f} in [{r['HS_lower']:.0f}, {r['HS_upper']:.0f}]" for r in hs))
    failed = [r for r in results if not r.get("ok")]
    for r in failed:
        print(f"FAILED {r['id']}: {r.get('error')}")
    cpu = sum(r.get("wall", 0.0) for r in results)
    print(f"wall time {wall:.1f} s ({cpu:.1f} s of freecadcmd runs, {len(results) - len(failed)} of "
          f"{len(results)} tasks done)")
    out = os.path.join(a.out, "bench_rve.json")
    with open(out, "w") as f:
        json.dump({"settings": vars(a), "mortar": MORTAR, "aggregate": AGG, "mix": mix(a.fraction, a.pbc),
                   "wall": wall, "cv_shrinks": verdict, "table": rows, "results": results}, f, indent=1)
    print(f"written: {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
