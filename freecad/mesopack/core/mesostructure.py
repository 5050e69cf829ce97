"""The mesostructure: a packing of ellipsoidal inclusions in a box, and its file format (version 1).

See docs/DESIGN.md and the README ("Mesostructure file") for the contract. Floats are written at full precision
(Python's shortest round-trip repr), so a file reads back to the same numbers bit for bit.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Optional, Union

import numpy as np

from .overlap import half_extents, shape_matrices
from .specimen import SHAPES, make_specimen

__all__ = ["Mesostructure", "MesostructureError", "load_mesostructure", "FORMAT", "VERSION", "AGGREGATE", "VOID"]

FORMAT = "mesopack.mesostructure"
VERSION = 1
#: the version of files whose specimen is not a box (``domain.shape``): a reader of version 1 refuses them
#: instead of taking a cylinder for its bounding box
VERSION_SHAPES = 2
#: :attr:`Mesostructure.phase` values
AGGREGATE, VOID = 0, 1
_ORTHO_TOL = 1e-6


class MesostructureError(ValueError):
    """A mesostructure file or object that breaks the contract (one line, naming the problem)."""


def _is_num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and not (isinstance(x, int) and abs(x) > 2 ** 63)


def _numbers(x, shape, what):
    """``x`` as a float array of ``shape``: only JSON numbers (no strings, no booleans, no giant integers)."""
    def ok(v, sh):
        if not sh:
            return _is_num(v)
        return isinstance(v, list) and len(v) == sh[0] and all(ok(e, sh[1:]) for e in v)
    if not ok(x, shape):
        dims = {(): "a number", (2,): "a list of two numbers", (3,): "a list of three numbers",
                (3, 3): "a 3x3 list of numbers"}.get(tuple(shape), "a list of [number, number] pairs")
        raise MesostructureError(f"{what}: must be numbers ({dims}; not strings or booleans), got {_short(x)}")
    return np.array(x, dtype=float).reshape(shape)


def _short(x):
    t = repr(x)
    return t if len(t) <= 60 else t[:57] + "..."


@dataclass
class Mesostructure:
    """Ellipsoidal inclusions in a box: what the packer makes, the files hold and the FreeCAD layer builds.

    Attributes
    ----------
    origin, size : (3,) float
        The box corner and edges, mm.
    boundary : {"inside", "periodic"}
        Inclusions wholly inside the box, or crossing faces and re-entering on the opposite side.
    min_gap, wall_gap : float
        Minimum surface distance between inclusions and to the box faces (``inside``), mm.
    target : dict
        What the packing was made for: ``volume_fraction``, ``size_range`` [dmin, dmax], ``grading``
        ([[sieve, passing %], ...] renormalised to the range) and ``interpolation``.
    sieve : (n,) float
        Each inclusion's class (nominal diameter D_i), mm.
    centers : (n, 3) float
        mm.
    semi_axes : (n, 3) float
        a >= b >= c, mm.
    axes : (n, 3, 3) float
        Row k is the unit direction of semi-axis k; orthonormal and right-handed.
    extra : dict
        Further top-level keys of the file (``mix``, ``stats``), written back unchanged.
    phase : (n,) int
        0 for an aggregate, 1 (:data:`VOID`) for an air void (an empty cavity of the matrix). The fractions,
        classes and grading are the aggregates'; :meth:`void_fraction` is the voids'.
    specimen : dict
        The specimen's shape: ``{"shape": "box"}`` (``origin``, ``size`` are the box), or ``{"shape":
        "cylinder", "diameter": D, "height": H}`` (a cast cylinder on its axis along z, ``origin`` and ``size`` =
        (D, D, H) its bounding box; :mod:`.specimen`).

    Examples
    --------
    >>> import numpy as np
    >>> m = Mesostructure([0, 0, 0], [10, 10, 10], "inside", 0.0, 0.0, {}, [4.0], [[5, 5, 5]], [[2, 1, 1]],
    ...                   [np.eye(3)])
    >>> len(m), round(m.volume_fraction(), 6), m.half_extents().tolist()
    (1, 0.008378, [[2.0, 1.0, 1.0]])
    """

    origin: np.ndarray
    size: np.ndarray
    boundary: str
    min_gap: float
    wall_gap: float
    target: dict
    sieve: np.ndarray
    centers: np.ndarray
    semi_axes: np.ndarray
    axes: np.ndarray
    extra: dict = field(default_factory=dict)
    specimen: dict = field(default_factory=lambda: {"shape": "box"})
    phase: Optional[np.ndarray] = None

    def __post_init__(self):
        self.origin = np.asarray(self.origin, dtype=float).reshape(3)
        self.size = np.asarray(self.size, dtype=float).reshape(3)
        self.sieve = np.asarray(self.sieve, dtype=float).reshape(-1)
        n = len(self.sieve)
        self.centers = np.asarray(self.centers, dtype=float).reshape(n, 3)
        self.semi_axes = np.asarray(self.semi_axes, dtype=float).reshape(n, 3)
        self.axes = np.asarray(self.axes, dtype=float).reshape(n, 3, 3)
        self.min_gap = float(self.min_gap)
        self.wall_gap = float(self.wall_gap)
        self.phase = (np.zeros(n, np.int8) if self.phase is None else
                      np.asarray(self.phase).astype(np.int8).reshape(n))

    # ---------------------------------------------------------------- derived
    def __len__(self) -> int:
        return len(self.sieve)

    def volumes(self) -> np.ndarray:
        """Each inclusion's volume (4/3) pi a b c, (n,) mm^3."""
        return 4.0 / 3.0 * math.pi * np.prod(self.semi_axes, axis=1)

    @property
    def shape(self) -> str:
        """The specimen's shape, "box" or "cylinder"."""
        return str(self.specimen.get("shape", "box"))

    def region(self):
        """The specimen as a :class:`.specimen.Box` or :class:`.specimen.Cylinder` (containment, volume)."""
        sp = self.specimen
        return make_specimen(self.shape, self.origin, self.size, sp.get("diameter"), sp.get("height"))

    def box_volume(self) -> float:
        """The specimen's volume (the box's or the cylinder's), mm^3: the fractions refer to it."""
        if self.shape == "box":
            return float(np.prod(self.size))
        return float(self.region().volume)

    def volume_fraction(self) -> float:
        """Aggregate volume over the specimen's volume (periodic images are not counted twice; voids apart)."""
        return float(self.volumes()[self.phase == AGGREGATE].sum() / self.box_volume())

    def void_fraction(self) -> float:
        """Air-void volume over the specimen's volume."""
        return float(self.volumes()[self.phase == VOID].sum() / self.box_volume())

    @property
    def is_void(self) -> np.ndarray:
        """(n,) bool: the air voids."""
        return self.phase == VOID

    def aggregates(self) -> "Mesostructure":
        """The mesostructure of the aggregates alone (``self`` when it has no voids; ``extra`` shared)."""
        if not np.any(self.phase == VOID):
            return self
        k = self.phase == AGGREGATE
        return Mesostructure(self.origin, self.size, self.boundary, self.min_gap, self.wall_gap, self.target,
                             self.sieve[k], self.centers[k], self.semi_axes[k], self.axes[k], self.extra,
                             self.specimen, self.phase[k])

    def classes(self) -> list:
        """The aggregate class sieves present, largest first, mm."""
        return sorted({float(s) for s in self.sieve[self.phase == AGGREGATE]}, reverse=True)

    def shape_matrices(self) -> np.ndarray:
        """Q_i = R_i^T diag(l_i^2) R_i, (n, 3, 3) (:func:`.overlap.shape_matrices`)."""
        return shape_matrices(self.axes, self.semi_axes)

    def half_extents(self) -> np.ndarray:
        """Exact half-extents of every inclusion along x, y, z, (n, 3) (:func:`.overlap.half_extents`)."""
        return half_extents(self.axes, self.semi_axes).reshape(-1, 3)

    # ---------------------------------------------------------------- validation
    def validate(self) -> "Mesostructure":
        """Check the contract; raise MesostructureError naming the first problem."""
        if self.boundary not in ("inside", "periodic"):
            raise MesostructureError(f"domain.boundary must be 'inside' or 'periodic', got {self.boundary!r}")
        if not np.all(np.isfinite(self.origin)):
            raise MesostructureError("domain.origin must be three finite numbers")
        if not np.all(np.isfinite(self.size)) or np.any(self.size <= 0):
            raise MesostructureError("domain.size must be three positive numbers (mm)")
        if not (math.isfinite(self.min_gap) and self.min_gap >= 0):
            raise MesostructureError("min_gap must be a non-negative number (mm)")
        if not (math.isfinite(self.wall_gap) and self.wall_gap >= 0):
            raise MesostructureError("wall_gap must be a non-negative number (mm)")
        n = len(self)
        for name, arr in (("sieve", self.sieve), ("center", self.centers), ("semi_axes", self.semi_axes),
                          ("axes", self.axes)):
            if n == 0:
                break
            bad = ~np.isfinite(arr.reshape(n, -1)).all(axis=1)
            if np.any(bad):
                raise MesostructureError(f"inclusion {int(np.argmax(bad))}: '{name}' is not finite")
        if np.any(self.sieve <= 0):
            raise MesostructureError(f"inclusion {int(np.argmax(self.sieve <= 0))}: sieve must be positive")
        if np.any(self.semi_axes <= 0):
            i = int(np.argmax((self.semi_axes <= 0).any(axis=1)))
            raise MesostructureError(f"inclusion {i}: semi_axes must be positive")
        dec = (self.semi_axes[:, 0] < self.semi_axes[:, 1]) | (self.semi_axes[:, 1] < self.semi_axes[:, 2])
        if np.any(dec):
            raise MesostructureError(f"inclusion {int(np.argmax(dec))}: semi_axes must be sorted a >= b >= c")
        if n:
            gram = np.einsum("nik,njk->nij", self.axes, self.axes)
            err = np.abs(gram - np.eye(3)).max(axis=(1, 2))
            if np.any(err > _ORTHO_TOL):
                raise MesostructureError(f"inclusion {int(np.argmax(err > _ORTHO_TOL))}: axes are not orthonormal")
            det = np.linalg.det(self.axes)
            if np.any(det < 0):
                raise MesostructureError(f"inclusion {int(np.argmax(det < 0))}: axes are not right-handed")
        sp = self.specimen
        if not isinstance(sp, dict) or sp.get("shape", "box") not in SHAPES:
            raise MesostructureError(f"domain.shape must be one of {', '.join(SHAPES)}, got "
                                     f"{_short(sp.get('shape') if isinstance(sp, dict) else sp)}")
        if self.shape == "cylinder":
            d, h = sp.get("diameter"), sp.get("height")
            if not (_is_num(d) and _is_num(h) and d > 0 and h > 0 and math.isfinite(d) and math.isfinite(h)):
                raise MesostructureError("domain.diameter and domain.height must be positive numbers (mm)")
            if self.boundary != "inside":
                raise MesostructureError("a cylinder specimen has boundary 'inside'")
            if not np.allclose(self.size, [d, d, h], rtol=1e-12, atol=0.0):
                raise MesostructureError("domain.size of a cylinder must be [diameter, diameter, height]")
            if n:
                gaps = self.region().wall_gaps(self.centers, self.shape_matrices())
                out = gaps < -1e-9 * float(self.size.max())
                if np.any(out):
                    raise MesostructureError(f"inclusion {int(np.argmax(out))} sticks out of the cylinder "
                                             "(boundary 'inside')")
        elif self.boundary == "inside" and n:
            ext = self.half_extents()
            lo = self.centers - ext - self.origin
            hi = self.origin + self.size - (self.centers + ext)
            tol = 1e-9 * float(self.size.max())
            out = (np.minimum(lo, hi) < -tol).any(axis=1)
            if np.any(out):
                raise MesostructureError(f"inclusion {int(np.argmax(out))} sticks out of the box "
                                         "(boundary 'inside')")
        return self

    # ---------------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        d = {
            "format": FORMAT,
            "version": VERSION,
            "units": "mm",
            "domain": {"origin": self.origin.tolist(), "size": self.size.tolist(), "boundary": self.boundary},
            "min_gap": self.min_gap,
            "wall_gap": self.wall_gap,
            "target": self.target,
            "inclusions": [
                {"sieve": float(s), "center": c.tolist(), "semi_axes": l.tolist(), "axes": e.tolist()}
                for s, c, l, e in zip(self.sieve, self.centers, self.semi_axes, self.axes)
            ],
        }
        if self.shape != "box":
            d["version"] = VERSION_SHAPES
            d["domain"].update(self.specimen)
        if np.any(self.phase == VOID):
            d["version"] = VERSION_SHAPES
            for e in np.flatnonzero(self.phase == VOID):
                d["inclusions"][e]["phase"] = "void"
        for k, v in self.extra.items():
            if k not in d:
                d[k] = v
        return d

    def to_json(self, indent: Optional[int] = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def save(self, path: str) -> None:
        """Write atomically (a temporary file renamed into place): a failed write leaves no partial file."""
        text = self.to_json()
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=".mesopack-", suffix=".json", dir=folder)
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
                f.write("\n")
            os.chmod(tmp, 0o666 & ~_umask())  # as open() would create it (mkstemp makes it 0600)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def from_dict(cls, d: dict) -> "Mesostructure":
        """Build and validate from a dict; raise MesostructureError naming the problem."""
        if not isinstance(d, dict):
            raise MesostructureError("a mesostructure must be a JSON object")
        if d.get("format") != FORMAT:
            raise MesostructureError(f"not a mesostructure file: format is {d.get('format')!r}, expected {FORMAT!r}")
        if d.get("version") not in (VERSION, VERSION_SHAPES) or isinstance(d.get("version"), bool):  # (true == 1)
            raise MesostructureError(f"unsupported mesostructure version {d.get('version')!r} (this reads "
                                     f"{VERSION} and {VERSION_SHAPES})")
        if d.get("units") != "mm":
            raise MesostructureError(f"units must be 'mm', got {d.get('units')!r}")
        for k in ("domain", "min_gap", "wall_gap", "target", "inclusions"):
            if k not in d:
                raise MesostructureError(f"missing key '{k}'")
        dom = d["domain"]
        if not isinstance(dom, dict):
            raise MesostructureError("'domain' must be an object")
        for k in ("origin", "size", "boundary"):
            if k not in dom:
                raise MesostructureError(f"missing key 'domain.{k}'")
        inc = d["inclusions"]
        if not isinstance(inc, list):
            raise MesostructureError("'inclusions' must be a list")
        origin = _numbers(dom["origin"], (3,), "domain.origin")
        size = _numbers(dom["size"], (3,), "domain.size")
        n = len(inc)
        sieve = np.empty(n)
        centers = np.empty((n, 3))
        semi = np.empty((n, 3))
        axes = np.empty((n, 3, 3))
        phase = np.zeros(n, np.int8)
        for i, e in enumerate(inc):
            if not isinstance(e, dict):
                raise MesostructureError(f"inclusion {i} must be an object")
            if "phase" in e:
                if d["version"] != VERSION_SHAPES or e["phase"] not in ("void", "aggregate"):
                    raise MesostructureError(f"inclusion {i}: 'phase' must be 'void' or 'aggregate' (version "
                                             f"{VERSION_SHAPES}), got {_short(e['phase'])}")
                phase[i] = VOID if e["phase"] == "void" else AGGREGATE
            for k in ("sieve", "center", "semi_axes", "axes"):
                if k not in e:
                    raise MesostructureError(f"inclusion {i}: missing key '{k}'")
            sieve[i] = _numbers(e["sieve"], (), f"inclusion {i}: 'sieve'")
            centers[i] = _numbers(e["center"], (3,), f"inclusion {i}: 'center'")
            semi[i] = _numbers(e["semi_axes"], (3,), f"inclusion {i}: 'semi_axes'")
            axes[i] = _numbers(e["axes"], (3, 3), f"inclusion {i}: 'axes'")
        min_gap = float(_numbers(d["min_gap"], (), "min_gap"))
        wall_gap = float(_numbers(d["wall_gap"], (), "wall_gap"))
        target = d["target"]
        if not isinstance(target, dict):
            raise MesostructureError("'target' must be an object")
        _check_target(target)
        std = {"format", "version", "units", "domain", "min_gap", "wall_gap", "target", "inclusions"}
        extra = {k: v for k, v in d.items() if k not in std}
        specimen = {"shape": "box"}
        if d["version"] == VERSION_SHAPES:
            shape = dom.get("shape", "box")
            if shape == "cylinder":
                specimen = {"shape": shape, "diameter": dom.get("diameter"), "height": dom.get("height")}
            elif shape != "box":
                raise MesostructureError(f"domain.shape must be 'box' or 'cylinder', got {_short(shape)}")
        elif "shape" in dom:
            raise MesostructureError(f"domain.shape needs version {VERSION_SHAPES}")
        m = cls(origin, size, dom["boundary"], min_gap, wall_gap, target, sieve, centers, semi, axes, extra,
                specimen, phase)
        return m.validate()

    @classmethod
    def from_json(cls, text: Union[str, bytes]) -> "Mesostructure":
        try:
            d = json.loads(text)
        except RecursionError:
            raise MesostructureError("not a JSON mesostructure: nested too deeply") from None
        except ValueError as e:  # JSONDecodeError, UnicodeDecodeError, an integer beyond the int-str limit
            raise MesostructureError(f"not a JSON mesostructure: {str(e).splitlines()[0]}") from None
        return cls.from_dict(d)


def _check_target(t):
    """The keys of ``target`` that report and check read: volume_fraction, size_range, grading, interpolation."""
    for k in ("volume_fraction", "size_range", "grading"):
        if k not in t:
            raise MesostructureError(f"missing key 'target.{k}'")
    phi = float(_numbers(t["volume_fraction"], (), "target.volume_fraction"))
    if not (math.isfinite(phi) and phi > 0):
        raise MesostructureError(f"target.volume_fraction must be a positive number, got {phi:g}")
    rng = _numbers(t["size_range"], (2,), "target.size_range")
    if not (np.all(np.isfinite(rng)) and 0 < rng[0] < rng[1]):
        raise MesostructureError(f"target.size_range must be [dmin, dmax] with 0 < dmin < dmax, got {rng.tolist()}")
    g = t["grading"]
    if not isinstance(g, list) or len(g) < 2:
        raise MesostructureError("target.grading must be a list of at least two [sieve mm, passing %] pairs")
    pts = _numbers(g, (len(g), 2), "target.grading")
    if not np.all(np.isfinite(pts)) or np.any(pts[:, 0] <= 0) or np.any(np.diff(pts[:, 0]) <= 0) \
            or np.any(np.diff(pts[:, 1]) < 0):
        raise MesostructureError("target.grading must hold finite [sieve mm, passing %] pairs, sieves increasing "
                                 "and passing non-decreasing")
    if pts[0, 0] > rng[0] * (1 + 1e-9) or pts[-1, 0] < rng[1] * (1 - 1e-9):
        raise MesostructureError("target.grading does not cover target.size_range")
    p0 = np.interp(rng[0], pts[:, 0], pts[:, 1])
    p1 = np.interp(rng[1], pts[:, 0], pts[:, 1])
    if not p1 > p0:
        raise MesostructureError("target.grading holds no volume in target.size_range")
    if t.get("interpolation", "linear") not in ("linear", "log"):
        raise MesostructureError(f"target.interpolation must be 'linear' or 'log', got {_short(t['interpolation'])}")


def _umask():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def load_mesostructure(path: str) -> Mesostructure:
    """Read and validate a mesostructure file (format in docs/DESIGN.md).

    Parameters
    ----------
    path : str
        A ``.json`` file written by :meth:`Mesostructure.save` (``python3 -m freecad.mesopack pack``).

    Returns
    -------
    Mesostructure
        Validated: orthonormal right-handed axes, inclusions inside the box for ``inside``, finite numbers.

    Raises
    ------
    MesostructureError
        One line naming the problem, also for a missing or unreadable file.
    """
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except FileNotFoundError:
        raise MesostructureError(f"mesostructure file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MesostructureError(f"cannot read {path}: {e}") from None
    return Mesostructure.from_json(text)
