"""A rigid arm on a motor revolute (the plant of the controller tests) and its closed-loop
reference, integrated independently with scipy at a tight tolerance.

The arm: a rigid body with its centre of mass on the joint axis, inertia J about it, no
gravity, so ``J th'' = tau`` exactly (a linear plant); the controller laws of the tests are
written out again here from their documented formulas (docs/control.md).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

J_ARM = 0.5  # kg m^2 about the joint axis (z)

ARM = """
[simulation]
t_end = {t_end}
integrator = "{integrator}"
tolerance = {tolerance}
step = 1e-3
output_step = 0.01

[bodies.arm]
type = "rigid"
mass = 1.0
inertia = [0.25, 0.26, {J}]

[joints.motor]
type = "revolute"
body1 = "world"
body2 = "arm"
axis = [0.0, 0.0, 1.0]

"""


def arm_model(tmp: Path, forces: str, *, integrator: str = "gen-alpha", t_end: float = 3.0,
              tolerance: float = 1e-7, extra: str = "", name: str = "arm.toml") -> Path:
    """Write the arm model with the ``[forces...]`` tables ``forces``; returns its path."""
    text = ARM.format(t_end=t_end, integrator=integrator, tolerance=tolerance, J=J_ARM)
    path = tmp / name
    path.write_text(text + textwrap.dedent(forces) + "\n" + textwrap.dedent(extra))
    return path


def pid_reference(t, r, kp, ki=0.0, kd=0.0, limit=None, Tt=None, Ta=None, Tf=None):
    """theta(t) and tau(t) of the arm under the documented PID law (scipy, rtol 1e-11)."""
    from scipy.integrate import solve_ivp

    if Tt is None:
        Tt = (np.sqrt(kp / ki * kd / kp) if kd else kp / ki) if ki else 1.0

    def law(y):
        th, w, I, wf, a = y
        e = r - th
        rate = (th - wf) / Tf if Tf else w
        uc = kp * e + ki * I - kd * rate
        us = uc if limit is None else min(max(uc, -limit), limit)
        tau = a if Ta else us
        return tau, e, us, uc, rate

    def f(_t, y):
        tau, e, us, uc, rate = law(y)
        dI = e + ((us - uc) / (ki * Tt) if ki else 0.0)
        return [y[1], tau / J_ARM, dI, rate if Tf else 0.0, (us - y[4]) / Ta if Ta else 0.0]

    sol = solve_ivp(f, (0.0, float(t[-1])), [0.0, 0.0, 0.0, 0.0, 0.0], t_eval=t, rtol=1e-11,
                    atol=1e-12, method="LSODA")
    tau = np.array([law(y)[0] for y in sol.y.T])
    return sol.y[0], tau
