"""The force elements of the control features (``pid``, ``python``), their input signals,
the ``input`` time function and the ``[fmu]`` table (docs/control.md, docs/fmu.md).

Input signals are resolved once the whole model is known (:func:`resolve_inputs`), after
``modes = "auto"`` fixed the modal bodies: the same grammar as ``[outputs].signals``
(:mod:`flexsim.control.inputs`); an element may not read its own value, nor elements each
other's in a cycle.
"""

from __future__ import annotations

from dataclasses import replace

from flexsim.errors import FlexsimError

from .fields import Section, did_you_mean
from .signals import _Bad, parse_signal
from .spec import FMUSpec, PIDSpec, PythonForceSpec

PID_KEYS = ("type", "joint", "measured", "setpoint", "kp", "ki", "kd", "limit", "tracking_time",
            "actuator_lag", "derivative_filter")
PYTHON_KEYS = ("type", "function", "inputs", "joint", "body", "frame", "kind", "resolved_in")


def _optional_positive(sec: Section, key: str, unit: str) -> float | None:
    return sec.number(key, unit=unit, positive=True) if key in sec else None


def parse_pid(sec: Section, name: str, joints, joint_ref, parse_function) -> PIDSpec:
    """``[forces.NAME]`` with ``type = "pid"``."""
    sec.check_keys(PID_KEYS, required=("joint", "setpoint", "kp"))
    joint = joint_ref(sec, joints, lambda t: t.first_exact)
    measured = sec.string("measured", f"joints.{joint.name}.position")
    return PIDSpec(name, joint.name, measured, parse_function(sec.table("setpoint"), drive=False),
                   kp=sec.number("kp", unit="N m/rad or N/m", nonnegative=True),
                   ki=sec.number("ki", 0.0, unit="N m/(rad s) or N/(m s)", nonnegative=True),
                   kd=sec.number("kd", 0.0, unit="N m s/rad or N s/m", nonnegative=True),
                   limit=_optional_positive(sec, "limit", "N m or N"),
                   tracking_time=_optional_positive(sec, "tracking_time", "s"),
                   actuator_lag=_optional_positive(sec, "actuator_lag", "s"),
                   derivative_filter=_optional_positive(sec, "derivative_filter", "s"))


def parse_python_force(sec: Section, name: str, bodies, world, joints, joint_ref, body_ref,
                       frame_ref) -> PythonForceSpec:
    """``[forces.NAME]`` with ``type = "python"`` (the callable is imported here)."""
    sec.check_keys(PYTHON_KEYS, required=("function",))
    text = sec.string("function")
    from flexsim.control.python_law import load_callable

    try:
        fn = load_callable(text, sec.path.parent)
    except FlexsimError as exc:
        raise sec.error(str(exc), "function") from None
    inputs = sec.raw("inputs", [])
    if not isinstance(inputs, list) or not all(isinstance(s, str) for s in inputs):
        raise sec.error("expected a list of signal strings, e.g. ['joints.motor.position']", "inputs")
    if ("joint" in sec) == ("body" in sec):
        raise sec.error("give either joint = ... (a generalized force on its first coordinate) "
                        "or body = ... (a force or torque vector on a frame)", "joint")
    if "joint" in sec:
        for key in ("frame", "kind", "resolved_in"):
            if key in sec:
                raise sec.error(f"{key} belongs to a python force on a body, not on a joint", key)
        joint = joint_ref(sec, joints, lambda t: t.first_exact)
        return PythonForceSpec(name, text, fn, tuple(inputs), joint=joint.name)
    body = body_ref(sec, "body", bodies, allow_world=False)
    return PythonForceSpec(name, text, fn, tuple(inputs), body=body,
                           frame=frame_ref(sec, "frame", body, bodies, world),
                           kind=sec.string("kind", "force", choices=("force", "torque")),
                           resolved_in=sec.string("resolved_in", "world", choices=("world", "body")))


def _input_signal(sec: Section, key: str, text: str, element: str, bodies, joints, forces):
    if text.startswith("forces.") and text.split(".")[1:2] == [element]:
        raise sec.error(f"force element {element!r} reads its own value {text!r}", key)
    try:
        return parse_signal(text, bodies, joints, forces)
    except _Bad as exc:
        raise sec.error(f"force element {element!r}: unknown input signal {text!r}: {exc}", key) from None


def resolve_inputs(root: Section, forces: dict, bodies, joints) -> dict:
    """The force specs with their input signals resolved (after auto modes)."""
    from flexsim.control.inputs import rate_signal

    out = dict(forces)
    for name, f in forces.items():
        if f.type not in ("pid", "python"):
            continue
        sec = root.table("forces").table(name)
        if f.type == "pid":
            key = "measured" if "measured" in sec else "joint"
            sig = _input_signal(sec, key, f.measured, name, bodies, joints, forces)
            rate = rate_signal(sig)
            if f.kd and f.derivative_filter is None and rate is None:
                raise sec.error(f"the measured signal {f.measured!r} has no rate signal for the "
                                "derivative term: give derivative_filter [s] (or kd = 0)", "measured")
            out[name] = replace(f, measured_signal=sig, measured_rate=rate)
        else:
            sigs = tuple(_input_signal(sec, f"inputs[{k}]", text, name, bodies, joints, forces)
                         for k, text in enumerate(f.inputs))
            out[name] = replace(f, input_signals=sigs)
    _check_no_input_cycle(root, out)
    return out


def _check_no_input_cycle(root: Section, forces: dict) -> None:
    """Refuse force elements that read each other's values in a cycle (their values would
    have no order of evaluation), naming the cycle."""
    def reads(name):
        f = forces[name]
        sigs = ((f.measured_signal,) if getattr(f, "measured_signal", None) is not None else ()) + \
            tuple(getattr(f, "input_signals", ()) or ())
        return [s.source.split("/")[1] for s in sigs if s.source.startswith("forces/")]

    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(name, path):
        state[name] = 1
        for other in reads(name):
            if state.get(other) == 1:
                cycle = path[path.index(other):] + [other]
                raise root.table("forces").table(cycle[0]).error(
                    "force elements read each other's values in a cycle: " + " -> ".join(cycle)
                    + " (each value would need the other first)", "inputs")
            if state.get(other) is None:
                visit(other, path + [other])
        state[name] = 2

    for name in forces:
        if state.get(name) is None:
            visit(name, [name])


def parse_fmu(sec: Section | None, bodies, joints, forces, input_names) -> FMUSpec | None:
    """``[fmu]``: ``outputs`` (signals), ``inputs`` (names of ``input`` functions),
    ``parameters`` (dotted keys of plain numbers in the model)."""
    if sec is None:
        return None
    sec.check_keys(("outputs", "inputs", "parameters"))
    outs = sec.raw("outputs", [])
    if not isinstance(outs, list) or not all(isinstance(s, str) for s in outs) or not outs:
        raise sec.error("expected a non-empty list of signal strings, e.g. "
                        "['joints.motor.position']", "outputs")
    signals = []
    for k, text in enumerate(outs):
        if text in outs[:k]:
            raise sec.error(f"signal {text!r} is listed twice", f"outputs[{k}]")
        try:
            signals.append(parse_signal(text, bodies, joints, forces))
        except _Bad as exc:
            raise sec.error(f"bad signal {text!r}: {exc}", f"outputs[{k}]") from None
    inputs = None
    if "inputs" in sec:
        raw = sec.raw("inputs")
        if not isinstance(raw, list) or not all(isinstance(s, str) for s in raw):
            raise sec.error("expected a list of input names (the 'name' of input functions)", "inputs")
        for k, n in enumerate(raw):
            if n not in input_names:
                raise sec.error(f"no input function named {n!r}{did_you_mean(n, input_names)} "
                                f"(inputs of the model: {', '.join(input_names) or 'none'})",
                                f"inputs[{k}]")
        inputs = tuple(raw)
    params = sec.raw("parameters", [])
    if not isinstance(params, list) or not all(isinstance(s, str) for s in params):
        raise sec.error("expected a list of dotted keys of numbers, e.g. ['forces.ctrl.kp']",
                        "parameters")
    return FMUSpec(tuple(outs), inputs, tuple(params), tuple(signals))


def parse_hold_or_input(sec: Section, ftype: str, unit: str):
    """``{ type = "hold", time = [...], value = [...] }`` or ``{ type = "input", name, default }``."""
    from flexsim import functions as tf

    if ftype == "input":
        name = sec.string("name")
        if not name.isidentifier():
            raise sec.error(f"an input name is an identifier (letters, digits, _), got {name!r}", "name")
        return tf.Input(name, sec.number("default", 0.0, unit=unit))
    time = sec.array("time", shape=(-1,), unit="s", form="a list of times")
    values = sec.array("value", shape=(len(time),), unit=unit, form=f"{len(time)} values (one per time)")
    if len(time) < 1:
        raise sec.error("a hold needs at least 1 point", "time")
    import numpy as np

    if np.any(np.diff(time) <= 0.0):
        raise sec.error("times must be strictly increasing", "time")
    return tf.Hold(time, values)


def input_functions(forces) -> dict:
    """``{name: [Input, ...]}`` of the ``input`` time functions of the force elements (the
    same name in several elements is one input)."""
    from flexsim import functions as tf

    out: dict = {}
    for f in forces.values():
        for attr in ("function", "setpoint"):
            fn = getattr(f, attr, None)
            if isinstance(fn, tf.Input):
                out.setdefault(fn.name, []).append(fn)
    return out


def check_parameters(sec: Section, data: dict, keys) -> None:
    """Every ``[fmu].parameters`` entry names a plain number of the model data."""
    for k, key in enumerate(keys):
        node = data
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                have = list(node) if isinstance(node, dict) else []
                raise sec.error(f"parameter {key!r}: the model has no key {part!r}"
                                f"{did_you_mean(part, have)}", f"parameters[{k}]")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            raise sec.error(f"parameter {key!r} is not a plain number (got {node!r:.40}); only "
                            "numbers can be FMU parameters", f"parameters[{k}]")
