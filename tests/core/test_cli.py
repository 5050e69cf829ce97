"""The command line: summary, files, exit codes, one-line errors without traceback and without output file."""

import json
import os
import subprocess
import sys

import pytest

from core_common import ROOT, SMALL

EX = os.path.join(ROOT, "examples")


def run(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "freecad.mesopack", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=600)


def test_pack_report_check(tmp_path):
    mix = tmp_path / "m.toml"
    mix.write_text(SMALL)
    out = tmp_path / "o.json"
    r = run("pack", str(mix), "-o", str(out), "--seed", "4")
    assert r.returncode == 0, r.stderr
    assert "volume fraction: 0.2" in r.stdout and "per-sieve passing error" in r.stdout and "time:" in r.stdout
    d = json.loads(out.read_text())
    assert d["format"] == "mesopack.mesostructure" and d["stats"]["seed"] == 4
    png = tmp_path / "g.png"
    r = run("report", str(out), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
    r = run("check", str(out))
    assert r.returncode == 0 and "0 closer than the gap" in r.stdout
    # --fraction overrides the mix
    r = run("pack", str(mix), "-o", str(out), "--fraction", "0.15", "-q")
    assert r.returncode == 0 and json.loads(out.read_text())["target"]["volume_fraction"] == 0.15


def test_check_finds_an_overlap(tmp_path):
    mix = tmp_path / "m.toml"
    mix.write_text(SMALL)
    out = tmp_path / "o.json"
    assert run("pack", str(mix), "-o", str(out), "-q").returncode == 0
    d = json.loads(out.read_text())
    d["inclusions"][1]["center"] = list(d["inclusions"][0]["center"])
    out.write_text(json.dumps(d))
    r = run("check", str(out))
    assert r.returncode == 1 and "0 closer" not in r.stdout


BAD = {
    "not monotonic": ('type = "fuller"', 'type = "sieve"\nsieves = [[12.0, 100.0], [8.0, 40.0], [4.0, 60.0]]'),
    "outside 0-100": ('type = "fuller"', 'type = "sieve"\nsieves = [[12.0, 120.0], [4.0, 20.0]]'),
    "must be below dmax": ("size_range = [4.0, 12.0]", "size_range = [12.0, 4.0]"),
    "outside the size range": ("classes = [8.0, 4.0]", "classes = [16.0, 4.0]"),
    "must each be >= 1": ("ratios = [2.0, 1.5, 1.0]", "ratios = [2.0, 0.5, 1.0]"),
    "must be positive": ("volume_fraction = 0.25", "volume_fraction = -0.25"),
    "positive sizes": ("size = [50.0, 50.0, 50.0]", "size = [50.0, -50.0, 50.0]"),
    "sum to 0.8": ("share = 1.0", "share = 0.8"),
    "smaller than the largest inclusion": ("size = [50.0, 50.0, 50.0]", "size = [50.0, 7.0, 50.0]"),
    "above what any packing": ("volume_fraction = 0.25", "volume_fraction = 0.9"),
    "unknown key 'packing.sed'": ("seed = 2", "sed = 2"),
    "not a valid TOML": ("[packing]", "[packing"),
}


@pytest.mark.parametrize("msg", sorted(BAD))
def test_bad_input_one_line_exit_2_no_file(tmp_path, msg):
    old, new = BAD[msg]
    assert old in SMALL
    mix = tmp_path / "bad.toml"
    mix.write_text(SMALL.replace(old, new))
    out = tmp_path / "o.json"
    r = run("pack", str(mix), "-o", str(out))
    assert r.returncode == 2
    assert msg in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".mesopack-")]


def test_strict_shortfall_exit_3_no_file(tmp_path):
    mix = tmp_path / "m.toml"
    mix.write_text(SMALL.replace("volume_fraction = 0.25", "volume_fraction = 0.6\nn_max = 5\ndensify = false"))
    out = tmp_path / "o.json"
    r = run("pack", str(mix), "-o", str(out), "--strict", "-q")
    assert r.returncode == 3 and "not reached" in r.stderr and not out.exists()
    r = run("pack", str(mix), "-o", str(out), "-q")
    assert r.returncode == 0 and out.exists() and "short by" in r.stderr


def test_bad_mesostructure_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    r = run("report", str(p))
    assert r.returncode == 2 and "not a JSON mesostructure" in r.stderr and "Traceback" not in r.stderr
    p.write_text(json.dumps({"format": "something"}))
    r = run("check", str(p))
    assert r.returncode == 2 and "not a mesostructure file" in r.stderr
    r = run("pack", os.path.join(EX, "paper_5_2.toml"), "-o", str(tmp_path / "no" / "o.json"))
    assert r.returncode == 2 and "output folder does not exist" in r.stderr
