"""View providers of MesoPack's document objects (the GUI layer; FEM keeps its own in ``femviewprovider`` likewise).

* :class:`ViewProviderMesostructure`: tree icon, the outputs as its children, double-click / Edit opens the task
  panel (``setEdit``), and it colours the outputs (:func:`.view.style_mesostructure`) when a build gives the
  Mesostructure its outputs (its ``Group`` is set; not while the document is restored, so a reopened document
  keeps its colours, nor during undo/redo).
* :class:`ViewProviderOutput`: the outputs (matrix, one per class of aggregates, the FEM compound).

Importing this module registers both with :mod:`freecad.mesopack.objects.mesostructure` (``InitGui.py`` imports it
at start-up): the object layer then attaches them to the objects it makes, and documents saved before the view
providers moved here (``module="freecad.mesopack.objects.mesostructure"``) find them through that module's
``__getattr__``. New documents store this module's path.

Only FreeCAD is imported at module level (FreeCADGui, the task panel and Qt when they are needed).
"""

import FreeCAD

from ..objects import mesostructure as _objects
from .paths import icon as _icon

__all__ = ["ViewProviderMesostructure", "ViewProviderOutput", "register"]


class _ViewProviderBase:
    """Attach and (empty) state shared by the view providers: nothing of theirs needs saving."""

    def __init__(self, vobj=None):
        if vobj is not None:
            vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object

    def dumps(self):
        return None

    def loads(self, state):
        return None

    __getstate__ = dumps
    __setstate__ = loads


class ViewProviderMesostructure(_ViewProviderBase):
    """Tree icon, the outputs as children, double-click / Edit opens the task panel, colours after a build."""

    def __init__(self, vobj=None):
        super().__init__(vobj)
        if vobj is not None:
            try:
                vobj.Visibility = False  # the outputs show the result
            except Exception:  # noqa: BLE001
                pass

    def getIcon(self):  # noqa: N802
        return _icon("MesoPack")

    def claimChildren(self):  # noqa: N802
        return list(getattr(self.Object, "Group", []) or [])

    def updateData(self, obj, prop):  # noqa: N802
        if prop == "Group":
            self.style(obj)

    @staticmethod
    def style(obj):
        """Colour the class compounds, make the matrix transparent: after a build; not while the document is
        restored (it keeps its saved colours) nor during an undo/redo (FreeCAD gives back the view properties of
        the step itself). Returns what :func:`.view.style_mesostructure` styled, or None."""
        doc = getattr(obj, "Document", None)
        if doc is None or getattr(doc, "Restoring", False) or getattr(doc, "Transacting", False):
            return None
        if not list(getattr(obj, "Group", []) or []):
            return None
        try:
            from . import view
            return view.style_mesostructure(obj)
        except Exception as e:  # noqa: BLE001 - styling must never break a run
            FreeCAD.Console.PrintLog(f"MesoPack: styling skipped: {e}\n")
            return None

    def setEdit(self, vobj, mode=0):  # noqa: N802
        if mode != 0:
            return None
        import FreeCADGui as Gui
        from .task_panel import MesostructureTaskPanel
        Gui.Control.showDialog(MesostructureTaskPanel(vobj.Object))
        return True

    def unsetEdit(self, vobj, mode=0):  # noqa: N802
        if mode != 0:
            return None
        import FreeCADGui as Gui
        Gui.Control.closeDialog()
        return True

    def doubleClicked(self, vobj):  # noqa: N802
        import FreeCADGui as Gui
        Gui.ActiveDocument.setEdit(vobj.Object, 0)
        return True

    def onDelete(self, vobj, subelements):  # noqa: N802
        """Delete of the Mesostructure: its outputs go with it (the object layer removes them when the object is
        removed, in the same undo step); outputs that are selected too are left to the Delete command, which
        removes each selected object itself. Outputs other objects use are kept (with a warning)."""
        try:
            import FreeCADGui as Gui
            obj = vobj.Object
            selected = {o.Name for o in Gui.Selection.getSelection(obj.Document.Name)}
            if hasattr(_objects, "spare_on_delete"):
                _objects.spare_on_delete(obj, selected)
        except Exception as e:  # noqa: BLE001 - never block a delete
            FreeCAD.Console.PrintLog(f"MesoPack: onDelete: {e}\n")
        return True


class ViewProviderOutput(_ViewProviderBase):
    """The outputs. Their display is set before their first shape is drawn (FreeCAD keeps a face's finest
    tessellation in the shape, and the matrix shares its void faces with the aggregates: a finer one drawn first
    would stay): the matrix not selectable and coarse, the aggregates without edges and with a tessellation
    scaled to their class (:func:`.view.display_output`, again on every new shape). The tree icon of a class of
    aggregates is a disc of its colour (the legend in the tree)."""

    def __init__(self, vobj=None):
        super().__init__(vobj)
        if vobj is not None and getattr(vobj.Object, "Role", "") == "fem":
            try:
                vobj.Visibility = False  # the FEM compound coincides with the matrix and the aggregates
            except Exception:  # noqa: BLE001
                pass
        if vobj is not None:
            self._display(vobj.Object)

    def attach(self, vobj):
        super().attach(vobj)
        _pick_through(vobj)

    @staticmethod
    def _display(obj):
        doc = getattr(obj, "Document", None)
        if doc is None or getattr(doc, "Restoring", False) or getattr(doc, "Transacting", False):
            return
        try:
            from . import view
            view.display_output(obj)
        except Exception as e:  # noqa: BLE001 - display settings must never break a run
            FreeCAD.Console.PrintLog(f"MesoPack: display settings skipped: {e}\n")

    def updateData(self, obj, prop):  # noqa: N802
        if prop == "Shape":
            self._display(obj)
        if prop in ("Shape", "Role") and getattr(obj, "ViewObject", None) is not None:
            _pick_through(obj.ViewObject)

    def onChanged(self, vobj, prop):  # noqa: N802
        if prop == "Selectable":
            _pick_through(vobj)
        if prop == "ShapeColor" and getattr(vobj.Object, "Role", "") == "aggregate":
            try:
                vobj.signalChangeIcon()
            except Exception:  # noqa: BLE001 - (an old FreeCAD without it: the icon follows on the next redraw)
                pass

    def getIcon(self):  # noqa: N802
        obj = getattr(self, "Object", None)
        if obj is not None and getattr(obj, "Role", "") == "aggregate":
            try:
                from . import view
                return view.disc_icon(obj.ViewObject.ShapeColor)
            except Exception:  # noqa: BLE001
                return ""
        return ""


_UNPICKABLE = "MesoPackUnpickable"


def _pick_through(vobj):
    """The matrix, when it is not selectable, is also not hit by picks (a Coin ``SoPickStyle`` UNPICKABLE first
    in its root node): a click goes through the transparent matrix to the aggregate under the cursor (FreeCAD's
    ``Selectable`` alone only refuses the pick: issue 8 measured 3 clicks of 4 taken by the matrix). The node is not
    saved; it is put back when the view provider is attached again (a reopened document)."""
    try:
        from pivy import coin  # (first: FreeCAD 1.x hands out RootNode only once pivy is loaded)
        role = getattr(vobj.Object, "Role", "")
        root = vobj.RootNode
        first = root.getChild(0) if root.getNumChildren() else None
        has = first is not None and first.getName().getString() == _UNPICKABLE
        want = role == "matrix" and "Selectable" in vobj.PropertiesList and not vobj.Selectable
        if want and not has:
            node = coin.SoPickStyle()
            node.style = coin.SoPickStyle.UNPICKABLE
            node.setName(_UNPICKABLE)
            root.insertChild(node, 0)
        elif has and not want:
            root.removeChild(0)
    except Exception as e:  # noqa: BLE001 - never break the display
        FreeCAD.Console.PrintLog(f"MesoPack: pick style not set: {e}\n")


def _on_recompute(kind, obj, info):
    """A Mesostructure's recompute in the GUI with an invalid or changed mix: see :func:`.runner.on_recompute`."""
    from . import runner
    return runner.on_recompute(kind, obj, info)


def register():
    """Make these the view providers of MesoPack's objects (done when this module is imported), and let a
    recompute in the GUI hand a re-pack to the runner (:func:`.runner.on_recompute`) instead of packing there."""
    _objects.register_view_provider(_objects.TYPE, ViewProviderMesostructure)
    _objects.register_view_provider(_objects.OUTPUT_TYPE, ViewProviderOutput)
    if hasattr(_objects, "register_gui_handler"):
        _objects.register_gui_handler(_on_recompute)
    if FreeCAD.GuiUp:  # a picked face of a class compound -> its aggregate (class, size, shape): .selection
        try:
            from . import selection
            selection.install()
        except Exception as e:  # noqa: BLE001 - never break the start-up
            FreeCAD.Console.PrintLog(f"MesoPack: no aggregate picker: {e}\n")
        try:  # Edit > Preferences > MesoPack, there before the workbench is first activated
            from . import preferences
            preferences.register()
        except Exception as e:  # noqa: BLE001
            FreeCAD.Console.PrintLog(f"MesoPack: no preference page: {e}\n")


register()
