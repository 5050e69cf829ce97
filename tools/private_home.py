"""A fresh HOME whose FreeCAD user Mod folders (0.20: ~/.FreeCAD/Mod, 1.x: ~/.local/share/FreeCAD/Mod) link a
checkout, removed at exit: the app tests and the benchmarks use it so that they run this checkout, whatever
MesoPack another ``make install`` linked into the user's own folders (FreeCAD runs every Mod's Init.py)."""

import atexit
import os
import shutil
import tempfile


def make(root, prefix):
    """Make the folder (``prefix`` + a random suffix), point HOME at it, drop the XDG overrides; returns it."""
    home = tempfile.mkdtemp(prefix=prefix)
    for d in (".local/share/FreeCAD/Mod", ".FreeCAD/Mod"):
        os.makedirs(os.path.join(home, d))
        os.symlink(root, os.path.join(home, d, "MesoPack"))
    os.makedirs(os.path.join(home, ".config", "FreeCAD"))
    os.environ["HOME"] = home
    for v in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME"):
        os.environ.pop(v, None)
    atexit.register(shutil.rmtree, home, True)
    return home
