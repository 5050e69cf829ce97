"""Stress and strain fields of a CalculiX solve, FreeCAD-free (numpy only).

* :func:`read_frd`: the nodal fields of CalculiX's ``.frd`` result file (displacement ``DISP``, stress ``STRESS``,
  strain ``TOSTRAIN``, per step), read block by block with numpy (fixed-width columns, as CalculiX writes
  them; the same columns FreeCAD FEM's own reader takes).
* :func:`ip_weights`: the integration-point weights (weight times Jacobian determinant) of CalculiX's C3D4 and
  C3D10 elements, so that an element's volume average of its integration-point values is exact also for curved
  second-order elements. Their sum is the element's volume (CalculiX's ``EVOL``, a test checks it).
* :func:`von_mises`, :func:`principal`: of stress arrays (n, 6), vectorised.
* :func:`distribution`: the volume-weighted distribution of a scalar over the elements of a phase: histogram,
  percentiles, the peak and its location.

Component order of stress and strain arrays: xx, yy, zz, xy, xz, yz (FreeCAD FEM's result objects and
CalculiX's ``.dat``); strains are tensor components (shear = half the engineering shear).
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["read_frd", "ip_weights", "von_mises", "principal", "distribution", "FrdError"]


class FrdError(ValueError):
    """The ``.frd`` file is not one CalculiX wrote (or it is truncated)."""


_BLOCK = re.compile(rb"^ -4  (\S+)\s+(\d+)\s+(\d+)", re.M)
_STEP = re.compile(rb"^ {1,2}100C.{0,8}?\s+(\d+)\s+([-+0-9.Ee]+)", re.M)
#: frd component order (xx, yy, zz, xy, yz, zx) -> xx, yy, zz, xy, xz, yz
_FRD_TO_FEM = [0, 1, 2, 3, 5, 4]
_WANT = {b"DISP": ("U", 3), b"STRESS": ("S", 6), b"TOSTRAIN": ("E", 6)}


def _block_values(data, start, ncomp):
    """The ``-1`` data lines of a block from byte ``start`` up to its ``-3`` line: (node numbers, values)."""
    end = data.find(b"\n -3", start)
    if end < 0:
        raise FrdError("truncated .frd file (a result block has no end)")
    first = data.find(b"\n -1", start, end)
    if first < 0:
        return np.zeros(0, np.int64), np.zeros((0, ncomp))
    chunk = data[first + 1:end + 1]
    width = chunk.find(b"\n") + 1
    if width <= 0 or len(chunk) % width:
        raise FrdError("unexpected .frd layout (result lines of unequal length)")
    rows = np.frombuffer(chunk, dtype=np.uint8).reshape(-1, width)
    need = 13 + 12 * ncomp
    if width - 1 < need:
        raise FrdError(f"unexpected .frd layout ({width - 1} characters per line, {need} expected)")
    ids = rows[:, 3:13].copy().view("S10").ravel().astype(np.int64)
    vals = np.empty((len(rows), ncomp))
    for k in range(ncomp):
        vals[:, k] = rows[:, 13 + 12 * k:25 + 12 * k].copy().view("S12").ravel().astype(float)
    return ids, vals


def read_frd(path):
    """The nodal result fields of a CalculiX ``.frd`` file (ASCII): a list, one dict per step in file order,
    ``{"time": t, "nodes": node numbers (n,), "U": (n, 3), "S": (n, 6), "E": (n, 6)}`` (the keys present in
    the file; S and E in the order xx, yy, zz, xy, xz, yz)."""
    with open(path, "rb") as f:
        data = f.read()
    steps = []
    times = [(m.start(), float(m.group(2))) for m in _STEP.finditer(data)]
    for m in _BLOCK.finditer(data):
        kind = m.group(1)
        if kind not in _WANT:
            continue
        key, ncomp = _WANT[kind]
        ids, vals = _block_values(data, m.end(), ncomp)
        if ncomp == 6:
            vals = vals[:, _FRD_TO_FEM]
        t = [tt for pos, tt in times if pos < m.start()]
        time = t[-1] if t else float("nan")
        if not steps or key in steps[-1] or steps[-1]["time"] != time:
            steps.append({"time": time})
        step = steps[-1]
        if "nodes" in step and not np.array_equal(step["nodes"], ids):
            raise FrdError("the result blocks of one step name different nodes")
        step["nodes"] = ids
        step[key] = vals
    return steps


# CalculiX's 4-point rule for C3D10 (gauss3d5 in gauss.f, natural coordinates xi, eta, zeta; weights 1/24)
_A, _B = 0.585410196624968, 0.138196601125011
_GP10 = np.array([[_B, _B, _B], [_A, _B, _B], [_B, _A, _B], [_B, _B, _A]])


def _shape_derivatives_10(xi, et, ze):
    """Derivatives (10, 3) of CalculiX's C3D10 shape functions (shape10tet.f; node order 1-4 corners,
    5 = 1-2, 6 = 2-3, 7 = 3-1, 8 = 1-4, 9 = 2-4, 10 = 3-4) at one point."""
    a = 1.0 - xi - et - ze
    d = np.zeros((10, 3))
    d[0] = [1 - 4 * a] * 3
    d[1] = [4 * xi - 1, 0, 0]
    d[2] = [0, 4 * et - 1, 0]
    d[3] = [0, 0, 4 * ze - 1]
    d[4] = [4 * (a - xi), -4 * xi, -4 * xi]
    d[5] = [4 * et, 4 * xi, 0]
    d[6] = [-4 * et, 4 * (a - et), -4 * et]
    d[7] = [-4 * ze, -4 * ze, 4 * (a - ze)]
    d[8] = [4 * ze, 0, 4 * xi]
    d[9] = [0, 4 * ze, 4 * et]
    return d


def ip_weights(nodes, conn):
    """Integration-point weights (m, n_ip) of the elements ``conn`` (m, 4) C3D4 or (m, 10) C3D10 in CalculiX's
    node order, coordinates ``nodes``: weight times the Jacobian determinant, so that ``w.sum(1)`` is each
    element's volume and ``(w[..., None] * values).sum(1) / w.sum(1)`` its exact volume average of the
    integration-point values ``values`` (m, n_ip, k) (the quadrature CalculiX integrates with)."""
    x = nodes[conn]
    if conn.shape[1] == 4:
        j = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=2)
        return (np.abs(np.linalg.det(j)) / 6.0)[:, None]
    if conn.shape[1] != 10:
        raise ValueError(f"elements of {conn.shape[1]} nodes: C3D4 or C3D10 expected")
    out = np.empty((len(conn), len(_GP10)))
    for g, p in enumerate(_GP10):
        j = np.einsum("mni,nk->mik", x, _shape_derivatives_10(*p))  # dx_i / dxi_k
        out[:, g] = np.abs(np.linalg.det(j)) / 24.0
    return out


def von_mises(s):
    """Von Mises stress of (n, 6) stresses (xx, yy, zz, xy, xz, yz)."""
    s = np.asarray(s, float)
    d = s[:, :3] - s[:, :3].mean(axis=1, keepdims=True)
    return np.sqrt(1.5 * (d * d).sum(axis=1) + 3.0 * (s[:, 3:] ** 2).sum(axis=1))


def principal(s):
    """Principal stresses (n, 3), largest first, of (n, 6) stresses (xx, yy, zz, xy, xz, yz)."""
    s = np.asarray(s, float)
    t = np.empty((len(s), 3, 3))
    t[:, 0, 0], t[:, 1, 1], t[:, 2, 2] = s[:, 0], s[:, 1], s[:, 2]
    t[:, 0, 1] = t[:, 1, 0] = s[:, 3]
    t[:, 0, 2] = t[:, 2, 0] = s[:, 4]
    t[:, 1, 2] = t[:, 2, 1] = s[:, 5]
    return np.linalg.eigvalsh(t)[:, ::-1] if len(s) else np.zeros((0, 3))


def distribution(values, weights, bins=40, edges=None, points=None):
    """Volume-weighted distribution of ``values`` (m,) with element volumes ``weights`` (m,): {"volume", "mean", "p50",
    "p90", "p99", "max", "histogram": {"edges": (bins+1), "share": (bins) volume shares}, "peak": index of the
    largest value (and "peak_at": its point when ``points`` (m, 3) is given)}. ``edges`` fixes the bin edges
    (to compare phases on one axis)."""
    v = np.asarray(values, float)
    w = np.asarray(weights, float)
    if not len(v):
        return {"volume": 0.0, "mean": None, "p50": None, "p90": None, "p99": None, "max": None, "histogram": None}
    order = np.argsort(v)
    cw = np.cumsum(w[order])
    cw /= cw[-1]

    def q(p):
        return float(v[order[min(np.searchsorted(cw, p), len(v) - 1)]])
    if edges is None:
        lo, hi = float(v.min()), float(v.max())
        edges = np.linspace(lo, hi if hi > lo else lo + 1.0, bins + 1)
    h, _ = np.histogram(v, bins=edges, weights=w)
    k = int(np.argmax(v))
    out = {"volume": float(w.sum()), "mean": float(w @ v / w.sum()), "p50": q(0.5), "p90": q(0.9), "p99": q(0.99),
           "max": float(v[k]), "peak": k,
           "histogram": {"edges": np.asarray(edges, float).tolist(), "share": (h / w.sum()).tolist()}}
    if points is not None:
        out["peak_at"] = [float(c) for c in points[k]]
    return out
