"""SUNDIALS IDA (variable-order, variable-step BDF 1-5) on a stabilized index-2 form.

The integrator is the kept library's (``scikit-sundae``, which ships SUNDIALS inside its
binary wheels; docs/dependencies.md); this module only states the equations.

Formulation (Gear-Gupta-Leimkuhler stabilization of the index-1 form of
:mod:`flexsim.solvers.index1`). Differential state ``Y = [x, p, q, u]`` (positions with
unit quaternions ``p``, scalar first, and the velocities ``u``), algebraic state
``z = [mu, nu]`` (one pair per constraint)::

    Y_pos' = N(p) (u - B^T mu)          (x' = v, p' = 1/2 p * (0, w), q' = q-dot)
    u'     = a(t, Y) + B^T nu           (a, lam from [[M, B^T], [B, 0]] [a; lam] = [f; rhs])
    0      = Phi(t, Y_pos)
    0      = B u + Phi_t

On the exact solution ``mu = nu = 0``; the two extra multipliers hold the numerical solution
on the position and the velocity constraints at every step (no drift, no Baumgarte
frequency to choose). The system is an index-2 DAE: ``mu`` and ``nu`` are excluded from the
error test, which index-2 BDF requires (their error is of lower order). The wrapper does not
expose IDA's ``suppressalg`` flag, so their absolute tolerance is set to :data:`ALG_ATOL`,
which gives them a weight of ~0 in the error test and in the Newton convergence test; the
Newton test still sees them through the differential equations they enter.

Error weights: IDA's vector ``atol`` is :meth:`flexsim.solvers.weights.ErrorWeights.index1_atol`
(the per-coordinate classes of docs/model-format.md), ``rtol`` the model's tolerance.

Jacobian ``dF/dy + cj dF/dy'``: ``dF/dy' = [I, 0]``; the columns of ``z`` are analytic
(``N(p) B^T`` and ``-B^T``); the columns of ``Y`` are forward differences of the residual
(the accelerations ``a`` are the solution of the KKT system, for which no analytic
derivative exists in flexsim), with the multipliers of friction frozen at the last accepted
state (as the index-1 methods do).

Events (option ``events``, default on): the force elements' switching functions
(:meth:`flexsim.mbs.system.System.switching`) are IDA's root functions. At a root IDA stops
(the root located to its own tolerance, about ``1e-12`` s relative), the state there is
taken, the accelerations of the new force law are computed and IDA is re-initialized
(order 1, no history across the kink).

Output: IDA steps one internal step at a time (``onestep``, stop time ``t_end``); the samples
in each step come from IDA's own interpolating polynomial (``normal`` mode towards a time
already passed).
"""

from __future__ import annotations

import logging

import numpy as np

from flexsim.errors import FlexsimError, SimulationError

from ..mbs.rotation import quaternion_rates
from .base import Integrator, register
from .index1 import Index1Problem

log = logging.getLogger(__name__)

#: absolute tolerance of the stabilizing multipliers: out of the error test (module docstring)
ALG_ATOL = 1e12
#: steps of the window in which :class:`MatrixWatch` counts the iteration matrices formed
MATRIX_WATCH_STEPS = 200
#: new matrices per accepted step of a window above which the run is reported as struggling
#: (matrices of rejected attempts count too, so the ratio can exceed 1)
MATRIX_WATCH_SHARE = 0.5
#: IDA return flags (SUNDIALS ida.h)
_ROOT_RETURN = 2


def _rates(p: np.ndarray, v: np.ndarray, lay) -> np.ndarray:
    """Coordinate rates ``N(p) v`` of a velocity-space vector ``v`` (nv,) at the quaternions
    ``p`` (nb, 4): ``[v_x, 1/2 p * (0, w), v_q]``."""
    pd = quaternion_rates(p, v[lay.ix_th].reshape(p.shape[0], 3))
    return np.concatenate([v[lay.ix_x], pd.ravel(), v[lay.ix_q]])


class GGLProblem:
    """Residual and Jacobian of the stabilized index-2 form (module docstring)."""

    def __init__(self, system, counters):
        self.s = system
        self.p1 = Index1Problem(system, "none", 0.0, counters)
        self.nY = 7 * self.p1.nb + self.p1.nq + self.p1.nv
        self.nc = system.nc
        self.n = self.nY + 2 * self.nc
        self.cnt = counters

    def split(self, y):
        nY, nc = self.nY, self.nc
        return y[:nY], y[nY:nY + nc], y[nY + nc:]

    def parts(self, t, y):
        """``(-(N(p)(u - B^T mu)), -(a + B^T nu), Phi, B u + Phi_t)`` and B at state ``y``."""
        p1, lay = self.p1, self.s.layout
        Y, mu, nu = self.split(y)
        c, u = p1.unpack(Y)
        phi, B, phit, rhs = self.s.constraints(t, c, u)
        from .base import accelerations_fixed_point

        a, _, _ = accelerations_fixed_point(self.s, t, c, u, B, rhs, p1.lam, p1.passes)
        self.cnt.function_evaluations += 1
        p = Y[p1.i_p].reshape(p1.nb, 4)
        if self.nc:
            kin = _rates(p, u - B.T @ mu, lay)
            dyn = a + B.T @ nu
            return np.concatenate([kin, dyn, phi, B @ u + phit]), B
        return np.concatenate([_rates(p, u, lay), a]), B

    def residual(self, t, y, yp):
        g, _ = self.parts(t, y)
        r = -g
        r[:self.nY] += yp[:self.nY]
        r[self.nY:] = g[self.nY:]  # algebraic rows: Phi, B u + Phi_t
        return r

    def jacobian(self, t, y, cj, eps=1e-7):
        """``dF/dy + cj dF/dy'`` (module docstring)."""
        nY, nc, n = self.nY, self.nc, self.n
        sign = np.ones(n)
        sign[:nY] = -1.0  # F = yp - g on the differential rows, F = g on the algebraic ones
        saved = self.p1.passes
        self.p1.passes = 1
        try:
            g0, B = self.parts(t, y)
            J = np.empty((n, n))
            for i in range(nY):
                yy = y.copy()
                h = eps * max(1.0, abs(y[i]))
                yy[i] += h
                J[:, i] = sign * (self.parts(t, yy)[0] - g0) / h
        finally:
            self.p1.passes = saved
        if nc:
            lay = self.s.layout
            p = y[self.p1.i_p].reshape(self.p1.nb, 4)
            nPos = nY - self.p1.nv
            J[:, nY:] = 0.0
            for k in range(nc):
                J[:nPos, nY + k] = _rates(p, B[k], lay)  # d(-N(p)(u - B^T mu))/dmu_k
            J[nPos:nY, nY + nc:] = -B.T
        J[np.arange(nY), np.arange(nY)] += cj
        return J

    def state(self, c, u, ud):
        """``(y, y')`` of a consistent state ``(c, u)`` with accelerations ``ud``."""
        Y = self.p1.pack(c, u)
        z = np.zeros(2 * self.nc)
        p = Y[self.p1.i_p].reshape(self.p1.nb, 4)
        Yp = np.concatenate([_rates(p, u, self.s.layout), ud])
        return np.concatenate([Y, z]), np.concatenate([Yp, z])


class MatrixWatch:
    """Says once when IDA forms a new iteration matrix at most of its steps.

    A healthy run reuses a matrix for many steps; a new one at most steps means IDA's Newton
    iteration keeps failing with fresh matrices (docs/theory-simulator.md 5.5: the engine at
    1e-5), and the run then costs many times what it should. Counted over windows of
    ``steps`` accepted steps; :meth:`update` returns the warning text the first time a window's
    matrices per accepted step exceed ``share``, else None.
    """

    def __init__(self, steps: int | None = None, share: float | None = None):
        self.steps = int(MATRIX_WATCH_STEPS if steps is None else steps)
        self.share = float(MATRIX_WATCH_SHARE if share is None else share)
        self._start = (0, 0)  # (steps, matrices) at the window's start
        self.said = False

    def update(self, t: float, steps: int, matrices: int) -> str | None:
        s0, m0 = self._start
        if self.said or steps - s0 < self.steps:
            return None
        self._start = (steps, matrices)
        if matrices - m0 <= self.share * (steps - s0):
            return None
        self.said = True
        # matrices are also formed at attempts IDA rejected, so there can be more than steps
        return (f"integrator 'ida' at t = {t:.6g} s: {matrices - m0} new iteration matrices in the "
                f"last {steps - s0} accepted steps (its Newton iteration keeps failing); the run may "
                f"take many times its usual CPU time: radau-index1, or another tolerance, may do "
                f"better here")


@register("ida")
class IDA(Integrator):
    """SUNDIALS IDA, variable-order BDF, on the stabilized index-2 form (module docstring).
    Options: ``max_order`` = 5 (1..5), ``h_max`` [s] (default: unbounded), ``events`` = True
    (switches of nonsmooth force laws located by IDA's root finding)."""

    adaptive = True
    OPTIONS = {"max_order": "integer", "h_max": "number", "events": "bool"}

    def __init__(self, system, settings):
        super().__init__(system, settings)
        o = self.options
        self.max_order = o.get("max_order", 5)
        if not (isinstance(self.max_order, int) and 1 <= self.max_order <= 5):
            raise FlexsimError(f"integrator 'ida': option 'max_order' must be an integer in 1..5, "
                               f"got {self.max_order!r}")
        self.h_max = o.get("h_max", 0.0)
        if "h_max" in o and not (isinstance(self.h_max, (int, float)) and self.h_max > 0):
            raise FlexsimError(f"integrator 'ida': option 'h_max' must be a positive step in s, "
                               f"got {self.h_max!r}")
        self.events = bool(o.get("events", True))

    def run(self, t0, c0, u0, lam0, on_sample):
        from sksundae.ida import IDA as _Solver

        from .initial import accelerations

        s = self.system
        if s.element_states.n:
            names = ", ".join(str(getattr(f, "name", type(f).__name__)) for f in s.element_states.elements)
            raise SimulationError(f"integrator 'ida' does not integrate the states of force elements "
                                  f"({names}) yet: use gen-alpha or an index-1 method", t0)
        prob = GGLProblem(s, self.counters)
        prob.p1.lam = np.asarray(lam0, dtype=float).copy()
        nY, n = prob.nY, prob.n
        atol = np.concatenate([self.error_weights(c0).index1_atol(prob.p1.nb, s.layout),
                               np.full(2 * prob.nc, ALG_ATOL)])
        cnt = self.counters

        def resfn(t, y, yp, res):
            res[:] = prob.residual(t, y, yp)

        def jacfn(t, y, yp, res, cj, JJ):
            JJ[:, :] = prob.jacobian(t, np.array(y), cj)
            cnt.jacobian_evaluations += 1

        ng = s.switching(t0, c0, u0).size if self.events else 0
        opts = dict(rtol=float(self.settings.tolerance), atol=atol, jacfn=jacfn,
                    algebraic_idx=list(range(nY, n)) or None, max_order=self.max_order,
                    max_num_steps=10 ** 9, first_step=float(self.settings.step),
                    max_step=float(self.h_max))
        if ng:
            def eventsfn(t, y, yp, events):
                c, u = prob.p1.unpack(np.array(y[:nY]))
                events[:] = s.switching(t, c, u)

            eventsfn.terminal = [False] * ng
            opts.update(eventsfn=eventsfn, num_events=ng)
        solver = _Solver(resfn, **opts)
        ud0, lam = accelerations(s, t0, c0, u0, lam0)
        y, yp = prob.state(c0, u0, ud0)
        self._init(solver, t0, y, yp)
        t = t0
        touts = self.output_times(t0)
        k = 0
        watch = MatrixWatch()
        while k < len(touts):
            self.check_budget(t)
            res = self._call(solver.step, t, float(self.t_end), method="onestep",
                             tstop=float(self.t_end))
            t, y = float(res.t), np.array(res.y)
            cnt.steps += 1
            said = watch.update(t, cnt.steps, cnt.jacobian_evaluations)
            if said:
                log.warning("%s", said)
            c, u = prob.p1.unpack(y[:nY])
            s.accept(t, c, u)
            prob.p1.accept(t, y[:nY])
            while k < len(touts) and touts[k] <= t + 1e-12 * max(1.0, t):
                tk = float(touts[k])
                if abs(tk - t) <= 1e-12 * max(1.0, t):
                    yk, tk = y, t
                else:
                    yk = np.array(self._call(solver.step, t, tk, method="normal").y)
                ck, uk = prob.p1.unpack(yk[:nY])
                _, lamk = prob.p1.accelerations(tk, ck, uk)
                on_sample(tk, ck, uk, lamk)
                k += 1
            if res.status == _ROOT_RETURN and k < len(touts):
                # a force law switched: restart with its accelerations, no history
                cnt.events += 1
                log.debug("switch located at t = %.9g s", t)
                ud, _ = accelerations(s, t, c, u, prob.p1.lam)
                Y = y[:nY]
                p = Y[prob.p1.i_p].reshape(prob.p1.nb, 4)
                yp = np.concatenate([_rates(p, u, s.layout), ud, np.zeros(2 * prob.nc)])
                y = np.concatenate([Y, np.zeros(2 * prob.nc)])
                self._init(solver, t, y, yp)
        return cnt

    def _init(self, solver, t, y, yp):
        try:
            solver.init_step(t, y, yp)
        except SimulationError:
            raise
        except (RuntimeError, ValueError) as exc:
            raise SimulationError(f"IDA could not start: {exc}", t) from None

    @staticmethod
    def _call(step, t_now, tout, **kw):
        try:
            res = step(tout, **kw)
        except SimulationError:
            raise
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
            raise SimulationError(f"IDA failed: {exc}", t_now) from None
        if not res.success:
            raise SimulationError(f"IDA failed: {res.message}", float(res.t))
        return res
