#!/usr/bin/env python3
"""Meshing benchmark on the paper's examples through FreeCAD's own FEM path (run with /usr/bin/python3).

    python3 bench/bench_mesh.py [--out DIR] [--runs 5.2:coarse 5.2:default 5.1:coarse ...] [--skip-original]

For each example: the packing (seed 1; read from DIR/paper_5_x.json when it is there), the FEM analysis
(``api.make_fem_analysis``), then
  * the group resolution of FreeCAD's ``GmshTools.update_mesh_data()`` on the analysis, timed alone, and for
    comparison FreeCAD's original search (``fastrefs.originals()``) for the first 100 aggregate references;
  * for each requested setting: the estimate, then FEM's own ``GmshTools(mesh).create_mesh()`` (as the Gmsh
    task panel's Apply runs it), timed, with the element count, the per-phase mesh volume against the CAD
    volume, gamma (min / mean), invalid elements, the repair, and a second run's element count when
    ``--repeat`` is given;
  * the CalculiX input file written by FreeCAD's own writer (material element sets from the mesh groups), timed.
Prints a table at the end and writes DIR/bench_mesh.json.
"""

import argparse
import json
import os
import time

from fcpath import ROOT

import FreeCAD

from freecad.mesopack import api
from bench_geometry import packing
from freecad.mesopack.fem import fastrefs
from freecad.mesopack.fem.analysis import gmsh_mesh_of
from freecad.mesopack.fem.gmshpatch import report


def line(text=""):
    print(text, flush=True)


def bench_refs(an, skip_original):
    from femmesh.gmshtools import GmshTools
    mesh = gmsh_mesh_of(an)
    t = time.perf_counter()
    tools = GmshTools(mesh)
    tools.update_mesh_data()
    dt = time.perf_counter() - t
    n = sum(len(v) for v in tools.group_elements.values())
    out = {"group_resolution_s": dt, "resolved": n}
    line(f"  group resolution (GmshTools.update_mesh_data): {dt:.2f} s for {n} solids")
    if not skip_original:
        find, get = fastrefs.originals()
        fem = mesh.Part if "Part" in mesh.PropertiesList else mesh.Shape
        shape = fem.Shape
        k = min(100, len(shape.Solids) - 1)
        t = time.perf_counter()
        for i in range(2, k + 2):
            find(shape, get(fem, f"Solid{i}"))
        orig = time.perf_counter() - t
        out["original_first_100_s"] = orig
        line(f"  FreeCAD's original search, first {k} aggregates only: {orig:.1f} s "
             f"(it grows with the square of the count)")
    return out


def bench_ccx(an, work):
    from femtools import ccxtools
    solver = [o for o in an.Group if o.isDerivedFrom("Fem::FemSolverObjectPython")]
    t = time.perf_counter()
    fea = ccxtools.FemToolsCcx(an, solver[0] if solver else None)
    fea.update_objects()
    fea.setup_working_dir(work)
    fea.write_inp_file()
    dt = time.perf_counter() - t
    line(f"  CalculiX input written by FreeCAD's writer: {dt:.1f} s ({fea.inp_file_name})")
    return {"write_inp_s": dt, "inp": fea.inp_file_name}


def bench_mesh(an, setting, repeat):
    from femmesh.gmshtools import GmshTools
    mesh = gmsh_mesh_of(an)
    from freecad.mesopack.fem.sizing import apply_size
    s = apply_size(mesh, setting)
    tools = GmshTools(mesh)
    stage = {}
    run = tools.run_gmsh_with_geo

    def timed_run():  # Gmsh's own time, apart from FreeCAD's steps before and after it
        t0 = time.perf_counter()
        try:
            return run()
        finally:
            stage["gmsh_s"] = time.perf_counter() - t0
    tools.run_gmsh_with_geo = timed_run
    t = time.perf_counter()
    err = tools.create_mesh()
    dt = time.perf_counter() - t
    rep = report(mesh)
    res = {"setting": setting, "estimate": s["elements"], "time_s": dt, "elements": mesh.FemMesh.VolumeCount,
           "nodes": mesh.FemMesh.NodeCount, "inverted": rep.get("inverted"), "gamma_min": rep.get("gamma_min"),
           "gamma_mean": rep.get("gamma_mean"), "repair": rep.get("repair"), "phases": rep.get("phases"),
           "gmsh_warnings": (err or "").count("Warning"), "gmsh_s": stage.get("gmsh_s"),
           "check_s": rep.get("check_time")}
    if repeat:
        GmshTools(mesh).create_mesh()
        res["repeat_elements"] = mesh.FemMesh.VolumeCount
        res["repeat_same"] = report(mesh).get("phases") == rep.get("phases")
    ph = ", ".join(f"{k.rsplit('_', 1)[-1]} {v['elements']} el, vol {100 * v.get('volume_error', float('nan')):+.2f} %"
                   for k, v in (rep.get("phases") or {}).items())
    line(f"  {setting}: estimate {s['elements']:,}, FEM create_mesh {dt:.0f} s (Gmsh {res['gmsh_s'] or 0:.0f} s, "
         f"repair and check {res['check_s'] or 0:.0f} s), {res['elements']:,} tetrahedra, "
         f"{res['nodes']:,} nodes, invalid {res['inverted']}, gamma min {res['gamma_min']:.4f} mean "
         f"{res['gamma_mean']:.3f}; {ph}; repair {rep.get('repair')}")
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--runs", nargs="+", default=["5.2:coarse", "5.2:default", "5.1:coarse"])
    ap.add_argument("--skip-original", action="store_true")
    ap.add_argument("--repeat", action="store_true", help="mesh each setting twice (same mesh?)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    results = {}
    by_example = {}
    for run in a.runs:
        ex, setting = run.split(":")
        by_example.setdefault(ex, []).append(setting)
    for ex, settings in by_example.items():
        name = "paper_" + ex.replace(".", "_")
        doc = FreeCAD.newDocument("Bench" + ex.replace(".", ""))
        t = time.perf_counter()
        meso = api.build(doc, packing(name, a.out)[2])
        line(f"[{ex}] {meso.NumberOfAggregates} aggregates, built in {time.perf_counter() - t:.1f} s")
        an = api.make_fem_analysis(meso)
        r = {"aggregates": meso.NumberOfAggregates, "refs": bench_refs(an, a.skip_original), "meshes": []}
        for setting in settings:
            r["meshes"].append(bench_mesh(an, setting, a.repeat))
            try:
                r["meshes"][-1]["ccx"] = bench_ccx(an, os.path.join(a.out, f"ccx_{name}_{setting}"))
            except Exception as e:  # noqa: BLE001
                line(f"  CalculiX writer failed: {e}")
        results[ex] = r
        FreeCAD.closeDocument(doc.Name)
        with open(os.path.join(a.out, "bench_mesh.json"), "w") as f:
            json.dump(results, f, indent=1, default=str)
    line("\n| example | setting | estimate | tetrahedra | time (FEM create_mesh) | of which Gmsh | gamma min / mean | "
         "invalid | aggregate vol. err. | matrix vol. err. | .inp written |")
    line("|---|---|---|---|---|---|---|---|---|---|---|")
    for ex, r in results.items():
        for m in r["meshes"]:
            errs = {k.rsplit("_", 1)[-1]: v.get("volume_error", float("nan")) for k, v in (m["phases"] or {}).items()}
            line(f"| {ex} | {m['setting']} | {m['estimate']:,} | {m['elements']:,} | {m['time_s']:.0f} s | "
                 f"{m.get('gmsh_s') or float('nan'):.0f} s | "
                 f"{m['gamma_min']:.4f} / {m['gamma_mean']:.3f} | {m['inverted']} | "
                 f"{100 * errs.get('Aggregates', float('nan')):+.2f} % | "
                 f"{100 * errs.get('Matrix', float('nan')):+.2f} % | "
                 f"{m.get('ccx', {}).get('write_inp_s', float('nan')):.1f} s |")


if __name__ == "__main__":
    main()
