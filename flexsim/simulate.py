"""The run loop: consistent start, integration, output records and run statistics.

``simulate(system, settings, on_output, progress=None) -> RunStats``. ``settings`` is a
:class:`flexsim.model.spec.SimulationSpec` or any object with the same attributes
(``t_end, integrator, tolerance, step, output_step, start, max_cpu_time`` and
optionally ``options``: a dict of integrator options). ``on_output(t, record)`` gets
a dict keyed by results paths (``"bodies/<name>/position"``, ``"joints/<j>/position"``,
``"forces/<f>/value"``, ``"signals/<text>"``, see ``/work/contracts.md`` section 4) at
t = 0 and at every output step. A failing run never raises: it returns a RunStats with
``status = "failed"``, the time reached and the reason; everything recorded before
stays recorded.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from flexsim.errors import FlexsimError, SimulationError

from .solvers.base import SolverSettings, get_integrator
from .solvers.initial import (assemble_positions, assemble_velocities, elastic_locking_rows,
                              static_equilibrium)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunStats:
    """Outcome and cost of a run.

    Attributes
    ----------
    status
        ``"ok"`` or ``"failed"``.
    message
        Why it failed (with the time), or a one-line summary.
    t_reached
        Last simulated time [s] with a consistent state.
    steps, rejected_steps, newton_iterations, jacobian_evaluations, function_evaluations
        Counters of the integrator.
    events
        Switches of nonsmooth force laws (stop contact onset or release) located in time by
        the integrator (adaptive gen-alpha; the steps rejected to land on them are among
        ``rejected_steps``).
    max_position_drift, max_velocity_drift
        Largest |Phi| [m or -] and |B u + Phi_t| [m/s or 1/s] over the accepted steps.
    cpu_time
        Process CPU time [s] of the run (consistent start and output records included; the
        one-time load of the compiled kernels before it is start-up, not counted).
    integrator
        Registry name of the method.
    dropped_constraints
        Redundant constraint rows left out (``joint[row]``).
    notes
        Findings of the run a user must see, e.g. the stability monitor's note that a
        body's elastic stiffness lost positive definiteness (beyond a buckling load).
    """

    status: str
    message: str
    t_reached: float
    steps: int = 0
    rejected_steps: int = 0
    newton_iterations: int = 0
    jacobian_evaluations: int = 0
    function_evaluations: int = 0
    events: int = 0
    max_position_drift: float = 0.0
    max_velocity_drift: float = 0.0
    cpu_time: float = 0.0
    integrator: str = ""
    dropped_constraints: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    def as_attrs(self) -> dict:
        """The statistics as HDF5-attribute-friendly scalars."""
        return {k: (("\n" if k == "notes" else ", ").join(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Settings:
    """Run settings for the programmatic API (same fields as ``SimulationSpec``)."""

    t_end: float = 1.0
    integrator: str = "gen-alpha"
    tolerance: float = 1e-6
    step: float = 1e-3
    output_step: float = 0.01
    start: str = "initial"
    max_cpu_time: float = math.inf
    options: dict | None = None
    atol: float | dict | None = None


def initial_state(system, t0: float = 0.0, start: str = "initial"):
    """Consistent ``(c, u, dropped_rows)`` at ``t0`` (``start = "static"``: static equilibrium)."""
    system.finalize()
    c = system.initial_config()
    c, _ = assemble_positions(system, t0, c)
    dropped = system.select_independent_rows(t0, c)
    if dropped:
        log.info("redundant constraint rows left out: %s", ", ".join(dropped))
    locking = elastic_locking_rows(system, t0, c)
    if locking:
        joints = sorted({r.split("[")[0] for r in locking})
        log.warning(
            "constraint rows %s (joints %s) are independent only through the elastic "
            "coordinates: they lock deformations of the flexible bodies (typical for a planar "
            "loop of spatial joints whose bodies have out-of-plane modes, which then cannot "
            "respond). Use joints that leave those directions free (e.g. a spherical or "
            "universal joint instead of a revolute, so that the loop has no redundant rows) or "
            "keep only the in-plane modes.", ", ".join(locking), ", ".join(joints))
    if start == "static":
        c, _, _ = static_equilibrium(system, t0, c)
        u = np.zeros(system.nv)
    elif start == "initial":
        u = system.initial_velocity()
    else:
        raise FlexsimError(f"start must be 'initial' or 'static', got {start!r}")
    u = assemble_velocities(system, t0, c, u)
    system.accept(t0, c, u, every_step=False)
    return c, u, tuple(dropped)


#: Output samples the stability monitor may skip between checks of a body far from a
#: bifurcation (its cost is then spread over this many samples).
MONITOR_MAX_SKIP = 9


class StabilityMonitor:
    """Watches the elastic tangent stiffness of the flexible bodies with second-order terms.

    At output samples (every sample near a bifurcation, every few samples far from one,
    see :meth:`_schedule`), the smallest generalized eigenvalue of
    ``(K_t, Me)`` (``K_t`` from :meth:`flexsim.mbs.System.elastic_tangent_stiffness`, an
    angular frequency squared [1/s^2]) is computed per body; the first time it is <= 0 the
    body's note is logged as a WARNING and kept in :attr:`notes`: the load has passed a
    bifurcation (buckling, divergence), where the linearized second-order model stops being valid.
    """

    def __init__(self, system):
        self.system = system
        self.bodies = [b for b, body in enumerate(system.bodies)
                       if body.nq and getattr(body, "second_order", False)
                       and (body.Ct1 is not None or body.Oe1 is not None
                            or any(f.Phi1 is not None for f in body.frames.values()))]
        self._inv_chol = {}
        for b in list(self.bodies):
            Me = self.system.bodies[b].Me
            try:
                self._inv_chol[b] = np.linalg.inv(np.linalg.cholesky(0.5 * (Me + Me.T)))
            except np.linalg.LinAlgError:
                log.warning("body %r: Me is not positive definite; no stability monitor",
                            system.bodies[b].name)
                self.bodies.remove(b)
        self._ct1 = {b: system.bodies[b].Ct1.reshape(system.bodies[b].nq, 3, -1)
                     for b in self.bodies if system.bodies[b].Ct1 is not None}
        self._last_v: tuple | None = None
        self.notes: list[str] = []
        self._done: set[int] = set()
        #: last smallest eigenvalue [1/s^2] per body index
        self.lowest: dict[int, float] = {}
        self._first: dict[int, float] = {}
        #: samples left to skip, and samples since the last check, per body index
        self._skip: dict[int, int] = {b: 0 for b in self.bodies}
        self._since: dict[int, int] = {b: 0 for b in self.bodies}
        system.monitor_bodies = tuple(self.bodies)

    def _accelerations(self, t, u) -> dict:
        """Origin accelerations [m/s^2, world] of the bodies with Ct.m1, as the backward
        difference of the sampled velocities (zero at the first sample): an O(output step)
        estimate, good enough for a sign test and free (an index-1 solve per sample would
        double the cost of the output records)."""
        if not self._ct1:
            return {}
        off = self.system.layout.off
        v = {b: np.array(u[off[b]:off[b] + 3]) for b in self._ct1}
        last, self._last_v = self._last_v, (t, v)
        if last is None or t <= last[0]:
            return {b: np.zeros(3) for b in v}
        return {b: (v[b] - last[1][b]) / (t - last[0]) for b in v}

    def check(self, t, c, u, lam) -> None:
        """Test the bodies at one output sample (after :meth:`System.record` at this state,
        whose tangent stiffness is reused, or standalone)."""
        todo = []
        for b in self.bodies:
            if b in self._done:
                continue
            self._since[b] += 1
            if self._skip[b] > 0:
                self._skip[b] -= 1
            else:
                todo.append(b)
        accel = self._accelerations(t, u)
        if not todo:
            self._plan()
            return
        t_rec, tangents = self.system.last_tangent
        if t_rec != t or any(b not in tangents for b in todo):
            tangents = self.system.elastic_tangent_stiffness(t, c, u, lam, todo)
        R = c.R
        for b in todo:
            K = tangents[b]
            if b in self._ct1:
                da = np.tensordot(self._ct1[b], R[b].T @ accel[b], axes=([1], [0]))
                K = K + 0.5 * (da + da.T)
            Li = self._inv_chol[b]
            low = float(np.linalg.eigvalsh(Li @ K @ Li.T)[0])
            self._schedule(b, low)
            self.lowest[b] = low
            if low <= 0.0:
                self._done.add(b)
                note = (f"body {self.system.bodies[b].name}: the elastic stiffness lost positive "
                        f"definiteness at t = {t:.6g} s (load beyond the bifurcation/buckling "
                        "load); the linearized second-order model is not valid beyond this time")
                log.warning(note)
                self.notes.append(note)
        self._plan()

    def _schedule(self, b: int, low: float) -> None:
        """Samples to skip before body ``b`` is checked again.

        A body far from a bifurcation (smallest eigenvalue above a quarter of its first value)
        is checked less often, as long as the eigenvalue's present rate of fall could not take
        it to that quarter within twice the skip; near it every sample is checked, so the note
        keeps the output-step resolution where it matters.
        """
        first = self._first.setdefault(b, low)
        prev, since = self.lowest.get(b), max(self._since[b], 1)
        self._since[b] = 0
        margin = low - 0.25 * first
        if first <= 0.0 or margin <= 0.0:
            self._skip[b] = 0
            return
        fall = 0.0 if prev is None else max(prev - low, 0.0) / since  # per sample
        reach = np.inf if fall == 0.0 else margin / fall
        self._skip[b] = int(min(MONITOR_MAX_SKIP, max(reach / 2.0 - 1.0, 0.0))) if prev is not None else 0

    def _plan(self) -> None:
        """Tell the system which bodies the next output record computes the tangent of."""
        self.system.monitor_bodies = tuple(b for b in self.bodies
                                           if b not in self._done and self._skip[b] == 0)


def simulate(system, settings, on_output=None, progress=None) -> RunStats:
    """Integrate ``system`` with ``settings``; see the module docstring.

    Parameters
    ----------
    system
        A :class:`flexsim.mbs.System`.
    settings
        A ``SimulationSpec`` or :class:`Settings`.
    on_output
        ``on_output(t, record)`` at every output time (t = 0 included).
    progress
        Optional ``progress(t, t_end)`` called at every output time.
    """
    try:
        system.warm_up()
    except (FlexsimError, FloatingPointError, np.linalg.LinAlgError, ValueError):
        pass  # a bad guess shows itself below, with a proper message
    # CPU time from here: numba's one-time kernel load (start-up) is not the run's cost
    cpu0 = time.process_time()
    name = getattr(settings, "integrator", "gen-alpha")
    t_end = float(settings.t_end)
    opts = dict(getattr(settings, "options", None) or {})
    ss = SolverSettings(t_end=t_end, step=float(settings.step), tolerance=float(settings.tolerance),
                        output_step=float(settings.output_step),
                        max_cpu_time=float(getattr(settings, "max_cpu_time", math.inf)), options=opts,
                        atol=getattr(settings, "atol", None))
    cls = get_integrator(name)
    state = {"t": 0.0}

    def sample(t, c, u, lam):
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(lam))):
            raise SimulationError("non-finite state", t)
        state["t"] = t
        if on_output is not None:
            on_output(t, system.record(t, c, u, lam))
            drift = system.last_drift
        else:
            drift = system.drift(t, c, u)
        if integ is not None:
            integ.record_drift(drift)
        if monitor is not None:
            monitor.check(t, c, u, lam)
        if progress is not None:
            progress(t, t_end)

    integ = None
    monitor = None
    dropped: tuple = ()
    try:
        c, u, dropped = initial_state(system, 0.0, getattr(settings, "start", "initial"))
        monitor = StabilityMonitor(system)
        if not monitor.bodies:
            monitor = None
        integ = cls(system, ss)
        from .solvers.initial import accelerations

        _, lam = accelerations(system, 0.0, c, u)
        sample(0.0, c, u, lam)
        integ.run(0.0, c, u, lam, sample)
        status, message = "ok", f"reached t = {state['t']:.6g} s"
    except SimulationError as exc:
        status, message = "failed", str(exc) if exc.time is not None else f"at t = {state['t']:.6g} s: {exc}"
        log.info("run failed: %s", message)  # returned in the stats: the caller reports it
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        status, message = "failed", f"at t = {state['t']:.6g} s: numerical failure ({exc})"
    finally:
        system.monitor_bodies = ()
    cnt = integ.counters if integ is not None else None
    kw = {} if cnt is None else dataclasses.asdict(cnt)  # Counters' fields are RunStats' counters
    return RunStats(status=status, message=message, t_reached=float(state["t"]),
                    cpu_time=time.process_time() - cpu0, integrator=name,
                    dropped_constraints=dropped,
                    notes=tuple(monitor.notes) if monitor is not None else (), **kw)
