"""Every joint's constraint Jacobian, velocity-product term and coordinate rates against
finite differences along a random motion, on rigid and flexible (SID node) frames."""

from __future__ import annotations

import numpy as np
import pytest

from flexsim.mbs import Joint, ModalBody, RigidBody, System
from lumped import lumped_beam_sid
from flexsim.mbs.rotation import axis_angle

TYPES = ["revolute", "prismatic", "cylindrical", "universal", "spherical", "fixed"]


def _system(jtype, flexible, to_world):
    s = System()
    sid = lumped_beam_sid(n_elements=4, n_modes=3, hub_inertia=[0.01] * 3)
    if flexible:
        s.add_body(ModalBody("a", sid, position=[0.1, 0.2, 0.3], rotation=axis_angle([1, 1, 0], 0.4),
                             q0=[0.01, -0.02, 0.005]))
        frame1 = "tip"
    else:
        s.add_body(RigidBody("a", 1.0, [0.1, 0.2, 0.3], com=[0.1, 0, 0], position=[0.1, 0.2, 0.3],
                             rotation=axis_angle([1, 1, 0], 0.4), frames={"f": ([0.3, 0.1, 0], axis_angle([0, 0, 1], 0.3))}))
        frame1 = "f"
    s.add_body(RigidBody("b", 2.0, [0.2, 0.2, 0.1], position=[0.5, -0.1, 0.2],
                         rotation=axis_angle([0, 1, 1], -0.6), frames={"g": ([0.0, 0.2, 0.1], None)}))
    axis = np.array([0.0, 0.6, 0.8])
    kw = dict(axis=axis) if jtype in ("revolute", "prismatic", "cylindrical", "universal") else {}
    if jtype == "universal":
        kw["axis2"] = np.array([1.0, 0.0, 0.0])
    if to_world:
        j = Joint("j", jtype, "world", "origin", "a", frame1, **kw)
    else:
        j = Joint("j", jtype, "a", frame1, "b", "g", **kw)
    s.add_joint(j)
    return s


@pytest.mark.parametrize("jtype", TYPES)
@pytest.mark.parametrize("flexible,to_world", [(False, False), (True, False), (True, True)])
def test_constraint_derivatives(jtype, flexible, to_world):
    s = _system(jtype, flexible, to_world)
    s.finalize()
    lay = s.layout
    rng = np.random.default_rng(7)
    c = s.initial_config()
    u = rng.normal(size=s.nv)
    ud = rng.normal(size=s.nv)
    h = 1e-5

    def path(tau):
        # c(tau) = c (+) (tau u + tau^2/2 ud): velocity u and acceleration ud at tau = 0
        # (on the group, to second order, because the increment is along fixed directions).
        return c.retract(tau * u + 0.5 * tau * tau * ud, lay)

    phi0, B, _, rhs = s.constraints(0.0, c, u)
    phip = s.constraints(0.0, path(h))[0]
    phim = s.constraints(0.0, path(-h))[0]
    # d/dt Phi = B u (central difference, error O(h^2) ~ 1e-10)
    np.testing.assert_allclose((phip - phim) / (2 * h), B @ u, atol=1e-7)
    # d2/dt2 Phi = B u' + quad, quad = -rhs (no time dependence); error O(h^2) / h^2 rounding ~1e-5
    second = (phip - 2 * phi0 + phim) / h ** 2
    np.testing.assert_allclose(second, B @ ud - rhs, atol=2e-4)


@pytest.mark.parametrize("jtype", ["revolute", "prismatic", "cylindrical"])
def test_coordinate_rates(jtype):
    """The joint rates are the time derivatives of the joint coordinates (when the
    constraints hold: a motion of body b relative to a along the joint's freedom)."""
    s = System()
    s.add_body(RigidBody("a", 1.0, [1, 1, 1], rotation=axis_angle([0, 0, 1], 0.3)))
    s.add_joint(Joint("j", jtype, "world", "origin", "a", "origin", axis=[0, 0, 1]))
    s.finalize()
    c = s.initial_config()
    n = np.array([0, 0, 1.0])
    u = np.zeros(6)
    u[3:6] = 0.7 * c.R[0].T @ n  # body-axes angular velocity of 0.7 rad/s about world z
    u[0:3] = 0.4 * n
    ev = s.evaluate(0.0, c, u)
    vals, G1, G2, rates = ev.joint_coordinates(s.joint("j"))
    h = 1e-6
    ev2 = s.evaluate(0.0, c.retract(h * u, s.layout), u)
    vals2 = ev2.joint_coordinates(s.joint("j"))[0]
    np.testing.assert_allclose((vals2 - vals) / h, rates, atol=1e-5)
    np.testing.assert_allclose(G2 @ u, rates, atol=1e-12)
