"""Craig-Bampton reduction and the second (modal) reduction step of FEMBS.

Coordinates: ``u_bar = [interior (i); boundary (b) = all master DOFs]`` (see
``coupling``). Constraint modes ``Psi = -K_ii^-1 K_ib`` and fixed-interface
normal modes ``K_ii phi = w^2 M_ii phi`` share one factorization of K_ii
(shift-invert with sigma = 0 is exactly K_ii^-1). The CB basis is
``V = [[Psi, Phi], [I, 0]]``; the reduced matrices are ``V^T K V`` and ``V^T M V``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import ReductionError
from .solver import Factor, factorize, leading_upper
from .sparse_product import SparseProduct

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class CBBasis:
    """A Craig-Bampton basis in ``u_bar`` coordinates.

    Attributes
    ----------
    V
        (n_bar, nb + nf) dense: columns 0..nb-1 constraint modes (unit master DOF),
        then nf fixed-interface normal modes (M-normalized).
    K, M
        Reduced stiffness and mass, (nb + nf) square.
    fixed_frequencies
        Fixed-interface eigenfrequencies [Hz] (for ``krylov``: the Ritz values of
        the interior space, approximations of the lowest ones), (nf,).
    factor
        The factorization of K_ii (reusable by later stages).
    method
        ``"krylov"`` (interior columns in Krylov order, block after block) or ``"modes"``.
    block
        Width of one Krylov block (1 for ``modes``): the convergence step.
    """

    V: np.ndarray
    K: np.ndarray
    M: np.ndarray
    nb: int
    fixed_frequencies: np.ndarray
    factor: Factor
    method: str = "krylov"
    block: int = 1


def craig_bampton(K: sp.csr_matrix, M: sp.csr_matrix, nb: int, n_fixed: int,
                  f_fixed: float | None = None, method: str = "krylov",
                  reuse: CBBasis | None = None) -> CBBasis:
    """Craig-Bampton basis with the boundary as the last ``nb`` DOFs.

    Parameters
    ----------
    K, M
        Coupled stiffness [N/m] and mass [kg] in ``u_bar`` coordinates.
    nb
        Number of boundary DOFs (the masters).
    n_fixed
        Number of interior basis vectors (fixed-interface modes).
    f_fixed
        If given (``method="modes"``), also every fixed-interface mode up to this frequency [Hz].
    method
        ``"modes"``: exact fixed-interface normal modes (ARPACK shift-invert,
        one vector solve per iteration). ``"krylov"`` (default): a block Krylov
        space of K_ii^-1 M_ii started from the inertia loads of the constraint
        modes, Rayleigh-Ritz rotated so that its vectors approximate the lowest
        fixed-interface modes. It spans those modes at least as well as the same
        number of exact ones and costs block solves only (measured ~4x faster).
    reuse
        A basis of the same K from an earlier call: its factorization and
        constraint modes are reused (to enlarge the interior basis cheaply).
    """
    n = K.shape[0]
    ni = n - nb
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    # K_ii and M_ii are nearly all of K and M: products go through K and M themselves and
    # the factorization gets the upper triangle only (at 1.28M DOFs each copy is 1.2 GB)
    # (products with dense blocks through MKL's multi-threaded sparse BLAS where it loads)
    Kp, Mp = SparseProduct(K), SparseProduct(M)
    Kii, Mii = InteriorBlock(Kp, ni), InteriorBlock(Mp, ni)
    Kib = K[:ni, ni:]
    if reuse is not None:
        fac, psi = reuse.factor, reuse.V[:ni, :nb]
    else:
        fac = factorize(leading_upper(K, ni), label="interior stiffness K_ii (all masters clamped)", upper=True)
        psi = -fac.solve(Kib.toarray()) if nb else np.zeros((ni, 0))
    # The reduced matrices V^T K V, V^T M V need K V and M V. K V's interior columns are the
    # product K_ii Q the Krylov basis forms anyway for its Ritz values, plus the few master
    # rows K_bi Q: 48 fewer n-row products with K at 12 modes (issue 16). M V is formed
    # directly: the M Q kept beside Q follows Q through Gram-Schmidt's updates, and where
    # the Krylov space is exhausted (a small mesh) those updates cancel to roundoff, which
    # normalization then magnifies: that M Q is no longer M times Q.
    Vb = np.zeros((n, nb))
    Vb[:ni], Vb[ni:] = psi, np.eye(nb)
    KVb, MVb = Kp @ Vb, Mp @ Vb
    k = min(max(n_fixed, 1), ni - 2)
    if method == "modes":
        f, phi = _fixed_modes(Kii, Mii, fac, k, f_fixed)
        Kphi = Kii @ phi
    elif method == "krylov":
        # the inertia loads of the constraint modes, M_ii psi + M_ib: the interior rows of M Vb
        start = MVb[:ni] if nb else np.random.default_rng(0).standard_normal((ni, 6))
        prev = None if reuse is None or reuse.method != "krylov" else reuse.V[:ni, nb:]
        f, phi, Kphi = _krylov_basis(Kii, Mii, fac, k, start, prev, start.shape[1])
    else:
        raise ReductionError(f"unknown Craig-Bampton interior basis {method!r}; expected 'krylov' or 'modes'")
    m = nb + phi.shape[1]
    V, KV, MV = np.zeros((n, m)), np.empty((n, m)), np.empty((n, m))
    V[:, :nb], KV[:, :nb], MV[:, :nb] = Vb, KVb, MVb
    V[:ni, nb:] = phi
    KV[:ni, nb:], KV[ni:, nb:] = Kphi, K[ni:, :ni] @ phi
    MV[:, nb:] = Mp @ V[:, nb:]
    Kr = V.T @ KV
    Mr = V.T @ MV
    return CBBasis(V, 0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T), nb, f, fac, method,
                   start.shape[1] if method == "krylov" else 1)


#: Up to this many interior DOFs, more than a quarter of them as fixed-interface modes are
#: computed densely (LAPACK, ~10 s at 4000): ARPACK needs k well below the matrix size.
DENSE_FIXED_MAX = 4000


def _fixed_modes(Kii, Mii, fac: Factor, k: int, f_fixed: float | None) -> tuple[np.ndarray, np.ndarray]:
    from scipy.sparse.linalg import eigsh

    ni = Kii.shape[0]
    op = fac.operator()
    while True:
        if k > ni // 4 and ni <= DENSE_FIXED_MAX:
            eye = np.eye(ni)
            Kd, Md = Kii @ eye, Mii @ eye
            w2, phi = sla.eigh(0.5 * (Kd + Kd.T), 0.5 * (Md + Md.T), subset_by_index=[0, k - 1])
        else:
            w2, phi = eigsh(Kii.operator(), k=k, M=Mii.operator(), sigma=0.0, OPinv=op, which="LM")
        order = np.argsort(w2)
        w2, phi = w2[order], phi[:, order]
        f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
        if f_fixed is None or f[-1] >= f_fixed or k >= ni - 2:
            break
        k = min(2 * k, ni - 2)
    if f_fixed is not None:
        keep = int(np.searchsorted(f, f_fixed, side="right"))
        f, phi = f[:max(keep, 1)], phi[:, :max(keep, 1)]
    return f, phi


def _krylov_basis(Kii, Mii, fac: Factor, k: int, start: np.ndarray,
                  prev: np.ndarray | None = None, block: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """k M-orthonormal vectors spanning the block Krylov space {A S, A^2 S, ...}, A = K^-1 M.

    The columns stay in Krylov order (block after block), so the first j columns span a
    smaller Krylov space: nested bases for the convergence check. ``prev`` (with its
    last ``block`` columns the last block) is extended instead of starting again.
    Returns the Ritz frequencies [Hz] of the space, the basis Q and K_ii Q.
    """
    # M Q is kept beside Q: the M-inner products of Gram-Schmidt are then dense
    # products (M Q)^T X, and M X follows X through every update (linear), so each
    # block costs one block solve and one sparse product.
    width = block or start.shape[1]
    Q = ColumnBuffer(Mii.shape[0], max(k, 0 if prev is None else prev.shape[1]) + width)
    MQ = ColumnBuffer(Mii.shape[0], Q.capacity)
    if prev is not None and prev.shape[1]:
        Q.append(prev)
        MQ.append(Mii @ prev)
        X = fac.solve(MQ.view[:, prev.shape[1] - width:])
    else:
        X = fac.solve(np.asarray(start))
    while Q.n < k:
        MX = Mii @ X
        if Q.n:
            for _ in range(2):  # classical Gram-Schmidt twice in the M inner product
                C = MQ.view.T @ X
                X -= Q.view @ C
                MX -= MQ.view @ C
        # unit columns first: the start block mixes translation and rotation constraint
        # modes, whose sizes differ by the body's length [m] (1e-3 on a mm part), and the
        # dependence cut below must not depend on that (units, body size)
        d = np.sqrt(np.abs(np.einsum("ij,ij->j", X, MX)))
        d[d == 0] = 1.0
        X, MX = X / d, MX / d
        G = X.T @ MX
        w, U = np.linalg.eigh(0.5 * (G + G.T))
        good = w > 1e-12 * w.max()
        if not good.any():
            break
        scale = U[:, good] / np.sqrt(w[good])
        Q.append(X @ scale)
        MQ.append(MX @ scale)
        if Q.n >= k:
            break  # no solve for a block that would not be used
        X = fac.solve(MQ.view[:, Q.n - scale.shape[1]:])
    Qa = Q.view
    KQ = Kii @ Qa
    Kq = Qa.T @ KQ
    w2 = sla.eigh(0.5 * (Kq + Kq.T), eigvals_only=True)
    return np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi), Qa, KQ


class InteriorBlock:
    """The leading ``ni x ni`` block of a sparse matrix (or :class:`SparseProduct`) as a
    product, without a copy of it."""

    def __init__(self, A, ni: int) -> None:
        self.A, self.shape = A, (ni, ni)

    def __matmul__(self, X: np.ndarray) -> np.ndarray:
        ni = self.shape[0]
        pad = np.zeros((self.A.shape[1],) + X.shape[1:])
        pad[:ni] = X
        return (self.A @ pad)[:ni]

    def operator(self):
        from scipy.sparse.linalg import LinearOperator

        return LinearOperator(self.shape, matvec=self.__matmul__, matmat=self.__matmul__, dtype=float)


class ColumnBuffer:
    """Column blocks of one height appended into a preallocated (growing) array.

    A Krylov basis grows block by block; re-stacking it for every block copies the
    whole n x k basis each time, which at 64k rows costs as much as the products.
    """

    def __init__(self, n: int, capacity: int) -> None:
        self._a = np.empty((n, max(capacity, 1)))
        self.n = 0

    @property
    def capacity(self) -> int:
        return self._a.shape[1]

    @property
    def view(self) -> np.ndarray:
        """The columns appended so far, (n, self.n) (a view, not a copy)."""
        return self._a[:, : self.n]

    def append(self, B: np.ndarray) -> None:
        m = B.shape[1]
        if self.n + m > self.capacity:
            a = np.empty((self._a.shape[0], max(2 * self.capacity, self.n + m)))
            a[:, : self.n] = self.view
            self._a = a
        self._a[:, self.n: self.n + m] = B
        self.n += m


def truncated(cb: CBBasis, n_interior: int) -> CBBasis:
    """The same basis with only its first ``n_interior`` interior vectors (a nested subspace)."""
    k = cb.nb + n_interior
    return CBBasis(cb.V[:, :k], cb.K[:k, :k], cb.M[:k, :k], cb.nb, cb.fixed_frequencies[:n_interior],
                   cb.factor, cb.method, cb.block)


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Second-step modes in CB coordinates, M-normalized: X^T Mcb X = I, X^T Kcb X = diag(w^2)."""

    X: np.ndarray
    omega: np.ndarray
    rigid_residual: float


#: A mode counts as zero-energy (a mechanism or a loose part) when its w^2 is below this
#: factor times the roundoff floor of the body's own rigid-body motions (:func:`rigid_floor`),
#: which is 0 in exact arithmetic. Scale-free: floor and w^2 are both in 1/s^2 of the same
#: model, so units and body size cancel. Measured (docs/fembs-reduce.md, "Zero-energy
#: modes"): genuine first modes lie 64 (1000:1 bar held at one end, one element across)
#: to 1e13 (cubes) above the floor, mm to 10 m alike; a loose part's rigid motion at
#: -1.4 .. +0.5 times the floor (the lowest of its six modes).
ZERO_ENERGY_FACTOR = 10.0


def rigid_floor(K: sp.spmatrix, M: sp.spmatrix, R: np.ndarray) -> float:
    """Roundoff floor [1/s^2] of w^2 for rigid-body motions R (n, 6) of the pencil (K, M).

    Exactly ``K R = 0``; computed, ``r^T K r`` is a sum of products that cancel, with an
    error of order ``eps |r|^T |K| |r|``. The floor is the largest of
    ``eps |r_k|^T |K| |r_k| / (r_k^T M r_k)`` and of the computed Rayleigh quotients
    ``|r_k^T K r_k| / (r_k^T M r_k)`` over the six motions: below it the model cannot
    tell an elastic mode from a rigid or mechanism motion. Works in any coordinates in
    which R is rigid motion (``u_bar``, or CB coordinates with dense K and M).
    """
    K = sp.csr_matrix(K) if sp.issparse(K) else np.asarray(K)
    absK = abs(K)
    m = np.einsum("ik,ik->k", R, M @ R)
    e_abs = np.einsum("ik,ik->k", np.abs(R), absK @ np.abs(R))
    e = np.abs(np.einsum("ik,ik->k", R, K @ R))
    return float(np.max(np.maximum(np.finfo(float).eps * e_abs, e) / m))


def second_step(cb: CBBasis, R: np.ndarray | None, clamp: np.ndarray | None,
                floor: float = 0.0) -> ModalResult:
    """Modal analysis of the reduced model with the rigid-body modes removed.

    Parameters
    ----------
    cb
        The Craig-Bampton basis.
    R
        (ncb, 6) rigid-body modes in CB coordinates (rigid master motions, interior
        coordinates zero; translations [m], rotations [rad] about the frame origin).
        Free frame: the modes are sought in the M-orthogonal complement of span(R)
        (mean axes). Clamped frame: used only for the zero-energy test (may be None,
        then that test uses ``floor`` and the roundoff of the eigenproblem alone).
    clamp
        CB coordinates held at zero (the frame interface's master), or None (free frame).
    floor
        Roundoff floor of w^2 [1/s^2] of the full model's rigid-body motions
        (:func:`rigid_floor` of K_bar, M_bar), if known.

    Raises
    ------
    ReductionError
        A mode left whose w^2 is within ``ZERO_ENERGY_FACTOR`` of the rigid-body
        motions' roundoff floor (:func:`rigid_floor`): a mechanism or a loose part.
    """
    # Jacobi scaling by the mass diagonal: CB coordinates mix master translations [m],
    # rotations [rad] and M-normalized interior amplitudes, whose masses differ by the
    # body's length squared (1e-12 on a mm part in SI); unscaled, eigh's Cholesky of that
    # mass matrix lost 1e-4 of the frequencies of a 1 mm cube. Scaled, it is unit-free.
    dm = np.diag(cb.M).copy()
    sc = 1.0 / np.sqrt(np.where(dm > 0, dm, 1.0))
    Kc, Mc = cb.K * sc[:, None] * sc, cb.M * sc[:, None] * sc
    R = None if R is None else R / sc[:, None]
    n = Kc.shape[0]
    resid = 0.0
    if clamp is not None:
        keep = np.setdiff1d(np.arange(n), clamp)
        Z = np.eye(n)[:, keep]
    else:
        if R is None:
            raise ReductionError("second step: need rigid modes or a clamped interface")
        resid = float(np.linalg.norm(Kc @ R) / (np.linalg.norm(Kc) * np.linalg.norm(R)))
        Z = sla.null_space((Mc @ R).T)
    Kz = Z.T @ Kc @ Z
    Mz = Z.T @ Mc @ Z
    w2, Y = _pencil_modes(0.5 * (Kz + Kz.T), 0.5 * (Mz + Mz.T))
    floor = max(floor, np.finfo(float).eps * abs(w2[-1]))
    if R is not None:
        floor = max(floor, rigid_floor(Kc, Mc, R))
    log.debug("second step: lowest w^2 %.3e, rigid-body floor %.3e (ratio %.1e)", w2[0], floor,
              w2[0] / floor if floor > 0 else np.inf)
    if w2[0] <= ZERO_ENERGY_FACTOR * floor:
        nz = int(np.sum(w2 <= ZERO_ENERGY_FACTOR * floor))
        raise ReductionError(f"reduced model has {nz} zero-energy mode(s) left (lowest w^2 = {w2[0]:.3e} 1/s^2, "
                             f"within {ZERO_ENERGY_FACTOR:.0e} of the rigid-body motions' roundoff {floor:.1e}) "
                             "after removing the rigid-body modes: a mechanism or a loose part "
                             "(a part of the body tied to no held interface?)")
    return ModalResult(sc[:, None] * (Z @ Y), np.sqrt(w2), resid)


#: Directions of the (Jacobi-scaled, unit-diagonal) reduced mass below this fraction of its
#: largest eigenvalue are numerically dependent basis vectors and dropped.
DEPENDENT_TOL = 1e-10


def _pencil_modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenpairs of (K, M), dropping numerically dependent directions of M if any.

    A large Krylov basis (hundreds of vectors on a few-thousand-DOF mesh) exhausts the
    space it can reach, and its last vectors are then dependent: M is no longer positive
    definite in floating point, and a plain Cholesky fails. The eigenvectors of M with
    eigenvalues above ``DEPENDENT_TOL`` of its largest give an M-orthonormal basis of
    what is independent; the modes are sought there (fewer than the basis has columns).
    """
    try:
        return sla.eigh(K, M)
    except np.linalg.LinAlgError:
        pass
    s, U = np.linalg.eigh(M)
    keep = s > DEPENDENT_TOL * s.max()
    T = U[:, keep] / np.sqrt(s[keep])
    w2, Y = np.linalg.eigh(T.T @ K @ T)
    log.info("reduced basis numerically dependent: %d of %d directions independent", int(keep.sum()), len(s))
    return w2, T @ Y
