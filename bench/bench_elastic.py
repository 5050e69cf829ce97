#!/usr/bin/env python3
"""Elastic validation benchmark (FreeCAD + Gmsh + CalculiX), run with /usr/bin/python3.

    python3 bench/bench_elastic.py [--out DIR] [--size 30] [--fractions 0.1 0.2 0.3 0.4] [--mesh coarse]

Aggregate 70 GPa / mortar 25 GPa, nu 0.2 (the issue's validation case). For spheres at each fraction and for
2:1.5:1 ellipsoids at the last one, in a cube of ``--size`` mm (Fuller 5-10 mm, gaps 0.1 mm): pack, build,
mesh (``--mesh`` setting), then the uniaxial test and KUBC with CalculiX. Prints per case the mesh's aggregate
fraction, the element count, E (uniaxial, KUBC isotropic fit), the Hashin-Shtrikman bounds and Mori-Tanaka at
that fraction, and the time per stage; first a sanity run with both phases of the mortar's material.
Writes DIR/bench_elastic.json.
"""

import argparse
import json
import os
import time

from fcpath import ROOT  # noqa: E402  (sys.path: this checkout and FreeCAD)

import FreeCAD  # noqa: E402

from freecad.mesopack import api  # noqa: E402
from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman, mori_tanaka  # noqa: E402

MORTAR = {"E": 25000.0, "nu": 0.2}
AGG = {"E": 70000.0, "nu": 0.2}


def mix(size, fraction, ratios):
    return {"specimen": {"size": [size] * 3},
            "packing": {"volume_fraction": fraction, "min_gap": 0.1, "wall_gap": 0.1, "seed": 1},
            "grading": {"type": "fuller", "dmax": 10.0, "size_range": [5.0, 10.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": list(ratios), "share": 1.0}]}]}


def line(text=""):
    print(text, flush=True)


def case(label, size, fraction, ratios, setting, out, sanity=False):
    doc = FreeCAD.newDocument("Elastic")
    t = time.perf_counter()
    meso = api.generate(doc, mix(size, fraction, ratios))
    t_pack = time.perf_counter() - t
    api.make_fem_analysis(meso, size=setting)
    t = time.perf_counter()
    m = api.mesh(meso)
    t_mesh = time.perf_counter() - t
    mats = (MORTAR, MORTAR) if sanity else (MORTAR, AGG)
    res = {"case": label, "packed_fraction": meso.AchievedFraction, "aggregates": meso.NumberOfAggregates,
           "elements": m["elements"], "times": {"pack_build": t_pack, "mesh": t_mesh}}
    for bc in ("uniaxial", "kubc"):
        r = api.solve_elastic(meso, bc=bc, mortar=mats[0], aggregate=mats[1],
                              work_dir=os.path.join(out, f"ccx_{label}_{bc}"))
        res[bc] = {"E": r["E"], "nu": r["nu"]}
        res["times"][bc] = r["times"]["ccx"]
        res["fraction"] = r["fraction"]
    f = res["fraction"]
    km, gm = bulk_shear(MORTAR["E"], MORTAR["nu"])
    ka, ga = bulk_shear(AGG["E"], AGG["nu"])
    hs = hashin_shtrikman(km, gm, ka, ga, f)
    mt = mori_tanaka(MORTAR["E"], MORTAR["nu"], AGG["E"], AGG["nu"], f, axes=ratios)
    res.update(HS_lower=hs["E_lower"], HS_upper=hs["E_upper"], MT=mt["E"])
    FreeCAD.closeDocument(doc.Name)
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--size", type=float, default=30.0)
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.1, 0.2, 0.3, 0.4])
    ap.add_argument("--mesh", default="coarse")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    s = case("sanity", a.size, a.fractions[0], (1, 1, 1), a.mesh, a.out, sanity=True)
    line(f"sanity (both phases {MORTAR['E']:.0f} MPa, nu {MORTAR['nu']}): uniaxial E {s['uniaxial']['E']:.1f} "
         f"nu {s['uniaxial']['nu']:.4f}; KUBC E {s['kubc']['E']:.1f} nu {s['kubc']['nu']:.4f}")
    rows.append(s)
    cases = [(f"spheres_{f:.2f}", f, (1, 1, 1)) for f in a.fractions]
    cases.append((f"ellipsoids_2_1.5_1_{a.fractions[-1]:.2f}", a.fractions[-1], (2.0, 1.5, 1.0)))
    for label, f, ratios in cases:
        r = case(label, a.size, f, ratios, a.mesh, a.out)
        rows.append(r)
        line(f"{label}: fraction {r['fraction']:.4f}, {r['elements']:,} elements, E uniaxial {r['uniaxial']['E']:.0f}, "
             f"KUBC {r['kubc']['E']:.0f}; HS [{r['HS_lower']:.0f}, {r['HS_upper']:.0f}], MT {r['MT']:.0f}; "
             f"times {json.dumps({k: round(v, 1) for k, v in r['times'].items()})}")
        with open(os.path.join(a.out, "bench_elastic.json"), "w") as fh:
            json.dump(rows, fh, indent=1)
    line("\n| case | mesh fraction | elements | E uniaxial | E KUBC | HS lower | Mori-Tanaka | HS upper | "
         "KUBC in HS | mesh s | ccx uniaxial s | ccx KUBC s |")
    line("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows[1:]:
        inside = r["HS_lower"] <= r["kubc"]["E"] <= r["HS_upper"]
        line(f"| {r['case']} | {r['fraction']:.4f} | {r['elements']:,} | {r['uniaxial']['E']:.0f} | "
             f"{r['kubc']['E']:.0f} | {r['HS_lower']:.0f} | {r['MT']:.0f} | {r['HS_upper']:.0f} | "
             f"{'yes' if inside else 'NO'} | {r['times']['mesh']:.0f} | {r['times']['uniaxial']:.0f} | "
             f"{r['times']['kubc']:.0f} |")


if __name__ == "__main__":
    main()
