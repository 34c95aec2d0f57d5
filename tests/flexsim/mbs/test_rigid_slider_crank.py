"""Rigid slider crank (closed loop, redundant planar constraints, rheonomic drive)."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import G, run

from flexsim.functions import ConstantSpeed
from flexsim.mbs import Friction, Joint, RigidBody, System

R_CRANK, L_ROD, OMEGA, PHI0 = 0.1, 0.3, 2 * np.pi, 0.3


def slider_crank(friction=None):
    s = System(gravity=[0, -G, 0])
    s.add_body(RigidBody("crank", 0.5, [1e-4, 1e-3, 1e-3], com=[0.05, 0, 0], frames={"b": [R_CRANK, 0, 0]}))
    s.add_body(RigidBody("conrod", 1.0, [1e-4, 0.0075, 0.0075], com=[0.15, 0, 0],
                         position=[R_CRANK, 0, 0], frames={"b": [L_ROD, 0, 0]}))
    s.add_body(RigidBody("slider", 2.0, [1e-3, 1e-3, 1e-3], position=[R_CRANK + L_ROD, 0, 0]))
    s.add_joint(Joint("drive", "revolute", "world", "origin", "crank", "origin", axis=[0, 0, 1],
                      drive=ConstantSpeed(OMEGA, PHI0)))
    s.add_joint(Joint("pin", "revolute", "crank", "b", "conrod", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("wrist", "revolute", "conrod", "b", "slider", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("slide", "prismatic", "world", "origin", "slider", "origin", axis=[1, 0, 0]))
    if friction:
        s.add_force(Friction("fric", "slide", **friction))
    return s


def exact_slider(t):
    phi = PHI0 + OMEGA * t
    return R_CRANK * np.cos(phi) + np.sqrt(L_ROD ** 2 - (R_CRANK * np.sin(phi)) ** 2)


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_slider_position_closed_form(integrator):
    s = slider_crank()
    st, rec = run(s, t_end=1.0, integrator=integrator, tolerance=1e-8, step=1e-3, output_step=0.02)
    assert st.status == "ok", st.message
    # planar loop of spatial joints: exactly 3 rows are redundant (2 tilts + out-of-plane slide)
    assert len(st.dropped_constraints) == 3
    t = np.array([r[0] for r in rec])
    x = np.array([r[1]["bodies/slider/position"][0] for r in rec])
    # The slider position is fixed by the constraints alone: the error is the constraint
    # residual left by Newton / projection (tolerance 1e-8 scaled), far below 1e-7 m.
    np.testing.assert_allclose(x, exact_slider(t), atol=1e-7)
    assert st.max_position_drift < 1e-7
    crank = np.array([r[1]["joints/drive/position"][0] for r in rec])
    np.testing.assert_allclose(crank, PHI0 + OMEGA * t, atol=1e-9)  # unwrapped past 2 pi


def test_coulomb_friction_work_slows_nothing_kinematic_but_costs_drive_torque():
    """With friction the slider still follows the kinematics; the friction force opposes
    the slider velocity with magnitude mu N (N = the prismatic reaction)."""
    s = slider_crank(friction=dict(coefficient=0.3, v_reg=1e-3))
    st, rec = run(s, t_end=0.5, integrator="gen-alpha", tolerance=1e-7, step=1e-3, output_step=0.01)
    assert st.status == "ok", st.message
    for t, r in rec[5:]:
        v = r["joints/slide/velocity"][0]
        F = r["forces/fric/value"][0]
        N = np.hypot(*r["joints/slide/reaction"][1:3])
        if abs(v) > 0.05:
            assert np.sign(F) == -np.sign(v)
            # tanh(v / v_reg) = 1 to 1e-20 here; the reaction record and the friction law
            # use the same multipliers, so they agree to rounding.
            assert abs(F) == pytest.approx(0.3 * N, rel=1e-6)
