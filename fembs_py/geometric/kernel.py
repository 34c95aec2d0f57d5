"""Element kernels: stresses and initial-stress (geometric) stiffness of tetrahedra.

All functions take plain arrays and are vectorized over elements (numpy einsum). The
shape functions, quadrature rules, Jacobians, Lame parameters and sparsity pattern are the
element library's (:mod:`fembs_py.fe.elements`, :mod:`fembs_py.fe.assembly`), the same that
build the stiffness and mass.

Node order
----------
Linear tets (4 nodes): vertices 0..3. Quadratic tets (10 nodes): vertices 0..3,
then the mid-edge nodes in the **meshio / VTK order**, which is also the local
order of scikit-fem's ``ElementTetP2`` (checked in the tests)::

    4: (0,1)  5: (1,2)  6: (2,0)  7: (0,3)  8: (1,3)  9: (2,3)

gmsh's native ``.msh`` order swaps the last two (8: (2,3), 9: (1,3)); meshio
permutes gmsh files into the order above when it reads them. Connectivity in gmsh
order can be converted with :func:`to_meshio_order`; :func:`check_tet10_order`
tells the two apart from the geometry of straight-edged elements.

DOF order of assembled vector matrices: node-major interleaved,
``dof = 3 * node + component`` (x=0, y=1, z=2), as everywhere in fembs.

The geometric stiffness is the standard initial-stress matrix

    K_sigma[3a+i, 3b+j] = delta_ij * s_ab,   s_ab = integral grad(N_a)^T sigma grad(N_b) dV,

i.e. ``integral G^T S G dV`` with S the 9x9 block-diagonal stress. Because it is
the scalar matrix ``s`` times I3 (like the consistent mass), we assemble ``s``
(nodes x nodes) and expand with a Kronecker product only where a vector matrix is
needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import MeshError
from ..fe.assembly import node_pattern
from ..fe.elements import GEOMETRIC_DEGREE, gradients, jacobian, lame_arrays, rule
from ..mesh.model import TET10_EDGES

#: Permutation taking gmsh-ordered tet10 connectivity to the meshio order.
GMSH_TO_MESHIO_TET10 = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 8])
#: Mid-edge node -> its two vertices in gmsh's native order (:data:`TET10_EDGES` permuted).
TET10_EDGES_GMSH = tuple(TET10_EDGES[i - 4] for i in GMSH_TO_MESHIO_TET10[4:])


def to_meshio_order(cells: np.ndarray, source: str = "gmsh") -> np.ndarray:
    """Reorder tet10 connectivity from ``source`` ("gmsh" or "meshio") to the meshio order."""
    cells = np.asarray(cells)
    if source == "meshio":
        return cells
    if source == "gmsh":
        return cells[:, GMSH_TO_MESHIO_TET10]
    raise MeshError(f"unknown tet10 node order {source!r}; expected 'gmsh' or 'meshio'")


def check_tet10_order(points: np.ndarray, cells: np.ndarray) -> str:
    """Which tet10 order the mid-edge nodes follow: "meshio", "gmsh" or "unknown".

    Decided by the element whose mid-edge nodes lie closest to the edge midpoints
    (straight-edged meshes match one order exactly).
    """
    points = np.asarray(points, dtype=float)
    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] != 10:
        raise MeshError(f"tet10 connectivity must be (ne, 10), got shape {cells.shape}")
    size = np.linalg.norm(points[cells[:, 1]] - points[cells[:, 0]], axis=1)
    best = {}
    for name, edges in (("meshio", TET10_EDGES), ("gmsh", TET10_EDGES_GMSH)):
        dev = np.zeros(len(cells))
        for k, (i, j) in enumerate(edges):
            mid = 0.5 * (points[cells[:, i]] + points[cells[:, j]])
            dev = np.maximum(dev, np.linalg.norm(points[cells[:, 4 + k]] - mid, axis=1))
        best[name] = float(np.median(dev / np.maximum(size, np.finfo(float).tiny)))
    order = min(best, key=best.get)
    return order if best[order] < 1e-6 else "unknown"


@dataclass(frozen=True)
class ElementGeometry:
    """Shape-function gradients and quadrature weights of a tet mesh, reusable across load cases.

    Attributes
    ----------
    cells
        Connectivity (ne, nnode), meshio order, 0-based.
    grad
        dN_a/dx_k [1/m] at the quadrature points, (ne, nqp, nnode, 3), body frame.
    weight
        Quadrature weight times |det J| [m^3], (ne, nqp).
    n_nodes
        Number of mesh nodes (size of the scalar matrices).
    pattern
        CSR (indptr, indices) of the node graph and the data slot of every element entry,
        shared by all load cases.
    """

    cells: np.ndarray
    grad: np.ndarray
    weight: np.ndarray
    n_nodes: int
    pattern: tuple[np.ndarray, np.ndarray, np.ndarray]


def element_geometry(points: np.ndarray, cells: np.ndarray) -> ElementGeometry:
    """Precompute gradients and weights for tet4 or tet10 elements (meshio order).

    Raises :class:`MeshError` for inverted or degenerate elements, naming them.
    """
    points = np.asarray(points, dtype=float)
    cells = np.asarray(cells, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise MeshError(f"points must be (n, 3), got shape {points.shape}")
    if cells.ndim != 2 or cells.shape[1] not in (4, 10):
        raise MeshError(f"connectivity must be (ne, 4) or (ne, 10), got shape {cells.shape}")
    if cells.size and (cells.min() < 0 or cells.max() >= len(points)):
        raise MeshError("connectivity refers to a node outside the point list")
    _, dref, w = rule(cells.shape[1], GEOMETRIC_DEGREE[cells.shape[1]])
    jac = jacobian(points[cells], dref)
    det = np.linalg.det(jac)
    # A consistently negative det J is a mirrored node order (scikit-fem's tensor meshes have
    # them): the integrals use |det J|. A sign change inside an element or a vanishing det J
    # is a curved element folded over itself, or a flat one.
    scale = np.max(np.abs(det), axis=1)
    bad = np.flatnonzero((np.min(det, axis=1) * np.max(det, axis=1) <= 0.0)
                         | (np.min(np.abs(det), axis=1) <= 1e-12 * scale)
                         | (scale == 0.0))
    if bad.size:
        raise MeshError(
            f"{bad.size} inverted or degenerate elements (0-based ids {bad[:10].tolist()}"
            f"{' ...' if bad.size > 10 else ''}): det J vanishes or changes sign"
        )
    det = np.abs(det)
    grad = gradients(jac, dref)
    pattern = node_pattern(cells, len(points))
    slot = pattern.slots(cells).ravel()
    return ElementGeometry(cells, grad, det * w[None, :], len(points),
                           (pattern.indptr, pattern.indices, slot))


def stresses(geom: ElementGeometry, u: np.ndarray, lam, mu) -> np.ndarray:
    """Cauchy stresses [Pa] at the quadrature points, (ne, nqp, 3, 3), body frame.

    Parameters
    ----------
    geom
        From :func:`element_geometry`.
    u
        Nodal displacements [m], (n_nodes, 3) or flat (3 n_nodes,) interleaved.
    lam, mu
        Lame constants [Pa], scalars or per element (ne,) (as the FE model holds them).
    """
    u = np.asarray(u, dtype=float).reshape(geom.n_nodes, 3)
    ne = len(geom.cells)
    lam, mu = lame_arrays(lam, mu, ne)
    h = np.einsum("eai,eqak->eqik", u[geom.cells], geom.grad)  # du_i/dx_k
    eps = 0.5 * (h + np.swapaxes(h, -1, -2))
    tr = np.trace(eps, axis1=-2, axis2=-1)
    return (lam[:, None, None, None] * tr[..., None, None] * np.eye(3)
            + 2.0 * mu[:, None, None, None] * eps)


def element_geometric_stiffness(geom: ElementGeometry, sigma: np.ndarray) -> np.ndarray:
    """Scalar element initial-stress matrices s_e [N/m], (ne, nnode, nnode).

    ``s_e[a, b] = integral grad(N_a) . sigma . grad(N_b) dV``; the vector element
    matrix is ``kron(s_e, I3)`` in interleaved DOF order.
    """
    ne, nqp, nn, _ = geom.grad.shape
    gs = np.matmul(geom.grad, sigma) * geom.weight[:, :, None, None]  # (ne, nqp, nn, 3)
    a = gs.transpose(0, 2, 1, 3).reshape(ne, nn, 3 * nqp)
    b = geom.grad.transpose(0, 1, 3, 2).reshape(ne, 3 * nqp, nn)
    return np.matmul(a, b)


def assemble_scalar(geom: ElementGeometry, s_e: np.ndarray) -> sp.csr_matrix:
    """Assemble element scalar matrices (ne, nnode, nnode) into a sparse (n_nodes, n_nodes)."""
    indptr, indices, slot = geom.pattern
    data = np.bincount(slot, weights=np.asarray(s_e).ravel(), minlength=len(indices))
    n = geom.n_nodes
    return sp.csr_matrix((data, indices, indptr), shape=(n, n))


def geometric_stiffness_scalar(geom: ElementGeometry, u: np.ndarray, lam, mu) -> sp.csr_matrix:
    """Scalar geometric stiffness s (n_nodes x n_nodes) [N/m] of displacement field ``u``
    (Lame constants ``lam``, ``mu`` [Pa], scalars or per element)."""
    return assemble_scalar(geom, element_geometric_stiffness(geom, stresses(geom, u, lam, mu)))


def expand_vector(s: sp.spmatrix) -> sp.csr_matrix:
    """``kron(s, I3)``: scalar nodal matrix -> vector matrix in interleaved DOF order."""
    return sp.kron(s, sp.identity(3), format="csr")


def project_scalar(s: sp.spmatrix, modes: np.ndarray) -> np.ndarray:
    """``Phi^T kron(s, I3) Phi`` for mode vectors Phi (3 n_nodes, nq) without forming the kron."""
    n = s.shape[0]
    p = np.asarray(modes, dtype=float).reshape(n, 3, -1)
    out = np.zeros((p.shape[2], p.shape[2]))
    for c in range(3):
        out += p[:, c, :].T @ (s @ p[:, c, :])
    return 0.5 * (out + out.T)
