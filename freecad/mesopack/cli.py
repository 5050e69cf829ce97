"""Command line: ``python3 -m freecad.mesopack pack|report|check|study ...`` (plain Python, no FreeCAD needed;
``study`` starts ``freecadcmd`` processes on Dask, see :mod:`freecad.mesopack.study`).

Exit codes: 0 done; 2 bad input (mix, file, arguments, output path, Dask missing: one line on stderr, no output
file); 3 ``--strict`` and the target fraction was not reached (no output file); ``check``: 1 when it found overlaps,
gap violations or inclusions against the walls; ``study``: 1 when some tasks failed (the results file is written,
failed tasks with their error); 130 interrupted (Ctrl-C, SIGINT) and 143 terminated (SIGTERM): one line, the old
output file is left as it was and no temporary file is left behind.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

EXIT_INPUT = 2
EXIT_SHORT = 3
EXIT_INT = 130
EXIT_TERM = 143


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that files being written are cleaned up (as for Ctrl-C)."""


class _Bar:
    """A one-line progress bar on a terminal (stderr); in a log (stderr not a terminal) one line per stage and
    at most one every 5 s (:class:`.core.progress.ProgressLog`)."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.last = 0.0
        self.log = None
        if not self.tty:
            from .core.progress import ProgressLog
            self.log = ProgressLog(lambda line: print(f"mesopack: {line}", file=self.stream, flush=True))

    def __call__(self, done, msg):
        if not self.tty:
            self.log(done, msg)
            return
        now = time.monotonic()
        if now - self.last < 0.1 and done < 1.0:
            return
        self.last = now
        width = 30
        k = int(round(done * width))
        self.stream.write(f"\r[{'#' * k}{'.' * (width - k)}] {100 * done:5.1f}%  {msg[:60]:<60}")
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _fail(msg, code=EXIT_INPUT):
    print(f"mesopack: error: {msg}", file=sys.stderr)
    return code


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as for any other bad input
        self.exit(EXIT_INPUT, f"mesopack: error: {message} (see --help)\n")


def _parser():
    p = _Parser(prog="python3 -m freecad.mesopack",
                description="MesoPack: dense, exact, non-overlapping packings of ellipsoidal inclusions.")
    sub = p.add_subparsers(dest="cmd", required=True)
    pk = sub.add_parser("pack", help="pack a mix file into a mesostructure file")
    pk.add_argument("mix", help="mix file (TOML)")
    pk.add_argument("-o", "--output", required=True, help="mesostructure file to write (JSON)")
    pk.add_argument("--seed", type=int, help="random seed (overrides the mix)")
    pk.add_argument("--fraction", type=float, help="target volume fraction (overrides the mix)")
    pk.add_argument("--strict", action="store_true", help="fail (exit 3, no file) when the target is not reached")
    pk.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    rp = sub.add_parser("report", help="numbers and grading plot of a mesostructure file")
    rp.add_argument("meso", help="mesostructure file (JSON)")
    rp.add_argument("--plot", help="write the grading curve against the target (PNG, SVG or PDF)")
    ck = sub.add_parser("check", help="independent check of a mesostructure file: overlaps, gap, walls")
    ck.add_argument("meso", help="mesostructure file (JSON)")
    _study_parser(sub)
    return p


def _study_parser(sub):
    from .study import BCS, MESH_SIZES
    st = sub.add_parser("study", help="an ensemble (sizes x fractions x seeds) of FreeCAD runs on Dask: "
                                      "E and nu per run, mean and scatter per group")
    st.add_argument("mix", help="mix file (TOML)")
    st.add_argument("-o", "--output", required=True, help="study file to write (JSON: results and table)")
    st.add_argument("--sizes", type=float, nargs="+", metavar="L", help="cube edges in mm (default: the mix's box)")
    st.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], metavar="N", help="seeds (default 1 2 3)")
    st.add_argument("--fractions", type=float, nargs="+", metavar="PHI", help="target fractions (default: the mix's)")
    st.add_argument("--bc", nargs="+", default=["kubc"], choices=BCS, help="boundary conditions (default kubc)")
    st.add_argument("--mesh", default="coarse", choices=MESH_SIZES, help="mesh-size setting (default coarse)")
    st.add_argument("--order", choices=("1st", "2nd"), help="element order (default: the setting's, 2nd)")
    st.add_argument("--cl", type=float, metavar="MM", help="maximum element size in mm")
    st.add_argument("--mortar", type=float, nargs=2, metavar=("E", "NU"), help="mortar E (MPa) and nu")
    st.add_argument("--aggregate", type=float, nargs=2, metavar=("E", "NU"), help="aggregate E (MPa) and nu")
    st.add_argument("--scheduler", metavar="ADDR", help="a running Dask scheduler (default: a LocalCluster)")
    st.add_argument("--workers", type=int, metavar="N", help="LocalCluster workers (default: one per core)")
    st.add_argument("--out-dir", help="task folders (default: OUTPUT without .json, plus _tasks)")
    st.add_argument("--timeout", type=float, default=3600.0, metavar="S", help="seconds per task (default 3600)")
    st.add_argument("--by", nargs="+", default=["size"], choices=("size", "fraction", "seed"),
                    help="group the table by (default size)")
    st.add_argument("--loose", action="store_true", help="accept packings short of the target fraction")
    st.add_argument("--keep-files", action="store_true", help="keep CalculiX's and Gmsh's files")
    st.add_argument("-q", "--quiet", action="store_true", help="no line per finished task")


def main(argv=None):
    import signal

    old = None
    try:
        old = signal.signal(signal.SIGTERM, _on_term)
    except (ValueError, OSError):  # not the main thread: leave the signal alone
        pass
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print(f"\nmesopack: interrupted{_NOTHING[0]}", file=sys.stderr)
        return EXIT_INT
    except _Terminated:
        print(f"mesopack: terminated{_NOTHING[0]}", file=sys.stderr)
        return EXIT_TERM
    except RecursionError:
        return _fail("input nested too deeply")
    except MemoryError:
        return _fail("out of memory; nothing written")
    finally:
        if old is not None:
            try:
                signal.signal(signal.SIGTERM, old)
            except (ValueError, OSError):
                pass


def _on_term(signum, frame):
    raise _Terminated()


_NOTHING = [""]


def _main(argv=None):
    args = _parser().parse_args(argv)
    _NOTHING[0] = "" if args.cmd == "study" else "; nothing written"
    if args.cmd == "pack":
        return _pack(args)
    if args.cmd == "report":
        return _report(args)
    if args.cmd == "study":
        return _study(args)
    return _check(args)


def _study(args):
    from . import study
    from .core import MixError

    out_dir = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(out_dir):
        return _fail(f"output folder does not exist: {out_dir}")
    if args.workers is not None and args.workers < 1:
        return _fail(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        return _fail("--workers is for the LocalCluster; a scheduler's cluster has its own workers")
    mats = {k: {"E": v[0], "nu": v[1]} for k, v in (("mortar", args.mortar), ("aggregate", args.aggregate)) if v}
    try:
        tasks = study.tasks(args.mix, sizes=args.sizes, seeds=args.seeds, fractions=args.fractions, bc=args.bc,
                            mesh=args.mesh, order=args.order, characteristic_length=args.cl,
                            materials=mats or None, strict=not args.loose)
        study._distributed()  # Dask missing: a one-line error before anything runs
    except (MixError, study.StudyError) as e:
        return _fail(str(e))
    task_dir = args.out_dir or os.path.splitext(os.path.abspath(args.output))[0] + "_tasks"
    n = len(tasks)
    where = args.scheduler or f"a LocalCluster of {args.workers or os.cpu_count()} workers"
    if not args.quiet:
        print(f"{n} tasks on {where}; task folders in {task_dir}", flush=True)
    done = [0]

    def progress(f, msg):
        done[0] += 1
        if not args.quiet:
            print(f"[{done[0]}/{n}] {msg}", flush=True)
    t = time.perf_counter()
    try:
        results = study.run(tasks, scheduler=args.scheduler, n_workers=args.workers, out_dir=task_dir,
                            timeout=args.timeout, progress=progress, keep_files=args.keep_files)
    except study.StudyError as e:
        return _fail(str(e))
    elapsed = time.perf_counter() - t
    study.save(args.output, results, by=args.by)
    print(study.format_table(study.table(results, by=args.by), by=args.by))
    failed = [r for r in results if not r.get("ok")]
    for r in failed:
        print(f"FAILED {r['id']}: {r.get('error')}", file=sys.stderr)
    print(f"time: {elapsed:.1f} s; {n - len(failed)} of {n} tasks done")
    print(f"written: {args.output}")
    return 1 if failed else 0


def _check_output(out, inputs=()):
    """None when ``out`` can be written (as a regular file, by rename into its folder), else the one-line reason."""
    if not out or not out.strip():
        return "the output path is empty"
    real = os.path.realpath(out)
    if os.path.isdir(real):
        return f"the output path is a folder: {out}"
    if (os.path.exists(real) and not os.path.isfile(real)) or \
            any(os.path.abspath(out).startswith(d) for d in ("/dev/", "/proc/")):
        return f"the output path is not a regular file: {out} (write to a file)"
    for inp in inputs:
        if os.path.exists(inp) and os.path.exists(real) and os.path.samefile(inp, real):
            return f"the output path is the input file: {out}"
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        return f"output folder does not exist: {folder}"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"output folder is not writable: {folder}"
    return None


def _pack(args):
    from .core import MixError, load_mix, pack
    from .core.report import summary

    why = _check_output(args.output, [args.mix])
    if why:
        return _fail(why)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            mix = load_mix(args.mix)
            if args.fraction is not None and not (0 < args.fraction):
                raise MixError(f"--fraction must be positive, got {args.fraction:g}")
            bar = _Bar() if not args.quiet else None
            t = time.perf_counter()
            try:
                res = pack(mix, seed=args.seed, fraction=args.fraction, progress=bar)
            finally:
                if bar:
                    bar.close()
            elapsed = time.perf_counter() - t
        except MixError as e:
            return _fail(str(e))
    for w in caught:
        print(f"mesopack: warning: {w.message}", file=sys.stderr)
    st = res.stats
    if args.strict and not res.ok:
        return _fail(f"target fraction {st['target_fraction']:.4f} not reached: {st['achieved_fraction']:.4f} "
                     f"(short by {st['shortfall']:.4f}); nothing written", EXIT_SHORT)
    why = _check_output(args.output, [args.mix])  # again: the packing may have taken a while
    if why:
        return _fail(why + "; nothing written")
    try:
        res.meso.save(os.path.realpath(args.output))
    except OSError as e:
        return _fail(f"cannot write {args.output}: {e.strerror or e}; nothing written")
    for line in summary(res.meso, st):
        print(line)
    print(f"take-and-place alone: {st['take_and_place_fraction']:.4f}; "
          f"{st['counters']['trials']} trials, dislocation {st['counters']['dislocation_ok']}/"
          f"{st['counters']['dislocation_tries']} ok, {st['counters']['compaction_steps']} compaction steps")
    for line in st["log"]:
        print(f"  {line}")
    print(f"time: {elapsed:.2f} s (seed {st['seed']})")
    if not res.ok:
        print(f"WARNING: target fraction {st['target_fraction']:.4f} not reached: {st['achieved_fraction']:.4f}, "
              f"short by {st['shortfall']:.4f} ({st['n_target'] - st['n_placed']} inclusions not placed); "
              "the packing written holds what was placed", file=sys.stderr)
    print(f"written: {args.output}")
    return 0


def _load(path):
    from .core import MesostructureError, load_mesostructure

    try:
        return load_mesostructure(path), None
    except MesostructureError as e:
        return None, _fail(str(e))


def _report(args):
    from .core.report import plot_grading, summary

    meso, err = _load(args.meso)
    if err is not None:
        return err
    for line in summary(meso, meso.extra.get("stats")):
        print(line)
    if args.plot:
        try:
            plot_grading(meso, args.plot)
        except (OSError, ValueError) as e:
            return _fail(f"cannot write the plot {args.plot}: {e}")
        print(f"plot written: {args.plot}")
    return 0


def _check(args):
    from .core.verify import check_mesostructure

    meso, err = _load(args.meso)
    if err is not None:
        return err
    res = check_mesostructure(meso)
    print(f"{len(meso)} inclusions, {res['pairs_tested']} close pairs tested exactly: "
          f"{len(res['pairs'])} closer than the gap {meso.min_gap:g} mm, {len(res['walls'])} against the walls")
    return 0 if len(res["pairs"]) == 0 and len(res["walls"]) == 0 else 1
