"""Work-precision study: error against CPU time for every integrator.

Each method runs the scene over a range of settings -- tolerances for adaptive
methods, step sizes for fixed-step ones -- and every run is scored by its
process CPU time and its error against a reference (``metrics``): per signal the
max-norm over the run relative to the signal's range. The reference is the
same scene at a much tighter tolerance of a high-order method, cached on disk,
and checked against a second run ten times looser: their difference is the
reference's own error (the "floor" drawn on the chart); errors near it are
not resolved.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from flexsim.errors import FlexsimError

from .metrics import (Reference, ReferenceCache, compute_reference, signal_errors, signal_groups,
                      tightened_reference, worst, worst_of)
from .output import (finish_study_chart, fmt_error, machine_info, markdown_table, study_files, write_csv,
                     write_json)
from .executor import StudyRuns, study_runs
from .runs import Method, RunSettings, is_adaptive, parse_method, scene_name, simulator_runner

log = logging.getLogger(__name__)

DEFAULT_TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
#: Fixed-step methods: steps as multiples of the model's step.
DEFAULT_STEP_FACTORS = (8.0, 4.0, 2.0, 1.0, 0.5)
DEFAULT_REFERENCE = "radau-index1"
#: Methods whose error follows the tolerance (tolerance proportionality, order 5), so a
#: tight run of them converges: the model's own integrator is the reference only if it is
#: one of these. gen-alpha is not: its per-step estimate makes the global error fall as
#: tol^(2/3) (on the slider crank gen-alpha at 1e-8 and 1e-9 still differed by 1.0e-3 of
#: the friction force's range: the reference the study refused).
CONVERGENT_REFERENCES = ("radau-index1", "rk45-index1")
#: Reference tolerance as a fraction of the tightest swept tolerance.
REFERENCE_FACTOR = 1e-3
#: Tightest reference tolerance used (below it round-off dominates the error estimates).
REFERENCE_MIN_TOLERANCE = 1e-12
#: Self error the default reference is tightened to (issue 15: the floor drawn on a chart
#: at most 1e-7 of every signal's range). The engine's rod modes (841 .. 2301 Hz ringing
#: from an undeformed start) differed by 1.1e-5 of q.3's range between radau-index1 at
#: 1e-9 and 1e-10, while its crank signals agreed to 1e-11.
REFERENCE_TARGET = 1e-7


@dataclass(frozen=True)
class PrecisionPoint:
    """One run of the sweep.

    Attributes
    ----------
    method
        Method label (``Method.label``).
    setting_name
        ``"tolerance"`` [-] or ``"step"`` [s].
    setting
        Its value.
    status, message
        The run's outcome.
    cpu_time
        Process CPU time [s].
    steps
        Accepted steps.
    errors
        Per signal, relative max-norm error against the reference (``inf`` if failed).
    """

    method: str
    setting_name: str
    setting: float
    status: str
    message: str
    cpu_time: float
    steps: int
    errors: Mapping[str, float]

    error = worst_of("errors", "Largest error over the signals.")


@dataclass(frozen=True)
class PrecisionStudy:
    """Outcome of :func:`precision_study`.

    Attributes
    ----------
    model
        Model name (file stem).
    signals
        The signals scored.
    points
        Every run, grouped by method in sweep order.
    reference
        Reference settings label; ``reference_floor`` its own error (largest over signals).
    machine
        Where it ran (:meth:`~flexsim.studies.executor.StudyRuns.machine`).
    """

    model: str
    signals: tuple[str, ...]
    points: tuple[PrecisionPoint, ...]
    reference: str
    reference_floor: float
    reference_self_error: Mapping[str, float] = field(default_factory=dict)
    reference_cpu_time: float = math.nan
    machine: str = ""
    #: end time [s] of every run (nan: not known, the runner's default)
    t_end: float = math.nan

    def methods(self) -> list[str]:
        return list(dict.fromkeys(p.method for p in self.points))

    def rows(self) -> list[dict]:
        rows = []
        groups = signal_groups(self.signals)
        for p in self.points:
            r = {"method": p.method, "setting_name": p.setting_name, "setting": p.setting,
                 "status": p.status, "cpu_time": p.cpu_time, "steps": p.steps, "error": p.error,
                 "resolved": p.error > 3.0 * self.reference_floor, "message": p.message}
            r.update({f"error_{g.split()[0]}": worst({n: p.errors.get(n, math.inf) for n in names})
                      for g, names in groups.items()})
            r.update({f"error[{s}]": p.errors.get(s, math.inf) for s in self.signals})
            rows.append(r)
        return rows

    def columns(self) -> list[str]:
        return (["method", "setting_name", "setting", "status", "cpu_time", "steps", "error", "resolved"]
                + [f"error_{g.split()[0]}" for g in signal_groups(self.signals)]
                + [f"error[{s}]" for s in self.signals] + ["message"])

    def cheapest(self, error: float) -> PrecisionPoint | None:
        """The cheapest successful run with error at most ``error``."""
        ok = [p for p in self.points if p.status == "ok" and p.error <= error]
        return min(ok, key=lambda p: p.cpu_time) if ok else None


def sweep_settings(method: Method, model, tolerances, steps, budget, adaptive: Callable[[str], bool],
                   **common):
    """The (setting_name, value, RunSettings) of one method's sweep.

    ``common``: RunSettings fields shared by every run (``t_end``, ``output_step``).
    """
    if adaptive(method.integrator):
        values = tuple(tolerances or DEFAULT_TOLERANCES)
        return [("tolerance", float(v), method.settings(tolerance=float(v), max_cpu_time=budget, **common))
                for v in values]
    if steps is None:
        h0 = float(getattr(getattr(model, "simulation", None), "step", 1e-3))
        steps = [h0 * f for f in DEFAULT_STEP_FACTORS]
    return [("step", float(v), method.settings(step=float(v), max_cpu_time=budget, **common)) for v in steps]


def study_end_time(model, t_end: float | None) -> float | None:
    """The end time [s] of a study's runs: ``t_end`` if given, else the model file's
    ``[outputs] study_t_end`` (a long scene's studies need not run all of it) capped at
    ``[simulation] t_end``, else None (the runs keep ``[simulation] t_end``)."""
    if t_end is not None:
        return t_end
    study = getattr(getattr(model, "outputs", None), "study_t_end", None)
    sim = getattr(getattr(model, "simulation", None), "t_end", None)
    return min(study, sim) if study is not None and sim is not None else study


def default_reference_settings(model, tolerances, reference: str | Method | None = None,
                               reference_tolerance: float | None = None,
                               budget: float = math.inf, **common) -> tuple[RunSettings, RunSettings]:
    """Reference and check settings.

    The method is ``reference``, else the model's own integrator if it is one of
    ``CONVERGENT_REFERENCES`` (the scene's author chose one that copes with the
    scene), else ``DEFAULT_REFERENCE``; the tolerance ``REFERENCE_FACTOR`` x the
    tightest swept tolerance (floored at ``REFERENCE_MIN_TOLERANCE``), the check 10 x
    looser.
    """
    if reference is None:
        own = getattr(getattr(model, "simulation", None), "integrator", None)
        reference = own if own in CONVERGENT_REFERENCES else DEFAULT_REFERENCE
    m = parse_method(reference)
    tol = reference_tolerance
    if tol is None:
        tol = max(REFERENCE_MIN_TOLERANCE, min(tolerances or DEFAULT_TOLERANCES) * REFERENCE_FACTOR)
    return (m.settings(tolerance=float(tol), max_cpu_time=budget, **common),
            m.settings(tolerance=float(tol) * 10.0, max_cpu_time=budget, **common))


def precision_study(model, *, integrators: Sequence[str | Method], tolerances: Sequence[float] | None = None,
                    steps: Sequence[float] | None = None, signals: Sequence[str] | None = None,
                    runner: Callable = simulator_runner, reference: str | Method | None = None,
                    reference_tolerance: float | None = None, cache_dir=None, budget: float = 120.0,
                    adaptive: Callable[[str], bool] = is_adaptive, name: str | None = None,
                    max_reference_error: float = 1e-3, reference_budget: float | None = None,
                    output_step: float | None = None, t_end: float | None = None,
                    runs: StudyRuns | None = None,
                    reference_target: float | None = REFERENCE_TARGET) -> PrecisionStudy:
    """Run the work-precision sweep.

    Parameters
    ----------
    model
        What ``runner`` runs (a ``ModelSpec`` for the default runner).
    integrators
        Methods (``"gen-alpha"``, ``"rk45-index1:stabilization=baumgarte"``, ...).
    tolerances, steps
        Sweep of adaptive methods [-] and of fixed-step methods [s].
    signals
        Scored signals (default: every signal the model records).
    runner
        ``runner(model, RunSettings) -> RunOutcome``.
    reference, reference_tolerance
        Reference method and tolerance (:func:`default_reference_settings`).
    cache_dir
        Directory of cached references (None: not cached).
    budget
        CPU budget [s] of each swept run.
    max_reference_error
        Largest accepted self error of the reference (relative).
    reference_budget
        CPU budget [s] of each reference run (default 10 x ``budget``).
    reference_target
        Self error [-] the default reference is tightened to (:data:`REFERENCE_TARGET`;
        ``metrics.tightened_reference``: a tenth of the tolerance a pass, down to
        :data:`REFERENCE_MIN_TOLERANCE`); None, or a ``reference_tolerance`` given, keeps
        the first reference.
    output_step, t_end
        Sample spacing and end time [s] of every run (default the model's; the end time's
        default is ``[outputs] study_t_end`` if the model file gives one, else
        ``[simulation] t_end``); the adaptive methods stop at every sample, so a fine
        spacing caps their steps.
    runs
        Where the swept runs go (:class:`~flexsim.studies.executor.StudyRuns`: workers,
        scheduler, per-run cache, resume); default: in this process, one after the other.
    """
    t_end = study_end_time(model, t_end)
    common = {"t_end": t_end, "output_step": output_step}
    ref_budget = 10.0 * budget if reference_budget is None else reference_budget
    ref_settings, chk_settings = default_reference_settings(model, tolerances, reference, reference_tolerance,
                                                            ref_budget, **common)
    cache = ReferenceCache(cache_dir)
    ref: Reference = compute_reference(model, runner, ref_settings, chk_settings, signals, cache,
                                       max_reference_error)
    if reference_tolerance is None and reference_target is not None:
        ref = tightened_reference(model, runner, ref, cache, reference_target, REFERENCE_MIN_TOLERANCE)
    names = tuple(ref.self_error)
    sweep = [(m, sname, value, s) for m in map(parse_method, integrators)
             for sname, value, s in sweep_settings(m, model, tolerances, steps, budget, adaptive, **common)]
    runs = study_runs(runs)
    outcomes = runs.run(runner, model, [s for *_, s in sweep], label="precision")
    points = []
    for (m, sname, value, s), out in zip(sweep, outcomes):
        errs = signal_errors(out, ref.outcome, names) if out.ok else {n: math.inf for n in names}
        points.append(PrecisionPoint(m.label, sname, value, out.status, out.message, out.cpu_time,
                                     int(out.stats.get("steps", 0) or 0), errs))
        log.info("%s %s=%g: %s, %.3g s, error %s", m.label, sname, value, out.status, out.cpu_time,
                 fmt_error(worst(errs)))
    model_name = name or scene_name(getattr(model, "path", "model"))
    sim_t_end = getattr(getattr(model, "simulation", None), "t_end", math.nan)
    return PrecisionStudy(model_name, names, tuple(points), ref.settings.label(), ref.floor,
                          dict(ref.self_error), ref.outcome.cpu_time, runs.machine(),
                          float(t_end if t_end is not None else sim_t_end))


def plot_precision(study: PrecisionStudy, path) -> Path:
    """Log-log chart: error against CPU time, one line per method, settings labelled.

    One panel per signal group (:func:`~flexsim.studies.metrics.signal_groups`): the
    mechanism's signals (joints, rigid body motion, forces) and the elastic ones (modal
    coordinates, node displacements), each with the worst error of its own signals and
    the reference's self error over them.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = signal_groups(study.signals)
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups) + 1.3, 5.2), squeeze=False,
                             sharex=True)
    failed = [p for p in study.points if p.status != "ok"]
    for ax, (group, names) in zip(axes[0], groups.items()):
        floor = worst({n: study.reference_self_error.get(n, study.reference_floor) for n in names})
        for method in study.methods():
            pts = [p for p in study.points if p.method == method and p.status == "ok"
                   and math.isfinite(p.error)]
            if not pts:
                continue
            # The error is floored at the reference's own error so a run as good as it stays on the chart.
            y = [max(worst({n: p.errors.get(n, math.inf) for n in names}), floor, 1e-16) for p in pts]
            line, = ax.loglog([max(p.cpu_time, 1e-4) for p in pts], y, "o-", label=method)
            for p, yy in zip(pts, y):
                tag = f"{p.setting:.0e}" if p.setting_name == "tolerance" else f"h={p.setting:.0e}"
                ax.annotate(tag, (max(p.cpu_time, 1e-4), yy), textcoords="offset points", xytext=(4, 3),
                            fontsize=7, color=line.get_color())
        if floor > 0:
            ax.axhline(floor, color="grey", ls="--", lw=0.8,
                       label=f"reference self error {fmt_error(floor)} ({study.reference})")
        ax.set_xlabel("CPU time [s]")
        ax.set_ylabel("max error / signal range [-]")
        ax.set_title(f"{group} ({len(names)} signals)", fontsize=10)
    title = f"Work-precision: {study.model}"
    if math.isfinite(study.t_end):
        title += f", 0 .. {study.t_end:g} s"
    if failed:
        title += f"  ({len(failed)} failed runs not drawn)"
    fig.suptitle(title)
    return finish_study_chart(fig, axes[0], path, study, legend_size=7)


def plot_convergence(study: PrecisionStudy, path) -> Path:
    """Log-log chart: error against tolerance for each adaptive method (the work-precision
    study's runs), one panel per signal group as :func:`plot_precision`; the reference's
    check run is drawn at its tolerance with its self error, and the line ``error =
    tolerance`` for scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = signal_groups(study.signals)
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups) + 1.3, 5.2), squeeze=False,
                             sharex=True)
    tols = sorted({p.setting for p in study.points if p.setting_name == "tolerance"})
    check_tol = _check_tolerance(study)
    for ax, (group, names) in zip(axes[0], groups.items()):
        for method in study.methods():
            pts = [p for p in study.points if p.method == method and p.setting_name == "tolerance"
                   and p.status == "ok" and math.isfinite(p.error)]
            if pts:
                ax.loglog([p.setting for p in pts],
                          [max(worst({n: p.errors.get(n, math.inf) for n in names}), 1e-16) for p in pts],
                          "o-", label=method)
        if check_tol is not None:
            own = worst({n: study.reference_self_error.get(n, study.reference_floor) for n in names})
            ax.loglog([check_tol], [max(own, 1e-16)], "k*", ms=10,
                      label=f"reference check {check_tol:.0e} against {study.reference}")
        span = [min(tols + [check_tol or tols[0]]), max(tols)] if tols else []
        if span:
            ax.loglog(span, span, color="grey", ls=":", lw=0.8, label="error = tolerance")
        ax.axhline(1e-7, color="red", ls="--", lw=0.6, label="1e-7 of the range")
        ax.set_xlabel("tolerance (rtol) [-]")
        ax.set_ylabel("max error / signal range [-]")
        ax.invert_xaxis()
        ax.set_title(f"{group} ({len(names)} signals)", fontsize=10)
    title = f"Error against tolerance: {study.model}"
    if math.isfinite(study.t_end):
        title += f", 0 .. {study.t_end:g} s"
    fig.suptitle(title)
    return finish_study_chart(fig, axes[0], path, study, legend_size=7)


def _check_tolerance(study: PrecisionStudy) -> float | None:
    """The tolerance of the reference's check run (10 x the reference's), from its label."""
    for part in study.reference.split():
        if part.startswith("tol="):
            return 10.0 * float(part[4:])
    return None


def convergence_table(study: PrecisionStudy) -> str:
    """Markdown: per adaptive method and tolerance, the worst error of each signal group
    (and the reference check's self error), for docs/convergence-scenes.md."""
    groups = signal_groups(study.signals)
    rows = []
    for p in study.points:
        if p.setting_name != "tolerance":
            continue
        r = {"method": p.method, "tolerance": f"{p.setting:.0e}", "status": p.status,
             "cpu_time": f"{p.cpu_time:.3g}", "steps": p.steps}
        r.update({g: fmt_error(worst({n: p.errors.get(n, math.inf) for n in names})) for g, names in groups.items()})
        rows.append(r)
    check = _check_tolerance(study)
    if check is not None:
        r = {"method": f"{study.reference.split()[0]} (reference check)", "tolerance": f"{check:.0e}",
             "status": "ok", "cpu_time": "-", "steps": "-"}
        r.update({g: fmt_error(worst({n: study.reference_self_error.get(n, math.inf) for n in names}))
                  for g, names in groups.items()})
        rows.append(r)
    cols = ["method", "tolerance", "status", "cpu_time", "steps"] + list(groups)
    return markdown_table(rows, cols, ["method", "tolerance", "status", "CPU [s]", "steps"]
                          + [f"error ({g})" for g in groups])


def write_precision(study: PrecisionStudy, directory, stem: str | None = None) -> dict[str, Path]:
    """Write ``<stem>.png``, ``.csv``, ``.json`` and ``.md`` into ``directory``; returns the paths."""
    directory, stem = study_files(directory, stem, f"precision-{study.model}")
    rows = study.rows()
    paths = {"csv": write_csv(directory / f"{stem}.csv", rows, study.columns()),
             "json": write_json(directory / f"{stem}.json", {
                 "model": study.model, "signals": list(study.signals), "reference": study.reference,
                 "reference_floor": study.reference_floor, "reference_self_error": study.reference_self_error,
                 "reference_cpu_time": study.reference_cpu_time, "machine": study.machine, "t_end": study.t_end,
                 "signal_groups": signal_groups(study.signals), "points": rows})}
    groups = [f"error_{g.split()[0]}" for g in signal_groups(study.signals)]
    md_rows = [{**r, **{k: fmt_error(r[k]) for k in ["error"] + groups}, "cpu_time": f"{r['cpu_time']:.3g}",
                "setting": f"{r['setting']:.0e}"} for r in rows]
    span = f" over 0 .. {study.t_end:g} s" if math.isfinite(study.t_end) else ""
    text = (f"Work-precision of `{study.model}`{span}; reference {study.reference} "
            f"(self error {fmt_error(study.reference_floor)}, worst signal; "
            f"{study.reference_cpu_time:.3g} s CPU); "
            f"machine: {study.machine}\n\n"
            + markdown_table(md_rows, ["method", "setting_name", "setting", "status", "cpu_time", "steps", "error"]
                             + groups, ["method", "swept", "value", "status", "CPU [s]", "steps", "error"]
                             + [f"error ({g[6:]})" for g in groups]))
    from .output import atomic_write_text

    paths["md"] = atomic_write_text(directory / f"{stem}.md", text)
    paths["png"] = plot_precision(study, directory / f"{stem}.png")
    return paths
