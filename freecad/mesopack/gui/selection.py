"""Picking one aggregate in the 3D view: which inclusion a picked face belongs to, its class, size and shape.

A click on an aggregate selects one face (``FaceN``) of its class compound (``<Name>_D<d>``, one compound per
class). :class:`AggregatePicker`, a selection observer installed by :func:`install` (``view_providers.register``
does at start-up), maps that face to the aggregate solid it bounds and to its inclusion in the packing, selects
the other faces of that aggregate too (the whole aggregate is highlighted), and shows its class, size (mm) and
shape ratios in the status bar and the Report view. :func:`aggregate_at` is the mapping, usable from the console::

    from freecad.mesopack.gui import selection
    selection.aggregate_at(obj, "Face17")   # {"index": ..., "sieve": ..., "size": (2a, 2b, 2c), ...}
"""

import FreeCAD

__all__ = ["aggregate_at", "describe", "AggregatePicker", "install", "uninstall", "LAST"]

#: the last aggregate picked (dict of :func:`aggregate_at`), for tests and the console
LAST = {}

_MESO_CACHE = {}
_FACES_CACHE = {}


def _face_index(sub):
    s = str(sub or "")
    if s.startswith("Face") and s[4:].isdigit():
        return int(s[4:])
    return None


def _packing(meso_obj):
    """The stored packing of a Mesostructure (parsed once per packing)."""
    from ..objects.mesostructure import packing_id
    key = (meso_obj.Document.Name, meso_obj.Name, packing_id(meso_obj))
    m = _MESO_CACHE.get(key)
    if m is None:
        m = meso_obj.Proxy.mesostructure(meso_obj)
        _MESO_CACHE.clear()
        _MESO_CACHE[key] = m
    return m


def _face_starts(output):
    """Cumulative face counts of the solids of a class compound: solid k has the faces starts[k]+1..starts[k+1]."""
    shape = output.Shape
    key = (output.Document.Name, output.Name, getattr(output, "PackingId", ""), shape.countElement("Face"))
    starts = _FACES_CACHE.get(key)
    if starts is None:
        starts = [0]
        for s in shape.Solids:
            starts.append(starts[-1] + s.countElement("Face"))
        _FACES_CACHE[key] = starts
    return starts


def aggregate_at(output, sub):
    """The aggregate of class compound ``output`` that face ``sub`` ("FaceN") bounds, or None.

    Returns {"output": name, "solid": k (0-based within the compound), "faces": ["FaceM", ...] (its faces),
    "index": inclusion index in the packing, "count": inclusions in the packing, "sieve": D_i (mm),
    "semi_axes": (a, b, c) (mm, a >= b >= c), "size": (2a, 2b, 2c), "ratios": (a / c, b / c, 1.0) (L : I : E),
    "center": (x, y, z), "trimmed": bool (cut by the box)}."""
    from ..core.locate import locate
    from ..geometry import sub_shapes
    from ..objects.mesostructure import source_of
    if getattr(output, "Role", "") != "aggregate":
        return None
    j = _face_index(sub)
    shape = output.Shape
    if j is None or shape.isNull() or not 1 <= j <= shape.countElement("Face"):
        return None
    meso_obj = source_of(output)
    if meso_obj is None:
        return None
    meso = _packing(meso_obj)
    if meso is None or len(meso) == 0:
        return None
    starts = _face_starts(output)
    import bisect
    k = bisect.bisect_left(starts, j) - 1
    solids = shape.Solids
    face = sub_shapes(shape, "Face", [j])[0]
    if not 0 <= k < len(solids) or not face.isSame(sub_shapes(solids[k], "Face", [j - starts[k]])[0]):
        # (face order of the compound not solid by solid: search)
        k = next((n for n, s in enumerate(solids) if any(face.isSame(f) for f in s.Faces)), -1)
        if k < 0:
            return None
    solid = solids[k]
    c = solid.CenterOfMass  # inside the (convex) aggregate, also when it is trimmed by the box
    index, rho = locate(meso, [(c.x, c.y, c.z)])
    i = int(index[0])
    if i < 0 or not rho[0] < 1.0:
        return None
    a, b, cc = (float(x) for x in meso.semi_axes[i])
    trimmed = abs(solid.Volume - 4.0 / 3.0 * 3.141592653589793 * a * b * cc) > 1e-6 * solid.Volume
    return {"output": output.Name, "solid": k, "faces": [f"Face{n}" for n in range(starts[k] + 1, starts[k + 1] + 1)],
            "index": i, "count": len(meso), "sieve": float(meso.sieve[i]), "semi_axes": (a, b, cc),
            "size": (2 * a, 2 * b, 2 * cc), "ratios": (a / cc, b / cc, 1.0),
            "center": tuple(float(x) for x in meso.centers[i]), "trimmed": bool(trimmed)}


def describe(info, label=""):
    """One line for the status bar and the Report view."""
    from .qt import translate
    L, I, _E = info["ratios"]
    x, y, z = info["center"]
    text = translate("{label}aggregate {n} of {count}: class D = {d:g} mm, size {sa:.2f} x {sb:.2f} x {sc:.2f} mm, "
                     "shape L : I : E = {L:.2f} : {I:.2f} : 1, centre ({x:.1f}, {y:.1f}, {z:.1f}) mm{trim}")
    return text.format(label=f"{label}: " if label else "", n=info["index"] + 1, count=info["count"],
                       d=info["sieve"], sa=info["size"][0], sb=info["size"][1], sc=info["size"][2], L=L, I=I,
                       x=x, y=y, z=z, trim=translate(" (trimmed by the box)") if info["trimmed"] else "")


class AggregatePicker:
    """Selection observer: a face of a class compound picked -> the whole aggregate selected and described."""

    def __init__(self):
        self._busy = False
        # the faces this observer selected itself (the rest of a picked aggregate): FreeCAD delivers their
        # notifications during its call or, from an observer's callback, after it returns (its queue): either way
        # they are echoes of the pick, not picks (it was said once per face)
        self._echo = set()

    def clearSelection(self, doc):  # noqa: N802 - FreeCAD API
        self._echo.clear()

    def addSelection(self, doc, obj, sub, pnt):  # noqa: N802 - FreeCAD API
        if self._busy or not sub:
            return
        if (doc, obj, sub) in self._echo:
            self._echo.discard((doc, obj, sub))
            return
        try:
            o = FreeCAD.getDocument(doc).getObject(obj)
        except Exception:  # noqa: BLE001
            return
        if o is None or getattr(o, "Role", "") != "aggregate":
            return
        try:
            info = aggregate_at(o, sub)
        except Exception as e:  # noqa: BLE001 - a selection must never raise
            FreeCAD.Console.PrintLog(f"MesoPack: no aggregate for {obj}.{sub}: {e}\n")
            return
        if info is None:
            return
        LAST.clear()
        LAST.update(info)
        text = describe(info, o.Label)
        FreeCAD.Console.PrintMessage(f"MesoPack: {text}\n")
        import FreeCADGui as Gui
        try:
            Gui.getMainWindow().statusBar().showMessage(text, 15000)
        except Exception:  # noqa: BLE001
            pass
        # the other faces of the same aggregate: the whole aggregate is highlighted
        rest = [f for f in info["faces"] if f != sub]
        self._echo = {(doc, obj, f) for f in rest}
        if rest:
            self._busy = True
            try:
                Gui.Selection.addSelection(doc, obj, rest)
            except Exception:  # noqa: BLE001 - (older FreeCAD: one face at a time)
                for f in rest:
                    try:
                        Gui.Selection.addSelection(doc, obj, f)
                    except Exception:  # noqa: BLE001
                        break
            finally:
                self._busy = False


_INSTALLED = []


def install():
    """Install the observer once (at start-up, by ``view_providers.register``)."""
    if _INSTALLED or not FreeCAD.GuiUp:
        return _INSTALLED[0] if _INSTALLED else None
    import FreeCADGui as Gui
    obs = AggregatePicker()
    Gui.Selection.addObserver(obs)
    _INSTALLED.append(obs)
    return obs


def uninstall():
    import FreeCADGui as Gui
    while _INSTALLED:
        try:
            Gui.Selection.removeObserver(_INSTALLED.pop())
        except Exception:  # noqa: BLE001
            pass
