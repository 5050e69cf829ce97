"""Every FreeCAD function that MesoPack replaces, in this one module.

A MesoPack mesh object is FreeCAD's own Gmsh mesh object (``ObjectsFem.makeMeshGmsh``) with MesoPack's properties
(:func:`.gmshpatch.is_mesopack_mesh`), so that the FEM workbench's Gmsh task panel, ``GmshTools(mesh).create_mesh()``
and macros mesh it as they mesh any other. FEM offers no extension point for what MesoPack must add to that path
(its ``GmshTools`` class is fixed in the task panel and in ``create_mesh``), so methods of FEM's ``GmshTools`` are
wrapped (:data:`PATCHES`). Each wrapper does MesoPack's work only when the mesh object is a MesoPack mesh object;
for every other mesh object it calls FreeCAD's own method with the same arguments and returns its result.

==========================  ====================================================================================
``GmshTools`` method        what the wrapper adds for a MesoPack mesh object, and why
==========================  ====================================================================================
``update_mesh_data``        references resolved by identity (:func:`.fastrefs.scoped`): FEM finds every reference
                            by a geometric search that is quadratic in the number of solids (Example 5.1's 2,394
                            aggregates: Gmsh had not started after 15 minutes)
``write_geo``               one Gmsh thread (the same mesh on every run), a curve-integration tolerance, opposite
                            box faces meshed alike, small cut faces sized, and a copy of the mesh as ``.msh``
                            (:func:`.gmshpatch.rewrite_geo`)
``run_gmsh_with_geo``       Gmsh run again without the periodic pairs when it could not mesh them; Gmsh's warnings
                            about curved elements with jac. < 0 taken out of what the task panel shows in red and
                            answered after the repair (:func:`.gmshpatch.split_jacobian_warnings`) (0.20 and 1.0's
                            ``create_mesh``; 1.1 runs Gmsh through ``compute``, where both are reported as they are)
``read_and_set_new_mesh``,  curved elements repaired, the mesh measured, an invalid mesh refused before it is set
``update_properties``       (:func:`.gmshpatch.wrap_read`)
==========================  ====================================================================================

Guards: a method is wrapped only on a FreeCAD series it was checked against and only when FreeCAD's method is, to
the letter, the one that was checked (:data:`CHECKED`: a fingerprint of its source); otherwise FreeCAD's own
method stays and one warning says so. The preference ``BaseApp/Preferences/Mod/MesoPack/WrapFemTools`` (MesoPack's
preference page, default on) turns every wrapper off: from the next start, or at once with :func:`uninstall`.
``tests/app/test_patches.py`` fails when the running FreeCAD's method is not one of the checked ones.

The wrappers are put in place when FEM imports ``femmesh.gmshtools`` (an import hook that MesoPack's ``Init.py``
installs; it imports nothing itself) or when MesoPack's FEM layer is imported, whichever comes first.
"""

from __future__ import annotations

import importlib.abc
import sys

__all__ = ["PATCHES", "CHECKED", "PARAMS", "PREFERENCE", "enabled", "series", "fingerprint", "install", "uninstall",
           "status", "install_import_hook", "original"]

PARAMS = "User parameter:BaseApp/Preferences/Mod/MesoPack"
PREFERENCE = "WrapFemTools"
MODULE = "femmesh.gmshtools"
CLASS = "GmshTools"

#: method -> {FreeCAD series: fingerprints of FreeCAD's method that the wrapper was checked against}
#: (``tools/fem_fingerprints.py`` prints them for the FreeCAD it runs in)
CHECKED = {
    "update_mesh_data": {"0.20": {"169fbde07bfef93c"}, "1.0": {"169fbde07bfef93c"}, "1.1": {"169fbde07bfef93c"}},
    "write_geo": {"0.20": {"b1a8011f847227aa"}, "1.0": {"e679c1ef6e407c6d"}, "1.1": {"64a84455955625d4"}},
    "run_gmsh_with_geo": {"0.20": {"34d3a4d63be68db7"}, "1.0": {"f2a7329d593323b4"}, "1.1": {"1d88825e99cac3ac"}},
    "read_and_set_new_mesh": {"0.20": {"ec85a1ec3a1aff47"}, "1.0": {"ec85a1ec3a1aff47"},
                              "1.1": {"ec85a1ec3a1aff47"}},
    "update_properties": {"1.0": {"39bf6144177ee3eb"}, "1.1": {"a69da1ca2d79178b"}},
}


def _wrap_update_mesh_data(orig):
    from .fastrefs import scoped
    from .gmshpatch import is_mesopack_mesh

    def update_mesh_data(self, *args, **kwargs):
        if not is_mesopack_mesh(getattr(self, "mesh_obj", None)):
            return orig(self, *args, **kwargs)
        with scoped():
            return orig(self, *args, **kwargs)
    return update_mesh_data


def _wrap_write_geo(orig):
    from .gmshpatch import is_mesopack_mesh, rewrite_geo

    def write_geo(self, *args, **kwargs):
        result = orig(self, *args, **kwargs)
        if is_mesopack_mesh(getattr(self, "mesh_obj", None)):
            rewrite_geo(self)
        return result
    return write_geo


def _wrap_run_gmsh_with_geo(orig):
    from .gmshpatch import is_mesopack_mesh, retry_without_periodic, split_jacobian_warnings

    def run_gmsh_with_geo(self, *args, **kwargs):
        err = orig(self, *args, **kwargs)
        mesh_obj = getattr(self, "mesh_obj", None)
        if is_mesopack_mesh(mesh_obj):
            again = retry_without_periodic(self, err, lambda: orig(self, *args, **kwargs))
            if again is not None:
                err = again
            if bool(getattr(mesh_obj, "MesoPackRepair", True)):
                # Gmsh's negative-Jacobian warnings are answered after the repair (read_and_set_new_mesh)
                err, self._mesopack_jacobian = split_jacobian_warnings(err)
        return err
    return run_gmsh_with_geo


def _wrap_read(orig):
    from .gmshpatch import wrap_read
    return wrap_read(orig)


#: method -> wrapper factory (original -> replacement)
PATCHES = {"update_mesh_data": _wrap_update_mesh_data, "write_geo": _wrap_write_geo,
           "run_gmsh_with_geo": _wrap_run_gmsh_with_geo, "read_and_set_new_mesh": _wrap_read,
           "update_properties": _wrap_read}

_ORIGINAL = {}   # method -> FreeCAD's function
_STATUS = {}     # method -> "wrapped" | reason it is not
_warned = set()


def series():
    """The running FreeCAD's series, "0.20", "1.0", "1.1", ..."""
    import FreeCAD
    v = FreeCAD.Version()
    return f"{int(v[0])}.{int(v[1])}"


def fingerprint(func):
    """The first 16 hex digits of the sha256 of a function's source (dedented)."""
    import hashlib
    import inspect
    import textwrap
    src = textwrap.dedent(inspect.getsource(func))
    return hashlib.sha256(src.encode()).hexdigest()[:16]


def enabled():
    """The preference (default on)."""
    import FreeCAD
    return bool(FreeCAD.ParamGet(PARAMS).GetBool(PREFERENCE, True))


def original(name):
    """FreeCAD's own ``GmshTools.<name>`` (also while it is wrapped), or None."""
    if name in _ORIGINAL:
        return _ORIGINAL[name]
    mod = sys.modules.get(MODULE)
    cls = getattr(mod, CLASS, None)
    return getattr(cls, name, None) if cls is not None else None


def _warn(text):
    if text not in _warned:
        _warned.add(text)
        import FreeCAD
        FreeCAD.Console.PrintWarning(f"MesoPack: {text}\n")


def install(module=None):
    """Wrap the methods of :data:`PATCHES` that pass the guards (idempotent); returns :func:`status`."""
    mod = module if module is not None else sys.modules.get(MODULE)
    if mod is None:
        try:
            import femmesh.gmshtools as mod
        except Exception:  # noqa: BLE001 - no FEM workbench: nothing to wrap
            return status()
    cls = getattr(mod, CLASS, None)
    if cls is None:
        return status()
    if not enabled():
        for name in PATCHES:
            _STATUS[name] = "off in the preferences"
        return status()
    ser = series()
    for name, factory in PATCHES.items():
        current = cls.__dict__.get(name)
        if current is None:
            _STATUS[name] = "FreeCAD has no such method"
            continue
        if getattr(current, "_mesopack_original", None) is not None:
            _STATUS[name] = "wrapped"  # already
            continue
        checked = CHECKED.get(name, {}).get(ser)
        if not checked:
            _STATUS[name] = f"not checked on FreeCAD {ser}"
            _warn(f"FEM's GmshTools.{name} is not wrapped on FreeCAD {ser} (checked on "
                  f"{', '.join(sorted(CHECKED.get(name, {}))) or 'none'}); meshing MesoPack analyses works without it")
            continue
        fp = fingerprint(current)
        if fp not in checked:
            _STATUS[name] = f"FreeCAD's method changed ({fp})"
            _warn(f"FEM's GmshTools.{name} is not the one MesoPack was checked against on FreeCAD {ser} "
                  f"(fingerprint {fp}): left as it is")
            continue
        wrapper = factory(current)
        wrapper.__name__ = name
        wrapper.__doc__ = current.__doc__
        wrapper._mesopack_original = current
        _ORIGINAL[name] = current
        setattr(cls, name, wrapper)
        _STATUS[name] = "wrapped"
    return status()


def uninstall():
    """Put FreeCAD's own methods back (all of them)."""
    mod = sys.modules.get(MODULE)
    cls = getattr(mod, CLASS, None)
    if cls is not None:
        for name, orig in _ORIGINAL.items():
            if getattr(cls.__dict__.get(name), "_mesopack_original", None) is orig:
                setattr(cls, name, orig)
    _ORIGINAL.clear()
    for name in PATCHES:
        _STATUS[name] = "not wrapped"
    return status()


def status():
    """{method: "wrapped" | why not} for every method of :data:`PATCHES` that was looked at."""
    return dict(_STATUS)


class _Hook(importlib.abc.MetaPathFinder):
    """Runs :func:`install` right after ``femmesh.gmshtools`` is imported."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != MODULE:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            try:
                spec = finder.find_spec(fullname, path, target)
            except Exception:  # noqa: BLE001
                spec = None
            if spec is not None and spec.loader is not None:
                spec.loader = _Loader(spec.loader)
                return spec
        return None


class _Loader(importlib.abc.Loader):
    def __init__(self, loader):
        self._loader = loader

    def create_module(self, spec):
        return self._loader.create_module(spec) if hasattr(self._loader, "create_module") else None

    def exec_module(self, module):
        self._loader.exec_module(module)
        try:
            install(module)
        except Exception as e:  # noqa: BLE001 - never break FreeCAD's import
            _warn(f"FEM's GmshTools not wrapped: {e}")


def install_import_hook():
    """Wrap now when ``femmesh.gmshtools`` is loaded, else as soon as it is imported (imports nothing itself:
    cheap enough for ``Init.py``). Nothing when the preference is off."""
    try:
        if not enabled():
            return False
    except Exception:  # noqa: BLE001
        return False
    if MODULE in sys.modules:
        install(sys.modules[MODULE])
    if not any(isinstance(f, _Hook) for f in sys.meta_path):
        sys.meta_path.insert(0, _Hook())
    return True
