"""Models in code: ``Model.from_dict``, ``flexsim.loads``, ``Model.to_toml``, ``Model.with_values``."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import flexsim
from flexsim.errors import ModelFileError
from flexsim.model.toml_write import dumps_toml

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = sorted(ROOT.glob("examples/*/model*.toml"))
ROD_SID = ROOT / "examples" / "engine" / "piston_rod.sid.h5"


def pendulum() -> dict:
    """A rigid pendulum as the tables of a model file."""
    return {
        "simulation": {"t_end": 0.1, "tolerance": 1e-7, "output_step": 2e-3, "gravity": [0.0, -9.81, 0.0]},
        "bodies": {"bob": {"type": "rigid", "mass": 1.0, "inertia": [2e-3, 2e-3, 2e-3],
                           "position": [0.0, -0.5, 0.0],
                           "frames": {"pivot": {"position": [0.0, 0.5, 0.0]}}}},
        "joints": {"pin": {"type": "revolute", "body1": "world", "body2": "bob", "frame2": "pivot",
                           "axis": [0.0, 0.0, 1.0], "initial": {"position": 0.05}}},
        "outputs": {"signals": ["joints.pin.position"]},
    }


# ---------------------------------------------------------------- round trips
def test_shipped_models_are_listed():
    assert len(SHIPPED) >= 5, SHIPPED  # the four examples (slider crank has two models)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_round_trip_of_every_shipped_model(path):
    model = flexsim.load(path)
    text = model.to_toml()
    again = flexsim.loads(text, base_dir=path.parent)
    assert again == model
    assert again.data == tomllib.loads(path.read_text(encoding="utf-8"))  # the file's content, exactly
    assert flexsim.Model.from_dict(model.data, base_dir=path.parent) == model
    assert again.to_toml() == text  # a fixed point
    # the validated models agree too (same bodies, joints, signals, simulation settings)
    assert list(again.spec.bodies) == list(model.spec.bodies)
    assert list(again.spec.joints) == list(model.spec.joints)
    assert [s.text for s in again.spec.outputs.signals] == [s.text for s in model.spec.outputs.signals]
    assert again.spec.simulation.t_end == model.spec.simulation.t_end


def test_writer_is_exact_for_every_value_kind():
    data = {
        "a": {"floats": [0.1, 1e-300, 5e-324, -0.0, 1.7976931348623157e308, 2.0, -1e16, math.inf, -math.inf],
              "ints": [0, -7, 2**63 - 1, -(2**63)], "flags": [True, False],
              "text": 'quote " backslash \\ newline \n tab \t bell \x07 del \x7f unicode \u00e9\u2192',
              "nested": [[1.0, 2.0], [3.0, 4.0]], "tables": [{"x": 1}, {"y": [2.5]}], "empty": [],
              "long": [float(i) / 7.0 for i in range(30)],
              "deep": {"inline": {"k": "v", "more": {"z": 1}}}, "empty_table": {}},
        "b.with dots": {"key with space": 1, "ünï": "x"},
        "c": {},
    }
    back = tomllib.loads(dumps_toml(data))
    assert back == data
    assert str(back["a"]["floats"][3]) == "-0.0"  # the sign of zero is kept
    assert math.isnan(tomllib.loads(dumps_toml({"x": {"v": math.nan}}))["x"]["v"])


@pytest.mark.parametrize("data, match", [
    ({"a": {"b": {1, 2}}}, r"\[a.b\]: cannot write set"),
    ({"a": {"b": [1, object()]}}, r"\[a.b.1\]: cannot write object"),
    ({"a": {3: 1}}, r"\[a\]: table keys are strings"),
    ({"a": {"big": 2**64}}, r"\[a.big\]: the integer .* does not fit"),
])
def test_writer_refuses_other_kinds_naming_the_key(data, match):
    with pytest.raises(ModelFileError, match=match):
        dumps_toml(data)


# ---------------------------------------------------------------- from_dict / loads
def test_from_dict_validates_like_a_file(tmp_path):
    bad = pendulum()
    bad["bodies"]["bob"]["mass"] = "2 kg"
    path = tmp_path / "bad.toml"
    path.write_text(dumps_toml(bad))
    with pytest.raises(ModelFileError) as from_file:
        flexsim.load(path)
    with pytest.raises(ModelFileError, match=r"<dict> \[bodies.bob.mass\]: expected a number in kg, got the "
                                             r"string '2 kg'") as from_dict:
        flexsim.Model.from_dict(bad, base_dir=tmp_path)
    with pytest.raises(ModelFileError, match=r"<string> \[bodies.bob.mass\]") as from_text:
        flexsim.loads(dumps_toml(bad), base_dir=tmp_path)
    assert from_file.value.key == from_dict.value.key == from_text.value.key == "bodies.bob.mass"
    assert from_file.value.reason == from_dict.value.reason == from_text.value.reason


def test_loads_rejects_bad_toml(tmp_path):
    with pytest.raises(ModelFileError, match=r"<string>: not valid TOML"):
        flexsim.loads("[simulation\nt_end = 1", base_dir=tmp_path)


def test_from_dict_takes_numpy_values_and_paths(tmp_path):
    data = pendulum()
    data["simulation"]["gravity"] = np.array([0.0, -9.81, 0.0])
    data["simulation"]["t_end"] = np.float64(0.1)
    data["bodies"]["bob"]["inertia"] = (2e-3, 2e-3, 2e-3)
    data["bodies"]["rod"] = {"type": "modal", "sid": ROD_SID, "modes": np.array([1, 2]), "position": [1, 0, 0]}
    model = flexsim.Model.from_dict(data, base_dir=tmp_path)
    assert model.spec.bodies["rod"].modes == (1, 2)
    np.testing.assert_array_equal(model.spec.simulation.gravity, [0.0, -9.81, 0.0])
    assert tomllib.loads(model.to_toml())["bodies"]["rod"]["sid"] == str(ROD_SID)
    assert data["bodies"]["rod"]["sid"] == ROD_SID  # the caller's dict is not changed


def test_from_dict_resolves_files_against_base_dir(tmp_path):
    (tmp_path / "rod.sid.h5").write_bytes(ROD_SID.read_bytes())
    data = pendulum()
    data["bodies"]["rod"] = {"type": "modal", "sid": "rod.sid.h5"}
    assert flexsim.Model.from_dict(data, base_dir=tmp_path).spec.bodies["rod"].sid_path == tmp_path / "rod.sid.h5"
    with pytest.raises(ModelFileError, match=r"\[bodies.rod.sid\]: file not found: .*elsewhere.rod.sid.h5"):
        flexsim.Model.from_dict(data, base_dir=tmp_path / "elsewhere")


def test_from_dict_refuses_values_no_model_file_holds(tmp_path):
    data = pendulum()
    data["bodies"]["bob"]["mass"] = {1.0}
    with pytest.raises(ModelFileError, match=r"<dict> \[bodies.bob.mass\]: cannot use a set"):
        flexsim.Model.from_dict(data, base_dir=tmp_path)


# ---------------------------------------------------------------- with_values
def test_with_values_every_kind_of_key(tmp_path):
    data = pendulum()
    data["bodies"]["rod"] = {"type": "modal", "sid": str(ROD_SID), "position": [1.0, 0.0, 0.0]}
    base = flexsim.Model.from_dict(data, base_dir=tmp_path)
    changed = base.with_values({
        "bodies.rod.damping": 0.02,                         # a number
        "simulation.tolerance": 1e-8,                       # a number in [simulation]
        "simulation.integrator": "rk45-index1",            # a string
        "simulation.second_order": False,                   # a boolean
        "simulation.gravity": np.array([0.0, 0.0, -9.81]),  # an array (numpy)
        "bodies.rod.modes": [1, 3],                         # an integer list
        "bodies.bob.rotation": {"axis": [0, 0, 1], "angle": 0.1},  # an inline table
        "joints.pin.initial.velocity": 2.0,                 # a key inside an inline table
        "simulation.options.baumgarte": 5.0,                # a key in a table not yet there
        "outputs.signals": ["joints.pin.velocity"],        # a list of strings
        "bodies.bob.com": None,                             # (absent) removal is allowed
        "simulation.output_step": None,                     # removal: the default applies
    })
    spec = changed.spec
    np.testing.assert_array_equal(spec.bodies["rod"].damping, [0.02, 0.02])
    assert spec.bodies["rod"].modes == (1, 3)
    assert spec.simulation.tolerance == 1e-8 and spec.simulation.integrator == "rk45-index1"
    assert spec.simulation.second_order is False and spec.simulation.options["baumgarte"] == 5.0
    np.testing.assert_array_equal(spec.simulation.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_allclose(spec.bodies["bob"].rotation[0, 1], -math.sin(0.1), rtol=1e-15)
    assert spec.joints["pin"].position.tolist() == [0.05] and spec.joints["pin"].velocity.tolist() == [2.0]
    assert [s.text for s in spec.outputs.signals] == ["joints.pin.velocity"]
    assert spec.simulation.output_step == 0.01 and "output_step" not in changed.data["simulation"]
    # the original is unchanged, and the copy round-trips like any model
    assert base.spec.simulation.tolerance == 1e-7 and base.spec.bodies["rod"].damping is None
    assert flexsim.loads(changed.to_toml(), base_dir=tmp_path) == changed != base


def test_with_values_on_a_file_model_keeps_its_directory(tmp_path):
    path = tmp_path / "m.toml"
    data = pendulum()
    (tmp_path / "rod.sid.h5").write_bytes(ROD_SID.read_bytes())
    data["bodies"]["rod"] = {"type": "modal", "sid": "rod.sid.h5"}
    path.write_text(dumps_toml(data))
    changed = flexsim.load(path).with_values({"bodies.rod.damping": 0.05})
    assert changed.spec.bodies["rod"].sid_path == tmp_path / "rod.sid.h5"
    with pytest.raises(ModelFileError, match=r"m.toml \[bodies.rod.damping\]: expected a number >= 0"):
        flexsim.load(path).with_values({"bodies.rod.damping": -0.05})


@pytest.mark.parametrize("changes, key, match", [
    ({"bodies.bob.mas": 2.0}, "bodies.bob.mas", r"unknown key 'mas'; did you mean 'mass'"),
    ({"simulation.tolerence": 1e-8}, "simulation.tolerence", r"unknown key 'tolerence'; did you mean 'tolerance'"),
    ({"bodies.bobb.mass": 2.0}, "bodies.bobb", r"no body 'bobb'; did you mean 'bob'"),
    ({"joints.pni.axis": [1, 0, 0]}, "joints.pni", r"no joint 'pni'; did you mean 'pin'"),
    ({"forces.f.stiffness": 1.0}, "forces.f", r"no force element 'f' \(forces: none\)"),
    ({"bodies.bob.mass": "heavy"}, "bodies.bob.mass", r"expected a number in kg, got the string 'heavy'"),
    ({"bodies.bob.mass": True}, "bodies.bob.mass", r"expected a number in kg, got a boolean"),
    ({"simulation.gravity": [0.0, 1.0]}, "simulation.gravity", r"expected a 3-vector .* got shape \(2,\)"),
    ({"simulation.second_order": 1}, "simulation.second_order", r"expected true or false"),
    ({"bodies.bob.mass.value": 2.0}, "bodies.bob.mass.value", r"bodies.bob.mass is a value, not a table"),
    ({"bodies.bob.mass": {1, 2}}, "bodies.bob.mass", r"cannot use a set"),
    ({"simulation..t_end": 1.0}, None, r"expected a dotted key such as 'bodies.rod.damping'"),
])
def test_with_values_errors_name_the_key(tmp_path, changes, key, match):
    model = flexsim.Model.from_dict(pendulum(), base_dir=tmp_path)
    with pytest.raises(ModelFileError, match=match) as err:
        model.with_values(changes)
    assert err.value.key == key


def test_with_values_error_elsewhere_says_what_was_set(tmp_path):
    model = flexsim.Model.from_dict(pendulum(), base_dir=tmp_path)
    with pytest.raises(ModelFileError, match=r"\[simulation.output_step\]: output_step .* is longer than "
                                             r"t_end .* \(after setting simulation.t_end\)"):
        model.with_values({"simulation.t_end": 1e-3})
