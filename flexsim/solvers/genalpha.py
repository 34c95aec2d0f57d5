"""Generalized-alpha on the Lie group R^3 x SO(3) x R^nq of every body (index-3 DAE).

Arnold & Bruls (2007) parameters from the spectral radius at infinity ``rho_inf``::

    alpha_m = (2 rho - 1)/(rho + 1),  alpha_f = rho/(rho + 1),
    gamma = 1/2 + alpha_f - alpha_m,  beta = (gamma + 1/2)^2 / 4

Step from n to n+1 (pseudo-accelerations ``a``; increments on the group)::

    c_{n+1} = c_n (+) h (u_n + h (1/2 - beta) a_n + h beta a_{n+1})
    u_{n+1} = u_n + h (1 - gamma) a_n + h gamma a_{n+1}
    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) u'_{n+1} + alpha_f u'_n
    M u'_{n+1} - f + B^T lam = 0,   Phi(t_{n+1}, c_{n+1}) = 0

Newton on the increment with the scaled iteration matrix
``[[M + C gamma'/beta' + K/beta', B^T], [B, 0]]`` (``beta' = (1-alpha_m)/((1-alpha_f) h^2 beta)``,
``gamma' = gamma/(h beta)``): M and B are evaluated fresh at every iteration, the
tangent stiffness K and damping C (forward differences of the residual) are kept
while Newton converges fast and refreshed when it does not.

Local error estimate (adaptive variant): ``e = h^2 |beta - 1/6| (u'_{n+1} - u'_n)``,
the leading displacement error of the Newmark family, measured in the weighted RMS
norm of :mod:`flexsim.solvers.weights` (the multipliers are not error-controlled; a
modal coordinate is weighed against the running peak of its body's deflection);
step factor ``0.9 e^{-1/3}`` in [0.2, 2]. The Newton corrections are measured in the
same norm. The estimate is O(h^3) only on a consistent state: a constraint residual
left at the start is closed by the first step like motion (``e`` = the residual, for
any h), so the consistent start polishes the assembly to round-off.

Option ``run_error`` (default off): the estimate is scaled to the whole run,
``e sqrt(span / h)`` (``span = t_end - t0``: the run's N = span / h local errors of
uncorrelated sign add up to ``sqrt(N) e``), step factor ``e^{-1/2.5}``. The tolerance
then bounds the error at the end of the run rather than that of one step: on the
pendulum benchmark every signal within 4e-5 of its range at tolerance 1e-6 (local
control: 1.9e-3), for 6x the steps (docs/convergence.md).

Event location (adaptive variant, option ``events``, default on): the estimate above
cannot see a force law that switches inside a step (a stop engaging or releasing), so
after a step passes the error test the switching functions of the force elements
(:meth:`flexsim.mbs.system.System.switching`) are compared with the step start. A sign
change in a step longer than twice ``tol = EVENT_REL`` x (the step that found it)
rejects the step. The zero of the linear interpolant of the switching function over
the bracket (regula falsi between accepted and rejected step ends) is then approached
with steps ending ``tol / 2`` before it (smooth, accepted), and crossed by a step of at
most ``1.5 tol``: the implicit step applies the new law over its whole length, so the
crossing step must be short, not only end near the switch. After the switch the method
restarts: accelerations recomputed with the new law, no predictor, tangent or step-size
history, step at most ``settings.step``.
"""

from __future__ import annotations

import logging

import numpy as np

from flexsim.errors import SimulationError

from .base import Integrator, register, state_finite
from .initial import residual_jacobian
from ..control.states import held_input_jump, restart_after_jump

log = logging.getLogger(__name__)


def coefficients(rho_inf: float) -> tuple[float, float, float, float]:
    """``(alpha_m, alpha_f, gamma, beta)`` for a spectral radius ``rho_inf`` in [0, 1]."""
    if not 0.0 <= rho_inf <= 1.0:
        raise SimulationError(f"rho_inf must be in [0, 1], got {rho_inf!r}")
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 + af - am
    beta = 0.25 * (gamma + 0.5) ** 2
    return am, af, gamma, beta


class _NewtonFailure(Exception):
    pass


#: The step that crosses a located switch is at most twice this fraction of the step that
#: found it (its velocity error grows with its length times the acceleration jump; see
#: docs/theory-simulator.md for what was measured).
EVENT_REL = 1e-3
#: Landing attempts per switch; the step after them is accepted as it is.
EVENT_MAX_TRIES = 6


@register("gen-alpha")
class GenAlpha(Integrator):
    """Adaptive-step generalized-alpha (options: ``rho_inf`` = 0.8, ``max_newton`` = 8,
    ``h_min``, ``h_max`` [s] (default: the output step), ``project_velocities`` = True,
    ``extrapolate`` = True (predictor), ``dense_output`` = False (samples interpolated instead
    of steps clipped to the output times; off by default, see docs/theory-simulator.md),
    ``events`` = True (switches of nonsmooth force laws located in time, module docstring),
    ``run_error`` = False (the error estimate scaled to the run, module docstring))."""

    adaptive = True
    OPTIONS = {"rho_inf": "number", "max_newton": "integer", "h_min": "number", "h_max": "number",
               "project_velocities": "bool", "extrapolate": "bool", "dense_output": "bool",
               "events": "bool", "run_error": "bool"}

    #: a nonsmooth law keeps its mode (e.g. friction's sign) of the step start over the step
    #: (docs/theory-simulator.md section 5.1): an implicit step across a jump has no solution
    freezes_switch_modes = True

    def __init__(self, system, settings):
        super().__init__(system, settings)
        o = self.options
        self.rho = float(o.get("rho_inf", 0.8))
        self.am, self.af, self.gamma, self.beta = coefficients(self.rho)
        self.max_newton = int(o.get("max_newton", 8))
        self.project = bool(o.get("project_velocities", True))
        self.extrapolate = bool(o.get("extrapolate", True))
        self._prev_acc = None
        self._vres = 0.0
        self.tol = float(settings.tolerance)
        self.h_min = float(o.get("h_min", 1e-10 * max(1.0, self.t_end)))
        # Dense output: steps may cross output times (the samples are interpolated and put
        # back on the constraints), so the output step does not limit the step size.
        self.dense = bool(o.get("dense_output", False)) and self.adaptive
        self.h_max = float(o.get("h_max", self.dt_out))
        self.events = bool(o.get("events", True)) and self.adaptive
        self.K = self.C = None
        # the Newton matrix and the velocity projection: filled by one compiled call, solved
        # by LAPACK (imported here, when a run is set up: the registry imports this module)
        from scipy.linalg.lapack import dgesv

        from .index1_kernel import kkt_system

        self._kkt_kernels = (kkt_system, dgesv)
        self.jac_fresh = False
        self.theta = 1.0  # Newton contraction rate, unknown at the start
        self._base_key = None
        self._base = None
        self._err_prev = 1.0
        self._rejected_last = False
        self._ew = None  # ErrorWeights, built at the start of the run
        self._qpeak = None  # running peak of each modal coordinate's body deflection
        self.run_error = bool(o.get("run_error", False)) and self.adaptive
        # exponent of h in the controlled error: 3 (local) or 2.5 (scaled to the run)
        self._order = 2.5 if self.run_error else 3.0
        self._span = max(self.t_end, 0.0)

    # ------------------------------------------------------------------ step
    def _weights(self, c):
        """Position weights ``rtol |y| + atol`` at ``c`` (:mod:`flexsim.solvers.weights`)."""
        if self._ew is None:
            self._ew = self.error_weights(c)
        return self._ew.position(c, self.system.layout, self._qpeak)

    def _refresh_jacobian(self, t, c, u, ud, lam):
        self.K, self.C = residual_jacobian(self.system, t, c, u, ud, lam)
        self.counters.jacobian_evaluations += 1
        self.jac_fresh = True

    def _newton(self, t1, h, c0, u0, ud0, a0, lam0):
        """One step; returns ``(c, u, ud, a, lam)`` or raises _NewtonFailure."""
        s = self.system
        lay = s.layout
        nv, nc = lay.nv, s.nc
        am, af, gamma, beta = self.am, self.af, self.gamma, self.beta
        bp = (1.0 - am) / ((1.0 - af) * h * h * beta)
        gp = gamma / (h * beta)
        # Predictor: u'_{n+1} extrapolated linearly from the last two accepted steps
        # (u'_{n+1} = u'_n at the start and after a rejection); lam likewise.
        prev = self._prev_acc
        if prev is not None and self.extrapolate:
            r = h / prev[0]
            ud = ud0 + r * (ud0 - prev[1])
            lam0 = lam0 + r * (lam0 - prev[2]) if len(prev[2]) == len(lam0) else lam0
        else:
            ud = ud0.copy()
        a = ((1.0 - af) * ud + af * ud0 - am * a0) / (1.0 - am)
        delta = h * u0 + h * h * ((0.5 - beta) * a0 + beta * a)
        u = u0 + h * ((1.0 - gamma) * a0 + gamma * a)
        lam = lam0.copy()
        iw2 = 1.0 / (nv * self._weights(c0) ** 2)
        s.element_states.begin_step(s, t1 - h, c0, u0, h)  # controller states (z)
        prev = None
        kkt_system, dgesv = self._kkt_kernels
        A = np.empty((nv + nc, nv + nc), order="F")  # every entry written by kkt_system
        rhs = np.empty(nv + nc)
        for it in range(self.max_newton):
            c = c0.retract(delta, lay)
            M, f, phi, B, phit = s.dynamics(t1, c, u, lam)
            self.counters.function_evaluations += 1
            r = M @ ud - f
            if nc:
                r += B.T @ lam
            if self.K is None:
                self._refresh_jacobian(t1, c, u, ud, lam)
                self.theta = 1.0
                self._base_key = None
            if self._base_key != h:  # the tangent terms, scaled for this step size
                self._base = (gp / bp) * self.C + self.K / bp
                self._base_key = h
            # [[M + base, B^T], [B, 0]] [dd; dlam / bp] = [-r / bp; -phi], filled by one
            # compiled call and solved by LAPACK (np.linalg.solve's checks cost more than
            # the factorization of these small matrices)
            kkt_system(M + self._base, np.ascontiguousarray(B), -r / bp, -phi, phi, phi, u, 0.0,
                       A.T, rhs)
            _, _, sol, info = dgesv(A, rhs, overwrite_a=1)
            if info != 0:
                raise _NewtonFailure("singular iteration matrix (locked or singular mechanism)")
            self.counters.newton_iterations += 1
            dd = sol[:nv]
            if not np.all(np.isfinite(sol)):
                raise _NewtonFailure("non-finite Newton correction")
            delta += dd
            ud += bp * dd
            u += gp * dd
            lam += bp * sol[nv:]
            norm = float(np.sqrt(dd * dd @ iw2))
            if prev is not None:
                self.theta = norm / prev if prev > 0.0 else 0.0
            # Stop when the remaining iteration error, theta/(1-theta) |d|, is below 1 % of
            # the tolerance; theta (the contraction rate) is carried over from earlier
            # steps and re-measured every 10th step.
            th = min(self.theta, 0.9)
            probe = prev is None and (self.counters.steps % 10 == 0)
            if (norm < 1e-3 or th / (1.0 - th) * norm < 1e-2) and not probe:
                c = c0.retract(delta, lay)
                a = ((1.0 - af) * ud + af * ud0 - am * a0) / (1.0 - am)
                if not state_finite(c, u):
                    raise _NewtonFailure("non-finite state")
                # velocity-constraint residual (B of the last iterate: accurate to the
                # Newton tolerance), used to decide whether to project
                self._vres = float(np.abs(B @ u + phit).max()) if nc else 0.0
                self._last = (M, B, phit)
                self._delta = delta
                s.element_states.end_step(s, t1, c, u)
                return c, u, ud, a, lam, it + 1
            if prev is not None and norm > 2.0 * prev and norm > 1e-3:
                self.theta = 1.0
                raise _NewtonFailure("Newton diverged")
            prev = norm
        raise _NewtonFailure(f"Newton did not converge in {self.max_newton} iterations")

    def _project_velocity(self, t, c, u):
        """Mass-orthogonal projection of u on B u + Phi_t = 0 (index-3 gen-alpha leaves an
        O(h^2) velocity drift; the positions are already consistent). M and B are those of
        the last Newton iterate, which differ from the final ones by the last (converged)
        correction only."""
        M, B, phit = self._last
        nv, nc = len(u), len(phit)
        kkt_system, dgesv = self._kkt_kernels
        A, rhs = np.empty((nv + nc, nv + nc), order="F"), np.empty(nv + nc)
        kkt_system(M, np.ascontiguousarray(B), np.zeros(nv), -(B @ u + phit), phit, phit, u, 0.0,
                   A.T, rhs)
        _, _, sol, info = dgesv(A, rhs, overwrite_a=1)
        return u if info != 0 else u + sol[:nv]

    def _error(self, h, ud0, ud1, c1):
        """Weighted error of a step of length ``h`` scaled to the run (module docstring):
        the local estimate times ``sqrt(span / h)``, or the local estimate alone when the
        option ``run_error`` is off."""
        e = h * h * abs(self.beta - 1.0 / 6.0) * (ud1 - ud0)
        if self.system.element_states.n:
            local = _with_element_states(self, h, e, c1)
        else:
            local = float(np.sqrt(np.mean((e / self._weights(c1)) ** 2))) if e.size else 0.0
        return local * np.sqrt(max(self._span / h, 1.0)) if self.run_error else local

    # ------------------------------------------------------------------- run
    def run(self, t0, c0, u0, lam0, on_sample):
        s = self.system
        from .initial import accelerations

        self._ew = self.error_weights(c0)
        self._qpeak = self._ew.modal_size(c0.q)
        self._span = max(self.t_end - t0, 0.0)
        ud0, lam0 = accelerations(s, t0, c0, u0, lam0)
        a0 = ud0.copy()
        t, c, u, ud, a, lam = t0, c0, u0, ud0, a0, lam0
        h = min(float(self.settings.step), self.h_max)
        touts = self.output_times(t0)
        k_out = 0
        last_reason = ""
        t_stop = float(touts[-1])
        g = s.switching(t, c, u) if self.events else np.zeros(0)
        self._jump_switches = any(getattr(f, "switch_jumps", False) for f in s.switching_forces)
        seek = None  # (t, g, tolerance [s], tries) at the end of a step that crossed a switch
        while k_out < len(touts):
            self.check_budget(t)
            t_next = t_stop if self.dense else touts[k_out]
            if seek is not None and (seek[0] - t <= 1e-12 * max(1.0, abs(t))
                                     or not (g * seek[1] < 0.0).any()):
                seek = None  # the trajectory no longer crosses where the rejected step did
            landing = seek is not None
            # (h: the error test and Newton may have cut the step below the landing step)
            h_want = min(_landing_step(t, g, seek), h) if landing else h
            hit = t + h_want >= t_next - 1e-12 * max(1.0, abs(t_next))
            h_try = (t_next - t) if hit else h_want
            if self.adaptive and not hit and not landing and t + 2 * h > t_next:
                h_try = 0.5 * (t_next - t)  # avoid a sliver step before the output time
            try:
                c1, u1, ud1, a1, lam1, nit = self._newton(t + h_try, h_try, c, u, ud, a, lam)
            except _NewtonFailure as exc:
                s.element_states.abort_step()
                last_reason = str(exc)
                self.counters.rejected_steps += 1
                if not self.jac_fresh:
                    self.K = None  # retry with a fresh Jacobian before cutting the step
                    continue
                h = self._reduce(h_try, 0.25, t, last_reason)
                continue
            if nit > 4 and not self.jac_fresh:
                self.K = None  # slow convergence: refresh for the next step
            err = self._error(h_try, a, a1, c1) if self.adaptive else 0.0
            if self.adaptive and err > 1.0:
                self.counters.rejected_steps += 1
                self._rejected_last = True
                h = self._reduce(h_try, max(0.2, 0.9 * err ** (-1.0 / self._order)), t,
                                 "error test failed")
                continue
            switched = False
            if g.size:
                g1 = s.switching(t + h_try, c1, u1)
                # a step ending exactly on a switch keeps the old sign: the next step sees the change
                g1 = np.where(g1 == 0.0, np.copysign(np.finfo(float).tiny, g), g1)
                seek, verdict = self._check_switch(t, h_try, g, g1, seek)
                if verdict == "reject":
                    self.counters.rejected_steps += 1  # crossed a switch too far: land on it
                    continue
                switched = verdict == "located"
                g = g1
            # accepted
            self.jac_fresh = False
            self._prev_acc = (h_try, ud, lam)
            if self.project and s.nc and self._vres > 0.1 * self.tol:
                u1 = self._project_velocity(t + h_try, c1, u1)
            if self.dense:
                k_out = self._dense_samples(touts, k_out, t, h_try, c, u, ud, lam, c1, u1, ud1,
                                            lam1, on_sample)
            t, c, u, ud, a, lam = t + h_try, c1, u1, ud1, a1, lam1
            self._qpeak = np.maximum(self._qpeak, self._ew.modal_size(c.q))
            self.counters.steps += 1
            s.element_states.accept()
            s.accept(t, c, u)
            if self.adaptive:
                # PI step-size control (Gustafsson): the estimate of index-3 gen-alpha is
                # noisy after step changes, the integral part damps the zig-zag.
                e = max(err, 1e-10)
                k = self._order
                fac = 0.9 * e ** (-0.7 / k) * (self._err_prev / e) ** (0.4 / k)
                fac = min(1.5 if self._rejected_last else 2.0, max(0.2, fac))
                if self._rejected_last:
                    fac = min(fac, 1.0)
                self._err_prev = e
                self._rejected_last = False
                h_new = h_try * fac
                if (hit or landing) and fac >= 1.0:
                    # a step clipped to an output time or a switch says nothing of h
                    h_new = max(h_new, h)
                h = min(self.h_max, h_new)
            else:
                h = self.h_max
            if switched:
                # Restart as at t0: the state lies just past the switch, so the accelerations
                # of the new force law replace the pseudo-accelerations of the old one (the
                # velocity update weighs a_n by h (1 - gamma): an acceleration jump left in
                # a_n is a first-order velocity error the displacement estimate does not
                # control). No predictor, tangent or step-size history across the switch.
                ud, lam = accelerations(s, t, c, u, lam)
                a = ud.copy()
                self._prev_acc = None
                self.K = None
                self._err_prev = 1.0
                h = min(h, float(self.settings.step))
            if hit and not self.dense:
                on_sample(t, c, u, lam)
                k_out += 1
                if held_input_jump(s, t):  # a held input (FMU, hold) jumps here: restart
                    ud, lam = restart_after_jump(s, t, c, u, lam)
                    a = ud.copy()
                    self._prev_acc = None
                    self.K = None
                    self._err_prev = 1.0
            elif self.dense and hit:
                on_sample(t, c, u, lam)  # t = the last output time
                k_out = len(touts)
        return self.counters

    def _check_switch(self, t, h, g0, g1, seek):
        """Compare the switching functions ``g0`` at the step start ``t`` with ``g1`` at
        ``t + h``. Returns the new search state and a verdict: ``"smooth"`` (no sign
        change), ``"reject"`` (a switch crossed by too long a step: land on it) or
        ``"located"`` (a short step across a switch)."""
        cross = g0 * g1 < 0.0
        if not cross.any():
            return seek, "smooth"
        th = float((g0[cross] / (g0[cross] - g1[cross])).min())
        # A law that jumps at its switch (exact Coulomb friction: ``switch_jumps``): the
        # crossing step's error (its length x the force jump) must follow the tolerance too;
        # at a step capped by the output step, EVENT_REL alone left a friction reversal's
        # velocity error at 1.7e-5 m/s over tolerances 1e-4 .. 1e-8. (Continuous laws keep
        # EVENT_REL: on the damped stop, landings of 1e-8 x h cost the rebound accuracy.)
        rel = min(EVENT_REL, self.tol) if self._jump_switches else EVENT_REL
        tol, tries = (max(rel * h, 4.0 * self.h_min), 0) if seek is None else seek[2:]
        if h > 2.0 * tol and tries < EVENT_MAX_TRIES:
            return (t + h, g1, tol, tries + 1), "reject"
        self.counters.events += 1
        log.debug("switch located at t = %.9g s (step %.3e s ends %.2e s past it, %d tries)",
                  t + th * h, h, (1.0 - th) * h, tries)
        return None, "located"

    def _dense_samples(self, touts, k, t0, h, c0, u0, ud0, lam0, c1, u1, ud1, lam1,
                       on_sample) -> int:
        """Samples at the output times inside (t0, t0 + h) (the end point is sampled by the
        caller); returns the index of the next output time."""
        t1 = t0 + h
        eps = 1e-12 * max(1.0, abs(t1))
        if k >= len(touts) or touts[k] >= t1 - eps:
            return k
        from .dense import hermite_state, project_state

        lay = self.system.layout
        while k < len(touts) and touts[k] < t1 - eps:
            tk = float(touts[k])
            sk = (tk - t0) / h
            c, u = hermite_state(c0, u0, ud0, u1, ud1, self._delta, h, sk, lay)
            if self.system.nc:
                c, u = project_state(self.system, tk, c, u)
            on_sample(tk, c, u, (1.0 - sk) * lam0 + sk * lam1)
            k += 1
        return k

    def _reduce(self, h, factor, t, reason):
        h_new = h * factor
        if h_new < self.h_min:
            raise SimulationError(f"step size underflow (h = {h_new:.3e} s): {reason}{_hint(reason)}", t)
        return h_new


@register("gen-alpha-fixed")
class GenAlphaFixed(GenAlpha):
    """Generalized-alpha with the fixed step ``settings.step`` (halved locally only when
    Newton fails, then restored)."""

    adaptive = False
    OPTIONS = {"rho_inf": "number", "max_newton": "integer", "project_velocities": "bool",
               "extrapolate": "bool"}

    def run(self, t0, c0, u0, lam0, on_sample):
        self.h_max = float(self.settings.step)
        return super().run(t0, c0, u0, lam0, on_sample)

    def _reduce(self, h, factor, t, reason):
        h_new = h * 0.5
        if h_new < self.settings.step * 2.0 ** -10:
            raise SimulationError(f"Newton failed even with the step halved 10 times: {reason}"
                                  f"{_hint(reason)}", t)
        return h_new


def _landing_step(t, g, seek) -> float:
    """Step from ``t`` (switching functions ``g``) towards the zero of the linear
    interpolant towards the end ``seek = (t_hi, g_hi, tol, tries)`` of the last step that
    crossed a switch (the earliest of the functions that change sign): to ``tol / 2``
    before it while it is farther than ``tol``, else across it by ``tol / 2``."""
    t_hi, g_hi, tol, _ = seek
    cross = g * g_hi < 0.0
    dist = float((g[cross] / (g[cross] - g_hi[cross])).min()) * (t_hi - t)
    return min(dist + (0.5 * tol if dist <= tol else -0.5 * tol), t_hi - t)


def _hint(reason: str) -> str:
    if "Newton" in reason or "singular" in reason:
        return " (the mechanism may lock up or pass a singular position)"
    return ""


def _with_element_states(integ, h, e, c1) -> float:
    """The weighted RMS error of a step with the force elements' states folded in
    (flexsim.control.states: their estimate and weights)."""
    sq, n = integ.system.element_states.error(h, integ.tol)
    total = float(np.sum((e / integ._weights(c1)) ** 2)) + sq
    return float(np.sqrt(total / max(e.size + n, 1)))
