"""Mix files: the specimen, the grading curve, the size classes and the shapes of a packing job.

A mix is read from TOML (``load_mix``) or from the equivalent dict (``mix_from_dict``); every key is checked and
unknown keys are errors naming the key. ``Mix.to_dict()`` gives the canonical dict (every key present) that
``mix_from_dict`` accepts again; it is what the document objects and the mesostructure files store.

Units: lengths in mm, fractions as numbers in [0, 1], passing in %.
See the README ("Mix file") for every key.
"""

from __future__ import annotations

import copy
import math
import re
import warnings
from typing import Sequence

import numpy as np

from .grading import Bolomey, Fuller, GradingError, SieveTable
from .specimen import SHAPES, Box, Cylinder

__all__ = ["MixError", "Mix", "Prototype", "load_mix", "mix_from_dict", "mix_to_toml", "save_mix_toml", "MAX_FRACTION",
           "ShapeWarning"]

#: No random packing of these inclusions holds more: the densest known ellipsoid packings reach 0.7707
#: (Donev et al., PRL 92, 2004); a target above this is refused as impossible rather than left to fail slowly.
MAX_FRACTION = 0.77

#: EN 933-4: particles with L/E above 3 are "non-cubic"; the ellipsoidal idealisation is then doubtful.
NON_CUBIC_LE = 3.0

_TOL_SHARE = 1e-6

#: ``[voids]``: at most this fraction of the specimen (entrapped air is 1-4 %; 10 % is a foamed or porous
#: concrete already), and shapes from spheres to slightly flattened ellipsoids (L/E at most this)
MAX_VOID_FRACTION = 0.15
MAX_VOID_LE = 2.0


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

#: Refused before anything is allocated: more inclusions than this (the estimate from the grading, the box and
#: the shapes), more size classes than this (``class_step``), more trials per inclusion than this (``n_max``).
MAX_INCLUSIONS = 1_000_000
MAX_CLASSES = 1000
MAX_N_MAX = 10_000


class MixError(ValueError):
    """A mix that cannot be packed; ``str(err)`` is one line naming the problem.

    ``err.key`` is the mix key it is about, as a path: ``"packing.volume_fraction"``, ``"grading.sieves"``,
    ``"grading.tail.dmax"``, ``"shapes[0].prototypes[1].ratios"``, ``"shapes"`` (a class without shapes); ``""``
    for the mix (or mix file) as a whole; None when whoever raised it did not say (the GUI maps it to the panel
    field instead of reading the English message)."""

    def __init__(self, message, key=None):
        super().__init__(message)
        self.key = key

    def __reduce__(self):  # keep the key through pickle (Dask, multiprocessing)
        return (type(self), (str(self), self.key))


class ShapeWarning(UserWarning):
    """A shape outside the range the ellipsoidal idealisation is meant for (L/E > 3)."""


class Prototype:
    """An inclusion prototype of a class: axis ratios L:I:E and its share of the class volume.

    Parameters
    ----------
    ratios : sequence of 3 float
        Axis lengths relative to the smallest (any order; sorted to L >= I >= E). Only the proportions matter:
        the longest axis is the class diameter D_i (2 l_x = D_i, as in the paper).
    share : float
        The prototype's share gamma of the class volume (the shares of a class sum to 1).

    Examples
    --------
    >>> p = Prototype([1.0, 2.0, 1.5], 1.0)
    >>> p.ratios, p.semi_axes(10.0).tolist()
    ((2.0, 1.5, 1.0), [5.0, 3.75, 2.5])
    """

    def __init__(self, ratios: Sequence[float], share: float):
        self.ratios = tuple(float(x) for x in sorted(ratios, reverse=True))
        self.share = float(share)

    def semi_axes(self, diameter):
        """Semi-axes (a >= b >= c) for a class of nominal diameter D: 2a = D (the paper's 2 l_x = D_i)."""
        r = np.array(self.ratios)
        return 0.5 * diameter * r / r[0]

    def volume(self, diameter):
        a, b, c = self.semi_axes(diameter)
        return 4.0 / 3.0 * math.pi * a * b * c

    @property
    def le(self):
        return self.ratios[0] / self.ratios[2]

    def to_dict(self):
        return {"ratios": list(self.ratios), "share": self.share}


# --------------------------------------------------------------------------------------------------------------
# schema helpers

_SCHEMA = {
    "specimen": {"shape", "size", "origin", "boundary", "diameter", "height"},
    "packing": {"volume_fraction", "min_gap", "wall_gap", "n_max", "dislocation", "densify", "seed",
                "max_time"},
    "grading": {"type", "dmax", "a", "sieves", "interpolation", "size_range", "classes", "class_step", "tail"},
    "shapes": None,  # array of tables, checked separately
    "voids": {"fraction", "size_range", "classes", "shares", "ratios"},
    "name": None,
    "description": None,
}
_SHAPE_KEYS = {"classes", "prototypes"}
_PROTO_KEYS = {"ratios", "share"}
_TAIL_KEYS = {"type", "dmax", "a"}


def _unknown(where, d, allowed):
    for k in d:
        if k not in allowed:
            path = f"{where}.{k}" if where else k
            raise MixError(f"unknown key '{path}' (allowed here: {', '.join(sorted(allowed))})", key=path)


def _table(d, key, required=True):
    if key not in d:
        if required:
            raise MixError(f"missing table [{key}]", key=key)
        return {}
    v = d[key]
    if not isinstance(v, dict):
        raise MixError(f"'{key}' must be a table", key=key)
    return v


def _num(d, where, key, default=None, positive=False, nonneg=False, integer=False, lo=None, hi=None):
    path = f"{where}.{key}"
    if key not in d or d[key] is None:
        if default is None:
            raise MixError(f"missing key '{path}'", key=path)
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MixError(f"'{path}' must be a number, got {v!r}", key=path)
    if isinstance(v, int) and abs(v) > 2 ** 63:
        raise MixError(f"'{path}' is out of range, got a number with {len(str(abs(v)))} digits", key=path)
    if integer and (not float(v).is_integer()):
        raise MixError(f"'{path}' must be a whole number, got {v!r}", key=path)
    try:
        v = int(v) if integer else float(v)
    except OverflowError:
        raise MixError(f"'{path}' is out of range, got a number with {len(str(int(v)))} digits", key=path) from None
    if integer and abs(v) > 2 ** 53:
        raise MixError(f"'{path}' is out of range ({v:.3g})", key=path)
    if not math.isfinite(v):
        raise MixError(f"'{path}' must be finite, got {v!r}", key=path)
    if positive and v <= 0:
        raise MixError(f"'{path}' must be positive, got {v!r}", key=path)
    if nonneg and v < 0:
        raise MixError(f"'{path}' must not be negative, got {v!r}", key=path)
    if lo is not None and v < lo:
        raise MixError(f"'{path}' must be at least {lo}, got {v!r}", key=path)
    if hi is not None and v > hi:
        raise MixError(f"'{path}' must be at most {hi}, got {v!r}", key=path)
    return v


def _vec(d, where, key, n, default=None, positive=False):
    path = f"{where}.{key}"
    if key not in d:
        if default is None:
            raise MixError(f"missing key '{path}'", key=path)
        return np.array(default, dtype=float)
    v = d[key]
    if isinstance(v, (int, float)) and not isinstance(v, bool) and n == 3 and positive:
        v = [v, v, v]
    if not isinstance(v, (list, tuple)) or len(v) != n or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
        raise MixError(f"'{path}' must be a list of {n} numbers, got {v!r}", key=path)
    if any(isinstance(x, int) and abs(x) > 2 ** 63 for x in v):
        raise MixError(f"'{path}' is out of range (a number with more than 19 digits)", key=path)
    arr = np.array(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise MixError(f"'{path}' must hold finite numbers, got {v!r}", key=path)
    if positive and np.any(arr <= 0):
        raise MixError(f"'{path}' must hold positive sizes in mm, got {v!r}", key=path)
    return arr


def _model(g, where):
    t = g.get("type")
    if t == "fuller":
        return Fuller(_num(g, where, "dmax", positive=True))
    if t == "bolomey":
        return Bolomey(_num(g, where, "dmax", positive=True), _num(g, where, "a", lo=0.0, hi=99.999))
    raise MixError(f"'{where}.type' must be 'fuller' or 'bolomey'" + ("" if where != "grading" else " or 'sieve'")
                   + f", got {t!r}", key=f"{where}.type")


# --------------------------------------------------------------------------------------------------------------


class Mix:
    """A validated mix. Build it with :func:`mix_from_dict` or :func:`load_mix`.

    The dict is read in four steps, each checking its own table: :meth:`_parse_specimen`,
    :meth:`_parse_packing`, :meth:`_parse_grading` (curve, simulated size range, classes) and
    :meth:`_parse_shapes`.

    Parameters
    ----------
    d : dict
        The mix as TOML gives it: tables ``specimen``, ``packing``, ``grading`` and the array ``shapes`` (keys in
        the README's "Mix file" table).

    Attributes
    ----------
    size, origin : (3,) float
        Box edges and corner, mm.
    boundary : {"inside", "periodic"}
    volume_fraction, min_gap, wall_gap, n_max, seed, max_time, dislocation, densify
        The ``[packing]`` values (mm for the gaps, s for ``max_time``).
    grading : Grading
        The curve (:mod:`.grading`); ``interpolation`` how a table is read.
    dmin, dmax : float
        The simulated size range, mm.
    classes : list of float
        Nominal class diameters D_i, largest first, mm.
    shapes : dict
        ``{D_i: [Prototype, ...]}``.

    Raises
    ------
    MixError
        The first problem, one line, with ``err.key`` the mix key it is about.
    """

    def __init__(self, d: dict):
        if not isinstance(d, dict):
            raise MixError("a mix must be a table of tables ([specimen], [packing], [grading], [[shapes]])", key="")
        _unknown("", d, set(_SCHEMA))
        self.name = str(d.get("name", ""))
        self.description = str(d.get("description", ""))
        self._parse_specimen(_table(d, "specimen"))
        self._parse_packing(_table(d, "packing"))
        self._parse_grading(_table(d, "grading"))
        self._parse_shapes(d.get("shapes"))
        self._parse_voids(_table(d, "voids", required=False) if "voids" in d else None)

    def _parse_specimen(self, sp):
        """[specimen]: shape, size (a box) or diameter and height (a cylinder), origin, boundary."""
        _unknown("specimen", sp, _SCHEMA["specimen"])
        self.shape = sp.get("shape", "box")
        if self.shape not in SHAPES:
            raise MixError(f"'specimen.shape' must be one of {', '.join(repr(s) for s in SHAPES)}, got "
                           f"{self.shape!r}", key="specimen.shape")
        self.origin = _vec(sp, "specimen", "origin", 3, default=[0.0, 0.0, 0.0])
        self.boundary = sp.get("boundary", "inside")
        if self.boundary not in ("inside", "periodic"):
            raise MixError(f"'specimen.boundary' must be 'inside' or 'periodic', got {self.boundary!r}",
                           key="specimen.boundary")
        if self.shape == "box":
            for key in ("diameter", "height"):
                if key in sp:
                    raise MixError(f"'specimen.{key}' is for shape = 'cylinder'; a box has 'specimen.size'",
                                   key=f"specimen.{key}")
            self.size = _vec(sp, "specimen", "size", 3, positive=True)
            self.specimen = Box(self.origin, self.size)
            return
        # a cast cylinder on its axis along z: the bounding box is (D, D, H) from the origin
        if "size" in sp:
            raise MixError("a cylinder has 'specimen.diameter' and 'specimen.height', not 'specimen.size'",
                           key="specimen.size")
        if self.boundary != "inside":
            raise MixError("a cylinder specimen is cast ('specimen.boundary' = 'inside'): periodic boundaries "
                           "are for boxes", key="specimen.boundary")
        self.diameter = _num(sp, "specimen", "diameter", positive=True)
        self.height = _num(sp, "specimen", "height", positive=True)
        self.size = np.array([self.diameter, self.diameter, self.height])
        self.specimen = Cylinder(self.origin, self.diameter, self.height)

    def _parse_packing(self, pk):
        """[packing]: volume fraction, gaps, trials, seed, time limit, switches."""
        _unknown("packing", pk, _SCHEMA["packing"])
        self.volume_fraction = _num(pk, "packing", "volume_fraction", positive=True)
        if self.volume_fraction > MAX_FRACTION:
            raise MixError(
                f"'packing.volume_fraction' = {self.volume_fraction:g} is above what any packing of ellipsoids "
                f"can hold (at most {MAX_FRACTION}, the densest known ellipsoid packings)",
                key="packing.volume_fraction")
        self.min_gap = _num(pk, "packing", "min_gap", default=0.0, nonneg=True)
        self.wall_gap = _num(pk, "packing", "wall_gap", default=0.0, nonneg=True)
        self.n_max = _num(pk, "packing", "n_max", default=100, integer=True, lo=1, hi=MAX_N_MAX)
        self.seed = _num(pk, "packing", "seed", default=1, integer=True, lo=0)
        self.max_time = _num(pk, "packing", "max_time", default=0.0, nonneg=True)
        for key in ("dislocation", "densify"):
            v = pk.get(key, True)
            if not isinstance(v, bool):
                raise MixError(f"'packing.{key}' must be true or false, got {v!r}", key=f"packing.{key}")
            setattr(self, key, v)

    def _parse_grading(self, g):
        """[grading]: the curve, then the simulated size range, then the class diameters."""
        _unknown("grading", g, _SCHEMA["grading"])
        self._grading_dict = copy.deepcopy(g)
        self.grading, self.interpolation = self._parse_curve(g)
        self.dmin, self.dmax = self._parse_size_range(g)
        self.classes = self._parse_classes(g)

    @staticmethod
    def _parse_curve(g):
        """(Grading, interpolation) of the [grading] table."""
        gtype = g.get("type")
        interp = g.get("interpolation", "linear")
        try:
            if gtype == "sieve":
                if "sieves" not in g:
                    raise MixError("missing key 'grading.sieves' (a list of [sieve mm, passing %])",
                                   key="grading.sieves")
                tail = None
                if "tail" in g:
                    t = g["tail"]
                    if not isinstance(t, dict):
                        raise MixError("'grading.tail' must be a table (type, dmax, a)", key="grading.tail")
                    _unknown("grading.tail", t, _TAIL_KEYS)
                    tail = _model(t, "grading.tail")
                return SieveTable(g["sieves"], interp, tail), interp
            if gtype in ("fuller", "bolomey"):
                for k in ("sieves", "tail"):
                    if k in g:
                        raise MixError(f"'grading.{k}' is only for type = 'sieve'", key=f"grading.{k}")
                if interp not in ("linear", "log"):
                    raise MixError(f"'grading.interpolation' must be 'linear' or 'log', got {interp!r}",
                                   key="grading.interpolation")
                curve = _model(g, "grading")
                curve.interpolation = interp
                return curve, interp
            raise MixError(f"'grading.type' must be 'fuller', 'bolomey' or 'sieve', got {gtype!r}", key="grading.type")
        except GradingError as e:
            raise MixError(str(e), key=getattr(e, "key", None) or "grading") from None

    def _parse_size_range(self, g):
        """(dmin, dmax) of the simulated range: 'grading.size_range', else the smallest class to the curve's top."""
        low, high = self.grading.domain()
        if "size_range" in g:
            rng = _vec(g, "grading", "size_range", 2)
        else:
            top = getattr(self.grading, "dmax", None)
            if top is None:
                top = float(self.grading.sieves[-1])
            if "classes" in g and isinstance(g["classes"], list) and g["classes"]:
                try:
                    lo_c = float(min(g["classes"]))
                except (TypeError, ValueError):
                    raise MixError("'grading.classes' must be a list of diameters in mm",
                                   key="grading.classes") from None
            else:
                raise MixError("missing key 'grading.size_range' ([dmin, dmax] in mm)", key="grading.size_range")
            rng = np.array([lo_c, top])
        dmin, dmax = float(rng[0]), float(rng[1])
        key = "grading.size_range"
        if not (dmin > 0):
            raise MixError(f"'grading.size_range': dmin must be positive, got {dmin:g} mm", key=key)
        if dmin >= dmax:
            raise MixError(f"'grading.size_range': dmin ({dmin:g} mm) must be below dmax ({dmax:g} mm)", key=key)
        if dmin < low - 1e-12 or dmax > high + 1e-12:
            hi_txt = "inf" if math.isinf(high) else f"{high:g}"
            raise MixError(f"'grading.size_range' [{dmin:g}, {dmax:g}] mm lies outside the curve "
                           f"(defined on [{low:g}, {hi_txt}] mm)", key=key)
        p_lo, p_hi = float(self.grading.passing(dmin)), float(self.grading.passing(dmax))
        if not (p_hi - p_lo > 1e-9):
            raise MixError(f"the curve holds no volume in the size range [{dmin:g}, {dmax:g}] mm "
                           f"(passing {p_lo:g} % to {p_hi:g} %)", key=key)
        return dmin, dmax

    def _parse_classes(self, g):
        """The class diameters D_i (descending), from 'grading.classes' or 'grading.class_step'."""
        key = "grading.classes"
        if "classes" in g and "class_step" in g:
            raise MixError("give either 'grading.classes' or 'grading.class_step', not both", key=key)
        if "classes" in g:
            cl = g["classes"]
            if not isinstance(cl, list) or not cl or any(
                    isinstance(x, bool) or not isinstance(x, (int, float)) for x in cl):
                raise MixError("'grading.classes' must be a non-empty list of diameters in mm", key=key)
            cls = np.array(cl, dtype=float)
            if np.any(~np.isfinite(cls)) or np.any(cls <= 0):
                raise MixError(f"'grading.classes' must hold positive diameters in mm, got {cl!r}", key=key)
            if len(np.unique(cls)) != len(cls):
                raise MixError("'grading.classes' holds a diameter twice", key=key)
            if len(cls) > MAX_CLASSES:
                raise MixError(f"'grading.classes' holds {len(cls)} classes (at most {MAX_CLASSES})", key=key)
        elif "class_step" in g:
            step = _num(g, "grading", "class_step", positive=True)
            nf = (self.dmax - self.dmin) / step
            if not nf <= MAX_CLASSES:
                raise MixError(f"'grading.class_step' = {step:g} mm gives {nf:.3g} classes in "
                               f"[{self.dmin:g}, {self.dmax:g}] mm (at most {MAX_CLASSES})", key="grading.class_step")
            n = int(math.floor(nf + 1e-9))
            cls = self.dmin + step * np.arange(n + 1)
            cls = cls[cls < self.dmax - 1e-9]
        else:
            raise MixError("missing key 'grading.classes' (nominal diameters D_i in mm) or 'grading.class_step'",
                           key=key)
        cls = np.sort(cls)[::-1]
        for c in cls:
            if c < self.dmin - 1e-9 or c >= self.dmax - 1e-9:
                raise MixError(f"class {c:g} mm lies outside the size range [{self.dmin:g}, {self.dmax:g}) mm",
                               key=key)
        if abs(cls[-1] - self.dmin) > 1e-9:
            raise MixError(f"the smallest class ({cls[-1]:g} mm) must equal dmin ({self.dmin:g} mm): "
                           "class D_i holds the volume between D_i and the next larger sieve", key=key)
        return [float(c) for c in cls]

    def _parse_shapes(self, shapes):
        """[[shapes]]: prototypes per class (one table may omit 'classes': the default)."""
        if shapes is None:
            raise MixError("missing [[shapes]]: give at least one set of prototypes (ratios and shares)", key="shapes")
        if isinstance(shapes, dict):
            shapes = [shapes]
        if not isinstance(shapes, list) or not all(isinstance(s, dict) for s in shapes):
            raise MixError("'shapes' must be an array of tables ([[shapes]])", key="shapes")
        self.shapes = {}
        default = None
        for k, s in enumerate(shapes):
            where = f"shapes[{k}]"
            _unknown(where, s, _SHAPE_KEYS)
            protos = self._prototypes(s, where)
            if "classes" in s:
                cl = s["classes"]
                if not isinstance(cl, list) or not cl:
                    raise MixError(f"'{where}.classes' must be a non-empty list of class diameters",
                                   key=f"{where}.classes")
                for c in cl:
                    match = [x for x in self.classes if isinstance(c, (int, float)) and abs(x - c) < 1e-9]
                    if not match:
                        raise MixError(f"'{where}.classes': {c!r} mm is not one of the classes "
                                       f"{', '.join(f'{x:g}' for x in self.classes)}", key=f"{where}.classes")
                    if match[0] in self.shapes:
                        raise MixError(f"'{where}.classes': class {c:g} mm has shapes twice", key=f"{where}.classes")
                    self.shapes[match[0]] = protos
            else:
                if default is not None:
                    raise MixError(f"'{where}': only one [[shapes]] table may omit 'classes' (the default)",
                                   key=where)
                default = protos
        for c in self.classes:
            if c not in self.shapes:
                if default is None:
                    raise MixError(f"class {c:g} mm has no shapes (add it to a [[shapes]] table or give a default)",
                                   key="shapes")
                self.shapes[c] = default

    @staticmethod
    def _prototypes(s, where):
        pl = s.get("prototypes")
        if not isinstance(pl, list) or not pl:
            raise MixError(f"'{where}.prototypes' must be a non-empty list of {{ratios = [L, I, E], share = ...}}",
                           key=f"{where}.prototypes")
        protos = []
        for j, p in enumerate(pl):
            pw = f"{where}.prototypes[{j}]"
            if not isinstance(p, dict):
                raise MixError(f"'{pw}' must be a table {{ratios = [L, I, E], share = ...}}", key=pw)
            _unknown(pw, p, _PROTO_KEYS)
            r = p.get("ratios")
            if not isinstance(r, list) or len(r) != 3 or any(
                    isinstance(x, bool) or not isinstance(x, (int, float)) for x in r):
                raise MixError(f"'{pw}.ratios' must be three numbers L:I:E, got {r!r}", key=f"{pw}.ratios")
            if any(not math.isfinite(x) or x < 1.0 for x in r):
                raise MixError(f"'{pw}.ratios' must each be >= 1 (axis lengths relative to the smallest, E = 1), "
                               f"got {r!r}", key=f"{pw}.ratios")
            if max(r) > 1e12 or max(r) / min(r) > 1e6:
                raise MixError(f"'{pw}.ratios' = {r!r}: L/E = {max(r) / min(r):.3g} with values up to "
                               f"{max(r):.3g} is no aggregate shape (L/E at most 1e6, values at most 1e12)",
                               key=f"{pw}.ratios")
            share = _num(p, pw, "share", default=None if len(pl) > 1 else 1.0, nonneg=True)
            proto = Prototype(r, share)
            proto.where = pw
            if proto.le > NON_CUBIC_LE + 1e-12:
                warnings.warn(f"{pw}: L/E = {proto.le:.3g} is above 3 (non-cubic per EN 933-4); the ellipsoidal "
                              "idealisation is meant for 1 <= L/E <= 3", ShapeWarning, stacklevel=4)
            protos.append(proto)
        total = sum(p.share for p in protos)
        if abs(total - 1.0) > _TOL_SHARE:
            raise MixError(f"'{where}': prototype shares (gamma) sum to {total:.6g}, not 1", key=where)
        return protos

    # ------------------------------------------------------------------ derived quantities
    @property
    def size_range(self):
        return (self.dmin, self.dmax)

    @property
    def box_volume(self):
        """The specimen's volume (the box's, or the cylinder's), mm^3: the grading's volumes refer to it."""
        return self.specimen.volume  # (1e308 mm: inf, without numpy's overflow warning)

    def class_bounds(self):
        """[(D_i, upper_i)] with upper_i the next larger class sieve (dmax for the largest class)."""
        ups = [self.dmax] + self.classes[:-1]
        return list(zip(self.classes, ups))

    def class_volume_shares(self):
        """Share of the simulated aggregate volume per class (descending classes), sums to 1."""
        p = self.grading.passing
        p0, p1 = float(p(self.dmin)), float(p(self.dmax))
        return [(float(p(u)) - float(p(c))) / (p1 - p0) for c, u in self.class_bounds()]

    def target_passing(self, sieves):
        """Target passing (%) at ``sieves``, renormalised to the simulated range."""
        p = self.grading.passing
        p0, p1 = float(p(self.dmin)), float(p(self.dmax))
        s = np.clip(np.asarray(sieves, dtype=float), self.dmin, self.dmax)
        return 100.0 * (np.asarray(p(s)) - p0) / (p1 - p0)

    def class_targets(self, fraction=None):
        """Per class and prototype: target volumes (mm^3) and whole inclusion counts.

        Counts are rounded with the remainder carried to the next (smaller) item, largest first, so that the
        cumulative volume above any sieve is off by at most half an inclusion.
        """
        phi = self.volume_fraction if fraction is None else float(fraction)
        vtot = phi * self.box_volume
        carry = 0.0
        out = []
        for (c, up), share in zip(self.class_bounds(), self.class_volume_shares()):
            vc = vtot * share
            protos = []
            for p in self.shapes[c]:
                v1 = p.volume(c)
                want = vc * p.share + carry
                n = max(0, int(math.floor(want / v1 + 0.5)))
                carry = want - n * v1
                protos.append({"ratios": list(p.ratios), "share": p.share, "semi_axes": list(p.semi_axes(c)),
                               "volume": v1, "target_volume": vc * p.share, "count": n})
            out.append({"sieve": c, "upper": up, "share": share, "target_volume": vc, "prototypes": protos})
        return out

    def check_box(self):
        """Raise MixError when the specimen cannot hold the largest inclusion with its gaps."""
        dmax_incl = max(self.classes)  # the longest axis of the largest class is D_i
        need = dmax_incl + 2.0 * self.wall_gap if self.boundary == "inside" else 2.0 * (dmax_incl + self.min_gap)
        if float(np.min(self.size)) < need:
            what = ("the largest inclusion plus the wall gaps" if self.boundary == "inside"
                    else "twice the largest inclusion plus the gap (periodic images)")
            raise MixError(f"specimen size {float(np.min(self.size)):g} mm is smaller than {what} "
                           f"({need:g} mm)", key="specimen.size")
        if self.min_gap > 0 and float(np.min(self.size)) < dmax_incl + self.min_gap:
            raise MixError(f"'packing.min_gap' = {self.min_gap:g} mm does not fit in the specimen: its smallest "
                           f"edge ({float(np.min(self.size)):g} mm) is below the largest inclusion plus the gap "
                           f"({dmax_incl + self.min_gap:g} mm)", key="packing.min_gap")
        self.check_population()

    def estimated_counts(self, fraction=None):
        """[(count, class, prototype)] expected per class and prototype (floats, nothing allocated)."""
        phi = self.volume_fraction if fraction is None else float(fraction)
        vtot = phi * self.box_volume
        out = []
        for (c, _up), share in zip(self.class_bounds(), self.class_volume_shares()):
            for p in self.shapes[c]:
                v1 = p.volume(c)
                want = vtot * share * p.share
                out.append((want / v1 if v1 > 0 else (math.inf if want > 0 else 0.0), c, p))
        return out

    def check_population(self, fraction=None):
        """Raise MixError (naming the key) when the population cannot be allocated or holds no inclusion."""
        size_txt = (" x ".join(f"{x:g}" for x in self.size) if self.shape == "box" else
                    f"diameter {self.diameter:g} x height {self.height:g}")
        if not math.isfinite(self.box_volume):
            raise MixError(f"'specimen.size' = {size_txt} mm: the specimen's volume is not a finite number",
                           key="specimen.size")
        phi = self.volume_fraction if fraction is None else float(fraction)
        est = self.estimated_counts(fraction)
        total = sum(n for n, _c, _p in est) + sum(v["count"] for v in self.void_targets())
        if not total <= MAX_INCLUSIONS:
            n, c, p = max(est, key=lambda t: (t[0], t[1]))
            key = getattr(p, "where", "shapes")
            why = (f"most of them in class {c:g} mm, '{key}.ratios' L/E = {p.le:.3g}" if p.le > NON_CUBIC_LE
                   else f"most of them in class {c:g} mm")
            raise MixError(f"'specimen.size' = {size_txt} mm at 'packing.volume_fraction' = {phi:g} needs about "
                           f"{total:.3g} inclusions ({why}); at most {MAX_INCLUSIONS:,} can be packed",
                           key="specimen.size")
        if sum(p["count"] for c in self.class_targets(fraction) for p in c["prototypes"]) == 0:
            raise MixError(f"'packing.volume_fraction' = {phi:g} gives no inclusion in a {size_txt} mm specimen "
                           f"(the smallest holds {min(p.volume(c) for _n, c, p in est):.3g} mm3)",
                           key="packing.volume_fraction")

    def _parse_voids(self, v):
        """[voids] (optional): entrapped air as a phase of empty inclusions packed with the aggregates."""
        self.void_fraction, self.void_classes, self.void_shares, self.void_ratios = 0.0, [], [], (1.0, 1.0, 1.0)
        self.void_size_range = None
        if v is None:
            return
        _unknown("voids", v, _SCHEMA["voids"])
        self.void_fraction = _num(v, "voids", "fraction", nonneg=True)
        if self.void_fraction > MAX_VOID_FRACTION:
            raise MixError(f"'voids.fraction' = {self.void_fraction:g} is above {MAX_VOID_FRACTION} (entrapped air is "
                           "1-4 % of a concrete)", key="voids.fraction")
        if self.volume_fraction + self.void_fraction > MAX_FRACTION:
            raise MixError(f"'packing.volume_fraction' + 'voids.fraction' = "
                           f"{self.volume_fraction + self.void_fraction:g} is above what any packing of "
                           f"ellipsoids can hold (at most {MAX_FRACTION})", key="voids.fraction")
        rng = _vec(v, "voids", "size_range", 2, positive=True)
        lo, hi = float(rng[0]), float(rng[1])
        if not lo < hi:
            raise MixError(f"'voids.size_range' must be [dmin, dmax] with dmin < dmax, got {[lo, hi]}",
                           key="voids.size_range")
        self.void_size_range = (lo, hi)
        if "classes" in v:
            cls = v["classes"]
            if not (isinstance(cls, list) and cls and all(_is_number(x) and x > 0 for x in cls)):
                raise MixError("'voids.classes' must be a non-empty list of diameters (mm)", key="voids.classes")
            cls = sorted({float(x) for x in cls}, reverse=True)
            if cls[0] > hi * (1 + 1e-12) or cls[-1] < lo * (1 - 1e-12):
                raise MixError(f"'voids.classes' must lie within 'voids.size_range' {[lo, hi]}", key="voids.classes")
        else:
            # diameters halving from dmax, the last one dmin
            n = max(2, int(math.ceil(math.log2(hi / lo) - 1e-9)) + 1)
            cls = [float(x) for x in np.geomspace(hi, lo, n)]
        self.void_classes = cls
        # each class's share of the void volume: given, or in proportion to its diameter (the large voids hold
        # most of the air, the small ones are the most numerous: counts go as 1 / D^2)
        sh = v.get("shares")
        if sh is None:
            sh = [c / sum(cls) for c in cls]
        elif not (isinstance(sh, list) and len(sh) == len(cls) and all(_is_number(x) and x >= 0 for x in sh)
                  and abs(sum(sh) - 1.0) <= _TOL_SHARE):
            raise MixError(f"'voids.shares' must be {len(cls)} non-negative numbers (one per class of 'voids.classes', "
                           f"largest first) that sum to 1, got {sh!r}", key="voids.shares")
        self.void_shares = [float(x) for x in sh]
        r = v.get("ratios", [1.0, 1.0, 1.0])
        if not (isinstance(r, list) and len(r) == 3 and all(_is_number(x) for x in r)):
            raise MixError(f"'voids.ratios' must be three numbers L:I:E, got {r!r}", key="voids.ratios")
        if min(r) < 1.0 or max(r) / min(r) > MAX_VOID_LE:
            raise MixError(f"'voids.ratios' = {r!r}: each >= 1 and L/E at most {MAX_VOID_LE} (air voids are "
                           "spheres or slightly flattened)", key="voids.ratios")
        self.void_ratios = tuple(float(x) for x in sorted(r, reverse=True))

    def void_targets(self):
        """Per void class (descending): ``sieve``, ``semi_axes``, ``volume`` (one void), ``target_volume`` and
        ``count``: the class's share of ``void_fraction`` of the specimen (counts rounded with the remainder
        carried to the next class, as :meth:`class_targets` does)."""
        if not self.void_fraction > 0:
            return []
        proto = Prototype(self.void_ratios, 1.0)
        out, carry = [], 0.0
        for c, share in zip(self.void_classes, self.void_shares):
            vc = self.void_fraction * self.box_volume * share
            v1 = proto.volume(c)
            want = vc + carry
            n = max(0, int(math.floor(want / v1 + 0.5)))
            carry = want - n * v1
            out.append({"sieve": c, "semi_axes": list(proto.semi_axes(c)), "volume": v1, "target_volume": vc,
                        "count": n})
        return out

    def target_grading_points(self):
        return self.grading.sample_points(self.dmin, self.dmax, self.classes)

    def to_dict(self):
        g = copy.deepcopy(self._grading_dict)
        g.setdefault("interpolation", self.interpolation)
        g["size_range"] = [self.dmin, self.dmax]
        g.pop("class_step", None)
        g["classes"] = list(self.classes)
        shapes = []
        seen = {}
        for c in self.classes:
            key = id(self.shapes[c])
            if key not in seen:
                seen[key] = {"classes": [], "prototypes": [p.to_dict() for p in self.shapes[c]]}
                shapes.append(seen[key])
            seen[key]["classes"].append(c)
        out = {
            "specimen": dict(({"size": [float(x) for x in self.size]} if self.shape == "box" else
                              {"shape": self.shape, "diameter": self.diameter, "height": self.height}),
                             origin=[float(x) for x in self.origin], boundary=self.boundary),
            "packing": {"volume_fraction": self.volume_fraction, "min_gap": self.min_gap, "wall_gap": self.wall_gap,
                        "n_max": self.n_max, "dislocation": self.dislocation, "densify": self.densify,
                        "seed": self.seed, "max_time": self.max_time},
            "grading": g,
            "shapes": shapes,
        }
        if self.void_size_range is not None:
            out["voids"] = {"fraction": self.void_fraction, "size_range": list(self.void_size_range),
                            "classes": list(self.void_classes), "shares": list(self.void_shares),
                            "ratios": list(self.void_ratios)}
        if self.name:
            out["name"] = self.name
        if self.description:
            out["description"] = self.description
        return out

    def replace(self, **packing):
        """A copy with some [packing]/[specimen] values changed, e.g. ``mix.replace(volume_fraction=0.4)``."""
        d = self.to_dict()
        for k, v in packing.items():
            if k in _SCHEMA["packing"]:
                d["packing"][k] = v
            elif k in _SCHEMA["specimen"]:
                d["specimen"][k] = v
            else:
                raise MixError(f"unknown key '{k}'", key=k)
        return mix_from_dict(d)


def mix_from_dict(d: dict) -> Mix:
    """Validate a mix dict and check that it can be packed.

    Parameters
    ----------
    d : dict
        The mix as TOML gives it (see :class:`Mix`).

    Returns
    -------
    Mix

    Raises
    ------
    MixError
        One line naming the problem (``err.key``: the mix key), also for a box or population that cannot be
        packed (refused before anything is allocated).

    Examples
    --------
    >>> m = mix_from_dict({"specimen": {"size": 40.0}, "packing": {"volume_fraction": 0.3},
    ...                    "grading": {"type": "fuller", "dmax": 16.0, "classes": [8.0, 4.0]},
    ...                    "shapes": [{"prototypes": [{"ratios": [1, 1, 1], "share": 1.0}]}]})
    >>> m.classes, m.dmax
    ([8.0, 4.0], 16.0)
    """
    m = Mix(d)
    m.check_box()
    return m


def load_mix(path: str) -> Mix:
    """Read and validate a TOML mix file (as :func:`mix_from_dict`).

    Parameters
    ----------
    path : str
        A mix file such as ``examples/paper_5_1.toml``.

    Returns
    -------
    Mix

    Raises
    ------
    MixError
        One line naming the problem, also for a missing, unreadable or non-TOML file.
    """
    try:
        import tomllib
    except ImportError:  # Python < 3.11 (some FreeCAD 1.x bundles)
        import tomli as tomllib

    try:
        with open(path, "rb") as f:
            d = tomllib.load(f)
    except FileNotFoundError:
        raise MixError(f"mix file not found: {path}", key="") from None
    except tomllib.TOMLDecodeError as e:
        raise MixError(f"{path} is not a valid TOML file: {e}", key="") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MixError(f"cannot read mix file {path}: {e}", key="") from None
    except RecursionError:
        raise MixError(f"{path} is not a valid TOML file: nested too deeply", key="") from None
    except ValueError as e:  # e.g. an integer beyond Python's int-str limit
        raise MixError(f"{path} is not a valid TOML file: {e}", key="") from None
    return mix_from_dict(d)


# ------------------------------------------------------------------------------------------------------------
# writing mix files (TOML)

#: the order of the tables in a written mix file (as in ``examples/*.toml``); other keys follow
_TOML_ORDER = ("name", "description", "specimen", "packing", "grading", "shapes")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_str(s):
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = ['"']
    for ch in str(s):
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_key(k):
    k = str(k)
    return k if _BARE_KEY.match(k) else _toml_str(k)


def _toml_value(v):
    """A TOML value: bool, int, float, str, array, inline table (None has no TOML form)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        if not -2 ** 63 <= v < 2 ** 63:
            raise ValueError(f"the integer {v} is beyond TOML's 64 bits")
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)  # the shortest text that reads back as the same float ("1e-05", "0.1", "2.0")
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if v is None:
        raise ValueError("a mix value is None: TOML has no null")
    try:  # numpy scalars
        return _toml_value(v.item())
    except AttributeError:
        raise ValueError(f"cannot write {type(v).__name__} {v!r} to TOML") from None


def mix_to_toml(d: dict, header: str = "") -> str:
    """A mix dict as TOML text, in the layout of ``examples/*.toml`` (what :func:`load_mix` reads).

    Top-level values first, then one ``[table]`` per section and ``[[shapes]]`` per shape entry (prototypes as
    inline tables). ``tomllib.loads(mix_to_toml(d)) == d`` for any mix dict of plain values.

    Parameters
    ----------
    d : dict
        A mix dict (as :func:`mix_from_dict` takes): str, bool, int, float, lists, dicts (numpy scalars too).
    header : str
        Lines written as ``#`` comments at the top.

    Returns
    -------
    str
        The TOML text, ending with a newline.

    Raises
    ------
    ValueError
        A value TOML cannot hold (None, an integer beyond 64 bits, an object).

    Examples
    --------
    >>> print(mix_to_toml({"name": "a", "specimen": {"size": [10.0, 10.0, 10.0]}}), end="")
    name = "a"
    <BLANKLINE>
    [specimen]
    size = [10.0, 10.0, 10.0]
    """
    lines = [f"# {ln}".rstrip() for ln in str(header).splitlines()] if header else []
    keys = [k for k in _TOML_ORDER if k in d] + [k for k in d if k not in _TOML_ORDER]
    scalars = [k for k in keys if not isinstance(d[k], dict) and not _is_table_array(d[k])]
    tables = [k for k in keys if isinstance(d[k], dict)]
    arrays = [k for k in keys if _is_table_array(d[k])]
    for k in scalars:
        lines.append(f"{_toml_key(k)} = {_toml_value(d[k])}")
    for k in tables:
        lines += ["", f"[{_toml_key(k)}]"]
        lines += [f"{_toml_key(kk)} = {_toml_value(v)}" for kk, v in d[k].items()]
    for k in arrays:
        for entry in d[k]:
            lines += ["", f"[[{_toml_key(k)}]]"]
            lines += [f"{_toml_key(kk)} = {_toml_value(v)}" for kk, v in entry.items()]
    return "\n".join(lines) + "\n"


def _is_table_array(v):
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def save_mix_toml(d: dict, path: str, header: str = "") -> str:
    """Write a mix dict to a TOML mix file (:func:`mix_to_toml`).

    The text is written next to ``path`` first (UTF-8) and then moved into place, so a failed write leaves an
    existing file as it was.

    Parameters
    ----------
    d : dict
        The mix dict.
    path : str
        The file to write.
    header : str
        Comment lines at the top.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    OSError
        The file cannot be written.
    ValueError
        A value TOML cannot hold (nothing is written then).
    """
    import os
    text = mix_to_toml(d, header)
    tmp = f"{path}.part"
    try:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path
