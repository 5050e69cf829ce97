"""Run every benchmark: /usr/bin/python3 bench/run_all.py [--quick]. FreeCAD ones run under freecadcmd."""

import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def run(cmd):
    print(f"\n$ {' '.join(cmd)}", flush=True)
    return subprocess.call(cmd, cwd=ROOT, env=dict(os.environ, PYTHONPATH=ROOT))


def main():
    quick = [a for a in sys.argv[1:] if a == "--quick"]
    rc = run([sys.executable, os.path.join(HERE, "bench_overlap.py")])
    rc |= run([sys.executable, os.path.join(HERE, "bench_packing.py"), *quick])
    # compaction (issue 11): the new packer beside main's, on the needle/plate, Fuller 0.60 and Bolomey mixes
    rc |= run([sys.executable, os.path.join(HERE, "bench_compaction.py"), *quick,
               *([] if quick else ["--highest"])])
    # "reached" (every inclusion placed) against the old 0.005 rule, and the bulk fraction (issue 24)
    rc |= run([sys.executable, os.path.join(HERE, "bench_reached.py"), *quick])
    rc |= run([sys.executable, os.path.join(HERE, "bench_walls.py"), *quick])
    geo = os.path.join(HERE, "bench_geometry.py")
    if os.path.exists(geo):
        rc |= run([sys.executable, geo, *quick])
    if not quick:  # FEM: meshing the paper's examples through FEM's own path (~20 min), elastic validation,
        # mix -> modulus for Ex. 5.2 in a 50 mm cube, mesh convergence, the RVE-size study on Dask
        rc |= run([sys.executable, os.path.join(HERE, "bench_mesh.py")])
        rc |= run([sys.executable, os.path.join(HERE, "bench_elastic.py")])
        rc |= run([sys.executable, os.path.join(HERE, "bench_elastic.py"), "--ex52"])
        rc |= run([sys.executable, os.path.join(HERE, "bench_elastic.py"), "--convergence", "--fractions", "0.3",
                   "--size", "20"])
        rc |= run([sys.executable, os.path.join(HERE, "bench_rve.py")])
        # the trim of periodic RVEs (issue 23: 10 seeds at 0.40 and 0.50, about 20 min)
        rc |= run([sys.executable, os.path.join(HERE, "bench_trim.py")])
    return rc


if __name__ == "__main__":
    sys.exit(main())
