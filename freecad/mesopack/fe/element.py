"""CalculiX's C3D4 and C3D10 tetrahedra for isotropic linear elasticity, vectorised over elements (numpy).

* C3D10: the quadratic tetrahedron with CalculiX's shape functions and its 4-point Gauss rule (weights 1/24),
  taken from :mod:`..fem.fields` (``_shape_derivatives_10``, ``_GP10``), in CalculiX's node order (Gmsh's
  10-node order permuted by :data:`GMSH_TO_CCX10`).
* C3D4: the linear tetrahedron, one integration point (the centroid) with the element's volume as weight.

The element matrices are those CalculiX assembles for ``*ELASTIC`` isotropic materials (the integrand of a
straight-sided C3D10 is quadratic, which the 4-point rule integrates exactly; curved elements get the same
quadrature as CalculiX). Degrees of freedom are node-major: ``3 * node + direction``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GMSH_TO_CCX10", "to_ccx", "gradients", "stiffness", "ip_strains", "lame"]

#: Abaqus/CalculiX C3D10 node order from Gmsh's 10-node tetrahedron (as ``fem.elastic`` writes the input)
GMSH_TO_CCX10 = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8]

_NAT10 = None


def _natural10():
    """The C3D10 shape-function derivatives (n_ip, 10, 3) at CalculiX's Gauss points, and the weights (n_ip,)."""
    global _NAT10
    if _NAT10 is None:
        from ..fem.fields import _GP10, _shape_derivatives_10
        _NAT10 = (np.stack([_shape_derivatives_10(*p) for p in _GP10]), np.full(len(_GP10), 1.0 / 24.0))
    return _NAT10


def to_ccx(tets):
    """Element connectivity in CalculiX's node order (Gmsh's order for 4-node tets is the same)."""
    tets = np.asarray(tets)
    return tets[:, GMSH_TO_CCX10] if tets.shape[1] == 10 else tets


def lame(E, nu):
    """Lame's constants (lambda, mu) of isotropic materials (arrays or floats)."""
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def gradients(nodes, conn):
    """Shape-function gradients and integration weights of elements in CalculiX's node order.

    Returns ``(G, w)``: ``G`` (m, n_ip, n_nodes, 3) the derivatives dN_a/dx_i at each integration point,
    ``w`` (m, n_ip) the weights times the Jacobian determinants (their sum is the element volume; the same as
    :func:`..fem.fields.ip_weights`). Raises ValueError for degenerate elements."""
    x = np.asarray(nodes, float)[conn]
    if conn.shape[1] == 4:
        J = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=2)  # dx_i / dxi_k
        det = np.linalg.det(J)
        if np.any(det == 0):
            raise ValueError(f"{int((det == 0).sum())} elements of zero volume")
        Jinv = np.linalg.inv(J)  # dxi_k / dx_i
        dnat = np.array([[-1.0, -1.0, -1.0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
        G = np.einsum("ak,mki->mai", dnat, Jinv)[:, None]
        return G, (np.abs(det) / 6.0)[:, None]
    if conn.shape[1] != 10:
        raise ValueError(f"elements of {conn.shape[1]} nodes: 4 or 10 expected")
    dnat, wg = _natural10()
    m, ng = len(conn), len(wg)
    G = np.empty((m, ng, 10, 3))
    w = np.empty((m, ng))
    xt = x.transpose(0, 2, 1)
    for g in range(ng):
        J = np.matmul(xt, dnat[g])  # dx_i / dxi_k
        det = np.linalg.det(J)
        if np.any(det == 0):
            raise ValueError(f"{int((det == 0).sum())} elements with a singular Jacobian")
        G[:, g] = np.matmul(dnat[g], np.linalg.inv(J))
        w[:, g] = np.abs(det) * wg[g]
    return G, w


def stiffness(G, w, lam, mu):
    """Element stiffness matrices (m, 3 n, 3 n) of isotropic elements: ``K[a i, b j] = sum_g w (lam G_ai G_bj +
    mu G_aj G_bi + mu delta_ij G_a . G_b)`` (``lam``, ``mu`` per element)."""
    m, ng, nn, _ = G.shape
    Gf = G.reshape(m, ng, 3 * nn)
    A = np.matmul((Gf * w[..., None]).transpose(0, 2, 1), Gf).reshape(m, nn, 3, nn, 3)  # sum_g w G_ai G_bj
    K = lam[:, None, None, None, None] * A
    K += mu[:, None, None, None, None] * A.transpose(0, 1, 4, 3, 2)
    dot = np.einsum("makbk->mab", A)
    for i in range(3):
        K[:, :, i, :, i] += mu[:, None, None] * dot
    return K.reshape(m, 3 * nn, 3 * nn)


def ip_strains(G, ue):
    """Strain tensors (m, n_ip, 3, 3) at the integration points from element displacements ``ue`` (m, n, 3)."""
    H = np.einsum("mgaj,mai->mgij", G, ue)  # du_i / dx_j
    return 0.5 * (H + H.transpose(0, 1, 3, 2))
