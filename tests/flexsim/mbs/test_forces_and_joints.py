"""Force elements and the remaining joint types against closed-form results."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import G, fixed_modal, rail_slider, run

from flexsim.errors import FlexsimError
from flexsim.functions import Constant, Harmonic
from flexsim.mbs import (BumpStop, Friction, Joint, JointForce, JointSpringDamper, Load, RigidBody,
                         SpringDamper, System)
from lumped import lumped_beam_sid


def _slider(mass=1.0, gravity=(0, 0, 0), velocity=None):
    return rail_slider(mass, gravity, velocity=velocity)


def test_spring_damper_oscillator_and_static_length():
    m, k, L0 = 2.0, 200.0, 0.5
    s = _slider(m, gravity=(G, 0, 0))
    s.add_world_frame("anchor", [-1.0, 0, 0])
    s.add_force(SpringDamper("spring", "world", "anchor", "m", "origin", stiffness=k, length=L0))
    st, rec = run(s, t_end=0.1, start="static", output_step=0.1)
    assert st.status == "ok", st.message
    # spring length at rest = L0 + m g / k; the axial (tension) force = m g
    # static solver stops at a force residual of 1e-9 of the largest force: 1e-7 relative
    assert rec[0][1]["bodies/m/position"][0] + 1.0 == pytest.approx(L0 + m * G / k, rel=1e-7)
    assert rec[0][1]["forces/spring/value"][0] == pytest.approx(m * G, rel=1e-7)


def test_damped_spring_decay():
    m, k, c = 1.0, 400.0, 4.0
    s = _slider(m, velocity=[1.0])
    s.add_force(SpringDamper("sd", "world", "origin", "m", "origin", stiffness=k, damping=c))
    st, rec = run(s, t_end=0.6, integrator="rk45-index1", tolerance=1e-10, output_step=0.002)
    t = np.array([r[0] for r in rec])
    x = np.array([r[1]["bodies/m/position"][0] for r in rec])
    zeta = c / (2 * np.sqrt(k * m))
    wn = np.sqrt(k / m)
    wd = wn * np.sqrt(1 - zeta ** 2)
    exact = np.exp(-zeta * wn * t) * np.sin(wd * t) / wd
    np.testing.assert_allclose(x, exact, atol=1e-7)  # rk45 at 1e-10: ~1e-9 global error


def test_joint_spring_torsional_period():
    J, k = 0.02, 8.0
    s = System()
    s.add_body(RigidBody("disc", 1.0, [J, J, J]))
    s.add_joint(Joint("axle", "revolute", "world", "origin", "disc", "origin", axis=[0, 0, 1],
                      position=[0.1]))
    s.add_force(JointSpringDamper("tors", "axle", stiffness=k))
    st, rec = run(s, t_end=0.5, integrator="gen-alpha", tolerance=1e-9, output_step=0.01)
    t = np.array([r[0] for r in rec])
    phi = np.array([r[1]["joints/axle/position"][0] for r in rec])
    np.testing.assert_allclose(phi, 0.1 * np.cos(np.sqrt(k / J) * t), atol=2e-5)  # order-2 phase error


@pytest.mark.parametrize("exponent", [1.0, 2.0])
def test_bump_stop_static_penetration(exponent):
    m, k = 1.0, 1e4
    s = _slider(m, gravity=(-G, 0, 0))
    s.add_force(BumpStop("stop", "rail", lower=-0.1, stiffness=k, damping=10.0, exponent=exponent))
    st, rec = run(s, t_end=0.05, start="static", output_step=0.05)
    assert st.status == "ok", st.message
    x = rec[-1][1]["joints/rail/position"][0]
    assert -0.1 - x == pytest.approx((m * G / k) ** (1 / exponent), rel=1e-7)
    assert rec[-1][1]["forces/stop/value"][0] == pytest.approx(m * G, rel=1e-7)


def test_bump_stop_bounces_back_and_never_pulls():
    s = _slider(1.0, velocity=[-1.0])
    s.add_force(BumpStop("stop", "rail", lower=-0.05, upper=0.05, stiffness=1e5))
    st, rec = run(s, t_end=0.15, integrator="gen-alpha", tolerance=1e-7, output_step=0.001)
    v = np.array([r[1]["joints/rail/velocity"][0] for r in rec])
    F = np.array([r[1]["forces/stop/value"][0] for r in rec])
    x = np.array([r[1]["joints/rail/position"][0] for r in rec])
    assert v[-1] == pytest.approx(1.0, rel=1e-3)  # elastic stop: speed restored
    assert np.all(F[x > -0.05] == 0.0) and np.all(F >= 0.0)


def test_coulomb_friction_constant_force_deceleration():
    s = _slider(1.0, velocity=[1.0])
    s.add_force(Friction("f", "rail", force=2.0, v_reg=1e-4))
    st, rec = run(s, t_end=0.8, integrator="gen-alpha", tolerance=1e-7, output_step=0.05)
    t = np.array([r[0] for r in rec])
    v = np.array([r[1]["joints/rail/velocity"][0] for r in rec])
    slide = t < 0.45
    np.testing.assert_allclose(v[slide], 1.0 - 2.0 * t[slide], atol=1e-6)
    assert np.all(np.abs(v[t > 0.55]) < 1e-3)  # sticks (regularized: creep below v_reg)


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_coulomb_friction_from_normal_reaction(integrator):
    """Block on a horizontal rail, gravity -y: deceleration mu g from the rail reaction."""
    mu = 0.2
    s = _slider(3.0, gravity=(0, -G, 0), velocity=[1.0])
    s.add_force(Friction("f", "rail", coefficient=mu, v_reg=1e-4))
    st, rec = run(s, t_end=0.3, integrator=integrator, tolerance=1e-8, output_step=0.05)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    v = np.array([r[1]["joints/rail/velocity"][0] for r in rec])
    np.testing.assert_allclose(v, 1.0 - mu * G * t, atol=1e-5)


def test_friction_needs_suitable_joint():
    s = System()
    s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    s.add_joint(Joint("sph", "spherical", "world", "origin", "b", "origin"))
    s.add_force(Friction("f", "sph", coefficient=0.1))
    with pytest.raises(FlexsimError, match="friction 'f'.*needs a revolute or prismatic"):
        s.finalize()


def test_tip_torque_rotates_the_node_by_ML_over_EI():
    sid = lumped_beam_sid(n_elements=10, n_modes=30, width=0.02, height=0.02)
    Mz = 2.0
    s = fixed_modal(sid, second_order=False)
    s.add_force(Load("t", "torque", "body", "tip", [0, 0, 1], Constant(Mz)))
    st, rec = run(s, t_end=0.01, start="static", output_step=0.01)
    q = rec[0][1]["bodies/body/q"]
    EI = 2.1e11 * 0.02 ** 4 / 12
    tip = sid.node("tip")
    # pure bending: deflection M L^2 / (2 EI), exact for cubic elements with all 30 modes
    # (the torque enters through Psi^T t); measured 6e-11 relative.
    assert (tip.phi.m0 @ q)[1] == pytest.approx(Mz / (2 * EI), rel=1e-8)
    # the rotation M L / EI: the reference chain condenses its (massless) rotations, which
    # under a moment loses the local term K_rr^-1 m; the error is 2.9 % at 10 elements and
    # halves with the element count (1.4 % at 20, 0.7 % at 40): a property of the test SID.
    assert (tip.psi.m0 @ q)[2] == pytest.approx(Mz / EI, rel=0.035)


def test_spherical_pendulum_energy():
    s = System(gravity=[0, 0, -G])
    s.add_body(RigidBody("bob", 1.0, [1e-3] * 3, com=[0.5, 0, 0]))
    s.add_joint(Joint("ball", "spherical", "world", "origin", "bob", "origin", velocity=[0, 0, 2.0]))
    st, rec = run(s, t_end=1.0, integrator="rk45-index1", tolerance=1e-10, output_step=0.01)
    assert st.status == "ok", st.message

    def energy(r):
        R, w = r["bodies/bob/rotation"], r["bodies/bob/angular_velocity"]
        c = R @ np.array([0.5, 0, 0])
        vc = np.cross(w, c)
        return 0.5 * vc @ vc + 0.5 * 1e-3 * w @ w + G * c[2]

    E = np.array([energy(r) for _, r in rec])
    assert np.ptp(E) < 1e-7
    assert abs(rec[0][1]["joints/ball/velocity"][2] - 2.0) < 1e-12


def test_cylindrical_joint_free_fall_and_spin():
    s = System(gravity=[0, 0, -G])
    s.add_body(RigidBody("rotor", 1.0, [0.1, 0.1, 0.2]))
    s.add_joint(Joint("cyl", "cylindrical", "world", "origin", "rotor", "origin", axis=[0, 0, 1],
                      velocity=[3.0, 0.0]))
    st, rec = run(s, t_end=0.5, integrator="gen-alpha", tolerance=1e-9, output_step=0.1)
    t = np.array([r[0] for r in rec])
    pos = np.array([r[1]["joints/cyl/position"] for r in rec])
    np.testing.assert_allclose(pos[:, 0], 3.0 * t, atol=1e-8)
    np.testing.assert_allclose(pos[:, 1], -0.5 * G * t ** 2, atol=1e-8)


def test_universal_joint_pendulum_energy():
    s = System(gravity=[0, 0, -G])
    s.add_body(RigidBody("arm", 1.0, [1e-3, 0.02, 0.02], com=[0.0, 0.0, -0.4]))
    s.add_joint(Joint("cross", "universal", "world", "origin", "arm", "origin", axis=[1, 0, 0],
                      axis2=[0, 1, 0], position=[0.3, -0.2], velocity=[0.0, 1.0]))
    st, rec = run(s, t_end=1.0, integrator="rk45-index1", tolerance=1e-10, output_step=0.01)
    assert st.status == "ok", st.message
    assert rec[0][1]["joints/cross/position"] == pytest.approx([0.3, -0.2], abs=1e-10)

    def energy(r):
        R, w = r["bodies/arm/rotation"], r["bodies/arm/angular_velocity"]
        c = R @ np.array([0, 0, -0.4])
        vc = np.cross(w, c)
        Jw = R @ np.diag([1e-3, 0.02, 0.02]) @ R.T
        return 0.5 * vc @ vc + 0.5 * w @ Jw @ w + G * c[2]

    E = np.array([energy(r) for _, r in rec])
    assert np.ptp(E) < 1e-7


def test_harmonic_force_resonance_free_response():
    """Forced undamped oscillator x'' + w^2 x = (F/m) sin(W t): closed form from rest."""
    m, k, F, W = 1.0, 100.0, 1.0, 4.0
    s = _slider(m)
    s.add_force(SpringDamper("k", "world", "origin", "m", "origin", stiffness=k))
    s.add_force(Load("push", "force", "m", "origin", [1, 0, 0], Harmonic(F, W / (2 * np.pi))))
    st, rec = run(s, t_end=1.0, integrator="rk45-index1", tolerance=1e-10, output_step=0.01)
    t = np.array([r[0] for r in rec])
    x = np.array([r[1]["bodies/m/position"][0] for r in rec])
    w = np.sqrt(k / m)
    exact = F / m / (w ** 2 - W ** 2) * (np.sin(W * t) - W / w * np.sin(w * t))
    np.testing.assert_allclose(x, exact, atol=1e-8)


def test_revolute_friction_torque_from_radial_reaction():
    """A disc on a horizontal axle (gravity -y, axis z): the axle carries m g radially, so the
    friction torque is mu m g r and the spin decays linearly at mu m g r / J."""
    m, J, mu, r = 2.0, 0.05, 0.3, 0.02
    s = System(gravity=[0, -G, 0])
    s.add_body(RigidBody("disc", m, [J, J, J]))
    s.add_joint(Joint("axle", "revolute", "world", "origin", "disc", "origin", axis=[0, 0, 1],
                      velocity=[5.0]))
    s.add_force(Friction("bearing", "axle", coefficient=mu, radius=r, v_reg=1e-4))
    st, rec = run(s, t_end=0.5, integrator="gen-alpha", tolerance=1e-8, output_step=0.1)
    assert st.status == "ok", st.message
    t = np.array([x[0] for x in rec])
    om = np.array([x[1]["joints/axle/velocity"][0] for x in rec])
    np.testing.assert_allclose(om, 5.0 - mu * m * G * r / J * t, atol=1e-6)
    assert rec[-1][1]["forces/bearing/value"][0] == pytest.approx(-mu * m * G * r, rel=1e-6)


def test_joint_force_as_function_of_a_joint_angle():
    """A torque tau(phi) = -k phi written as a joint_force (function of the angle, period
    2 pi) behaves like a torsional spring: period 2 pi sqrt(J / k)."""
    from flexsim.functions import Table

    J, k = 0.02, 8.0
    xs = np.linspace(0.0, 2 * np.pi, 401)
    # the angle modulo 2 pi: small negative angles map to just below 2 pi
    tau = np.where(xs < np.pi, -k * xs, -k * (xs - 2 * np.pi))
    s = System()
    s.add_body(RigidBody("disc", 1.0, [J, J, J]))
    s.add_joint(Joint("axle", "revolute", "world", "origin", "disc", "origin", axis=[0, 0, 1],
                      position=[0.1]))
    s.add_force(JointForce("spring", "axle", "axle", Table(xs, tau), period=2 * np.pi))
    st, rec = run(s, t_end=0.5, integrator="rk45-index1", tolerance=1e-9, output_step=0.01)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    phi = np.array([r[1]["joints/axle/position"][0] for r in rec])
    # the natural cubic spline through a sawtooth smooths the jump at pi only (never reached);
    # elsewhere it is linear to rounding: the closed form holds to the integration error.
    np.testing.assert_allclose(phi, 0.1 * np.cos(np.sqrt(k / J) * t), atol=1e-5)
