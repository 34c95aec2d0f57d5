"""Sparse matrix times dense vector or block, through MKL's sparse BLAS when it loads.

The reduction's Krylov spaces, Ritz projections and validation multiply the n x n
stiffness and mass by blocks of 6-60 columns. scipy's ``csr_matvecs`` does that on one
core; MKL's inspector-executor sparse BLAS (``mkl_sparse_d_mm``, in the same runtime that
provides PARDISO) uses every core MKL is given. Measured on the 64k-DOF tet10 bar's K_ii
(4.7 M stored entries, 2-core AMD EPYC, best of 5): 12 columns 32.7 -> 10.5 ms, 24 columns
88 -> 31 ms, 60 columns 209 -> 114 ms, one vector 6.2 -> 3.9 ms. Each row's sum runs in the
stored order, as scipy's does, so the products agree with scipy's to the last bit on the
matrices measured (the tests check agreement to 1e-14 relative).

:class:`SparseProduct` wraps a CSR matrix: ``P @ X`` goes through MKL for float64 X when
the runtime loads and the matrix fits 32-bit indices, else through scipy. Before its first
MKL product each matrix is multiplied by a random vector both ways; a disagreement (a runtime
whose integer width is not the one assumed, for instance ``MKL_INTERFACE_LAYER=ILP64``)
turns MKL off for that matrix with a warning, so a wrong runtime costs speed, never a
wrong answer.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
import weakref

import numpy as np
import scipy.sparse as sp

log = logging.getLogger(__name__)

# enumerations of mkl_spblas.h
_INDEX_BASE_ZERO = 0
_OPERATION_NON_TRANSPOSE = 10
_MATRIX_TYPE_GENERAL = 20
_FILL_MODE_LOWER = 40
_DIAG_NON_UNIT = 50
_LAYOUT_ROW_MAJOR, _LAYOUT_COLUMN_MAJOR = 101, 102
#: Largest index the 32-bit (LP64) interface takes.
_INT32_MAX = 2**31 - 1
#: Relative disagreement with scipy above which MKL's product is not trusted.
CHECK_RTOL = 1e-10


class _Descr(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("mode", ctypes.c_int), ("diag", ctypes.c_int)]


def ilp64_layer() -> bool:
    """Whether ``MKL_INTERFACE_LAYER`` selects MKL's 64-bit integers (``ILP64``, also in a
    list such as ``GNU,ILP64``)."""
    value = os.environ.get("MKL_INTERFACE_LAYER", "")
    return "ILP64" in {part.strip().upper() for part in value.split(",")}


@functools.cache
def _spblas():
    """MKL's sparse BLAS entry points (the runtime PARDISO loads), or None."""
    if ilp64_layer():
        return None  # 64-bit integers: the calls below pass 32-bit ones (MKL would crash)
    from .pardiso import _runtime

    lib = _runtime()
    if lib is None:
        return None
    try:
        create, mm, mv, destroy = (lib.mkl_sparse_d_create_csr, lib.mkl_sparse_d_mm,
                                   lib.mkl_sparse_d_mv, lib.mkl_sparse_destroy)
    except AttributeError as exc:
        log.debug("MKL runtime without sparse BLAS: %s", exc)
        return None
    vp, i32, dbl = ctypes.c_void_p, ctypes.c_int32, ctypes.c_double
    create.argtypes = [ctypes.POINTER(vp), ctypes.c_int, i32, i32, vp, vp, vp, vp]
    mm.argtypes = [ctypes.c_int, dbl, vp, _Descr, ctypes.c_int, vp, i32, i32, dbl, vp, i32]
    mv.argtypes = [ctypes.c_int, dbl, vp, _Descr, vp, dbl, vp]
    destroy.argtypes = [vp]
    for fn in (create, mm, mv, destroy):
        fn.restype = ctypes.c_int
    return create, mm, mv, destroy


def _destroy(handle: ctypes.c_void_p, destroy) -> None:
    if handle:
        destroy(handle)


class SparseProduct:
    """A sparse matrix whose products with dense arrays use MKL's sparse BLAS if it can.

    Parameters
    ----------
    A
        Any scipy sparse matrix (kept as CSR with sorted indices; a CSR float64 matrix is
        not copied). Its arrays must not change while this object lives.

    Attributes
    ----------
    A
        The CSR matrix.
    shape
        Its shape.
    backend
        ``"mkl"`` or ``"scipy"`` (what the next product uses).
    """

    def __init__(self, A) -> None:
        A = sp.csr_matrix(A, dtype=np.float64)
        if not A.has_sorted_indices:
            A = A.sorted_indices()
        self.A, self.shape = A, A.shape
        self._handle = None
        self._checked = False
        self.backend = "scipy"
        api = _spblas()
        if api is None or max(A.shape) > _INT32_MAX or A.nnz > _INT32_MAX or 0 in A.shape:
            return
        create, _, _, destroy = api
        # the handle points into these arrays (no copy): they live as long as self
        self._indptr = np.ascontiguousarray(A.indptr, dtype=np.int32)
        self._indices = np.ascontiguousarray(A.indices, dtype=np.int32)
        self._data = np.ascontiguousarray(A.data, dtype=np.float64)
        handle = ctypes.c_void_p()
        status = create(ctypes.byref(handle), _INDEX_BASE_ZERO, A.shape[0], A.shape[1],
                        self._indptr.ctypes.data, self._indptr.ctypes.data + 4,
                        self._indices.ctypes.data, self._data.ctypes.data)
        if status != 0:
            log.debug("mkl_sparse_d_create_csr failed (status %d): scipy products", status)
            return
        self._handle = handle
        self._finalizer = weakref.finalize(self, _destroy, handle, destroy)
        self.backend = "mkl"

    def __reduce__(self):
        # a copy or a pickle gets a handle of its own (a shared one would outlive its owner)
        return (SparseProduct, (self.A,))

    def __matmul__(self, X):
        if sp.issparse(X):
            return self.A @ X
        X = np.asarray(X)
        if self._handle is None or X.dtype != np.float64 or X.ndim not in (1, 2) \
                or X.shape[0] != self.shape[1] or X.size == 0 or (X.ndim == 2 and X.shape[1] > _INT32_MAX):
            return self.A @ X
        if not self._checked:
            self._checked = True
            if not self._agrees():
                return self.A @ X
        Y = self._mkl(X)
        return self.A @ X if Y is None else Y

    def _mkl(self, X: np.ndarray) -> np.ndarray | None:
        _, mm, mv, _ = _spblas()
        descr = _Descr(_MATRIX_TYPE_GENERAL, _FILL_MODE_LOWER, _DIAG_NON_UNIT)
        n_rows = self.shape[0]
        if X.ndim == 1:
            x = np.ascontiguousarray(X)
            Y = np.empty(n_rows)
            status = mv(_OPERATION_NON_TRANSPOSE, 1.0, self._handle, descr, x.ctypes.data, 0.0, Y.ctypes.data)
        else:
            k = X.shape[1]
            if X.flags.f_contiguous and not X.flags.c_contiguous:
                Y = np.empty((n_rows, k), order="F")
                status = mm(_OPERATION_NON_TRANSPOSE, 1.0, self._handle, descr, _LAYOUT_COLUMN_MAJOR,
                            X.ctypes.data, k, X.shape[0], 0.0, Y.ctypes.data, n_rows)
            else:
                x = np.ascontiguousarray(X)
                Y = np.empty((n_rows, k))
                status = mm(_OPERATION_NON_TRANSPOSE, 1.0, self._handle, descr, _LAYOUT_ROW_MAJOR,
                            x.ctypes.data, k, k, 0.0, Y.ctypes.data, k)
        if status != 0:
            log.debug("MKL sparse product failed (status %d): scipy products from now on", status)
            self._disable()
            return None
        return Y

    def _agrees(self) -> bool:
        """MKL's product of a random vector against scipy's (see the module docstring): a
        runtime that reads the arrays wrongly gives O(1) differences, a different summation
        order 1e-16 ones."""
        x = np.random.default_rng(0).standard_normal(self.shape[1])
        y, ref = self._mkl(x), self.A @ x
        if y is not None and float(np.abs(y - ref).sum()) <= CHECK_RTOL * float(np.abs(ref).sum()):
            return True
        if y is not None:
            log.warning("MKL's sparse product disagrees with scipy's on a %d x %d matrix: scipy products "
                        "from now on (check MKL_INTERFACE_LAYER; the reduction is right, only slower)",
                        *self.shape)
            self._disable()
        return False

    def _disable(self) -> None:
        self._finalizer()
        self._handle = None
        self.backend = "scipy"


__all__ = ["SparseProduct", "CHECK_RTOL"]
