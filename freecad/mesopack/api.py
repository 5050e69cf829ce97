"""MesoPack's short public API for the Python console and headless macros.

>>> import FreeCAD
>>> from freecad.mesopack import api
>>> doc = FreeCAD.newDocument("Concrete")
>>> meso = api.generate(doc, "examples/paper_5_1.toml", seed=1)   # pack and build
>>> s = api.shapes(meso)            # {"matrix": solid, "aggregates": compound, "fem": compound}
>>> analysis = api.make_fem_analysis(meso)      # Gmsh mesh, groups, materials, CalculiX solver
>>> api.estimate_mesh(meso)["elements"]         # before meshing
>>> res = api.mesh(meso, size="coarse")         # or FEM's own Gmsh panel / GmshTools(mesh).create_mesh()
>>> api.export(meso, "out/concrete.step")   # .step/.stp, .brep/.brp: the FEM compound
>>> api.export(meso, "out/concrete.inp")    # .inp/.unv: the FEM mesh (meshed with Gmsh first if needed)

``meso = api.build(doc, "out.json")`` builds a saved packing (a mesostructure file) without packing.
Every function that changes the document runs in one transaction; on an error the document is left as it was.
``progress(done in [0, 1], message)`` and ``cancel() -> bool`` are passed on to the long operations.
"""

from __future__ import annotations

import math
import os

__all__ = ["generate", "build", "shapes", "make_fem_analysis", "mesh", "estimate_mesh", "solve_elastic", "export",
           "load_mix"]


def load_mix(mix):
    """A ``Mix`` from a TOML path, a mix dict or a Mix (raises ``MixError``)."""
    from .core import Mix, load_mix as _load, mix_from_dict
    if isinstance(mix, Mix):
        return mix
    if isinstance(mix, dict):
        return mix_from_dict(mix)
    return _load(os.fspath(mix))


def generate(doc, mix, seed=None, name="Mesostructure", fraction=None, progress=None, cancel=None):
    """Add a Mesostructure for ``mix`` (TOML path, mix dict or Mix), pack it and build its solids.

    ``seed`` overrides the mix's seed, ``fraction`` its volume fraction. Returns the Mesostructure object.
    Raises ``MixError`` for a bad mix and ``PackCancelled`` on cancel (the document is then unchanged)."""
    from .objects.mesostructure import make_mesostructure
    m = load_mix(mix)
    if fraction is not None:
        m = m.replace(volume_fraction=float(fraction))
    return _run_new(doc, lambda: make_mesostructure(doc, m, name=name, seed=seed), "MesoPack: generate",
                    progress=progress, cancel=cancel)


def _run_new(doc, make, transaction, **kw):
    """Make a Mesostructure (``make()``) and run it in one transaction (with undo on, one Undo removes the object
    and its outputs together, and Redo brings them back packed); on any failure remove it again, so the document
    is as it was."""
    before = {o.Name for o in doc.Objects}
    doc.openTransaction(transaction)
    obj = None
    try:
        obj = make()
        obj.Proxy.run(obj, transaction=None, **kw)
    except BaseException:
        from .objects.mesostructure import abort_transaction, remove_new_objects
        abort_transaction(doc)
        try:  # (without undo the abort removes nothing)
            if obj is not None and doc.getObject(obj.Name) is not None:
                doc.removeObject(obj.Name)
        except Exception:  # noqa: BLE001
            pass
        remove_new_objects(doc, before)
        raise
    doc.commitTransaction()
    return obj


def build(doc, path, name="Mesostructure", progress=None, cancel=None, check=True):
    """Add a Mesostructure from a saved packing (mesostructure JSON file) and build its solids (no packing).

    The mix is the one stored in the file (``"mix"`` key); without it, a mix is derived from the file's domain
    and target. Raises ``MesostructureError`` for a corrupt or contract-violating file. ``check`` (default):
    the inclusions are checked exactly first, as ``python3 -m freecad.mesopack check`` does; overlapping
    inclusions (which no Boolean operation can turn into a valid matrix) raise ``MesostructureError`` naming the
    first pair, before anything is added to the document; gap and wall violations are reported as a warning
    (Report view) and the structure is built. ``check=False`` skips the check."""
    from .core import load_mesostructure
    from .objects.mesostructure import make_mesostructure
    meso = load_mesostructure(os.fspath(path))
    if check:
        _check_before_build(meso, os.fspath(path))
    mix = meso.extra.get("mix") or _mix_from_meso(meso)
    return _run_new(doc, lambda: make_mesostructure(doc, mix, name=name), "MesoPack: build",
                    progress=progress, cancel=cancel, meso=meso)


def _check_before_build(meso, path):
    """Refuse overlapping inclusions, warn about gap and wall violations (the exact check of ``check``)."""
    import FreeCAD

    from .core import MesostructureError
    from .core.verify import check_mesostructure
    if len(meso) == 0:
        return
    over = check_mesostructure(meso, gap=0.0)["pairs"]
    if len(over):
        i, j = (int(v) for v in over[0])
        raise MesostructureError(
            f"{path}: inclusions {i} and {j} overlap ({len(over)} overlapping pair{'s' if len(over) > 1 else ''}"
            f"{' through a periodic face' if _through_face(meso, i, j) else ''}): a matrix cannot be built from "
            "overlapping aggregates; check the file with `python3 -m freecad.mesopack check`")
    chk = check_mesostructure(meso) if meso.min_gap > 0 or meso.wall_gap > 0 else {"pairs": [], "walls": []}
    msgs = []
    if len(chk["pairs"]):
        i, j = (int(v) for v in chk["pairs"][0])
        msgs.append(f"{len(chk['pairs'])} pair(s) closer than the minimum gap {meso.min_gap:g} mm (first: "
                    f"inclusions {i} and {j})")
    if len(chk["walls"]):
        msgs.append(f"{len(chk['walls'])} inclusion(s) closer than the wall gap {meso.wall_gap:g} mm to a box face "
                    f"or outside it (first: inclusion {int(chk['walls'][0])})")
    for m in msgs:
        FreeCAD.Console.PrintWarning(f"MesoPack: {path}: {m}; built anyway\n")


def _through_face(meso, i, j):
    import numpy as np
    if meso.boundary != "periodic":
        return False
    r = meso.centers[j] - meso.centers[i]
    return bool(np.any(np.abs(r) > 0.5 * meso.size))


def _mix_from_meso(meso):
    """A mix dict describing a mesostructure file that carries no mix (target curve as a sieve table)."""
    from .core import MesostructureError, mix_from_dict
    t = meso.target or {}
    classes = meso.classes()
    try:
        dmin, dmax = [float(x) for x in t.get("size_range", [min(classes), max(classes)])]
        dmin = min(dmin, min(classes))
        dmax = max(dmax, max(classes) * 1.000001)
        sieves = [[float(a), float(b)] for a, b in t.get("grading", [])]
        if len(sieves) < 2 or min(a for a, _ in sieves) > dmin or max(a for a, _ in sieves) < dmax:
            sieves = [[dmin, 0.0], [dmax, 100.0]]
        if meso.shape == "cylinder":
            specimen = {"shape": "cylinder", "diameter": float(meso.specimen["diameter"]),
                        "height": float(meso.specimen["height"])}
        else:
            specimen = {"size": meso.size.tolist()}
        specimen.update({"origin": meso.origin.tolist(), "boundary": meso.boundary})
        d = {"specimen": specimen,
             "packing": {"volume_fraction": float(t.get("volume_fraction", max(meso.volume_fraction(), 1e-3))),
                         "min_gap": meso.min_gap, "wall_gap": meso.wall_gap},
             "grading": {"type": "sieve", "sieves": sieves, "interpolation": t.get("interpolation", "linear"),
                         "size_range": [dmin, dmax], "classes": classes},
             "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}]}
        return mix_from_dict(d).to_dict()
    except Exception as e:  # noqa: BLE001
        raise MesostructureError(f"the file has no 'mix' and its target does not describe one: {e}") from None


def _meso_obj(meso):
    from .objects.mesostructure import is_mesostructure
    if not is_mesostructure(meso):
        raise TypeError(f"{getattr(meso, 'Name', meso)!r} is not a MesoPack Mesostructure object")
    return meso


def shapes(meso):
    """``{"matrix": solid, "aggregates": compound, "fem": compound}`` of a built Mesostructure."""
    from .objects.mesostructure import outputs
    import Part
    obj = _meso_obj(meso)
    out = outputs(obj)
    if out["fem"] is None or out["matrix"] is None:
        raise ValueError(f"{obj.Label} has not been built yet (obj.Proxy.run(obj))")
    fem = out["fem"].Shape
    # Part.Compound, not makeCompound: no FreeCAD 1.x element map (0.3 s for Example 5.1)
    return {"matrix": out["matrix"].Shape, "aggregates": Part.Compound(fem.Solids[1:]), "fem": fem}


def make_fem_analysis(meso, **kw):
    """A FEM Analysis with a Gmsh mesh on the FEM compound, mesh groups ``Matrix``/``Aggregates`` and two
    materials (mortar, aggregate). Keywords: see :func:`freecad.mesopack.fem.analysis.make_fem_analysis`."""
    from .fem.analysis import make_fem_analysis as _make
    return _make(_meso_obj(meso), **kw)


def _analysis_for(target, create=True):
    from .fem.analysis import find_analysis
    from .objects.mesostructure import is_mesostructure, source_of
    if not is_mesostructure(target) and source_of(target) is not None:
        target = source_of(target)  # an output object (the FEM compound, a class compound, the matrix)
    if is_mesostructure(target):
        found = find_analysis(target)
        if found:
            return found[-1]
        if not create:
            return None
        m = target.Proxy.mesostructure(target)
        if m is not None and m.shape != "box":  # (the uniaxial constraints are on box faces and corners)
            return make_fem_analysis(target, load=None)
        return make_fem_analysis(target)
    return target


def mesh(target, size=None, progress=None, cancel=None, **kw):
    """Mesh with Gmsh: ``target`` is a Mesostructure (its newest analysis, made first when it has none), one of
    its outputs, a MesoPack FEM analysis or its Gmsh mesh object. ``size``: "coarse" | "default" | "fine" |
    dict (and keywords ``characteristic_length``, ``curvature``, ``order``, ...) changes the setting first.
    ``progress(done, message)`` and ``cancel() -> bool`` are polled while Gmsh runs (cancel raises
    ``MeshCancelled``, the mesh is then unchanged). Returns the dict of :func:`freecad.mesopack.fem.gmsh.mesh`
    (elements, nodes, time, phases with mesh and CAD volumes, inverted, gamma_min/mean, ...)."""
    from .fem.gmsh import mesh as _mesh
    return _mesh(_analysis_for(target), size=size, progress=progress, cancel=cancel, **kw)


def estimate_mesh(target, size=None, **kw):
    """The estimated element count (``elements``) of meshing ``target`` (as for :func:`mesh`) with ``size``
    (default: its analysis' current setting, or "default" when it has no analysis yet). Changes nothing."""
    from .fem.analysis import gmsh_mesh_of
    from .fem.sizing import current, estimate_setting, resolve
    from .objects.mesostructure import is_mesostructure, source_of
    an = _analysis_for(target, create=False)
    meso = target if is_mesostructure(target) else source_of(target)
    mesh_obj = None
    if an is not None:
        mesh_obj = gmsh_mesh_of(an) if an.isDerivedFrom("Fem::FemAnalysis") else an
        if meso is None:
            from .fem.sizing import _mesostructure_of
            meso = _mesostructure_of(mesh_obj)
    if meso is None:
        raise TypeError(f"{getattr(target, 'Label', target)!r} is not (part of) a MesoPack Mesostructure")
    s = current(mesh_obj) if (mesh_obj is not None and size is None and not kw) else resolve(size, meso, **kw)
    return estimate_setting(_meso_obj(meso), s)


def solve_elastic(meso, bc="uniaxial", mortar=None, aggregate=None, characteristic_length=None, strain=1e-4,
                  size=None, progress=None, cancel=None, work_dir=None, solver="auto", memory_limit=None,
                  results=None, json_path=None, engine="calculix", process=None, processes=1):
    """Elastic analysis with CalculiX (or MesoPack's own solver: ``engine``); meshes first when needed. Returns a
    dict with at least ``E`` (MPa),
    ``nu``, ``C`` (6x6 list for ``bc="kubc"`` and ``"pbc"``, else None), ``fraction`` (aggregate volume
    fraction of the mesh), ``elements``, ``times`` (s per stage), ``json`` (the result written as a JSON file
    in the working folder ``work_dir``).

    ``bc``: "uniaxial" (fixed base, prescribed top displacement ``strain * Lz``, free sides, minimal
    restraints: apparent modulus), "kubc" (u = eps . x on the whole boundary, six load cases: apparent
    stiffness tensor and its isotropic fit) or "pbc" (periodic boundary conditions, six load cases: the
    effective stiffness of a periodic structure, ``specimen.boundary = "periodic"``; on any other structure
    an apparent one). A cylinder specimen (``[specimen] shape = "cylinder"``) is tested in uniaxial compression
    between frictionless platens: the base (z = z0) held in z, its node on the axis in x and y and its node at
    (axis + R) in y, the top displaced by ``strain * H``; E is the top's reaction over pi R^2 over the strain, nu
    the mantle's mean radial displacement over R over the strain; "kubc" and "pbc" raise ``ElasticError`` there.
    ``mortar``/``aggregate``: {"E": MPa, "nu": x} overriding the
    analysis' material cards; ``aggregate`` may also give materials per size class, ``{16: {"E": .., "nu": ..},
    8: {...}}`` keyed by the class's nominal diameter in mm (the classes not given keep the aggregate
    material): each aggregate element is then assigned to the inclusion it lies in
    (:func:`freecad.mesopack.core.locate.locate`), and the phase averages are given per class.
    ``characteristic_length`` (mm) or ``size`` (a mesh-size setting) remesh
    with that setting. ``solver``: "auto" (the direct solver up to 200,000 unknowns, CalculiX's iterative
    Cholesky-preconditioned CG above: it stops at its own tolerance, E to about 1e-3, nu to about 1e-2),
    "SPOOLES" or "ITERATIVE CHOLESKY"; with "auto" a direct solve that runs out of memory is done again with
    the iterative solver (said in ``warnings``). ``memory_limit``: CalculiX's memory limit in MB (default: the
    environment's ``MESOPACK_CCX_MEMORY``, else 90 % of the memory available; 0 = none), so that a solve too
    large fails cleanly instead of swapping.

    ``engine``: "calculix" (default: CalculiX, FEM's own solver and the reference) or MesoPack's own solver
    (:mod:`freecad.mesopack.fe`, in memory, the same system: "auto", "scipy", "petsc" or a name of
    ``fe.ENGINES``; the same numbers to about 1e-7, several times faster for KUBC and PBC; its nodal fields are
    made as CalculiX makes those of its .frd, :func:`freecad.mesopack.fe.static.result_fields`). ``process``:
    MesoPack's solver runs in a child process (True; the default when FreeCAD's GUI is up: PETSc and scipy hold
    Python's lock while they work, which would stop the window, :mod:`freecad.mesopack.fe.worker`) or in this
    one (False; the default headless). ``processes`` > 1: MesoPack's solver under MPI, that many processes
    (``mpirun -n``; the PETSc engines, see :func:`freecad.mesopack.fe.worker.solve`).

    ``results`` (default: True): put the fields of every load case into FEM result objects of the
    analysis (one per case, on a result mesh; von Mises, principal stresses, FEM's colour maps; MesoPack's
    homogenised values as their properties, see :mod:`freecad.mesopack.fem.results`); ``res["results"]`` names
    them. ``res["statistics"]`` holds the per-phase distributions of the von Mises and first principal stress
    (when the solve has element fields). ``json_path``: where the JSON goes; default: in ``work_dir`` when it is
    given, else beside the saved document (``<document>_<analysis>_elastic_<bc>.json``), else in the temporary
    working folder. See :mod:`freecad.mesopack.fem.elastic`."""
    import time
    from FreeCAD import Units

    from .fem.analysis import gmsh_mesh_of
    from .fem.elastic import ElasticError, solve
    from .fem.gmshpatch import mesh_arrays, report
    obj = _meso_obj(meso)
    m = obj.Proxy.mesostructure(obj)
    specimen = None
    if m is not None and m.shape != "box":
        from .fem.elastic import check_specimen_bc
        try:
            check_specimen_bc(m.specimen, bc)
        except ElasticError as e:
            raise ElasticError(f"{obj.Label}: {e}") from None
        specimen = dict(m.specimen)
    times = {}
    t = time.perf_counter()
    an = _analysis_for(obj)
    mesh_obj = gmsh_mesh_of(an)
    arrays = mesh_arrays(mesh_obj)
    remesh = arrays is None or characteristic_length or size is not None
    solve_progress = progress
    if remesh and progress is not None:  # one bar that never goes back: the mesh first, then the solve
        def solve_progress(done, message):
            progress(0.4 + 0.6 * done, message)
    if remesh:
        kw = {"characteristic_length": characteristic_length} if characteristic_length else {}

        def mesh_progress(done, message):
            progress(0.4 * done, message)
        mesh(an, size=size, progress=mesh_progress if progress is not None else None, cancel=cancel, **kw)
        arrays = mesh_arrays(mesh_obj)
        if arrays is None:
            raise ElasticError(f"{mesh_obj.Label}: no mesh arrays after meshing")
    times["mesh"] = time.perf_counter() - t
    roles = {g.Name: getattr(g, "MesoPackRole", "") for g in mesh_obj.MeshGroupList}
    cards = {getattr(o, "MesoPackRole", ""): o.Material for o in an.Group if hasattr(o, "MesoPackRole")
             and hasattr(o, "Material")}
    mortar = _material(mortar, "mortar")
    per_class = _class_materials(aggregate, m)
    aggregate = None if per_class is not None else _material(aggregate, "aggregate")
    override = {"matrix": mortar, "aggregates": aggregate}
    materials = {}
    for name in set(arrays["names"].values()):
        role = roles.get(name)
        if role not in ("matrix", "aggregates"):
            raise ElasticError(f"mesh group {name} is not a MesoPack phase group (matrix or aggregates)")
        if override.get(role):
            materials[name] = override[role]
        else:
            card = cards.get(role)
            if card is None:
                raise ElasticError(f"{an.Label} has no material for the {role}")
            materials[name] = _material({"E": Units.Quantity(card["YoungsModulus"]).getValueAs("MPa").Value,
                                         "nu": float(card["PoissonRatio"])}, f"the {role}' material card")
    labels = {}  # element set -> what the results call it
    for name in materials:
        labels[name] = roles[name]
    if per_class is not None:
        arrays, split = _split_classes(arrays, [n for n in materials if roles[n] == "aggregates"], m)
        for name, (base, d) in split.items():
            materials[name] = per_class.get(d, materials[base])
            labels[name] = f"aggregates {d:g} mm"
        for base in {b for b, _ in split.values()}:
            materials.pop(base, None)
            labels.pop(base, None)
    calculix = engine in ("calculix", "ccx")
    if results is None:
        results = True
    if results:
        from .fem.results import warm_up
        warm_up()
    if calculix:
        res = solve(arrays, materials, m.origin, m.size, bc=bc, strain=strain, work_dir=work_dir,
                    progress=solve_progress, cancel=cancel, solver=solver, memory_limit=memory_limit, fields=results,
                    specimen=specimen)
    else:
        import tempfile

        import FreeCAD

        from .fe import ENGINES
        from .fe import solve as fe_solve
        if process or (process is None and FreeCAD.GuiUp) or int(processes or 1) > 1:
            from functools import partial

            from .fe.worker import solve as in_child
            fe_solve = partial(in_child, processes=int(processes or 1))
        if engine not in ("auto", "scipy", "petsc") and engine not in ENGINES:
            raise ElasticError(f"unknown engine {engine!r}: use 'calculix', 'auto', 'scipy', 'petsc' or one of "
                               + ", ".join(repr(k) for k in ENGINES))
        res = fe_solve(arrays, materials, m.origin, m.size, bc=bc, strain=strain, engine=engine,
                       progress=solve_progress, cancel=cancel, memory_limit=memory_limit, fields=bool(results),
                       specimen=specimen)
        res["work_dir"] = work_dir or tempfile.mkdtemp(prefix="mesopack_fe_")
        os.makedirs(res["work_dir"], exist_ok=True)
    rep = report(mesh_obj)
    agg = sum(v["volume"] for k, v in rep.get("phases", {}).items() if roles.get(k) == "aggregates")
    res["fraction"] = float(agg / m.box_volume())
    res["elements"] = int(len(arrays["tets"]))
    res["materials"] = {labels[k]: {"E": v[0], "nu": v[1]} for k, v in materials.items()}
    if "phases" in res:  # per phase (and class) and load case: volume, averaged stress and strain (tensor components)
        from .fem.elastic import _set_name
        by_set = {_set_name(k): labels[k] for k in materials}
        res["phases"] = {by_set.get(k, k): v for k, v in res["phases"].items()}
    res["times"] = dict(times, **res["times"])
    res["mesostructure"] = obj.Label
    res["analysis"] = an.Label
    res["json"] = json_path or _result_json_path(an, bc, res["work_dir"], work_dir is not None)
    from .fem.elastic import _set_name
    set_labels = {_set_name(k): labels[k] for k in materials}
    if res.get("element_fields"):
        from .fem.elastic import _polled
        from .fem.results import field_statistics

        def stats():
            groups = None if per_class is not None else _class_groups(res, arrays, set_labels, m)
            return field_statistics(res, arrays, set_labels, groups)
        res["statistics"] = stats() if progress is None else _polled(
            stats, progress, "stress statistics per phase", 0.96, cancel)
        _peaks_near_inclusions(res["statistics"], m)
    fields = res.pop("fields", None)
    element_fields = res.pop("element_fields", None)
    if results:
        if cancel is not None and cancel():
            raise ElasticError("cancelled")
        from .fem.elastic import _polled
        from .fem.results import add_results, prepare_fields
        t = time.perf_counter()
        prepared = prepare_fields(fields) if progress is None else _polled(
            lambda: prepare_fields(fields), progress, "preparing the FEM result fields", 0.965, cancel)
        doc = an.Document
        doc.openTransaction("MesoPack: elastic results")
        try:
            made = add_results(an, mesh_obj, arrays, dict(res, fields=fields, element_fields=element_fields),
                               labels=set_labels,
                               progress=None if progress is None else (lambda d, msg: progress(0.97 + 0.03 * d, msg)),
                               prepared=prepared)
            doc.recompute()
        except BaseException:
            doc.abortTransaction()
            raise
        doc.commitTransaction()
        res["results"] = [o.Name for o in made]
        res["times"]["results"] = time.perf_counter() - t
    import json
    os.makedirs(os.path.dirname(os.path.abspath(res["json"])), exist_ok=True)
    with open(res["json"], "w") as f:  # the result as a file (E, nu, C, phases, statistics, times...)
        json.dump(res, f, indent=1, default=float)
    return res


def _class_groups(res, arrays, set_labels, meso):
    """{"aggregates <D> mm": element numbers} of the aggregate elements of each size class (the class of the
    inclusion the element's corner centroid lies in), for the field statistics; None with one class."""
    import numpy as np

    from .core.locate import locate
    classes = meso.classes()
    e = (res.get("element_fields") or [None])[0]
    if e is None or len(classes) < 2:
        return None
    agg = [k for k, n in enumerate(e["sets"]) if set_labels.get(n) == "aggregates"]
    ids = e["ids"][np.isin(e["set"], agg)]
    if not len(ids):
        return None
    idx, _rho = locate(meso, arrays["nodes"][arrays["tets"][ids - 1, :4]].mean(axis=1))
    cls = np.where(idx >= 0, meso.sieve[np.maximum(idx, 0)], np.nan)
    return {f"aggregates {d:g} mm": ids[cls == d] for d in classes if np.any(cls == d)}


def _peaks_near_inclusions(statistics, meso):
    """Where each peak of the field statistics lies relative to the packing: the nearest inclusion's index
    (``peak_inclusion``) and the peak's normalised radius in it (``peak_rho``: < 1 inside, 1 on its surface)."""
    import numpy as np

    from .core.locate import locate
    found = [d for case in statistics for kind in case.values() for d in kind.values() if d.get("peak_at")]
    if not found or not len(meso):
        return
    idx, rho = locate(meso, np.array([d["peak_at"] for d in found]))
    for d, i, r in zip(found, idx.tolist(), rho.tolist()):
        d["peak_inclusion"] = int(i)
        d["peak_rho"] = float(r) if np.isfinite(r) else None


def _result_json_path(analysis, bc, work, given):
    """The default place of a solve's JSON: in ``work`` when the user gave that folder, else beside the saved
    document, else in ``work`` (a temporary folder)."""
    doc_file = getattr(analysis.Document, "FileName", "")
    if given or not doc_file:
        return os.path.join(work, f"elastic_{bc}.json")
    stem = os.path.splitext(doc_file)[0]
    return f"{stem}_{analysis.Name}_elastic_{bc}.json"


def _material(m, what):
    """``m`` ({"E": MPa, "nu": x} or None) as (E, nu), checked: E > 0 and -1 < nu < 0.5."""
    from .fem.elastic import ElasticError
    if m is None:
        return None
    try:
        e, nu = float(m["E"]), float(m["nu"])
    except (TypeError, KeyError, ValueError):
        raise ElasticError(f"{what}: a material is {{'E': MPa, 'nu': x}}, got {m!r}"[:300]) from None
    if not (math.isfinite(e) and e > 0):
        raise ElasticError(f"{what}: E must be a positive number of MPa, got {e!r}")
    if not (math.isfinite(nu) and -1.0 < nu < 0.5):
        raise ElasticError(f"{what}: Poisson's ratio nu must lie in (-1, 0.5), got {nu!r}")
    return e, nu


def _class_materials(aggregate, meso):
    """Materials per size class ({class diameter: (E, nu)}) when ``aggregate`` is keyed by class, else None."""
    from .fem.elastic import ElasticError
    if not isinstance(aggregate, dict) or not aggregate or set(aggregate) <= {"E", "nu"}:
        return None
    classes = meso.classes()
    out = {}
    for key, mat in aggregate.items():
        try:
            d = float(str(key).replace("mm", "").strip())
        except ValueError:
            raise ElasticError(f"aggregate: {key!r} is neither 'E', 'nu' nor a class diameter in mm") from None
        match = [c for c in classes if abs(c - d) <= 1e-9 * max(1.0, abs(c))]
        if not match:
            have = ", ".join(f"{c:g}" for c in classes)
            raise ElasticError(f"aggregate: the mesostructure has no size class of {d:g} mm (its classes: {have} mm)")
        out[match[0]] = _material(mat, f"aggregate, class {d:g} mm")
    return out


def _split_classes(arrays, agg_names, meso):
    """The mesh arrays with each aggregate element set split by size class: every element goes to the class of
    the inclusion its corner centroid lies in. Returns (arrays, {new set name: (old set name, class)})."""
    import numpy as np

    from .core.locate import locate
    phys = arrays["phys"].copy()
    names = dict(arrays["names"])
    label = {v: k for k, v in names.items()}
    nxt = max(names) + 1
    split = {}
    for base in agg_names:
        sel = np.nonzero(arrays["phys"] == label[base])[0]
        centroid = arrays["nodes"][arrays["tets"][sel, :4]].mean(axis=1)
        idx, rho = locate(meso, centroid)
        lost = (idx < 0) | (rho > 1.5)
        if lost.any():
            from .fem.elastic import ElasticError
            raise ElasticError(f"{int(lost.sum())} of {len(sel)} aggregate elements lie in no inclusion of the "
                               "packing: the mesh is not of this packing (remesh)")
        cls = meso.sieve[idx]
        for d in meso.classes():
            mine = sel[cls == d]
            if len(mine):
                name = f"{base}_{d:g}mm"
                names[nxt] = name
                phys[mine] = nxt
                split[name] = (base, d)
                nxt += 1
    return dict(arrays, phys=phys, names=names), split


def export(meso, path):
    """Write ``path`` by its extension: ``.step``/``.stp`` and ``.brep``/``.brp`` (the FEM compound: matrix
    and aggregates), ``.inp`` (Abaqus/CalculiX) and ``.unv`` (the FEM mesh; meshed first if it is empty),
    ``.json`` (the mesostructure file). Returns the path."""
    obj = _meso_obj(meso)
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    if ext in (".step", ".stp"):
        shapes(obj)["fem"].exportStep(path)
    elif ext in (".brep", ".brp"):
        shapes(obj)["fem"].exportBrep(path)
    elif ext == ".json":
        obj.Proxy.mesostructure(obj).save(path)
    elif ext in (".inp", ".unv"):
        from .fem.analysis import gmsh_mesh_of
        analysis = _analysis_for(obj)
        mesh_obj = gmsh_mesh_of(analysis)
        if mesh_obj.FemMesh.VolumeCount == 0:
            mesh(analysis)
        fm = mesh_obj.FemMesh
        if ext == ".inp" and hasattr(fm, "writeABAQUS"):
            fm.writeABAQUS(path, 1, True)  # all elements, with the groups
        else:
            fm.write(path)
    else:
        raise ValueError(f"cannot export {ext or 'files without extension'}: use .step, .stp, .brep, .brp, "
                         ".inp, .unv or .json")
    if not os.path.exists(path):
        raise RuntimeError(f"export to {path} produced no file")
    return path
