"""Mesh-size settings of a MesoPack Gmsh mesh object, and the element count they give.

The settings are FreeCAD's own Gmsh properties (``MeshSizeFromCurvature``, ``CharacteristicLengthMax``,
``CharacteristicLengthMin``, ``ElementOrder``, ``SecondOrderLinear``), so FEM's Gmsh task panel and
``GmshTools`` use them as they are; MesoPack adds a few of its own (group "MesoPack"): the named setting
(``MesoPackSize``), the repair of curved elements (``MesoPackRepair``), a periodic mesh of the box faces
(``MesoPackPeriodic``), the estimate (``MesoPackEstimate``)
and the report of the last mesh (``MesoPackReport``). The size model is in :mod:`freecad.mesopack.core.meshsize`.

=========  =========  ==========================================================================
setting    curvature  use
=========  =========  ==========================================================================
coarse     6          the smallest mesh that is still valid: quick solves, the paper's specimens
default    10         interfaces to about 1 % in volume with curved second-order elements
fine       16         convergence checks
=========  =========  ==========================================================================

All three: maximum size = the smallest size class (at least 1 mm), no minimum, second-order tetrahedra with
curved (geometric) mid-side nodes, Gmsh's Frontal-Delaunay surface meshes (:data:`ALGORITHM_2D`). Keywords
override any of them.
"""

from __future__ import annotations

from .gmshpatch import MARK

__all__ = ["PRESETS", "SETTINGS", "resolve", "apply_size", "add_properties", "estimate", "current",
           "install_observer", "estimate_setting"]

#: FEM's 2D algorithm for MesoPack mesh objects (set once, when the object becomes one; the user may change it)
ALGORITHM_2D = "Frontal"
PRESETS = {"coarse": {"curvature": 6}, "default": {"curvature": 10}, "fine": {"curvature": 16}}
SETTINGS = ["coarse", "default", "fine", "custom"]
_KEYS = ("curvature", "max_size", "min_size", "order", "curved", "repair")


def _smallest_class(meso_obj):
    from ..objects.mesostructure import outputs
    sieves = list(outputs(meso_obj)["aggregates"].keys()) if meso_obj is not None else []
    return max(1.0, min(sieves)) if sieves else 5.0


def resolve(size=None, meso_obj=None, **kw):
    """The full setting: a dict with ``name``, ``curvature``, ``max_size``, ``min_size`` (mm), ``order``
    ("1st" | "2nd"), ``curved`` (bool), ``repair`` (bool). ``size``: a preset name, a dict, or None
    ("default"); keywords (the same keys, or ``characteristic_length`` for ``max_size`` and ``min_length``
    for ``min_size``) override it."""
    if "characteristic_length" in kw:
        kw["max_size"] = kw.pop("characteristic_length")
    if "min_length" in kw:
        kw["min_size"] = kw.pop("min_length")
    kw = {k: v for k, v in kw.items() if v is not None}
    unknown = set(kw) - set(_KEYS)
    if unknown:
        raise ValueError(f"unknown mesh size keys: {', '.join(sorted(unknown))} (known: {', '.join(_KEYS)})")
    if isinstance(size, dict):
        base, extra, name = dict(PRESETS["default"]), dict(size), "custom"
    else:
        name = "default" if size is None else str(size)
        if name not in PRESETS:
            raise ValueError(f"unknown mesh size {size!r}: use one of {', '.join(PRESETS)} or a dict")
        base, extra = dict(PRESETS[name]), {}
    out = {"curvature": 10, "max_size": _smallest_class(meso_obj), "min_size": 0.0, "order": "2nd",
           "curved": True, "repair": True}
    out.update(base)
    out.update(extra)
    if kw:
        out.update(kw)
        name = "custom" if any(out[k] != resolve(name, meso_obj)[k] for k in kw) else name
    out["curvature"] = int(out["curvature"])
    out["max_size"], out["min_size"] = float(out["max_size"]), float(out["min_size"])
    if out["order"] not in ("1st", "2nd"):
        raise ValueError("order must be '1st' or '2nd'")
    if out["curvature"] < 0 or out["max_size"] <= 0 or out["min_size"] < 0 or out["min_size"] > out["max_size"]:
        raise ValueError("mesh size: need curvature >= 0, max_size > 0 and 0 <= min_size <= max_size (mm)")
    out["name"] = name
    return out


def _add(obj, ptype, name, doc, mode=0):
    if name not in obj.PropertiesList:
        obj.addProperty(ptype, name, "MesoPack", doc)
    if mode:
        obj.setEditorMode(name, mode)


def add_properties(mesh_obj):
    """Add MesoPack's properties to a Gmsh mesh object (idempotent): it then is a MesoPack mesh object."""
    install_observer()
    if MARK not in mesh_obj.PropertiesList and "Algorithm2D" in mesh_obj.PropertiesList:
        # FreeCAD's "Automatic" is MeshAdapt on curved surfaces: on aggregates trimmed by the box faces its
        # surface meshes cross the box faces' (Gmsh: "PLC Error: A segment and a facet intersect"); Frontal-
        # Delaunay meshed all of them, and Ex. 5.2 with 16 % fewer tetrahedra, faster (bench_gmsh_stages.py)
        mesh_obj.Algorithm2D = ALGORITHM_2D
    _add(mesh_obj, "App::PropertyEnumeration", MARK, "Named mesh-size setting (coarse, default, fine; custom)")
    if list(mesh_obj.getEnumerationsOfProperty(MARK) or []) != SETTINGS:
        setattr(mesh_obj, MARK, SETTINGS)  # (not mesh_obj.__setattr__: on 1.1 that is an extension's)
        setattr(mesh_obj, MARK, "default")
    _add(mesh_obj, "App::PropertyBool", "MesoPackRepair",
         "Move curved mid-side nodes back towards the straight edge where an element would be invalid")
    if "MesoPackPeriodic" not in mesh_obj.PropertiesList:
        _add(mesh_obj, "App::PropertyBool", "MesoPackPeriodic",
             "Mesh opposite box faces alike (node to node), for periodic boundary conditions")
        mesh_obj.MesoPackPeriodic = True
    _add(mesh_obj, "App::PropertyInteger", "MesoPackEstimate", "Estimated number of tetrahedra", 1)
    _add(mesh_obj, "App::PropertyString", "MesoPackReport", "Report of the last mesh (JSON)", 1)
    _add(mesh_obj, "App::PropertyString", "MesoPackState",
         "Whether the mesh is of the current mesostructure; an emptied or outdated mesh says how to refresh it", 1)
    return mesh_obj


def apply_size(mesh_obj, size=None, meso_obj=None, **kw):
    """Set a mesh-size setting (:func:`resolve`) on the Gmsh mesh object; returns the setting with its
    estimate (``elements``)."""
    if meso_obj is None:
        meso_obj = _mesostructure_of(mesh_obj)
    s = resolve(size, meso_obj, **kw)
    add_properties(mesh_obj)
    mesh_obj.CharacteristicLengthMax = s["max_size"]
    mesh_obj.CharacteristicLengthMin = s["min_size"]
    if "MeshSizeFromCurvature" in mesh_obj.PropertiesList:
        mesh_obj.MeshSizeFromCurvature = s["curvature"]
    mesh_obj.ElementOrder = s["order"]
    if "SecondOrderLinear" in mesh_obj.PropertiesList:
        mesh_obj.SecondOrderLinear = not s["curved"]
    mesh_obj.MesoPackRepair = bool(s["repair"])
    setattr(mesh_obj, MARK, s["name"])
    e = estimate(mesh_obj, meso_obj)
    s["elements"] = e["elements"]
    return s


def current(mesh_obj):
    """The setting a Gmsh mesh object has now (read from FreeCAD's own properties)."""
    curv = int(getattr(mesh_obj, "MeshSizeFromCurvature", 0) or 0)
    return {"name": str(getattr(mesh_obj, MARK, "custom")), "curvature": curv,
            "max_size": float(getattr(mesh_obj.CharacteristicLengthMax, "Value", mesh_obj.CharacteristicLengthMax)),
            "min_size": float(getattr(mesh_obj.CharacteristicLengthMin, "Value", mesh_obj.CharacteristicLengthMin)),
            "order": str(mesh_obj.ElementOrder), "curved": not bool(getattr(mesh_obj, "SecondOrderLinear", True)),
            "repair": bool(getattr(mesh_obj, "MesoPackRepair", False))}


def _mesostructure_of(mesh_obj):
    from ..objects.mesostructure import source_of
    from .analysis import mesh_shape
    part = mesh_shape(mesh_obj)
    return source_of(part) if part is not None else None


def estimate(mesh_obj, meso_obj=None):
    """Estimated tetrahedra for the mesh object's current setting (:func:`core.meshsize.estimate_elements`);
    stored in ``MesoPackEstimate``. Returns the estimate dict (``elements``, ``surface_triangles``, ``bulk``)."""
    if meso_obj is None:
        meso_obj = _mesostructure_of(mesh_obj)
    if meso_obj is None:
        raise ValueError(f"{mesh_obj.Label} does not mesh a built MesoPack Mesostructure")
    e = estimate_setting(meso_obj, current(mesh_obj))
    if "MesoPackEstimate" in mesh_obj.PropertiesList:
        mesh_obj.MesoPackEstimate = int(min(e["elements"], 2 ** 31 - 1))
    return e


def estimate_setting(meso_obj, setting):
    """Estimated tetrahedra of the Mesostructure ``meso_obj`` meshed with ``setting`` (a dict as from
    :func:`resolve` or :func:`current`): the dict of ``core.meshsize.estimate_elements`` plus ``setting``."""
    from ..core.meshsize import estimate_elements
    m = meso_obj.Proxy.mesostructure(meso_obj)
    if m is None:
        raise ValueError(f"{meso_obj.Label} has not been built yet")
    e = estimate_elements(m.semi_axes, m.box_volume(), setting["curvature"], setting["min_size"],
                          setting["max_size"])
    e["setting"] = setting
    return e


class _SizeObserver:
    """Keeps a MesoPack mesh object's named setting and FreeCAD's own size properties in step: choosing
    coarse/default/fine in ``MesoPackSize`` (the property editor) applies that setting; changing one of the
    size properties by hand makes it "custom" (unless the values are those of the named setting)."""

    WATCH = ("MeshSizeFromCurvature", "CharacteristicLengthMax", "CharacteristicLengthMin", "ElementOrder",
             "SecondOrderLinear")

    def __init__(self):
        self.busy = False

    def slotChangedObject(self, obj, prop):  # noqa: N802 - FreeCAD API
        if self.busy or (prop != MARK and prop not in self.WATCH):
            return
        try:
            if MARK not in obj.PropertiesList or "Restore" in obj.State or obj.Document.Restoring:
                return
        except Exception:  # noqa: BLE001
            return
        self.busy = True
        try:
            name = str(getattr(obj, MARK))
            if prop == MARK:
                if name in PRESETS:
                    apply_size(obj, name)
            elif name in PRESETS:
                want = resolve(name, _mesostructure_of(obj))
                have = current(obj)
                if any(have[k] != want[k] for k in ("curvature", "max_size", "min_size", "order", "curved")):
                    setattr(obj, MARK, "custom")
            try:
                estimate(obj)
            except Exception:  # noqa: BLE001 - no packing to estimate from: leave the estimate
                pass
        except Exception as e:  # noqa: BLE001 - an observer must never break an edit
            import FreeCAD
            FreeCAD.Console.PrintWarning(f"MesoPack: mesh size of {obj.Label} not updated: {e}\n")
        finally:
            self.busy = False


_OBSERVER = None


def install_observer():
    """Register the document observer (once per session)."""
    global _OBSERVER
    if _OBSERVER is None:
        import FreeCAD
        _OBSERVER = _SizeObserver()
        FreeCAD.addDocumentObserver(_OBSERVER)
    return _OBSERVER
