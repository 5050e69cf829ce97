"""Compaction benchmark (issue 11): today's packer (the core of commit 911ee25) against the current one, same run.

Run: /usr/bin/python3 bench/bench_compaction.py [--quick] [--legacy-cap SECONDS] [--skip-legacy]
     [--reference COMMIT] [--reference-packer-only] [--cases needle fuller bolomey needle4] [--repeat K]
     [--highest] [--orientation SEEDS] [--scaling EDGE ...]

For each case it prints: inclusions (placed / target), the achieved fraction, the time of the reference packer and
of the current one, the ratio, and the independent exact check (overlaps/gap, walls), plus the grading error.

The reference ("today's packer" of issue 11) is the *whole* core as of ``--reference`` (default 911ee25, the last
commit before the growth compaction), extracted with ``git archive`` into a temporary folder and imported as its own
package, so that speed-ups of the current core's shared modules (placement, grid, overlap) do not speed it up too.
``--reference-packer-only`` gives the previous reference: only that commit's ``packer.py``, loaded next to the
current core and switched to ``COMPACTION = "legacy"`` where it has the switch. The reference's compaction is
capped by ``max_time`` (``--legacy-cap``); where it hits the cap the line says so and the ratio is a lower bound.
Compare ratios, not seconds, on a shared machine (CPU time is printed beside wall time).
"""

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from freecad.mesopack.core import Mesostructure, mix_from_dict, packer  # noqa: E402
from freecad.mesopack.core.verify import check_mesostructure  # noqa: E402
from compaction_mixes import bolomey, fuller, needle_plate  # noqa: E402


#: "today's packer" of issue 11: the last commit before the growth compaction
REFERENCE = "911ee25"
#: the cases --cases can pick
CASES = ("needle", "fuller", "bolomey", "needle4")


def reference_core(commit):
    """The whole core as of ``commit`` (``git archive``), imported as package ``_mesopack_ref_<commit>`` from a
    temporary folder: its relative imports resolve inside that copy, nothing is shared with the current core.
    Returns the package (``.pack``, ``.mix_from_dict``), or None when git cannot give it."""
    tmp = tempfile.mkdtemp(prefix=f"mesopack_ref_{commit}_")
    try:
        tar = subprocess.run(["git", "-C", ROOT, "archive", commit, "freecad/mesopack/core"], check=True,
                             capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=tar, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"(reference core {commit} unavailable: {e})")
        return None
    pkg = os.path.join(tmp, "freecad", "mesopack", "core")
    name = "_mesopack_ref_" + "".join(ch if ch.isalnum() else "_" for ch in commit)
    spec = importlib.util.spec_from_file_location(name, os.path.join(pkg, "__init__.py"),
                                                  submodule_search_locations=[pkg])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    packer_mod = sys.modules[name + ".packer"]
    if hasattr(packer_mod, "COMPACTION"):
        packer_mod.COMPACTION = "legacy"  # a commit with the growth compaction: its legacy stage 4
    mod.label = f"core@{commit}"
    return mod


def reference_packer_only(commit):
    """The previous reference: ``commit``'s packer.py alone, loaded next to the *current* core modules (so that
    speed-ups in the shared modules speed it up too), switched to ``COMPACTION = "legacy"``."""
    try:
        src = subprocess.run(["git", "-C", ROOT, "show", f"{commit}:freecad/mesopack/core/packer.py"], check=True,
                             capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"(reference packer unavailable: {e})")
        return None
    path = os.path.join(tempfile.mkdtemp(prefix="mesopack_legacy_"), "packer_ref.py")
    with open(path, "w") as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("freecad.mesopack.core._packer_ref", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    if hasattr(mod, "COMPACTION"):
        mod.COMPACTION = "legacy"
    mod.mix_from_dict = mix_from_dict
    mod.label = f"packer.py@{commit} + current core"
    return mod


def ref_pack(ref, mix, cap):
    """Pack the current ``mix`` with the reference (its own Mix, from the same dict); the result's packing as a
    current :class:`Mesostructure`, so that the current independent check reads it."""
    d = mix.to_dict()
    if cap > 0:
        d["packing"]["max_time"] = cap
    res = ref.pack(ref.mix_from_dict(d))
    m = res.meso
    res.meso = Mesostructure(origin=m.origin, size=m.size, boundary=m.boundary, min_gap=m.min_gap,
                             wall_gap=m.wall_gap, target=m.target, sieve=m.sieve, centers=m.centers,
                             semi_axes=m.semi_axes, axes=m.axes)
    return res


def run(fn, mix):
    t, c = time.perf_counter(), time.process_time()
    res = fn(mix)
    return res, time.perf_counter() - t, time.process_time() - c


def summary(res, t, cpu):
    st = res.stats
    chk = check_mesostructure(res.meso)
    capped = any("time budget" in line for line in st["log"])
    return {"n": st["n_placed"], "N": st["n_target"], "phi": st["achieved_fraction"], "t": t, "cpu": cpu,
            "ok": res.ok, "over": len(chk["pairs"]), "walls": len(chk["walls"]), "tested": chk["pairs_tested"],
            "grading": st["grading"]["max_error"], "capped": capped, "sweeps": st["counters"]["relax_iterations"],
            "tp": st["take_and_place_fraction"]}


def uniformity(meso, dmax, k=2, pts_per_cell=20000, seed=0):
    """Interior (beyond one Dmax from the walls): KS p-values of |e1 . x|, |e1 . y|, |e1 . z| of the long axes
    (uniform on [0, 1] for uniform directions), and the volume fraction of k^3 sub-cubes by point sampling."""
    import numpy as np
    from scipy import stats
    from scipy.spatial import cKDTree

    c, o, L = meso.centers, meso.origin, meso.size
    inner = np.all((c - o > dmax) & (o + L - c > dmax), axis=1)
    e1 = meso.axes[inner, 0, :]
    ks = [float(stats.kstest(np.abs(e1[:, j]), "uniform").pvalue) for j in range(3)] if inner.sum() > 20 else []
    lo, hi = o + dmax, o + L - dmax
    if np.any(hi <= lo):
        return ks, []
    rng = np.random.default_rng(seed)
    qinv = np.einsum("nki,nk,nkj->nij", meso.axes, 1.0 / meso.semi_axes ** 2, meso.axes)
    tree = cKDTree(c)
    amax = float(meso.semi_axes[:, 0].max())
    fr = []
    for idx in np.ndindex(k, k, k):
        a = lo + (hi - lo) * np.array(idx) / k
        p = a + rng.random((pts_per_cell, 3)) * (hi - lo) / k
        lists = tree.query_ball_point(p, amax)
        cnt = np.fromiter((len(x) for x in lists), np.int64, len(p))
        pi = np.repeat(np.arange(len(p)), cnt)
        ci = np.fromiter((j for x in lists for j in x), np.int64, int(cnt.sum()))
        d = p[pi] - c[ci]
        inside = np.einsum("ni,nij,nj->n", d, qinv[ci], d) <= 1.0
        fr.append(float(np.isin(np.arange(len(p)), pi[inside]).mean()))
    return ks, fr


def order_parameter(meso, dmax):
    """Nematic order of the interior needles (L/I > 1.5; beyond one Dmax from the walls): S = 1.5 (lambda_max - 1/3)
    of the mean of e1 e1^T (0 for perfectly uniform directions, 1 for all aligned), and the count."""
    import numpy as np
    c, o, L = meso.centers, meso.origin, meso.size
    sel = np.all((c - o > dmax) & (o + L - c > dmax), axis=1) & (meso.semi_axes[:, 0] > 1.5 * meso.semi_axes[:, 1])
    e1 = meso.axes[sel, 0, :]
    if len(e1) < 20:
        return float("nan"), len(e1)
    return float(1.5 * (np.linalg.eigvalsh(e1.T @ e1 / len(e1)).max() - 1.0 / 3.0)), len(e1)


def orientation_study(seeds, edge):
    """The needle/plate mix for seeds 1..``seeds``: the interior long-axis KS p-values (how many below 0.05 of all)
    and the needles' order parameter, against independent uniform directions of the same number."""
    import numpy as np
    print(f"== orientations, needles/plates {edge:g} mm, seeds 1-{seeds}", flush=True)
    ps, S, n = [], [], 0
    for seed in range(1, seeds + 1):
        mix = needle_plate(edge, 0.45, seed=seed)
        res = packer.pack(mix)
        ks, _ = uniformity(res.meso, mix.dmax)
        s, n = order_parameter(res.meso, mix.dmax)
        ps += ks
        S.append(s)
        print(f"  seed {seed:>3}: KS p = {', '.join(f'{p:.3f}' for p in ks)}; needle order S = {s:.4f} (n = {n})",
              flush=True)
    rng = np.random.default_rng(0)
    ref = []
    for _ in range(400):
        v = rng.standard_normal((n, 3))
        v /= np.linalg.norm(v, axis=1)[:, None]
        ref.append(1.5 * (np.linalg.eigvalsh(v.T @ v / n).max() - 1.0 / 3.0))
    print(f"  KS p below 0.05: {sum(p < 0.05 for p in ps)} of {len(ps)}; S mean {np.mean(S):.4f} "
          f"(independent uniform directions, n = {n}: mean {np.mean(ref):.4f}, 95 % {np.quantile(ref, 0.95):.4f}; "
          f"{sum(x > np.quantile(ref, 0.95) for x in S)} of {len(S)} seeds above it)", flush=True)


def fmt(tag, s):
    return (f"  {tag:<7} n={s['n']:>6}/{s['N']:<6} phi={s['phi']:.4f} (take-and-place {s['tp']:.4f}) "
            f"{'reached' if s['ok'] else 'NOT reached'} | {s['t']:7.1f} s wall, {s['cpu']:7.1f} s cpu"
            f"{' (CAPPED by max_time)' if s['capped'] else ''} | sweeps {s['sweeps']} | "
            f"check: {s['over']} overlaps/gap, "
            f"{s['walls']} walls ({s['tested']} pairs) | grading err max {s['grading']:.3f} pp")


def case(name, mix, legacy, cap, skip_legacy, repeat=1):
    print(f"== {name}", flush=True)
    new, t, c = run(packer.pack, mix)
    s_new = summary(new, t, c)
    print(fmt("new", s_new), flush=True)
    if repeat > 1:
        cpu = [c] + [run(packer.pack, mix)[2] for _ in range(repeat - 1)]
        print(f"          new, {repeat} runs: CPU min {min(cpu):.2f} s, median {sorted(cpu)[len(cpu) // 2]:.2f} s "
              f"({', '.join(f'{x:.2f}' for x in cpu)})", flush=True)
    ks, fr = uniformity(new.meso, mix.dmax)
    if ks:
        print(f"          interior (> Dmax from walls): long-axis KS p = {', '.join(f'{p:.3f}' for p in ks)}; "
              + (f"local fraction of 8 sub-cubes {min(fr):.3f}..{max(fr):.3f} (mean {sum(fr) / len(fr):.3f})"
                 if fr else ""), flush=True)
    if legacy is None or skip_legacy:
        return s_new, None
    old, t, c = run(lambda m: ref_pack(legacy, m, cap), mix)
    s_old = summary(old, t, c)
    print(fmt("ref", s_old), flush=True)
    bound = ">=" if (s_old["capped"] or not s_old["ok"]) else ""
    print(f"  ratio reference ({legacy.label}) / new: {bound}{s_old['t'] / s_new['t']:.1f}x wall, "
          f"{bound}{s_old['cpu'] / s_new['cpu']:.1f}x cpu"
          + ("" if s_old["ok"] else " (the reference did not reach the target)"), flush=True)
    return s_new, s_old


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="scaled-down boxes (about 1/5 of the inclusions)")
    ap.add_argument("--legacy-cap", type=float, default=600.0, help="max_time for the reference packer (s)")
    ap.add_argument("--skip-legacy", action="store_true", help="no reference run")
    ap.add_argument("--reference", default=REFERENCE,
                    help=f"the commit whose whole core is 'today's packer' (default {REFERENCE}, the last commit "
                         "before the growth compaction)")
    ap.add_argument("--reference-packer-only", action="store_true",
                    help="the previous reference: only the commit's packer.py, next to the current core modules")
    ap.add_argument("--cases", nargs="*", default=None, choices=sorted(CASES),
                    help="run only these cases (default: all)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run the current packer this many times per case and print its min and median CPU time")
    ap.add_argument("--orientation", type=int, default=0, metavar="SEEDS",
                    help="orientation statistics of the needle/plate mix over seeds 1..SEEDS (KS, order parameter)")
    ap.add_argument("--highest", action="store_true", help="also the highest fraction search (Fuller 2:1.5:1)")
    ap.add_argument("--scaling", type=float, nargs="*", default=None,
                    help="cube edges (mm) for the time-per-inclusion run, e.g. 20 40 80 160 "
                         "(spheres; x1.25 ellipsoids)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # L/E above 3 warns (needles, plates): expected here
    legacy = None
    if not args.skip_legacy:
        load = reference_packer_only if args.reference_packer_only else reference_core
        legacy = load(args.reference)
    q = args.quick
    e1, e2 = (60.0, 90.0) if q else (100.0, 150.0)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start (shared: ratios, not "
          f"seconds); reference: {legacy.label if legacy else 'none'}", flush=True)

    def run_case(key):
        return args.cases is None or key in args.cases

    if run_case("needle"):
        case(f"needles 3:1:1 + plates 3:3:1, 5-20 mm, {e1:g} mm cube, 0.45", needle_plate(e1, 0.45), legacy,
             args.legacy_cap, args.skip_legacy, args.repeat)
    if run_case("fuller"):
        case(f"Fuller 5-20 mm 2:1.5:1, {e1:g} mm cube, 0.60", fuller(e1, 0.60), legacy, args.legacy_cap,
             args.skip_legacy, args.repeat)
    if run_case("bolomey"):
        case(f"Bolomey A=10 4-31.5 mm mixed shapes, {e2:g} mm cube, 0.45", bolomey(e2, 0.45), legacy,
             args.legacy_cap, args.skip_legacy, args.repeat)
    if not q and run_case("needle4"):
        case(f"needles 4:1:1 + plates 3:3:1, 5-20 mm, {e1:g} mm cube, 0.45", needle_plate(e1, 0.45, needle=4.0),
             legacy, args.legacy_cap, args.skip_legacy, args.repeat)
    if args.highest:
        for phi in (0.62, 0.64, 0.65, 0.66, 0.67, 0.68, 0.70):
            s, _ = case(f"Fuller 5-20 mm 2:1.5:1, {e1:g} mm cube, {phi}", fuller(e1, phi), legacy, args.legacy_cap,
                        True)
            if not s["ok"]:
                break
    if args.orientation:
        orientation_study(args.orientation, e1)
    if args.scaling:
        scaling(args.scaling)
    print(f"load average at the end {os.getloadavg()[0]:.2f} (1 min), {os.getloadavg()[1]:.2f} (5 min)", flush=True)


def scaling(edges):
    """Time per inclusion and peak memory, each size in a fresh process: Fuller 1-16 mm spheres at 0.40 and
    Fuller 5-20 mm ellipsoids 2:1.5:1 at 0.60 (the compaction's share)."""
    code = ("import sys, time, resource, warnings; warnings.simplefilter('ignore'); sys.path[:0] = [{root!r}, {b!r}]\n"
            "from compaction_mixes import spheres, fuller\nfrom freecad.mesopack.core import pack\n"
            "from freecad.mesopack.core.verify import check_mesostructure\n"
            "mix = {fn}({edge}, {phi}); t, c = time.perf_counter(), time.process_time(); res = pack(mix)\n"
            "t, c = time.perf_counter() - t, time.process_time() - c\n"
            "chk = check_mesostructure(res.meso); st = res.stats\n"
            "print(f\"  {label} {edge:>5} mm n={{st['n_placed']:>8}}/{{st['n_target']:<8}} \"\n"
            "      f\"phi={{st['achieved_fraction']:.4f}} \"\n"
            "      f\"{{t:8.1f}} s wall {{c:7.1f}} s cpu  {{1e6 * t / st['n_placed']:7.1f}} us/inclusion wall \"\n"
            "      f\"{{1e6 * c / st['n_placed']:7.1f}} cpu  \"\n"
            "      f\"compaction {{st['timings']['compaction']:.1f}} s wall  \"\n"
            "      f\"peak RSS {{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}} MB  \"\n"
            "      f\"check: {{len(chk['pairs'])}} overlaps/gap, {{len(chk['walls'])}} walls\", flush=True)\n")
    bdir = os.path.dirname(os.path.abspath(__file__))
    print("== scaling (each size in its own process)", flush=True)
    for fn, phi, label, mult in (("spheres", 0.40, "spheres 1-16 mm 0.40    ", 1.0),
                                 ("fuller", 0.60, "ellipsoids 5-20 mm 0.60 ", 1.25)):
        for edge in edges:
            src = code.format(root=ROOT, b=bdir, fn=fn, edge=edge * mult, phi=phi, label=label)
            subprocess.run([sys.executable, "-c", src], check=False)


if __name__ == "__main__":
    main()
