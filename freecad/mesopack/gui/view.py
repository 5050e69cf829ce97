"""3D view styling after a run: aggregates coloured by class, the matrix transparent, a display that scales.

:func:`style_mesostructure` is called by the Mesostructure's view provider (:mod:`.view_providers`) when a build
sets its outputs, and by the task panel and the commands after their runs; never by the document objects.

What it sets, so that Example 5.1 (2,394 aggregates) stays interactive (``bench/bench_gui.py``):

* aggregates: their class colour, ``DisplayMode`` "Shaded" (no edges: the eight patches of every ellipsoid
  would draw twelve seam edges each), and a tessellation scaled to the class: ``Deviation`` such that the chord
  error is :data:`AGGREGATE_DEFLECTION` of the class radius D_i / 2 (FreeCAD's deflection is ``Deviation`` % of
  the sum of the object's bounding-box edges / 3, i.e. relative to the whole class compound, not to one
  aggregate), ``AngularDeflection`` :data:`AGGREGATE_ANGLE`;
* the matrix: transparent, "Shaded", not selectable (a click goes through it to the aggregate under the cursor)
  and tessellated as coarsely as FreeCAD allows (its voids coincide with the aggregates' surfaces; their chords
  lie inside the aggregates and are hidden by them).
"""

import FreeCAD

from .qt import QtGui

__all__ = ["style_mesostructure", "display_output", "deviation_for", "disc_icon", "legend", "legend_text",
           "class_colors", "CLASS_COLORS", "MATRIX_TRANSPARENCY"]

CLASS_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                "#bcbd22", "#17becf", "#393b79", "#ad494a", "#637939", "#843c39", "#7b4173", "#3182bd"]
MATRIX_COLOR = (0.80, 0.80, 0.78)
MATRIX_TRANSPARENCY = 85
#: chord error of an aggregate's tessellation, relative to its class radius D_i / 2
AGGREGATE_DEFLECTION = 0.07
#: angular deflection of the aggregates' tessellation, degrees (FreeCAD's default: 28.5)
AGGREGATE_ANGLE = 60.0
#: the matrix: FreeCAD's coarsest tessellation (Deviation at most 100 %, AngularDeflection at most 180 degrees)
MATRIX_DEVIATION = 100.0
MATRIX_ANGLE = 90.0


def class_colors(classes):
    """{D_i: (r, g, b)} for the classes (descending diameters get the colours in order): the palette of the
    preferences (Edit > Preferences > MesoPack, :func:`.preferences.defaults`), else :data:`CLASS_COLORS`."""
    try:
        from .preferences import class_colors as _palette
        palette = _palette() or CLASS_COLORS
    except Exception:  # noqa: BLE001 - never lose the colours over a preference
        palette = CLASS_COLORS
    out = {}
    for k, c in enumerate(sorted(classes, reverse=True)):
        q = QtGui.QColor(palette[k % len(palette)])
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
            display_output(o, radius=0.5 * c)
            done["classes"] += 1
        elif role == "matrix":
            vo.ShapeColor = MATRIX_COLOR
            vo.Transparency = MATRIX_TRANSPARENCY
            display_output(o)
            done["matrix"] += 1
        elif role == "aggregate" and meso is not None:
            done["faces"] += _colour_solids(o, meso, colors)
    # the object itself: a compound of the aggregates (one solid per inclusion, in the packing's order)
    vo = getattr(obj, "ViewObject", None)
    if done["classes"] == 0 and done["faces"] == 0 and vo is not None and meso is not None:
        done["faces"] += _colour_solids(obj, meso, colors)
    if done["classes"] and meso is not None:
        FreeCAD.Console.PrintMessage(f"MesoPack: {legend_text(obj.Label, meso, colors)}\n")
    return done


def legend(meso, colors=None):
    """The colour legend of a packing: [(D_i, "#rrggbb", count)] by descending class."""
    import numpy as np
    classes = sorted({float(c) for c in meso.sieve}, reverse=True)
    colors = class_colors(classes) if colors is None else colors
    out = []
    for d in classes:
        best = min(colors, key=lambda x: abs(x - d))
        r, g, b = [int(round(255 * x)) for x in colors[best]]
        out.append((d, f"#{r:02x}{g:02x}{b:02x}", int(np.count_nonzero(np.asarray(meso.sieve, float) == d))))
    return out


def legend_text(label, meso, colors=None):
    """One line: the colour of each class and its count (printed in the Report view after a build)."""
    from .qt import translate
    items = ", ".join(f"D={d:g} mm {hexc} ({n})" for d, hexc, n in legend(meso, colors))
    return translate("{label}: colours by class: {items}").format(label=label, items=items)


def _set(vo, prop, value):
    """Set a view property if it exists and differs (each change of Deviation re-tessellates the shape)."""
    if prop not in vo.PropertiesList:
        return False
    try:
        old = getattr(vo, prop)
        old = getattr(old, "Value", old)
        if isinstance(value, float) and isinstance(old, (int, float)) and \
                abs(float(old) - value) <= 1e-9 * max(1.0, abs(value)):
            return False
        if old == value:
            return False
        setattr(vo, prop, value)
        return True
    except Exception as e:  # noqa: BLE001 - a display setting must never break a run
        FreeCAD.Console.PrintLog(f"MesoPack: {prop} not set: {e}\n")
        return False


def deviation_for(shape, radius, ratio=None):
    """FreeCAD's ``Deviation`` (%) that gives ``shape`` a chord error of ``ratio`` x ``radius`` (mm): FreeCAD
    tessellates with deflection = Deviation x (sum of the bounding-box edges) / 300. Clamped to its range."""
    ratio = AGGREGATE_DEFLECTION if ratio is None else ratio
    try:
        bb = shape.BoundBox
        span = bb.XLength + bb.YLength + bb.ZLength
    except Exception:  # noqa: BLE001
        return None
    return _deviation(span, radius, ratio)


def _deviation(span, radius, ratio=AGGREGATE_DEFLECTION):
    """Deviation (%) for a chord error of ``ratio`` x ``radius`` on a shape whose bounding-box edges sum to
    ``span`` (FreeCAD: deflection = Deviation x span / 300), clamped to FreeCAD's range; None without a size."""
    if not span > 0 or not radius > 0:
        return None
    return float(min(100.0, max(0.001, 300.0 * ratio * radius / span)))


def display_output(o, radius=None):
    """The display of an output that keeps a large structure interactive (see the module's docstring): the
    matrix "Shaded", not selectable, coarse; a class of aggregates (``radius``: D_i / 2, default from its
    ``Sieve``) "Shaded" with a tessellation scaled to its size. Only what differs is set."""
    vo = getattr(o, "ViewObject", None)
    if vo is None:
        return
    role = _role(o)
    if role == "matrix":
        _set(vo, "DisplayMode", "Shaded")
        _set(vo, "Selectable", False)
        _set(vo, "AngularDeflection", MATRIX_ANGLE)
        _set(vo, "Deviation", MATRIX_DEVIATION)
    elif role == "aggregate":
        if radius is None:
            c = _class_of(o)
            radius = 0.5 * c if c else None
        _set(vo, "DisplayMode", "Shaded")
        _set(vo, "AngularDeflection", AGGREGATE_ANGLE)
        shape = getattr(o, "Shape", None)
        if not radius:
            return
        if shape is not None and not shape.isNull():
            dev = deviation_for(shape, radius)
        else:  # not built yet: from the specimen (the class compound spans about the box), so that its first
            dev = _deviation_from_specimen(o, radius)  # tessellation is already the right one
        if dev is None:
            return
        # every change of Deviation tessellates the whole compound again (~0.1-1 s): only when off by 2x
        old = float(getattr(vo, "Deviation", 0.0) or 0.0)
        if not old > 0 or not 0.5 <= old / dev <= 2.0:
            _set(vo, "Deviation", dev)


def _deviation_from_specimen(o, radius):
    """Deviation for a class compound not built yet, from the size of its Mesostructure's specimen (found by the
    output's name ``<Name>_D<d>``: the output is not in its Group yet when its view provider is made)."""
    doc = getattr(o, "Document", None)
    name = str(getattr(o, "Name", ""))
    if doc is None or "_" not in name:
        return None
    src = doc.getObject(name.rsplit("_", 1)[0])
    if src is None or not all(hasattr(src, p) for p in ("Length", "Width", "Height")):
        return None
    span = sum(float(getattr(getattr(src, p), "Value", getattr(src, p))) for p in ("Length", "Width", "Height"))
    return _deviation(span, radius)


def disc_icon(color, size=16):
    """An XPM icon (text) of a disc of ``color`` ((r, g, b) in [0, 1]): the tree's legend of a class."""
    r, g, b = [max(0, min(255, int(round(255 * float(x))))) for x in tuple(color)[:3]]
    rows = []
    c = (size - 1) / 2.0
    for y in range(size):
        rows.append("".join("x" if (x - c) ** 2 + (y - c) ** 2 <= (c - 0.5) ** 2 else
                            ("o" if (x - c) ** 2 + (y - c) ** 2 <= (c + 0.3) ** 2 else ".") for x in range(size)))
    head = [f"{size} {size} 3 1", ". c None", "o c #404040", f"x c #{r:02x}{g:02x}{b:02x}"]
    return "/* XPM */\nstatic char *disc[] = {\n" + ",\n".join(f'"{t}"' for t in head + rows) + "};\n"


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
        face_colors += [col] * s.countElement("Face")
    if len(face_colors) != o.Shape.countElement("Face"):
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
