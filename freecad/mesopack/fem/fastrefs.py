"""Reference resolution in FreeCAD's own FEM tools, in linear time.

FreeCAD's FEM workbench resolves every reference of a mesh group, a mesh region or a material
(``(object, ("Solid5", ...))``) by *searching the meshed shape for a sub-shape of the same geometry*
(``femtools.geomtools.find_element_in_shape``: vertex lists and centres of mass compared one candidate after
another), and it looks each reference up with ``geomtools.get_element``, which rebuilds the list of all solids
of the shape for every single reference. Both are linear per reference, so quadratic per group: for the 2,394
aggregates of the paper's Example 5.1, Gmsh never even started (more than 15 minutes), whether from the Gmsh
task panel's Apply or from ``GmshTools(mesh).create_mesh()``.

:func:`scoped` gives ``femtools.geomtools`` versions of both functions that give the same answers, for the time
FEM's ``GmshTools`` resolves the references of a *MesoPack* mesh object (:mod:`.patches`); FreeCAD's own functions
are back after it:

* ``get_element(part, "SolidN" | "FaceN" | "EdgeN" | "VertexN")`` takes the sub-shape from a list of the
  shape's sub-shapes that is built once per shape (keyed by the shape's hash, checked with ``isSame``);
* ``find_element_in_shape(shape, element)`` first looks ``element`` up in an index of the shape's sub-shapes by
  hash code and accepts a candidate only when it ``isSame`` (same topological entity, same location: then
  FreeCAD's geometric comparison would have found it too). Anything else goes to FreeCAD's own search,
  unchanged. (FreeCAD's code itself notes that ``isSame`` would do in this case.)

FreeCAD's functions stay reachable as ``fastrefs.ORIGINAL`` (filled at the first use) and :func:`originals`.
FreeCAD calls them through the module (``geomtools.find_element_in_shape(...)``), so replacing the module
attributes for the time of the call reaches every caller.
"""

from __future__ import annotations

from collections import OrderedDict

__all__ = ["scoped", "originals", "ORIGINAL", "subshapes", "clear_cache", "get_element", "find_element_in_shape"]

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
        return originals()[1](part, element)
    try:
        subs = subshapes(shape, _TYPES[kind])
    except Exception:  # noqa: BLE001 - never worse than FreeCAD's own lookup
        return originals()[1](part, element)
    if not 1 <= number <= len(subs):
        import FreeCAD
        FreeCAD.Console.PrintError(
            f"{getattr(part, 'Label', part)}: {element} does not exist in its shape (it has {len(subs)} "
            f"{_TYPES[kind].lower()}); the reference is stale\n")
        if kind == "Solid":
            return None  # what FreeCAD's own get_element returns
        return originals()[1](part, element)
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
    return originals()[0](aShape, anElement)


def scoped():
    """A context in which ``femtools.geomtools`` has the two functions here; FreeCAD's own are back after it
    (nested uses are fine). :mod:`.patches` runs FEM's ``GmshTools.update_mesh_data`` in it for MesoPack mesh
    objects only: nothing is replaced for anything else. (FreeCAD 1.1's task panel prepares the mesh in a worker
    thread: while it runs, other callers of the two functions get the same answers, found faster.)"""
    return _Scope()


_depth = [0]


class _Scope:
    def __enter__(self):
        from femtools import geomtools
        if _depth[0] == 0:
            ORIGINAL.setdefault("find_element_in_shape", geomtools.find_element_in_shape)
            ORIGINAL.setdefault("get_element", geomtools.get_element)
            geomtools.find_element_in_shape = find_element_in_shape
            geomtools.get_element = get_element
        _depth[0] += 1
        return self

    def __exit__(self, *exc):
        from femtools import geomtools
        _depth[0] -= 1
        if _depth[0] == 0:
            geomtools.find_element_in_shape = ORIGINAL["find_element_in_shape"]
            geomtools.get_element = ORIGINAL["get_element"]
        return False


def originals():
    """FreeCAD's own ``(find_element_in_shape, get_element)``."""
    from femtools import geomtools
    return (ORIGINAL.get("find_element_in_shape", geomtools.find_element_in_shape),
            ORIGINAL.get("get_element", geomtools.get_element))
