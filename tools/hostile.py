#!/usr/bin/python3
"""Hostile-input sweep (issue 10): probe the mix reader, the mesostructure reader, the CLI and (with FreeCAD) the
API and the document properties with absurd sizes, strings and booleans for numbers, NaN/inf, huge integers,
deep nesting, empty and zero inclusions, and signals. Report every traceback, every value accepted that must be
refused, and every run longer than the time limit.

    /usr/bin/python3 tools/hostile.py                 # reader probes in-process, then the CLI ones
    /usr/bin/python3 tools/hostile.py --quick         # reader probes only (what tests/core/test_hostile.py runs)
    /usr/bin/python3 tools/hostile.py --freecad       # also api.generate/api.build and the document properties
    /usr/bin/python3 tools/hostile.py --limit 60 -v   # time limit per probe (s), list every probe

Exit 0 when nothing was found, 1 otherwise (each finding on one line: layer, probe, what happened).

What counts as refused: the reader raises its own error (``MixError``, ``MesostructureError``) with a one-line
message; the CLI exits 2 (bad input) with one line on stderr and no traceback, 130/143 after SIGINT/SIGTERM; a
document property keeps its value and says "Invalid mix" in ``Status`` (or FreeCAD refuses the assignment), and a
recompute fails in bounded time keeping the packing. Values marked *must refuse* (a string or a boolean for a
number, NaN, inf, nesting, a table for a number) are findings when accepted; the others (0, negative, huge) may be
accepted when the mix stays packable, and must then pack within the time limit.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

#: a small mix that packs in about a second (the same as tests/core/core_common.SMALL)
BASE = {
    "specimen": {"size": [30.0, 30.0, 30.0], "origin": [0.0, 0.0, 0.0], "boundary": "inside"},
    "packing": {"volume_fraction": 0.2, "min_gap": 0.1, "wall_gap": 0.0, "n_max": 100, "seed": 2,
                "dislocation": True, "densify": True, "max_time": 0.0},
    "grading": {"type": "fuller", "dmax": 12.0, "size_range": [4.0, 12.0], "classes": [8.0, 4.0]},
    "shapes": [{"prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]}],
}

NESTED = 100000

#: (label, value, must_refuse): what goes where a number (or a list of numbers) belongs
NUMBER_VALUES = [
    ("string", "1", True), ("empty string", "", True), ("true", True, True), ("false", False, True),
    ("nan", math.nan, True), ("inf", math.inf, True), ("-inf", -math.inf, True), ("table", {}, True),
    ("list", [1.0], True), ("nested", None, True),  # None: NESTED brackets (built where needed)
    ("zero", 0, False), ("negative", -1.0, False), ("tiny", 1e-300, False), ("1e308", 1e308, False),
    ("2**63", 2 ** 63, False), ("401 digits", int("9" * 401), False), ("-401 digits", -int("9" * 401), False),
]

SCALARS = ["packing.volume_fraction", "packing.min_gap", "packing.wall_gap", "packing.n_max", "packing.seed",
           "packing.max_time", "grading.dmax", "shapes[0].prototypes[0].share", "grading.class_step"]
VECTORS = ["specimen.size", "specimen.origin", "grading.size_range", "grading.classes",
           "shapes[0].prototypes[0].ratios"]
SWITCHES = ["packing.dislocation", "packing.densify"]


class Finding:
    def __init__(self, layer, probe, what):
        self.layer, self.probe, self.what = layer, probe, what

    def __str__(self):
        return f"{self.layer}: {self.probe}: {self.what}"


# ---------------------------------------------------------------------------------------------- helpers
def _nested():
    v = []
    for _ in range(50):  # deep enough for every reader here; the TOML/JSON texts get NESTED levels
        v = [v]
    return v


def _parts(path):
    out = []
    for part in path.split("."):
        while "[" in part:
            name, rest = part.split("[", 1)
            if name:
                out.append(name)
            idx, part = rest.split("]", 1)
            out.append(int(idx))
        if part:
            out.append(part)
    return out


def set_path(d, path, value):
    """A deep copy of ``d`` with ``path`` ("shapes[0].prototypes[0].ratios") set (None: removed)."""
    d = copy.deepcopy(d)
    keys = _parts(path)
    node = d
    for k in keys[:-1]:
        node = node[k]
    if value is _REMOVE:
        node.pop(keys[-1], None)
    else:
        node[keys[-1]] = value
    return d


_REMOVE = object()


def mix_probes():
    """[(name, mix dict or text, must_refuse)]: every scalar, vector and switch of BASE with the hostile values,
    and whole-mix shapes (empty tables, zero inclusions, absurd sizes)."""
    probes = []
    for path in SCALARS + VECTORS:
        for label, v, refuse in NUMBER_VALUES:
            v = _nested() if label == "nested" else v
            d = set_path(BASE, path, v)
            if path == "grading.class_step":
                d = set_path(d, "grading.classes", _REMOVE)
            probes.append((f"{path} = {label}", d, refuse))
        if path in VECTORS:
            for label, v in (("strings", ["1", "2", "3"]), ("bools", [True, True, True]),
                             ("nan item", [1, math.nan, 1]), ("empty list", []), ("one item", [5.0]),
                             ("nested items", [[1], [2], [3]])):
                probes.append((f"{path} = {label}", set_path(BASE, path, v), True))
    for path in SWITCHES:
        for label, v in (("1", 1), ("string", "true"), ("nan", math.nan), ("none table", {})):
            probes.append((f"{path} = {label}", set_path(BASE, path, v), True))
    sieve = set_path(BASE, "grading", {"type": "sieve", "sieves": [[4.0, 30.0], [12.0, 100.0]],
                                       "size_range": [4.0, 12.0], "classes": [8.0, 4.0]})
    for label, rows in (("a string", [["4", 30.0], [12.0, 100.0]]), ("a bool", [[True, 30.0], [12.0, 100.0]]),
                        ("nan", [[4.0, math.nan], [12.0, 100.0]]), ("inf sieve", [[4.0, 30.0], [math.inf, 100.0]]),
                        ("one row", [[12.0, 100.0]]), ("empty", []), ("three columns", [[4, 30, 1], [12, 100, 1]]),
                        ("decreasing", [[4.0, 90.0], [12.0, 10.0]]), ("above 100 %", [[4.0, 30.0], [12.0, 130.0]]),
                        ("nested", _nested()), ("401 digits", [[4.0, 30.0], [int("9" * 401), 100.0]]),
                        ("a table", {"4": 30})):
        probes.append((f"grading.sieves with {label}", set_path(sieve, "grading.sieves", rows), True))
    for label, d in (("empty dict", {}), ("a list", [1, 2]), ("a string", "mix"), ("empty tables",
                     {"specimen": {}, "packing": {}, "grading": {}, "shapes": []}),
                     ("no shapes", set_path(BASE, "shapes", [])), ("shapes a number", set_path(BASE, "shapes", 3)),
                     ("prototypes empty", set_path(BASE, "shapes[0].prototypes", [])),
                     ("specimen a list", set_path(BASE, "specimen", [1])),
                     ("unknown key", set_path(BASE, "packing.bogus", 1)),
                     ("size 1e6 box", set_path(BASE, "specimen.size", [1e6, 1e6, 1e6])),
                     ("size 1e308", set_path(BASE, "specimen.size", 1e308)),
                     ("class_step 1e-9", set_path(set_path(BASE, "grading.classes", _REMOVE), "grading.class_step",
                                                  1e-9)),
                     ("L/E 1e6", set_path(BASE, "shapes[0].prototypes[0].ratios", [1e6, 1.0, 1.0])),
                     ("fraction 1e-5 (zero inclusions)", set_path(BASE, "packing.volume_fraction", 1e-5)),
                     ("min_gap larger than the box", set_path(BASE, "packing.min_gap", 100.0)),
                     ("n_max 1e300", set_path(BASE, "packing.n_max", 1e300))):
        probes.append((f"mix {label}", d, True))
    return probes


def meso_good():
    r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return {"format": "mesopack.mesostructure", "version": 1, "units": "mm",
            "domain": {"origin": [0, 0, 0], "size": [20, 20, 20], "boundary": "inside"},
            "min_gap": 0.1, "wall_gap": 0.0,
            "target": {"volume_fraction": 0.1, "size_range": [4, 8], "grading": [[4, 50], [8, 100]],
                       "interpolation": "linear"},
            "inclusions": [{"sieve": 4.0, "center": [5, 5, 5], "semi_axes": [3, 2, 1], "axes": r},
                           {"sieve": 4.0, "center": [14, 14, 14], "semi_axes": [2, 2, 2], "axes": r}]}


MESO_SCALARS = ["min_gap", "wall_gap", "version", "target.volume_fraction", "inclusions[0].sieve"]
MESO_VECTORS = ["domain.origin", "domain.size", "inclusions[0].center", "inclusions[1].semi_axes",
                "target.size_range"]


def meso_probes():
    """[(name, mesostructure dict, must_refuse)]."""
    g = meso_good()
    probes = []
    for path in MESO_SCALARS:
        for label, v, refuse in NUMBER_VALUES:
            v = _nested() if label == "nested" else v
            if path in ("min_gap", "wall_gap") and label in ("zero",):
                refuse = False
            probes.append((f"{path} = {label}", set_path(g, path, v), refuse))
    for path in MESO_VECTORS:
        for label, v in (("strings", ["1", "2", "3"]), ("bools", [True, True, True]), ("nan item", [1, math.nan, 1]),
                         ("inf item", [1, math.inf, 1]), ("empty", []), ("number", 5), ("nested", _nested())):
            probes.append((f"{path} = {label}", set_path(g, path, v), True))
    for label, v in (("bools", [[True, False, False], [0, 1, 0], [0, 0, 1]]), ("not orthonormal", [[1, 0, 0]] * 3),
                     ("left-handed", [[1, 0, 0], [0, 1, 0], [0, 0, -1]]), ("nan", [[math.nan] * 3] * 3),
                     ("2x3", [[1, 0, 0], [0, 1, 0]]), ("a string", "eye")):
        probes.append((f"inclusions[0].axes = {label}", set_path(g, "inclusions[0].axes", v), True))
    for label, d, refuse in (
            ("zero inclusions", set_path(g, "inclusions", []), False),
            ("inclusions a table", set_path(g, "inclusions", {}), True),
            ("inclusion a number", set_path(g, "inclusions", [3]), True),
            ("target empty", set_path(g, "target", {}), True),
            ("target garbage grading", set_path(g, "target.grading", [["a", 1], [2]]), True),
            ("format wrong", set_path(g, "format", "x"), True),
            ("domain missing", set_path(g, "domain", _REMOVE), True),
            ("boundary odd", set_path(g, "domain.boundary", "open"), True),
            ("semi_axes not sorted", set_path(g, "inclusions[1].semi_axes", [1, 2, 3]), True),
            ("semi_axes negative", set_path(g, "inclusions[1].semi_axes", [2, 2, -2]), True),
            ("stats garbage", set_path(g, "stats", {"classes": [1, "a", {"sieve": "4"}]}), False),
            ("stats a string", set_path(g, "stats", "x"), False)):
        probes.append((label, d, refuse))
    return probes


# ---------------------------------------------------------------------------------------------- in-process
def _one_line(msg):
    return bool(str(msg).strip()) and "\n" not in str(msg).strip()


def run_reader(name, fn, value, must_refuse, expected_error, limit):
    """Call ``fn(value)``: a finding for an unexpected exception, an accepted must-refuse value, a message that
    is not one line, a call longer than ``limit``."""
    t = time.monotonic()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fn(value)
        outcome = None
    except expected_error as e:
        outcome = e
    except RecursionError:
        return f"RecursionError ({time.monotonic() - t:.1f} s)"
    except Exception as e:  # noqa: BLE001 - what the sweep looks for
        return f"{type(e).__name__}: {str(e)[:200]}"
    dt = time.monotonic() - t
    if dt > limit:
        return f"took {dt:.1f} s (limit {limit:g} s)"
    if outcome is None:
        return "accepted (must be refused)" if must_refuse else None
    if not _one_line(outcome):
        return f"message is not one line: {str(outcome)[:200]!r}"
    return None


def sweep_readers(limit=10.0, verbose=False):
    """The mix and mesostructure readers in-process. Returns (probe count, [Finding])."""
    from freecad.mesopack.core import Mesostructure, MesostructureError, MixError, mix_from_dict
    from freecad.mesopack.core.report import summary
    from freecad.mesopack.core.verify import check_mesostructure
    findings, n = [], 0
    for name, d, refuse in mix_probes():
        n += 1
        what = run_reader(name, mix_from_dict, d, refuse, MixError, limit)
        if what:
            findings.append(Finding("mix_from_dict", name, what))
        if verbose:
            print(f"  mix_from_dict {name}: {what or 'ok'}")

    def read_report_check(d):
        m = Mesostructure.from_dict(d)
        summary(m, m.extra.get("stats"))
        check_mesostructure(m)

    for name, d, refuse in meso_probes():
        n += 1
        what = run_reader(name, read_report_check, d, refuse, MesostructureError, limit)
        if what:
            findings.append(Finding("Mesostructure.from_dict", name, what))
        if verbose:
            print(f"  Mesostructure.from_dict {name}: {what or 'ok'}")
    return n, findings


# ---------------------------------------------------------------------------------------------- CLI
def toml_text(d):
    """TOML for a mix dict, by the writer the panel uses (``core.mix_to_toml``); None when TOML cannot hold it (a
    huge integer, None, not a dict)."""
    from freecad.mesopack.core import mix_to_toml
    if not isinstance(d, dict):
        return None
    try:
        return mix_to_toml(d)
    except (ValueError, TypeError, RecursionError):
        return None


def cli(args, timeout, env=None, signal_after=None, sig=None):
    e = dict(os.environ, PYTHONPATH=ROOT)
    e.update(env or {})
    t = time.monotonic()
    p = subprocess.Popen([sys.executable, "-m", "freecad.mesopack", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=e)
    try:
        if signal_after is not None:
            try:
                p.wait(timeout=signal_after)
            except subprocess.TimeoutExpired:
                p.send_signal(sig)
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        return None, out, err, time.monotonic() - t
    return p.returncode, out, err, time.monotonic() - t


def judge_cli(code, err, dt, limit, refuse, folder, out):
    if code is None:
        return f"still running after {limit:g} s (killed)"
    if "Traceback" in err:
        return f"traceback (exit {code}): {err.strip().splitlines()[-1][:200]}"
    if code in (0, 1, 3):
        if refuse:
            return f"accepted (exit {code}, must be refused)"
        return None
    if code == 2:
        lines = err.strip().splitlines()
        if len(lines) != 1:
            return f"exit 2 with {len(lines)} lines on stderr"
        if os.path.exists(out):
            return "exit 2 but the output was written"
        if [q for q in os.listdir(folder) if q.startswith(".mesopack-")]:
            return "exit 2 and a temporary file was left"
        return None
    return f"exit {code}: {err.strip()[-200:]!r}"


def sweep_cli(limit=60.0, verbose=False):
    """``pack`` on every mix probe TOML can hold, ``report``/``check`` on every mesostructure probe, the unparsable
    files and signals. Returns (probe count, [Finding])."""
    findings, n = [], 0
    with tempfile.TemporaryDirectory(prefix="mesopack-hostile-") as tmp:
        for name, d, refuse in mix_probes():
            text = toml_text(d)
            if text is None:
                continue
            n += 1
            folder = tempfile.mkdtemp(dir=tmp)
            mix, out = os.path.join(folder, "m.toml"), os.path.join(folder, "o.json")
            with open(mix, "w") as f:
                f.write(text)
            code, _o, err, dt = cli(["pack", mix, "-o", out, "-q"], limit)
            what = judge_cli(code, err, dt, limit, refuse, folder, out)
            if what:
                findings.append(Finding("cli pack", name, what))
            if verbose:
                print(f"  pack {name}: exit {code} {dt:.1f} s: {what or 'ok'}")
        texts = [("nested brackets", "[" * NESTED + "]" * NESTED, True),
                 ("5001-digit min_gap", json.dumps(meso_good()).replace('"min_gap": 0.1', '"min_gap": ' + "9" * 5001),
                  True),
                 ("empty file", "", True), ("binary", "\x00\xff\xfe", True)]
        for name, d, refuse in meso_probes():
            try:
                texts.append((name, json.dumps(d), refuse))
            except (ValueError, RecursionError):
                continue
        for name, text, refuse in texts:
            for cmd in ("report", "check"):
                n += 1
                folder = tempfile.mkdtemp(dir=tmp)
                p = os.path.join(folder, "x.json")
                with open(p, "w", errors="surrogateescape") as f:
                    f.write(text)
                code, _o, err, dt = cli([cmd, p], limit)
                what = judge_cli(code, err, dt, limit, refuse, folder, os.path.join(folder, "none"))
                if cmd == "check" and code == 1 and not refuse:
                    what = None
                if what:
                    findings.append(Finding(f"cli {cmd}", name, what))
                if verbose:
                    print(f"  {cmd} {name}: exit {code} {dt:.1f} s: {what or 'ok'}")
        n_sig, f_sig = sweep_signals(limit, verbose)
        n += n_sig
        findings += f_sig
    return n, findings


def sweep_signals(limit=60.0, verbose=False):
    """SIGINT and SIGTERM at four moments of a pack that takes some seconds (a 90 mm box at 0.6): one line,
    130/143, the old output intact, no temporary file (exit 0 when it finished first). Returns (probe count,
    [Finding])."""
    findings, n = [], 0
    with tempfile.TemporaryDirectory(prefix="mesopack-hostile-") as tmp:
        for sig, code_want in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
            for delay in (0.05, 0.3, 1.5, 3.0):
                n += 1
                folder = tempfile.mkdtemp(dir=tmp)
                mix, out = os.path.join(folder, "m.toml"), os.path.join(folder, "o.json")
                with open(mix, "w") as f:
                    f.write(toml_text(set_path(set_path(BASE, "specimen.size", [90.0, 90.0, 90.0]),
                                                 "packing.volume_fraction", 0.6)))
                with open(out, "w") as f:
                    f.write("OLD")
                code, _o, err, dt = cli(["pack", mix, "-o", out, "-q"], limit, signal_after=delay, sig=sig)
                name = f"{signal.Signals(sig).name} after {delay:g} s"
                what = None
                if code is None:
                    what = f"still running after {limit:g} s"
                elif "Traceback" in err:
                    what = "traceback"
                elif code not in (code_want, 0):
                    what = f"exit {code}"
                elif code == code_want and (len(err.strip().splitlines()) != 1 or open(out).read() != "OLD"):
                    what = "not one line, or the old output changed"
                elif [q for q in os.listdir(folder) if q.startswith(".mesopack-")]:
                    what = "temporary file left"
                if what:
                    findings.append(Finding("cli signal", name, what))
                if verbose:
                    print(f"  signal {name}: exit {code}: {what or 'ok'}")
    return n, findings


# ---------------------------------------------------------------------------------------------- FreeCAD
def _clear(doc):
    for name in [o.Name for o in doc.Objects]:
        if doc.getObject(name) is not None:  # (a Mesostructure takes its outputs with it)
            doc.removeObject(name)


PROPERTY_VALUES = {
    "VolumeFraction": [2.0, -0.5, 0.0, math.nan, math.inf, 1e308, "0.3", True],
    "MinGap": [-1.0, 1e308, math.nan, 100.0, "1"],
    "WallGap": [-1.0, math.inf, 100.0],
    "Length": [-10.0, 0.0, 1e308, 1e6, math.nan],
    "NMax": [0, -5, 2 ** 31 - 1, "x"],
    "Seed": [-1, 2 ** 31 - 1],
    "MaxTime": [-1.0, math.nan, 1e308],
    "Grading": ["{", "[]", "null", json.dumps({"type": "fuller", "dmax": "x"}), "[" * NESTED + "]" * NESTED, ""],
    "Shapes": ["{", "3", json.dumps([{"prototypes": []}]), "[" * NESTED + "]" * NESTED],
    "Packing": ["{", "[]", json.dumps({"format": "x"}), "[" * NESTED + "]" * NESTED],
}


def sweep_freecad(limit=60.0, verbose=False):
    """api.generate/api.build with hostile mixes and files, and every document property set to hostile values
    (then a recompute): FreeCAD must be importable. Returns (probe count, [Finding])."""
    try:
        import FreeCAD
    except ImportError:  # /usr/bin/python3: FreeCAD's lib folder as the app tests use it
        for lib in ("/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib", "/usr/local/lib/freecad/lib"):
            if os.path.isdir(lib) and lib not in sys.path:
                sys.path.append(lib)
        import FreeCAD
    from freecad.mesopack import api
    from freecad.mesopack.core import MesostructureError, MixError
    findings, n = [], 0
    doc = FreeCAD.newDocument("MesoPackHostile")
    try:
        for name, d, refuse in mix_probes()[::7]:
            n += 1
            before = len(doc.Objects)
            t = time.monotonic()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    api.generate(doc, d)
                what = "accepted (must be refused)" if refuse else None
            except MixError as e:
                what = None if _one_line(e) else "message not one line"
                if len(doc.Objects) != before:
                    what = "refused but objects were left in the document"
            except Exception as e:  # noqa: BLE001
                what = f"{type(e).__name__}: {str(e)[:200]}"
            if time.monotonic() - t > limit:
                what = f"took {time.monotonic() - t:.1f} s"
            _clear(doc)
            if what:
                findings.append(Finding("api.generate", name, what))
            if verbose:
                print(f"  api.generate {name}: {what or 'ok'}")
        with tempfile.TemporaryDirectory(prefix="mesopack-hostile-") as tmp:
            for name, d, refuse in meso_probes()[::3]:
                n += 1
                p = os.path.join(tmp, "x.json")
                with open(p, "w") as f:
                    json.dump(d, f)
                try:
                    api.build(doc, p)
                    what = "accepted (must be refused)" if refuse else None
                except (MesostructureError, MixError) as e:
                    what = None if _one_line(e) else "message not one line"
                except Exception as e:  # noqa: BLE001
                    what = f"{type(e).__name__}: {str(e)[:200]}"
                _clear(doc)
                if what:
                    findings.append(Finding("api.build", name, what))
                if verbose:
                    print(f"  api.build {name}: {what or 'ok'}")
        meso = api.generate(doc, BASE)
        good_mix = meso.Proxy.get_mix(meso)
        for prop, values in PROPERTY_VALUES.items():
            for v in values:
                n += 1
                name = f"{prop} = {str(v)[:30]!s}"
                packing, out0 = meso.Packing, sorted((o.Name, len(o.Shape.Solids)) for o in meso.Group)
                what = None
                try:
                    setattr(meso, prop, v)
                    assigned = True
                except Exception:  # noqa: BLE001 - FreeCAD refuses the assignment: refused
                    assigned = False
                if assigned:
                    got = getattr(meso, prop)
                    got = float(getattr(got, "Value", got)) if not isinstance(got, str) else got
                    if isinstance(v, float) and not isinstance(got, str) and got != v and not (
                            math.isnan(v) and math.isnan(got)):
                        what = f"set to {v!r} but holds {got!r} (silently changed)"
                    t = time.monotonic()
                    try:
                        doc.recompute()
                    except Exception as e:  # noqa: BLE001
                        what = f"recompute raised {type(e).__name__}"
                    dt = time.monotonic() - t
                    if dt > limit:
                        what = f"recompute took {dt:.1f} s"
                    invalid = "Invalid" in meso.State
                    status = meso.Status
                    msg = meso.getStatusString()
                    if not what and invalid:
                        if meso.Packing != packing and prop != "Packing":
                            what = "failed recompute changed the packing"
                        elif sorted((o.Name, len(o.Shape.Solids)) for o in meso.Group) != out0:
                            what = "failed recompute changed the outputs"
                        elif not _one_line(msg) or "Traceback" in msg:
                            what = f"status is not one line: {msg[:200]!r}"
                    if not what and invalid and status.startswith("Up to date"):
                        what = f"recompute failed but the status says {status!r}"
                if what:
                    findings.append(Finding("property", name, what))
                if verbose:
                    print(f"  property {name}: {what or 'ok'}")
                # back to the valid mix and packing
                meso.Proxy.set_mix(meso, good_mix)
                if prop == "Packing" or "Invalid" in meso.State or meso.Proxy.is_stale(meso):
                    meso.Proxy.run(meso)
                doc.recompute()
    finally:
        FreeCAD.closeDocument(doc.Name)
    return n, findings


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reader probes only (in-process)")
    ap.add_argument("--freecad", action="store_true", help="also the API and the document properties")
    ap.add_argument("--limit", type=float, default=60.0, help="time limit per probe, s")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    total, findings = 0, []
    t = time.monotonic()
    parts = [("readers", lambda: sweep_readers(min(a.limit, 10.0), a.verbose))]
    if not a.quick:
        parts.append(("cli", lambda: sweep_cli(a.limit, a.verbose)))
    if a.freecad:
        parts.append(("freecad", lambda: sweep_freecad(a.limit, a.verbose)))
    for label, fn in parts:
        t0 = time.monotonic()
        n, f = fn()
        print(f"{label}: {n} probes, {len(f)} findings ({time.monotonic() - t0:.0f} s)")
        total += n
        findings += f
    for f in findings:
        print(f"FINDING {f}")
    print(f"total: {total} probes, {len(findings)} findings, {time.monotonic() - t:.0f} s")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
