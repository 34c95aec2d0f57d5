"""``build_system(spec) -> System``: a validated model (``flexsim.model.spec``) to mechanics.

Every name in the spec has been checked by the loader; errors here concern the
mechanics only (e.g. a friction radius missing) and name the element.
"""

from __future__ import annotations

from flexsim.errors import ModelFileError, FlexsimError
from flexsim.mbs import (BumpStop, Friction, Joint, JointForce, JointSpringDamper, Load, ModalBody,
                         RigidBody, SpringDamper, System)


def _frames(spec) -> dict:
    return {name: (f.position, f.rotation) for name, f in spec.frames.items()}


def build_body(spec):
    """The :class:`~flexsim.mbs.Body` of a body spec (rigid, modal or beam)."""
    kind = getattr(spec, "type", None)
    if kind == "rigid":
        return RigidBody(spec.name, spec.mass, spec.inertia, spec.com, spec.position, spec.rotation,
                         _frames(spec))
    if kind == "modal":
        return ModalBody(spec.name, spec.sid, None, spec.damping, spec.second_order, spec.position,
                         spec.rotation, _frames(spec), q0=spec.initial_q, qd0=spec.initial_qd)
    if kind == "beam":
        return ModalBody(spec.name, spec.sid, None, None, spec.second_order, spec.position,
                         spec.rotation, _frames(spec), q0=spec.initial_q, qd0=spec.initial_qd)
    raise FlexsimError(f"body {getattr(spec, 'name', '?')!r}: unknown type {kind!r}")


def build_force(spec):
    """The force element of a force spec."""
    kind = spec.type
    if kind == "spring_damper":
        return SpringDamper(spec.name, spec.body1, spec.frame1, spec.body2, spec.frame2,
                            spec.stiffness, spec.damping, spec.length)
    if kind == "joint_spring_damper":
        return JointSpringDamper(spec.name, spec.joint, spec.stiffness, spec.damping, spec.offset)
    if kind == "bump_stop":
        return BumpStop(spec.name, spec.joint, spec.lower, spec.upper, spec.stiffness, spec.damping,
                        spec.exponent)
    if kind == "friction":
        return Friction(spec.name, spec.joint, spec.coefficient, spec.force, spec.v_reg, spec.radius)
    if kind == "joint_force":
        return JointForce(spec.name, spec.joint, spec.argument, spec.function, spec.period)
    if kind == "pid":
        from flexsim.control import PID

        return PID(spec.name, spec.joint, spec.measured_signal, spec.measured_rate, spec.setpoint,
                   spec.kp, spec.ki, spec.kd, spec.limit, spec.tracking_time, spec.actuator_lag,
                   spec.derivative_filter)
    if kind == "python":
        from flexsim.control import PythonLaw

        return PythonLaw(spec.name, spec.law, spec.path, spec.input_signals, spec.joint,
                         spec.body, spec.frame, spec.kind, spec.resolved_in)
    if kind in ("force", "torque"):
        return Load(spec.name, kind, spec.body, spec.frame, spec.direction, spec.function,
                    spec.resolved_in)
    raise FlexsimError(f"force {spec.name!r}: unknown type {kind!r}")


def build_system(spec) -> System:
    """Mechanics of a :class:`flexsim.model.spec.ModelSpec`.

    Raises
    ------
    ModelFileError
        If the mechanics rejects an element (the message names it and the file).
    """
    try:
        system = System(gravity=spec.simulation.gravity)
        for name, f in spec.world_frames.items():
            if name != "origin":
                system.add_world_frame(name, f.position, f.rotation)
        for b in spec.bodies.values():
            system.add_body(build_body(b))
        for j in spec.joints.values():
            system.add_joint(Joint(j.name, j.type, j.body1, j.frame1, j.body2, j.frame2, j.axis,
                                   j.axis2, j.position, j.velocity, j.drive, j.parameters))
        for f in spec.forces.values():
            system.add_force(build_force(f))
        system.signals = tuple(spec.outputs.signals)
        system.finalize()
    except ModelFileError:
        raise
    except FlexsimError as exc:
        raise ModelFileError(str(exc), getattr(spec, "path", None)) from None
    return system
