"""The parametric ``Mesostructure`` document object and its outputs.

``make_mesostructure(doc, mix, name="Mesostructure", seed=None)`` adds a ``Part::FeaturePython`` that holds the mix
as properties with units (specimen, packing, grading and shapes) and, once run, the packing result
(``Packing``: the mesostructure JSON text, stored with the document). Its outputs are document objects, kept in
its ``Group`` (and shown below it in the tree):

* ``<Name>_Matrix``: the matrix solid (box minus the aggregates), ``Role = "matrix"``;
* ``<Name>_D<d>``: one compound of aggregates per size class, ``Role = "aggregate"``, ``Sieve`` = D_i;
* ``<Name>_FEM``: the conforming FEM-ready compound (Solid1 = matrix, Solid2.. = aggregates), ``Role = "fem"``.

The Mesostructure's own ``Shape`` stays empty (each output is saved once with the document).

View providers are the GUI layer's (:mod:`freecad.mesopack.gui.view_providers`); this module never imports the GUI.
That module registers its classes here when it is imported (``InitGui.py`` does at start-up): with
``FreeCAD.GuiUp`` the factories attach the registered class to the objects they make, and documents saved before
the view providers moved there, which name them by this module (``ViewProviderMesostructure``,
``ViewProviderOutput``), find them through this module's ``__getattr__``.

``obj.Proxy.run(obj, progress=None, cancel=None)`` packs and builds in one transaction. All heavy work (packing,
solids) is done before the document is touched; an error or a cancel there leaves the document as it was, and
the step that writes the results is undone (transaction aborted, new objects removed) if it fails.
A recompute (``execute``) re-packs only when the mix differs from the one the stored packing was made with
(``PackedMix``); otherwise it rebuilds the solids from ``Packing`` (nothing when the outputs were built from it),
so a reopened document never re-packs. With the GUI up it never packs itself: the GUI's handler
(:func:`register_gui_handler`) re-packs a small structure through its runner (progress, Cancel) and leaves a
large one marked "Re-pack needed" (``Status``). ``run(obj, mix=...)`` sets a new mix in the same transaction as
its packing (one undo step). Mix properties are validated when set (``onChanged``): an invalid value is reported
in one line and ``MixJSON`` keeps the last valid mix; nothing is clamped (sizes and gaps are distances, the
fraction's constraint has no bounds), so a bad number is refused, not silently changed and re-packed. Removing a
Mesostructure removes its outputs with it (an output another object uses is kept, with a warning).
"""

from __future__ import annotations

import json
import math
import time

import FreeCAD

from ..core.errors import one_line as _one_line

__all__ = ["make_mesostructure", "MesostructureProxy", "OutputProxy", "is_mesostructure", "outputs", "source_of",
           "register_view_provider", "register_gui_handler", "MIX_PROPERTIES", "TYPE", "OUTPUT_TYPE",
           "PROXY_VERSION", "remove_outputs", "spare_on_delete"]

TYPE = "Mesostructure"
OUTPUT_TYPE = "MesostructureOutput"
PROXY_VERSION = 1
_BOUNDARIES = ["inside", "periodic"]
#: the specimen shapes (property ``SpecimenShape``; the mix's ``specimen.shape``)
_SPECIMEN_SHAPES = ["box", "cylinder"]


def _add(obj, ptype, name, group, doc, mode=0):
    """addProperty without keyword arguments (FreeCAD 0.20); mode 1 = read-only, 2 = hidden (setEditorMode)."""
    if name not in obj.PropertiesList:
        obj.addProperty(ptype, name, group, doc)
    if mode:
        obj.setEditorMode(name, mode)


def _q(v):
    """A length property (Quantity) or a float -> float mm."""
    return float(getattr(v, "Value", v))


#: bounds of the VolumeFraction constraint: none, so that a bad value is refused by the mix check, not clamped
_FLOAT_BOUND = math.inf


def _migrate_type(obj, name, ptype):
    """Replace property ``name`` of another type by one of ``ptype`` with the same value, group and text."""
    if name not in obj.PropertiesList or obj.getTypeIdOfProperty(name) == ptype:
        return
    value = _q(getattr(obj, name))
    group, doc_text = obj.getGroupOfProperty(name), obj.getDocumentationOfProperty(name)
    obj.removeProperty(name)
    obj.addProperty(ptype, name, group, doc_text)
    setattr(obj, name, value)


# ================================================================================================= the proxy
class MesostructureProxy:
    """Proxy of the Mesostructure object (no references to Qt or the document in its state)."""

    Type = TYPE

    def __init__(self, obj=None):
        self.Type = TYPE
        self.Version = PROXY_VERSION
        if obj is not None:
            obj.Proxy = self
            self._add_properties(obj)

    # ------------------------------------------------------------------ state (0.20: __getstate__, 1.x: dumps)
    def dumps(self):
        return {"Type": TYPE, "Version": PROXY_VERSION}

    def loads(self, state):
        self.Type = TYPE
        self.Version = (state or {}).get("Version", PROXY_VERSION) if isinstance(state, dict) else PROXY_VERSION
        return None

    __getstate__ = dumps
    __setstate__ = loads

    # ------------------------------------------------------------------ properties
    @staticmethod
    def _add_properties(obj):
        _add(obj, "App::PropertyString", "MixName", "Mix", "Name of the mix")
        _add(obj, "App::PropertyString", "Description", "Mix", "Description of the mix")
        # sizes and gaps: App::PropertyDistance, not PropertyLength: a length clamps a negative value to 0
        # silently (a negative gap re-packed with no gap); here the mix check refuses it in one line. Documents
        # made before get the properties migrated, keeping their values
        for name, doc_text in (("Length", "Specimen size along x"), ("Width", "Specimen size along y"),
                               ("Height", "Specimen size along z")):
            _migrate_type(obj, name, "App::PropertyDistance")
            _add(obj, "App::PropertyDistance", name, "Specimen", doc_text)
        # a cylinder specimen (issue 23): Diameter and Height; Length and Width then hold the diameter (its
        # bounding box) and are not part of the mix. Documents made before get "box"
        _add(obj, "App::PropertyEnumeration", "SpecimenShape", "Specimen",
             "box: Length x Width x Height; cylinder: a cast cylinder on its axis along z (Diameter, Height), "
             "every inclusion inside")
        if list(obj.getEnumerationsOfProperty("SpecimenShape") or []) != _SPECIMEN_SHAPES:
            current = str(obj.SpecimenShape) if obj.getEnumerationsOfProperty("SpecimenShape") else "box"
            obj.SpecimenShape = _SPECIMEN_SHAPES
            obj.SpecimenShape = current if current in _SPECIMEN_SHAPES else "box"
        _add(obj, "App::PropertyDistance", "Diameter", "Specimen", "Diameter of a cylinder specimen")
        _add(obj, "App::PropertyVectorDistance", "Origin", "Specimen", "Lower corner of the specimen box")
        _add(obj, "App::PropertyEnumeration", "Boundary", "Specimen",
             "inside: inclusions wholly inside the box; periodic: inclusions wrap around (trimmed by the box)")
        if list(obj.getEnumerationsOfProperty("Boundary") or []) != _BOUNDARIES:
            current = str(obj.Boundary) if obj.getEnumerationsOfProperty("Boundary") else "inside"
            obj.Boundary = _BOUNDARIES
            obj.Boundary = current if current in _BOUNDARIES else "inside"
        had_vf = "VolumeFraction" in obj.PropertiesList
        _add(obj, "App::PropertyFloatConstraint", "VolumeFraction", "Packing",
             "Target aggregate volume fraction of the simulated size range (above 0, at most 0.77)")
        # the constraint is not saved with the document: set it again, keeping the value. It has no bounds on
        # purpose (only the step): bounds clamp silently (2 became 0.77 and re-packed, -0.5 became 0.001); without
        # them the value stays what was typed and the mix validation refuses it in one line (onChanged, execute)
        value = float(obj.VolumeFraction) if had_vf else 0.5
        obj.VolumeFraction = (value, -_FLOAT_BOUND, _FLOAT_BOUND, 0.01)
        for name, doc_text in (("MinGap", "Minimum gap between inclusion surfaces"),
                               ("WallGap", "Minimum gap between inclusions and the box faces")):
            _migrate_type(obj, name, "App::PropertyDistance")
            _add(obj, "App::PropertyDistance", name, "Packing", doc_text)
        _add(obj, "App::PropertyInteger", "NMax", "Packing", "Placement attempts per inclusion (N_max)")
        _add(obj, "App::PropertyInteger", "Seed", "Packing", "Random seed of the packing")
        _add(obj, "App::PropertyBool", "Dislocation", "Packing", "Move blocking inclusions aside (dislocation)")
        _add(obj, "App::PropertyBool", "Densify", "Packing", "Densify the packing after placement")
        _add(obj, "App::PropertyFloat", "MaxTime", "Packing", "Packing time limit in s (0 = none)")
        _add(obj, "App::PropertyString", "Grading", "Grading", "Grading curve and classes (JSON, the [grading] table)")
        _add(obj, "App::PropertyString", "Shapes", "Grading", "Shapes per class (JSON, the [[shapes]] tables)")
        _add(obj, "App::PropertyString", "Voids", "Packing",
             "Air voids (JSON, the [voids] table: fraction, size_range, ...; empty: none)")
        _add(obj, "App::PropertyString", "MixJSON", "Mix", "The canonical mix last set (exact floats)", 2)
        _add(obj, "App::PropertyString", "Packing", "Result", "The packing result: mesostructure JSON", 2)
        _add(obj, "App::PropertyString", "PackedMix", "Result", "The mix the stored packing was made with", 2)
        _add(obj, "App::PropertyString", "Stats", "Result", "Packing summary (JSON)", 1)
        _add(obj, "App::PropertyInteger", "NumberOfInclusions", "Result", "Inclusions in the packing", 1)
        _add(obj, "App::PropertyInteger", "NumberOfAggregates", "Result",
             "Aggregate solids (periodic images and trimmed pieces counted)", 1)
        _add(obj, "App::PropertyFloat", "AchievedFraction", "Result", "Aggregate volume fraction reached", 1)
        _add(obj, "App::PropertyFloat", "BuildTime", "Result", "Time to build the solids, s", 1)
        _add(obj, "App::PropertyString", "Status", "Result",
             "Up to date | Re-pack needed: ... | Invalid mix: ... (what the last change or recompute found)", 1)
        _add(obj, "App::PropertyLinkList", "Group", "Result", "Output objects", 1)
        _add(obj, "App::PropertyInteger", "ProxyVersion", "Base", "MesoPack object version", 2)
        obj.ProxyVersion = PROXY_VERSION

    def onDocumentRestored(self, obj):  # noqa: N802 - FreeCAD API
        self.Type = TYPE
        self._add_properties(obj)  # adds properties introduced by newer versions (migration)

    # ------------------------------------------------------------------ mix <-> properties
    def _mix_from_properties(self, obj):
        """(mix dict from the properties, one-line error or ""). The dict is canonical when there is no error;
        a property that is not valid JSON is handed back as its raw text."""
        from ..core import mix_from_dict
        parsed, bad = {}, []
        for prop, empty in (("Grading", {}), ("Shapes", []), ("Voids", None)):
            text = getattr(obj, prop, "")
            try:
                parsed[prop] = json.loads(text) if text else empty
            except ValueError as e:
                parsed[prop] = text
                bad.append(f"'{prop}' is not valid JSON ({e})")
            except RecursionError:
                parsed[prop] = text
                bad.append(f"'{prop}' is not valid JSON (nested too deeply)")
        if str(getattr(obj, "SpecimenShape", "box")) == "cylinder":
            specimen = {"shape": "cylinder", "diameter": _q(obj.Diameter), "height": _q(obj.Height)}
        else:
            specimen = {"size": [_q(obj.Length), _q(obj.Width), _q(obj.Height)]}
        specimen.update({"origin": [float(obj.Origin.x), float(obj.Origin.y), float(obj.Origin.z)],
                         "boundary": str(obj.Boundary)})
        d = {
            "specimen": specimen,
            "packing": {"volume_fraction": float(obj.VolumeFraction), "min_gap": _q(obj.MinGap),
                        "wall_gap": _q(obj.WallGap), "n_max": int(obj.NMax), "dislocation": bool(obj.Dislocation),
                        "densify": bool(obj.Densify), "seed": int(obj.Seed), "max_time": float(obj.MaxTime)},
            "grading": parsed["Grading"],
            "shapes": parsed["Shapes"],
        }
        if parsed["Voids"] is not None:
            d["voids"] = parsed["Voids"]
        if obj.MixName:
            d["name"] = str(obj.MixName)
        if obj.Description:
            d["description"] = str(obj.Description)
        if bad:
            return d, "; ".join(bad)
        try:
            d = mix_from_dict(d).to_dict()
        except Exception as e:  # noqa: BLE001 - an invalid edit in the property editor: hand back what is there
            return d, _one_line(e)
        # the document stores floats with 16 digits: when the properties still say what the last set_mix said,
        # hand back its exact numbers
        stored = self.last_valid_mix(obj)
        if stored is not None and _close(d, stored):
            return stored, ""
        return d, ""

    def get_mix(self, obj):
        """The canonical mix dict from the properties (when they are not a valid mix: what they hold, a property
        that is not valid JSON as its text; :meth:`check_mix` says what is wrong)."""
        return self._mix_from_properties(obj)[0]

    def check_mix(self, obj):
        """``(mix dict, "")`` when the properties form a valid mix, else ``(None, one-line reason)``."""
        d, err = self._mix_from_properties(obj)
        return (None, err) if err else (d, "")

    def last_valid_mix(self, obj):
        """The last valid mix (``MixJSON``: kept when a property is set to something invalid), or None."""
        try:
            d = json.loads(obj.MixJSON) if getattr(obj, "MixJSON", "") else None
        except ValueError:
            return None
        return d if isinstance(d, dict) else None

    @staticmethod
    def estimate_inclusions(mix):
        """About how many inclusions a packing of ``mix`` (a Mix or a mix dict) holds (from the targets)."""
        from ..core import Mix, mix_from_dict
        m = mix if isinstance(mix, Mix) else mix_from_dict(mix)
        return int(round(sum(n for n, _c, _p in m.estimated_counts())))

    def set_mix(self, obj, mix):
        """Validate ``mix`` (a Mix or a mix dict) with ``mix_from_dict``, set the properties, mark for recompute."""
        from ..core import Mix, mix_from_dict
        m = mix if isinstance(mix, Mix) else mix_from_dict(mix)
        d = m.to_dict()
        self._setting = True  # onChanged: no validation of the half-set mix
        try:
            self._set_mix_properties(obj, d)
        finally:
            self._setting = False
        obj.touch()
        return d

    def _set_mix_properties(self, obj, d):
        obj.MixName = d.get("name", "")
        obj.Description = d.get("description", "")
        sp, pk = d["specimen"], d["packing"]
        if sp.get("shape", "box") == "cylinder":
            obj.SpecimenShape = "cylinder"
            obj.Diameter = float(sp["diameter"])
            obj.Length = obj.Width = float(sp["diameter"])  # (the bounding box)
            obj.Height = float(sp["height"])
        else:
            if "SpecimenShape" in obj.PropertiesList and obj.SpecimenShape != "box":
                obj.SpecimenShape = "box"
            obj.Length, obj.Width, obj.Height = [float(x) for x in sp["size"]]
        obj.Origin = FreeCAD.Vector(*[float(x) for x in sp["origin"]])
        obj.Boundary = sp["boundary"]
        obj.VolumeFraction = float(pk["volume_fraction"])
        obj.MinGap = float(pk["min_gap"])
        obj.WallGap = float(pk["wall_gap"])
        obj.NMax = int(pk["n_max"])
        obj.Seed = int(pk["seed"])
        obj.Dislocation = bool(pk["dislocation"])
        obj.Densify = bool(pk["densify"])
        obj.MaxTime = float(pk.get("max_time", 0.0))
        obj.Grading = json.dumps(d["grading"], sort_keys=True)
        obj.Shapes = json.dumps(d["shapes"], sort_keys=True)
        obj.Voids = json.dumps(d["voids"], sort_keys=True) if "voids" in d else ""
        obj.MixJSON = json.dumps(d, sort_keys=True)
        if "Status" in obj.PropertiesList:
            obj.Status = STATUS_OK if obj.Packing and not self.is_stale(obj) else _stale_status(obj, d)

    # ------------------------------------------------------------------ results
    def mesostructure(self, obj):
        """The stored packing as a core Mesostructure (None when there is none). Raises MesostructureError for a
        corrupt ``Packing``."""
        if not obj.Packing:
            return None
        from ..core import Mesostructure
        return Mesostructure.from_json(obj.Packing)

    def geometry(self, obj, progress=None, cancel=None):
        """The MesoGeometry of the stored packing (cached on the proxy, rebuilt from ``Packing`` when needed)."""
        key = hash(obj.Packing)
        cache = getattr(self, "_geometry", None)
        if cache is not None and cache[0] == key:
            return cache[1]
        meso = self.mesostructure(obj)
        if meso is None:
            return None
        from ..geometry import build_geometry
        geo = build_geometry(meso, progress=progress, cancel=cancel)
        self._geometry = (key, geo)
        return geo

    def is_stale(self, obj):
        """True when the stored packing was not made with the current mix (or there is none)."""
        if not obj.Packing:
            return True
        try:
            return json.loads(obj.PackedMix or "null") != self.get_mix(obj)
        except ValueError:
            return True

    # ------------------------------------------------------------------ the work
    def compute(self, obj, progress=None, cancel=None, repack=True, meso=None, mix=None):
        """Pack (unless ``meso`` is given or ``repack`` is False and the packing is current) and build the solids.
        ``mix`` (a mix dict) is packed instead of the properties' mix. Touches nothing in the document.
        Returns (mesostructure, packing JSON, stats dict, MesoGeometry)."""
        from ..core import Mesostructure, mix_from_dict, pack
        from ..geometry import build_geometry

        def sub(lo, hi):
            if progress is None:
                return None
            return lambda done, msg="": progress(lo + (hi - lo) * max(0.0, min(1.0, float(done))), msg)

        mix_d = mix if mix is not None else self.get_mix(obj)
        stats = json.loads(obj.Stats) if obj.Stats else {}
        if meso is None and (repack or mix is not None or self.is_stale(obj)):
            m = mix_from_dict(mix_d)
            if progress:
                progress(0.0, "packing")
            res = pack(m, seed=int(m.seed), progress=sub(0.0, 0.7), cancel=cancel)
            meso = res.meso
            stats = _jsonable(res.stats)
            stats["ok"] = bool(res.ok)
            if not res.ok:
                st = res.stats
                FreeCAD.Console.PrintWarning(
                    f"MesoPack: {obj.Label}: target fraction {st['target_fraction']:.4f} NOT reached: "
                    f"{st['achieved_fraction']:.4f}, {st['missing']} inclusions not placed (the packing holds what "
                    "was placed)\n")
        elif meso is None:
            meso = Mesostructure.from_json(obj.Packing)
        elif not isinstance(meso, Mesostructure):
            raise TypeError("meso must be a Mesostructure")
        if "mix" not in meso.extra:
            meso.extra["mix"] = mix_d
        text = meso.to_json()
        t = time.perf_counter()
        geo = build_geometry(meso, progress=sub(0.7 if repack else 0.0, 0.95), cancel=cancel)
        geo.timings["build_call"] = time.perf_counter() - t
        return meso, text, stats, geo

    def apply(self, obj, meso, text, stats, geo, packed_mix=None, progress=None):
        """Write a computed result into the document (properties and output objects). ``progress(done, message)``
        (``done`` in [0, 1]) is called before each output is written (the GUI keeps its events flowing there)."""
        obj.Packing = text
        obj.PackedMix = json.dumps(packed_mix if packed_mix is not None else self.get_mix(obj), sort_keys=True)
        obj.Stats = json.dumps(stats, sort_keys=True)
        obj.NumberOfInclusions = len(meso)
        obj.NumberOfAggregates = len(geo.aggregates)
        obj.AchievedFraction = float(meso.volume_fraction())
        obj.BuildTime = float(geo.timings.get("total", 0.0))
        if "Status" in obj.PropertiesList:
            obj.Status = STATUS_OK
        self._geometry = (hash(obj.Packing), geo)
        return _update_outputs(obj, geo, progress=progress, meso=meso)

    def run(self, obj, progress=None, cancel=None, meso=None, mix=None, transaction="MesoPack: pack and build"):
        """Pack and build in one transaction. On error or cancel the document is left as it was and the exception
        propagates (``PackCancelled`` on cancel). With ``meso`` (a core Mesostructure) it builds that packing
        instead of packing. With ``mix`` (a Mix or a mix dict) it packs that mix and sets it (``set_mix``) in the
        same transaction as the result, so one Undo brings back the previous mix and its packing.
        ``transaction=None``: the caller has opened the transaction (``api.generate``: the new object and its
        packing are one undo step) and commits or aborts it; the result is still written or restored by hand."""
        from ..core import Mix, MixError, mix_from_dict
        doc = obj.Document
        if mix is not None:
            mix_d = (mix if isinstance(mix, Mix) else mix_from_dict(mix)).to_dict()
        else:
            mix_d, err = self.check_mix(obj)
            if err:
                raise MixError(f"{obj.Label}: {err}")
        meso, text, stats, geo = self.compute(obj, progress=progress, cancel=cancel, meso=meso,
                                              mix=mix_d if mix is not None else None)
        if meso.extra.get("mix") and meso.extra["mix"] != mix_d:
            packed_mix = None  # a foreign packing: it was not made with this object's mix
        else:
            packed_mix = mix_d
        before = {o.Name for o in doc.Objects}
        saved = {p: getattr(obj, p) for p in ("Packing", "PackedMix", "Stats", "NumberOfInclusions",
                                               "NumberOfAggregates", "AchievedFraction", "BuildTime", "Status")
                 + MIX_PROPERTIES + ("MixJSON",) if p in obj.PropertiesList}
        saved_group = list(obj.Group)
        saved_shapes = {o.Name: o.Shape for o in saved_group if hasattr(o, "Shape")}  # handles, not copies
        try:
            # the new shapes of existing outputs go in before the transaction: it then records no copy of the old
            # ones (FreeCAD 0.20 copies every replaced shape in full for the undo: 2.9-8 s on Example 5.1);
            # the undo step gives back their PackingId, and OutputProxy.onChanged the shape of that packing
            _replace_shapes_outside_undo(obj, geo, packing_id(obj, text), progress)
        except BaseException:
            for o in saved_group:
                if o.Name in saved_shapes and not o.Shape.isSame(saved_shapes[o.Name]):
                    o.Shape = saved_shapes[o.Name]
                    o.purgeTouched()
            raise
        if transaction:
            doc.openTransaction(transaction)
        try:
            if progress:
                progress(0.96, "writing the document objects")
            if mix is not None and mix_d != self.get_mix(obj):
                self.set_mix(obj, mix_d)
            sub = None
            if progress:
                def sub(done, msg=""):
                    progress(0.96 + 0.035 * max(0.0, min(1.0, float(done))), msg)
            stale = self.apply(obj, meso, text, stats, geo, packed_mix, progress=sub)
            if progress:
                progress(0.996, "writing the document objects: drawing, recompute")
            doc.recompute()
            mark_emptied_meshes(obj)
            if progress:
                progress(0.998, "writing the document objects: checking")
            bad = [o.Name for o in obj.Group if "Invalid" in o.State or "Error" in o.State]
            if "Invalid" in obj.State or bad:
                raise RuntimeError("recompute failed for " + ", ".join([obj.Name] * ("Invalid" in obj.State) + bad))
        except BaseException:
            if transaction:
                abort_transaction(doc)
            # without undo (headless documents may have it off) restore by hand
            remove_new_objects(doc, before)
            self._setting = True
            try:
                for p, v in saved.items():
                    try:
                        if getattr(obj, p) != v:
                            setattr(obj, p, v)
                    except Exception:  # noqa: BLE001
                        pass
            finally:
                self._setting = False
            try:
                obj.Group = [o for o in saved_group if o.Name in {x.Name for x in doc.Objects}]
                for o in obj.Group:
                    if o.Name in saved_shapes:
                        o.Shape = saved_shapes[o.Name]
                        o.purgeTouched()
            except Exception:  # noqa: BLE001
                pass
            self._geometry = None
            raise
        for o in stale:  # classes that are gone: removed only once the new result is in
            try:
                doc.removeObject(o.Name)
            except Exception:  # noqa: BLE001
                pass
        if progress:
            progress(0.999, "writing the document objects: undo step")
        if transaction:
            doc.commitTransaction()
        if progress:
            progress(1.0, f"{len(meso)} inclusions, {len(geo.aggregates)} aggregate solids")
        return obj

    def outputs_current(self, obj):
        """True when every output exists with a shape built from the stored packing (nothing to rebuild)."""
        pid = packing_id(obj)
        group = list(obj.Group)
        out = outputs(obj)
        if not group or out["matrix"] is None or out["fem"] is None or not out["aggregates"]:
            return False
        return all(getattr(o, "PackingId", "") == pid and not o.Shape.isNull() for o in group
                   if getattr(o, "Role", ""))

    def execute(self, obj):
        """Recompute: re-pack only when the mix changed since the stored packing, else rebuild from it.

        An invalid mix (a property set to something that is not a valid mix) builds nothing; headless it raises
        ``MixError`` (the object is marked invalid). With the GUI up a registered handler
        (:func:`register_gui_handler`) decides instead, without a traceback: it reports an invalid mix in one
        line, and for a mix that changed it may leave the re-pack to a run with progress and Cancel (so a
        recompute from the property editor never blocks the GUI on a large packing)."""
        if not obj.Packing and not obj.Grading:
            return
        d, err = self.check_mix(obj)
        handler = _gui_handler()
        if err:
            msg = (f"{obj.Label}: {err}; nothing was rebuilt, the last valid mix is kept (MixJSON): fix the "
                   f"property, undo, or edit the mix in the task panel")
            _set_status(obj, "Invalid mix: " + err)
            if handler is not None:
                handler("invalid", obj, msg)
                return
            from ..core import MixError
            raise MixError(msg)
        if self.is_stale(obj):
            if handler is not None:
                status = handler("stale", obj, self.estimate_inclusions(d))
                if status:
                    _set_status(obj, status)
                    return
            meso, text, stats, geo = self.compute(obj, repack=True)
            for o in self.apply(obj, meso, text, stats, geo):
                obj.Document.removeObject(o.Name)
        else:
            if self.outputs_current(obj):
                _set_status(obj, STATUS_OK)
                return  # (after an undo: the outputs' shapes came back with the packing)
            from ..core import MesostructureError
            try:
                geo = self.geometry(obj)
            except MesostructureError as e:
                # a corrupt ``Packing`` (edited by a script, a damaged file): say so in one line, keep the outputs
                why = _one_line(e)
                _set_status(obj, "Corrupt packing: " + why)
                msg = (f"{obj.Label}: the stored packing (property 'Packing') is not a valid mesostructure: {why}; "
                       f"nothing was rebuilt, the outputs are kept: undo, or pack again (Re-pack, or Proxy.run)")
                if handler is not None:
                    handler("invalid", obj, msg)
                    return
                raise MesostructureError(msg) from None
            _set_status(obj, STATUS_OK)
            if geo is None:
                return
            _update_outputs(obj, geo, create=False)

    def onChanged(self, obj, prop):  # noqa: N802 - FreeCAD API
        """A mix property was set (property editor, script): validate the mix; a valid one becomes ``MixJSON``
        (the last valid mix), an invalid one is reported in one line and in ``Status`` and ``MixJSON`` stays."""
        if prop not in MIX_PROPERTIES or getattr(self, "_setting", False):
            return
        doc = getattr(obj, "Document", None)
        if doc is None or getattr(doc, "Restoring", False) or getattr(doc, "Transacting", False):
            return  # (an undo/redo brings back MixJSON and Status with the property)
        if "Status" not in obj.PropertiesList or not getattr(obj, "MixJSON", ""):
            return  # still being made or migrated
        try:
            d, err = self.check_mix(obj)
            if err:
                status = "Invalid mix: " + err
                if obj.Status != status:
                    where = obj.Label if f"'{prop}'" in err else f"{obj.Label}.{prop}"
                    msg = f"{where}: {err}; the last valid mix is kept (MixJSON)"
                    handler = _gui_handler()
                    # the GUI says it once the value has settled (the property editor sets it at each keystroke:
                    # the "0" of a typed "0.25" is no error of the user's); a script gets it at once
                    if handler is None or handler("edited", obj, (err, msg)) is None:
                        FreeCAD.Console.PrintError(f"MesoPack: {msg}\n")
                obj.Status = status
                return
            text = json.dumps(d, sort_keys=True)
            if text != obj.MixJSON:
                obj.MixJSON = text
            status = STATUS_OK if obj.Packing and not self.is_stale(obj) else _stale_status(obj, d)
            if obj.Status != status:
                obj.Status = status
        except Exception as e:  # noqa: BLE001 - never a traceback from a property change
            FreeCAD.Console.PrintError(f"MesoPack: {obj.Label}.{prop}: {_one_line(e)}\n")


#: the properties that make up the mix (validated when set)
MIX_PROPERTIES = ("MixName", "Description", "Length", "Width", "Height", "Origin", "Boundary", "VolumeFraction",
                  "MinGap", "WallGap", "NMax", "Seed", "Dislocation", "Densify", "MaxTime", "Grading", "Shapes",
                  "SpecimenShape", "Diameter", "Voids")

STATUS_OK = "Up to date"
#: ``MesoPackState`` of a Gmsh mesh emptied because the compound it meshes was rebuilt (fem.sizing adds it) until
#: it is meshed again; the tree marks it touched after the run, until the next recompute (:func:`mark_emptied_meshes`)
MESH_EMPTIED = "Empty: {label} was rebuilt; remesh it (MesoPack > Mesh, or the Gmsh mesh task panel)"

#: set by the GUI layer (:func:`register_gui_handler`): ``handler(kind, obj, info)``
_GUI_HANDLER = []


def register_gui_handler(handler):
    """With the GUI up, ``execute`` calls ``handler("invalid", obj, message)`` for an invalid mix (instead of
    raising) and ``handler("stale", obj, estimated_inclusions)`` when the mix changed since the packing: a
    non-empty string returned is the new ``Status`` and nothing is packed; "" or None packs as headless.
    ``onChanged`` calls ``handler("edited", obj, (error, message))`` for a mix property set to an invalid value:
    a result other than None means the handler reports it (when the value has settled)."""
    _GUI_HANDLER[:] = [handler] if handler is not None else []


def _gui_handler():
    return _GUI_HANDLER[0] if FreeCAD.GuiUp and _GUI_HANDLER else None


def _set_status(obj, text):
    if "Status" in obj.PropertiesList and obj.Status != text:
        obj.Status = text


def _stale_status(obj, d=None):
    return "Re-pack needed: the mix changed since the packing" if obj.Packing else "Not packed yet"


class _DeleteObserver:
    """``doc.removeObject`` of a Mesostructure (a script, or the GUI's Delete) removes its outputs with it
    (:func:`remove_outputs`), in the same transaction (one Undo brings all back). Not during an undo/redo or an
    aborted transaction (FreeCAD removes what belongs to it), nor while a document closes. FreeCAD calls no
    ``unsetupObject`` of a Python proxy (0.20, 1.0): hence an application-wide document observer."""

    def slotDeletedObject(self, obj):  # noqa: N802 - FreeCAD API
        try:
            if not is_mesostructure(obj):
                return
            doc = obj.Document
            if getattr(doc, "Transacting", False) or getattr(doc, "Restoring", False) or _ROLLBACK:
                return
            remove_outputs(obj)
        except Exception as e:  # noqa: BLE001 - never a traceback from a delete
            FreeCAD.Console.PrintWarning(f"MesoPack: outputs of a deleted Mesostructure not removed: {_one_line(e)}\n")


#: set while MesoPack aborts a transaction of its own (the abort removes the new objects itself)
_ROLLBACK = []
#: {(document name, Mesostructure name): output names the next delete leaves alone} (:func:`spare_on_delete`)
_SPARE = {}


def spare_on_delete(obj, names):
    """The coming ``removeObject`` of ``obj`` leaves its outputs among ``names`` alone: the GUI's Delete removes
    the selected objects itself, one by one, and would find an output the observer removed already gone."""
    _SPARE[(obj.Document.Name, obj.Name)] = set(names)


_OBSERVER = _DeleteObserver()
FreeCAD.addDocumentObserver(_OBSERVER)


def abort_transaction(doc):
    """``doc.abortTransaction()`` without :class:`_DeleteObserver` removing outputs on its own."""
    _ROLLBACK.append(doc.Name)
    try:
        doc.abortTransaction()
    finally:
        _ROLLBACK.pop()


def remove_outputs(obj):
    """Remove the output objects of the Mesostructure ``obj`` (its ``Group``) that nothing else uses; returns the
    names of those kept because another object uses them (a warning names them)."""
    doc = obj.Document
    spare = _SPARE.pop((doc.Name, obj.Name), set())
    group = [o for o in list(getattr(obj, "Group", []) or []) if getattr(o, "Role", "")]
    names = {o.Name for o in group}
    group = [o for o in group if o.Name not in spare]
    kept = []
    for o in group:
        users = [u for u in o.InList if u.Name not in names and u.Name != obj.Name]
        if users:
            kept.append(o)
            continue
        try:
            if doc.getObject(o.Name) is not None:
                doc.removeObject(o.Name)
        except Exception as e:  # noqa: BLE001 - never a traceback from a delete
            FreeCAD.Console.PrintWarning(f"MesoPack: could not remove {o.Label}: {_one_line(e)}\n")
    if kept:
        FreeCAD.Console.PrintWarning(
            f"MesoPack: {obj.Label} was deleted; its outputs {', '.join(o.Label for o in kept)} are kept because "
            f"other objects use them ({', '.join(sorted({u.Label for o in kept for u in o.InList if u != obj}))})\n")
    return [o.Name for o in kept]


def remove_new_objects(doc, before):
    """Remove the objects of ``doc`` whose names are not in ``before`` (rollback where undo is off)."""
    for name in [o.Name for o in doc.Objects if o.Name not in before]:
        try:
            doc.removeObject(name)
        except Exception:  # noqa: BLE001
            pass


def _close(a, b, rel=1e-12):
    """Equal dicts/lists, floats within ``rel``."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(a - b) <= rel * max(1.0, abs(a), abs(b))
    return a == b


def _jsonable(x):
    import numpy as np
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, float) and (x != x or x in (float("inf"), float("-inf"))):
        return None
    return x


# ================================================================================================= outputs
class OutputProxy:
    """Proxy of an output object (matrix, one class of aggregates, FEM compound). Its shape comes from its
    Mesostructure (it sets the shape); the shape is saved with the document, so reopening needs no rebuild."""

    Type = OUTPUT_TYPE

    def __init__(self, obj=None):
        self.Type = OUTPUT_TYPE
        if obj is not None:
            obj.Proxy = self
            # no link back to the Mesostructure: its Group links the outputs, a back link would be a cycle
            _add(obj, "App::PropertyString", "Role", "Base", "matrix | aggregate | fem", 1)
            _add(obj, "App::PropertyLength", "Sieve", "Base", "Size class D_i (aggregates only)", 1)
            _add(obj, "App::PropertyInteger", "Count", "Base", "Number of solids", 1)
            _add(obj, "App::PropertyString", "PackingId", "Base", "Identifies the packing the shape was built from", 1)

    def dumps(self):
        return {"Type": OUTPUT_TYPE}

    def loads(self, state):
        self.Type = OUTPUT_TYPE
        return None

    __getstate__ = dumps
    __setstate__ = loads

    def execute(self, obj):
        """Nothing to do: the Mesostructure writes the shape (it is saved with the document)."""
        return None

    def onDocumentRestored(self, obj):  # noqa: N802 - FreeCAD API
        self.Type = OUTPUT_TYPE
        _add(obj, "App::PropertyString", "PackingId", "Base", "Identifies the packing the shape was built from", 1)

    def onChanged(self, obj, prop):  # noqa: N802 - FreeCAD API
        """Undo/redo gave back ``PackingId``: give back the shape of that packing when it was replaced outside the
        transaction (:func:`_replace_shapes_outside_undo`). When that shape is no longer kept, the shape is
        emptied, so that the next recompute rebuilds it from the packing."""
        if prop != "PackingId":
            return
        doc = getattr(obj, "Document", None)
        if doc is None or not getattr(doc, "Transacting", False) or getattr(doc, "Restoring", False):
            return
        kept = _SHAPES.get((doc.Name, obj.Name))
        if not kept:
            return  # (never replaced outside a transaction: the undo step holds the shape itself)
        shape = kept.get(obj.PackingId)
        try:
            if shape is not None:
                if obj.Shape.isNull() or not obj.Shape.isSame(shape):
                    obj.Shape = shape
            elif any(obj.Shape.isSame(s) for s in kept.values()):
                import Part
                obj.Shape = Part.Shape()  # (outputs_current is then False: a recompute rebuilds it)
                src = source_of(obj)
                if src is not None:
                    src.touch()
        except Exception as e:  # noqa: BLE001 - never break an undo
            FreeCAD.Console.PrintWarning(f"MesoPack: {obj.Label}: shape not restored ({e}); recompute it\n")


def source_of(output):
    """The Mesostructure an output object belongs to (None if it has none)."""
    for o in output.InList:
        if is_mesostructure(o):
            return o
    return None


def _output_shape(geo, role, sieve):
    if role == "matrix":
        return geo.matrix
    if role == "fem":
        return geo.fem
    if role == "aggregate":
        return geo.class_compound(sieve)
    return None


def _class_name(sieve):
    txt = ("%g" % sieve).replace(".", "_").replace("-", "m")
    return f"D{txt}"


def outputs(obj):
    """{"matrix": obj, "fem": obj, "aggregates": {D_i: obj}} of a Mesostructure."""
    out = {"matrix": None, "fem": None, "aggregates": {}}
    for o in obj.Group:
        role = getattr(o, "Role", "")
        if role == "aggregate":
            out["aggregates"][_q(o.Sieve)] = o
        elif role in ("matrix", "fem"):
            out[role] = o
    return out


def _make_output(doc, obj, role, sieve=None):
    name = {"matrix": "Matrix", "fem": "FEM"}.get(role) or _class_name(sieve)
    o = doc.addObject("Part::FeaturePython", f"{obj.Name}_{name}")
    OutputProxy(o)
    o.Role = role
    if sieve is not None:
        o.Sieve = float(sieve)
        o.Label = f"{obj.Label} aggregates D={sieve:g} mm"
    else:
        o.Label = f"{obj.Label} {'matrix' if role == 'matrix' else 'FEM compound'}"
    _attach_view_provider(o, OUTPUT_TYPE)
    return o


def _update_outputs(obj, geo, create=True, progress=None, meso=None):
    """Make the outputs match ``geo``: set their shapes, add missing ones; returns the outputs of classes that
    are gone (taken out of the Group; the caller removes them). ``progress(done, message)`` is called before each
    output (``meso``: the packing, when the caller has it, so it is not parsed again)."""
    doc = obj.Document
    have = outputs(obj)
    group = list(obj.Group)
    wanted = [("matrix", None)] + [("aggregate", c) for c in geo.classes()] + [("fem", None)]
    keep = []
    new_id = packing_id(obj)
    for k, (role, sieve) in enumerate(wanted):
        if progress is not None:
            what = {"matrix": "the matrix", "fem": "the FEM compound"}.get(role) or f"aggregates D={sieve:g} mm"
            progress(k / len(wanted), f"writing the document objects: {what}")
        o = have["aggregates"].get(float(sieve)) if role == "aggregate" else have[role]
        if o is None:
            if not create:
                continue
            o = _make_output(doc, obj, role, sieve)
            group.append(o)
        shape = _output_shape(geo, role, sieve)
        old_id = getattr(o, "PackingId", "")
        # FreeCAD 1.x re-maps the element names of every shape assigned, which marks the references of the FEM
        # objects to it missing ("?Solid2"): assign only a shape that really changed. A shape built from the
        # packing it was built from before (a recompute, a reopened document) is the same geometry: kept.
        if o.Shape.isNull() or not old_id:
            changed = not o.Shape.isSame(shape)
        else:
            changed = old_id != new_id
        # (already set before the transaction by _replace_shapes_outside_undo: not again, the transaction would
        # copy it)
        assign = changed and (o.Shape.isNull() or not o.Shape.isSame(shape))
        detached = []
        if assign and role == "fem" and old_id:
            detached = detach_role_references(o)
        if assign:
            try:
                o.Shape = shape
            except BaseException:
                for d, refs in detached:
                    d.References = refs
                raise
        if role == "fem" and (changed or not getattr(o, "Boundaries", None)):
            if progress is not None:
                progress((k + 0.5) / len(wanted), "writing the document objects: naming the box faces")
            _set_boundaries(obj, o, meso)
        o.Count = geo.count(role, sieve) if hasattr(geo, "count") else len(o.Shape.Solids)
        if "PackingId" not in o.PropertiesList:
            _add(o, "App::PropertyString", "PackingId", "Base", "Identifies the packing the shape was built from", 1)
        o.PackingId = new_id
        o.purgeTouched()
        if role == "fem" and old_id and old_id != o.PackingId:
            follow_fem_compound(o, detached)
        keep.append(o)
    stale = []
    if create:
        stale = [o for o in group if o not in keep and getattr(o, "Role", "") == "aggregate"]
        obj.Group = keep  # (setting it makes the view provider colour the outputs, GUI only)
    return stale


def is_mesostructure(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == TYPE


def _set_boundaries(meso_obj, fem_obj, meso=None):
    """Name the box faces and corners of the FEM compound (property ``Boundaries``: x0..z1 -> "Face3,Face8",
    c000..c111 -> "Vertex5"), for constraints and mesh groups; of a cylinder specimen its faces (bottom, top,
    mantle -> "Face1")."""
    from ..geometry import specimen_boundary_names
    _add(fem_obj, "App::PropertyMap", "Boundaries", "Base",
         "Box faces (x0, x1, y0, y1, z0, z1) and corners (c000..c111) of the compound, or a cylinder's bottom, top "
         "and mantle: their element names", 1)
    m = meso if meso is not None else meso_obj.Proxy.mesostructure(meso_obj)
    if m is None:
        return
    names = specimen_boundary_names(fem_obj.Shape, m)
    fem_obj.Boundaries = {k: (",".join(v) if isinstance(v, list) else v) for k, v in names.items()}


def boundary_elements(fem_obj, name):
    """The element names of a named boundary of a FEM compound ("x0", ..., "c000", ...) as a tuple."""
    text = dict(getattr(fem_obj, "Boundaries", {}) or {}).get(name, "")
    return tuple(e for e in text.split(",") if e)


def packing_id(obj, text=None):
    """A short identifier of the Mesostructure's stored packing (sha1 of ``Packing``, or of ``text``)."""
    import hashlib
    return hashlib.sha1(((obj.Packing if text is None else text) or "").encode()).hexdigest()[:16]


#: {(document name, output name): {packing id: shape}}: the shapes of the last packings of each output whose shape
#: was replaced outside the undo transaction (handles, not copies), for OutputProxy.onChanged on undo/redo
_SHAPES = {}
_SHAPES_KEEP = 3


def _remember_shape(o, pid, shape):
    d = _SHAPES.setdefault((o.Document.Name, o.Name), {})
    d.pop(pid, None)
    d[pid] = shape
    while len(d) > _SHAPES_KEEP:
        d.pop(next(iter(d)))


def _replace_shapes_outside_undo(obj, geo, new_id, progress=None):
    """Before the run's transaction: give the existing outputs whose packing changes their new shape, so that the
    transaction records no copy of the old one (FreeCAD 0.20's undo copies a replaced shape in full; Example
    5.1: 2.9 s unloaded, 8 s loaded). Both shapes are kept (:data:`_SHAPES`, handles): an undo brings back the
    output's ``PackingId`` (in the transaction), and :meth:`OutputProxy.onChanged` the shape of that packing.
    The FEM compound is left to the transaction when other objects refer to it (their references are taken off
    and set again inside it). Returns the outputs whose shapes were set."""
    have = outputs(obj)
    wanted = [("matrix", None)] + [("aggregate", c) for c in geo.classes()] + [("fem", None)]
    done = []
    for k, (role, sieve) in enumerate(wanted):
        o = have["aggregates"].get(float(sieve)) if role == "aggregate" else have[role]
        if o is None or o.Shape.isNull():
            continue
        old_id = getattr(o, "PackingId", "")
        if not old_id or old_id == new_id:
            continue
        if role == "fem" and any(x.Name != obj.Name for x in o.InList):
            continue
        if progress is not None:
            what = {"matrix": "the matrix", "fem": "the FEM compound"}.get(role) or f"aggregates D={sieve:g} mm"
            progress(0.96 + 0.035 * k / len(wanted), f"writing the document objects: {what}")
        shape = _output_shape(geo, role, sieve)
        _remember_shape(o, old_id, o.Shape)
        o.Shape = shape
        _remember_shape(o, new_id, shape)
        done.append(o)
    return done


def _ref_names(role, n_solids):
    if role == "matrix":
        return ("Solid1",)
    if role == "aggregates":
        return tuple(f"Solid{k}" for k in range(2, n_solids + 1))
    return None


#: MesoPackRole of the uniaxial test's displacement constraints -> the named boundary (``Boundaries`` key) each
#: one holds: the base (z0) in z, the base corner c000 in x and y, the base corner c100 in y, the top (z1)
#: displaced in z (``fem.analysis.make_fem_analysis(load="uniaxial")``)
LOAD_ROLES = {"load_base": "z0", "load_top": "z1", "load_corner_xy": "c000", "load_corner_y": "c100"}
_ROLES = ("matrix", "aggregates") + tuple(LOAD_ROLES)


def _box(fem_obj):
    """(origin, size) of the stored packing of the Mesostructure the FEM compound belongs to, or None."""
    src = source_of(fem_obj)
    meso = src.Proxy.mesostructure(src) if src is not None else None
    if meso is None:
        return None
    return [float(v) for v in meso.origin], [float(v) for v in meso.size]


def _nearest_base_vertex(fem_obj, key, box):
    """The name of the vertex of the base faces (z0) nearest to the base corner ``key`` ("c000", "c100"), for a
    compound that has no vertex at that corner; None when there is no base face or box."""
    faces = boundary_elements(fem_obj, "z0")
    if box is None or not faces:
        return None
    origin, size = box
    corner = FreeCAD.Vector(*(o + int(c) * s for o, c, s in zip(origin, key[1:], size)))
    shape = fem_obj.Shape
    best = min((v for f in faces for v in shape.getElement(f).Vertexes), key=lambda v: (v.Point - corner).Length)
    name = next((f"Vertex{k}" for k, v in enumerate(shape.Vertexes, 1) if v.isSame(best)), None)
    if not name:
        return None
    p = best.Point
    FreeCAD.Console.PrintWarning(
        f"MesoPack: {fem_obj.Label} has no vertex at the corner {key} ({corner.x:g}, {corner.y:g}, {corner.z:g}): "
        f"the support is put on {name} at ({p.x:g}, {p.y:g}, {p.z:g}), the base vertex nearest to it\n")
    return name


def load_ref_names(fem_obj, role, box=None):
    """The element names of the FEM compound that the displacement constraint of a ``load_*`` role references
    (:data:`LOAD_ROLES`, from the compound's ``Boundaries``): the box face's faces, or the corner's vertex; a
    corner that ``Boundaries`` does not name (an aggregate cut through it) is replaced by the base vertex nearest
    to it, with a warning. ``box``: (origin, size), default the Mesostructure's. None for another role; an empty
    tuple when the compound has no such face or vertex."""
    key = LOAD_ROLES.get(role)
    if key is None:
        return None
    names = boundary_elements(fem_obj, key)
    if names or not key.startswith("c"):
        return names
    name = _nearest_base_vertex(fem_obj, key, box if box is not None else _box(fem_obj))
    return (name,) if name else ()


#: The base-corner supports reference a small helper object's vertices, not the compound's: a Part::Feature whose
#: shape is one vertex per corner (Vertex1: c000, Vertex2: c100), linked to the compound by ``MesoPackCompound``
#: (role "load_points"). FEM's displacement constraint on a vertex computes the volume of the whole shape it
#: references (its symbol's scale) at every change and recompute: 4.1 s each for a compound of 2,396 aggregates,
#: which held the window at every re-pack; FEM's writer finds the mesh node at the vertex by its position.
CORNER_ROLES = ("load_corner_xy", "load_corner_y")
SUPPORT_POINTS_ROLE = "load_points"


def support_points_shape(fem_obj, box=None):
    """The helper's shape for the FEM compound ``fem_obj``: a compound of one vertex per base corner of
    :data:`CORNER_ROLES`, at the compound's own corner vertex (:func:`load_ref_names`: the named corner or the
    base vertex nearest to it); None when one cannot be found."""
    import Part
    box = box if box is not None else _box(fem_obj)
    pts = []
    for role in CORNER_ROLES:
        names = load_ref_names(fem_obj, role, box)
        if not names:
            return None
        pts.append(fem_obj.Shape.getElement(names[0]).Point)
    return Part.Compound([Part.Vertex(p) for p in pts])


def corner_reference(helper, role):
    """The reference of the corner support ``role`` on the helper: (helper, ("VertexK",))."""
    return (helper, (f"Vertex{CORNER_ROLES.index(role) + 1}",))


def _follow_points(o, fem_obj, box):
    """The helper's vertices after a rebuild: the new compound's corners (its shape set only when they moved)."""
    shape = support_points_shape(fem_obj, box)
    if shape is None:
        FreeCAD.Console.PrintWarning(f"MesoPack: {fem_obj.Label} has no base corner vertex: {o.Label} is kept "
                                     "where it was\n")
        return False
    old = o.Shape
    same = not old.isNull() and len(old.Vertexes) == len(shape.Vertexes) and all(
        (a.Point - b.Point).Length <= 1e-12 for a, b in zip(old.Vertexes, shape.Vertexes))
    if not same:
        o.Shape = shape
    return True


def _follow_top(o, box):
    """The top constraint's displacement after a rebuild: ``MesoPackStrain`` times the new height."""
    strain = getattr(o, "MesoPackStrain", None)
    if strain is None or box is None or "zDisplacement" not in o.PropertiesList:
        return
    value = float(strain) * box[1][2]
    old = o.zDisplacement
    if not _close(float(getattr(old, "Value", old)), value):
        o.zDisplacement = value


def detach_role_references(fem_obj):
    """Before the FEM compound ``fem_obj`` gets a new shape: take the references of MesoPack's mesh groups,
    materials and load constraints (``MesoPackRole``) to it off; :func:`follow_fem_compound` sets them again
    (pass it what this returns). FreeCAD 1.x updates every element reference to a shape that is replaced: with
    216 aggregates the assignment took 8.4 s with the references on, 0.03 s without (and 0.17 s to set them
    again).

    Returns [(object, its references before)]."""
    detached = []
    for o in list(dict.fromkeys(fem_obj.InList)):
        if getattr(o, "MesoPackRole", "") not in _ROLES:
            continue
        refs = list(getattr(o, "References", None) or [])
        others = [r for r in refs if r[0] != fem_obj]
        if len(others) != len(refs):
            o.References = others
            detached.append((o, refs))
    return detached


def emptied_meshes(obj):
    """The Gmsh mesh objects of ``obj``'s FEM compound that were emptied by a rebuild and not remeshed since."""
    out = []
    for o in getattr(obj, "Group", []) or []:
        if getattr(o, "Role", "") != "fem":
            continue
        for m in o.InList:
            if m.isDerivedFrom("Fem::FemMeshObject") and str(getattr(m, "MesoPackState", "")).startswith("Empty") \
                    and m.FemMesh.VolumeCount == 0:
                out.append(m)
    return out


def mark_emptied_meshes(obj):
    """Mark the emptied meshes touched again after the run's recompute (which cleared the mark): the tree shows
    them as needing work. (A later recompute clears it again, as in FEM: a Gmsh mesh object's recompute does not
    mesh; their ``MesoPackState`` still says it.)"""
    for m in emptied_meshes(obj):
        m.touch()


def follow_fem_compound(fem_obj, detached=()):
    """After the FEM compound ``fem_obj`` got a new shape: point the references of every object with a
    ``MesoPackRole`` to the new compound (also those :func:`detach_role_references` took off: ``detached``):
    MesoPack's mesh groups and materials to its solids, the load constraints to the faces and corners its
    ``Boundaries`` names (set before this is called; :func:`load_ref_names`), and the top constraint's
    displacement to its ``MesoPackStrain`` times the new height; empty the meshes of the Gmsh mesh objects that
    mesh it (they need a remesh: their mesh is of the old geometry), and warn, naming them, about other objects
    whose references name solids the new compound does not have.

    Returns {"updated": [names], "emptied": [names], "stale": [names]}."""
    n = fem_obj.Shape.countElement("Solid")
    out = {"updated": [], "emptied": [], "stale": []}
    detached_objs = [o for o, _refs in detached]
    box = []  # the Mesostructure's (origin, size), read once when a load constraint needs it
    for o in list(dict.fromkeys(list(fem_obj.InList) + detached_objs)):
        if o.isDerivedFrom("Fem::FemMeshObject"):
            try:
                o.FemMesh = type(o.FemMesh)()
                if "MesoPackReport" in o.PropertiesList:
                    o.MesoPackReport = ""
                if "MesoPackState" in o.PropertiesList:
                    o.MesoPackState = MESH_EMPTIED.format(label=fem_obj.Label)
                o.touch()
                out["emptied"].append(o.Name)
            except Exception as e:  # noqa: BLE001
                FreeCAD.Console.PrintWarning(f"MesoPack: could not empty the mesh of {o.Label}: {e}\n")
        if getattr(o, "MesoPackRole", "") == SUPPORT_POINTS_ROLE:
            if not box:
                box.append(_box(fem_obj))
            if _follow_points(o, fem_obj, box[0]):
                out["updated"].append(o.Name)
            continue
        refs = getattr(o, "References", None)
        if not refs and o not in detached_objs:
            continue
        refs = list(refs or [])
        role = getattr(o, "MesoPackRole", "")
        names = _ref_names(role, n)
        if names is None and role in LOAD_ROLES:
            if not box:
                box.append(_box(fem_obj))
            names = load_ref_names(fem_obj, role, box[0])
            if not names:
                FreeCAD.Console.PrintWarning(f"MesoPack: {fem_obj.Label} names no {LOAD_ROLES[role]}: {o.Label} "
                                             "references nothing\n")
            if role == "load_top":
                _follow_top(o, box[0])
        if names is not None:
            others = [r for r in refs if r[0] != fem_obj]
            o.References = others + ([(fem_obj, names)] if names else [])
            out["updated"].append(o.Name)
            continue
        # FreeCAD 1.x marks a reference whose element it lost "?Solid7"
        missing = [sub for r in refs if r[0] == fem_obj for sub in r[1] if str(sub).startswith("?") or (
                   str(sub).startswith("Solid") and str(sub)[5:].isdigit() and int(str(sub)[5:]) > n)]
        if missing:
            out["stale"].append(o.Name)
            FreeCAD.Console.PrintWarning(
                f"MesoPack: {o.Label} references {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''} "
                f"of {fem_obj.Label}, which now has {n} solids: update its references\n")
    if out["updated"] or out["emptied"]:
        FreeCAD.Console.PrintMessage(
            f"MesoPack: {fem_obj.Label} was rebuilt ({n} solids): references of {len(out['updated'])} FEM "
            f"objects updated, {len(out['emptied'])} mesh(es) emptied (remesh them)\n")
    return out


# ================================================================================================= factory
def make_mesostructure(doc, mix, name="Mesostructure", seed=None):
    """Add a Mesostructure object holding ``mix`` (a Mix or a mix dict); ``seed`` overrides the mix's seed.
    Returns the object, not yet recomputed (call ``obj.Proxy.run(obj)`` or ``doc.recompute()``)."""
    obj = doc.addObject("Part::FeaturePython", name)
    MesostructureProxy(obj)
    try:
        obj.Proxy.set_mix(obj, mix)
        if seed is not None:
            obj.Seed = int(seed)
    except Exception:
        doc.removeObject(obj.Name)
        raise
    _attach_view_provider(obj, TYPE)
    return obj


# ================================================================================================= view providers
# They are the GUI layer's (freecad.mesopack.gui.view_providers), which registers them here when it is imported.

#: {proxy Type: view-provider class}, filled by :func:`register_view_provider` (GUI only)
VIEW_PROVIDERS = {}

#: class names that documents saved before the view providers moved to gui/view_providers.py store with this
#: module's path -> the proxy Type whose registered view provider they now are
_MOVED_VIEW_PROVIDERS = {"ViewProviderMesostructure": TYPE, "ViewProviderOutput": OUTPUT_TYPE}


def register_view_provider(type_name, cls):
    """Make ``cls`` (called with a ViewObject) the view provider of the objects whose proxy Type is ``type_name``."""
    VIEW_PROVIDERS[type_name] = cls


def _attach_view_provider(obj, type_name):
    """With the GUI up: give ``obj`` the view provider registered for ``type_name``."""
    if not FreeCAD.GuiUp:
        return None
    cls = VIEW_PROVIDERS.get(type_name)
    if cls is None:
        FreeCAD.Console.PrintWarning(f"MesoPack: no view provider registered for {type_name} objects "
                                     f"(freecad.mesopack.gui.view_providers was not imported): {obj.Name} gets "
                                     f"FreeCAD's default one\n")
        return None
    return cls(obj.ViewObject)


def __getattr__(name):
    """Module attributes not found otherwise (PEP 562): FreeCAD restores a view provider saved as
    ``module="freecad.mesopack.objects.mesostructure" class="ViewProviderMesostructure"`` (documents saved before
    the view providers moved to the GUI layer) by importing this module and getting the class from it."""
    type_name = _MOVED_VIEW_PROVIDERS.get(name)
    if type_name is not None and type_name in VIEW_PROVIDERS:
        return VIEW_PROVIDERS[type_name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
