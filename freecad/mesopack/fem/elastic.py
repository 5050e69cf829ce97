"""Elastic analyses of a MesoPack mesh with CalculiX: apparent modulus (uniaxial), the 6x6 stiffness (KUBC, PBC).

The input file is written from the mesh arrays that MesoPack keeps of its last Gmsh run (repaired coordinates,
see :func:`.gmshpatch.mesh_arrays`), one element set per phase (the mesh groups), the phase materials, and
boundary conditions on the nodes of the six box faces, found by their coordinates (the box faces are planes).

* ``uniaxial``: the base (z = z0) held in z, one base corner in x and y, a second base corner in y (no rigid
  motion, free contraction); the top (z = z1) displaced by ``strain * Lz``; the sides free. E is the total
  reaction force on the top over the top area over the strain; nu from the lateral faces' mean displacements
  (exact face integrals of the nodal displacements over the boundary triangles).
* ``kubc``: kinematic uniform boundary conditions, six steps: on every boundary node u = eps . x for the six
  unit strains (times ``strain``). The volume-averaged stress of each step is exact from the boundary reactions,
  ``sigma_ij = (1 / V) sum_b RF_i x_j`` (equilibrium and the divergence theorem), which gives one column of C.
* ``pbc``: periodic boundary conditions, six steps: every node of the faces x1, y1, z1 is tied by ``*EQUATION``
  to its periodic image on x0, y0, z0 (interpolated in the opposite face's triangle when the face meshes do
  not match), and the macroscopic strain is prescribed on three corner nodes (:mod:`..core.pbc`). The
  volume-averaged stress is the same sum as for KUBC over the boundary nodes' forces (CalculiX's RF is the
  internal nodal force, also on the tied nodes; the corners' RF alone lacks what the ties carry). The
  effective stiffness of a periodic
  structure; on a structure with inclusions wholly inside it is an apparent one, between KUBC and the
  static (traction) bound.

Units: mm, N, MPa.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time

import numpy as np

__all__ = ["ElasticError", "solve", "write_inp", "VOIGT", "box_faces", "specimen_faces", "ccx_binary"]

#: Voigt order with engineering shear strains
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
#: Abaqus/CalculiX C3D10 node order from Gmsh's 10-node tetrahedron
_GMSH_TO_CCX10 = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]


class ElasticError(RuntimeError):
    """The elastic analysis could not be set up or CalculiX failed (one line naming the reason)."""


def ccx_binary():
    exe = shutil.which("ccx") or shutil.which("ccx_2.20") or shutil.which("calculix")
    if exe is None:
        raise ElasticError("CalculiX (ccx) not found: install it (Debian: calculix-ccx)")
    return exe


def box_faces(nodes, origin, size, tol=None):
    """Node indices on each box face: {"x0", "x1", "y0", "y1", "z0", "z1"}."""
    origin, size = np.asarray(origin, float), np.asarray(size, float)
    tol = 1e-6 * float(size.max()) if tol is None else tol
    out = {}
    for k, ax in enumerate("xyz"):
        out[ax + "0"] = np.flatnonzero(np.abs(nodes[:, k] - origin[k]) <= tol)
        out[ax + "1"] = np.flatnonzero(np.abs(nodes[:, k] - origin[k] - size[k]) <= tol)
    return out


def _is_cylinder(specimen):
    return isinstance(specimen, dict) and specimen.get("shape", "box") == "cylinder"


def specimen_faces(nodes, origin, size, specimen=None, tol=None):
    """Node indices on the specimen's faces: a box's :func:`box_faces`; a cylinder's (``specimen`` the
    mesostructure's dict, axis along z through ``origin + D/2``) ``{"z0", "z1", "mantle"}``."""
    if not _is_cylinder(specimen):
        return box_faces(nodes, origin, size, tol)
    origin, size = np.asarray(origin, float), np.asarray(size, float)
    tol = 1e-6 * float(size.max()) if tol is None else tol
    r = 0.5 * float(specimen["diameter"])
    rho = np.hypot(nodes[:, 0] - origin[0] - r, nodes[:, 1] - origin[1] - r)
    return {"z0": np.flatnonzero(np.abs(nodes[:, 2] - origin[2]) <= tol),
            "z1": np.flatnonzero(np.abs(nodes[:, 2] - origin[2] - size[2]) <= tol),
            "mantle": np.flatnonzero(np.abs(rho - r) <= tol)}


def uniaxial_supports(nodes, faces, origin, size, specimen=None):
    """The two base nodes of the uniaxial test: ``a`` held in x and y, ``b`` in y (no rigid motion, free
    contraction). A box: its base corners (x0, y0) and (x1, y0); a cylinder: the base node nearest the axis and the
    one nearest the mantle's point (axis + R, axis) (b - a along x: its y holds the turn about z)."""
    z0 = faces["z0"]
    base = nodes[z0]
    o, L = np.asarray(origin, float), np.asarray(size, float)
    if _is_cylinder(specimen):
        r = 0.5 * float(specimen["diameter"])
        pa, pb = o[:2] + r, o[:2] + [2.0 * r, r]
    else:
        pa, pb = o[:2], o[:2] + [L[0], 0.0]
    a = z0[np.argmin(np.abs(base[:, 0] - pa[0]) + np.abs(base[:, 1] - pa[1]))]
    b = z0[np.argmin(np.abs(base[:, 0] - pb[0]) + np.abs(base[:, 1] - pb[1]))]
    return a, b


def uniaxial_moduli(nodes, tets, u, fz, faces, origin, size, strain, specimen=None):
    """(E, nu, sigma_zz) of the uniaxial test from the top's total reaction ``fz`` and the displacements ``u``
    (n, 3) of (at least) the boundary nodes. A box: the stress over the top's area, nu from the lateral faces'
    mean displacements (exact face integrals); a cylinder: over its nominal area pi R^2 (the laboratory's), nu
    from the mantle's mean radial displacement over R."""
    o, L = np.asarray(origin, float), np.asarray(size, float)
    if _is_cylinder(specimen):
        r = 0.5 * float(specimen["diameter"])
        sig = fz / (np.pi * r * r)
        on = np.zeros(len(nodes), bool)
        on[faces["mantle"]] = True
        d = nodes[:, :2] - (o[:2] + r)
        ur = np.einsum("ij,ij->i", u[:, :2], d) / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
        tri, tmid = _face_triangles(tets, on)
        if not len(tri):
            raise ElasticError("the mesh has no faces on the cylinder's mantle")
        return float(sig / strain), float(-_face_mean(ur, nodes, tri, tmid) / r / strain), float(sig)
    lat = []
    for k, ax in ((0, "x"), (1, "y")):
        means = []
        for side in "01":
            on = np.zeros(len(nodes), bool)
            on[faces[ax + side]] = True
            tri, tmid = _face_triangles(tets, on)
            means.append(_face_mean(u[:, k], nodes, tri, tmid))
        lat.append((means[1] - means[0]) / L[k])
    sig = fz / (L[0] * L[1])
    return float(sig / strain), float(-0.5 * (lat[0] + lat[1]) / strain), float(sig)


def _face_triangles(tets, on_face):
    """Boundary triangles (corner indices, and for quadratic elements the 3 mid-side indices) of the tets
    whose three corners are all on a face (``on_face``: bool per node). On a curved face (a cylinder's mantle) a
    tet face with its three corners on it can lie inside, a chord: only the faces of one tet are kept (an inner
    face is listed by both of its tets). On a plane bounding the mesh every such face is a boundary face."""
    from ..core.pbc import face_triangles
    tri = face_triangles(tets, on_face)
    if len(tri):
        _u, inv, cnt = np.unique(np.sort(tri[:, :3], axis=1), axis=0, return_inverse=True, return_counts=True)
        tri = tri[cnt[inv.ravel()] == 1]
    return tri[:, :3], (tri[:, 3:] if tri.shape[1] == 6 and len(tri) else None)


def _face_mean(values, nodes, tri, tmid):
    """Area-weighted mean of a nodal field over triangles: exact for the quadratic field of 6-node triangles
    (weights 1/3 at the mid-side nodes), for linear triangles the mean of the corners."""
    area = 0.5 * np.linalg.norm(np.cross(nodes[tri[:, 1]] - nodes[tri[:, 0]], nodes[tri[:, 2]] - nodes[tri[:, 0]]),
                                axis=1)
    pts = tmid if tmid is not None else tri
    return float((area * values[pts].mean(axis=1)).sum() / area.sum())


def _set_name(name):
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(name))[:60]
    return s if s and s[0].isalpha() else "S" + s


def _ids_lines(ids, per=16):
    ids = list(ids)
    return "\n".join(", ".join(str(i) for i in ids[k:k + per]) for k in range(0, len(ids), per))


#: above this many unknowns the direct solver (SPOOLES) is replaced by CalculiX's preconditioned conjugate
#: gradients (``ITERATIVE CHOLESKY``): SPOOLES took 5 GB and more than 7 minutes for ~450,000 unknowns here
ITERATIVE_ABOVE = 200_000


def solver_for(n_nodes, solver="auto"):
    """The CalculiX ``*STATIC, SOLVER=`` for a mesh of ``n_nodes`` nodes."""
    if solver != "auto":
        return solver
    return "ITERATIVE CHOLESKY" if 3 * n_nodes > ITERATIVE_ABOVE else "SPOOLES"


def write_inp(path, arrays, materials, origin, size, bc, strain, solver="auto", phase_averages=False, fields=False,
              specimen=None):
    """Write the CalculiX input. ``materials``: {group name: (E MPa, nu)}; ``solver``: "auto" (see
    :func:`solver_for`), "SPOOLES" or "ITERATIVE CHOLESKY"; ``phase_averages``: also print every element's
    integration-point stresses and strains and its volume, per phase; ``fields``: also write the nodal
    displacement, stress and strain fields of every step to the ``.frd`` file; ``specimen``: the mesostructure's
    specimen dict (a cylinder: uniaxial only). Returns the node sets used."""
    tags, nodes, tets, phys, names = (arrays[k] for k in ("tags", "nodes", "tets", "phys", "names"))
    quad = tets.shape[1] == 10
    check_specimen_bc(specimen, bc)
    faces = specimen_faces(nodes, origin, size, specimen)
    boundary = np.unique(np.concatenate(list(faces.values())))
    lines = ["*HEADING", f"MesoPack elastic analysis, bc = {bc}", "*NODE, NSET=NALL"]
    lines += [f"{t}, {x:.12g}, {y:.12g}, {z:.12g}" for t, (x, y, z) in zip(tags, nodes)]
    conn = tets[:, _GMSH_TO_CCX10] if quad else tets
    etype = "C3D10" if quad else "C3D4"
    eid = np.arange(1, len(tets) + 1)
    for lab in np.unique(phys):
        name = names.get(int(lab), f"PHASE{int(lab)}")
        if name not in materials:
            raise ElasticError(f"no material for the mesh group {name}")
        sel = phys == lab
        lines.append(f"*ELEMENT, TYPE={etype}, ELSET={_set_name(name)}")
        rows = np.column_stack([eid[sel], tags[conn[sel]]])
        lines += [", ".join(map(str, r)) for r in rows.tolist()]
    for lab in np.unique(phys):
        name = names.get(int(lab), f"PHASE{int(lab)}")
        e, nu = materials[name]
        lines += [f"*MATERIAL, NAME=M_{_set_name(name)}"[:80], "*ELASTIC", f"{float(e):.12g}, {float(nu):.12g}",
                  f"*SOLID SECTION, ELSET={_set_name(name)}, MATERIAL=M_{_set_name(name)}"[:200]]
    sets = {"NBOUND": boundary}
    sets.update({"N" + k.upper(): v for k, v in faces.items()})
    for n, ids in sets.items():
        lines += [f"*NSET, NSET={n}", _ids_lines(tags[ids])]
    L = np.asarray(size, float)
    o = np.asarray(origin, float)
    static = f"*STATIC, SOLVER={solver_for(len(nodes), solver)}"
    el_print = []
    if phase_averages:
        for lab in np.unique(phys):
            el_print += [f"*EL PRINT, ELSET={_set_name(names.get(int(lab), f'PHASE{int(lab)}'))}", "S, E, EVOL"]
    if fields:
        el_print += ["*NODE FILE", "U", "*EL FILE", "S, E"]
    if bc == "uniaxial":
        a, b = uniaxial_supports(nodes, faces, o, L, specimen)
        lines += ["*STEP", static, "*BOUNDARY", "NZ0, 3, 3, 0.0", f"{tags[a]}, 1, 2, 0.0", f"{tags[b]}, 2, 2, 0.0",
                  f"NZ1, 3, 3, {strain * L[2]:.12g}", "*NODE PRINT, NSET=NZ1, TOTALS=ONLY", "RF",
                  "*NODE PRINT, NSET=NBOUND", "U"] + el_print + ["*END STEP"]
    elif bc == "kubc":
        x = nodes[boundary] - o - 0.5 * L
        for i, j in VOIGT:
            eps = np.zeros((3, 3))
            eps[i, j] = eps[j, i] = strain if i == j else 0.5 * strain  # engineering shear = strain
            u = x @ eps.T
            lines += ["*STEP", static, "*BOUNDARY, OP=NEW"]
            for t, uu in zip(tags[boundary], u):
                lines += [f"{t}, {d + 1}, {d + 1}, {uu[d]:.12g}" for d in range(3)]
            lines += ["*NODE PRINT, NSET=NBOUND", "RF"] + el_print + ["*END STEP"]
    elif bc == "pbc":
        from ..core.pbc import PeriodicError, periodic_ties
        try:
            r = periodic_ties(nodes, tets, o, L)
        except PeriodicError as e:
            raise ElasticError(f"periodic boundary conditions: {e}") from None
        c = r["corners"]
        sets["NREF"] = np.array([c["cx"], c["cy"], c["cz"]])
        lines += ["*NSET, NSET=NREF", _ids_lines(tags[sets["NREF"]]), "*EQUATION"]
        for sl, idx, w in r["ties"]:
            for d in range(1, 4):
                terms = [(tags[sl], 1.0)] + [(tags[k], -wk) for k, wk in zip(idx, w)]
                lines.append(str(len(terms)))
                cells = [f"{t}, {d}, {cf:.15g}" for t, cf in terms]
                lines += [", ".join(cells[k:k + 4]) for k in range(0, len(cells), 4)]
        for i, j in VOIGT:
            eps = np.zeros((3, 3))
            eps[i, j] = eps[j, i] = strain if i == j else 0.5 * strain
            lines += ["*STEP", static, "*BOUNDARY, OP=NEW", f"{tags[c['c0']]}, 1, 3, 0.0"]
            for a, key in enumerate(("cx", "cy", "cz")):
                u = eps[:, a] * L[a]  # u(c_a) - u(c0) = E . (L_a e_a)
                lines += [f"{tags[c[key]]}, {d + 1}, {d + 1}, {u[d]:.12g}" for d in range(3)]
            lines += ["*NODE PRINT, NSET=NBOUND", "RF"] + el_print + ["*END STEP"]
        sets["ties"] = (len(r["ties"]), r["interpolated"])
    else:
        raise ElasticError(f"unknown boundary condition {bc!r}: use 'uniaxial', 'kubc' or 'pbc'")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return sets


def _dat_sections(path):
    """(header, data lines) of each section of a CalculiX .dat file. The lines stay strings (which the garbage
    collector does not track): one small Python object per number, as before, made the collector's passes
    over millions of objects hold the interpreter lock for seconds, which froze the GUI while a worker
    thread read the results."""
    head, rows = None, []
    with open(path) as f:
        for line in f:
            s = line.lstrip()
            if not s:
                continue
            if s[0].isalpha():
                if head is not None:
                    yield head, rows
                head, rows = s.rstrip(), []
            elif head is not None:
                rows.append(line)
    if head is not None:
        yield head, rows


def _table(rows, ncol, chunk=20_000):
    """The data lines ``rows`` as a float array (n, ncol), converted in chunks (each a short call)."""
    out = np.empty((len(rows), ncol))
    for k in range(0, len(rows), chunk):
        part = rows[k:k + chunk]
        vals = np.fromstring(" ".join(part), dtype=float, sep=" ")
        if vals.size != len(part) * ncol:
            raise ElasticError(f"unexpected CalculiX output: {len(part)} lines, {vals.size} numbers "
                               f"(expected {ncol} per line)")
        out[k:k + len(part)] = vals.reshape(len(part), ncol)
    return out


def _read_dat_blocks(path, what):
    """Blocks of a CalculiX .dat file for "RF" (forces) or "U" (displacements): a list of (node tags (n,),
    values (n, 3)) in the order of the steps."""
    key = {"RF": "forces", "U": "displacements"}[what]
    blocks = []
    for head, rows in _dat_sections(path):
        if head.startswith(key):
            t = _table(rows, 4)
            blocks.append((t[:, 0].astype(np.int64), t[:, 1:]))
    return blocks


def _read_elements(path, set_names, arrays):
    """The element fields of the ``*EL PRINT`` S, E, EVOL blocks of a .dat file, one dict per step:
    {"ids": element numbers (m,), "set": index into "sets" (m,), "sets": set names, "volume": (m,),
    "evol": CalculiX's element volumes (m,), "stress": (m, 6), "strain": (m, 6)} (order xx, yy, zz, xy, xz, yz as
    CalculiX prints them: tensor shear strains). An element's stress and strain are the exact volume averages
    of its integration-point values, weighted by CalculiX's quadrature (:func:`.fields.ip_weights`, also for
    curved elements); "volume" is the sum of those weights."""
    from .fields import ip_weights
    want = {n.upper(): n for n in set_names}
    per = {}
    count = {}
    for head, rows in _dat_sections(path):
        m = re.match(r"(stresses|strains|volume) \(.*\) for set (\S+) and time", head)
        if not m or m.group(2).upper() not in want:
            continue
        kind, name = m.group(1), want[m.group(2).upper()]
        count[(name, kind)] = step = count.get((name, kind), -1) + 1
        per.setdefault(step, {}).setdefault(kind, []).append((name, _table(rows, 2 if kind == "volume" else 8)))
    tets = arrays["tets"]
    conn = tets[:, _GMSH_TO_CCX10] if tets.shape[1] == 10 else tets
    out, w, w_ids = [], None, None
    for step in sorted(per):
        d = per[step]
        if set(d) != {"stresses", "strains", "volume"}:
            raise ElasticError(f"incomplete element output in {path} (step {step + 1})")
        sets = [n for n, _ in d["volume"]]
        vt = np.concatenate([t for _, t in d["volume"]])
        order = np.argsort(vt[:, 0], kind="stable")
        ids = vt[order, 0].astype(np.int64)
        set_of = np.concatenate([np.full(len(t), k) for k, (_, t) in enumerate(d["volume"])])[order]
        if len(ids) and (ids[0] < 1 or ids[-1] > len(conn)):
            raise ElasticError(f"{path} names elements that are not in the mesh")
        if w is None or not np.array_equal(ids, w_ids):
            w, w_ids = ip_weights(arrays["nodes"], conn[ids - 1]), ids
        res = {"ids": ids, "set": set_of, "sets": sets, "volume": w.sum(axis=1), "evol": vt[order, 1]}
        for kind in ("stresses", "strains"):
            t = np.concatenate([t for _, t in d[kind]])
            pos = np.searchsorted(ids, t[:, 0].astype(np.int64))
            ip = t[:, 1].astype(np.int64) - 1
            if len(t) != w.size or ip.min(initial=0) < 0 or ip.max(initial=0) >= w.shape[1]:
                raise ElasticError(f"{path}: {len(t)} integration points for {len(ids)} elements of "
                                   f"{w.shape[1]} points each")
            vals = np.zeros(w.shape + (6,))
            vals[pos, ip] = t[:, 2:8]
            key = "stress" if kind == "stresses" else "strain"
            res[key] = (w[..., None] * vals).sum(axis=1) / res["volume"][:, None]
        out.append(res)
    return out


def _phase_averages(elements):
    """{set name: [{"volume": V, "stress": (6,), "strain": (6,)} per step]} of the element fields."""
    out = {}
    for e in elements:
        for k, name in enumerate(e["sets"]):
            sel = e["set"] == k
            v = e["volume"][sel]
            out.setdefault(name, []).append({"volume": float(v.sum()),
                                             "stress": (v @ e["stress"][sel] / v.sum()).tolist(),
                                             "strain": (v @ e["strain"][sel] / v.sum()).tolist()})
    return out


def _read_totals(path):
    out = []
    with open(path) as f:
        lines = f.readlines()
    for k, line in enumerate(lines):
        if line.strip().startswith("total force"):
            for nxt in lines[k + 1:k + 4]:
                parts = nxt.split()
                if len(parts) == 3:
                    out.append(np.array([float(v) for v in parts]))
                    break
    return out


#: phase averages are printed by default up to this many elements, and up to PHASE_AVERAGES_CASES elements
#: times load cases (the .dat grows by ~8 lines per element and load case: 374 MB for 89,118 quadratic
#: elements under PBC's six cases, whose parsing then took minutes)
PHASE_AVERAGES_UP_TO = 100_000
PHASE_AVERAGES_CASES = 400_000


#: CalculiX's default memory limit: this share of the memory available when it starts (Linux; none elsewhere)
MEMORY_SHARE = 0.9
#: the smallest limit applied, MB: CalculiX 2.20 hung at start (instead of failing) with 200 MB here
MEMORY_FLOOR = 512.0


def memory_limit_mb(limit=None):
    """CalculiX's address-space limit in MB: ``limit`` if given, else the environment's ``MESOPACK_CCX_MEMORY``,
    else MEMORY_SHARE of the memory available now; 0 or None = no limit. A solve that needs more fails cleanly
    ("error allocating memory") instead of swapping or drawing the kernel's out-of-memory killer, which might
    pick FreeCAD itself."""
    if limit is None:
        env = os.environ.get("MESOPACK_CCX_MEMORY", "").strip()
        if env:
            try:
                limit = float(env)
            except ValueError:
                raise ElasticError(f"MESOPACK_CCX_MEMORY must be a number of MB (0 = no limit), got {env!r}") from None
        else:
            try:
                with open("/proc/meminfo") as f:
                    info = {ln.split(":")[0]: ln.split()[1] for ln in f if ":" in ln}
                limit = MEMORY_SHARE * int(info["MemAvailable"]) / 1024.0
            except (OSError, KeyError, ValueError, IndexError):
                return None
    limit = float(limit)
    if not limit > 0:
        return None
    return max(limit, MEMORY_FLOOR)


def _limit_text(limit):
    return f"limit {limit:,.0f} MB" if limit else "no memory limit"


#: progress shares of the stages of :func:`solve` (writing the input, CalculiX, reading its results)
_WRITE, _CCX, _READ = 0.05, 0.90, 0.95
_STEP_LINE = re.compile(r"^\s*STEP\s+(\d+)\s*$", re.M)


def _run_ccx(stem, work, env, limit, progress, cancel, t0, steps=1):
    """Run CalculiX on ``stem.inp``; None when it succeeded, else ("memory" | "error", one-line message).
    ``progress`` is told the load case CalculiX works on (from the ``STEP n`` lines of its output) and the time."""
    def preexec():
        if limit:
            import resource
            b = int(limit * 1024 * 1024)
            resource.setrlimit(resource.RLIMIT_AS, (b, b))
    # CalculiX's output goes to the log file, not to a pipe: a pipe that nobody reads while CalculiX runs fills
    # up (64 kB) and blocks it for good (the iterative solver's output on a 68,900-element PBC run did)
    with open(stem + ".log", "w") as log, open(stem + ".log", errors="replace") as tail:
        proc = subprocess.Popen([ccx_binary(), "-i", os.path.basename(stem)], cwd=work, stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                preexec_fn=preexec if limit and os.name == "posix" else None)
        step, rest = 0, ""
        while proc.poll() is None:
            if cancel is not None and cancel():
                proc.kill()
                proc.wait()
                raise ElasticError("cancelled")
            if progress:
                text = rest + tail.read()
                cut = text.rfind("\n") + 1
                found = [int(n) for n in _STEP_LINE.findall(text[:cut])]
                rest = text[cut:][-200:]
                step = max([step] + found)
                case = f"load case {max(step, 1)} of {steps}, " if steps > 1 else ""
                done = _WRITE + (_CCX - _WRITE) * max(step - 1, 0) / steps
                progress(done, f"CalculiX: {case}{time.perf_counter() - t0:.0f} s")
            time.sleep(0.2)
    with open(stem + ".log", errors="replace") as f:
        out = f.read()
    if proc.returncode == 0 and "*ERROR" not in out and os.path.exists(stem + ".dat"):
        return None
    low = out.lower()
    if "allocating memory" in low or "out of memory" in low or "bad_alloc" in low or proc.returncode in (-9, 137):
        return "memory", out
    err = [ln for ln in out.splitlines() if "ERROR" in ln] or out.strip().splitlines()[-1:]
    return "error", f"CalculiX failed (exit {proc.returncode}): {err[0][:300] if err else ''} (see {stem}.log)"


def _polled(fn, progress, message, done=_READ, cancel=None, poll=0.1):
    """``fn()`` in a worker thread while this thread calls ``progress(done, message)`` (a GUI keeps processing
    events: the worker is Python code, which gives up the interpreter lock every few milliseconds). A
    ``cancel()`` that turns true raises "cancelled" at once (the worker, which only reads or writes files of
    the working folder, finishes in the background)."""
    import threading
    box = {}

    def work():
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed to the caller
            box["error"] = e

    th = threading.Thread(target=work, name="MesoPack CalculiX results", daemon=True)
    th.start()
    while th.is_alive():
        if cancel is not None and cancel():
            raise ElasticError("cancelled")
        progress(done, message)
        th.join(poll)
    if "error" in box:
        raise box["error"]
    return box["value"]


def check_specimen_bc(specimen, bc):
    """Raise ElasticError when ``bc`` is not available for the specimen's shape (a cylinder: uniaxial only)."""
    if _is_cylinder(specimen) and bc != "uniaxial":
        raise ElasticError(f"bc={bc!r} needs a box specimen (u = eps . x on box faces, or periodic ties between "
                           "them): a cylinder is tested in uniaxial compression, bc='uniaxial'")


def solve(arrays, materials, origin, size, bc="kubc", strain=1e-4, work_dir=None, threads=None, progress=None,
          cancel=None, solver="auto", phase_averages=None, memory_limit=None, fields=False, specimen=None):
    """Run CalculiX on the mesh arrays; returns {"E", "nu", "C" (6x6 list or None), "times", "work_dir", ...}.
    ``phase_averages``: the element fields (``"element_fields"``, per step) and per-phase averages
    (``"phases"``), default up to :data:`PHASE_AVERAGES_UP_TO` elements; ``fields``: the nodal fields of every
    step (``"fields"``, see :func:`.fields.read_frd`).
    ``threads``: CalculiX's threads (default: the environment's ``MESOPACK_CCX_THREADS``, else 2).
    ``memory_limit``: CalculiX's address-space limit in MB (see :func:`memory_limit_mb`); with ``solver="auto"``
    a direct solve that runs out of it is done again with the iterative solver (a warning in ``"warnings"``)."""
    warnings = []
    import tempfile
    work = work_dir or tempfile.mkdtemp(prefix="mesopack_ccx_")
    os.makedirs(work, exist_ok=True)
    stem = os.path.join(work, f"elastic_{bc}")
    times = {}
    t = time.perf_counter()
    if phase_averages is None:
        cases = 1 if bc == "uniaxial" else 6
        phase_averages = len(arrays["tets"]) <= min(PHASE_AVERAGES_UP_TO, PHASE_AVERAGES_CASES // cases)

    def write():
        return write_inp(stem + ".inp", arrays, materials, origin, size, bc, strain, solver, phase_averages, fields,
                         specimen)
    sets = write() if progress is None else _polled(write, progress, "writing the CalculiX input", 0.0, cancel)
    steps = 1 if bc == "uniaxial" else 6
    times["write_input"] = time.perf_counter() - t
    if threads is None:  # one per Dask worker in a study (study.run_task sets MESOPACK_CCX_THREADS=1)
        threads = int(os.environ.get("MESOPACK_CCX_THREADS", "2") or 2)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), CCX_NPROC_EQUATION_SOLVER=str(threads))
    limit = memory_limit_mb(memory_limit)
    if limit:  # glibc reserves 64 MB of address space per thread's arena: keep the limit close to real use
        env.setdefault("MALLOC_ARENA_MAX", "2")
    used = solver_for(len(arrays["nodes"]), solver)
    t = time.perf_counter()
    fail = _run_ccx(stem, work, env, limit, progress, cancel, t, steps)
    if fail and fail[0] == "memory" and used == "SPOOLES" and solver == "auto":
        # the direct solver ran out of memory: the iterative one needs a fraction of it (same input otherwise)
        warnings.append(f"the direct solver (SPOOLES) ran out of memory ({_limit_text(limit)}) after "
                        f"{time.perf_counter() - t:.0f} s; solved again with the iterative one (ITERATIVE CHOLESKY)")
        times["ccx_direct_failed"] = time.perf_counter() - t
        with open(stem + ".inp") as f:
            text = f.read()
        with open(stem + ".inp", "w") as f:
            f.write(text.replace("*STATIC, SOLVER=SPOOLES", "*STATIC, SOLVER=ITERATIVE CHOLESKY"))
        used = "ITERATIVE CHOLESKY"
        t = time.perf_counter()
        fail = _run_ccx(stem, work, env, limit, progress, cancel, t, steps)
    times["ccx"] = time.perf_counter() - t
    if fail:
        kind, msg = fail
        if kind == "memory":
            hint = ("use solver='ITERATIVE CHOLESKY'" if used == "SPOOLES" else "use a coarser mesh")
            raise ElasticError(f"CalculiX ran out of memory with {used} ({_limit_text(limit)}): {hint}, or set "
                               f"MESOPACK_CCX_MEMORY (MB, 0 = no limit) (see {stem}.log)")
        raise ElasticError(msg)

    def results():  # numbers from CalculiX's .dat (pure Python parsing: seconds on big meshes)
        nodes, tags, tets = arrays["nodes"], arrays["tags"], arrays["tets"]
        lut = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        lut[tags] = np.arange(len(tags))

        def index(t):  # node tags -> row indices (an array lookup: no dict of a million entries)
            if len(t) and (t.max() >= len(lut) or np.any(lut[t] < 0)):
                raise ElasticError(f"{stem}.dat names nodes that are not in the mesh")
            return lut[t]
        L = np.asarray(size, float)
        volume = float(L.prod())
        res = {"bc": bc, "strain": strain, "work_dir": work, "inp": stem + ".inp", "times": times,
               "solver": used, "memory_limit_mb": limit}
        if warnings:
            res["warnings"] = list(warnings)
        if bc == "pbc":
            res["ties"], res["ties_interpolated"] = (int(v) for v in sets["ties"])
            if res["ties_interpolated"]:
                res.setdefault("warnings", []).append(
                    f"{res['ties_interpolated']} of {res['ties']} periodic ties are interpolated (the opposite faces' "
                    "meshes do not match): the stiffness is slightly low; remesh with MesoPackPeriodic on")
        if bc == "uniaxial":
            total = _read_totals(stem + ".dat")
            if not total:
                raise ElasticError(f"no reaction force in {stem}.dat")
            fz = total[0][2]
            dtags, dvals = _read_dat_blocks(stem + ".dat", "U")[0]
            u = np.zeros((len(nodes), 3))
            u[index(dtags)] = dvals
            faces = specimen_faces(nodes, origin, L, specimen)
            e_app, nu, sig = uniaxial_moduli(nodes, tets, u, fz, faces, origin, L, strain, specimen)
            res.update(E=e_app, nu=nu, C=None, stresses=[[0.0, 0.0, sig, 0.0, 0.0, 0.0]])
        else:
            blocks = _read_dat_blocks(stem + ".dat", "RF")
            if len(blocks) != 6:
                raise ElasticError(f"expected 6 load cases in {stem}.dat, found {len(blocks)}")
            o = np.asarray(origin, float)
            C = np.zeros((6, 6))
            for col, (btags, rf) in enumerate(blocks):
                x = nodes[index(btags)] - o - 0.5 * L
                sig = rf.T @ x / volume
                sig = 0.5 * (sig + sig.T)
                C[:, col] = [sig[i, j] for i, j in VOIGT]
            res["stresses"] = C.T.tolist()  # per load case, Voigt order (MPa)
            C /= strain
            C = 0.5 * (C + C.T)
            from ..core.micromech import isotropic_fit
            fit = isotropic_fit(C)
            res.update(E=float(fit["E"]), nu=float(fit["nu"]), C=C.tolist(), isotropic=fit)
        if phase_averages:
            res["element_fields"] = _read_elements(stem + ".dat", [_set_name(n) for n in materials], arrays)
            res["phases"] = _phase_averages(res["element_fields"])
        if fields:
            from .fields import FrdError, read_frd
            try:
                res["fields"] = read_frd(stem + ".frd")
            except (OSError, FrdError) as e:
                raise ElasticError(f"CalculiX's fields in {stem}.frd: {e}") from None
            if len(res["fields"]) != (1 if bc == "uniaxial" else 6):
                raise ElasticError(f"{stem}.frd holds {len(res['fields'])} result steps")
        return res

    t = time.perf_counter()
    out = results() if progress is None else _polled(results, progress, "reading CalculiX's results", _CCX, cancel)
    times["read_results"] = time.perf_counter() - t
    return out
