"""MesoPack GUI tests, run inside a real FreeCAD window (``tests/gui/run.sh`` starts it under Xvfb).

FreeCAD runs this file as a macro after start-up. Each ``test_*`` function runs in order; results go to
``$MESOPACK_OUT/gui_results.json`` and the process ends with ``os._exit(0 | 1)`` (a FreeCAD script that raises
would still exit 0). Screenshots go to ``$MESOPACK_OUT/screenshots/``; the lines the GUI sent through
``Gui.doCommand`` are taken from the Python console and saved as ``$MESOPACK_OUT/gui_macro.py``, which
``tests/gui/replay_macro.py`` replays in ``freecadcmd``.
"""

import json
import os
import sys
import time
import traceback

import FreeCAD
import FreeCADGui as Gui

HERE = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.environ["MESOPACK_TESTS"]
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = os.environ.get("MESOPACK_OUT", os.path.join(ROOT, "out"))
SHOTS = os.path.join(OUT, "screenshots")
os.makedirs(SHOTS, exist_ok=True)
os.environ["MESOPACK_NO_MESSAGEBOX"] = "1"

try:
    import freecad.mesopack  # noqa: F401
except ImportError:  # not installed in a Mod folder: use this checkout
    import freecad
    freecad.__path__.insert(0, os.path.join(ROOT, "freecad"))

from freecad.mesopack.gui.qt import QtCore, QtGui, QtWidgets  # noqa: E402

RESULTS = {}
KEEP = []
LOG = open(os.path.join(OUT, "gui_tests.log"), "w")
MARK = "# --- MesoPack GUI test: recorded commands start ---"


def log(msg):
    LOG.write(msg + "\n")
    LOG.flush()


def pump(n=5):
    for _ in range(n):
        QtWidgets.QApplication.processEvents()


def check(cond, msg):
    if not cond:
        raise AssertionError(msg)


def main_window():
    return Gui.getMainWindow()


def report_text():
    pump(3)
    for w in main_window().findChildren(QtWidgets.QTextEdit):
        if w.objectName() == "Report view":
            return w.toPlainText()
    return ""


def console_text():
    for w in main_window().findChildren(QtWidgets.QPlainTextEdit):
        if w.objectName() == "Python console":
            return w.toPlainText()
    return ""


def active_panel():
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    alive = [r() for r in MesostructureTaskPanel.opened if r() is not None]
    log(f"panels alive: {len(alive)}")
    return MesostructureTaskPanel.shown()


def close_dialog():
    if Gui.Control.activeDialog():
        Gui.Control.closeDialog()
    pump()
    for d in [Gui.getDocument(x) for x in FreeCAD.listDocuments()]:
        if d.getInEdit() is not None:
            d.resetEdit()
    pump()


def widen_combo_view(width=620):
    mw = main_window()
    for dock in mw.findChildren(QtWidgets.QDockWidget):
        if dock.objectName() == "Combo View":
            mw.resizeDocks([dock], [width], QtCore.Qt.Horizontal)
    pump()


def grab_window(path):
    """The main window as on screen, 3D view included (QWidget.grab() leaves the OpenGL view blank)."""
    mw = main_window()
    pump(5)
    screen = QtWidgets.QApplication.primaryScreen()
    pix = screen.grabWindow(mw.winId()) if screen is not None else None
    if pix is None or pix.isNull():
        pix = mw.grab()
    pix.save(path)


def shot_panel(panel, name):
    """The whole task panel (all boxes, beyond the visible part of the scroll area) and the main window."""
    pump(10)
    w = panel.w_specimen
    target = None
    while w is not None:
        KEEP.append(w)  # dropping these wrappers makes shiboken mark the panel's own widgets as deleted
        if w.metaObject().className() == "Gui::TaskView::TaskPanel":
            target = w
            break
        w = w.parentWidget()
    paths = []
    if target is not None:
        p = os.path.join(SHOTS, f"{name}_panel.png")
        target.grab().save(p)
        paths.append(p)
    p = os.path.join(SHOTS, f"{name}_window.png")
    grab_window(p)
    paths.append(p)
    log(f"screenshot {paths}")
    return paths


def shot_3d(name):
    gdoc = Gui.ActiveDocument
    v = gdoc.ActiveView
    v.viewIsometric()
    v.fitAll()
    pump()
    p = os.path.join(SHOTS, f"{name}_3d.png")
    v.saveImage(p, 1000, 800, "White")
    log(f"screenshot {p}")
    return p


SMALL_FULLER = dict(size_x=60.0, size_y=60.0, size_z=60.0, boundary="inside", volume_fraction=0.2,
                    min_gap=0.1, wall_gap=0.1, n_max=100, dislocation=True, densify=False, seed=3,
                    grading_type="fuller", dmax=16.0, dmin=8.0, range_max=16.0, classes="12, 8")

SIEVE_TEXT = "Sieve [mm]\tPassing [%]\n16\t100\n12.5\t88\n10\t78.3\n8\t69.6\n"


def doc_state(doc):
    """What must not change when a run is cancelled or fails."""
    objs = []
    for o in doc.Objects:
        entry = {"name": o.Name, "label": o.Label, "type": o.TypeId, "state": sorted(o.State)}
        if hasattr(o, "Shape"):
            try:
                entry["shape"] = (len(o.Shape.Solids), round(o.Shape.Volume, 6) if not o.Shape.isNull() else 0)
            except Exception:  # noqa: BLE001
                entry["shape"] = None
        for prop in ("Packing",):
            if hasattr(o, prop):
                entry[prop] = getattr(o, prop)
        if hasattr(getattr(o, "Proxy", None), "get_mix"):
            entry["mix"] = o.Proxy.get_mix(o)
        objs.append(entry)
    return {"objects": objs, "undo": list(doc.UndoNames), "redo": list(doc.RedoNames)}


# ------------------------------------------------------------------------------------------------------------
STATE = {}


def test_commands_and_icons():
    from freecad.mesopack.gui import commands, workbench

    class FakeWB:
        def __init__(self):
            self.toolbars, self.menus = {}, {}

        def appendToolbar(self, name, cmds):  # noqa: N802
            self.toolbars[name] = cmds

        def appendMenu(self, name, cmds):  # noqa: N802
            self.menus[name] = cmds

    wb = FakeWB()
    names = workbench.initialize(wb)
    want = ["MesoPack_New", "MesoPack_Edit", "MesoPack_Rebuild", "MesoPack_FemAnalysis", "MesoPack_Export",
            "MesoPack_GradingReport"]
    check(names == want, f"commands {names}")
    check(list(wb.toolbars.values()) == [want] and list(wb.menus.values()) == [want], "toolbar/menu")
    listed = set(Gui.listCommands())
    for n in want:
        check(n in listed, f"{n} not registered")
    for cls in commands.COMMANDS:
        res = cls().GetResources()
        check(os.path.isfile(res["Pixmap"]), f"icon missing: {res['Pixmap']}")
        check(QtGui.QIcon(res["Pixmap"]).pixmap(32, 32).toImage().pixelColor(16, 16).alpha() >= 0, "icon")
        check(res["MenuText"] and res["ToolTip"], f"{cls.name} text")


def test_workbench_toolbar():
    """The real workbench (InitGui.py, another developer's file) shows our toolbar."""
    wbs = Gui.listWorkbenches()
    name = next((k for k, w in wbs.items() if getattr(w, "MenuText", "") == "MesoPack"), None)
    check(name is not None, f"no workbench with MenuText 'MesoPack' (InitGui.py); have {sorted(wbs)}")
    Gui.activateWorkbench(name)
    pump(10)
    bars = [b for b in main_window().findChildren(QtWidgets.QToolBar) if b.windowTitle() == "MesoPack"]
    check(bars, "no MesoPack toolbar")
    texts = [a.text() for a in bars[0].actions()]
    check(len([t for t in texts if t]) >= 6, f"toolbar actions {texts}")
    grab_window(os.path.join(SHOTS, "workbench_window.png"))


def test_fuller_run():
    Gui.doCommand(MARK)
    Gui.doCommand("FreeCAD.newDocument('GuiFuller')")
    doc = FreeCAD.getDocument("GuiFuller")
    Gui.runCommand("MesoPack_New")
    pump()
    panel = active_panel()
    check(panel is not None and Gui.Control.activeDialog(), "New did not open the panel")
    widen_combo_view()
    panel.set_values(**SMALL_FULLER)
    panel.set_shapes([["12", "1", "1", "1", "0.5"], ["12", "2", "1.5", "1", "0.5"], ["all", "1.6", "1.2", "1", "1"]])
    res = panel.revalidate()
    check(res.ok, f"panel not valid: {res.message}")
    check(panel.ok_enabled(), "OK disabled for a valid mix")
    check(panel.class_table.rowCount() == 2, "class table rows")
    counts = [int(panel.class_table.item(i, 5).text()) for i in range(2)]
    check(all(c > 0 for c in counts), f"expected counts {counts}")
    shot_panel(panel, "fuller_filled")
    progress_seen = []
    panel.cancel_hook = lambda done, msg: progress_seen.append(done)
    t0 = time.time()
    ok = panel.run()
    panel.cancel_hook = None
    log(f"fuller run {ok} in {time.time() - t0:.1f} s, {len(progress_seen)} progress calls: {panel.last_error}")
    check(ok, f"run failed: {panel.last_error}")
    check(progress_seen, "no progress reported")
    objs = [o for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")]
    check(len(objs) == 1, f"objects {[o.Name for o in doc.Objects]}")
    obj = objs[0]
    check(obj.Packing, "no Packing stored")
    check(obj.Proxy.get_mix(obj)["packing"]["seed"] == 3, "seed not stored")
    check(panel.results.isVisible() and panel.result is not None, "no results shown")
    g = panel.result
    check(g["count"] > 0 and 0.05 < g["fraction"] <= 0.21, f"achieved {g['fraction']}, {g['count']}")
    check(panel.results.table.rowCount() == 2, "results per-class table")
    shot_panel(panel, "fuller_result")
    shot_3d("fuller")
    check(Gui.Control.activeDialog(), "dialog closed too early")
    panel_ok = panel.accept()
    pump()
    check(panel_ok and not Gui.Control.activeDialog(), "OK did not close the panel")
    STATE["fuller"] = (doc.Name, obj.Name, obj.Proxy.get_mix(obj))


def test_grading_report_dialog():
    from freecad.mesopack.gui import commands
    doc_name, obj_name, _mix = STATE["fuller"]
    obj = FreeCAD.getDocument(doc_name).getObject(obj_name)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    check(Gui.isCommandActive("MesoPack_GradingReport"), "Grading report not active")
    Gui.runCommand("MesoPack_GradingReport")
    pump(10)
    dlg = commands.GradingReport.last_dialog
    check(dlg is not None and dlg.isVisible(), "no report dialog")
    check(dlg.results.table.rowCount() == 2, "report rows")
    p = os.path.join(SHOTS, "grading_report.png")
    dlg.grab().save(p)
    dlg.close()
    Gui.Selection.clearSelection()


def _open_by_double_click(obj):
    """Double-click the object's item in the tree view (falls back to the view provider's doubleClicked)."""
    mw = main_window()
    for tree in mw.findChildren(QtWidgets.QTreeWidget):
        if tree.metaObject().className() != "Gui::TreeWidget":
            continue
        items = []
        for i in range(tree.topLevelItemCount()):  # "Application" > documents > objects
            top = tree.topLevelItem(i)
            docs = [top.child(k) for k in range(top.childCount())] or [top]
            for d in docs:
                if d.text(0) != obj.Document.Label:
                    continue
                stack = [d.child(k) for k in range(d.childCount())]
                while stack:
                    it = stack.pop(0)
                    if it.text(0) == obj.Label:
                        items.append(it)
                    stack += [it.child(k) for k in range(it.childCount())]
        if not items:
            continue
        for dock in mw.findChildren(QtWidgets.QTabWidget):
            if dock.objectName() == "combiTab":
                dock.setCurrentIndex(0)
        pump()
        tree.scrollToItem(items[0])
        tree.setCurrentItem(items[0])
        rect = tree.visualItemRect(items[0])
        vp_widget = tree.viewport()
        pos = rect.center()
        for kind in (QtCore.QEvent.MouseButtonPress, QtCore.QEvent.MouseButtonRelease,
                     QtCore.QEvent.MouseButtonDblClick, QtCore.QEvent.MouseButtonRelease):
            ev = QtGui.QMouseEvent(kind, QtCore.QPointF(pos), QtCore.Qt.LeftButton,
                                   QtCore.Qt.LeftButton if kind != QtCore.QEvent.MouseButtonRelease
                                   else QtCore.Qt.NoButton, QtCore.Qt.NoModifier)
            QtWidgets.QApplication.sendEvent(vp_widget, ev)
            pump(2)
        pump(10)
        if Gui.Control.activeDialog():
            return "tree"
    vp = getattr(obj.ViewObject, "Proxy", None)
    if vp is not None and hasattr(vp, "doubleClicked"):
        vp.doubleClicked(obj.ViewObject)
        pump(10)
        return "doubleClicked"
    Gui.ActiveDocument.setEdit(obj.Name, 0)
    pump(10)
    return "setEdit"


def test_double_click_reopens_with_values():
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    FreeCAD.setActiveDocument(doc_name)
    obj = doc.getObject(obj_name)
    how = _open_by_double_click(obj)
    log(f"reopened via {how}")
    check(Gui.Control.activeDialog(), f"double-click ({how}) opened no dialog")
    panel = active_panel()
    check(panel is not None and panel.obj is obj, "the panel is not on the object")
    v = panel.model.values
    check(abs(v["volume_fraction"] - 0.2) < 1e-12 and v["seed"] == 3 and v["grading_type"] == "fuller",
          f"values {v}")
    check(abs(v["dmax"] - 16.0) < 1e-9 and v["classes"] == "12, 8", f"grading values {v}")
    check(abs(panel.fields["size_x"].property("rawValue") - 60.0) < 1e-9, "size field")
    check(panel.fields["min_gap"].text().endswith("mm"), "quantity field without mm")
    check(panel.validation.mix.to_dict() == mix, "the reopened panel gives another mix")
    check(panel.results.isVisible(), "the reopened panel shows no result")
    rows = panel.shape_table.rows()
    check(rows[0][0] == "12" and len(rows) == 3, f"shape rows {rows}")
    shot_panel(panel, "reopened")
    STATE["how"] = how


def test_cancel_leaves_document_unchanged():
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    obj = doc.getObject(obj_name)
    panel = active_panel()
    if panel is None or panel.obj is not obj or not Gui.Control.activeDialog():
        close_dialog()
        from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
        panel = MesostructureTaskPanel(obj)
        Gui.Control.showDialog(panel)
        pump()
    before = doc_state(doc)
    panel.set_values(seed=11, volume_fraction=0.22)
    calls = []

    def hook(done, msg):
        calls.append(done)
        panel.request_cancel()

    panel.cancel_hook = hook
    ok = panel.run()
    panel.cancel_hook = None
    pump()
    check(not ok, "a cancelled run reported success")
    check(calls, "cancel was never polled through progress")
    check("ancel" in panel.status.text(), f"status after cancel: {panel.status.text()!r}")
    after = doc_state(doc)
    check(after == before, f"document changed by a cancelled run:\n{before}\n{after}")
    check(panel.obj is obj, "panel lost its object")
    shot_panel(panel, "cancelled")
    panel.reject()
    pump()
    check(not Gui.Control.activeDialog(), "Cancel did not close the panel")
    check(doc_state(doc) == before, "closing with Cancel changed the document")

    # a new object whose first run is cancelled leaves no trace
    before = doc_state(doc)
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    panel = MesostructureTaskPanel(doc=doc)
    Gui.Control.showDialog(panel)
    panel.set_values(**SMALL_FULLER)
    panel.cancel_hook = lambda done, msg: panel.request_cancel()
    ok = panel.run()
    panel.cancel_hook = None
    check(not ok, "cancelled new run reported success")
    check(doc_state(doc) == before, "a cancelled new mesostructure left objects behind")
    panel.reject()
    pump()


def test_edit_command_and_rerun():
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    FreeCAD.setActiveDocument(doc_name)
    obj = doc.getObject(obj_name)
    close_dialog()
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    check(Gui.isCommandActive("MesoPack_Edit"), "Edit not active with a Mesostructure selected")
    Gui.runCommand("MesoPack_Edit")
    pump(5)
    panel = active_panel()
    check(panel is not None and panel.obj is obj, "Edit opened no panel on the object")
    check(panel.validation.mix.to_dict() == mix, "Edit shows another mix")
    panel.set_values(volume_fraction=0.22, n_max=80)
    accepted = panel.accept()  # the values changed: OK runs, then closes (the widgets are gone after it)
    check(accepted, f"OK refused: {panel.last_error}")
    pump(5)
    check(not Gui.Control.activeDialog(), "OK did not close the panel")
    d = obj.Proxy.get_mix(obj)
    check(abs(d["packing"]["volume_fraction"] - 0.22) < 1e-12 and d["packing"]["n_max"] == 80, f"{d['packing']}")
    check(json_inclusions(obj) > 0, "no packing after the edit")
    STATE["fuller"] = (doc_name, obj_name, d)
    Gui.Selection.clearSelection()


def json_inclusions(obj):
    return len(json.loads(obj.Packing)["inclusions"]) if obj.Packing else 0


def test_sieve_table_run():
    Gui.doCommand("FreeCAD.newDocument('GuiSieve')")
    doc = FreeCAD.getDocument("GuiSieve")
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    panel = MesostructureTaskPanel(doc=doc)
    Gui.Control.showDialog(panel)
    widen_combo_view()
    panel.set_values(**dict(SMALL_FULLER, grading_type="sieve", classes="12.5, 10, 8", seed=5))
    # Ctrl+V in the table pastes rows copied from a spreadsheet
    panel.sieve_table.setRowCount(0)
    QtWidgets.QApplication.clipboard().setText(SIEVE_TEXT)
    panel.sieve_table.setFocus()
    QtWidgets.QApplication.sendEvent(panel.sieve_table, QtGui.QKeyEvent(
        QtCore.QEvent.KeyPress, QtCore.Qt.Key_V, QtCore.Qt.ControlModifier))
    pump()
    check(panel.sieve_table.rows() == [["16", "100"], ["12.5", "88"], ["10", "78.3"], ["8", "69.6"]],
          f"Ctrl+V gave {panel.sieve_table.rows()}")
    panel.sieve_table.setRowCount(0)
    n = panel.sieve_table.paste_text(SIEVE_TEXT)
    pump()
    check(n == 4, f"pasted {n} rows")
    csv_path = os.path.join(OUT, "sieves.csv")
    with open(csv_path, "w") as f:
        f.write("sieve;passing\n16;100\n12,5;88\n10;78,3\n8;69,6\n")
    check(panel.import_csv(csv_path) == 4, "CSV import")
    check(panel.sieve_table.rows()[1] == ["12,5", "88"], f"csv rows {panel.sieve_table.rows()}")
    # the paper's Table 2 layout: per class, prototypes with ratios and shares
    panel.set_shapes([["12.5", "1", "1", "1", "0.5"], ["12.5", "12.5", "12", "9.1", "0.25"],
                      ["12.5", "12.5", "11", "5.2", "0.25"], ["all", "10", "9", "7", "1"]])
    res = panel.revalidate()
    check(res.ok, f"sieve mix not valid: {res.message}")
    check(panel.shape_table.item(1, 5).text().startswith("12.5×12×9.1"), panel.shape_table.item(1, 5).text())
    shot_panel(panel, "sieve_filled")
    ok = panel.run()
    check(ok, f"sieve run failed: {panel.last_error}")
    obj = panel.obj
    d = obj.Proxy.get_mix(obj)
    check(d["grading"]["type"] == "sieve" and [s for s, _p in sorted(d["grading"]["sieves"])] ==
          [8.0, 10.0, 12.5, 16.0], f"stored grading {d['grading']}")
    check(len(d["shapes"]) == 2, f"stored shapes {d['shapes']}")
    check(panel.result["count"] > 0, "no aggregates")
    shot_panel(panel, "sieve_result")
    shot_3d("sieve")
    check(panel.accept(), "OK refused")
    pump()


def test_paper_example_in_panel():
    """Example 5.1 of the paper shown in the panel: Table 2's layout (class, prototypes, ratios, shares)."""
    from freecad.mesopack.core import load_mix
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    mix = load_mix(os.path.join(ROOT, "examples", "paper_5_1.toml"))
    panel = MesostructureTaskPanel(doc=FreeCAD.ActiveDocument)
    Gui.Control.showDialog(panel)
    widen_combo_view()
    panel.set_mix_dict(mix.to_dict())
    check(panel.validation.ok, panel.status.text())
    check(panel.validation.mix.to_dict() == mix.to_dict(), "the panel changed the paper's mix")
    t = panel.shape_table
    check(t.rowCount() == 19, f"{t.rowCount()} prototype rows, Table 2 has 19")
    rows = t.rows()
    check(rows[0] == ["22", "22", "22", "16", "1"] and rows[2][0] == "19", f"{rows[:3]}")
    check(t.item(2, 5).text() == "19×18×13.3", f"2l of M_1^1: {t.item(2, 5).text()}")
    check(panel.class_table.rowCount() == 7, "7 classes")
    check(panel.class_table.item(0, 2).text() == "97.21", panel.class_table.item(0, 2).text())
    shot_panel(panel, "paper_5_1_table2")
    panel.reject()
    pump()


def _bg(table, r, c):
    it = table.item(r, c)
    return it.background().color().name() if it is not None and it.background().style() else ""


def test_bad_values_clear_message():
    Gui.doCommand("FreeCAD.newDocument('GuiBad')")
    doc = FreeCAD.getDocument("GuiBad")
    from freecad.mesopack.gui.task_panel import INVALID_BG, MesostructureTaskPanel
    panel = MesostructureTaskPanel(doc=doc)
    Gui.Control.showDialog(panel)
    widen_combo_view()
    panel.set_values(**SMALL_FULLER)
    check(panel.revalidate().ok, "start valid")
    bad = INVALID_BG.name()
    # 1. a fraction above what any packing holds
    panel.fields["volume_fraction"].setValue(0.9)
    pump()
    check(not panel.validation.ok and "volume_fraction" in panel.status.text(), panel.status.text())
    check(not panel.ok_enabled() and not panel.btn_run.isEnabled(), "OK/Run enabled with a bad fraction")
    check("border" in panel.fields["volume_fraction"].styleSheet(), "field not marked")
    check(panel.run() is False and panel.accept() is False, "a bad mix ran")
    panel.fields["volume_fraction"].setValue(0.2)
    pump()
    check(panel.validation.ok and panel.ok_enabled(), "valid again")
    # 2. sieve table: a cell that is not a number, a passing above 100 %
    panel.fields["grading_type"].setCurrentIndex(panel.fields["grading_type"].findData("sieve"))
    panel.sieve_table.setRowCount(0)
    panel.sieve_table.paste_text("16\t100\n12\tabc\n8\t120\n")
    pump()
    check(_bg(panel.sieve_table, 1, 1) == bad and _bg(panel.sieve_table, 2, 1) == bad,
          f"cells not marked: {_bg(panel.sieve_table, 1, 1)!r}")
    check("number" in panel.sieve_table.item(1, 1).toolTip(), panel.sieve_table.item(1, 1).toolTip())
    check("row 2" in panel.status.text() and not panel.ok_enabled(), panel.status.text())
    shot_panel(panel, "bad_sieve")
    panel.sieve_table.item(1, 1).setText("80")
    panel.sieve_table.item(2, 1).setText("60")
    pump()
    check(_bg(panel.sieve_table, 1, 1) != bad, "mark not cleared")
    # 3. shapes: shares that do not sum to 1, a ratio below 1, an unknown class
    panel.fields["grading_type"].setCurrentIndex(panel.fields["grading_type"].findData("fuller"))
    panel.set_shapes([["12", "1", "1", "1", "0.5"], ["12", "2", "0.5", "1", "0.4"], ["13", "1", "1", "1", "1"],
                      ["all", "1", "1", "1", "1"]])
    cells = panel.invalid_cells()
    check(("shapes", 0, 4) in cells and ("shapes", 1, 2) in cells and ("shapes", 2, 0) in cells, f"{cells}")
    check("sum to 0.9" in cells[("shapes", 0, 4)], cells[("shapes", 0, 4)])
    check(not panel.ok_enabled(), "OK enabled with bad shapes")
    shot_panel(panel, "bad_shapes")
    # 4. classes that are not numbers, a smallest class above dmin, a box too small
    panel.set_shapes([["all", "1", "1", "1", "1"]])
    panel.fields["classes"].setText("12, x")
    pump()
    check("class diameters" in panel.status.text() and not panel.ok_enabled(), panel.status.text())
    panel.fields["classes"].setText("12, 10")
    pump()
    check("smallest class" in panel.status.text(), panel.status.text())
    panel.fields["classes"].setText("12, 8")
    panel.set_values(size_x=10.0)
    check("specimen size" in panel.status.text(), panel.status.text())
    panel.set_values(size_x=60.0)
    check(panel.validation.ok, panel.status.text())
    panel.reject()
    pump()
    check(not doc.Objects, "a bad panel created objects")
    check("Traceback" not in report_text(), "traceback in the report view")


def test_rebuild_command_and_cancel():
    from freecad.mesopack.gui import commands
    doc_name, obj_name, _mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    FreeCAD.setActiveDocument(doc_name)
    obj = doc.getObject(obj_name)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    before = doc_state(doc)
    commands.run_with_progress.hook = lambda done, msg, state: state.update(cancel=True)
    try:
        Gui.runCommand("MesoPack_Rebuild")
        pump(10)
    finally:
        commands.run_with_progress.hook = None
    check(doc_state(doc) == before, "a cancelled Rebuild changed the document")
    Gui.runCommand("MesoPack_Rebuild")
    pump(10)
    check(obj.Packing, "Rebuild lost the packing")
    Gui.Selection.clearSelection()


def test_fem_and_export_commands():
    from freecad.mesopack.gui import commands
    doc_name, obj_name, _mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    FreeCAD.setActiveDocument(doc_name)
    obj = doc.getObject(obj_name)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    check(Gui.isCommandActive("MesoPack_FemAnalysis"), "Create FEM analysis not active")
    n_before = len(doc.Objects)
    Gui.runCommand("MesoPack_FemAnalysis")
    pump(5)
    analyses = [o for o in doc.Objects if o.TypeId == "Fem::FemAnalysis"]
    check(len(analyses) == 1 and len(doc.Objects) > n_before, f"no FEM analysis: {[o.Name for o in doc.Objects]}")
    path = os.path.join(OUT, "gui_export.json")
    if os.path.exists(path):
        os.remove(path)
    commands.ExportMesostructure().Activated(path=path)
    check(os.path.isfile(path), "Export wrote no file")
    with open(path) as f:
        d = json.load(f)
    check(d.get("format") == "mesopack.mesostructure" and d["inclusions"], "exported file")
    # an export that cannot work: a clear one-line message, no traceback
    bad = os.path.join(OUT, "gui_export.xyz")
    commands.ExportMesostructure().Activated(path=bad)
    pump(5)  # the report view shows messages through posted events
    check(not os.path.exists(bad), "a .xyz export wrote a file")
    check("Traceback" not in report_text(), "traceback after a bad export")
    check("cannot export .xyz" in report_text(), f"no message for a bad export: {report_text()[-300:]!r}")
    Gui.Selection.clearSelection()


def test_failed_run_message_and_restore():
    """A run that fails (here: the build raises) shows one line, prints no traceback, changes nothing."""
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    obj = doc.getObject(obj_name)
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    close_dialog()
    panel = MesostructureTaskPanel(obj)
    Gui.Control.showDialog(panel)
    pump()
    before = doc_state(doc)
    panel.set_values(seed=7)
    proxy = obj.Proxy

    def failing_compute(o, progress=None, cancel=None, **kw):
        if progress:
            progress(0.5, "half way")
        raise RuntimeError("the solids could not be built (test)")

    proxy.compute = failing_compute
    try:
        ok = panel.run()
    finally:
        del proxy.compute
    check(not ok, "a failing run reported success")
    check("the solids could not be built (test)" in panel.status.text(), panel.status.text())
    check("unchanged" in panel.status.text(), panel.status.text())
    check(doc_state(doc) == before, "a failing run changed the document")
    check(panel.results.isVisible(), "the previous result is no longer shown")
    panel.reject()
    pump()
    text = report_text()
    check("Traceback" not in text and "could not be built (test)" in text, f"report view: {text[-300:]!r}")


def test_save_reopen_double_click():
    """Save, close and reopen the document: double-click shows the same values (no re-packing)."""
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    path = os.path.join(OUT, f"{doc_name}.FCStd")
    packing = doc.getObject(obj_name).Packing
    doc.saveAs(path)
    FreeCAD.closeDocument(doc_name)
    pump()
    doc = FreeCAD.openDocument(path)
    pump(5)
    check(doc.Name == doc_name, f"reopened as {doc.Name}")
    obj = doc.getObject(obj_name)
    check(obj is not None and hasattr(getattr(obj, "Proxy", None), "get_mix"),
          "the Mesostructure proxy was not restored (is the addon in a Mod folder?)")
    check(obj.Packing == packing, "the packing changed on reopening")
    how = _open_by_double_click(obj)
    log(f"reopened from the file via {how}")
    check(Gui.Control.activeDialog(), f"double-click ({how}) on the reopened object opened no dialog")
    panel = active_panel()
    check(panel is not None, f"no panel shown after double-click ({how})")
    check(panel.obj is not None and (panel.obj.Document.Name, panel.obj.Name) == (doc.Name, obj.Name),
          f"panel on {getattr(panel.obj, 'Name', None)}, not on the reopened {obj.Name}")
    check(panel.validation.mix.to_dict() == mix, "the reopened panel shows another mix")
    check(panel.results.isVisible(), "no result shown after reopening")
    shot_panel(panel, "reopened_from_file")
    panel.reject()
    pump()


def test_save_macro():
    text = console_text()
    check(MARK in text, "the recorded commands are not in the Python console")
    lines = []
    for ln in text[text.index(MARK):].splitlines()[1:]:
        if ln.startswith(">>> ") or ln.startswith("... "):
            code = ln[4:]
        else:
            continue
        if code.startswith(("Gui.", "FreeCADGui.")) or ".ViewObject" in code:
            code = "# " + code  # GUI-only lines, commented as FreeCAD's macro recorder does
        lines.append(code)
    src = "\n".join(lines) + "\n"
    check("make_mesostructure(" in src and "obj.Proxy.run(obj)" in src, "no mesostructure commands recorded")
    with open(os.path.join(OUT, "gui_macro.py"), "w") as f:
        f.write("# Recorded by tests/gui/gui_tests.py from the Python console of a GUI session\n")
        f.write("import FreeCAD\nApp = FreeCAD\n")
        f.write(src)
    docs = {}
    for name in ("GuiFuller", "GuiSieve"):
        d = FreeCAD.getDocument(name)
        docs[name] = [{"name": o.Name, "mix": o.Proxy.get_mix(o), "n": len(json.loads(o.Packing)["inclusions"])}
                      for o in d.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")]
    with open(os.path.join(OUT, "gui_macro_expected.json"), "w") as f:
        json.dump(docs, f)


def test_no_traceback_in_report_view():
    text = report_text()
    with open(os.path.join(OUT, "report_view.txt"), "w") as f:
        f.write(text)
    check("Traceback" not in text, "a traceback was printed in the report view (see report_view.txt)")


TESTS = [test_commands_and_icons, test_workbench_toolbar, test_fuller_run, test_grading_report_dialog,
         test_double_click_reopens_with_values, test_cancel_leaves_document_unchanged,
         test_edit_command_and_rerun, test_sieve_table_run, test_paper_example_in_panel,
         test_bad_values_clear_message, test_rebuild_command_and_cancel, test_fem_and_export_commands,
         test_failed_run_message_and_restore, test_save_reopen_double_click, test_save_macro,
         test_no_traceback_in_report_view]


def run_all():
    import faulthandler
    # a stuck test prints where it is stuck (every 120 s) into gui_tests.log
    faulthandler.dump_traceback_later(int(os.environ.get("MESOPACK_GUI_STACK_AFTER", "120")), repeat=True,
                                      file=LOG)
    only = [x for x in os.environ.get("MESOPACK_GUI_ONLY", "").split(",") if x]
    from freecad.mesopack.gui import commands
    commands.register()  # (the workbench registers them too, on its first activation)
    mw = main_window()
    mw.resize(1500, 1000)
    mw.showNormal()
    pump(10)
    for t in TESTS:
        if only and t.__name__ not in only:
            continue
        t0 = time.time()
        try:
            t()
            RESULTS[t.__name__] = "ok"
        except Exception as e:  # noqa: BLE001
            RESULTS[t.__name__] = f"FAIL: {e}"
            log(traceback.format_exc())
            try:
                close_dialog()
            except Exception:  # noqa: BLE001
                pass
        log(f"{t.__name__}: {RESULTS[t.__name__]} ({time.time() - t0:.1f} s)")
    with open(os.path.join(OUT, "gui_results.json"), "w") as f:
        json.dump(RESULTS, f, indent=1)
    failed = [k for k, v in RESULTS.items() if v != "ok"]
    log(f"{len(RESULTS) - len(failed)} passed, {len(failed)} failed")
    LOG.close()
    sys.stdout.flush()
    os._exit(1 if failed or not RESULTS else 0)


QtCore.QTimer.singleShot(500, run_all)
