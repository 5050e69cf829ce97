# MesoPack: FreeCAD imports this at start-up (no __file__ here). Everything lives in the freecad.mesopack package.
# One thing is done at start-up: FreeCAD's FEM tools get linear-time reference resolution as soon as they are
# imported (an import hook; it imports nothing now), so that FEM's own commands work on large MesoPack analyses.
try:
    from freecad.mesopack.fem import fastrefs as _mesopack_fastrefs
    _mesopack_fastrefs.install_import_hook()
except Exception as _e:  # noqa: BLE001 - never break FreeCAD's start-up
    import FreeCAD
    FreeCAD.Console.PrintWarning(f"MesoPack: FEM speed-ups not installed: {_e}\n")
