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
        ``"ok"``, ``"failed"`` or ``"interrupted"``.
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
            the first step (an invalid model, no such integrator, an output that
            would overwrite an input, another run writing the same output) raise.

        Raises
        ------
        RunInterrupted
            On SIGINT (Ctrl-C) or a :class:`StopSignal`, after the results up to the
            last output sample were written to ``output`` (``status = "interrupted"``).
        """
        from flexsim.results import OutputLock, check_results_output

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
        check_results_output(out, model_inputs(spec))
        want_plot = spec.outputs.plot if plot is None else plot
        if want_plot and spec.outputs.signals:  # checked now, not after the run
            from flexsim.plot import check_plot_output, default_plot_path

            check_plot_output(default_plot_path(out), {**model_inputs(spec), out: "the results file"})
        lock = OutputLock(out).acquire()  # a second run on this output stops here, before any write
        try:
            return self._run_locked(spec, settings, out, lock, progress, plot)
        finally:
            lock.release()

    def _run_locked(self, spec, settings, out: Path, lock, progress, plot) -> RunResult:
        from flexsim.build import build_system
        from flexsim.results import ResultsStats, ResultsWriter
        from flexsim.simulate import simulate

        system = build_system(spec)
        writer = ResultsWriter(out, spec, lock=lock, inputs=model_inputs(spec))
        try:
            stats = simulate(system, settings, writer.append, progress=progress)
        except SimulationError as exc:
            t = exc.time if exc.time is not None else writer.t_last
            message = str(exc)
            writer.close(status="failed", message=message, stats={"t_reached": t, "integrator": settings.integrator})
            stats = ResultsStats("failed", message, t_reached=t, integrator=settings.integrator)
        except KeyboardInterrupt as exc:
            cause = getattr(exc, "signal_name", "") or "SIGINT (KeyboardInterrupt)"
            t = writer.t_last
            when = f"at t = {t:.6g} s" if writer.samples else "before the first sample"
            message = f"interrupted by {cause} {when}"
            stats = getattr(exc, "stats", None)
            # the time reached is that of the last sample in the file, whatever the integrator had
            t_kept = t if writer.samples else math.nan
            fallback = {"t_reached": t_kept, "integrator": settings.integrator}
            if stats is not None:
                stats = dataclasses.replace(stats, status="interrupted", message=message, t_reached=t_kept)
            writer.close(fallback if stats is None else stats, status="interrupted", message=message)
            if stats is None:
                stats = ResultsStats("interrupted", message, t_reached=t_kept, integrator=settings.integrator)
            result = RunResult("interrupted", message, float(stats.t_reached), stats, out)
            raise RunInterrupted(result, cause) from None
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


class StopSignal(KeyboardInterrupt):
    """Raised by a signal handler (``flexsim run`` installs one for SIGINT and SIGTERM) so
    that a run ends as on Ctrl-C: results kept, ``status = "interrupted"``.

    Parameters
    ----------
    signum
        The signal number.
    """

    def __init__(self, signum: int):
        import signal

        self.signum = int(signum)
        self.signal_name = signal.Signals(signum).name
        super().__init__(self.signal_name)


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT/SIGTERM after its results were written.

    A :class:`KeyboardInterrupt`, so a script or a study stops as on Ctrl-C; it carries
    the :class:`RunResult` (``status = "interrupted"``, the time reached, the file).
    """

    def __init__(self, result: RunResult, cause: str):
        self.result = result
        self.signal_name = cause
        super().__init__(result.message)


def model_inputs(spec: ModelSpec) -> dict[Path, str]:
    """The files a run of ``spec`` reads (``path -> role``), which no output may overwrite."""
    inputs: dict[Path, str] = {Path(spec.path): "the model file"}
    for name, body in spec.bodies.items():
        sid_path = getattr(body, "sid_path", None)
        if sid_path is not None and str(sid_path) not in ("", "."):
            inputs[Path(sid_path)] = f"the SID file of body {name!r}"
        for mesh in (getattr(body, "mesh", None), getattr(getattr(body, "shape", None), "mesh", None)):
            if mesh is not None:
                inputs[Path(mesh)] = f"the mesh file of body {name!r}"
    return inputs


def load(path: str | os.PathLike) -> Model:
    """Read and validate a model file (TOML, ``docs/model-format.md``).

    Raises
    ------
    ModelFileError
        Naming the file, the key and the expected form.
    """
    from flexsim.model.loader import load_model

    return Model(load_model(path))
