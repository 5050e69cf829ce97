"""core.locate: the inclusion a point lies in, against all pairs by brute force (with periodic images) and
against the class volumes by Monte Carlo."""

import numpy as np
import pytest

from freecad.mesopack.core import mix_from_dict, pack
from freecad.mesopack.core.locate import locate

from test_grading_mix import base_mix


def brute(meso, x):
    """Least normalised radius over every inclusion (and, periodic, its 27 images)."""
    d = x[:, None, :] - meso.centers[None]
    if meso.boundary == "periodic":
        d -= meso.size * np.round(d / meso.size)
    y = np.einsum("nkj,mnj->mnk", meso.axes, d) / meso.semi_axes[None]
    r = np.sqrt((y ** 2).sum(-1))
    return r.argmin(1), r.min(1)


@pytest.fixture(scope="module", params=["inside", "periodic"])
def meso(request):
    d = base_mix(specimen__boundary=request.param, packing__volume_fraction=0.35)
    m = pack(mix_from_dict(d), seed=3).meso
    assert len(m) > 50 and len(m.classes()) >= 2
    return m


@pytest.mark.parametrize("k", [16, 1])
def test_matches_brute_force_inside_inclusions(meso, k):
    """Every point inside an inclusion gets that inclusion (k=1 forces the all-candidates fallback)."""
    rng = np.random.default_rng(1)
    x = meso.origin + rng.random((5000, 3)) * meso.size
    if meso.boundary == "periodic":  # points outside the box too: they belong to the wrapped images
        x = x + rng.integers(-1, 2, (len(x), 3)) * meso.size
    idx, rho = locate(meso, x, k=k)
    bi, br = brute(meso, x)
    inside = br < 1
    assert inside.sum() > 0.2 * len(x)
    np.testing.assert_array_equal(idx[inside], bi[inside])
    np.testing.assert_allclose(rho[inside], br[inside], rtol=1e-12)
    # outside every inclusion: never reported inside
    assert np.all(rho[~inside] >= 1)


def test_class_volumes_by_monte_carlo(meso):
    """The fraction of random points located inside each class matches the class's exact volume share (within
    5 standard errors), also for the periodic structure, whose inclusions cross the faces."""
    rng = np.random.default_rng(2)
    n = 200_000
    x = meso.origin + rng.random((n, 3)) * meso.size
    idx, rho = locate(meso, x)
    inside = rho < 1
    vol = meso.volumes()
    box = meso.box_volume()
    for c in meso.classes():
        p = float(vol[meso.sieve == c].sum() / box)
        got = float(np.mean(inside & (meso.sieve[np.maximum(idx, 0)] == c)))
        assert abs(got - p) < 5 * np.sqrt(p * (1 - p) / n) + 1e-12, (c, got, p)


def test_empty(meso):
    idx, rho = locate(meso, np.zeros((0, 3)))
    assert idx.shape == (0,) and rho.shape == (0,)
