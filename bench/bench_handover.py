#!/usr/bin/env python3
"""The FEM hand-over as a user runs it, on the FreeCAD this runs in (0.20, 1.0 or 1.1), with times:

    python3 bench/bench_handover.py [--mix examples/paper_5_2.toml] [--cube MM] [--mesh coarse] [--bc kubc]
                                    [--no-macro] [--out DIR]
    tools/fc1run.sh /var/cache/mesopack/forky python3 bench/bench_handover.py      # FreeCAD 1.1

``api.generate`` (pack and build) -> ``api.make_fem_analysis(meso, size=...)`` -> FEM's own
``GmshTools(mesh).create_mesh()`` (as the Gmsh task panel's Apply and scripts run it) -> ``api.solve_elastic(meso,
bc=...)`` on that mesh (CalculiX, with its FEM result objects), the document saved, then the headless macro
(``examples/macro_paper_5_1.FCMacro`` with ``MESOPACK_MIX`` = the mix, in a fresh ``freecadcmd`` through
``tests/fc_run.py``). ``--cube`` replaces the specimen by a cube of that edge (mm). Prints the FreeCAD version,
the load average, and per stage its time; writes DIR/bench_handover_<version>.json.
"""

import argparse
import json
import os
import subprocess
import sys
import time

from fcpath import ROOT

import FreeCAD

from freecad.mesopack import api
from freecad.mesopack.fem.analysis import gmsh_mesh_of
from freecad.mesopack.fem.gmshpatch import report


def line(text=""):
    print(text, flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mix", default=os.path.join(ROOT, "examples", "paper_5_2.toml"))
    ap.add_argument("--cube", type=float, default=None, help="specimen: a cube of this edge (mm)")
    ap.add_argument("--mesh", default="coarse", choices=("coarse", "default", "fine"))
    ap.add_argument("--bc", default="kubc", choices=("uniaxial", "kubc", "pbc"))
    ap.add_argument("--no-macro", action="store_true")
    ap.add_argument("--out", default=os.path.join(ROOT, "out"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    version = ".".join(FreeCAD.Version()[:3])
    line(f"FreeCAD {version}, Python {sys.version.split()[0]}; load average {os.getloadavg()[0]:.2f} at start")
    mix = api.load_mix(a.mix)
    if a.cube:
        mix = mix.replace(size=[a.cube] * 3)
    out = {"freecad": version, "mix": os.path.relpath(a.mix, ROOT), "cube": a.cube, "mesh": a.mesh, "bc": a.bc,
           "load_start": os.getloadavg()[0], "times": {}}
    t_ = out["times"]
    doc = FreeCAD.newDocument("Handover")
    try:
        t = time.perf_counter()
        meso = api.generate(doc, mix)
        t_["generate"] = time.perf_counter() - t
        out["aggregates"] = int(meso.NumberOfAggregates)
        line(f"  api.generate: {out['aggregates']} aggregates, fraction {meso.AchievedFraction:.4f}: "
             f"{t_['generate']:.1f} s")
        t = time.perf_counter()
        an = api.make_fem_analysis(meso, size=a.mesh)
        t_["make_fem_analysis"] = time.perf_counter() - t
        mesh = gmsh_mesh_of(an)
        line(f"  api.make_fem_analysis(size={a.mesh!r}): {mesh.TypeId}, estimate {mesh.MesoPackEstimate} "
             f"tetrahedra: {t_['make_fem_analysis']:.2f} s")
        from femmesh.gmshtools import GmshTools
        t = time.perf_counter()
        GmshTools(mesh).create_mesh()
        t_["create_mesh"] = time.perf_counter() - t
        rep = report(mesh)
        out["elements"], out["nodes"] = mesh.FemMesh.VolumeCount, mesh.FemMesh.NodeCount
        out["inverted"], out["gamma_min"] = rep.get("inverted"), rep.get("gamma_min")
        out["phases"] = {k: {"elements": v.get("elements"), "volume_error": v.get("volume_error")}
                         for k, v in (rep.get("phases") or {}).items()}
        line(f"  GmshTools(mesh).create_mesh(): {out['elements']} tetrahedra, {out['nodes']} nodes, "
             f"{out['inverted']} invalid, gamma_min {out['gamma_min']}: {t_['create_mesh']:.1f} s")
        if not out["elements"] or rep.get("inverted"):
            raise SystemExit("FEM's create_mesh gave no valid mesh")
        t = time.perf_counter()
        r = api.solve_elastic(meso, bc=a.bc, work_dir=os.path.join(a.out, f"handover_ccx_{version}"))
        t_["solve_elastic"] = time.perf_counter() - t
        out["E"], out["nu"], out["fraction"] = r["E"], r["nu"], r["fraction"]
        out["solve_times"] = r.get("times")
        line(f"  api.solve_elastic(bc={a.bc!r}): E = {r['E']:.0f} MPa, nu = {r['nu']:.4f}, aggregate fraction "
             f"{r['fraction']:.4f}: {t_['solve_elastic']:.1f} s")
        st = r.get("times") or {}
        out["result_objects"] = len(r.get("results") or [])
        line(f"    of which CalculiX {st.get('ccx', 0):.1f} s, FEM result objects ({out['result_objects']}) "
             f"{st.get('results', 0):.1f} s (result mesh {st.get('result_mesh', 0):.1f} s)")
        path = os.path.join(a.out, f"handover_{version}.FCStd")
        t = time.perf_counter()
        doc.saveAs(path)
        t_["save"] = time.perf_counter() - t
        out["document_mb"] = os.path.getsize(path) / 1e6
        line(f"  document saved with mesh and results: {out['document_mb']:.1f} MB: {t_['save']:.1f} s")
    finally:
        FreeCAD.closeDocument(doc.Name)
    if not a.no_macro:
        mix_path = os.path.join(a.out, "handover_mix.toml")
        from freecad.mesopack.core.mix import save_mix_toml
        save_mix_toml(mix.to_dict(), mix_path)
        env = dict(os.environ, MESOPACK_OUT=os.path.join(a.out, f"handover_macro_{version}"), MESOPACK_MIX=mix_path,
                   MESOPACK_SIZE=a.mesh)
        t = time.perf_counter()
        p = subprocess.run([sys.executable, os.path.join(ROOT, "tests", "fc_run.py"),
                            os.path.join(ROOT, "examples", "macro_paper_5_1.FCMacro")], env=env,
                           capture_output=True, text=True)
        t_["macro"] = time.perf_counter() - t
        out["macro_ok"] = p.returncode == 0
        line(f"  headless macro (fresh freecadcmd, MESOPACK_MIX = the mix): "
             f"{'ok' if p.returncode == 0 else 'FAILED'}: {t_['macro']:.1f} s")
        if p.returncode:
            line(p.stdout[-2000:] + p.stderr[-2000:])
    out["load_end"] = os.getloadavg()[0]
    line(f"load average {out['load_end']:.2f} at the end")
    path = os.path.join(a.out, f"bench_handover_{version}.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    line(f"written: {path}")
    return 0 if out.get("macro_ok", True) else 1


if __name__ == "__main__":
    sys.exit(main())
