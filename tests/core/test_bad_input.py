"""Issue 10: hostile input to ``pack``, ``report`` and ``check`` and to the mesostructure reader.

Every probe: one line on stderr naming the key or file, no traceback, the documented exit code, nothing written
(and no temporary ``.mesopack-*.json`` left), the old output intact.
"""

import copy
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from core_common import ROOT, SMALL
from freecad.mesopack.core import Mesostructure, MesostructureError, MixError, mix_from_dict
from freecad.mesopack.core.report import grading_errors, summary
from freecad.mesopack.core.verify import check_mesostructure


TIMEOUT = 60


def run(*args, timeout=TIMEOUT):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "freecad.mesopack", *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


def one_line(r, code, *words):
    assert r.returncode == code, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr


def no_files(folder, out):
    assert not os.path.exists(out)
    assert not [p for p in os.listdir(folder) if p.startswith(".mesopack-")]


# ---------------------------------------------------------------------------------------------- CLI pack
PACK_BAD = {
    # absurd sizes: estimated before anything is allocated
    "size 1e308": (("size = [50.0, 50.0, 50.0]", "size = 1e308"), "specimen.size"),
    "size 1e6": (("size = [50.0, 50.0, 50.0]", "size = [1e6, 1e6, 1e6]"), "specimen.size"),
    "class_step 1e-9": (("classes = [8.0, 4.0]", "class_step = 1e-9"), "grading.class_step"),
    "ratio 1e308": (("ratios = [2.0, 1.5, 1.0]", "ratios = [1e308, 1.5, 1.0]"), "shapes[0].prototypes[0].ratios"),
    "ratio L/E 1e6": (("ratios = [2.0, 1.5, 1.0]", "ratios = [1e6, 1.0, 1.0]"), "shapes[0].prototypes[0].ratios"),
    # silently accepted before
    "sieve row with a string": (('type = "fuller"', 'type = "sieve"\nsieves = [["4", 30.0], [12.0, 100.0]]'),
                                "grading.sieves[0]"),
    # IndexError before
    "min_gap 100": (("min_gap = 0.1", "min_gap = 100"), "packing.min_gap"),
    # 0 inclusions written before
    "volume_fraction 1e-5": (("volume_fraction = 0.25", "volume_fraction = 1e-5"), "packing.volume_fraction"),
    # endless runs before
    "n_max 1e300": (("seed = 2", "seed = 2\nn_max = 1e300"), "packing.n_max"),
    "n_max 1e9": (("seed = 2", "seed = 2\nn_max = 1000000000"), "packing.n_max"),
    # hostile numbers
    "min_gap 401 digits": (("min_gap = 0.1", "min_gap = " + "9" * 401), "packing.min_gap"),
    "min_gap 5001 digits": (("min_gap = 0.1", "min_gap = " + "9" * 5001), "bad.toml"),
    "nested brackets": (("classes = [8.0, 4.0]", "classes = " + "[" * 100000 + "]" * 100000), "bad.toml"),
    "size 401 digits": (("size = [50.0, 50.0, 50.0]", "size = [50.0, " + "9" * 401 + ", 50.0]"), "specimen.size"),
    "sieve 401 digits": (('type = "fuller"', 'type = "sieve"\nsieves = [[4.0, 30.0], [' + "9" * 401 + ', 100.0]]'),
                         "grading.sieves[1]"),
}


@pytest.mark.parametrize("name", sorted(PACK_BAD))
def test_pack_hostile_mix_one_line_exit_2_nothing_written(tmp_path, name):
    (old, new), key = PACK_BAD[name]
    assert old in SMALL
    mix = tmp_path / "bad.toml"
    mix.write_text(SMALL.replace(old, new, 1))
    out = tmp_path / "o.json"
    t = time.monotonic()
    r = run("pack", str(mix), "-o", str(out), "-q")
    assert time.monotonic() - t < TIMEOUT
    one_line(r, 2, key)
    no_files(tmp_path, out)


def test_population_estimate_does_not_change_normal_mixes():
    import tomllib
    m = mix_from_dict(tomllib.loads(SMALL))
    est = sum(n for n, _c, _p in m.estimated_counts())
    cnt = sum(p["count"] for c in m.class_targets() for p in c["prototypes"])
    assert abs(est - cnt) < 1.0 and cnt > 100
    for path in ("paper_5_1.toml", "paper_5_2.toml", "fuller_5_20_ellipsoids.toml"):
        from freecad.mesopack.core import load_mix
        load_mix(os.path.join(ROOT, "examples", path))  # still accepted


# ---------------------------------------------------------------------------------------------- output paths
@pytest.fixture
def mix(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(SMALL.replace("volume_fraction = 0.25", "volume_fraction = 0.05"))
    return p


def test_output_path_is_a_folder_empty_device_or_the_mix(tmp_path, mix):
    (tmp_path / "d").mkdir()
    for out, word in ((str(tmp_path / "d"), "is a folder"), ("", "is empty"), ("/dev/stdout", "not a regular file"),
                      (str(mix), "is the input file"), (str(tmp_path / "no" / "o.json"), "does not exist")):
        before = mix.read_bytes()
        r = run("pack", str(mix), "-o", out, "-q")
        one_line(r, 2, word)
        assert "take-and-place" not in r.stdout  # refused before packing
        assert mix.read_bytes() == before
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".mesopack-")]
    assert sorted(os.listdir(tmp_path)) == ["d", "m.toml"]


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders")
def test_output_folder_not_writable(tmp_path, mix):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = run("pack", str(mix), "-o", str(ro / "o.json"), "-q")
        one_line(r, 2, "not writable")
    finally:
        ro.chmod(0o755)


def test_write_failure_is_one_line(tmp_path, mix, monkeypatch, capsys):
    """A full disk (ENOSPC at write time): one line, exit 2, no partial or temporary file."""
    import errno

    from freecad.mesopack import cli
    from freecad.mesopack.core import mesostructure

    real_fdopen = os.fdopen

    class Full:
        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

        def write(self, s):
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(mesostructure.os, "fdopen", lambda fd, mode: Full(real_fdopen(fd, mode)))
    out = tmp_path / "o.json"
    assert cli.main(["pack", str(mix), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "No space left" in err and len(err.strip().splitlines()) == 1
    no_files(tmp_path, out)


def test_written_file_follows_the_umask(tmp_path, mix):
    out = tmp_path / "o.json"
    env = dict(os.environ, PYTHONPATH=ROOT)
    code = "import os, sys; os.umask(0o027); from freecad.mesopack.cli import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run([sys.executable, "-c", code, "pack", str(mix), "-o", str(out), "-q"], env=env,
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert (out.stat().st_mode & 0o777) == 0o640
    r = subprocess.run([sys.executable, "-c", code.replace("0o027", "0o022"), "pack", str(mix), "-o", str(out),
                        "-q"], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0 and (out.stat().st_mode & 0o777) == 0o644


def test_symlink_output_writes_the_target(tmp_path, mix):
    real = tmp_path / "real.json"
    real.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    r = run("pack", str(mix), "-o", str(link), "-q")
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and json.loads(real.read_text())["format"] == "mesopack.mesostructure"


# ---------------------------------------------------------------------------------------------- signals
def _default_sigint():
    # as at a terminal: a test run started in the background (CI: `nohup ... &`) inherits SIGINT ignored, and
    # Python keeps an ignored SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_handler(p, sig, timeout=TIMEOUT):
    """Wait until process ``p`` has a handler for ``sig`` (Linux: the SigCgt mask in /proc/PID/status), or ends."""
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < timeout:
        try:
            with open(f"/proc/{p.pid}/status") as f:
                caught = next((int(ln.split()[1], 16) for ln in f if ln.startswith("SigCgt:")), 0)
        except OSError:
            return
        if caught >> (int(sig) - 1) & 1:
            return
        time.sleep(0.01)


def _start(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.Popen([sys.executable, "-m", "freecad.mesopack", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_default_sigint)


@pytest.mark.parametrize("sig,code,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
@pytest.mark.parametrize("delay", [0.3, 1.5])
def test_signal_one_line_old_output_intact(tmp_path, sig, code, word, delay):
    mix = tmp_path / "big.toml"
    mix.write_text(SMALL.replace("[50.0, 50.0, 50.0]", "[90.0, 90.0, 90.0]").replace("0.25", "0.6"))
    out = tmp_path / "o.json"
    out.write_text("OLD")
    p = _start(["pack", str(mix), "-o", str(out), "-q"], tmp_path)
    # the delay counts from when MesoPack's code runs: before that the interpreter (and on FreeCAD 1.0 its own
    # 'freecad' package) is still starting, and Python's defaults apply (a loaded machine took more than 0.3 s)
    _wait_for_handler(p, signal.SIGTERM)
    time.sleep(delay)
    p.send_signal(sig)
    try:
        _out, err = p.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        raise
    if p.returncode == 0:  # finished before the signal: nothing to check
        pytest.skip("the packing finished before the signal")
    assert p.returncode == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and word in err, err
    assert out.read_text() == "OLD"
    assert not [q for q in os.listdir(tmp_path) if q.startswith(".mesopack-")]


def test_sigterm_while_writing_leaves_no_temporary_file(tmp_path, monkeypatch):
    """The handler raises in the main thread while the file is written: the temporary file is removed."""
    from freecad.mesopack import cli
    from freecad.mesopack.core import mesostructure

    d = good()
    m = Mesostructure.from_dict(d)
    out = tmp_path / "o.json"
    out.write_text("OLD")
    real_replace = os.replace

    def slow_replace(a, b):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives between writing and the rename
        time.sleep(0.1)
        real_replace(a, b)

    old = signal.signal(signal.SIGTERM, cli._on_term)
    monkeypatch.setattr(mesostructure.os, "replace", slow_replace)
    try:
        with pytest.raises(cli._Terminated):
            m.save(str(out))
    finally:
        signal.signal(signal.SIGTERM, old)
    assert out.read_text() == "OLD"
    assert not [q for q in os.listdir(tmp_path) if q.startswith(".mesopack-")]


# ---------------------------------------------------------------------------------------------- meso files
def good():
    r = np.eye(3).tolist()
    return {"format": "mesopack.mesostructure", "version": 1, "units": "mm",
            "domain": {"origin": [0, 0, 0], "size": [20, 20, 20], "boundary": "inside"},
            "min_gap": 0.1, "wall_gap": 0.0,
            "target": {"volume_fraction": 0.1, "size_range": [4, 8], "grading": [[4, 50], [8, 100]],
                       "interpolation": "linear"},
            "inclusions": [{"sieve": 4.0, "center": [5, 5, 5], "semi_axes": [3, 2, 1], "axes": r},
                           {"sieve": 4.0, "center": [14, 14, 14], "semi_axes": [2, 2, 2], "axes": r}],
            "stats": {"classes": [{"sieve": 4.0, "target_count": 2, "target_volume": 30.0}]}}


def edit(path, value):
    d = copy.deepcopy(good())
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


MESO_BAD = {
    "sieve true": (("inclusions", 0, "sieve"), True, "inclusion 0: 'sieve'"),
    "center strings": (("inclusions", 1, "center"), ["1", "2", "3"], "inclusion 1: 'center'"),
    "semi_axes string": (("inclusions", 1, "semi_axes"), "222", "inclusion 1: 'semi_axes'"),
    "axes bools": (("inclusions", 0, "axes"), [[True, False, False], [0, 1, 0], [0, 0, 1]], "inclusion 0: 'axes'"),
    "origin strings": (("domain", "origin"), ["0", "0", "0"], "domain.origin"),
    "min_gap 401 digits": (("min_gap",), int("9" * 401), "min_gap"),
    "wall_gap string": (("wall_gap",), "0", "wall_gap"),
    "target empty": (("target",), {}, "target.volume_fraction"),
    "target.grading garbage": (("target", "grading"), [["a", 1], [2]], "target.grading"),
    "target.grading number": (("target", "grading"), 7, "target.grading"),
    "target.grading decreasing": (("target", "grading"), [[4, 100], [8, 50]], "target.grading"),
    "target.size_range garbage": (("target", "size_range"), {"a": 1}, "target.size_range"),
    "target.volume_fraction string": (("target", "volume_fraction"), "0.1", "target.volume_fraction"),
    "target.interpolation": (("target", "interpolation"), "cubic", "target.interpolation"),
}


@pytest.mark.parametrize("name", sorted(MESO_BAD))
def test_mesostructure_hostile_fields(name):
    path, value, word = MESO_BAD[name]
    with pytest.raises(MesostructureError, match=".*" + word.replace("(", r"\(").replace(".", r"\.")):
        Mesostructure.from_dict(edit(path, value))
    assert word in str(pytest.raises(MesostructureError, Mesostructure.from_dict, edit(path, value)).value)


@pytest.mark.parametrize("cmd", ["report", "check"])
@pytest.mark.parametrize("name", sorted(MESO_BAD))
def test_report_check_hostile_files_one_line(tmp_path, cmd, name):
    path, value, word = MESO_BAD[name]
    p = tmp_path / "x.json"
    p.write_text(json.dumps(edit(path, value)))
    one_line(run(cmd, str(p)), 2, word)


@pytest.mark.parametrize("cmd", ["report", "check"])
@pytest.mark.parametrize("text", ["5001 digits", "nested"])
def test_report_check_unparsable_json_one_line(tmp_path, cmd, text):
    p = tmp_path / "x.json"
    if text == "nested":
        p.write_text("[" * 100000 + "]" * 100000)
    else:
        p.write_text(json.dumps(good()).replace('"min_gap": 0.1', '"min_gap": ' + "9" * 5001))
    one_line(run(cmd, str(p)), 2, "not a JSON mesostructure")


def test_zero_inclusions_read_report_check():
    d = edit(("inclusions",), [])
    m = Mesostructure.from_dict(d)
    assert len(m) == 0 and m.centers.shape == (0, 3) and m.axes.shape == (0, 3, 3)
    assert m.volume_fraction() == 0.0
    m2 = Mesostructure.from_json(m.to_json())
    assert len(m2) == 0
    res = check_mesostructure(m)
    assert len(res["pairs"]) == 0 and len(res["walls"]) == 0 and res["pairs_tested"] == 0
    assert any("inclusions: 0" in line for line in summary(m, m.extra.get("stats")))
    d.pop("stats")
    ge = grading_errors(Mesostructure.from_dict(d))
    assert ge["sieves"] == []
    # the in-memory constructor too (what api.build gets)
    Mesostructure(origin=[0, 0, 0], size=[1, 1, 1], boundary="inside", min_gap=0, wall_gap=0, target={},
                  sieve=[], centers=[], semi_axes=[], axes=[]).validate()


@pytest.mark.parametrize("cmd", ["report", "check"])
def test_zero_inclusions_cli(tmp_path, cmd):
    p = tmp_path / "x.json"
    p.write_text(json.dumps(edit(("inclusions",), [])))
    r = run(cmd, str(p))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "0 inclusions" in r.stdout or "inclusions: 0" in r.stdout


@pytest.mark.parametrize("stats", [7, "x", {"classes": 3}, {"classes": [1, "a", {"sieve": "4"}]},
                                   {"classes": [{"sieve": 4.0, "target_count": "x", "target_volume": [1]}]}])
def test_report_garbage_stats(tmp_path, stats):
    m = Mesostructure.from_dict(edit(("stats",), stats))
    assert summary(m, m.extra.get("stats"))
    p = tmp_path / "x.json"
    p.write_text(json.dumps(edit(("stats",), stats)))
    r = run("report", str(p))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr


def test_mix_huge_and_odd_numbers_are_mix_errors():
    import tomllib
    base = tomllib.loads(SMALL)
    for key, v in (("min_gap", 10 ** 400), ("n_max", 10 ** 400), ("seed", 10 ** 30), ("n_max", 10 ** 6)):
        d = copy.deepcopy(base)
        d["packing"][key] = v
        with pytest.raises(MixError, match=f"packing.{key}"):
            mix_from_dict(d)


# ---------------------------------------------------------------------------------------------- bounded time
def test_strict_077_without_time_budget_terminates(tmp_path):
    """--strict --fraction 0.77 and no max_time: the jammed compaction is detected as stalled (it used to run on
    for many minutes); exit 3, nothing written."""
    mix = tmp_path / "m.toml"
    mix.write_text(SMALL.replace("[50.0, 50.0, 50.0]", "[30.0, 30.0, 30.0]"))
    out = tmp_path / "o.json"
    t = time.monotonic()
    r = run("pack", str(mix), "-o", str(out), "--strict", "--fraction", "0.77", "-q", timeout=400)
    assert r.returncode == 3, r.stderr[-2000:]
    assert time.monotonic() - t < 400
    assert "not reached" in r.stderr and "Traceback" not in r.stderr
    no_files(tmp_path, out)


# ---------------------------------------------------------------------------------------------- the sweep
def test_version_true_is_not_version_1():
    """Found by tools/hostile.py: "version": true was read as version 1 (True == 1)."""
    with pytest.raises(MesostructureError, match="unsupported mesostructure version True"):
        Mesostructure.from_dict(edit(("version",), True))
    assert len(Mesostructure.from_dict(edit(("version",), 1))) == 2


def test_hostile_sweep_of_the_readers_finds_nothing():
    """tools/hostile.py --quick: every mix and mesostructure probe (strings, booleans, NaN/inf, huge integers,
    nesting, empty and zero inclusions, absurd sizes) is refused with one line or accepted where it may be, each
    within 10 s."""
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    try:
        import hostile
    finally:
        sys.path.remove(os.path.join(ROOT, "tools"))
    n, findings = hostile.sweep_readers(limit=10.0)
    assert n > 400
    assert [str(f) for f in findings] == []


def test_box_volume_overflow_gives_no_numpy_warning():
    """Found by tools/hostile.py (--freecad, Length = 1e308): numpy's "overflow encountered in reduce" was printed
    before the one-line refusal."""
    import tomllib
    import warnings
    d = tomllib.loads(SMALL)
    d["specimen"]["size"] = [1e308, 1e308, 50.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MixError, match="the specimen.s volume is not a finite number"):
            mix_from_dict(d)


@pytest.mark.parametrize("sig,code,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_signal_while_the_modules_load(tmp_path, sig, code, word):
    """A signal before cli.main runs (FreeCAD 1.0 run, load 11: SIGTERM 0.3 s after the start killed the CLI
    without a word, exit -15; a SIGINT was lost and the packing ran on past 60 s): the entry point's early handler
    answers with one line and 130/143. Loading is held here after freecad.mesopack.__main__ has been imported."""
    code_txt = ("import sys, time; sys.argv = ['mesopack', 'pack', 'm.toml']; "
                "import freecad.mesopack.__main__; print('ready', flush=True); time.sleep(30)")
    env = dict(os.environ, PYTHONPATH=ROOT)
    p = subprocess.Popen([sys.executable, "-c", code_txt], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, preexec_fn=_default_sigint, cwd=tmp_path)
    for line in p.stdout:  # (FreeCAD 1.0's own freecad package may print a line first)
        if line.strip() == "ready":
            break
    t = time.monotonic()
    p.send_signal(sig)
    _out, err = p.communicate(timeout=TIMEOUT)
    assert time.monotonic() - t < 10
    assert p.returncode == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and word in err, err
