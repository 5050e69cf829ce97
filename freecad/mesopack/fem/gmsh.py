"""Meshing a MesoPack analysis with Gmsh: FreeCAD's own ``GmshTools``, with progress and Cancel.

:func:`mesh` runs the very steps of FreeCAD's ``GmshTools.create_mesh()`` (group resolution, ``.brep`` and
``.geo``, Gmsh, reading the ``.unv``), except that Gmsh runs as a child process that is polled: ``progress``
is called and ``cancel`` asked about five times a second, so a GUI keeps processing events, and a cancel
kills Gmsh and leaves the mesh object as it was. What the FEM workbench does for MesoPack mesh objects
(linear-time references, one Gmsh thread, the repair of curved elements and the report) is in
:mod:`.fastrefs` and :mod:`.gmshpatch`, wired into FEM's ``GmshTools`` by :mod:`.patches`; it is the same
whether the mesh is made here, by the Gmsh task panel's Apply or by ``GmshTools(mesh).create_mesh()``.

:func:`mesh_quality` checks a FemMesh directly (corner tetrahedra: inverted and degenerate elements, volume
per group, nodes shared by two groups).
"""

from __future__ import annotations

import os
import re
import subprocess
import threading
import time


from .gmshpatch import MeshError, group_names, is_mesopack_mesh, report

__all__ = ["mesh", "mesh_quality", "parse_gmsh_log", "MeshError", "MeshCancelled", "check_references",
           "gmsh_tools"]


class MeshCancelled(MeshError):
    """The user cancelled meshing (the mesh object is unchanged)."""


#: Gmsh log lines -> (progress fraction, message)
_STAGES = (("Meshing 1D", 0.05, "meshing curves"), ("Meshing 2D", 0.15, "meshing surfaces"),
           ("Meshing 3D", 0.45, "meshing volumes"), ("Optimizing", 0.75, "optimizing"),
           ("Meshing order 2", 0.85, "second-order nodes"), ("Writing", 0.92, "writing the mesh"))


def gmsh_tools(mesh_obj, analysis=None):
    """FreeCAD's ``GmshTools`` for ``mesh_obj`` (with MesoPack's wrappers, :mod:`.patches`). FreeCAD 0.20 and
    1.0 take ``(mesh_obj, analysis)``; 1.1 takes the mesh object alone (its analysis is its parent group)."""
    import inspect

    from . import patches
    from femmesh.gmshtools import GmshTools
    patches.install()
    if len(inspect.signature(GmshTools.__init__).parameters) <= 2:  # (self, obj): FreeCAD 1.1
        return GmshTools(mesh_obj)
    return GmshTools(mesh_obj, analysis)


def check_references(mesh_obj):
    """Raise :class:`MeshError` naming the first mesh group or analysis member whose reference names a
    sub-shape that the meshed shape does not have (a stale analysis)."""
    from .analysis import mesh_shape
    from .fastrefs import subshapes, _split, _TYPES
    part = mesh_shape(mesh_obj)
    if part is None:
        raise MeshError(f"{mesh_obj.Label} has no shape to mesh")
    owners = list(mesh_obj.MeshGroupList or []) + list(getattr(mesh_obj, "MeshRegionList", []) or [])
    for an in mesh_obj.InList:
        if an.isDerivedFrom("Fem::FemAnalysis"):
            owners += [o for o in an.Group if hasattr(o, "References")]
    for o in owners:
        for ref_obj, subs in (getattr(o, "References", None) or []):
            if ref_obj is None or ref_obj.Shape.isNull():
                continue
            for sub in subs:
                # FreeCAD 1.x prefixes "?" to a reference whose element it lost when the shape changed
                missing = str(sub).startswith("?")
                kind, number = _split(str(sub).lstrip("?"))
                if kind is None:
                    continue
                n = len(subshapes(ref_obj.Shape, _TYPES[kind]))
                if number > n:
                    raise MeshError(f"{o.Label} references {ref_obj.Label}.{sub}, which does not exist "
                                    f"({ref_obj.Label} has {n} {_TYPES[kind].lower()}): the analysis is stale")
                if missing:
                    raise MeshError(f"{o.Label} references {ref_obj.Label}.{sub}, which FreeCAD marks missing "
                                    f"(the shape was rebuilt): the analysis is stale")


def _resolve(target):
    analysis = None
    mesh_obj = target
    if target.isDerivedFrom("Fem::FemAnalysis"):
        from .analysis import gmsh_mesh_of
        analysis = target
        mesh_obj = gmsh_mesh_of(analysis)
        if mesh_obj is None:
            raise MeshError(f"{analysis.Label} holds no Gmsh mesh object")
    else:
        for o in mesh_obj.InList:
            if o.isDerivedFrom("Fem::FemAnalysis"):
                analysis = o
    return mesh_obj, analysis


def _run_gmsh(tools, progress, cancel, poll=0.2):
    """Gmsh on the .geo as a polled child process; returns its filtered stderr like ``run_gmsh_with_geo``."""
    cmd = [tools.gmsh_bin, "-", tools.temp_file_geo]
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                errors="replace")
    except OSError as e:
        raise MeshError(f"cannot run Gmsh ({tools.gmsh_bin}): {e}") from None
    err_lines, state = [], {"frac": 0.0, "msg": "starting Gmsh"}

    def read_out():
        for line in proc.stdout:
            for key, frac, msg in _STAGES:
                if key in line and frac >= state["frac"]:
                    state.update(frac=frac, msg=msg)

    def read_err():
        err_lines.extend(proc.stderr)

    readers = [threading.Thread(target=read_out, daemon=True), threading.Thread(target=read_err, daemon=True)]
    for r in readers:
        r.start()
    t0 = time.perf_counter()
    try:
        while proc.poll() is None:
            if cancel is not None and cancel():
                proc.kill()
                proc.wait()
                raise MeshCancelled("meshing cancelled")
            if progress is not None:
                progress(0.1 + 0.8 * state["frac"], f"Gmsh: {state['msg']} ({time.perf_counter() - t0:.0f} s)")
            time.sleep(poll)
    except BaseException:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        raise
    for r in readers:
        r.join(timeout=5)
    error = "".join(err_lines)
    useless = "Warning : Unknown element type for UNV export (MSH type 15) - output file might be invalid"
    error = "".join(s for s in error.replace(useless, "").splitlines(True) if s.strip("\r\n"))
    if proc.returncode != 0 and not os.path.exists(tools.temp_file_mesh):
        raise MeshError(f"Gmsh failed (exit {proc.returncode}): " + (error.strip().splitlines() or [""])[-1])
    return error


def _read_polled(tools, mesh_obj, progress, cancel, poll=0.1):
    """Check, repair and read Gmsh's mesh in a worker thread (numpy and FreeCAD's reader: no document
    access) while this thread keeps calling ``progress``; then set it on the mesh object here."""
    import Fem

    from .gmshpatch import cad_inputs, cad_volumes, finish_read, prepare_read
    box = {}
    ours = is_mesopack_mesh(mesh_obj)
    cad = cad_inputs(tools) if ours else None  # document access here, the measuring in the worker

    def work():
        try:
            if ours:
                box["rep"] = prepare_read(tools)
                box["rep"]["_cad_volumes"] = cad_volumes(cad)
            if not box.get("rep", {}).get("inverted"):
                t = time.perf_counter()
                # FreeCAD's reader holds the interpreter lock throughout (C++): the GUI stops for its duration
                # (56,773 linear tetrahedra: 0.2 s on a quiet machine here, 1.25 s with a load average of 4),
                # measured in the report
                box["mesh"] = Fem.read(tools.temp_file_mesh)
                if ours:
                    box["rep"]["femmesh_read"] = time.perf_counter() - t
        except BaseException as e:  # noqa: BLE001 - handed to the caller below
            box["error"] = e

    if not os.path.exists(getattr(tools, "temp_file_mesh", "")):
        raise MeshError("Gmsh wrote no mesh (see its log)")
    worker = threading.Thread(target=work, name="MesoPack mesh reader", daemon=True)
    worker.start()
    t0 = time.perf_counter()
    cancelled = False
    while worker.is_alive():
        if progress:
            progress(0.92, f"checking and reading the mesh ({time.perf_counter() - t0:.0f} s)")
        if cancel is not None and not cancelled and cancel():
            cancelled = True  # the reader cannot be interrupted: its result is dropped
        worker.join(poll)
    if cancelled:
        raise MeshCancelled("meshing cancelled")
    if "error" in box:
        raise box["error"]
    if ours:
        finish_read(tools, box["rep"], box.get("mesh"))
    else:
        mesh_obj.FemMesh = box["mesh"]


def mesh(target, size=None, progress=None, cancel=None, working_dir=None, check=False, **size_kw):
    """Mesh an analysis made by ``make_fem_analysis`` (or its Gmsh mesh object) with Gmsh.

    Parameters
    ----------
    target : the ``Fem::FemAnalysis`` or its Gmsh mesh object
    size : optional size setting applied first (see :func:`freecad.mesopack.fem.sizing.apply_size`):
        "coarse" | "default" | "fine" or a dict; keywords (``characteristic_length``, ``curvature``, ...) too
    progress : callable(done in [0, 1], message), called about five times a second while Gmsh runs
    cancel : callable() -> bool, polled as often; True kills Gmsh and raises :class:`MeshCancelled`
    working_dir : folder for the Gmsh files (default: FreeCAD's FEM preference)
    check : also run :func:`mesh_quality` on the FemMesh (slow for millions of elements)

    Returns
    -------
    dict: ``analysis`` and ``mesh_object`` (names), ``time`` and ``times`` (s, per stage), ``nodes``, ``elements``,
    ``volumes``, ``tetras``, ``groups`` ({name: elements} of the mesh group objects' groups), ``log`` (Gmsh's
    stderr), ``gmsh`` (:func:`parse_gmsh_log`), ``geo`` (path), and for a MesoPack mesh object its report
    (``phases`` with mesh and CAD volumes, ``inverted``, ``gamma_min``, ``gamma_mean``, ``repair``). Raises
    :class:`MeshError` (no mesh, invalid elements, stale references) and
    :class:`MeshCancelled`; the mesh object is then unchanged.
    """
    mesh_obj, analysis = _resolve(target)
    if size is not None or size_kw:
        from .sizing import apply_size
        apply_size(mesh_obj, size, **size_kw)
    times = {}
    t_all = time.perf_counter()
    if progress:
        progress(0.0, "checking references")
    check_references(mesh_obj)
    # FreeCAD 1.1's GmshTools sets the mesh object's Tool to itself: put back when the mesh is not made
    tool_before = mesh_obj.Tool if "Tool" in mesh_obj.PropertiesList else _NO_TOOL
    try:
        return _mesh(mesh_obj, analysis, progress, cancel, working_dir, check, times, t_all)
    except BaseException:
        if tool_before is not _NO_TOOL and mesh_obj.Tool is not tool_before:
            mesh_obj.Tool = tool_before
        raise


_NO_TOOL = object()


def _mesh(mesh_obj, analysis, progress, cancel, working_dir, check, times, t_all):
    t = t_all
    from .fastrefs import scoped
    tools = gmsh_tools(mesh_obj, analysis)
    ours = is_mesopack_mesh(mesh_obj)
    # MesoPack's own path does its work itself, wrappers of FEM's GmshTools (fem.patches) or not
    with scoped():
        tools.update_mesh_data()
    times["references"] = time.perf_counter() - t
    t = time.perf_counter()
    if working_dir:
        os.makedirs(os.path.dirname(os.path.abspath(working_dir)) or ".", exist_ok=True)
        tools.get_tmp_file_paths(working_dir, True)
    else:
        tools.get_tmp_file_paths()
    tools.get_gmsh_command()
    if progress:
        progress(0.05, "writing the geometry for Gmsh")
    tools.write_gmsh_input_files()
    if ours and not hasattr(type(tools).__dict__.get("write_geo"), "_mesopack_original"):
        from .gmshpatch import rewrite_geo
        rewrite_geo(tools)
    times["write_input"] = time.perf_counter() - t
    t = time.perf_counter()
    log = _run_gmsh(tools, progress, cancel)
    if ours:
        from .gmshpatch import retry_without_periodic
        again = retry_without_periodic(tools, log, lambda: _run_gmsh(tools, progress, cancel))
        log = log if again is None else again
    times["gmsh"] = time.perf_counter() - t
    if cancel is not None and cancel():
        raise MeshCancelled("meshing cancelled")
    t = time.perf_counter()
    try:
        _read_polled(tools, mesh_obj, progress, cancel)
    except MeshError as e:
        first = first_gmsh_error(log or "")
        if first and first not in str(e):
            raise MeshError(f"{e}; Gmsh: {first}") from None
        raise
    times["read"] = time.perf_counter() - t
    fm = mesh_obj.FemMesh
    own = group_names(mesh_obj)
    # the mesh group objects' groups (FreeCAD 1.1 also makes one of every solid, face and edge)
    groups = {fm.getGroupName(g): len(fm.getGroupElements(g)) for g in fm.Groups
              if not own or fm.getGroupName(g) in own}
    res = {"analysis": analysis.Name if analysis is not None else None, "mesh_object": mesh_obj.Name,
           "nodes": fm.NodeCount, "elements": fm.VolumeCount, "volumes": fm.VolumeCount,
           "tetras": fm.TetraCount, "groups": groups, "log": log or "", "gmsh": parse_gmsh_log(log or ""),
           "geo": getattr(tools, "temp_file_geo", "")}
    if fm.VolumeCount == 0:
        first = first_gmsh_error(log or "")
        raise MeshError("Gmsh made no volume elements" + (": " + first if first else ""))
    if is_mesopack_mesh(mesh_obj):
        rep = report(mesh_obj)
        for k in ("phases", "inverted", "gamma_min", "gamma_mean", "repair", "order", "check_time"):
            if k in rep:
                res[k] = rep[k]
    if check:
        q = mesh_quality(fm, groups=own or None)
        res["quality"] = q
        if q["inverted"] or q["degenerate"]:
            raise MeshError(f"{q['inverted']} inverted and {q['degenerate']} degenerate elements in the mesh")
    times["total"] = time.perf_counter() - t_all
    res["times"] = times
    res["time"] = times["total"]
    try:
        mesh_obj.purgeTouched()
    except Exception:  # noqa: BLE001
        pass
    if progress:
        progress(1.0, f"{res['elements']} elements, {res['nodes']} nodes")
    return res


def first_gmsh_error(text):
    """The first of Gmsh's own error lines (not its summary box), without the "Error   :" prefix, or ""."""
    for line in text.splitlines():
        m = re.match(r"\s*Error\s*:\s*(.*\S)", line)
        if m and not re.match(r"(-+|Mesh generation error summary|\d+ (errors?|warnings?)|Check the full log.*)$",
                              m.group(1)):
            return m.group(1)
    return ""


def parse_gmsh_log(text):
    """Numbers from Gmsh's log: {'negative_jacobians': n, 'errors': n, 'warnings': n, 'worst_distortion': x}."""
    out = {"negative_jacobians": 0, "errors": 0, "warnings": 0, "worst_distortion": None}
    for m in re.finditer(r"(\d+) elements? with jac\. < 0", text):
        out["negative_jacobians"] += int(m.group(1))
    m = re.search(r"(\d+) errors?", text)
    if m:
        out["errors"] = int(m.group(1))
    m = re.search(r"(\d+) warnings?", text)
    if m:
        out["warnings"] = int(m.group(1))
    m = re.search(r"worst distortion = ([-0-9.eE+]+)", text)
    if m:
        out["worst_distortion"] = float(m.group(1))
    if re.search(r"^Error\s*:", text, re.M):
        out["errors"] = max(out["errors"], 1)
    return out


def mesh_quality(fem_mesh, rel_tol=1e-12, groups=None):
    """Signed volumes of the tetrahedra (corner nodes) of a FemMesh.

    Returns {'elements', 'inverted' (elements whose sign differs from the majority), 'degenerate' (|V| at most
    rel_tol times the volume of the regular tetrahedron on the element's longest edge), 'min_volume',
    'total_volume', 'group_volumes' {name: volume}, 'shared_nodes' {pair of group names: count of nodes used by
    elements of both}}. ``groups``: the names of the volume groups to measure (default: all; FreeCAD 1.1 also
    makes a group of every solid, and the pairs of thousands of groups are millions)."""
    import numpy as np

    from ..core import tetmesh

    nodes = fem_mesh.Nodes
    ids = sorted(nodes)
    index = {n: k for k, n in enumerate(ids)}
    xyz = np.array([[nodes[n].x, nodes[n].y, nodes[n].z] for n in ids])
    vol_ids = list(fem_mesh.Volumes)
    corners = np.empty((len(vol_ids), 4), dtype=np.int64)
    for k, e in enumerate(vol_ids):
        nn = fem_mesh.getElementNodes(e)
        corners[k] = [index[nn[0]], index[nn[1]], index[nn[2]], index[nn[3]]]
    p = xyz[corners]
    v = tetmesh.linear_volumes(p)
    sign = 1.0 if (v > 0).sum() >= (v < 0).sum() else -1.0
    av = np.abs(v)
    out = {"elements": len(v), "inverted": int(((v * sign) < 0).sum()),
           "degenerate": int((av <= rel_tol * tetmesh.regular_volumes(p)).sum()),
           "min_volume": float(av.min()) if len(av) else 0.0,
           "total_volume": float(av.sum()), "group_volumes": {}, "shared_nodes": {}}
    pos = {e: k for k, e in enumerate(vol_ids)}
    group_nodes = {}
    for g in fem_mesh.Groups:
        if fem_mesh.getGroupElementType(g) != "Volume":
            continue
        name = fem_mesh.getGroupName(g)
        if groups is not None and name not in groups:
            continue
        rows = [pos[e] for e in fem_mesh.getGroupElements(g) if e in pos]
        out["group_volumes"][name] = float(av[rows].sum())
        group_nodes[name] = set(np.unique(corners[rows]).tolist())
    names = sorted(group_nodes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            out["shared_nodes"][f"{a}|{b}"] = len(group_nodes[a] & group_nodes[b])
    return out
