"""Internal states of force elements, integrated with the mechanics.

The interface (an element with ``n_states > 0``)::

    n_states: int                          # number of first-order states z of the element
    initial_states(ev) -> (n_states,)      # z at t = 0 (ev: the initial state, or None)
    state_rates(ev, z) -> (n_states,)      # dz/dt at the state of ``ev`` with own states z

and, in ``apply(ev)``, the element reads its states with ``ev.s.element_states.of(ev, self)``.
The rates may depend on the element's signals (any function of the mechanical state) and on
its own states, not on other elements' states.

How the integrators carry them (:class:`ElementStates`):

- index-1 methods (``rk45-index1``, ``radau-index1``, ``bdf-index1``): z is appended to the
  ODE state ``y`` and ``state_rates`` to its derivative; their error norms and
  finite-difference Jacobians then cover z like any other entry (weights
  ``tol + tol |z|``: scale 1 in the unit of the state);
- generalized-alpha: z follows the trapezoidal rule ``z1 = z0 + h (z0' + z1') / 2`` (gamma = 1/2,
  :data:`GAMMA`; second order and A-stable like the mechanical part), solved for z1 whenever
  an element reads its states during a step (:meth:`ElementStates.of`; small Newton on z,
  forward differences), so every residual evaluation, the finite-difference tangent included,
  sees z1 as a function of the iterate: the coupling dz1/d(c, u) is in the iteration matrix.
  Local error estimate ``e = h (|gamma - 1/2| + 1/12) |z1' - z0'|``: the leading local error of
  the rule, ``(gamma - 1/2) h^2 z''`` with ``h z'' ~ z1' - z0'``, plus a margin ``h |dz'| / 12``
  that keeps the estimate nonzero at gamma = 1/2 (where the leading term is the trapezoidal
  ``h^3 z''' / 12``; the margin over-estimates it, the safe side). Weights ``tol (1 + |z|)``
  (scale 1 in the state's unit), folded into the method's RMS norm.
"""

from __future__ import annotations

import numpy as np

#: Newton iterations of the per-element state solve of a gen-alpha step (the PID's rules
#: are linear in z: one iteration solves them, the second confirms)
STATE_NEWTON = 4
#: weight of the step-end rate in the gen-alpha rule of the states: 1/2, the trapezoidal rule
#: (second order, A-stable, like the mechanical part of the method; the method's own gamma
#: > 1/2 would make the states first-order accurate: measured 10x the error of the PD case
#: on the rigid arm with an integral term at a fixed step of 1 ms)
GAMMA = 0.5


class ElementStates:
    """The states of all force elements of a system (``forces``: its elements, in order)."""

    def __init__(self, forces):
        self.elements = [f for f in forces if getattr(f, "n_states", 0)]
        sizes = [int(f.n_states) for f in self.elements]
        offs = np.concatenate([[0], np.cumsum(sizes)]).astype(int) if sizes else np.zeros(1, int)
        self.slices = {id(f): slice(int(offs[i]), int(offs[i + 1])) for i, f in enumerate(self.elements)}
        self.n = int(offs[-1])
        self.reset()

    def reset(self, ev=None) -> None:
        """Back to the initial states (start of a run; ``ev``: the evaluation at the consistent
        initial state, for states that start at a signal's value)."""
        parts = [np.asarray(f.initial_states(ev), dtype=float).reshape(f.n_states)
                 for f in self.elements]
        self.z = np.concatenate(parts) if parts else np.zeros(0)
        self.zd = None  # rates at the accepted state (gen-alpha)
        self._step = None  # (h, gamma, z0, zd0) while a gen-alpha step iterates
        self._trial = None

    # ------------------------------------------------------------ reading
    def of(self, ev, element) -> np.ndarray:
        """The states of ``element`` at the state of ``ev``."""
        sl = self.slices[id(element)]
        if self._step is None:
            return self.z[sl]
        cache = ev.__dict__.setdefault("_element_states", {})
        z = cache.get(id(element))
        if z is None:
            z = self._solve(ev, element, sl)
            cache[id(element)] = z
        return z

    def rates(self, ev) -> np.ndarray:
        """dz/dt of all elements at the state of ``ev`` with the current z (index-1 form)."""
        if not self.n:
            return np.zeros(0)
        out = np.empty(self.n)
        for f in self.elements:
            sl = self.slices[id(f)]
            out[sl] = f.state_rates(ev, self.z[sl])
        return out

    def _solve(self, ev, element, sl) -> np.ndarray:
        h, gamma, z0, zd0 = self._step
        base = z0[sl] + h * (1.0 - gamma) * zd0[sl]
        hg = h * gamma
        z = z0[sl] + h * zd0[sl]  # explicit predictor
        n = z.size
        for _ in range(STATE_NEWTON):
            g = np.asarray(element.state_rates(ev, z), dtype=float)
            r = z - base - hg * g
            J = np.eye(n)
            for i in range(n):
                dz = 1e-7 * max(1.0, abs(z[i]))
                zz = z.copy()
                zz[i] += dz
                J[:, i] -= hg * (np.asarray(element.state_rates(ev, zz), dtype=float) - g) / dz
            step = np.linalg.solve(J, -r)
            z = z + step
            if np.all(np.abs(step) <= 1e-12 * (1.0 + np.abs(z))):
                break
        return z

    # ------------------------------------------------------ gen-alpha steps
    def begin_step(self, system, t0, c0, u0, h, gamma=GAMMA) -> None:
        """A gen-alpha step of size ``h`` from the accepted state ``(t0, c0, u0)`` starts."""
        if not self.n:
            return
        self._step = None
        if self.zd is None:
            self.zd = self.rates(system.evaluate(t0, c0, u0))
        self._step = (float(h), float(gamma), self.z.copy(), self.zd.copy())
        self._gamma = float(gamma)

    def end_step(self, system, t1, c1, u1) -> None:
        """The step's Newton converged at ``(t1, c1, u1)``: its z1 and z1' become the trial."""
        if not self.n or self._step is None:
            return
        ev = system.evaluate(t1, c1, u1)
        z1 = np.concatenate([self.of(ev, f) for f in self.elements])
        self._step = None
        saved, self.z = self.z, z1
        try:
            zd1 = self.rates(ev)
        finally:
            self.z = saved
        self._trial = (z1, zd1)

    def abort_step(self) -> None:
        """The step failed (Newton): forget it."""
        self._step = None
        self._trial = None

    def error(self, h: float, tol: float) -> tuple[float, int]:
        """``(sum of squared weighted errors, count)`` of the trial step (gen-alpha)."""
        if not self.n or self._trial is None:
            return 0.0, 0
        z1, zd1 = self._trial
        gamma = self._gamma
        e = h * (abs(gamma - 0.5) + 1.0 / 12.0) * (zd1 - self.zd)
        w = tol * (1.0 + np.abs(z1))
        return float(np.sum((e / w) ** 2)), self.n

    def accept(self) -> None:
        """The trial step was accepted (gen-alpha)."""
        if self._trial is not None:
            self.z, self.zd = self._trial
            self._trial = None


#: a held input's jump is taken at the sample time t_k it falls on when the break lies within
#: JUMP_TOL (1 + |t|) of it; the state just after the jump is evaluated at t_k + 2 JUMP_TOL (1 + |t|)
JUMP_TOL = 1e-8


def held_input_jump(system, t: float) -> bool:
    """Whether a ``hold`` or ``input`` time function of a load or a PID setpoint jumps at the
    sample time ``t`` (an FMU input set at this communication point, a hold's break)."""
    tol = JUMP_TOL * (1.0 + abs(t))
    jumped = False
    for f in system.forces:
        for attr in ("fun", "setpoint"):
            fn = getattr(f, attr, None) if getattr(f, "kind_name", "") != "joint_force" else None
            if fn is not None and hasattr(fn, "jumps_at") and fn.jumps_at(t, tol):
                jumped = True  # (no early exit: every input's change flag is consumed)
    return jumped


def restart_after_jump(system, t, c, u, lam):
    """``(u', lam)`` just after a held input jumped at ``t`` (evaluated at ``t + 2 tol``, where
    every jumped function has its new value) and the element states' rates likewise; the
    integrator restarts from them as after a located switch."""
    from flexsim.solvers.initial import accelerations

    t_after = t + 2.0 * JUMP_TOL * (1.0 + abs(t))
    states = system.element_states
    if states.n:
        states.zd = states.rates(system.evaluate(t_after, c, u))
    return accelerations(system, t_after, c, u, lam)
