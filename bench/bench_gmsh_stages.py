#!/usr/bin/env python3
"""Where Gmsh's time goes on the paper's examples, and what MesoPack's .geo settings change (run with
/usr/bin/python3).

    python3 bench/bench_gmsh_stages.py [--out DIR] [--runs 5.2:default 5.1:coarse ...]

For each run: the packing (seed 1, as in bench_mesh.py), the analysis, the size setting, then the input files
written by FreeCAD's own ``GmshTools`` (with MesoPack's .geo changes), and Gmsh run on them as FEM runs it,
stopping after the mesh is saved as .msh:

  * ``freecad``: the .geo with Gmsh's default curve-integration tolerance (``Mesh.LcIntegrationPrecision``
    1e-9), i.e. what FreeCAD writes apart from ``General.NumThreads = 1``;
  * ``mesopack``: the .geo as MesoPack writes it (tolerance ``gmshpatch.LC_INTEGRATION``);
  * ``linear``: as ``mesopack`` but with straight mid-side nodes (``Mesh.SecondOrderLinear = 1``), to show
    what the curved mid-side nodes cost;

with the wall time of each stage from Gmsh's log (1D, 2D, 3D, optimisation, order 2), the total, and the
node and element counts. Then the curves alone (``Mesh 1``) with both tolerances: same node count? largest
node displacement? Writes DIR/bench_gmsh_stages.json.
"""

import argparse
import json
import os
import re
import subprocess
import time

import numpy as np

from fcpath import ROOT

import FreeCAD

from freecad.mesopack import api
from bench_geometry import packing
from freecad.mesopack.fem import gmshpatch
from freecad.mesopack.fem.analysis import gmsh_mesh_of
from freecad.mesopack.fem.sizing import apply_size

STAGES = [("1D", r"Done meshing 1D \(Wall ([\d.e+-]+)s"), ("2D", r"Done meshing 2D \(Wall ([\d.e+-]+)s"),
          ("3D", r"Done meshing 3D \(Wall ([\d.e+-]+)s"), ("optimise", r"Done optimizing mesh \(Wall ([\d.e+-]+)s"),
          ("order 2", r"Done meshing order 2 \(Wall ([\d.e+-]+)s")]


def line(text=""):
    print(text, flush=True)


def write_inputs(an, work):
    from femmesh.gmshtools import GmshTools
    tools = GmshTools(gmsh_mesh_of(an))
    tools.update_mesh_data()
    tools.get_tmp_file_paths(work, True)
    tools.get_gmsh_command()
    tools.write_gmsh_input_files()
    return tools


def variant(geo_text, msh_path, tolerance=None, linear=False, dim=3):
    """The .geo up to MesoPack's .msh save (FreeCAD's .unv save dropped), with the changes asked for."""
    text = geo_text.split("// save")[0] if "// save" in geo_text else geo_text
    text = re.sub(r'Save "[^"]*_mesopack\.msh";', f'Save "{msh_path}";', text)
    if tolerance is not None:
        text = re.sub(r"Mesh\.LcIntegrationPrecision\s*=\s*[^;]+;", f"Mesh.LcIntegrationPrecision = {tolerance:g};",
                      text)
    if linear:
        text = re.sub(r"Mesh\.SecondOrderLinear\s*=\s*\d+;", "Mesh.SecondOrderLinear = 1;", text)
    if dim != 3:
        text = re.sub(r"^Mesh\s+3;", f"Mesh {dim};", text, flags=re.M)
        text = text.replace("Mesh.SaveAll = 0;", "Mesh.SaveAll = 1;")
    return text + "\nExit;\n"


def run_gmsh(tools, text, name):
    geo = os.path.join(os.path.dirname(tools.temp_file_geo), name + ".geo")
    with open(geo, "w") as f:
        f.write(text)
    t = time.perf_counter()
    p = subprocess.run([tools.gmsh_bin, "-", geo], capture_output=True, text=True)
    wall = time.perf_counter() - t
    log = p.stdout + p.stderr
    out = {"total_s": wall, "returncode": p.returncode}
    for key, rx in STAGES:
        m = re.search(rx, log)
        out[key] = float(m.group(1)) if m else None
    return out


def msh_nodes(path):
    with open(path) as f:
        text = f.read()
    body = text.split("$Nodes\n", 1)[1].split("$EndNodes", 1)[0].split("\n")
    n = int(body[0])
    return np.array([[float(x) for x in s.split()[1:4]] for s in body[1:n + 1]])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--runs", nargs="+", default=["5.2:default"])
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    from freecad.mesopack.core.tetmesh import read_msh2_tets
    results = {}
    for run in a.runs:
        ex, setting = run.split(":")
        name = "paper_" + ex.replace(".", "_")
        doc = FreeCAD.newDocument("Stages" + ex.replace(".", ""))
        meso = api.build(doc, packing(name, a.out)[2])
        an = api.make_fem_analysis(meso)
        apply_size(gmsh_mesh_of(an), setting)
        work = os.path.join(a.out, f"gmsh_stages_{name}_{setting}")
        tools = write_inputs(an, work)
        with open(tools.temp_file_geo) as f:
            geo = f.read()
        assert "Mesh.LcIntegrationPrecision" in geo, "MesoPack's .geo change is missing"
        line(f"[{ex} {setting}] {meso.NumberOfAggregates} aggregates; inputs in {work}")
        r = {}
        for key, kw in (("freecad", {"tolerance": 1e-9}), ("mesopack", {}), ("linear", {"linear": True})):
            msh = os.path.join(work, key + ".msh")
            st = run_gmsh(tools, variant(geo, msh, **kw), key)
            _, nodes, tets, _, _ = read_msh2_tets(msh, names=True)
            st["nodes"], st["elements"] = int(len(nodes)), int(len(tets))
            r[key] = st
            stages = ", ".join(f"{k} {st[k]:.1f}" for k, _ in STAGES if st[k] is not None)
            line(f"  {key:9s} Gmsh {st['total_s']:6.1f} s ({stages} s), {st['elements']:,} tetrahedra, "
                 f"{st['nodes']:,} nodes")
        curves = {}
        for key, tol in (("freecad", 1e-9), ("mesopack", gmshpatch.LC_INTEGRATION)):
            msh = os.path.join(work, key + "_1d.msh")
            st = run_gmsh(tools, variant(geo, msh, tolerance=tol, dim=1), key + "_1d")
            curves[key] = (st["1D"], msh_nodes(msh))
        (t9, n9), (t5, n5) = curves["freecad"], curves["mesopack"]
        same = n9.shape == n5.shape
        r["curves"] = {"freecad_1d_s": t9, "mesopack_1d_s": t5, "nodes_freecad": len(n9), "nodes_mesopack": len(n5),
                       "same_count": same, "max_shift_mm": float(np.abs(n9 - n5).max()) if same else None}
        line(f"  curves alone: 1e-9 {t9:.1f} s, {gmshpatch.LC_INTEGRATION:g} {t5:.1f} s; nodes {len(n9):,} / "
             f"{len(n5):,}" + (f", largest shift {r['curves']['max_shift_mm']:.1e} mm" if same else ", DIFFERENT"))
        results[run] = r
        FreeCAD.closeDocument(doc.Name)
        with open(os.path.join(a.out, "bench_gmsh_stages.json"), "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
