"""Tests of the micromechanics kernels (freecad.mesopack.core.micromech).

Independent references used here: textbook closed forms (isotropic compliance, Eshelby tensor of a sphere,
of an infinite cylinder and of a penny crack), Carlson's symmetric elliptic integral R_D (scipy.special) for
Mura's integrals of a tri-axial ellipsoid, rotations done on the full 3x3x3x3 tensors, an exact SO(3)
quadrature (the 60 rotations of the icosahedral group) and seeded random rotations for the orientation
average, and the Hashin-Shtrikman / Voigt-Reuss formulas.
"""

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import elliprd

from freecad.mesopack.core.micromech import (
    bulk_shear,
    eshelby_tensor,
    hashin_shtrikman,
    iso_stiffness,
    isotropic_fit,
    mori_tanaka,
    voigt_reuss,
    young_poisson,
)

# the paper-like mix: mortar matrix 25 GPa, aggregate 70 GPa, both nu = 0.2 (MPa)
EM, NUM, EI, NUI = 25000.0, 0.2, 70000.0, 0.2
FRACTIONS = (0.1, 0.2, 0.3, 0.4)
ELLIPSOID = (2.0, 1.5, 1.0)

W = np.array([1.0, 1.0, 1.0, np.sqrt(2.0), np.sqrt(2.0), np.sqrt(2.0)])
PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


# --------------------------------------------------------------------------- helpers
def mandel_basis():
    """(6, 3, 3) orthonormal basis of symmetric 3x3 tensors in the Voigt order."""
    E = np.zeros((6, 3, 3))
    for k, (i, j) in enumerate(PAIRS):
        if i == j:
            E[k, i, i] = 1.0
        else:
            E[k, i, j] = E[k, j, i] = 1.0 / np.sqrt(2.0)
    return E


def stiffness_to_tensor(C):
    """Voigt stiffness (engineering strains) -> C_ijkl (3, 3, 3, 3)."""
    E = mandel_basis()
    return np.einsum("IJ,Iij,Jkl->ijkl", C * np.outer(W, W), E, E)


def tensor_to_stiffness(T):
    E = mandel_basis()
    return np.einsum("ijkl,Iij,Jkl->IJ", T, E, E) / np.outer(W, W)


def rotate_stiffness(C, R):
    T = stiffness_to_tensor(C)
    return tensor_to_stiffness(np.einsum("ia,jb,kc,ld,abcd->ijkl", R, R, R, R, T))


def mandel_rotation(R):
    """(6, 6) orthogonal matrix Q with (R e R^T)_mandel = Q e_mandel."""
    E = mandel_basis()
    return np.einsum("Iij,ia,jb,Jab->IJ", E, R, R, E)


def random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def axis_rotation(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx


def icosahedral_group():
    """The 60 rotations of the icosahedron: averaging over them is exact for tensors of rank <= 5."""
    phi = (1 + np.sqrt(5)) / 2
    gens = [axis_rotation([0, 1, phi], 2 * np.pi / 5), axis_rotation([1, 1, 1], 2 * np.pi / 3)]
    group = [np.eye(3)]
    frontier = [np.eye(3)]
    while frontier:
        new = []
        for g in frontier:
            for h in gens:
                m = h @ g
                if not any(np.abs(m - x).max() < 1e-9 for x in group):
                    group.append(m)
                    new.append(m)
        frontier = new
    return np.array(group)


def carlson_integrals(axes):
    """Mura's I_i, I_ij of a tri-axial ellipsoid from Carlson's R_D (distinct semi-axes)."""
    a = np.asarray(axes, float)
    a2 = a * a
    I = np.empty(3)
    for i in range(3):
        j, k = (m for m in range(3) if m != i)
        I[i] = 4 * np.pi / 3 * a.prod() * elliprd(a2[j], a2[k], a2[i])
    Iij = np.empty((3, 3))
    for i, j in itertools.permutations(range(3), 2):
        Iij[i, j] = (I[j] - I[i]) / (a2[i] - a2[j])
    for i in range(3):
        Iij[i, i] = (4 * np.pi / a2[i] - sum(Iij[i, j] for j in range(3) if j != i)) / 3
    return I, Iij


def eshelby_from_integrals(nu, axes, I, Iij):
    """Mura (1987) eqs. 11.16-11.19, written out again independently of the module."""
    a2 = np.asarray(axes, float) ** 2
    S = np.zeros((6, 6))
    d = 8 * np.pi * (1 - nu)
    for i in range(3):
        S[i, i] = 3 / d * a2[i] * Iij[i, i] + (1 - 2 * nu) / d * I[i]
        for j in range(3):
            if j != i:
                S[i, j] = a2[j] / d * Iij[i, j] - (1 - 2 * nu) / d * I[i]
    for k, (i, j) in enumerate(PAIRS[3:], start=3):
        S2323 = (a2[i] + a2[j]) / (2 * d) * Iij[i, j] + (1 - 2 * nu) / (2 * d) * (I[i] + I[j])
        S[k, k] = 2 * S2323
    return S


def mt_benveniste(Em, num, Ei, nui, f, A_avg):
    """C = (fm Cm + fi Ci <A>)(fm I + fi <A>)^-1 in Mandel form, returned as a Voigt stiffness."""
    Cm = iso_stiffness(Em, num) * np.outer(W, W)
    Ci = iso_stiffness(Ei, nui) * np.outer(W, W)
    C = ((1 - f) * Cm + f * Ci @ A_avg) @ np.linalg.inv((1 - f) * np.eye(6) + f * A_avg)
    return C / np.outer(W, W)


def dilute_A(Em, num, Ei, nui, axes):  # noqa: N802 - the symbols of the texts
    """Dilute strain concentration [I + S Cm^-1 (Ci - Cm)]^-1 in Mandel form, in the inclusion frame."""
    Cm = iso_stiffness(Em, num) * np.outer(W, W)
    Ci = iso_stiffness(Ei, nui) * np.outer(W, W)
    S = eshelby_tensor(num, axes) / W[:, None] * W[None, :]        # Voigt strain map -> Mandel
    return np.linalg.inv(np.eye(6) + S @ np.linalg.solve(Cm, Ci - Cm))


def random_stiffness(rng):
    """A random symmetric positive definite (6, 6) Voigt stiffness, clearly anisotropic."""
    B = rng.normal(size=(6, 6))
    M = B @ B.T + 6 * np.eye(6)
    return M / np.outer(W, W)


# --------------------------------------------------------------------------- isotropic helpers
def test_iso_stiffness_inverts_to_the_engineering_compliance():
    E, nu = 70000.0, 0.2
    C = iso_stiffness(E, nu)
    G = E / (2 * (1 + nu))
    Sc = np.zeros((6, 6))
    Sc[:3, :3] = -nu / E
    np.fill_diagonal(Sc[:3, :3], 1 / E)
    Sc[3:, 3:] = np.eye(3) / G
    assert_allclose(np.linalg.inv(C), Sc, rtol=1e-13, atol=1e-20)
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    assert_allclose(C[0, 0], lam + 2 * G, rtol=1e-14)
    assert_allclose(C[0, 1], lam, rtol=1e-14)
    assert_allclose(C[5, 5], G, rtol=1e-14)
    assert_allclose(C, C.T, rtol=0, atol=0)


def test_bulk_shear_young_poisson_round_trip_and_broadcast():
    rng = np.random.default_rng(1)
    E = rng.uniform(1.0, 1e5, 50)
    nu = rng.uniform(-0.99, 0.49, 50)
    K, G = bulk_shear(E, nu)
    assert_allclose(K, E / (3 * (1 - 2 * nu)), rtol=1e-14)
    assert_allclose(G, E / (2 * (1 + nu)), rtol=1e-14)
    E2, nu2 = young_poisson(K, G)
    assert_allclose(E2, E, rtol=1e-12)
    assert_allclose(nu2, nu, rtol=1e-11, atol=1e-13)
    K0, G0 = bulk_shear(25000.0, 0.2)
    assert isinstance(K0, float) and isinstance(G0, float)
    assert_allclose((K0, G0), (25000 / 1.8, 25000 / 2.4), rtol=1e-15)


def test_isotropic_fit_is_exact_for_isotropic_input():
    for E, nu in [(25000.0, 0.2), (1.0, -0.5), (3.0, 0.49)]:
        fit = isotropic_fit(iso_stiffness(E, nu))
        assert_allclose(fit["E"], E, rtol=1e-14)
        assert_allclose(fit["nu"], nu, rtol=1e-13)
        assert_allclose((fit["K"], fit["G"]), bulk_shear(E, nu), rtol=1e-14)
        assert fit["anisotropy"] < 1e-15


def test_isotropic_fit_is_the_voigt_average_and_rotation_invariant():
    rng = np.random.default_rng(2)
    for _ in range(5):
        C = random_stiffness(rng)
        fit = isotropic_fit(C)
        d, o, s = np.diag(C)[:3].sum(), C[1, 2] + C[0, 2] + C[0, 1], np.diag(C)[3:].sum()
        assert_allclose(fit["K"], (d + 2 * o) / 9, rtol=1e-13)
        assert_allclose(fit["G"], (d - o + 3 * s) / 15, rtol=1e-13)
        assert fit["anisotropy"] > 0.05
        # the remainder is orthogonal (Frobenius / Mandel) to the isotropic tensors
        R_mandel = (C - iso_stiffness(fit["E"], fit["nu"])) * np.outer(W, W)
        assert_allclose(np.trace(R_mandel), 0, atol=1e-12 * np.abs(R_mandel).max())
        assert_allclose(R_mandel[:3, :3].sum(), 0, atol=1e-12 * np.abs(R_mandel).max())
        for R in random_rotations(rng, 3):
            fit_r = isotropic_fit(rotate_stiffness(C, R))
            for key in ("K", "G", "E", "nu", "anisotropy"):
                assert_allclose(fit_r[key], fit[key], rtol=1e-12)


def test_rotating_an_isotropic_stiffness_changes_nothing():
    rng = np.random.default_rng(3)
    C = iso_stiffness(70000.0, 0.2)
    for R in random_rotations(rng, 4):
        assert_allclose(rotate_stiffness(C, R), C, rtol=1e-12, atol=1e-9)


# --------------------------------------------------------------------------- bounds
def test_bound_ordering_and_phase_symmetry():
    rng = np.random.default_rng(4)
    n = 200
    K1, G1, K2, G2 = rng.uniform(1.0, 100.0, (4, n))          # not necessarily well ordered
    f2 = rng.uniform(0, 1, n)
    hs = hashin_shtrikman(K1, G1, K2, G2, f2)
    vr = voigt_reuss(K1, G1, K2, G2, f2)
    for m in "KGE":
        lo, hi = hs[f"{m}_lower"], hs[f"{m}_upper"]
        assert np.all(vr[f"{m}_reuss"] <= lo * (1 + 1e-13))
        assert np.all(lo <= hi * (1 + 1e-13))
        assert np.all(hi <= vr[f"{m}_voigt"] * (1 + 1e-13))
    swapped = hashin_shtrikman(K2, G2, K1, G1, 1 - f2)
    for key in hs:
        assert_allclose(swapped[key], hs[key], rtol=1e-12)


def test_bounds_limits_and_equal_phases():
    K1, G1 = bulk_shear(EM, NUM)
    K2, G2 = bulk_shear(EI, NUI)
    for f2, (K, G) in [(0.0, (K1, G1)), (1.0, (K2, G2))]:
        for b in (hashin_shtrikman(K1, G1, K2, G2, f2), voigt_reuss(K1, G1, K2, G2, f2)):
            vals = list(b.values())
            assert_allclose(vals[:2], [K, K], rtol=1e-13)
            assert_allclose(vals[2:4], [G, G], rtol=1e-13)
    hs = hashin_shtrikman(K1, G1, K1, G1, 0.37)
    assert_allclose([hs["E_lower"], hs["E_upper"]], [EM, EM], rtol=1e-13)


def test_hashin_shtrikman_textbook_formula():
    # well-ordered phases, phase 2 stiffer: HS (1963) in the K1 + f2 / (...) form
    K1, G1, K2, G2, f2 = 10.0, 6.0, 50.0, 30.0, 0.3
    f1 = 1 - f2
    K_lo = K1 + f2 / (1 / (K2 - K1) + 3 * f1 / (3 * K1 + 4 * G1))
    K_hi = K2 + f1 / (1 / (K1 - K2) + 3 * f2 / (3 * K2 + 4 * G2))
    G_lo = G1 + f2 / (1 / (G2 - G1) + 6 * f1 * (K1 + 2 * G1) / (5 * G1 * (3 * K1 + 4 * G1)))
    G_hi = G2 + f1 / (1 / (G1 - G2) + 6 * f2 * (K2 + 2 * G2) / (5 * G2 * (3 * K2 + 4 * G2)))
    for args in [(K1, G1, K2, G2, f2), (K2, G2, K1, G1, f1)]:          # phase 1 stiffer too
        hs = hashin_shtrikman(*args)
        assert_allclose([hs["K_lower"], hs["K_upper"], hs["G_lower"], hs["G_upper"]],
                        [K_lo, K_hi, G_lo, G_hi], rtol=1e-13)


# --------------------------------------------------------------------------- Eshelby tensor
@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.2, 0.3, 0.49])
def test_eshelby_sphere(nu):
    S = eshelby_tensor(nu, (3.0, 3.0, 3.0))
    d = 15 * (1 - nu)
    ref = np.zeros((6, 6))
    ref[:3, :3] = (5 * nu - 1) / d
    np.fill_diagonal(ref[:3, :3], (7 - 5 * nu) / d)
    ref[3:, 3:] = np.eye(3) * 2 * (4 - 5 * nu) / d            # engineering: S[3, 3] = 2 S2323
    assert_allclose(S, ref, rtol=1e-14, atol=1e-15)
    assert_allclose(eshelby_tensor(nu, (3.0, 3.0, 3.0), method="quadrature"), ref, atol=1e-13)


SPHEROIDS = [(2, 1, 1), (10, 1, 1), (1.01, 1, 1), (1 + 1e-6, 1, 1), (1000, 1, 1),
             (2, 2, 1), (10, 10, 1), (1, 1, 0.99), (1, 1, 1e-3), (1, 3, 1), (1, 2, 2)]


@pytest.mark.parametrize("axes", SPHEROIDS)
def test_eshelby_spheroid_closed_form_equals_quadrature(axes):
    for nu in (0.0, 0.2, 0.45):
        closed = eshelby_tensor(nu, axes, method="closed")
        quad = eshelby_tensor(nu, axes, method="quadrature")
        assert_allclose(quad, closed, rtol=0, atol=1e-12)


def test_eshelby_triaxial_tends_to_the_spheroid():
    for nu in (0.2, 0.3):
        for eps in (1e-4, 1e-7):
            assert_allclose(eshelby_tensor(nu, (2.0, 1.0 + eps, 1.0)),
                            eshelby_tensor(nu, (2.0, 1.0, 1.0), method="closed"), atol=2 * eps)
            assert_allclose(eshelby_tensor(nu, (2.0, 2.0 - eps, 1.0)),
                            eshelby_tensor(nu, (2.0, 2.0, 1.0), method="closed"), atol=2 * eps)


@pytest.mark.parametrize("axes", [(2, 1.5, 1), (5, 2, 1), (100, 10, 1), (1, 3, 2), (1e4, 10, 1)])
def test_eshelby_triaxial_against_carlson(axes):
    I, Iij = carlson_integrals(axes)
    for nu in (0.0, 0.2, 0.4):
        assert_allclose(eshelby_tensor(nu, axes), eshelby_from_integrals(nu, axes, I, Iij), atol=1e-12)


def test_eshelby_trace_identities_and_symmetries():
    rng = np.random.default_rng(5)
    for _ in range(30):
        axes = np.exp(rng.uniform(-3, 3, 3))
        nu = rng.uniform(-0.9, 0.49)
        S = eshelby_tensor(nu, axes)
        assert_allclose(np.trace(S), 3.0, rtol=1e-13)                      # S_ijij = 3
        assert_allclose(S[:3, :3].sum(), (1 + nu) / (1 - nu), rtol=1e-12)  # S_iijj
        assert_allclose(S[:3, 3:], 0, atol=0)
        assert_allclose(S[3:, :3], 0, atol=0)
        assert_allclose(S[3:, 3:], np.diag(np.diag(S[3:, 3:])), atol=0)
        # scale invariance and covariance under a permutation of the semi-axes
        assert_allclose(eshelby_tensor(nu, 7.5 * axes), S, atol=1e-13)
        p = rng.permutation(3)
        Sp = eshelby_tensor(nu, axes[p])
        shear = {frozenset(ij): k for k, ij in enumerate(PAIRS) if k >= 3}
        q = list(p) + [shear[frozenset((p[i], p[j]))] for i, j in PAIRS[3:]]
        assert_allclose(Sp, S[np.ix_(q, q)], atol=1e-13)


def test_eshelby_cylinder_and_penny_limits():
    nu = 0.3
    S = eshelby_tensor(nu, (1e5, 1.0, 1.0))                   # circular cylinder along x1
    d = 8 * (1 - nu)
    assert_allclose([S[1, 1], S[1, 2], S[1, 0], S[3, 3] / 2, S[5, 5] / 2, S[0, 0]],
                    [(5 - 4 * nu) / d, (4 * nu - 1) / d, nu / (2 * (1 - nu)), (3 - 4 * nu) / d, 0.25, 0.0],
                    atol=1e-8)
    S = eshelby_tensor(nu, (1.0, 1.0, 1e-6), method="quadrature")   # penny, normal x3
    assert_allclose([S[2, 2], S[2, 0], S[4, 4] / 2, S[0, 0], S[5, 5]],
                    [1.0, nu / (1 - nu), 0.5, 0.0, 0.0], atol=5e-6)


# --------------------------------------------------------------------------- Mori-Tanaka
def test_mt_spheres_is_the_hs_lower_bound():
    K1, G1 = bulk_shear(EM, NUM)
    K2, G2 = bulk_shear(EI, NUI)
    for f in np.linspace(0, 1, 11):
        hs = hashin_shtrikman(K1, G1, K2, G2, f)
        for orientation in ("random", "aligned"):
            mt = mori_tanaka(EM, NUM, EI, NUI, f, orientation=orientation)
            assert_allclose([mt["K"], mt["G"], mt["E"]], [hs["K_lower"], hs["G_lower"], hs["E_lower"]],
                            rtol=1e-10)
            assert_allclose(mt["C"], iso_stiffness(hs["E_lower"], mt["nu"]), rtol=1e-10, atol=1e-6)
        # the stiffer phase as matrix: MT spheres = HS upper bound
        mt = mori_tanaka(EI, NUI, EM, NUM, 1 - f)
        assert_allclose([mt["K"], mt["G"]], [hs["K_upper"], hs["G_upper"]], rtol=1e-10)


@pytest.mark.parametrize("axes", [(1, 1, 1), ELLIPSOID, (10, 1, 1), (4, 4, 1)])
@pytest.mark.parametrize("orientation", ["random", "aligned"])
def test_mt_limits_f0_f1(axes, orientation):
    C0 = mori_tanaka(EM, NUM, EI, NUI, 0.0, axes, orientation)["C"]
    C1 = mori_tanaka(EM, NUM, EI, NUI, 1.0, axes, orientation)["C"]
    assert_allclose(C0, iso_stiffness(EM, NUM), rtol=1e-12, atol=1e-8)
    assert_allclose(C1, iso_stiffness(EI, NUI), rtol=1e-12, atol=1e-8)
    # identical phases: the matrix whatever the shape and the fraction
    Cs = mori_tanaka(EM, NUM, EM, NUM, 0.3, axes, orientation)["C"]
    assert_allclose(Cs, iso_stiffness(EM, NUM), rtol=1e-12, atol=1e-8)


def test_mt_ellipsoids_random_lie_within_hs():
    K1, G1 = bulk_shear(EM, NUM)
    K2, G2 = bulk_shear(EI, NUI)
    for f in np.linspace(0.05, 0.95, 10):
        hs = hashin_shtrikman(K1, G1, K2, G2, f)
        mt = mori_tanaka(EM, NUM, EI, NUI, f, ELLIPSOID)
        sph = mori_tanaka(EM, NUM, EI, NUI, f)
        for m in "KGE":
            assert hs[f"{m}_lower"] <= mt[m] <= hs[f"{m}_upper"]
        assert mt["E"] > sph["E"]                               # non-spherical stiff inclusions stiffen more
        assert mt["anisotropy"] == 0.0
        assert_allclose(isotropic_fit(mt["C"])["anisotropy"], 0, atol=1e-14)


def test_mt_random_average_is_the_exact_so3_integral():
    group = icosahedral_group()
    assert len(group) == 60
    rng = np.random.default_rng(6)
    base = random_rotations(rng, 1)[0]                         # a generic orientation of the exact rule
    A = dilute_A(EM, NUM, EI, NUI, ELLIPSOID)
    Q = np.array([mandel_rotation(g @ base) for g in group])
    A_ico = np.einsum("nIK,KL,nJL->IJ", Q, A, Q) / len(Q)
    Qr = np.array([mandel_rotation(R) for R in random_rotations(rng, 4000)])
    A_mc = np.einsum("nIK,KL,nJL->IJ", Qr, A, Qr) / len(Qr)
    for f in FRACTIONS:
        C = mori_tanaka(EM, NUM, EI, NUI, f, ELLIPSOID)["C"]
        assert_allclose(mt_benveniste(EM, NUM, EI, NUI, f, A_ico), C, rtol=1e-12, atol=1e-8)
        assert_allclose(mt_benveniste(EM, NUM, EI, NUI, f, A_mc), C, rtol=0, atol=2e-3 * C.max())


def test_mt_aligned_symmetry_and_frame():
    for f in FRACTIONS:
        res = mori_tanaka(EM, NUM, EI, NUI, f, ELLIPSOID, "aligned")
        C = res["C"]
        assert_allclose(C, C.T, rtol=0, atol=1e-11 * C.max())
        assert_allclose(mt_benveniste(EM, NUM, EI, NUI, f, dilute_A(EM, NUM, EI, NUI, ELLIPSOID)), C,
                        rtol=1e-12, atol=1e-8)
        fit = isotropic_fit(C)
        for key in ("K", "G", "E", "nu", "anisotropy"):
            assert_allclose(res[key], fit[key], rtol=1e-12)
        assert res["anisotropy"] > 1e-3
        # orthotropic in the inclusion frame; longest axis stiffest
        assert_allclose(C[:3, 3:], 0, atol=1e-10)
        assert C[0, 0] > C[1, 1] > C[2, 2]
        # a prolate spheroid along x1 gives a transversely isotropic C about x1
        T = mori_tanaka(EM, NUM, EI, NUI, f, (3, 1, 1), "aligned")["C"]
        assert_allclose([T[2, 2], T[0, 2], T[4, 4], T[3, 3]],
                        [T[1, 1], T[0, 1], T[5, 5], (T[1, 1] - T[1, 2]) / 2], rtol=1e-12)
        # rotating the inclusions = rotating the result
        R = axis_rotation([0, 0, 1], np.pi / 2)                 # x1 -> x2
        C_rot = mori_tanaka(EM, NUM, EI, NUI, f, (1.5, 2.0, 1.0), "aligned")["C"]
        assert_allclose(rotate_stiffness(C, R), C_rot, rtol=1e-12, atol=1e-8)


def test_paper_like_table(capsys):
    K1, G1 = bulk_shear(EM, NUM)
    K2, G2 = bulk_shear(EI, NUI)
    rows = []
    for f in FRACTIONS:
        hs = hashin_shtrikman(K1, G1, K2, G2, f)
        row = (f, hs["E_lower"], mori_tanaka(EM, NUM, EI, NUI, f)["E"],
               mori_tanaka(EM, NUM, EI, NUI, f, ELLIPSOID)["E"], hs["E_upper"])
        assert row[1] <= row[2] * (1 + 1e-13) and row[2] < row[3] < row[4]
        rows.append(row)
    rows = np.array(rows)
    assert np.all(np.diff(rows[:, 1:], axis=0) > 0)
    # regression values (MPa) of this implementation
    assert_allclose(rows[:, 2], [27486.1878453, 30232.5581395, 33282.2085890, 36688.3116883], rtol=1e-10)
    with capsys.disabled():
        print("\nmatrix 25 GPa / 0.2, aggregate 70 GPa / 0.2 -- E in MPa")
        print(f"{'f':>5} {'E_HS_lower':>12} {'E_MT_spheres':>13} {'E_MT_ell_2:1.5:1':>17} {'E_HS_upper':>12}")
        for f, a, b, c, d in rows:
            print(f"{f:5.2f} {a:12.1f} {b:13.1f} {c:17.1f} {d:12.1f}")


# --------------------------------------------------------------------------- input validation
def test_validation_messages():
    with pytest.raises(ValueError, match=r"nu must lie in the open interval \(-1, 0.5\)"):
        iso_stiffness(1.0, 0.5)
    with pytest.raises(ValueError, match="E must be positive"):
        iso_stiffness(-1.0, 0.2)
    with pytest.raises(ValueError, match="E must be finite"):
        bulk_shear(np.inf, 0.2)
    with pytest.raises(ValueError, match=r"nu must lie in the open interval \(-1, 0.5\), got -1.0"):
        bulk_shear([1.0, 2.0], [0.2, -1.0])
    with pytest.raises(ValueError, match="G must be positive"):
        young_poisson(1.0, 0.0)
    with pytest.raises(ValueError, match=r"C must have shape \(6, 6\)"):
        isotropic_fit(np.eye(3))
    with pytest.raises(ValueError, match="not positive definite"):
        isotropic_fit(-iso_stiffness(1.0, 0.2))
    with pytest.raises(ValueError, match=r"volume fraction f2 must lie in \[0, 1\], got 1.5"):
        hashin_shtrikman(1.0, 1.0, 2.0, 2.0, 1.5)
    with pytest.raises(ValueError, match="K2 must be positive"):
        voigt_reuss(1.0, 1.0, 0.0, 2.0, 0.5)
    with pytest.raises(ValueError, match="do not broadcast"):
        hashin_shtrikman([1.0, 2.0], 1.0, 2.0, 2.0, [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="axes must be positive"):
        eshelby_tensor(0.2, (1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match=r"axes must be three semi-axes"):
        eshelby_tensor(0.2, (1.0, 1.0))
    with pytest.raises(ValueError, match="method='closed' needs a sphere or a spheroid"):
        eshelby_tensor(0.2, ELLIPSOID, method="closed")
    with pytest.raises(ValueError, match="method must be"):
        eshelby_tensor(0.2, method="exact")
    with pytest.raises(ValueError, match=r"num must lie in the open interval"):
        mori_tanaka(EM, 0.6, EI, NUI, 0.3)
    with pytest.raises(ValueError, match=r"nui must lie in the open interval"):
        mori_tanaka(EM, NUM, EI, -1.0, 0.3)
    with pytest.raises(ValueError, match=r"volume fraction f must lie in \[0, 1\]"):
        mori_tanaka(EM, NUM, EI, NUI, -0.1)
    with pytest.raises(ValueError, match="Ei must be positive"):
        mori_tanaka(EM, NUM, 0.0, NUI, 0.3)
    with pytest.raises(ValueError, match="axes must be positive"):
        mori_tanaka(EM, NUM, EI, NUI, 0.3, axes=(2.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="orientation must be"):
        mori_tanaka(EM, NUM, EI, NUI, 0.3, orientation="isotropic")
    with pytest.raises(ValueError, match="Em must be a scalar"):
        mori_tanaka([EM, EM], NUM, EI, NUI, 0.3)
    with pytest.raises(ValueError, match="must be a real number"):
        mori_tanaka(EM, NUM, EI, NUI, "a lot")
    with pytest.raises(ValueError, match="must be a real number"):
        iso_stiffness(True, 0.2)
