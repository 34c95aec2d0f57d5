"""The sparse direct backends of ``fembs_py.reduction.solver`` and the fallback without MKL."""

import numpy as np
import pytest
import scipy.sparse as sp

from fembs_py.errors import ReductionError
from fembs_py.reduction import pardiso, solver
from fembs_py.reduction.solver import choose_backend, factorize, leading_upper, pardiso_available

needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="no MKL runtime on this platform")


def _laplacian(n: int, shift: float = 0.0) -> sp.csc_matrix:
    """3-D 7-point Laplacian on an n^3 grid (SPD), minus shift * I (indefinite if shift > its lowest eigenvalue)."""
    d = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    i = sp.identity(n)
    A = sp.kron(sp.kron(d, i), i) + sp.kron(sp.kron(i, d), i) + sp.kron(sp.kron(i, i), d)
    return sp.csc_matrix(A - shift * sp.identity(n**3))


@pytest.fixture
def no_mkl(monkeypatch):
    """No MKL runtime, as on a platform without its wheel."""
    monkeypatch.setattr(pardiso, "mkl_pardiso", lambda: None)
    monkeypatch.delenv("FEMBS_SOLVER", raising=False)


@pytest.mark.parametrize("backend", ["superlu", "superlu-colamd", pytest.param("pardiso", marks=needs_pardiso)])
@pytest.mark.parametrize("shift", [0.0, 0.5])  # SPD, and indefinite (a few negative eigenvalues)
def test_backends_solve_to_roundoff(backend, shift):
    A = _laplacian(8, shift)
    rng = np.random.default_rng(3)
    x = rng.standard_normal((A.shape[0], 5))
    f = factorize(A, backend=backend)
    assert f.backend == backend
    # cond(A) ~ 1e2 here: 1e-10 leaves room for any stable factorization
    assert np.allclose(f.solve(A @ x), x, rtol=0, atol=1e-10)
    assert f.solve(A @ x[:, 0]).shape == (A.shape[0],)
    if shift:  # told it is indefinite (PARDISO: no Cholesky attempt first)
        g = factorize(A, backend=backend, definite=False)
        assert np.allclose(g.solve(A @ x), x, rtol=0, atol=1e-10)


@pytest.mark.parametrize("definite", [True, False])
@pytest.mark.parametrize("backend", ["superlu", pytest.param("pardiso", marks=needs_pardiso)])
def test_singular_matrix_is_an_error(backend, definite):
    # a pure Neumann Laplacian: constants are in the null space (a free rigid-body motion);
    # PARDISO's indefinite mode perturbs the zero pivot, the residual check must catch it
    A = _laplacian(6).tolil()
    A.setdiag(np.asarray(-(A - sp.diags(A.diagonal())).sum(axis=1)).ravel())
    with pytest.raises(ReductionError, match="test matrix is numerically singular|test matrix is singular"):
        factorize(sp.csc_matrix(A), label="test matrix", backend=backend, definite=definite)


def test_singular_elastic_body_is_an_error(bar_fe):
    # the free bar's stiffness: six rigid-body motions, rotations orthogonal to a uniform load
    for backend in ["superlu"] + (["pardiso"] if pardiso_available() else []):
        with pytest.raises(ReductionError, match="singular"):
            factorize(bar_fe.K, label="free K", backend=backend)


@needs_pardiso
def test_auto_takes_pardiso_for_large_matrices_only(monkeypatch):
    monkeypatch.delenv("FEMBS_SOLVER", raising=False)
    assert choose_backend(solver.PARDISO_MIN_N) == "pardiso"
    assert choose_backend(solver.PARDISO_MIN_N - 1) == "superlu"
    monkeypatch.setenv("FEMBS_SOLVER", "superlu")
    assert choose_backend(10**6) == "superlu"


def test_auto_falls_back_to_superlu_without_mkl(no_mkl):
    assert not pardiso_available()
    assert choose_backend(10**6) == "superlu"
    A = _laplacian(6)
    f = factorize(A)
    assert f.backend == "superlu"
    x = np.arange(A.shape[0], dtype=float)
    assert np.allclose(f.solve(A @ x), x, atol=1e-10)
    with pytest.raises(ReductionError, match="needs Intel MKL's runtime"):
        factorize(A, backend="pardiso")


def test_reduction_runs_without_mkl(no_mkl, bar_fe, monkeypatch):
    # the whole Craig-Bampton path on the fallback, forced even for a small model
    from fembs_py.reduction.reduce import ReductionOptions, reduce_model

    monkeypatch.setattr(solver, "PARDISO_MIN_N", 0)
    red = reduce_model(bar_fe, ReductionOptions(modes=2, n_fixed=8))
    assert red.cb.factor.backend == "superlu" and red.nq == 2


def test_unknown_backends_are_errors(monkeypatch):
    with pytest.raises(ReductionError, match="unknown solver backend 'umfpack'"):
        factorize(_laplacian(3), backend="umfpack")
    monkeypatch.setenv("FEMBS_SOLVER", "mumps")
    with pytest.raises(ReductionError, match="FEMBS_SOLVER='mumps'"):
        choose_backend(10)


@pytest.mark.parametrize("backend", ["superlu", pytest.param("pardiso", marks=needs_pardiso)])
def test_upper_triangle_input_solves_the_whole_matrix(backend):
    # the Craig-Bampton stage hands over only the upper triangle of K's leading block
    A = _laplacian(7)
    big = sp.block_diag([A, sp.identity(5)], format="csr")
    U = leading_upper(big, A.shape[0])
    assert U.nnz == (A.nnz + A.shape[0]) // 2
    x = np.random.default_rng(5).standard_normal((A.shape[0], 3))
    f = factorize(U, backend=backend, upper=True)
    assert np.allclose(f.solve(A @ x), x, rtol=0, atol=1e-10)


@needs_pardiso
def test_pardiso_reports_and_releases_its_memory():
    A = _laplacian(10)
    fac = pardiso.PardisoFactor(sp.triu(A, format="csr"))
    # a 3-D nested-dissection Cholesky fills in: more entries than the triangle, fewer than dense
    assert (A.nnz + A.shape[0]) // 2 < fac.factor_nonzeros < A.shape[0] ** 2 / 2
    assert fac.memory_mb > 0
    b = np.ones(A.shape[0])
    assert np.allclose(A @ fac.solve(b), b, atol=1e-10)
    fac.release()
    with pytest.raises(RuntimeError, match="released"):
        fac.solve(b)


@needs_pardiso
def test_pardiso_cholesky_of_an_indefinite_matrix_is_an_error():
    # lowest eigenvalue of the 8^3 Laplacian: 3 (2 - 2 cos(pi/9)) = 0.36 < 0.5
    with pytest.raises(pardiso.PardisoError, match="error -4"):
        pardiso.PardisoFactor(sp.triu(_laplacian(8, shift=0.5), format="csr"), pardiso.SPD)


@needs_pardiso
def test_pardiso_64_bit_interface_gives_the_same_solution():
    # the interface pardiso_64 takes when a factor outgrows 32-bit indices (not reachable in a test)
    A = _laplacian(9, shift=0.5)
    b = np.random.default_rng(2).standard_normal((A.shape[0], 2))
    x32 = pardiso.PardisoFactor(sp.triu(A, format="csr"), pardiso.SYM_INDEF).solve(b)
    f64 = pardiso.PardisoFactor(sp.triu(A, format="csr"), pardiso.SYM_INDEF, index_bits=64)
    assert f64.index_bits == 64 and f64.factor_nonzeros > 0
    assert np.allclose(f64.solve(b), x32, rtol=0, atol=1e-12)


@needs_pardiso
def test_pardiso_out_of_memory_names_the_matrix(monkeypatch):
    def no_memory(*args, **kwargs):
        raise pardiso.PardisoError(-2, 12)

    monkeypatch.setattr(pardiso, "PardisoFactor", no_memory)
    with pytest.raises(ReductionError, match=r"big K \(216 rows\): PARDISO ran out of memory"):
        factorize(_laplacian(6), label="big K", backend="pardiso")


def _chain(soft: float, n: int = 200, stiff: float = 1e12) -> sp.csr_matrix:
    """Springs in series from the ground: stiffness ``stiff``, the middle one ``soft``."""
    k = np.full(n, stiff)
    k[n // 2] = soft
    main = k + np.append(k[1:], 0.0)
    return sp.diags([-k[1:], main, -k[1:]], [-1, 0, 1], format="csr")


@pytest.mark.parametrize("backend", ["superlu", pytest.param("pardiso", marks=needs_pardiso)])
def test_ill_conditioned_but_regular_is_accepted_and_a_mechanism_is_not(backend, caplog):
    # a soft link of 1 N/m in a 1e12 N/m chain: condition ~ 1e14, like a thin plate held at one
    # edge (FV12, 69k DOFs: 1.1e14), which the max-norm check of before rejected
    A = _chain(1.0)
    with caplog.at_level("WARNING"):
        f = factorize(A, backend=backend)
    assert any("ill-conditioned" in r.getMessage() for r in caplog.records)
    x = np.linspace(1.0, 2.0, A.shape[0])
    # the solve is as good as the conditioning allows: eps * cond = 6e-2 (measured 2e-2 with
    # PARDISO, less with SuperLU); a singular factor would be off by orders of magnitude
    assert np.linalg.norm(f.solve(A @ x) - x) / np.linalg.norm(x) < 0.15
    with pytest.raises(ReductionError, match="numerically singular|is singular"):
        factorize(_chain(1e-9), label="chain with a loose link", backend=backend)


def test_dense_blas_threads_limits_openblas_and_restores():
    """The reduction's dense products run on one OpenBLAS thread (solver.DENSE_BLAS_THREADS),
    restored afterwards; a numpy on another BLAS has no OpenBLAS to limit."""
    from threadpoolctl import threadpool_info

    def openblas():
        return [i["num_threads"] for i in threadpool_info() if i["internal_api"] == "openblas"]

    before = openblas()
    if not before:
        pytest.skip("numpy/scipy use no OpenBLAS here")
    with solver.dense_blas_threads():
        assert openblas() == [solver.DENSE_BLAS_THREADS] * len(before)
    assert openblas() == before
