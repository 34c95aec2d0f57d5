"""``type = "python"``: a force law in a Python module beside the model file."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import flexsim
from flexsim.errors import ModelFileError

from control_helpers import arm_model, pid_reference

CONTROLLER = '''
import math

def pd(t, values):
    theta, omega = values
    return 50.0 * (1.0 - theta) - 10.0 * omega

class PI:
    """Integral kept by the object, advanced only at accepted states (accept)."""
    def __init__(self):
        self.t = 0.0
        self.integral = 0.0
        self.e = 1.0
    def __call__(self, t, values):
        e = 1.0 - values[0]
        # trapezoid from the last accepted state to this one
        return 50.0 * e + 20.0 * (self.integral + 0.5 * (t - self.t) * (e + self.e)) - 10.0 * values[1]
    def accept(self, t, values):
        e = 1.0 - values[0]
        self.integral += 0.5 * (t - self.t) * (e + self.e)
        self.t, self.e = t, e

def raises(t, values):
    if t > 0.5:
        raise RuntimeError("sensor lost")
    return 0.0

def two(t, values):
    return [1.0, 2.0]

def text(t, values):
    return "push"

def nonfinite(t, values):
    return math.inf if t > 0.2 else 0.0

def vector(t, values):
    return [0.0, 0.0, 2.0]

not_callable = 3.0
'''

LAW = """
[forces.law]
type = "python"
function = "{function}"
inputs = {inputs}
{target}
[outputs]
signals = ["joints.motor.position", "forces.law.{column}"]
"""


def _model(tmp_path, function, inputs='["joints.motor.position", "joints.motor.velocity"]',
           target='joint = "motor"', column="force", **kw):
    (tmp_path / "controller.py").write_text(textwrap.dedent(CONTROLLER))
    return arm_model(tmp_path, LAW.format(function=function, inputs=inputs, target=target,
                                          column=column), **kw)


@pytest.mark.parametrize("integrator", ["gen-alpha", "radau-index1"])
def test_python_pd_equals_pid_element(tmp_path, integrator):
    """The same PD law as a pid element and as a function agree to the integrator's
    tolerance (the two evaluate the same torque at every state: only round-off differs)."""
    py = flexsim.load(_model(tmp_path, "controller:pd", integrator=integrator)).run(None)
    assert py.status == "ok", py.message
    pid_text = """
    [forces.law]
    type = "pid"
    joint = "motor"
    setpoint = { type = "constant", value = 1.0 }
    kp = 50.0
    kd = 10.0
    [outputs]
    signals = ["joints.motor.position", "forces.law.force"]
    """
    pid = flexsim.load(arm_model(tmp_path, pid_text, integrator=integrator, name="pid.toml")).run(None)
    a = py.results.signal("joints.motor.position")
    b = pid.results.signal("joints.motor.position")
    assert np.abs(a - b).max() < 1e-7  # tolerance 1e-7 of the runs, 1 rad step
    ref, _ = pid_reference(py.results.time, 1.0, 50.0, 0.0, 10.0)
    assert np.abs(a - ref).max() < 2e-4


def test_stateful_class_with_accept(tmp_path):
    """A PI law whose integral lives in the object (advanced in accept) follows the PID
    reference; with rk45's output-grid steps clipped to the samples the object's trapezoid
    integral is second order, bound 1e-3 rad on the 1 rad step (measured ~1e-5)."""
    res = flexsim.load(_model(tmp_path, "controller:PI", integrator="rk45-index1")).run(None)
    assert res.status == "ok", res.message
    ref, _ = pid_reference(res.results.time, 1.0, 50.0, 20.0, 10.0)
    assert np.abs(res.results.signal("joints.motor.position") - ref).max() < 1e-3


def test_torque_vector_on_a_body_frame(tmp_path):
    """kind = "torque", 2 N m about z: th = (2 / J) t^2 / 2 = 2 t^2 (J = 0.5 kg m^2) exactly."""
    res = flexsim.load(_model(tmp_path, "controller:vector", inputs="[]",
                              target='body = "arm"\nkind = "torque"', column="z", t_end=1.0)).run(None)
    assert res.status == "ok", res.message
    t = res.results.time
    assert np.allclose(res.results.signal("forces.law.z"), 2.0)
    assert np.abs(res.results.signal("joints.motor.position") - 2.0 * t ** 2).max() < 1e-5


@pytest.mark.parametrize("function, match", [
    ("controller:raises", r"at t = 0\.5\d* s: python force 'law' \(controller:raises\): the "
                          r"function raised RuntimeError: sensor lost"),
    ("controller:two", r"python force 'law' .*returned shape \(2,\); expected a number"),
    ("controller:text", r"python force 'law' .*returned str 'push'; expected a number"),
    ("controller:nonfinite", r"at t = 0\.2\d* s: python force 'law' .*non-finite value \[inf\]"),
])
def test_failures_stop_the_run_and_keep_results(tmp_path, function, match):
    res = flexsim.load(_model(tmp_path, function)).run(None)
    assert res.status == "failed"
    import re

    assert re.search(match, res.message), res.message
    t = res.results.time
    if "raises" in function or "nonfinite" in function:
        assert t.size > 1 and t[-1] < float(res.message.split("t = ")[1].split(" s")[0]) + 1e-12


@pytest.mark.parametrize("function, match", [
    ("controller:nothere", r"forces\.law\.function.*module 'controller' has no 'nothere'.*callables in it"),
    ("controller:not_callable", r"forces\.law\.function.*'controller:not_callable' is a float, not"),
    ("nomodule:pd", r"forces\.law\.function.*cannot find module 'nomodule'.*no nomodule\.py beside"),
    ("controller.pd", r"forces\.law\.function.*expected 'module:name'"),
])
def test_bad_function_path(tmp_path, function, match):
    with pytest.raises(ModelFileError, match=match):
        flexsim.load(_model(tmp_path, function))


def test_module_that_fails_to_import(tmp_path):
    path = _model(tmp_path, "broken:pd")
    (tmp_path / "broken.py").write_text("raise ImportError('needs a missing package')\n")
    with pytest.raises(ModelFileError, match=r"importing module 'broken' failed: ImportError: "
                                             r"needs a missing package"):
        flexsim.load(path)


def test_unknown_input_signal(tmp_path):
    path = _model(tmp_path, "controller:pd", inputs='["joints.motor.position", "joints.motor.speed"]')
    with pytest.raises(ModelFileError, match=r"forces\.law\.inputs\[1\].*'law': unknown input signal "
                                             r"'joints\.motor\.speed'.*unknown joint quantity"):
        flexsim.load(path)


def test_importable_module(tmp_path, monkeypatch):
    """A module not beside the model is imported by name (here from a directory on sys.path)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "fmu_test_laws.py").write_text("def brake(t, v):\n    return -2.0 * v[0]\n")
    monkeypatch.syspath_prepend(str(lib))
    path = _model(tmp_path, "fmu_test_laws:brake", inputs='["joints.motor.velocity"]', t_end=0.2)
    res = flexsim.load(path).run(None)
    assert res.status == "ok", res.message
    assert np.all(res.results.signal("forces.law.force") == 0.0)  # at rest: no brake torque
