"""Closed-loop references of the flexible-arm example (README.md, test_flexible_arm.py).

The rigid arm (inertia J about the motor axis) under the pid law with derivative on the
measurement is ``J th'' = kp (r - th) + ki int (r - th) dt - kd th'``:

- ki = 0: second order, ``omega_n = sqrt(kp / J)``, ``zeta = kd / (2 sqrt(kp J))``; the unit
  step response in closed form, overshoot ``exp(-pi zeta / sqrt(1 - zeta^2))``;
- ki > 0: third order, transfer function ``(kp s + ki) / (J s^3 + kd s^2 + kp s + ki)``, its
  poles and step response from scipy.signal (independent of flexsim).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MODEL, RIGID, PYTHON = HERE / "model.toml", HERE / "model_rigid.toml", HERE / "model_python.toml"
#: the 2 % band of the settling time
BAND = 0.02


def second_order_step(t, J, kp, kd):
    """Unit step response of the rigid arm with a PD law (closed form, underdamped)."""
    wn = np.sqrt(kp / J)
    z = kd / (2.0 * np.sqrt(kp * J))
    wd = wn * np.sqrt(1.0 - z * z)
    return 1.0 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1.0 - z * z) * np.sin(wd * t))


def overshoot_formula(J, kp, kd) -> float:
    z = kd / (2.0 * np.sqrt(kp * J))
    return float(np.exp(-np.pi * z / np.sqrt(1.0 - z * z)))


def third_order_step(t, J, kp, ki, kd):
    """Unit step response with the integral term (scipy.signal, from the transfer function)."""
    from scipy import signal

    sys = signal.lti([kp, ki], [J, kd, kp, ki])
    return signal.step(sys, T=t)[1], np.roots([J, kd, kp, ki])


def overshoot(y) -> float:
    """Peak over the final value 1 (fraction)."""
    return float(np.max(y) - 1.0)


def settling_time(t, y, band: float = BAND) -> float:
    """Last time the response is outside 1 +- band."""
    out = np.flatnonzero(np.abs(np.asarray(y) - 1.0) > band)
    return float(t[out[-1] + 1]) if out.size and out[-1] + 1 < len(t) else float(t[0])
