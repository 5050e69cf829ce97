"""Throughput of the exact ellipsoid overlap kernel (pairs per second).

Random *near* pairs, as the packer sees them after its neighbour search: uniform random orientations,
aspect ratios up to 3, size ratios up to 10, centre distances 0.8-1.25 times the touching distance along a
random direction. Run from the repository root:

    python3 bench/bench_overlap.py [--n 100000] [--repeat 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

try:
    from freecad.mesopack.core.overlap import contact_function, overlap_kernel, separation, shape_matrices
except ImportError:  # run as a script from a checkout
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from freecad.mesopack.core.overlap import contact_function, overlap_kernel, separation, shape_matrices


def random_rotations(rng, n):
    """Uniform over SO(3) (normalised Gaussian quaternions); rows are the principal directions."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1),
    ], 1)


def near_pairs(n, seed=0, aspect=3.0, size_ratio=10.0, spread=(0.8, 1.25)):
    rng = np.random.default_rng(seed)
    size1 = np.exp(rng.uniform(0, np.log(size_ratio), n))   # semi-axis scale in mm: 1 .. 10
    size2 = np.exp(rng.uniform(0, np.log(size_ratio), n))
    ls = []
    for size in (size1, size2):
        l = size[:, None] * np.stack([np.ones(n), rng.uniform(1 / aspect, 1, n), rng.uniform(1 / aspect, 1, n)], 1)
        ls.append(rng.permuted(l, axis=1))
    l1, l2 = ls
    Q1 = shape_matrices(random_rotations(rng, n), l1)
    Q2 = shape_matrices(random_rotations(rng, n), l2)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    F, _ = contact_function(d, Q1, Q2)
    r = d * (rng.uniform(*spread, n) / np.sqrt(F))[:, None]
    return r, Q1, Q2, l1, l2


def best_time(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n = args.n
    r, Q1, Q2, l1, l2 = near_pairs(n, args.seed)
    print(f"numpy {np.__version__}; {n} random near pairs (aspect <= 3, size ratio <= 10, "
          f"semi-axes 0.33-10 mm, centre distance 0.8-1.25 x touching); best of {args.repeat}")
    overlap_kernel(r[:1000], Q1[:1000], Q2[:1000], l1[:1000], l2[:1000], 0.1)   # warm-up
    t, _ = best_time(lambda: contact_function(r, Q1, Q2), args.repeat)
    print(f"  contact_function           {n / t:12,.0f} pairs/s  ({t * 1e3:7.1f} ms)")
    t, (dist, _) = best_time(lambda: separation(r, Q1, Q2), args.repeat)
    print(f"  separation                 {n / t:12,.0f} pairs/s  ({t * 1e3:7.1f} ms)")
    for gap in (0.0, 0.1, 0.5, 1.0):
        t, out = best_time(lambda gap=gap: overlap_kernel(r, Q1, Q2, l1, l2, gap), args.repeat)
        print(f"  overlap_kernel gap={gap:<4g} mm {n / t:12,.0f} pairs/s  ({t * 1e3:7.1f} ms)  "
              f"overlapping {out.mean():6.1%}")
        if gap > 0 and not np.array_equal(out, dist < gap):
            raise SystemExit("overlap_kernel disagrees with separation")


if __name__ == "__main__":
    main()
