#!/usr/bin/env python3
"""Elastic validation benchmark (FreeCAD + Gmsh + CalculiX), run with /usr/bin/python3.

    python3 bench/bench_elastic.py [--out DIR] [--size 30] [--fractions 0.1 0.2 0.3 0.4] [--mesh coarse]
                                   [--no-periodic | --only-periodic] [--periodic-seeds 4]
    python3 bench/bench_elastic.py --ex52 [--ex52-size 50] [--mesh coarse] [--ex52-bc uniaxial]
    python3 bench/bench_elastic.py --convergence [--fractions 0.3] [--size 30]

Aggregate 70 GPa / mortar 25 GPa, nu 0.2 (the issue's validation case). For spheres at each fraction and for
2:1.5:1 ellipsoids at the last one, in a cube of ``--size`` mm (Fuller 5-10 mm, gaps 0.1 mm): pack, build,
mesh (``--mesh`` setting), then the uniaxial test and KUBC with CalculiX; and the same mixes packed
periodically (inclusions wrap around the box), meshed periodically, under periodic boundary conditions (PBC)
and KUBC. Prints per case the mesh's aggregate fraction, the element count, E (uniaxial, KUBC and PBC
isotropic fits), the Hashin-Shtrikman bounds and Mori-Tanaka at that fraction, and the time per stage; first a
sanity run with both phases of the mortar's material.
Writes DIR/bench_elastic.json.

``--ex52``: the performance run, mix -> modulus for Example 5.2's mix (examples/paper_5_2.toml) in a cube of
``--ex52-size`` mm: the time of every stage (packing and solids, FEM analysis, Gmsh, writing the CalculiX
input, CalculiX, reading the results) and the element count. Writes DIR/bench_elastic_ex52.json.

``--convergence``: spheres at the first of ``--fractions``, meshed at the coarse, default and fine settings
(second order, curved), KUBC at each: E and nu against the element count. Writes
DIR/bench_elastic_convergence.json.
"""

import argparse
import json
import os
import time

from fcpath import ROOT

import FreeCAD

from freecad.mesopack import api
from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman, mori_tanaka

MORTAR = {"E": 25000.0, "nu": 0.2}
AGG = {"E": 70000.0, "nu": 0.2}


def mix(size, fraction, ratios, boundary="inside", seed=1):
    return {"specimen": {"size": [size] * 3, "boundary": boundary},
            "packing": {"volume_fraction": fraction, "min_gap": 0.1, "wall_gap": 0.1, "seed": seed},
            "grading": {"type": "fuller", "dmax": 10.0, "size_range": [5.0, 10.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": list(ratios), "share": 1.0}]}]}


def line(text=""):
    print(text, flush=True)


def case(label, size, fraction, ratios, setting, out, sanity=False, periodic=False, seed=1):
    doc = FreeCAD.newDocument("Elastic")
    try:
        return _case(doc, label, size, fraction, ratios, setting, out, sanity, periodic, seed)
    finally:
        FreeCAD.closeDocument(doc.Name)


def _case(doc, label, size, fraction, ratios, setting, out, sanity, periodic, seed):
    t = time.perf_counter()
    meso = api.generate(doc, mix(size, fraction, ratios, "periodic" if periodic else "inside", seed))
    t_pack = time.perf_counter() - t
    api.make_fem_analysis(meso, size=setting)
    t = time.perf_counter()
    m = api.mesh(meso)
    t_mesh = time.perf_counter() - t
    mats = (MORTAR, MORTAR) if sanity else (MORTAR, AGG)
    res = {"case": label, "seed": seed, "packed_fraction": meso.AchievedFraction, "aggregates": meso.NumberOfAggregates,
           "elements": m["elements"], "times": {"pack_build": t_pack, "mesh": t_mesh}}
    for bc in (("kubc", "pbc") if periodic else ("uniaxial", "kubc")):
        r = api.solve_elastic(meso, bc=bc, mortar=mats[0], aggregate=mats[1],
                              work_dir=os.path.join(out, f"ccx_{label}_{bc}"))
        res[bc] = {"E": r["E"], "nu": r["nu"]}
        if bc == "pbc":
            res[bc].update(ties=r["ties"], interpolated=r["ties_interpolated"])
        res["times"][bc] = r["times"]["ccx"]
        res["fraction"] = r["fraction"]
    f = res["fraction"]
    km, gm = bulk_shear(MORTAR["E"], MORTAR["nu"])
    ka, ga = bulk_shear(AGG["E"], AGG["nu"])
    hs = hashin_shtrikman(km, gm, ka, ga, f)
    mt = mori_tanaka(MORTAR["E"], MORTAR["nu"], AGG["E"], AGG["nu"], f, axes=ratios)
    res.update(HS_lower=hs["E_lower"], HS_upper=hs["E_upper"], MT=mt["E"])
    return res


def ex52(a):
    """Mix -> modulus for Example 5.2 in a cube of a.ex52_size mm, time per stage."""
    import tomllib
    with open(os.path.join(ROOT, "examples", "paper_5_2.toml"), "rb") as fh:
        m = tomllib.load(fh)
    m["specimen"]["size"] = [a.ex52_size] * 3
    doc = FreeCAD.newDocument("Ex52")
    t0 = t = time.perf_counter()
    meso = api.generate(doc, m)
    times = {"pack_build": time.perf_counter() - t}
    t = time.perf_counter()
    api.make_fem_analysis(meso, size=a.mesh)
    times["analysis"] = time.perf_counter() - t
    t = time.perf_counter()
    mres = api.mesh(meso)
    times["mesh"] = time.perf_counter() - t
    r = api.solve_elastic(meso, bc=a.ex52_bc, mortar=MORTAR, aggregate=AGG,
                          work_dir=os.path.join(a.out, f"ccx_ex52_{a.ex52_bc}"))
    total = time.perf_counter() - t0
    times.update({k: v for k, v in r["times"].items() if k != "mesh"})
    km, gm = bulk_shear(MORTAR["E"], MORTAR["nu"])
    ka, ga = bulk_shear(AGG["E"], AGG["nu"])
    hs = hashin_shtrikman(km, gm, ka, ga, r["fraction"])
    out = {"size": a.ex52_size, "aggregates": meso.NumberOfAggregates, "packed_fraction": meso.AchievedFraction,
           "mesh_setting": a.mesh, "elements": r["elements"], "nodes": mres.get("nodes"), "bc": a.ex52_bc,
           "E": r["E"], "nu": r["nu"], "fraction": r["fraction"], "HS": [hs["E_lower"], hs["E_upper"]],
           "solver": r.get("solver"), "times": times, "total": total}
    line(f"Ex. 5.2 mix in a {a.ex52_size:g} mm cube: {out['aggregates']} aggregates, packed fraction "
         f"{out['packed_fraction']:.4f}; mesh '{a.mesh}': {out['elements']:,} elements ({out['nodes']:,} nodes), "
         f"mesh fraction {r['fraction']:.4f}; {a.ex52_bc}: E {r['E']:.0f} MPa, nu {r['nu']:.4f} "
         f"(HS [{hs['E_lower']:.0f}, {hs['E_upper']:.0f}]), solver {out['solver']}")
    line("| stage | s |\n|---|---|")
    for k, v in times.items():
        line(f"| {k} | {v:.1f} |")
    line(f"| total (mix -> modulus) | {total:.1f} |")
    with open(os.path.join(a.out, "bench_elastic_ex52.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    FreeCAD.closeDocument(doc.Name)


def convergence(a):
    """KUBC on one packing at three mesh settings."""
    f = a.fractions[0]
    doc = FreeCAD.newDocument("Conv")
    meso = api.generate(doc, mix(a.size, f, (1, 1, 1)))
    rows = []
    api.make_fem_analysis(meso)
    for setting in ("coarse", "default", "fine"):
        t = time.perf_counter()
        api.mesh(meso, size=setting)
        t_mesh = time.perf_counter() - t
        r = api.solve_elastic(meso, bc="kubc", mortar=MORTAR, aggregate=AGG,
                              work_dir=os.path.join(a.out, f"ccx_conv_{setting}"))
        rows.append({"setting": setting, "elements": r["elements"], "fraction": r["fraction"], "E": r["E"],
                     "nu": r["nu"], "mesh_s": t_mesh, "ccx_s": r["times"]["ccx"], "solver": r.get("solver")})
        line(f"{setting}: {r['elements']:,} elements, mesh fraction {r['fraction']:.4f}, KUBC E {r['E']:.1f}, "
             f"nu {r['nu']:.4f}, mesh {t_mesh:.0f} s, ccx {r['times']['ccx']:.0f} s ({r.get('solver')})")
        with open(os.path.join(a.out, "bench_elastic_convergence.json"), "w") as fh:
            json.dump(rows, fh, indent=1)
    fine = rows[-1]["E"]
    line("\n| setting | elements | mesh fraction | E KUBC | nu | E - E(fine) | mesh s | ccx s |")
    line("|---|---|---|---|---|---|---|---|")
    for r in rows:
        line(f"| {r['setting']} | {r['elements']:,} | {r['fraction']:.4f} | {r['E']:.1f} | {r['nu']:.4f} | "
             f"{100 * (r['E'] / fine - 1):+.2f} % | {r['mesh_s']:.0f} | {r['ccx_s']:.0f} |")
    FreeCAD.closeDocument(doc.Name)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--size", type=float, default=30.0)
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.1, 0.2, 0.3, 0.4])
    ap.add_argument("--mesh", default="coarse")
    ap.add_argument("--no-periodic", action="store_true", help="skip the periodic packings (PBC)")
    ap.add_argument("--no-sanity", action="store_true", help="skip the sanity runs (one material everywhere)")
    ap.add_argument("--only-periodic", action="store_true", help="only the periodic packings (and the sanity runs)")
    ap.add_argument("--periodic-seeds", type=int, default=4,
                    help="periodic packings: the next seed when Gmsh cannot mesh one (up to this many)")
    ap.add_argument("--ex52", action="store_true", help="only the performance run: Ex. 5.2's mix, mix -> modulus")
    ap.add_argument("--ex52-size", type=float, default=50.0)
    ap.add_argument("--ex52-bc", default="uniaxial", choices=("uniaxial", "kubc"))
    ap.add_argument("--convergence", action="store_true", help="only the mesh convergence run (KUBC, 3 settings)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.ex52:
        return ex52(a)
    if a.convergence:
        return convergence(a)
    rows = []
    if not a.no_sanity:
        s = case("sanity", a.size, a.fractions[0], (1, 1, 1), a.mesh, a.out, sanity=True)
        line(f"sanity (both phases {MORTAR['E']:.0f} MPa, nu {MORTAR['nu']}): uniaxial E {s['uniaxial']['E']:.1f} "
             f"nu {s['uniaxial']['nu']:.4f}; KUBC E {s['kubc']['E']:.1f} nu {s['kubc']['nu']:.4f}")
        rows.append(s)
        if not a.no_periodic:
            s = case("sanity_periodic", a.size, a.fractions[0], (1, 1, 1), a.mesh, a.out, sanity=True, periodic=True)
            line(f"sanity, periodic: PBC E {s['pbc']['E']:.1f} nu {s['pbc']['nu']:.4f} ({s['pbc']['ties']} ties, "
                 f"{s['pbc']['interpolated']} interpolated); KUBC E {s['kubc']['E']:.1f} nu {s['kubc']['nu']:.4f}")
            rows.append(s)
    cases = [] if a.only_periodic else [(f"spheres_{f:.2f}", f, (1, 1, 1), False) for f in a.fractions]
    if not a.only_periodic:
        cases.append((f"ellipsoids_2_1.5_1_{a.fractions[-1]:.2f}", a.fractions[-1], (2.0, 1.5, 1.0), False))
    if not a.no_periodic:
        cases += [(f"periodic_spheres_{f:.2f}", f, (1, 1, 1), True) for f in a.fractions]
    for label, f, ratios, periodic in cases:
        failed = []
        for seed in (range(1, a.periodic_seeds + 1) if periodic else (1,)):
            try:
                r = case(label, a.size, f, ratios, a.mesh, a.out, periodic=periodic, seed=seed)
                break
            except Exception as e:  # noqa: BLE001  (a case that fails is reported, the others still run)
                line(f"{label} (seed {seed}): FAILED: {e}")
                failed.append(f"seed {seed}: {str(e)[:160]}")
        else:
            rows.append({"case": label, "error": "; ".join(failed)})
            continue
        r["failed_seeds"] = failed
        rows.append(r)
        es = ", ".join(f"{bc} {r[bc]['E']:.0f}" for bc in ("uniaxial", "kubc", "pbc") if bc in r)
        line(f"{label} (seed {r['seed']}): fraction {r['fraction']:.4f}, {r['elements']:,} elements, E {es}; "
             f"HS [{r['HS_lower']:.0f}, {r['HS_upper']:.0f}], MT {r['MT']:.0f}; "
             f"times {json.dumps({k: round(v, 1) for k, v in r['times'].items()})}")
        with open(os.path.join(a.out, "bench_elastic.json"), "w") as fh:
            json.dump(rows, fh, indent=1)
    line("\n| case | mesh fraction | elements | E uniaxial | E KUBC | E PBC | HS lower | Mori-Tanaka | HS upper | "
         "(PBC or KUBC) - MT | in HS | mesh s | ccx s (per BC) |")
    line("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            line(f"| {r['case']} | failed: {r['error'][:80]} |" + " |" * 11)
            continue
        if r["case"].startswith("sanity"):
            continue
        best = r["pbc"]["E"] if "pbc" in r else r["kubc"]["E"]
        inside = all(r["HS_lower"] <= r[bc]["E"] <= r["HS_upper"] for bc in ("kubc", "pbc") if bc in r)
        get = lambda bc, r=r: f"{r[bc]['E']:.0f}" if bc in r else "-"  # noqa: E731
        ccx = ", ".join(f"{bc} {r['times'][bc]:.0f}" for bc in ("uniaxial", "kubc", "pbc") if bc in r["times"])
        line(f"| {r['case']} (seed {r['seed']}) | {r['fraction']:.4f} | {r['elements']:,} | {get('uniaxial')} | "
             f"{get('kubc')} | "
             f"{get('pbc')} | {r['HS_lower']:.0f} | {r['MT']:.0f} | {r['HS_upper']:.0f} | "
             f"{100 * (best / r['MT'] - 1):+.1f} % | {'yes' if inside else 'NO'} | {r['times']['mesh']:.0f} | {ccx} |")


if __name__ == "__main__":
    main()
