"""MesoPack: mesoscale packings of ellipsoidal inclusions for FreeCAD.

Kept trivial on purpose: FreeCAD imports this package at every start-up. It holds the version and the addon's
folder, which every layer may read.
"""

import os

__version__ = "0.2.0"

#: the addon's top folder (the checkout or the Mod folder entry: holds ``freecad/``, ``resources/``, ``examples/``)
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
