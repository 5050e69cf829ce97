"""Ensembles of independent runs (seeds, specimen sizes, fractions) on Dask, each run a fresh ``freecadcmd``.

    from freecad.mesopack import study
    tasks = study.tasks("mix.toml", sizes=[20, 30, 40], seeds=[1, 2, 3], bc="kubc",
                        mesh="coarse", order="1st",
                        materials={"mortar": {"E": 25000, "nu": 0.2}, "aggregate": {"E": 70000, "nu": 0.2}})
    results = study.run(tasks)                         # a LocalCluster, one worker per core
    results = study.run(tasks, scheduler="tcp://head:8786")   # a running Dask cluster
    rows = study.table(results, by=("size",))          # n, mean, sample std and CV of E, nu, fraction
    print(study.format_table(rows))
    study.save("out/study.json", results)              # results + table; study.load(path) reads the results

Command line: ``python3 -m freecad.mesopack study MIX --sizes 20 30 40 --seeds 1 2 3 -o results.json``.

This module needs neither FreeCAD nor Dask to be imported: the client only builds task dicts and starts
processes; ``dask.distributed`` (Debian: ``python3-distributed``) is imported by :func:`run`, FreeCAD only by
:func:`task_main`, which runs inside each task's ``freecadcmd``.

**Tasks** (:func:`tasks`): the cartesian product sizes x fractions x seeds of a mix (TOML path, mix dict or
``Mix``), each a JSON-able dict: ``id`` (also the task's folder name, e.g. ``003_L30_f0.25_s1``), ``index``,
``size`` (the cube edge in mm, or [Lx, Ly, Lz] for a box that is not a cube), ``fraction`` (target volume
fraction), ``seed``, ``bc`` (list of boundary conditions solved on the same mesh: "uniaxial", "kubc", "pbc"),
``mesh`` ({"size": "coarse"|"default"|"fine"|dict, "order", "characteristic_length", "curvature"}),
``materials`` ({"mortar": {"E", "nu"}, "aggregate": {"E", "nu"}} or None for the analysis' default cards),
``strict`` (a packing short of its target fraction fails the task) and ``mix`` (the task's complete, validated
mix dict: size, fraction and seed already set). Every task's mix is validated before anything runs
(``MixError`` naming the task).

**Running** (:func:`run`): every task is one Dask task that runs one fresh ``freecadcmd`` (a subprocess with a
timeout; on timeout its whole process group, Gmsh and CalculiX included, is killed) on a short script that
calls :func:`task_main`: ``api.generate`` (pack and build), ``api.make_fem_analysis`` + ``api.mesh`` (Gmsh), and
``api.solve_elastic`` for each boundary condition (CalculiX). The task folder ``out_dir/<id>/`` holds
``task.json``, ``freecadcmd.log``, ``result.json`` and per boundary condition ``ccx_<bc>/elastic_<bc>.json``
(CalculiX's own files and the temporary mesh files are removed after a success unless ``keep_files``).
Each ``freecadcmd`` gets a private FreeCAD user folder (a copy of your ``user.cfg``/``system.cfg``: the same
preferences, but parallel processes never rewrite the same configuration file at exit) and ``TMPDIR`` in the
task folder. A failed task (an exception in FreeCAD, a crash, a timeout, a lost worker) gives a result with
``ok = False`` and ``error`` (one line; ``traceback`` and the log's tail when there are any); the other tasks
go on. ``out_dir/results.json`` is rewritten after every finished task. When ``run`` itself is interrupted
(Ctrl-C, an exception in ``progress``), the ``freecadcmd`` process groups of this machine's unfinished tasks
are killed (by the pid each task folder records while it runs); a cluster's remote runs finish on their own.
The LocalCluster listens on 127.0.0.1 only, on free ports.

**Results**: per task a dict ``{"id", "task", "ok", "error", "elastic": {bc: {"E", "nu", "C", "isotropic",
"solver", "times", ...}}, "fraction" (aggregate fraction of the mesh), "packing": {"achieved_fraction",
"target_fraction", "ok", "n_placed", ...}, "aggregates", "elements", "nodes", "mesh": {...}, "times": {"pack",
"make_analysis", "mesh", bc: s}, "wall" (s, the whole freecadcmd run), "host", "dir", "returncode"}``, in the
order of the tasks.

**Table** (:func:`table`): rows per group (``by``: task keys such as "size", "seed", "fraction", and always
the boundary condition) with ``n`` (successful tasks), ``failed``, and for E, nu and fraction the mean, the
sample standard deviation (``ddof = 1``; None for n < 2) and the coefficient of variation std / |mean|; plus
the mean element count and the mean and total wall time per task.

**A real cluster**: start a scheduler (``dask scheduler``) and on every machine workers with one thread each
(``dask worker tcp://head:8786 --nthreads 1 --nworkers N``); every worker machine needs FreeCAD, Gmsh,
CalculiX and this checkout at the same path (``root``, default: the checkout of this module) and ``out_dir``
should be on a shared file system (the results come back through Dask anyway). The Dask function itself is
sent by value, so the workers' Python needs only ``dask.distributed``.
"""

from __future__ import annotations

import itertools
import json
import math
import numbers
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import traceback

from . import ROOT  # the addon's folder

__all__ = ["StudyError", "tasks", "run", "run_task", "table", "format_table", "save", "load", "task_main",
           "BCS", "MESH_SIZES"]

BCS = ("uniaxial", "kubc", "pbc")
MESH_SIZES = ("coarse", "default", "fine")
RESULT = "result.json"
LOG = "freecadcmd.log"
PIDFILE = "freecadcmd.pid"
STATS = ("E", "nu", "fraction")
_DEBIAN = "python3-distributed"


class StudyError(RuntimeError):
    """A study that cannot run (Dask missing, bad arguments); one line naming the problem."""


# -------------------------------------------------------------------------------------------------------------
# tasks


def _list(x, name):
    if x is None:
        return [None]
    if isinstance(x, (str, bytes)) or not hasattr(x, "__iter__"):
        return [x]
    x = list(x)
    if not x:
        raise StudyError(f"{name}: an empty list gives no tasks")
    return x


def _box(size):
    """(size as stored in the task, [Lx, Ly, Lz]) for a cube edge or a 3-vector."""
    if isinstance(size, numbers.Real) and not isinstance(size, bool):
        return float(size), [float(size)] * 3
    try:
        v = [float(s) for s in size]
    except (TypeError, ValueError):
        raise StudyError(f"size must be a number (cube edge, mm) or [Lx, Ly, Lz], got {size!r}") from None
    if len(v) != 3:
        raise StudyError(f"size must be a number (cube edge, mm) or [Lx, Ly, Lz], got {size!r}")
    return (v[0] if v[0] == v[1] == v[2] else v), v


def _materials(materials):
    if materials is None:
        return None
    if not isinstance(materials, dict) or set(materials) - {"mortar", "aggregate"}:
        raise StudyError("materials must be {'mortar': {'E': MPa, 'nu': x}, 'aggregate': {...}}")
    out = {}
    for role, m in materials.items():
        try:
            e, nu = float(m["E"]), float(m["nu"])
        except (TypeError, KeyError, ValueError):
            raise StudyError(f"materials['{role}'] must be {{'E': MPa, 'nu': x}}, got {m!r}") from None
        if not (e > 0 and -1 < nu < 0.5):
            raise StudyError(f"materials['{role}']: E must be positive and -1 < nu < 0.5, got E={e:g}, nu={nu:g}")
        out[role] = {"E": e, "nu": nu}
    return out


def _tag(x):
    return f"{x:g}" if isinstance(x, float) else "x".join(f"{v:g}" for v in x)


def tasks(mix, sizes=None, seeds=(1, 2, 3), fractions=None, bc="kubc", mesh="coarse", order=None,
          characteristic_length=None, curvature=None, materials=None, strict=True):
    """The task dicts of the product ``sizes`` x ``fractions`` x ``seeds`` (None: the mix's own value).

    ``mix``: a TOML path, a mix dict or a ``Mix``. ``sizes``: cube edges (mm) or [Lx, Ly, Lz] boxes.
    ``bc``: one boundary condition or several (all solved on the same packing and mesh). ``mesh``: a mesh-size
    setting ("coarse", "default", "fine" or a dict); ``order`` ("1st" | "2nd"), ``characteristic_length``
    (mm) and ``curvature`` override it. ``materials``: {"mortar": {"E", "nu"}, "aggregate": {"E", "nu"}}
    (MPa), None for the analysis' default cards. ``strict``: a packing that misses its target fraction fails
    its task. Raises ``MixError`` (a task's mix is invalid, e.g. a box too small for the largest inclusion)
    or :class:`StudyError`."""
    from .core import Mix, MixError, load_mix, mix_from_dict
    if isinstance(mix, Mix):
        base = mix
    elif isinstance(mix, dict):
        base = mix_from_dict(mix)
    else:
        base = load_mix(os.fspath(mix))
    bcs = [str(b) for b in _list(bc, "bc")]
    bad = [b for b in bcs if b not in BCS]
    if bad:
        raise StudyError(f"unknown boundary condition {bad[0]!r}: use {', '.join(BCS)}")
    if len(set(bcs)) != len(bcs):
        raise StudyError(f"a boundary condition is given twice: {bcs}")
    if not (isinstance(mesh, dict) or mesh in MESH_SIZES):
        raise StudyError(f"unknown mesh size {mesh!r}: use one of {', '.join(MESH_SIZES)} or a dict")
    if order not in (None, "1st", "2nd"):
        raise StudyError(f"order must be '1st' or '2nd', got {order!r}")
    if characteristic_length is not None and not float(characteristic_length) > 0:
        raise StudyError(f"characteristic_length must be positive, got {characteristic_length!r}")
    mats = _materials(materials)
    mesh_d = {"size": mesh, "order": order,
              "characteristic_length": None if characteristic_length is None else float(characteristic_length),
              "curvature": None if curvature is None else int(curvature)}
    out = []
    combos = itertools.product(_list(sizes, "sizes"), _list(fractions, "fractions"), _list(seeds, "seeds"))
    for i, (size, fraction, seed) in enumerate(combos):
        change = {}
        if size is not None:
            change["size"] = _box(size)[1]
        if fraction is not None:
            change["volume_fraction"] = float(fraction)
        if seed is not None:
            if isinstance(seed, bool) or int(seed) != seed or seed < 0:
                raise StudyError(f"seeds must be non-negative integers, got {seed!r}")
            change["seed"] = int(seed)
        try:
            m = base.replace(**change) if change else base
        except MixError as e:
            what = ", ".join(f"{k}={v}" for k, v in (("size", size), ("fraction", fraction), ("seed", seed))
                             if v is not None)
            raise MixError(f"task {i} ({what}): {e}") from None
        s = _box(m.size.tolist())[0]
        tid = f"{i:03d}_L{_tag(s)}_f{m.volume_fraction:g}_s{m.seed}"
        out.append({"id": tid, "index": i, "size": s, "fraction": float(m.volume_fraction), "seed": int(m.seed),
                    "bc": list(bcs), "mesh": dict(mesh_d), "materials": mats, "strict": bool(strict),
                    "name": m.name, "mix": m.to_dict()})
    return out


# -------------------------------------------------------------------------------------------------------------
# running


def _distributed():
    try:
        import distributed
    except ImportError as e:
        raise StudyError(f"the study runner needs dask.distributed ({e}): install the Debian package "
                         f"{_DEBIAN} (apt-get install {_DEBIAN}) or `pip install distributed`") from None
    return distributed


def _write_json(path, data):
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1, default=_jsonable)
    os.replace(tmp, path)


def _jsonable(x):
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, (set, tuple)):
        return list(x)
    return str(x)


_SCRIPT = """# MesoPack study task: run by freecadcmd (see freecad/mesopack/study.py)
import os, sys
_root = {root!r}
if _root not in sys.path:
    sys.path.insert(0, _root)
import freecad
_pkg = os.path.join(_root, "freecad")
if _pkg not in list(freecad.__path__):
    try:
        freecad.__path__.insert(0, _pkg)
    except AttributeError:  # a namespace package's path follows sys.path by itself
        pass
_old = sys.modules.get("freecad.mesopack")
if _old is not None and os.path.realpath(os.path.dirname(_old.__file__)) != os.path.realpath(
        os.path.join(_pkg, "mesopack")):  # another MesoPack (a FreeCAD Mod folder) was loaded at start-up
    for _name in [n for n in sys.modules if n == "freecad.mesopack" or n.startswith("freecad.mesopack.")]:
        del sys.modules[_name]
from freecad.mesopack import study
study.task_main({task!r})
"""


def _user_config_dir():
    """Where this user's FreeCAD keeps user.cfg (FreeCAD 0.20/1.x on Linux, or FREECAD_USER_HOME)."""
    home = os.path.expanduser("~")
    cands = [os.environ.get("FREECAD_USER_HOME"), os.path.join(home, ".config", "FreeCAD"),
             os.path.join(home, ".FreeCAD")]
    for d in cands:
        if d and os.path.isfile(os.path.join(d, "user.cfg")):
            return d
    return None


def _tail(path, n=3000):
    try:
        with open(path, errors="replace") as f:
            text = f.read()
    except OSError:
        return ""
    return text[-n:]


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def run_task(task, out_dir, freecadcmd="freecadcmd", timeout=3600.0, root=None, keep_files=False):
    """Run one task in a fresh ``freecadcmd`` (what each Dask task does; usable without Dask). Returns its
    result dict (``ok`` False and ``error`` when anything failed; it never raises for a failed run)."""
    t0 = time.perf_counter()
    root = root or ROOT
    folder = os.path.join(os.path.abspath(out_dir), task["id"])
    res = {"id": task["id"], "task": task, "ok": False, "error": None, "dir": folder,
           "host": socket.gethostname(), "returncode": None}
    try:
        if os.path.isdir(folder):  # a stale result from an earlier run must never be read back
            shutil.rmtree(folder)
        home, tmp = os.path.join(folder, "freecad_home"), os.path.join(folder, "tmp")
        for d in (home, tmp):
            os.makedirs(d)
        cfg = _user_config_dir()
        for name in ("user.cfg", "system.cfg"):
            if cfg and os.path.isfile(os.path.join(cfg, name)):
                shutil.copy(os.path.join(cfg, name), os.path.join(home, name))
        task_path = os.path.join(folder, "task.json")
        _write_json(task_path, dict(task, keep_files=bool(keep_files)))
        script = os.path.join(folder, "task.py")
        with open(script, "w") as f:
            f.write(_SCRIPT.format(root=root, task=task_path))
        env = dict(os.environ, FREECAD_USER_HOME=home, TMPDIR=tmp, PYTHONDONTWRITEBYTECODE="1",
                   MESOPACK_CCX_THREADS=os.environ.get("MESOPACK_CCX_THREADS", "1"))  # workers: one thread each
        log = os.path.join(folder, LOG)
        with open(log, "w") as f:
            proc = subprocess.Popen([freecadcmd, script], cwd=folder, stdout=f, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=env, start_new_session=True)
            pidfile = os.path.join(folder, PIDFILE)
            with open(pidfile, "w") as pf:  # lets an interrupted run() stop this process group (see run)
                pf.write(f"{proc.pid}\n")
            try:
                res["returncode"] = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                raise StudyError(f"timed out after {timeout:g} s (freecadcmd and its children killed)") from None
            except BaseException:
                _kill_group(proc)
                raise
            finally:
                os.remove(pidfile)
        path = os.path.join(folder, RESULT)
        if not os.path.exists(path):
            res["log_tail"] = _tail(log)
            raise StudyError(f"freecadcmd exited with code {res['returncode']} without writing a result "
                             f"(see {log})")
        with open(path) as f:
            got = json.load(f)
        got.pop("task", None)
        res.update(got)
        if not res.get("ok"):
            res["log_tail"] = _tail(log)
    except FileNotFoundError as e:
        res["error"] = f"cannot run {freecadcmd!r}: {e}" if e.filename == freecadcmd else f"{type(e).__name__}: {e}"
    except Exception as e:  # noqa: BLE001  (a failed task is a result, never an exception)
        res["error"] = str(e) if isinstance(e, StudyError) else f"{type(e).__name__}: {e}"
    res["wall"] = time.perf_counter() - t0
    if res["ok"] and not keep_files:
        for d in ("tmp", "freecad_home"):
            shutil.rmtree(os.path.join(folder, d), ignore_errors=True)
    return res


def _stop_running(out_dir, tasks):
    """Kill the process groups of the freecadcmd runs of ``tasks`` still running on this machine (found by
    their pid files; a pid is trusted only when its command line names the task's own script)."""
    for t in tasks:
        folder = os.path.join(out_dir, t["id"])
        try:
            with open(os.path.join(folder, PIDFILE)) as f:
                pid = int(f.read().strip())
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().decode(errors="replace")
        except (OSError, ValueError):
            continue
        if os.path.join(folder, "task.py") in cmd:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


def _client(scheduler, n_workers):
    """(client, things to close) for scheduler None (a LocalCluster), an address or a Client."""
    distributed = _distributed()
    if scheduler is None:
        import logging
        # everything on localhost, random ports (the default dashboard port 8787 may be taken, and would listen
        # on every interface)
        cluster = distributed.LocalCluster(n_workers=int(n_workers or os.cpu_count() or 1), threads_per_worker=1,
                                           processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                           worker_dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = distributed.Client(cluster)
        return client, [client, cluster]
    if isinstance(scheduler, str):
        try:
            client = distributed.Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as e:
            raise StudyError(f"cannot reach the Dask scheduler {scheduler}: {e}") from None
        return client, [client]
    if hasattr(scheduler, "submit") and hasattr(scheduler, "gather"):
        return scheduler, []
    raise StudyError(f"scheduler must be None (a LocalCluster), an address or a distributed.Client, "
                     f"got {scheduler!r}")


def run(tasks, scheduler=None, n_workers=None, out_dir=None, freecadcmd=None, timeout=3600.0, progress=None,
        root=None, keep_files=False):
    """Run ``tasks`` (from :func:`tasks`) on Dask, one fresh ``freecadcmd`` per task; the results in the
    tasks' order.

    ``scheduler``: None starts a ``distributed.LocalCluster`` with ``n_workers`` (default: the number of
    cores) single-threaded worker processes, closed at the end; a string is the address of a running
    scheduler (``tcp://host:8786``); a ``distributed.Client`` is used as it is. ``out_dir``: the folder of
    the task folders (default ``./out/study``; on a cluster a path the workers can write, ideally shared).
    ``freecadcmd``: the FreeCAD command on the workers (default ``$FREECADCMD`` or ``freecadcmd``).
    ``timeout``: seconds per task. ``progress(done in [0, 1], message)`` is called after every task.
    ``root``: the MesoPack checkout on the workers (default: this one). ``keep_files``: keep CalculiX's and
    Gmsh's files of successful tasks."""
    tasks = list(tasks)
    ids = [t["id"] for t in tasks]
    if len(set(ids)) != len(ids):
        raise StudyError("task ids must be unique (they name the task folders)")
    out_dir = os.path.abspath(out_dir or os.path.join(os.getcwd(), "out", "study"))
    os.makedirs(out_dir, exist_ok=True)
    freecadcmd = freecadcmd or os.environ.get("FREECADCMD", "freecadcmd")
    if not tasks:
        return []
    distributed = _distributed()
    client, close = _client(scheduler, n_workers)
    results, interrupted = {}, True
    try:
        try:  # send run_task by value: the workers' Python needs no MesoPack on its path, only `root` on disk
            import cloudpickle
            cloudpickle.register_pickle_by_value(sys.modules[__name__])
        except Exception:  # noqa: BLE001  (older cloudpickle: by reference, MesoPack must be importable)
            pass
        futures = {}
        for t in tasks:
            f = client.submit(run_task, t, out_dir, freecadcmd, timeout, root, keep_files, pure=False,
                              key=f"mesopack-{t['id']}-{os.getpid()}-{time.time_ns()}")
            futures[f] = t
        for f in distributed.as_completed(list(futures)):
            t = futures[f]
            try:
                r = f.result()
            except Exception as e:  # noqa: BLE001  (a lost worker, a task Dask could not run)
                r = {"id": t["id"], "task": t, "ok": False, "error": f"Dask: {type(e).__name__}: {e}",
                     "dir": os.path.join(out_dir, t["id"])}
            results[t["id"]] = r
            _write_json(os.path.join(out_dir, "results.json"), [results[i] for i in ids if i in results])
            if progress is not None:
                if r.get("ok"):
                    es = ", ".join(f"{bc} E {v['E']:.1f}" for bc, v in r.get("elastic", {}).items())
                    msg = f"{t['id']}: {es} ({r.get('wall', 0):.1f} s)"
                else:
                    msg = f"{t['id']}: FAILED: {r.get('error')}"
                progress(len(results) / len(tasks), msg)
        interrupted = False
    finally:
        if interrupted:  # Ctrl-C, an error: stop the freecadcmd processes of this machine (a cluster's go on)
            _stop_running(out_dir, [t for t in tasks if t["id"] not in results])
        try:
            cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
        except Exception:  # noqa: BLE001
            pass
        for c in close:
            try:
                c.close()
            except Exception:  # noqa: BLE001
                pass
    return [results[i] for i in ids]


# -------------------------------------------------------------------------------------------------------------
# the task inside freecadcmd


def task_main(task_path):
    """Run the task of ``task_path`` (task.json) in this FreeCAD process and write ``result.json`` beside it.
    Never raises: an error is written into the result (``ok`` False, ``error``, ``traceback``)."""
    folder = os.path.dirname(os.path.abspath(task_path))
    out = {"ok": False, "error": None, "times": {}}
    try:
        with open(task_path) as f:
            task = json.load(f)
        out.update(_solve_task(task, folder, out["times"]))
        out["ok"] = True
    except BaseException as e:  # noqa: BLE001
        out["error"] = f"{type(e).__name__}: {e}".splitlines()[0] if str(e) else type(e).__name__
        out["traceback"] = traceback.format_exc()
    try:
        import FreeCAD
        out["freecad"] = ".".join(FreeCAD.Version()[:3])
    except Exception:  # noqa: BLE001
        pass
    _write_json(os.path.join(folder, RESULT), out)


def _solve_task(task, folder, times):
    import FreeCAD

    import freecad.mesopack as pkg
    from . import api
    out = {"mesopack": os.path.realpath(os.path.dirname(os.path.abspath(pkg.__file__)))}
    doc = FreeCAD.newDocument("Study")
    t = time.perf_counter()
    meso = api.generate(doc, task["mix"], seed=task["seed"])
    times["pack"] = time.perf_counter() - t
    stats = json.loads(meso.Stats) if meso.Stats else {}
    out["packing"] = {k: stats.get(k) for k in ("ok", "achieved_fraction", "target_fraction", "shortfall",
                                               "n_placed", "n_target", "seed")}
    out["aggregates"] = int(meso.NumberOfAggregates)
    if task.get("strict", True) and stats.get("ok") is False:
        raise RuntimeError(f"packing reached {stats.get('achieved_fraction', 0):.4f} of the target fraction "
                           f"{stats.get('target_fraction', 0):.4f} (strict)")
    ms = task.get("mesh") or {}
    t = time.perf_counter()
    api.make_fem_analysis(meso, size=ms.get("size") or "coarse", order=ms.get("order"),
                          characteristic_length=ms.get("characteristic_length"), curvature=ms.get("curvature"))
    times["make_analysis"] = time.perf_counter() - t
    t = time.perf_counter()
    m = api.mesh(meso)
    times["mesh"] = time.perf_counter() - t
    out["elements"], out["nodes"] = int(m["elements"]), int(m["nodes"])
    out["mesh"] = {k: m[k] for k in ("gamma_min", "gamma_mean", "inverted", "phases") if k in m}
    mats = task.get("materials") or {}
    out["elastic"] = {}
    keep = task.get("keep_files", False)
    for bc in task["bc"]:
        work = os.path.join(folder, f"ccx_{bc}")
        t = time.perf_counter()
        # no FEM result objects: the study keeps numbers, not the document
        r = api.solve_elastic(meso, bc=bc, mortar=mats.get("mortar"), aggregate=mats.get("aggregate"),
                              work_dir=work, results=False)
        times[bc] = time.perf_counter() - t
        out["fraction"] = r["fraction"]
        out["elastic"][bc] = {k: r[k] for k in ("E", "nu", "C", "isotropic", "solver", "times", "materials",
                                                "ties", "ties_interpolated", "warnings") if k in r}
        out["elastic"][bc]["json"] = os.path.relpath(r["json"], folder)
        if not keep:  # CalculiX's input and output files; the result JSON stays
            for name in os.listdir(work):
                if name != os.path.basename(r["json"]):
                    p = os.path.join(work, name)
                    shutil.rmtree(p, ignore_errors=True) if os.path.isdir(p) else os.remove(p)
    FreeCAD.closeDocument(doc.Name)
    return out


# -------------------------------------------------------------------------------------------------------------
# statistics


def _key(v):
    return tuple(v) if isinstance(v, list) else v


def _stat(values):
    n = len(values)
    if n == 0:
        return None, None, None
    mean = math.fsum(values) / n
    if n < 2:
        return mean, None, None
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, std, (std / abs(mean) if mean else None)


def table(results, by=("size",)):
    """Rows of statistics per group of ``by`` (task keys: "size", "fraction", "seed", ...; a string is one key)
    and boundary condition: {key: value..., "bc", "n", "failed", "E_mean", "E_std", "E_cv", "nu_mean", ...,
    "fraction_mean", ..., "elements_mean", "wall_mean", "wall_sum"}; std is the sample standard deviation
    (ddof 1, None when n < 2), cv = std / |mean|. Rows sorted by the group values."""
    by = (by,) if isinstance(by, str) else tuple(by)
    groups = {}
    for r in results:
        t = r.get("task") or {}
        missing = [k for k in by if k not in t]
        if missing:
            raise StudyError(f"group key {missing[0]!r} is not a task key (task keys: {', '.join(sorted(t))})")
        g = tuple(_key(t[k]) for k in by)
        for bc in t.get("bc") or [None]:
            groups.setdefault(g + (bc,), []).append(r)

    def order(item):
        return tuple((v is None, str(type(v)), v) for v in item[0][:-1])

    rows = []
    for g, rs in sorted(groups.items(), key=order):
        bc = g[-1]
        ok = [r for r in rs if r.get("ok") and bc in (r.get("elastic") or {})]
        row = {k: (list(v) if isinstance(v, tuple) else v) for k, v in zip(by, g[:-1])}
        row.update(bc=bc, n=len(ok), failed=len(rs) - len(ok))
        for q in STATS:
            vals = [float(r["elastic"][bc][q] if q in ("E", "nu") else r[q]) for r in ok]
            row[f"{q}_mean"], row[f"{q}_std"], row[f"{q}_cv"] = _stat(vals)
        row["elements_mean"] = _stat([float(r["elements"]) for r in ok])[0]
        walls = [float(r["wall"]) for r in rs if r.get("wall") is not None]
        row["wall_mean"] = _stat(walls)[0]
        row["wall_sum"] = math.fsum(walls)
        rows.append(row)
    return rows


def format_table(rows, by=None):
    """The rows of :func:`table` as aligned plain text (one header line, one line per row)."""
    if not rows:
        return "(no results)"
    if by is None:
        fixed = {"bc", "n", "failed", "elements_mean", "wall_mean", "wall_sum"}
        by = [k for k in rows[0] if k not in fixed and not k.endswith(("_mean", "_std", "_cv"))]
    by = [by] if isinstance(by, str) else list(by)

    def f(v, spec):
        if v is None:
            return "-"
        return format(v, spec)

    head = [*by, "bc", "n", "failed", "mean E", "std E", "CV E %", "mean nu", "std nu", "mean fraction",
            "std fraction", "elements", "time/task s"]
    lines = [head]
    for r in rows:
        cv = None if r["E_cv"] is None else 100 * r["E_cv"]
        lines.append([*(_tag(r[k]) if isinstance(r[k], (float, list)) else str(r[k]) for k in by),
                      str(r["bc"]), str(r["n"]), str(r["failed"]), f(r["E_mean"], ".1f"), f(r["E_std"], ".1f"),
                      f(cv, ".3f"), f(r["nu_mean"], ".5f"), f(r["nu_std"], ".5f"), f(r["fraction_mean"], ".4f"),
                      f(r["fraction_std"], ".4f"), f(r["elements_mean"], ",.0f"), f(r["wall_mean"], ".1f")])
    w = [max(len(line[i]) for line in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w[i]) for i, c in enumerate(line)) for line in lines)


def save(path, results, by=("size",)):
    """Write ``{"format": "mesopack.study", "version": 1, "results": [...], "table": [...]}`` (atomically)."""
    _write_json(os.fspath(path), {"format": "mesopack.study", "version": 1, "by": list((by,) if isinstance(
        by, str) else by), "results": list(results), "table": table(results, by)})
    return path


def load(path):
    """The results of a file written by :func:`save` (or a plain list of results, as ``results.json``)."""
    with open(os.fspath(path)) as f:
        d = json.load(f)
    if isinstance(d, list):
        return d
    if not isinstance(d, dict) or d.get("format") != "mesopack.study":
        raise StudyError(f"{path} is not a MesoPack study file")
    return d["results"]
