"""Model order: the smallest model of a scene whose chosen signals have converged.

The search (``order_search``), for the flexible bodies of a model file:

1. The *full* model: every mode the file selects, second-order (geometric
   stiffening) terms on for every flexible body.
2. Second-order terms, per body: the full model is re-run with that body's
   terms off; they *matter* if the signals change by more than ``tol``
   (relative max-norm, ``metrics``). Terms that do not matter stay off.
3. Modes, by frequency: start with no modes at all (each flexible body rigid;
   a body whose zero-mode model does not run starts with its lowest mode),
   then add the lowest-frequency mode not yet in the model, across all
   bodies, one at a time. Stop when adding the next ``patience`` modes changes
   the signals by less than ``tol``; the model before them is the answer.

Every model's error against the full model is reported too, so the chart
(error against model size) shows whether the stopping rule was fooled by a mode
that happens not to be excited.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from flexsim.errors import FlexsimError

from .metrics import signal_errors, signal_groups, worst
from .output import (atomic_write_text, finish_study_chart, fmt_error, machine_info, markdown_table, study_files,
                     write_csv, write_json)
from .executor import StudyRuns, study_runs
from .runs import RunOutcome, RunSettings, checked_signals, scene_name, simulator_runner
from .variants import load_variant, read_model_data, variant_data

log = logging.getLogger(__name__)

#: Default ``tol`` of the search: a change of 1 % of each signal's range counts as converged.
DEFAULT_TOL = 0.01


@dataclass(frozen=True)
class ModeCandidate:
    """One mode a body may keep.

    Attributes
    ----------
    body
        Body name.
    key
        Modal body: the 1-based mode number of its SID file; beam: ``(family, ordinal)``.
    frequency
        Its frequency [Hz] (``sqrt(Ke_ii / Me_ii) / 2 pi``: exact for modal coordinates).
    """

    body: str
    key: object
    frequency: float

    @property
    def label(self) -> str:
        k = f"{self.key[0]}:{self.key[1]}" if isinstance(self.key, tuple) else f"mode {self.key}"
        return f"{self.body} {k} ({self.frequency:.3g} Hz)"


@dataclass(frozen=True)
class ModelOrder:
    """A reduced model: the modes each flexible body keeps and its second-order flag."""

    modes: Mapping[str, tuple]
    second_order: Mapping[str, bool]

    @property
    def size(self) -> int:
        """Total number of modes."""
        return sum(len(v) for v in self.modes.values())

    def describe(self) -> str:
        parts = []
        for b, keys in self.modes.items():
            txt = ", ".join(f"{k[0]}:{k[1]}" if isinstance(k, tuple) else str(k) for k in keys) or "rigid"
            parts.append(f"{b}: [{txt}]{' 2nd-order' if self.second_order.get(b) and keys else ''}")
        return "; ".join(parts)


@dataclass(frozen=True)
class OrderStep:
    """One evaluated model of the search."""

    stage: str            # "full", "first-order <body>", "modes"
    order: ModelOrder
    added: str            # what changed relative to the previous model of its stage
    status: str
    cpu_time: float
    error_vs_full: float  # relative max-norm against the full model
    change: float         # against the previous model of the "modes" stage (nan otherwise)
    #: per signal: the error against the full model and the change (the chart's panels)
    errors_vs_full: Mapping[str, float] = field(default_factory=dict)
    changes: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ModesStudy:
    """Outcome of the model-order search."""

    model: str
    signals: tuple[str, ...]
    tol: float
    steps: tuple[OrderStep, ...]
    chosen: OrderStep
    full: OrderStep
    second_order_matters: Mapping[str, float] = field(default_factory=dict)
    machine: str = ""

    def rows(self) -> list[dict]:
        return [{"stage": s.stage, "size": s.order.size, "model": s.order.describe(), "added": s.added,
                 "status": s.status, "cpu_time": s.cpu_time, "error_vs_full": s.error_vs_full,
                 "change": s.change} for s in self.steps]


def mode_candidates(spec) -> dict[str, list[ModeCandidate]]:
    """Per flexible body of a ModelSpec, its selectable modes in file order with their frequencies."""
    out: dict[str, list[ModeCandidate]] = {}
    for name, body in spec.bodies.items():
        kind = getattr(body, "type", "")
        if kind not in ("modal", "beam"):
            continue
        sid = body.sid
        if sid.nq == 0:
            continue
        k = np.diag(np.asarray(sid.Ke.m0, dtype=float))
        m = np.diag(np.asarray(sid.Me.m0, dtype=float))
        freq = np.sqrt(np.clip(k / m, 0.0, None)) / (2.0 * np.pi)
        if kind == "modal":
            keys = list(body.modes)
        else:
            keys = [(bm.family, int(bm.ordinal)) for bm in body.beam.modes]
        out[name] = [ModeCandidate(name, key, float(f)) for key, f in zip(keys, freq)]
    return out


def order_search(candidates: Mapping[str, Sequence[ModeCandidate]], evaluate: Callable[[ModelOrder], RunOutcome],
                 signals: Sequence[str] | None, tol: float, *, patience: int = 1, full_sweep: bool = False,
                 model: str = "model",
                 evaluate_many: Callable[[Sequence[ModelOrder]], list[RunOutcome]] | None = None,
                 lookahead: int = 1, machine: str | None = None) -> ModesStudy:
    """The search of the module docstring; ``evaluate(order)`` runs one model.

    Parameters
    ----------
    candidates
        Per flexible body, its modes (any order; they are added by frequency).
    signals
        Compared signals (None: every recorded one).
    tol
        Relative max-norm change [-] below which the signals count as converged.
    patience
        Number of successive additions that must each change less than ``tol``.
    full_sweep
        Keep adding modes up to the full model after the answer is found (for the chart).
    evaluate_many
        Runs several models at once (e.g. as tasks on a cluster); default: ``evaluate``
        on each. The full model and its first-order variants go in one batch, the mode
        ladder in batches of ``lookahead`` models, judged in order exactly as one by one
        (models past the answer are run but not reported).
    machine
        The machine line of the study (default :func:`machine_info`).
    """
    if not tol > 0:
        raise FlexsimError(f"tol must be positive, got {tol!r}")
    bodies = list(candidates)
    if not bodies:
        raise FlexsimError("the model has no flexible body with modes: nothing to reduce")
    many = evaluate_many or (lambda orders: [evaluate(o) for o in orders])
    all_on = {b: True for b in bodies}
    full_order = ModelOrder({b: tuple(c.key for c in candidates[b]) for b in bodies}, all_on)
    first_order = [ModelOrder(full_order.modes, {**all_on, b: False}) for b in bodies]
    full_out, *fo_outs = many([full_order] + first_order)
    if not full_out.ok:
        raise FlexsimError(f"the full model failed: {full_out.message}")
    names = checked_signals(full_out.signals, signals)

    def errs(out: RunOutcome, ref: RunOutcome) -> dict[str, float]:
        return signal_errors(out, ref, names) if out.ok else {n: math.inf for n in names}

    def err(out: RunOutcome, ref: RunOutcome) -> float:
        return worst(errs(out, ref))

    full = OrderStep("full", full_order, "all modes, second order", full_out.status, full_out.cpu_time, 0.0,
                     math.nan, {n: 0.0 for n in names})
    steps = [full]
    matters: dict[str, float] = {}
    so = dict(all_on)
    for b, order, out in zip(bodies, first_order, fo_outs):
        per = errs(out, full_out)
        e = worst(per)
        matters[b] = e
        so[b] = not e <= tol
        steps.append(OrderStep(f"first-order {b}", order, f"{b} without second-order terms", out.status,
                               out.cpu_time, e, math.nan, per))
    ladder = sorted((c for b in bodies for c in candidates[b]), key=lambda c: c.frequency)
    kept: dict[str, list] = {b: [] for b in bodies}

    def current() -> ModelOrder:
        return ModelOrder({b: tuple(kept[b]) for b in bodies}, dict(so))

    order, added = current(), "no modes (rigid)"
    out, = many([order])
    if not out.ok:
        # Zero modes does not hold for some body: start from every body's lowest mode.
        log.info("the rigid model failed (%s); starting from each body's lowest mode", out.message)
        steps.append(OrderStep("modes", order, added, out.status, out.cpu_time, math.inf, math.nan,
                               {n: math.inf for n in names}))
        for b in bodies:
            first = min(candidates[b], key=lambda c: c.frequency)
            kept[b].append(first.key)
            ladder.remove(first)
        order, added = current(), "lowest mode of each body"
        out, = many([order])
    # The ladder's models do not depend on the outcomes: each adds the next mode by frequency.
    upcoming: list[tuple[ModelOrder, str]] = []
    for nxt in ladder:
        kept[nxt.body].append(nxt.key)
        rank = {c.key: c.frequency for c in candidates[nxt.body]}
        kept[nxt.body].sort(key=rank.__getitem__)
        upcoming.append((current(), f"+ {nxt.label}"))
    pending: list[RunOutcome] = []
    prev_out: RunOutcome | None = None
    prev_step: OrderStep | None = None
    chosen: OrderStep | None = None
    first_quiet: OrderStep | None = None
    quiet = 0
    while True:
        changes = errs(prev_out, out) if prev_out is not None and out.ok else {}
        change = worst(changes) if changes else math.nan
        per = errs(out, full_out)
        step = OrderStep("modes", order, added, out.status, out.cpu_time, worst(per), change, per, changes)
        steps.append(step)
        if chosen is None and prev_step is not None:
            if change <= tol:
                quiet += 1
                first_quiet = first_quiet or prev_step
                if quiet >= patience:
                    chosen = first_quiet
            else:
                quiet, first_quiet = 0, None
        if (chosen is not None and not full_sweep) or not upcoming:
            break
        if not pending:
            batch = upcoming[:max(1, int(lookahead))]
            pending = many([o for o, _ in batch])
        prev_out, prev_step = out, step
        (order, added), out = upcoming.pop(0), pending.pop(0)
    if chosen is None:
        # The signals kept changing up to the last mode: the full mode set is needed.
        chosen = steps[-1]
    return ModesStudy(model, tuple(names), float(tol), tuple(steps), chosen, full, matters,
                      machine if machine is not None else machine_info())


def default_signals(spec) -> list[str]:
    """The signals a search compares when none are given: the model's ``[outputs].signals``
    without modal coordinates (``bodies.B.q...``), which change meaning with the mode set.

    Raises
    ------
    FlexsimError
        When no such signal is left (naming the model).
    """
    texts = [s.text for s in spec.outputs.signals]
    kept = [t for t in texts if ".q." not in t and not t.endswith(".q")]
    if not kept:
        raise FlexsimError(f"{spec.path}: no signal to compare: [outputs].signals holds "
                           f"{', '.join(texts) or 'none'} (modal coordinates are left out, they change meaning "
                           f"with the mode set); give --signals")
    return kept


def modes_study(model_path, *, signals: Sequence[str], tol: float = DEFAULT_TOL, settings: RunSettings | None = None,
                runner: Callable = simulator_runner, workdir=None, patience: int = 1,
                full_sweep: bool = False, bodies: Sequence[str] | None = None, budget: float = 120.0,
                runs: StudyRuns | None = None) -> ModesStudy:
    """The model-order search on a model file.

    Parameters
    ----------
    model_path
        The model file; variants are written into ``workdir`` (a temporary directory if None).
    signals
        Signals that must converge (any signal string of the model format).
    tol
        Relative change [-] (max-norm over the run / signal range); default
        :data:`DEFAULT_TOL` = 0.01, i.e. 1 % of each signal's range.
    settings
        Run settings of every model (default: the file's ``[simulation]``).
    bodies
        Flexible bodies to reduce (default: all); the others keep the file's modes.
    budget
        CPU budget [s] of each run unless ``settings`` sets one.
    runs
        Where the runs go (:class:`~flexsim.studies.executor.StudyRuns`); on a cluster
        the mode ladder runs as many models ahead as there are workers.
    """
    import tempfile

    model_path = Path(model_path)
    data = read_model_data(model_path)
    workdir = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="flexsim-modes-"))
    base = load_variant(model_path, variant_data(data, signals=list(signals)), workdir)
    cands = mode_candidates(base)
    if bodies is not None:
        unknown = [b for b in bodies if b not in cands]
        if unknown:
            raise FlexsimError(f"{model_path}: {unknown} are not flexible bodies with modes; "
                               f"flexible: {', '.join(cands) or '(none)'}")
        cands = {b: cands[b] for b in bodies}
    settings = settings or RunSettings()
    if settings.max_cpu_time is None:
        settings = dataclasses.replace(settings, max_cpu_time=float(budget))

    def variant(order: ModelOrder):
        changes = {b: body_changes(data["bodies"][b], base.bodies[b], order.modes[b], order.second_order[b])
                   for b in order.modes}
        return load_variant(model_path, variant_data(data, signals=list(signals), bodies=changes), workdir)

    runs = study_runs(runs)

    def evaluate_many(orders: Sequence[ModelOrder]) -> list[RunOutcome]:
        return runs.run_pairs(runner, [(variant(o), settings) for o in orders], label="modes")

    with runs:
        study = order_search(cands, lambda o: evaluate_many([o])[0], signals, tol, patience=patience,
                             full_sweep=full_sweep, model=scene_name(model_path), evaluate_many=evaluate_many,
                             lookahead=runs.slots)
    return dataclasses.replace(study, machine=runs.machine())


def body_changes(table: Mapping, spec, keys: Sequence, second_order: bool) -> dict:
    """Model-file keys of a body that keeps modes ``keys`` (``ModeCandidate.key``) and the flag."""
    out: dict = {"second_order": bool(second_order)}
    damping = table.get("damping")
    if spec.type == "modal":
        full = list(spec.modes)
        out["modes"] = [int(k) for k in keys]
        if isinstance(damping, list):
            out["damping"] = [damping[full.index(k)] for k in keys]
        return out
    fams = dict(table.get("modes", {"bending_xz": [1]}))
    new = {fam: [o for o in ords if (fam, o) in set(keys)] for fam, ords in fams.items()}
    out["modes"] = new
    if isinstance(damping, dict):
        out["damping"] = {fam: [z for o, z in zip(fams[fam], lst) if (fam, o) in set(keys)]
                          for fam, lst in damping.items() if fam in fams}
    return out


def plot_modes(study: ModesStudy, path) -> Path:
    """Error against the full model and change per added mode, against model size; one
    panel per signal group (mechanism, elastic: :func:`~flexsim.studies.metrics.signal_groups`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ladder = [s for s in study.steps if s.stage == "modes"]
    groups = signal_groups(study.signals)
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups) + 1.3, 5.0), squeeze=False)
    floor = 1e-12
    x = [s.order.size for s in ladder]

    def of(values: Mapping[str, float], total: float, names) -> float:
        # per-group worst; steps stored without per-signal values keep their overall number
        v = worst({n: values[n] for n in names if n in values}) if values else total
        return max(v, floor) if math.isfinite(v) else np.nan

    for ax, (group, names) in zip(axes[0], groups.items()):
        ax.semilogy(x, [of(s.errors_vs_full, s.error_vs_full, names) for s in ladder], "o-",
                    label="error against the full model")
        ax.semilogy(x, [of(s.changes, s.change, names) for s in ladder], "s--",
                    label="change from the previous model")
        for s in ladder:
            y = of(s.errors_vs_full, s.error_vs_full, names)
            if s.added.startswith("+ ") and math.isfinite(y):
                ax.annotate(s.added[2:], (s.order.size, y), fontsize=6, textcoords="offset points",
                            xytext=(3, 4), rotation=20)
        for s in (s for s in study.steps if s.stage.startswith("first-order")):
            ax.semilogy([s.order.size], [of(s.errors_vs_full, s.error_vs_full, names)], "x", ms=9,
                        label=s.added)
        ax.axhline(study.tol, color="grey", ls=":", label=f"tol = {study.tol:g}")
        ax.axvline(study.chosen.order.size, color="green", ls="--", lw=0.8,
                   label=f"chosen: {study.chosen.order.size} modes")
        ax.set_xlabel("model size [number of modes]")
        ax.set_ylabel("max error / signal range [-]")
        ax.set_title(f"{group} ({len(names)})" if len(groups) > 1 else f"Model order: {study.model}",
                     fontsize=10)
    if len(groups) > 1:
        fig.suptitle(f"Model order: {study.model}")
    return finish_study_chart(fig, axes[0], path, study, legend_size=7)


def write_modes(study: ModesStudy, directory, stem: str | None = None) -> dict[str, Path]:
    """Write ``<stem>.csv``, ``.json``, ``.md`` and ``.png`` into ``directory``."""
    directory, stem = study_files(directory, stem, f"modes-{study.model}")
    rows = study.rows()
    cols = ["stage", "size", "model", "added", "status", "cpu_time", "error_vs_full", "change"]
    c, f = study.chosen, study.full
    summary = {"model": study.model, "signals": list(study.signals), "tol": study.tol,
               "chosen": c.order.describe(), "chosen_size": c.order.size, "chosen_cpu_time": c.cpu_time,
               "chosen_error_vs_full": c.error_vs_full, "full": f.order.describe(), "full_size": f.order.size,
               "full_cpu_time": f.cpu_time, "second_order_effect": dict(study.second_order_matters),
               "machine": study.machine, "steps": rows}
    md_rows = [{**r, "cpu_time": f"{r['cpu_time']:.3g}", "error_vs_full": fmt_error(r["error_vs_full"]),
                "change": "-" if math.isnan(r["change"]) else fmt_error(r["change"])} for r in rows]
    text = (f"Model order of `{study.model}` for {', '.join(study.signals)} at tol {study.tol:g}: "
            f"**{c.order.describe()}** ({c.order.size} modes, {c.cpu_time:.3g} s CPU, error against the full "
            f"model {fmt_error(c.error_vs_full)}); full model {f.order.size} modes, {f.cpu_time:.3g} s CPU. "
            f"Machine: {study.machine}\n\n"
            + markdown_table(md_rows, cols, ["stage", "modes", "model", "change made", "status", "CPU [s]",
                                             "error vs full", "change"]))
    return {"csv": write_csv(directory / f"{stem}.csv", rows, cols),
            "json": write_json(directory / f"{stem}.json", summary),
            "md": atomic_write_text(directory / f"{stem}.md", text),
            "png": plot_modes(study, directory / f"{stem}.png")}
