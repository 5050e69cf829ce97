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
    def __init__(self, vobj=None):
        super().__init__(vobj)
        if vobj is not None and getattr(vobj.Object, "Role", "") == "fem":
            try:
                vobj.Visibility = False  # the FEM compound coincides with the matrix and the aggregates
            except Exception:  # noqa: BLE001
                pass

    def getIcon(self):  # noqa: N802
        return ""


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


register()
