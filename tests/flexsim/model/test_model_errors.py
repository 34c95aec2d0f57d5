"""Every error class of the model-file loader names the file, the dotted key and the expected form."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from model_helpers import BLADE, PENDULUM, error_pattern, sid_file, write_model  # noqa: F401 (fixtures)

from flexsim.errors import ModelFileError
from flexsim.model import load_model


def check(write_model, text: str, key: str | None, fragment: str) -> ModelFileError:
    path = write_model(text)
    with pytest.raises(ModelFileError, match=error_pattern(path, key, fragment)) as info:
        load_model(path)
    assert info.value.key == key and info.value.path == str(path)
    return info.value


# ------------------------------------------------------------ file level
def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ModelFileError, match=error_pattern(path, None, "cannot read the model file")):
        load_model(path)


def test_not_toml(write_model):
    check(write_model, "[simulation\nt_end = 1", None, "not valid TOML")


def test_unknown_top_level_key_suggests(write_model):
    check(write_model, PENDULUM.replace("[bodies.bob]", "[bodys.bob]"), "bodys", "did you mean 'bodies'")


def test_missing_required_section(write_model):
    check(write_model, "[bodies.a]\ntype='rigid'\nmass=1\ninertia=[1,1,1]\n", "simulation", "missing required")


# ------------------------------------------------------------ simulation
def test_missing_t_end(write_model):
    check(write_model, PENDULUM.replace("t_end = 1.0", ""), "simulation.t_end", "missing required")


@pytest.mark.parametrize("line, key, fragment", [
    ("t_end = -1.0", "simulation.t_end", "positive number in s"),
    ("t_end = true", "simulation.t_end", "expected a number in s, got a boolean"),
    ("t_end = '10 s'", "simulation.t_end", "values carry no units"),
    ("t_end = nan", "simulation.t_end", "finite"),
])
def test_bad_t_end(write_model, line, key, fragment):
    check(write_model, PENDULUM.replace("t_end = 1.0", line), key, fragment)


def test_gravity_shape(write_model):
    check(write_model, PENDULUM.replace("[0.0, -9.81, 0.0]", "[0.0, -9.81]"), "simulation.gravity",
          r"3-vector \[x, y, z\] in m/s\^2, got shape \(2,\)")


def test_start_choice_suggests(write_model):
    check(write_model, PENDULUM.replace("t_end = 1.0", "t_end = 1.0\nstart = 'statc'"), "simulation.start",
          "did you mean 'static'")


def test_output_step_longer_than_run(write_model):
    check(write_model, PENDULUM.replace("t_end = 1.0", "t_end = 1.0\noutput_step = 2.0"),
          "simulation.output_step", "longer than t_end")


# ------------------------------------------------------------ bodies
def test_unknown_body_key_suggests(write_model):
    check(write_model, PENDULUM.replace("mass = 2.0", "masss = 2.0"), "bodies.bob.masss",
          "unknown key 'masss'; did you mean 'mass'")


def test_unknown_body_type_suggests(write_model):
    check(write_model, PENDULUM.replace('type = "rigid"', 'type = "rigd"'), "bodies.bob.type",
          "did you mean 'rigid'")


@pytest.mark.parametrize("value, fragment", [("0.0", "positive number in kg"), ("-2.0", "positive"),
                                             ('"2 kg"', "string '2 kg'")])
def test_bad_mass(write_model, value, fragment):
    check(write_model, PENDULUM.replace("mass = 2.0", f"mass = {value}"), "bodies.bob.mass", fragment)


@pytest.mark.parametrize("value, fragment", [
    ("[1.0, 1.0, 3.0]", "triangle inequality"),
    ("[1.0, -1.0, 1.0]", "must be positive"),
    ("[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]", "not symmetric"),
    ("[1.0, 1.0]", "shape"),
])
def test_bad_inertia(write_model, value, fragment):
    check(write_model, PENDULUM.replace("inertia = [1e-3, 1e-3, 1e-3]", f"inertia = {value}"),
          "bodies.bob.inertia", fragment)


def test_body_named_world(write_model):
    text = PENDULUM.replace("[bodies.bob]", "[bodies.world]").replace('body2 = "bob"', 'body2 = "world"')
    check(write_model, text, "bodies.world", "reserved")


def test_invalid_body_name(write_model):
    check(write_model, PENDULUM.replace("[bodies.bob]", '[bodies."b.o.b"]'), "bodies.b.o.b", "invalid name")


def test_rotation_not_orthonormal(write_model):
    text = PENDULUM.replace("position = [1.0, 0.0, 0.0]",
                            "position = [1.0, 0.0, 0.0]\nrotation = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]")
    check(write_model, text, "bodies.bob.rotation", "orthonormal")


def test_rotation_reflection_rejected(write_model):
    text = PENDULUM.replace("position = [1.0, 0.0, 0.0]",
                            "position = [1.0, 0.0, 0.0]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]")
    check(write_model, text, "bodies.bob.rotation", r"det R = \+1")


def test_rotation_axis_angle_keys(write_model):
    text = PENDULUM.replace("position = [1.0, 0.0, 0.0]",
                            "position = [1.0, 0.0, 0.0]\nrotation = { axis = [0, 0, 1], angel = 1.0 }")
    check(write_model, text, "bodies.bob.rotation.angel", "did you mean 'angle'")


def test_frame_named_origin(write_model):
    check(write_model, PENDULUM.replace("pivot = {", "origin = {").replace('frame2 = "pivot"', ""),
          "bodies.bob.frames.origin", "already the reference frame")


def test_shape_box_size(write_model):
    text = PENDULUM.replace("mass = 2.0", "mass = 2.0\nshape = { type = 'box', size = [0.1, 0.0, 0.1] }")
    check(write_model, text, "bodies.bob.shape.size", "positive edge lengths")


# ------------------------------------------------------------ modal bodies
MODAL = """
[simulation]
t_end = 1.0

[bodies.rod]
type = "modal"
sid = "rod.sid.h5"
{extra}

[joints.root]
type = "fixed"
body1 = "world"
body2 = "rod"
frame2 = "n0"
"""


def test_sid_file_missing(write_model):
    check(write_model, MODAL.format(extra=""), "bodies.rod.sid", "file not found")


def test_sid_file_unreadable(write_model, tmp_path):
    (tmp_path / "rod.sid.h5").write_text("not hdf5")
    check(write_model, MODAL.format(extra=""), "bodies.rod.sid", "cannot read the SID file")


@pytest.mark.parametrize("modes, fragment", [
    ("[1, 4]", r"mode numbers \[4\] out of range: rod.sid.h5 has 3 modes \(1..3\)"),
    ("[0]", "out of range"),
    ("[2, 2]", "repeat"),
    ("[1.5]", "1-based mode numbers"),
])
def test_bad_modes(write_model, sid_file, modes, fragment):
    check(write_model, MODAL.format(extra=f"modes = {modes}"), "bodies.rod.modes", fragment)


def test_damping_length(write_model, sid_file):
    check(write_model, MODAL.format(extra="modes = [1, 3]\ndamping = [0.01, 0.02, 0.03]"), "bodies.rod.damping",
          r"2 damping ratios .*got shape \(3,\)")


def test_negative_damping(write_model, sid_file):
    check(write_model, MODAL.format(extra="damping = -0.1"), "bodies.rod.damping", ">= 0")


def test_frame_clashes_with_node(write_model, sid_file):
    check(write_model, MODAL.format(extra="frames = { n2 = { position = [0, 0, 0] } }"),
          "bodies.rod.frames.n2", "already a SID node")


def test_beam_errors_name_the_key(write_model):
    check(write_model, BLADE.replace("length = 1.0", "length = -1.0"), "bodies.blade.length", "positive")


# ------------------------------------------------------------ joints
@pytest.mark.parametrize("line, wrong, key, fragment", [
    ('body2 = "bob"', 'body2 = "bobb"', "joints.pin.body2", "no body 'bobb'; did you mean 'bob'"),
    ('frame2 = "pivot"', 'frame2 = "pivt"', "joints.pin.frame2",
     "body 'bob' has no frame 'pivt'; did you mean 'pivot'"),
    ('frame1 = "origin"', 'frame1 = "hub"', "joints.pin.frame1", "body 'world' has no frame 'hub'"),
    ('type = "revolute"', 'type = "revolut"', "joints.pin.type", "did you mean 'revolute'"),
    ('body1 = "world"', 'body1 = "bob"', "joints.pin.body2", "two different bodies"),
    ("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 0.0]", "joints.pin.axis", "non-zero direction"),
], ids=["unknown body suggests", "unknown frame suggests", "unknown world frame", "type suggests",
        "same body", "zero axis"])
def test_joint_errors_name_the_key(write_model, line, wrong, key, fragment):
    assert PENDULUM.count(line) == 1  # the one line the case changes
    check(write_model, PENDULUM.replace(line, wrong), key, fragment)


def test_non_unit_axis_normalized_with_warning(write_model, caplog):
    path = write_model(PENDULUM.replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 3.0]"))
    with caplog.at_level(logging.WARNING):
        model = load_model(path)
    np.testing.assert_array_equal(model.joints["pin"].axis, [0.0, 0.0, 1.0])
    assert "joints.pin.axis" in caplog.text and "normalized" in caplog.text


def test_missing_axis(write_model):
    check(write_model, PENDULUM.replace("axis = [0.0, 0.0, 1.0]", ""), "joints.pin.axis", "needs axis")


def test_axis_on_spherical(write_model):
    check(write_model, PENDULUM.replace('type = "revolute"', 'type = "spherical"'), "joints.pin.axis",
          "a spherical joint has no axis")


def test_initial_wrong_length(write_model):
    text = PENDULUM.replace('type = "revolute"', 'type = "cylindrical"') + "initial = { position = 0.1 }\n"
    check(write_model, text, "joints.pin.initial.position", r"2 coordinates: expected \[angle, displacement\]")


def test_drive_with_initial(write_model):
    text = PENDULUM + "initial = { position = 0.1 }\ndrive = { type = 'constant_speed', speed = 1.0 }\n"
    check(write_model, text, "joints.pin.initial", "remove 'initial'")


def test_drive_on_spherical(write_model):
    text = PENDULUM.replace('type = "revolute"', 'type = "spherical"').replace("axis = [0.0, 0.0, 1.0]", "")
    check(write_model, text + "drive = { type = 'constant_speed', speed = 1.0 }\n", "joints.pin.drive",
          "cannot be driven")


@pytest.mark.parametrize("drive, key, fragment", [
    ("{ type = 'smooth_start', speed = 1.0 }", "joints.pin.drive.ramp_time", "missing required"),
    ("{ type = 'smooth_start', speed = 1.0, ramp_time = 0.0 }", "joints.pin.drive.ramp_time", "positive"),
    ("{ type = 'table', time = [0, 1, 1], position = [0, 1, 2] }", "joints.pin.drive.time", "strictly increasing"),
    ("{ type = 'table', time = [0, 1, 2], position = [0, 1] }", "joints.pin.drive.position", "3 values"),
    ("{ type = 'table', time = [0, 1], value = [0, 1] }", "joints.pin.drive.value", "did you mean 'time'|unknown key"),
    ("{ type = 'constant_sped', speed = 1.0 }", "joints.pin.drive.type", "did you mean 'constant_speed'"),
])
def test_bad_drive(write_model, drive, key, fragment):
    check(write_model, PENDULUM + f"drive = {drive}\n", key, fragment)


# ------------------------------------------------------------ forces
def test_force_on_unknown_joint(write_model):
    text = PENDULUM + "[forces.s]\ntype = 'joint_spring_damper'\njoint = 'pn'\nstiffness = 1.0\n"
    check(write_model, text, "forces.s.joint", "no joint 'pn'; did you mean 'pin'")


def test_friction_on_driven_joint(write_model):
    text = PENDULUM + ("drive = { type = 'constant_speed', speed = 1.0 }\n"
                       "[forces.f]\ntype = 'friction'\njoint = 'pin'\nforce = 1.0\n")
    check(write_model, text, "forces.f.joint", "driven")


def test_friction_revolute_needs_radius(write_model):
    text = PENDULUM + "[forces.f]\ntype = 'friction'\njoint = 'pin'\ncoefficient = 0.1\n"
    check(write_model, text, "forces.f.radius", "pin radius")


def test_friction_needs_a_level(write_model):
    text = PENDULUM + "[forces.f]\ntype = 'friction'\njoint = 'pin'\n"
    check(write_model, text, "forces.f.coefficient", "coefficient > 0 or a Coulomb force > 0")


def test_bump_stop_limits(write_model):
    text = PENDULUM + "[forces.b]\ntype = 'bump_stop'\njoint = 'pin'\nlower = 0.5\nupper = 0.1\nstiffness = 1e4\n"
    check(write_model, text, "forces.b.upper", "lower < upper")


def test_load_on_world(write_model):
    text = PENDULUM + ("[forces.p]\ntype = 'force'\nbody = 'world'\ndirection = [1, 0, 0]\n"
                       "function = { type = 'constant', value = 1.0 }\n")
    check(write_model, text, "forces.p.body", "no body 'world'")


def test_load_function_type(write_model):
    text = PENDULUM + ("[forces.p]\ntype = 'force'\nbody = 'bob'\ndirection = [1, 0, 0]\n"
                       "function = { type = 'harmonik', amplitude = 1.0, frequency = 1.0 }\n")
    check(write_model, text, "forces.p.function.type", "did you mean 'harmonic'")


def test_spring_negative_stiffness(write_model):
    text = PENDULUM + "[forces.s]\ntype = 'spring_damper'\nbody1 = 'world'\nbody2 = 'bob'\nstiffness = -1.0\n"
    check(write_model, text, "forces.s.stiffness", r">= 0 in N/m")


# ------------------------------------------------------------ outputs
@pytest.mark.parametrize("signal, fragment", [
    ("joint.pin.position", "must start with 'bodies.', 'joints.' or 'forces.'; did you mean 'joints'"),
    ("joints.pn.position", "no joint 'pn'; did you mean 'pin'"),
    ("joints.pin.positon", "did you mean 'position'"),
    ("joints.pin.position.2", "out of range 1..1"),
    ("joints.pin.reaction.fw", "fx, fy, fz, mx, my or mz"),
    ("bodies.bob.position", "one component x, y or z"),
    ("bodies.bob.q.1", "rigid and has no modal coordinates"),
    ("bodies.bob.node.n0.displacement.z", "rigid and has no SID nodes"),
    ("bodies", "too short"),
])
def test_bad_signal(write_model, signal, fragment):
    text = PENDULUM + f"[outputs]\nsignals = ['{signal}']\n"
    check(write_model, text, "outputs.signals[0]", fragment)


def test_modal_signal_errors(write_model, sid_file):
    text = MODAL.format(extra="modes = [1, 3]") + "[outputs]\nsignals = ['bodies.rod.q.1', 'bodies.rod.q.2']\n"
    check(write_model, text, "outputs.signals[1]", r"mode 2 is not among the selected modes \[1, 3\]")
    text = MODAL.format(extra="") + "[outputs]\nsignals = ['bodies.rod.node.n9.displacement.z']\n"
    check(write_model, text, "outputs.signals[0]", "no node 'n9'")


def test_duplicate_signal(write_model):
    text = PENDULUM + "[outputs]\nsignals = ['joints.pin.position', 'joints.pin.position']\n"
    check(write_model, text, "outputs.signals[1]", "listed twice")


def test_signals_not_strings(write_model):
    check(write_model, PENDULUM + "[outputs]\nsignals = [1, 2]\n", "outputs.signals", "list of signal strings")


def test_unknown_integrator_suggests(write_model):
    pytest.importorskip("flexsim.solvers")
    check(write_model, PENDULUM.replace("t_end = 1.0", "t_end = 1.0\nintegrator = 'gen-alfa'"),
          "simulation.integrator", "did you mean 'gen-alpha'")


def test_load_signal_needs_a_component(write_model):
    text = PENDULUM + ("[forces.p]\ntype = 'force'\nbody = 'bob'\ndirection = [1, 0, 0]\n"
                       "function = { type = 'constant', value = 1.0 }\n[outputs]\nsignals = ['forces.p.force']\n")
    check(write_model, text, "outputs.signals[0]", r"vector in world axes: use 'forces.p.x'")


def test_beam_initial_velocity_rejected(write_model):
    check(write_model, BLADE + "velocity = [1, 0, 0]\n", "bodies.blade.velocity", "no initial velocity keys")


# ------------------------------------------------------- screw and planar joints
SCREW = PENDULUM.replace('type = "revolute"', 'type = "screw"')


@pytest.mark.parametrize("text, key, fragment", [
    (SCREW, "joints.pin.pitch", r"a screw joint needs pitch = \.\.\. in m/rad"),
    (SCREW + "pitch = 0.0\n", "joints.pin.pitch", "expected a nonzero pitch in m/rad"),
    (SCREW + "pitch = 'fine'\n", "joints.pin.pitch", "number"),
    (PENDULUM + "pitch = 0.01\n", "joints.pin.pitch", "a revolute joint has no pitch"),
    (PENDULUM.replace('type = "revolute"', 'type = "planar"') + "drive = { type = 'constant_speed', speed = 1.0 }\n",
     "joints.pin.drive", "cannot be driven"),
])
def test_screw_and_planar_errors(write_model, text, key, fragment):
    check(write_model, text, key, fragment)


def test_screw_and_planar_load(write_model):
    spec = load_model(write_model(SCREW + "pitch = -0.005\ninitial = { position = 0.5 }\n"))
    pin = spec.joints["pin"]
    assert pin.parameters == {"pitch": -0.005} and pin.ndof == 1
    from flexsim.build import build_system

    assert build_system(spec).joint("pin").pitch == -0.005  # the mechanics gets the pitch
    text = PENDULUM.replace('type = "revolute"', 'type = "planar"') + \
        "initial = { position = [0.1, 0.2, 0.3] }\n"
    spec = load_model(write_model(text))
    assert spec.joints["pin"].ndof == 3 and spec.joints["pin"].parameters == {}
