"""3D view styling after a run: aggregates coloured by class, the matrix transparent.

:func:`style_mesostructure` is called by the Mesostructure's view provider (:mod:`.view_providers`) when a build
sets its outputs, and by the task panel and the commands after their runs; never by the document objects."""

import FreeCAD

from .qt import QtGui

__all__ = ["style_mesostructure", "class_colors", "CLASS_COLORS", "MATRIX_TRANSPARENCY"]

CLASS_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                "#bcbd22", "#17becf", "#393b79", "#ad494a", "#637939", "#843c39", "#7b4173", "#3182bd"]
MATRIX_COLOR = (0.80, 0.80, 0.78)
MATRIX_TRANSPARENCY = 85


def class_colors(classes):
    """{D_i: (r, g, b)} for the classes (descending diameters get the colours in order)."""
    out = {}
    for k, c in enumerate(sorted(classes, reverse=True)):
        q = QtGui.QColor(CLASS_COLORS[k % len(CLASS_COLORS)])
        out[float(c)] = (q.redF(), q.greenF(), q.blueF())
    return out


def _descendants(obj):
    seen, todo, out = {obj.Name}, list(getattr(obj, "Group", []) or []) + list(obj.OutList), []
    while todo:
        o = todo.pop(0)
        if o.Name in seen:
            continue
        seen.add(o.Name)
        out.append(o)
        todo += list(getattr(o, "Group", []) or [])
    return out


def _class_of(o):
    for prop in ("Sieve", "ClassDiameter", "Class", "Diameter"):
        v = getattr(o, prop, None)
        if v is None:
            continue
        try:
            return float(getattr(v, "Value", v))
        except (TypeError, ValueError):
            continue
    return None


def _role(o):
    role = str(getattr(o, "Role", "") or "").lower()
    if role:
        return role
    text = (o.Name + " " + o.Label).lower()
    for r in ("matrix", "aggregate", "box", "fem"):
        if r in text:
            return r
    return ""


def style_mesostructure(obj):
    """Colour the aggregates of ``obj`` by class, make the matrix transparent. Returns what was styled
    ({"classes": n objects coloured by class, "matrix": n matrix objects, "faces": n faces coloured})."""
    if not FreeCAD.GuiUp:
        return {}
    from freecad.mesopack.core import Mesostructure
    classes = []
    meso = None
    try:
        meso = Mesostructure.from_json(obj.Packing)
        classes = [float(c) for c in meso.classes()]
    except Exception:  # noqa: BLE001 - no packing yet
        pass
    try:
        classes = sorted(set(classes) | set(obj.Proxy.get_mix(obj)["grading"]["classes"]), reverse=True)
    except Exception:  # noqa: BLE001
        pass
    colors = class_colors(classes)
    done = {"classes": 0, "matrix": 0, "faces": 0}
    for o in _descendants(obj):
        vo = getattr(o, "ViewObject", None)
        if vo is None or not hasattr(vo, "ShapeColor"):
            continue
        role = _role(o)
        c = _class_of(o) if role in ("aggregate", "") else None
        if role == "fem":
            vo.Visibility = False  # the FEM compound repeats the matrix and the aggregates
            continue
        if c is not None and c > 0 and colors:
            best = min(colors, key=lambda x: abs(x - c))
            vo.ShapeColor = colors[best]
            vo.Transparency = 0
            done["classes"] += 1
        elif role == "matrix":
            vo.ShapeColor = MATRIX_COLOR
            vo.Transparency = MATRIX_TRANSPARENCY
            done["matrix"] += 1
        elif role == "aggregate" and meso is not None:
            done["faces"] += _colour_solids(o, meso, colors)
    # the object itself: a compound of the aggregates (one solid per inclusion, in the packing's order)
    vo = getattr(obj, "ViewObject", None)
    if done["classes"] == 0 and done["faces"] == 0 and vo is not None and meso is not None:
        done["faces"] += _colour_solids(obj, meso, colors)
    return done


def _colour_solids(o, meso, colors):
    """Per-face colours when ``o.Shape`` holds one solid per inclusion (matrix, if any, first or last)."""
    try:
        solids = o.Shape.Solids
    except Exception:  # noqa: BLE001
        return 0
    n = len(meso)
    if not colors or n == 0 or len(solids) not in (n, n + 1):
        return 0
    sieves = [float(s) for s in meso.sieve]
    if len(solids) == n + 1:
        vols = [s.Volume for s in solids]
        k = vols.index(max(vols))
        it = iter(sieves)
        labels = [None if i == k else next(it) for i in range(len(solids))]
    else:
        labels = sieves
    face_colors = []
    for s, c in zip(solids, labels):
        col = MATRIX_COLOR if c is None else colors[min(colors, key=lambda x: abs(x - c))]
        face_colors += [col] * len(s.Faces)
    if len(face_colors) != len(o.Shape.Faces):
        return 0
    o.ViewObject.DiffuseColor = face_colors
    return len(face_colors)


def fit_view(doc, isometric=True):
    """Show the whole result in the 3D view of ``doc`` (isometric, fit all)."""
    if not FreeCAD.GuiUp:
        return
    import FreeCADGui as Gui
    try:
        gdoc = Gui.getDocument(doc.Name)
        view = gdoc.ActiveView if gdoc is not None else None
        if view is None or not hasattr(view, "fitAll"):
            return
        if isometric:
            view.viewIsometric()
        view.fitAll()
    except Exception:  # noqa: BLE001 - a view that cannot fit (e.g. no 3D view): nothing to do
        pass
