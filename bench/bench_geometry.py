#!/usr/bin/env python3
"""Geometry and meshing benchmark (FreeCAD + Part + Gmsh), run with /usr/bin/python3.

    python3 bench/bench_geometry.py [--out DIR] [--skip-cut] [--skip-mesh | --quick] [--cl 8 5] [--examples 5.1 5.2]

Prints, for Example 5.1 (100 mm cube, ~2,000 ellipsoids):
  * the time to build the FEM-ready compound, by stage (inclusion solids, matrix solid, compound);
  * in the same run, one Boolean cut of the box by all the aggregates (one multi-tool cut) and the ratio;
  * isValid() of the matrix restricted to the first 50 voids (B-spline validity checks are slow);
and for Examples 5.1 and 5.2 the Gmsh meshing time, node and element counts and the inverted-element count at
two characteristic lengths. Packings are read from DIR/paper_5_x.json when they exist (``make demo`` writes
them) and packed (seed 1) otherwise.
"""

import argparse
import json
import os
import sys
import time

from fcpath import ROOT

import FreeCAD
import Part

from freecad.mesopack.core import load_mesostructure, load_mix, pack
from freecad.mesopack.geometry import build_geometry, make_box


def packing(name, out):
    path = os.path.join(out, f"{name}.json")
    mix = load_mix(os.path.join(ROOT, "examples", f"{name}.toml"))
    if os.path.exists(path):
        m = load_mesostructure(path)
        if m.extra.get("mix") == mix.to_dict():
            return m, 0.0, path
    t = time.perf_counter()
    res = pack(mix, seed=1)
    dt = time.perf_counter() - t
    os.makedirs(out, exist_ok=True)
    res.meso.save(path)
    return res.meso, dt, path


def line(text=""):
    print(text, flush=True)


def bench_build(meso, label, cut=True):
    t = time.perf_counter()
    geo = build_geometry(meso)
    total = time.perf_counter() - t
    tm = geo.timings
    va = sum(a.Volume for a in geo.aggregates)
    vm = geo.matrix.Volume
    line(f"[{label}] {len(meso)} inclusions -> {len(geo.aggregates)} aggregate solids "
         f"({int(geo.trimmed.sum())} trimmed), {tm['distinct_shapes']} distinct shapes")
    line(f"[{label}] FEM-ready compound: {total:.2f} s  (inclusion solids {tm['inclusions']:.2f} s, trim "
         f"{tm['trim']:.2f} s, matrix and FEM compound {tm['matrix']:.2f} s)")
    line(f"[{label}] volume balance (matrix + aggregates) / box - 1 = {(vm + va) / geo.box.Volume - 1:.2e}")
    result = {"build_s": total, "timings": tm, "n": len(geo.aggregates)}
    if cut:
        box = make_box(meso.origin, meso.size)
        t = time.perf_counter()
        cut_shape = box.cut(Part.makeCompound(geo.aggregates))
        tc = time.perf_counter() - t
        line(f"[{label}] one Boolean cut of the box by all {len(geo.aggregates)} aggregates: {tc:.1f} s "
             f"(volume {cut_shape.Volume:.1f} vs matrix {vm:.1f}) -> MesoPack is {tc / total:.0f}x faster")
        result.update(cut_s=tc, speedup=tc / total)
    nv = min(50, len(geo.aggregates))
    sub = Part.makeSolid(Part.makeCompound([geo.box.Shells[0]] + [a.Shells[0].reversed()
                                                                   for a in geo.aggregates[:nv]
                                                                   if len(a.Shells) == 1]))
    t = time.perf_counter()
    ok = sub.isValid()
    line(f"[{label}] isValid() of a matrix with {nv} voids: {ok} in {time.perf_counter() - t:.1f} s")
    return geo, result


def bench_mesh(path, name, cl, workdir):
    from freecad.mesopack import api
    from freecad.mesopack.fem.gmsh import mesh
    doc = FreeCAD.newDocument("Bench")
    try:
        meso = api.build(doc, path, name="M")
        an = api.make_fem_analysis(meso, characteristic_length=cl, order="1st")
        res = mesh(an, working_dir=os.path.join(workdir, f"{name}_cl{cl:g}"))
        q = res["quality"]
        line(f"[{name}] Gmsh cl={cl:g} mm: {res['time']:.1f} s, {res['nodes']} nodes, {res['volumes']} tetrahedra "
             f"(matrix {res['groups'].get('Matrix', 0)}, aggregates {res['groups'].get('Aggregates', 0)}), "
             f"inverted {q['inverted']}, negative Jacobians in log {res['gmsh']['negative_jacobians']}, "
             f"shared interface nodes {q['shared_nodes'].get('Aggregates|Matrix', 0)}")
        return {"time_s": res["time"], "nodes": res["nodes"], "elements": res["volumes"],
                "inverted": q["inverted"], "groups": res["groups"]}
    except Exception as e:  # noqa: BLE001
        line(f"[{name}] Gmsh cl={cl:g} mm FAILED: {e}")
        return {"error": str(e)}
    finally:
        FreeCAD.closeDocument(doc.Name)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "out"))
    ap.add_argument("--skip-cut", action="store_true")
    ap.add_argument("--skip-mesh", action="store_true")
    ap.add_argument("--quick", action="store_true", help="no Gmsh meshing (bench/run_all.py --quick)")
    ap.add_argument("--cl", type=float, nargs="+", default=[8.0, 5.0])
    ap.add_argument("--examples", nargs="+", default=["5.1", "5.2"])
    a = ap.parse_args(argv)
    if a.quick:
        a.skip_mesh = True
    line(f"FreeCAD {'.'.join(FreeCAD.Version()[:3])}, OCCT {Part.OCC_VERSION}, {os.cpu_count()} cores")
    report = {}
    paths = {}
    for ex in a.examples:
        name = "paper_" + ex.replace(".", "_")
        meso, tp, paths[name] = packing(name, a.out)
        if tp:
            line(f"[{name}] packed in {tp:.1f} s")
        _, report[name] = bench_build(meso, name, cut=(not a.skip_cut and ex == "5.1"))
    if not a.skip_mesh:
        for ex in a.examples:
            name = "paper_" + ex.replace(".", "_")
            report[name]["mesh"] = {}
            for cl in a.cl:
                report[name]["mesh"][str(cl)] = bench_mesh(paths[name], name, cl, os.path.join(a.out, "gmsh"))
    with open(os.path.join(a.out, "bench_geometry.json"), "w") as f:
        json.dump(report, f, indent=1, default=str)
    line(f"figures saved to {os.path.join(a.out, 'bench_geometry.json')}")
    r = report.get("paper_5_1", {})
    ok = r.get("build_s", 0) < 5.0 and (a.skip_cut or r.get("speedup", 0) >= 20)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
