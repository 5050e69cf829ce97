"""Numbers of a packing against its target: fraction, per-class counts and volumes, per-sieve grading errors."""

from __future__ import annotations

import numpy as np

from .mix import FRACTION_TOL

__all__ = ["grading_errors", "target_curve", "summary", "plot_grading"]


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
    lines.append(f"inclusions: {len(meso)}   box: {' x '.join(f'{x:g}' for x in meso.size)} mm "
                 f"({meso.boundary})   min gap {meso.min_gap:g} mm, wall gap {meso.wall_gap:g} mm")
    short = phi_t - phi
    status = "reached" if short <= FRACTION_TOL else f"NOT reached: short by {short:.4f}"
    lines.append(f"volume fraction: {phi:.4f} of target {phi_t:.4f} ({status})")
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
