"""Test mesostructures built directly (non-overlapping by construction): ellipsoids on a jittered lattice."""

import glob
import os

import numpy as np

from freecad.mesopack.core.mesostructure import Mesostructure

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w, x, y, z = q.T
    r = np.empty((n, 3, 3))
    r[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1)
    r[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1)
    r[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)
    return r


def lattice(n=3, size=100.0, boundary="inside", seed=1, fill=0.8, origin=(0.0, 0.0, 0.0), shift=0.0,
            distinct=None):
    """n^3 ellipsoids, one per lattice cell; each fits in a sphere of radius fill * h / 2 (h = size / n),
    so they never overlap and (for ``inside``) never touch the box. ``shift`` moves every centre by
    shift * h along (1, 1, 1) (with ``periodic`` this makes inclusions cross the box faces). ``distinct``:
    draw the semi-axes from that many prototypes only (as a real packing has a few shapes per class)."""
    rng = np.random.default_rng(seed)
    h = size / n
    idx = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 3)
    m = len(idx)
    r_max = 0.5 * fill * h
    a = rng.uniform(0.6, 1.0, m) * r_max
    b = a * rng.uniform(0.6, 1.0, m)
    c = b * rng.uniform(0.5, 1.0, m)
    semi = np.stack([a, b, c], 1)
    if distinct:
        semi = semi[rng.integers(0, distinct, m) % m]
        a = semi[:, 0]
    jitter = rng.uniform(-1, 1, (m, 3)) * (0.5 * h - a[:, None]) * 0.9
    centers = np.asarray(origin) + (idx + 0.5) * h + jitter + shift * h
    if boundary == "periodic":
        centers = np.asarray(origin) + np.mod(centers - np.asarray(origin), size)
    sieve = np.round(2 * a)
    sieve = np.where(sieve < 1, 1.0, sieve)
    lo, hi = float(sieve.min()), float(sieve.max()) + 1.0
    phi = float((4.0 / 3.0 * np.pi * semi.prod(axis=1)).sum() / size ** 3)
    target = {"volume_fraction": phi, "size_range": [lo, hi], "grading": [[lo, 0.0], [hi, 100.0]],
              "interpolation": "linear"}
    meso = Mesostructure(origin, [size] * 3, boundary, 0.0, 0.0, target, sieve, centers, semi,
                         _rotations(rng, m))
    return meso.validate()


def corner_plate(size=20.0, d=2.0, semi=(4.0, 4.0, 1.5)):
    """A periodic box with one flat ellipsoid across the corner at the origin, its short axis along the box
    diagonal, its centre at distance ``d`` from the corner: it cuts the tip of the corner off the rest of the
    matrix (as a packed ellipsoid that wraps around a box corner does). Returns (meso, centre, axes, semi-axes)."""
    n = np.ones(3) / np.sqrt(3.0)
    u = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
    axes = np.array([u, np.cross(n, u), n])  # rows: long, middle, short axis
    target = {"volume_fraction": 0.04, "size_range": [8.0, 9.0], "grading": [[8.0, 0.0], [9.0, 100.0]],
              "interpolation": "linear"}
    meso = Mesostructure((0.0, 0.0, 0.0), [size] * 3, "periodic", 0.0, 0.0, target, np.array([8.0]),
                         np.array([d * n]), np.array([semi]), axes[None])
    return meso.validate(), d * n, axes, np.array(semi)


def installed():
    """True when this checkout is linked into a FreeCAD Mod folder (needed to reopen saved documents)."""
    for d in (os.path.expanduser("~/.local/share/FreeCAD/Mod"), os.path.expanduser("~/.FreeCAD/Mod")):
        for p in glob.glob(os.path.join(d, "*")):
            try:
                if os.path.realpath(p) == os.path.realpath(ROOT):
                    return True
            except OSError:
                pass
    return False
