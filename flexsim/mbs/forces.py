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

Friction (Coulomb: exact with located slip reversals, or regularized)
---------------------------------------------------------------------
``F_c = mu * N (* radius) + F0``, where ``N`` is the magnitude of the joint's reaction
force perpendicular to the axis, taken from the current Lagrange multipliers (implicit
in gen-alpha; converged fixed-point passes in the index-1 form).

- ``v_reg > 0``: ``F = -F_c * tanh(v / v_reg)``, smooth, so Newton and the error control
  see a steep but continuous law (at |v| = 3 v_reg the force is 99.5 % of F_c); a slip
  reversal is smeared over ``|v| < 3 v_reg``.
- ``v_reg = 0`` (exact Coulomb law in slip): ``F = -F_c * sign(v)``. The switching
  function is the relative velocity ``v`` [m/s or rad/s] itself, so every adaptive method
  stops its step at a reversal (``v`` through zero) and continues with the other sign;
  between reversals the law is smooth and the friction force converges at the method's
  order (tests/flexsim/mbs/test_friction_exact.py). ``Friction(..., v_reg=0)`` is a
  :class:`CoulombFriction` (only it has switching functions, so a regularized law costs
  the solvers no switching evaluations). Sticking (the joint at rest while the other
  forces on it stay below the static limit) is not modelled by this law: a joint that
  would stick has its velocity pushed back and forth across zero, every crossing a
  located switch.
"""

from __future__ import annotations

import abc

import numpy as np

from flexsim.errors import FlexsimError
from flexsim.joint_types import types_where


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
    """Joint force elements act on the first coordinate of a joint whose record says it has
    an exact Jacobian (:attr:`flexsim.joint_types.JointType.first_exact`)."""
    _check_first_exact(element.kind_name, element.name, "joint", system.joint(element.joint))


def _check_first_exact(kind_name: str, name: str, role: str, j) -> None:
    if not j.kind.first_exact:
        types = types_where(lambda t: t.first_exact)
        raise FlexsimError(f"{kind_name} {name!r}: {role} {j.name!r} is {j.type}; expected a "
                           f"{', '.join(types[:-1])} or {types[-1]} joint (a first coordinate that "
                           "is an angle or a slide)")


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
        _check_first_exact(self.kind_name, self.name, "argument joint", system.joint(self.argument))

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
    """Coulomb friction in a revolute or prismatic joint, regularized (``v_reg > 0``) or
    exact in slip with located reversals (``v_reg = 0``); see the module doc."""

    uses_lambda = True

    def __new__(cls, *args, **kwargs):
        # v_reg = 0 (5th argument or keyword) selects the exact law, the class with switching
        # functions; unpickling calls __new__ without arguments.
        v_reg = kwargs.get("v_reg", args[4] if len(args) > 4 else None)
        if cls is Friction and v_reg is not None and v_reg == 0:
            cls = CoulombFriction
        return super().__new__(cls)

    def __init__(self, name, joint, coefficient=0.0, force=0.0, v_reg=1e-3, radius=None):
        if not v_reg >= 0:
            raise FlexsimError(f"friction {name!r}: v_reg must be >= 0 (0: exact Coulomb law), got {v_reg!r}")
        self.name, self.joint = name, joint
        self.mu, self.F0, self.v_reg = float(coefficient), float(force), float(v_reg)
        self.radius = radius

    def resolve(self, system):
        j = system.joint(self.joint)
        if j.kind.friction is None:
            types = " or ".join(types_where(lambda t: t.friction is not None))
            raise FlexsimError(f"friction {self.name!r}: joint {self.joint!r} is {j.type}; "
                               f"friction needs a {types} joint")
        if j.kind.friction == "pin" and self.mu and self.radius is None:
            raise FlexsimError(f"friction {self.name!r}: a {j.type} joint with a coefficient "
                               "needs a radius [m]")

    def coulomb_force(self, ev) -> float:
        """``F_c = mu N (* radius) + F0`` [N or N m] at the state (and multipliers) of ``ev``."""
        Fc = self.F0
        if self.mu:
            Fc += self.mu * ev.normal_force(self.joint) * (self.radius or 1.0)
        return Fc

    def apply(self, ev):
        _, xd = ev.joint_coordinate(self.joint)
        tau = -self.coulomb_force(ev) * np.tanh(xd / self.v_reg)
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])


class CoulombFriction(Friction):
    """Exact Coulomb law in slip, ``F = -F_c sign(v)`` (``Friction`` with ``v_reg = 0``):
    its switching function is the relative velocity, so the adaptive methods stop their
    step at every slip reversal (module doc).

    Mode freezing (integrators whose ``freezes_switch_modes`` is set, the implicit
    gen-alpha: ``system.freeze_switch_modes``): the sign is that of the velocity at the last
    accepted state (the solvers report it, :meth:`accepted`), not at the trial state, so a
    step that crosses a reversal
    integrates the old law to its end (a smooth step, whose switching function has its
    zero where the old law's velocity has it) and an implicit step never has to solve a
    law that jumps inside it (an implicit step across the jump has no solution: gen-alpha
    on a block on a ramp located the reversal 5e-4 s late, the velocity then 1.6e-3 m/s
    off at any tolerance). The step that lands just past the reversal is accepted with the
    new sign, and the solvers restart from it with the new law. Where the sign is not
    known (at the start of a run, or at rest) the trial state's sign is used. The index-1
    methods and IDA take the trial state's sign (their steps across a reversal fail their
    error or Newton test and are cut until the root is bracketed and located; freezing
    there would hand the first stage after a switch the old law, which their call order
    evaluates before the accepted state is reported).
    """

    wants_accept = True
    #: the force jumps at the switch (gen-alpha then lands on it to the tolerance)
    switch_jumps = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._mode = 0.0            # sign of the slip velocity at the last accepted state
        self._t_accepted = -np.inf  # its time [s]

    def accepted(self, ev) -> None:
        """Freeze the sign of the slip velocity of the accepted state ``ev`` (a new run,
        whose time starts before the last accepted one, starts unfrozen)."""
        _, xd = ev.joint_coordinate(self.joint)
        if ev.t < self._t_accepted:
            self._mode = 0.0
        self._t_accepted = ev.t
        if xd:
            self._mode = float(np.sign(xd))

    def apply(self, ev):
        _, xd = ev.joint_coordinate(self.joint)
        frozen = self._mode and ev.t >= self._t_accepted and getattr(ev.s, "freeze_switch_modes", False)
        sign = self._mode if frozen else float(np.sign(xd))
        tau = -self.coulomb_force(ev) * sign
        ev.add_joint_force(self.joint, tau)
        return np.array([tau])

    def switching(self, ev) -> np.ndarray:
        """The relative velocity [m/s or rad/s] of the joint's first coordinate: a reversal is its zero."""
        _, xd = ev.joint_coordinate(self.joint)
        return np.array([0.0 if xd is None else float(xd)])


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
