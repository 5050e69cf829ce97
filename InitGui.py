# MesoPack workbench (GUI start-up). No __file__ here: resources are found through the package module.
import FreeCADGui as Gui


class MesoPackWorkbench(Gui.Workbench):
    MenuText = "MesoPack"
    ToolTip = "Mesoscale models of concrete: packings of ellipsoidal aggregates, CAD solids and FEM meshes"

    def __init__(self):
        import os
        import freecad.mesopack as pkg
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(pkg.__file__))))
        self.__class__.Icon = os.path.join(root, "resources", "icons", "MesoPack.svg")

    def Initialize(self):
        from freecad.mesopack.gui import workbench
        workbench.initialize(self)

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(MesoPackWorkbench())

# The view providers of MesoPack's objects (freecad/mesopack/gui/view_providers.py) register with the object layer
# when imported: new objects get them, and saved documents find them (also documents that name them by their old
# module, freecad.mesopack.objects.mesostructure). Before any document is opened, so it is done here, not when the
# workbench is first activated. Light: FreeCAD and the object module, no Qt.
try:
    from freecad.mesopack.gui import view_providers as _mesopack_view_providers  # noqa: F401
except Exception as _e:  # noqa: BLE001 - never break FreeCAD's start-up
    import FreeCAD
    FreeCAD.Console.PrintWarning(f"MesoPack: view providers not registered: {_e}\n")
