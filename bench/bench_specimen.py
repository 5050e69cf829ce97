#!/usr/bin/env python3
"""Real specimens (issue 23): cast cylinders and air voids, packed, checked, built, meshed and solved.

    /usr/bin/python3 bench/bench_specimen.py [--seeds 1 2 3] [--pack-only] [--fem-seeds 1 2 3] [--out DIR]

**Packing** (no FreeCAD): Example 5.1's grading, shapes and gaps (examples/paper_5_1.toml) at 0.55 with 2 % air
voids (1-4 mm spheres) in the 100 mm cube and in a Ø100 x 200 mm cylinder, per seed: the time, the inclusions and
voids placed of the target, the aggregate and void fractions, the independent overlap check
(``core.verify.check_mesostructure``), and an independent containment test: 2,000 points on every inclusion's
surface against the exact faces of the specimen (the cube's planes; the cylinder's mantle radius and end planes),
with the smallest gap found against the wall gap. Then the mantle's effect on the needles' orientation.

**FEM** (FreeCAD, Gmsh, MesoPack's solver): a small mix (Fuller 4-8 mm spheres, 0.30, gaps 0.1 mm) as a Ø20 x 40 mm
cylinder and a 20 mm cube, three seeds each, meshed at the coarse setting and
solved in uniaxial compression (aggregate 70 GPa, mortar 25 GPa, nu 0.2): E and nu of each, the mean and the
seed-to-seed scatter; the CAD volume balance (matrix + aggregates = specimen - voids); then the cylinder with 3 %
air voids (1.5-3 mm) against the same without, beside a dilute estimate for spherical pores (E / E0 = 1 - k phi_v,
k = 3 (1 - nu)(9 + 5 nu) / (2 (7 - 5 nu)), the Eshelby dilute result).
"""

import argparse
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

from freecad.mesopack.core import load_mix, mix_from_dict, pack  # noqa: E402
from freecad.mesopack.core.verify import check_mesostructure  # noqa: E402

VOIDS = {"fraction": 0.02, "size_range": [1.0, 4.0]}
MORTAR = {"E": 25000.0, "nu": 0.2}
AGG = {"E": 70000.0, "nu": 0.2}


def _load():
    return os.getloadavg()[0]


def paper_mix(shape, seed):
    d = load_mix(os.path.join(ROOT, "examples", "paper_5_1.toml")).to_dict()
    if shape == "cylinder":
        d["specimen"] = {"shape": "cylinder", "diameter": 100.0, "height": 200.0, "boundary": "inside"}
    d["packing"]["seed"] = seed
    d["voids"] = dict(VOIDS)
    return mix_from_dict(d)


def surface_gap(meso, k=2000, seed=0):
    """The smallest gap between 2,000 random points on each inclusion's surface and the specimen's faces
    (independent of the packer's containment code: planes, and for a cylinder the radius from the axis)."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((k, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    lo, hi = meso.origin, meso.origin + meso.size
    worst = np.inf
    for s in range(0, len(meso), 500):
        e = slice(s, s + 500)
        pts = meso.centers[e, None, :] + np.einsum("kj,nji->nki", u, meso.semi_axes[e, :, None] * meso.axes[e])
        if meso.shape == "cylinder":
            r = 0.5 * meso.specimen["diameter"]
            rho = np.hypot(pts[..., 0] - lo[0] - r, pts[..., 1] - lo[1] - r)
            g = np.minimum(np.minimum(pts[..., 2] - lo[2], hi[2] - pts[..., 2]), r - rho)
        else:
            g = np.minimum(pts - lo, hi - pts).min(axis=-1)
        worst = min(worst, float(g.min()))
    return worst


def mantle_orientation(meso):
    """How the elongated aggregates touching the mantle (within 0.05 c of the wall gap, away from the ends) lie:
    needles (a/b >= 1.5) by the mean |e1 . n| of their long axis with the radial normal (0.5 for uniform
    directions, 0 lying along the mantle), plates (b/c >= 1.5, a/b < 1.5) by the mean |e3 . n| of their short axis
    (0.5 uniform, 1 lying flat on it). Returns (needles, mean, plates, mean)."""
    cyl = meso.region()
    Q = meso.shape_matrices()
    A = meso.semi_axes
    gap = cyl.mantle_gaps(meso.centers, Q)
    touch = ~meso.is_void & (gap <= meso.wall_gap + 0.05 * A[:, 2]) & (cyl.end_gaps(meso.centers, Q) > 5.0)
    n = meso.centers[:, :2] - cyl.axis
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    needle = touch & (A[:, 0] / A[:, 1] >= 1.5)
    plate = touch & (A[:, 1] / A[:, 2] >= 1.5) & (A[:, 0] / A[:, 1] < 1.5)
    c1 = np.abs(np.einsum("ni,ni->n", meso.axes[:, 0, :2], n))
    c3 = np.abs(np.einsum("ni,ni->n", meso.axes[:, 2, :2], n))
    mean = (lambda x: float(x.mean()) if len(x) else float("nan"))  # noqa: E731
    return int(needle.sum()), mean(c1[needle]), int(plate.sum()), mean(c3[plate])


def packing(seeds, out):
    rows = []
    print(f"{'specimen':<22} {'seed':>4} {'s':>6} {'load':>5} {'aggregates':>13} {'voids':>11} {'phi agg':>7} "
          f"{'phi void':>8} {'overlaps':>8} {'walls':>5} {'MC min gap':>10}  mantle: needles |e1.n|, plates |e3.n|",
          flush=True)
    for shape in ("box", "cylinder"):
        for seed in seeds:
            mix = paper_mix(shape, seed)
            ld = _load()
            t = time.perf_counter()
            r = pack(mix)
            dt = time.perf_counter() - t
            m = r.meso
            chk = check_mesostructure(m)
            g = surface_gap(m)
            nv = int(m.is_void.sum())
            tv = sum(v["target_count"] for v in r.stats["voids"])
            na = len(m) - nv
            ta = r.stats["n_target"] - tv
            nan = float("nan")
            orient = mantle_orientation(m) if shape == "cylinder" else (0, nan, 0, nan)
            name = "cube 100 mm" if shape == "box" else "cylinder 100 x 200 mm"
            print(f"{name:<22} {seed:>4} {dt:6.1f} {ld:5.2f} {na:>6}/{ta:<6} {nv:>5}/{tv:<5} "
                  f"{r.stats['achieved_fraction']:7.4f} {r.stats['void_fraction']:8.4f} {len(chk['pairs']):>8} "
                  f"{len(chk['walls']):>5} {g:10.4f}  {orient[1]:.3f} ({orient[0]}), {orient[3]:.3f} ({orient[2]})",
                  flush=True)
            rows.append({"shape": shape, "seed": seed, "time_s": dt, "load": ld, "aggregates": na,
                         "aggregates_target": ta, "voids": nv, "voids_target": tv, "reached": bool(r.ok),
                         "fraction": r.stats["achieved_fraction"], "void_fraction": r.stats["void_fraction"],
                         "overlaps": int(len(chk["pairs"])), "walls": int(len(chk["walls"])), "mc_min_gap": g,
                         "wall_gap": m.wall_gap, "mantle_needles": orient[0], "mantle_needles_e1n": orient[1],
                         "mantle_plates": orient[2], "mantle_plates_e3n": orient[3]})
    for shape in ("box", "cylinder"):
        ts = [r["time_s"] for r in rows if r["shape"] == shape]
        print(f"{shape}: mean time {np.mean(ts):.1f} s over {len(ts)} seeds", flush=True)
    with open(os.path.join(out, "bench_specimen_packing.json"), "w") as f:
        json.dump(rows, f, indent=1)
    return rows


def small_mix(shape, seed, voids=None):
    d = {"specimen": ({"shape": "cylinder", "diameter": 20.0, "height": 40.0} if shape == "cylinder"
                      else {"size": [20.0, 20.0, 20.0]}),
         "packing": {"volume_fraction": 0.30, "min_gap": 0.1, "wall_gap": 0.1, "seed": seed},
         "grading": {"type": "fuller", "dmax": 8.0, "size_range": [4.0, 8.0], "classes": [6.0, 4.0]},
         "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}
    if voids:
        d["voids"] = voids
    return d


def fem(seeds, out):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import fcpath  # noqa: F401 - FreeCAD on sys.path, a private HOME

    import FreeCAD

    from freecad.mesopack import api
    rows = []
    print(f"\n{'specimen':<26} {'seed':>4} {'load':>5} {'build s':>7} {'mesh s':>6} {'solve s':>7} {'elements':>8} "
          f"{'fraction':>8} {'E MPa':>9} {'nu':>6} {'balance':>8}", flush=True)
    cases = [("cylinder", None), ("box", None), ("cylinder", {"fraction": 0.03, "size_range": [1.5, 3.0]})]
    for shape, voids in cases:
        for seed in seeds:
            doc = FreeCAD.newDocument("BenchSpecimen")
            try:
                ld = _load()
                t = time.perf_counter()
                obj = api.generate(doc, small_mix(shape, seed, voids))
                t_build = time.perf_counter() - t
                m = obj.Proxy.mesostructure(obj)
                fem_shape = api.shapes(obj)["fem"]
                vol = m.box_volume() - float(m.volumes()[m.is_void].sum())
                balance = sum(s.Volume for s in fem_shape.Solids) / vol - 1.0
                t = time.perf_counter()
                res_m = api.mesh(obj, size="coarse", working_dir=os.path.join(out, f"gmsh_{shape}_{seed}"))
                t_mesh = time.perf_counter() - t
                t = time.perf_counter()
                r = api.solve_elastic(obj, bc="uniaxial", mortar=MORTAR, aggregate=AGG, engine="auto",
                                      results=False, work_dir=os.path.join(out, f"fe_{shape}_{seed}"))
                t_solve = time.perf_counter() - t
                name = ("cylinder 20 x 40" if shape == "cylinder" else "cube 20") + (" + 3 % voids" if voids else "")
                print(f"{name:<26} {seed:>4} {ld:5.2f} {t_build:7.1f} {t_mesh:6.1f} {t_solve:7.1f} "
                      f"{r['elements']:>8} {r['fraction']:8.4f} {r['E']:9.1f} {r['nu']:6.4f} {balance:8.1e}",
                      flush=True)
                rows.append({"shape": shape, "voids": voids, "seed": seed, "load": ld, "build_s": t_build,
                             "mesh_s": t_mesh, "solve_s": t_solve, "elements": r["elements"],
                             "fraction": r["fraction"], "void_fraction": m.void_fraction(), "E": r["E"],
                             "nu": r["nu"], "balance": balance, "inverted": res_m.get("inverted")})
            finally:
                FreeCAD.closeDocument(doc.Name)
    print()
    for shape, voids in cases:
        sel = [r for r in rows if r["shape"] == shape and r["voids"] == voids]
        E = np.array([r["E"] for r in sel])
        print(f"{shape}{' + voids' if voids else ''}: E = {E.mean():.1f} MPa, scatter (sample sd) "
              f"{E.std(ddof=1) if len(E) > 1 else float('nan'):.1f} MPa over {len(E)} seeds; fraction "
              f"{np.mean([r['fraction'] for r in sel]):.4f}", flush=True)
    c0 = np.array([r["E"] for r in rows if r["shape"] == "cylinder" and not r["voids"]])
    cv = [r for r in rows if r["shape"] == "cylinder" and r["voids"]]
    if len(c0) and cv:
        nu = 0.2
        k = 3.0 * (1 - nu) * (9 + 5 * nu) / (2.0 * (7 - 5 * nu))
        phi = float(np.mean([r["void_fraction"] for r in cv]))
        ratio = float(np.mean([r["E"] for r in cv]) / c0.mean())
        print(f"voids: E with / without = {ratio:.4f}; dilute spherical pores (k = {k:.3f}, phi_v = {phi:.4f}): "
              f"{1 - k * phi:.4f}", flush=True)
    with open(os.path.join(out, "bench_specimen_fem.json"), "w") as f:
        json.dump(rows, f, indent=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--fem-seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--pack-only", action="store_true")
    ap.add_argument("--fem-only", action="store_true")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench_specimen"))
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if not a.fem_only:
        packing(a.seeds, a.out)
    if not a.pack_only:
        fem(a.fem_seeds, a.out)


if __name__ == "__main__":
    main()
