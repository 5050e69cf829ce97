#!/usr/bin/env python3
"""Print the fingerprints of FEM's GmshTools methods that MesoPack wraps, for the FreeCAD this runs in, in the form
of ``freecad/mesopack/fem/patches.py``'s CHECKED (run after checking a new FreeCAD release against the wrappers):

    freecadcmd tools/fem_fingerprints.py          (or: tools/fc1run.sh ROOT freecadcmd tools/fem_fingerprints.py)
"""
import os

import freecad  # (FreeCAD's own namespace package: this checkout's freecad/ joins it)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
freecad.__path__.append(os.path.join(ROOT, "freecad"))

from femmesh import gmshtools  # noqa: E402

from freecad.mesopack.fem import patches  # noqa: E402

cls = gmshtools.GmshTools
print(f"FreeCAD {patches.series()}:")
for name in patches.PATCHES:
    f = cls.__dict__.get(name)
    f = getattr(f, "_mesopack_original", f)
    print(f"    {name!r}: {patches.fingerprint(f) if f is not None else None!r},")
