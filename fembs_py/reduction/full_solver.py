"""Exact solves and eigenpairs of the full coupled model, reusing the CB factorization.

The full coupled stiffness in ``u_bar`` is bordered by the master DOFs:
``[[K_ii, K_ib], [K_bi, K_bb]]``. With some masters clamped (the frame
interface, or one interface as a statically determinate support for inertia
relief) the rest ``f`` stay free, and

    x_b = S^-1 (b_b - K_fi K_ii^-1 b_i),  x_i = K_ii^-1 b_i + Psi_f x_b,
    S = K_ff + K_fi Psi_f,   Psi_f = -K_ii^-1 K_if  (the CB constraint modes),

so every full-model solve costs one solve with the K_ii factor of the
Craig-Bampton stage plus a small dense one: no second sparse factorization.
For a free body the elastic flexibility is ``G = Pi K_c^-1 Pi^T`` with the
M-orthogonal projector ``Pi = I - R (R^T M R)^-1 R^T M`` (inertia relief); its
eigenpairs ``G M x = x / w^2`` are the free-free elastic modes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import ReductionError
from .craig_bampton import CBBasis, ColumnBuffer
from .sparse_product import SparseProduct

log = logging.getLogger(__name__)
#: Largest residual accepted when it stops decreasing: eigenvalues then err by ~1e-8.
STALL_TOL = 1e-4
#: A Ritz pair whose relative residual is within this factor of the roundoff floor of the
#: product K x (``eps ||K||_1 |x| / |K x|`` of the lowest wanted pair) counts as converged:
#: no Krylov step can reduce it further. Measured: on a 1 m x 1 mm x 1 mm bar (floor 5.9e-4)
#: the residuals stay at 1e-4 .. 4e-2 however large the space; on compact bodies the floor
#: is ~1e-12 and the 1e-6 tolerance decides.
RESIDUAL_FLOOR_FACTOR = 10.0


@dataclass(frozen=True, eq=False)
class FullSolver:
    """Solves with the full coupled K (some masters clamped) in ``u_bar``.

    Attributes
    ----------
    K, M
        Full coupled matrices in ``u_bar`` (CSR).
    clamped
        Positions in ``u_bar`` held at zero.
    R
        Rigid-body modes (n_bar, 6) for inertia relief, or None (clamped body).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    cb: CBBasis
    clamped: np.ndarray
    R: np.ndarray | None

    @cached_property
    def _K_product(self) -> SparseProduct:
        return SparseProduct(self.K)

    @cached_property
    def _M_product(self) -> SparseProduct:
        return SparseProduct(self.M)

    def __post_init__(self) -> None:
        n = self.K.shape[0]
        nb = self.cb.nb
        ni = n - nb
        free_b = np.setdiff1d(np.arange(nb), self.clamped - ni)
        psi_f = self.cb.V[:ni, free_b]
        Kfb = self.K[ni:][free_b]
        S = Kfb[:, ni:][:, free_b].toarray() + Kfb[:, :ni] @ psi_f
        object.__setattr__(self, "_free_b", free_b)
        object.__setattr__(self, "_psi_f", psi_f)
        object.__setattr__(self, "_Kfi", sp.csr_matrix(Kfb[:, :ni]))
        try:
            object.__setattr__(self, "_S", sla.cho_factor(0.5 * (S + S.T)))
        except np.linalg.LinAlgError:
            raise ReductionError("the full model is singular with the chosen masters clamped") from None
        if self.R is not None:
            MR = self.M @ self.R
            object.__setattr__(self, "_MR", MR)
            object.__setattr__(self, "_G", np.linalg.inv(self.R.T @ MR))

    def solve_clamped(self, B: np.ndarray) -> np.ndarray:
        """x = K_c^-1 b with the clamped entries of x zero (entries of b there are ignored)."""
        B = np.asarray(B, dtype=float)
        one = B.ndim == 1
        B = B[:, None] if one else B
        n = self.K.shape[0]
        ni = n - self.cb.nb
        # loads on master DOFs only (the unit load cases) need no K_ii solve
        y = self.cb.factor.solve(B[:ni]) if B[:ni].any() else np.zeros((ni, B.shape[1]))
        xb = sla.cho_solve(self._S, B[ni:][self._free_b] - self._Kfi @ y)
        X = np.zeros_like(B)
        X[:ni] = y + self._psi_f @ xb
        X[ni + self._free_b] = xb
        return X[:, 0] if one else X

    def project(self, U: np.ndarray) -> np.ndarray:
        """Pi u: remove the rigid-body part (M-orthogonal), identity for a clamped body."""
        if self.R is None:
            return U
        return U - self.R @ (self._G @ (self._MR.T @ U))

    def relieve(self, F: np.ndarray) -> np.ndarray:
        """Pi^T f: the load minus its rigid-body inertia share (identity for a clamped body)."""
        if self.R is None:
            return F
        return F - self._MR @ (self._G @ (self.R.T @ F))

    def static(self, F: np.ndarray) -> np.ndarray:
        """Static deflection under loads F (n_bar, k): clamped, or inertia relief for a free body."""
        if self.R is None:
            return self.solve_clamped(F)
        # K_c^-1 Pi^T f = K_c^-1 f - (K_c^-1 M R) G R^T f: the six columns K_c^-1 M R are
        # solved once, and loads on master DOFs only then cost no K_ii solve at all
        F = np.asarray(F, dtype=float)
        return self.project(self.solve_clamped(F) - self._relief_response @ (self._G @ (self.R.T @ F)))

    @cached_property
    def _relief_response(self) -> np.ndarray:
        """K_c^-1 M R (n_bar, 6): the clamped response to the rigid-body inertia loads."""
        return self.solve_clamped(self._MR)

    def eigs(self, nev: int, start: np.ndarray | None = None, tol: float = 1e-6,
             max_steps: int = 40) -> tuple[np.ndarray, np.ndarray]:
        """Lowest ``nev`` elastic eigenpairs (w^2, x) of the full model by block Krylov + Rayleigh-Ritz.

        Convergence: every wanted Ritz pair has ||K x - w^2 M x|| <= tol * ||K x||; the
        eigenvalue error is then of order tol^2 (Rayleigh quotient), ~1e-12. Roundoff of
        the solves (cond(K) eps ~ 1e-8) keeps the residual from going much below 1e-7.
        """
        n = self.K.shape[0]
        norm_K = float(abs(self.K).sum(axis=0).max())
        rng = np.random.default_rng(1)
        # Random guard columns keep every mode reachable even if ``start`` misses one.
        X = rng.standard_normal((n, max(nev + 4, 8) if start is None else 6))
        if start is not None:
            X = np.hstack([start, X])
        if self.R is None:
            X[self.clamped] = 0.0
        else:
            X = self.project(X)
        # M Q and K Q are kept beside Q: Gram-Schmidt, the Rayleigh-Ritz matrix and the
        # residuals are then dense products, one M and one K product per new block.
        Qb, MQb, KQb = (ColumnBuffer(n, 4 * X.shape[1]) for _ in range(3))
        best = np.inf
        for _ in range(max_steps):
            MX = self._M_product @ X
            if Qb.n:
                for _ in range(2):  # Gram-Schmidt twice in the M inner product
                    C = MQb.view.T @ X
                    X = X - Qb.view @ C
                    MX -= MQb.view @ C
            G = X.T @ MX
            w, U = np.linalg.eigh(0.5 * (G + G.T))
            good = w > 1e-13 * w.max()
            scale = U[:, good] / np.sqrt(w[good])
            Q = X @ scale
            Qb.append(Q)
            MQb.append(MX @ scale)
            KQb.append(self._K_product @ Q)
            Qa, MQa, KQa = Qb.view, MQb.view, KQb.view
            Kq = Qa.T @ KQa
            lam, Y = np.linalg.eigh(0.5 * (Kq + Kq.T))
            Yw = Y[:, :nev]
            xs = Qa @ Yw
            kx = KQa @ Yw
            r = kx - (MQa @ Yw) * lam[:nev]
            if self.R is None:
                r[self.clamped] = 0.0  # reactions of the support, not residuals
            rel = np.linalg.norm(r, axis=0) / np.maximum(np.linalg.norm(kx, axis=0), 1e-300)
            # roundoff floor of the relative residual: forming K x rounds to eps |K| |x|, and the
            # solves that build the space err along the softest mode by as much, which then
            # pollutes every Ritz pair alike: the lowest pair's floor bounds them all
            floor = np.finfo(float).eps * norm_K * np.max(
                np.linalg.norm(xs, axis=0) / np.maximum(np.linalg.norm(kx, axis=0), 1e-300))
            if log.isEnabledFor(logging.DEBUG):
                log.debug("full-model eigenpairs: %d vectors, residuals %s (roundoff floor %.1e)", Qb.n,
                          np.array2string(rel, precision=1), floor)
            # scale-free: a residual within RESIDUAL_FLOOR_FACTOR of what forming K x can
            # resolve at all (eps |K| |x| / |K x|: ~eps on compact bodies, ~1e-4 on a 1000:1
            # bar, whose first w^2 is ~1e-13 of the element-level ones) is converged
            if len(lam) >= nev and np.all(rel <= max(tol, RESIDUAL_FLOOR_FACTOR * floor)):
                if np.any(rel > tol):
                    log.info("full-model eigenpairs: residuals %.1e at the roundoff floor of K x (%.1e)",
                             rel.max(), floor)
                return lam[:nev], xs
            if len(lam) >= nev and rel.max() <= STALL_TOL and rel.max() >= 0.5 * best:
                # roundoff floor reached (thin or stiff parts raise cond(K)): the Rayleigh
                # quotients are still accurate to ~rel^2
                log.info("full-model eigenpairs: residual floor %.1e accepted", rel.max())
                return lam[:nev], xs
            best = min(best, rel.max()) if len(lam) >= nev else best
            X = self.project(self.solve_clamped(self.relieve(MQb.view[:, Qb.n - Q.shape[1]:])))
        raise ReductionError(f"full-model eigenvalues did not converge (max residual {rel.max():.1e})")
