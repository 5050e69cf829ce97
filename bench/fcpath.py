"""Put this checkout and FreeCAD (Debian's lib folder, its Fem/Part/Material Mod folders and its PySide shim)
on sys.path, so that the benchmarks run with Debian's /usr/bin/python3. Import it before FreeCAD."""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
for _lib in ("/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib"):
    if os.path.isdir(_lib) and _lib not in sys.path:
        sys.path.append(_lib)
        _base = os.path.dirname(_lib)
        for _sub in ("Ext", "Mod/Fem", "Mod/Part", "Mod/Material"):
            if os.path.isdir(os.path.join(_base, _sub)):
                sys.path.append(os.path.join(_base, _sub))
        break


def _private_home():
    """FreeCAD runs the Init.py of every workbench in the user's Mod folders when it is imported, and a MesoPack
    linked there (another checkout's ``make install``) would stand in for this one: the benchmarks run with a
    fresh HOME whose FreeCAD Mod folders link this checkout (as the app tests do; the freecadcmd processes they
    start inherit it). MESOPACK_KEEP_HOME=1 keeps the caller's HOME."""
    if os.environ.get("MESOPACK_KEEP_HOME") or "FreeCAD" in sys.modules or \
            os.path.basename(os.environ.get("HOME", "")).startswith("mesopack-bench-home."):
        return  # FreeCAD already running, or a benchmark's own process: its parent made the folder
    import importlib.util
    spec = importlib.util.spec_from_file_location("mesopack_private_home", os.path.join(ROOT, "tools",
                                                                                       "private_home.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.make(ROOT, "mesopack-bench-home.")

_private_home()
