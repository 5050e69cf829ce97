"""The elastic solve (:func:`.static.solve`) in a process of its own.

PETSc (petsc4py) and scipy's sparse products hold Python's interpreter lock while they work: a MUMPS factorisation
or a multigrid solve of a few hundred thousand unknowns in a worker thread stops FreeCAD's window for minutes
(measured: 35 s without one event for a GAMG set-up and one load case of 389,181 unknowns). :func:`solve` runs
the solve in a child Python instead, as CalculiX runs in a child: the calling thread only reads the child's
progress lines and polls ``cancel`` (a cancel kills the child at once). The mesh arrays go to the child, and the
result comes back, as pickle files in a temporary folder.

The child is this file run by a plain Python of the caller's installation (FreeCAD's ``sys.executable`` is
FreeCAD itself; see :func:`python`): ``python3 worker.py JOB RESULT``; it prints ``MESOPACK_PROGRESS <done>
<message>`` lines.
"""

from __future__ import annotations

import os
import sys

__all__ = ["solve", "python", "PROGRESS"]

PROGRESS = "MESOPACK_PROGRESS "
#: seconds between two polls of ``cancel`` while the child works
POLL = 0.1


_PYTHON = []


def python():
    """A plain Python interpreter of this Python's installation (``sys.executable`` when it is one; else the
    ``pythonX.Y`` of ``sys.base_exec_prefix``, else of PATH), checked to have this Python's version and numpy
    (the result comes back pickled; a PATH may hold another Python first, e.g. pyenv's), or None."""
    if _PYTHON:
        return _PYTHON[0]
    import shutil
    import subprocess

    import numpy
    v = sys.version_info
    name = f"python{v.major}.{v.minor}"
    exe = sys.executable or ""
    candidates = [exe] if os.path.basename(exe).startswith("python") else []
    for prefix in (sys.base_exec_prefix, sys.exec_prefix):
        candidates += [os.path.join(prefix, "bin", name), os.path.join(prefix, "python.exe")]
    candidates += [shutil.which(name), shutil.which("python3")]
    want = f"{(v.major, v.minor)} {numpy.__version__}"
    found = None
    for p in dict.fromkeys(c for c in candidates if c):
        if not (os.path.isfile(p) and os.access(p, os.X_OK)):
            continue
        try:
            out = subprocess.run([p, "-c", "import sys, numpy; print(sys.version_info[:2], numpy.__version__)"],
                                 capture_output=True, text=True, timeout=60).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            continue
        if out == want:
            found = p
            break
    _PYTHON.append(found)
    return found


def mpirun():
    """The MPI launcher (``mpirun``, else ``mpiexec``) on PATH, or None."""
    import shutil
    return shutil.which("mpirun") or shutil.which("mpiexec")


def solve(arrays, materials, origin, size, progress=None, cancel=None, processes=1, **kw):
    """:func:`.static.solve` (same arguments, same result) in a child process; raises :class:`.static.FEError`
    as it does ("cancelled" on cancel, the child's last error line when it fails, a clear line when it was
    killed, e.g. by the system running out of memory). Without a plain Python to run the child: in this
    process.

    ``processes`` > 1: the child runs under MPI (``mpirun -n processes``): every process assembles the system, the
    PETSc engines solve it together (each process its block of rows; :func:`.engines.comm`), the first process
    writes the result. Needs petsc4py and an MPI launcher; on a cluster, run the same child with the cluster's
    launcher (``mpirun -n 64 --hostfile hosts python3 .../fe/worker.py JOB RESULT``)."""
    import pickle
    import queue
    import subprocess
    import tempfile
    import threading

    from .static import FEError
    from .static import solve as solve_here
    exe = python()
    processes = int(processes or 1)
    if exe is None:
        if processes > 1:
            raise FEError("no plain Python found to run the MPI processes in")
        return solve_here(arrays, materials, origin, size, progress=progress, cancel=cancel, **kw)
    cmd = [exe, os.path.abspath(__file__)]
    env = None
    if processes > 1:
        launcher = mpirun()
        if launcher is None:
            raise FEError("MPI: no mpirun or mpiexec on PATH (Debian: openmpi-bin)")
        cmd = [launcher, "-n", str(processes)] + cmd
        env = dict(os.environ, OMPI_MCA_rmaps_base_oversubscribe="1")
        if hasattr(os, "geteuid") and os.geteuid() == 0:  # Open MPI refuses root without these
            env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    keep = ("tags", "nodes", "tets", "phys", "names")
    with tempfile.TemporaryDirectory(prefix="mesopack_fe_") as folder:
        job, out, err = (os.path.join(folder, n) for n in ("job.pkl", "result.pkl", "stderr.txt"))
        with open(job, "wb") as f:
            pickle.dump({"arrays": {k: arrays[k] for k in keep}, "materials": materials, "origin": origin,
                         "size": size, "kw": kw}, f, protocol=pickle.HIGHEST_PROTOCOL)
        with open(err, "w") as ferr:
            p = subprocess.Popen(cmd + [job, out], stdout=subprocess.PIPE, stderr=ferr, stdin=subprocess.DEVNULL,
                                 text=True, bufsize=1, env=env)
        lines = queue.Queue()

        def read():
            for ln in p.stdout:
                lines.put(ln)
            lines.put(None)
        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            while True:
                if cancel is not None and cancel():
                    raise FEError("cancelled")
                try:
                    ln = lines.get(timeout=POLL)
                except queue.Empty:
                    continue
                if ln is None:
                    break
                if ln.startswith(PROGRESS) and progress is not None:
                    done, _, message = ln[len(PROGRESS):].rstrip("\n").partition(" ")
                    progress(float(done), message)
            code = p.wait()
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
            p.stdout.close()
        if os.path.isfile(out):
            with open(out, "rb") as f:
                payload = pickle.load(f)
            if "error" in payload:
                raise FEError(payload["error"])
            return payload["result"]
        with open(err, errors="replace") as f:
            tail = [ln.strip() for ln in f if ln.strip()]
        if code < 0:
            raise FEError(f"the solver process was killed (signal {-code}"
                          + (", out of memory?" if -code == 9 else "") + "): use a coarser mesh or an iterative "
                          "engine (engine='petsc-gamg' or 'scipy-cg')")
        raise FEError(f"the solver process failed (exit {code}): {tail[-1] if tail else 'no message'}")


def _child(job, out):
    """The child: solve the job, write the result (or the FEError's line) to ``out``."""
    import pickle
    with open(job, "rb") as f:
        d = pickle.load(f)
    from freecad.mesopack.fe.static import FEError
    from freecad.mesopack.fe.static import solve as solve_here
    rank = 0
    for key in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):  # under MPI: only the first process speaks
        if os.environ.get(key, "").isdigit():
            rank = int(os.environ[key])
            break

    def progress(done, message):
        if rank == 0:
            print(f"{PROGRESS}{float(done):.6f} {message}", flush=True)
    try:
        res = solve_here(d["arrays"], d["materials"], d["origin"], d["size"], progress=progress, **d["kw"])
        if rank == 0:
            from freecad.mesopack.fe import engines
            P = engines.petsc() if res["engine"].startswith("petsc") else None
            res["processes"] = int(P.COMM_WORLD.getSize()) if P is not None else 1
        payload = {"result": res}
    except FEError as e:
        payload = {"error": str(e)}
    if rank != 0:
        return
    with open(out + ".part", "wb") as f:
        pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(out + ".part", out)


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(here))))  # the folder holding freecad/
    _child(*sys.argv[1:3])
