"""Reference resolution in FreeCAD's own FEM tools, in linear time.

FreeCAD's FEM workbench resolves every reference of a mesh group, a mesh region or a material
(``(object, ("Solid5", ...))``) by *searching the meshed shape for a sub-shape of the same geometry*
(``femtools.geomtools.find_element_in_shape``: vertex lists and centres of mass compared one candidate after
another), and it looks each reference up with ``geomtools.get_element``, which rebuilds the list of all solids
of the shape for every single reference. Both are linear per reference, so quadratic per group: for the 2,394
aggregates of the paper's Example 5.1, Gmsh never even started (more than 15 minutes), whether from the Gmsh
task panel's Apply or from ``GmshTools(mesh).create_mesh()``.

:func:`install` replaces both functions in ``femtools.geomtools`` by versions that give the same answers:

* ``get_element(part, "SolidN" | "FaceN" | "EdgeN" | "VertexN")`` takes the sub-shape from a list of the
  shape's sub-shapes that is built once per shape (keyed by the shape's hash, checked with ``isSame``);
* ``find_element_in_shape(shape, element)`` first looks ``element`` up in an index of the shape's sub-shapes by
  hash code and accepts a candidate only when it ``isSame`` (same topological entity, same location: then
  FreeCAD's geometric comparison would have found it too). Anything else goes to FreeCAD's own search,
  unchanged. (FreeCAD's code itself notes that ``isSame`` would do in this case.)

The original functions stay reachable as ``fastrefs.ORIGINAL``. FreeCAD calls these functions through the
module (``geomtools.find_element_in_shape(...)``), so replacing the module attributes reaches every caller.
``install`` is called when ``freecad.mesopack.fem`` is imported and, through :func:`install_import_hook`, from
MesoPack's ``Init.py`` as soon as anything imports ``femtools.geomtools`` (so the FEM workbench's own
commands are fast in a session that never imported MesoPack's FEM layer). It is idempotent and never raises:
if FreeCAD's functions are not as expected, nothing is replaced.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from collections import OrderedDict

__all__ = ["install", "install_import_hook", "installed", "ORIGINAL", "subshapes", "clear_cache"]

ORIGINAL = {}
_TYPES = {"Solid": "Solids", "Face": "Faces", "Edge": "Edges", "Vertex": "Vertexes"}
_CACHE_SIZE = 8
_cache = OrderedDict()  # (hash, attr) -> (shape, [sub-shapes], {hash: [index]} or None)


def clear_cache():
    _cache.clear()


def _entry(shape, attr):
    key = (shape.hashCode(), attr)
    hit = _cache.get(key)
    if hit is not None and hit[0].isSame(shape):
        _cache.move_to_end(key)
        return hit
    subs = list(getattr(shape, attr))
    hit = [shape, subs, None]
    _cache[key] = hit
    while len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return hit


def subshapes(shape, attr):
    """``shape.<attr>`` (``Solids``, ``Faces``, ``Edges``, ``Vertexes``), built once per shape."""
    return _entry(shape, attr)[1]


def _split(element):
    for prefix in _TYPES:
        if element.startswith(prefix) and element[len(prefix):].isdigit():
            return prefix, int(element[len(prefix):])
    return None, None


def get_element(part, element):
    """``geomtools.get_element`` with the sub-shape list built once per shape (same result, same messages)."""
    kind, number = _split(str(element))
    shape = getattr(part, "Shape", None)
    if kind is None or shape is None or shape.isNull():
        return ORIGINAL["get_element"](part, element)
    try:
        subs = subshapes(shape, _TYPES[kind])
    except Exception:  # noqa: BLE001 - never worse than FreeCAD's own lookup
        return ORIGINAL["get_element"](part, element)
    if not 1 <= number <= len(subs):
        import FreeCAD
        FreeCAD.Console.PrintError(
            f"{getattr(part, 'Label', part)}: {element} does not exist in its shape (it has {len(subs)} "
            f"{_TYPES[kind].lower()}); the reference is stale\n")
        if kind == "Solid":
            return None  # what FreeCAD's own get_element returns
        return ORIGINAL["get_element"](part, element)
    return subs[number - 1]


def find_element_in_shape(aShape, anElement):
    """``geomtools.find_element_in_shape``: the same sub-shape by identity first, then FreeCAD's search."""
    try:
        kind = anElement.ShapeType
        attr = _TYPES.get(kind)
        if attr is not None and not aShape.isNull():
            hit = _entry(aShape, attr)
            if hit[2] is None:
                index = {}
                for k, s in enumerate(hit[1]):
                    index.setdefault(s.hashCode(), []).append(k)
                hit[2] = index
            for k in hit[2].get(anElement.hashCode(), ()):
                if hit[1][k].isSame(anElement):
                    return kind + str(k + 1)
    except Exception:  # noqa: BLE001 - never worse than FreeCAD's own search
        pass
    return ORIGINAL["find_element_in_shape"](aShape, anElement)


def installed():
    mod = sys.modules.get("femtools.geomtools")
    return mod is not None and getattr(mod, "find_element_in_shape", None) is find_element_in_shape


def install():
    """Replace the two functions in ``femtools.geomtools`` (idempotent). Returns True when they are in place."""
    try:
        from femtools import geomtools
        from femmesh import gmshtools
    except Exception:  # noqa: BLE001 - no FEM workbench: nothing to speed up
        return False
    return _patch(geomtools) and _patch_gmshtools(gmshtools)


def _patch(geomtools):
    if getattr(geomtools, "find_element_in_shape", None) is find_element_in_shape:
        return True
    if not (callable(getattr(geomtools, "find_element_in_shape", None))
            and callable(getattr(geomtools, "get_element", None))):
        return False
    ORIGINAL.setdefault("find_element_in_shape", geomtools.find_element_in_shape)
    ORIGINAL.setdefault("get_element", geomtools.get_element)
    geomtools.find_element_in_shape = find_element_in_shape
    geomtools.get_element = get_element
    return True


def _patch_gmshtools(module):
    from .gmshpatch import patch
    return patch(module)


#: modules patched on import: name -> patch function (module) -> bool
PATCHES = {"femtools.geomtools": _patch, "femmesh.gmshtools": _patch_gmshtools}


class _Hook(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Patches FreeCAD's FEM modules (:data:`PATCHES`) right after the FEM workbench imports them."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in PATCHES:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            try:
                spec = finder.find_spec(fullname, path, target)
            except Exception:  # noqa: BLE001
                spec = None
            if spec is not None and spec.loader is not None:
                spec.loader = _Loader(spec.loader, PATCHES[fullname])
                return spec
        return None


class _Loader(importlib.abc.Loader):
    def __init__(self, loader, patcher):
        self._loader, self._patcher = loader, patcher

    def create_module(self, spec):
        return self._loader.create_module(spec) if hasattr(self._loader, "create_module") else None

    def exec_module(self, module):
        self._loader.exec_module(module)
        try:
            self._patcher(module)
        except Exception:  # noqa: BLE001 - never break FreeCAD's import
            pass


def install_import_hook():
    """Patch FreeCAD's FEM modules now where they are loaded, else as soon as they are imported (imports
    nothing itself: cheap enough for ``Init.py``)."""
    for name, patcher in PATCHES.items():
        if name in sys.modules:
            try:
                patcher(sys.modules[name])
            except Exception:  # noqa: BLE001
                pass
    if not any(isinstance(f, _Hook) for f in sys.meta_path):
        sys.meta_path.insert(0, _Hook())
    return True
