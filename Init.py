# MesoPack: FreeCAD imports this at start-up (no __file__ here). Everything lives in the freecad.mesopack package.
# One thing is done at start-up: when the FEM workbench imports its Gmsh tools, MesoPack's wrappers for MesoPack
# mesh objects are put in place (freecad/mesopack/fem/patches.py: every FreeCAD function MesoPack replaces, each
# guarded by the FreeCAD version it was checked on; off with the preference Mod/MesoPack/WrapFemTools). An
# import hook: it imports nothing now.
try:
    from freecad.mesopack.fem import patches as _mesopack_patches
    _mesopack_patches.install_import_hook()
except Exception as _e:  # noqa: BLE001 - never break FreeCAD's start-up
    import FreeCAD
    FreeCAD.Console.PrintWarning(f"MesoPack: FEM wrappers not installed: {_e}\n")
