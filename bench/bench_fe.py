#!/usr/bin/env python3
"""MesoPack's own elastic solver (freecad.mesopack.fe) against CalculiX on the same meshes, with times and memory:

    python3 bench/bench_fe.py [--lengths 15,8] [--bc kubc] [--engines all] [--no-ccx] [--order 2nd] [--processes 1,2]
    python3 bench/bench_fe.py --rve [--bc pbc] [--lengths auto] [--ccx-solver SPOOLES]   # the 30 mm periodic RVE

A lattice specimen (2 x 2 x 2 ellipsoids in a 100 mm cube, tests/app/lattice.py; periodic for ``--bc pbc``) or,
with ``--rve``, a 30 mm periodic RVE of spheres 5-10 mm at 0.30 (packed by the core, seed 1) is meshed with
FreeCAD's Gmsh at each characteristic length (mm; "auto": the coarse size model's); then every engine solves it
in a fresh process
(so that its peak memory, ``ru_maxrss``, is its own), and CalculiX (``fem.elastic.solve``, SPOOLES) for
comparison. Prints per mesh and engine: unknowns, the stage times, the peak memory, the relative difference of C
(or E) from CalculiX, and the load average beside each. Materials: mortar 25000 / 0.2, aggregates 70000 / 0.2.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
MATERIALS = {"matrix": (25000.0, 0.2), "aggregates": (70000.0, 0.2)}


def line(text=""):
    print(text, flush=True)


def _load(path):
    import numpy as np
    with np.load(path) as z:
        a = {k: z[k] for k in ("tags", "nodes", "tets", "phys")}
        a["names"] = {int(k): v for k, v in json.loads(str(z["names"])).items()}
        return a, z["origin"], z["size"]


def _materials(names):
    return {v: MATERIALS["aggregates" if "ggregate" in v else "matrix"] for v in names.values()}


def child(path, engine, bc, ccx_solver="auto", processes="1"):
    """Solve one mesh with one engine ("ccx" = CalculiX) and print the result as one JSON line."""
    sys.path.insert(0, os.path.dirname(HERE))
    a, o, L = _load(path)
    t = time.perf_counter()
    if engine == "ccx":
        from freecad.mesopack.fem.elastic import solve
        r = solve(a, _materials(a["names"]), o, L, bc=bc, phase_averages=True, solver=ccx_solver)
        extra = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    elif int(processes) > 1:  # under MPI: the child's processes (their peak memory each, the largest)
        from freecad.mesopack.fe import worker
        r = worker.solve(a, _materials(a["names"]), o, L, bc=bc, engine=engine, processes=int(processes))
        extra = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    else:
        from freecad.mesopack import fe
        r = fe.solve(a, _materials(a["names"]), o, L, bc=bc, engine=engine)
        extra = 0.0
    wall = time.perf_counter() - t
    out = {"engine": r.get("engine", "ccx"), "solver": r["solver"], "unknowns": r.get("unknowns"), "wall": wall,
           "processes": int(r.get("processes", 1)),
           "times": r["times"], "E": r["E"], "nu": r["nu"], "C": r["C"], "info": r.get("solver_info", {}),
           "estimate_mb": r.get("memory_estimate_mb"),
           "peak_mb": max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, extra),
           "load": os.getloadavg()[0]}
    print("RESULT " + json.dumps(out), flush=True)


def mesh(length, bc, order, folder, specimen="lattice"):
    """Mesh the specimen with FreeCAD in a fresh process (so that this one stays small: a child inherits its
    parent's ``ru_maxrss`` as a floor); the arrays go to an .npz file. Returns (path, mesh time, nodes,
    elements)."""
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--mesh-child", str(length), bc, order, folder,
                        specimen], capture_output=True, text=True, timeout=3600)
    for ln in p.stdout.splitlines():
        if ln.startswith("MESH "):
            path, t, nn, ne = json.loads(ln[5:])
            return path, t, nn, ne
    raise SystemExit(f"meshing failed: {(p.stderr.strip().splitlines() or ['no output'])[-1]}")


def rve(size=30.0, fraction=0.30, seed=1):
    """The issue's RVE: spheres 5-10 mm (classes every 1 mm, Fuller) at ``fraction`` in a periodic cube."""
    from freecad.mesopack.core import pack
    res = pack({"specimen": {"size": [size] * 3, "boundary": "periodic"},
                "packing": {"volume_fraction": fraction, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
                "grading": {"type": "fuller", "dmax": 10.0, "size_range": [5.0, 10.0], "class_step": 1.0},
                "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}, strict=True)
    return res.meso


def mesh_child(length, bc, order, folder, specimen="lattice"):
    """Mesh the specimen with FreeCAD; print the .npz file, the mesh time and the sizes as one line."""
    length = None if length == "auto" else float(length)
    from fcpath import ROOT
    sys.path.insert(0, os.path.join(ROOT, "tests", "app"))
    import FreeCAD
    import numpy as np
    from lattice import lattice

    from freecad.mesopack import api
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    from freecad.mesopack.fem.gmshpatch import mesh_arrays
    doc = FreeCAD.newDocument("BenchFE")
    try:
        if specimen == "rve":
            m = rve()
        else:
            m = lattice(2, boundary="periodic", shift=0.5, seed=12) if bc == "pbc" else lattice(2, seed=5)
        spec = os.path.join(folder, "lattice.json")
        m.save(spec)
        meso = api.build(doc, spec)
        an = api.make_fem_analysis(meso, size="coarse", characteristic_length=length, order=order)
        t = time.perf_counter()
        api.mesh(an)
        t = time.perf_counter() - t
        a = mesh_arrays(gmsh_mesh_of(an))
        path = os.path.join(folder, f"mesh_{specimen}_{length or 0:g}.npz")
        np.savez(path, tags=a["tags"], nodes=a["nodes"], tets=a["tets"], phys=a["phys"], names=json.dumps(a["names"]),
                 origin=m.origin, size=m.size)
        print("MESH " + json.dumps([path, t, len(a["nodes"]), len(a["tets"])]), flush=True)
    finally:
        FreeCAD.closeDocument(doc.Name)


def run(path, engine, bc, timeout, ccx_solver="auto", processes=1):
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", path, engine, bc, ccx_solver,
                        str(processes)],
                       capture_output=True,
                       text=True, timeout=timeout)
    for ln in p.stdout.splitlines():
        if ln.startswith("RESULT "):
            return json.loads(ln[7:])
    err = (p.stderr.strip().splitlines() or ["no output"])[-1]
    return {"engine": engine, "error": err[:200], "load": os.getloadavg()[0]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default="15,8", help="characteristic lengths (mm), comma-separated")
    ap.add_argument("--bc", default="kubc", choices=("uniaxial", "kubc", "pbc"))
    ap.add_argument("--order", default=None, choices=("1st", "2nd"), help="default: 2nd, 1st for the lattice with pbc")
    ap.add_argument("--engines", default="all", help="comma-separated engines (fe.ENGINES, 'auto'), or 'all'")
    ap.add_argument("--skip-direct-above", type=int, default=40_000,
                    help="no scipy-direct (SuperLU) above this many unknowns (minutes)")
    ap.add_argument("--no-ccx", action="store_true")
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--ccx-solver", default="auto", choices=("auto", "SPOOLES", "ITERATIVE CHOLESKY"),
                    help="CalculiX's solver (auto: SPOOLES up to 200,000 unknowns, its iterative solver above, which "
                         "stops at about 1e-4 of C: SPOOLES for the 1e-6 comparison)")
    ap.add_argument("--processes", default="1", help="MPI processes of the PETSc engines, comma-separated "
                    "(each engine with each count: '1,2')")
    ap.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    ap.add_argument("--rve", action="store_true", help="the 30 mm periodic RVE of spheres at 0.30 (else the lattice)")
    ap.add_argument("--mesh-child", nargs=5, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(*a.child)
    if a.mesh_child:
        sys.path.insert(0, HERE)
        return mesh_child(*a.mesh_child)
    sys.path.insert(0, HERE)
    from fcpath import ROOT  # noqa: F401 - puts this checkout and FreeCAD on sys.path
    import numpy as np

    from freecad.mesopack import fe
    order = a.order or ("2nd" if a.rve or a.bc != "pbc" else "1st")
    engines = fe.available() if a.engines == "all" else a.engines.split(",")
    line(f"bench_fe: bc {a.bc}, {order} order, engines {', '.join(engines)}; load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory(prefix="bench_fe_") as folder:
        specimen = "rve" if a.rve else "lattice"
        for length in [v if v == "auto" else float(v) for v in a.lengths.split(",")]:
            path, tm, nn, ne = mesh(length, a.bc, order, folder, specimen)
            h = "the coarse size model's" if length == "auto" else f"{length:g} mm"
            line(f"\n{specimen} mesh, h = {h}: {nn:,} nodes, {ne:,} elements ({tm:.1f} s)")
            line(f"  {'engine':<28} {'unknowns':>9} {'assembly':>9} {'setup':>8} {'solve':>8} {'results':>8} "
                 f"{'total':>8} {'peak MB':>8} {'est MB':>7} {'':>8} {'load':>5}")
            rows = []
            counts = [int(v) for v in a.processes.split(",")]
            todo = [(e, c) for e in engines for c in (counts if e.startswith("petsc") else [1])] + \
                ([] if a.no_ccx else [("ccx", 1)])
            for eng, procs in todo:
                if eng == "scipy-direct" and 3 * nn > a.skip_direct_above:
                    line(f"  {eng:<28} skipped (more than {a.skip_direct_above:,} unknowns)")
                    continue
                r = run(path, eng, a.bc, a.timeout, a.ccx_solver, procs)
                rows.append(r)
                if "error" in r:
                    line(f"  {eng:<28} failed: {r['error']}  (load {r['load']:.2f})")
                    continue
                t = r["times"]
                if eng == "ccx":
                    # CalculiX: "assembly" = writing the input, "solve" = CalculiX's run, "results" = reading them
                    line(f"  {'ccx (' + r['solver'] + ')':<28} {3 * nn:>9,} {t.get('write_input', 0):>9.2f} "
                         f"{'':>8} {t['ccx']:>8.2f} {r['wall'] - t['ccx'] - t.get('write_input', 0):>8.2f} "
                         f"{r['wall']:>8.2f} {r['peak_mb']:>8.0f} {'':>7} {'':>8} {r['load']:>5.2f}")
                    continue
                name = r["solver"] + (f" x{procs}" if procs > 1 else "")
                line(f"  {name:<28} {r['unknowns']:>9,} {t['assembly']:>9.2f} {t['setup']:>8.2f} "
                     f"{t['solve']:>8.2f} {t['results']:>8.2f} {r['wall']:>8.2f} {r['peak_mb']:>8.0f} "
                     f"{r['estimate_mb']:>7.0f} {'':>8} {r['load']:>5.2f}")
            ref = next((r for r in rows if r.get("engine") == "ccx" and "error" not in r), None)
            what = "CalculiX"
            if ref is None:  # no CalculiX: against the first engine that solved
                ref = next((r for r in rows if "error" not in r), None)
                what = ref["solver"] if ref is not None else ""
            if ref is not None:
                for r in rows:
                    if "error" in r or r is ref:
                        continue
                    if ref["C"]:
                        C, C0 = np.array(r["C"]), np.array(ref["C"])
                        d = float(np.abs(C - C0).max() / np.abs(C0).max())
                    else:
                        d = abs(r["E"] / ref["E"] - 1)
                    line(f"  {r['solver'] + (' x%d' % r['processes'] if r.get('processes', 1) > 1 else ''):<28} "
                         f"differs from {what} by {d:.1e} "
                         f"({'C, relative to its largest entry' if ref['C'] else 'E'}); "
                         f"{ref['wall'] / r['wall']:.1f} x faster; iterations {r['info'].get('iterations', '-')}")


if __name__ == "__main__":
    sys.exit(main())
