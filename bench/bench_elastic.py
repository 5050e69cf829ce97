#!/usr/bin/env python3
"""Elastic validation benchmark (FreeCAD + Gmsh + CalculiX), run with /usr/bin/python3.

    python3 bench/bench_elastic.py [--out DIR] [--size 30] [--fractions 0.1 0.2 0.3 0.4] [--mesh coarse]
                                   [--no-periodic]

Aggregate 70 GPa / mortar 25 GPa, nu 0.2 (the issue's validation case). For spheres at each fraction and for
2:1.5:1 ellipsoids at the last one, in a cube of ``--size`` mm (Fuller 5-10 mm, gaps 0.1 mm): pack, build,
mesh (``--mesh`` setting), then the uniaxial test and KUBC with CalculiX; and the same mixes packed
periodically (inclusions wrap around the box), meshed periodically, under periodic boundary conditions (PBC)
and KUBC. Prints per case the mesh's aggregate fraction, the element count, E (uniaxial, KUBC and PBC
isotropic fits), the Hashin-Shtrikman bounds and Mori-Tanaka at that fraction, and the time per stage; first a
sanity run with both phases of the mortar's material.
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


def mix(size, fraction, ratios, boundary="inside"):
    return {"specimen": {"size": [size] * 3, "boundary": boundary},
            "packing": {"volume_fraction": fraction, "min_gap": 0.1, "wall_gap": 0.1, "seed": 1},
            "grading": {"type": "fuller", "dmax": 10.0, "size_range": [5.0, 10.0], "class_step": 1.0},
            "shapes": [{"prototypes": [{"ratios": list(ratios), "share": 1.0}]}]}


def line(text=""):
    print(text, flush=True)


def case(label, size, fraction, ratios, setting, out, sanity=False, periodic=False):
    doc = FreeCAD.newDocument("Elastic")
    t = time.perf_counter()
    meso = api.generate(doc, mix(size, fraction, ratios, "periodic" if periodic else "inside"))
    t_pack = time.perf_counter() - t
    api.make_fem_analysis(meso, size=setting)
    t = time.perf_counter()
    m = api.mesh(meso)
    t_mesh = time.perf_counter() - t
    mats = (MORTAR, MORTAR) if sanity else (MORTAR, AGG)
    res = {"case": label, "packed_fraction": meso.AchievedFraction, "aggregates": meso.NumberOfAggregates,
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
    FreeCAD.closeDocument(doc.Name)
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--size", type=float, default=30.0)
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.1, 0.2, 0.3, 0.4])
    ap.add_argument("--mesh", default="coarse")
    ap.add_argument("--no-periodic", action="store_true", help="skip the periodic packings (PBC)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    s = case("sanity", a.size, a.fractions[0], (1, 1, 1), a.mesh, a.out, sanity=True)
    line(f"sanity (both phases {MORTAR['E']:.0f} MPa, nu {MORTAR['nu']}): uniaxial E {s['uniaxial']['E']:.1f} "
         f"nu {s['uniaxial']['nu']:.4f}; KUBC E {s['kubc']['E']:.1f} nu {s['kubc']['nu']:.4f}")
    rows.append(s)
    if not a.no_periodic:
        s = case("sanity_periodic", a.size, a.fractions[0], (1, 1, 1), a.mesh, a.out, sanity=True, periodic=True)
        line(f"sanity, periodic: PBC E {s['pbc']['E']:.1f} nu {s['pbc']['nu']:.4f} ({s['pbc']['ties']} ties, "
             f"{s['pbc']['interpolated']} interpolated); KUBC E {s['kubc']['E']:.1f} nu {s['kubc']['nu']:.4f}")
        rows.append(s)
    cases = [(f"spheres_{f:.2f}", f, (1, 1, 1), False) for f in a.fractions]
    cases.append((f"ellipsoids_2_1.5_1_{a.fractions[-1]:.2f}", a.fractions[-1], (2.0, 1.5, 1.0), False))
    if not a.no_periodic:
        cases += [(f"periodic_spheres_{f:.2f}", f, (1, 1, 1), True) for f in a.fractions]
    for label, f, ratios, periodic in cases:
        try:
            r = case(label, a.size, f, ratios, a.mesh, a.out, periodic=periodic)
        except Exception as e:  # noqa: BLE001  (a case that fails is reported, the others still run)
            line(f"{label}: FAILED: {e}")
            rows.append({"case": label, "error": str(e)})
            continue
        rows.append(r)
        es = ", ".join(f"{bc} {r[bc]['E']:.0f}" for bc in ("uniaxial", "kubc", "pbc") if bc in r)
        line(f"{label}: fraction {r['fraction']:.4f}, {r['elements']:,} elements, E {es}; "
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
        get = lambda bc: f"{r[bc]['E']:.0f}" if bc in r else "-"  # noqa: E731
        ccx = ", ".join(f"{bc} {r['times'][bc]:.0f}" for bc in ("uniaxial", "kubc", "pbc") if bc in r["times"])
        line(f"| {r['case']} | {r['fraction']:.4f} | {r['elements']:,} | {get('uniaxial')} | {get('kubc')} | "
             f"{get('pbc')} | {r['HS_lower']:.0f} | {r['MT']:.0f} | {r['HS_upper']:.0f} | "
             f"{100 * (best / r['MT'] - 1):+.1f} % | {'yes' if inside else 'NO'} | {r['times']['mesh']:.0f} | {ccx} |")


if __name__ == "__main__":
    main()
