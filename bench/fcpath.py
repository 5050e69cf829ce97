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

# FreeCAD runs the Init.py of every installed workbench when it is imported, and a MesoPack linked into a Mod folder
# would then stand in for this checkout: the benchmarks measure this checkout, whatever is installed.
import FreeCAD  # noqa: E402,F401
import freecad  # noqa: E402

_here = os.path.join(ROOT, "freecad")
if _here in list(freecad.__path__):
    freecad.__path__.remove(_here)
freecad.__path__.insert(0, _here)
for _m in [m for m in sys.modules if m == "freecad.mesopack" or m.startswith("freecad.mesopack.")]:
    if not os.path.realpath(getattr(sys.modules[_m], "__file__", "") or "").startswith(os.path.realpath(_here)):
        del sys.modules[_m]
