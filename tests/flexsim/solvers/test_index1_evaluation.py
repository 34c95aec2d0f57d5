"""The index-1 right side's evaluation path (issue 15, work-precision): compiled rotation
matrices and coordinate rates, one system evaluation per right side, the cached normal-force
rows of friction. Each is checked against the plain NumPy formulation and against what the
equations require."""

from __future__ import annotations

import numpy as np
import pytest

from mech_helpers import slider_crank

from flexsim.errors import SimulationError
from flexsim.mbs import Friction, Joint, RigidBody, System
from flexsim.mbs.rotation import quaternion_rates
from flexsim.simulate import initial_state
from flexsim.solvers.base import Counters, accelerations_fixed_point
from flexsim.solvers.initial import accelerations
from flexsim.solvers.index1 import (Index1Problem, matrix_to_quat, quat_to_matrix,
                                    quat_to_matrix_numpy)


def test_rotation_matrices_of_quaternions_match_the_formula_and_are_rotations():
    rng = np.random.default_rng(7)
    p = rng.normal(size=(200, 4)) * rng.uniform(0.1, 10.0, size=(200, 1))  # not normalized
    R = quat_to_matrix(p)
    # the same arithmetic as the entry-by-entry NumPy formula: agreement to a few ulps
    # (it is bit for bit where the compiler keeps the operation order, as numba does)
    np.testing.assert_allclose(R, quat_to_matrix_numpy(p), rtol=0, atol=4e-16)
    # orthonormal with determinant +1 to round-off (a few 1e-16 for entries of size 1)
    eye = np.einsum("bij,bkj->bik", R, R)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("R", [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
                               np.diag([-1.0, -1.0, 1.0])])
def test_matrix_to_quat_inverts_quat_to_matrix_on_every_branch(R):
    # the four branches of Shepperd's method (largest of trace and diagonal), then random
    rng = np.random.default_rng(3)
    mats = [R] + list(quat_to_matrix(rng.normal(size=(50, 4))))
    for M in mats:
        p = matrix_to_quat(M)
        assert p[0] >= 0.0 and abs(np.linalg.norm(p) - 1.0) < 1e-15
        np.testing.assert_allclose(quat_to_matrix(p[None])[0], M, rtol=0, atol=1e-15)


def _reference_rhs(prob, t, y):
    """The index-1 right side written with the generic pieces (one fixed-point pass for a
    system without multiplier-dependent forces), from unpack's copies."""
    s = prob.s
    c, u = prob.unpack(y)
    phi, B, phit, rhs = s.constraints(t, c, u)
    if prob.stab == "baumgarte" and phi.size:
        rhs = rhs - 2.0 * prob.wb * (B @ u + phit) - prob.wb ** 2 * phi
    ud, lam, _ = accelerations_fixed_point(s, t, c, u, B, rhs, prob.lam)
    lay = s.layout
    pd = quaternion_rates(y[prob.i_p].reshape(prob.nb, 4), u[lay.ix_th].reshape(prob.nb, 3))
    return np.concatenate([u[lay.ix_x], pd.ravel(), u[lay.ix_q], ud]), lam, (c, u, B, rhs)


@pytest.mark.parametrize("stab", ["baumgarte", "none"])
def test_index1_right_side_equals_the_generic_formulation_and_solves_the_kkt_system(stab):
    s = slider_crank(1)  # two bodies with a mode each and a rigid slider, a closed loop
    c, u, _ = initial_state(s)
    prob = Index1Problem(s, stab, 20.0, Counters())
    rng = np.random.default_rng(11)
    y = prob.pack(c, u)
    y = y + 1e-2 * rng.normal(size=y.size)  # off the constraints: the Baumgarte terms act
    f = prob.rhs(0.3, y)
    ref, lam_ref, (c1, u1, B, rhs) = _reference_rhs(prob, 0.3, y)
    # the same operations on the same numbers (np.linalg.solve of the same KKT matrix, the
    # rates in the same expression order): equal to a few ulps of the largest entry
    scale = np.abs(ref).max()
    np.testing.assert_allclose(f, ref, rtol=0, atol=1e-14 * scale)
    ud, lam = prob.accelerations(0.3, c1, u1)
    np.testing.assert_allclose(lam, lam_ref, rtol=0, atol=1e-14 * np.abs(lam_ref).max())
    # and what the equations require: M u' + B^T lam = f, B u' = the stabilized right side
    M, fr, _ = s.mass_force(0.3, c1, u1, lam)
    res = M @ ud + B.T @ lam - fr
    assert np.abs(res).max() < 1e-10 * max(np.abs(fr).max(), np.abs(B.T @ lam).max())
    assert np.abs(B @ ud - rhs).max() < 1e-10 * max(1.0, np.abs(rhs).max())


def test_singular_kkt_matrix_is_reported_by_name():
    # two identical joints: the constraint rows repeat, so the KKT matrix is singular
    s = System(gravity=[0.0, -9.81, 0.0])
    s.add_body(RigidBody("b", 1.0, [1e-2] * 3))
    s.add_joint(Joint("j1", "spherical", "world", "origin", "b", "origin"))
    s.add_joint(Joint("j2", "spherical", "world", "origin", "b", "origin"))
    s.finalize()
    prob = Index1Problem(s, "none", 0.0, Counters())
    c = s.initial_config()
    y = prob.pack(c, np.zeros(s.nv))
    with pytest.raises(SimulationError, match="singular mass/constraint matrix"):
        prob.rhs(0.0, y)


def test_friction_normal_force_reads_the_rows_of_its_joint():
    # a slider on a rail along x under gravity -y: the normal force is the weight, carried by
    # the rail's perp rows; with all rows and with a dropped row (the cached row positions
    # must follow the active rows)
    s = System(gravity=[0.0, -9.81, 0.0])
    s.add_body(RigidBody("b", 2.0, [1e-2] * 3))
    s.add_joint(Joint("rail", "prismatic", "world", "origin", "b", "origin", axis=[1, 0, 0]))
    s.add_force(Friction("f", "rail", coefficient=0.3, v_reg=1e-3))
    c, u, _ = initial_state(s)
    _, lam = accelerations(s, 0.0, c, u)
    ev = s.evaluate(0.0, c, u, lam)
    # the weight m g = 19.62 N (the multipliers solve the static balance to round-off)
    assert abs(ev.normal_force("rail") - 2.0 * 9.81) < 1e-9
    full = np.zeros(s.nrows)
    full[s.active] = lam
    j = s.joint("rail")
    starts = np.cumsum([0] + [p.rows for p in j.kind.primitives])
    perp = [int(starts[k]) for k, p in enumerate(j.kind.primitives) if p.kind == "perp"]
    r0 = int(s.row_start[s.joint_index["rail"]])
    expect = float(np.hypot(*full[[r0 + r for r in perp]]))
    assert ev.normal_force("rail") == expect
    # drop the first perp row: its multiplier counts as zero, the others shift down by one
    s.active[r0 + perp[0]] = False
    lam2 = full[s.active]
    ev2 = s.evaluate(0.0, c, u, lam2)
    assert ev2.normal_force("rail") == abs(full[r0 + perp[1]])
    s.active[:] = True


def _friction_slider_crank():
    s = slider_crank(1)
    s.add_force(Friction("fric", "guide", coefficient=0.3, force=2.0, v_reg=1e-3))
    s.finalize()
    return s


def test_fixed_point_with_one_factorization_solves_the_friction_equations():
    # The fixed point factorizes the KKT matrix once and re-applies only the friction per
    # pass. Its result must satisfy the full equations at its own multipliers: the mass
    # matrix and forces evaluated from scratch there (M u' + B^T lam = f(lam), B u' = rhs).
    s = _friction_slider_crank()
    c, u, _ = initial_state(s)
    u = u + 0.5  # slipping, with velocity-dependent terms; off the velocity constraint is fine
    phi, B, phit, rhs = s.constraints(0.2, c, u)
    ud, lam, passes = accelerations_fixed_point(s, 0.2, c, u, B, rhs, np.zeros(len(phi)))
    # The passes are a contraction, and the stop is the first pass whose change is within
    # LAMBDA_RTOL of the multipliers (the same passes, replayed with a fixed count from the
    # same start, give the sequence of iterates).
    from flexsim.solvers.base import LAMBDA_RTOL

    iterates = [np.zeros(len(phi))] + [
        accelerations_fixed_point(s, 0.2, c, u, B, rhs, np.zeros(len(phi)), k)[1]
        for k in range(1, passes + 1)]
    assert np.array_equal(iterates[-1], lam)
    # the friction reads the multipliers: the first pass, which had no normal force yet (lam = 0),
    # is off the converged multipliers by about mu = 0.3 of their size (measured 0.30)
    assert np.abs(lam - iterates[1]).max() > 0.1 * np.abs(lam).max()
    changes = [np.abs(b - a).max() for a, b in zip(iterates, iterates[1:])]
    size = np.abs(lam).max()
    # (below 1e-14 of the multipliers a change is round-off, with no rate to check)
    assert all(d1 < 0.9 * d0 for d0, d1 in zip(changes[:-1], changes[1:]) if d1 > 1e-14 * size), changes
    assert changes[-1] <= LAMBDA_RTOL * size < changes[-2], changes[-2:]
    M, f, _ = s.mass_force(0.2, c, u, lam)
    scale = max(np.abs(f).max(), np.abs(B.T @ lam).max())
    # the fixed point stops at a multiplier change of 1e-12 of their size; a contraction of
    # about mu = 0.3 leaves at most a few 1e-12 of the friction in f
    assert np.abs(M @ ud + B.T @ lam - f).max() < 1e-10 * scale
    assert np.abs(B @ ud - rhs).max() < 1e-10 * max(1.0, np.abs(rhs).max())


def test_kkt_back_substitution_equals_the_dense_solve_and_reports_singular_matrices():
    from flexsim.solvers.base import kkt_back_substitute, kkt_factor, kkt_solve

    rng = np.random.default_rng(5)
    A = rng.normal(size=(6, 6))
    M = A @ A.T + 6 * np.eye(6)
    B = rng.normal(size=(2, 6))
    f, rhs = rng.normal(size=6), rng.normal(size=2)
    x, lam = kkt_solve(M, B, f, rhs)
    x2, lam2 = kkt_back_substitute(kkt_factor(M, B), f, rhs, 6)
    # the same LU with partial pivoting: agreement to round-off of a condition ~1e2 system
    np.testing.assert_allclose(x2, x, rtol=0, atol=1e-12 * np.abs(x).max())
    np.testing.assert_allclose(lam2, lam, rtol=0, atol=1e-12 * np.abs(lam).max())
    # a constraint row of zeros (no body it acts on): an exactly zero pivot
    with pytest.raises(SimulationError, match="singular mass/constraint matrix"):
        kkt_factor(M, np.vstack([B[0], np.zeros(6)]))


@pytest.mark.parametrize("method", ["radau-index1", "bdf-index1"])
def test_lean_lapack_factorization_gives_scipys_solution(method, monkeypatch):
    # radau-index1 / bdf-index1 replace scipy's lu_factor / lu_solve by LAPACK's getrf /
    # getrs (index1._lean_lu). The run must be the one scipy's own factorization gives: the
    # same pivoting, so the same steps, and signals equal to round-off amplified over a run.
    import flexsim
    from flexsim.solvers import index1

    from pathlib import Path

    root = Path(__file__).resolve().parents[3]  # the small-deflection pendulum benchmark
    model = flexsim.load(root / "benchmarks" / "convergence" / "pendulum.toml").with_values(
        {"simulation.t_end": 0.05})
    lean = model.run(None, integrator=method, tolerance=1e-6)
    used = []
    orig = index1._lean_lu
    monkeypatch.setattr(index1, "_lean_lu", lambda solver: used.append(orig(solver)) or solver)
    plain = model.run(None, integrator=method, tolerance=1e-6)
    monkeypatch.setattr(index1, "_lean_lu", lambda solver: solver)
    own = model.run(None, integrator=method, tolerance=1e-6)
    assert used and all(getattr(sv.lu, "__module__", "") == index1.__name__ for sv in used)
    assert own.stats.steps == lean.stats.steps == plain.stats.steps
    for name in ("joints.pivot.position", "joints.pivot.velocity", "bodies.rod.q.1"):
        a, b = np.asarray(lean.results.signals[name]), np.asarray(own.results.signals[name])
        scale = max(np.abs(b).max(), 1e-300)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale)
