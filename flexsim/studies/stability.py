"""Stability map: where each method stops giving usable answers, and how it fails.

Every method runs the scene over its settings (tolerances or steps) with a CPU
budget, and each run gets one verdict (checked in this order):

``wrong``          the run stopped on an elastic runaway of a body (the stability monitor,
                   :mod:`flexsim.monitor`): the model, not the method, gives no usable answer;
``divergence``     the run stopped on a non-finite state, a diverged Newton
                   iteration or a singular system, or finished with non-finite signals;
``step-collapse``  the step size controller drove the step below its minimum;
``budget``         the CPU budget was exceeded (the run stops cleanly at that time);
``failed``         any other failure (its message is kept);
``drift``          finished, but the largest position-constraint violation exceeds
                   ``drift_tolerance`` [m or rad];
``wrong``          finished, but the error against the reference exceeds ``wrong_threshold``;
``ok``             none of the above.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from flexsim.errors import FlexsimError
from flexsim.monitor import RUNAWAY

from .executor import StudyRuns, study_runs
from .metrics import ReferenceCache, compute_reference, signal_errors, worst
from .output import (atomic_write_text, fmt_error, machine_info, markdown_table, save_figure, study_files,
                     write_csv)
from .precision import default_reference_settings, study_end_time, sweep_settings
from .runs import Method, RunOutcome, is_adaptive, parse_method, scene_name, simulator_runner

log = logging.getLogger(__name__)

VERDICTS = ("ok", "wrong", "drift", "budget", "step-collapse", "divergence", "failed")
COLORS = {"ok": "#2ca02c", "wrong": "#ff7f0e", "drift": "#9467bd", "budget": "#7f7f7f",
          "step-collapse": "#17becf", "divergence": "#d62728", "failed": "#000000"}
DEFAULT_TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
DEFAULT_STEP_FACTORS = (16.0, 8.0, 4.0, 2.0, 1.0, 0.5)
DEFAULT_WRONG_THRESHOLD = 0.05
DEFAULT_DRIFT_TOLERANCE = 1e-5

_DIVERGENCE = ("non-finite", "diverge", "newton", "numerical failure", "singular", "overflow", "nan")
_COLLAPSE = ("step size underflow", "less than spacing", "step size")


def classify(outcome: RunOutcome, *, errors: Mapping[str, float] | None = None,
             wrong_threshold: float = DEFAULT_WRONG_THRESHOLD,
             drift_tolerance: float = DEFAULT_DRIFT_TOLERANCE, budget: float = math.inf) -> tuple[str, str]:
    """Verdict and reason of one run (module docstring).

    Parameters
    ----------
    errors
        Per-signal errors against a reference (None: ``wrong`` is not judged).
    """
    msg = outcome.message or ""
    low = msg.lower()
    if not outcome.ok:
        if RUNAWAY in low:
            return "wrong", msg
        if "budget" in low:
            return "budget", msg
        if any(k in low for k in _COLLAPSE):
            return "step-collapse", msg
        if any(k in low for k in _DIVERGENCE):
            return "divergence", msg
        return "failed", msg
    bad = [n for n, y in outcome.signals.items() if not np.all(np.isfinite(np.asarray(y, dtype=float)))]
    if bad:
        return "divergence", f"non-finite samples in {', '.join(bad)}"
    if outcome.cpu_time > budget:
        return "budget", f"finished but used {outcome.cpu_time:.3g} s of a {budget:g} s CPU budget"
    drift = float(outcome.stats.get("max_position_drift", 0.0) or 0.0)
    if not drift <= drift_tolerance:
        return "drift", f"constraint drift {drift:.2e} > {drift_tolerance:g}"
    if errors:
        e = worst(errors)
        if not e <= wrong_threshold:
            which = max(errors, key=lambda k: errors[k])
            return "wrong", f"error {fmt_error(e)} ({which}) > {wrong_threshold:g} of the signal range"
        return "ok", f"error {fmt_error(e)}"
    return "ok", msg


@dataclass(frozen=True)
class StabilityCell:
    """One run of the map: method, setting, verdict and why."""

    model: str
    method: str
    setting_name: str
    setting: float
    verdict: str
    reason: str
    cpu_time: float
    t_reached: float
    error: float
    drift: float


@dataclass(frozen=True)
class StabilityMap:
    """Outcome of :func:`stability_study` (one or several scenes)."""

    cells: tuple[StabilityCell, ...]
    budget: float
    drift_tolerance: float
    wrong_threshold: float
    reference: str = ""
    machine: str = ""

    def rows(self) -> list[dict]:
        return [c.__dict__.copy() for c in self.cells]

    def merged(self, other: "StabilityMap") -> "StabilityMap":
        """Both maps' cells in one (the first map's thresholds)."""
        return StabilityMap(self.cells + other.cells, self.budget, self.drift_tolerance, self.wrong_threshold,
                            self.reference, self.machine)

    def limits(self) -> list[dict]:
        """Per scene and method: the loosest setting still ``ok`` and the failure modes seen."""
        out = []
        for key in dict.fromkeys((c.model, c.method) for c in self.cells):
            cells = [c for c in self.cells if (c.model, c.method) == key]
            ok = [c for c in cells if c.verdict == "ok"]
            loosest = max(ok, key=lambda c: c.setting) if ok else None
            fails = sorted({c.verdict for c in cells if c.verdict != "ok"})
            out.append({"model": key[0], "method": key[1], "setting_name": cells[0].setting_name,
                        "loosest_ok": loosest.setting if loosest else math.nan,
                        "cpu_at_loosest_ok": loosest.cpu_time if loosest else math.nan,
                        "failures": ", ".join(fails) or "-"})
        return out


COLUMNS = ["model", "method", "setting_name", "setting", "verdict", "cpu_time", "t_reached", "error", "drift",
           "reason"]


def stability_study(model, *, integrators: Sequence[str | Method], tolerances: Sequence[float] | None = None,
                    steps: Sequence[float] | None = None, signals: Sequence[str] | None = None,
                    runner: Callable = simulator_runner, budget: float = 30.0,
                    drift_tolerance: float = DEFAULT_DRIFT_TOLERANCE,
                    wrong_threshold: float = DEFAULT_WRONG_THRESHOLD, reference: str | Method | None = None,
                    reference_tolerance: float | None = None, use_reference: bool = True, cache_dir=None,
                    adaptive: Callable[[str], bool] = is_adaptive, name: str | None = None,
                    reference_budget: float | None = None, output_step: float | None = None,
                    t_end: float | None = None, max_reference_error: float = 1e-3,
                    runs: StudyRuns | None = None) -> StabilityMap:
    """Sweep each method's settings with a CPU ``budget`` [s] per run and classify every run.

    The reference (for the ``wrong`` verdict) is computed as in the precision
    study (:func:`~flexsim.studies.precision.precision_study` explains the
    parameters); if it cannot be computed the map says so and judges no run ``wrong``.
    ``runs`` says where the runs go (:class:`~flexsim.studies.executor.StudyRuns`).
    """
    common = {"t_end": study_end_time(model, t_end), "output_step": output_step}
    tolerances = tuple(tolerances or DEFAULT_TOLERANCES)
    if steps is None:
        h0 = float(getattr(getattr(model, "simulation", None), "step", 1e-3))
        steps = [h0 * f for f in DEFAULT_STEP_FACTORS]
    model_name = name or scene_name(getattr(model, "path", "model"))
    ref = None
    ref_label = "none"
    if use_reference:
        rs, cs = default_reference_settings(model, tolerances, reference, reference_tolerance,
                                            10.0 * budget if reference_budget is None else reference_budget,
                                            **common)
        try:
            ref = compute_reference(model, runner, rs, cs, signals, ReferenceCache(cache_dir), max_reference_error)
            ref_label = rs.label()
        except FlexsimError as exc:
            log.warning("%s: no reference, 'wrong' is not judged: %s", model_name, exc)
            ref_label = f"unavailable ({exc})"
    sweep = [(m, sname, value, s) for m in map(parse_method, integrators)
             for sname, value, s in sweep_settings(m, model, tolerances, steps, budget, adaptive, **common)]
    runs = study_runs(runs)
    outcomes = runs.run(runner, model, [s for *_, s in sweep], label=f"stability {model_name}")
    cells = []
    for (m, sname, value, s), out in zip(sweep, outcomes):
        errs = None
        if ref is not None and out.ok:
            errs = signal_errors(out, ref.outcome, tuple(ref.self_error))
        verdict, reason = classify(out, errors=errs, wrong_threshold=wrong_threshold,
                                   drift_tolerance=drift_tolerance, budget=budget)
        cells.append(StabilityCell(model_name, m.label, sname, value, verdict, reason, out.cpu_time,
                                   out.t_reached, worst(errs) if errs else math.nan,
                                   float(out.stats.get("max_position_drift", math.nan) or 0.0)))
        log.info("%s %s %s=%g: %s (%s)", model_name, m.label, sname, value, verdict, reason)
    return StabilityMap(tuple(cells), budget, drift_tolerance, wrong_threshold, ref_label, runs.machine())


def plot_stability(smap: StabilityMap, path) -> Path:
    """One row per scene and method, one square per setting, coloured by verdict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    keys = list(dict.fromkeys((c.model, c.method, c.setting_name) for c in smap.cells))
    fig, ax = plt.subplots(figsize=(8.0, 1.2 + 0.45 * len(keys)))
    for i, key in enumerate(keys):
        cells = [c for c in smap.cells if (c.model, c.method, c.setting_name) == key]
        ax.scatter([c.setting for c in cells], [i] * len(cells), s=50, marker="s",
                   c=[COLORS.get(c.verdict, "k") for c in cells], edgecolors="k", linewidths=0.5)
    ax.set_xscale("log")
    ax.set_yticks(range(len(keys)))
    ax.set_yticklabels([f"{m} | {meth} ({'tol' if sn == 'tolerance' else 'h [s]'})" for m, meth, sn in keys],
                       fontsize=7)
    ax.set_ylim(-0.7, len(keys) - 0.3)
    ax.invert_yaxis()
    ax.set_xlabel("tolerance [-] or step [s]  (looser to the right)")
    seen = [v for v in VERDICTS if any(c.verdict == v for c in smap.cells)]
    ax.legend(handles=[Patch(color=COLORS[v], label=v) for v in seen], fontsize=7, loc="upper left",
              bbox_to_anchor=(1.0, 1.0))
    budget = f"CPU budget {smap.budget:g} s per run" if math.isfinite(smap.budget) else "CPU budget per scene"
    ax.set_title(f"Stability map ({budget})", fontsize=9)
    ax.grid(True, axis="x", which="both", alpha=0.3)
    fig.text(0.01, 0.005, f"machine: {smap.machine}", fontsize=6)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def write_stability(smap: StabilityMap, directory, stem: str | None = None) -> dict[str, Path]:
    """Write ``<stem>.csv``, ``<stem>.md`` (map and limits) and ``<stem>.png``.

    ``stem`` defaults to ``stability-<first scene>``.
    """
    directory, stem = study_files(directory, stem, f"stability-{smap.cells[0].model}" if smap.cells else "stability")
    rows = smap.rows()
    md_rows = [{**r, "setting": f"{r['setting']:.0e}", "cpu_time": f"{r['cpu_time']:.3g}",
                "error": fmt_error(r["error"]) if math.isfinite(r["error"]) or r["error"] == math.inf else "-"}
               for r in rows]
    lim = [{**r, "loosest_ok": "-" if math.isnan(r["loosest_ok"]) else f"{r['loosest_ok']:.0e}",
            "cpu_at_loosest_ok": "-" if math.isnan(r["cpu_at_loosest_ok"]) else f"{r['cpu_at_loosest_ok']:.3g}"}
           for r in smap.limits()]
    text = (f"Stability map: CPU budget {smap.budget:g} s per run (nan: see each scene), drift tolerance {smap.drift_tolerance:g}, "
            f"'wrong' above {smap.wrong_threshold:g} of the signal range; reference {smap.reference}; "
            f"machine: {smap.machine}\n\n"
            + markdown_table(lim, ["model", "method", "setting_name", "loosest_ok", "cpu_at_loosest_ok", "failures"],
                             ["scene", "method", "swept", "loosest ok", "CPU there [s]", "failure modes seen"])
            + "\n" + markdown_table(md_rows, ["model", "method", "setting", "verdict", "cpu_time", "error", "reason"],
                                    ["scene", "method", "setting", "verdict", "CPU [s]", "error", "reason"]))
    return {"csv": write_csv(directory / f"{stem}.csv", rows, COLUMNS),
            "md": atomic_write_text(directory / f"{stem}.md", text),
            "png": plot_stability(smap, directory / f"{stem}.png")}


def read_stability_csv(paths, budget: float = math.nan, drift_tolerance: float = DEFAULT_DRIFT_TOLERANCE,
                       wrong_threshold: float = DEFAULT_WRONG_THRESHOLD) -> StabilityMap:
    """A map from ``stability-*.csv`` files (e.g. to chart several scenes' maps together)."""
    import csv

    cells = []
    for p in paths:
        with open(p, newline="", encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                cells.append(StabilityCell(r["model"], r["method"], r["setting_name"], float(r["setting"]),
                                           r["verdict"], r["reason"], float(r["cpu_time"]), float(r["t_reached"]),
                                           float(r["error"]), float(r["drift"])))
    return StabilityMap(tuple(cells), budget, drift_tolerance, wrong_threshold, "per scene", machine_info())
