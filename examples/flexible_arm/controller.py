"""The PD law of model.toml's pid element, as a Python force law (model_python.toml).

``pd(t, values)``: ``values = [theta, omega]`` (joints.motor.position, .velocity) [rad, rad/s];
returns the motor torque [N m]: ``kp (r - theta) - kd omega`` with r = 1 rad, derivative on the
measurement as in the pid element.
"""

KP, KD, SETPOINT = 116.2, 12.33, 1.0


def pd(t, values):
    theta, omega = values
    return KP * (SETPOINT - theta) - KD * omega
