"""Global assembly of K (3x3 node blocks) and the scalar consistent mass m.

The node-pair sparsity pattern is built once (B^T B of the element-node incidence);
each element entry then lands in its CSR slot (found by binary search within the
row in the compiled kernel, by ``np.searchsorted`` + ``np.bincount`` in the numpy
one), so no COO matrix with 900 entries per tet10 is ever formed. The numpy
kernel works in chunks of elements to bound the memory of its temporaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import FembsError
from .elements import scalar_mass, stiffness_blocks

#: Elements per kernel chunk: ~20 MB of tet10 element blocks per 3k elements.
CHUNK = 4096


@dataclass(frozen=True, eq=False)
class Pattern:
    """Node-pair sparsity in CSR form (``indices`` sorted within each row)."""

    n: int
    indptr: np.ndarray
    indices: np.ndarray

    def slots(self, tets: np.ndarray) -> np.ndarray:
        """Position of (tets[e, a], tets[e, b]) in the CSR data, (e, nn, nn) (numpy path)."""
        rows = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.indptr))
        keys = rows * self.n + self.indices
        want = (tets[:, :, None] * self.n + tets[:, None, :]).ravel()
        return np.searchsorted(keys, want).reshape(tets.shape + (tets.shape[1],))


def node_pattern(tets: np.ndarray, n: int) -> Pattern:
    """CSR pattern of the node graph of ``tets`` (e, nn) on ``n`` nodes.

    Computed as B^T B of the element-node incidence B (a sparse product in C),
    which needs no sort of the e * nn^2 node pairs.
    """
    e, nn = tets.shape
    B = sp.csr_matrix((np.ones(e * nn, dtype=np.float32), tets.ravel(), np.arange(0, e * nn + 1, nn)),
                      shape=(e, n))
    G = (B.T @ B).tocsr()
    G.sort_indices()
    return Pattern(n, G.indptr.astype(np.int64), G.indices.astype(np.int32))


def assemble(points: np.ndarray, tets: np.ndarray, lam: np.ndarray, mu: np.ndarray,
             rho: np.ndarray, pattern: Pattern | None = None,
             kernel: str = "auto") -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray]:
    """Assemble the stiffness K [N/m] (3n x 3n, DOF 3*node+comp) and scalar mass m [kg] (n x n).

    Parameters
    ----------
    points
        (n, 3) node coordinates [m].
    tets
        (e, nn) connectivity, nn = 4 or 10.
    lam, mu, rho
        Per-element Lame constants [Pa] and density [kg/m^3], each (e,).

    Returns
    -------
    K, m, detJ_min
        CSR stiffness, CSR scalar mass and the smallest Jacobian determinant per
        element at the stiffness quadrature points (e,) for checks.
    """
    n = len(points)
    pat = pattern or node_pattern(tets, n)
    nnzb = len(pat.indices)
    kdata = np.zeros((nnzb, 9))
    mdata = np.zeros(nnzb)
    detmin = np.empty(len(tets))
    if kernel == "auto":
        try:
            from . import kernels_numba  # noqa: F401
            kernel = "numba"
        except ImportError:
            kernel = "numpy"
    if kernel == "numba":
        from .elements import MASS_DEGREE, STIFFNESS_DEGREE, rule
        from .kernels_numba import assemble_numba

        nn = tets.shape[1]
        _, dNk, Wk = rule(nn, STIFFNESS_DEGREE[nn])
        Nm, dNm, Wm = rule(nn, MASS_DEGREE[nn])
        assemble_numba(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(tets),
                       np.ascontiguousarray(dNk), np.ascontiguousarray(Wk), np.ascontiguousarray(Nm),
                       np.ascontiguousarray(dNm), np.ascontiguousarray(Wm),
                       np.ascontiguousarray(lam, dtype=float), np.ascontiguousarray(mu, dtype=float),
                       np.ascontiguousarray(rho, dtype=float), pat.indptr, pat.indices, kdata, mdata,
                       detmin)
    elif kernel == "numpy":
        slots = pat.slots(tets)
        for s in range(0, len(tets), CHUNK):
            sl = slice(s, s + CHUNK)
            x = points[tets[sl]]
            Ke, det = stiffness_blocks(x, lam[sl], mu[sl])
            me = scalar_mass(x, rho[sl])
            slot = slots[sl].ravel()
            Kf = Ke.reshape(-1, 9)
            for c in range(9):
                kdata[:, c] += np.bincount(slot, weights=Kf[:, c], minlength=nnzb)
            mdata += np.bincount(slot, weights=me.ravel(), minlength=nnzb)
            detmin[sl] = det.min(axis=1)
    else:
        raise FembsError(f"unknown assembly kernel {kernel!r}; expected 'auto', 'numba' or 'numpy'")
    if kernel == "numba":
        from .kernels_numba import blocks_to_csr

        ip, ind, data = blocks_to_csr(pat.indptr, pat.indices, kdata)
        K = sp.csr_matrix((data, ind, ip), shape=(3 * n, 3 * n))
    else:
        K = sp.bsr_matrix((kdata.reshape(nnzb, 3, 3), pat.indices, pat.indptr), shape=(3 * n, 3 * n)).tocsr()
    m = sp.csr_matrix((mdata, pat.indices, pat.indptr), shape=(n, n))
    return K, m, detmin


def expand_mass(m: sp.spmatrix) -> sp.csr_matrix:
    """Full mass matrix M = m (x) I3 in the interleaved DOF order 3*node+comp [kg]."""
    return sp.kron(m, sp.identity(3, format="csr"), format="csr")
