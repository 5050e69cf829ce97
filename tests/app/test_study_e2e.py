"""The study runner end to end: tasks on a LocalCluster of two workers, each a fresh freecadcmd (pack, build,
Gmsh, CalculiX), give the same moduli as a direct run in this process; a task that fails is reported with its
error while the others succeed; the command line writes its table and file."""

import copy
import json
import os
import shutil
import subprocess
import sys

import pytest

from lattice import ROOT

from freecad.mesopack import api, study

pytestmark = [pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed"),
              pytest.mark.skipif(shutil.which(os.environ.get("FREECADCMD", "freecadcmd")) is None,
                                 reason="freecadcmd is not installed")]

TINY = {"specimen": {"size": 20.0}, "packing": {"volume_fraction": 0.15, "min_gap": 0.2, "wall_gap": 0.2, "seed": 1},
        "grading": {"type": "fuller", "dmax": 10.0, "size_range": [6.0, 10.0], "classes": [8.0, 6.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}
MATS = {"mortar": {"E": 25000.0, "nu": 0.2}, "aggregate": {"E": 70000.0, "nu": 0.2}}
MESH = {"mesh": "coarse", "order": "1st", "characteristic_length": 6.0}


def direct(doc, task, tmp_path):
    """The same job as a task, by hand in this process."""
    meso = api.generate(doc, task["mix"], seed=task["seed"])
    api.make_fem_analysis(meso, size=MESH["mesh"], order=MESH["order"],
                          characteristic_length=MESH["characteristic_length"])
    api.mesh(meso)
    return api.solve_elastic(meso, bc="kubc", mortar=MATS["mortar"], aggregate=MATS["aggregate"],
                             work_dir=str(tmp_path / "direct"))


def test_local_cluster_matches_a_direct_run(doc, tmp_path):
    pytest.importorskip("distributed")
    ts = study.tasks(TINY, seeds=[1, 2], bc="kubc", materials=MATS, **MESH)
    bad = copy.deepcopy(ts[1])  # an impossible mix (a box smaller than its largest inclusion), past tasks()
    bad["id"] = "002_impossible"
    bad["mix"]["specimen"]["size"] = [5.0, 5.0, 5.0]
    out = tmp_path / "study"
    rs = study.run(ts + [bad], n_workers=2, out_dir=str(out), timeout=300)
    assert [r["id"] for r in rs] == [ts[0]["id"], ts[1]["id"], "002_impossible"]
    assert [r["ok"] for r in rs] == [True, True, False], [r.get("error") for r in rs]
    assert rs[2]["error"].startswith("MixError: specimen size 5 mm is smaller than the largest inclusion")
    assert "Traceback" in rs[2]["traceback"]
    for r in rs[:2]:
        assert r["error"] is None and r["packing"]["ok"] and r["aggregates"] > 2 and r["elements"] > 1000
        assert 0.05 < r["fraction"] < 0.2 and r["wall"] > 0 and r["freecad"]
        assert r["mesopack"] == os.path.realpath(os.path.join(ROOT, "freecad", "mesopack"))
        assert os.path.exists(os.path.join(r["dir"], r["elastic"]["kubc"]["json"]))
        assert not os.path.exists(os.path.join(r["dir"], "tmp"))  # Gmsh's files of a success are removed
    assert rs[0]["elastic"]["kubc"]["E"] != rs[1]["elastic"]["kubc"]["E"]  # other seed, other packing
    d = direct(doc, ts[0], tmp_path)
    assert rs[0]["elastic"]["kubc"]["E"] == pytest.approx(d["E"], rel=1e-9)
    assert rs[0]["elastic"]["kubc"]["nu"] == pytest.approx(d["nu"], rel=1e-9)
    assert rs[0]["fraction"] == pytest.approx(d["fraction"], rel=1e-12) and rs[0]["elements"] == d["elements"]
    rows = study.table(rs)
    assert len(rows) == 1 and rows[0]["n"] == 2 and rows[0]["failed"] == 1
    saved = json.loads((out / "results.json").read_text())
    assert [r["ok"] for r in saved] == [True, True, False]


def test_cli_study(tmp_path):
    pytest.importorskip("distributed")
    mix = tmp_path / "tiny.toml"
    mix.write_text('[specimen]\nsize = 20.0\n[packing]\nvolume_fraction = 0.15\nmin_gap = 0.2\nwall_gap = 0.2\n'
                   '[grading]\ntype = "fuller"\ndmax = 10.0\nsize_range = [6.0, 10.0]\nclasses = [8.0, 6.0]\n'
                   '[[shapes]]\nprototypes = [{ratios = [1.0, 1.0, 1.0], share = 1.0}]\n')
    out = tmp_path / "r.json"
    r = subprocess.run([sys.executable, "-m", "freecad.mesopack", "study", str(mix), "--seeds", "3", "--workers", "1",
                        "--order", "1st", "--cl", "6", "--mortar", "25000", "0.2", "--aggregate", "70000", "0.2",
                        "-o", str(out)], capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=ROOT),
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "[1/1] 000_L20_f0.15_s3: kubc E" in r.stdout and "written:" in r.stdout
    d = json.loads(out.read_text())
    assert d["format"] == "mesopack.study" and d["results"][0]["ok"] and d["table"][0]["n"] == 1
    assert d["results"][0]["task"]["materials"] == MATS
    assert (tmp_path / "r_tasks" / "000_L20_f0.15_s3" / "result.json").exists()
