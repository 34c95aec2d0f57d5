"""``type = "pid"`` on the rigid arm against the closed-loop ODE integrated independently.

The plant is exactly linear (``J th'' = tau``, centre of mass on the axis, no gravity), so
the only differences from the scipy reference (rtol 1e-11) are the integrators' own errors.
Bounds: 50 x the tolerance (1e-7) of the run for the index-1 methods (their global error at
this tolerance measured 5e-9 .. 5e-7 rad), 2e-4 rad for gen-alpha (measured 4e-6: the
index-3 method's displacement estimate with numerical damping rho_inf = 0.8 controls its
local error only, its global error at tolerance 1e-7 is ~1e-5 on this 3 s run) on a
1 rad step.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexsim
from flexsim.errors import ModelFileError

from control_helpers import arm_model, pid_reference

INTEGRATORS = {"gen-alpha": 2e-4, "gen-alpha-fixed": 2e-4, "rk45-index1": 5e-6,
               "radau-index1": 5e-6, "bdf-index1": 5e-6}

PID = """
[forces.ctrl]
type = "pid"
joint = "motor"
setpoint = {{ type = "constant", value = 1.0 }}
kp = 50.0
ki = 20.0
kd = 10.0
{extra}
[outputs]
signals = ["joints.motor.position", "forces.ctrl.force"]
"""


def _run(tmp_path, integrator, extra=""):
    path = arm_model(tmp_path, PID.format(extra=extra), integrator=integrator)
    res = flexsim.load(path).run(None)
    assert res.status == "ok", res.message
    r = res.results
    return r.time, r.signal("joints.motor.position"), r.signal("forces.ctrl.force")


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_pid_matches_closed_loop_ode(tmp_path, integrator):
    t, th, tau = _run(tmp_path, integrator)
    ref, tau_ref = pid_reference(t, 1.0, 50.0, 20.0, 10.0)
    assert np.abs(th - ref).max() < INTEGRATORS[integrator]
    # the torque is kp e + ki I - kd w: its error is kp x (angle error) + kd x (rate error)
    # (rate error up to ~10 x the angle error here: bound (kp + 10 kd) x the angle bound)
    assert np.abs(tau - tau_ref).max() < 150.0 * INTEGRATORS[integrator]


@pytest.mark.parametrize("integrator", ["gen-alpha", "radau-index1"])
def test_limit_with_back_calculation(tmp_path, integrator):
    """Output limit 8 N m (the unlimited start asks for 50 N m): the torque never exceeds it,
    and the trajectory follows the reference with the same clip and anti-windup."""
    t, th, tau = _run(tmp_path, integrator, "limit = 8.0\n")
    assert np.abs(tau).max() <= 8.0 * (1.0 + 1e-12)
    assert np.isclose(np.abs(tau).max(), 8.0)  # it does saturate
    ref, _ = pid_reference(t, 1.0, 50.0, 20.0, 10.0, limit=8.0)
    assert np.abs(th - ref).max() < 10.0 * INTEGRATORS[integrator]


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1", "bdf-index1"])
def test_actuator_lag_and_derivative_filter(tmp_path, integrator):
    """Three states (integral, filter, lag) against the reference ODE with the same states."""
    t, th, _ = _run(tmp_path, integrator, "actuator_lag = 0.02\nderivative_filter = 0.01\n")
    ref, _ = pid_reference(t, 1.0, 50.0, 20.0, 10.0, Ta=0.02, Tf=0.01)
    assert np.abs(th - ref).max() < 2.0 * INTEGRATORS[integrator]


def test_unknown_measured_signal(tmp_path):
    path = arm_model(tmp_path, PID.format(extra='measured = "joints.motr.position"\n'))
    with pytest.raises(ModelFileError, match=r"forces\.ctrl\.measured.*'ctrl'.*unknown input "
                                             r"signal 'joints\.motr\.position'.*did you mean 'motor'"):
        flexsim.load(path)


def test_a_pid_measuring_its_own_force_is_refused(tmp_path):
    """Other elements' values are inputs (test_control_force_inputs.py); its own is not."""
    path = arm_model(tmp_path, PID.format(extra='measured = "forces.ctrl.force"\n'))
    with pytest.raises(ModelFileError, match=r"force element 'ctrl' reads its own value 'forces.ctrl.force'"):
        flexsim.load(path)


def test_measured_without_rate_needs_filter(tmp_path):
    path = arm_model(tmp_path, PID.format(extra='measured = "joints.motor.velocity"\n'))
    with pytest.raises(ModelFileError, match=r"no rate signal.*derivative_filter"):
        flexsim.load(path)
