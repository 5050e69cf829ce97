"""The task panel's model: the values of the panel as plain Python, without any widget.

``PanelModel`` holds what the user typed (numbers for the scalar fields, raw text for the table cells), turns it
into a mix dict (``to_mix_dict``) and validates it with :func:`freecad.mesopack.core.mix_from_dict`
(``validate``). Table cells are checked one by one first, so that the panel can mark the offending cell and say
why. Nothing here imports Qt or FreeCAD: the model is tested with plain pytest (``tests/gui/test_model.py``).

Also here: reading pasted spreadsheet text and CSV files (``parse_table_text``), writing a mix as a TOML file
that :func:`freecad.mesopack.core.load_mix` reads (``mix_to_toml``, ``save_mix_toml``, from core.mix), and the
numbers shown after a run (``achieved_grading``: the simulated grading curve against the target, per-class counts
and errors).
"""

from __future__ import annotations

import copy
import csv
import io
import math
import re
import warnings

from ..core.mix import mix_to_toml, save_mix_toml

__all__ = ["PanelModel", "CellError", "ValidationResult", "parse_number", "parse_table_text", "achieved_grading",
           "ALL_CLASSES", "FIELD_KEYS", "mix_to_toml", "save_mix_toml"]

#: what the class cell of a shapes row holds when the prototypes apply to every class without rows of its own
ALL_CLASSES = "all"

#: scalar fields of the model, in the panel's order
FIELD_KEYS = ("size_x", "size_y", "size_z", "boundary", "volume_fraction", "min_gap", "wall_gap", "n_max",
              "dislocation", "densify", "seed", "grading_type", "dmax", "a", "interpolation", "tail_type",
              "tail_dmax", "tail_a", "dmin", "range_max", "classes")

#: the panel field of a MixError's ``key`` (``err.key``, a path into the mix): the longest entry that is the key or
#: a prefix of it (followed by "." or "[") wins; a key not listed here marks no field
_KEY_FIELDS = {
    "specimen.size": "size_x", "specimen.boundary": "boundary", "specimen.shape": "boundary",
    "specimen.diameter": "size_x", "specimen.height": "size_z",
    "packing.volume_fraction": "volume_fraction", "packing.min_gap": "min_gap", "packing.wall_gap": "wall_gap",
    "packing.n_max": "n_max", "packing.seed": "seed", "packing.dislocation": "dislocation",
    "packing.densify": "densify",
    "grading.type": "grading_type", "grading.dmax": "dmax", "grading.a": "a", "grading.interpolation": "interpolation",
    "grading.tail": "tail_type", "grading.tail.dmax": "tail_dmax", "grading.tail.a": "tail_a",
    "grading.size_range": "dmin", "grading.classes": "classes", "grading.class_step": "classes",
    "grading.sieves": "sieves", "shapes": "shapes",
}


def _tr(text):
    """Mark a message for translation (the panel translates it with the "MesoPack" context)."""
    try:
        import FreeCAD
        if getattr(FreeCAD, "GuiUp", False):
            return FreeCAD.Qt.translate("MesoPack", text)
    except Exception:  # noqa: BLE001 - outside FreeCAD, or FreeCAD without Qt: keep the English text
        pass
    return text


def _core():
    from freecad.mesopack.core import mix as mixmod
    return mixmod


class CellError:
    """A table cell that is not valid: ``table`` ("sieves" or "shapes"), ``row``, ``col``, ``reason``."""

    __slots__ = ("table", "row", "col", "reason")

    def __init__(self, table, row, col, reason):
        self.table, self.row, self.col, self.reason = table, row, col, reason

    def __repr__(self):
        return f"CellError({self.table!r}, {self.row}, {self.col}, {self.reason!r})"


class ValidationResult:
    """``ok``; ``mix`` (a Mix or None); ``message`` (one line, "" when ok); ``cells`` ([CellError]);
    ``fields`` (names of the scalar fields the message is about); ``warnings`` ([str], shape warnings)."""

    def __init__(self, mix=None, message="", cells=(), fields=(), warns=()):
        self.mix = mix
        self.message = message
        self.cells = list(cells)
        self.fields = list(fields)
        self.warnings = list(warns)

    @property
    def ok(self):
        return self.mix is not None and not self.cells and not self.message


_NUM_RE = re.compile(r"^\s*([-+]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][-+]?\d+)?)\s*(mm|%)?\s*$")


def parse_number(text):
    """A number typed or pasted into a cell: "12.5", "12,5", "12.5 mm", "97 %". Returns float or None."""
    if isinstance(text, bool):
        return None
    if isinstance(text, (int, float)):
        return float(text) if math.isfinite(text) else None
    if text is None:
        return None
    m = _NUM_RE.match(str(text))
    if not m:
        return None
    try:
        v = float(m.group(1).replace(",", "."))
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _fmt(x):
    """A number as the panel shows it in a cell."""
    return f"{float(x):.10g}"


def parse_table_text(text, ncols):
    """Rows of ``ncols`` cells from text pasted from a spreadsheet or read from a CSV file.

    Columns are separated by tabs, semicolons or commas (commas only when no tab or semicolon is present, so
    that "12,5" stays a decimal comma in tab/semicolon separated text). Empty lines and header lines (no number
    in the first cell) are skipped. Short rows are padded with "", long rows cut. Returns a list of lists of str.
    """
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = [ln for ln in text.split("\n") if ln.strip()]
    if not lines:
        return []
    sample = "\n".join(lines)
    if "\t" in sample:
        delim = "\t"
    elif ";" in sample:
        delim = ";"
    elif "," in sample:
        delim = ","
    else:
        delim = None
    rows = []
    if delim is None:
        raw = [ln.split() for ln in lines]
    else:
        raw = list(csv.reader(io.StringIO(sample), delimiter=delim))
    for cells in raw:
        cells = [c.strip() for c in cells]
        if not any(cells):
            continue
        if rows == [] and parse_number(cells[0]) is None and cells[0].lower() not in (ALL_CLASSES, "*"):
            continue  # a header line
        cells = (cells + [""] * ncols)[:ncols]
        rows.append(cells)
    return rows


class PanelModel:
    """Values of the task panel. Scalars in ``values`` (mm for lengths), table cells as text in ``sieves``
    ([[sieve, passing]]) and ``shapes`` ([[class, L, I, E, share]]); keys the panel does not show (origin,
    max_time, name, description) are kept in ``extra`` and written back unchanged."""

    SIEVE_COLS = 2
    SHAPE_COLS = 5

    def __init__(self):
        self.values = {
            "size_x": 60.0, "size_y": 60.0, "size_z": 60.0, "boundary": "inside",
            "volume_fraction": 0.3, "min_gap": 0.1, "wall_gap": 0.1, "n_max": 100,
            "dislocation": True, "densify": True, "seed": 1,
            "grading_type": "fuller", "dmax": 16.0, "a": 12.0, "interpolation": "linear",
            "tail_type": "", "tail_dmax": 22.4, "tail_a": 12.0,
            "dmin": 8.0, "range_max": 16.0, "classes": "12, 8",
        }
        self.sieves = [["16", "100"], ["12.5", "88"], ["8", "69.6"], ["4", "40"]]
        self.shapes = [[ALL_CLASSES, "2", "1.5", "1", "1"]]
        self.extra = {"specimen": {"origin": [0.0, 0.0, 0.0]}, "packing": {"max_time": 0.0}, "top": {}}

    # ------------------------------------------------------------------ from a mix dict
    @classmethod
    def from_mix_dict(cls, d):
        """A model showing the mix dict ``d`` (canonical or not; it should be valid)."""
        m = cls()
        d = copy.deepcopy(d)
        sp, pk, g = d.get("specimen", {}), d.get("packing", {}), d.get("grading", {})
        v = m.values
        if sp.get("shape") == "cylinder":
            # a cast cylinder: the panel's boundary choice "cylinder", its length field the diameter
            d0, h0 = float(sp.get("diameter", 60.0)), float(sp.get("height", 120.0))
            size = [d0, d0, h0]
            v["boundary"] = "cylinder"
        else:
            size = sp.get("size", [60.0] * 3)
            v["boundary"] = sp.get("boundary", "inside")
        if isinstance(size, (int, float)):
            size = [size] * 3
        v["size_x"], v["size_y"], v["size_z"] = (float(x) for x in size)
        m.extra["specimen"] = {k: sp[k] for k in sp if k not in ("size", "boundary", "shape", "diameter", "height")}
        for k, default in (("volume_fraction", 0.3), ("min_gap", 0.0), ("wall_gap", 0.0)):
            v[k] = float(pk.get(k, default))
        v["n_max"] = int(pk.get("n_max", 100))
        v["seed"] = int(pk.get("seed", 1))
        v["dislocation"] = bool(pk.get("dislocation", True))
        v["densify"] = bool(pk.get("densify", True))
        m.extra["packing"] = {k: pk[k] for k in pk if k not in
                              ("volume_fraction", "min_gap", "wall_gap", "n_max", "seed", "dislocation",
                               "densify")}
        m.extra["top"] = {k: d[k] for k in ("name", "description", "voids") if k in d}

        v["grading_type"] = g.get("type", "fuller")
        v["interpolation"] = g.get("interpolation", "linear")
        if "dmax" in g:
            v["dmax"] = float(g["dmax"])
        if "a" in g:
            v["a"] = float(g["a"])
        tail = g.get("tail")
        if isinstance(tail, dict):
            v["tail_type"] = tail.get("type", "")
            v["tail_dmax"] = float(tail.get("dmax", v["tail_dmax"]))
            v["tail_a"] = float(tail.get("a", v["tail_a"]))
        else:
            v["tail_type"] = ""
        if "sieves" in g:
            rows = sorted(([float(s), float(p)] for s, p in g["sieves"]), reverse=True)
            m.sieves = [[_fmt(s), _fmt(p)] for s, p in rows]
        try:
            mix = _core().mix_from_dict(d)
        except Exception:  # noqa: BLE001 - show what we can of an invalid dict
            mix = None
        if mix is not None:
            v["dmin"], v["range_max"] = mix.dmin, mix.dmax
            classes = mix.classes
        else:
            rng = g.get("size_range", [v["dmin"], v["range_max"]])
            v["dmin"], v["range_max"] = float(rng[0]), float(rng[1])
            classes = sorted((float(c) for c in g.get("classes", [])), reverse=True)
        v["classes"] = ", ".join(_fmt(c) for c in classes)

        rows = []
        shapes = d.get("shapes", [])
        if isinstance(shapes, dict):
            shapes = [shapes]
        for s in shapes:
            protos = s.get("prototypes", [])
            cl = s.get("classes")
            covers_all = (cl is None or (classes and len(shapes) == 1 and
                                         sorted(float(c) for c in cl) == sorted(classes)))
            keys = [ALL_CLASSES] if covers_all else [_fmt(c) for c in cl]
            for key in keys:
                for p in protos:
                    r = list(p.get("ratios", [1, 1, 1]))
                    rows.append([key] + [_fmt(x) for x in r] + [_fmt(p.get("share", 1.0))])
        if rows:
            m.shapes = rows
        return m

    # ------------------------------------------------------------------ cells
    def class_list(self):
        """The class diameters typed in the "classes" field (descending), or None when one is not a number."""
        parts = [p for p in re.split(r"[,;\s]+", str(self.values["classes"]).strip()) if p]
        if not parts:
            return None
        out = []
        for p in parts:
            x = parse_number(p)
            if x is None:
                return None
            out.append(x)
        return sorted(out, reverse=True)

    def sieve_cell_errors(self):
        errs = []
        parsed = []
        for i, row in enumerate(self.sieves):
            s, p = parse_number(row[0]), parse_number(row[1])
            if s is None:
                errs.append(CellError("sieves", i, 0, _tr("sieve size must be a number of mm")))
            elif s <= 0:
                errs.append(CellError("sieves", i, 0, _tr("sieve size must be positive")))
            if p is None:
                errs.append(CellError("sieves", i, 1, _tr("passing must be a number of %")))
            elif not 0.0 <= p <= 100.0:
                errs.append(CellError("sieves", i, 1, _tr("passing must lie between 0 and 100 %")))
            if s is not None and p is not None and s > 0 and 0.0 <= p <= 100.0:
                parsed.append((s, p, i))
        seen = {}
        for s, _p, i in parsed:
            if s in seen:
                errs.append(CellError("sieves", i, 0, _tr("this sieve size appears twice")))
            seen[s] = i
        ordered = sorted(parsed)
        for (s0, p0, _i0), (s1, p1, i1) in zip(ordered, ordered[1:]):
            if p1 < p0 and s1 != s0:
                errs.append(CellError("sieves", i1, 1, _tr(
                    "passing must not fall as the sieve grows ({p0:g} % at {s0:g} mm, {p1:g} % at {s1:g} mm)").format(
                        p0=p0, s0=s0, p1=p1, s1=s1)))
        if len(self.sieves) < 2 and self.values["grading_type"] == "sieve":
            errs.append(CellError("sieves", max(0, len(self.sieves) - 1), 0,
                                  _tr("a sieve table needs at least two rows")))
        return errs

    def _shape_groups(self):
        """(groups {key: [(row, ratios, share_text)]} in order, cell errors)."""
        errs = []
        classes = self.class_list() or []
        groups = {}
        for i, row in enumerate(self.shapes):
            key_text = str(row[0]).strip()
            if key_text.lower() in (ALL_CLASSES, "*", "", _tr(ALL_CLASSES).lower()):
                key = ALL_CLASSES
            else:
                c = parse_number(key_text)
                match = [x for x in classes if c is not None and abs(x - c) < 1e-9]
                if not match:
                    errs.append(CellError("shapes", i, 0, _tr("not one of the classes ({classes}) or 'all'").format(
                        classes=", ".join(_fmt(x) for x in classes))))
                    continue
                key = match[0]
            ratios = []
            for j in (1, 2, 3):
                x = parse_number(row[j])
                if x is None:
                    errs.append(CellError("shapes", i, j, _tr("axis ratio must be a number")))
                elif x < 1.0:
                    errs.append(CellError("shapes", i, j, _tr("axis ratios must be at least 1 (E = 1 is the "
                                                              "smallest axis)")))
                ratios.append(x)
            groups.setdefault(key, []).append((i, ratios, row[4]))
        for key, items in groups.items():
            shares = []
            for i, _r, st in items:
                if str(st).strip() == "" and len(items) == 1:
                    shares.append(1.0)
                    continue
                x = parse_number(st)
                if x is None:
                    errs.append(CellError("shapes", i, 4, _tr("share must be a number between 0 and 1")))
                elif not 0.0 <= x <= 1.0:
                    errs.append(CellError("shapes", i, 4, _tr("share must lie between 0 and 1")))
                shares.append(x)
            if all(x is not None for x in shares) and abs(sum(shares) - 1.0) > 1e-6:
                if key == ALL_CLASSES:
                    text = _tr("the shares of all classes sum to {total:.4g}, not 1").format(total=sum(shares))
                else:
                    text = _tr("the shares of {size} mm sum to {total:.4g}, not 1").format(size=_fmt(key),
                                                                                           total=sum(shares))
                for i, _r, _st in items:
                    errs.append(CellError("shapes", i, 4, text))
        return groups, errs

    def cell_errors(self):
        """Every invalid table cell ([CellError]); the sieve table counts only for a sieve grading."""
        errs = []
        if self.values["grading_type"] == "sieve":
            errs += self.sieve_cell_errors()
        errs += self._shape_groups()[1]
        if not self.shapes:
            errs.append(CellError("shapes", 0, 0, _tr("give at least one prototype")))
        return errs

    # ------------------------------------------------------------------ to a mix dict
    def to_mix_dict(self):
        """The mix dict of the current values (cells that are not numbers become None / are left out; call
        ``validate`` for the checks)."""
        v = self.values
        if v["boundary"] == "cylinder":  # a cast cylinder: diameter in the length field, height in the height's
            spec = dict(self.extra.get("specimen", {}), shape="cylinder", diameter=float(v["size_x"]),
                        height=float(v["size_z"]), boundary="inside")
        else:
            spec = dict(self.extra.get("specimen", {}), size=[float(v["size_x"]), float(v["size_y"]),
                                                              float(v["size_z"])], boundary=v["boundary"])
        d = {
            "specimen": spec,
            "packing": dict(self.extra.get("packing", {}), volume_fraction=float(v["volume_fraction"]),
                            min_gap=float(v["min_gap"]), wall_gap=float(v["wall_gap"]), n_max=int(v["n_max"]),
                            dislocation=bool(v["dislocation"]), densify=bool(v["densify"]), seed=int(v["seed"])),
        }
        g = {"type": v["grading_type"], "interpolation": v["interpolation"]}
        if v["grading_type"] in ("fuller", "bolomey"):
            g["dmax"] = float(v["dmax"])
            if v["grading_type"] == "bolomey":
                g["a"] = float(v["a"])
        else:
            g["sieves"] = [[parse_number(s), parse_number(p)] for s, p in self.sieves]
            if v["tail_type"] in ("fuller", "bolomey"):
                t = {"type": v["tail_type"], "dmax": float(v["tail_dmax"])}
                if v["tail_type"] == "bolomey":
                    t["a"] = float(v["tail_a"])
                g["tail"] = t
        g["size_range"] = [float(v["dmin"]), float(v["range_max"])]
        cl = self.class_list()
        g["classes"] = cl if cl is not None else []
        d["grading"] = g
        groups, _errs = self._shape_groups()
        shapes = []
        for key, items in groups.items():
            protos = []
            for _i, ratios, st in items:
                share = 1.0 if (str(st).strip() == "" and len(items) == 1) else parse_number(st)
                protos.append({"ratios": ratios, "share": share})
            entry = {"prototypes": protos}
            if key != ALL_CLASSES:
                entry["classes"] = [key]
            shapes.append(entry)
        d["shapes"] = shapes
        d.update(copy.deepcopy(self.extra.get("top", {})))
        return d

    def validate(self):
        """Check every cell, then the whole mix with ``mix_from_dict``. Returns a :class:`ValidationResult`."""
        mixmod = _core()
        cells = self.cell_errors()
        if self.class_list() is None:
            return ValidationResult(None, _tr("class diameters must be numbers separated by commas"),
                                    cells, ["classes"])
        if cells:
            c = cells[0]
            if c.table == "sieves":
                msg = _tr("sieve table, row {row}: {reason}").format(row=c.row + 1, reason=c.reason)
            else:
                msg = _tr("shapes table, row {row}: {reason}").format(row=c.row + 1, reason=c.reason)
            return ValidationResult(None, msg, cells, [])
        d = self.to_mix_dict()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                mix = mixmod.mix_from_dict(d)
            except mixmod.MixError as e:
                return ValidationResult(None, str(e), [], self.fields_of_key(getattr(e, "key", None)))
            except (TypeError, ValueError) as e:  # defensive: a value the schema did not foresee
                return ValidationResult(None, str(e).splitlines()[0] if str(e) else type(e).__name__, [], [])
        warns = [str(w.message) for w in caught if issubclass(w.category, mixmod.ShapeWarning)]
        return ValidationResult(mix, "", [], [], warns)

    def grading_preview(self):
        """A Mix of the current grading with one spherical prototype for every class (for the curve and the
        class volumes while the shapes are not valid yet), or None when the grading itself is not valid."""
        mixmod = _core()
        if self.class_list() is None:
            return None
        if self.values["grading_type"] == "sieve" and self.sieve_cell_errors():
            return None
        d = self.to_mix_dict()
        d["shapes"] = [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return mixmod.Mix(d)
        except (mixmod.MixError, TypeError, ValueError):
            return None

    @staticmethod
    def fields_of_key(key):
        """The panel fields a MixError with ``err.key == key`` is about (``[]`` when none, or no key)."""
        if not key:
            return []
        best = None
        for k in _KEY_FIELDS:
            under = key == k or key.startswith(k + ".") or key.startswith(k + "[")
            if under and (best is None or len(k) > len(best)):
                best = k
        return [_KEY_FIELDS[best]] if best is not None else []

    def fill_classes(self, step):
        """Classes from dmin up to (not including) range_max in steps of ``step`` mm."""
        lo, hi = float(self.values["dmin"]), float(self.values["range_max"])
        if not step > 0 or not hi > lo:
            return
        n = int(math.floor((hi - lo) / step + 1e-9))
        cls = [lo + step * k for k in range(n + 1)]
        cls = [c for c in cls if c < hi - 1e-9]
        self.values["classes"] = ", ".join(_fmt(round(c, 9)) for c in sorted(cls, reverse=True))


# ------------------------------------------------------------------------------------------------------------
# mix files (TOML)

# the writer is core.mix's (the CLI's tools and the panel write the same files)


# ------------------------------------------------------------------------------------------------------------
# after a run


def achieved_grading(mix, meso):
    """Numbers for the results view: the achieved curve against the target, per-class counts and errors.

    ``mix`` is a Mix, ``meso`` a core Mesostructure. Returns a dict: ``sieves`` (ascending class sieves and dmax),
    ``target`` and ``achieved`` (passing % renormalised to the simulated range), ``max_error`` and
    ``mean_error`` (|achieved - target| in points of %, over the inner sieves), ``fraction`` (achieved) and
    ``target_fraction``, ``reached`` and ``missing`` (:func:`core.report.reached`), ``bulk_fraction`` (at least
    Dmax from every wall, from the packer's stats in the packing; None when they do not hold it), and ``classes``
    (per class, descending: sieve, target_count, count, target_volume, volume, volume_error_pct).
    """
    import numpy as np

    from freecad.mesopack.core.report import reached

    vols = meso.volumes() if len(meso) else np.zeros(0)
    sieve_of = np.asarray(meso.sieve, dtype=float) if len(meso) else np.zeros(0)
    targets = mix.class_targets()
    classes = []
    total = float(vols.sum())
    for t in targets:
        sel = np.abs(sieve_of - t["sieve"]) < 1e-6
        v = float(vols[sel].sum())
        tv = float(t["target_volume"])
        classes.append({"sieve": t["sieve"], "upper": t["upper"],
                        "target_count": int(sum(p["count"] for p in t["prototypes"])),
                        "count": int(sel.sum()), "target_volume": tv, "volume": v,
                        "volume_error_pct": (100.0 * (v - tv) / tv) if tv > 0 else 0.0})
    # the per-sieve errors are core.report's (the CLI's and the packer's numbers); the smallest class sieve
    # (0 % passing) and dmax (100 %) are added for the curve
    lo, hi = float(min(mix.classes)), float(mix.dmax)
    if len(meso):
        from freecad.mesopack.core.report import grading_errors
        ge = grading_errors(meso)
        inner = [r for r in ge["sieves"] if lo < r["sieve"] < hi]
        max_error, mean_error = (ge["max_error"], ge["mean_error"]) if inner else (0.0, 0.0)
    else:
        inner_s = sorted(float(c) for c in mix.classes if lo < c < hi)
        inner = [{"sieve": x, "target": float(t), "achieved": 0.0}
                 for x, t in zip(inner_s, np.atleast_1d(mix.target_passing(inner_s)))]
        max_error = max((r["target"] for r in inner), default=0.0)
        mean_error = (sum(r["target"] for r in inner) / len(inner)) if inner else 0.0
    sieves = [lo] + [r["sieve"] for r in inner] + [hi]
    target = [0.0] + [r["target"] for r in inner] + [100.0]
    achieved = [0.0] + [r["achieved"] for r in inner] + [100.0 if total > 0 else 0.0]
    st = meso.extra.get("stats") if isinstance(meso.extra, dict) else None
    ok, missing = reached(meso, st)
    bulk = st.get("bulk") if isinstance(st, dict) else None
    bulk_fraction = bulk.get("bulk_fraction") if isinstance(bulk, dict) else None
    return {"sieves": sieves, "target": target, "achieved": achieved,
            "max_error": max_error, "mean_error": mean_error, "reached": ok, "missing": missing,
            "bulk_fraction": bulk_fraction if isinstance(bulk_fraction, float) else None,
            "fraction": float(meso.volume_fraction()) if len(meso) else 0.0,
            "target_fraction": float(mix.volume_fraction), "count": int(len(meso)), "classes": classes}
