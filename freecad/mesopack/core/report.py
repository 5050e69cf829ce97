"""Numbers of a packing against its target: fraction, per-class counts and volumes, per-sieve grading errors."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["grading_errors", "target_curve", "summary", "plot_grading", "reached", "wall_profile", "profile_lines",
           "wall_orientation"]

#: Points of the grid on which :func:`wall_profile` measures the fraction near the walls and away from them.
PROFILE_POINTS = 250_000


def target_curve(target):
    """(sieves, passing %) of the target, renormalised to the simulated range [dmin, dmax]."""
    pts = np.array(target["grading"], dtype=float)
    dmin, dmax = (float(x) for x in target["size_range"])
    s, p = pts[:, 0], pts[:, 1]
    if target.get("interpolation", "linear") == "log":
        at = lambda x: np.interp(np.log(x), np.log(s), p)  # noqa: E731
    else:
        at = lambda x: np.interp(x, s, p)  # noqa: E731
    p0, p1 = float(at(dmin)), float(at(dmax))
    keep = (s >= dmin - 1e-12) & (s <= dmax + 1e-12)
    return s[keep], 100.0 * (p[keep] - p0) / (p1 - p0)


def grading_errors(meso):
    """Per-sieve passing of the packing against the renormalised target curve.

    At each class sieve s above the smallest: achieved passing(s) = volume of the inclusions whose class sieve is
    below s, in % of the packed volume; target = the curve renormalised to the simulated range. (At the smallest
    class sieve both are 0 and at dmax both are 100 by construction, so they are not counted.)
    """
    meso = meso.aggregates()
    s_t, p_t = target_curve(meso.target)
    vol = meso.volumes()
    classes = np.array(sorted({float(x) for x in meso.sieve}))
    all_classes = sorted(set(classes.tolist()) | set(_classes_from_target(meso)))
    sieves = np.array([c for c in all_classes if c > min(all_classes) + 1e-12]) if all_classes else np.zeros(0)
    total = float(vol.sum())
    rows = []
    for s in sieves:
        got = 100.0 * float(vol[meso.sieve < s - 1e-12].sum()) / total if total > 0 else 0.0
        want = float(np.interp(s, s_t, p_t))
        rows.append({"sieve": float(s), "target": want, "achieved": got, "error": got - want})
    err = np.array([abs(r["error"]) for r in rows]) if rows else np.zeros(1)
    return {"sieves": rows, "max_error": float(err.max()), "mean_error": float(err.mean())}


def _classes_from_target(meso):
    mix = meso.extra.get("mix") if isinstance(meso.extra, dict) else None
    g = mix.get("grading") if isinstance(mix, dict) else None
    cl = g.get("classes") if isinstance(g, dict) else None
    if isinstance(cl, list):
        return [float(c) for c in cl if isinstance(c, (int, float)) and not isinstance(c, bool) and 0 < c < 1e300]
    return []


def summary(meso, stats=None):
    """Lines of text: achieved vs target fraction, per class, per sieve."""
    lines = []
    phi_t = float(meso.target.get("volume_fraction", float("nan")))
    phi = meso.volume_fraction()
    if meso.shape == "cylinder":
        spec = f"cylinder: diameter {meso.specimen['diameter']:g} x height {meso.specimen['height']:g} mm"
    else:
        spec = f"box: {' x '.join(f'{x:g}' for x in meso.size)} mm"
    lines.append(f"inclusions: {len(meso)}   {spec} "
                 f"({meso.boundary})   min gap {meso.min_gap:g} mm, wall gap {meso.wall_gap:g} mm")
    ok, missing = reached(meso, stats)
    status = "reached" if ok else f"NOT reached: short by {max(0.0, phi_t - phi):.4f}"
    if missing:
        status += f", {missing} inclusion{'s' if missing != 1 else ''} not placed"
    lines.append(f"volume fraction: {phi:.4f} of target {phi_t:.4f} ({status})")
    nv = int(np.count_nonzero(meso.is_void))
    vt = stats.get("void_target") if isinstance(stats, dict) else None
    if nv or vt:
        vt_txt = f" of target {vt:.4f}" if isinstance(vt, float) else ""
        sizes = sorted({float(x) for x in meso.sieve[meso.is_void]}, reverse=True)
        lines.append(f"air voids: {nv} ({', '.join(f'{x:g}' for x in sizes)} mm), fraction "
                     f"{meso.void_fraction():.4f}{vt_txt}")
    meso = meso.aggregates()
    bulk = stats.get("bulk") if isinstance(stats, dict) else None
    if not (isinstance(bulk, dict) and "profile" in bulk):
        bulk = wall_profile(meso)
    lines.extend(profile_lines(bulk))
    vol = meso.volumes()
    lines.append("class [mm]   count  target   volume [mm3]  target [mm3]")
    per = _per_class(stats)
    for c in sorted({float(x) for x in meso.sieve} | set(per), reverse=True):
        sel = meso.sieve == c
        t = per.get(c, {})
        lines.append(f"{c:10g}  {int(sel.sum()):6d}  {t.get('target_count', ''):>6}  {vol[sel].sum():13.1f}  "
                     f"{t.get('target_volume', float('nan')):12.1f}")
    ge = grading_errors(meso)
    lines.append("sieve [mm]  target %  achieved %  error")
    for r in ge["sieves"]:
        lines.append(f"{r['sieve']:10g}  {r['target']:8.2f}  {r['achieved']:10.2f}  {r['error']:+6.2f}")
    lines.append(f"per-sieve passing error: max {ge['max_error']:.2f}, mean {ge['mean_error']:.2f} "
                 "percentage points")
    return lines


def _per_class(stats):
    """Per-class targets from a packing summary (``stats['classes']``); rows that are not well formed are
    skipped (a file's ``stats`` is informative only, the numbers shown are recomputed from the inclusions)."""
    rows = stats.get("classes") if isinstance(stats, dict) else None
    per = {}
    for c in rows if isinstance(rows, list) else []:
        if not isinstance(c, dict):
            continue
        s, n, v = c.get("sieve"), c.get("target_count", ""), c.get("target_volume", float("nan"))
        num = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and abs(x) < 1e300  # noqa: E731
        if not num(s) or not (s > 0):
            continue
        per[float(s)] = {"target_count": int(n) if num(n) else "",
                         "target_volume": float(v) if num(v) else float("nan")}
    return per


def plot_grading(meso, path, title=None):
    """The achieved grading against the target (as the paper's Figure 9), written to ``path`` (PNG, SVG, PDF)."""
    meso = meso.aggregates()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s_t, p_t = target_curve(meso.target)
    ge = grading_errors(meso)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    dmin, dmax = meso.target["size_range"]
    ax.plot(s_t, p_t, "-", color="0.2", lw=2, label="target (renormalised to the simulated range)")
    xs = [dmin] + [r["sieve"] for r in ge["sieves"]] + [dmax]
    ys = [0.0] + [r["achieved"] for r in ge["sieves"]] + [100.0]
    ax.plot(xs, ys, "o--", color="tab:red", label="packing")
    ax.set_xscale("log")
    ax.set_xticks(xs)
    ax.set_xticklabels([f"{x:g}" for x in xs], fontsize=8)
    ax.minorticks_off()
    ax.set_xlabel("sieve size [mm]")
    ax.set_ylabel("passing [%]")
    ax.set_ylim(0, 100)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"fraction {meso.volume_fraction():.3f} of {meso.target['volume_fraction']:.3f}; "
                 f"error max {ge['max_error']:.2f}, mean {ge['mean_error']:.2f} pp", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def reached(meso, stats=None):
    """(reached, missing): the target counts as reached when every inclusion of the population is placed.

    The population's volume is the target's to within half of its smallest inclusion (whole counts, rounded largest
    class first with the remainder carried, :meth:`.mix.Mix.class_targets`), so one inclusion short is not
    reached. ``missing`` is ``n_target - n_placed`` of ``stats`` (the packer's, or a file's ``stats``); without
    them it is estimated from the fraction: the shortfall beyond half the smallest inclusion, in smallest
    inclusions (rounded up).
    """
    st = stats if isinstance(stats, dict) else {}
    nt, npl = st.get("n_target"), st.get("n_placed")
    if all(isinstance(x, int) and not isinstance(x, bool) and 0 <= x < 2 ** 62 for x in (nt, npl)):
        return nt <= npl, max(0, nt - npl)
    phi_t = float(meso.target.get("volume_fraction", float("nan")))
    vols = meso.aggregates().volumes()
    if not len(vols):
        return not (phi_t > 0), 0
    v_min = float(vols.min())
    short = phi_t * meso.box_volume() - float(vols.sum())
    if not short > 0.5 * v_min * (1.0 + 1e-9):
        return True, 0
    n = short / v_min - 0.5
    return False, int(np.ceil(n)) if n < 2 ** 62 else 0  # (a target no box holds: not a count)


def _inside_cells(meso, n, jitter, chunk=200_000):
    """Boolean (n[0], n[1], n[2]): the cells of the box's grid whose sample point (the cell's corner plus
    ``jitter`` times its edges) lies inside an inclusion (a box with walls: no periodic images). Each inclusion
    tests the cells of its bounding box only, found by index arithmetic, in chunks of about ``chunk`` cells: no
    search structure over the points (which would hold the interpreter for a second on a million points, and a
    packing runs in the GUI's worker thread)."""
    inside = np.zeros(tuple(int(v) for v in n), bool)
    if not len(meso):
        return inside
    h = meso.size / n
    C, A, R = meso.centers, meso.semi_axes, meso.axes
    ext = meso.half_extents()
    i0 = np.clip(np.floor((C - ext - meso.origin) / h).astype(np.int64), 0, n - 1)
    i1 = np.clip(np.floor((C + ext - meso.origin) / h).astype(np.int64), 0, n - 1)
    dims = i1 - i0 + 1
    cnt = np.prod(dims, axis=1)
    cuts = np.searchsorted(np.cumsum(cnt), np.arange(1, int(cnt.sum() // chunk) + 1) * float(chunk))
    bounds = np.unique(np.concatenate([[0], cuts, [len(C)]]))
    for s, e in zip(bounds[:-1], bounds[1:]):
        k = np.arange(s, e)
        c = cnt[k]
        own = np.repeat(k, c)
        q = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        d = dims[own]
        iz = q % d[:, 2]
        iy = (q // d[:, 2]) % d[:, 1]
        ix = q // (d[:, 2] * d[:, 1])
        idx = i0[own] + np.stack([ix, iy, iz], axis=1)
        pts = meso.origin + (idx + jitter[idx[:, 0], idx[:, 1], idx[:, 2]]) * h
        loc = np.einsum("nkj,nj->nk", R[own], pts - C[own]) / A[own]
        hit = np.einsum("nk,nk->n", loc, loc) <= 1.0
        inside[idx[hit, 0], idx[hit, 1], idx[hit, 2]] = True
    return inside


def wall_profile(meso, points=PROFILE_POINTS):
    """The fraction of the specimen that is inclusion, by distance to the nearest wall (a box's faces, a cylinder's
    mantle and ends), measured on a grid.

    A box wall packs less densely than the bulk (the wall effect: the zone within about Dmax/2 of a wall of a hard
    box holds less than the interior), so the fraction of a specimen is not its bulk's. Measured on a regular grid
    of about ``points`` cells, one point at a random place in each (stratified sampling: no lattice bias; each
    point tested exactly against the inclusions).

    Returns a dict: ``dmax`` (mm), ``spacing`` (grid step, mm), ``points``, ``box_exact`` (the fraction from the
    inclusions' volumes), ``box_sampled`` (the grid's: their difference is the sampling error),
    ``bulk_fraction`` (at least one Dmax from every wall; None when the box has no such core), ``bulk_share``
    (of the specimen's volume), ``profile`` (bands of Dmax/4 by distance to the nearest wall: ``from``, ``to`` mm,
    ``fraction``, ``share``). A periodic box has no walls: ``bulk_fraction`` is the box fraction, no profile.
    """
    meso = meso.aggregates()
    size = meso.size
    exact = meso.volume_fraction()
    dmax = float(meso.target.get("size_range", [0.0, 0.0])[1]) if isinstance(meso.target, dict) else 0.0
    if not dmax > 0:
        dmax = float(meso.sieve.max()) if len(meso) else 0.0
    out = {"dmax": dmax, "box_exact": exact, "periodic": meso.boundary == "periodic"}
    if meso.boundary == "periodic":
        out.update(bulk_fraction=exact, bulk_share=1.0, profile=[])
        return out
    h = float(np.prod(size) / float(points)) ** (1.0 / 3.0)
    n = np.maximum(1, np.ceil(size / h).astype(np.int64))
    # one point at a random place in each cell (a fixed seed): no lattice bias against shapes or band edges
    jitter = np.random.default_rng(0).random((int(n[0]), int(n[1]), int(n[2]), 3))
    inside = _inside_cells(meso, n, jitter).reshape(-1)
    # distance of each cell's point to the nearest wall, as the minimum over the three axes of 1-D distances
    d = None
    for k in range(3):
        shape = [1, 1, 1]
        shape[k] = int(n[k])
        pos = (np.arange(n[k]).reshape(shape) + jitter[..., k]) * (size[k] / n[k])
        dk = np.minimum(pos, size[k] - pos)
        d = dk if d is None else np.minimum(d, dk)
    d = d.reshape(-1)
    if meso.shape != "box":
        # a cylinder: the cells' points inside it, by their distance to its nearest face (ends or mantle)
        idx = np.stack(np.meshgrid(*(np.arange(int(k)) for k in n), indexing="ij"), -1).reshape(-1, 3)
        pts = meso.origin + (idx + jitter.reshape(-1, 3)) * (size / n)
        d = meso.region().point_gaps(pts)
        keep = d >= 0.0
        inside, d = inside[keep], d[keep]
    out.update(spacing=float(np.max(size / n)), points=int(inside.size), box_sampled=float(inside.mean()))
    core = d >= dmax
    out["bulk_share"] = float(core.mean())
    out["bulk_fraction"] = float(inside[core].mean()) if core.any() else None
    prof = []
    for k in range(4):
        a, b = k * dmax / 4.0, (k + 1) * dmax / 4.0
        sel = (d >= a) & (d < b)
        if sel.any():
            prof.append({"from": a, "to": b, "fraction": float(inside[sel].mean()), "share": float(sel.mean())})
    out["profile"] = prof
    return out


def profile_lines(bulk):
    """Lines of text for :func:`wall_profile`'s dict."""
    if not isinstance(bulk, dict):
        return []
    if bulk.get("periodic"):
        return ["bulk fraction: the box fraction (periodic: no walls)"]
    dmax = bulk.get("dmax", 0.0)
    bf = bulk.get("bulk_fraction")
    head = (f"bulk fraction (at least Dmax = {dmax:g} mm from every wall, {100 * bulk.get('bulk_share', 0):.0f} % "
            f"of the specimen): {bf:.4f}" if bf is not None else
            f"bulk fraction: none (no point of the specimen is Dmax = {dmax:g} mm from every wall)")
    lines = [head]
    if bulk.get("profile"):
        bands = ", ".join(f"{p['from']:g}-{p['to']:g} mm {p['fraction']:.3f}" for p in bulk["profile"])
        lines.append(f"by distance to the nearest wall: {bands}")
    if "box_sampled" in bulk:
        lines.append(f"(sampled in {bulk['points']} cells of {bulk['spacing']:.3g} mm: the specimen's fraction "
                     f"{bulk['box_sampled']:.4f} on it against {bulk['box_exact']:.4f} exact)")
    return lines


def wall_orientation(meso, cone_deg=26.0, touch=0.05, elongation=1.5):
    """How the elongated inclusions lie at the walls of a box (``inside``): hard walls make them lie flat.

    An inclusion *touches* a wall when the gap between them is at most ``touch`` times its smallest semi-axis
    (the exact extent along the wall's normal). Needles: a/b >= ``elongation``; plates: b/c >= ``elongation`` and
    a/b < ``elongation``. For uniform directions a share 1 - cos(cone) of the needles has its long axis within
    ``cone_deg`` of the normal (10.1 % at 26 degrees), and as many plates have their short axis within it (lying
    flat).

    Returns a dict: ``needles_touching`` (count), ``needles_standing`` (the share of them whose long axis is within
    the cone of the normal), ``plates_touching``, ``plates_flat`` (the share whose short axis is within it),
    ``uniform`` (1 - cos(cone)), ``band_count`` and ``band_mean_cos`` (elongated inclusions whose centre is
    within their long semi-axis of a wall: the mean |e1 . n| of their long axis with that wall's normal; 0.5
    for uniform directions).
    """
    meso = meso.aggregates()
    out = {"uniform": 1.0 - math.cos(math.radians(cone_deg)), "needles_touching": 0, "needles_standing": None,
           "plates_touching": 0, "plates_flat": None, "band_count": 0, "band_mean_cos": None}
    if meso.boundary != "inside" or not len(meso) or meso.shape != "box":  # (a cylinder's: tests/core/test_specimen)
        return out
    A, R, C = meso.semi_axes, meso.axes, meso.centers
    ext = meso.half_extents()
    lo = C - ext - meso.origin
    hi = meso.origin + meso.size - C - ext
    gap = np.minimum(lo, hi)                                 # (n, 3): gap to the nearer wall of each axis
    axis = np.argmin(gap, axis=1)
    near_gap = gap[np.arange(len(C)), axis]
    touching = near_gap <= touch * A[:, 2]
    needle = A[:, 0] / A[:, 1] >= elongation
    plate = (A[:, 1] / A[:, 2] >= elongation) & ~needle
    cos_t = math.cos(math.radians(cone_deg))
    e1n = np.abs(R[np.arange(len(C)), 0, axis])             # |e1 . n| with the touched wall's normal
    e3n = np.abs(R[np.arange(len(C)), 2, axis])
    sel = touching & needle
    out["needles_touching"] = int(sel.sum())
    if sel.any():
        out["needles_standing"] = float((e1n[sel] >= cos_t).mean())
    sel = touching & plate
    out["plates_touching"] = int(sel.sum())
    if sel.any():
        out["plates_flat"] = float((e3n[sel] >= cos_t).mean())
    d = np.minimum(C - meso.origin, meso.origin + meso.size - C)
    wall = np.argmin(d, axis=1)
    band = (d[np.arange(len(C)), wall] < A[:, 0]) & (needle | plate)
    out["band_count"] = int(band.sum())
    if band.any():
        out["band_mean_cos"] = float(np.abs(R[np.arange(len(C)), 0, wall])[band].mean())
    return out
