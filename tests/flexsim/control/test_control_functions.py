"""The ``hold`` and ``input`` time functions (flexsim.functions.Hold, Input)."""

from __future__ import annotations

import numpy as np
import pytest

import flexsim
from flexsim import functions as tf
from flexsim.errors import ModelFileError

from control_helpers import arm_model


def test_hold_is_left_continuous_at_breaks():
    h = tf.Hold([0.0, 1.0, 2.0], [5.0, 6.0, 7.0])
    # an interval's value holds up to and including its end (a co-simulation interval)
    assert [h.value(t) for t in (-1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0)] == [5, 5, 5, 5, 6, 6, 7]
    assert np.array_equal(h.value(np.array([0.5, 1.5])), [5.0, 6.0])
    assert h.derivative(0.3) == 0.0 and h.second_derivative(0.3) == 0.0
    with pytest.raises(ValueError, match="strictly increasing"):
        tf.Hold([0.0, 0.0], [1.0, 2.0])


def test_input_default_and_set():
    f = tf.Input("tau", 1.5)
    assert f.value(0.0) == 1.5 and f.value(np.zeros(2)).tolist() == [1.5, 1.5]
    f.set(-2.0)
    assert f.value(10.0) == -2.0 and f.derivative(1.0) == 0.0
    with pytest.raises(ValueError, match="input 'tau' must be finite"):
        f.set(float("nan"))


TORQUE = """
[forces.ext]
type = "torque"
body = "arm"
direction = [0.0, 0.0, 1.0]
function = {function}

[outputs]
signals = ["joints.motor.position"]
"""


def test_flexsim_run_uses_the_input_default(tmp_path):
    """A 1 N m default torque on J = 0.5 kg m^2: th = t^2 exactly (constant acceleration)."""
    path = arm_model(tmp_path, TORQUE.format(function='{ type = "input", name = "tau", default = 1.0 }'),
                     t_end=1.0)
    res = flexsim.load(path).run(None)
    t = res.results.time
    assert np.abs(res.results.signal("joints.motor.position") - t ** 2).max() < 1e-6


def test_hold_torque_in_a_model(tmp_path):
    """1 N m up to t = 0.5 s, then 0: th = t^2, then 0.25 + 1.0 (t - 0.5) (free motion).
    The output step 0.01 s puts a step end on the break. gen-alpha and rk45 restart at a held
    input's jump on a sample (accelerations of the new value): exact but for round-off
    (measured 3e-16 and 3e-15 rad; without the restart gen-alpha was off by 6.5e-4 rad);
    radau and bdf step across the break under their error control (measured 5e-7, 1.9e-6 rad).
    Bounds 1e-9 rad and 1e-5 rad."""
    f = '{ type = "hold", time = [0.0, 0.5], value = [1.0, 0.0] }'
    for integrator, bound in (("gen-alpha", 1e-9), ("rk45-index1", 1e-9), ("radau-index1", 1e-5),
                              ("bdf-index1", 1e-5)):
        path = arm_model(tmp_path, TORQUE.format(function=f), t_end=1.0, integrator=integrator)
        res = flexsim.load(path).run(None)
        t = res.results.time
        ref = np.where(t <= 0.5, t ** 2, 0.25 + (t - 0.5))
        assert np.abs(res.results.signal("joints.motor.position") - ref).max() < bound


def test_input_needs_an_identifier(tmp_path):
    path = arm_model(tmp_path, TORQUE.format(function='{ type = "input", name = "my tau" }'))
    with pytest.raises(ModelFileError, match=r"forces\.ext\.function\.name.*identifier"):
        flexsim.load(path)


def test_input_not_for_drives(tmp_path):
    path = arm_model(tmp_path, '[outputs]\nsignals = ["joints.motor.position"]\n')
    text = path.read_text().replace('axis = [0.0, 0.0, 1.0]\n',
                                    'axis = [0.0, 0.0, 1.0]\ndrive = { type = "input", name = "x" }\n', 1)
    path.write_text(text)
    with pytest.raises(ModelFileError, match=r"joints\.motor\.drive\.type"):
        flexsim.load(path)
