"""Sparse times dense products through MKL's sparse BLAS (``fembs_py.reduction.sparse_product``):
the same numbers as scipy's for every layout, scipy's where MKL cannot serve, and a runtime
that computes wrong products caught before it is used."""

import logging

import numpy as np
import pytest
import scipy.sparse as sp

from fembs_py.reduction import sparse_product
from fembs_py.reduction.solver import pardiso_available
from fembs_py.reduction.sparse_product import SparseProduct

needs_mkl = pytest.mark.skipif(not pardiso_available(), reason="no MKL runtime on this platform")


def _matrix(n=3000, seed=0) -> sp.csr_matrix:
    """A symmetric sparse matrix with entries of mixed size and sign (a stiffness-like pattern)."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=8.0 / n, random_state=rng, format="csr")
    A.data = rng.standard_normal(A.nnz) * 10.0 ** rng.uniform(-3, 9, A.nnz)
    return sp.csr_matrix(A + A.T + sp.identity(n) * 1e9)


def _layouts(n, rng):
    """1-D, C- and F-ordered blocks, a strided column view and a single column."""
    big = rng.standard_normal((n, 40))
    return {"vector": rng.standard_normal(n), "C block": rng.standard_normal((n, 12)),
            "F block": np.asfortranarray(rng.standard_normal((n, 7))), "strided view": big[:, 5:29:2],
            "one column": rng.standard_normal((n, 1))}


@needs_mkl
def test_mkl_products_agree_with_scipy_in_every_layout():
    A = _matrix()
    P = SparseProduct(A)
    assert P.backend == "mkl"
    for name, X in _layouts(A.shape[0], np.random.default_rng(1)).items():
        Y, ref = P @ X, A @ X
        assert Y.shape == ref.shape, name
        # each row's sum in MKL's order, not necessarily scipy's: roundoff of |A| |X|
        bound = 1e-14 * (abs(A) @ np.abs(X))
        assert np.all(np.abs(Y - ref) <= bound), name
    assert P.backend == "mkl"  # the check before the first product passed


def test_scipy_where_mkl_cannot_serve(monkeypatch):
    A = _matrix(500)
    P = SparseProduct(A)
    x_int = np.arange(500)
    assert np.array_equal(P @ x_int, A @ x_int)  # not float64: scipy's product, exact
    assert (P @ np.zeros((500, 0))).shape == (500, 0)
    with pytest.raises(ValueError, match="mismatch"):
        P @ np.ones(499)  # scipy's own error for a wrong length
    monkeypatch.setattr(sparse_product, "_spblas", lambda: None)  # no MKL runtime
    Q = SparseProduct(A)
    assert Q.backend == "scipy"
    x = np.random.default_rng(2).standard_normal((500, 3))
    assert np.array_equal(Q @ x, A @ x)


@needs_mkl
def test_a_runtime_that_computes_wrong_products_is_not_used(monkeypatch, caplog):
    """A runtime reading the arrays with the wrong integer width (MKL_INTERFACE_LAYER=ILP64
    under our 32-bit calls) would return garbage: the check on a random vector before the
    first product turns MKL off for that matrix, warns, and the product is scipy's."""
    A = _matrix(800)
    P = SparseProduct(A)
    real = P._mkl
    monkeypatch.setattr(P, "_mkl", lambda X: 1.5 * real(X))  # 50 % off: what a wrong ABI might give
    x = np.random.default_rng(4).standard_normal((800, 4))
    with caplog.at_level(logging.WARNING, logger="fembs_py.reduction.sparse_product"):
        y = P @ x
    assert np.array_equal(y, A @ x)
    assert P.backend == "scipy" and "disagrees" in caplog.text
    assert np.array_equal(P @ x, A @ x)  # and from then on


@pytest.mark.parametrize("layer", ["ILP64", "GNU,ILP64", " intel , ilp64 "])
def test_ilp64_layer_is_never_called_with_32_bit_integers(monkeypatch, layer):
    monkeypatch.setenv("MKL_INTERFACE_LAYER", layer)
    sparse_product._spblas.cache_clear()
    try:
        assert SparseProduct(_matrix(200)).backend == "scipy"
    finally:
        monkeypatch.delenv("MKL_INTERFACE_LAYER")
        sparse_product._spblas.cache_clear()



def test_copies_and_pickles_have_their_own_handle():
    import copy
    import gc
    import pickle

    A = _matrix(600)
    x = np.random.default_rng(5).standard_normal((600, 3))
    P = SparseProduct(A)
    backend = P.backend
    copies = [copy.copy(P), copy.deepcopy(P), pickle.loads(pickle.dumps(P))]
    del P
    gc.collect()  # the original's handle is destroyed: the copies must not use it
    for Q in copies:
        assert np.allclose(Q @ x, A @ x, rtol=1e-14, atol=0)
        # a handle shared with the destroyed one fails in MKL, which turns MKL off for Q
        assert Q.backend == backend
    S = sp.random(600, 2, density=0.1, random_state=0, format="csr")
    assert np.allclose((copies[0] @ S).toarray(), (A @ S).toarray())  # a sparse right side: scipy's
