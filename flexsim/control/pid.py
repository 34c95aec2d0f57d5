"""``type = "pid"``: a PID controller acting on the first coordinate of a joint.

Law (``y`` the measured signal, ``r(t)`` the setpoint, ``e = r - y``)::

    u_c = kp e + ki I - kd y'                      command (derivative on the measurement:
                                                   a setpoint step gives no derivative kick)
    u_s = clip(u_c, -limit, limit)                 output limit (none: u_s = u_c)
    I'  = e + (u_s - u_c) / (ki T_t)               integral with back-calculation anti-windup
    tau = u_s,  or with actuator_lag T_a:  a' = (u_s - a) / T_a,  tau = a

With ``derivative_filter`` T_f the derivative is that of a first-order filtered measurement,
``y'`` replaced by ``(y - w) / T_f`` with ``w' = (y - w) / T_f`` (w(0) = y(0): no kick at the
start); without it ``y'`` is the rate signal of ``y`` (joint velocity, modal rate, ...), so
a measured signal without a rate (a velocity, a reaction) needs the filter when kd != 0.

Anti-windup by back-calculation (Astrom and Hagglund): while the command is clipped, the
integral is pulled back at the rate (u_s - u_c) / (ki T_t), so it stops growing and
unwinds with the tracking time ``T_t`` (key ``tracking_time``; default sqrt(T_i T_d) with
T_i = kp / ki, T_d = kd / kp, or T_i when kd = 0, or 1 s when kp = 0). The law stays a
continuous function of the state (clip is continuous), which the implicit integrators need.

States (in this order, only those present): I [unit of y times s] if ki != 0, w [unit of y]
with a derivative filter, a [N m or N] with an actuator lag. The output value
(``forces.NAME.force``) is tau [N m on a revolute, N on a prismatic joint].
"""

from __future__ import annotations

import math

import numpy as np

from flexsim.errors import FlexsimError
from flexsim.mbs.forces import ForceElement, _check_joint_coordinate

from .inputs import InputReader


class PID(ForceElement):
    """PID on the first coordinate of ``joint`` (module docstring).

    Parameters
    ----------
    name, joint
        Element and joint names.
    measured, measured_rate
        SignalSpecs of y and of y' (None: the derivative filter is used).
    setpoint
        Time function r(t) (``value(t)``).
    kp, ki, kd
        Gains [N m / unit of y, N m / (unit s), N m s / unit] (N for a prismatic joint).
    limit
        Output limit [N m or N], None for none.
    tracking_time, actuator_lag, derivative_filter
        T_t, T_a, T_f [s]; None: default / none / none.
    """

    kind_name = "pid"

    def __init__(self, name, joint, measured, measured_rate, setpoint, kp, ki=0.0, kd=0.0,
                 limit=None, tracking_time=None, actuator_lag=None, derivative_filter=None):
        self.name, self.joint = name, joint
        self.setpoint = setpoint
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.limit = None if limit is None else float(limit)
        self.Ta = actuator_lag
        self.Tf = derivative_filter if self.kd else None
        if self.kd and self.Tf is None and measured_rate is None:
            raise FlexsimError(f"pid {name!r}: the measured signal {measured.text!r} has no rate "
                               "signal; give derivative_filter [s] (or kd = 0)")
        signals = [measured] + ([measured_rate] if self.kd and self.Tf is None else [])
        self.reader = InputReader(signals)
        self.input_joints = self.reader.joints
        self.uses_lambda = self.reader.uses_lambda
        if tracking_time is None:
            if self.kp > 0.0 and self.ki:
                Ti = self.kp / self.ki
                tracking_time = math.sqrt(Ti * self.kd / self.kp) if self.kd else Ti
            else:
                tracking_time = 1.0
        self.Tt = float(tracking_time)
        names = (["integral"] if self.ki else []) + (["filter"] if self.Tf else []) \
            + (["lag"] if self.Ta else [])
        self.state_names = tuple(names)
        self.n_states = len(names)
        self._ix = {k: i for i, k in enumerate(names)}
        self._y0 = 0.0

    def resolve(self, system):
        _check_joint_coordinate(self, system)
        self.reader.resolve(system)

    def initial_states(self, ev=None):
        z = np.zeros(self.n_states)
        if "filter" in self._ix and ev is not None:
            z[self._ix["filter"]] = self.reader.values(ev)[0]
        return z

    def _law(self, ev, z):
        """``(tau, z')`` at the state of ``ev`` with own states ``z``."""
        vals = self.reader.values(ev)
        y = vals[0]
        e = float(self.setpoint.value(ev.t)) - y
        ix = self._ix
        zd = np.zeros(self.n_states)
        uc = self.kp * e
        if "integral" in ix:
            uc += self.ki * z[ix["integral"]]
        if self.kd:
            if "filter" in ix:
                w = z[ix["filter"]]
                rate = (y - w) / self.Tf
                zd[ix["filter"]] = rate
            else:
                rate = vals[1]
            uc -= self.kd * rate
        us = uc if self.limit is None else min(max(uc, -self.limit), self.limit)
        if "integral" in ix:
            zd[ix["integral"]] = e + (us - uc) / (self.ki * self.Tt)
        if "lag" in ix:
            a = z[ix["lag"]]
            zd[ix["lag"]] = (us - a) / self.Ta
            return a, zd
        return us, zd

    def state_rates(self, ev, z):
        return self._law(ev, z)[1]

    def apply(self, ev):
        z = ev.s.element_states.of(ev, self) if self.n_states else np.zeros(0)
        tau, _ = self._law(ev, z)
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])
