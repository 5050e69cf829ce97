"""Command line: ``python3 -m freecad.mesopack pack|report|check ...`` (plain Python, no FreeCAD needed).

Exit codes: 0 done; 2 bad input (mix, file, arguments: one line on stderr, no output file);
3 ``--strict`` and the target fraction was not reached (no output file).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

EXIT_INPUT = 2
EXIT_SHORT = 3


class _Bar:
    """A one-line progress bar on a terminal (stderr); silent when stderr is not a terminal."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.last = 0.0

    def __call__(self, done, msg):
        if not self.tty:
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
    return p


def main(argv=None):
    args = _parser().parse_args(argv)
    if args.cmd == "pack":
        return _pack(args)
    if args.cmd == "report":
        return _report(args)
    return _check(args)


def _pack(args):
    from .core import MixError, load_mix, pack
    from .core.report import summary

    out_dir = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(out_dir):
        return _fail(f"output folder does not exist: {out_dir}")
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
    res.meso.save(args.output)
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
