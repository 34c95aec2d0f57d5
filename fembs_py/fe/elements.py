"""Vectorized tet4/tet10 element kernels (isotropic linear elasticity, consistent mass).

Reference tetrahedron with vertices (0,0,0), (1,0,0), (0,1,0), (0,0,1); barycentric
L0 = 1 - xi - eta - zeta, L1 = xi, L2 = eta, L3 = zeta. Local node order is meshio's
(vertices, then mid-edge nodes on (0,1), (1,2), (2,0), (0,3), (1,3), (2,3)).
Quadrature rules come from scikit-fem. All kernels are batched over elements:
no Python loop over elements. The one tet library of fembs: stiffness and mass here, the
initial-stress (geometric) stiffness in :mod:`fembs_py.geometric.kernel` on the same shape
functions, rules, Jacobians and Lame parameters.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import MaterialError
from ..mesh.model import TET10_EDGES

#: Quadrature degree of the stiffness (tet10: gradients are linear, so degree 2
#: is exact for straight-sided elements) and of the mass (N_a N_b: degree 4 for tet10).
STIFFNESS_DEGREE = {4: 1, 10: 2}
MASS_DEGREE = {4: 2, 10: 4}
#: ... and of the initial-stress matrix ``grad N . sigma . grad N`` (tet10: cubic on
#: straight-sided elements, sigma linear; tet4: constant).
GEOMETRIC_DEGREE = {4: 1, 10: 3}

_DL = np.array([[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def shape_functions(nn: int, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions and reference gradients at points ``X`` (3, nq).

    Returns
    -------
    N
        (nq, nn) values.
    dN
        (nq, nn, 3) derivatives with respect to (xi, eta, zeta).
    """
    xi, eta, zeta = X
    L = np.stack([1.0 - xi - eta - zeta, xi, eta, zeta], axis=1)  # (nq, 4)
    if nn == 4:
        return L, np.broadcast_to(_DL, (X.shape[1], 4, 3)).copy()
    nq = X.shape[1]
    N = np.empty((nq, 10))
    dN = np.empty((nq, 10, 3))
    N[:, :4] = L * (2 * L - 1)
    dN[:, :4] = (4 * L - 1)[:, :, None] * _DL[None]
    for k, (i, j) in enumerate(TET10_EDGES):
        N[:, 4 + k] = 4 * L[:, i] * L[:, j]
        dN[:, 4 + k] = 4 * (L[:, i, None] * _DL[j] + L[:, j, None] * _DL[i])
    return N, dN


@lru_cache(maxsize=None)
def rule(nn: int, degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shape functions ``N`` (nq, nn), reference gradients ``dN`` (nq, nn, 3) and weights
    ``W`` (nq,) (sum 1/6) of scikit-fem's tet rule exact to ``degree``."""
    from skfem.quadrature import get_quadrature
    from skfem.refdom import RefTet

    X, W = get_quadrature(RefTet, degree)
    N, dN = shape_functions(nn, X)
    return N, dN, W


def lame_arrays(lam, mu, ne: int) -> tuple[np.ndarray, np.ndarray]:
    """Lame constants [Pa] broadcast to (ne,), checked: mu > 0 and 3 lam + 2 mu > 0 (that is,
    E > 0 and -1 < nu < 0.5), finite; a :class:`MaterialError` otherwise."""
    lam = np.broadcast_to(np.asarray(lam, dtype=float), (ne,))
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (ne,))
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(mu)) and np.all(mu > 0)
            and np.all(3.0 * lam + 2.0 * mu > 0)):
        raise MaterialError("need finite Lame constants with mu > 0 and 3 lam + 2 mu > 0 [Pa] "
                            "(E > 0, -1 < nu < 0.5) for every element")
    return lam, mu


def jacobian(x: np.ndarray, dN: np.ndarray) -> np.ndarray:
    """J (e, q, 3, 3), ``J_ij = dx_i/dxi_j``, for element node coords x (e, nn, 3) [m] and
    reference gradients dN (q, nn, 3)."""
    return np.einsum("eai,qaj->eqij", x, dN)


def gradients(J: np.ndarray, dN: np.ndarray) -> np.ndarray:
    """Physical shape-function gradients (e, q, nn, 3) [1/m] from the Jacobians J (regular)."""
    return np.einsum("qaj,eqji->eqai", dN, np.linalg.inv(J))


def jacobians(x: np.ndarray, dN: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """detJ (e, q), signed, and physical gradients (e, q, nn, 3) [1/m] for element node
    coords x (e, nn, 3) [m] and reference gradients dN (q, nn, 3)."""
    J = jacobian(x, dN)
    return np.linalg.det(J), gradients(J, dN)


def stiffness_blocks(x: np.ndarray, lam: np.ndarray | float, mu: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Element stiffness matrices as 3x3 node blocks.

    Parameters
    ----------
    x
        Element node coordinates [m], (e, nn, 3).
    lam, mu
        Lame constants [Pa], scalars or (e,).

    Returns
    -------
    K
        (e, nn, nn, 3, 3) [N/m]; K[e, a, b, i, j] couples u_{a,i} and u_{b,j}.
    detJ
        (e, q) Jacobian determinants at the stiffness quadrature points (for checks).
    """
    nn = x.shape[1]
    _, dN, W = rule(nn, STIFFNESS_DEGREE[nn])
    det, G = jacobians(x, dN)
    wdet = det * W[None, :]
    lam = np.broadcast_to(np.asarray(lam, dtype=float), (len(x),))
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (len(x),))
    # A[e, a, i, b, j] = sum_q w detJ G_ai G_bj, as one batched matmul over (a i) x (b j).
    e, q = det.shape
    Gf = G.reshape(e, q, nn * 3)
    A = np.matmul((Gf * wdet[:, :, None]).transpose(0, 2, 1), Gf).reshape(e, nn, 3, nn, 3)
    S = np.einsum("eaibi->eab", A)  # sum_q w detJ G_a . G_b
    K = lam[:, None, None, None, None] * A.transpose(0, 1, 3, 2, 4)  # [e,a,b,i,j] = G_ai G_bj
    K += mu[:, None, None, None, None] * A.transpose(0, 1, 3, 4, 2)  # G_aj G_bi
    K += (mu[:, None, None] * S)[..., None, None] * np.eye(3)
    return K, det


def scalar_mass(x: np.ndarray, rho: np.ndarray | float) -> np.ndarray:
    """Scalar consistent mass m_ab = int rho N_a N_b dV [kg], (e, nn, nn).

    The 3x3 block of the full mass matrix between nodes a and b is m_ab * I3.
    """
    nn = x.shape[1]
    N, dN, W = rule(nn, MASS_DEGREE[nn])
    det, _ = jacobians(x, dN)
    rho = np.broadcast_to(np.asarray(rho, dtype=float), (len(x),))
    wdet = det * W[None, :] * rho[:, None]
    return np.einsum("eq,qa,qb->eab", wdet, N, N, optimize=True)
