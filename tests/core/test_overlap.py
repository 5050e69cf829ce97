"""Tests of the exact ellipsoid overlap / distance kernels (freecad.mesopack.core.overlap).

Independent references used here: analytic spheres, the supporting-plane argument for ellipsoids aligned on a
shared principal axis, a constrained minimisation of |x - y|^2 (scipy SLSQP, x in E1, y in E2), an
eigendecomposition + brentq implementation of the contact function, surface-point certificates of
touching, and Monte Carlo point sampling.
"""

import numpy as np
from scipy.spatial.transform import Rotation
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.optimize import brentq, minimize

from freecad.mesopack.core.overlap import (
    contact_function,
    contact_normal,
    ellipsoids_overlap,
    overlap_kernel,
    separation,
    shape_matrices,
)

EPS_REL = 1e-6  # "just inside / just outside" factor for the decisions


# --------------------------------------------------------------------------- helpers
def random_rotations(rng, n):
    """Uniform over SO(3), from scipy's own sampler (independent of the packer's ``rotations.random_axes``, which
    test_packer checks against the Haar measure). Rows of each matrix are the principal axes."""
    return Rotation.random(n, random_state=rng).as_matrix()


def random_semi_axes(rng, n, aspect, size):
    """Semi-axes with largest = size, the others in [size / aspect, size], in random order."""
    size = np.broadcast_to(np.asarray(size, dtype=float), (n,))
    l = size[:, None] * np.stack([np.ones(n), rng.uniform(1 / aspect, 1, n), rng.uniform(1 / aspect, 1, n)], 1)
    return rng.permuted(l, axis=1)


def random_pairs(rng, n, aspect=3.0, size_ratio=10.0):
    R1, R2 = random_rotations(rng, n), random_rotations(rng, n)
    s1 = np.exp(rng.uniform(0, np.log(size_ratio), n))
    s2 = np.ones(n)
    swap = rng.random(n) < 0.5
    s1[swap], s2[swap] = s2[swap], s1[swap]
    l1 = random_semi_axes(rng, n, aspect, s1)
    l2 = random_semi_axes(rng, n, aspect, s2)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return R1, l1, R2, l2, d


def inside(points, c, R, l):
    """(m, k) bool: points (m, k, 3) strictly inside the ellipsoids (m,) -- computed from R and l, not Q."""
    y = np.einsum("mij,mkj->mki", R, points - c[:, None, :]) / l[:, None, :]
    return np.einsum("mki,mki->mk", y, y) < 1.0


def sample_in(rng, c, R, l, k):
    """k uniform points in each ellipsoid: (m, k, 3)."""
    m = len(c)
    g = rng.normal(size=(m, k, 3))
    g *= (rng.random((m, k, 1)) ** (1 / 3)) / np.linalg.norm(g, axis=2, keepdims=True)
    return c[:, None, :] + np.einsum("mji,mkj->mki", R, g * l[:, None, :])


def slsqp_distance(c1, R1, l1, c2, R2, l2):
    """Independent distance: min |x - y|^2, x = c1 + R1^T diag(l1) p, y = c2 + R2^T diag(l2) q, |p|, |q| <= 1."""
    A1 = R1.T * l1
    A2 = R2.T * l2

    def fun(z):
        d = c2 + A2 @ z[3:] - c1 - A1 @ z[:3]
        return d @ d, np.concatenate([-2 * A1.T @ d, 2 * A2.T @ d])

    cons = [{"type": "ineq", "fun": lambda z: 1 - z[:3] @ z[:3], "jac": lambda z: np.r_[-2 * z[:3], 0, 0, 0]},
            {"type": "ineq", "fun": lambda z: 1 - z[3:] @ z[3:], "jac": lambda z: np.r_[0, 0, 0, -2 * z[3:]]}]
    r = c2 - c1
    p = (R1 @ r) / l1
    q = -(R2 @ r) / l2
    z0 = np.r_[0.9 * p / np.linalg.norm(p), 0.9 * q / np.linalg.norm(q)]
    res = minimize(fun, z0, jac=True, method="SLSQP", constraints=cons,
                   options={"ftol": 1e-16, "maxiter": 1000})
    z = res.x
    assert z[:3] @ z[:3] <= 1 + 1e-9 and z[3:] @ z[3:] <= 1 + 1e-9
    return np.sqrt(res.fun), c1 + A1 @ z[:3], c2 + A2 @ z[3:]


def reference_contact(r, Q1, Q2):
    """Independent PW contact function: Cholesky + eigh simultaneous diagonalisation, brentq on F'."""
    L = np.linalg.cholesky(Q1)
    Li = np.linalg.inv(L)
    mu, V = np.linalg.eigh(Li @ Q2 @ Li.T)
    w = (V.T @ Li @ r) ** 2

    def dF(t):  # noqa: N802 - the symbols of the texts
        return np.sum(w * ((1 - t) ** 2 - t * t * mu) / (1 - t + t * mu) ** 2)

    t = brentq(dF, 0.0, 1.0, xtol=1e-15, rtol=1e-15)
    return t * (1 - t) * np.sum(w / (1 - t + t * mu)), t


def touching_scale(r, Q1, Q2):
    F, lam = contact_function(r, Q1, Q2)
    return 1.0 / np.sqrt(F), lam


def rotate_pair_batch(G, R, r):
    """Rotate whole configurations by G (n, 3, 3): principal directions (rows) and centre differences."""
    return R @ np.swapaxes(G, 1, 2), np.einsum("nij,nj->ni", G, r)


# --------------------------------------------------------------------------- basics
def test_shape_matrices():
    rng = np.random.default_rng(1)
    R = random_rotations(rng, 50)
    l = random_semi_axes(rng, 50, 4, 2.0)
    Q = shape_matrices(R, l)
    assert Q.shape == (50, 3, 3)
    assert_allclose(Q, np.swapaxes(Q, 1, 2), rtol=0, atol=0)
    for k in range(3):  # principal directions are eigenvectors with eigenvalues l^2
        assert_allclose(np.einsum("nij,nj->ni", Q, R[:, k]), l[:, k, None] ** 2 * R[:, k], atol=1e-12)
    assert shape_matrices(np.eye(3), [1, 2, 3]).shape == (1, 3, 3)
    assert_allclose(shape_matrices(np.eye(3), [1, 2, 3])[0], np.diag([1, 4, 9]))


def test_extents_against_sampled_surfaces():
    """box_extents(Q) and half_extents(axes, l) against the largest coordinate of 200,000 surface points
    x = R^T diag(l) u (|u| = 1) of each ellipsoid: never exceeded, and reached to 1e-3."""
    from freecad.mesopack.core import rotations
    from freecad.mesopack.core.overlap import box_extents, half_extents
    rng = np.random.default_rng(7)
    R = random_rotations(rng, 20)
    l = random_semi_axes(rng, 20, 5, 3.0)
    u = rng.normal(size=(200_000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    sampled = np.array([np.abs(u @ (R[i].T * l[i]).T).max(axis=0) for i in range(20)])  # (20, 3)
    for ext in (box_extents(shape_matrices(R, l)), half_extents(R, l), rotations.box_extents(shape_matrices(R, l))):
        assert ext.shape == (20, 3)
        assert np.all(sampled <= ext * (1 + 1e-12))
        assert_allclose(sampled, ext, rtol=1e-3)
    assert_allclose(half_extents(R[0], l[0]), box_extents(shape_matrices(R[0], l[0]))[0], rtol=1e-14)


# --------------------------------------------------------------------------- spheres
def test_spheres_analytic_contact_function_and_decisions():
    rng = np.random.default_rng(2)
    n = 400
    a = np.exp(rng.uniform(np.log(0.1), np.log(5), n))
    b = np.exp(rng.uniform(np.log(0.1), np.log(5), n))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    R1, R2 = random_rotations(rng, n), random_rotations(rng, n)  # arbitrary axes: still spheres
    l1, l2 = np.repeat(a[:, None], 3, 1), np.repeat(b[:, None], 3, 1)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    k = rng.uniform(0.2, 3, n)
    r = d * ((a + b) * k)[:, None]
    F, lam = contact_function(r, Q1, Q2)
    assert_allclose(F, k ** 2, rtol=1e-12)
    assert_allclose(lam, a / (a + b), rtol=1e-10)
    c1 = rng.uniform(-10, 10, (n, 3))
    for f, expected in ((1 - EPS_REL, True), (1 + EPS_REL, False)):
        c2 = c1 + d * ((a + b) * f)[:, None]
        assert_array_equal(ellipsoids_overlap(c1, R1, l1, c2, R2, l2), expected)
    gap = rng.uniform(0.01, 1.0, n)
    for f, expected in ((1 - EPS_REL, True), (1 + EPS_REL, False)):
        c2 = c1 + d * ((a + b + gap) * f)[:, None]
        got = [ellipsoids_overlap(c1[i], R1[i], l1[i], c2[i], R2[i], l2[i], gap=gap[i])[0] for i in range(40)]
        assert_array_equal(got, expected)
    dist, u = separation(d * (a + b + gap)[:, None], Q1, Q2)
    assert_allclose(dist, gap, rtol=1e-9)
    assert_allclose(u, d, atol=1e-8)


def test_touching_is_not_overlap():
    # exactly representable touching configurations: F == 1 exactly, not an overlap
    I = np.eye(3)
    assert not ellipsoids_overlap([0, 0, 0], I, [1, 1, 1], [2, 0, 0], I, [1, 1, 1])[0]
    assert not ellipsoids_overlap([0, 0, 0], I, [2, 1, 1], [3, 0, 0], I, [1, 1, 1])[0]
    assert ellipsoids_overlap([0, 0, 0], I, [2, 1, 1], [2.75, 0, 0], I, [1, 1, 1])[0]
    # with a gap: surfaces exactly 0.5 apart, gap 0.5 -> not closer than the gap
    assert not ellipsoids_overlap([0, 0, 0], I, [1, 1, 1], [2.5, 0, 0], I, [1, 1, 1], gap=0.5)[0]
    assert ellipsoids_overlap([0, 0, 0], I, [1, 1, 1], [2.5, 0, 0], I, [1, 1, 1], gap=0.5000001)[0]


# --------------------------------------------------------------------------- aligned ellipsoids
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_coaxial_touching_distance_is_sum_of_semi_axes(axis):
    """Sharing a principal axis e, E1 lies in {x.e <= c1.e + a1}, E2 in {x.e >= c2.e - a2}: touching at a1 + a2."""
    rng = np.random.default_rng(10 + axis)
    n = 200
    l1 = random_semi_axes(rng, n, 3, np.exp(rng.uniform(0, np.log(10), n)))
    l2 = random_semi_axes(rng, n, 3, 1.0)
    R1 = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    # E2: rotated by a random angle about the shared axis (still shares it), then the whole pair rotated
    th = rng.uniform(0, 2 * np.pi, n)
    i, j = [k for k in range(3) if k != axis]
    R2 = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    R2[:, i, i], R2[:, i, j], R2[:, j, i], R2[:, j, j] = np.cos(th), np.sin(th), -np.sin(th), np.cos(th)
    G = random_rotations(rng, n)
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    touch = l1[:, axis] + l2[:, axis]
    base = np.zeros((n, 3))
    base[:, axis] = sign * touch
    R1g, rg = rotate_pair_batch(G, R1, base)
    R2g, _ = rotate_pair_batch(G, R2, base)
    c1 = rng.uniform(-5, 5, (n, 3))
    assert_array_equal(ellipsoids_overlap(c1, R1g, l1, c1 + rg * (1 - EPS_REL), R2g, l2), True)
    assert_array_equal(ellipsoids_overlap(c1, R1g, l1, c1 + rg * (1 + EPS_REL), R2g, l2), False)
    Q1, Q2 = shape_matrices(R1g, l1), shape_matrices(R2g, l2)
    assert_allclose(contact_function(rg, Q1, Q2)[0], 1.0, rtol=1e-12)
    # and the surface distance along the shared axis is exactly |r| - a1 - a2
    gap = rng.uniform(0.05, 2, n)
    r = rg * ((touch + gap) / touch)[:, None]
    dist, _ = separation(r, Q1, Q2)
    assert_allclose(dist, gap, rtol=1e-9)
    assert_array_equal(overlap_kernel(r, Q1, Q2, l1, l2, 0.04), False)      # every gap here is >= 0.05
    assert_array_equal(overlap_kernel(r, Q1, Q2, l1, l2, 2.01), True)       # every gap here is <= 2
    for f, expected in ((1 + EPS_REL, True), (1 - EPS_REL, False)):
        got = [ellipsoids_overlap(c1[m], R1g[m], l1[m], c1[m] + r[m], R2g[m], l2[m], gap=gap[m] * f)[0]
               for m in range(30)]
        assert_array_equal(got, expected)


def test_offset_aligned_pair_contact_off_the_centre_line():
    """Two aligned ellipsoids offset diagonally: the gap is not along r. Checked against SLSQP."""
    I = np.eye(3)
    l1, l2 = np.array([3.0, 1.0, 1.2]), np.array([2.0, 0.5, 1.5])
    Q1, Q2 = shape_matrices(I, l1), shape_matrices(I, l2)
    rng = np.random.default_rng(4)
    for G in [I, *random_rotations(rng, 3)]:
        for rdir in ([3.0, 1.6, 0.4], [-2.0, 1.0, 1.0], [1.0, 1.0, 0.0]):
            rdir = np.asarray(rdir) / np.linalg.norm(rdir)
            k_touch = 1 / np.sqrt(contact_function(rdir, Q1, Q2)[0][0])
            r = rdir * k_touch * 1.15
            R1g, R2g, rg = I @ G.T, I @ G.T, G @ r
            ds, x, y = slsqp_distance(np.zeros(3), R1g, l1, rg, R2g, l2)
            dist, u = separation(rg, shape_matrices(R1g, l1), shape_matrices(R2g, l2))
            assert_allclose(dist[0], ds, rtol=1e-6)
            assert_allclose(u[0], (y - x) / ds, atol=1e-5)
            angle = np.degrees(np.arccos(np.clip(u[0] @ rg / np.linalg.norm(rg), -1, 1)))
            assert angle > 5.0  # the contact really is off the centre line
            for f, expected in ((1 + EPS_REL, True), (1 - EPS_REL, False)):
                assert ellipsoids_overlap([0, 0, 0], R1g, l1, rg, R2g, l2, gap=ds * f)[0] == expected
            # decisions around the touching scale (gap = 0), with the scale confirmed by SLSQP
            rt = G @ (rdir * k_touch)
            assert slsqp_distance(np.zeros(3), R1g, l1, rt * (1 + 1e-3), R2g, l2)[0] > 0
            assert ellipsoids_overlap([0, 0, 0], R1g, l1, rt * (1 - EPS_REL), R2g, l2)[0]
            assert not ellipsoids_overlap([0, 0, 0], R1g, l1, rt * (1 + EPS_REL), R2g, l2)[0]


# --------------------------------------------------------------------------- random near-touching pairs
def test_near_touching_random_pairs():
    rng = np.random.default_rng(5)
    n = 600
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=3.0, size_ratio=10.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    k, lam = touching_scale(d, Q1, Q2)
    rstar = d * k[:, None]
    # certificate that r* touches: the PW contact point lies on both surfaces (checked from R and l); the
    # tangent planes coincide there (normals parallel to x), so the solids touch without interior overlap
    x = np.linalg.solve((1 - lam)[:, None, None] * Q1 + lam[:, None, None] * Q2, rstar[..., None])[..., 0]
    p = np.einsum("nij,nj->ni", Q1, x) * (1 - lam)[:, None]
    y1 = np.einsum("nij,nj->ni", R1, p) / l1
    y2 = np.einsum("nij,nj->ni", R2, p - rstar) / l2
    assert_allclose(np.einsum("ni,ni->n", y1, y1), 1.0, rtol=1e-10)
    assert_allclose(np.einsum("ni,ni->n", y2, y2), 1.0, rtol=1e-10)
    c1 = rng.uniform(-20, 20, (n, 3))
    assert_array_equal(ellipsoids_overlap(c1, R1, l1, c1 + rstar * (1 - EPS_REL), R2, l2), True)
    assert_array_equal(ellipsoids_overlap(c1, R1, l1, c1 + rstar * (1 + EPS_REL), R2, l2), False)
    # the same decisions with the pair swapped (r -> -r)
    assert_array_equal(ellipsoids_overlap(c1 + rstar * (1 - EPS_REL), R2, l2, c1, R1, l1), True)
    assert_array_equal(ellipsoids_overlap(c1 + rstar * (1 + EPS_REL), R2, l2, c1, R1, l1), False)
    # gap > 0: decisions at the exact distance (1 +- 1e-6), through all the kernel's branches
    r = rstar * rng.uniform(1.001, 1.5, n)[:, None]
    dist, _ = separation(r, Q1, Q2)
    assert np.all(dist > 0)
    for gap in np.quantile(dist, [0.1, 0.5, 0.9]):
        near = np.abs(dist - gap) < 0.3 * gap
        got_lo = overlap_kernel(r[near], Q1[near], Q2[near], l1[near], l2[near], gap * (1 - EPS_REL))
        got_hi = overlap_kernel(r[near], Q1[near], Q2[near], l1[near], l2[near], gap * (1 + EPS_REL))
        assert_array_equal(got_lo, dist[near] < gap * (1 - EPS_REL))
        assert_array_equal(got_hi, dist[near] < gap * (1 + EPS_REL))
    # the decision flips exactly at each pair's own distance
    some = np.arange(60)
    for f, expected in ((1 + EPS_REL, True), (1 - EPS_REL, False)):
        got = [overlap_kernel(r[m], Q1[m], Q2[m], l1[m], l2[m], dist[m] * f)[0] for m in some]
        assert_array_equal(got, expected)


def test_contact_function_against_reference_extreme_ratios():
    """Sizes 1:50, aspect ratios up to 5: compare F and lambda with an independent eigh + brentq solver."""
    rng = np.random.default_rng(6)
    n = 300
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=5.0, size_ratio=50.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    r = d * (l1.max(1) + l2.max(1))[:, None] * rng.uniform(0.01, 2.0, n)[:, None]
    F, lam = contact_function(r, Q1, Q2)
    ref = np.array([reference_contact(r[i], Q1[i], Q2[i]) for i in range(n)])
    assert_allclose(F, ref[:, 0], rtol=1e-10)
    assert_allclose(lam, ref[:, 1], atol=1e-9)
    # homogeneity, symmetry (1 <-> 2 gives lam -> 1 - lam), invariance to the order of the semi-axes
    F2, lam2 = contact_function(3.7 * r, Q1, Q2)
    assert_allclose(F2, 3.7 ** 2 * F, rtol=1e-12)
    F3, lam3 = contact_function(-r, Q2, Q1)
    assert_allclose(F3, F, rtol=1e-12)
    assert_allclose(lam3, 1 - lam, atol=1e-10)
    perm = [2, 0, 1]
    assert_allclose(contact_function(r, shape_matrices(R1[:, perm], l1[:, perm]), Q2)[0], F, rtol=1e-12)


def test_contact_function_r_zero_and_contained():
    I = np.eye(3)
    F, lam = contact_function(np.zeros((2, 3)), shape_matrices(I, [1, 2, 3]), shape_matrices(I, [[3, 2, 1], [1, 1, 1]]))
    assert_array_equal(F, 0.0)
    assert np.all((lam > 0) & (lam < 1))
    assert_array_equal(contact_normal(np.zeros(3), I, I, 0.5), 0.0)
    # one fully inside the other (off-centre), both orders, with and without a gap
    assert ellipsoids_overlap([0, 0, 0], I, [5, 4, 3], [1, 0.5, 0.2], I, [0.5, 0.2, 0.1])[0]
    assert ellipsoids_overlap([1, 0.5, 0.2], I, [0.5, 0.2, 0.1], [0, 0, 0], I, [5, 4, 3])[0]
    assert ellipsoids_overlap([1, 0.5, 0.2], I, [0.5, 0.2, 0.1], [0, 0, 0], I, [5, 4, 3], gap=0.1)[0]
    assert ellipsoids_overlap([0, 0, 0], I, [5, 4, 3], [0, 0, 0], I, [5, 4, 3])[0]
    assert_array_equal(separation([1, 0.5, 0.2], shape_matrices(I, [5, 4, 3]),
                                  shape_matrices(I, [0.5, 0.2, 0.1]))[0], 0.0)


def test_contact_normal_is_the_common_normal():
    rng = np.random.default_rng(7)
    n = 200
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=3.0, size_ratio=5.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    k, lam = touching_scale(d, Q1, Q2)
    r = d * k[:, None]
    nrm = contact_normal(r, Q1, Q2, lam)
    assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, rtol=1e-12)
    assert np.all(np.einsum("ni,ni->n", nrm, r) > 0)
    # at touching, the support planes coincide: r.n = h1(n) + h2(n)
    h1 = np.sqrt(np.einsum("ni,nij,nj->n", nrm, Q1, nrm))
    h2 = np.sqrt(np.einsum("ni,nij,nj->n", nrm, Q2, nrm))
    assert_allclose(np.einsum("ni,ni->n", nrm, r), h1 + h2, rtol=1e-10)


# --------------------------------------------------------------------------- Monte Carlo
def test_monte_carlo_independent_check():
    rng = np.random.default_rng(8)
    n, k = 3000, 1000
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=3.0, size_ratio=10.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    kt, _ = touching_scale(d, Q1, Q2)
    scale = rng.uniform(0.2, 1.6, n)
    contained = rng.random(n) < 0.1        # the smaller one well inside the larger
    scale[contained] = 0.02
    r = d * (kt * scale)[:, None]
    c1 = rng.uniform(-10, 10, (n, 3))
    c2 = c1 + r
    got = ellipsoids_overlap(c1, R1, l1, c2, R2, l2)
    F, _ = contact_function(r, Q1, Q2)
    hits = np.zeros(n, dtype=int)
    full = np.zeros(n, dtype=bool)        # sampled surface of the smaller one entirely inside the larger
    for a in range(0, n, 500):
        s = slice(a, a + 500)
        p1 = sample_in(rng, c1[s], R1[s], l1[s], k)
        p2 = sample_in(rng, c2[s], R2[s], l2[s], k)
        hits[s] = inside(p1, c2[s], R2[s], l2[s]).sum(1) + inside(p2, c1[s], R1[s], l1[s]).sum(1)
        g = rng.normal(size=(500, 64, 3))
        g /= np.linalg.norm(g, axis=2, keepdims=True)
        small2 = np.prod(l2[s], 1) < np.prod(l1[s], 1)
        surf2 = c2[s][:, None] + np.einsum("mji,mkj->mki", R2[s], g * l2[s][:, None])
        surf1 = c1[s][:, None] + np.einsum("mji,mkj->mki", R1[s], g * l1[s][:, None])
        full[s] = np.where(small2, inside(surf2, c1[s], R1[s], l1[s]).all(1),
                           inside(surf1, c2[s], R2[s], l2[s]).all(1))
    # a good mix of separated, partially overlapping and contained pairs
    assert np.sum(~got) > 0.3 * n
    assert np.sum(got & ~full) > 0.3 * n
    assert np.sum(full) > 0.05 * n
    assert np.all(got[full])
    # any point common to both solids -> must be reported overlapping (equivalently: no point in both for
    # the pairs reported separated)
    assert not np.any(hits[~got] > 0)
    # deep overlaps (F < 0.5) have a clearly positive intersection volume
    deep = got & (F < 0.5)
    assert deep.sum() > 500
    assert np.mean(hits[deep] > 0) > 0.97
    # the kernel agrees with F < 1 everywhere
    assert_array_equal(got, F < 1)


# --------------------------------------------------------------------------- gap > 0
def test_separation_against_slsqp():
    rng = np.random.default_rng(9)
    n = 50
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=3.0, size_ratio=5.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    kt, _ = touching_scale(d, Q1, Q2)
    r = d * (kt * rng.uniform(1.01, 1.8, n))[:, None]
    dist, u = separation(r, Q1, Q2)
    ref = np.array([slsqp_distance(np.zeros(3), R1[i], l1[i], r[i], R2[i], l2[i])[0] for i in range(n)])
    assert_allclose(dist, ref, rtol=1e-6)
    # closest points from u: c1 + Q1 u / h1(u) and c2 - Q2 u / h2(u) are at distance dist
    h1 = np.sqrt(np.einsum("ni,nij,nj->n", u, Q1, u))
    h2 = np.sqrt(np.einsum("ni,nij,nj->n", u, Q2, u))
    x = np.einsum("nij,nj->ni", Q1, u) / h1[:, None]
    y = r - np.einsum("nij,nj->ni", Q2, u) / h2[:, None]
    assert_allclose(np.linalg.norm(y - x, axis=1), dist, rtol=1e-9)
    c1 = rng.uniform(-5, 5, (n, 3))
    for f, expected in ((1 + EPS_REL, True), (1 - EPS_REL, False)):
        got = [ellipsoids_overlap(c1[i], R1[i], l1[i], c1[i] + r[i], R2[i], l2[i], gap=ref[i] * f)[0]
               for i in range(n)]
        assert_array_equal(got, expected)
    # a starting direction may be supplied; a bad one (s <= 0) is replaced by the PW normal
    dist2, _ = separation(r, Q1, Q2, u0=np.where(rng.random((n, 1)) < 0.5, -r, r + 0.1))
    assert_allclose(dist2, dist, rtol=1e-10)


def test_inflated_semi_axes_are_not_the_exact_gap_test():
    """Semi-axes l + gap/2 underestimate the parallel body off the principal axes: find a pair they call
    separated although the true distance is below the gap, and check that the kernel is exact there."""
    rng = np.random.default_rng(11)
    n = 400
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=3.0, size_ratio=2.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    kt, _ = touching_scale(d, Q1, Q2)
    r = d * (kt * 1.1)[:, None]
    dist, _ = separation(r, Q1, Q2)
    gap = dist / 0.98
    t = gap / 2
    F_infl, _ = contact_function(r, shape_matrices(R1, l1 + t[:, None]), shape_matrices(R2, l2 + t[:, None]))
    fooled = np.flatnonzero(F_infl >= 1)           # inflation: "no overlap"; truth: dist = 0.98 gap < gap
    assert fooled.size >= 1
    for i in fooled[:5]:
        ref = slsqp_distance(np.zeros(3), R1[i], l1[i], r[i], R2[i], l2[i])[0]
        assert ref < gap[i]
        assert not ellipsoids_overlap(np.zeros(3), R1[i], l1[i] + t[i], r[i], R2[i], l2[i] + t[i])[0]
        assert ellipsoids_overlap(np.zeros(3), R1[i], l1[i], r[i], R2[i], l2[i], gap=gap[i])[0]
        assert overlap_kernel(r[i], Q1[i], Q2[i], l1[i], l2[i], gap[i])[0]


def test_overlap_kernel_matches_exact_distance_in_bulk():
    rng = np.random.default_rng(12)
    n = 20000
    R1, l1, R2, l2, d = random_pairs(rng, n, aspect=5.0, size_ratio=20.0)
    Q1, Q2 = shape_matrices(R1, l1), shape_matrices(R2, l2)
    kt, _ = touching_scale(d, Q1, Q2)
    r = d * (kt * rng.uniform(0.5, 1.5, n))[:, None]
    dist, _ = separation(r, Q1, Q2)
    for gap in (0.0, 0.01, 0.1, 0.5):
        got = overlap_kernel(r, Q1, Q2, l1, l2, gap)
        if gap == 0:
            assert_array_equal(got, contact_function(r, Q1, Q2)[0] < 1)
        else:
            assert_array_equal(got, dist < gap)
    # broadcasting one candidate against many equals the pairwise loop
    loop = [overlap_kernel(r[i], Q1[0], Q2[i], l1[0], l2[i], 0.1)[0] for i in range(50)]
    assert_array_equal(loop, separation(r[:50], Q1[0], Q2[:50])[0] < 0.1)
    assert_array_equal(overlap_kernel(r[:50], Q1[0], Q2[:50], l1[0], l2[:50], 0.1), loop)
    assert_array_equal(ellipsoids_overlap(np.zeros(3), R1[0], l1[0], r[:50], R2[:50], l2[:50], gap=0.1), loop)


# --------------------------------------------------------------------------- the paper's rule
def test_paper_eigenvalue_rule_counterexample():
    """The article's rule (eigenvalues of M0^{-1} M1, 4x4 homogeneous ellipsoid matrices): all real positive ->
    one contains the other, some real negative -> separated, all complex -> intersecting. Two unit spheres
    1.5 apart intersect, yet their eigenvalues are a complex pair and a double 1: neither "contained" nor
    "all complex", so an algorithm rejecting only those two cases accepts this overlapping pair."""

    def homogeneous(c, R):
        c = np.asarray(c, float)
        M = np.eye(4)
        M[:3, 3] = M[3, :3] = -c
        M[3, 3] = c @ c - R * R
        return M

    ev = np.linalg.eigvals(np.linalg.solve(homogeneous([0, 0, 0], 1.0), homogeneous([1.5, 0, 0], 1.0)))
    real = np.abs(ev.imag) < 1e-12
    assert not (real.all() and np.all(ev.real > 0))     # not "contained"
    assert not np.any(real & (ev.real < 0))             # not "separated"
    assert real.any()                                   # not "all complex": the rule misses the intersection
    assert_allclose(np.sort(ev[real].real), [1.0, 1.0], atol=1e-6)
    assert ellipsoids_overlap([0, 0, 0], np.eye(3), [1, 1, 1], [1.5, 0, 0], np.eye(3), [1, 1, 1])[0]


# --------------------------------------------------------------------------- validation
I3 = np.eye(3)


@pytest.mark.parametrize("kwargs, match", [
    (dict(c1=[0, 0]), r"c1 must have shape \(3,\) or \(n, 3\)"),
    (dict(c2=np.zeros((2, 2, 3))), r"c2 must have shape"),
    (dict(axes1=np.eye(2)), r"axes1 must have shape"),
    (dict(l2=[1, 1]), r"l2 must have shape"),
    (dict(l1=[1, 0, 1]), r"semi-axes l1 must be positive"),
    (dict(l2=[1, -1, 1]), r"semi-axes l2 must be positive"),
    (dict(l1=[1, np.inf, 1]), r"semi-axes l1 must be finite"),
    (dict(l2=[1, np.nan, 1]), r"semi-axes l2 must be finite"),
    (dict(c1=[0, np.nan, 0]), r"c1 must be finite"),
    (dict(axes2=[[1, 0, 0], [0, 1, 0], [0, 0, np.nan]]), r"axes2 must be finite"),
    (dict(axes1=np.diag([1, 1, 1.001])), r"axes1 rows must be orthonormal within 1e-06"),
    (dict(axes2=[[1, 0, 0], [0.1, 1, 0], [0, 0, 1]]), r"axes2 rows must be orthonormal"),
    (dict(gap=-0.1), r"gap must be finite and >= 0"),
    (dict(gap=np.nan), r"gap must be finite and >= 0"),
    (dict(gap=np.inf), r"gap must be finite and >= 0"),
    (dict(gap=[0.1, 0.2]), r"gap must be a scalar"),
    (dict(gap="x"), r"gap must be a real number"),
    (dict(c1=np.zeros((3, 3)), c2=np.ones((4, 3))), r"input lengths do not broadcast"),
    (dict(l1=np.ones((2, 3)), axes2=np.broadcast_to(I3, (5, 3, 3))), r"input lengths do not broadcast"),
])
def test_validation_errors(kwargs, match):
    args = dict(c1=[0, 0, 0], axes1=I3, l1=[1, 1, 1], c2=[3, 0, 0], axes2=I3, l2=[1, 1, 1], gap=0.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ellipsoids_overlap(**args)


def test_valid_inputs_shapes():
    got = ellipsoids_overlap([0, 0, 0], I3, [1, 1, 1], [1.5, 0, 0], I3, [1, 1, 1])
    assert got.shape == (1,) and got.dtype == bool and got[0]
    # reflections (left-handed rows) and tiny non-orthonormality are accepted
    assert ellipsoids_overlap([0, 0, 0], -I3, [1, 1, 1], [1.5, 0, 0], I3 * (1 + 1e-7), [1, 1, 1])[0]
    assert ellipsoids_overlap(np.zeros((0, 3)), I3, [1, 1, 1], [1.5, 0, 0], I3, [1, 1, 1]).shape == (0,)
    many = ellipsoids_overlap([0, 0, 0], I3, [2, 1, 1], [[3.9, 0, 0], [4.1, 0, 0], [0, 1.9, 0]], I3, [2, 1, 1])
    assert_array_equal(many, [True, False, True])
