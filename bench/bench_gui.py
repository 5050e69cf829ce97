"""Example 5.1 in the FreeCAD GUI: write the objects, rerun, reopen, one 3D frame, triangles, STEP export.

    /usr/bin/python3 bench/bench_gui.py [--mix examples/paper_5_1.toml] [--no-step] [--out DIR]

One command: it packs the mix headless twice (seeds 1 and 2, plain python3, ``python3 -m freecad.mesopack pack``),
then starts FreeCAD under Xvfb (as ``tests/gui/run.sh`` does: a private HOME prepared by
``tests/gui/prepare_home.py``, MesoPack linked into its Mod folder) with this same file as the macro. Inside FreeCAD it

* writes the objects of the first packing into a new document as the GUI does (``proxy.run(obj, meso=...)`` with
  the Re-pack command's progress dialog and the runner's frozen views), then the second packing over them (the
  "rerun": every output gets a new shape);
* measures one frame (``view.redraw()`` + ``Gui.updateGui()``) and one ``saveImage``, and counts the triangles
  drawn (Coin's ``SoGetPrimitiveCountAction`` on the scene graph; hidden objects are not traversed);
* saves, closes and reopens the document (``FreeCAD.openDocument``) and measures its first frame;
* exports the FEM compound to STEP twice: ``api.export`` (one blocking OCCT call) and the Export command (the
  writer in a child ``freecadcmd``, progress and Cancel); ``--no-step`` skips both.

A ``QTimer`` heartbeat (10 ms) runs all the time: the largest gap between two beats inside a phase is how long the
event loop stood still there. It prints a table and writes ``bench_gui.json`` into the out folder (default
``out/bench``). Times on a machine shared with other sessions are loaded: compare runs of the same day.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

HERE = (os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals()
        else os.environ.get("MESOPACK_BENCH_DIR", ""))
ROOT = os.path.dirname(HERE)


# ============================================================================================ inside FreeCAD
def _inside():
    import FreeCAD
    import FreeCADGui as Gui
    from freecad.mesopack.gui.qt import QtCore, QtWidgets

    cfg = json.loads(os.environ["MESOPACK_BENCH_CFG"])
    out = cfg["out"]
    results = {"phases": {}, "freecad": ".".join(FreeCAD.Version()[:3]), "errors": []}
    beats = []
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: beats.append(time.monotonic()))
    timer.start(10)

    def pump(n=5):
        for _ in range(n):
            QtWidgets.QApplication.processEvents()

    def pump_for(s):
        end = time.monotonic() + s
        while time.monotonic() < end:
            QtWidgets.QApplication.processEvents()
            time.sleep(0.005)

    def gap(t0, t1):
        """Largest time between heartbeats (or the phase ends) within [t0, t1]."""
        ts = [t0] + [b for b in beats if t0 < b < t1] + [t1]
        return max(b - a for a, b in zip(ts, ts[1:]))

    def phase(name, t0, t1, **extra):
        results["phases"][name] = dict(time=t1 - t0, gap=gap(t0, t1), **extra)
        FreeCAD.Console.PrintMessage(f"bench: {name}: {t1 - t0:.2f} s, gap {gap(t0, t1):.2f} s {extra}\n")

    def view3d():
        return Gui.ActiveDocument.ActiveView

    def triangles():
        try:
            from pivy import coin
            act = coin.SoGetPrimitiveCountAction()
            act.apply(view3d().getSceneGraph())
            return int(act.getTriangleCount())
        except Exception as e:  # noqa: BLE001
            results["errors"].append(f"triangles: {e}")
            return None

    def frame(name):
        """One redraw of the 3D view, the event loop processing it; then one saveImage (offscreen render)."""
        v = view3d()
        pump_for(0.3)
        t0 = time.monotonic()
        v.redraw()
        Gui.updateGui()
        pump(2)
        t1 = time.monotonic()
        p = os.path.join(out, f"bench_gui_{name.replace(' ', '_')}.png")
        v.saveImage(p, 800, 600, "White")
        t2 = time.monotonic()
        results["phases"][name] = dict(time=t1 - t0, gap=gap(t0, t1), save_image=t2 - t1, triangles=triangles())
        FreeCAD.Console.PrintMessage(f"bench: {name}: {results['phases'][name]}\n")

    def write(obj, meso, name):
        """What the Re-pack command does, with a given packing: progress dialog, frozen views, proxy.run."""
        from freecad.mesopack.gui import commands, runner
        dlg, state, progress, cancel = commands._progress_dialog("bench", "MesoPack", commands.run_with_progress)
        marks = {}
        steps = []

        def prog(done, msg=""):
            now = time.monotonic()
            if str(msg).startswith("writing the document objects") and "write" not in marks:
                marks["write"] = now
            steps.append((now, str(msg)))
            progress(done, msg)
        views = runner.FrozenViews()
        prof = None
        if cfg.get("profile"):
            import cProfile
            prof = cProfile.Profile()
        t0 = time.monotonic()
        try:
            if prof is not None:
                prof.enable()
            obj.Proxy.run(obj, progress=views.wrap(prog), cancel=cancel, meso=meso)
            if prof is not None:
                prof.disable()
                import io
                import pstats
                buf = io.StringIO()
                pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(40)
                with open(os.path.join(out, f"bench_gui_profile_{name.replace(' ', '_')}.txt"), "w") as f:
                    f.write(buf.getvalue())
            t1 = time.monotonic()
        finally:
            views.thaw()
            dlg.close()
        Gui.updateGui()  # the first frame of the new result (the views repaint once, after the thaw)
        pump(2)
        t2 = time.monotonic()
        tw = marks.get("write", t0)
        phase(f"{name}: build solids", t0, tw)
        phase(f"{name}: write objects", tw, t1)
        # the slowest steps of the write phase: time from one progress message to the next, named by the first
        ws = [(t, m) for t, m in steps if t >= tw] + [(t1, "end")]
        slow = sorted(((b[0] - a[0], a[1]) for a, b in zip(ws, ws[1:])), reverse=True)[:3]
        results["phases"][f"{name}: write objects"]["slowest"] = [f"{d:.2f} s after '{m}'" for d, m in slow]
        phase(f"{name}: first frame", t1, t2, triangles=triangles())

    try:
        from freecad.mesopack import api
        from freecad.mesopack.core import load_mesostructure
        from freecad.mesopack.objects.mesostructure import make_mesostructure
        mw = Gui.getMainWindow()
        mw.resize(1500, 1000)
        mw.showNormal()
        pump(10)
        m1, m2 = load_mesostructure(cfg["packings"][0]), load_mesostructure(cfg["packings"][1])
        doc = FreeCAD.newDocument("BenchGui")
        doc.UndoMode = 1  # as in a GUI document (undo on)
        obj = make_mesostructure(doc, m1.extra["mix"])
        Gui.SendMsgToActiveView("ViewFit")
        pump(5)
        view3d().viewIsometric()
        write(obj, m1, "first run")
        view3d().fitAll()
        frame("frame")
        write(obj, m2, "rerun")
        frame("frame after rerun")
        path = os.path.join(out, "bench_gui.FCStd")
        t0 = time.monotonic()
        doc.saveAs(path)
        phase("save", t0, time.monotonic())
        FreeCAD.closeDocument(doc.Name)
        pump_for(0.5)
        t0 = time.monotonic()
        doc = FreeCAD.openDocument(path)
        t1 = time.monotonic()
        Gui.updateGui()
        pump(2)
        t2 = time.monotonic()
        phase("reopen", t0, t1)
        phase("reopen: first frame", t1, t2, triangles=triangles())
        frame("frame after reopen")
        obj = [o for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")][0]
        if cfg.get("step", True):
            t0 = time.monotonic()
            api.export(obj, os.path.join(out, "bench_gui.step"))
            phase("STEP export (api.export)", t0, time.monotonic())
            # the Export command: OCCT's STEP writer in a child freecadcmd, progress and Cancel
            from freecad.mesopack.gui import commands
            Gui.Selection.clearSelection()
            Gui.Selection.addSelection(obj)
            t0 = time.monotonic()
            commands.ExportMesostructure().Activated(path=os.path.join(out, "bench_gui_command.step"))
            phase("STEP export (Export command)", t0, time.monotonic())
        results["inclusions"] = len(m1)
        results["aggregates"] = int(obj.NumberOfAggregates)
    except Exception:  # noqa: BLE001
        import traceback
        results["errors"].append(traceback.format_exc())
    with open(os.path.join(out, "bench_gui.json"), "w") as f:
        json.dump(results, f, indent=1)
    sys.stdout.flush()
    os._exit(0)


# ============================================================================================ the driver
def _table(res):
    lines = [f"FreeCAD {res.get('freecad')}: {res.get('inclusions')} inclusions, {res.get('aggregates')} "
             f"aggregate solids", f"{'phase':32s} {'time s':>8s} {'gap s':>8s} {'saveImage s':>12s} {'triangles':>11s}"]
    for name, p in res["phases"].items():
        tri = p.get("triangles")
        si = p.get("save_image")
        lines.append(f"{name:32s} {p['time']:8.2f} {p['gap']:8.2f} {'' if si is None else f'{si:.2f}':>12s} "
                     f"{'' if tri is None else f'{tri:,}':>11s}")
    return "\n".join(lines)


def main(argv):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mix", default=os.path.join(ROOT, "examples", "paper_5_1.toml"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--no-step", action="store_true", help="skip the STEP export (about 2 min on Example 5.1)")
    ap.add_argument("--profile", action="store_true", help="cProfile of each write (bench_gui_profile_*.txt)")
    ap.add_argument("--freecad", default=os.environ.get("FREECAD", "freecad"))
    ap.add_argument("--timeout", type=int, default=1200)
    a = ap.parse_args(argv)
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    packings = []
    for seed in (1, 2):
        p = os.path.join(out, f"bench_gui_seed{seed}.json")
        if not os.path.exists(p):
            subprocess.check_call([sys.executable, "-m", "freecad.mesopack", "pack", a.mix, "-o", p, "--seed",
                                   str(seed)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                  env=dict(os.environ, PYTHONPATH=ROOT))
        packings.append(p)
    home = tempfile.mkdtemp(prefix="mesopack-bench-gui-home.")
    # the user folder made by the FreeCAD under test, as a first start leaves it (tests/gui/prepare_home.py: no
    # first-start page or migration dialog on 1.1), with the checkout in its Mod folder
    where = os.path.join(home, "appdata.txt")
    subprocess.run([os.environ.get("FREECADCMD", "freecadcmd"), os.path.join(ROOT, "tests", "gui", "prepare_home.py")],
                   env=dict(os.environ, HOME=home, MESOPACK_PREPARE_OUT=where), stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, timeout=300)
    with open(where) as f:
        os.symlink(ROOT, os.path.join(f.read().strip(), "Mod", "MesoPack"))
    res_path = os.path.join(out, "bench_gui.json")
    if os.path.exists(res_path):
        os.remove(res_path)
    env = dict(os.environ, HOME=home, PYTHONDONTWRITEBYTECODE="1", MESOPACK_BENCH_DIR=HERE,
               QTWEBENGINE_CHROMIUM_FLAGS=os.environ.get("QTWEBENGINE_CHROMIUM_FLAGS", "--no-sandbox"),
               MESOPACK_BENCH_CFG=json.dumps({"out": out, "packings": packings, "step": not a.no_step,
                                                    "profile": a.profile}))
    t0 = time.time()
    with open(os.path.join(out, "bench_gui_stdout.txt"), "w") as log:
        rc = subprocess.call(["timeout", str(a.timeout), "xvfb-run", "-a", "-s", "-screen 0 1600x1100x24",
                              a.freecad, os.path.abspath(__file__)], env=env, stdout=log, stderr=subprocess.STDOUT)
    print(f"FreeCAD exited with {rc} after {time.time() - t0:.0f} s")
    if not os.path.exists(res_path):
        print(f"no results: see {out}/bench_gui_stdout.txt")
        return 1
    with open(res_path) as f:
        res = json.load(f)
    print(_table(res))
    for name, p in res["phases"].items():
        if p.get("slowest"):
            print(f"  {name}, slowest steps: " + "; ".join(p["slowest"]))
    for e in res["errors"]:
        print("error:", e)
    print(f"results: {res_path}, frames: {out}/bench_gui_*.png")
    return 1 if res["errors"] else 0


def _in_freecad_gui():
    try:
        import FreeCAD
    except ImportError:
        return False
    return bool(getattr(FreeCAD, "GuiUp", False)) and "MESOPACK_BENCH_CFG" in os.environ


if _in_freecad_gui():
    from freecad.mesopack.gui.qt import QtCore as _QtCore
    _QtCore.QTimer.singleShot(500, _inside)
elif __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
