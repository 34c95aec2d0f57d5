"""The run loop: consistent start, integration, output records and run statistics.

``simulate(system, settings, on_output, progress=None) -> RunStats``. ``settings`` is a
:class:`flexsim.model.spec.SimulationSpec` or any object with the same attributes
(``t_end, integrator, tolerance, step, output_step, start, max_cpu_time`` and
optionally ``options``: a dict of integrator options). ``on_output(t, record)`` gets
a dict keyed by results paths (``"bodies/<name>/position"``, ``"joints/<j>/position"``,
``"forces/<f>/value"``, ``"signals/<text>"``, see ``/work/contracts.md`` section 4) at
t = 0 and at every output step. A failing run never raises: it returns a RunStats with
``status = "failed"``, the time reached and the reason; everything recorded before
stays recorded. An interrupt (:class:`KeyboardInterrupt`) is re-raised with the
statistics so far (``status = "interrupted"``) attached as its ``stats`` attribute; a
signal handler of :mod:`flexsim.stop` asks for one, which the loop raises after the next
output sample it handed on (:class:`flexsim.stop.StopSignal`), never inside compiled code.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from flexsim.errors import FlexsimError, SimulationError

from .monitor import MONITOR_MAX_SKIP, StabilityMonitor  # noqa: F401  (re-exported)
from .settings import RunSettings, run_settings_of
from .solvers.base import RunCounters, get_integrator
from .stop import check_stop, polling
from .solvers.initial import (assemble_positions, assemble_velocities, check_redundant_rows,
                              elastic_locking_rows, report_redundant_rows, static_equilibrium,
                              unmet_initial_values)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunStats(RunCounters):
    """Outcome and cost of a run: the integrator's counters (:class:`RunCounters`) with the
    outcome.

    Attributes
    ----------
    status
        ``"ok"``, ``"failed"`` or (attached as ``stats`` to the re-raised
        :class:`KeyboardInterrupt` of an interrupted run) ``"interrupted"``.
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
    cpu_time: float = 0.0
    integrator: str = ""
    dropped_constraints: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    def as_attrs(self) -> dict:
        """The statistics as HDF5-attribute-friendly scalars."""
        return {k: (("\n" if k == "notes" else ", ").join(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}


#: Run settings for the programmatic API: the one record of :mod:`flexsim.settings`
#: (the same class a model's ``[simulation]`` table extends).
Settings = RunSettings


def initial_state(system, t0: float = 0.0, start: str = "initial"):
    """Consistent ``(c, u, dropped_rows)`` at ``t0`` (``start = "static"``: static equilibrium)."""
    system.finalize()
    c = system.initial_config()
    c, _ = assemble_positions(system, t0, c)
    dropped = system.select_independent_rows(t0, c)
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
    report_redundant_rows(check_redundant_rows(system, t0, c, u))
    if start == "initial":
        unmet = unmet_initial_values(system, t0, c, u)
        if unmet:
            raise SimulationError("; ".join(unmet), t0)
    system.element_states.reset(system.evaluate(t0, c, u))  # controller states at t0
    system.accept(t0, c, u, every_step=False)
    return c, u, tuple(dropped)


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
    with polling():
        return _simulate(system, run_settings_of(settings), on_output, progress)


def _simulate(system, settings, on_output, progress) -> RunStats:
    opts = dict(settings.options)
    try:
        system.warm_up(dense_output=bool(opts.get("dense_output", False)))
    except (FlexsimError, FloatingPointError, np.linalg.LinAlgError, ValueError):
        pass  # a bad guess shows itself below, with a proper message
    # CPU time from here: numba's one-time kernel load (start-up) is not the run's cost
    cpu0 = time.process_time()
    name = settings.integrator
    t_end = float(settings.t_end)
    ss = settings
    cls = get_integrator(name)
    state = {"t": 0.0}

    def sample(t, c, u, lam):
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(lam))):
            raise SimulationError("non-finite state", t)
        if on_output is not None:
            on_output(t, system.record(t, c, u, lam))
            drift = system.last_drift
        else:
            drift = system.drift(t, c, u)
        # after the sample is kept: an interrupt inside record/append must not report a time
        # whose sample is not in the results
        state["t"] = t
        if integ is not None:
            integ.record_drift(drift)
        if monitor is not None:
            monitor.check(t, c, u, lam)
        if progress is not None:
            progress(t, t_end)
        check_stop()  # a signal's stop request ends the run here, this sample kept

    integ = None
    monitor = None
    dropped: tuple = ()
    try:
        c, u, dropped = initial_state(system, 0.0, settings.start)
        monitor = StabilityMonitor(system)
        if not monitor.bodies:
            monitor = None
        integ = cls(system, ss)
        name = getattr(integ, "chosen", name)  # "auto": the statistics name the method it chose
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
    except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM turned into it by the command line
        # re-raised (a study or a script must stop too), with the statistics so far attached
        exc.stats = _stats(integ, monitor, dropped, name, cpu0, "interrupted",
                           f"interrupted at t = {state['t']:.6g} s", state["t"])
        raise
    finally:
        system.monitor_bodies = ()
    return _stats(integ, monitor, dropped, name, cpu0, status, message, state["t"])


def _stats(integ, monitor, dropped, name, cpu0, status, message, t) -> RunStats:
    cnt = integ.counters if integ is not None else None
    kw = {} if cnt is None else dataclasses.asdict(cnt)  # RunCounters' fields
    return RunStats(status=status, message=message, t_reached=float(t),
                    cpu_time=time.process_time() - cpu0, integrator=name,
                    dropped_constraints=dropped,
                    notes=tuple(monitor.notes) if monitor is not None else (), **kw)
