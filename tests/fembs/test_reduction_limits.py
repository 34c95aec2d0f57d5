"""Bounded work and clear errors for mode counts and fmax beyond the mesh (issue 14 items 4, 5)."""

import re

import numpy as np
import pytest
import scipy.linalg as la

import fembs_py.reduction.reduce as reduce_mod
from boxes import box_fe
from fembs_py.errors import ReductionError
from fembs_py.reduction import ReductionOptions, build_coupling, reduce_model
from fembs_py.reduction.craig_bampton import _pencil_modes


@pytest.fixture(scope="module")
def small():
    """A 0.2 m x 50 mm x 50 mm tet10 box, 4 cubes: 243 DOFs, dense solves are instant."""
    return box_fe((0.2, 0.05, 0.05), (4, 1, 1))


@pytest.mark.parametrize("modes", [190, 2000, 100000])
def test_too_many_modes_name_the_most_the_mesh_gives(small, modes):
    """The most: 6 per interface - 6 + a quarter of the interior DOFs - 2 (the Krylov
    basis needs four interior vectors per mode); refused before any factorization."""
    cpl = build_coupling(small.mesh)
    n_max = cpl.n_bar - cpl.n_boundary - 2
    most = min(cpl.n_bar - 6, cpl.n_boundary - 6 + n_max // 4)
    with pytest.raises(ReductionError, match=rf"--modes {modes}: this mesh with the krylov basis .* gives at most "
                       rf"{most} elastic modes; --basis hcb --fixed-modes N gives up to {cpl.n_bar - 8}"):
        reduce_model(small, ReductionOptions(modes=modes))


def test_the_most_krylov_modes_are_given(small):
    """Exactly the stated maximum works, and those modes are the full model's lowest
    (dense reference, 1e-3: the basis is at its smallest, 4 vectors per mode)."""
    cpl = build_coupling(small.mesh)
    most = cpl.n_boundary - 6 + (cpl.n_bar - cpl.n_boundary - 2) // 4
    red = reduce_model(small, ReductionOptions(modes=most))
    w2 = la.eigh(red.K_bar.toarray(), red.M_bar.toarray(), eigvals_only=True)[6:]
    np.testing.assert_allclose(red.frequencies[:10], np.sqrt(w2[:10]) / (2 * np.pi), rtol=1e-3)


def test_too_many_fixed_interface_modes(small):
    cpl = build_coupling(small.mesh)
    n_max = cpl.n_bar - cpl.n_boundary - 2
    with pytest.raises(ReductionError, match=rf"--fixed-modes {n_max + 1}: .* at most {n_max} fixed-interface"):
        reduce_model(small, ReductionOptions(modes=None, n_fixed=n_max + 1, basis="hcb"))


def test_fmax_above_the_mesh_names_its_highest_frequency(small):
    """fmax = 1e9 Hz: stopped after one Craig-Bampton pass with the model's highest
    frequency, which a dense solve of the full pencil confirms within 2 % (ARPACK is
    asked for 1e-3)."""
    with pytest.raises(ReductionError, match="above the highest frequency this FE model resolves") as exc:
        reduce_model(small, ReductionOptions(fmax=1e9, modes=None))
    f_named = float(re.search(r"\(~([0-9.e+]+) Hz", str(exc.value)).group(1))
    cpl = build_coupling(small.mesh)
    from fembs_py.fe.model import expand_mass

    w2 = la.eigh(cpl.project(small.K).toarray(), cpl.project(expand_mass(small.m)).toarray(), eigvals_only=True)
    assert f_named == pytest.approx(np.sqrt(w2[-1]) / (2 * np.pi), rel=0.02)


def test_fmax_below_the_top_but_beyond_the_cap_stops_at_the_cap(small, monkeypatch):
    """With the size cap at 60 interior vectors, an fmax just below the model's top makes
    the basis double (48 -> 60) to the cap and stop there, with the cap named."""
    monkeypatch.setattr(reduce_mod, "FMAX_MAX_VECTORS", 60)
    cpl = build_coupling(small.mesh)
    top = reduce_mod.highest_frequency(cpl.project(small.K), cpl.project(reduce_mod.expand_mass(small.m)))
    with pytest.raises(ReductionError, match=r"the band is not closed with the basis size cap reached") as exc:
        reduce_model(small, ReductionOptions(fmax=0.9 * top, modes=None))
    n_int = int(re.search(r"cap reached \((\d+) interior", str(exc.value)).group(1))
    assert 60 <= n_int < 60 + 12  # the cap, rounded up to whole Krylov blocks (12 = 2 masters x 6)


def test_dependent_basis_vectors_are_dropped_not_a_traceback():
    """A basis with a repeated column (what an exhausted Krylov space gives): M is
    singular, the modes come from the independent part, equal to the unrepeated pencil's."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((8, 8))
    K0, M0 = A @ A.T + 8 * np.eye(8), np.diag(rng.uniform(1, 2, 8))
    V = np.eye(8)[:, [0, 1, 2, 3, 4, 5, 6, 7, 7]]
    w2, Y = _pencil_modes(V.T @ K0 @ V, V.T @ M0 @ V)
    assert len(w2) == 8
    np.testing.assert_allclose(w2, la.eigh(K0, M0, eigvals_only=True), rtol=1e-10)
    np.testing.assert_allclose(Y.T @ (V.T @ M0 @ V) @ Y, np.eye(8), atol=1e-10)
