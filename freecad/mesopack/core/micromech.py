"""Small micromechanics kernels: isotropic elasticity, bounds, Eshelby tensor and Mori-Tanaka (pure numpy).

Conventions
-----------
* Units-agnostic: any consistent modulus unit (MPa in MesoPack). Poisson ratios are dimensionless.
* **Voigt notation with engineering shear strains**, component order ``11, 22, 33, 23, 13, 12``: a stiffness
  ``C (6, 6)`` maps ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)`` to ``(s11, s22, s33, s23, s13, s12)``; so
  ``C[3, 3] = C2323 = G`` for an isotropic solid. A strain-to-strain tensor (Eshelby ``S``) maps engineering
  strain vectors to engineering strain vectors, so ``S[3, 3] = 2 S2323``.
* Internally the fourth-order tensors are held in **Mandel** form (orthonormal basis of symmetric tensors, shear
  entries scaled by ``sqrt(2)``), where tensor contraction is a matrix product, the tensor inverse is the
  matrix inverse and the Frobenius norm of the tensor is the Euclidean norm of the matrix. With
  ``W = diag(1, 1, 1, sqrt2, sqrt2, sqrt2)``: ``C_mandel = W C_voigt W`` and ``S_mandel = W^-1 S_voigt W``.
* The isotropic basis: ``J = (1/3) 1 (x) 1`` (spherical projector, ``J::J = 1``) and ``K = I - J`` (deviatoric
  projector, ``K::K = 5``); an isotropic stiffness is ``3 K_bulk J + 2 G K``.

Contents
--------
* :func:`iso_stiffness`, :func:`bulk_shear`, :func:`young_poisson`, :func:`isotropic_fit` -- isotropic helpers.
* :func:`voigt_reuss`, :func:`hashin_shtrikman` -- bounds for two-phase isotropic composites.
* :func:`eshelby_tensor` -- Eshelby tensor of an ellipsoid in an isotropic matrix (closed form for spheres and
  spheroids, exponentially convergent quadrature of Mura's integrals for tri-axial ellipsoids).
* :func:`mori_tanaka` -- Mori-Tanaka (Benveniste) estimate for aligned or randomly oriented ellipsoids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "iso_stiffness",
    "bulk_shear",
    "young_poisson",
    "isotropic_fit",
    "voigt_reuss",
    "hashin_shtrikman",
    "eshelby_tensor",
    "mori_tanaka",
]


@dataclass(frozen=True)
class _Tolerances:
    """Numerical constants of the Eshelby integrals, kept together."""

    same_axis_rtol: float = 1e-12   # "auto": semi-axes equal within this (relative to the largest) are equal
    series_max_x: float = 0.5       # spheroids: Taylor series in x = e^2 below this, closed form above
    series_terms: int = 64          # the series terms decay like x^k k: 0.5^64 * 64 ~ 3e-18
    quad_step: float = 0.25         # trapezoid step in u = ln(s); error ~ exp(-pi^2 / step) ~ 1e-17
    quad_below: float = 36.0        # u from ln(c^2) - 36 (lower tail < 2 pi e^-36 ~ 1.5e-15) ...
    quad_above: float = 24.0        # ... to ln(a^2) + 24 (upper tail < (4 pi / 3) e^-36 ~ 1e-15)


TOL = _Tolerances()

_SQ2 = np.sqrt(2.0)
_W = np.array([1.0, 1.0, 1.0, _SQ2, _SQ2, _SQ2])          # Voigt (engineering) <-> Mandel scaling
_ONE = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
_J = np.outer(_ONE, _ONE) / 3.0                           # spherical projector (Mandel)
_K = np.eye(6) - _J                                       # deviatoric projector (Mandel)
_SHEAR_PAIRS = ((3, 1, 2), (4, 0, 2), (5, 0, 1))          # Voigt index, i, j
_FOUR_PI = 4.0 * np.pi


# --------------------------------------------------------------------------- input validation
def _real(name, x):
    if isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {x!r}")
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number (or array of them), got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return a


def _scalar(name, x):
    a = _real(name, x)
    if a.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got shape {a.shape}")
    return float(a)


def _check_positive(name, a):
    if not np.all(a > 0):
        raise ValueError(f"{name} must be positive, got {float(np.min(a))!r}")
    return a


def _check_poisson(name, a):
    if not np.all((a > -1.0) & (a < 0.5)):
        bad = a[(a <= -1.0) | (a >= 0.5)] if a.ndim else a
        raise ValueError(f"{name} must lie in the open interval (-1, 0.5), got {float(np.ravel(bad)[0])!r}")
    return a


def _check_fraction(name, a):
    if not np.all((a >= 0.0) & (a <= 1.0)):
        bad = a[(a < 0.0) | (a > 1.0)] if a.ndim else a
        raise ValueError(f"volume fraction {name} must lie in [0, 1], got {float(np.ravel(bad)[0])!r}")
    return a


def _out(x):
    """0-d results as float, others as arrays."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def _check_axes(axes):
    a = _real("axes", axes)
    if a.shape != (3,):
        raise ValueError(f"axes must be three semi-axes, shape (3,), got shape {a.shape}")
    if not np.all(a > 0):
        raise ValueError(f"axes must be positive, got {tuple(a.tolist())}")
    return a


# --------------------------------------------------------------------------- Voigt / Mandel helpers
def _to_mandel(C_voigt):
    """Voigt stiffness (engineering strains) -> Mandel matrix."""
    return C_voigt * np.outer(_W, _W)


def _from_mandel(C_mandel):
    """Mandel matrix -> Voigt stiffness (engineering strains)."""
    return C_mandel / np.outer(_W, _W)


def _iso_mandel(K, G):
    return 3.0 * K * _J + 2.0 * G * _K


def _E_nu(K, G):  # noqa: N802 - the symbols of the texts
    return 9.0 * K * G / (3.0 * K + G), (3.0 * K - 2.0 * G) / (2.0 * (3.0 * K + G))


def _K_G(E, nu):  # noqa: N802 - the symbols of the texts
    return E / (3.0 * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


# --------------------------------------------------------------------------- isotropic helpers
def iso_stiffness(E, nu):
    """Stiffness matrix of an isotropic solid in Voigt notation.

    Parameters
    ----------
    E : float
        Young's modulus, positive.
    nu : float
        Poisson's ratio, in the open interval (-1, 0.5).

    Returns
    -------
    C : (6, 6) float
        Order ``11, 22, 33, 23, 13, 12`` with engineering shear strains: ``C[i, i] = lambda + 2 G`` and
        ``C[i, j] = lambda`` for the normal block, ``C[k, k] = G`` for the shear block.

    Raises
    ------
    ValueError
        If ``E`` is not a positive finite scalar or ``nu`` is not in (-1, 0.5).

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import iso_stiffness
    >>> iso_stiffness(1.0, 0.25)[[0, 0, 3], [0, 1, 3]]
    array([1.2, 0.4, 0.4])
    """
    E = float(_check_positive("E", _scalar("E", E)))
    nu = float(_check_poisson("nu", np.asarray(_scalar("nu", nu))))
    K, G = _K_G(E, nu)
    return _from_mandel(_iso_mandel(K, G))


def bulk_shear(E, nu):
    """Bulk and shear moduli from Young's modulus and Poisson's ratio.

    Parameters
    ----------
    E : float or array_like
        Young's modulus, positive.
    nu : float or array_like
        Poisson's ratio in (-1, 0.5); broadcast against ``E``.

    Returns
    -------
    K, G : float or ndarray
        ``K = E / (3 (1 - 2 nu))``, ``G = E / (2 (1 + nu))``.

    Raises
    ------
    ValueError
        If ``E`` is not positive and finite or ``nu`` is not in (-1, 0.5).

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import bulk_shear
    >>> [round(m, 6) for m in bulk_shear(25000.0, 0.2)]
    [13888.888889, 10416.666667]
    """
    E = _check_positive("E", _real("E", E))
    nu = _check_poisson("nu", _real("nu", nu))
    K, G = _K_G(E, nu)
    return _out(K), _out(G)


def young_poisson(K, G):
    """Young's modulus and Poisson's ratio from the bulk and shear moduli.

    Parameters
    ----------
    K, G : float or array_like
        Bulk and shear moduli, positive; broadcast together.

    Returns
    -------
    E, nu : float or ndarray
        ``E = 9 K G / (3 K + G)``, ``nu = (3 K - 2 G) / (2 (3 K + G))`` (in (-1, 0.5) for positive moduli).

    Raises
    ------
    ValueError
        If ``K`` or ``G`` is not positive and finite.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import young_poisson
    >>> young_poisson(5.0, 3.0)
    (7.5, 0.25)
    """
    K = _check_positive("K", _real("K", K))
    G = _check_positive("G", _real("G", G))
    E, nu = _E_nu(K, G)
    return _out(E), _out(nu)


def isotropic_fit(C):
    """Closest isotropic stiffness to a (6, 6) Voigt stiffness, and the relative size of the remainder.

    The distance is the Frobenius norm of the fourth-order tensor, ``||T||^2 = T_ijkl T_ijkl``, i.e. the
    Euclidean norm of the **Mandel** matrix; in terms of the Voigt matrix (engineering strains) the squared
    entries carry the weights 1 (normal-normal block), 2 (normal-shear blocks) and 4 (shear-shear block).
    The closest isotropic tensor is the orthogonal projection onto ``span{J, K}``:
    ``3 K_bulk = J::C`` and ``2 G = K::C / 5``, which is the Voigt average

    ``K_bulk = (C11 + C22 + C33 + 2 (C12 + C13 + C23)) / 9``,
    ``G = (C11 + C22 + C33 - (C12 + C13 + C23) + 3 (C44 + C55 + C66)) / 15``.

    The projection commutes with rotations, so the result does not depend on the frame of ``C``.

    Parameters
    ----------
    C : (6, 6) float
        Stiffness in Voigt notation, order ``11, 22, 33, 23, 13, 12``, engineering shear strains. Symmetry is
        not required (the projection is defined for any matrix).

    Returns
    -------
    fit : dict
        ``K``, ``G``, ``E``, ``nu`` (floats) of the closest isotropic tensor, and ``anisotropy`` =
        ``||C - C_iso|| / ||C||`` in the same (Mandel/Frobenius) norm: 0 for an isotropic ``C``, invariant
        under rotations of ``C``.

    Raises
    ------
    ValueError
        If ``C`` is not a finite (6, 6) array, or if its isotropic part is not positive definite
        (``K <= 0`` or ``G <= 0``).

    References
    ----------
    .. [1] M. Moakher, A. N. Norris, "The closest elastic tensor of arbitrary symmetry to an elasticity tensor
       of lower symmetry", J. Elasticity 85 (2006) 215-263.
    .. [2] J. T. Browaeys, S. Chevrot, "Decomposition of the elastic tensor and geophysical applications",
       Geophys. J. Int. 159 (2004) 667-678.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import iso_stiffness, isotropic_fit
    >>> fit = isotropic_fit(iso_stiffness(70000.0, 0.2))
    >>> round(fit["E"], 9), round(fit["nu"], 12), fit["anisotropy"] < 1e-15
    (70000.0, 0.2, True)
    """
    C = _real("C", C)
    if C.shape != (6, 6):
        raise ValueError(f"C must have shape (6, 6), got {C.shape}")
    Cm = _to_mandel(C)
    K = float(np.sum(_J * Cm)) / 3.0
    G = float(np.sum(_K * Cm)) / 10.0
    if not (K > 0 and G > 0):
        raise ValueError(f"the isotropic part of C is not positive definite (K = {float(K)!r}, G = {float(G)!r})")
    norm = np.linalg.norm(Cm)
    aniso = float(np.linalg.norm(Cm - _iso_mandel(K, G)) / norm)
    E, nu = _E_nu(K, G)
    return dict(K=K, G=G, E=float(E), nu=float(nu), anisotropy=aniso)


# --------------------------------------------------------------------------- bounds
def _two_phase(K1, G1, K2, G2, f2):
    K1 = _check_positive("K1", _real("K1", K1))
    G1 = _check_positive("G1", _real("G1", G1))
    K2 = _check_positive("K2", _real("K2", K2))
    G2 = _check_positive("G2", _real("G2", G2))
    f2 = _check_fraction("f2", _real("f2", f2))
    try:
        return np.broadcast_arrays(K1, G1, K2, G2, f2)
    except ValueError:
        raise ValueError("K1, G1, K2, G2 and f2 do not broadcast together") from None


def _with_E(d, lo, hi):  # noqa: N802 - the symbols of the texts
    """Add E bounds: E = 9 K G / (3 K + G) increases with K and with G."""
    d[f"E_{lo}"] = _E_nu(d[f"K_{lo}"], d[f"G_{lo}"])[0]
    d[f"E_{hi}"] = _E_nu(d[f"K_{hi}"], d[f"G_{hi}"])[0]
    return {k: _out(v) for k, v in d.items()}


def voigt_reuss(K1, G1, K2, G2, f2):
    """Voigt (uniform strain) and Reuss (uniform stress) bounds for a two-phase isotropic composite.

    Parameters
    ----------
    K1, G1 : float or array_like
        Bulk and shear moduli of phase 1 (volume fraction ``1 - f2``), positive.
    K2, G2 : float or array_like
        Bulk and shear moduli of phase 2, positive.
    f2 : float or array_like
        Volume fraction of phase 2, in [0, 1]. All arguments broadcast together.

    Returns
    -------
    bounds : dict
        ``K_reuss <= K_voigt``, ``G_reuss <= G_voigt`` (arithmetic / harmonic means) and ``E_reuss``,
        ``E_voigt`` computed from them (valid bounds on an isotropic effective E, since E increases with K and
        G). Floats for scalar input, arrays otherwise.

    Raises
    ------
    ValueError
        If a modulus is not positive and finite, ``f2`` is not in [0, 1] or the shapes do not broadcast.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import voigt_reuss
    >>> b = voigt_reuss(1.0, 1.0, 3.0, 3.0, 0.5)
    >>> b["K_reuss"], b["K_voigt"]
    (1.5, 2.0)
    """
    K1, G1, K2, G2, f2 = _two_phase(K1, G1, K2, G2, f2)
    f1 = 1.0 - f2
    d = dict(K_reuss=1.0 / (f1 / K1 + f2 / K2), K_voigt=f1 * K1 + f2 * K2,
             G_reuss=1.0 / (f1 / G1 + f2 / G2), G_voigt=f1 * G1 + f2 * G2)
    return _with_E(d, "reuss", "voigt")


def _zeta(K, G):
    return G / 6.0 * (9.0 * K + 8.0 * G) / (K + 2.0 * G)


def _hs_kernel(K1, G1, K2, G2, f2, K_ref, G_ref):
    """HS-type estimate with comparison medium (K_ref, G_ref) (= Mori-Tanaka for spheres if ref = matrix)."""
    f1 = 1.0 - f2
    a = 4.0 / 3.0 * G_ref
    z = _zeta(K_ref, G_ref)
    K = 1.0 / (f1 / (K1 + a) + f2 / (K2 + a)) - a
    G = 1.0 / (f1 / (G1 + z) + f2 / (G2 + z)) - z
    return K, G


def hashin_shtrikman(K1, G1, K2, G2, f2):
    """Hashin-Shtrikman bounds for a two-phase isotropic composite (any phase ordering).

    With the comparison medium ``(K0, G0)``, ``K_HS = [sum_r f_r / (K_r + 4 G0 / 3)]^-1 - 4 G0 / 3`` and
    ``G_HS = [sum_r f_r / (G_r + z0)]^-1 - z0`` with ``z0 = G0 (9 K0 + 8 G0) / (6 (K0 + 2 G0))``. The lower
    bounds use the smallest moduli of the two phases, the upper bounds the largest (Walpole's form), so the
    result is well ordered whichever phase is the stiffer one; for well-ordered phases (one phase stiffer in
    both K and G) these are the original Hashin-Shtrikman bounds, otherwise Walpole's (still rigorous) bounds.

    Parameters
    ----------
    K1, G1 : float or array_like
        Bulk and shear moduli of phase 1 (volume fraction ``1 - f2``), positive.
    K2, G2 : float or array_like
        Bulk and shear moduli of phase 2, positive.
    f2 : float or array_like
        Volume fraction of phase 2, in [0, 1]. All arguments broadcast together.

    Returns
    -------
    bounds : dict
        ``K_lower, K_upper, G_lower, G_upper, E_lower, E_upper``; ``E_lower = E(K_lower, G_lower)`` and
        ``E_upper = E(K_upper, G_upper)`` (valid because E increases with K and G). Floats for scalar input,
        arrays otherwise.

    Raises
    ------
    ValueError
        If a modulus is not positive and finite, ``f2`` is not in [0, 1] or the shapes do not broadcast.

    See Also
    --------
    voigt_reuss, mori_tanaka

    References
    ----------
    .. [1] Z. Hashin, S. Shtrikman, "A variational approach to the theory of the elastic behaviour of
       multiphase materials", J. Mech. Phys. Solids 11 (1963) 127-140.
    .. [2] L. J. Walpole, "On bounds for the overall elastic moduli of inhomogeneous systems - I",
       J. Mech. Phys. Solids 14 (1966) 151-162.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import hashin_shtrikman
    >>> b = hashin_shtrikman(13888.9, 10416.7, 38888.9, 29166.7, 0.3)   # 25 and 70 GPa, nu = 0.2
    >>> round(b["E_lower"]), round(b["E_upper"])
    (33282, 35138)
    """
    K1, G1, K2, G2, f2 = _two_phase(K1, G1, K2, G2, f2)
    Kmin, Kmax = np.minimum(K1, K2), np.maximum(K1, K2)
    Gmin, Gmax = np.minimum(G1, G2), np.maximum(G1, G2)
    K_lo, G_lo = _hs_kernel(K1, G1, K2, G2, f2, Kmin, Gmin)    # K bound uses G0 only, G bound (K0, G0)
    K_hi, G_hi = _hs_kernel(K1, G1, K2, G2, f2, Kmax, Gmax)
    d = dict(K_lower=K_lo, K_upper=K_hi, G_lower=G_lo, G_upper=G_hi)
    return _with_E(d, "lower", "upper")


# --------------------------------------------------------------------------- Eshelby tensor
def _series(m, n, x):
    """J_{m,n}(x) = int_0^1 t^(2m) (1 - x t^2)^(-n) dt = sum_k (n)_k / k! x^k / (2m + 2k + 1), for x <= 0.5."""
    total, c, xk = 0.0, 1.0, 1.0
    for k in range(TOL.series_terms):
        total += c * xk / (2 * m + 2 * k + 1)
        c *= (n + k) / (k + 1)
        xk *= x
    return total


def _integrals_sphere(a):
    I = np.full(3, _FOUR_PI / 3.0)
    Iij = np.full((3, 3), _FOUR_PI / (5.0 * a * a))
    return I, Iij


def _integrals_prolate(a, b):
    """a > b = c (sorted). Mura (1987) eq. (11.22); Taylor series near the sphere to avoid cancellation."""
    x = 1.0 - (b / a) ** 2
    if x <= TOL.series_max_x:
        I1 = _FOUR_PI * (1.0 - x) * _series(1, 1.0, x)
        I12 = _FOUR_PI * (1.0 - x) / a ** 2 * _series(2, 2.0, x)
    else:
        e = np.sqrt(x)
        I1 = _FOUR_PI * (1.0 - x) * (np.arctanh(e) - e) / e ** 3
        I12 = ((_FOUR_PI - I1) / 2.0 - I1) / (a * a * x)
    I2 = (_FOUR_PI - I1) / 2.0
    I11 = (_FOUR_PI / a ** 2 - 2.0 * I12) / 3.0
    I22 = np.pi / b ** 2 - I12 / 4.0                    # = I33 = I23
    I = np.array([I1, I2, I2])
    Iij = np.array([[I11, I12, I12], [I12, I22, I22], [I12, I22, I22]])
    return I, Iij


def _integrals_oblate(a, c):
    """a = b > c (sorted). Mura (1987) eq. (11.23); Taylor series near the sphere to avoid cancellation."""
    x = 1.0 - (c / a) ** 2
    r = np.sqrt(1.0 - x)                                 # = c / a
    if x <= TOL.series_max_x:
        I1 = _FOUR_PI * r * _series(1, 0.5, x)
        I13 = _FOUR_PI * r / a ** 2 * _series(2, 1.5, x)
    else:
        e = np.sqrt(x)
        I1 = _FOUR_PI * r * (np.arcsin(e) - e * r) / (2.0 * e ** 3)
        I13 = ((_FOUR_PI - 2.0 * I1) - I1) / (a * a * x)
    I3 = _FOUR_PI - 2.0 * I1
    I11 = np.pi / a ** 2 - I13 / 4.0                    # = I22 = I12
    I33 = (_FOUR_PI / c ** 2 - 2.0 * I13) / 3.0
    I = np.array([I1, I1, I3])
    Iij = np.array([[I11, I11, I13], [I11, I11, I13], [I13, I13, I33]])
    return I, Iij


def _integrals_quadrature(axes):
    """Mura's integrals for any ellipsoid by the trapezoid rule in u = ln(s).

    ``I_i = 2 pi abc int_0^inf ds / ((a_i^2 + s) D(s))`` and
    ``I_ij = 2 pi abc int_0^inf ds / ((a_i^2 + s)(a_j^2 + s) D(s))``, ``D = sqrt((a^2+s)(b^2+s)(c^2+s))``.
    With ``s = e^u`` the integrands are analytic in the strip ``|Im u| < pi`` and decay exponentially at both
    ends, so the trapezoid rule converges exponentially (error ~ exp(-pi^2 / h)) for any aspect ratio.
    """
    amax = axes.max()
    al2 = (axes / amax) ** 2                             # scaled so that the largest semi-axis is 1
    h = TOL.quad_step
    u = np.arange(np.log(al2.min()) - TOL.quad_below, TOL.quad_above + h, h)
    s = np.exp(u)
    d = al2[:, None] + s[None, :]                        # (3, n)
    w = (2.0 * np.pi * h * np.sqrt(al2.prod())) * s / np.sqrt(d.prod(axis=0))
    inv = 1.0 / d
    I = inv @ w
    Iij = np.einsum("in,jn,n->ij", inv, inv, w) / amax ** 2
    return I, Iij


def _integrals(axes, method):
    """(I (3,), Iij (3, 3)) for semi-axes in the given order."""
    if method == "quadrature":
        return _integrals_quadrature(axes)
    perm = np.argsort(-axes, kind="stable")
    a, b, c = axes[perm]
    tol = TOL.same_axis_rtol * a
    ab, bc = a - b <= tol, b - c <= tol
    if ab and bc:
        I_s, Iij_s = _integrals_sphere(a)
    elif bc:
        I_s, Iij_s = _integrals_prolate(a, b)
    elif ab:
        I_s, Iij_s = _integrals_oblate(a, c)
    elif method == "closed":
        raise ValueError(f"method='closed' needs a sphere or a spheroid, got axes {tuple(axes.tolist())}")
    else:
        return _integrals_quadrature(axes)
    I = np.empty(3)
    Iij = np.empty((3, 3))
    I[perm] = I_s
    Iij[np.ix_(perm, perm)] = Iij_s
    return I, Iij


def _eshelby_kernel(nu, axes, method="auto"):
    """Eshelby tensor (6, 6), Voigt strain-to-strain (= Mandel in the principal frame), unvalidated."""
    I, Iij = _integrals(axes, method)
    a2 = axes * axes
    p = 1.0 / (8.0 * np.pi * (1.0 - nu))
    q = 1.0 - 2.0 * nu
    S = np.zeros((6, 6))
    for i in range(3):
        for j in range(3):
            if i == j:
                S[i, i] = p * (3.0 * a2[i] * Iij[i, i] + q * I[i])
            else:
                S[i, j] = p * (a2[j] * Iij[i, j] - q * I[i])
    for k, i, j in _SHEAR_PAIRS:
        S[k, k] = p * ((a2[i] + a2[j]) * Iij[i, j] + q * (I[i] + I[j]))     # = 2 S_ijij
    return S


def eshelby_tensor(nu, axes=(1.0, 1.0, 1.0), method="auto"):
    """Eshelby tensor of an ellipsoidal inclusion in an isotropic matrix, in its principal frame.

    ``S`` gives the uniform strain inside the ellipsoid ``x1^2/a1^2 + x2^2/a2^2 + x3^2/a3^2 <= 1`` caused by
    a uniform eigenstrain in it, ``e = S e*`` (Mura 1987, eqs. 11.16-11.19 in terms of the integrals ``I_i``,
    ``I_ij``).

    Parameters
    ----------
    nu : float
        Poisson's ratio of the matrix, in (-1, 0.5).
    axes : (3,) float, optional
        Semi-axes ``(a1, a2, a3)`` along ``x1, x2, x3``, positive, any order (default: a sphere). Only the
        ratios matter.
    method : {"auto", "closed", "quadrature"}, optional
        ``"auto"`` (default): closed form for spheres and spheroids (semi-axes equal within a relative 1e-12),
        quadrature for tri-axial ellipsoids. ``"closed"``: closed form, error for a tri-axial ellipsoid.
        ``"quadrature"``: the numerical integrals whatever the shape (for checks).

    Returns
    -------
    S : (6, 6) float
        Voigt order ``11, 22, 33, 23, 13, 12``, mapping engineering strains to engineering strains, so
        ``S[i, j] = S_iijj`` (i, j < 3) and ``S[3, 3] = 2 S_2323`` etc.; all other entries are zero in the
        principal frame. ``S`` has the minor but in general not the major symmetry (``S_1122 != S_2211``).
        Identities: ``trace(S) = S_ijij = 3`` and ``sum_(i,j<3) S_iijj = (1 + nu) / (1 - nu)``.

    Raises
    ------
    ValueError
        If ``nu`` is not in (-1, 0.5), ``axes`` is not three positive finite numbers, ``method`` is unknown,
        or ``method="closed"`` is asked for a tri-axial ellipsoid.

    Notes
    -----
    *Spheroids*: Mura's closed forms (``arctanh`` for prolate, ``arcsin`` for oblate), replaced by their
    Taylor series in ``e^2 = 1 - (minor/major)^2`` for ``e^2 <= 0.5`` so that near-spheres keep full
    accuracy. *Tri-axial*: the Mura integrals ``I_i``, ``I_ij`` over ``s in (0, inf)`` are computed by the
    trapezoid rule in ``u = ln s`` (step 0.25, ~250 + 8 ln(a_max/a_min) nodes); the integrands are analytic in
    a strip and decay exponentially, so the rule converges exponentially; the entries of ``S`` agree with the
    spheroid closed forms and with Carlson's ``R_D`` to about 1e-14 (tested to 1e-12).

    References
    ----------
    .. [1] J. D. Eshelby, "The determination of the elastic field of an ellipsoidal inclusion, and related
       problems", Proc. R. Soc. Lond. A 241 (1957) 376-396.
    .. [2] T. Mura, "Micromechanics of Defects in Solids", 2nd ed., Martinus Nijhoff (1987), section 11.
    .. [3] L. N. Trefethen, J. A. C. Weideman, "The exponentially convergent trapezoidal rule", SIAM Rev. 56
       (2014) 385-458.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import eshelby_tensor
    >>> S = eshelby_tensor(0.2)
    >>> round(float(S[0, 0]), 12), round((7 - 5 * 0.2) / (15 * 0.8), 12)
    (0.5, 0.5)
    """
    nu = float(_check_poisson("nu", np.asarray(_scalar("nu", nu))))
    axes = _check_axes(axes)
    if method not in ("auto", "closed", "quadrature"):
        raise ValueError(f"method must be 'auto', 'closed' or 'quadrature', got {method!r}")
    return _eshelby_kernel(nu, axes, method)


# --------------------------------------------------------------------------- Mori-Tanaka
def _dilute_concentration(Km, Gm, Ki, Gi, S_mandel):
    """A = [I + S Cm^-1 (Ci - Cm)]^-1 (Mandel), the strain concentration of one inclusion in the matrix."""
    Cm_inv = _iso_mandel(1.0 / (9.0 * Km), 1.0 / (4.0 * Gm))       # 3 (1/9K) J + 2 (1/4G) K = Cm^-1
    dC = _iso_mandel(Ki - Km, Gi - Gm)
    return np.linalg.inv(np.eye(6) + S_mandel @ Cm_inv @ dC)


def _mori_tanaka_kernel(Km, Gm, Ki, Gi, f, axes, orientation):
    """Returns (C Voigt (6, 6), K, G, anisotropy); K, G of the isotropic projection when aligned."""
    num = (3.0 * Km - 2.0 * Gm) / (2.0 * (3.0 * Km + Gm))
    S = _eshelby_kernel(num, axes)                       # principal frame: Voigt == Mandel
    A = _dilute_concentration(Km, Gm, Ki, Gi, S)
    fm = 1.0 - f
    if orientation == "random":
        # Haar average over SO(3) = orthogonal projection onto span{J, K} (exact, see mori_tanaka Notes)
        alpha = float(np.sum(_J * A))
        beta = float(np.sum(_K * A)) / 5.0
        K = (fm * Km + f * Ki * alpha) / (fm + f * alpha)
        G = (fm * Gm + f * Gi * beta) / (fm + f * beta)
        return _from_mandel(_iso_mandel(K, G)), K, G, 0.0
    Cm, Ci = _iso_mandel(Km, Gm), _iso_mandel(Ki, Gi)
    C = (fm * Cm + f * Ci @ A) @ np.linalg.inv(fm * np.eye(6) + f * A)
    K = float(np.sum(_J * C)) / 3.0
    G = float(np.sum(_K * C)) / 10.0
    aniso = float(np.linalg.norm(C - _iso_mandel(K, G)) / np.linalg.norm(C))
    return _from_mandel(C), K, G, aniso


def mori_tanaka(Em, num, Ei, nui, f, axes=(1.0, 1.0, 1.0), orientation="random"):
    """Mori-Tanaka estimate for an isotropic matrix with ellipsoidal isotropic inclusions.

    Benveniste's formulation: ``C = (fm Cm + fi Ci <A>) (fm I + fi <A>)^-1`` with ``fm = 1 - fi`` and the
    dilute strain-concentration tensor ``A = [I + S Cm^-1 (Ci - Cm)]^-1`` (``S`` the Eshelby tensor of the
    inclusion shape in the matrix); ``<A>`` is ``A`` itself for aligned inclusions and its average over
    uniformly random rotations otherwise.

    Parameters
    ----------
    Em, num : float
        Young's modulus (positive) and Poisson's ratio (in (-1, 0.5)) of the matrix.
    Ei, nui : float
        Young's modulus and Poisson's ratio of the inclusions.
    f : float
        Volume fraction of the inclusions, in [0, 1].
    axes : (3,) float, optional
        Semi-axes of the inclusions (only the ratios matter), positive; default spheres.
    orientation : {"random", "aligned"}, optional
        ``"random"`` (default): uniformly random orientations, isotropic result. ``"aligned"``: every inclusion
        has semi-axis k along ``x_k``.

    Returns
    -------
    result : dict
        ``C`` (6, 6) Voigt stiffness (order ``11, 22, 33, 23, 13, 12``, engineering shear strains); ``K``,
        ``G``, ``E``, ``nu`` -- the moduli of ``C`` if isotropic (random orientation or spheres), otherwise of
        its closest isotropic tensor (:func:`isotropic_fit`); ``anisotropy`` -- the relative norm of
        ``C - C_iso`` (0 for random orientation).

    Raises
    ------
    ValueError
        If a modulus is not positive and finite, a Poisson ratio is not in (-1, 0.5), ``f`` is not in
        [0, 1], ``axes`` is not three positive finite numbers or ``orientation`` is unknown.

    Notes
    -----
    The orientation average of a fourth-order tensor with minor symmetries is the orthogonal (Frobenius)
    projection onto the isotropic tensors ``span{J, K}``: ``<A> = (J::A) J + (K::A / 5) K``, for ``A`` without
    major symmetry too. This is the exact Haar integral over SO(3), not a sampled one (the tests check it
    against the 60 rotations of the icosahedral group, an exact rule for tensors of rank <= 5, and against
    seeded random rotations). For spheres ``A`` is isotropic and the result is the closed-form Mori-Tanaka
    estimate, equal to the Hashin-Shtrikman bound that uses the matrix as comparison medium (the lower bound
    when the matrix is the softer phase). For aligned non-spherical inclusions ``C`` is anisotropic (and
    symmetric, to rounding).

    References
    ----------
    .. [1] T. Mori, K. Tanaka, "Average stress in matrix and average elastic energy of materials with
       misfitting inclusions", Acta Metall. 21 (1973) 571-574.
    .. [2] Y. Benveniste, "A new approach to the application of Mori-Tanaka's theory in composite materials",
       Mech. Mater. 6 (1987) 147-157.
    .. [3] G. J. Weng, "Some elastic properties of reinforced solids, with special reference to isotropic ones
       containing spherical inclusions", Int. J. Eng. Sci. 22 (1984) 845-856.

    Examples
    --------
    >>> from freecad.mesopack.core.micromech import mori_tanaka
    >>> r = mori_tanaka(25000.0, 0.2, 70000.0, 0.2, 0.3)
    >>> round(r["E"], 3)
    33282.209
    """
    Em = _check_positive("Em", np.asarray(_scalar("Em", Em)))
    Ei = _check_positive("Ei", np.asarray(_scalar("Ei", Ei)))
    num = _check_poisson("num", np.asarray(_scalar("num", num)))
    nui = _check_poisson("nui", np.asarray(_scalar("nui", nui)))
    f = float(_check_fraction("f", np.asarray(_scalar("f", f))))
    axes = _check_axes(axes)
    if orientation not in ("random", "aligned"):
        raise ValueError(f"orientation must be 'random' or 'aligned', got {orientation!r}")
    Km, Gm = _K_G(float(Em), float(num))
    Ki, Gi = _K_G(float(Ei), float(nui))
    C, K, G, aniso = _mori_tanaka_kernel(Km, Gm, Ki, Gi, f, axes, orientation)
    E, nu = _E_nu(K, G)
    return dict(C=C, E=float(E), nu=float(nu), K=float(K), G=float(G), anisotropy=aniso)
