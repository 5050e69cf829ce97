"""MesoPack commands: New mesostructure, Edit, Rebuild, Create FEM analysis, Mesh, Export, Grading report.

Every document change goes through ``Gui.doCommand`` (the lines show in the Python console and in a recorded
macro, which replays in ``freecadcmd``). Long runs show a progress dialog with Cancel; cancel or an error leaves
the document as it was and is reported as one line (no traceback).
"""

import os
import time

import FreeCAD
import FreeCADGui as Gui

from ..core.errors import one_line as _one_line
from .paths import icon
from .qt import QT_TRANSLATE_NOOP, QtCore, QtWidgets, translate

__all__ = ["COMMANDS", "register", "selected_mesostructure", "is_mesostructure", "run_with_progress",
           "mesh_target", "mesh_with_progress", "mesostructure_of_analysis"]


def tr(text):
    return translate(text)


def is_mesostructure(obj):
    """True for a MesoPack Mesostructure document object."""
    proxy = getattr(obj, "Proxy", None)
    if proxy is None:
        return False
    if getattr(proxy, "Type", None) == "Mesostructure":
        return True
    return hasattr(proxy, "get_mix") and hasattr(proxy, "run")


def selected_mesostructure():
    """The selected Mesostructure (or the only one in the active document), else None."""
    for o in Gui.Selection.getSelection():
        if is_mesostructure(o):
            return o
        for p in getattr(o, "InList", []):
            if is_mesostructure(p):
                return p
    return _only_mesostructure()


def _only_mesostructure():
    """The only Mesostructure of the active document, else None."""
    doc = FreeCAD.ActiveDocument
    if doc is not None:
        found = [o for o in doc.Objects if is_mesostructure(o)]
        if len(found) == 1:
            return found[0]
    return None


def _no_dialog():
    return Gui.Control.activeDialog() is False or not Gui.Control.activeDialog()


def _message(title, text, error=True):
    (FreeCAD.Console.PrintError if error else FreeCAD.Console.PrintMessage)(f"MesoPack: {text}\n")
    if not os.environ.get("MESOPACK_NO_MESSAGEBOX"):
        box = QtWidgets.QMessageBox.warning if error else QtWidgets.QMessageBox.information
        box(Gui.getMainWindow(), title, text)


def _progress_dialog(label, title, owner, prefix=""):
    """A window-modal progress dialog with Cancel and its callbacks: ``(dlg, state, progress, cancel)``.

    ``progress(done, message)`` sets the bar and the label (``prefix + message``) and processes events;
    ``cancel()`` processes events at most every 50 ms and returns whether Cancel was pressed (``state``).
    ``owner.hook`` (tests), when set, is called from ``progress`` with (done, message, state).

    Cancel is answered at once: QProgressDialog hides itself on Cancel, so the dialog comes back saying that the
    work stops at its next point where it can, its Cancel button disabled; when the work finishes all the same
    (Cancel pressed after its last such point), :func:`_late_cancel` says so."""
    dlg = QtWidgets.QProgressDialog(label, tr("Cancel"), 0, 1000, Gui.getMainWindow())
    dlg.setWindowTitle(title)
    dlg.setWindowModality(QtCore.Qt.WindowModal)
    dlg.setMinimumDuration(0)
    dlg.setValue(0)
    state = {"cancel": False, "events": 0.0, "done": 0.0}

    def cancelled():
        if state["cancel"]:
            return
        state["cancel"] = True
        for b in dlg.findChildren(QtWidgets.QPushButton):
            b.setEnabled(False)
        dlg.setLabelText(prefix + tr("Cancelling: the work stops at its next point where it can..."))
        dlg.show()  # (after QProgressDialog's own cancel(), which hid it)
        dlg.setValue(int(round(1000 * state["done"])))

    dlg.canceled.connect(cancelled)

    def progress(done, message=""):
        state["done"] = max(0.0, min(1.0, float(done)))
        dlg.setValue(int(round(1000 * state["done"])))
        if message and not state["cancel"]:
            dlg.setLabelText(prefix + str(message))
        state["events"] = time.monotonic()
        QtWidgets.QApplication.processEvents()
        if owner.hook is not None:
            owner.hook(done, message, state)

    def cancel():
        now = time.monotonic()
        if now - state["events"] > 0.05:  # keep the GUI responsive, but not at every poll
            state["events"] = now
            QtWidgets.QApplication.processEvents()
        return state["cancel"]

    return dlg, state, progress, cancel


def _late_cancel(state, text):
    """After a call that finished although Cancel was pressed (after its last point where it could stop): one
    Report line (``text``, a whole sentence), so that a Cancel is never ignored without a word. Returns whether
    it was so."""
    if not state.get("cancel"):
        return False
    FreeCAD.Console.PrintWarning("MesoPack: " + text + "\n")
    return True


def run_with_progress(obj, title=None):
    """``obj.Proxy.run(obj)`` with a modal progress dialog and Cancel, recorded as a macro line when it succeeds
    (see :mod:`freecad.mesopack.gui.runner`).

    Returns True on success; False on cancel or error (the document is as it was; the reason is reported)."""
    dlg, state, progress, cancel = _progress_dialog(title or tr("Packing and building..."), tr("MesoPack"),
                                                    run_with_progress)

    from . import runner
    try:
        runner.run_recorded(obj, progress, cancel)
    except BaseException as e:
        cancelled = runner.is_cancel(e) or state["cancel"]  # (closing emits canceled())
        dlg.close()
        if cancelled:
            FreeCAD.Console.PrintMessage("MesoPack: " + tr("cancelled; the document is unchanged.") + "\n")
            return False
        _message(tr("MesoPack"), tr("The run failed, the document is unchanged:") + " " + _one_line(e))
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        return False
    dlg.setValue(1000)
    dlg.close()
    _late_cancel(state, tr("Cancel came too late: the run had done its work, and its result is kept (Undo takes it "
                           "back)."))
    try:
        from . import view
        view.style_mesostructure(obj)
    except Exception as e:  # noqa: BLE001
        FreeCAD.Console.PrintWarning(f"MesoPack: cannot colour the aggregates: {_one_line(e)}\n")
    return True


run_with_progress.hook = None  # tests: called from the progress callback with (done, message, state)


class _Command:
    name = ""
    pixmap = ""
    menu = ""
    tip = ""

    def GetResources(self):  # noqa: N802 - FreeCAD
        return {"Pixmap": icon(self.pixmap), "MenuText": QT_TRANSLATE_NOOP(self.name, self.menu),
                "ToolTip": QT_TRANSLATE_NOOP(self.name, self.tip)}

    def IsActive(self):  # noqa: N802 - default: no task dialog open and a mesostructure selected
        return _no_dialog() and selected_mesostructure() is not None


class NewMesostructure(_Command):
    name = "MesoPack_New"
    pixmap = "MesoPack_New"
    menu = "New mesostructure"
    tip = "Create a mesostructure: specimen, grading curve, shapes; pack the aggregates and build the solids"

    def IsActive(self):  # noqa: N802
        return _no_dialog()

    def Activated(self):  # noqa: N802
        from .task_panel import MesostructureTaskPanel
        if FreeCAD.ActiveDocument is None:
            Gui.doCommand("FreeCAD.newDocument()")
        Gui.Control.showDialog(MesostructureTaskPanel(doc=FreeCAD.ActiveDocument))


def open_editor(obj):
    """Open the task panel on ``obj``: through the view provider's setEdit when it has one, else directly."""
    vo = getattr(obj, "ViewObject", None)
    proxy = getattr(vo, "Proxy", None) if vo is not None else None
    if proxy is not None and hasattr(proxy, "setEdit"):
        Gui.doCommandGui(f"Gui.getDocument({obj.Document.Name!r}).setEdit({obj.Name!r}, 0)")
        if Gui.Control.activeDialog():
            return
    from .task_panel import MesostructureTaskPanel
    Gui.Control.showDialog(MesostructureTaskPanel(obj))


class EditMesostructure(_Command):
    name = "MesoPack_Edit"
    pixmap = "MesoPack_Edit"
    menu = "Edit mesostructure"
    tip = "Edit the selected mesostructure's specimen, grading and shapes"

    def Activated(self):  # noqa: N802
        obj = selected_mesostructure()
        if obj is not None:
            open_editor(obj)


class RebuildMesostructure(_Command):
    name = "MesoPack_Rebuild"
    pixmap = "MesoPack_Rebuild"
    menu = "Re-pack"
    tip = ("Pack the selected mesostructure again with its mix and rebuild its solids (progress and Cancel; one "
           "undo step). A recompute does not re-pack a large mesostructure whose mix was changed in the property "
           "editor: this does")

    def Activated(self):  # noqa: N802
        obj = selected_mesostructure()
        if obj is not None:
            run_with_progress(obj)


class CreateFemAnalysis(_Command):
    name = "MesoPack_FemAnalysis"
    pixmap = "MesoPack_FemAnalysis"
    menu = "Create FEM analysis"
    tip = "Create a FEM analysis with a conforming Gmsh mesh of the selected mesostructure"

    def Activated(self):  # noqa: N802
        obj = selected_mesostructure()
        if obj is None:
            return
        QtWidgets.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)
        try:
            Gui.doCommand("import FreeCAD")
            Gui.doCommand("from freecad.mesopack import api")
            Gui.doCommand(f"obj = FreeCAD.getDocument({obj.Document.Name!r}).getObject({obj.Name!r})")
            from .preferences import fem_analysis_kwargs  # (Edit > Preferences > MesoPack; recorded with them)
            kwargs = fem_analysis_kwargs()
            m = obj.Proxy.mesostructure(obj)
            if m is not None and m.shape != "box":  # the uniaxial constraints are on box faces and corners
                kwargs["load"] = None
            kw = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
            Gui.doCommand(f"analysis = api.make_fem_analysis(obj, {kw})")
            Gui.doCommand(f"FreeCAD.getDocument({obj.Document.Name!r}).recompute()")
        except Exception as e:  # noqa: BLE001
            QtWidgets.QApplication.restoreOverrideCursor()
            _message(tr("MesoPack"), tr("Cannot create the FEM analysis:") + " " + _one_line(e))
            return
        QtWidgets.QApplication.restoreOverrideCursor()


def _is_gmsh_mesh(o):
    return o.isDerivedFrom("Fem::FemMeshObject") and hasattr(o, "CharacteristicLengthMax")


def _meshed_object(mesh_obj):
    """The object a Gmsh mesh object meshes (``.Part`` on 0.20, ``.Shape`` on 1.0+)."""
    if "Part" in mesh_obj.PropertiesList:
        return mesh_obj.Part
    shape = getattr(mesh_obj, "Shape", None)
    return shape if hasattr(shape, "TypeId") else None


def mesostructure_of_analysis(analysis):
    """The Mesostructure whose FEM compound the analysis' Gmsh mesh meshes (an analysis made by MesoPack),
    else None."""
    if analysis is None or not analysis.isDerivedFrom("Fem::FemAnalysis"):
        return None
    for m in analysis.Group:
        if not _is_gmsh_mesh(m):
            continue
        part = _meshed_object(m)
        if part is None or getattr(part, "Role", "") != "fem":
            continue
        for p in part.InList:
            if is_mesostructure(p):
                return p
    return None


def _analysis_of(o):
    """``o`` when it is an analysis, else the analysis ``o`` (or its parent mesh object) belongs to."""
    if o.isDerivedFrom("Fem::FemAnalysis"):
        return o
    for p in o.InList:
        if p.isDerivedFrom("Fem::FemAnalysis"):
            return p
    for p in o.InList:  # a mesh group or region: member of the mesh object (not the shape it meshes)
        if _is_gmsh_mesh(p) and (o in list(getattr(p, "MeshGroupList", []) or []) or
                                 o in list(getattr(p, "MeshRegionList", []) or [])):
            for q in p.InList:
                if q.isDerivedFrom("Fem::FemAnalysis"):
                    return q
    return None


def mesh_target():
    """What the Mesh command meshes: the selected Mesostructure (or the one an output belongs to), a selected
    FEM analysis made by MesoPack (or a member of it), else the only Mesostructure of the active document."""
    for o in Gui.Selection.getSelection():
        if is_mesostructure(o):
            return o
        an = _analysis_of(o)
        if an is not None and mesostructure_of_analysis(an) is not None:
            return an
        for p in getattr(o, "InList", []):
            if is_mesostructure(p):
                return p
    return _only_mesostructure()


def _mesh_summary(label, res):
    def num(key, fmt="{:,}"):
        v = res.get(key)
        return fmt.format(v) if isinstance(v, (int, float)) else "?"
    return (f"{label}: {num('elements')} elements, {num('nodes')} nodes in {num('time', '{:.1f}')} s; "
            f"{num('inverted')} inverted; gamma min {num('gamma_min', '{:.3f}')}, "
            f"mean {num('gamma_mean', '{:.3f}')}")


def mesh_with_progress(target, size=None):
    """``api.mesh(target, size, progress, cancel)`` with a window-modal progress dialog and Cancel.

    ``target`` is a Mesostructure or a FEM analysis made by MesoPack. The dialog shows ``api.estimate_mesh``'s
    element estimate (when the API has it) before Gmsh starts. On success the analysis becomes the active one,
    a one-line summary goes to the Report view (and an information box unless ``MESOPACK_NO_MESSAGEBOX``), and
    the equivalent ``api.mesh(...)`` line is recorded through ``Gui.doCommand`` (with ``api.mesh`` shadowed
    while it runs, so the work is not done twice). Cancel or failure: one line in the Report view, nothing
    recorded, objects the call added are removed again.

    Returns the result dict of ``api.mesh``, or None on cancel or failure."""
    from freecad.mesopack import api

    from . import runner
    doc = target.Document
    meso = target if is_mesostructure(target) else mesostructure_of_analysis(target)
    label = (meso or target).Label
    head = tr("Meshing {label} with Gmsh").format(label=label)
    if hasattr(api, "estimate_mesh"):
        try:
            est = api.estimate_mesh(target, size=size)
            n = est.get("elements") if isinstance(est, dict) else None
            if isinstance(n, (int, float)):
                head = tr("Meshing {label} with Gmsh: about {n} tetrahedra (estimate)").format(label=label,
                                                                                            n=f"{int(n):,}")
        except Exception as e:  # noqa: BLE001
            FreeCAD.Console.PrintLog(f"MesoPack: no mesh estimate: {_one_line(e)}\n")
    dlg, state, progress, cancel = _progress_dialog(head + "\n" + tr("starting..."), tr("MesoPack: Mesh"),
                                                    mesh_with_progress, prefix=head + "\n")
    dlg.setObjectName("MesoPackMeshProgress")
    dlg.show()
    QtWidgets.QApplication.processEvents()

    res = _dialog_call(doc, dlg, state, lambda: api.mesh(target, size=size, progress=progress, cancel=cancel),
                       tr("meshing cancelled; the mesh is unchanged."), tr("Meshing failed, the mesh is unchanged:"),
                       tr("Cancel came too late: the mesh was made and is kept (Undo takes it back)."))
    if res is None:
        return None

    # the analysis that was meshed (api.mesh names it: the target, or the one it made or found)
    analysis = doc.getObject(res["analysis"]) if res.get("analysis") else None
    if analysis is not None:
        from ..fem.analysis import activate
        activate(analysis)

    args = "" if size is None else f", size={size!r}"
    _record_done(api, "mesh", f"api.mesh({runner.obj_ref(target)}{args})", res)
    summary = _mesh_summary(label, res)
    FreeCAD.Console.PrintMessage(f"MesoPack: {summary}\n")
    MeshMesostructure.last_result = res
    if not os.environ.get("MESOPACK_NO_MESSAGEBOX"):
        lines = [summary]
        for name, ph in (res.get("phases") or {}).items():
            if not isinstance(ph, dict):
                continue
            n, vol = ph.get("elements"), ph.get("volume")
            text = (tr("{phase}: {n} elements").format(phase=name, n=f"{n:,}") if isinstance(n, int)
                    else f"{name}: ")
            if isinstance(vol, (int, float)):
                text += f", {vol:,.1f} mm³"
            lines.append(text)
        QtWidgets.QMessageBox.information(Gui.getMainWindow(), tr("MesoPack: Mesh"), "\n".join(lines))
    return res


mesh_with_progress.hook = None  # tests: called from the progress callback with (done, message, state)


def _record_done(api, name, line, result):
    """Record ``line`` (the call of ``api.<name>`` that gave ``result``) through Gui.doCommand, with
    ``api.<name>`` returning ``result`` meanwhile so that the work is not done twice; a failure to record is a
    warning."""
    from . import runner
    saved = api.__dict__.get(name)
    try:
        runner.record("import FreeCAD")
        runner.record("from freecad.mesopack import api")
        setattr(api, name, lambda *_a, **_k: result)
        try:
            Gui.doCommand(line)
        finally:
            if saved is not None:
                setattr(api, name, saved)
    except Exception as e:  # noqa: BLE001
        FreeCAD.Console.PrintWarning(f"MesoPack: {line} was not recorded: {_one_line(e)}\n")


def _dialog_call(doc, dlg, state, call, cancelled_text, failed_text, late_text=None):
    """``call()`` under the progress dialog ``dlg``; returns its result, or None on cancel or failure: then the
    dialog is closed, what the call added to ``doc`` is taken back (:func:`_roll_back`), and one line says
    ``cancelled_text`` (Report view) or ``failed_text`` and the reason (Report view and a box). A Cancel the call
    did not see (it came after the call's last point where it could stop): ``late_text`` (:func:`_late_cancel`)."""
    before = {o.Name for o in doc.Objects}
    undo_before = list(doc.UndoNames)
    try:
        res = call()
    except BaseException as e:
        from .runner import is_cancel
        cancelled = is_cancel(e) or state["cancel"]  # before close(): QProgressDialog emits canceled() then
        dlg.close()
        dlg.deleteLater()
        _roll_back(doc, before, undo_before)
        if cancelled:
            FreeCAD.Console.PrintMessage("MesoPack: " + cancelled_text + "\n")
        else:
            _message(tr("MesoPack"), failed_text + " " + _one_line(e))
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        return None
    dlg.setValue(1000)
    dlg.close()
    dlg.deleteLater()
    _late_cancel(state, late_text or tr("Cancel came too late: the command had done its work, and its result is "
                                        "kept."))
    return res


def _roll_back(doc, before, undo_before):
    """Take back what a failed or cancelled call left behind (nothing is recorded, so nothing may remain):
    the transactions it committed (e.g. the analysis ``api.mesh`` makes first) are undone, and objects added
    outside a transaction are removed."""
    new = [o.Name for o in doc.Objects if o.Name not in before]
    undo_now = list(doc.UndoNames)
    added = len(undo_now) - len(undo_before)
    if new and added > 0 and undo_now[added:] == undo_before:
        FreeCAD.Console.PrintLog(f"MesoPack: undoing {undo_now[:added]} of the cancelled/failed mesh\n")
        try:
            for _ in range(added):
                doc.undo()
        except Exception as e:  # noqa: BLE001
            FreeCAD.Console.PrintWarning(f"MesoPack: cannot undo: {_one_line(e)}\n")
        new = [o.Name for o in doc.Objects if o.Name not in before]
    if not new:
        return
    FreeCAD.Console.PrintLog(f"MesoPack: removing {new} left by the cancelled/failed mesh\n")
    for name in reversed(new):
        try:
            if doc.getObject(name) is not None:
                doc.removeObject(name)
        except Exception:  # noqa: BLE001
            pass
    try:
        doc.recompute()
    except Exception:  # noqa: BLE001
        pass


class MeshMesostructure(_Command):
    name = "MesoPack_Mesh"
    pixmap = "MesoPack_Mesh"
    menu = "Mesh"
    tip = ("Mesh the selected mesostructure (or its MesoPack FEM analysis) with Gmsh: conforming tetrahedra, "
           "one group per phase; a FEM analysis is made first when there is none")

    def IsActive(self):  # noqa: N802
        return _no_dialog() and mesh_target() is not None

    def Activated(self):  # noqa: N802
        target = mesh_target()
        if target is not None:
            mesh_with_progress(target)

    last_result = None  # the dict of the last successful mesh (tests, console)


#: the boundary conditions of the Elastic command: (api name, menu text)
ELASTIC_BCS = (("uniaxial", QT_TRANSLATE_NOOP("MesoPack", "Uniaxial: fixed base, displaced top (apparent E, nu)")),
               ("kubc", QT_TRANSLATE_NOOP("MesoPack", "KUBC: u = E.x on the whole boundary, 6 cases (stiffness C)")),
               ("pbc", QT_TRANSLATE_NOOP("MesoPack", "Periodic (PBC), 6 cases (effective stiffness C)")))


def _is_periodic(meso):
    try:
        return meso.Proxy.mesostructure(meso).boundary == "periodic"
    except Exception:  # noqa: BLE001
        return False


def _elastic_summary(label, res):
    t = res["times"]
    solver = (f"CalculiX {t.get('ccx', 0):.0f} s" if "ccx" in t else
              f"{res.get('solver', res.get('engine', ''))} {t.get('total', 0):.1f} s")
    text = (f"{label}, {res['bc']}: E = {res['E']:,.0f} MPa, nu = {res['nu']:.4f} (aggregate fraction of the mesh "
            f"{res['fraction']:.4f}, {res['elements']:,} elements, {solver})")
    return text


def elastic_with_progress(target, bc=None):
    """``api.solve_elastic(meso, bc, progress, cancel)`` with a window-modal progress dialog and Cancel.

    ``bc`` None: asked in a list (periodic structures default to PBC, others to uniaxial; without asking when
    ``MESOPACK_NO_MESSAGEBOX`` is set). The solver is the preference's (``elastic_engine``: MesoPack's own by
    default, or CalculiX; Edit > Preferences > MesoPack). Meshes first when the analysis has no mesh (as the API
    does). On success a summary goes to the Report view (with the 6x6 stiffness for KUBC and PBC, and the JSON file
    of the result), the results window opens (``gui/results.py``: plot between the bounds, stiffness, phase
    averages), and the ``api.solve_elastic(...)`` line is recorded; on cancel or failure one line in the Report
    view, nothing recorded, objects the call added are removed again.

    Returns the result dict of ``api.solve_elastic``, or None."""
    from freecad.mesopack import api

    from . import runner
    meso = target if is_mesostructure(target) else mesostructure_of_analysis(target)
    if meso is None:
        return None
    from .preferences import ELASTIC_ENGINES, defaults
    engine = defaults()["elastic_engine"]
    if bc is None:
        default = 2 if _is_periodic(meso) else 0
        if os.environ.get("MESOPACK_NO_MESSAGEBOX"):
            bc = ELASTIC_BCS[default][0]
        else:
            items = [tr(t) for _k, t in ELASTIC_BCS]
            solver = dict(ELASTIC_ENGINES)[engine]
            text, ok = QtWidgets.QInputDialog.getItem(Gui.getMainWindow(), tr("MesoPack: Elastic analysis"),
                                                      tr("Boundary conditions (solver: {solver}):").format(
                                                          solver=tr(solver)), items, default, False)
            if not ok:
                return None
            bc = ELASTIC_BCS[items.index(text)][0]
    doc = meso.Document
    head = tr("Elastic analysis of {label} ({bc})").format(label=meso.Label, bc=bc)
    dlg, state, progress, cancel = _progress_dialog(head + "\n" + tr("starting..."), tr("MesoPack: Elastic"),
                                                    elastic_with_progress, prefix=head + "\n")
    dlg.setObjectName("MesoPackElasticProgress")
    dlg.show()
    QtWidgets.QApplication.processEvents()
    res = _dialog_call(doc, dlg, state, lambda: api.solve_elastic(meso, bc=bc, progress=progress, cancel=cancel,
                                                                  engine=engine),
                       tr("elastic analysis cancelled."), tr("The elastic analysis failed:"),
                       tr("Cancel came too late: the elastic analysis had done its work, and its results are kept."))
    if res is None:
        return None
    _record_done(api, "solve_elastic", f"r = api.solve_elastic({runner.obj_ref(meso)}, bc={bc!r}, engine={engine!r})",
                 res)
    lines = [_elastic_summary(meso.Label, res)]
    if res.get("C"):
        lines.append(tr("Stiffness C (MPa, Voigt order xx yy zz yz xz xy):"))
        lines += ["  " + " ".join(f"{v:10.0f}" for v in row) for row in res["C"]]
    lines += res.get("warnings", [])
    lines.append(tr("Result file: {path}").format(path=res.get("json", "")))
    FreeCAD.Console.PrintMessage("MesoPack: " + "\n".join(lines) + "\n")
    ElasticAnalysis.last_result = res
    from .results import show_results
    try:  # non-modal: the user goes on working
        ElasticResults.last_dialog = show_results(res, meso.Label)
    except Exception as e:  # noqa: BLE001 - the result is computed and saved: say why there is no window
        FreeCAD.Console.PrintError(f"MesoPack: cannot show the results window: {_one_line(e)}\n")
    return res


elastic_with_progress.hook = None  # tests: called from the progress callback with (done, message, state)


class ElasticAnalysis(_Command):
    name = "MesoPack_Elastic"
    pixmap = "MesoPack_Elastic"
    menu = "Elastic analysis"
    tip = ("Elastic analysis of the selected mesostructure (MesoPack's solver or CalculiX, as the preferences "
           "say): uniaxial, KUBC or periodic boundary conditions; E, nu and the 6x6 stiffness, FEM result objects "
           "and a JSON file (meshes first when needed)")

    def IsActive(self):  # noqa: N802
        return _no_dialog() and mesh_target() is not None

    def Activated(self):  # noqa: N802
        target = mesh_target()
        if target is not None:
            elastic_with_progress(target)

    last_result = None  # the dict of the last successful analysis (tests, console)


class ElasticResults(_Command):
    name = "MesoPack_ElasticResults"
    pixmap = "MesoPack_ElasticResults"
    menu = "Elastic results..."
    tip = ("Show the results of an elastic analysis: of the selected FEM result object, else the last one of "
           "this session, else the newest in the document, or a result file (elastic_<bc>.json) chosen from disk")

    def IsActive(self):  # noqa: N802
        return True

    def Activated(self, path=None):  # noqa: N802
        from .results import open_json, results_in, show_results
        res = None
        if path is None:
            for o in Gui.Selection.getSelection():
                res = results_in(o)
                if res is not None:
                    break
        if res is None:
            res = ElasticAnalysis.last_result
        if res is None and path is None and FreeCAD.ActiveDocument is not None:
            res = results_in(FreeCAD.ActiveDocument)
        if path is None and res is None:
            path, _f = QtWidgets.QFileDialog.getOpenFileName(Gui.getMainWindow(), tr("Elastic results"), "",
                                                             tr("MesoPack elastic results (elastic_*.json)"))
            if not path:
                return None
        try:
            dlg = open_json(path) if path else show_results(res, res.get("mesostructure", ""))
        except (OSError, ValueError, KeyError) as e:
            _message(tr("MesoPack"), tr("Cannot show the results:") + " " + _one_line(e))
            return None
        ElasticResults.last_dialog = dlg
        return dlg

    last_dialog = None


#: what ``api.export`` writes, by extension
EXPORT_EXTENSIONS = (".json", ".step", ".stp", ".brep", ".brp", ".inp", ".unv")


class ExportMesostructure(_Command):
    name = "MesoPack_Export"
    pixmap = "MesoPack_Export"
    menu = "Export..."
    tip = "Export the selected mesostructure: packing (JSON), solids (STEP, BREP) or FEM mesh (INP, UNV)"

    def IsActive(self):  # noqa: N802
        return selected_mesostructure() is not None

    def Activated(self, path=None):  # noqa: N802
        obj = selected_mesostructure()
        if obj is None:
            return
        if path is None:
            path, _f = QtWidgets.QFileDialog.getSaveFileName(
                Gui.getMainWindow(), tr("Export the mesostructure"), obj.Label + ".json",
                tr("Mesostructure (*.json);;STEP (*.step *.stp);;BREP (*.brep *.brp);;"
                   "FEM mesh, Abaqus/CalculiX (*.inp);;FEM mesh, UNV (*.unv)"))
        if not path:
            return
        ext = os.path.splitext(path)[1].lower()
        if ext not in EXPORT_EXTENSIONS:
            # refused before anything is recorded: a macro must not hold a line that fails on replay
            _message(tr("MesoPack"), tr("Export failed: cannot export {what}: use {extensions}").format(
                what=ext or path, extensions=", ".join(EXPORT_EXTENSIONS)))
            return
        if ext in (".step", ".stp"):  # OCCT's STEP writer in a child process: progress and Cancel
            from .export import step_with_progress
            if step_with_progress(obj, path) is not None:
                return
        try:
            Gui.doCommand("import FreeCAD")
            Gui.doCommand("from freecad.mesopack import api")
            Gui.doCommand(f"obj = FreeCAD.getDocument({obj.Document.Name!r}).getObject({obj.Name!r})")
            Gui.doCommand(f"api.export(obj, {path!r})")
        except Exception as e:  # noqa: BLE001
            _message(tr("MesoPack"), tr("Export failed:") + " " + _one_line(e))


class GradingReport(_Command):
    name = "MesoPack_GradingReport"
    pixmap = "MesoPack_GradingReport"
    menu = "Grading report"
    tip = "Show the achieved grading curve against the target, the fraction and the per-class counts"

    def IsActive(self):  # noqa: N802
        o = selected_mesostructure()
        return o is not None and bool(getattr(o, "Packing", ""))

    def Activated(self):  # noqa: N802
        obj = selected_mesostructure()
        if obj is None:
            return
        dlg = grading_report_dialog(obj)
        if dlg is not None:
            dlg.show()
            GradingReport.last_dialog = dlg

    last_dialog = None


def grading_report_dialog(obj):
    """A non-modal dialog with the grading report of ``obj`` (None and a message when there is no packing)."""
    from freecad.mesopack.core import Mesostructure, mix_from_dict

    from .task_panel import ResultsWidget
    try:
        meso = Mesostructure.from_json(obj.Packing)
        mix = mix_from_dict(obj.Proxy.get_mix(obj))
    except Exception as e:  # noqa: BLE001
        _message(tr("MesoPack"), tr("No packing result to report:") + " " + _one_line(e))
        return None
    dlg = QtWidgets.QDialog(Gui.getMainWindow())
    dlg.setObjectName("MesoPackGradingReport")
    dlg.setWindowTitle(tr("Grading report - {label}").format(label=obj.Label))
    lay = QtWidgets.QVBoxLayout(dlg)
    w = ResultsWidget()
    w.show_result(mix, meso)
    lay.addWidget(w)
    bb = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Close)
    bb.rejected.connect(dlg.close)
    lay.addWidget(bb)
    dlg.resize(560, 620)
    dlg.results = w
    return dlg


#: the commands in menu and toolbar order, in groups (a separator between two): the mesostructure, the FEM
#: analysis, what is taken out of it
GROUPS = [[NewMesostructure, EditMesostructure, RebuildMesostructure],
          [CreateFemAnalysis, MeshMesostructure, ElasticAnalysis, ElasticResults],
          [ExportMesostructure, GradingReport]]
COMMANDS = [c for g in GROUPS for c in g]


def menu_items():
    """The command names in menu order with "Separator" between the groups (FreeCAD's appendMenu and
    appendToolbar take it)."""
    out = []
    for g in GROUPS:
        if out:
            out.append("Separator")
        out += [c.name for c in g]
    return out


def register():
    """Register every command with FreeCAD (once); returns their names in toolbar order."""
    names = []
    known = set(Gui.listCommands())
    for cls in COMMANDS:
        if cls.name not in known:
            Gui.addCommand(cls.name, cls())
        names.append(cls.name)
    return names
