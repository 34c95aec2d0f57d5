"""Valid model files load into the expected specs (values, defaults, resolved references)."""

from __future__ import annotations

import numpy as np
import pytest
from model_helpers import BLADE, PENDULUM, point_mass_sid, sid_file, write_model  # noqa: F401 (fixtures)

from flexsim import functions as tf
from flexsim.model import load_model
from flexsim.model.spec import BeamBodySpec, ModalBodySpec, RigidBodySpec


def test_pendulum_defaults(write_model):
    path = write_model(PENDULUM)
    model = load_model(path)
    assert model.path == path and model.text == path.read_text()
    sim = model.simulation
    assert (sim.t_end, sim.integrator, sim.tolerance, sim.step, sim.output_step, sim.start) == \
        (1.0, "auto", 1e-6, 1e-3, 0.01, "initial")
    assert sim.max_cpu_time == float("inf") and sim.second_order is True
    np.testing.assert_array_equal(sim.gravity, [0.0, -9.81, 0.0])
    bob = model.bodies["bob"]
    assert isinstance(bob, RigidBodySpec) and bob.mass == 2.0 and bob.type == "rigid"
    np.testing.assert_array_equal(bob.inertia, np.diag([1e-3] * 3))
    np.testing.assert_array_equal(bob.frames["pivot"].position, [-1.0, 0.0, 0.0])
    assert bob.frame_names() == ("origin", "pivot") and bob.frame_kind("pivot") == "frame"
    pin = model.joints["pin"]
    assert (pin.type, pin.body1, pin.frame1, pin.body2, pin.frame2, pin.ndof) == \
        ("revolute", "world", "origin", "bob", "pivot", 1)
    # no `initial` table: nothing prescribed (empty), not zeros (which would be imposed)
    assert pin.position.shape == (0,) and pin.velocity.shape == (0,)
    assert pin.drive is None and pin.axis2 is None
    assert list(model.world_frames) == ["origin"] and model.forces == {}
    assert model.outputs.signals == () and model.outputs.plot is False


def test_axis_angle_rotation_and_world_frames(write_model):
    text = PENDULUM + """
    [world.frames]
    hub = { position = [0, 1, 0], rotation = { axis = [0, 0, 1], angle = 1.5707963267948966 } }
    tilted = { rotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]] }
    """
    model = load_model(write_model(text.replace('frame1 = "origin"', 'frame1 = "hub"')))
    hub = model.world_frames["hub"]
    # 90 deg about z maps x onto y: exact up to rounding of pi/2
    np.testing.assert_allclose(hub.rotation @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(model.world_frames["tilted"].rotation, hub.rotation, atol=1e-15)
    assert model.joints["pin"].frame1 == "hub"


def test_full_inertia_matrix(write_model):
    text = PENDULUM.replace("inertia = [1e-3, 1e-3, 1e-3]", "inertia = [[2, 0.1, 0], [0.1, 2, 0], [0, 0, 3]]")
    j = load_model(write_model(text)).bodies["bob"].inertia
    np.testing.assert_array_equal(j, [[2, 0.1, 0], [0.1, 2, 0], [0, 0, 3]])


def modal_text(extra: str = "", outputs: str = "") -> str:
    return f"""
    [simulation]
    t_end = 1.0
    second_order = false
    [bodies.rod]
    type = "modal"
    sid = "rod.sid.h5"
    {extra}
    [joints.root]
    type = "revolute"
    body1 = "world"
    body2 = "rod"
    frame2 = "n0"
    axis = [0, 0, 1]
    [outputs]
    signals = [{outputs}]
    """


def test_modal_body_modes_damping_and_signals(write_model, sid_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path.parent)  # relative paths resolve against the model file, not the cwd
    path = write_model(modal_text("modes = [3, 1]\ndamping = 0.02\nframes = { tip = { position = [1, 0, 0] } }",
                                  "'bodies.rod.q.1', 'bodies.rod.qd.3', 'bodies.rod.node.n4.displacement.y'"))
    rod = load_model(path).bodies["rod"]
    assert isinstance(rod, ModalBodySpec) and rod.sid_path == sid_file.resolve()
    assert rod.modes == (3, 1) and rod.sid.nq == 2 and rod.second_order is False
    np.testing.assert_array_equal(rod.damping, [0.02, 0.02])
    full = point_mass_sid()
    np.testing.assert_array_equal(rod.sid.node("n4").phi.m0, full.node("n4").phi.m0[:, [2, 0]])
    assert rod.frame_names() == ("origin", "tip", "n0", "n2", "n4") and rod.frame_kind("n2") == "node"
    q1, qd3, u = load_model(path).outputs.signals
    assert (q1.source, q1.index, qd3.source, qd3.index) == ("bodies/rod/q", 1, "bodies/rod/qd", 0)
    assert u.source == "bodies/rod/q" and u.unit == "m"
    np.testing.assert_array_equal(u.weights, full.node("n4").phi.m0[1, [2, 0]])
    # the signal is phi_y q for a sample of q
    q = np.array([[0.5, -2.0]])
    assert u.evaluate(q)[0] == pytest.approx(full.node("n4").phi.m0[1, [2, 0]] @ q[0], rel=1e-15)


def test_modal_body_all_modes_default(write_model, sid_file):
    rod = load_model(write_model(modal_text("damping = [0.01, 0.02, 0.03]"))).bodies["rod"]
    assert rod.modes == (1, 2, 3) and rod.sid.nq == 3
    np.testing.assert_array_equal(rod.damping, [0.01, 0.02, 0.03])


def test_beam_body(write_model):
    text = BLADE + """
    modes = { bending_xz = [1, 2] }
    xsi = [0.5]
    position = [0, 0, 1]
    [joints.root]
    type = "fixed"
    body1 = "world"
    body2 = "blade"
    frame2 = "a"
    [outputs]
    signals = ["bodies.blade.node.b.displacement.z", "bodies.blade.q.2"]
    """
    model = load_model(write_model(text))
    blade = model.bodies["blade"]
    assert isinstance(blade, BeamBodySpec) and blade.sid.nq == 2
    assert {"a", "b", "xsi1"} <= set(blade.frame_names())
    np.testing.assert_array_equal(blade.position, [0, 0, 1])
    u, q2 = model.outputs.signals
    np.testing.assert_array_equal(u.weights, blade.sid.node("b").phi.m0[2])
    assert q2.index == 1


@pytest.mark.parametrize("drive, cls, p0, v0", [
    ("{ type = 'constant_speed', speed = 6.0, position = 0.5 }", tf.ConstantSpeed, 0.5, 6.0),
    ("{ type = 'smooth_start', speed = 40.0, ramp_time = 10.0 }", tf.SmoothStart, 0.0, 0.0),
    ("{ type = 'table', time = [0, 1, 2], position = [0.1, 0.2, 0.4] }", tf.Table, 0.1, None),
    ("{ type = 'harmonic', amplitude = 0.1, frequency = 2.0 }", tf.Harmonic, 0.0, 0.1 * 2 * np.pi * 2.0),
])
def test_drives_set_initial_state(write_model, drive, cls, p0, v0):
    joint = load_model(write_model(PENDULUM + f"drive = {drive}\n")).joints["pin"]
    assert isinstance(joint.drive, cls)
    assert joint.position[0] == pytest.approx(p0, abs=1e-15)
    assert joint.velocity[0] == pytest.approx(joint.drive.derivative(0.0) if v0 is None else v0, rel=1e-12)


def test_every_force_type(write_model):
    text = PENDULUM + """
    [forces.spring]
    type = "spring_damper"
    body1 = "world"
    body2 = "bob"
    stiffness = 100.0
    damping = 1.0
    length = 0.5
    [forces.rot]
    type = "joint_spring_damper"
    joint = "pin"
    stiffness = 10.0
    [forces.stop]
    type = "bump_stop"
    joint = "pin"
    upper = 0.3
    stiffness = 1e4
    exponent = 1.5
    [forces.fric]
    type = "friction"
    joint = "pin"
    coefficient = 0.1
    radius = 0.01
    [forces.push]
    type = "torque"
    body = "bob"
    frame = "pivot"
    direction = [0, 0, 1]
    resolved_in = "body"
    function = { type = "smooth_start", value = 2.0, ramp_time = 0.5 }
    [outputs]
    signals = ["forces.spring.force", "forces.rot.force", "forces.push.value.1", "joints.pin.reaction.mz"]
    plot = true
    """
    model = load_model(write_model(text))
    f = model.forces
    assert (f["spring"].stiffness, f["spring"].damping, f["spring"].length) == (100.0, 1.0, 0.5)
    assert f["stop"].lower == -np.inf and f["stop"].upper == 0.3 and f["stop"].exponent == 1.5
    assert f["fric"].radius == 0.01 and f["fric"].v_reg == 1e-3
    assert f["push"].type == "torque" and f["push"].resolved_in == "body"
    assert isinstance(f["push"].function, tf.SmoothStep) and f["push"].function.value(1.0) == 2.0
    units = [s.unit for s in model.outputs.signals]
    assert units == ["N", "N m", "N m", "N m"] and model.outputs.plot is True


def test_documented_example_loads(write_model):
    # the complete example of docs/model-format.md is a valid model
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[3] / "docs" / "model-format.md").read_text()
    block = doc.split("## A complete example", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    model = load_model(write_model(block))
    assert list(model.bodies) == ["bob"] and model.outputs.plot is True
    assert [s.text for s in model.outputs.signals][0] == "joints.pin.position"


def test_degenerate_sid_inertia_is_warned(write_model, sid_file, caplog):
    # the test SID's point masses lie on the x axis, so Jxx = 0: loadable, but worth a warning
    import logging

    with caplog.at_level(logging.WARNING):
        load_model(write_model(modal_text()))
    assert "[bodies.rod.sid]" in caplog.text and "not positive definite" in caplog.text


def test_joint_force_over_a_joint_coordinate(write_model):
    text = PENDULUM + """
    [forces.gas]
    type = "joint_force"
    joint = "pin"
    period = 6.283185307179586
    function = { type = "table", time = [0.0, 3.0, 6.3], value = [0.0, 5.0, 0.0] }
    """
    gas = load_model(write_model(text)).forces["gas"]
    assert gas.type == "joint_force" and gas.joint == "pin" and gas.argument == "pin"
    assert gas.period == pytest.approx(2 * np.pi)
    assert gas.function.value(3.0) == pytest.approx(5.0)


def test_joint_force_errors_name_the_key(write_model):
    from flexsim.errors import ModelFileError

    text = PENDULUM + """
    [forces.gas]
    type = "joint_force"
    joint = "pin"
    argument = "crank"
    function = { type = "constant", value = 1.0 }
    """
    with pytest.raises(ModelFileError, match=r"forces\.gas.*no joint 'crank'"):
        load_model(write_model(text))
    with pytest.raises(ModelFileError, match=r"forces\.gas.*period"):
        load_model(write_model(text.replace('argument = "crank"', "period = -1.0")))


def test_multi_coordinate_joint_with_only_an_initial_position(write_model):
    text = PENDULUM.replace('type = "revolute"', 'type = "spherical"').replace(
        "axis = [0.0, 0.0, 1.0]", "initial = { position = [0.0, 0.0, 0.3] }")
    pin = load_model(write_model(text)).joints["pin"]
    assert np.allclose(pin.position, [0.0, 0.0, 0.3])
    assert np.allclose(pin.velocity, [0.0, 0.0, 0.0])


def test_model_package_exports_every_record_of_spec_by_name():
    # flexsim.model names the records of flexsim.model.spec explicitly (no star import):
    # a record added to spec.__all__ must be added there too
    import flexsim.model as pkg
    import flexsim.model.spec as spec

    assert set(spec.__all__) <= set(pkg.__all__)
    assert all(getattr(pkg, name) is getattr(spec, name) for name in spec.__all__)
