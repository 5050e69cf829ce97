"""The study runner without FreeCAD: the task product, the statistics (against numpy), a missing Dask, and the
process handling of one task (result, crash, timeout) with a stand-in for freecadcmd; the Dask plumbing on a
LocalCluster with that stand-in; the command line's errors."""

import copy
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from core_common import ROOT

from freecad.mesopack import study
from freecad.mesopack.core import MixError

MIX = {"specimen": {"size": 20.0}, "packing": {"volume_fraction": 0.15, "min_gap": 0.2, "wall_gap": 0.2, "seed": 7},
       "grading": {"type": "fuller", "dmax": 10.0, "size_range": [6.0, 10.0], "classes": [8.0, 6.0]},
       "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}
MATS = {"mortar": {"E": 25000, "nu": 0.2}, "aggregate": {"E": 70000, "nu": 0.2}}


def _freecad_owns_the_freecad_package():
    """FreeCAD 1.x installs a regular ``freecad`` package (its ``__init__`` imports FreeCAD): there
    ``freecad.mesopack`` is only reachable with FreeCAD, whatever MesoPack itself imports."""
    import importlib.util
    spec = importlib.util.find_spec("freecad")
    return spec is not None and spec.origin is not None and not os.path.abspath(spec.origin).startswith(ROOT)


@pytest.mark.skipif(_freecad_owns_the_freecad_package(),
                    reason="FreeCAD's own regular 'freecad' package imports FreeCAD")
def test_import_needs_neither_freecad_nor_dask():
    code = ("import sys; sys.modules['FreeCAD'] = None; sys.modules['distributed'] = None; sys.modules['dask'] = None\n"
            "import freecad.mesopack.study as s, freecad.mesopack.cli\n"
            "s.tasks(s.ROOT + '/examples/paper_5_2.toml', seeds=[1])\n"
            "assert not [m for m in ('FreeCAD', 'distributed', 'dask') if sys.modules.get(m) is not None]\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=ROOT))
    assert r.returncode == 0, r.stderr


def test_task_product():
    ts = study.tasks(MIX, sizes=[20, 30], fractions=[0.1, 0.15], seeds=[1, 2, 3], bc="kubc", order="1st",
                     characteristic_length=6, materials=MATS)
    assert len(ts) == 12 and len({t["id"] for t in ts}) == 12
    assert [t["index"] for t in ts] == list(range(12))
    got = {(t["size"], t["fraction"], t["seed"]) for t in ts}
    assert got == {(s, f, n) for s in (20.0, 30.0) for f in (0.1, 0.15) for n in (1, 2, 3)}
    for t in ts:  # the task's mix is complete and carries its parameters
        m = t["mix"]
        assert m["specimen"]["size"] == [t["size"]] * 3
        assert m["packing"]["volume_fraction"] == t["fraction"] and m["packing"]["seed"] == t["seed"]
        assert m["packing"]["min_gap"] == 0.2 and m["grading"]["classes"] == [8.0, 6.0]
        assert t["bc"] == ["kubc"] and t["strict"] is True
        assert t["mesh"] == {"size": "coarse", "order": "1st", "characteristic_length": 6.0, "curvature": None}
        assert t["materials"] == {"mortar": {"E": 25000.0, "nu": 0.2}, "aggregate": {"E": 70000.0, "nu": 0.2}}
        json.dumps(t)  # JSON-able: it is what freecadcmd reads
    assert ts[0]["id"] == "000_L20_f0.1_s1" and ts[-1]["id"] == "011_L30_f0.15_s3"
    # None: the mix's own values; several boundary conditions share the task; a box that is not a cube
    ts = study.tasks(MIX, sizes=None, seeds=None, bc=("kubc", "pbc"))
    assert len(ts) == 1 and (ts[0]["size"], ts[0]["fraction"], ts[0]["seed"]) == (20.0, 0.15, 7)
    assert ts[0]["bc"] == ["kubc", "pbc"] and ts[0]["materials"] is None
    ts = study.tasks(MIX, sizes=[[20, 25, 30]], seeds=[4])
    assert ts[0]["size"] == [20.0, 25.0, 30.0] and ts[0]["id"] == "000_L20x25x30_f0.15_s4"
    # a mix file
    ts = study.tasks(os.path.join(ROOT, "examples", "paper_5_2.toml"), seeds=[1, 2])
    assert len(ts) == 2 and ts[0]["size"] == 100.0 and ts[1]["mix"]["packing"]["seed"] == 2


def test_task_errors():
    with pytest.raises(MixError, match=r"task 1 \(size=8, seed=1\): specimen size 8 mm is smaller"):
        study.tasks(MIX, sizes=[20, 8], seeds=[1])
    with pytest.raises(MixError, match="volume_fraction"):
        study.tasks(MIX, fractions=[0.95])
    with pytest.raises(study.StudyError, match="unknown boundary condition 'periodic'"):
        study.tasks(MIX, bc="periodic")
    with pytest.raises(study.StudyError, match="unknown mesh size"):
        study.tasks(MIX, mesh="tiny")
    with pytest.raises(study.StudyError, match="order"):
        study.tasks(MIX, order="3rd")
    with pytest.raises(study.StudyError, match="materials"):
        study.tasks(MIX, materials={"mortar": {"E": -1, "nu": 0.2}})
    with pytest.raises(study.StudyError, match="empty"):
        study.tasks(MIX, seeds=[])
    with pytest.raises(study.StudyError, match="seeds"):
        study.tasks(MIX, seeds=[1.5])
    with pytest.raises(MixError):
        study.tasks({"specimen": {"size": 20.0}})


def _fake(results_e, size, seed, bcs=("kubc",), ok=True, frac=0.2):
    t = {"id": f"L{size}_s{seed}", "size": size, "seed": seed, "fraction": 0.25, "bc": list(bcs)}
    if not ok:
        return {"id": t["id"], "task": t, "ok": False, "error": "boom", "wall": 1.0}
    el = {bc: {"E": e, "nu": 0.2 + 1e-4 * e / 1000} for bc, e in zip(bcs, results_e)}
    return {"id": t["id"], "task": t, "ok": True, "error": None, "elastic": el, "fraction": frac,
            "elements": 1000 * seed, "wall": 2.0 * seed}


def test_table_statistics_against_numpy():
    rng = np.random.default_rng(3)
    res, want = [], {}
    for size in (20.0, 30.0, 40.0):
        es = rng.normal(30000, 3000 / size, size=(4, 2))
        fr = rng.uniform(0.2, 0.3, 4)
        want[size] = (es, fr)
        res += [_fake(es[k], size, k + 1, bcs=("kubc", "pbc"), frac=fr[k]) for k in range(4)]
    res.append(_fake(None, 30.0, 9, bcs=("kubc", "pbc"), ok=False))
    rows = study.table(res, by=("size",))
    assert [(r["size"], r["bc"]) for r in rows] == [(s, b) for s in (20.0, 30.0, 40.0) for b in ("kubc", "pbc")]
    for r in rows:
        es, fr = want[r["size"]]
        e = es[:, 0 if r["bc"] == "kubc" else 1]
        nu = 0.2 + 1e-4 * e / 1000
        assert r["n"] == 4 and r["failed"] == (1 if r["size"] == 30.0 else 0)
        assert r["E_mean"] == pytest.approx(e.mean(), rel=1e-12)
        assert r["E_std"] == pytest.approx(e.std(ddof=1), rel=1e-10)
        assert r["E_cv"] == pytest.approx(e.std(ddof=1) / e.mean(), rel=1e-10)
        assert r["nu_mean"] == pytest.approx(nu.mean(), rel=1e-12)
        assert r["nu_std"] == pytest.approx(nu.std(ddof=1), rel=1e-8)
        assert r["fraction_mean"] == pytest.approx(fr.mean(), rel=1e-12)
        assert r["fraction_std"] == pytest.approx(fr.std(ddof=1), rel=1e-10)
        assert r["elements_mean"] == 2500.0
        walls = [2.0, 4.0, 6.0, 8.0] + ([1.0] if r["size"] == 30.0 else [])
        assert r["wall_sum"] == pytest.approx(sum(walls)) and r["wall_mean"] == pytest.approx(np.mean(walls))
    # two keys, a string key, one result per group (no std), and a key that is not a task key
    rows = study.table(res, by=("size", "seed"))
    assert len(rows) == 2 * 13 and rows[0]["size"] == 20.0 and rows[0]["seed"] == 1 and rows[0]["E_std"] is None
    failed = [r for r in rows if r["seed"] == 9]
    assert len(failed) == 2 and all(r["n"] == 0 and r["failed"] == 1 and r["E_mean"] is None for r in failed)
    assert study.table(res, by="size") == study.table(res, by=("size",))
    with pytest.raises(study.StudyError, match="'colour' is not a task key"):
        study.table(res, by=("colour",))
    text = study.format_table(study.table(res, by="size"))
    lines = text.splitlines()
    assert len(lines) == 7 and lines[0].split()[:4] == ["size", "bc", "n", "failed"] and "mean E" in lines[0]
    assert f"{want[20.0][0][:, 0].mean():.1f}" in lines[1]
    assert study.format_table([]) == "(no results)"
    # list-valued sizes group too
    box = [_fake([1.0], [20.0, 25.0, 30.0], 1), _fake([3.0], [20.0, 25.0, 30.0], 2)]
    rows = study.table(box)
    assert len(rows) == 1 and rows[0]["size"] == [20.0, 25.0, 30.0] and rows[0]["E_mean"] == 2.0
    assert "20x25x30" in study.format_table(rows)


def test_save_load(tmp_path):
    res = [_fake([1.0], 20.0, 1), _fake([3.0], 20.0, 2)]
    p = study.save(tmp_path / "s.json", res)
    d = json.loads(p.read_text())
    assert d["format"] == "mesopack.study" and d["table"][0]["E_mean"] == 2.0 and d["by"] == ["size"]
    assert study.load(p) == res
    (tmp_path / "l.json").write_text(json.dumps(res))
    assert study.load(tmp_path / "l.json") == res
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(study.StudyError, match="not a MesoPack study file"):
        study.load(tmp_path / "x.json")


def test_missing_dask_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    ts = study.tasks(MIX, seeds=[1])
    with pytest.raises(study.StudyError, match="apt-get install python3-distributed"):
        study.run(ts, out_dir=str(tmp_path))


# A stand-in for freecadcmd: runs the task script's job by the task's "fake" key (no FreeCAD needed).
FAKE = textwrap.dedent("""\
    #!{python}
    import json, os, sys, time
    folder = os.path.dirname(os.path.abspath(sys.argv[1]))
    task = json.load(open(os.path.join(folder, "task.json")))
    mode = task.get("fake", "ok")
    print("fake freecadcmd", os.environ["FREECAD_USER_HOME"], os.environ["TMPDIR"], flush=True)
    assert os.environ["FREECAD_USER_HOME"].startswith(folder) and os.path.isdir(os.environ["TMPDIR"])
    if mode == "crash":
        print("segmentation fault (pretend)", flush=True)
        sys.exit(139)
    if mode == "sleep":
        open(os.path.join(folder, "fake.pid"), "w").write(str(os.getpid()))
        time.sleep(60)
    r = {{"ok": True, "error": None, "elastic": {{"kubc": {{"E": 1000.0 + task["seed"], "nu": 0.2}}}},
          "fraction": 0.2, "elements": 10, "times": {{}}}}
    if mode == "error":
        r = {{"ok": False, "error": "MixError: impossible", "traceback": "Traceback ..."}}
    json.dump(r, open(os.path.join(folder, "result.json"), "w"))
""")


@pytest.fixture
def fake_freecadcmd(tmp_path):
    p = tmp_path / "freecadcmd"
    p.write_text(FAKE.format(python=sys.executable))
    p.chmod(0o755)
    return str(p)


def _task(seed, mode):
    t = study.tasks(MIX, seeds=[seed])[0]
    t["id"] = f"{t['id']}_{mode}"
    t["fake"] = mode
    return t


def test_run_task_outcomes(tmp_path, fake_freecadcmd):
    out = tmp_path / "out"
    r = study.run_task(_task(1, "ok"), str(out), freecadcmd=fake_freecadcmd)
    assert r["ok"] and r["error"] is None and r["elastic"]["kubc"]["E"] == 1001.0 and r["returncode"] == 0
    folder = out / r["id"]
    assert r["dir"] == str(folder) and r["task"]["seed"] == 1 and r["wall"] > 0
    assert sorted(os.listdir(folder)) == ["freecadcmd.log", "result.json", "task.json", "task.py"]
    assert "fake freecadcmd" in (folder / "freecadcmd.log").read_text()
    script = (folder / "task.py").read_text()
    assert "study.task_main(" in script and repr(study.ROOT) in script
    # a stale result of an earlier run is never read back
    (folder / "result.json").write_text(json.dumps({"ok": True, "elastic": {}}))
    t = _task(1, "crash")
    t["id"] = r["id"]
    r = study.run_task(t, str(out), freecadcmd=fake_freecadcmd)
    assert not r["ok"] and "exited with code 139 without writing a result" in r["error"]
    assert "segmentation fault (pretend)" in r["log_tail"]
    r = study.run_task(_task(2, "error"), str(out), freecadcmd=fake_freecadcmd)
    assert not r["ok"] and r["error"] == "MixError: impossible" and r["traceback"]
    assert os.path.isdir(os.path.join(r["dir"], "tmp"))  # a failed task keeps its files
    r = study.run_task(_task(3, "sleep"), str(out), freecadcmd=fake_freecadcmd, timeout=1.0)
    assert not r["ok"] and "timed out after 1 s" in r["error"] and r["wall"] < 30
    r = study.run_task(_task(4, "ok"), str(out), freecadcmd=str(tmp_path / "no-such-freecadcmd"))
    assert not r["ok"] and "cannot run" in r["error"]


def test_run_on_a_local_cluster(tmp_path, fake_freecadcmd):
    """The Dask side with the stand-in: results in task order, a failing task reported, the others kept,
    results.json written, progress called once per task."""
    pytest.importorskip("distributed")
    ts = [_task(1, "ok"), _task(2, "error"), _task(3, "ok")]
    calls = []
    rs = study.run(ts, n_workers=2, out_dir=str(tmp_path / "o"), freecadcmd=fake_freecadcmd,
                   progress=lambda f, m: calls.append((f, m)))
    assert [r["id"] for r in rs] == [t["id"] for t in ts]
    assert [r["ok"] for r in rs] == [True, False, True] and rs[1]["error"] == "MixError: impossible"
    assert [r["elastic"]["kubc"]["E"] for r in (rs[0], rs[2])] == [1001.0, 1003.0]
    assert sorted(f for f, _ in calls) == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert any("FAILED: MixError: impossible" in m for _, m in calls)
    saved = json.loads((tmp_path / "o" / "results.json").read_text())
    assert [r["id"] for r in saved] == [t["id"] for t in ts]
    with pytest.raises(study.StudyError, match="unique"):
        study.run([ts[0], copy.deepcopy(ts[0])], out_dir=str(tmp_path / "o"), freecadcmd=fake_freecadcmd)
    assert study.run([], out_dir=str(tmp_path / "o")) == []


def cli(*args, env=None):
    e = dict(os.environ, PYTHONPATH=ROOT)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "freecad.mesopack", *args], capture_output=True, text=True,
                          env=e, timeout=300)


def test_cli_study_errors(tmp_path):
    mix = tmp_path / "m.toml"
    mix.write_text(textwrap.dedent("""\
        [specimen]
        size = 20.0
        [packing]
        volume_fraction = 0.15
        wall_gap = 0.2
        [grading]
        type = "fuller"
        dmax = 10.0
        size_range = [6.0, 10.0]
        classes = [8.0, 6.0]
        [[shapes]]
        prototypes = [{ratios = [1.0, 1.0, 1.0], share = 1.0}]
        """))
    out = tmp_path / "r.json"
    cases = [
        (["--sizes", "20", "8", "--seeds", "1"], "task 1 (size=8.0, seed=1): specimen size 8 mm is smaller"),
        (["--bc", "periodic"], "invalid choice: 'periodic'"),
        (["--workers", "0"], "--workers must be at least 1"),
    ]
    for extra, msg in cases:
        r = cli("study", str(mix), "-o", str(out), *extra)
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out.exists()
    r = cli("study", str(tmp_path / "nope.toml"), "-o", str(out))
    assert r.returncode == 2 and r.stderr.startswith("mesopack: error:") and not out.exists()
    r = cli("study", str(mix), "-o", str(tmp_path / "no" / "r.json"))
    assert r.returncode == 2 and "output folder does not exist" in r.stderr
    # Dask missing: a module `distributed` that cannot be imported, first on the path
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "distributed.py").write_text("raise ImportError('No module named distributed (simulated)')\n")
    r = cli("study", str(mix), "-o", str(out), env={"PYTHONPATH": f"{shim}{os.pathsep}{ROOT}"})
    assert r.returncode == 2 and "apt-get install python3-distributed" in r.stderr and not out.exists()
    assert len(r.stderr.strip().splitlines()) == 1


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_interrupted_run_stops_its_processes(tmp_path, fake_freecadcmd):
    """An exception in the client (Ctrl-C, a failing callback) stops the freecadcmd runs still going."""
    import time
    pytest.importorskip("distributed")
    ts = [_task(1, "ok"), _task(2, "sleep")]
    out = tmp_path / "o"
    pidfile = out / ts[1]["id"] / "fake.pid"

    def progress(f, msg):
        for _ in range(200):
            if pidfile.exists() and pidfile.read_text():
                break
            time.sleep(0.05)
        raise RuntimeError("stop")
    t = time.perf_counter()
    with pytest.raises(RuntimeError, match="stop"):
        study.run(ts, n_workers=2, out_dir=str(out), freecadcmd=fake_freecadcmd, progress=progress)
    pid = int(pidfile.read_text())
    for _ in range(100):
        if not _alive(pid):
            break
        time.sleep(0.05)
    assert not _alive(pid) and time.perf_counter() - t < 40
