"""What FreeCAD's own ``GmshTools`` does for a *MesoPack* Gmsh mesh object.

A MesoPack mesh object is FreeCAD's own Gmsh mesh object (``ObjectsFem.makeMeshGmsh``) with MesoPack's
properties added (group "MesoPack", :data:`MARK` among them). The FEM workbench meshes it exactly as any
other: the Gmsh task panel's Apply, ``GmshTools(mesh).create_mesh()``, a macro. :mod:`.patches` wraps
methods of FreeCAD's ``GmshTools`` class with the functions here; for every other mesh object they do exactly
what they did. The
.geo is written by ``write_geo`` in FreeCAD 0.20 and 1.x; the mesh is read by ``read_and_set_new_mesh``
(0.20, and ``create_mesh`` in 1.x) or by ``update_properties`` (the 1.x task panel, which runs Gmsh in a
QProcess).

For a MesoPack mesh object:

* ``write_geo``: the ``.geo`` that FreeCAD wrote gets ``General.NumThreads = 1`` (Gmsh's parallel meshing
  gives a different mesh on every run; the same input must give the same mesh) and a curve-integration
  tolerance of 1e-5 (:data:`LC_INTEGRATION`: Gmsh's default spent half of its time on the curves), meshes
  opposite box faces alike (:func:`periodic_block`; property ``MesoPackPeriodic``; when Gmsh cannot,
  ``run_gmsh_with_geo`` warns and meshes again without), sizes the small faces that the box cuts out of
  aggregates by their own extent (:func:`cut_faces_block`), and also saves the mesh as an ASCII ``.msh`` beside
  FreeCAD's ``.unv`` (for the repair and the report below).
* ``read_and_set_new_mesh``: before FreeCAD reads Gmsh's ``.unv``,
  - curved quadratic elements that are not provably valid (Gmsh's "negative Jacobians": in the 0.1 mm gaps
    between aggregates the curved mid-side nodes of one surface reach across the gap) are repaired
    (``core.tetmesh.repair_curved``): first the straight mid-side nodes inside each phase follow the curved
    interfaces (no phase volume changes), then curved ones are moved back towards the straight edge, as little
    as needed; the ``.unv`` gets the moved coordinates;
  - the mesh is measured (``core.tetmesh.summary``: elements and exact volumes per phase, gamma) and the
    result is stored as JSON in the mesh object's ``MesoPackReport``;
  - an element that is still invalid is an error (:class:`MeshError`), raised before the mesh is set.
"""

from __future__ import annotations

import json
import math
import os
import re
import time

__all__ = ["MARK", "MeshError", "is_mesopack_mesh", "report", "prepare_read", "finish_read", "mesh_arrays",
           "rewrite_geo", "wrap_read", "group_names"]

#: the property that marks a MesoPack Gmsh mesh object
MARK = "MesoPackSize"


class MeshError(RuntimeError):
    """Gmsh did not produce a usable mesh (one line naming the reason)."""


#: ``MesoPackState`` of a mesh made from the current mesostructure (objects/mesostructure.py sets the emptied one)
MESH_CURRENT = "Up to date"

def is_mesopack_mesh(mesh_obj):
    return mesh_obj is not None and MARK in getattr(mesh_obj, "PropertiesList", ())


def report(mesh_obj):
    """The stored report of the last mesh (dict; empty when there is none)."""
    try:
        return json.loads(mesh_obj.MesoPackReport or "{}")
    except (AttributeError, ValueError):
        return {}


def _msh_path(tools):
    return os.path.splitext(tools.temp_file_geo)[0] + "_mesopack.msh"


#: Gmsh's tolerance for integrating the element size along each curve (default 1e-9). The curves of the
#: ellipsoids are B-spline arcs whose size comes from their curvature; at 1e-9, meshing the 21,871 curves of
#: Ex. 5.2 alone took 84 s of Gmsh's 177 s, at 1e-5 it takes 7 s and gives the same number of nodes on every
#: curve, moved by at most 2e-5 mm (``bench/bench_gmsh_stages.py``).
LC_INTEGRATION = 1e-5
LC_INTEGRATION_LINE = f"Mesh.LcIntegrationPrecision = {LC_INTEGRATION:g}; // MesoPack: see fem/gmshpatch.py\n"


def periodic_block(origin, size, eps=None):
    """.geo lines that mesh the box faces x1, y1, z1 as translates of x0, y0, z0 (``Periodic Surface``):
    every surface on a "-" face is paired with the surface on the opposite face whose bounding box is its
    translate (as in Gmsh's tutorial t18), so that periodic boundary conditions tie node to node. Prints how
    many surfaces were paired."""
    o, L = [float(v) for v in origin], [float(v) for v in size]
    eps = 1e-4 * max(L) if eps is None else float(eps)
    g = "{:.12g}".format
    out = [PERIODIC_BEGIN, "// (opposite box faces meshed alike, for periodic boundary conditions)",
           f"mpEps = {g(eps)};", "mpPairs = 0;", "mpFaces = 0;"]
    for a in range(3):
        lo = [o[k] - eps for k in range(3)]
        hi = [o[k] + L[k] + eps for k in range(3)]
        hi[a] = o[a] + eps
        d = [0.0, 0.0, 0.0]
        d[a] = L[a]
        sh = [f"mpBB({k})-mpEps+{g(d[k])}" for k in range(3)] + [f"mpBB({k + 3})+mpEps+{g(d[k])}" for k in range(3)]
        same = " && ".join(f"Fabs(mpBB2({k})-{g(d[k % 3])}-mpBB({k})) < mpEps" for k in range(6))
        out += [f"mpLo() = Surface In BoundingBox {{{', '.join(g(v) for v in lo + hi)}}};",
                "mpFaces += #mpLo();",
                "For mpI In {0:#mpLo()-1}",
                "  mpBB() = BoundingBox Surface {mpLo(mpI)};",
                f"  mpHi() = Surface In BoundingBox {{{', '.join(sh)}}};",
                "  For mpJ In {0:#mpHi()-1}",
                "    mpBB2() = BoundingBox Surface {mpHi(mpJ)};",
                f"    If ({same})",
                f"      Periodic Surface {{mpHi(mpJ)}} = {{mpLo(mpI)}} Translate {{{', '.join(g(v) for v in d)}}};",
                "      mpPairs += 1;",
                "    EndIf",
                "  EndFor",
                "EndFor"]
    out.append('Printf("MesoPack periodic mesh: %g of %g box-face surfaces paired", mpPairs, mpFaces);')
    out.append(PERIODIC_END)
    return "\n".join(out) + "\n"


#: size factor of the faces that the box cuts out of aggregates (see :func:`cut_faces_block`); 0: off
CUT_FACE_SIZE = 0.25
#: which cut faces are small: extent below this times the smallest aggregate's diameter
CUT_FACE_EXTENT = 0.5


def cut_faces_block(origin, size, factor=None, max_extent=None):
    """.geo lines that give every small planar surface on the box faces (where the box cuts an aggregate of a
    periodic structure; extent below ``max_extent``, default half the box) a mesh size of ``factor`` times its
    own extent, on its points.

    An aggregate that crosses a box face by a little is cut into a shallow cap. At the sizes that come from
    its curvature, Gmsh meshed such a cap with its boundary vertices only: its curved surface then had the
    same flat triangles as the cut face under it, and the volume mesh failed ("Invalid boundary mesh
    (overlapping facets)", a 0.59 mm cut face of a 5 mm sphere in a 30 mm cube). Sized by its own extent
    the cut face's boundary gets enough vertices for the cap to have inner ones. Larger cut faces (deeper cuts,
    which Gmsh meshed) and the faces of the matrix keep their sizes (MesoPack passes half the smallest
    aggregate's diameter as ``max_extent``: all cut faces refined made a periodic lattice's mesh 56 % larger);
    Gmsh takes the smallest of the sizes it is given, so no size grows."""
    o, L = [float(v) for v in origin], [float(v) for v in size]
    factor = CUT_FACE_SIZE if factor is None else float(factor)
    eps = 1e-4 * max(L)
    g = "{:.12g}".format
    out = [CUT_BEGIN, "// (small faces cut out of aggregates by the box: mesh size from their own extent)",
           "mpCut() = {};"]
    for a in range(3):
        for side in (0.0, L[a]):
            lo = [o[k] - eps for k in range(3)]
            hi = [o[k] + L[k] + eps for k in range(3)]
            lo[a], hi[a] = o[a] + side - eps, o[a] + side + eps
            out.append(f"mpCut() += Surface In BoundingBox {{{', '.join(g(v) for v in lo + hi)}}};")
    out += ["mpCutN = 0;",
            "For mpI In {0:#mpCut()-1}",
            "  mpBB() = BoundingBox Surface {mpCut(mpI)};",
            "  mpD = Max(mpBB(3) - mpBB(0), Max(mpBB(4) - mpBB(1), mpBB(5) - mpBB(2)));",
            f"  If (mpD < {g(0.5 * min(L) if max_extent is None else min(float(max_extent), 0.5 * min(L)))})",
            f"    MeshSize {{ PointsOf {{ Surface {{mpCut(mpI)}}; }} }} = {g(factor)} * mpD;",
            "    mpCutN += 1;",
            "  EndIf",
            "EndFor",
            'Printf("MesoPack: %g faces cut out of aggregates by the box sized", mpCutN);',
            CUT_END]
    return "\n".join(out) + "\n"


def mantle_size(radius, wall_gap):
    """The largest mesh size on a cylinder's mantle whose flat triangles stay within half the wall gap of the
    curved face (a chord of length h lies h^2 / (8 R) inside it): larger, a triangle of the mantle cuts into an
    aggregate that keeps the wall gap from the true mantle (Gmsh: "PLC Error: A segment and a facet intersect",
    a Ø20 mm cylinder with a 0.1 mm wall gap at the coarse setting). None without a gap (nothing to keep)."""
    if not wall_gap > 0:
        return None
    return math.sqrt(4.0 * float(radius) * float(wall_gap))


def mantle_block(surfaces, size):
    """.geo lines that give the points of the mantle surfaces (Gmsh's surface numbers: the compound's face
    numbers) the mesh size ``size``; Gmsh takes the smallest of the sizes it is given and extends the boundary's
    sizes over the surface."""
    ids = ", ".join(str(int(k)) for k in surfaces)
    return (f"{MANTLE_BEGIN}\n// (the cylinder's mantle: its flat triangles within half the wall gap of it)\n"
            f"MeshSize {{ PointsOf {{ Surface {{{ids}}}; }} }} = {size:.12g};\n{MANTLE_END}\n")


MANTLE_BEGIN = "// MesoPack cylinder mantle: begin"
MANTLE_END = "// MesoPack cylinder mantle: end"
CUT_BEGIN = "// MesoPack cut faces: begin"
CUT_END = "// MesoPack cut faces: end"
PERIODIC_BEGIN = "// MesoPack periodic mesh: begin"
PERIODIC_END = "// MesoPack periodic mesh: end"


def periodic_failed(log):
    """Whether Gmsh's log says that it could not mesh the paired surfaces alike."""
    return bool(re.search(r"Periodic meshing of (surface|curve)", log or ""))


def drop_periodic(tools):
    """Remove MesoPack's periodic block from the .geo (after Gmsh failed on it); True when there was one."""
    path = tools.temp_file_geo
    with open(path) as f:
        text = f.read()
    a, b = text.find(PERIODIC_BEGIN), text.find(PERIODIC_END)
    if a < 0 or b < a:
        return False
    with open(path, "w") as f:
        f.write(text[:a] + text[b + len(PERIODIC_END):].lstrip("\n"))
    tools._mesopack_periodic = False
    return True


def retry_without_periodic(tools, log, run):
    """When Gmsh failed on the periodic pairs: warn, drop them and return ``run()`` (Gmsh again); else None."""
    if not (periodic_failed(log) and drop_periodic(tools)):
        return None
    first = next((ln.split(":", 1)[-1].strip() for ln in log.splitlines() if "Periodic meshing of" in ln), "")
    import FreeCAD
    FreeCAD.Console.PrintWarning(
        f"MesoPack: Gmsh could not mesh the opposite box faces alike ({first}); meshing again without: periodic "
        "boundary conditions will interpolate their ties\n")
    return run()


def _meso_of(mesh_obj):
    """The mesostructure (core) whose FEM compound the mesh object meshes, or None."""
    src = _meshed_object(mesh_obj)
    if src is None:
        return None
    from ..objects.mesostructure import is_mesostructure
    for o in src.InList:
        if is_mesostructure(o):
            m = o.Proxy.mesostructure(o)
            if m is not None:
                return m
    return None


def _specimen_volume(mesh_obj):
    """The specimen volume (mm^3: the box's, or the cylinder's) of the Mesostructure whose FEM compound the mesh
    object meshes, or None."""
    m = _meso_of(mesh_obj)
    if m is None:
        return None
    if m.shape != "box":
        return float(m.box_volume())
    return float(m.size[0] * m.size[1] * m.size[2])


def rewrite_geo(tools):
    """Rewrite the .geo that FreeCAD's ``write_geo`` wrote, for a MesoPack mesh object (see the module)."""
    path = tools.temp_file_geo
    with open(path) as f:
        text = f.read()
    text, n = re.subn(r"General\.NumThreads\s*=\s*\d+;", "General.NumThreads = 1;", text)
    if not n:
        text = "General.NumThreads = 1; // MesoPack: one thread, the same mesh on every run\n" + text
    if not re.search(r"Mesh\.LcIntegrationPrecision\s*=", text):
        text = text.replace("General.NumThreads = 1;", "General.NumThreads = 1;\n" + LC_INTEGRATION_LINE, 1)
    meso = _meso_of(tools.mesh_obj)
    # the periodic pairs and the cut faces are of box faces: a cylinder specimen has neither (it is cast)
    box = None if meso is None or meso.shape != "box" else (meso.origin, meso.size)
    m = re.search(r"^Mesh\s+\d;", text, re.M)  # the meshing command ("Mesh  3;" in 0.20 and 1.x)
    if box is not None and m is not None:
        extra = ""
        if CUT_FACE_SIZE > 0 and len(meso.semi_axes):
            extra = cut_faces_block(*box, max_extent=CUT_FACE_EXTENT * 2.0 * float(meso.semi_axes[:, 0].min()))
        if bool(getattr(tools.mesh_obj, "MesoPackPeriodic", True)):
            extra += periodic_block(*box)
            tools._mesopack_periodic = True
        text = text[:m.start()] + extra + text[m.start():]
    elif meso is not None and meso.shape == "cylinder" and m is not None:
        part = _meshed_object(tools.mesh_obj)
        names = dict(getattr(part, "Boundaries", {}) or {}) if part is not None else {}
        faces = [int(f[4:]) for f in str(names.get("mantle", "")).split(",") if f.startswith("Face")]
        h = mantle_size(0.5 * float(meso.specimen["diameter"]), meso.wall_gap)
        if faces and h is not None:
            text = text[:m.start()] + mantle_block(faces, h) + text[m.start():]
    msh = _msh_path(tools)
    save_all = "0" if getattr(tools, "group_elements", None) else "1"
    block = ("// MesoPack: the mesh also as ASCII .msh, for the validity repair and the quality report\n"
             f"Mesh.Format = 1;\nMesh.MshFileVersion = 2.2;\nMesh.Binary = 0;\nMesh.SaveAll = {save_all};\n"
             f'Save "{msh}";\nMesh.Format = 10; // back to: by the file extension\n')
    # before FreeCAD's own save block ("// save", then Save "<name>.unv"), in 0.20 and in 1.x
    m = re.search(r"^// save\s*$", text, re.M) or re.search(r'^Mesh\.Format = 2;', text, re.M)
    if m is None:
        saves = list(re.finditer(r'^Save "', text, re.M))
        if not saves:
            raise MeshError(f"unexpected .geo from FreeCAD's GmshTools (no Save line): {path}")
        m = saves[-1]
    text = text[:m.start()] + block + text[m.start():]
    with open(path, "w") as f:
        f.write(text)
    try:
        os.remove(msh)  # a stale file must never be taken for this run's mesh
    except OSError:
        pass


def _rewrite_unv_nodes(path, tags, coords, old):
    """Replace the coordinates of the nodes ``tags`` in the .unv file (dataset 2411); ``old`` are the
    coordinates they must have there now (the .msh and the .unv number the nodes alike: checked)."""
    want = {int(t): (c, o) for t, c, o in zip(tags, coords, old)}
    with open(path) as f:
        lines = f.readlines()
    i, n = 0, len(lines)
    while i < n - 1:
        if lines[i].strip() == "-1" and lines[i + 1].strip() == "2411":
            break
        i += 1
    else:
        raise MeshError(f"{path}: no node dataset (2411)")
    i += 2
    done = 0
    while i < n - 1 and lines[i].strip() != "-1":
        tag = int(lines[i].split(None, 1)[0])
        hit = want.get(tag)
        if hit is not None:
            c, o = hit
            was = [float(x.replace("D", "E")) for x in lines[i + 1].split()]
            if max(abs(a - b) for a, b in zip(was, o)) > 1e-9 * (1.0 + max(abs(x) for x in o)):
                raise MeshError(f"{path}: node {tag} is not the node of the same number in the .msh")
            lines[i + 1] = "%25.16E%25.16E%25.16E\n" % (c[0], c[1], c[2])
            done += 1
        i += 2
    if done != len(want):
        raise MeshError(f"{path}: {len(want) - done} of the repaired nodes are not in the .unv")
    with open(path, "w") as f:
        f.writelines(lines)


def group_names(mesh_obj):
    """The names of the groups that the mesh object's mesh group objects give the mesh (FEM names a group after
    the object, or its label with ``UseLabel``)."""
    return {g.Label if getattr(g, "UseLabel", False) else g.Name for g in (mesh_obj.MeshGroupList or [])}


def _own_groups(mesh_obj, tets, phys, names):
    """The tetrahedra of the mesh group objects' groups alone. FreeCAD 1.1 also makes a physical group of every
    solid ("Solid1", ...), and Gmsh's .msh 2.2 writes an element once per physical group that holds it: each
    tetrahedron came twice. Unchanged when the mesh groups do not cover the mesh (or there are none)."""
    import numpy as np
    own = group_names(mesh_obj)
    keep = [t for t, n in names.items() if n in own]
    if not keep or len(keep) == len(names):
        return tets, phys, names
    mask = np.isin(phys, keep)
    if not mask.any():
        return tets, phys, names
    return tets[mask], phys[mask], {t: names[t] for t in keep}


def _before_read(tools):
    """Repair and measure the mesh Gmsh wrote (MesoPack mesh objects only); returns the report dict."""
    import numpy as np

    from ..core import tetmesh

    mesh_obj = tools.mesh_obj
    t0 = time.perf_counter()
    msh = _msh_path(tools)
    if not os.path.exists(msh):
        raise MeshError("Gmsh wrote no mesh (see the Gmsh log in the Report view)")
    tags, nodes, tets, phys, names = tetmesh.read_msh2_tets(msh, names=True)
    tets, phys, names = _own_groups(mesh_obj, tets, phys, names)
    if not len(tets):
        raise MeshError("Gmsh made no tetrahedra (see the Gmsh log in the Report view)")
    rep = {"gmsh_file": msh, "periodic_mesh": bool(getattr(tools, "_mesopack_periodic", False))}
    curved = tets.shape[1] == 10 and not bool(getattr(mesh_obj, "SecondOrderLinear", True))
    if curved and bool(getattr(mesh_obj, "MesoPackRepair", True)):
        before = nodes.copy()
        r = tetmesh.repair_curved(nodes, tets, phases=phys)
        moved = np.flatnonzero(np.any(nodes != before, axis=1))
        if len(moved):
            _rewrite_unv_nodes(tools.temp_file_mesh, tags[moved], nodes[moved], before[moved])
        rep["repair"] = r
    s = tetmesh.summary(nodes, tets, phys, names)
    rep.update(s)
    # the mesh as arrays (repaired coordinates, Gmsh node order), for MesoPack's own solver input
    arrays = os.path.splitext(msh)[0] + "_arrays.npz"
    np.savez(arrays, tags=tags, nodes=nodes, tets=tets, phys=phys,
             names=np.array(json.dumps({str(k): v for k, v in names.items()})))
    rep["arrays"] = arrays
    rep["check_time"] = time.perf_counter() - t0
    return rep


def mesh_arrays(mesh_obj):
    """The last mesh of a MesoPack mesh object as arrays: dict ``tags`` (m,), ``nodes`` (m, 3), ``tets``
    (n, 4 | 10) indices (Gmsh order), ``phys`` (n,), ``names`` {phys: group name}; None when it is not
    available (no mesh, or its files are gone)."""
    import numpy as np
    path = report(mesh_obj).get("arrays")
    if not path or not os.path.exists(path) or mesh_obj.FemMesh.VolumeCount == 0:
        return None
    with np.load(path) as z:
        out = {k: z[k] for k in ("tags", "nodes", "tets", "phys")}
        out["names"] = {int(k): v for k, v in json.loads(str(z["names"])).items()}
    if len(out["tets"]) != mesh_obj.FemMesh.VolumeCount:
        return None
    return out


def prepare_read(tools):
    """The work before FreeCAD reads the mesh (repair, report): files only, safe in a worker thread."""
    return _before_read(tools)


def finish_read(tools, rep, fem_mesh):
    """Set ``fem_mesh`` (FreeCAD's ``Fem.read`` of the repaired ``.unv``) on the mesh object and store the
    report; raises :class:`MeshError` without setting anything when an element is invalid."""
    if rep.get("inverted"):
        _after_read(tools, rep)  # raises
    t = time.perf_counter()
    tools.mesh_obj.FemMesh = fem_mesh  # FreeCAD copies the mesh here, in the GUI thread (about 20 us per element)
    rep["femmesh_assign"] = time.perf_counter() - t
    _after_read(tools, rep)


def _after_read(tools, rep):
    mesh_obj = tools.mesh_obj
    rep["packing"] = getattr(mesh_obj, "MesoPackPacking", "")
    src = _meshed_object(mesh_obj)
    if src is not None and "PackingId" in getattr(src, "PropertiesList", ()):
        rep["packing"] = src.PackingId
    cad = rep.pop("_cad_volumes", None)
    if cad is None:
        cad = _cad_volumes(tools)
    if cad:
        rep["cad_volumes"] = cad
        for name, ph in rep.get("phases", {}).items():
            if name in cad and cad[name] > 0:
                ph["cad_volume"] = cad[name]
                ph["volume_error"] = ph["volume"] / cad[name] - 1.0
    if "MesoPackReport" in mesh_obj.PropertiesList:
        mesh_obj.MesoPackReport = json.dumps(rep, sort_keys=True)
    if "MesoPackState" in mesh_obj.PropertiesList:
        mesh_obj.MesoPackState = MESH_CURRENT
    if rep.get("inverted"):
        raise MeshError(f"{rep['inverted']} invalid (inverted) elements remain in the mesh of {mesh_obj.Label}")


def _meshed_object(mesh_obj):
    for prop in ("Part", "Shape"):
        if prop in mesh_obj.PropertiesList:
            v = getattr(mesh_obj, prop)
            if v is not None and not hasattr(v, "ShapeType"):
                return v
    return None


def cad_inputs(tools):
    """What :func:`cad_volumes` needs, read from the document (call it in the GUI thread): the meshed shape's
    solids, the mesh groups' solid indices, and the specimen volume (box or cylinder) when the shape is a
    Mesostructure's FEM compound (which partitions the specimen); None when there is nothing to measure."""
    part = _meshed_object(tools.mesh_obj)
    groups = getattr(tools, "group_elements", None) or {}
    # the mesh group objects' groups only (FreeCAD 1.1 also makes a group of every solid, face and edge)
    own = group_names(tools.mesh_obj)
    groups = {k: v for k, v in groups.items() if k in own}
    if part is None or not groups:
        return None
    from .fastrefs import subshapes
    solids = subshapes(part.Shape, "Solids")
    idx = {}
    for name, elems in groups.items():
        ks = [int(e[5:]) - 1 for e in elems if str(e).startswith("Solid") and str(e)[5:].isdigit()]
        if ks and all(0 <= k < len(solids) for k in ks):
            idx[name] = ks
    return {"solids": solids, "groups": idx, "box_volume": _specimen_volume(tools.mesh_obj)}


def cad_volumes(inputs):
    """CAD volume of each mesh group: the sum of its solids' volumes. On a FEM compound (a partition of the
    specimen box) the solid with the most faces, the matrix with its voids, is the box volume minus all the
    others: its own volume integral took 0.6 s of the 1.16 s for 27 solids here, in one call that holds
    the interpreter lock; each of the others takes a few hundredths of a second, so a worker thread can
    measure them while the GUI keeps running."""
    if not inputs:
        return {}
    solids, groups, box = inputs["solids"], inputs["groups"], inputs["box_volume"]
    used = sorted({k for ks in groups.values() for k in ks})
    vol = {}
    big = max(used, key=lambda k: len(solids[k].Faces)) if box and set(used) == set(range(len(solids))) else None
    for k in used:
        if k != big:
            vol[k] = float(solids[k].Volume)
    if big is not None:
        vol[big] = box - sum(vol.values())
    return {name: float(sum(vol[k] for k in ks)) for name, ks in groups.items()}


def _cad_volumes(tools):
    """CAD volume of each mesh group (see :func:`cad_volumes`)."""
    return cad_volumes(cad_inputs(tools))


_JACOBIAN = re.compile(r"^.*Warning\s*:\s*(\w+) mesh: worst distortion = \S+ \(.*?(\d+) elements with jac\. < 0\).*$",
                       re.M)
_SUMMARY = re.compile(r"^\s*Warning\s*:\s*(-{5,}|Mesh generation error summary|\d+ warnings?|0 errors?|"
                      r"Check the full log for details)\s*$")


def split_jacobian_warnings(text):
    """Gmsh's stderr without its warnings about curved elements with a negative Jacobian (``Volume mesh: worst
    distortion = -1.7 (avg = 0.96, 9 elements with jac. < 0)``), which MesoPack's repair then removes, and
    without the error summary when no other warning or error is left: (the rest, [(what, count)])."""
    text = text or ""
    found = [(m.group(1), int(m.group(2))) for m in _JACOBIAN.finditer(text)]
    if not found:
        return text, []
    rest = [ln for ln in _JACOBIAN.sub("", text).splitlines() if ln.strip()]
    if not [ln for ln in rest if not _SUMMARY.match(ln) and re.match(r"\s*(Warning|Error)", ln)]:
        rest = [ln for ln in rest if not _SUMMARY.match(ln)]
    return "\n".join(rest) + ("\n" if rest else ""), found


def jacobian_note(found, rep):
    """The Report-view line that answers Gmsh's negative-Jacobian warnings after the repair (``rep``: the mesh
    report; None when Gmsh gave none)."""
    if not found:
        return None
    said = ", ".join(f"{n:,} ({what.lower()} mesh)" for what, n in found)
    r = rep.get("repair") or {}
    left = int(rep.get("inverted", 0) or 0)
    if left:
        return (f"MesoPack: Gmsh reported elements with jac. < 0: {said}; after MesoPack's repair {left:,} "
                "invalid elements are left: the mesh is not used")
    fixed = int(r.get("invalid_before", 0) or 0)
    return (f"MesoPack: Gmsh reported elements with jac. < 0: {said}; MesoPack's repair of the curved "
            f"mid-side nodes made every element valid ({fixed:,} invalid before it, "
            f"{int(r.get('moved', 0) or 0):,} mid-side nodes moved): none is left")


def wrap_read(orig_read):
    """FreeCAD's reader of Gmsh's mesh (``read_and_set_new_mesh``, ``update_properties``) with the repair and the
    report before it, for MesoPack mesh objects (:mod:`.patches` installs it)."""

    def read(self, *args, **kwargs):
        if not is_mesopack_mesh(self.mesh_obj) or getattr(self, "error", False):
            return orig_read(self, *args, **kwargs)
        if not os.path.exists(getattr(self, "temp_file_mesh", "")):
            return orig_read(self, *args, **kwargs)  # Gmsh failed: FreeCAD reports it
        rep = _before_read(self)
        note = jacobian_note(getattr(self, "_mesopack_jacobian", None), rep)
        if rep.get("inverted"):
            if note:
                import FreeCAD
                FreeCAD.Console.PrintWarning(note + "\n")
            _after_read(self, rep)  # stores the report and raises: an invalid mesh is never set
        result = orig_read(self, *args, **kwargs)
        _after_read(self, rep)
        if note:
            import FreeCAD
            FreeCAD.Console.PrintMessage(note + "\n")
        return result
    return read
