# MesoPack: FreeCAD imports this at start-up (no __file__ here). Everything lives in the freecad.mesopack package;
# nothing is needed at application start beyond making the package importable, which FreeCAD's Mod folder does.
