"""The Python entry point: ``flexsim.load("model.toml").run()``.

:func:`load` validates a model file; :meth:`Model.run` builds the system
(``flexsim.build.build_system``), integrates it (``flexsim.simulate.simulate``),
records every output sample into an HDF5 results file as it goes
(:class:`~flexsim.results.ResultsWriter`) and, if ``[outputs].plot``, draws the
requested signals to a PNG beside it. A run that fails keeps its results up to
the time it stopped and reports why in :class:`RunResult`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from flexsim.errors import FlexsimError, SimulationError
from flexsim.model.spec import ModelSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunResult:
    """Outcome of :meth:`Model.run`.

    Attributes
    ----------
    status
        ``"ok"`` or ``"failed"``.
    message
        Why the run stopped (for a failure: at what time and why).
    t_reached
        Simulated time [s] reached.
    stats
        Run statistics (``flexsim.simulate.RunStats``; a
        :class:`~flexsim.results.ResultsStats` if the simulator raised).
    results_path
        The results file.
    plot_path
        The PNG of the signals, or None.
    """

    status: str
    message: str
    t_reached: float
    stats: Any
    results_path: Path
    plot_path: Path | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def default_results_path(model_path: str | os.PathLike) -> Path:
    """``<dir>/<stem>.results.h5`` beside the model file."""
    model_path = Path(model_path)
    return model_path.with_name(model_path.stem + ".results.h5")


class Model:
    """A validated model, ready to run.

    Parameters
    ----------
    spec
        The model as loaded by :func:`flexsim.model.load_model`.
    """

    def __init__(self, spec: ModelSpec):
        self.spec = spec

    @property
    def path(self) -> Path:
        return self.spec.path

    @property
    def bodies(self):
        return self.spec.bodies

    def __repr__(self) -> str:
        s = self.spec
        return (f"Model({str(s.path)!r}: {len(s.bodies)} bodies, {len(s.joints)} joints, "
                f"{len(s.forces)} force elements)")

    def settings(self, *, integrator: str | None = None, t_end: float | None = None,
                 tolerance: float | None = None, step: float | None = None,
                 output_step: float | None = None, max_cpu_time: float | None = None):
        """``[simulation]`` with the overrides applied (checked).

        Parameters
        ----------
        integrator
            Registry name.
        t_end, step, output_step, max_cpu_time
            End time, (initial) step, output step and CPU budget [s].
        tolerance
            Relative error tolerance of adaptive methods (the absolute ones per coordinate
            follow from it, ``flexsim.solvers.weights``).
        """
        sim = self.spec.simulation
        changes: dict[str, Any] = {}
        if integrator is not None:
            from flexsim.model.loader import _known_integrators

            known = _known_integrators()
            if known is not None and integrator not in known:
                raise FlexsimError(f"unknown integrator {integrator!r}; available: {', '.join(known)}")
            changes["integrator"] = str(integrator)
        if t_end is not None:
            t_end = float(t_end)
            if not (math.isfinite(t_end) and t_end > 0.0):
                raise FlexsimError(f"t_end must be a positive number of seconds, got {t_end!r}")
            changes["t_end"] = t_end
        for key, value in (("tolerance", tolerance), ("step", step), ("output_step", output_step),
                           ("max_cpu_time", max_cpu_time)):
            if value is None:
                continue
            value = float(value)
            if not (value > 0.0 and (math.isfinite(value) or key == "max_cpu_time")):
                raise FlexsimError(f"{key} must be a positive number, got {value!r}")
            changes[key] = value
        return dataclasses.replace(sim, **changes) if changes else sim

    def run(self, output: str | os.PathLike | None = None, *, integrator: str | None = None,
            t_end: float | None = None, tolerance: float | None = None, step: float | None = None,
            max_cpu_time: float | None = None, progress: Callable | None = None,
            plot: bool | None = None, options: dict | None = None) -> RunResult:
        """Simulate and write the results.

        Parameters
        ----------
        output
            Results file; default ``<model stem>.results.h5`` beside the model.
        integrator, t_end, tolerance, step, max_cpu_time
            Override ``[simulation]`` (registry name; end time [s]; error tolerance;
            (initial) step [s]; CPU budget [s]).
        progress
            Callback passed to the simulator (called with the simulated time [s]).
        plot
            Draw the signals to PNG; default ``[outputs].plot``.
        options
            Integrator options (e.g. ``{"rho_inf": 0.6}``), merged over
            ``[simulation.options]`` and checked against the integrator.

        Returns
        -------
        RunResult
            Also when the run failed (``status = "failed"``); only errors before
            the first step (an invalid model, no such integrator) raise.
        """
        from flexsim.build import build_system
        from flexsim.results import ResultsStats, ResultsWriter
        from flexsim.simulate import simulate

        settings = self.settings(integrator=integrator, t_end=t_end, tolerance=tolerance, step=step,
                                 max_cpu_time=max_cpu_time)
        if options is not None or integrator is not None:
            from flexsim.solvers import check_options, get_integrator

            base = dict(settings.options)
            if integrator is not None:  # the file's options may be another method's
                base = {k: v for k, v in base.items() if k in get_integrator(integrator).OPTIONS}
            from flexsim.model.options import option_range_error

            merged = check_options(settings.integrator, {**base, **dict(options or {})})
            problem = option_range_error(merged)
            if problem is not None:
                raise FlexsimError(f"integrator {settings.integrator!r}: {problem[1]}")
            settings = dataclasses.replace(settings, options=merged)
        spec = dataclasses.replace(self.spec, simulation=settings)
        out = Path(output) if output is not None else default_results_path(spec.path)
        system = build_system(spec)
        writer = ResultsWriter(out, spec)
        try:
            stats = simulate(system, settings, _checking_initial(spec, writer.append), progress=progress)
        except SimulationError as exc:
            t = exc.time if exc.time is not None else writer.t_last
            message = str(exc)
            writer.close(status="failed", message=message, stats={"t_reached": t, "integrator": settings.integrator})
            stats = ResultsStats("failed", message, t_reached=t, integrator=settings.integrator)
        except BaseException as exc:
            writer.close(status="failed", message=f"stopped at t = {writer.t_last:.6g} s by "
                         f"{type(exc).__name__}: {exc}")
            raise
        else:
            writer.close(stats)
        plot_path = None
        want_plot = spec.outputs.plot if plot is None else plot
        if want_plot and spec.outputs.signals and writer.samples:
            from flexsim.plot import plot_signals

            plot_path = plot_signals(out)
        return RunResult(stats.status, stats.message, float(stats.t_reached), stats, out, plot_path)


#: Largest difference between a joint's ``initial`` value and the assembled one, relative to
#: max(1, |value|), accepted as "met": the assembly meets honored targets to 1e-10, so only a
#: value the loop cannot take (or one given to fewer digits than this) differs by more.
INITIAL_TOLERANCE = 1e-4


def initial_mismatch(spec: ModelSpec, record) -> str | None:
    """Why the first sample contradicts a joint's ``initial`` values, or None.

    A joint coordinate that follows from the others in a closed loop is not imposed by
    the assembly; if the user's value for it cannot hold, running on would be a silent
    wrong answer. Velocities are compared only where a non-zero rate was given (a
    missing ``velocity`` means zero, which a dependent joint need not have). Spherical
    joints are skipped (their rotation vector is only a guess of the assembly).

    Parameters
    ----------
    spec
        The model.
    record
        The sample at t = 0: results paths (``joints/<name>/position``, ...) to arrays.
    """
    import numpy as np

    from flexsim.model.spec import JOINT_COORDINATES, JOINT_UNITS

    for j in spec.joints.values():
        if j.drive is not None or j.type in ("spherical", "fixed") or not np.size(j.position):
            continue
        units = JOINT_UNITS[j.type]
        for kind, target in (("position", j.position), ("velocity", j.velocity)):
            got = record.get(f"joints/{j.name}/{kind}")
            if got is None:
                continue
            got = np.atleast_1d(np.asarray(got, dtype=float))
            for k, want in enumerate(np.atleast_1d(target)):
                if k >= got.size or (kind == "velocity" and want == 0.0):
                    continue
                diff = got[k] - want
                if kind == "position" and units[k] == "rad":
                    diff = (diff + math.pi) % (2.0 * math.pi) - math.pi
                if abs(diff) > INITIAL_TOLERANCE * max(1.0, abs(want)):
                    unit = units[k] if kind == "position" else units[k] + "/s"
                    name = JOINT_COORDINATES[j.type][k]
                    return (f"{spec.path} [joints.{j.name}.initial.{kind}]: the joints do not allow "
                            f"{name} = {want:.6g} {unit} at t = 0; the run starts from "
                            f"{got[k]:.6g} {unit} instead (this coordinate follows from the other "
                            f"joints: remove it or give a consistent value)")
    return None


def _checking_initial(spec: ModelSpec, append: Callable) -> Callable:
    """``append`` that logs a WARNING if the first sample contradicts :func:`initial_mismatch`.

    A warning, not an error: the run is still the mechanism the joints allow, and the
    check belongs where the assembly drops the dependent targets (``flexsim/solvers/initial.py``),
    which would raise it before the first sample. With ``start = "static"`` the values are
    only guesses of the equilibrium, so nothing is checked.
    """
    if spec.simulation.start != "initial":
        return append
    state = {"first": True}

    def wrapped(t, record):
        append(t, record)
        if state["first"]:
            state["first"] = False
            problem = initial_mismatch(spec, record)
            if problem is not None:
                log.warning("%s", problem)

    return wrapped


def load(path: str | os.PathLike) -> Model:
    """Read and validate a model file (TOML, ``docs/model-format.md``).

    Raises
    ------
    ModelFileError
        Naming the file, the key and the expected form.
    """
    from flexsim.model.loader import load_model

    return Model(load_model(path))
