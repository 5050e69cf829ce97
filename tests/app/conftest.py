"""App tests (FreeCAD without GUI) run by /usr/bin/python3: put FreeCAD's lib folder, its Mod folders that the
tests use (Fem, Part, Material) and this checkout on sys.path.

The tests run with a private user folder (HOME, before FreeCAD is imported; the fresh ``freecadcmd`` processes
of ``fc_run`` inherit it) whose FreeCAD Mod folders link *this* checkout: what another checkout's ``make install``
did to the user's own Mod folder does not reach them, and nothing they do reaches the user's settings."""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HERE = os.path.dirname(os.path.abspath(__file__))
FC_LIBS = [p for p in (os.environ.get("FREECAD_LIB"), "/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib",
                       "/usr/local/lib/freecad/lib") if p and os.path.isdir(p)]


def _private_home(root):
    """A fresh HOME with this checkout linked into FreeCAD's user Mod folders (0.20: ~/.FreeCAD/Mod, 1.x:
    ~/.local/share/FreeCAD/Mod); removed at exit. MESOPACK_KEEP_HOME=1 keeps the caller's HOME."""
    if os.environ.get("MESOPACK_KEEP_HOME"):
        return None
    import importlib.util
    spec = importlib.util.spec_from_file_location("mesopack_private_home", os.path.join(root, "tools",
                                                                                       "private_home.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.make(root, "mesopack-app-home.")


PRIVATE_HOME = _private_home(ROOT)
for p in FC_LIBS[:1]:
    if p not in sys.path:
        sys.path.append(p)
        mod = os.path.join(os.path.dirname(p), "Mod")
        ext = os.path.join(os.path.dirname(p), "Ext")  # FreeCAD's PySide shim (FEM's ccxtools imports it)
        if os.path.isdir(ext) and ext not in sys.path:
            sys.path.append(ext)
        for name in ("Fem", "Part", "Material"):
            d = os.path.join(mod, name)
            if os.path.isdir(d) and d not in sys.path:
                sys.path.append(d)
for p in (ROOT, HERE):
    if p not in sys.path:
        sys.path.insert(0, p)

import FreeCAD  # noqa: E402  (fails loudly when FreeCAD is missing)


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("MesoPackTest")
    yield d
    FreeCAD.closeDocument(d.Name)


@pytest.fixture(scope="session")
def examples():
    return os.path.join(ROOT, "examples")


@pytest.fixture(scope="session")
def fc_run():
    """Run a script under a fresh freecadcmd through tests/fc_run.py: returns the CompletedProcess."""
    import subprocess

    def run(script, *args, env=None, timeout=900):
        e = dict(os.environ)
        e.update(env or {})
        return subprocess.run([sys.executable, os.path.join(ROOT, "tests", "fc_run.py"), script, *map(str, args)],
                              capture_output=True, text=True, env=e, timeout=timeout)
    return run


@pytest.fixture
def built(doc, tmp_path):
    """A Mesostructure built from 8 ellipsoids on a jittered lattice in a 100 mm cube: (object, packing)."""
    from lattice import lattice

    from freecad.mesopack import api
    m = lattice(2, seed=5)
    p = tmp_path / "lat.json"
    m.save(str(p))
    return api.build(doc, str(p)), m
