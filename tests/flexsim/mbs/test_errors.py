"""Bad input to the programmatic API names the element and what was expected."""

from __future__ import annotations

import pytest

from flexsim.errors import FlexsimError
from flexsim.mbs import BumpStop, Joint, RigidBody, SpringDamper, System
from flexsim.simulate import Settings, simulate


def test_joint_errors():
    with pytest.raises(FlexsimError, match="joint 'j': unknown type 'hinge'"):
        Joint("j", "hinge", "world", "origin", "b", "origin")
    with pytest.raises(FlexsimError, match="joint 'j': a revolute joint needs an axis"):
        Joint("j", "revolute", "world", "origin", "b", "origin")
    with pytest.raises(FlexsimError, match="axis2 must be perpendicular"):
        Joint("j", "universal", "world", "origin", "b", "origin", axis=[1, 0, 0], axis2=[1, 1, 0])
    with pytest.raises(FlexsimError, match="only revolute, prismatic and screw joints can be driven"):
        Joint("j", "spherical", "world", "origin", "b", "origin", drive=object())


def test_reference_errors():
    s = System()
    s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    with pytest.raises(FlexsimError, match="body name 'b' is used twice"):
        s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    s.add_joint(Joint("j", "spherical", "world", "origin", "c", "origin"))
    with pytest.raises(FlexsimError, match="no body 'c'; bodies are \\['b'\\]"):
        s.finalize()
    s2 = System()
    s2.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    s2.add_force(SpringDamper("k", "world", "origin", "b", "nowhere", stiffness=1.0))
    with pytest.raises(FlexsimError, match="body 'b' has no frame 'nowhere'"):
        s2.finalize()


def test_value_errors():
    with pytest.raises(FlexsimError, match="mass must be positive"):
        RigidBody("b", -1.0)
    with pytest.raises(FlexsimError, match="inertia must be symmetric positive definite"):
        RigidBody("b", 1.0, [1, -1, 1])
    with pytest.raises(FlexsimError, match="bump_stop 's': lower must be below upper"):
        BumpStop("s", "j", lower=1.0, upper=0.0)


def test_bad_settings_raise_before_the_run():
    s = System()
    s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    with pytest.raises(FlexsimError, match="unknown integrator"):
        simulate(s, Settings(integrator="leapfrog"))


def test_joint_force_elements_need_a_scalar_coordinate():
    from flexsim.mbs import JointSpringDamper

    s = System()
    s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    s.add_joint(Joint("u", "universal", "world", "origin", "b", "origin", axis=[1, 0, 0], axis2=[0, 1, 0]))
    s.add_force(JointSpringDamper("k", "u", stiffness=1.0))
    with pytest.raises(FlexsimError, match="joint_spring_damper 'k': joint 'u' is universal"):
        s.finalize()
