"""Integrator interface and registry (in the style of scipy's ``integrate._ivp``).

Every method is a small class deriving from :class:`Integrator`, registered by name
with :func:`register`. ``Integrator(system, settings).run(t0, c0, u0, lam0, on_sample)``
integrates from a consistent state to ``settings.t_end``, calls
``on_sample(t, c, u, lam)`` at every output time and returns the counters in
:class:`Counters`. A failure raises :class:`flexsim.errors.SimulationError` with
the time and the reason; the caller (``flexsim.simulate``) turns it into a status.
"""

from __future__ import annotations

import abc
import importlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from flexsim.settings import RunSettings
from flexsim.errors import FlexsimError, SimulationError

REGISTRY: dict[str, type["Integrator"]] = {}
#: The modules that define the integrators (each registers its classes with :func:`register`
#: when imported); read on the first look-up, so that a new integrator module is one entry here
#: and this module imports none of them.
INTEGRATOR_MODULES = ("flexsim.solvers.genalpha", "flexsim.solvers.index1", "flexsim.solvers.ida",
                      "flexsim.solvers.auto")


def _registry() -> dict[str, type["Integrator"]]:
    """:data:`REGISTRY`, with every module of :data:`INTEGRATOR_MODULES` imported."""
    for module in INTEGRATOR_MODULES:
        importlib.import_module(module)  # cached after the first time
    return REGISTRY


def register(name: str):
    """Class decorator: make an integrator available under ``name``."""

    def deco(cls):
        cls.name = name
        REGISTRY[name] = cls
        return cls

    return deco


def get_integrator(name: str) -> type["Integrator"]:
    """The integrator class registered as ``name``."""
    registry = _registry()
    try:
        return registry[name]
    except KeyError:
        raise FlexsimError(f"unknown integrator {name!r}; available: {', '.join(sorted(REGISTRY))}") from None


def check_options(name: str, options) -> dict:
    """Validated copy of the integrator options ``options`` for integrator ``name``.

    Every key must be one of the integrator's ``OPTIONS`` (name -> kind: ``"number"``,
    ``"integer"``, ``"bool"`` or a tuple of allowed strings); raises FlexsimError naming
    the key and what was expected.
    """
    cls = get_integrator(name)
    out = {}
    for key, value in dict(options or {}).items():
        kind = cls.OPTIONS.get(key)
        if kind is None:
            known = ", ".join(sorted(cls.OPTIONS)) or "none"
            raise FlexsimError(f"integrator {name!r} has no option {key!r}; its options: {known}")
        if kind == "bool":
            ok = isinstance(value, bool)
            want = "true or false"
        elif kind == "integer":
            ok = isinstance(value, int) and not isinstance(value, bool) and value > 0
            want = "a positive integer"
        elif kind == "number":
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            want = "a finite number"
        else:
            ok = isinstance(value, str) and value in kind
            want = "one of " + ", ".join(repr(k) for k in kind)
        if not ok:
            raise FlexsimError(f"integrator {name!r}: option {key!r} must be {want}, got {value!r}")
        out[key] = value
    return out


def available() -> list[str]:
    """Names of the registered integrators, sorted."""
    return sorted(_registry())


#: What an integrator needs to know: the run settings (one record,
#: :class:`flexsim.settings.RunSettings`; integrators read ``t_end``, ``step``,
#: ``tolerance``, ``atol``, ``output_step``, ``max_cpu_time`` and ``options``).
SolverSettings = RunSettings


@dataclass(frozen=True, kw_only=True)
class RunCounters:
    """The counters of a run: the one declaration of these fields.

    :class:`flexsim.simulate.RunStats` extends it (frozen, with the outcome); a running
    integrator increments a :class:`Counters`, the same record made mutable.
    """

    steps: int = 0
    rejected_steps: int = 0
    newton_iterations: int = 0
    jacobian_evaluations: int = 0
    function_evaluations: int = 0
    #: switches of nonsmooth force laws located in time (adaptive gen-alpha, option ``events``)
    events: int = 0
    max_position_drift: float = 0.0
    max_velocity_drift: float = 0.0


class Counters(RunCounters):
    """:class:`RunCounters` that a running integrator updates in place (the same fields,
    mutable; ``dataclasses.asdict`` of it gives ``flexsim.simulate.RunStats``' counters)."""

    __setattr__ = object.__setattr__
    __delattr__ = object.__delattr__
    __hash__ = None  # mutable: not hashable


class Integrator(abc.ABC):
    """Base class. Subclasses implement :meth:`run`."""

    name = "base"
    #: whether the method changes its step size from an error estimate
    adaptive = False
    #: option name -> kind ("number", "integer", "bool" or a tuple of allowed strings)
    OPTIONS: dict = {}
    #: whether nonsmooth force laws keep the mode of the last accepted state inside a step
    #: (``system.freeze_switch_modes``, read by flexsim.mbs.forces.CoulombFriction)
    freezes_switch_modes = False

    def __init__(self, system, settings: SolverSettings):
        self.system = system
        system.freeze_switch_modes = self.freezes_switch_modes
        self.settings = settings
        self.counters = Counters()
        opts = dict(settings.options)
        self.options = opts
        self._budget = CpuBudget(settings.max_cpu_time)
        self.t_end = float(settings.t_end)
        if not self.t_end > 0:
            raise FlexsimError(f"t_end must be positive, got {settings.t_end!r}")
        self.dt_out = float(settings.output_step)
        if not self.dt_out > 0:
            raise FlexsimError(f"output_step must be positive, got {settings.output_step!r}")

    @abc.abstractmethod
    def run(self, t0, c0, u0, lam0, on_sample) -> Counters:
        """Integrate from the consistent state at ``t0`` to ``settings.t_end`` (module docstring)."""

    def error_weights(self, c0):
        """The run's :class:`~flexsim.solvers.weights.ErrorWeights` (``settings.tolerance``
        as rtol, ``settings.atol``), with the length scale at the start ``c0``."""
        from .weights import error_weights

        return error_weights(self.system, self.settings.tolerance, self.settings.atol, c0)

    # ------------------------------------------------------------ helpers
    def check_budget(self, t: float) -> None:
        """SimulationError once the run's CPU time exceeds ``settings.max_cpu_time``
        (read as :class:`CpuBudget` reads it)."""
        if self._budget.exceeded():
            raise SimulationError(f"CPU time budget of {self.settings.max_cpu_time:g} s exceeded", t)

    def output_times(self, t0: float) -> np.ndarray:
        n = int(math.floor((self.t_end - t0) / self.dt_out + 1e-9))
        ts = t0 + self.dt_out * np.arange(1, n + 1)
        if ts.size == 0 or self.t_end - ts[-1] > 1e-9 * max(1.0, self.t_end):
            ts = np.append(ts, self.t_end)
        return ts

    def record_drift(self, drift: tuple[float, float]) -> None:
        """Fold ``(max |Phi|, max |B u + Phi_t|)`` of a sample into the counters."""
        self.counters.max_position_drift = max(self.counters.max_position_drift, drift[0])
        self.counters.max_velocity_drift = max(self.counters.max_velocity_drift, drift[1])


#: Wall time [s] between two reads of the process CPU clock in a run's budget check: a
#: budget is overrun by at most this much per thread of the process.
BUDGET_CHECK_INTERVAL = 0.05


class CpuBudget:
    """The process CPU time [s] used since this object was made, against ``limit`` [s].

    :meth:`exceeded` reads the process CPU clock at most every :data:`BUDGET_CHECK_INTERVAL`
    seconds of wall time: the wall clock is read in user space, the process CPU clock is a
    system call that summed the process's threads in 13 us here after a first run (2 us
    before its worker threads existed), ~2 % of a gen-alpha step of the slider crank when
    read once a step; and a system call is where a loaded machine takes the CPU away.
    """

    def __init__(self, limit: float):
        self.limit = float(limit)
        self.start = time.process_time()
        self._wall = -math.inf  # wall clock [s] of the last read

    def exceeded(self) -> bool:
        now = time.perf_counter()
        if now - self._wall < BUDGET_CHECK_INTERVAL:
            return False
        self._wall = now
        return time.process_time() - self.start > self.limit


def kkt_matrix(M, B) -> np.ndarray:
    """``[[M, B^T], [B, 0]]`` (nv + m, nv + m) of the mass matrix M (nv, nv) and the
    constraint Jacobian B (m, nv)."""
    n, m = M.shape[0], B.shape[0]
    A = np.zeros((n + m, n + m))
    A[:n, :n] = M
    A[:n, n:] = B.T
    A[n:, :n] = B
    return A


def kkt_solve(M, B, f, rhs):
    """Solve ``[[M, B^T], [B, 0]] [x; lam] = [f; rhs]``; SimulationError if singular."""
    n = M.shape[0]
    try:
        sol = np.linalg.solve(kkt_matrix(M, B), np.concatenate([f, rhs]))
    except np.linalg.LinAlgError:
        raise SimulationError("singular mass/constraint matrix (locked or singular mechanism)") from None
    if not np.all(np.isfinite(sol)):
        raise SimulationError("non-finite accelerations (singular mechanism?)")
    return sol[:n], sol[n:]


def kkt_factor(M, B):
    """LU factors (LAPACK ``dgetrf``) of the KKT matrix, for :func:`kkt_back_substitute`;
    SimulationError if singular (what :func:`kkt_solve` checks)."""
    from scipy.linalg.lapack import dgetrf

    lu, piv, info = dgetrf(np.asfortranarray(kkt_matrix(M, B)), overwrite_a=1)
    if info != 0:
        raise SimulationError("singular mass/constraint matrix (locked or singular mechanism)")
    return lu, piv


def kkt_back_substitute(factors, f, rhs, n):
    """``(x, lam)`` of :func:`kkt_solve` from :func:`kkt_factor`'s factors (``n`` = nv)."""
    from scipy.linalg.lapack import dgetrs

    sol, info = dgetrs(factors[0], factors[1], np.concatenate([f, rhs]), overwrite_b=1)
    if info != 0 or not np.all(np.isfinite(sol)):
        raise SimulationError("non-finite accelerations (singular mechanism?)")
    return sol[:n], sol[n:]


#: Forces that depend on the multipliers (Coulomb friction, ``mu |N|``): fixed-point
#: passes until the multipliers change by at most this fraction of their largest value.
#: The contraction factor is about mu, so from the last accepted state's multipliers a
#: few passes do; a fixed number of passes (3, before) left ~mu^3 of the lag, an error
#: that no tolerance controls (the slider crank's friction force stalled at 1e-3).
LAMBDA_RTOL = 1e-12
#: Most passes before the fixed point is declared divergent (mu near 1 or above).
LAMBDA_MAX_PASSES = 60


def accelerations_fixed_point(system, t, c, u, B, rhs, lam, passes=None):
    """``(u', lam, passes)`` of ``[[M, B^T], [B, 0]] [u'; lam] = [f(lam); rhs]``.

    Without force elements that use the multipliers one solve; with them fixed-point
    passes from ``lam`` until converged (:data:`LAMBDA_RTOL`), or exactly ``passes``
    passes if given (a frozen-multiplier Jacobian). SimulationError if it does not
    converge in :data:`LAMBDA_MAX_PASSES`.
    """
    if not system.uses_lambda:
        M, f, _ = system.mass_force(t, c, u, lam)
        ud, lam = kkt_solve(M, B, f, rhs)
        return ud, lam, 1
    n = LAMBDA_MAX_PASSES if passes is None else int(passes)
    # The mass matrix, the body forces and the force elements that do not read the
    # multipliers are those of the state: evaluated and factorized once; a pass re-applies
    # only the multiplier-dependent elements and back-substitutes (a pass was a whole
    # evaluation and a solve: the slider crank's right side took 350 us for ~10 passes).
    ev = system.evaluate(t, c, u, lam)
    M, _ = ev.mass_matrix_and_body_forces()
    dependent = [fe for fe in system.forces if fe.uses_lambda]
    for fe in system.forces:
        if not fe.uses_lambda:
            fe.apply(ev)
    f_state = ev.f.copy()
    factors = kkt_factor(M, B)
    nv = len(f_state)
    for k in range(1, n + 1):
        ev.lam, ev.f = lam, f_state.copy()
        for fe in dependent:
            fe.apply(ev)
        ud, lam_new = kkt_back_substitute(factors, ev.f, rhs, nv)
        change = float(np.abs(lam_new - lam).max()) if lam_new.size else 0.0
        lam = lam_new
        if passes is None and change <= LAMBDA_RTOL * max(float(np.abs(lam).max()), 1e-300):
            return ud, lam, k
    if passes is None:
        raise SimulationError(f"the multiplier-dependent forces (friction) did not converge in "
                              f"{LAMBDA_MAX_PASSES} fixed-point passes (friction coefficient "
                              "near or above 1?)", t)
    return ud, lam, n


def state_finite(c, u) -> bool:
    # A sum is NaN/inf if any term is: one reduction instead of four.
    return bool(np.isfinite(c.x.sum() + c.R.sum() + c.q.sum() + u.sum()))
