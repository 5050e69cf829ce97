"""The fields of a MesoPack elastic solve as FEM result objects of the analysis.

:func:`add_results` puts one FEM mechanical result object per load case (``Fem::FemResultObjectPython`` made by
FEM's own ``ObjectsFem.makeResultMechanical``, the kind FEM's CalculiX run makes) into the analysis, on one
result mesh (``Fem::MeshResult``, a copy of the analysis' mesh). Each holds FEM's nodal fields (displacements,
stress and strain components, von Mises, principal stresses, FEM's ``Stats``), so that FEM's result task panel,
its colour maps and, on FreeCAD 1.x, the post-processing pipeline work on it, and MesoPack's own properties
(group "MesoPack"):

=====================  =================================================================================
``BoundaryCondition``  "uniaxial", "kubc" or "pbc"
``LoadCase``           "zz" (uniaxial) or the unit strain of the case: "xx", "yy", "zz", "yz", "xz", "xy"
``MacroStrain``        the imposed macroscopic strain, Voigt order xx, yy, zz, yz, xz, xy, engineering shear
``MacroStress``        the homogenised stress of the case (MPa, same order): from the boundary reactions
                       (KUBC, PBC); uniaxial: the top reaction over the top area in zz only
``YoungsModulus``,     the solve's E (isotropic fit for KUBC/PBC) and nu
``PoissonRatio``
``Stiffness``          the 6x6 stiffness (MPa, 36 values row by row, Voigt order; empty for uniaxial)
``AggregateFraction``  the aggregate volume fraction of the mesh
``Summary``            the solve's result as JSON (E, nu, C, phases, materials, times, the field statistics)
``ResultFile``         where that JSON was written
``ElementStress``      per element (when the solve printed element fields): its volume average of the
``ElementVolume``      integration-point stresses (6 values, xx, yy, zz, xy, xz, yz, MPa), its volume (mm^3)
``ElementPhase``       and its phase (index into ``PhaseNames``); hidden
=====================  =================================================================================

The objects are saved with the document. A new solve with the same boundary condition replaces its
predecessors (FEM's own Run, which purges every result of the analysis, removes them too).
"""

from __future__ import annotations

import json

import FreeCAD
import numpy as np

__all__ = ["add_results", "prepare_fields", "results_of", "CASES", "field_statistics", "warm_up"]

#: load-case names of the six KUBC/PBC steps, in the order of :data:`.elastic.VOIGT`
CASES = ("xx", "yy", "zz", "yz", "xz", "xy")
#: FEM/CalculiX component order (xx, yy, zz, xy, xz, yz) -> Voigt (xx, yy, zz, yz, xz, xy)
_TO_VOIGT = [0, 1, 2, 5, 4, 3]


def _role_name(bc):
    return f"result_{bc}"


def results_of(analysis, bc=None):
    """MesoPack's result objects in ``analysis`` (of one boundary condition ``bc``, or all), in load-case order."""
    out = [o for o in analysis.Group if o.isDerivedFrom("Fem::FemResultObject")
           and str(getattr(o, "MesoPackRole", "")).startswith("result_")
           and (bc is None or o.MesoPackRole == _role_name(bc))]
    order = {c: k for k, c in enumerate(CASES)}
    return sorted(out, key=lambda o: (o.MesoPackRole, order.get(getattr(o, "LoadCase", ""), 0)))


def _remove_old(analysis, bc):
    doc = analysis.Document
    meshes = set()
    for o in results_of(analysis, bc):
        m = getattr(o, "Mesh", None)
        if m is not None:
            meshes.add(m.Name)
        doc.removeObject(o.Name)
    for name in meshes:
        m = doc.getObject(name)
        if m is not None and not [x for x in m.InList if x.isDerivedFrom("Fem::FemResultObject")]:
            doc.removeObject(name)


def _add(obj, kind, name, doc, mode=1):
    if name not in obj.PropertiesList:
        obj.addProperty(kind, name, "MesoPack", doc)
        obj.setEditorMode(name, mode)


def _result_mesh(doc, name, mesh_obj, arrays):
    """A FEM result mesh of the analysis' mesh: a copy of its FemMesh when its nodes are the solve's nodes,
    else one made of the mesh arrays (node numbers = the solve's)."""
    import ObjectsFem
    fm = mesh_obj.FemMesh
    tags = arrays["tags"]
    if not (fm.NodeCount == len(tags) and fm.VolumeCount == len(arrays["tets"])
            and fm.getNodeById(int(tags[0])) is not None and fm.getNodeById(int(tags[-1])) is not None):
        import Fem
        fm = Fem.FemMesh()
        for t, p in zip(tags.tolist(), arrays["nodes"].tolist()):
            fm.addNode(p[0], p[1], p[2], t)
        for row in tags[arrays["tets"]].tolist():
            fm.addVolume(row)
    res_mesh = ObjectsFem.makeMeshResult(doc, name)
    res_mesh.FemMesh = fm
    return res_mesh


def field_statistics(res, arrays, labels=None, groups=None):
    """Per load case, phase (and size class) the volume-weighted distributions of the von Mises stress and the
    first principal stress over the elements (:func:`.fields.distribution`), one bin axis per case, with the
    peak's location (element centroid, mm), keyed by ``labels`` ({element set: phase name}); ``groups``
    ({name: element numbers}) adds distributions over further element groups (the size classes). Needs the
    solve's element fields."""
    from .fields import distribution, principal, von_mises
    out = []
    tets, nodes = arrays["tets"], arrays["nodes"]
    for e in res.get("element_fields") or []:
        vm = von_mises(e["stress"])
        p1 = principal(e["stress"])[:, 0]
        centre = nodes[tets[e["ids"] - 1, :4]].mean(axis=1)
        case = {}
        for what, v in (("von_mises", vm), ("principal_max", p1)):
            edges = np.linspace(float(v.min()), float(v.max()) if v.max() > v.min() else float(v.min()) + 1.0, 41)
            case[what] = {}
            parts = [((labels or {}).get(name, name), e["set"] == k) for k, name in enumerate(e["sets"])]
            parts += [(name, np.isin(e["ids"], ids)) for name, ids in (groups or {}).items()]
            for name, sel in parts:
                if sel.any():
                    case[what][name] = distribution(v[sel], e["volume"][sel], edges=edges, points=centre[sel])
            for d in case[what].values():
                d.pop("peak", None)
        out.append(case)
    return out


def warm_up():
    """FreeCAD GUI: load what FEM's result objects need before they are made, so that making them does not stop
    the event loop: ``FemGui`` here, and in a background thread matplotlib's pyplot (FEM's result view provider
    imports it: 0.9 s here), pure Python and C extensions that create no Qt objects. Returns the thread or
    None."""
    if not FreeCAD.GuiUp:
        return None
    import sys
    import threading
    try:
        import FemGui  # noqa: F401 - loaded in the GUI thread: it registers FreeCAD GUI types
    except ImportError:
        return None
    if "matplotlib.pyplot" in sys.modules:
        return None

    def load():
        try:
            import matplotlib.pyplot  # noqa: F401
        except Exception:  # noqa: BLE001 - FEM's own import will then report it
            pass
    th = threading.Thread(target=load, name="MesoPack FEM result modules", daemon=True)
    th.start()
    return th


#: FEM's ``Stats`` of a mechanical result (``femresult.resulttools.fill_femresult_stats``): min and max of these
#: node fields in this order, then of Peeq, Temperature, MassFlowRate and NetworkPressure (zeros here).
#: ``tests/app/test_fem_results.py`` compares them with FEM's own on every FreeCAD version.
_STATS = ("U1", "U2", "U3", "DisplacementLengths", "vonMises", "PrincipalMax", "PrincipalMed", "PrincipalMin",
          "MaxShear")


def prepare_fields(steps):
    """The FEM result properties of each step of an elastic solve's nodal fields (``read_frd``), as the values
    to assign: {property: list} with FEM's derived fields (von Mises, principal stresses, maximum shear,
    displacement lengths) and its ``Stats``, computed with numpy. Pure Python and numpy work that makes no
    document change: a worker thread can run it while the GUI keeps processing events."""
    from .fields import principal, von_mises
    out = []
    for step in steps:
        ids, u, s, e = step["nodes"], step["U"], step["S"], step["E"]
        p = principal(s)
        derived = {"DisplacementLengths": np.linalg.norm(u, axis=1), "vonMises": von_mises(s),
                   "PrincipalMax": p[:, 0], "PrincipalMed": p[:, 1], "PrincipalMin": p[:, 2],
                   "MaxShear": 0.5 * (p[:, 0] - p[:, 2])}
        d = {"NodeNumbers": ids.tolist(), "DisplacementVectors": [FreeCAD.Vector(*r) for r in u.tolist()]}
        for c, name in enumerate(("XX", "YY", "ZZ", "XY", "XZ", "YZ")):
            d[f"NodeStress{name}"] = s[:, c].tolist()
            d[f"NodeStrain{name}"] = e[:, c].tolist()
        d.update({k: v.tolist() for k, v in derived.items()})
        cols = {"U1": u[:, 0], "U2": u[:, 1], "U3": u[:, 2], **derived}
        stats = []
        for k in _STATS:
            v = cols[k]
            stats += [float(v.min()), float(v.max())] if len(v) else [0.0, 0.0]
        d["Stats"] = stats + [0.0] * 8
        out.append(d)
    return out


def add_results(analysis, mesh_obj, arrays, res, labels=None, progress=None, prepared=None):
    """One FEM result object per load case of the elastic solve ``res`` (:func:`.elastic.solve` with
    ``fields=True``) in ``analysis``, on a result mesh of ``mesh_obj``; ``labels``: {element set: phase
    name}; ``prepared``: :func:`prepare_fields` of ``res["fields"]`` when done already (in a worker thread).
    Replaces the analysis' earlier MesoPack results of the same boundary condition. Returns the objects."""
    import ObjectsFem
    from femresult import resulttools

    from .analysis import _role
    doc = analysis.Document
    bc = res["bc"]
    steps = res.get("fields") or []
    if not steps:
        raise ValueError("the solve has no fields (solve(..., fields=True))")
    _remove_old(analysis, bc)
    base = f"{analysis.Name}_{bc.upper()}"
    import time
    t = time.perf_counter()
    res_mesh = _result_mesh(doc, f"{base}_ResultMesh", mesh_obj, arrays)
    # FreeCAD's copy of the mesh and its view provider's build of it (C++, GUI thread): measured, as for the mesh
    timing = {"result_mesh": time.perf_counter() - t}
    res_mesh.Label = f"{bc.upper()} result mesh"
    analysis.addObject(res_mesh)
    C = res.get("C")
    strain = float(res["strain"])
    cases = ("zz",) if bc == "uniaxial" else CASES
    out = []
    for k, step in enumerate(steps):
        if progress is not None:
            progress(k / len(steps), f"FEM result objects: {bc.upper()} {cases[k]}")
        obj = ObjectsFem.makeResultMechanical(doc, f"{base}_{cases[k]}")
        obj.Label = f"{bc.upper()} {cases[k]} results" if bc != "uniaxial" else "Uniaxial results"
        obj.Mesh = res_mesh
        analysis.addObject(obj)
        fields = prepared[k] if prepared is not None else prepare_fields([step])[0]
        for n, (name, value) in enumerate(fields.items()):
            if name == "Stats" and len(obj.Stats) != len(value):
                resulttools.fill_femresult_stats(obj)  # FEM changed its statistics: FEM's own
                continue
            setattr(obj, name, value)
            if progress is not None and n % 4 == 3:  # the GUI processes events between the large assignments
                progress((k + (n + 1) / len(fields)) / len(steps), f"FEM result objects: {bc.upper()} {cases[k]}")
        _role(obj, _role_name(bc))
        _add(obj, "App::PropertyString", "BoundaryCondition", "The boundary condition of the solve")
        _add(obj, "App::PropertyString", "LoadCase", "The load case: the unit strain imposed (Voigt component)")
        _add(obj, "App::PropertyFloatList", "MacroStrain",
             "Imposed macroscopic strain (xx, yy, zz, yz, xz, xy; engineering shear)")
        _add(obj, "App::PropertyFloatList", "MacroStress",
             "Homogenised stress of the load case, MPa (xx, yy, zz, yz, xz, xy): from the boundary reactions "
             "(uniaxial: the top reaction over the top area, zz only)")
        _add(obj, "App::PropertyPressure", "YoungsModulus", "Apparent Young's modulus of the solve")
        _add(obj, "App::PropertyFloat", "PoissonRatio", "Apparent Poisson's ratio of the solve")
        _add(obj, "App::PropertyFloatList", "Stiffness", "6x6 stiffness, MPa, row by row (Voigt order); "
             "empty for uniaxial")
        _add(obj, "App::PropertyFloat", "AggregateFraction", "Aggregate volume fraction of the mesh")
        _add(obj, "App::PropertyString", "Summary", "The solve's result (JSON)", 2)
        _add(obj, "App::PropertyString", "ResultFile", "The JSON file of the solve's result")
        obj.BoundaryCondition = bc
        obj.LoadCase = cases[k]
        eps = np.zeros(6)
        if bc == "uniaxial":
            eps[2] = strain
        else:
            eps[k] = strain
        obj.MacroStrain = eps.tolist()
        obj.MacroStress = [float(v) for v in res["stresses"][k]]
        obj.YoungsModulus = f"{float(res['E']):.12g} MPa"
        obj.PoissonRatio = float(res["nu"])
        obj.Stiffness = [float(v) for row in C for v in row] if C is not None else []
        obj.AggregateFraction = float(res.get("fraction", 0.0))
        obj.ResultFile = str(res.get("json", ""))
        el = (res.get("element_fields") or [None] * len(steps))[k]
        if el is not None:
            _add(obj, "App::PropertyFloatList", "ElementStress",
                 "Per element: volume average of its integration-point stresses, MPa (xx, yy, zz, xy, xz, yz)", 2)
            _add(obj, "App::PropertyFloatList", "ElementVolume", "Per element: its volume, mm^3", 2)
            _add(obj, "App::PropertyIntegerList", "ElementPhase", "Per element: its phase (index in PhaseNames)", 2)
            _add(obj, "App::PropertyIntegerList", "ElementNumbers", "Per element: its number in the solve's "
                 "input (row + 1 of the mesh's tetrahedra)", 2)
            _add(obj, "App::PropertyStringList", "PhaseNames", "The phases of ElementPhase", 2)
            obj.ElementStress = el["stress"].ravel().tolist()
            obj.ElementVolume = el["volume"].tolist()
            obj.ElementPhase = el["set"].astype(int).tolist()
            obj.ElementNumbers = el["ids"].astype(int).tolist()
            obj.PhaseNames = [(labels or {}).get(n, n) for n in el["sets"]]
        out.append(obj)
    if isinstance(res.get("times"), dict):
        res["times"].update(timing)
    summary = {k: v for k, v in res.items() if k not in ("fields", "element_fields")}
    summary["results"] = [o.Name for o in out]
    text = json.dumps(summary, default=float)
    for obj in out:
        obj.Summary = text
    return out
