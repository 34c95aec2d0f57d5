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

from flexsim.errors import FlexsimError, ModelFileError, SimulationError
from flexsim.model.spec import ModelSpec
from flexsim.stop import StopSignal  # noqa: F401  (re-exported: what a signal ends a run with)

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
        The results file, or None for a run kept in memory (``output=None``).
    plot_path
        The PNG of the signals, or None.
    memory
        The results of a run kept in memory (else None: they are in ``results_path``).
    samples
        Number of output samples recorded (0 when the run failed or was stopped before
        the first one).
    """

    status: str
    message: str
    t_reached: float
    stats: Any
    results_path: Path | None
    plot_path: Path | None = None
    memory: Any = None
    samples: int = 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def results(self):
        """The :class:`~flexsim.results.Results`: time axis ``.time`` [s], ``.signal(name)``,
        ``.body(name)``, ... as numpy arrays (read from the file of a file run, each call)."""
        if self.memory is not None:
            return self.memory
        from flexsim.results import read_results

        return read_results(self.results_path)

    def to_dataframe(self):
        """The requested signals as a :class:`pandas.DataFrame` indexed by time [s].

        Raises
        ------
        FlexsimError
            pandas is not installed.
        """
        from flexsim.memory_results import results_dataframe

        return results_dataframe(self.results)


def default_results_path(model_path: str | os.PathLike) -> Path:
    """``<dir>/<stem>.results.h5`` beside the model file."""
    model_path = Path(model_path)
    return model_path.with_name(model_path.stem + ".results.h5")


#: Default of :meth:`Model.run`'s ``output``: the file beside the model file, or memory.
BESIDE_MODEL = "beside the model file"


class Model:
    """A validated model, ready to run.

    Make one from a file (:func:`load`), from TOML text (:func:`loads`) or from a dict
    with the file's tables (:meth:`from_dict`): the same content, the same validation.

    Parameters
    ----------
    spec
        The model as loaded by :func:`flexsim.model.load_model`.
    data
        Its tables (what :func:`tomllib.loads` gives for the file); default: parsed from
        ``spec.text``.
    base_dir
        Directory that relative file names (``sid``, ``mesh``) are relative to; default:
        the model file's directory.
    from_file
        Whether ``spec.path`` is a model file (then :meth:`run` writes its results beside it
        by default).
    """

    def __init__(self, spec: ModelSpec, data: dict | None = None, base_dir: str | os.PathLike | None = None,
                 *, from_file: bool = True):
        self.spec = spec
        self._data = data
        self.base_dir = Path(base_dir) if base_dir is not None else Path(spec.path).parent
        self.from_file = bool(from_file)

    @classmethod
    def from_dict(cls, data: dict, base_dir: str | os.PathLike | None = None) -> "Model":
        """Validate the tables of a model file given as a dict.

        Parameters
        ----------
        data
            ``{"simulation": {...}, "bodies": {...}, ...}`` with the keys of
            ``docs/model-format.md``; numpy arrays and scalars, tuples and paths are
            taken as the lists, numbers and strings they hold. Not changed.
        base_dir
            Directory of relative file names (``sid``, ``mesh``); default: the current
            directory.

        Raises
        ------
        ModelFileError
            As for a file, naming the dotted key; the model is named ``<base_dir>/<dict>``.
        """
        from flexsim.model.dotted import plain
        from flexsim.model.loader import load_data
        from flexsim.model.toml_write import dumps_toml

        base = Path(base_dir if base_dir is not None else Path.cwd()).absolute()
        where = base / "<dict>"
        try:
            data = plain(data)
            text = dumps_toml(data)
        except ModelFileError as exc:
            raise ModelFileError(exc.reason, where, exc.key) from None
        return cls(load_data(data, where, text), data, base, from_file=False)

    @property
    def path(self) -> Path:
        return self.spec.path

    @property
    def bodies(self):
        return self.spec.bodies

    @property
    def data(self) -> dict:
        """A copy of the model's tables (the content of its TOML file)."""
        import copy
        import tomllib

        if self._data is None:
            self._data = tomllib.loads(self.spec.text)
        return copy.deepcopy(self._data)

    def to_toml(self) -> str:
        """The model as TOML text (comments of a file are not kept): ``loads(m.to_toml(),
        base_dir=m.base_dir) == m``."""
        from flexsim.model.toml_write import dumps_toml

        return dumps_toml(self.data)

    def with_values(self, changes: dict[str, Any]) -> "Model":
        """A validated copy with keys changed.

        Parameters
        ----------
        changes
            Dotted model-file key -> new value, e.g. ``{"bodies.rod.damping": 0.02,
            "simulation.tolerance": 1e-8, "joints.crank.initial.velocity": 10.0}``; a
            value None removes the key (its default applies), a dict replaces a table.

        Raises
        ------
        ModelFileError
            Naming the key: an unknown key or element, a value of the wrong type or range
            (the validation of a model file).
        """
        from flexsim.model.dotted import set_values

        data = set_values(self.data, changes, self.spec.path)
        try:
            if self.from_file:  # still relative to the file's directory, named after the file
                from flexsim.model.loader import load_data
                from flexsim.model.toml_write import dumps_toml

                return Model(load_data(data, self.spec.path, dumps_toml(data)), data, self.base_dir)
            return Model.from_dict(data, self.base_dir)
        except ModelFileError as exc:
            changed = [str(k) for k in changes]
            if exc.key is not None and any(exc.key == k or exc.key.startswith(k + ".") for k in changed):
                raise
            raise ModelFileError(f"{exc.reason} (after setting {', '.join(changed)})", exc.path, exc.key) from None

    def __eq__(self, other: object) -> bool:
        """Same tables and the same base directory."""
        if not isinstance(other, Model):
            return NotImplemented
        return self.base_dir == other.base_dir and self._tables() == other._tables()

    __hash__ = None  # type: ignore[assignment]

    def _tables(self) -> dict:
        if self._data is None:
            self.data  # noqa: B018 (parses the text once)
        return self._data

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
        return sim.with_changes(**changes)

    def run(self, output: str | os.PathLike | None = BESIDE_MODEL, *, integrator: str | None = None,
            t_end: float | None = None, tolerance: float | None = None, step: float | None = None,
            max_cpu_time: float | None = None, progress: Callable | None = None,
            plot: bool | None = None, options: dict | None = None,
            plotter: Callable | None = None) -> RunResult:
        """Simulate; write the results to a file or keep them in memory.

        Parameters
        ----------
        output
            Results file (``.h5``), or None to keep the results in memory
            (``RunResult.results``; no file, no plot). Default: ``<model stem>.results.h5``
            beside the model file for a model loaded from a file, memory for one made
            with :func:`loads` or :meth:`from_dict`.
        integrator, t_end, tolerance, step, max_cpu_time
            Override ``[simulation]`` (registry name; end time [s]; error tolerance;
            (initial) step [s]; CPU budget [s]).
        progress
            Callback passed to the simulator (called with the simulated time [s]).
        plot
            Draw the signals to PNG; default ``[outputs].plot`` (file runs only).
        options
            Integrator options (e.g. ``{"rho_inf": 0.6}``), merged over
            ``[simulation.options]`` and checked against the integrator.
        plotter
            ``plotter(results_path) -> png_path`` draws the plot instead of
            :func:`flexsim.plot.plot_signals` (``flexsim run`` passes a process that
            imported matplotlib while the run integrated); default: that function.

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
        if isinstance(output, str) and output == BESIDE_MODEL:
            output = default_results_path(spec.path) if self.from_file else None
        if output is None:
            if plot:
                raise FlexsimError("plot=True needs a results file: give output=... (a run kept in memory "
                                   "draws no plot)")
            from flexsim.memory_results import MemoryWriter

            return self._simulate(spec, settings, lambda: MemoryWriter(spec), None, progress, False)
        out = Path(output)
        check_results_output(out, model_inputs(spec))
        want_plot = spec.outputs.plot if plot is None else plot
        if want_plot and spec.outputs.signals:  # checked now, not after the run
            from flexsim.plot import check_plot_output, default_plot_path

            check_plot_output(default_plot_path(out), {**model_inputs(spec), out: "the results file"})
        lock = OutputLock(out).acquire()  # a second run on this output stops here, before any write
        try:
            from flexsim.results import ResultsWriter

            return self._simulate(spec, settings, lambda: ResultsWriter(out, spec, lock=lock,
                                                                        inputs=model_inputs(spec)),
                                  out, progress, want_plot, plotter)
        finally:
            lock.release()

    def _simulate(self, spec, settings, make_writer: Callable, out: Path | None, progress,
                  want_plot: bool, plotter: Callable | None = None) -> RunResult:
        """Build, integrate into ``make_writer()`` (a file or a memory writer), close it."""
        from flexsim.build import build_system
        from flexsim.results import ResultsStats
        from flexsim.simulate import simulate

        system = build_system(spec)
        writer = make_writer()
        if hasattr(writer, "set_settings"):  # a file keeps the settings the run used
            from flexsim.settings import run_settings_of

            writer.set_settings(run_settings_of(settings))
        try:
            with _ctrl_c_at_samples():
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
            result = RunResult("interrupted", message, float(stats.t_reached), stats, out,
                               memory=_memory(writer), samples=writer.samples)
            raise RunInterrupted(result, cause) from None
        except BaseException as exc:
            writer.close(status="failed", message=f"stopped at t = {writer.t_last:.6g} s by "
                         f"{type(exc).__name__}: {exc}")
            raise
        else:
            writer.close(stats)
        plot_path = None
        if want_plot and spec.outputs.signals and writer.samples and out is not None:
            from flexsim.plot import plot_signals

            plot_path = (plotter or plot_signals)(out)
        return RunResult(stats.status, stats.message, float(stats.t_reached), stats, out, plot_path,
                         memory=_memory(writer), samples=writer.samples)


def _ctrl_c_at_samples():
    """Ctrl-C ends a run at its next output sample (:mod:`flexsim.stop`) when Python's
    default SIGINT handler is in place (a script); a handler of the caller's is kept."""
    import contextlib
    import signal

    from flexsim.stop import stop_at_samples

    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        return stop_at_samples((signal.SIGINT,))
    return contextlib.nullcontext()


def _memory(writer):
    """The in-memory results of a :class:`~flexsim.memory_results.MemoryWriter`, else None."""
    return getattr(writer, "results", None)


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


def loads(text: str, base_dir: str | os.PathLike | None = None) -> Model:
    """Validate a model given as TOML text (the content of a model file).

    Parameters
    ----------
    text
        The TOML text.
    base_dir
        Directory of relative file names (``sid``, ``mesh``); default: the current directory.

    Raises
    ------
    ModelFileError
        As for a file, naming the dotted key; the model is named ``<base_dir>/<string>``.
    """
    from flexsim.model.loader import load_text

    base = Path(base_dir if base_dir is not None else Path.cwd()).absolute()
    spec = load_text(text, base / "<string>")
    return Model(spec, None, base, from_file=False)


def load(path: str | os.PathLike) -> Model:
    """Read and validate a model file (TOML, ``docs/model-format.md``).

    Raises
    ------
    ModelFileError
        Naming the file, the key and the expected form.
    """
    from flexsim.model.loader import load_model

    return Model(load_model(path))
