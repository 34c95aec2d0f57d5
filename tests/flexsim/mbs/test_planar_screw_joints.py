"""The planar and screw joints (records in flexsim.joint_types) against analytic motion.

A planar joint (normal z) leaves a rigid body the free planar motion: under gravity in the
plane its centre of mass follows the parabola of a thrown point and it turns at a constant
rate. A screw (axis z, pitch p [m/rad]) ties the slide to the angle, z = p theta, so one
coordinate with the inertia ``J + m p^2``; its work balance holds with a torque and with a
drive. The compiled kernels and the NumPy reference give the same rows.
"""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import G, run

from flexsim.errors import FlexsimError
from flexsim.functions import Harmonic
from flexsim.joint_types import JOINT_TYPES
from flexsim.mbs import Joint, Load, RigidBody, System

MASS = 2.0
INERTIA = np.array([0.3, 0.5, 0.4])  # principal [kg m^2]; z is the joint axis
PITCH = 0.02  # m/rad: a lead of 2 pi * 0.02 = 0.126 m per turn
TOL = 1e-10  # the runs' error tolerance


def _planar_system(v0):
    s = System(gravity=[0.0, -G, 0.0])
    s.add_body(RigidBody("b", MASS, INERTIA))
    s.add_joint(Joint("pl", "planar", "world", "origin", "b", "origin", axis=[0, 0, 1],
                      position=[0.0, 0.0, 0.0], velocity=v0))
    return s


def _samples(rec, key):
    return np.array([r[key] for _, r in rec])


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_planar_joint_free_motion(integrator):
    vx, vy, om = 1.5, 2.0, 3.0
    s = _planar_system([vx, vy, om])
    st, rec = run(s, t_end=0.5, integrator=integrator, tolerance=TOL, step=1e-3, output_step=0.01)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    q = _samples(rec, "joints/pl/position")
    p = _samples(rec, "bodies/b/position")
    R = _samples(rec, "bodies/b/rotation").reshape(-1, 3, 3)
    # Analytic free planar motion: x = vx t, y = vy t - g t^2 / 2, angle = om t (the body
    # turns about a principal axis, so no torque arises). Both integrators reproduce a
    # quadratic within their error control; the displacements are O(1 m) and the
    # tolerance 1e-10: 1e-6 m / rad leaves four decades of margin for the adaptive steps.
    x, y, th = vx * t, vy * t - 0.5 * G * t ** 2, om * t
    np.testing.assert_allclose(q[:, 0], x, atol=1e-6)
    np.testing.assert_allclose(q[:, 1], y, atol=1e-6)
    np.testing.assert_allclose(q[:, 2], th, atol=1e-6)
    # The plane axes for the normal z are x and y: the coordinates are the world position.
    np.testing.assert_allclose(p[:, :2], np.column_stack([x, y]), atol=1e-6)
    # Out of the plane: the position constraint holds to the assembly/projection tolerance
    # (1e-10 m and rad are the solver's constraint tolerances; 1e-8 leaves margin).
    assert np.abs(p[:, 2]).max() < 1e-8
    assert np.abs(R[:, :, 2] - [0.0, 0.0, 1.0]).max() < 1e-8


def _screw_system(drive=None, torque=0.0):
    s = System(gravity=[0.0, 0.0, -G])
    s.add_body(RigidBody("nut", MASS, INERTIA))
    s.add_joint(Joint("sc", "screw", "world", "origin", "nut", "origin", axis=[0, 0, 1],
                      drive=drive, position=None if drive else [0.0],
                      velocity=None if drive else [4.0], parameters={"pitch": PITCH}))
    if torque:
        s.add_force(Load("T", "torque", "nut", "origin", [0, 0, 1], lambda t: torque))
    return s


def _energy(rec):
    """Kinetic plus potential energy [J] of the nut from its recorded state."""
    v = _samples(rec, "bodies/nut/velocity")
    w = _samples(rec, "bodies/nut/angular_velocity")
    z = _samples(rec, "bodies/nut/position")[:, 2]
    return 0.5 * MASS * (v ** 2).sum(axis=1) + 0.5 * (w ** 2 * INERTIA).sum(axis=1) + MASS * G * z


def test_screw_translation_follows_the_angle_and_the_torque_work():
    torque = 1.0  # N m, about the axis
    s = _screw_system(torque=torque)
    st, rec = run(s, t_end=1.0, tolerance=TOL, step=1e-3, output_step=0.01,
                  options={"rho_inf": 1.0})
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    th = _samples(rec, "joints/sc/position")[:, 0]
    z = _samples(rec, "bodies/nut/position")[:, 2]
    # Translation = pitch x angle at every sample, to the constraint tolerance (1e-10 m;
    # 1e-8 m leaves margin for the projection after a step).
    assert np.abs(z - PITCH * th).max() < 1e-8
    # Analytic: (J_zz + m p^2) theta'' = T - m g p, theta(0) = 0, theta'(0) = 4 rad/s.
    acc = (torque - MASS * G * PITCH) / (INERTIA[2] + MASS * PITCH ** 2)
    np.testing.assert_allclose(th, 4.0 * t + 0.5 * acc * t ** 2, atol=1e-6)
    # Work balance: T (theta - theta0) = change of kinetic + potential energy. rho_inf = 1
    # keeps gen-alpha free of numerical damping, so the energy error is the integration
    # error at tolerance 1e-10 (~1e-9 J here); 1e-6 J of ~4 J is the stated margin.
    work = torque * (th - th[0])
    E = _energy(rec)
    np.testing.assert_allclose(E - E[0], work, atol=1e-6)


def test_driven_screw_work_of_the_drive():
    drive = Harmonic(amplitude=2.0, frequency=1.5)  # theta(t) [rad]
    s = _screw_system(drive=drive)
    st, rec = run(s, t_end=1.0, integrator="rk45-index1", tolerance=TOL, step=1e-3, output_step=1e-3)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    th = drive.value(t)
    np.testing.assert_allclose(_samples(rec, "joints/sc/position")[:, 0], th, atol=1e-8)
    z = _samples(rec, "bodies/nut/position")[:, 2]
    assert np.abs(z - PITCH * th).max() < 1e-8
    # Power of the joint on the nut, F . v + M . omega (reaction in frame-1 = world axes at
    # the nut's origin): only the rheonomic drive row works, so its integral equals the
    # change of kinetic + potential energy. The index-1 integrator's multipliers belong to
    # the recorded state (gen-alpha's to its shifted time t_n+1-alpha_f, an O(h) offset).
    # Trapezoid quadrature over h = 1 ms of a power that oscillates at 2 x 1.5 Hz errs by
    # ~(h * 2 pi * 3 Hz)^2 / 12 = 3e-5 of the energy swing (~70 J); 2e-4 of the swing is
    # the stated margin (six times that estimate; the integration error at 1e-10 is far below).
    reac = _samples(rec, "joints/sc/reaction")
    v = _samples(rec, "bodies/nut/velocity")
    w = np.column_stack([np.zeros_like(t), np.zeros_like(t), drive.derivative(t)])
    power = (reac[:, :3] * v).sum(axis=1) + (reac[:, 3:] * w).sum(axis=1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    E = _energy(rec)
    assert np.ptp(E) > 10.0  # the check is not trivial: the drive moves energy in and out
    np.testing.assert_allclose(E - E[0], work, atol=2e-4 * np.ptp(E))


@pytest.mark.parametrize("jtype,extra", [("planar", {}), ("screw", {"parameters": {"pitch": -0.05}})])
def test_compiled_rows_match_the_numpy_reference(jtype, extra):
    s = System(gravity=[0.0, -G, 0.0])
    s.add_body(RigidBody("b", MASS, INERTIA))
    s.add_joint(Joint("j", jtype, "world", "origin", "b", "origin", axis=[0.3, 0.4, 0.8], **extra))
    s.finalize()
    rng = np.random.default_rng(3)
    c = s.initial_config()
    c.x[0] = rng.normal(size=3) * 0.1
    u = rng.normal(size=s.layout.nv)
    ev = s.evaluate(0.0, c, u)
    phi, B, phit, rhs = ev.constraints(full=True)
    ref = ev.constraints_numpy(full=True)
    assert phi.size == JOINT_TYPES[jtype].rows
    # The same arithmetic in another order: agreement to 1e-12 (rounding of O(1) terms).
    for a, b in zip((phi, B, phit, rhs), ref):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_screw_needs_a_nonzero_pitch():
    with pytest.raises(FlexsimError, match="joint 'sc': a screw joint needs a finite nonzero pitch"):
        Joint("sc", "screw", "world", "origin", "b", "origin", axis=[0, 0, 1])
    with pytest.raises(FlexsimError, match="joint 'p': a planar joint has no parameter pitch"):
        Joint("p", "planar", "world", "origin", "b", "origin", axis=[0, 0, 1],
              parameters={"pitch": 0.1})
    with pytest.raises(FlexsimError, match="only revolute, prismatic and screw joints can be driven"):
        Joint("p", "planar", "world", "origin", "b", "origin", axis=[0, 0, 1],
              drive=Harmonic(1.0, 1.0))
