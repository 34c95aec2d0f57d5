"""Integrators on the index-1 form (ODE in positions and velocities).

State ``y = [x (3 nb), p (4 nb quaternions, scalar first), q (nq), u (nv)]`` with
``x' = v``, ``p' = 1/2 p * (0, w)``, ``q' = q'``; the accelerations and multipliers
come from ``[[M, B^T], [B, 0]] [u'; lam] = [f; -(quad + Phi_tt) - stab]``. The
quaternion is normalized wherever it is read, so its norm never matters.

Stabilization (option ``stabilization``):

- ``"projection"`` (rk45 default): after every accepted step the positions are
  projected on ``Phi = 0`` (minimum-norm Newton) and the velocities on
  ``B u + Phi_t = 0``;
- ``"baumgarte"`` (radau/bdf default): ``stab = 2 w_b (B u + Phi_t) + w_b^2 Phi`` with
  ``w_b`` = option ``baumgarte`` [1/s] (default 20), a critically damped drift;
- ``"none"``: the drift grows freely (for demonstrations).

Friction that needs the normal force starts from the multipliers of the last accepted
state and takes fixed-point passes to convergence (``base.LAMBDA_RTOL``) in every
right-hand side evaluation, which keeps the right side a function of the state (the
finite-difference Jacobians of scipy's methods need that, and a fixed number of passes
left an error no tolerance controls).

Event location (option ``events``, default on; not with rk45's ``fixed_step``): after every
accepted step the switching functions of the force elements
(:meth:`flexsim.mbs.system.System.switching`) are compared with the step start. On a sign
change the switch time is the earliest root (Brent) of the switching functions along the
step's interpolant: a cubic Hermite from the end values and derivatives for rk45, scipy's
dense output for radau/bdf. rk45 then rejects the step and retakes it to ``EVENT_REL`` x
(the step that found it) / 2 past the root (a step of the old law only, ending on the new
law's side), as often as the located root lies farther than ``EVENT_REL`` x that step before
the step end (at most ``EVENT_MAX_TRIES``). radau/bdf: scipy's step across the switch is
dropped and the stretch from its start to the root is integrated again by a solver that
ends there (the dense output of a step across a kink is off at the switch by about the
jump of a derivative times a power of the step; relative rebound speed error of
tests/flexsim/solvers/test_events_index1.py at tolerance 1e-6 when restarting from it
3.0e-7, this way 7.5e-8); the samples up to the switch come from that solver, and a new
solver starts at the switch. Either way the step-size (and order) history is dropped and
the first step after the switch is at most ``settings.step`` (radau/bdf: and at most the
step that found the switch).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from flexsim.errors import SimulationError

from .base import Integrator, accelerations_fixed_point, register
from ..control.states import JUMP_TOL, held_input_jump
from ..mbs.kinematics import Config
from ..mbs.rotation import quaternion_rates

log = logging.getLogger(__name__)


#: the switch is located when the step across it ends at most this fraction of the step
#: that found it past the root (rk45; brentq tolerance: a tenth of that)
EVENT_REL = 1e-3
#: retaken steps per switch (rk45); the step after them is accepted as it is
EVENT_MAX_TRIES = 6


def _first_root(g_of_t, t0: float, t1: float, g0: np.ndarray, g1: np.ndarray,
                xtol: float) -> float:
    """Earliest time in ``[t0, t1]`` where a switching function that changes sign between
    ``g0`` (at ``t0``) and ``g1`` (at ``t1``) crosses zero along the interpolant
    ``g_of_t(t) -> g``; returned on the far side (the sign of ``g1``) of its bracket."""
    from scipy.optimize import brentq

    best = t1
    for i in np.flatnonzero(g0 * g1 < 0.0):
        lo, hi = t0, best
        g_hi = g_of_t(hi)[i] if hi < t1 else g1[i]
        if g0[i] * g_hi >= 0.0:
            continue  # this one crosses only after an earlier root found already
        r = brentq(lambda tt: g_of_t(tt)[i], lo, hi, xtol=xtol)
        # brentq's root lies within xtol of the zero: step to the far side of it
        best = min(best, min(r + xtol, hi))
    return float(best)


def _hermite(t0, y0, f0, t1, y1, f1):
    """Cubic Hermite interpolant of a step ``(t0, y0, y0') -> (t1, y1, y1')``."""
    h = t1 - t0

    def y(t):
        s = (t - t0) / h
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * f0
                + (3 * s2 - 2 * s3) * y1 + (s3 - s2) * h * f1)

    return y


_rotations = None  # flexsim.solvers.index1_kernel.rotations, once imported


def quat_to_matrix(p: np.ndarray) -> np.ndarray:
    """Rotation matrices (nb, 3, 3) of quaternions (nb, 4) [w, x, y, z] (normalized here);
    one compiled call (:func:`.index1_kernel.rotations`), the arithmetic of
    :func:`quat_to_matrix_numpy` (bit for bit)."""
    global _rotations
    if _rotations is None:  # numba loads the kernel on first use (an import here cost ~1 us a call)
        from .index1_kernel import rotations as _rotations
    p = np.ascontiguousarray(p, dtype=float)
    R = np.empty((p.shape[0], 3, 3))
    _rotations(p, R)
    return R


def quat_to_matrix_numpy(p: np.ndarray) -> np.ndarray:
    """NumPy reference of :func:`quat_to_matrix` (any leading shape)."""
    p = p / np.linalg.norm(p, axis=-1, keepdims=True)
    w, x, y, z = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    R = np.empty(p.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion [w, x, y, z] of a rotation matrix (Shepperd's method; on Python floats,
    which round as NumPy's scalars do)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, dtype=float).tolist()
    tr = r00 + r11 + r22
    cand = [tr, r00, r11, r22]
    k = cand.index(max(cand))  # the first largest, as np.argmax
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        p = [0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        p = [(r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        p = [(r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        p = [(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s]
    if p[0] < 0:
        p = [-v for v in p]
    return np.array(p)


class Index1Problem:
    """The index-1 ODE of a system, with state packing and stabilization."""

    def __init__(self, system, stabilization: str, omega_b: float, counters):
        if stabilization not in ("projection", "baumgarte", "none"):
            raise SimulationError(f"stabilization must be 'projection', 'baumgarte' or 'none', "
                                  f"got {stabilization!r}")
        self.s = system
        self.stab = stabilization
        self.wb = float(omega_b)
        lay = system.layout
        nb = lay.nb
        self.nb, self.nq, self.nv = nb, lay.nq, lay.nv
        self.i_x = slice(0, 3 * nb)
        self.i_p = slice(3 * nb, 7 * nb)
        self.i_q = slice(7 * nb, 7 * nb + lay.nq)
        self.i_u = slice(7 * nb + lay.nq, 7 * nb + lay.nq + lay.nv)
        # states of force elements (controllers) at the end of y, flexsim.control.states
        self.zs = system.element_states
        self.i_z = slice(self.i_u.stop, self.i_u.stop + self.zs.n)
        self.lam = np.zeros(system.nc)
        self.passes = None  # to convergence (base.LAMBDA_RTOL)
        self.cnt = counters
        # the KKT matrix (its lower right block stays zero), quaternions for accelerations()
        self._kkt = np.zeros((lay.nv + system.nc,) * 2, order="F")
        # the compiled pieces and LAPACK's dgesv (LU with partial pivoting and solve, what
        # np.linalg.solve calls; a Fortran-ordered matrix is taken as it is), looked up once:
        # an import statement in the right side cost ~1 us a call
        from scipy.linalg.lapack import dgesv

        from .index1_kernel import index1_rates, kkt_system

        self._kernels = (kkt_system, dgesv, index1_rates)
        self._p0 = np.zeros((nb, 4))

    def atol(self, weights, tol: float) -> np.ndarray:
        """Absolute tolerances of ``y``: the bodies' (``weights.index1_atol``) and, for the
        force elements' states at its end, ``tol`` (their weights are ``tol (1 + |z|)``,
        as in gen-alpha: flexsim.control.states)."""
        return np.concatenate([weights.index1_atol(self.nb, self.s.layout), np.full(self.zs.n, tol)])

    def pack(self, c: Config, u: np.ndarray) -> np.ndarray:
        p = np.array([matrix_to_quat(R) for R in c.R]).ravel()
        return np.concatenate([c.x.ravel(), p, c.q, u, self.zs.z])

    def unpack(self, y: np.ndarray):
        nb = self.nb
        if self.zs.n:
            self.zs.z = y[self.i_z].copy()  # every evaluation of this state reads these
        c = Config(y[self.i_x].reshape(nb, 3).copy(), quat_to_matrix(y[self.i_p].reshape(nb, 4)),
                   y[self.i_q].copy())
        return c, y[self.i_u].copy()

    def accelerations(self, t, c, u):
        """``(u', lam)``; a pure function of ``(t, c, u)`` and ``self.lam`` (the multipliers
        of the last accepted state): force elements that need the multipliers (friction)
        start from those and take fixed-point passes to convergence, so that repeated and
        finite-difference evaluations within a step see the same function."""
        if not self.s.uses_lambda:
            out, lam = self._direct(t, c, u, self._p0)
            return out[self.i_u], lam
        s = self.s
        phi, B, phit, rhs = s.constraints(t, c, u)
        if self.stab == "baumgarte" and phi.size:
            rhs = rhs - 2.0 * self.wb * (B @ u + phit) - self.wb ** 2 * phi
        ud, lam, _ = accelerations_fixed_point(s, t, c, u, B, rhs, self.lam, self.passes)
        self.cnt.function_evaluations += 1
        return ud, lam

    def _direct(self, t, c, u, p):
        """``(y' without the element states, lam)`` at ``(t, c, u)`` with the quaternions
        ``p`` (nb, 4), for systems whose forces do not read the multipliers: one evaluation
        of the system (constraint rows, mass matrix, forces), the KKT system filled into kept
        arrays by one compiled call, LAPACK's ``dgesv`` on it, and one compiled call for the
        coordinate rates (:mod:`.index1_kernel`). The operations of
        :func:`.base.accelerations_fixed_point`'s single solve on the same numbers."""
        kkt_system, dgesv, index1_rates = self._kernels
        s = self.s
        ev = s.evaluate(t, c, u, self.lam)
        phi, B, phit, rhs = ev.constraints()
        M, f = ev.mass_matrix_and_body_forces()
        if s.forces:
            ev.apply_forces()  # adds to f (ev.f)
        n = len(f) + len(phi)
        if self._kkt.shape[0] != n:  # rows dropped or restored since the last call
            self._kkt = np.zeros((n, n), order="F")
        A, b = self._kkt, np.empty(n)
        wb = self.wb if self.stab == "baumgarte" and phi.size else 0.0
        kkt_system(M, np.ascontiguousarray(B), f, rhs, phi, phit, u, wb, A.T, b)
        _, _, sol, info = dgesv(A, b, overwrite_a=1, overwrite_b=1)
        if info != 0:
            raise SimulationError("singular mass/constraint matrix (locked or singular mechanism)",
                                  t)
        out = np.empty(self.i_u.stop)
        lam = np.empty(len(phi))
        self.cnt.function_evaluations += 1
        if not index1_rates(sol, u, p, s.layout.ix_x, s.layout.ix_th, s.layout.ix_q, out, lam):
            raise SimulationError("non-finite accelerations (singular mechanism?)", t)
        return out, lam

    def jacobian(self, t, y, eps=1e-7):
        """Forward-difference Jacobian of :meth:`rhs` with the multipliers frozen at the
        accepted state's (one pass instead of the converged fixed point: the coupling dF/dlam of
        friction, of relative size mu, is left out, which only slows Newton down a little)."""
        saved = self.passes
        self.passes = 1
        try:
            f0 = self.rhs(t, y)
            n = len(y)
            J = np.empty((n, n))
            for i in range(n):
                yy = y.copy()
                h = eps * max(1.0, abs(y[i]))
                yy[i] += h
                J[:, i] = (self.rhs(t, yy) - f0) / h
        finally:
            self.passes = saved
        return J

    def accept(self, t, y):
        """Multipliers of an accepted state: the start of the next step's friction passes."""
        if self.s.uses_lambda:
            c, u = self.unpack(y)
            self.lam = self.accelerations(t, c, u)[1]

    def rhs(self, t, y):
        # views of y (nothing below keeps or changes the state), not unpack's copies
        y = np.ascontiguousarray(y, dtype=float)
        nb = self.nb
        if self.zs.n:
            self.zs.z = y[self.i_z].copy()
        p = y[self.i_p].reshape(nb, 4)
        c = Config(y[self.i_x].reshape(nb, 3), quat_to_matrix(p), y[self.i_q])
        u = y[self.i_u]
        if not self.s.uses_lambda:
            out, _ = self._direct(t, c, u, p)
            if self.zs.n:
                return np.concatenate([out, self.zs.rates(self.s.evaluate(t, c, u))])
            return out
        ud, _ = self.accelerations(t, c, u)
        lay = self.s.layout
        pd = quaternion_rates(p, u[lay.ix_th].reshape(self.nb, 3))
        zd = self.zs.rates(self.s.evaluate(t, c, u)) if self.zs.n else self.zs.z
        return np.concatenate([u[lay.ix_x], pd.ravel(), u[lay.ix_q], ud, zd])

    def project(self, t, y, tol=1e-12, maxit=10):
        """Positions onto Phi = 0, velocities onto B u + Phi_t = 0 (minimum-norm; the rows of
        the last position check are reused for the velocities when the positions did not move)."""
        c, u = self.unpack(y)
        s = self.s
        rows = None
        for _ in range(maxit):
            rows = s.constraints(t, c)
            phi, B = rows[0], rows[1]
            if not phi.size or np.abs(phi).max() < tol:
                break
            c = c.retract(-np.linalg.lstsq(B, phi, rcond=None)[0], s.layout)
            rows = None  # c moved: the rows are those of the previous c
        phi, B, phit, _ = rows if rows is not None else s.constraints(t, c)
        if phi.size:
            u = u - np.linalg.lstsq(B, B @ u + phit, rcond=None)[0]
        return self.pack(c, u)


# Dormand-Prince 5(4) tableau
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1])
_A = [[], [1 / 5], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
      [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
      [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
      [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]]
_B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


@register("rk45-index1")
class RK45Index1(Integrator):
    """Dormand-Prince 5(4) with step control on the index-1 form (options:
    ``stabilization`` = "projection" | "baumgarte" | "none", ``baumgarte`` [1/s],
    ``fixed_step`` = True: no error control, steps of ``settings.step``, for order tests;
    ``events`` = True: switches of nonsmooth force laws located, module docstring)."""

    adaptive = True
    OPTIONS = {"stabilization": ("projection", "baumgarte", "none"), "baumgarte": "number",
               "fixed_step": "bool", "events": "bool"}

    def run(self, t0, c0, u0, lam0, on_sample):
        o = self.options
        prob = Index1Problem(self.system, o.get("stabilization", "projection"),
                             o.get("baumgarte", 20.0), self.counters)
        prob.lam = lam0
        tol = float(self.settings.tolerance)
        atol = prob.atol(self.error_weights(c0), tol)
        y = prob.pack(c0, u0)
        t = t0
        h = float(self.settings.step)
        h_min = 1e-12 * max(1.0, self.t_end)
        fixed = bool(o.get("fixed_step", False))
        events = bool(o.get("events", True)) and not fixed
        g = self.system.switching(t, c0, u0) if events else np.zeros(0)
        seek = None  # (time to end the retaken step at, tolerance [s], tries) after a crossing
        k1 = prob.rhs(t, y)
        for t_next in self.output_times(t0):
            while t < t_next - 1e-12 * max(1.0, t_next):
                self.check_budget(t)
                hs = min(h, t_next - t)
                if seek is not None:
                    hs = min(hs, seek[0] - t)
                K = [k1]
                for i in range(1, 7):
                    yi = y + hs * sum(a * k for a, k in zip(_A[i], K))
                    K.append(prob.rhs(t + _C[i] * hs, yi))
                y5 = y + hs * sum(b * k for b, k in zip(_B5, K) if b)
                e = hs * sum((b5 - b4) * k for b5, b4, k in zip(_B5, _B4, K))
                sc = atol + tol * np.maximum(np.abs(y), np.abs(y5))
                err = float(np.sqrt(np.mean((e / sc) ** 2)))
                if not np.isfinite(err):
                    err = 1e10
                if fixed:
                    if err >= 1e10:
                        raise SimulationError("non-finite state with the fixed step", t)
                    err = 1.0
                located = False
                if err <= 1.0 and g.size:
                    c5, u5 = prob.unpack(y5)
                    g1 = self.system.switching(t + hs, c5, u5)
                    if (g * g1 < 0.0).any():
                        tol_ev, tries = (max(EVENT_REL * hs, 1e-12 * max(1.0, t)), 0) \
                            if seek is None else seek[1:]
                        yh = _hermite(t, y, k1, t + hs, y5, K[6])
                        te = _first_root(lambda tt: self.system.switching(tt, *prob.unpack(yh(tt))),
                                         t, t + hs, g, g1, 0.1 * tol_ev)
                        if t + hs - te > tol_ev and tries < EVENT_MAX_TRIES:
                            # the step went too far past the switch: retake it to just past
                            self.counters.rejected_steps += 1
                            seek = (te + 0.5 * tol_ev, tol_ev, tries + 1)
                            continue
                        located = True
                        self.counters.events += 1
                        log.debug("switch located at t = %.9g s (step %.3e s ends %.2e s past "
                                  "it, %d tries)", te, hs, t + hs - te, tries)
                    g = np.where(g1 == 0.0, g, g1)  # a zero keeps the side it came from
                    if located or (seek is not None and t + hs >= seek[0] - 1e-15 * max(1.0, t)):
                        seek = None  # landed (or, interpolant error, just before the switch)
                if err <= 1.0:
                    t += hs
                    y = y5
                    if prob.stab == "projection":
                        y = prob.project(t, y)
                    prob.accept(t, y)
                    if prob.stab == "projection" or self.system.uses_lambda:
                        k1 = prob.rhs(t, y)
                    else:
                        k1 = K[6]
                    self.counters.steps += 1
                    c, u = prob.unpack(y)
                    self.system.accept(t, c, u)
                    fac = 5.0 if err == 0 else min(5.0, 0.9 * err ** -0.2)
                    if not fixed and (hs >= h * 0.999 or fac < 1.0):
                        h = hs * fac
                    if located:
                        # restart: the step-size history belongs to the old force law
                        h = min(h, float(self.settings.step))
                else:
                    self.counters.rejected_steps += 1
                    h = hs * max(0.2, 0.9 * err ** -0.2)
                    if h < h_min:
                        raise SimulationError(f"step size underflow (h = {h:.3e} s)", t)
            c, u = prob.unpack(y)
            _, lam = prob.accelerations(t, c, u)
            on_sample(t, c, u, lam)
            if held_input_jump(self.system, t):  # a held input jumps here: fresh first stage
                k1 = prob.rhs(t + 2.0 * JUMP_TOL * (1.0 + abs(t)), y)
        return self.counters


class _ScipyIndex1(Integrator):
    """scipy.integrate's stiff methods on the index-1 form (Baumgarte by default)."""

    adaptive = True
    method = "Radau"
    OPTIONS = {"stabilization": ("baumgarte", "none"), "baumgarte": "number",
               "jacobian": ("frozen-lambda", "scipy"), "events": "bool"}

    def run(self, t0, c0, u0, lam0, on_sample):
        from scipy import integrate

        o = self.options
        stab = o.get("stabilization", "baumgarte")
        if stab == "projection":
            raise SimulationError(f"{self.name}: projection is not available, use 'baumgarte' or 'none'")
        prob = Index1Problem(self.system, stab, o.get("baumgarte", 20.0), self.counters)
        prob.lam = lam0
        tol = float(self.settings.tolerance)
        atol = prob.atol(self.error_weights(c0), tol)
        cls = getattr(integrate, self.method)
        jac = prob.jacobian if o.get("jacobian", "frozen-lambda") == "frozen-lambda" else None

        def start(t, y, t_bound, first_step):
            return _lean_lu(cls(prob.rhs, t, y, t_bound, rtol=tol, atol=atol,
                                first_step=min(first_step, t_bound - t), jac=jac))

        solver = start(t0, prob.pack(c0, u0), self.t_end, float(self.settings.step))
        njev = 0  # Jacobians of the solvers replaced at switches
        g = self.system.switching(t0, c0, u0) if o.get("events", True) else np.zeros(0)
        touts = self.output_times(t0)
        k = 0
        while k < len(touts):
            self.check_budget(solver.t)
            t_prev, y_prev = solver.t, solver.y.copy()
            self._step(solver)
            self.counters.jacobian_evaluations = njev + solver.njev
            te = None
            if g.size:
                g1 = self.system.switching(solver.t, *prob.unpack(solver.y))
                if (g * g1 < 0.0).any():
                    dense = solver.dense_output()
                    xtol = 0.1 * max(EVENT_REL * (solver.t - t_prev), 1e-12 * max(1.0, solver.t))
                    te = _first_root(lambda tt: self.system.switching(tt, *prob.unpack(dense(tt))),
                                     t_prev, solver.t, g, g1, xtol)
                    if self.t_end - te <= 1e-12 * max(1.0, self.t_end):
                        te = None  # at the end of the run: nothing to restart
                    else:
                        # the sides at the switch as the interpolant has them: the first
                        # switch crossed (te is past its root), any later one not yet
                        g1 = self.system.switching(te, *prob.unpack(dense(te)))
                g = np.where(g1 == 0.0, g, g1)  # a zero keeps the side it came from
            if te is not None:
                # The step's dense output straddles the switch (its state at the switch is
                # off by about (jump of a derivative) x step^order): retake the stretch up
                # to the switch with a solver that ends there, the old law all along.
                self.counters.events += 1
                log.debug("switch located at t = %.9g s (step %.3e s)", te, solver.t - t_prev)
                h_first = min(float(self.settings.step), solver.t - t_prev)
                njev += solver.njev
                solver = start(t_prev, y_prev, te, te - t_prev)
                while solver.status == "running":
                    self._step(solver)
                    k = self._samples(solver, touts, k, prob, on_sample)
                    if solver.status == "running":
                        self._accept(solver, prob)
                njev += solver.njev
                self._accept(solver, prob)
                # restart: a new solver, no step-size, order or Jacobian history
                solver = start(te, solver.y, self.t_end, h_first)
                continue
            k = self._samples(solver, touts, k, prob, on_sample)
            if solver.status == "finished":
                break
            self._accept(solver, prob)
        # scipy does not report its Newton iterations (newton_iterations stays 0).
        self.counters.jacobian_evaluations = njev + solver.njev
        return self.counters

    def _step(self, solver) -> None:
        msg = solver.step()
        if solver.status == "failed":
            raise SimulationError(f"{self.method} failed: {msg}", solver.t)
        self.counters.steps += 1

    def _accept(self, solver, prob) -> None:
        c, u = prob.unpack(solver.y)
        self.system.accept(solver.t, c, u)
        prob.accept(solver.t, solver.y)

    def _samples(self, solver, touts, k, prob, on_sample) -> int:
        """Samples at the output times up to the solver's last step end (from its dense
        output); returns the index of the next output time."""
        dense = None
        while k < len(touts) and touts[k] <= solver.t + 1e-12 * max(1.0, solver.t):
            dense = dense or solver.dense_output()
            tk = float(touts[k])
            y = solver.y if abs(tk - solver.t) < 1e-14 else dense(tk)
            c, u = prob.unpack(y)
            self.system.accept(tk, c, u)
            _, lam = prob.accelerations(tk, c, u)
            on_sample(tk, c, u, lam)
            k += 1
        return k


def _lean_lu(solver):
    """``solver`` with its dense LU factorization and solves done by LAPACK's ``getrf`` /
    ``getrs`` directly: scipy's Radau and BDF keep them as the instance's ``lu`` and
    ``solve_lu``, through ``lu_factor`` / ``lu_solve``, whose argument checks cost 12-15 us
    a call against 1.5-3 us of LAPACK for a 15 x 15 matrix (~4000 solves in a run of the
    pendulum benchmark: 8 % of its CPU). A matrix that is not finite goes to scipy's own
    factorization (its error message). If a scipy release keeps these elsewhere, the
    solver is returned as it is."""
    from scipy.linalg.lapack import get_lapack_funcs

    own_lu, own_solve = getattr(solver, "lu", None), getattr(solver, "solve_lu", None)
    if not (callable(own_lu) and callable(own_solve) and hasattr(solver, "nlu")):
        return solver

    def lu(A):
        if not np.isfinite(A.sum()):
            return own_lu(A)
        getrf, = get_lapack_funcs(("getrf",), (A,))
        factors, piv, info = getrf(A, overwrite_a=1)
        solver.nlu += 1
        return "lapack", factors, piv  # a singular factor (info > 0) gives inf: Newton fails

    def solve_lu(LU, b):
        if LU[0] != "lapack":
            return own_solve(LU, b)
        getrs, = get_lapack_funcs(("getrs",), (LU[1],))
        x, _ = getrs(LU[1], LU[2], b, overwrite_b=1)
        return x

    solver.lu, solver.solve_lu = lu, solve_lu
    return solver


@register("radau-index1")
class RadauIndex1(_ScipyIndex1):
    """Radau IIA (order 5) from scipy on the index-1 form."""

    method = "Radau"


@register("bdf-index1")
class BDFIndex1(_ScipyIndex1):
    """Variable-order BDF (1-5) from scipy on the index-1 form."""

    method = "BDF"
