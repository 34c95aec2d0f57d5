"""Output signal strings (``[outputs].signals``) resolved against a model.

Grammar (names are those of the model; components are 1-based numbers or axis letters)::

    bodies.B.position.x | .y | .z            m      body frame origin, world axes
    bodies.B.velocity.x | .y | .z            m/s    world axes
    bodies.B.angular_velocity.x | .y | .z    rad/s  world axes
    bodies.B.q.K  /  bodies.B.qd.K           -, 1/s modal coordinate K (modal bodies: the mode
                                                    number of the SID file, which must be selected;
                                                    beam bodies: the K-th coordinate)
    bodies.B.node.N.displacement.x|y|z       m      elastic displacement of SID node N, body axes
                                                    (first order: phi_N q)
    joints.J.position[.K] / joints.J.velocity[.K]   joint coordinate K (default 1 for 1-DOF joints)
    joints.J.reaction.fx|fy|fz|mx|my|mz      N, N m reaction in frame1 axes
    forces.F.force  (= forces.F.value.1)     N, N m  spring tension or generalized joint force
    forces.F.x | .y | .z  (= .value.1 .. 3)  N, N m  force/torque elements: the vector, world axes

Every signal is one entry (or, for node displacements, a fixed linear
combination) of one dataset of the results file, see
:class:`~flexsim.model.spec.SignalSpec`.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .fields import Section, did_you_mean
from flexsim.joint_types import JOINT_TYPES

from .spec import FORCE_VALUE_COLUMNS, BodySpec, ForceSpec, JointSpec, SignalSpec

AXES = {"x": 0, "y": 1, "z": 2}
REACTIONS = {"fx": 0, "fy": 1, "fz": 2, "mx": 3, "my": 4, "mz": 5}
BODY_VECTORS = {"position": "m", "velocity": "m/s", "angular_velocity": "rad/s"}
FORM = (
    "'bodies.NAME.position.x', 'bodies.NAME.q.1', 'bodies.NAME.node.N.displacement.z', "
    "'joints.NAME.position', 'joints.NAME.reaction.fx', 'forces.NAME.force'"
)


class _Bad(Exception):
    """Internal: a signal string does not parse; turned into ModelFileError."""


def _pick(text: str, source: str, unit: str, label: str, index: int, width: int) -> SignalSpec:
    """A signal that is entry ``index`` of a dataset with ``width`` entries per sample."""
    weights = np.zeros(width)
    weights[index] = 1.0
    return SignalSpec(text, source, unit, label, weights, index)


def _axis(parts: list[str], what: str) -> int:
    if len(parts) != 1 or parts[0] not in AXES:
        raise _Bad(f"{what} needs one component x, y or z at the end")
    return AXES[parts[0]]


def _number(text: str, what: str, count: int | None) -> int:
    try:
        k = int(text)
    except ValueError:
        raise _Bad(f"{what}: expected a 1-based number, got {text!r}") from None
    if k < 1 or (count is not None and k > count):
        raise _Bad(f"{what}: {k} is out of range 1..{count}")
    return k - 1


def _lookup(kind: str, name: str, table: Mapping) -> object:
    if name not in table:
        have = ", ".join(table) or "none"
        raise _Bad(f"no {kind} {name!r}{did_you_mean(name, table)} (defined: {have})")
    return table[name]


def _body_signal(text: str, body: BodySpec, rest: list[str]) -> SignalSpec:
    src = f"bodies/{body.name}"
    if not rest:
        raise _Bad("a body signal needs a quantity: position, velocity, angular_velocity, q, qd, node")
    qty, rest = rest[0], rest[1:]
    if qty in BODY_VECTORS:
        i = _axis(rest, f"bodies.{body.name}.{qty}")
        return _pick(text, f"{src}/{qty}", BODY_VECTORS[qty], f"{body.name} {qty} {rest[0]}", i, 3)
    if qty in ("q", "qd"):
        if body.type == "rigid":
            raise _Bad(f"body {body.name!r} is rigid and has no modal coordinates")
        if len(rest) != 1:
            raise _Bad(f"{qty} needs one mode number at the end, e.g. '{qty}.1'")
        if body.type == "modal":
            try:
                mode = int(rest[0])
            except ValueError:
                raise _Bad(f"{qty}: expected a mode number, got {rest[0]!r}") from None
            if mode not in body.modes:
                raise _Bad(f"mode {mode} is not among the selected modes {list(body.modes)}")
            i = body.modes.index(mode)
        else:
            i = _number(rest[0], qty, body.sid.nq)
        unit = "-" if qty == "q" else "1/s"
        return _pick(text, f"{src}/{qty}", unit, f"{body.name} {qty}{rest[0]}", i, body.sid.nq)
    if qty == "node":
        if body.type == "rigid":
            raise _Bad(f"body {body.name!r} is rigid and has no SID nodes")
        if len(rest) != 3 or rest[1] != "displacement":
            raise _Bad("expected 'node.NAME.displacement.x|y|z'")
        names = body.sid.node_names
        if rest[0] not in names:
            raise _Bad(f"body {body.name!r} has no node {rest[0]!r}{did_you_mean(rest[0], names)}")
        c = _axis(rest[2:], "displacement")
        node = body.sid.node(rest[0])
        weights = np.array(node.phi.m0[c, :], dtype=float)  # u = phi q, first order
        return SignalSpec(text, f"{src}/q", "m", f"{body.name} node {rest[0]} u{rest[2]}", weights)
    raise _Bad(f"unknown body quantity {qty!r}"
               f"{did_you_mean(qty, list(BODY_VECTORS) + ['q', 'qd', 'node'])}")


def _joint_signal(text: str, joint: JointSpec, rest: list[str]) -> SignalSpec:
    src = f"joints/{joint.name}"
    if not rest:
        raise _Bad("a joint signal needs a quantity: position, velocity or reaction")
    qty, rest = rest[0], rest[1:]
    ndof = joint.ndof
    if qty in ("position", "velocity"):
        if ndof == 0:
            raise _Bad(f"joint {joint.name!r} is fixed and has no coordinates")
        if not rest:
            if ndof != 1:
                raise _Bad(f"joint {joint.name!r} has {ndof} coordinates: add '.1' .. '.{ndof}'")
            i = 0
        elif len(rest) == 1:
            i = _number(rest[0], f"{qty} of joint {joint.name!r}", ndof)
        else:
            raise _Bad(f"too many parts after {qty!r}")
        coordinate = JOINT_TYPES[joint.type].coordinates[i]
        unit = coordinate.unit + ("/s" if qty == "velocity" else "")
        name = coordinate.name
        return _pick(text, f"{src}/{qty}", unit, f"{joint.name} {name}" + (" rate" if qty == "velocity" else ""),
                     i, ndof)
    if qty == "reaction":
        if len(rest) != 1 or rest[0] not in REACTIONS:
            raise _Bad("reaction needs one component fx, fy, fz, mx, my or mz")
        i = REACTIONS[rest[0]]
        return _pick(text, f"{src}/reaction", "N" if i < 3 else "N m", f"{joint.name} reaction {rest[0]}", i, 6)
    raise _Bad(f"unknown joint quantity {qty!r}{did_you_mean(qty, ['position', 'velocity', 'reaction'])}")


def _force_unit(force: ForceSpec, joints: Mapping[str, JointSpec]) -> str:
    if force.type in ("spring_damper", "force"):
        return "N"
    if force.type == "torque" or getattr(force, "kind", None) == "torque":
        return "N m"
    if getattr(force, "joint", None) is None:
        return "N"
    joint = joints[force.joint]
    return JOINT_TYPES[joint.type].force_unit


def _force_signal(text: str, force: ForceSpec, rest: list[str], joints) -> SignalSpec:
    columns = getattr(force, "columns", None) or FORCE_VALUE_COLUMNS[force.type]
    if rest == ["force"] and len(columns) == 1:
        i = 0
    elif len(rest) == 1 and rest[0] in columns and len(columns) > 1:
        i = columns.index(rest[0])
    elif len(rest) == 2 and rest[0] == "value":
        i = _number(rest[1], "value", len(columns))
    elif len(columns) > 1:
        raise _Bad(f"a {force.type} element records its vector in world axes: "
                   f"use 'forces.{force.name}.x', '.y', '.z' (or '.value.1' .. '.value.3')")
    else:
        raise _Bad(f"expected 'forces.{force.name}.force' (or '.value.1')")
    label = f"{force.name} {columns[i]}"
    return _pick(text, f"forces/{force.name}/value", _force_unit(force, joints), label, i, len(columns))


def parse_signal(text: str, bodies: Mapping[str, BodySpec], joints: Mapping[str, JointSpec],
                 forces: Mapping[str, ForceSpec]) -> SignalSpec:
    """Resolve one signal string; raises ``_Bad`` (internal) with the reason."""
    parts = text.split(".")
    if len(parts) < 3:
        raise _Bad(f"too short; expected a form like {FORM}")
    kind, name, rest = parts[0], parts[1], parts[2:]
    if kind == "bodies":
        return _body_signal(text, _lookup("body", name, bodies), rest)
    if kind == "joints":
        return _joint_signal(text, _lookup("joint", name, joints), rest)
    if kind == "forces":
        return _force_signal(text, _lookup("force element", name, forces), rest, joints)
    raise _Bad(f"must start with 'bodies.', 'joints.' or 'forces.'{did_you_mean(kind, ['bodies', 'joints', 'forces'])}")


def parse_signals(sec: Section, bodies, joints, forces) -> tuple[SignalSpec, ...]:
    """``[outputs].signals``: a list of unique signal strings."""
    raw = sec.raw("signals", [])
    if not isinstance(raw, list) or not all(isinstance(s, str) for s in raw):
        raise sec.error(f"expected a list of signal strings like {FORM}", "signals")
    out = []
    for k, text in enumerate(raw):
        key = f"signals[{k}]"
        if text in raw[:k]:
            raise sec.error(f"signal {text!r} is listed twice", key)
        try:
            out.append(parse_signal(text, bodies, joints, forces))
        except _Bad as exc:
            raise sec.error(f"bad signal {text!r}: {exc}", key) from None
    return tuple(out)


def signal_problem(text: str, bodies: Mapping[str, BodySpec], joints: Mapping[str, JointSpec],
                   forces: Mapping[str, ForceSpec]) -> str | None:
    """Why ``text`` is not a signal of the model (the bodies, joints and forces given), or None."""
    try:
        parse_signal(text, bodies, joints, forces)
    except _Bad as exc:
        return str(exc)
    return None
