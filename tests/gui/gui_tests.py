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
    import freecad.mesopack
except ImportError:  # not installed in a Mod folder: use this checkout
    import freecad
    freecad.__path__.insert(0, os.path.join(ROOT, "freecad"))

from freecad.mesopack.gui.qt import QAction, QtCore, QtGui, QtWidgets  # noqa: E402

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


def state_diff(a, b):
    """What differs between two doc_state() results (for messages)."""
    out = []
    for k in ("undo", "redo"):
        if a[k] != b[k]:
            out.append(f"{k}: {a[k]} -> {b[k]}")
    ea, eb = {e["name"]: e for e in a["objects"]}, {e["name"]: e for e in b["objects"]}
    out += [f"new {n}" for n in eb if n not in ea] + [f"gone {n}" for n in ea if n not in eb]
    for n in ea:
        if n in eb and ea[n] != eb[n]:
            out.append(f"{n}: " + ", ".join(f"{k} {ea[n].get(k)!r} -> {eb[n].get(k)!r}" for k in ea[n]
                                            if ea[n].get(k) != eb[n].get(k)))
    return "; ".join(out)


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
    want = ["MesoPack_New", "MesoPack_Edit", "MesoPack_Rebuild", "MesoPack_FemAnalysis", "MesoPack_Mesh",
            "MesoPack_Elastic", "MesoPack_ElasticResults", "MesoPack_Export", "MesoPack_GradingReport"]
    check(names == want, f"commands {names}")
    grouped = want[:3] + ["Separator"] + want[3:7] + ["Separator"] + want[7:]
    check(list(wb.toolbars.values()) == [grouped] and list(wb.menus.values()) == [grouped],
          f"toolbar/menu {wb.toolbars} {wb.menus}")
    listed = set(Gui.listCommands())
    for n in want:
        check(n in listed, f"{n} not registered")
    for cls in commands.COMMANDS:
        res = cls().GetResources()
        check(os.path.isfile(res["Pixmap"]), f"icon missing: {res['Pixmap']}")
        img = QtGui.QIcon(res["Pixmap"]).pixmap(32, 32).toImage()
        drawn = sum(img.pixelColor(x, y).alpha() > 0 for x in range(0, 32, 2) for y in range(0, 32, 2))
        check(not img.isNull() and drawn >= 20, f"icon {res['Pixmap']} draws {drawn} of 256 sampled pixels")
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
    check(len([t for t in texts if t]) >= 7 and "Mesh" in texts, f"toolbar actions {texts}")
    # the menu in its groups, separators between them (issue 25): mesostructure | FEM analysis | export, report
    from freecad.mesopack.gui import commands
    bar_actions = main_window().menuBar().actions()
    KEEP.extend(bar_actions)
    menus = [a.menu() for a in bar_actions if a.menu() is not None and a.text().replace("&", "") == "MesoPack"]
    check(menus, "no MesoPack menu")
    KEEP.extend(menus)
    acts = menus[0].actions()
    KEEP.extend(acts)
    layout = ["|" if a.isSeparator() else a.text() for a in acts]
    want = [[c.menu for c in g] for g in commands.GROUPS]
    got = [grp.split("\t") for grp in "\t".join(layout).split("\t|\t")]
    check(got == want, f"menu {layout}, want the groups {want}")
    check(sum(a.isSeparator() for a in bars[0].actions()) == len(commands.GROUPS) - 1,
          f"toolbar separators: {[a.isSeparator() for a in bars[0].actions()]}")
    grab_window(os.path.join(SHOTS, "workbench_window.png"))


def test_translation_loads():
    """A translation reaches the user the way FreeCAD loads one: ``MesoPack_de.qm`` (tests/gui/fixtures, three
    texts) in a folder given to ``Gui.addLanguagePath`` (as the workbench does with resources/translations), then
    the language set to German: the command's menu and toolbar text and the task panel's buttons are German;
    back to English, they are English again. The fixture's texts must be in the current template
    (resources/translations/MesoPack.ts), in the same contexts, so the test follows the code."""
    import shutil
    import xml.etree.ElementTree as ET
    fixture = os.path.join(HERE, "fixtures", "MesoPack_de.ts")
    template = os.path.join(os.path.dirname(os.path.dirname(HERE)), "resources", "translations", "MesoPack.ts")

    def messages(path):
        return {(c.findtext("name"), m.findtext("source"), m.findtext("translation"))
                for c in ET.parse(path).getroot().iter("context") for m in c.iter("message")}
    wanted = messages(fixture)
    have = {(c, src) for c, src, _t in messages(template)}
    check(all((c, src) in have for c, src, _t in wanted), f"fixture texts not in the template: {wanted}")
    folder = os.path.join(OUT, "translations_de")
    os.makedirs(folder, exist_ok=True)
    shutil.copy(os.path.join(HERE, "fixtures", "MesoPack_de.qm"), folder)
    close_dialog()
    Gui.doCommand("FreeCAD.newDocument('GuiTranslate')")  # recorded: the macro replays New's lines on it
    doc = FreeCAD.getDocument("GuiTranslate")
    before = Gui.getLocale()

    def action_texts():
        return {a.text().replace("&", "") for a in main_window().findChildren(QAction)}

    def panel_buttons():
        Gui.runCommand("MesoPack_New")
        pump(5)
        panel = active_panel()
        check(panel is not None, "New did not open the panel")
        texts = (panel.btn_run.text(), panel.btn_cancel.text())
        close_dialog()
        return texts
    try:
        check("New mesostructure" in action_texts(), "no 'New mesostructure' action before")
        Gui.addLanguagePath(folder)
        Gui.setLocale("German")
        pump(10)
        log(f"locale {before!r} -> {Gui.getLocale()!r}")
        texts = action_texts()
        check("Neue Mesostruktur" in texts and "New mesostructure" not in texts,
              f"the command is not German: {sorted(t for t in texts if 'ostru' in t)}")
        run, cancel = panel_buttons()
        check((run, cancel) == ("Ausführen", "Lauf abbrechen"), f"panel buttons {run!r}, {cancel!r}")
        grab_window(os.path.join(SHOTS, "translation_de.png"))
    finally:
        Gui.setLocale(before if before and before != "C" else "English")
        pump(10)
        FreeCAD.closeDocument(doc.Name)
        pump()
    check("New mesostructure" in action_texts(), "the command's text did not come back in English")
    check(panel_buttons() == ("Run", "Cancel run"), "the panel's buttons did not come back in English")


def new_document_panel(name):
    """A new document ``name`` (recorded as a user makes it) and the panel of MesoPack's New command on it."""
    Gui.doCommand(MARK)
    Gui.doCommand(f"FreeCAD.newDocument({name!r})")
    doc = FreeCAD.getDocument(name)
    Gui.runCommand("MesoPack_New")
    pump()
    panel = active_panel()
    check(panel is not None and Gui.Control.activeDialog(), "New did not open the panel")
    return doc, panel


def test_fuller_run():
    doc, panel = new_document_panel("GuiFuller")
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


def test_cylinder_run():
    """The panel's "Cast cylinder" boundary: the length field becomes the diameter (the width follows it), the
    run makes a cylinder specimen whose aggregates lie inside the mantle, shown in the 3D view."""
    doc, panel = new_document_panel("GuiCylinder")
    panel.set_values(**dict(SMALL_FULLER, boundary="cylinder", size_x=50.0, size_z=80.0))
    width_on = panel.fields["size_y"].isEnabled()
    check(panel.size_labels["size_x"].text() == "Diameter" and not width_on,
          f"cylinder fields: {panel.size_labels['size_x'].text()!r}, width enabled {width_on}")
    res = panel.revalidate()
    check(res.ok, f"panel not valid: {res.message}")
    shot_panel(panel, "cylinder_filled")
    ok = panel.run()
    check(ok, f"cylinder run failed: {panel.last_error}")
    objs = [o for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")]
    check(len(objs) == 1, f"objects {[o.Name for o in doc.Objects]}")
    obj = objs[0]
    m = obj.Proxy.mesostructure(obj)
    check(m is not None and m.shape == "cylinder" and m.specimen["diameter"] == 50.0 and len(m) > 20,
          f"not a cylinder packing: {None if m is None else m.specimen}")
    check(obj.SpecimenShape == "cylinder", f"SpecimenShape {obj.SpecimenShape!r}")
    gaps = m.region().wall_gaps(m.centers, m.shape_matrices())
    check(float(gaps.min()) >= 0.1 - 1e-9, f"an aggregate within {gaps.min():.4g} mm of the cylinder's faces")
    shot_panel(panel, "cylinder_result")
    shot_3d("cylinder")
    check(panel.accept(), "OK did not close the panel")
    pump()
    FreeCAD.closeDocument(doc.Name)


def fuller_object():
    """(document, Mesostructure, mix) of the structure test_fuller_run made (STATE["fuller"]), its document active."""
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    FreeCAD.setActiveDocument(doc_name)
    return doc, doc.getObject(obj_name), mix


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
    doc, obj, mix = fuller_object()
    check(_vp_class(obj) == VP_MODULE + ".ViewProviderMesostructure", f"view provider {_vp_class(obj)}")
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
    doc, obj, mix = fuller_object()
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
    STATE["fuller"] = (doc.Name, obj.Name, d)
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
    check("volume_fraction" in panel.marked_fields() and panel.fields["volume_fraction"].styleSheet(),
          "field not marked")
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
    doc, obj, _mix = fuller_object()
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
    # Cancel pressed (its button clicked) after the run's last point where it can stop (writing the document, from
    # 99.6 %): the dialog says so at once, and the Report view after the run (issue 25: it was ignored silently)
    seen = {}

    def late(done, msg, state):
        if done < 0.997 or seen:
            return
        dlg = next((d for d in main_window().findChildren(QtWidgets.QProgressDialog) if d.isVisible()), None)
        button = next((b for b in dlg.findChildren(QtWidgets.QPushButton) if b.isEnabled()), None) if dlg else None
        if button is None:
            seen["button"] = None
            return
        button.click()
        seen.update(button=button.text(), cancel=state["cancel"], visible=dlg.isVisible(), label=dlg.labelText(),
                    enabled=button.isEnabled())

    n_report = len(report_text())
    commands.run_with_progress.hook = late
    try:
        Gui.runCommand("MesoPack_Rebuild")
        pump(10)
    finally:
        commands.run_with_progress.hook = None
    check(seen.get("button") is not None, f"no Cancel button found at 99.7 %: {seen}")
    check(seen["cancel"] and seen["visible"] and not seen["enabled"] and "Cancelling" in seen["label"],
          f"a late Cancel was not answered in the dialog: {seen}")
    said = _report_since(n_report)
    check("Cancel came too late: the run had done its work" in said and "cancelled" not in said,
          f"a late Cancel was not answered in the Report view: {said[-400:]!r}")
    check(obj.Packing, "the run that finished after a late Cancel lost the packing")
    Gui.Selection.clearSelection()


def test_fem_and_export_commands():
    from freecad.mesopack.gui import commands
    doc, obj, _mix = fuller_object()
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


# ------------------------------------------------------------------------------------------------------------
# issue 8 items 1 and 2: a recompute from the property path never packs in the GUI thread; broken mix properties
# never lose the mix; one undo step per change and per run

MESOPACK_PARAMS = "User parameter:BaseApp/Preferences/Mod/MesoPack"


def pump_for(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        QtWidgets.QApplication.processEvents()
        time.sleep(0.01)


def pump_until(cond, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        QtWidgets.QApplication.processEvents()
        if cond():
            return True
        time.sleep(0.02)
    return cond()


def _set_property_recorded(obj, prop, value_src):
    """What the property editor does: one transaction, the assignment echoed in the Python console."""
    doc = obj.Document
    doc.openTransaction(f"Edit {prop}")
    Gui.doCommand(f"FreeCAD.getDocument({doc.Name!r}).getObject({obj.Name!r}).{prop} = {value_src}")
    doc.commitTransaction()


def _report_since(n):
    return report_text()[n:]


def frozen_3d_views():
    """The 3D views whose repaints are off (runner.FrozenViews turns them off while a run writes its results)."""
    area = main_window().findChild(QtWidgets.QMdiArea)
    subs = list(area.subWindowList()) if area is not None else []
    KEEP.extend([area] + subs)  # (dropping a parent's wrapper marks the wrappers found through it deleted)
    out = []
    for sub in subs:
        w = sub.widget()
        KEEP.append(w)
        if w is not None and w.metaObject().className() == "Gui::View3DInventor" and not w.updatesEnabled():
            out.append(sub.windowTitle())
    return out


def test_property_recompute_keeps_events_flowing():
    doc, obj, _mix = fuller_object()
    close_dialog()
    proxy = obj.Proxy
    packing = obj.Packing
    vf0 = float(obj.VolumeFraction)
    est = proxy.estimate_inclusions(proxy.get_mix(obj))
    params = FreeCAD.ParamGet(MESOPACK_PARAMS)
    # 1. a structure above the auto re-pack limit (limit 0 here; Example 5.1 is about 2,393 against 150): the
    #    recompute only marks it
    params.SetInt("AutoRepackMaxInclusions", 0)
    n_report = len(report_text())
    undo0 = list(doc.UndoNames)
    try:
        gaps = EventGaps(50).start()
        t0 = time.monotonic()
        _set_property_recorded(obj, "VolumeFraction", repr(round(vf0 - 0.02, 6)))
        Gui.doCommand(f"FreeCAD.getDocument({doc.Name!r}).recompute()")
        took = time.monotonic() - t0
        pump_for(1.0)
        gaps.stop()
    finally:
        params.RemInt("AutoRepackMaxInclusions")
    text = _report_since(n_report)
    log(f"property recompute (large path, {est} inclusions estimated): {took:.3f} s, largest event gap "
        f"{gaps.largest():.3f} s; Status {obj.Status!r}; state {obj.State}; report {text.strip()[-300:]!r}")
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)  # (the property view shows Status)
    pump(5)
    grab_window(os.path.join(SHOTS, "property_repack_needed_window.png"))
    check(obj.Packing == packing, "the recompute re-packed in the GUI thread")
    check(obj.Status.startswith("Re-pack needed"), f"Status {obj.Status!r}")
    check("Touched" in obj.State, f"the object does not stay marked: {obj.State}")
    check("did not pack" in text and "Re-pack" in text, f"no message in the report view: {text[-300:]!r}")
    check("Traceback" not in text, "traceback in the report view")
    check(gaps.largest() < 0.5, f"event gap {gaps.largest():.3f} s during a property recompute")
    check(list(doc.UndoNames)[:1] == ["Edit VolumeFraction"] and len(doc.UndoNames) == len(undo0) + 1,
          f"undo steps {undo0} -> {list(doc.UndoNames)}")
    # 2. Re-pack: the runner with progress and Cancel, one undo step
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(obj)
    check(Gui.isCommandActive("MesoPack_Rebuild"), "Re-pack not active")
    seen, marks = [], []
    from freecad.mesopack.gui import commands

    def hook(done, msg, state):
        seen.append((round(done, 3), msg))
        marks.append((time.monotonic(), f"{done:.3f} {msg}"))
    commands.run_with_progress.hook = hook
    gaps = EventGaps(50).start()
    t0 = time.monotonic()
    try:
        Gui.runCommand("MesoPack_Rebuild")
        pump(10)
    finally:
        commands.run_with_progress.hook = None
    took = time.monotonic() - t0
    gaps.stop()
    log(f"Re-pack after the property change: {took:.2f} s, {len(seen)} progress calls, largest event gap "
        f"{gaps.largest():.3f} s (before its end: {gaps.where(marks)[1]}); undo {list(doc.UndoNames)[:3]}")
    # the run (pack, build, write) up to its last progress call; the first frame of the new scene comes after it
    # (one repaint, not split: logged)
    t_end = max([t for t, m in marks if m.startswith("1.000")] or [time.monotonic()])
    repack_gap = gaps.largest(end=t_end)
    log(f"Re-pack: largest event gap up to the end of the run {repack_gap:.3f} s, after it (the first frame, "
        f"colours) {gaps.largest(start=t_end):.3f} s")
    STATE["fuller"] = (doc.Name, obj.Name, proxy.get_mix(obj))
    check(seen, "Re-pack reported no progress")
    check(any(str(m).startswith("writing the document objects: ") for _d, m in seen),
          f"no progress while the objects are written: {seen[-6:]}")
    check(not frozen_3d_views(), f"3D views left frozen after the run: {frozen_3d_views()}")

    check(obj.Packing != packing and not proxy.is_stale(obj), "Re-pack did not pack the new mix")
    check(obj.Status == "Up to date", f"Status {obj.Status!r}")
    check(list(doc.UndoNames)[:2] == ["MesoPack: pack and build", "Edit VolumeFraction"],
          f"undo steps {list(doc.UndoNames)[:3]}")
    # 3. a small structure (below the limit; 1,000 here, the default is 300): the recompute returns at once, the
    #    re-pack follows through the same runner (progress, Cancel, one undo step)
    packing = obj.Packing
    n_report = len(report_text())
    params.SetInt("AutoRepackMaxInclusions", 1000)
    try:
        gaps = EventGaps(50).start()
        _set_property_recorded(obj, "VolumeFraction", repr(vf0))
        t0 = time.monotonic()
        Gui.doCommand(f"FreeCAD.getDocument({doc.Name!r}).recompute()")
        t1 = time.monotonic()
        done = pump_until(lambda: obj.Packing != packing and not proxy.is_stale(obj), 120)
        t2 = time.monotonic()
        gaps.stop()
    finally:
        params.RemInt("AutoRepackMaxInclusions")
    text = _report_since(n_report)
    log(f"property recompute (small path): recompute {t1 - t0:.3f} s (largest gap in it "
        f"{gaps.largest(t0, t1 + 0.05):.3f} s), re-packed after {t2 - t0:.2f} s, largest gap overall "
        f"{gaps.largest():.3f} s; Status {obj.Status!r}")
    check(done, f"the small structure was not re-packed after the recompute: Status {obj.Status!r}")
    check(gaps.largest(t0, t1 + 0.05) < 0.5, f"the recompute blocked {gaps.largest(t0, t1 + 0.05):.3f} s")
    check("re-packing it with progress" in text and "Traceback" not in text, f"report {text[-300:]!r}")
    check(obj.Status == "Up to date", f"Status {obj.Status!r}")
    check(list(doc.UndoNames)[:2] == ["MesoPack: pack and build", "Edit VolumeFraction"],
          f"undo steps {list(doc.UndoNames)[:3]}")
    STATE["fuller"] = (doc.Name, obj.Name, proxy.get_mix(obj))
    # 4. the automatic re-pack cancelled: the document as it was, the object still marked
    packing, n_undo = obj.Packing, len(doc.UndoNames)
    params.SetInt("AutoRepackMaxInclusions", 1000)
    commands.run_with_progress.hook = lambda done, msg, state: state.update(cancel=True)
    try:
        _set_property_recorded(obj, "VolumeFraction", repr(round(vf0 - 0.01, 6)))
        Gui.doCommand(f"FreeCAD.getDocument({doc.Name!r}).recompute()")
        finished = pump_until(lambda: "did not finish" in obj.Status, 60)
    finally:
        commands.run_with_progress.hook = None
        params.RemInt("AutoRepackMaxInclusions")
    pump(5)
    log(f"automatic re-pack cancelled: Status {obj.Status!r}, state {obj.State}, undo {list(doc.UndoNames)[:2]}")
    check(finished and obj.Packing == packing and "Touched" in obj.State, f"after Cancel: {obj.Status!r}")
    check(len(doc.UndoNames) == n_undo + 1, f"undo steps after Cancel {list(doc.UndoNames)[:3]}")
    _set_property_recorded(obj, "VolumeFraction", repr(vf0))  # back to the mix of the packing: up to date
    Gui.doCommand(f"FreeCAD.getDocument({doc.Name!r}).recompute()")
    pump(5)
    check(obj.Packing == packing and obj.Status == "Up to date", f"back to the packed mix: {obj.Status!r}")
    STATE["fuller"] = (doc.Name, obj.Name, proxy.get_mix(obj))
    Gui.Selection.clearSelection()
    # (timing-sensitive on a loaded machine: the largest gap of the whole Re-pack was 0.31-0.53 s, 0.93-0.99 s
    # before the objects were written with progress and frozen views)
    check(repack_gap < 0.5, f"event gap {repack_gap:.3f} s during Re-pack (60 mm Fuller mix)")


def test_broken_json_keeps_mix():
    doc_name, obj_name, _mix = STATE["fuller"]
    obj = FreeCAD.getDocument(doc_name).getObject(obj_name)
    mix = obj.Proxy.check_mix(obj)[0]
    try:
        _broken_json_keeps_mix()
    finally:  # a failure must not leave the later tests a broken mix
        if mix is not None and obj.Proxy.check_mix(obj)[1]:
            close_dialog()
            obj.Proxy.set_mix(obj, mix)


def test_typed_value_is_checked_when_it_stands():
    """Issue 25: typing "0.25" into VolumeFraction in the property editor sets 0, 0, 0.2, 0.25, one keystroke
    apart; the 0 is not the user's value and gets no red line. A 0 that stays gets one, once it has stood."""
    from freecad.mesopack.gui import runner
    doc, obj, _mix = fuller_object()
    close_dialog()
    vf0 = float(obj.VolumeFraction)
    n_report = len(report_text())
    gaps = EventGaps(50).start()
    doc.openTransaction("Edit VolumeFraction")
    try:
        for v in (0.0, 0.0, 0.2, 0.25):  # "0", "0.", "0.2", "0.25": what the spin box sets, keystroke by keystroke
            obj.VolumeFraction = v
            pump_for(0.15)
    finally:
        doc.commitTransaction()
    pump_for(runner.EDIT_SETTLE_MS / 1000.0 + 0.8)
    text = _report_since(n_report)
    check("VolumeFraction" not in text and "must be positive" not in text,
          f"a red line for a keystroke of a valid value: {text!r}")
    check(not obj.Status.startswith("Invalid"), f"Status {obj.Status!r} after typing 0.25")
    # a 0 that stays: one line, after the settle time, not before
    n_report = len(report_text())
    doc.openTransaction("Edit VolumeFraction")
    obj.VolumeFraction = 0.0
    doc.commitTransaction()
    pump_for(0.3)
    check("must be positive" not in _report_since(n_report), "reported before the value stood")
    pump_until(lambda: "must be positive" in _report_since(n_report), 5.0)
    pump_for(0.5)
    text = _report_since(n_report)
    lines = [ln for ln in text.splitlines() if "must be positive" in ln]
    check(len(lines) == 1 and "VolumeFraction" in lines[0], f"not one line for a 0 that stays: {text!r}")
    check(obj.Status.startswith("Invalid"), f"Status {obj.Status!r} for 0")
    doc.openTransaction("Edit VolumeFraction")
    obj.VolumeFraction = vf0
    doc.commitTransaction()
    pump_for(0.2)
    check(not obj.Status.startswith("Invalid"), f"Status {obj.Status!r} after the value was put back")
    gap = gaps.stop().largest()
    check(gap < 0.5, f"event gap {gap:.3f} s while typing a property value")


def _broken_json_keeps_mix():
    doc, obj, _mix = fuller_object()
    close_dialog()
    proxy = obj.Proxy
    mix, err = proxy.check_mix(obj)
    check(not err and not proxy.is_stale(obj), f"the object is not in order before the test: {err}")
    packing, mixjson, grading = obj.Packing, obj.MixJSON, obj.Grading
    n_report = len(report_text())
    doc.openTransaction("Edit Grading")
    obj.Grading = grading[:-3] + "},{"  # what a slip in the property editor gives
    doc.commitTransaction()
    # said once the value has stood (runner.EDIT_SETTLE_MS): the editor sets the property at each keystroke
    pump_until(lambda: "'Grading' is not valid JSON" in _report_since(n_report), 5.0)
    text = _report_since(n_report)
    log(f"broken Grading: report {text.strip()!r}; Status {obj.Status!r}")
    check("'Grading' is not valid JSON" in text, f"no clear message: {text!r}")
    check(len([ln for ln in text.splitlines() if "Grading" in ln]) == 1, f"not one line: {text!r}")
    check(obj.MixJSON == mixjson, "MixJSON lost the last valid mix")
    check(obj.Status.startswith("Invalid mix"), f"Status {obj.Status!r}")
    doc.recompute()
    pump(5)
    text = _report_since(n_report)
    check("Traceback" not in text, f"traceback in the report view: {text!r}")
    check("nothing was rebuilt" in text, f"no message for the recompute: {text!r}")
    check(obj.Packing == packing, "the packing changed")
    grab_window(os.path.join(SHOTS, "broken_json_window.png"))
    # the panel opens with the last valid mix and says the property was invalid; OK puts it back, no re-pack
    how = _open_by_double_click(obj)
    panel = active_panel()
    check(panel is not None and panel.obj is obj, f"double-click ({how}) opened no panel on the object")
    check(panel.validation.ok and panel.validation.mix.to_dict() == mix, "the panel does not show the last valid mix")
    check("not valid" in panel.warn.text() and "last valid mix" in panel.warn.text(), panel.warn.text())
    shot_panel(panel, "broken_json")
    undo0 = list(doc.UndoNames)
    check(panel.accept(), "OK refused")
    pump(5)
    check(not Gui.Control.activeDialog(), "OK did not close the panel")
    check(proxy.check_mix(obj) == (mix, ""), f"the properties are not the mix again: {proxy.check_mix(obj)[1]}")
    check(obj.Grading == grading and obj.Packing == packing, "OK re-packed or changed the grading")
    check(obj.Status == "Up to date", f"Status {obj.Status!r}")
    check(list(doc.UndoNames)[:1] == ["MesoPack: set the mix"] and len(doc.UndoNames) == len(undo0) + 1,
          f"undo {list(doc.UndoNames)[:3]}")
    # broken Shapes, then Undo: the valid value, MixJSON and Status come back
    doc.openTransaction("Edit Shapes")
    obj.Shapes = "[{"
    doc.commitTransaction()
    check(obj.Status.startswith("Invalid mix") and obj.MixJSON == mixjson, f"Status {obj.Status!r}")
    doc.undo()
    pump(5)
    check(proxy.check_mix(obj) == (mix, "") and obj.Status == "Up to date", f"after undo: {obj.Status!r}")
    # a valid JSON value that is not a valid mix: named in one line, the mix kept
    n_report = len(report_text())
    obj.Length = 5.0
    pump_until(lambda: "specimen size" in _report_since(n_report), 5.0)
    text = _report_since(n_report)
    log(f"Length 5 mm: {text.strip()!r}")
    check("Length" in text and "specimen size" in text and obj.MixJSON == mixjson, f"report {text!r}")
    obj.Length = 60.0
    pump(5)
    check(proxy.check_mix(obj) == (mix, "") and obj.Status == "Up to date", f"after the fix: {obj.Status!r}")
    doc.recompute()
    check(obj.Packing == packing and "Traceback" not in report_text(), "recompute after the fix")


def test_undo_after_run_restores_mix_and_packing():
    doc, obj, _mix = fuller_object()
    proxy = obj.Proxy
    close_dialog()
    mix0 = proxy.get_mix(obj)
    from freecad.mesopack.objects.mesostructure import outputs
    p0 = obj.Packing
    v0 = outputs(obj)["matrix"].Shape.Volume
    undo0 = list(doc.UndoNames)
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    panel = MesostructureTaskPanel(obj)
    Gui.Control.showDialog(panel)
    pump()
    panel.set_values(volume_fraction=0.21, seed=5)
    check(panel.run(), f"run failed: {panel.last_error}")
    check(panel.accept(), "OK refused")
    pump(5)
    mix1, p1 = proxy.get_mix(obj), obj.Packing
    v1 = outputs(obj)["matrix"].Shape.Volume
    check(p1 != p0 and mix1 != mix0, "the run changed nothing")
    check(list(doc.UndoNames)[:1] == ["MesoPack: pack and build"] and len(doc.UndoNames) == len(undo0) + 1,
          f"one undo step per run: {undo0[:3]} -> {list(doc.UndoNames)[:3]}")
    Gui.doCommandGui("FreeCADGui.runCommand('Std_Undo', 0)")  # Edit > Undo
    pump(10)
    log(f"undo after a run: mix back {proxy.get_mix(obj) == mix0}, packing back {obj.Packing == p0}, "
        f"matrix volume {outputs(obj)['matrix'].Shape.Volume:.1f} (before {v0:.1f}, after the run {v1:.1f})")
    check(proxy.get_mix(obj) == mix0, "Undo did not bring back the previous mix")
    check(obj.Packing == p0 and not proxy.is_stale(obj), "Undo did not bring back the previous packing")
    check(abs(outputs(obj)["matrix"].Shape.Volume - v0) < 1e-6 * v0, "Undo did not bring back the solids")
    gaps = EventGaps(50).start()
    t0 = time.monotonic()
    doc.recompute()  # Refresh after the undo: no re-pack
    took = time.monotonic() - t0
    pump_for(0.5)
    gaps.stop()
    log(f"recompute after the undo: {took:.3f} s, largest gap {gaps.largest():.3f} s, Status {obj.Status!r}")
    check(obj.Packing == p0 and proxy.get_mix(obj) == mix0, "the recompute after Undo re-packed")
    check(took < 0.5, f"the recompute after Undo took {took:.2f} s")
    grab_window(os.path.join(SHOTS, "undo_after_run_window.png"))
    Gui.doCommandGui("FreeCADGui.runCommand('Std_Redo', 0)")
    pump(10)
    check(proxy.get_mix(obj) == mix1 and obj.Packing == p1, "Redo did not bring back the run")
    STATE["fuller"] = (doc.Name, obj.Name, mix1)


VP_MODULE = "freecad.mesopack.gui.view_providers"
OLD_VP_MODULE = "freecad.mesopack.objects.mesostructure"  # where the view providers were before they moved
OLD_DOC = os.path.join(HERE, "fixtures", "old_view_provider.FCStd")


def _vp_class(obj):
    vp = getattr(obj.ViewObject, "Proxy", None)
    return f"{type(vp).__module__}.{type(vp).__name__}" if vp is not None else None


def _saved_view_providers(path):
    """{(module, class)} of the Python view providers a saved document names (its GuiDocument.xml)."""
    import re
    import zipfile
    with zipfile.ZipFile(path) as z:
        xml = z.read("GuiDocument.xml").decode("utf-8")
    return set(re.findall(r'module="([^"]*)" class="([^"]*)"', xml))


def _check_view_providers(meso):
    """The Mesostructure and its outputs have the GUI layer's view providers, attached to them."""
    from freecad.mesopack.gui import view_providers
    vp = meso.ViewObject.Proxy
    check(type(vp) is view_providers.ViewProviderMesostructure, f"{meso.Name}: view provider {_vp_class(meso)}")
    check(getattr(vp, "Object", None) is meso, "the view provider is not attached to its object")
    check(os.path.isfile(vp.getIcon()), f"icon {vp.getIcon()}")
    check(vp.claimChildren() == list(meso.Group) and meso.Group, "the outputs are not the tree children")
    for o in meso.Group:
        check(type(getattr(o.ViewObject, "Proxy", None)) is view_providers.ViewProviderOutput,
              f"{o.Name}: view provider {_vp_class(o)}")


def _double_click_shows(doc, obj, mix, what):
    """Double-click ``obj`` in the tree: the task panel opens on it with ``mix`` and its stored result."""
    how = _open_by_double_click(obj)
    log(f"{what} via {how}")
    check(Gui.Control.activeDialog(), f"double-click ({how}) on the {what} object opened no dialog")
    panel = active_panel()
    check(panel is not None, f"no panel shown after double-click ({how})")
    check(panel.obj is not None and (panel.obj.Document.Name, panel.obj.Name) == (doc.Name, obj.Name),
          f"panel on {getattr(panel.obj, 'Name', None)}, not on the {what} {obj.Name}")
    check(panel.validation.mix.to_dict() == mix, f"the {what} panel shows another mix")
    check(panel.results.isVisible(), f"no result shown ({what})")
    return panel, how


def test_save_reopen_double_click():
    """Save, close and reopen the document: the file names the view providers by gui.view_providers, they are
    restored with the colours as saved (no restyling on reopening), double-click shows the same values (no
    re-packing)."""
    from freecad.mesopack.objects.mesostructure import outputs
    doc_name, obj_name, mix = STATE["fuller"]
    doc = FreeCAD.getDocument(doc_name)
    path = os.path.join(OUT, f"{doc_name}.FCStd")
    packing = doc.getObject(obj_name).Packing
    matrix = outputs(doc.getObject(obj_name))["matrix"]
    matrix.ViewObject.ShapeColor = (0.9, 0.1, 0.1)  # a colour of the user's: kept
    matrix.ViewObject.Transparency = 40
    matrix_name = matrix.Name
    doc.saveAs(path)
    saved = {c for m, c in _saved_view_providers(path) if c.startswith("ViewProvider")}
    check(saved == {"ViewProviderMesostructure", "ViewProviderOutput"}, f"saved view providers {saved}")
    mods = {m for m, c in _saved_view_providers(path) if c.startswith("ViewProvider")}
    check(mods == {VP_MODULE}, f"the file names the view providers by {mods}")
    FreeCAD.closeDocument(doc_name)
    pump()
    doc = FreeCAD.openDocument(path)
    pump(5)
    check(doc.Name == doc_name, f"reopened as {doc.Name}")
    obj = doc.getObject(obj_name)
    check(obj is not None and hasattr(getattr(obj, "Proxy", None), "get_mix"),
          "the Mesostructure proxy was not restored (is the addon in a Mod folder?)")
    check(obj.Packing == packing, "the packing changed on reopening")
    _check_view_providers(obj)
    vo = doc.getObject(matrix_name).ViewObject
    check(tuple(round(x, 2) for x in vo.ShapeColor[:3]) == (0.9, 0.1, 0.1) and vo.Transparency == 40,
          f"the matrix was restyled on reopening: {vo.ShapeColor} {vo.Transparency}")
    panel, how = _double_click_shows(doc, obj, mix, "reopened")
    shot_panel(panel, "reopened_from_file")
    panel.reject()
    pump()


def test_old_document_view_provider():
    """A document saved before the view providers moved to gui/view_providers.py (tests/gui/fixtures/
    old_view_provider.FCStd: saved by MesoPack's GUI on FreeCAD 0.20.2 with api.generate, Example 5.2 in a 30 mm
    cube, fraction 0.1, seed 3; its GuiDocument.xml names module="freecad.mesopack.objects.mesostructure"):
    the view providers are restored as the new classes (through the object module's __getattr__), keep the
    saved colours, double-click opens the task panel, and saving it again names the new module."""
    import shutil
    from freecad.mesopack.objects.mesostructure import is_mesostructure, outputs
    close_dialog()
    old = _saved_view_providers(OLD_DOC)
    check({m for m, c in old if c.startswith("ViewProvider")} == {OLD_VP_MODULE}, f"fixture names {old}")
    path = os.path.join(OUT, "old_view_provider.FCStd")
    shutil.copyfile(OLD_DOC, path)
    for name in list(FreeCAD.listDocuments()):
        if name == "old_view_provider":
            FreeCAD.closeDocument(name)
    doc = FreeCAD.openDocument(path)
    pump(5)
    metas = [o for o in doc.Objects if is_mesostructure(o)]
    check(len(metas) == 1, f"objects {[o.Name for o in doc.Objects]}")
    obj = metas[0]
    check(obj.NumberOfInclusions == 11 and obj.Packing, "the stored packing was not restored")
    _check_view_providers(obj)
    out = outputs(obj)
    check(out["matrix"].ViewObject.Transparency == 85, f"matrix transparency {out['matrix'].ViewObject.Transparency}")
    d13 = tuple(round(x, 3) for x in out["aggregates"][13.0].ViewObject.ShapeColor[:3])
    check(d13 == (0.173, 0.627, 0.173), f"D13 colour {d13} (saved: 0.173, 0.627, 0.173)")
    check(not out["fem"].ViewObject.Visibility, "the FEM compound is shown")
    mix = obj.Proxy.get_mix(obj)
    check(mix["specimen"]["size"] == [30.0, 30.0, 30.0] and mix["packing"]["seed"] == 3, f"mix {mix}")
    FreeCAD.setActiveDocument(doc.Name)
    panel, how = _double_click_shows(doc, obj, mix, "old document's")
    shot_panel(panel, "old_document")
    panel.reject()
    pump()
    again = os.path.join(OUT, "old_view_provider_saved_again.FCStd")
    doc.saveAs(again)
    mods = {m for m, c in _saved_view_providers(again) if c.startswith("ViewProvider")}
    check(mods == {VP_MODULE}, f"saved again, the file names the view providers by {mods}")
    FreeCAD.closeDocument(doc.Name)
    pump()


def test_view_provider_colours():
    """The view provider colours the outputs after a build made from Python (no command, no panel) and again
    after a rebuild; undoing the rebuild gives back the colours of before it."""
    from freecad.mesopack import api
    from freecad.mesopack.core import load_mesostructure
    from freecad.mesopack.gui import view
    from freecad.mesopack.objects.mesostructure import outputs
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_colours.json"), n=2, size=40.0, seed=3)
    doc = FreeCAD.newDocument("GuiColours")
    meso = api.build(doc, path)
    pump()
    _check_view_providers(meso)
    out = outputs(meso)
    colors = view.class_colors(out["aggregates"])
    check(len(colors) >= 2, f"classes {sorted(colors)}")

    def styled():
        bad = []
        for d, o in outputs(meso)["aggregates"].items():
            got = tuple(round(x, 3) for x in o.ViewObject.ShapeColor[:3])
            if got != tuple(round(x, 3) for x in colors[d]) or o.ViewObject.Transparency != 0:
                bad.append(f"{o.Name} {got}")
        m = outputs(meso)["matrix"].ViewObject
        if tuple(round(x, 2) for x in m.ShapeColor[:3]) != tuple(round(x, 2) for x in view.MATRIX_COLOR) or \
                m.Transparency != view.MATRIX_TRANSPARENCY:
            bad.append(f"matrix {m.ShapeColor} {m.Transparency}")
        if outputs(meso)["fem"].ViewObject.Visibility:
            bad.append("FEM compound shown")
        return bad

    check(not styled(), f"not coloured after api.build: {styled()}")
    m = out["matrix"].ViewObject
    m.ShapeColor, m.Transparency = (1.0, 0.0, 0.0), 0
    meso.Proxy.run(meso, meso=load_mesostructure(path))  # the same packing again: same outputs, rebuilt
    pump()
    check(not styled(), f"not coloured after a rebuild: {styled()}")
    m.ShapeColor = (0.0, 0.0, 1.0)
    check(doc.UndoCount > 0, "no undo step for the rebuild")
    doc.undo()  # FreeCAD gives back the view properties of before the rebuild; no restyling on top
    pump()
    got = tuple(round(x, 2) for x in m.ShapeColor[:3])
    check(got == (1.0, 0.0, 0.0) and m.Transparency == 0, f"after undo: {got} {m.Transparency}")
    FreeCAD.closeDocument(doc.Name)
    pump()


# ------------------------------------------------------------------------------------------------------------
# Meshing: the MesoPack Mesh command (progress, Cancel, recorded line) and the FEM workbench's Gmsh task panel

def recorded_build(name, path):
    """A new document ``name`` with a Mesostructure built from the packing file ``path``, made through recorded
    lines (``Gui.doCommand``, as the user's own would be), so that the recorded macro can replay what a test does
    on it. Returns (document, Mesostructure)."""
    Gui.doCommand(f"FreeCAD.newDocument({name!r})")
    Gui.doCommand(f"from freecad.mesopack import api; api.build(FreeCAD.getDocument({name!r}), {path!r})")
    doc = FreeCAD.getDocument(name)
    return doc, [o for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")][0]


def lattice_packing(path, n=2, size=40.0, seed=1, fill=0.8):
    """A mesostructure file with n^3 ellipsoids, one per lattice cell (non-overlapping by construction)."""
    import numpy as np
    from freecad.mesopack.core import Mesostructure
    rng = np.random.default_rng(seed)
    h = size / n
    idx = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 3)
    a = rng.uniform(0.7, 1.0, len(idx)) * 0.5 * fill * h
    semi = np.stack([a, 0.8 * a, 0.6 * a], 1)
    q, _r = np.linalg.qr(rng.normal(size=(len(idx), 3, 3)))
    axes = q * np.sign(np.linalg.det(q))[:, None, None]  # rows orthonormal, right-handed
    sieve = np.round(2 * a)
    lo, hi = float(sieve.min()), float(sieve.max()) + 1.0
    phi = float((4.0 / 3.0 * np.pi * semi.prod(axis=1)).sum() / size ** 3)
    target = {"volume_fraction": phi, "size_range": [lo, hi], "grading": [[lo, 0.0], [hi, 100.0]],
              "interpolation": "linear"}
    meso = Mesostructure([0.0, 0.0, 0.0], [size] * 3, "inside", 0.0, 0.0, target, sieve, (idx + 0.5) * h, semi,
                         axes)
    meso.validate().save(path)
    return path


class EventGaps:
    """A QTimer ticking every ``interval`` ms; ``largest()`` is the longest time the event loop did not run."""

    def __init__(self, interval=50):
        self.timer = QtCore.QTimer()
        self.timer.setInterval(interval)
        self.timer.timeout.connect(self._tick)
        self.ticks = []

    def _tick(self):
        self.ticks.append(time.monotonic())

    def start(self):
        self.ticks = [time.monotonic()]
        self.timer.start()
        return self

    def stop(self):
        self.timer.stop()
        self.ticks.append(time.monotonic())
        return self

    def where(self, marks):
        """(gap, text): the longest gap and the last of ``marks`` ((time, text) pairs) before its end."""
        gaps = [(b - a, a, b) for a, b in zip(self.ticks, self.ticks[1:])]
        if not gaps:
            return 0.0, ""
        g, a, b = max(gaps)
        before = [f"{t - a:+.2f} s {m}" for t, m in marks if t <= b]
        return g, "; ".join(before[-3:])

    def largest(self, start=None, end=None):
        """The longest gap between ticks (clipped to [start, end] when given), in seconds."""
        return self.largest_at(start, end)[0]

    def largest_at(self, start=None, end=None):
        """(the longest gap, the time it began)."""
        best, at = 0.0, None
        for a, b in zip(self.ticks, self.ticks[1:]):
            lo = a if start is None else max(a, start)
            hi = b if end is None else min(b, end)
            if hi - lo > best:
                best, at = hi - lo, lo
        return best, at

    def gaps_over(self, limit):
        """Every gap longer than ``limit`` s: [(start, length)]."""
        return [(a, b - a) for a, b in zip(self.ticks, self.ticks[1:]) if b - a > limit]


def around(marks, t, n=2):
    """The progress messages just before and after time ``t`` (for saying where an event gap happened)."""
    before = [m for tm, m in marks if tm <= t][-n:]
    after = [m for tm, m in marks if tm > t][:n]
    return f"after {before} / before {after}"


def mesh_dialogs():
    return [d for d in main_window().findChildren(QtWidgets.QProgressDialog)
            if d.objectName() == "MesoPackMeshProgress" and d.isVisible()]


def gmsh_children():
    """Gmsh processes that are children of this FreeCAD."""
    me, found = os.getpid(), []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                st = f.read()
        except OSError:
            continue
        comm = st[st.index("(") + 1:st.rindex(")")]
        ppid = int(st[st.rindex(")") + 2:].split()[1])
        if ppid == me and "gmsh" in comm:
            found.append(int(d))
    return found


def _mesh_members(analysis):
    return [o for o in analysis.Group if o.isDerivedFrom("Fem::FemMeshObject") and
            hasattr(o, "CharacteristicLengthMax")]


def test_mesh_command():
    """Mesh from the toolbar on a 40 mm cube with 8 aggregates: the event loop keeps running while Gmsh
    runs, the analysis made by the command becomes the active one, the recorded line replays headless."""
    import FemGui
    from freecad.mesopack.gui import commands
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_mesh_lattice.json"), n=2, size=40.0, seed=5)
    Gui.doCommand("FreeCAD.newDocument('GuiMesh')")
    Gui.doCommand("from freecad.mesopack import api")
    Gui.doCommand(f"api.build(FreeCAD.getDocument('GuiMesh'), {path!r})")
    doc = FreeCAD.getDocument("GuiMesh")
    FreeCAD.setActiveDocument(doc.Name)
    metas = [o for o in doc.Objects if commands.is_mesostructure(o)]
    check(len(metas) == 1, f"objects {[o.Name for o in doc.Objects]}")
    meso = metas[0]
    check(not [o for o in doc.Objects if o.isDerivedFrom("Fem::FemAnalysis")], "an analysis exists already")
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(meso)
    pump()
    check(Gui.isCommandActive("MesoPack_Mesh"), "Mesh not active with a Mesostructure selected")
    before = {o.Name for o in doc.Objects}
    console_before = console_text()
    marks, seen = [], {}

    def hook(done, msg, state):
        now = time.monotonic()
        marks.append((now, done, msg))
        if "label" not in seen:
            dl = mesh_dialogs()
            seen["label"] = dl[0].labelText() if dl else ""
            seen["modality"] = str(dl[0].windowModality()).rsplit(".", 1)[-1] if dl else None
        if msg.startswith("Gmsh") and "shot" not in seen and mesh_dialogs():
            seen["shot"] = os.path.join(SHOTS, "mesh_progress.png")
            mesh_dialogs()[0].grab().save(seen["shot"])

    gaps = EventGaps(50)
    commands.mesh_with_progress.hook = hook
    commands.MeshMesostructure.last_result = None
    t0 = time.monotonic()
    gaps.start()
    try:
        Gui.runCommand("MesoPack_Mesh")
    finally:
        gaps.stop()
        commands.mesh_with_progress.hook = None
    elapsed = time.monotonic() - t0
    pump(5)
    res = commands.MeshMesostructure.last_result
    check(res is not None, f"the Mesh command failed: {report_text()[-400:]!r}")
    gmsh_t = [t for t, _d, m in marks if m.startswith("Gmsh")]
    read_t = [t for t, _d, m in marks if m.startswith("reading")]
    g_start, g_end = (gmsh_t[0], (read_t or gmsh_t)[-1]) if gmsh_t else (t0, t0 + elapsed)
    gap_gmsh = gaps.largest(g_start, g_end)
    gap_all = gaps.largest()
    # where the longest gap outside Gmsh is: before it (analysis, geometry) or after it (reading, checks)
    gap_before = gaps.largest(None, g_start)
    gap_after = gaps.largest(g_end, None)
    log(f"mesh command: {res.get('elements')} elements, {res.get('nodes')} nodes in {elapsed:.1f} s "
        f"(api time {res.get('time', 0):.1f} s, stages {res.get('times')}); {len(marks)} progress calls, "
        f"{len(gaps.ticks)} timer ticks")
    log(f"mesh command: largest event gap while Gmsh ran {gap_gmsh:.3f} s; whole command {gap_all:.3f} s "
        f"(before Gmsh {gap_before:.3f} s, after Gmsh {gap_after:.3f} s)")
    log(f"mesh command: dialog label {seen.get('label')!r}, modality {seen.get('modality')}")
    STATE["mesh_gaps"] = (gap_gmsh, gap_all, gap_before, gap_after)
    check(isinstance(res.get("elements"), int) and res["elements"] > 0, f"elements {res.get('elements')}")
    for key in ("nodes", "time", "phases", "inverted", "gamma_min", "gamma_mean"):
        check(key in res, f"the result has no {key!r}: {sorted(res)}")
    check(res["inverted"] == 0, f"{res['inverted']} inverted elements")
    new_an = [o for o in doc.Objects if o.isDerivedFrom("Fem::FemAnalysis") and o.Name not in before]
    check(len(new_an) == 1, f"the command made {len(new_an)} analyses")
    analysis = new_an[0]
    mesh_obj = _mesh_members(analysis)[0]
    check(mesh_obj.FemMesh.VolumeCount == res["elements"] > 0,
          f"mesh object {mesh_obj.FemMesh.VolumeCount} volumes, result {res['elements']}")
    active = FemGui.getActiveAnalysis()
    check(active is not None and active.Name == analysis.Name,
          f"active analysis {getattr(active, 'Name', None)}, the command made {analysis.Name}")
    check(commands.mesostructure_of_analysis(analysis) == meso, "the analysis does not mesh the Mesostructure")
    check(gmsh_t, f"no progress while Gmsh ran: {[m for _t, _d, m in marks]}")
    check(seen.get("modality") == str(QtCore.Qt.WindowModal).rsplit(".", 1)[-1],
          f"dialog modality {seen.get('modality')}")
    check("estimate" in seen.get("label", ""), f"no estimate in the dialog label: {seen.get('label')!r}")
    check(gap_gmsh < 0.5, f"the event loop stopped for {gap_gmsh:.2f} s while Gmsh ran")
    # the whole command on this small structure: reading, checking and repairing run in a worker thread
    check(gap_all < 0.5, f"the event loop stopped for {gap_all:.2f} s during the mesh command")
    new_console = console_text()[len(console_before):]
    line = "api.mesh(FreeCAD.getDocument('GuiMesh').getObject(%r))" % meso.Name
    check(line in new_console, f"{line} not recorded: {new_console[-500:]!r}")
    check(new_console.count("api.mesh(") == 1, f"recorded more than once: {new_console!r}")
    check(mesh_obj.FemMesh.VolumeCount == res["elements"], "recording the line meshed again")
    text = report_text()
    check("Traceback" not in text, "traceback in the report view")
    summary = [ln for ln in text.splitlines() if "elements" in ln and "gamma" in ln and meso.Label in ln]
    check(summary and "inverted" in summary[-1], f"no summary line in the report view: {text[-400:]!r}")
    log(f"mesh command: report line {summary[-1]!r}")
    # what the command meshes, by selection: outputs -> the Mesostructure; analysis members -> the analysis
    fem_out = [o for o in meso.Group if getattr(o, "Role", "") == "fem"][0]
    picks = {fem_out.Name: meso, mesh_obj.Name: analysis, analysis.Name: analysis,
             mesh_obj.MeshGroupList[0].Name: analysis}
    picks.update({o.Name: analysis for o in analysis.Group if o.isDerivedFrom("App::MaterialObjectPython")})
    for name, want in picks.items():
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(doc.getObject(name))
        got = commands.mesh_target()
        check(got == want, f"selecting {name} targets {getattr(got, 'Name', None)}, not {want.Name}")
    Gui.Selection.clearSelection()
    for o in doc.Objects:
        if o.ViewObject is not None and o is not mesh_obj and o.isDerivedFrom("Part::Feature"):
            o.ViewObject.Visibility = False
    mesh_obj.ViewObject.Visibility = True
    shot_3d("mesh_command")
    Gui.Selection.clearSelection()
    STATE["mesh"] = (doc.Name, meso.Name, analysis.Name)


def _cancel_run(select, cancel_after_ms=500):
    """Run the Mesh command on ``select`` and press the dialog's Cancel ``cancel_after_ms`` after Gmsh
    started. Returns (seconds from the click to the command's return, messages, largest event gap)."""
    from freecad.mesopack.gui import commands
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(select)
    pump()
    check(Gui.isCommandActive("MesoPack_Mesh"), f"Mesh not active on {select.Name}")
    info = {"clicked": None, "gmsh_pids": []}
    marks = []

    def press_cancel():
        info["gmsh_pids"] = gmsh_children()
        for d in mesh_dialogs():
            buttons = d.findChildren(QtWidgets.QPushButton)
            if buttons:
                info["clicked"] = time.monotonic()
                buttons[0].click()
                return
        info["clicked"] = False

    def hook(done, msg, state):
        marks.append(msg)
        if msg.startswith("Gmsh") and "timer" not in info:
            info["timer"] = True
            QtCore.QTimer.singleShot(cancel_after_ms, press_cancel)

    commands.mesh_with_progress.hook = hook
    commands.MeshMesostructure.last_result = None
    gaps = EventGaps(50).start()
    try:
        Gui.runCommand("MesoPack_Mesh")
    finally:
        gaps.stop()
        commands.mesh_with_progress.hook = None
    done = time.monotonic()
    pump(5)
    check(info["clicked"], f"Cancel was never pressed (Gmsh finished first?): {marks[-3:]}")
    check(info["gmsh_pids"], "no Gmsh process was running when Cancel was pressed")
    check(commands.MeshMesostructure.last_result is None, "a cancelled mesh reported a result")
    return done - info["clicked"], marks, gaps.largest(), info["gmsh_pids"]


def test_mesh_cancel():
    """Cancel while Gmsh runs (100 mm cube, 64 aggregates: Gmsh needs about half a minute): Gmsh is killed,
    the mesh stays empty, the document is as it was, nothing is recorded, no traceback."""
    from freecad.mesopack import api
    from freecad.mesopack.gui import commands
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_mesh_cancel.json"), n=4, size=100.0, seed=2)
    doc = FreeCAD.newDocument("GuiMeshCancel")  # not recorded: the macro must not hold this document
    FreeCAD.setActiveDocument(doc.Name)
    meso = api.build(doc, path)
    pump(5)
    console_before, report_before = console_text(), report_text()
    # 1. a Mesostructure without analysis: the analysis api.mesh makes first does not stay behind
    before = doc_state(doc)
    took, marks, gap, pids = _cancel_run(meso)
    log(f"mesh cancel (no analysis yet): returned {took:.2f} s after Cancel; Gmsh pids {pids}; "
        f"largest event gap {gap:.3f} s; last messages {marks[-2:]}")
    check(took < 2.0, f"the command returned {took:.1f} s after Cancel")
    check(not gmsh_children(), f"Gmsh still running after Cancel: {gmsh_children()}")
    after = doc_state(doc)
    log(f"mesh cancel (no analysis yet): redo stack after Cancel {after['redo']} (before {before['redo']})")
    after["redo"] = before["redo"]  # the analysis api.mesh made and committed is undone: it can be redone
    check(after == before, f"a cancelled mesh changed the document: {state_diff(before, after)}")
    # 2. an existing analysis, selected: its mesh object stays empty
    analysis = api.make_fem_analysis(meso)  # directly, not recorded, like the document
    doc.recompute()
    mesh_obj = _mesh_members(analysis)[0]
    check(mesh_obj.FemMesh.VolumeCount == 0, "a new mesh object has elements")
    pump(5)
    before = doc_state(doc)
    props = {p: str(getattr(mesh_obj, p)) for p in mesh_obj.PropertiesList if p not in ("FemMesh",)}
    took, marks, gap, pids = _cancel_run(analysis)
    log(f"mesh cancel (analysis selected): returned {took:.2f} s after Cancel; Gmsh pids {pids}; "
        f"largest event gap {gap:.3f} s")
    check(took < 2.0, f"the command returned {took:.1f} s after Cancel")
    check(not gmsh_children(), f"Gmsh still running after Cancel: {gmsh_children()}")
    check(mesh_obj.FemMesh.VolumeCount == 0 and mesh_obj.FemMesh.NodeCount == 0,
          f"the cancelled mesh has {mesh_obj.FemMesh.VolumeCount} elements")
    changed = [p for p, v in props.items() if str(getattr(mesh_obj, p)) != v]
    check(not changed, f"a cancelled mesh changed {changed}")
    after = doc_state(doc)
    check(after == before, f"a cancelled mesh changed the document: {state_diff(before, after)}")
    new_console = console_text()[len(console_before):]
    check("api.mesh(" not in new_console, f"a cancelled mesh was recorded: {new_console!r}")
    new_report = report_text()[len(report_before):]
    check("Traceback" not in new_report, f"traceback: {new_report!r}")
    cancelled = [ln for ln in new_report.splitlines() if "cancelled" in ln]
    check(len(cancelled) == 2, f"expected one line per cancel: {new_report!r}")
    check(commands.MeshMesostructure.last_result is None, "result after cancel")
    # 3. a failure (MeshError from api.mesh): one line, no traceback, nothing recorded, the document unchanged
    from freecad.mesopack.fem.gmsh import MeshError
    real_mesh = api.mesh

    def failing_mesh(target, size=None, progress=None, cancel=None, **kw):
        if progress:
            progress(0.5, "Gmsh: half way (test)")
        raise MeshError("Gmsh failed (exit 1): no volume elements (test)")

    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(analysis)
    console_before, report_before = console_text(), report_text()
    api.mesh = failing_mesh
    try:
        Gui.runCommand("MesoPack_Mesh")
    finally:
        api.mesh = real_mesh
    pump(5)
    after = doc_state(doc)
    check(after == before, f"a failed mesh changed the document: {state_diff(before, after)}")
    new_report = report_text()[len(report_before):]
    lines = [ln for ln in new_report.splitlines() if ln.strip()]
    check("Traceback" not in new_report and len(lines) == 1 and "no volume elements (test)" in lines[0],
          f"report view after a failure: {new_report!r}")
    check("api.mesh(" not in console_text()[len(console_before):], "a failed mesh was recorded")
    check(not mesh_dialogs(), "the progress dialog stayed open")
    log(f"mesh failure: {lines[0]!r}")
    Gui.Selection.clearSelection()
    FreeCAD.closeDocument(doc.Name)
    pump(5)


def test_elastic_command():
    """Elastic analysis from the toolbar on a periodic structure (aggregates trimmed by the box): PBC is the
    default there; with CalculiX chosen in the preferences the event loop keeps running while CalculiX runs; the
    isotropic fit of a composite lies between the Hashin-Shtrikman bounds; the result file is written; the
    recorded line replays headless. Then with the default preference (MesoPack's solver): the same C to 1e-6,
    FEM result objects again, the event loop running; the results window and the result objects are checked on
    that second result."""
    import json
    import sys
    from freecad.mesopack.gui import commands
    from freecad.mesopack.core.micromech import bulk_shear, hashin_shtrikman
    close_dialog()
    sys.path.insert(0, os.path.join(ROOT, "tests", "app"))
    from lattice import lattice
    path = os.path.join(OUT, "gui_elastic_periodic.json")
    lattice(2, boundary="periodic", shift=0.5, seed=12).save(path)
    Gui.doCommand("FreeCAD.newDocument('GuiElastic')")
    Gui.doCommand("from freecad.mesopack import api")
    Gui.doCommand(f"api.build(FreeCAD.getDocument('GuiElastic'), {path!r})")
    doc = FreeCAD.getDocument("GuiElastic")
    FreeCAD.setActiveDocument(doc.Name)
    meso = [o for o in doc.Objects if commands.is_mesostructure(o)][0]
    Gui.doCommand("an = api.make_fem_analysis(FreeCAD.getDocument('GuiElastic').getObject(%r), size='coarse', "
                  "characteristic_length=15, order='1st')" % meso.Name)
    mats = [o for o in doc.Objects if hasattr(o, "MesoPackRole") and hasattr(o, "Material")]
    for m in mats:  # mortar 25 GPa, aggregates 70 GPa (property editor values, as a user would set them)
        card = dict(m.Material)
        card["YoungsModulus"] = "25000 MPa" if m.MesoPackRole == "matrix" else "70000 MPa"
        card["PoissonRatio"] = "0.2"
        m.Material = card
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(meso)
    pump()
    check(Gui.isCommandActive("MesoPack_Elastic"), "Elastic not active with a Mesostructure selected")
    console_before = console_text()
    from freecad.mesopack.gui import preferences
    check(preferences.defaults()["elastic_engine"] == "auto", "MesoPack's solver is not the default")
    res, marks, dones, gaps = run_elastic_command("calculix")
    check(res is not None, f"the Elastic command failed: {report_text()[-400:]!r}")
    back = [(a, b) for a, b in zip(dones, dones[1:]) if b[0] < a[0] - 1e-9]
    check(not back, f"the progress bar went back: {back[:3]}")
    ccx_t = [t for t, m in marks if m.startswith("CalculiX")]
    check(ccx_t, f"no progress while CalculiX ran: {[m for _t, m in marks][:10]}")
    gap_ccx = gaps.largest(ccx_t[0], ccx_t[-1])
    gap_all, gap_at = gaps.largest_at()
    log(f"elastic command: bc {res['bc']}, E {res['E']:.0f} MPa, nu {res['nu']:.4f}, {res['elements']} elements, "
        f"times {res['times']}; largest event gap while CalculiX ran {gap_ccx:.3f} s, whole command {gap_all:.3f} s")
    for t0, g in gaps.gaps_over(0.25):
        log(f"elastic command: event gap {g:.3f} s at +{t0 - gaps.ticks[0]:.2f} s, {around(marks, t0)}")
    STATE["elastic_gaps"] = (gap_ccx, gap_all)
    check(res["bc"] == "pbc" and res["ties_interpolated"] == 0, f"bc {res['bc']}, {res.get('ties_interpolated')}")
    hs = hashin_shtrikman(*bulk_shear(25000.0, 0.2), *bulk_shear(70000.0, 0.2), res["fraction"])
    check(hs["E_lower"] < res["E"] < hs["E_upper"], f"E {res['E']} outside HS {hs}")
    check(os.path.isfile(res["json"]) and json.load(open(res["json"]))["E"] == res["E"], "no result file")
    check(gap_ccx < 0.5, f"the event loop stopped for {gap_ccx:.2f} s while CalculiX ran")
    # meshing, writing the input and reading the results (worker threads) included; FreeCAD's own copy of the
    # mesh into the document (PropertyFemMesh, GUI thread, ~20 us per element) is measured and allowed for
    from freecad.mesopack.fem.gmshpatch import report as mesh_report
    from freecad.mesopack.fem.analysis import gmsh_mesh_of
    analysis = [o for o in doc.Objects if o.isDerivedFrom("Fem::FemAnalysis")][-1]
    mrep = mesh_report(gmsh_mesh_of(analysis))
    copy_s = float(mrep.get("femmesh_assign", 0.0))
    read_s = float(mrep.get("femmesh_read", 0.0))
    log(f"elastic command: FreeCAD's Fem.read took {read_s:.3f} s, its FemMesh assignment {copy_s:.3f} s")
    # FreeCAD's reader and its FemMesh property copy are C++ calls that hold the interpreter lock (one in the
    # reader thread, one in the GUI thread): the event loop stops for each; they happen between the first
    # "checking and reading the mesh" message and the next message. Everything else must keep the loop running.
    reading = [t for t, m in marks if m.startswith("checking and reading the mesh")]
    check(reading, f"no 'checking and reading the mesh' progress: {[m for _t, m in marks][:20]}")
    after = [t for t, m in marks if t > reading[-1]]
    r0, r1 = reading[0], after[0] if after else gaps.ticks[-1]
    # the FEM result mesh: FreeCAD's copy of the mesh and its view provider's build of it, between the last mark
    # before the result objects and the first of them
    made = [t for t, m in marks if m.startswith("FEM result objects")]
    check(made, f"no 'FEM result objects' progress: {[m for _t, m in marks][-10:]}")
    m0 = max(t for t, _m in marks if t < made[0])
    mesh_s = float(res["times"].get("result_mesh", 0.0))
    gap_out = max(gaps.largest(gaps.ticks[0], r0), gaps.largest(r1, m0), gaps.largest(made[0], gaps.ticks[-1]))
    gap_read = gaps.largest(r0, r1)
    gap_res = gaps.largest(m0, made[0])
    log(f"elastic command: largest gap outside the mesh read {gap_out:.3f} s, during it {gap_read:.3f} s; "
        f"while the result mesh was made {gap_res:.3f} s (FreeCAD's copy and view {mesh_s:.3f} s)")
    check(gap_out < 0.5, f"the event loop stopped for {gap_out:.2f} s during the elastic command (outside "
          f"FreeCAD's mesh read and copies)")
    check(gap_res < 0.5 + mesh_s, f"the event loop stopped for {gap_res:.2f} s while the result mesh was made "
          f"(FreeCAD's copy and view {mesh_s:.2f} s)")
    check(gap_read < 0.5 + max(copy_s, read_s), f"the event loop stopped for {gap_read:.2f} s while the mesh was "
          f"read (FreeCAD's Fem.read {read_s:.2f} s, FemMesh copy {copy_s:.2f} s)")
    new_console = console_text()[len(console_before):]
    line = "api.solve_elastic(FreeCAD.getDocument('GuiElastic').getObject(%r), bc='pbc', engine='calculix')" % \
        meso.Name
    check(line in new_console, f"{line} not recorded: {new_console[-500:]!r}")
    check("Traceback" not in report_text(), "traceback in the report view")
    check("CalculiX" in res.get("solver", "") or "ccx" in res["times"], f"not CalculiX: {res.get('solver')}")
    res = elastic_own_solver(doc, meso, res)
    check_results_window(res, meso.Label)
    check_result_objects(doc, res)


def run_elastic_command(engine=None):
    """Run the Elastic command from the toolbar (with ``engine`` as the preference for this run, else the
    preference as it is) while a heartbeat runs; returns (its result or None, [(time, message)] and [(done,
    message)] of its progress, the EventGaps)."""
    from freecad.mesopack.gui import commands, preferences
    marks = []
    dones = []

    def hook(done, msg, state):
        marks.append((time.monotonic(), msg))
        dones.append((done, msg))
    commands.elastic_with_progress.hook = hook
    commands.ElasticAnalysis.last_result = None
    if engine is not None:
        preferences.save({"elastic_engine": engine})
    gaps = EventGaps(50).start()
    try:
        Gui.runCommand("MesoPack_Elastic")
    finally:
        gaps.stop()
        commands.elastic_with_progress.hook = None
        if engine is not None:
            FreeCAD.ParamGet(preferences.PARAMS).RemString("ElasticEngine")
    pump(5)
    return commands.ElasticAnalysis.last_result, marks, dones, gaps


def elastic_own_solver(doc, meso, ccx):
    """The Elastic command again with the default preference, MesoPack's own solver, on the mesh CalculiX solved:
    the same C to 1e-6 and the same E; FEM result objects of the same names (CalculiX's replaced); the event loop
    running (the result mesh's copy, FreeCAD's, allowed for); the engine named in the Report view and the macro
    line. Returns the result."""
    import numpy as np
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(meso)
    pump()
    console_before = console_text()
    res, marks, _dones, gaps = run_elastic_command()
    check(res is not None, f"the Elastic command with MesoPack's solver failed: {report_text()[-400:]!r}")
    check(res.get("engine") not in (None, "calculix") and "ccx" not in res["times"], f"engine {res.get('engine')}")
    C, C0 = np.array(res["C"]), np.array(ccx["C"])
    d = float(np.abs(C - C0).max() / np.abs(C0).max())
    check(d < 1e-6, f"MesoPack's solver differs from CalculiX by {d:.2e} (C)")
    check(res.get("results") == ccx.get("results") and all(doc.getObject(n) for n in res["results"]),
          f"result objects {res.get('results')} (CalculiX's {ccx.get('results')})")
    made = [t for t, m in marks if m.startswith("FEM result objects")]
    check(made, f"no 'FEM result objects' progress: {[m for _t, m in marks][-10:]}")
    m0 = max(t for t, _m in marks if t < made[0])
    mesh_s = float(res["times"].get("result_mesh", 0.0))
    gap_out = max(gaps.largest(gaps.ticks[0], m0), gaps.largest(made[0], gaps.ticks[-1]))
    gap_res = gaps.largest(m0, made[0])
    log(f"elastic command, {res['solver']}: C differs from CalculiX's by {d:.1e}; times {res['times']}; largest "
        f"event gap {gap_out:.3f} s outside the result mesh, {gap_res:.3f} s while it was made ({mesh_s:.3f} s)")
    for t0, g in gaps.gaps_over(0.25):
        log(f"elastic command ({res['solver']}): event gap {g:.3f} s at +{t0 - gaps.ticks[0]:.2f} s, "
            f"{around(marks, t0)}")
    check(gap_out < 0.5, f"the event loop stopped for {gap_out:.2f} s during the solve with MesoPack's solver")
    check(gap_res < 0.5 + mesh_s, f"the event loop stopped for {gap_res:.2f} s while the result mesh was made")
    new_console = console_text()[len(console_before):]
    line = "api.solve_elastic(FreeCAD.getDocument('GuiElastic').getObject(%r), bc='pbc', engine='auto')" % meso.Name
    check(line in new_console, f"{line} not recorded: {new_console[-500:]!r}")
    check(res["solver"] in report_text()[-4000:], f"the solver is not named in the Report view: "
          f"{report_text()[-500:]!r}")
    check("Traceback" not in report_text(), "traceback in the report view")
    return res


def close_result_panel():
    """Leave FEM's result task panel as its Close button does (the view provider's unsetEdit)."""
    Gui.ActiveDocument.resetEdit()
    pump(10)
    close_dialog()


#: FreeCAD 1.1.3 crashes (SIGSEGV in ~View3DInventorViewer) when a document is closed after FEM's result task
#: panel coloured a result, also FEM's own ccxtools result on a plain FEM analysis (tried; 1.0 closes it; with
#: the panel opened and no field chosen 1.1 closes it too, choosing None after von Mises does not help): there
#: the test opens the panel without choosing
FEM_PANEL_COLOUR_CRASHES = tuple(FreeCAD.Version()[:2]) == ("1", "1")


def fem_result_panel(obj, name):
    """FEM's own result task panel on ``obj`` (as a double-click opens it): von Mises offered and enabled; chosen
    (the mesh coloured, screenshot ``name``) where FreeCAD survives it."""
    Gui.ActiveDocument.setEdit(obj.Name, 0)
    pump(10)
    check(Gui.Control.activeDialog(), "FEM's result task panel did not open")
    radios = [w for w in Gui.getMainWindow().findChildren(QtWidgets.QRadioButton) if w.objectName() == "rb_vm_stress"
              and w.isVisible()]
    check(radios and radios[0].isEnabled(), "FEM's result panel has no (enabled) von Mises choice")
    if FEM_PANEL_COLOUR_CRASHES:
        log(f"FEM's result task panel on {obj.Name}: von Mises offered; not chosen on FreeCAD 1.1 (it crashes when "
            "the document is closed after that, FEM's own results too)")
    else:
        radios[0].click()
        pump(10)
        shot_3d(name)
        log(f"FEM's result task panel on {obj.Name}: von Mises chosen")
    Gui.getMainWindow().grab().save(os.path.join(SHOTS, f"{name}_window.png"))
    close_result_panel()


def check_result_objects(doc, res):
    """The FEM result objects of the solve: the Stresses tab colours the specimen by von Mises stress with FEM's
    own colouring (a screenshot), and after save and reopen the Elastic results command on the selected result
    object shows the same result."""
    from freecad.mesopack.gui import commands
    objs = [doc.getObject(n) for n in res.get("results") or []]
    check(len(objs) == 6 and all(o is not None and o.isDerivedFrom("Fem::FemResultObject") for o in objs),
          f"result objects {res.get('results')}")
    dlg = commands.ElasticResults().Activated(res["json"])
    check(dlg.stresses is not None, "no Stresses tab")
    dlg.tabs.setCurrentWidget(dlg.stresses)
    dlg.stress_case.setCurrentIndex(0)
    pump(3)
    check(set(dlg.histogram.dist) == {"matrix", "aggregates"}, f"histogram phases {list(dlg.histogram.dist)}")
    rows = set(res["statistics"][0]["von_mises"])
    check(dlg.stress_table.rowCount() == len(rows) >= 2, f"stress table rows {dlg.stress_table.rowCount()}: {rows}")
    dlg.grab().save(os.path.join(SHOTS, "elastic_results_stresses.png"))
    # the results window keeps the result's document: colour the xx case
    check(dlg.result_object(0) is objs[0], "the window does not find the result object")
    check(dlg.colour_mesh(), "colouring failed")
    pump(5)
    Gui.SendMsgToActiveView("ViewFit")
    pump(3)
    shot_3d("fem_result_von_mises")
    dlg.close()
    # FEM's own result task panel on a MesoPack result object (double-click): von Mises chosen, the mesh coloured
    objs[0].ViewObject.Visibility = True
    fem_result_panel(objs[0], "fem_result_panel_von_mises")
    path = os.path.join(OUT, "gui_elastic_results.FCStd")
    doc.saveAs(path)
    name = doc.Name
    if FEM_PANEL_COLOUR_CRASHES:
        # FreeCAD 1.1.3 crashes (SIGSEGV in ~View3DInventorViewer) closing a document whose result mesh was
        # coloured, by FEM's result panel or by FEM's resulttools.show_result (the results window's button): the
        # document stays open (the session ends with os._exit) and a copy of the saved file is reopened
        import shutil
        path = os.path.join(OUT, "gui_elastic_results_reopened.FCStd")
        shutil.copyfile(os.path.join(OUT, "gui_elastic_results.FCStd"), path)
    else:
        FreeCAD.closeDocument(name)
        pump(3)
    d2 = FreeCAD.openDocument(path)
    pump(5)
    again = [o for o in d2.Objects if o.isDerivedFrom("Fem::FemResultObject")]
    check(len(again) == 6, f"{len(again)} result objects after reopening")
    objs_nodes = again[0].NodeNumbers
    check(len(again[0].vonMises) == len(objs_nodes) > 0, "no fields after reopening")
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(again[2])
    commands.ElasticAnalysis.last_result = None
    win = commands.ElasticResults().Activated()
    check(win is not None and f"{res['E']:,.0f} MPa" in win.summary.text(), "reopened results differ")
    win.grab().save(os.path.join(SHOTS, "elastic_results_reopened.png"))
    log(f"result objects: 6 load cases, {len(objs_nodes)} nodes each; reopened and shown")
    # the reopened document's result in FEM's panel, coloured by von Mises stress
    check(win.result_object(0) is again[0] and win.colour_mesh(), "colouring the reopened result failed")
    win.close()
    pump(5)
    shot_3d("reopened_result_coloured")
    fem_result_panel(again[0], "reopened_result_panel_von_mises")
    if not FEM_PANEL_COLOUR_CRASHES:
        FreeCAD.closeDocument(d2.Name)


def check_results_window(res, label):
    """The results window the Elastic command opened (non-modal): summary, plot, stiffness, phases, Copy;
    then the same from the JSON file through the Elastic results command."""
    from freecad.mesopack.gui import commands, results
    dlg = commands.ElasticResults.last_dialog
    check(dlg is not None and dlg.isVisible() and not dlg.isModal(), "no (non-modal) results window")
    check(dlg.objectName() == "MesoPackElasticResults", dlg.objectName())
    dlg.grab().save(os.path.join(SHOTS, "elastic_results_window.png"))
    text = dlg.summary.text()
    check(f"{res['E']:,.0f} MPa" in text and f"{res['nu']:.4f}" in text and label in text, text)
    check("Hashin-Shtrikman" in text and "Mori-Tanaka" in text, text)
    # the plot: the result as a marker at its fraction, the bound curves of the two materials
    marker = [s for s in dlg.plot.series if s.style == "markers"]
    check(len(marker) == 1 and marker[0].points == [(res["fraction"], res["E"] / 1000.0)], f"{marker}")
    curves = results.bound_curves(res)
    for name, pts in curves.items():  # no aggregates: every estimate is the mortar's modulus
        check(pts[0][0] == 0.0 and abs(pts[0][1] - 25000.0) < 1e-6, f"{name} at f = 0: {pts[0]}")
    lo = dict(curves["hs_lower"])
    hi = dict(curves["hs_upper"])
    check(all(lo[f] <= hi[f] + 1e-9 for f in lo), "HS lower above upper")
    # the stiffness tab shows C, the phases tab the averages of the load case chosen in its combo
    table = dlg.stiffness.table
    for i, j in ((0, 0), (0, 1), (3, 3), (5, 5)):
        want = f"{res['C'][i][j]:,.0f}"
        check(table.item(i, j).text() == want, f"C[{i}][{j}] {table.item(i, j).text()} != {want}")
    if res.get("phases"):
        check(dlg.case is not None and dlg.case.count() == 6, "no load-case choice")
        dlg.case.setCurrentIndex(2)
        pump(2)
        name = list(res["phases"])[0]
        want = f"{res['phases'][name][2]['stress'][2]:.4g}"
        check(dlg.phases.item(0, 3).text() == want, f"phase table {dlg.phases.item(0, 3).text()} != {want}")
    dlg.tabs.setCurrentIndex(0)
    pump(3)
    grab = dlg.grab()
    grab.save(os.path.join(OUT, "elastic_results.png"))
    check(grab.width() > 300 and grab.height() > 300, f"results window {grab.width()} x {grab.height()}")
    dlg.copy()
    clip = QtWidgets.QApplication.clipboard().text()
    check(f"E = {res['E']:,.1f} MPa" in clip and res["json"] in clip, clip[:300])
    dlg.close()
    pump(3)
    # the Elastic results command on the JSON file (as after a restart)
    again = commands.ElasticResults().Activated(res["json"])
    check(again is not None and again.isVisible(), "the Elastic results command did not open the JSON file")
    check(again.stiffness.table.item(0, 0).text() == f"{res['C'][0][0]:,.0f}", "JSON result differs")
    again.close()
    bad = os.path.join(OUT, "not_a_result.json")
    with open(bad, "w") as f:
        json.dump({"x": 1}, f)
    check(commands.ElasticResults().Activated(bad) is None, "a file that is not a result opened a window")
    check("not an elastic result" in report_text()[-400:], f"no message: {report_text()[-300:]!r}")
    pump(3)


def test_fem_gmsh_panel():
    """The FEM workbench's own path: double-click the analysis' Gmsh mesh, press Apply in FreeCAD's Gmsh task
    panel (0.20 runs Gmsh blocking: the event gap is measured, not asserted), then the mesh has volume
    elements and the MesoPack mesh groups."""
    from femtaskpanels import task_mesh_gmsh

    from freecad.mesopack import api
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_gmsh_panel.json"), n=2, size=40.0, seed=7)
    doc = FreeCAD.newDocument("GuiGmshPanel")  # not recorded: FreeCAD's panel records nothing either
    FreeCAD.setActiveDocument(doc.Name)
    meso = api.build(doc, path)
    analysis = api.make_fem_analysis(meso)
    doc.recompute()
    mesh_obj = _mesh_members(analysis)[0]
    check(mesh_obj.FemMesh.VolumeCount == 0, "mesh not empty before Apply")
    want = {(g.Label if getattr(g, "UseLabel", False) else g.Name) for g in mesh_obj.MeshGroupList}
    check(len(want) == 2, f"mesh groups {want}")
    Gui.SendMsgToActiveView("ViewFit")
    pump(5)
    panels = []
    orig_init = task_mesh_gmsh._TaskPanel.__init__

    def init(self, obj):
        orig_init(self, obj)
        panels.append(self)

    task_mesh_gmsh._TaskPanel.__init__ = init
    try:
        how = _open_by_double_click(mesh_obj)
    finally:
        task_mesh_gmsh._TaskPanel.__init__ = orig_init
    log(f"gmsh panel opened via {how}")
    check(Gui.Control.activeDialog() and panels, f"double-click ({how}) on the mesh opened no Gmsh panel")
    panel = panels[-1]
    widen_combo_view()
    apply_buttons = []
    for box in main_window().findChildren(QtWidgets.QDialogButtonBox):
        b = box.button(QtWidgets.QDialogButtonBox.Apply)
        if b is not None and b.isVisible():
            apply_buttons.append(b)
    gaps = EventGaps(50).start()
    t0 = time.monotonic()
    if apply_buttons:
        apply_buttons[0].click()  # -> the panel's clicked(Apply): set_mesh_params(), run_gmsh()
        pressed = "button"
    else:
        panel.clicked(QtWidgets.QDialogButtonBox.Apply)
        pressed = "clicked()"
    took = time.monotonic() - t0
    # FreeCAD 1.x's panel prepares in a QThread and runs Gmsh as a QProcess: Apply returns at once, the mesh
    # comes when the process has finished (0.20's Apply blocks until the mesh is read)
    thread, process = getattr(panel, "_thread", None), getattr(getattr(panel, "tool", None), "process", None)

    def running():
        busy = thread is not None and thread.isRunning()
        if process is not None:
            busy = busy or process.state() != QtCore.QProcess.NotRunning
        return busy

    deadline = time.monotonic() + 300
    while (running() or (thread is not None and mesh_obj.FemMesh.VolumeCount == 0 and time.monotonic() < t0 + 5)) \
            and time.monotonic() < deadline:
        pump(1)
        time.sleep(0.02)
    check(not running(), "the Gmsh panel's process did not finish in 300 s")
    waited = time.monotonic() - t0
    pump(10)
    gaps.stop()
    fm = mesh_obj.FemMesh
    names = {fm.getGroupName(g) for g in fm.Groups}
    log(f"gmsh panel: Apply ({pressed}) took {took:.1f} s, the mesh was there after {waited:.1f} s; "
        f"{fm.VolumeCount} volumes, {fm.NodeCount} nodes; groups {sorted(names)}; largest event gap "
        f"{gaps.largest():.2f} s (0.20's panel blocks; 1.x's runs Gmsh as a QProcess and reads the mesh in "
        f"the GUI thread)")
    STATE["panel_gap"] = gaps.largest()
    output = panel.form.te_output.toPlainText()
    log(f"gmsh panel output: {output[-300:]!r}")
    check(fm.VolumeCount > 0, f"Apply made no volume elements: {output[-300:]!r}")
    check(want <= names, f"mesh groups {sorted(want)} not in the FemMesh groups {sorted(names)}")
    check("Traceback" not in report_text(), "traceback in the report view")
    pump(10)
    target, w = None, panel.form
    while w is not None:
        KEEP.append(w)
        if w.metaObject().className() == "Gui::TaskView::TaskPanel":
            target = w
            break
        w = w.parentWidget()
    Gui.ActiveDocument.ActiveView.viewIsometric()
    Gui.ActiveDocument.ActiveView.fitAll()
    (target or panel.form).grab().save(os.path.join(SHOTS, "gmsh_panel_applied_panel.png"))
    grab_window(os.path.join(SHOTS, "gmsh_panel_applied_window.png"))
    log(f"screenshot {SHOTS}/gmsh_panel_applied_*.png")
    panel.accept()
    pump(5)
    close_dialog()
    check(not Gui.Control.activeDialog(), "the Gmsh panel did not close")
    check(mesh_obj.FemMesh.VolumeCount == fm.VolumeCount, "OK changed the mesh")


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


def _global_rect(w):
    r = w.rect()
    return QtCore.QRect(w.mapToGlobal(r.topLeft()), r.size())


def _panel_geometry(panel):
    """Where the panel is: the Combo View dock, the task view (scroll area), its viewport and the task panel."""
    dock = None
    w, view, tpanel = panel.form[0], None, None
    while w is not None:
        KEEP.append(w)
        cls = w.metaObject().className()
        if cls == "Gui::TaskView::TaskPanel" and tpanel is None:
            tpanel = w
        if w.inherits("QScrollArea") and tpanel is not None and view is None:  # the task view (0.20, 1.0)
            view = w
        if w.inherits("QDockWidget"):  # "Combo View" (0.20) or "Tasks" (1.0)
            dock = w
            break
        w = w.parentWidget()
    log(f"panel in dock {dock.objectName() if dock is not None else None!r}")
    return dock, view, tpanel


def _in_dock_view(w, view, vp, dock):
    """``w`` is visible inside the task dock, and inside the scroll view's viewport when it scrolls with the panel
    (FreeCAD 1.1 puts OK / Cancel in the Tasks dock above the scroll view: always in view)."""
    if w is None or not w.isVisible():
        return False
    g = _global_rect(w)
    if not _global_rect(dock).contains(g):
        return False
    return not view.isAncestorOf(w) or _global_rect(vp).contains(g)


def _fresh_dock_width():
    """The widest task dock of a fresh profile: 0.20/1.0's Combo View at most 300 px; FreeCAD 1.1 shows task panels
    in a Tasks dock of its own, 388 px wide in a fresh profile with any panel (measured with a one-label panel)."""
    v = tuple(int(x) for x in FreeCAD.Version()[:2])
    return 300 if v < (1, 1) else 400


def test_panel_fits_default_dock():
    """Issue 8 item 4: in a fresh profile at the default Combo View width the panel is not clipped, its fields
    keep their height, and Run / Cancel / progress / status stay visible while the user scrolls the tables.
    (No widen_combo_view here: the dock keeps the width of a fresh profile.)"""
    Gui.doCommand("FreeCAD.newDocument('GuiFit')")
    doc = FreeCAD.getDocument("GuiFit")
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    from freecad.mesopack.core import load_mix
    panel = MesostructureTaskPanel(doc=doc)
    Gui.Control.showDialog(panel)
    pump(20)
    dock, view, tpanel = _panel_geometry(panel)
    check(dock is not None and view is not None and tpanel is not None, f"dock {dock}, view {view}, {tpanel}")
    ok_btn, cancel_btn = panel._dialog_buttons()
    vp = view.viewport()
    KEEP.extend([vp, ok_btn, cancel_btn])

    def inside(w):
        return _in_dock_view(w, view, vp, dock)

    def measure(tag):
        pump(10)
        m = {"tag": tag, "dock_width": dock.width(), "dock_height": dock.height(),
             "viewport": [vp.width(), vp.height()],
             "panel_min_hint": [tpanel.minimumSizeHint().width(), tpanel.minimumSizeHint().height()],
             "panel_size": [tpanel.width(), tpanel.height()],
             "forms_min_hint": [[f.minimumSizeHint().width(), f.minimumSizeHint().height()] for f in panel.form],
             "hscroll_max": view.horizontalScrollBar().maximum(),
             "vscroll": [view.verticalScrollBar().value(), view.verticalScrollBar().maximum()]}
        for name, w in (("ok", ok_btn), ("cancel", cancel_btn), ("progress", panel.progress),
                        ("run", panel.btn_run), ("cancel_run", panel.btn_cancel), ("status", panel.status)):
            m["visible_" + name] = inside(w)
        log("panel fit: " + json.dumps(m))
        return m

    def check_visible(m):
        check(m["panel_min_hint"][0] <= m["viewport"][0], f"panel minimum width {m['panel_min_hint'][0]} > "
              f"viewport {m['viewport'][0]} (dock {m['dock_width']})")
        check(m["hscroll_max"] == 0, f"the panel scrolls horizontally by {m['hscroll_max']} px")
        for name in ("ok", "cancel", "progress", "run", "cancel_run", "status"):
            check(m["visible_" + name], f"{name} is not inside the visible dock area ({m['tag']})")

    def short_fields():
        out = []
        for k, w in list(panel.fields.items()) + [("class_step", panel.class_step)]:
            if w.isVisible() and w.height() < w.minimumSizeHint().height():
                out.append(f"{k} {w.height()} < {w.minimumSizeHint().height()}")
        return out

    STATE["fit"] = []
    m = measure("new panel, default width")
    STATE["fit"].append(m)
    check(m["dock_width"] <= _fresh_dock_width(), f"the Combo View is {m['dock_width']} px wide, not a fresh "
          f"profile's (at most {_fresh_dock_width()} px)")
    shot_panel(panel, "fit_default_new")
    check_visible(m)
    tabs = getattr(panel, "tabs", None)
    for i in range(tabs.count() if tabs is not None else 1):
        if tabs is not None:
            tabs.setCurrentIndex(i)
        pump(10)
        bad = short_fields()
        check(not bad, f"fields squashed ({tabs.tabText(i) if tabs else ''}): {bad}")
        if tabs is not None:
            page = tabs.widget(i)
            check(page.horizontalScrollBar().maximum() == 0, f"tab {tabs.tabText(i)} scrolls horizontally by "
                  f"{page.horizontalScrollBar().maximum()} px (content {page.widget().minimumSizeHint().width()} "
                  f"px, viewport {page.viewport().width()} px)")
        if tabs is not None and tabs.isTabEnabled(i):
            grab_window(os.path.join(SHOTS, f"fit_default_tab{i}_window.png"))
    # a sieve table: its rows, buttons and tail fields fit the Grading tab too
    if tabs is not None:
        panel.set_values(grading_type="sieve")
        tabs.setCurrentIndex(tabs.indexOf(panel.tab_pages["grading"]))
        pump(10)
        page = panel.tab_pages["grading"]
        check(page.horizontalScrollBar().maximum() == 0, f"the sieve grading scrolls horizontally by "
              f"{page.horizontalScrollBar().maximum()} px")
        check(not short_fields(), f"fields squashed (sieve grading): {short_fields()}")
        grab_window(os.path.join(SHOTS, "fit_default_sieve_window.png"))
        panel.set_values(grading_type="fuller")
    # the paper's Example 5.1 (19 prototype rows): scroll to the end of the shapes table
    panel.set_mix_dict(load_mix(os.path.join(ROOT, "examples", "paper_5_1.toml")).to_dict())
    if tabs is not None:
        tabs.setCurrentIndex(tabs.indexOf(panel.tab_pages["shapes"]))
    pump(10)
    t = panel.shape_table
    t.scrollToItem(t.item(t.rowCount() - 1, 4))
    view.ensureWidgetVisible(t, 0, 0)
    pump(10)
    m = measure("Example 5.1, shapes table scrolled to the end")
    STATE["fit"].append(m)
    shot_panel(panel, "fit_default_shapes_scrolled")
    check_visible(m)
    check(t.horizontalScrollBar().maximum() >= 0, "shapes table")
    # a bad value: the message is in view while the user is in the table
    panel.set_shapes([["22", "1", "1", "1", "0.5"]] + t.rows()[1:])
    pump(10)
    m = measure("bad share, shapes table")
    check(not panel.validation.ok and inside(panel.status) and panel.status.text(), panel.status.text())
    shot_panel(panel, "fit_default_error")
    # issue 8 item 8: only the edge that is too small is framed, and its tooltip comes back once it is fixed
    panel.set_values(**SMALL_FULLER)
    panel.set_shapes([["all", "1.6", "1.2", "1", "1"]])
    tip = panel.fields["size_x"].toolTip()
    panel.set_values(size_x=10.0)
    framed = [k for k in ("size_x", "size_y", "size_z") if k in panel.marked_fields() and
              panel.fields[k].styleSheet()]
    check(framed == ["size_x"], f"framed {framed} for {panel.status.text()!r}")
    check("specimen size" in panel.fields["size_x"].toolTip(), panel.fields["size_x"].toolTip())
    tabs.setCurrentIndex(tabs.indexOf(panel.tab_pages["specimen"]))
    m = measure("a four-line message")
    grab_window(os.path.join(SHOTS, "fit_default_size_error_window.png"))
    check_visible(m)
    check(m["vscroll"][1] == 0, f"the task view scrolls by {m['vscroll'][1]} px with a long message")
    panel.set_values(size_x=60.0)
    check(panel.validation.ok and panel.fields["size_x"].toolTip() == tip,
          f"tooltip after the fix: {panel.fields['size_x'].toolTip()!r}")
    # a run at the default width: progress and Cancel in view, the fields locked, then the result in view
    during = []

    def hook(done, msg):
        if not during:
            during.append({"editable": panel.w_specimen.isEnabled() or panel.w_shapes.isEnabled(),
                           "progress": inside(panel.progress), "cancel_run": inside(panel.btn_cancel)
                           and panel.btn_cancel.isEnabled(), "ok": ok_btn.isEnabled()})
            shot_panel(panel, "fit_default_running")

    panel.cancel_hook = hook
    ran = panel.run()
    panel.cancel_hook = None
    log(f"fit run {ran}: during {during}")
    check(ran, f"run failed: {panel.last_error}")
    check(during and not during[0]["editable"] and during[0]["progress"] and during[0]["cancel_run"],
          f"during the run: {during}")
    check(panel.w_specimen.isEnabled(), "fields still locked after the run")
    m = measure("after a run")
    STATE["fit"].append(m)
    check_visible(m)
    check(panel.results.isVisible() and inside(panel.summary) and "Achieved" in panel.summary.text(),
          f"result summary {panel.summary.text()!r}")
    shot_panel(panel, "fit_default_result")
    check(panel.accept(), "OK refused")
    pump()


# ------------------------------------------------------------------------------------------------------------
# issue 8 items 4, 7, 8: the panel at the default dock width, mix files, the small things

def _default_dock_panel(name, mix=None):
    """A new panel on a new document ``name`` in the Combo View at a fresh profile's width (264 px)."""
    close_dialog()
    widen_combo_view(264)
    Gui.doCommand(f"FreeCAD.newDocument({name!r})")
    doc = FreeCAD.getDocument(name)
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    panel = MesostructureTaskPanel(doc=doc)
    Gui.Control.showDialog(panel)
    pump(20)
    if mix is not None:
        panel.set_mix_dict(mix)
        pump(10)
    return doc, panel


_INPUT_CLASSES = ("QAbstractButton", "QAbstractSpinBox", "QComboBox", "QLineEdit", "QTableWidget")


def _inputs(panel):
    """Every input widget of the panel's boxes (not the line edit inside a spin box or combo box, nor the
    scroll buttons of the tab bar)."""
    out = []
    for form in panel.form:
        for w in [form] + form.findChildren(QtWidgets.QWidget):
            KEEP.append(w)
            if not any(w.inherits(c) for c in _INPUT_CLASSES):
                continue
            p = w.parentWidget()
            if p is not None and (p.inherits("QAbstractSpinBox") or p.inherits("QComboBox") or
                                  p.inherits("QTabBar") or p.inherits("QAbstractItemView") or
                                  p.inherits("QHeaderView") or p.inherits("QAbstractScrollArea")):
                continue
            if w.inherits("QLineEdit") and w.parentWidget() is not None and \
                    w.parentWidget().inherits("QAbstractItemView"):
                continue
            out.append(w)
    return out


def _name(w):
    text = w.text() if w.inherits("QAbstractButton") or w.inherits("QLabel") else ""
    return f"{w.metaObject().className()} {w.objectName()} {text[:30]!r}"


def test_panel_widgets_reachable():
    """Issue 8 item 4, widget by widget: at the default dock width every visible widget of every tab lies within
    the page's width (no horizontal clipping) and within the page's scrollable content (reachable by
    scrolling), no field is lower than its size hint and no wrapped label lower than its text; the run box,
    Open / Save mix, OK and Cancel are inside the visible dock while the user scrolls to the end of each page."""
    from freecad.mesopack.core import load_mix
    doc, panel = _default_dock_panel("GuiReach")
    dock, view, _tpanel = _panel_geometry(panel)
    ok_btn, cancel_btn = panel._dialog_buttons()
    vp = view.viewport()
    KEEP.extend([vp, ok_btn, cancel_btn])
    check(dock.width() <= _fresh_dock_width(), f"the Combo View is {dock.width()} px wide")

    def in_view(w):
        return _in_dock_view(w, view, vp, dock)

    problems = []
    checked = [0]

    def check_page(tag):
        pump(10)
        i = panel.tabs.currentIndex()
        page = panel.tabs.widget(i)
        content = page.widget()
        KEEP.extend([page, content])
        width = page.viewport().width()
        for w in content.findChildren(QtWidgets.QWidget):
            KEEP.append(w)
            if not w.isVisibleTo(content) or w.isWindow():
                continue
            p = w.parentWidget()
            if p is not None and p is not content and not (p.inherits("QWidget") and p.layout() is not None and
                                                           p.parentWidget() is content):
                continue  # inside a compound widget (spin box, table, plot): its own business
            r = QtCore.QRect(w.mapTo(content, QtCore.QPoint(0, 0)), w.size())
            checked[0] += 1
            if r.right() >= width or r.left() < 0:
                problems.append(f"{tag}: {_name(w)} x {r.left()}..{r.right()} outside the page width {width}")
            if r.bottom() >= content.height() or r.top() < 0:
                problems.append(f"{tag}: {_name(w)} y {r.top()}..{r.bottom()} outside the content "
                                f"({content.height()} px): not reachable by scrolling")
            if any(w.inherits(c) for c in _INPUT_CLASSES) and not w.inherits("QTableWidget") and \
                    w.height() < w.sizeHint().height():
                problems.append(f"{tag}: {_name(w)} squashed: {w.height()} < its size hint {w.sizeHint().height()}")
            if w.inherits("QLabel") and w.wordWrap() and w.text() and \
                    w.height() < w.heightForWidth(w.width()):
                problems.append(f"{tag}: label {w.text()[:30]!r} cut: {w.height()} < "
                                f"{w.heightForWidth(w.width())}")
        # scrolled to the end: the status box, Run, Cancel run, the progress bar, OK and Cancel still in view
        page.verticalScrollBar().setValue(page.verticalScrollBar().maximum())
        pump(5)
        for name, w in (("status", panel.status), ("run", panel.btn_run), ("cancel run", panel.btn_cancel),
                        ("progress", panel.progress), ("ok", ok_btn), ("cancel", cancel_btn),
                        ("open mix", panel.btn_load_mix), ("save mix", panel.btn_save_mix)):
            if not in_view(w):
                problems.append(f"{tag}: {name} not in view with the page scrolled to its end")
        if view.horizontalScrollBar().maximum() or page.horizontalScrollBar().maximum():
            problems.append(f"{tag}: scrolls horizontally")
        page.verticalScrollBar().setValue(0)

    for mix_name, mix in (("default", None), ("sieve", "paper_5_2.toml"), ("Example 5.1", "paper_5_1.toml")):
        if mix is not None:
            panel.set_mix_dict(load_mix(os.path.join(ROOT, "examples", mix)).to_dict())
        for i in range(panel.tabs.count()):
            if not panel.tabs.isTabEnabled(i):
                continue
            panel.tabs.setCurrentIndex(i)
            check_page(f"{mix_name}/{panel.tabs.tabText(i)}")
        grab_window(os.path.join(SHOTS, f"reach_{mix_name.replace(' ', '_').replace('.', '')}_window.png"))
    log(f"reachable: {checked[0]} widget checks, problems {problems}")
    check(checked[0] > 60, f"only {checked[0]} widgets checked")
    check(not problems, "; ".join(problems[:12]))
    panel.reject()
    pump()
    FreeCAD.closeDocument(doc.Name)


def test_panel_mix_files():
    """Issue 8 item 7: Open mix... reads a TOML file into the panel (the fields show it, the document is not
    changed), Save mix... writes one that core.load_mix reads back as the same mix; a broken file or an
    invalid mix gives a message and changes nothing. The buttons are driven with the file dialog replaced by
    a function that returns the path (no modal dialog)."""
    from freecad.mesopack.core import load_mix
    from freecad.mesopack.gui.model import PanelModel
    doc, panel = _default_dock_panel("GuiMixFiles")
    tmp = os.path.join(OUT, "mix_files")
    os.makedirs(tmp, exist_ok=True)
    src = os.path.join(ROOT, "examples", "paper_5_2.toml")
    expected = load_mix(src)
    fd = QtWidgets.QFileDialog
    orig_open, orig_save = fd.getOpenFileName, fd.getSaveFileName
    asked = []
    try:
        fd.getOpenFileName = staticmethod(lambda *a, **k: (asked.append("open") or src, ""))
        panel.btn_load_mix.click()
        pump(5)
        check(asked == ["open"], f"the Open button did not ask for a file: {asked}")
        check(panel.validation.ok, panel.status.text())
        check(panel.validation.mix.to_dict() == expected.to_dict(), "the panel's mix is not the file's")
        # the fields show the file (compared with the panel model of the file's mix, made without widgets)
        ref = PanelModel.from_mix_dict(expected.to_dict())
        shown = {k: panel.model.values[k] for k in ref.values}
        check(shown == ref.values, f"fields {shown} != {ref.values}")
        check(panel.fields["grading_type"].currentData() == "sieve" and
              panel.sieve_table.rows() == ref.sieves, f"sieve table {panel.sieve_table.rows()}")
        check(abs(float(panel.fields["size_x"].property("rawValue")) - 100.0) < 1e-9, "size_x field")
        check(panel.fields["classes"].text() == ref.values["classes"], panel.fields["classes"].text())
        check("paper_5_2.toml" in panel.status.text(), panel.status.text())
        check(not doc.Objects, "opening a mix file changed the document")
        # save what the panel shows after an edit; load_mix reads the same mix
        panel.set_values(volume_fraction=0.2, seed=5)
        want = panel.validation.mix.to_dict()
        out = os.path.join(tmp, "saved_mix")  # no suffix: .toml is added
        fd.getSaveFileName = staticmethod(lambda *a, **k: (asked.append("save") or out, ""))
        panel.btn_save_mix.click()
        pump(5)
        check(asked[-1] == "save" and os.path.exists(out + ".toml"), f"not saved: {panel.status.text()}")
        check(load_mix(out + ".toml").to_dict() == want, "the saved file is not the panel's mix")
        shot_panel(panel, "mix_saved")
        # a broken file: a message, the panel keeps its values
        bad = os.path.join(tmp, "broken.toml")
        with open(bad, "w") as f:
            f.write("[packing\nvolume_fraction = 0.3\n")
        before = panel.validation.mix.to_dict()
        check(panel.load_mix_file(bad) is False, "a broken file was read")
        check("Cannot open the mix file" in panel.status.text() and "broken.toml" in panel.status.text(),
              panel.status.text())
        check(panel.revalidate().mix.to_dict() == before, "a broken file changed the panel")
        # a valid TOML file that is not a valid mix
        with open(bad, "w") as f:
            f.write(open(src).read().replace("volume_fraction = 0.263", "volume_fraction = 0.95"))
        check(panel.load_mix_file(bad) is False and "volume_fraction" in panel.status.text(), panel.status.text())
        shot_panel(panel, "mix_open_error")
        # an invalid mix is not saved, and Save is disabled
        panel.set_values(volume_fraction=0.9)
        check(not panel.btn_save_mix.isEnabled(), "Save enabled for an invalid mix")
        nosave = os.path.join(tmp, "invalid.toml")
        check(panel.save_mix_file(nosave) is False and not os.path.exists(nosave), "an invalid mix was saved")
        check("not saved" in panel.status.text(), panel.status.text())
        panel.set_values(volume_fraction=0.2)
        check(panel.btn_save_mix.isEnabled(), "Save disabled for a valid mix")
        # a mix saved by the panel runs headless from the file
        check(load_mix(out + ".toml").class_targets() == panel.validation.mix.class_targets(), "class targets")
    finally:
        fd.getOpenFileName, fd.getSaveFileName = orig_open, orig_save
    check(not QtWidgets.QApplication.activeModalWidget(), "a modal dialog is open")
    panel.reject()
    pump()
    FreeCAD.closeDocument(doc.Name)


def _grab_image(w):
    pump(3)
    return w.grab().toImage()


def _dark(img, rect, contrast=40):
    """The pixels of ``img`` inside ``rect`` darker by ``contrast`` (grey 0..255) than the lightest tenth there: the
    arrow glyphs of a spin box (dark on 0.20/1.0, mid-grey in FreeCAD 1.1's light theme)."""
    lum = {}
    for x in range(max(0, rect.left()), min(img.width(), rect.right() + 1)):
        for y in range(max(0, rect.top()), min(img.height(), rect.bottom() + 1)):
            c = QtGui.QColor(img.pixel(x, y))
            lum[(x, y)] = 0.299 * c.red() + 0.587 * c.green() + 0.114 * c.blue()
    if not lum:
        return set()
    light = sorted(lum.values())[int(0.9 * (len(lum) - 1))]
    return {p for p, v in lum.items() if v < light - contrast}


def _differs(a, b, rect):
    n = 0
    for x in range(max(0, rect.left()), min(a.width(), rect.right() + 1)):
        for y in range(max(0, rect.top()), min(a.height(), rect.bottom() + 1)):
            if a.pixel(x, y) != b.pixel(x, y):
                n += 1
    return n


def test_panel_small_things():
    """Issue 8 item 8: a tooltip on every input widget; a red mark that leaves the spin-box arrows as they were;
    only the wrong size field framed; a class outside the range frames the classes field; the cell and field
    tooltips back once the value is fixed."""
    doc, panel = _default_dock_panel("GuiSmall")
    panel.set_values(**SMALL_FULLER)
    panel.set_values(grading_type="sieve")  # the sieve box's widgets shown too
    for i in range(panel.tabs.count()):
        check(panel.tabs.tabToolTip(i), f"tab {panel.tabs.tabText(i)} without a tooltip")
    inputs = _inputs(panel)
    without = [_name(w) for w in inputs if not w.toolTip().strip()]
    log(f"{len(inputs)} input widgets, without a tooltip: {without}")
    check(len(inputs) >= 30, f"only {len(inputs)} input widgets found")
    check(not without, f"input widgets without a tooltip: {without}")
    no_help = [_name(w) for w in inputs if not w.whatsThis().strip()]
    check(not no_help, f"input widgets without a What's This text: {no_help}")
    panel.set_values(grading_type="fuller")

    # the red mark on a spin box: the text field turns red, the arrows (outside the line edit) stay as they were
    panel.tabs.setCurrentIndex(panel.tabs.indexOf(panel.tab_pages["specimen"]))
    for key, bad_value in (("volume_fraction", 0.9), ("size_x", 10.0)):
        w = panel.fields[key]
        le = w.findChild(QtWidgets.QLineEdit)
        KEEP.extend([w, le])
        before = _grab_image(w)
        panel.set_values(**{key: bad_value})
        check(key in _marked(panel), f"{key} not marked for {panel.status.text()!r}")
        after = _grab_image(w)
        before.save(os.path.join(SHOTS, f"small_{key}_normal.png"))
        after.save(os.path.join(SHOTS, f"small_{key}_marked.png"))
        check(before.size() == after.size(), "size changed")
        g = le.geometry()
        arrows = QtCore.QRect(g.right() + 1, 0, w.width() - g.right() - 1, w.height())
        check(arrows.width() >= 8, f"no room for the arrows: line edit {g}, box {w.width()}")
        n_text = _differs(before, after, g)
        glyph, glyph_marked = _dark(before, arrows), _dark(after, arrows)
        log(f"red mark on {key}: {n_text} pixels of the text field changed; arrow glyph pixels {len(glyph)} "
            f"unmarked, {len(glyph_marked)} marked, {len(glyph - glyph_marked)} of them lost")
        check(n_text > 0.3 * g.width() * g.height(), f"{key}: the text field is not marked ({n_text} pixels)")
        # (a border in the style sheet loses them: Qt then draws flat buttons without the arrow glyphs)
        check(len(glyph) >= 8, f"{key}: no arrows to compare ({len(glyph)} dark pixels)")
        # (a few edge pixels may cross the threshold: the light reference is the area's own lightest tenth)
        check(len(glyph - glyph_marked) <= len(glyph) // 20 and len(glyph_marked) <= 2 * len(glyph) + 4,
              f"{key}: the red mark changed the arrows ({len(glyph - glyph_marked)} of {len(glyph)} glyph pixels "
              f"lost, {len(glyph_marked)} dark pixels)")
        panel.set_values(**{key: SMALL_FULLER[key]})
        check(panel.validation.ok, panel.status.text())
        check(_grab_image(w) == before, f"{key}: not as before once the value is fixed")
    # only the edge that is too small, whichever it is
    for key in ("size_y", "size_z"):
        panel.set_values(**{key: 10.0})
        framed = sorted(k for k in ("size_x", "size_y", "size_z") if k in _marked(panel))
        check(framed == [key], f"framed {framed} for {panel.status.text()!r}")
        panel.set_values(**{key: 60.0})
    # a class outside the size range: the classes field, not the range
    panel.tabs.setCurrentIndex(panel.tabs.indexOf(panel.tab_pages["grading"]))
    panel.fields["classes"].setText("20, 12, 8")
    pump()
    check("outside the size range" in panel.status.text(), panel.status.text())
    marked = _marked(panel)
    check("classes" in marked and not {"dmin", "range_max"} & marked, f"marked {marked}")
    check("outside the size range" in panel.fields["classes"].toolTip(), panel.fields["classes"].toolTip())
    shot_panel(panel, "small_class_outside_range")
    panel.fields["classes"].setText("12, 8")
    pump()
    check(panel.validation.ok and not _marked(panel), f"still marked: {_marked(panel)}")
    check(panel.fields["classes"].toolTip() == panel._tips["classes"], panel.fields["classes"].toolTip())
    # a cell's tooltip goes once the cell is fixed
    panel.set_shapes([["all", "1.6", "0.5", "1", "1"]])
    it = panel.shape_table.item(0, 2)
    check("at least 1" in it.toolTip(), it.toolTip())
    it.setText("1.2")
    pump()
    check(panel.validation.ok and panel.shape_table.item(0, 2).toolTip() == "",
          f"cell tooltip after the fix: {panel.shape_table.item(0, 2).toolTip()!r}")
    panel.reject()
    pump()
    FreeCAD.closeDocument(doc.Name)


def _marked(panel):
    """The fields with an error style, checked against the panel's own list."""
    styled = {k for k, w in panel.fields.items() if w.styleSheet()}
    check(styled == panel.marked_fields(), f"styled {styled}, marked {panel.marked_fields()}")
    return styled


def test_run_progress_summary_and_lock():
    """Issue 8 items 3 and 8: during a run (with compaction) the progress bar never goes back, the fields, the
    tables and Open mix are locked; after it they are back and the Report view has one line with the fraction
    reached against the target, the inclusions and the time (checked against the stored packing)."""
    import re
    from freecad.mesopack.core import Mesostructure
    doc, panel = _default_dock_panel("GuiProgress")
    panel.set_values(**dict(SMALL_FULLER, densify=True, volume_fraction=0.3, seed=4))
    panel.set_shapes([["all", "1.6", "1.2", "1", "1"]])
    check(panel.validation.ok, panel.status.text())
    seen = []

    def hook(done, msg):
        seen.append((float(done), panel.progress.value(), msg, panel.w_specimen.isEnabled(),
                     panel.w_grading.isEnabled(), panel.w_shapes.isEnabled(), panel.btn_load_mix.isEnabled(),
                     panel.shape_table.isEnabled() and panel.shape_table.isVisibleTo(panel.w_shapes) and
                     panel.shape_table.isEnabledTo(panel.w_mix), panel.status.text()))

    panel.cancel_hook = hook
    before_report = report_text().splitlines()
    t0 = time.time()
    ok = panel.run()
    panel.cancel_hook = None
    log(f"progress run {ok} in {time.time() - t0:.1f} s, {len(seen)} calls: "
        f"{[(round(d, 3), v, m) for d, v, m, *_ in seen][:60]}")
    check(ok, panel.last_error)
    new_lines = report_text().splitlines()[len(before_report):]
    values = [v for _d, v, *_ in seen]
    drops = [(a, b) for a, b in zip(values, values[1:]) if b < a]
    raw = [d for d, *_ in seen]
    raw_drops = [(round(a, 3), round(b, 3)) for a, b in zip(raw, raw[1:]) if b < a - 1e-9]
    log(f"progress: the run reported {len(raw_drops)} drops {raw_drops[:5]}; the bar {len(drops)}")
    check(any("compact" in str(s[2]).lower() for s in seen), "this run had no compaction stage to test the bar "
          "against")
    check(not drops, f"the progress bar went back: {drops[:5]}")
    check(panel.progress.value() == 1000, f"bar at {panel.progress.value()} after the run")
    locked = [s for s in seen if any(s[3:8])]
    check(not locked, f"editable during the run: {locked[:2]}")
    check(all(s[8].startswith("Running") for s in seen), f"status during the run: {seen[0][8]!r}")
    check(panel.w_specimen.isEnabled() and panel.w_grading.isEnabled() and panel.w_shapes.isEnabled() and
          panel.btn_load_mix.isEnabled(), "still locked after the run")
    obj = panel.obj
    meso = Mesostructure.from_json(obj.Packing)
    lines = [ln for ln in new_lines if f"MesoPack: {obj.Label} packed:" in ln]
    log(f"report summary: {lines}")
    check(len(lines) == 1, f"summary lines in the Report view: {lines}")
    m = re.search(r"fraction ([0-9.]+) of the target ([0-9.]+), (\d+) inclusions, ([0-9.]+) s\.", lines[0])
    check(m is not None, lines[0])
    check(abs(float(m.group(1)) - meso.volume_fraction()) < 1e-4, f"{m.group(1)} != {meso.volume_fraction()}")
    check(abs(float(m.group(2)) - obj.Proxy.get_mix(obj)["packing"]["volume_fraction"]) < 1e-9, m.group(2))
    check(int(m.group(3)) == len(meso), f"{m.group(3)} != {len(meso)}")
    check(0.0 < float(m.group(4)) <= time.time() - t0 + 0.1, f"time {m.group(4)} s, the run took "
          f"{time.time() - t0:.1f} s")
    shot_panel(panel, "progress_done")
    check(panel.accept(), "OK refused")
    pump()
    STATE["progress_doc"] = doc.Name


def _modified(doc):
    gdoc = Gui.getDocument(doc.Name)
    return {"gui_modified": bool(gdoc.Modified), "touched": bool(doc.isTouched()),
            "objects_touched": sorted(o.Name for o in doc.Objects if "Touched" in o.State),
            "undo": list(doc.UndoNames)}


def test_cancel_leaves_document_unmodified():
    """Issue 8 item 8: a saved document stays unmodified (Gui document's Modified flag, Document.isTouched, no
    touched object, no new undo step) when the panel is opened by double-click / Edit and closed with Cancel,
    after edits, after a cancelled run, and for a new mesostructure whose panel is cancelled."""
    from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
    doc = FreeCAD.getDocument(STATE["progress_doc"]) if "progress_doc" in STATE else None
    if doc is None:
        doc, panel = _default_dock_panel("GuiProgress")
        panel.set_values(**SMALL_FULLER)
        check(panel.run() and panel.accept(), panel.last_error)
        pump()
    FreeCAD.setActiveDocument(doc.Name)
    obj = next(o for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix"))
    path = os.path.join(OUT, "GuiUnmodified.FCStd")
    obj_name = obj.Name
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    pump(5)
    doc = FreeCAD.openDocument(path)  # as the user finds it: saved, reopened
    pump(10)
    obj = doc.getObject(obj_name)
    check(obj is not None and hasattr(getattr(obj, "Proxy", None), "get_mix"), "the proxy was not restored")
    clean = _modified(doc)
    check(not clean["gui_modified"] and not clean["touched"] and not clean["objects_touched"],
          f"not clean after saving: {clean}")
    gdoc = Gui.getDocument(doc.Name)

    def edit():
        gdoc.setEdit(obj.Name)  # what a double-click does
        pump(10)
        p = MesostructureTaskPanel.shown()
        check(p is not None and p.obj is obj, "setEdit did not open the panel")
        return p

    # 1. open and Cancel
    panel = edit()
    check(_modified(doc) == clean, f"opening the panel modified the document: {_modified(doc)}")
    panel.reject()
    pump(5)
    check(_modified(doc) == clean, f"open + Cancel: {_modified(doc)}")
    # 2. edits, then Cancel
    panel = edit()
    panel.set_values(volume_fraction=0.25, seed=9)
    panel.set_shapes([["all", "2", "1.5", "1", "1"]])
    panel.reject()
    pump(5)
    check(_modified(doc) == clean, f"edits + Cancel: {_modified(doc)}")
    # 3. a run cancelled half-way, then Cancel
    panel = edit()
    panel.set_values(seed=12)
    panel.cancel_hook = lambda done, msg: panel.request_cancel() if done > 0.2 else None
    check(panel.run() is False, "the cancelled run succeeded")
    panel.cancel_hook = None
    check(_modified(doc) == clean, f"cancelled run: {_modified(doc)}")
    panel.reject()
    pump(5)
    check(_modified(doc) == clean, f"cancelled run + Cancel: {_modified(doc)}")
    # 4. New mesostructure, then Cancel
    Gui.runCommand("MesoPack_New")
    pump(10)
    panel = MesostructureTaskPanel.shown()
    check(panel is not None and panel.obj is None and panel.doc is doc, "New did not open a panel on the document")
    panel.set_values(**SMALL_FULLER)
    panel.reject()
    pump(5)
    check(_modified(doc) == clean, f"New + Cancel: {_modified(doc)}")
    FreeCAD.closeDocument(doc.Name)
    pump()


# ------------------------------------------------------------------------------------------------------------
# Issue 8, display: a display that scales, single-aggregate picks through the transparent matrix, the legend

def scene_triangles():
    """Triangles drawn by the active 3D view (Coin's primitive count; hidden objects are not traversed)."""
    from pivy import coin
    act = coin.SoGetPrimitiveCountAction()
    act.apply(Gui.ActiveDocument.ActiveView.getSceneGraph())
    return int(act.getTriangleCount())


def _viewport():
    """The OpenGL viewport widget of the active 3D view (mouse events go there)."""
    area = main_window().findChild(QtWidgets.QMdiArea)
    KEEP.append(area)
    sub = area.activeSubWindow() or area.subWindowList()[0]
    KEEP.append(sub)
    w = sub.widget()
    KEEP.append(w)
    best = None
    for c in w.findChildren(QtWidgets.QWidget):
        KEEP.append(c)
        name = c.metaObject().className()
        if "GL" in name or name in ("QWidget",) and c.width() > 200:
            if best is None or c.width() * c.height() >= best.width() * best.height():
                best = c
    return best


def click_3d(x_fc, y_fc):
    """A left click at view coordinates (x, y) of FreeCAD (origin at the bottom left, as getPointOnScreen)."""
    vp = _viewport()
    check(vp is not None, "no OpenGL viewport")
    h = vp.height()
    pos = QtCore.QPoint(int(round(x_fc)), int(round(h - 1 - y_fc)))
    for kind in (QtCore.QEvent.MouseButtonPress, QtCore.QEvent.MouseButtonRelease):
        ev = QtGui.QMouseEvent(kind, QtCore.QPointF(pos), QtCore.Qt.LeftButton,
                               QtCore.Qt.LeftButton if kind == QtCore.QEvent.MouseButtonPress else QtCore.Qt.NoButton,
                               QtCore.Qt.NoModifier)
        QtWidgets.QApplication.sendEvent(vp, ev)
        pump(3)
    pump(5)


def test_display_scales_and_picks_one_aggregate():
    """Issue 8 items 5 and 6: the display settings cut the triangles (Coin's count against FreeCAD's default
    settings on the same shapes), no edges on the aggregates, the matrix not selectable; a click through the
    transparent matrix on the front aggregate selects that aggregate alone (all its faces) and the status bar and
    the Report view give its class, size and shape (checked against the packing file read independently); the
    tree icon of each class is a disc of its colour and the Report view has the legend line."""
    import numpy as np
    from freecad.mesopack import api
    from freecad.mesopack.gui import selection, view
    from freecad.mesopack.objects.mesostructure import outputs
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_display.json"), n=3, size=60.0, seed=5)
    with open(path) as f:
        raw = json.load(f)["inclusions"]
    n_report = len(report_text())
    doc = FreeCAD.newDocument("GuiDisplay")
    meso = api.build(doc, path)
    pump(10)
    out = outputs(meso)
    m = out["matrix"].ViewObject
    check(m.Selectable is False and m.DisplayMode == "Shaded", f"matrix {m.Selectable} {m.DisplayMode}")
    for d, o in out["aggregates"].items():
        vo = o.ViewObject
        check(vo.DisplayMode == "Shaded", f"{o.Name} DisplayMode {vo.DisplayMode}")
        # FreeCAD's chord deflection: Deviation x (sum of the bounding-box edges) / 300; within 2x of the target
        bb = o.Shape.BoundBox
        chord = vo.Deviation * (bb.XLength + bb.YLength + bb.ZLength) / 300.0
        want = view.AGGREGATE_DEFLECTION * 0.5 * d
        check(0.5 * want <= chord <= 2.0 * want, f"{o.Name}: chord deflection {chord:.3f} mm, want {want:.3f}")
    # legend: the Report view line and the tree icons
    rep = _report_since(n_report)
    check("colours by class" in rep, f"no legend line in the Report view: {rep[-300:]!r}")
    colors = view.class_colors(out["aggregates"])
    for d, o in out["aggregates"].items():
        icon = o.ViewObject.Proxy.getIcon()
        pix = QtGui.QPixmap()
        check(pix.loadFromData(icon.encode(), "XPM"), f"{o.Name}: icon is not an XPM")
        c = pix.toImage().pixelColor(8, 8)
        want = tuple(int(round(255 * x)) for x in colors[d])
        check(max(abs(c.red() - want[0]), abs(c.green() - want[1]), abs(c.blue() - want[2])) <= 1,
              f"{o.Name}: icon colour {c.name()} != {want}")
        check(f"D={d:g} mm #" in rep, f"legend lacks D={d:g}")
    v = Gui.ActiveDocument.ActiveView
    v.viewIsometric()
    v.fitAll()
    pump(10)
    styled = scene_triangles()
    # FreeCAD's default display of the same shapes (finer: the shapes are tessellated again)
    saved = {}
    for o in [out["matrix"]] + list(out["aggregates"].values()):
        vo = o.ViewObject
        saved[o.Name] = (vo.DisplayMode, float(vo.Deviation),
                         float(getattr(vo.AngularDeflection, "Value", vo.AngularDeflection)))
        vo.DisplayMode, vo.AngularDeflection, vo.Deviation = "Flat Lines", 28.5, 0.5
    pump(10)
    default = scene_triangles()
    log(f"triangles: styled {styled:,}, FreeCAD's defaults {default:,} ({len(raw)} aggregates)")
    check(0 < styled < 0.6 * default, f"triangles {styled:,} not well below the default display's {default:,}")
    for o in [out["matrix"]] + list(out["aggregates"].values()):
        vo = o.ViewObject
        vo.DisplayMode, vo.Deviation, vo.AngularDeflection = saved[o.Name][0], saved[o.Name][1], saved[o.Name][2]
    pump(10)
    # a click on the front aggregate's centre: the ray meets the transparent matrix's box face first
    d = v.getViewDirection()
    dirv = np.array([d.x, d.y, d.z])
    centers = np.array([r["center"] for r in raw])
    front = int(np.argmin(centers @ dirv))
    x, y = v.getPointOnScreen(FreeCAD.Vector(*centers[front]))
    Gui.Selection.clearSelection()
    selection.LAST.clear()
    n_report = len(report_text())
    log(f"front aggregate {front} at ({x:.0f}, {y:.0f})")
    click_3d(x, y)
    sel = Gui.Selection.getSelectionEx()
    names = [s.ObjectName for s in sel]
    if not names:  # say why: does a click pick anything with the matrix hidden?
        root = out["matrix"].ViewObject.RootNode
        first = root.getChild(0).getName().getString() if root.getNumChildren() else ""
        out["matrix"].ViewObject.Visibility = False
        pump(5)
        click_3d(x, y)
        hidden = [s.ObjectName for s in Gui.Selection.getSelectionEx()]
        out["matrix"].ViewObject.Visibility = True
        check(False, f"the click picked nothing; with the matrix hidden {hidden}; matrix root's first node "
                     f"{first!r}; viewport {_viewport().metaObject().className()} {_viewport().size()}")
    check(names and all(nm != out["matrix"].Name for nm in names), f"the click picked {names} (matrix?)")
    check(len(sel) == 1 and getattr(sel[0].Object, "Role", "") == "aggregate", f"selection {names}")
    check(selection.LAST.get("index") == front, f"picked inclusion {selection.LAST.get('index')}, front is {front}")
    subs = list(sel[0].SubElementNames)
    check(sorted(subs) == sorted(selection.LAST["faces"]) and len(subs) >= 8,
          f"selected faces {subs} != the aggregate's {selection.LAST['faces']}")
    sa = sorted(raw[front]["semi_axes"], reverse=True)
    got = selection.LAST["size"]
    check(max(abs(g - 2 * a) for g, a in zip(got, sa)) < 1e-9, f"size {got} != 2 x {sa}")
    check(abs(selection.LAST["sieve"] - raw[front]["sieve"]) < 1e-12, "class")
    check(abs(selection.LAST["ratios"][0] - sa[0] / sa[2]) < 1e-9, "ratios")
    status = main_window().statusBar().currentMessage()
    check(f"class D = {raw[front]['sieve']:g} mm" in status and "L : I : E" in status, f"status bar {status!r}")
    pump_for(0.5)  # (FreeCAD may deliver the selection of the aggregate's other faces after the click's)
    rep = _report_since(n_report)
    size_txt = f"size {2 * sa[0]:.2f} x {2 * sa[1]:.2f} x {2 * sa[2]:.2f} mm"
    check(size_txt in rep, f"report {rep[-300:]!r}")
    # one line per pick (issue 25: the pick was said three times)
    check(len([ln for ln in rep.splitlines() if size_txt in ln]) == 1, f"the pick said more than once: {rep!r}")
    grab_window(os.path.join(SHOTS, "display_pick_window.png"))
    shot_3d("display_pick")
    Gui.Selection.clearSelection()
    FreeCAD.closeDocument(doc.Name)
    pump()



def _preferences_dialog_pages(found):
    """(QTimer callback while Edit > Preferences is open) find MesoPack's page, screenshot it, close the dialog."""
    dlg = QtWidgets.QApplication.activeModalWidget()
    try:
        if dlg is None:
            found["error"] = "no modal dialog"
            return
        KEEP.append(dlg)
        found["dialog"] = dlg.metaObject().className()
        # the group list on the left (a tree in FreeCAD 1.1): select MesoPack so that its page is shown
        views = dlg.findChildren(QtWidgets.QListWidget) + dlg.findChildren(QtWidgets.QListView)
        views += [w for w in dlg.findChildren(QtWidgets.QTreeView) if w not in views]
        for lw in views:
            KEEP.append(lw)
            if isinstance(lw, QtWidgets.QListWidget):
                items = lw.findItems("MesoPack", QtCore.Qt.MatchExactly)
                if items:
                    lw.setCurrentItem(items[0])
                    found["group"] = True
            else:
                model = lw.model()
                for r in range(model.rowCount()):
                    if model.index(r, 0).data() == "MesoPack":
                        idx = model.index(r, 0)
                        if model.rowCount(idx):  # FreeCAD 1.1's tree: the group's first page
                            lw.expand(idx)
                            idx = model.index(0, 0, idx)
                        lw.setCurrentIndex(idx)
                        lw.clicked.emit(idx)
                        found["group"] = True
        pump(10)
        pages = [w for w in dlg.findChildren(QtWidgets.QWidget) if w.objectName() == "MesoPackPreferences"]
        KEEP.extend(pages)
        found["pages"] = len(pages)
        if pages:
            spins = [w for w in pages[0].findChildren(QtWidgets.QDoubleSpinBox)]
            found["values"] = [round(w.value(), 3) for w in spins]
        dlg.grab().save(os.path.join(SHOTS, "preferences_dialog.png"))
    finally:
        if dlg is not None:
            dlg.reject()


def test_preference_page():
    """Edit > Preferences has a MesoPack page showing the stored values; the page's values, once saved, are the
    defaults the GUI uses: class colours of a new build, the materials and mesh size that Create FEM analysis
    records (the analysis' cards say so); an invalid colour list keeps the colours and the other values."""
    from freecad.mesopack.gui import preferences, view
    from freecad.mesopack.objects.mesostructure import outputs
    close_dialog()
    preferences.reset()
    try:
        b = preferences.builtin_defaults()
        check(preferences.defaults() == b, f"defaults without preferences {preferences.defaults()} != {b}")
        from freecad.mesopack.fem.analysis import DEFAULT_AGGREGATE, DEFAULT_MORTAR
        for card, m in ((DEFAULT_MORTAR, b["matrix"]), (DEFAULT_AGGREGATE, b["aggregate"])):
            check(float(card["YoungsModulus"].split()[0]) == m["E"] and float(card["PoissonRatio"]) == m["nu"],
                  f"built-in material {m} is not the FEM layer's card {card}")
        page = preferences.PreferencePage()
        KEEP.append(page.form)
        page.loadSettings()
        check(page.values()["matrix"] == b["matrix"] and page.values()["mesh_size"] == "default", "page load")
        page.matrix_e.setValue(31000.0)
        page.agg_nu.setValue(0.21)
        page.mesh_size.setCurrentIndex(0)  # coarse
        page.min_gap.setValue(0.25)
        page.colors.setText("#ff0000, #00ff00, blue")
        page.saveSettings()
        d = preferences.defaults()
        check(d["matrix"]["E"] == 31000.0 and d["aggregate"]["nu"] == 0.21 and d["mesh_size"] == "coarse" and
              d["min_gap"] == 0.25 and d["class_colors"] == ["#ff0000", "#00ff00", "#0000ff"], f"saved {d}")
        p = FreeCAD.ParamGet(preferences.PARAMS)
        check(p.GetFloat("MatrixE") == 31000.0 and p.GetString("MeshSize") == "coarse", "not in user.cfg")
        # FEM's Gmsh tools: MesoPack's wrappers off at once when the box is cleared, on again when it is ticked
        from femmesh import gmshtools
        from freecad.mesopack.fem import patches
        check(page.wrap_fem.isChecked() and patches.status().get("write_geo") == "wrapped", "wrappers on")
        page.wrap_fem.setChecked(False)
        page.saveSettings()
        check(not p.GetBool("WrapFemTools", True) and
              not hasattr(gmshtools.GmshTools.write_geo, "_mesopack_original"), "wrappers not off")
        page.wrap_fem.setChecked(True)
        page.saveSettings()
        check(p.GetBool("WrapFemTools", False) and hasattr(gmshtools.GmshTools.write_geo, "_mesopack_original"),
              "wrappers not on again")
        # the Elastic command's solver: MesoPack's by default, CalculiX when chosen; a stored value that is not a
        # solver: the default
        check(page.engine.currentData() == "auto" and page.engine.count() == 2, "the elastic solver choice")
        page.engine.setCurrentIndex(page.engine.findData("calculix"))
        page.saveSettings()
        check(preferences.defaults()["elastic_engine"] == "calculix" and p.GetString("ElasticEngine") == "calculix",
              "the elastic solver not saved")
        p.SetString("ElasticEngine", "spooles")
        check(preferences.defaults()["elastic_engine"] == "auto", "an invalid elastic solver used")
        p.RemString("ElasticEngine")
        # a new mix in the task panel offers the preferred minimum gap
        from freecad.mesopack.gui.task_panel import MesostructureTaskPanel
        fresh = MesostructureTaskPanel(doc=FreeCAD.newDocument("GuiPrefsGap"))
        check(fresh.model.values["min_gap"] == 0.25 and fresh.model.to_mix_dict()["packing"]["min_gap"] == 0.25,
              f"new mix min_gap {fresh.model.values['min_gap']}")
        FreeCAD.closeDocument("GuiPrefsGap")
        # an invalid colour list: the colours stay, the rest is stored
        page.colors.setText("#ff0000, nocolour")
        check(page.message.text(), "no message for an invalid colour list")
        page.matrix_e.setValue(32000.0)
        page.saveSettings()
        d = preferences.defaults()
        check(d["class_colors"] == ["#ff0000", "#00ff00", "#0000ff"] and d["matrix"]["E"] == 32000.0, f"{d}")
        # a value stored by hand that is invalid: its built-in value
        p.SetFloat("AggregateNu", 0.7)
        check(preferences.defaults()["aggregate"]["nu"] == b["aggregate"]["nu"], "invalid nu used")
        p.SetFloat("AggregateNu", 0.21)
        # the dialog: Edit > Preferences shows the page with these values
        found = {}
        QtCore.QTimer.singleShot(1500, lambda: _preferences_dialog_pages(found))
        Gui.runCommand("Std_DlgPreferences", 0)
        pump(5)
        log(f"preferences dialog: {found}")
        check(found.get("pages") == 1, f"MesoPack page in Edit > Preferences: {found}")
        check(32000.0 in found.get("values", []), f"the page does not show the stored E: {found}")
        # the defaults at work: colours of a build, the FEM analysis' materials and mesh size
        path = lattice_packing(os.path.join(OUT, "gui_prefs.json"), n=2, size=40.0, seed=3)
        # (recorded: the macro replays the FEM command's line on this document)
        doc, meso = recorded_build("GuiPrefs", path)
        pump(5)
        aggs = outputs(meso)["aggregates"]
        for k, dd in enumerate(sorted(aggs, reverse=True)):
            want = QtGui.QColor(["#ff0000", "#00ff00", "#0000ff"][k % 3])
            got = tuple(round(x, 3) for x in aggs[dd].ViewObject.ShapeColor[:3])
            check(got == (round(want.redF(), 3), round(want.greenF(), 3), round(want.blueF(), 3)),
                  f"class {dd}: colour {got}, preference {want.name()}")
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(meso)
        n_console = len(console_text())
        Gui.runCommand("MesoPack_FemAnalysis")
        pump(10)
        mats = [o for o in doc.Objects if o.isDerivedFrom("App::MaterialObjectPython")]
        cards = {getattr(o, "MesoPackRole", ""): dict(o.Material) for o in mats}
        log(f"FEM materials from the preferences: {cards}")
        check(cards.get("matrix", {}).get("YoungsModulus") == "32000 MPa", f"matrix card {cards.get('matrix')}")
        check(cards.get("aggregates", {}).get("PoissonRatio") == "0.21", f"aggregate card {cards.get('aggregates')}")
        meshes = [o for o in doc.Objects if o.isDerivedFrom("Fem::FemMeshObject")]
        check(meshes and str(getattr(meshes[0], "MesoPackSize", "")) == "coarse",
              f"mesh size {[str(getattr(m, 'MesoPackSize', '')) for m in meshes]}, preference coarse")
        check("size='coarse'" in console_text()[n_console:], "the recorded line lacks the mesh size")
        Gui.Selection.clearSelection()
        FreeCAD.closeDocument(doc.Name)
        pump()
    finally:
        preferences.reset()
    check(view.class_colors([10.0])[10.0] == tuple(QtGui.QColor(view.CLASS_COLORS[0]).getRgbF()[:3]), "reset")


def test_std_delete_and_undo():
    """Edit > Delete (``Std_Delete``) of the selected Mesostructure, as a user deletes it: its outputs go with it
    (the tree is empty; a question FreeCAD asks is answered Yes and logged), no traceback in the Report view;
    Edit > Undo once brings back the Mesostructure and every output with its solid (volumes as before), packed
    (no re-pack on the next recompute); Edit > Redo deletes them all again."""
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_delete.json"), n=2, size=40.0, seed=3)
    doc, meso = recorded_build("GuiDelete", path)
    doc.recompute()
    pump(5)
    before = {o.Name: (o.Shape.Volume if hasattr(o, "Shape") and not o.Shape.isNull() else None)
              for o in doc.Objects}
    check(len(before) >= 4, f"outputs {sorted(before)}")
    packing = meso.Packing
    questions = []

    def answer():
        w = QtWidgets.QApplication.activeModalWidget()
        if isinstance(w, QtWidgets.QMessageBox):
            questions.append(w.text())
            yes = w.button(QtWidgets.QMessageBox.Yes)
            (yes.click() if yes is not None else w.accept())
    timer = QtCore.QTimer()
    timer.timeout.connect(answer)
    timer.start(100)
    n_report = len(report_text())
    try:
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(meso)
        pump(3)
        Gui.runCommand("Std_Delete", 0)
        pump(10)
        log(f"Std_Delete: questions asked {questions!r}, left {[o.Name for o in doc.Objects]}")
        check(list(doc.Objects) == [], f"left after Delete: {[o.Name for o in doc.Objects]}")
        Gui.runCommand("Std_Undo", 0)
        pump(10)
        after = {o.Name: (o.Shape.Volume if hasattr(o, "Shape") and not o.Shape.isNull() else None)
                 for o in doc.Objects}
        check(sorted(after) == sorted(before), f"after Undo: {sorted(after)}, before {sorted(before)}")
        for name, v in before.items():
            check((v is None) == (after[name] is None) and (v is None or abs(after[name] - v) <= 1e-9 * max(v, 1.0)),
                  f"{name}: volume {after[name]} after Undo, {v} before")
        meso = doc.getObject(meso.Name)
        check(meso.Packing == packing and not meso.Proxy.is_stale(meso), "Undo lost the packing")
        doc.recompute()
        pump(3)
        check(meso.Packing == packing, "a recompute after Undo re-packed")
        Gui.runCommand("Std_Redo", 0)
        pump(10)
        check(list(doc.Objects) == [], f"left after Redo: {[o.Name for o in doc.Objects]}")
        rep = _report_since(n_report)
        check("Traceback" not in rep and "Error" not in rep, f"Report view: {rep[-400:]!r}")
    finally:
        timer.stop()
        Gui.Selection.clearSelection()
        FreeCAD.closeDocument(doc.Name)
        pump()


def test_step_export_progress_and_cancel():
    """Export > STEP runs OCCT's writer in a child freecadcmd: the event loop keeps running (a timer fires
    throughout), the file is a STEP file whose solids add up to the box (read back with Part, independently of
    MesoPack), the api.export line is recorded; Cancel kills the writer, writes nothing and records nothing."""
    import Part
    from freecad.mesopack.gui import commands, export
    close_dialog()
    path = lattice_packing(os.path.join(OUT, "gui_step.json"), n=4, size=40.0, seed=7)
    # (recorded: the macro replays the export line on this document)
    doc, meso = recorded_build("GuiStep", path)
    pump(5)
    Gui.Selection.clearSelection()
    Gui.Selection.addSelection(meso)
    step = os.path.join(OUT, "gui_export.step")
    for p in (step, step + ".part"):
        if os.path.exists(p):
            os.remove(p)
    n_console = len(console_text())
    gaps = EventGaps(50).start()
    t0 = time.monotonic()
    commands.ExportMesostructure().Activated(path=step)
    took = time.monotonic() - t0
    gaps.stop()
    log(f"STEP export in a child process: {took:.1f} s, largest event-loop gap {gaps.largest():.2f} s")
    check(os.path.isfile(step) and not os.path.exists(step + ".part"), "no STEP file (or a .part left)")
    with open(step) as f:
        check(f.readline().startswith("ISO-10303-21"), "not a STEP file")
    back = Part.read(step)
    vol = sum(s.Volume for s in back.Solids)
    check(len(back.Solids) == 1 + 64, f"{len(back.Solids)} solids read back")
    check(abs(vol - 40.0 ** 3) < 1e-4 * 40.0 ** 3, f"solids add up to {vol:.3f}, the box is {40.0 ** 3}")
    check(gaps.largest() < 1.0, f"the event loop stood still {gaps.largest():.2f} s during the export")
    rec = console_text()[n_console:]
    check(f"api.export(FreeCAD.getDocument('GuiStep').getObject('{meso.Name}'), {step!r})" in rec,
          f"the export was not recorded: {rec[-300:]!r}")
    # Cancel at the first poll of the child: nothing written (a file already there is kept), nothing recorded
    with open(step, "w") as f:
        f.write("OLD")
    n_console, n_report = len(console_text()), len(report_text())
    seen = []

    def hook(done, msg, state):
        seen.append(msg)
        if "STEP writer" in str(msg):
            state["cancel"] = True
    export.step_with_progress.hook = hook
    try:
        commands.ExportMesostructure().Activated(path=step)
    finally:
        export.step_with_progress.hook = None
    pump(5)
    check(any("STEP writer" in m for m in seen), f"no progress from the STEP writer: {seen}")
    with open(step) as f:
        check(f.read() == "OLD", "a cancelled export replaced the file that was there")
    check(not os.path.exists(step + ".part"), "a cancelled export left a file")
    check("api.export(" not in console_text()[n_console:], "a cancelled export was recorded")
    check("cancelled" in _report_since(n_report), "no message for the cancel")
    # no freecadcmd next to FreeCAD or on PATH: the command exports in process, as it does the other formats
    os.remove(step)
    saved = export.freecadcmd
    export.freecadcmd = lambda: None
    try:
        commands.ExportMesostructure().Activated(path=step)
    finally:
        export.freecadcmd = saved
    with open(step) as f:
        check(f.readline().startswith("ISO-10303-21"), "no STEP file written in process without freecadcmd")
    Gui.Selection.clearSelection()
    FreeCAD.closeDocument(doc.Name)
    pump()


TESTS = [test_commands_and_icons, test_workbench_toolbar, test_translation_loads, test_panel_fits_default_dock,
         test_panel_widgets_reachable, test_panel_mix_files, test_panel_small_things,
         test_run_progress_summary_and_lock, test_cancel_leaves_document_unmodified, test_fuller_run,
         test_cylinder_run, test_grading_report_dialog,
         test_double_click_reopens_with_values, test_cancel_leaves_document_unchanged,
         test_edit_command_and_rerun, test_sieve_table_run, test_paper_example_in_panel,
         test_bad_values_clear_message, test_rebuild_command_and_cancel, test_fem_and_export_commands,
         test_failed_run_message_and_restore, test_property_recompute_keeps_events_flowing,
         test_broken_json_keeps_mix, test_typed_value_is_checked_when_it_stands,
         test_undo_after_run_restores_mix_and_packing,
         test_save_reopen_double_click, test_old_document_view_provider,
         test_view_provider_colours, test_display_scales_and_picks_one_aggregate, test_preference_page,
         test_std_delete_and_undo, test_step_export_progress_and_cancel,
         test_mesh_command, test_mesh_cancel,
         test_elastic_command, test_fem_gmsh_panel, test_save_macro, test_no_traceback_in_report_view]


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

