"""Force elements. Each adds generalized forces to the system's force vector.

An element's ``apply(ev)`` reads frame kinematics and joint coordinates from the
evaluation context ``ev`` (:class:`flexsim.mbs.system.Evaluation`), adds its
generalized forces with ``ev.add_point_force``, ``ev.add_torque`` or
``ev.add_joint_force`` and returns its output value (a 1-D array, the
``/forces/<name>/value`` row of the results).

Sign conventions: a joint force element returns the generalized force it applies
to the joint coordinate (N for a prismatic joint, N m for a revolute one).

Switching functions (event location)
------------------------------------
An element whose law is nonsmooth in the state (a stop that engages) returns from
``switching(ev)`` a 1-D array of continuous functions of the state whose sign changes
mark the switches (contact onset and release); the adaptive gen-alpha integrator
locates their zeros in time (see docs/theory-simulator.md). Smooth elements return an
empty array (the default). ``switching`` must not add forces and needs only
positions and velocities (no multipliers, no Jacobians).

Friction (Coulomb, regularized)
-------------------------------
``F = -F_c * tanh(v / v_reg)`` with ``F_c = mu * N (* radius) + F0``: smooth,
so Newton and the error control see a steep but continuous law (at |v| = 3 v_reg
the force is 99.5 % of F_c). ``N`` is the magnitude of the joint's reaction
force perpendicular to the axis, taken from the current Lagrange multipliers
(implicit in gen-alpha; from the last evaluated multipliers in the index-1 form).
"""

from __future__ import annotations

import abc

import numpy as np

from flexsim.errors import FlexsimError


_NO_SWITCHING = np.zeros(0)


class ForceElement(abc.ABC):
    """Abstract base: ``name`` and ``apply(ev) -> value array`` (each force law implements it)."""

    name: str = ""
    uses_lambda = False

    def resolve(self, system) -> None:  # pragma: no cover - trivial default
        """Look up bodies, frames and joints by name (called by the System)."""

    @abc.abstractmethod
    def apply(self, ev) -> np.ndarray:
        """The element's value array at the state of ``ev`` (and its generalized forces added to ``ev``)."""

    def switching(self, ev) -> np.ndarray:
        """Switching functions at the state of ``ev`` (see the module docstring); none here."""
        return _NO_SWITCHING


class SpringDamper(ForceElement):
    """Translational spring-damper between two frames.

    Force ``k (d - L0) + c d'`` [N] along the line frame1 -> frame2 (positive =
    tension, pulling the frames together). With ``length = 0`` the spring is
    isotropic: force vector ``k (p2 - p1) + c (p2' - p1')`` (no direction needed
    at zero distance). Output: the axial force [N] (the norm for L0 = 0).
    """

    def __init__(self, name, body1, frame1, body2, frame2, stiffness=0.0, damping=0.0, length=0.0):
        self.name = name
        self.refs = ((body1, frame1), (body2, frame2))
        self.k, self.c, self.L0 = float(stiffness), float(damping), float(length)

    def apply(self, ev):
        k1, k2 = ev.frame(self.refs[0]), ev.frame(self.refs[1])
        d = k2.p - k1.p
        dd = k2.pd - k1.pd
        if self.L0 == 0.0:
            F = self.k * d + self.c * dd
            val = float(np.linalg.norm(F))
        else:
            L = float(np.linalg.norm(d))
            if L < 1e-12:
                raise FlexsimError(f"spring_damper {self.name!r}: the two frames coincide; "
                                   "the force direction is undefined (use length = 0)")
            e = d / L
            val = self.k * (L - self.L0) + self.c * float(e @ dd)
            F = val * e
        ev.add_point_force(k1, F)
        ev.add_point_force(k2, -F)
        return np.array([val])


def _check_joint_coordinate(element, system) -> None:
    """Joint force elements act on the first coordinate of a revolute, prismatic or
    cylindrical joint (the coordinates with an exact Jacobian)."""
    j = system.joint(element.joint)
    if j.type not in ("revolute", "prismatic", "cylindrical"):
        raise FlexsimError(f"{element.kind_name} {element.name!r}: joint {element.joint!r} is "
                           f"{j.type}; expected a revolute, prismatic or cylindrical joint")


class JointSpringDamper(ForceElement):
    """Spring-damper on the first coordinate of a joint: ``-(k (x - x0) + c x')``."""

    kind_name = "joint_spring_damper"

    def resolve(self, system):
        _check_joint_coordinate(self, system)

    def __init__(self, name, joint, stiffness=0.0, damping=0.0, offset=0.0):
        self.name, self.joint = name, joint
        self.k, self.c, self.x0 = float(stiffness), float(damping), float(offset)

    def apply(self, ev):
        x, xd = ev.joint_coordinate(self.joint)
        tau = -(self.k * (x - self.x0) + self.c * xd)
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])


class JointForce(ForceElement):
    """Generalized force on the first coordinate of ``joint`` as a function of the first
    coordinate ``x`` of joint ``argument`` (e.g. a gas force over the crank angle):
    ``function(x mod period)`` [N or N m]; ``function`` has ``value(x)`` (a TimeFunction
    whose time axis is read as x)."""

    kind_name = "joint_force"

    def __init__(self, name, joint, argument, function, period=None):
        if period is not None and not period > 0:
            raise FlexsimError(f"joint_force {name!r}: period must be positive, got {period!r}")
        self.name, self.joint, self.argument = name, joint, argument
        self.fun, self.period = function, period

    def resolve(self, system):
        _check_joint_coordinate(self, system)
        j = system.joint(self.argument)
        if j.type not in ("revolute", "prismatic", "cylindrical"):
            raise FlexsimError(f"joint_force {self.name!r}: argument joint {self.argument!r} is "
                               f"{j.type}; expected a revolute, prismatic or cylindrical joint")

    def apply(self, ev):
        x, _ = ev.joint_coordinate(self.argument)
        if self.period is not None:
            x = x % self.period
        tau = float(self.fun.value(x)) if hasattr(self.fun, "value") else float(self.fun(x))
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])


class BumpStop(ForceElement):
    """One-sided stop on a joint coordinate outside ``[lower, upper]``.

    With penetration ``p`` (``lower - x`` or ``x - upper``, if positive) the
    restoring force is ``k p**e + c p'``, applied only while positive (a stop
    pushes, never pulls). Switching functions, one per finite bound, positive exactly
    while that side pushes: without damping the penetration ``p`` [m or rad]; with
    damping ``min(p k / c, (k sgn(p) |p|^e + c p') / c)`` [m/s or rad/s], which also
    changes sign where the force law reaches zero inside the contact (a damped stop is
    left before the gap opens).
    """

    kind_name = "bump_stop"

    def resolve(self, system):
        _check_joint_coordinate(self, system)

    def __init__(self, name, joint, lower=-np.inf, upper=np.inf, stiffness=0.0, damping=0.0,
                 exponent=1.0):
        if not lower < upper:
            raise FlexsimError(f"bump_stop {name!r}: lower must be below upper")
        self.name, self.joint = name, joint
        self.lo, self.hi = float(lower), float(upper)
        self.k, self.c, self.e = float(stiffness), float(damping), float(exponent)
        self._finite = np.isfinite([self.lo, self.hi])

    def apply(self, ev):
        x, xd = ev.joint_coordinate(self.joint)
        tau = 0.0
        if x < self.lo:
            p = self.lo - x
            tau = max(self.k * p ** self.e - self.c * xd, 0.0)
        elif x > self.hi:
            p = x - self.hi
            tau = -max(self.k * p ** self.e + self.c * xd, 0.0)
        if tau:
            ev.add_joint_force(self.joint, tau)
        return np.array([tau])

    def switching(self, ev) -> np.ndarray:
        x, xd = ev.joint_coordinate(self.joint)
        xd = 0.0 if xd is None else xd
        p = np.array([self.lo - x, x - self.hi])[self._finite]
        if not self.c:
            return p  # the law switches where the gap closes or opens
        pd = np.array([-xd, xd])[self._finite]
        # The unclamped law k sgn(p)|p|^e + c p' (continued to p < 0) reaches zero inside the
        # contact first when the stop is left ("never pulls"); the minimum with p / tau,
        # tau = c / k, is continuous, positive exactly while the stop pushes, negative
        # everywhere outside it (no sign changes there) and linear at the crossing of
        # whichever branch switches (the gap at onset, the force law at the release).
        tau = self.c / self.k if self.k else 1.0
        law = (self.k * np.sign(p) * np.abs(p) ** self.e + self.c * pd) / self.c
        return np.minimum(p / tau, law)


class Friction(ForceElement):
    """Regularized Coulomb friction in a revolute or prismatic joint (see module doc)."""

    uses_lambda = True

    def __init__(self, name, joint, coefficient=0.0, force=0.0, v_reg=1e-3, radius=None):
        if v_reg <= 0:
            raise FlexsimError(f"friction {name!r}: v_reg must be positive")
        self.name, self.joint = name, joint
        self.mu, self.F0, self.v_reg = float(coefficient), float(force), float(v_reg)
        self.radius = radius

    def resolve(self, system):
        j = system.joint(self.joint)
        if j.type not in ("revolute", "prismatic"):
            raise FlexsimError(f"friction {self.name!r}: joint {self.joint!r} is {j.type}; "
                               "friction needs a revolute or prismatic joint")
        if j.type == "revolute" and self.mu and self.radius is None:
            raise FlexsimError(f"friction {self.name!r}: a revolute joint with a coefficient "
                               "needs a radius [m]")

    def apply(self, ev):
        _, xd = ev.joint_coordinate(self.joint)
        Fc = self.F0
        if self.mu:
            Fc += self.mu * ev.normal_force(self.joint) * (self.radius or 1.0)
        tau = -Fc * np.tanh(xd / self.v_reg)
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])


class Load(ForceElement):
    """Force [N] or torque [N m] ``function(t) * direction`` at a frame.

    ``resolved_in = "world"``: fixed direction in world axes; ``"body"``: the
    direction is fixed in the frame's axes and follows it. At a SID node the
    force enters the modal equations through ``Phi(q)^T f`` (with phi.m1: the
    geometric stiffening of paper eq. 12) and a torque through ``Psi^T t``.
    """

    def __init__(self, name, kind, body, frame, direction, function, resolved_in="world"):
        if kind not in ("force", "torque"):
            raise FlexsimError(f"load {name!r}: kind must be 'force' or 'torque'")
        if resolved_in not in ("world", "body"):
            raise FlexsimError(f"load {name!r}: resolved_in must be 'world' or 'body'")
        d = np.asarray(direction, dtype=float).reshape(3)
        self.name, self.kind, self.ref = name, kind, (body, frame)
        self.dir = d / np.linalg.norm(d)
        self.fun = function
        self.resolved_in = resolved_in

    def apply(self, ev):
        k = ev.frame(self.ref)
        val = float(self.fun.value(ev.t)) if hasattr(self.fun, "value") else float(self.fun(ev.t))
        if self.resolved_in == "world":
            vec = val * self.dir
        else:
            vec = val * k.direction(self.dir, False)[0]
        if self.kind == "force":
            ev.add_point_force(k, vec)
        else:
            ev.add_torque(k, vec)
        return vec
