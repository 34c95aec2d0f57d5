"""The classical Hurty-Craig-Bampton basis (issue 14 item 3) against the full FE model."""

import numpy as np
import pytest
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from fembs_py.errors import ReductionError
from fembs_py.reduction import ReductionOptions, reduce_model
from boxes import box_fe


@pytest.fixture(scope="module")
def hcb(bar_fe):
    """The issue's case: frame at 'root', a second interface at the far end, 8 fixed modes."""
    return reduce_model(bar_fe, ReductionOptions(modes=None, frame="root", n_fixed=8, basis="hcb"))


def test_hcb_basis_is_6_plus_8_coordinates(hcb):
    """12 constraint modes (two masters) + 8 fixed-interface modes; the frame master's six
    are held, so 6 + 8 = 14 modes, spanning exactly that basis (nothing added)."""
    assert hcb.cb.V.shape[1] == 12 + 8 and hcb.nq == 14
    assert hcb.cb.method == "modes" and len(hcb.cb.fixed_frequencies) == 8
    # the kept modes lie in span(V): V X reproduces them, and X is square and invertible
    assert hcb.X.shape == (20, 14) and np.linalg.matrix_rank(hcb.X[np.r_[6:20]]) == 14


def test_fixed_interface_frequencies_equal_the_clamped_full_model(hcb):
    """Both masters clamped: ARPACK on the full interior K_ii, M_ii (independent of our
    solver path) gives the same 8 lowest frequencies to 1e-8 (both are converged
    eigensolutions of one pencil; measured ~1e-12)."""
    K, M, nb = hcb.K_bar, hcb.M_bar, hcb.coupling.n_boundary
    ni = K.shape[0] - nb
    Kii, Mii = sp.csc_matrix(K[:ni, :ni]), sp.csc_matrix(M[:ni, :ni])
    w2 = np.sort(sla.eigsh(Kii, 8, Mii, sigma=0, return_eigenvectors=False, v0=np.ones(ni)))
    np.testing.assert_allclose(hcb.cb.fixed_frequencies, np.sqrt(w2) / (2 * np.pi), rtol=1e-8)


def test_constraint_modes_are_the_static_ones(hcb):
    """Psi = -K_ii^-1 K_ib by a direct sparse solve (SuperLU), to 1e-8 of its size."""
    K, nb = hcb.K_bar, hcb.coupling.n_boundary
    ni = K.shape[0] - nb
    psi = -sla.spsolve(sp.csc_matrix(K[:ni, :ni]), K[:ni, ni:].toarray())
    np.testing.assert_allclose(hcb.cb.V[:ni, :nb], psi, atol=1e-8 * np.abs(psi).max())


def test_static_deflection_at_the_far_interface_is_exact(hcb):
    """A unit force or moment at 'tip' with 'root' held: the constraint modes span the
    static response, so the reduced deflection u = Phi Omega^-2 Phi^T f of all 14 modes
    equals the full FE solve (direct sparse solve) to 1e-8, all six directions (roundoff
    of cond(K) ~ 1e9 x eps; measured ~1e-11)."""
    K, cpl = hcb.K_bar, hcb.coupling
    keep = np.setdiff1d(np.arange(K.shape[0]), cpl.master_bar("root"))
    tip = cpl.master_bar("tip")
    F = np.zeros((K.shape[0], 6))
    F[tip, np.arange(6)] = 1.0
    U = sla.spsolve(sp.csc_matrix(K[keep][:, keep]), F[keep])
    full = U[np.searchsorted(keep, tip)]                     # (6 tip DOFs, 6 loads)
    Phi_tip = hcb.modes_bar[tip]
    reduced = Phi_tip @ (Phi_tip.T / hcb.omega[:, None] ** 2)
    np.testing.assert_allclose(reduced, full, rtol=1e-8, atol=1e-8 * np.abs(full).max())


def test_hcb_with_every_interior_mode_is_the_full_model():
    """All fixed-interface modes but the two highest (the eigensolvers' limit, n_max) plus the
    constraint modes span the coupled space less two directions: the free-free band equals
    a dense solve of the full pencil to 1e-6 (the two missing element-level directions
    shift it by 1.2e-7 measured; with nothing missing it would be roundoff)."""
    fe = box_fe((0.2, 0.05, 0.05), (4, 1, 1))
    probe = reduce_model(fe, ReductionOptions(modes=1, n_fixed=4, basis="hcb"))
    n_all = probe.K_bar.shape[0] - probe.coupling.n_boundary - 2
    red = reduce_model(fe, ReductionOptions(modes=None, n_fixed=n_all, basis="hcb"))
    w2 = la.eigh(red.K_bar.toarray(), red.M_bar.toarray(), eigvals_only=True)[6:]
    n = 12  # the low band; the last two interior directions are not in the basis
    np.testing.assert_allclose(red.frequencies[:n], np.sqrt(w2[:n]) / (2 * np.pi), rtol=1e-6)


def test_hcb_modes_option_truncates_and_checks(bar_fe):
    red = reduce_model(bar_fe, ReductionOptions(modes=3, frame="root", n_fixed=8, basis="hcb"))
    assert red.nq == 3
    with pytest.raises(ReductionError, match=r"--modes 15: the HCB basis .* gives at most 14 elastic modes"):
        reduce_model(bar_fe, ReductionOptions(modes=15, frame="root", n_fixed=8, basis="hcb"))
    with pytest.raises(ReductionError, match="basis 'hcb' needs the number of fixed-interface normal modes"):
        ReductionOptions(basis="hcb")
    with pytest.raises(ReductionError, match="unknown basis 'cms'"):
        ReductionOptions(basis="cms", n_fixed=3)
