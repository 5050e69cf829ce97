"""MesoPack: mesoscale packings of ellipsoidal inclusions for FreeCAD.

Kept trivial on purpose: FreeCAD imports this package at every start-up.
"""

__version__ = "0.2.0"
