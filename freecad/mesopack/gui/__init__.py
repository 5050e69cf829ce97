"""MesoPack GUI: workbench commands, task panel, plots. Imported only when FreeCAD.GuiUp."""
