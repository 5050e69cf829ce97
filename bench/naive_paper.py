"""A straightforward implementation of the paper's take-and-place, for comparison only.

Largest first; for each inclusion up to N_max trials, each with a random centre (inside the box, exact extents)
and a uniformly random orientation, checked against ALL inclusions placed so far (no spatial index: one
vectorised exact test over every placed inclusion per trial). No dislocation, no compaction.
"""

import time

import numpy as np

from freecad.mesopack.core.overlap import overlap_kernel
from freecad.mesopack.core.packer import population
from freecad.mesopack.core.rotations import box_extents, random_axes, shape_matrices


def naive_pack(mix, seed=1, time_limit=None):
    rng = np.random.default_rng(seed)
    sieve, semi, _ = population(mix)
    n = len(sieve)
    C = np.zeros((n, 3))
    Q = np.zeros((n, 3, 3))
    L = np.zeros((n, 3))
    k = 0
    vol = 0.0
    t0 = time.perf_counter()
    for i in range(n):
        if time_limit and time.perf_counter() - t0 > time_limit:
            break
        for _ in range(mix.n_max):
            r = random_axes(rng, 1)
            q = shape_matrices(r, semi[i:i + 1])
            ext = box_extents(q)[0]
            lo = mix.origin + mix.wall_gap + ext
            hi = mix.origin + mix.size - mix.wall_gap - ext
            c = lo + rng.random(3) * (hi - lo)
            if k:
                hit = overlap_kernel(C[:k] - c, q, Q[:k], semi[i:i + 1], L[:k], mix.min_gap)
                if np.any(hit):
                    continue
            C[k], Q[k], L[k] = c, q[0], semi[i]
            k += 1
            vol += 4.0 / 3.0 * np.pi * np.prod(semi[i])
            break
    return {"placed": k, "n": n, "fraction": vol / mix.box_volume, "time": time.perf_counter() - t0,
            "complete": i == n - 1}
