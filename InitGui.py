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
