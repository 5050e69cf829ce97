"""Part solids of a mesostructure: inclusions, the specimen box, the matrix and the conforming FEM compound.

FreeCAD + Part only (no GUI). The construction avoids Booleans wherever it can:

* An inclusion is a unit sphere scaled along its three semi-axes, rotated and placed with one ``FreeCAD.Matrix``
  through ``transformGeometry``. The unit sphere is built from eight patches (four in longitude, two in latitude)
  sewn into one closed shell: no closed face with a seam, and the volume integration of the resulting rational
  B-spline patches is exact to ~1e-10 (a one-face sphere gives ~4e-4).
* The matrix is one solid whose shells are the box shell plus the *reversed* shells of the aggregates: it has
  voids exactly where the aggregates are, and it shares the very same faces (same ``TShape``) with them, so the
  compound ``matrix + aggregates`` is conforming without any Boolean (Gmsh binds each shared face once).
* Only the inclusions that cross a box face (``periodic`` boundary, or any inclusion sticking out) are trimmed:
  each one on its own against the box (``common``), then one planar General Fuse of the six box faces with their
  cut faces splits the box faces; the split faces take over the pieces' own edges, so that the matrix and the
  trimmed aggregates share their faces, edges and vertices (:func:`_trim`).
* A cylinder specimen (``meso.shape == "cylinder"``, issue 23) is cast: every inclusion lies wholly inside it (and
  so inside its bounding box: the box's path finds none to trim), so the matrix is the cylinder's shell plus the
  reversed aggregate shells, and
  :func:`specimen_boundary_names` names its ``bottom``, ``top`` and ``mantle`` faces instead of the box faces
  and corners.

Public entry point: :func:`build_geometry` (returns a :class:`MesoGeometry`).
"""

from __future__ import annotations

import itertools
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np

import FreeCAD

from ..core import PackCancelled


def _part_modules_on_path():
    """FreeCAD's Mod/Part on ``sys.path``. freecadcmd and the GUI put it there; a plain Python that imports FreeCAD
    from its lib folder does not, and FreeCAD 1.0 then ends the process without a word (exit 1) in the first
    ``Part.makeCompound``, which needs Mod/Part's Python modules (0.20 does not mind)."""
    import os
    import sys
    try:
        d = os.path.join(FreeCAD.getResourceDir(), "Mod", "Part")
    except Exception:  # noqa: BLE001 - a FreeCAD without the call: nothing to add
        return
    if os.path.isdir(d) and d not in sys.path and os.path.realpath(d) not in map(os.path.realpath, sys.path):
        sys.path.append(d)


_part_modules_on_path()

import Part  # noqa: E402 - after Mod/Part is on sys.path

__all__ = [
    "GeometryError", "MesoGeometry", "build_geometry", "unit_sphere", "inclusion_matrix", "make_inclusion",
    "make_box", "make_cylinder", "make_specimen_solid", "periodic_copies", "shared_face_count", "boundary_names",
    "cylinder_boundary_names", "specimen_boundary_names", "CYLINDER_BOUNDARIES", "sub_shapes",
]

#: absolute length tolerance (mm) below which an inclusion is taken as not crossing a box face
_CROSS_TOL = 1e-7

#: FreeCAD 1.x (topological naming) hands out one sub-shape by name in microseconds, but listing them all costs
#: (``shape.Faces`` of Example 5.1's FEM compound: 0.29 s, 0.01 s on 0.20), and ``Part.makeCompound`` builds an
#: element map of every sub-shape (0.31 s for 2,395 solids; ``Part.Compound`` 0.0003 s). FreeCAD 0.20 lists fast
#: but rebuilds its index map on every ``getElement`` (5 ms each). :func:`sub_shapes` picks the fast way.
_ELEMENT_MAPS = hasattr(Part.Shape(), "ElementMapSize")


def _compound(shapes):
    """A compound of ``shapes``, without FreeCAD 1.x's element map (MesoPack names sub-shapes by index)."""
    return Part.Compound(list(shapes))


def sub_shapes(shape, kind, indices):
    """``[<kind><k> of shape for k in indices]`` (1-based, FreeCAD's order), e.g. ``sub_shapes(s, "Face", [1, 5])``;
    kind "Face", "Vertex", "Shell"."""
    if _ELEMENT_MAPS:
        return [shape.getElement(f"{kind}{k}") for k in indices]
    every = getattr(shape, kind + ("es" if kind == "Vertex" else "s"))
    return [every[k - 1] for k in indices]


class GeometryError(RuntimeError):
    """Building the solids failed (one line naming the stage)."""


# ------------------------------------------------------------------------------------------------ inclusions
_SPHERES = {}


def unit_sphere(fine=False):
    """The unit sphere at the origin as a closed solid of sewn patches (cached; do not modify).

    ``fine=False``: 8 patches (4 in longitude x 2 in latitude), used for inclusions wholly inside the box; the
    volume of a scaled copy integrates to ~1e-10. ``fine=True``: 32 patches (8 x 4), used for inclusions that
    are trimmed by the box: trimmed patches integrate less accurately, smaller ones keep the volume balance
    (matrix + aggregates = box) near 1e-7."""
    key = bool(fine)
    solid = _SPHERES.get(key)
    if solid is None or solid.isNull():
        surf = Part.Sphere()
        nu, nv = (8, 4) if fine else (4, 2)
        faces = [surf.toShape(2 * math.pi * i / nu, 2 * math.pi * (i + 1) / nu,
                              -0.5 * math.pi + math.pi * j / nv, -0.5 * math.pi + math.pi * (j + 1) / nv)
                 for i in range(nu) for j in range(nv)]
        shell = Part.Shell(faces)
        shell.sewShape()
        if shell.ShapeType != "Shell":
            shell = Part.Shell(shell.Faces)
        solid = Part.Solid(shell)
        if solid.Volume < 0:
            solid.reverse()
        if abs(solid.Volume / (4.0 / 3.0 * math.pi) - 1.0) > 1e-9 or not solid.isValid():
            raise GeometryError("could not build the unit sphere")
        _SPHERES[key] = solid
    return solid


def _orthonormal(axes):
    """Nearest proper rotation (rows = principal directions) to a (3, 3) array of nearly orthonormal rows."""
    u, _, vt = np.linalg.svd(np.asarray(axes, dtype=float))
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1.0
        r = u @ vt
    return r


def _fc_matrix(m3, t):
    m3 = np.asarray(m3, dtype=float)
    return FreeCAD.Matrix(m3[0, 0], m3[0, 1], m3[0, 2], float(t[0]),
                          m3[1, 0], m3[1, 1], m3[1, 2], float(t[1]),
                          m3[2, 0], m3[2, 1], m3[2, 2], float(t[2]),
                          0.0, 0.0, 0.0, 1.0)


def inclusion_matrix(center, semi_axes, axes):
    """The ``FreeCAD.Matrix`` mapping the unit sphere onto the ellipsoid: ``x -> R^T diag(l) x + c``
    (``axes`` rows = unit principal directions, ``semi_axes`` (3,) the lengths along them)."""
    r = _orthonormal(axes)
    return _fc_matrix(r.T @ np.diag(np.asarray(semi_axes, dtype=float)), center)


def make_inclusion(center, semi_axes, axes, fine=False):
    """One ellipsoidal inclusion as a Part solid: the unit sphere through ``transformGeometry`` of
    :func:`inclusion_matrix` (scale along the semi-axes, rotate, place)."""
    return unit_sphere(fine).transformGeometry(inclusion_matrix(center, semi_axes, axes)).Solids[0]


class _InclusionFactory:
    """Makes many inclusions fast: the scaled sphere (``transformGeometry`` of the diagonal scale matrix) is
    made once per distinct semi-axes triple, then rotated and placed rigidly (a location, no new geometry).
    The result is the same solid as :func:`make_inclusion` gives."""

    def __init__(self):
        self._scaled = {}

    def __call__(self, center, semi_axes, axes, fine=False):
        key = tuple(float(x) for x in semi_axes) + (bool(fine),)
        base = self._scaled.get(key)
        if base is None:
            base = unit_sphere(fine).transformGeometry(_fc_matrix(np.diag(key[:3]), (0.0, 0.0, 0.0)))
            self._scaled[key] = base
        r = _orthonormal(axes)
        return base.transformed(_fc_matrix(r.T, center), False).Solids[0]

    @property
    def n_scaled(self):
        return len(self._scaled)


def make_box(origin, size):
    """The specimen box as a Part solid."""
    o, s = [float(x) for x in origin], [float(x) for x in size]
    return Part.makeBox(s[0], s[1], s[2], FreeCAD.Vector(*o))


def make_cylinder(origin, diameter, height):
    """The cylinder specimen as a Part solid: axis along z through ``origin[:2] + D/2``, bottom face at
    ``z = origin_z``, top at ``origin_z + H`` (its bounding box is ``origin``, ``(D, D, H)``). Three faces: the
    mantle (one cylindrical face with a seam edge), the top and the bottom disc."""
    o, d, h = [float(x) for x in origin], float(diameter), float(height)
    r = 0.5 * d
    return Part.makeCylinder(r, h, FreeCAD.Vector(o[0] + r, o[1] + r, o[2]), FreeCAD.Vector(0.0, 0.0, 1.0))


def make_specimen_solid(meso):
    """The specimen of a Mesostructure as a Part solid: :func:`make_box` or, for ``meso.shape == "cylinder"``,
    :func:`make_cylinder`."""
    if meso.shape == "cylinder":
        return make_cylinder(meso.origin, meso.specimen["diameter"], meso.specimen["height"])
    return make_box(meso.origin, meso.size)


# ------------------------------------------------------------------------------------------------ periodic images
def periodic_copies(meso):
    """(index, shift (3,)) of every copy of an inclusion whose bounding box meets the box.

    ``inside``: each inclusion once with zero shift. ``periodic``: also the images shifted by +-size along
    each axis that reach into the box (an inclusion crossing a face re-enters through the opposite face)."""
    n = len(meso)
    if n == 0:
        return []
    if meso.boundary != "periodic":
        return [(i, np.zeros(3)) for i in range(n)]
    ext = meso.half_extents()
    lo_box, hi_box = meso.origin, meso.origin + meso.size
    out = []
    shifts = [np.array([i, j, k], dtype=float) for i in (0, -1, 1) for j in (0, -1, 1) for k in (0, -1, 1)]
    for i in range(n):
        for s in shifts:
            c = meso.centers[i] + s * meso.size
            lo, hi = c - ext[i], c + ext[i]
            if np.all(hi > lo_box + _CROSS_TOL) and np.all(lo < hi_box - _CROSS_TOL):
                out.append((i, s * meso.size))
    return out


# ------------------------------------------------------------------------------------------------ the build
@dataclass
class MesoGeometry:
    """The solids of a mesostructure.

    ``aggregates`` (list of Part solids, the FEM compound's solids 2..n+1 in the same order), ``source`` (index
    of the inclusion each comes from), ``sieve`` (its class), ``trimmed`` (bool, cut by the box), ``matrix``
    (one solid: the specimen minus the aggregates), ``box`` (the specimen solid: the box, or for a cylinder
    specimen the cylinder; ``shape`` says which), ``fem`` (compound: matrix first, then the aggregates),
    ``timings`` (s per stage: ``inclusions``, ``trim``, ``matrix`` (the matrix and the FEM compound, one pass),
    ``total``; ``distinct_shapes`` the number of scaled sphere shapes made)."""

    box: object
    matrix: object
    aggregates: list
    source: np.ndarray
    sieve: np.ndarray
    trimmed: np.ndarray
    fem: object
    timings: dict = field(default_factory=dict)
    method: str = ""  #: how the matrix was assembled: "brep" (one pass) or "makeSolid" (fallback)
    #: corners of the matrix that a trimmed inclusion cut off, merged into it: dicts ``source`` (the inclusion),
    #: ``volume`` (mm^3), ``center``, ``neighbours`` (other inclusions it touched)
    pockets: list = field(default_factory=list)
    #: the specimen's shape, "box" or "cylinder" (``box`` is then the cylinder solid)
    shape: str = "box"
    #: air voids built as cavities of the matrix (no solid; the mesh has holes there)
    n_voids: int = 0

    def classes(self):
        return sorted({float(s) for s in self.sieve}, reverse=True)

    def class_compound(self, sieve):
        """The compound of the aggregates of class ``sieve`` (made once: the same shape on every call, so that an
        output that already holds it is seen to, by ``isSame``)."""
        cache = self.__dict__.setdefault("_class_compounds", {})
        key = float(sieve)
        c = cache.get(key)
        if c is None:
            c = _compound([a for a, s in zip(self.aggregates, self.sieve) if float(s) == key])
            cache[key] = c
        return c

    def count(self, role, sieve=None):
        """Solids of an output without making them Python objects: "matrix" 1, "fem" 1 + aggregates,
        "aggregate" those of class ``sieve``."""
        if role == "matrix":
            return 1
        if role == "fem":
            return 1 + len(self.aggregates)
        return int(sum(1 for s in self.sieve if float(s) == float(sieve)))

    def aggregates_compound(self):
        return _compound(self.aggregates)

    def fem_solid_names(self):
        """{'matrix': ('Solid1',), 'aggregates': ('Solid2', ...)} for FEM references on :attr:`fem`."""
        return {"matrix": ("Solid1",),
                "aggregates": tuple("Solid%d" % (k + 2) for k in range(len(self.aggregates)))}


def _report(progress, done, msg):
    if progress is not None:
        progress(float(done), msg)


def _check_cancel(cancel):
    if cancel is not None and cancel():
        raise PackCancelled("geometry build cancelled")


def _on_box(face, lo_box, hi_box, tol):
    """(axis, sign) of the box plane that ``face`` lies on (sign +1 for the upper plane), or None."""
    bb = face.BoundBox
    lo = (bb.XMin, bb.YMin, bb.ZMin)
    hi = (bb.XMax, bb.YMax, bb.ZMax)
    for a in range(3):
        if hi[a] - lo[a] > tol:
            continue
        if abs(lo[a] - lo_box[a]) <= tol and abs(hi[a] - lo_box[a]) <= tol:
            return a, -1.0
        if abs(lo[a] - hi_box[a]) <= tol and abs(hi[a] - hi_box[a]) <= tol:
            return a, 1.0
    return None


def _outward(face, plane):
    """``face`` (planar, on a box plane ``(axis, sign)``) oriented with its normal out of the box."""
    u0, u1, v0, v1 = face.ParameterRange
    n = face.normalAt(0.5 * (u0 + u1), 0.5 * (v0 + v1))
    a, sign = plane
    return face if (n.x, n.y, n.z)[a] * sign > 0 else face.reversed()


class _Faces:
    """A set of faces by identity (``isSame``: same TShape and location, any orientation)."""

    def __init__(self, faces=()):
        self._b = {}
        for f in faces:
            self.add(f)

    def add(self, f):
        self._b.setdefault(f.hashCode(), []).append(f)

    def __contains__(self, f):
        return any(f.isSame(g) for g in self._b.get(f.hashCode(), ()))


def _components(faces):
    """The faces grouped into edge-connected components (lists of indices into ``faces``)."""
    parent = list(range(len(faces)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    edges = {}
    for i, f in enumerate(faces):
        for e in f.Edges:
            bucket = edges.setdefault(e.hashCode(), [])
            for e2, j in bucket:
                if e.isSame(e2):
                    ri, rj = root(i), root(j)
                    if ri != rj:
                        parent[ri] = rj
                    break
            else:
                bucket.append((e, i))
    groups = {}
    for i in range(len(faces)):
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


#: edges shorter than this (mm) are the degenerate edges at the poles of the sphere patches (no 3D curve)
_DEGENERATE = 1e-9


def _check_shell(faces, what):
    """``faces`` form a closed, consistently oriented shell: every edge (degenerate ones at the sphere poles aside)
    used by exactly two of them, once in each direction. ``Part.Shell.isClosed`` does not see an edge that two
    faces hold as different copies, so this is counted here."""
    uses = {}
    for f in faces:
        for e in f.Edges:  # oriented as the face uses them (FreeCAD explores with the orientations composed)
            if e.Length <= _DEGENERATE:
                continue
            uses.setdefault(e.hashCode(), []).append((e, e.Orientation == "Reversed"))
    for bucket in uses.values():
        while bucket:
            e, o = bucket.pop()
            twins = [k for k, (e2, _) in enumerate(bucket) if e2.isSame(e)]
            if len(twins) != 1 or bucket[twins[0]][1] == o:
                p = e.valueAt(0.5 * (e.FirstParameter + e.LastParameter))
                how = "is open" if len(twins) != 1 else "is not consistently oriented"
                raise GeometryError(f"{what} {how} at ({p.x:.4g}, {p.y:.4g}, {p.z:.4g})")
            bucket.pop(twins[0])


def _solid(faces, what):
    _check_shell(faces, what)
    solid = Part.Solid(Part.Shell(list(faces)))
    if solid.Volume < 0:
        solid.reverse()
    return solid


def _rejoin(faces, pieces_faces, tol):
    """``faces`` (the box faces' remainders after the planar General Fuse, which made its own copies of the edges
    and vertices it found on the box faces) with those edges and vertices replaced by the pieces' own, so that
    the remainders and the pieces' curved faces share them. Matched by position (vertices) and by midpoint and
    length (edges), within ``tol`` or twice the pieces' vertex tolerance."""
    from scipy.spatial import cKDTree
    p_edges, p_vertices = [], []
    for f in pieces_faces:
        p_edges.extend(e for e in f.Edges if e.Length > _DEGENERATE)
        p_vertices.extend(f.Vertexes)
    if not p_edges:
        return list(faces)
    # the General Fuse's copies lie within the pieces' tolerances of the originals
    tol = max(tol, min(1e-3, 2.0 * max(v.Tolerance for v in p_vertices)))
    comp = _compound(faces)

    def mid(e):
        p = e.valueAt(0.5 * (e.FirstParameter + e.LastParameter))
        return (p.x, p.y, p.z)
    tree_e = cKDTree(np.array([mid(e) for e in p_edges]))
    tree_v = cKDTree(np.array([(v.X, v.Y, v.Z) for v in p_vertices]))

    def piece_vertex(v):
        d, k = tree_v.query((v.X, v.Y, v.Z))
        return p_vertices[k] if d <= tol and not v.isSame(p_vertices[k]) else None

    def end_vertices(e):
        a, b = e.valueAt(e.FirstParameter), e.valueAt(e.LastParameter)
        vs = e.Vertexes
        return (min(vs, key=lambda v: (v.Point - a).Length), min(vs, key=lambda v: (v.Point - b).Length))

    pairs = []
    for e in comp.Edges:
        if e.Length <= _DEGENERATE:
            continue
        new = None
        for k in tree_e.query_ball_point(mid(e), tol):
            f = p_edges[k]
            if abs(f.Length - e.Length) <= tol and not f.isSame(e):
                new = f, (e.valueAt(e.FirstParameter) - f.valueAt(f.FirstParameter)).Length <= tol
                break
        if new is None and isinstance(e.Curve, Part.Line):
            # a piece of a box edge that ends at a cut: a new segment between the piece's vertices (a vertex
            # swapped into the old edge would have no parameter on it)
            va, vb = end_vertices(e)
            wa, wb = piece_vertex(va), piece_vertex(vb)
            if wa is not None or wb is not None:
                new = Part.Edge(wa or va, wb or vb), True
        if new is not None:
            # BRepTools_ReShape maps the edge as given to the replacement as given: both must run the same way
            # (the parameter runs alike or not, and each one's orientation flag may turn it)
            f, same_param = new
            flip = (not same_param) != (e.Orientation != f.Orientation)
            pairs.append((e, f.reversed() if flip else f))
    return comp.replaceShape(pairs).Faces if pairs else list(faces)


@dataclass
class _Trim:
    """What :func:`_trim` gives: the matrix's outer shell and the shells of the voids the trim leaves in it
    (``shells``), per crossing solid its trimmed piece or None (``pieces``), and the matrix pockets merged into an
    aggregate (``pockets``: dicts ``piece`` (index into ``solids``), ``volume`` (mm^3), ``center``, ``neighbours``
    (the other pieces it borders)); :func:`build_geometry` turns the indices into inclusion indices (``source``)."""

    shells: list
    pieces: list
    pockets: list
    times: dict = field(default_factory=dict)  #: s per step: ``common``, ``split`` (the planar fuse), ``shells``


def _trim(box, solids, cancel=None, progress=None):
    """Trim the solids that cross the box faces, and make the matrix's outer shell with the holes they leave.

    Each solid is intersected with the box on its own (``common``): the inclusions never overlap, and one Boolean
    of them all spent its time and memory on the neighbours whose bounding boxes overlap (12 GB for a 30 mm
    periodic RVE of ellipsoids). One planar General Fuse of the six box faces with the pieces' cut faces then
    splits the box faces; the remainders' edges and vertices on the cuts are replaced by the pieces' own
    (:func:`_rejoin`), so that the matrix and the pieces share them. The matrix's outer boundary (the box faces'
    remainders and the pieces' curved faces, reversed) falls into edge-connected shells: the one with the most
    faces is the matrix's outer shell; one without a box face is a void (a piece that touches the box without
    being cut); any other is a *pocket*, a corner of the box that an inclusion cuts off from the rest of the
    matrix (it happens on valid packings: an ellipsoid that wraps around a box corner). No mesh of the matrix
    reaches a pocket, so it is merged into the aggregate it borders most (faces it shares with other aggregates
    stay shared between the two) and reported.
    """
    bb = box.BoundBox
    lo_box = (bb.XMin, bb.YMin, bb.ZMin)
    hi_box = (bb.XMax, bb.YMax, bb.ZMax)
    tol = 1e-7 * max(bb.XLength, bb.YLength, bb.ZLength)
    t0 = time.perf_counter()
    pieces, cut, cut_plane, curved = [], [], [], {}
    for k, s in enumerate(solids):
        if k % 20 == 0:
            _check_cancel(cancel)
            if progress is not None:
                progress(0.9 * k / max(1, len(solids)), f"trimming inclusion {k + 1}/{len(solids)} at the box faces")
        got = s.common(box).Solids
        if len(got) > 1:  # an ellipsoid and a box are convex: so is their intersection
            raise GeometryError(f"trimming crossing inclusion {k} gave {len(got)} pieces")
        piece = got[0] if got else None
        pieces.append(piece)
        if piece is None:
            continue
        curved[k] = []
        for f in piece.Faces:
            plane = _on_box(f, lo_box, hi_box, tol)
            if plane is None:
                curved[k].append(f)
            else:
                cut.append(f)
                cut_plane.append(plane)
    _check_cancel(cancel)
    t1 = time.perf_counter()
    if progress is not None:
        progress(0.9, f"splitting the box faces at {len(cut)} cuts")
    box_faces = box.Faces
    images = box_faces[0].generalFuse(box_faces[1:] + cut)[1] if cut else [[] for _ in box_faces]
    n_box = len(box_faces)
    covered = _Faces(g for j in range(len(cut)) for g in images[n_box + j])
    remainder = [g for i in range(n_box) for g in images[i] or [box_faces[i]] if g not in covered]
    rejoined = _rejoin(remainder, cut, 10 * tol)
    t2 = time.perf_counter()
    if len(rejoined) != len(remainder):
        raise GeometryError("rejoining the box faces to the trimmed inclusions lost faces")
    faces, owner = [], {}
    for g in rejoined:
        plane = _on_box(g, lo_box, hi_box, tol)
        faces.append(_outward(g, plane))
    n_rem = len(faces)
    for k, fs in curved.items():
        for f in fs:
            owner[len(faces)] = k
            faces.append(f.reversed())
    groups = _components(faces)
    with_box = [g for g in groups if any(i < n_rem for i in g)]
    if not with_box:
        raise GeometryError("trimming left no matrix at the box faces")
    main = max(with_box, key=len)
    _check_shell([faces[i] for i in main], "the matrix's outer shell after the trim")
    shells = [Part.Shell([faces[i] for i in main])]
    pockets = []
    for g in groups:
        if g is main:
            continue
        if not any(i < n_rem for i in g):  # a piece's whole surface inside the box: a void of the matrix
            _check_shell([faces[i] for i in g], "a void left by the trim")
            shells.append(Part.Shell([faces[i] for i in g]))
            continue
        area = {}
        for i in g:
            if i in owner:
                area[owner[i]] = area.get(owner[i], 0.0) + faces[i].Area
        if not area:
            raise GeometryError("a part of the matrix is cut off by the box faces alone")
        k = max(area, key=area.get)
        pocket = _solid([faces[i] for i in g], "a matrix pocket")
        mine = _Faces(faces[i] for i in g if owner.get(i) == k)
        kept = [f for f in pieces[k].Faces if f not in mine]
        added = [faces[i] for i in g if owner.get(i) != k]
        pieces[k] = _solid(kept + added, f"trimmed inclusion {k} with a matrix pocket")
        c = pocket.CenterOfMass
        pockets.append({"piece": k, "volume": float(pocket.Volume), "center": (c.x, c.y, c.z),
                        "neighbours": sorted(set(area) - {k})})
    return _Trim(shells, pieces, pockets, {"common": t1 - t0, "split": t2 - t1, "shells": time.perf_counter() - t2})


def build_geometry(meso, progress=None, cancel=None):
    """Build the solids of a :class:`~freecad.mesopack.core.Mesostructure`.

    Parameters
    ----------
    meso : Mesostructure
    progress : callable(done: float in [0, 1], message: str), optional
    cancel : callable() -> bool, optional; when it returns True, raises ``PackCancelled``.

    Returns
    -------
    MesoGeometry

    Raises
    ------
    GeometryError
        A stage failed (e.g. the trim of the crossing inclusions), or an inclusion sticks out of a cylinder
        specimen (a cast cylinder holds every inclusion inside; nothing is trimmed).
    """
    t0 = time.perf_counter()
    timings = {}
    if meso.shape == "cylinder" and len(meso):
        # cast: every inclusion inside the mantle and the ends (then inside the bounding box, so none is trimmed)
        gaps = meso.region().wall_gaps(meso.centers, meso.shape_matrices())
        out = np.flatnonzero(gaps < -1e-9 * float(np.max(meso.size)))
        if len(out):
            raise GeometryError(f"inclusion {int(out[0])} sticks out of the cylinder specimen ({len(out)} do): a "
                                "cylinder is cast, its inclusions are not trimmed")
    box = make_specimen_solid(meso)
    copies = periodic_copies(meso)
    lo_box, hi_box = meso.origin, meso.origin + meso.size
    ext = meso.half_extents()
    factory = _InclusionFactory()
    order = sorted(range(len(copies)), key=lambda k: (-float(meso.sieve[copies[k][0]]), k))
    inner, inner_src, crossing, crossing_src, cavities = [], [], [], [], []
    is_void = meso.is_void
    n = max(1, len(order))
    for j, k in enumerate(order):
        i, shift = copies[k]
        c = meso.centers[i] + shift
        lo, hi = c - ext[i], c + ext[i]
        if np.all(lo >= lo_box - _CROSS_TOL) and np.all(hi <= hi_box + _CROSS_TOL):
            if is_void[i]:  # an air void: a cavity of the matrix, no solid
                cavities.append(factory(c, meso.semi_axes[i], meso.axes[i]))
                continue
            inner.append(factory(c, meso.semi_axes[i], meso.axes[i]))
            inner_src.append(i)
        elif is_void[i]:
            raise GeometryError(f"air void {i} crosses a face of the periodic box: voids that cross the faces are "
                                "not built yet (pack the voids with a box boundary 'inside', or without voids)")
        else:
            crossing.append(factory(c, meso.semi_axes[i], meso.axes[i], fine=True))
            crossing_src.append(i)
        if j % 200 == 0:
            _check_cancel(cancel)
            _report(progress, 0.6 * j / n, f"inclusion solids {j}/{len(order)}")
    timings["inclusions"] = time.perf_counter() - t0
    timings["distinct_shapes"] = factory.n_scaled

    t1 = time.perf_counter()
    trimmed, pockets = [], []
    if crossing:
        _check_cancel(cancel)
        _report(progress, 0.6, f"trimming {len(crossing)} inclusions that cross the box faces")
        try:
            cut = _trim(box, crossing, cancel,
                        None if progress is None else (lambda f, m: _report(progress, 0.6 + 0.2 * f, m)))
        except (GeometryError, PackCancelled):
            raise
        except Exception as e:  # noqa: BLE001 - OCC failures come as generic exceptions
            raise GeometryError(f"trimming the inclusions that cross the box failed: {e}") from None
        outer, trimmed, pockets = cut.shells, cut.pieces, cut.pockets
        timings.update({f"trim_{k}": v for k, v in cut.times.items()})
    else:
        outer = box.Shells
    timings["trim"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    _check_cancel(cancel)
    _report(progress, 0.8, "matrix solid and FEM compound")
    kept_trim = [(s, src) for s, src in zip(trimmed, crossing_src) if s is not None]
    aggregates = inner + [s for s, _ in kept_trim]
    source = np.array(inner_src + [src for _, src in kept_trim], dtype=int)
    flags = np.array([False] * len(inner) + [True] * len(kept_trim), dtype=bool)
    # keep the FEM order by class (descending), then by input order
    perm = sorted(range(len(aggregates)), key=lambda k: (-float(meso.sieve[source[k]]), k))
    aggregates = [aggregates[k] for k in perm]
    source, flags = source[perm], flags[perm]
    void_shells = []  # the trimmed ones are holes of the outer shell already
    for a in inner + cavities:  # (the air voids: holes with no solid in them)
        for sh in a.Shells:
            void_shells.append(sh.reversed())
    shells = list(outer) + void_shells
    fem = _assemble_brep(shells, aggregates)
    method = "brep"
    if fem is None:  # fall back to OCCT's solid maker (correct as well, but it classifies: ~1.5 ms per void)
        method = "makeSolid"
        matrix = Part.makeSolid(_compound(shells))
        if matrix.ShapeType != "Solid":
            raise GeometryError(f"the matrix came out as a {matrix.ShapeType}, not a Solid")
        if matrix.countElement("Shell") != len(shells):
            raise GeometryError(f"the matrix has {matrix.countElement('Shell')} shells, expected {len(shells)}")
        fem = _compound([matrix] + aggregates)
    else:
        solids = fem.Solids
        matrix, aggregates = solids[0], solids[1:]
    timings["matrix"] = time.perf_counter() - t2  # the matrix and the FEM compound come out of one pass
    timings["total"] = time.perf_counter() - t0
    _report(progress, 1.0, f"{len(aggregates)} aggregates ({len(kept_trim)} trimmed)"
            + (f", {len(cavities)} air voids" if cavities else "") + ", matrix and FEM compound"
            + (" (cylinder)" if meso.shape == "cylinder" else ""))
    sieve = meso.sieve[source] if len(source) else np.zeros(0)
    for p in pockets:
        p["source"] = int(crossing_src[p.pop("piece")])
        p["neighbours"] = [int(crossing_src[k]) for k in p["neighbours"]]
    if pockets:
        FreeCAD.Console.PrintMessage(
            "MesoPack: " + "; ".join(
                "inclusion {} cuts a corner of the matrix off the rest ({:.3g} mm^3 at ({:.4g}, {:.4g}, {:.4g})): "
                "it is made part of that aggregate".format(p["source"], p["volume"], *p["center"]) for p in pockets)
            + "\n")
    return MesoGeometry(box, matrix, aggregates, source, np.asarray(sieve, dtype=float), flags, fem, timings,
                        method, pockets, meso.shape, len(cavities))


def _assemble_brep(shells, aggregates):
    """The FEM compound ``[matrix, *aggregates]`` with the matrix a solid made of ``shells`` (outer first, then the
    reversed aggregate shells), built in one pass through OCCT's BREP text format.

    ``Part.makeSolid`` would do the same but calls ``BRepLib::OrientClosedSolid``, which classifies a point
    against every face (seconds for 2,000 ellipsoids); the shells are oriented already. So the compound
    ``[compound(shells), *aggregates]`` is written as BREP, the inner compound's record type ``Co`` is changed to
    ``So`` (a solid and a compound are written alike: type, flags, oriented children) and the text is read back.
    One file keeps every shared face shared. Returns None when anything does not check out (the caller then
    falls back to ``makeSolid``)."""
    try:
        outer = _compound([_compound(shells)] + list(aggregates))
        text = outer.exportBrepToString()
        records = [m for m in _CO_RECORD.finditer(text)]
        if len(records) != 2:  # the inner compound and the outer one (written last)
            return None
        inner = records[0]
        text = text[:inner.start(1)] + "So" + text[inner.end(1):]
        fem = Part.Shape()
        fem.importBrepFromString(text)
        if fem.ShapeType != "Compound":
            return None
        kids = fem.childShapes(False, False)
        if len(kids) != 1 + len(aggregates) or kids[0].ShapeType != "Solid":
            return None
        if kids[0].countElement("Shell") != len(shells) or fem.countElement("Solid") != 1 + len(aggregates):
            return None
        if fem.countElement("Face") != outer.countElement("Face"):
            return None
        return _compound([kids[0]] + kids[1:])
    except Exception:  # noqa: BLE001 - any surprise: use the slow, safe path
        return None


_CO_RECORD = re.compile(r"^(Co)\n", re.M)


# ------------------------------------------------------------------------------------------------ checks
def shared_face_count(a, b):
    """Number of faces of shape ``a`` that are the same face (same TShape and location) as a face of ``b``."""
    buckets = {}
    for f in b.Faces:
        buckets.setdefault(f.hashCode(), []).append(f)
    count = 0
    for f in a.Faces:
        if any(f.isSame(g) for g in buckets.get(f.hashCode(), ())):
            count += 1
    return count


def boundary_names(shape, origin, size, tol=None, fast=True):
    """Names of the box faces and corners in ``shape`` (the FEM compound): {"x0": ["Face3", ...], ...,
    "z1": [...], "c000": "Vertex5", ..., "c111": ...}. A face belongs to side x0 when it is planar and all its
    vertices lie on the plane x = origin_x (within ``tol``, default 1e-7 of the largest edge); periodic
    structures have several faces per side (the trimmed aggregates' cut faces too). Corners c<ijk> are the
    vertices at origin + (i, j, k) * size.

    ``fast``: on MesoPack's FEM compound (matrix first) only the faces that can lie on the box are tested: the
    matrix's outer shell (the compound's first faces) and the faces that no matrix shell holds (the cut faces of
    trimmed aggregates, numbered after the matrix's); the corners among the outer shell's vertices (the first
    ones). Example 5.1 on 0.20: 0.25 s instead of 1.2 s (a bounding box per B-spline face); on 1.0 0.14 s, where
    listing the sub-shapes took 1.75 s (:func:`sub_shapes` makes only the tested ones). Any other shape, or a
    corner not found there, falls back to testing every face / vertex (``fast=False`` always does)."""
    origin = np.asarray(origin, dtype=float)
    size = np.asarray(size, dtype=float)
    tol = 1e-7 * float(size.max()) if tol is None else tol
    out = {f"{ax}{s}": [] for ax in "xyz" for s in "01"}
    n_faces = shape.countElement("Face")
    cand = _candidates(shape, n_faces) if fast else None
    if cand is None:
        cand = (range(n_faces), None)
    face_idx, n_outer_vertices = cand
    face_idx = list(face_idx)
    for k, face in zip(face_idx, sub_shapes(shape, "Face", [k + 1 for k in face_idx])):
        bb = face.BoundBox
        lo = np.array([bb.XMin, bb.YMin, bb.ZMin])
        hi = np.array([bb.XMax, bb.YMax, bb.ZMax])
        for a, ax in enumerate("xyz"):
            if hi[a] - lo[a] > tol:
                continue
            for s, plane in (("0", origin[a]), ("1", origin[a] + size[a])):
                if abs(lo[a] - plane) <= tol and abs(hi[a] - plane) <= tol:
                    out[f"{ax}{s}"].append(f"Face{k + 1}")
    for key in out:
        out[key].sort(key=lambda name: int(name[4:]))
    corners = {}
    for i, j, l in itertools.product((0, 1), repeat=3):
        corners[(i, j, l)] = origin + np.array([i, j, l]) * size

    def find(vertexes, found):
        for k, v in enumerate(vertexes, start=1):
            p = np.array([v.X, v.Y, v.Z])
            for key, c in corners.items():
                if np.abs(p - c).max() <= tol:
                    found["c%d%d%d" % key] = f"Vertex{k}"
        return found
    found = {}
    if n_outer_vertices is not None:
        found = find(sub_shapes(shape, "Vertex", range(1, n_outer_vertices + 1)), {})
    if len(found) < 8:
        found = find(shape.Vertexes, {})
    out.update(found)
    return out


#: the names :func:`cylinder_boundary_names` gives (the ``Boundaries`` keys of a cylinder's FEM compound)
CYLINDER_BOUNDARIES = ("bottom", "top", "mantle")


def cylinder_boundary_names(shape, origin, diameter, height, tol=None, fast=True):
    """Names of the cylinder specimen's faces in ``shape`` (the FEM compound): {"bottom": ["Face3"], "top":
    ["Face2"], "mantle": ["Face1"]}. The cylinder stands on its axis along z through ``origin[:2] + D/2``
    (:func:`make_cylinder`). A face is the bottom (top) when all of it lies on the plane z = origin_z
    (origin_z + H) within ``tol`` (default 1e-7 of max(D, H)); it is the mantle when its surface is a cylinder of
    radius D/2 about the axis, or (any other curved surface) when a 5 x 5 grid of its points lies at D/2 from the
    axis within ``tol``. There are no corners (a cast cylinder cuts no aggregate). ``fast``: as for
    :func:`boundary_names`, only the faces of the matrix's outer shell are tested on MesoPack's compound."""
    origin = np.asarray(origin, dtype=float)
    r, h = 0.5 * float(diameter), float(height)
    ax, ay = origin[0] + r, origin[1] + r
    z0, z1 = origin[2], origin[2] + h
    tol = 1e-7 * max(2.0 * r, h) if tol is None else tol
    out = {k: [] for k in CYLINDER_BOUNDARIES}
    n_faces = shape.countElement("Face")
    cand = _candidates(shape, n_faces) if fast else None
    face_idx = list(range(n_faces) if cand is None else cand[0])
    for k, face in zip(face_idx, sub_shapes(shape, "Face", [k + 1 for k in face_idx])):
        bb = face.BoundBox
        if bb.ZLength <= tol:
            for key, plane in (("bottom", z0), ("top", z1)):
                if abs(bb.ZMin - plane) <= tol and abs(bb.ZMax - plane) <= tol:
                    out[key].append(f"Face{k + 1}")
            continue
        if bb.ZMin < z0 - tol or bb.ZMax > z1 + tol:
            continue
        if _on_mantle(face, bb, ax, ay, r, tol):
            out["mantle"].append(f"Face{k + 1}")
    for key in out:
        out[key].sort(key=lambda name: int(name[4:]))
    return out


def _on_mantle(face, bb, ax, ay, r, tol):
    """``face`` lies on the cylinder of radius ``r`` about the vertical axis through (ax, ay)."""
    # the farthest point of the face's xy bounding rectangle from the axis: nearer than r, it cannot be on it
    far = math.hypot(max(abs(bb.XMin - ax), abs(bb.XMax - ax)), max(abs(bb.YMin - ay), abs(bb.YMax - ay)))
    if far < r - tol:
        return False
    surf = face.Surface
    if isinstance(surf, Part.Cylinder):
        a, c = surf.Axis, surf.Center
        parallel = math.hypot(a.x, a.y) <= 1e-9 * a.Length
        return parallel and abs(surf.Radius - r) <= tol and math.hypot(c.x - ax, c.y - ay) <= tol
    if isinstance(surf, Part.Plane):
        return False
    u0, u1, v0, v1 = face.ParameterRange
    for u in np.linspace(u0, u1, 5):
        for v in np.linspace(v0, v1, 5):
            p = face.valueAt(float(u), float(v))
            if abs(math.hypot(p.x - ax, p.y - ay) - r) > tol:
                return False
    return True


def specimen_boundary_names(shape, meso, tol=None, fast=True):
    """The named boundaries of ``shape`` (the FEM compound of the Mesostructure ``meso``) for its specimen's
    shape: :func:`boundary_names` (x0..z1, c000..c111) for a box, :func:`cylinder_boundary_names` (bottom, top,
    mantle) for a cylinder."""
    if meso.shape == "cylinder":
        return cylinder_boundary_names(shape, meso.origin, meso.specimen["diameter"], meso.specimen["height"],
                                       tol, fast)
    return boundary_names(shape, meso.origin, meso.size, tol, fast)


def _candidates(shape, n_faces):
    """(indices of the faces that can lie on the box, number of leading vertices that hold the corners) for a
    compound whose first child is the matrix solid (outer shell first), else None. The compound's faces and
    vertices are numbered depth first: the matrix's outer shell, its other shells, then the faces of the
    aggregates that the matrix does not share (cut faces of trimmed aggregates). Only the few sub-shapes compared
    are made Python objects (FreeCAD 1.x lists sub-shapes slowly)."""
    try:
        if shape.ShapeType != "Compound":
            return None
        kids = shape.childShapes(False, False)
        if not kids or kids[0].ShapeType != "Solid":
            return None
        matrix = kids[0]
        if matrix.countElement("Shell") < 1:
            return None
        outer = sub_shapes(matrix, "Shell", [1])[0]
        n_outer = outer.countElement("Face")
        n_matrix = matrix.countElement("Face")
        if n_outer > n_faces or n_matrix > n_faces:
            return None
        first = list(range(1, n_outer + 1))
        if not all(a.isSame(b) for a, b in zip(sub_shapes(shape, "Face", first), sub_shapes(outer, "Face", first))):
            return None
        if n_matrix and not sub_shapes(shape, "Face", [n_matrix])[0].isSame(
                sub_shapes(matrix, "Face", [n_matrix])[0]):
            return None
        n_ov = outer.countElement("Vertex")
        if n_ov < 1 or n_ov > shape.countElement("Vertex"):
            return None
        ends = [1, n_ov]
        if not all(a.isSame(b) for a, b in zip(sub_shapes(shape, "Vertex", ends), sub_shapes(outer, "Vertex", ends))):
            return None
        return list(range(n_outer)) + list(range(n_matrix, n_faces)), n_ov
    except Exception:  # noqa: BLE001 - any surprise: test every face
        return None
