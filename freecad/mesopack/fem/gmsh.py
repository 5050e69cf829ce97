"""Gmsh meshing helpers for MesoPack analyses (headless).

:func:`mesh` runs FreeCAD's own ``femmesh.gmshtools.GmshTools`` on the analysis' Gmsh mesh object. The only
change is how the mesh groups are resolved: FreeCAD searches every referenced solid in the shape by comparing
geometry (quadratic in the number of solids, minutes for 2,000 aggregates); MesoPack's groups reference solids
of the very compound that is meshed by name (``Solid1``, ``Solid2``, ...), so they are taken as they are.
The result is the same ``.geo`` file: ``Merge`` of the BREP (no Boolean, no fragmenting: the faces are shared
already), ``Physical Volume`` per group, ``Mesh 3``.

:func:`mesh_quality` checks a FemMesh: every tetrahedron's signed volume (corner nodes) has the same sign and is
not degenerate, and returns the volume per group and the number of nodes shared by two groups.
"""

from __future__ import annotations

import re
import time

import FreeCAD

__all__ = ["MesoGmshTools", "mesh", "mesh_quality", "parse_gmsh_log", "MeshError"]


class MeshError(RuntimeError):
    """Gmsh did not produce a usable mesh (one line naming the reason)."""


def _gmsh_tools_class():
    from femmesh.gmshtools import GmshTools
    return GmshTools


def MesoGmshTools(mesh_obj, analysis=None):  # noqa: N802 - behaves like a class
    """A ``GmshTools`` whose mesh groups are read by name when they reference the meshed object itself."""
    base = _gmsh_tools_class()

    class _Tools(base):
        def get_group_data(self):
            from .analysis import mesh_shape
            part = mesh_shape(self.mesh_obj)
            direct = {}
            others = []
            for mg in self.mesh_obj.MeshGroupList:
                refs = list(mg.References or [])
                if refs and all(r[0] == part and all(str(s).startswith("Solid") for s in r[1]) for r in refs):
                    key = mg.Label if getattr(mg, "UseLabel", False) else mg.Name
                    direct[key] = [str(s) for r in refs for s in r[1]]
                else:
                    others.append(mg)
            if others:
                # FreeCAD's own search for groups that reference other objects
                saved = self.mesh_obj.MeshGroupList
                try:
                    self.mesh_obj.MeshGroupList = others
                    base.get_group_data(self)
                finally:
                    self.mesh_obj.MeshGroupList = saved
            self.group_elements.update(direct)
            if direct:
                FreeCAD.Console.PrintLog(f"  MesoPack mesh groups: {sorted(direct)}\n")

    return _Tools(mesh_obj, analysis)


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


def mesh(analysis_or_mesh, characteristic_length=None, working_dir=None, check=True):
    """Mesh an analysis made by ``make_fem_analysis`` (or its Gmsh mesh object) with Gmsh.

    Returns a dict: ``time`` (s), ``nodes``, ``volumes`` (elements), ``tetras``, ``groups`` ({name: elements}),
    ``log`` (Gmsh's stderr), ``gmsh`` (:func:`parse_gmsh_log`), and with ``check`` also ``quality``
    (:func:`mesh_quality`). Raises :class:`MeshError` when Gmsh made no volume elements or (``check``) when an
    element is inverted."""
    mesh_obj = analysis_or_mesh
    analysis = None
    if analysis_or_mesh.isDerivedFrom("Fem::FemAnalysis"):
        analysis = analysis_or_mesh
        from .analysis import _gmsh_mesh_of
        mesh_obj = _gmsh_mesh_of(analysis)
        if mesh_obj is None:
            raise MeshError(f"{analysis.Label} holds no Gmsh mesh object")
    if characteristic_length:
        mesh_obj.CharacteristicLengthMax = float(characteristic_length)
    t = time.perf_counter()
    tools = MesoGmshTools(mesh_obj, analysis)
    if working_dir:
        import os
        os.makedirs(os.path.dirname(os.path.abspath(working_dir)), exist_ok=True)
        tools.update_mesh_data()
        tools.get_tmp_file_paths(working_dir, True)
        tools.get_gmsh_command()
        tools.write_gmsh_input_files()
        log = tools.run_gmsh_with_geo()
        tools.read_and_set_new_mesh()
    else:
        log = tools.create_mesh()
    elapsed = time.perf_counter() - t
    fm = mesh_obj.FemMesh
    groups = {}
    for g in fm.Groups:
        groups[fm.getGroupName(g)] = len(fm.getGroupElements(g))
    res = {"time": elapsed, "nodes": fm.NodeCount, "volumes": fm.VolumeCount, "tetras": fm.TetraCount,
           "groups": groups, "log": log or "", "gmsh": parse_gmsh_log(log or ""),
           "geo": getattr(tools, "temp_file_geo", "")}
    if fm.VolumeCount == 0:
        raise MeshError("Gmsh made no volume elements: " + (log or "").strip().splitlines()[-1:][0]
                        if (log or "").strip() else "Gmsh made no volume elements")
    if check:
        q = mesh_quality(fm)
        res["quality"] = q
        if q["inverted"] or q["degenerate"]:
            raise MeshError(f"{q['inverted']} inverted and {q['degenerate']} degenerate elements in the mesh")
    try:
        mesh_obj.purgeTouched()
    except Exception:  # noqa: BLE001
        pass
    return res


def mesh_quality(fem_mesh, rel_tol=1e-12):
    """Signed volumes of the tetrahedra (corner nodes) of a FemMesh.

    Returns {'elements', 'inverted' (elements whose sign differs from the majority), 'degenerate' (|V| below
    rel_tol * mean |V|), 'min_volume', 'total_volume', 'group_volumes' {name: volume}, 'shared_nodes' {pair of
    group names: count of nodes used by elements of both}}."""
    import numpy as np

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
    v = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6.0
    sign = 1.0 if (v > 0).sum() >= (v < 0).sum() else -1.0
    av = np.abs(v)
    mean = float(av.mean()) if len(av) else 0.0
    out = {"elements": len(v), "inverted": int(((v * sign) < 0).sum()),
           "degenerate": int((av <= rel_tol * mean).sum()), "min_volume": float(av.min()) if len(av) else 0.0,
           "total_volume": float(av.sum()), "group_volumes": {}, "shared_nodes": {}}
    pos = {e: k for k, e in enumerate(vol_ids)}
    group_nodes = {}
    for g in fem_mesh.Groups:
        if fem_mesh.getGroupElementType(g) != "Volume":
            continue
        name = fem_mesh.getGroupName(g)
        rows = [pos[e] for e in fem_mesh.getGroupElements(g) if e in pos]
        out["group_volumes"][name] = float(av[rows].sum())
        group_nodes[name] = set(np.unique(corners[rows]).tolist())
    names = sorted(group_nodes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            out["shared_nodes"][f"{a}|{b}"] = len(group_nodes[a] & group_nodes[b])
    return out
