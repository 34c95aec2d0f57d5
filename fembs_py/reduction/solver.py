"""Sparse direct factorization of symmetric matrices, chosen by measurement.

Backends (docs/fembs-reduce.md, "Solver choice, measured"):

- ``"pardiso"``: Intel MKL PARDISO, called directly (``pardiso`` module; the MKL
  runtime is a dependency on x86-64 Linux and Windows): supernodal Cholesky with a
  nested-dissection ordering, multi-threaded. On the 67k-DOF tet10 bar's K_ii it
  factored 4.2x and solved 60-column blocks 3.1x faster than SuperLU's best ordering
  (best of 3 on a shared 2-core machine), and it is the backend that fits a 1.28M-DOF
  reduction into 24 GB.
- ``"superlu"``: scipy's SuperLU in symmetric mode (minimum-degree ordering on
  A^T + A, no partial pivoting: the matrices we factor are positive definite or,
  for frequency-response shifts, safely indefinite); always available.
- ``"superlu-colamd"``: scipy's default (COLAMD, partial pivoting), for comparison.

``"auto"`` takes PARDISO for matrices of at least :data:`PARDISO_MIN_N` rows when the
MKL runtime loads, else SuperLU; the environment
variable ``FEMBS_SOLVER`` (one of the backend names) overrides the choice. PARDISO
factors positive-definite matrices by Cholesky and indefinite ones (the FRM shift of
a free body) in its symmetric indefinite mode.
"""

from __future__ import annotations

import contextlib
import logging
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp

from ..errors import ReductionError

log = logging.getLogger(__name__)

BACKENDS = ("auto", "pardiso", "superlu", "superlu-colamd")
#: Below this size SuperLU is used: at 10k-24k rows the two were within the shared
#: machine's noise (either one up to ~1.8x faster, run to run), from 60k rows PARDISO
#: wins 4x; small bodies and tests then start no MKL threads.
PARDISO_MIN_N = 20_000
#: |A x - b| / |b| of the check solve above which A counts as singular. A regular
#: matrix gives ~eps * cond (< 1e-6 for cond up to 1e10); a singular one leaves the
#: part of b along its null space, ~sqrt(null dim / n) > 2e-3 up to 1M rows.
RESIDUAL_TOL = 1e-3
#: Above this condition estimate ``|A|_1 |A^-1 b| / |b|`` (2-norms of b and x) a matrix
#: counts as singular even when the check solve's residual is small. Measured: singular
#: matrices (a free bar's K, a Neumann Laplacian) give 4e16 to 5e18 or a residual far
#: above RESIDUAL_TOL; valid thin bodies reach 1.1e14 (the NAFEMS FV12 plate, 10 m x
#: 10 m x 0.05 m, 69k DOFs, held on one edge face) and grow ~8x per mesh halving.
COND_LIMIT = 1e15
#: Above this condition estimate a warning says that solutions lose digits (~eps * cond).
COND_WARN = 1e14


#: Threads of OpenBLAS (numpy's dense products) inside a reduction. Its dense work is
#: tall and skinny (n x 12..60 blocks: Gram-Schmidt, Rayleigh-Ritz, residuals), bound by
#: memory bandwidth, and alternates with PARDISO's solves on MKL's OpenMP threads: with
#: OpenBLAS's own pool as well, both libraries' waiting threads spin for the same cores.
#: Measured on the 64k-DOF bar (issue 16's row, 2 shared cores): the Craig-Bampton stage
#: 9.2 -> 3.8 CPU-s and the validation 4.2 -> 0.6 CPU-s with one OpenBLAS thread
#: (docs/fembs-reduce.md, "Issue 16's row"). PARDISO keeps MKL's threads.
DENSE_BLAS_THREADS = 1


@contextlib.contextmanager
def dense_blas_threads(n: int = DENSE_BLAS_THREADS):
    """Limit OpenBLAS to ``n`` threads inside the block (also a decorator); MKL is left alone.

    Without OpenBLAS (a numpy on another BLAS) this changes nothing.
    """
    from threadpoolctl import ThreadpoolController

    with ThreadpoolController().select(internal_api="openblas").limit(limits=n):
        yield


@dataclass(frozen=True, eq=False)
class Factor:
    """A factorization of a sparse symmetric matrix: ``solve(b)`` with b (n,) or (n, k)."""

    n: int
    backend: str
    _solve: Callable[[np.ndarray], np.ndarray]
    #: PARDISO's memory for the factor [MB] (None for SuperLU, which does not report it)
    memory_mb: float | None = None

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._solve(np.asarray(b, dtype=float))

    def operator(self):
        """A scipy LinearOperator applying A^-1 (for eigsh's OPinv)."""
        from scipy.sparse.linalg import LinearOperator

        return LinearOperator((self.n, self.n), matvec=self._solve, matmat=self._solve, dtype=float)


def pardiso_available() -> bool:
    """True if the MKL runtime with PARDISO loads (``pardiso.mkl_pardiso``)."""
    from .pardiso import mkl_pardiso

    return mkl_pardiso() is not None


def choose_backend(n: int, backend: str = "auto") -> str:
    """The backend ``factorize`` uses for an n x n matrix (resolves ``"auto"``).

    Raises
    ------
    ReductionError
        Unknown backend name (argument or ``FEMBS_SOLVER``), or ``"pardiso"`` asked
        for explicitly but not installed.
    """
    if backend == "auto":
        env = os.environ.get("FEMBS_SOLVER", "").strip().lower()
        if env and env not in BACKENDS:
            raise ReductionError(f"FEMBS_SOLVER={env!r}: expected one of {BACKENDS}")
        backend = env or "auto"
    if backend not in BACKENDS:
        raise ReductionError(f"unknown solver backend {backend!r}: expected one of {BACKENDS}")
    if backend == "auto":
        return "pardiso" if n >= PARDISO_MIN_N and pardiso_available() else "superlu"
    if backend == "pardiso" and not pardiso_available():
        raise ReductionError("solver backend 'pardiso' needs Intel MKL's runtime (the package 'mkl', "
                             "x86-64 Linux and Windows; or FEMBS_MKL_RT=path/to/libmkl_rt); "
                             "'auto' falls back to SuperLU")
    return backend


def factorize(A: sp.spmatrix, *, label: str = "matrix", backend: str = "auto",
              definite: bool = True, upper: bool = False) -> Factor:
    """Factorize a sparse symmetric (positive-definite or indefinite) matrix.

    Parameters
    ----------
    A
        Square sparse symmetric matrix, or only its upper triangle (``upper=True``).
    label
        Named in the error if the matrix is singular.
    backend
        ``"auto"``, ``"pardiso"``, ``"superlu"`` or ``"superlu-colamd"`` (module docstring).
    definite
        False if A is known to be indefinite: PARDISO goes straight to its symmetric
        indefinite mode instead of failing part-way through a Cholesky.
    upper
        A holds the upper triangle (diagonal included) only: PARDISO reads nothing
        else, so big matrices need not be stored whole (see :func:`leading_upper`).

    Raises
    ------
    ReductionError
        If the matrix is singular (e.g. an unconstrained rigid-body motion), or the
        backend is unknown or not installed.
    """
    n = A.shape[0]
    which = choose_backend(n, backend)
    U = sp.csr_matrix(A) if upper else sp.triu(A, format="csr")
    if which == "pardiso":
        solve, mem = _pardiso(U, label, definite)
    else:
        full = U + sp.triu(U, k=1, format="csr").T if upper else A
        solve, mem = _superlu(sp.csc_matrix(full), label, which), None
    # Near-singular check without forming the factor, against a right-hand side with a
    # component along every null vector (ones alone can be orthogonal to rigid
    # rotations): the condition estimate must stay below COND_LIMIT, and the solution must
    # solve the system (a pivot-perturbed singular factor does not).
    b = np.random.default_rng(0).uniform(0.5, 1.5, n)
    x = solve(b)
    scale = _norm1_upper(U)
    # 2-norms: |x|_2 / |b|_2 <= |A^-1|_2, while the max-norm ratio of a spread load can
    # exceed it by up to sqrt(n) and flagged valid thin plates (measured 2.4x at 69k DOFs)
    cond = np.linalg.norm(x) * scale / np.linalg.norm(b) if np.all(np.isfinite(x)) else np.inf
    res = np.linalg.norm(_symmetric_product(U, x) - b) / np.linalg.norm(b) if np.isfinite(cond) else np.inf
    # forming A x alone rounds to ~eps |A| |x| = eps cond |b|: that much residual is no sign of
    # singularity (a chain of 1e12 N/m springs with a 1 N/m link: cond 2.8e14, residual 2.5e-2);
    # pivot-perturbed singular factors stay near cond 1e12 with residuals of order 1 and more
    if cond > COND_LIMIT or res > max(RESIDUAL_TOL, 4.0 * np.finfo(float).eps * cond):
        raise ReductionError(f"{label} is numerically singular (condition estimate {cond:.1e}, residual "
                             f"{res:.1e}); is a rigid-body motion left free?")
    if cond > COND_WARN:
        log.warning("%s is ill-conditioned (condition estimate %.1e, from very thin or very stiff parts): "
                    "solves may lose up to %.0f of 16 digits along the softest deformation; the validation "
                    "table shows what the reduction kept", label, cond, np.log10(cond))
    log.debug("factorized %s (%d rows) with %s%s", label, n, which,
              "" if mem is None else f", {mem:.0f} MB")
    return Factor(n, which, solve, mem)


def leading_upper(A: sp.spmatrix, m: int) -> sp.csr_matrix:
    """Upper triangle of the leading m x m block of a symmetric sparse matrix (CSR).

    Half the storage of the block itself, which is all :func:`factorize` needs with
    ``upper=True``; the block is a temporary of this function only.
    """
    return sp.triu(sp.csr_matrix(A)[:m, :m], format="csr")


def _symmetric_product(U: sp.csr_matrix, x: np.ndarray) -> np.ndarray:
    """A x for the symmetric A whose upper triangle is U."""
    return U @ x + U.T @ x - U.diagonal() * x


def _norm1_upper(U: sp.csr_matrix) -> float:
    """max_j sum_i |A_ij| of the symmetric A whose upper triangle is U (no copy of U)."""
    a = np.abs(U.data)
    rows = np.add.reduceat(a, U.indptr[:-1]) if U.nnz else np.zeros(U.shape[0])
    rows[np.diff(U.indptr) == 0] = 0.0  # reduceat repeats the next entry for empty rows
    cols = np.bincount(U.indices, weights=a, minlength=U.shape[0])
    return float((rows + cols - np.abs(U.diagonal())).max())


def _superlu(A: sp.csc_matrix, label: str, which: str) -> Callable[[np.ndarray], np.ndarray]:
    from scipy.sparse.linalg import splu

    try:
        if which == "superlu":
            lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options=dict(SymmetricMode=True))
        else:
            lu = splu(A)
    except RuntimeError as exc:
        raise ReductionError(f"{label} is singular ({exc}); is the body held enough "
                             "(a rigid-body motion left free, or a disconnected part)?") from None
    return lu.solve


def _pardiso(U: sp.csr_matrix, label: str, definite: bool) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """PARDISO: sparse Cholesky, or symmetric indefinite (Bunch-Kaufman) when A is not
    positive definite (the FRM shift of a free body). A singular indefinite matrix gets
    perturbed pivots instead of an error; the residual check in ``factorize`` catches it.
    Returns the solve and PARDISO's memory for the factorization [MB]."""
    from .pardiso import SPD, SYM_INDEF, PardisoError, PardisoFactor

    for mtype in ((SPD, SYM_INDEF) if definite else (SYM_INDEF,)):
        try:
            fac = PardisoFactor(U, mtype)
            break
        except PardisoError as exc:
            if exc.code == -2:
                raise ReductionError(f"{label} ({U.shape[0]} rows): PARDISO ran out of memory in the "
                                     "factorization; a coarser mesh needs less (1.28M tet10 DOFs took 1.6e9 "
                                     "factor entries, 14.5 GB)") from None
            if mtype == SYM_INDEF:
                raise ReductionError(f"{label}: PARDISO factorization failed ({exc})") from None
            log.debug("PARDISO Cholesky of %s failed (%s); symmetric indefinite", label, exc)
    log.info("PARDISO factor of %s: %d rows, %.3g entries, %.0f MB", label, U.shape[0], fac.factor_nonzeros,
             fac.memory_mb)
    return fac.solve, fac.memory_mb


__all__ = ["Factor", "factorize", "dense_blas_threads", "leading_upper", "choose_backend", "pardiso_available", "BACKENDS", "PARDISO_MIN_N"]
