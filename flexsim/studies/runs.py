"""One study run: its settings, its outcome and the default runner on the real simulator.

Every study takes a ``runner(model, settings) -> RunOutcome`` callable, so the
study logic can be tested with a stand-in and runs on any model object the
runner understands. The default, :func:`simulator_runner`, runs a
:class:`flexsim.model.spec.ModelSpec` on ``flexsim.build`` / ``flexsim.simulate``
and keeps the requested signals in memory (no results file: a sweep makes many
runs and only needs the signals and the statistics).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from flexsim.errors import FlexsimError, SimulationError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunSettings:
    """Settings of one run; None keeps the model's ``[simulation]`` value.

    Parameters
    ----------
    integrator
        Registry name (``flexsim.solvers.available()``).
    tolerance
        Relative tolerance of adaptive methods [-] (a model's ``atol`` is scaled with it).
    step
        Fixed step [s] (fixed-step methods) or initial step (adaptive).
    max_cpu_time
        CPU budget [s]; the run stops cleanly with that reason when exceeded.
    t_end, output_step
        End time and sample spacing [s].
    options
        Integrator options (e.g. ``{"stabilization": "none"}``).
    """

    integrator: str | None = None
    tolerance: float | None = None
    step: float | None = None
    max_cpu_time: float | None = None
    t_end: float | None = None
    output_step: float | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    def key(self) -> dict:
        """JSON-friendly form (for cache keys and tables)."""
        d = dataclasses.asdict(self)
        d["options"] = dict(sorted(dict(self.options).items()))
        return d

    def label(self) -> str:
        """Short human-readable form, e.g. ``"gen-alpha tol=1e-06"``."""
        parts = [self.integrator or "(model)"]
        if self.tolerance is not None:
            parts.append(f"tol={self.tolerance:.0e}")
        if self.step is not None:
            parts.append(f"h={self.step:.0e}")
        parts += [f"{k}={v}" for k, v in sorted(dict(self.options).items())]
        return " ".join(parts)


@dataclass(frozen=True, eq=False)
class RunOutcome:
    """What a study needs of a run.

    Attributes
    ----------
    status
        ``"ok"`` or ``"failed"``.
    message
        The simulator's reason (for a failure: at what time and why).
    t_reached
        Last simulated time [s].
    cpu_time
        Process CPU time [s] of the run (system assembly and start included).
    time
        Sample times [s], shape (nt,).
    signals
        Signal text -> samples, each shape (nt,), in the signal's SI unit.
    stats
        Run counters: ``steps``, ``rejected_steps``, ``newton_iterations``,
        ``jacobian_evaluations``, ``max_position_drift`` [m or rad], ... .
    machine
        Where it ran (host and CPU model; empty when not recorded), so a CPU time of a
        run on a cluster names its machine.
    """

    status: str
    message: str
    t_reached: float
    cpu_time: float
    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    stats: Mapping[str, Any] = field(default_factory=dict)
    machine: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_npz_dict(self) -> dict:
        """Arrays and a JSON header for :func:`numpy.savez`."""
        head = {"status": self.status, "message": self.message, "t_reached": self.t_reached,
                "cpu_time": self.cpu_time, "stats": _jsonable(self.stats), "signals": list(self.signals),
                "machine": self.machine}
        out = {"header": np.array(json.dumps(head)), "time": np.asarray(self.time)}
        for i, name in enumerate(self.signals):
            out[f"s{i}"] = np.asarray(self.signals[name])
        return out

    @classmethod
    def from_npz(cls, data) -> "RunOutcome":
        head = json.loads(str(data["header"]))
        sig = {name: np.asarray(data[f"s{i}"]) for i, name in enumerate(head["signals"])}
        return cls(head["status"], head["message"], float(head["t_reached"]), float(head["cpu_time"]),
                   np.asarray(data["time"]), sig, head["stats"], head.get("machine", ""))


Runner = Callable[[Any, RunSettings], RunOutcome]
#: Errors of the simulator that end one run of a sweep (recorded as a failed run) rather than the study.
_RUN_ERRORS = (FlexsimError, KeyError, IndexError, ValueError, ArithmeticError, np.linalg.LinAlgError)


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    return obj


def model_hash(model) -> str:
    """Hash of a model's content (model text and the bytes of the files it reads).

    A :class:`~flexsim.model.spec.ModelSpec` hashes its text and its SID files'
    sizes and modification times; any other object hashes its ``repr``.
    """
    h = hashlib.sha256()
    text = getattr(model, "text", None)
    if text is None:
        h.update(repr(model).encode())
        return h.hexdigest()[:16]
    h.update(text.encode())
    for body in getattr(model, "bodies", {}).values():
        p = getattr(body, "sid_path", None)
        if p is not None and str(p) not in ("", "."):
            try:
                st = p.stat()
                h.update(f"{p}:{st.st_size}:{st.st_mtime_ns}".encode())
            except OSError:
                h.update(str(p).encode())
    return h.hexdigest()[:16]


def is_adaptive(integrator: str) -> bool:
    """Whether the registry's ``integrator`` controls its step from a tolerance."""
    from flexsim.solvers import get_integrator

    return bool(get_integrator(integrator).adaptive)


def expected_steps(model, settings: RunSettings) -> float:
    """A rough step count of a run, so that a batch starts its long runs first (only the order
    counts): ``t_end / h`` for a fixed-step method, ``2 t_end tol^(-1/3)`` for an adaptive one
    (the slider crank's 10 s at 1e-6 took 1972 gen-alpha steps: ~200 a second); NaN when the
    model and the settings do not tell (the batch keeps its order)."""
    try:
        sim = model.simulation
        t_end = float(sim.t_end if settings.t_end is None else settings.t_end)
        if is_adaptive(settings.integrator or sim.integrator):
            tol = float(sim.tolerance if settings.tolerance is None else settings.tolerance)
            return 2.0 * t_end * tol ** (-1.0 / 3.0)
        return t_end / float(sim.step if settings.step is None else settings.step)
    except (AttributeError, TypeError, ValueError, ZeroDivisionError, KeyError, FlexsimError):
        return math.nan


def available_integrators() -> list[str]:
    """Names of the integrator registry, without ``auto`` (it runs one of the others: a
    sweep would run that method twice)."""
    from flexsim.solvers import available

    return [n for n in available() if n != "auto"]


def simulation_settings(model, settings: RunSettings):
    """The :class:`flexsim.settings.RunSettings` of ``model`` with ``settings`` applied
    (None fields keep the model's)."""
    sim = model.simulation
    tol = float(sim.tolerance if settings.tolerance is None else settings.tolerance)
    return sim.run_settings().with_changes(
        integrator=settings.integrator, tolerance=tol, step=settings.step,
        max_cpu_time=settings.max_cpu_time, t_end=settings.t_end, output_step=settings.output_step,
        options=dict(settings.options), atol=scaled_atol(sim.atol, tol / float(sim.tolerance)))


def scaled_atol(atol, factor: float):
    """The model's ``atol`` (number or class table) times ``factor``: a sweep over the
    tolerance scales the model's absolute tolerances with it (automatic ones follow the
    tolerance by construction)."""
    if atol is None or factor == 1.0:
        return atol
    if isinstance(atol, Mapping):
        return {k: scaled_atol(v, factor) for k, v in atol.items()}
    return float(atol) * factor


def simulator_runner(model, settings: RunSettings) -> RunOutcome:
    """Run a ``ModelSpec`` on the real simulator; never raises for a failing run.

    A model the mechanics rejects raises :class:`~flexsim.errors.FlexsimError`;
    a failure while integrating is an outcome with ``status = "failed"`` and the
    simulator's message (also for an unexpected error of the simulator, named in
    the message, so one bad run does not end a sweep). Besides the
    integrator's own check, a run is stopped at the next output sample once it
    has used twice its CPU budget, so a method whose steps never end cannot hang
    a sweep.
    """
    from flexsim.build import build_system
    from flexsim.simulate import simulate
    from flexsim.solvers.base import CpuBudget

    ss = simulation_settings(model, settings)
    names = [s.text for s in model.outputs.signals]
    times: list[float] = []
    values: list[list[float]] = []
    budget = CpuBudget(2.0 * ss.max_cpu_time)
    cpu0 = budget.start

    def on_output(t, record):
        times.append(float(t))
        values.append([float(record[f"signals/{n}"]) for n in names])

    def progress(t, t_end):
        if budget.exceeded():
            raise SimulationError(f"CPU time budget of {ss.max_cpu_time:g} s exceeded", t)

    system = build_system(model)
    try:
        stats = simulate(system, ss, on_output, progress=progress)
    except _RUN_ERRORS as exc:
        # A sweep records a run the simulator could not handle and goes on with the next one.
        t = times[-1] if times else 0.0
        msg = f"at t = {t:.6g} s: stopped by {type(exc).__name__}: {exc}"
        log.warning("run %s: %s", settings.label(), msg)
        arr = np.array(values, dtype=float).reshape(len(times), len(names))
        return RunOutcome("failed", msg, t, time.process_time() - cpu0, np.array(times),
                          {n: arr[:, i].copy() for i, n in enumerate(names)}, {})
    arr = np.array(values, dtype=float).reshape(len(times), len(names))
    sig = {n: arr[:, i].copy() for i, n in enumerate(names)}
    st = {k: v for k, v in stats.as_attrs().items() if k not in ("status", "message", "t_reached")}
    return RunOutcome(stats.status, stats.message, float(stats.t_reached), float(stats.cpu_time),
                      np.array(times), sig, st)


def checked_signals(outcome_signals: Mapping[str, np.ndarray], wanted) -> list[str]:
    """``wanted`` (or every recorded signal if None), each checked to be recorded."""
    if wanted is None:
        return list(outcome_signals)
    missing = [w for w in wanted if w not in outcome_signals]
    if missing:
        raise FlexsimError(f"signals {missing} are not recorded by the run; recorded: "
                           f"{', '.join(outcome_signals) or '(none)'}")
    return list(wanted)


@dataclass(frozen=True)
class Method:
    """An integrator and its options, written ``name`` or ``name:key=value,key=value``.

    E.g. ``rk45-index1:stabilization=none`` (the unstabilized index-1 form).
    """

    integrator: str
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        if not self.options:
            return self.integrator
        return self.integrator + ":" + ",".join(f"{k}={v}" for k, v in sorted(self.options.items()))

    def settings(self, **kw) -> RunSettings:
        """RunSettings of this method with ``kw`` (tolerance, step, max_cpu_time, ...)."""
        return RunSettings(integrator=self.integrator, options=dict(self.options), **kw)


def parse_method(text: str | Method) -> Method:
    """``"name"`` or ``"name:key=value,..."`` -> :class:`Method` (numbers parsed as float)."""
    if isinstance(text, Method):
        return text
    name, _, rest = str(text).partition(":")
    if not name:
        raise FlexsimError(f"expected an integrator name like 'gen-alpha' or 'rk45-index1:stabilization=none', "
                           f"got {text!r}")
    opts: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, eq, val = item.partition("=")
        if not eq or not key:
            raise FlexsimError(f"integrator option {item!r} in {text!r}: expected key=value")
        try:
            opts[key] = float(val)
        except ValueError:
            opts[key] = val
    return Method(name, opts)


def scene_name(path) -> str:
    """Name of a model file for charts and tables: its stem, or its directory's name for ``model.toml``."""
    from pathlib import Path

    p = Path(str(path))
    return p.absolute().parent.name if p.stem == "model" else p.stem
