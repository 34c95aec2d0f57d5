"""Parameter sweeps: a model file run over a grid (or a zip) of dotted-key values, each point a task.

A point is a set of model-file changes by dotted key (``bodies.rod.damping``,
``forces.spring.stiffness``, ``simulation.tolerance``; the keys of
:meth:`flexsim.Model.with_values`, docs/python-api.md). Every point is validated before any
task starts (a bad key or value is refused naming it), then runs as a task that loads the
model file, applies the changes, writes ``point-NNN.results.h5`` and a small
``point-NNN.json`` (its figures) into the output directory. The summary holds per point
and chosen signal its final, max, min and RMS value [the signal's SI unit], the status and
the CPU time [s] of the task on its worker.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from batch_tasks import TaskOutcome
from fembs_py.sid.errors import SIDError
from flexsim.errors import FlexsimError

from .executor import StudyRuns
from .output import atomic_write_text, markdown_table, save_figure, write_csv

log = logging.getLogger(__name__)

#: The scalar figures of a signal in the summary.
FIGURES = ("final", "max", "min", "rms")
#: Errors that fail one point (recorded with the reason) rather than the sweep.
POINT_ERRORS = (FlexsimError, SIDError, OSError)


def parse_value(text: str) -> Any:
    """A value as TOML reads it (``1e-3``, ``true``, ``[1, 2]``, ``"gen-alpha"``); else the text itself."""
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets and quotes (``1,2`` -> two values, ``[1,2],[3,4]`` -> two lists)."""
    parts, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    parts.append(cur)
    return parts


def parse_set(text: str) -> tuple[str, list]:
    """``"KEY=V1,V2,..."`` -> ``(KEY, [V1, V2, ...])`` (values as :func:`parse_value`).

    Raises
    ------
    FlexsimError
        Naming the option text: no ``=``, an empty key or an empty value.
    """
    key, eq, rest = str(text).partition("=")
    key = key.strip()
    if not eq or not key:
        raise FlexsimError(f"--set {text!r}: expected KEY=V1,V2,... with KEY a dotted model-file key, "
                           f"e.g. bodies.rod.damping=0.01,0.02")
    raw = _split_top(rest)
    if any(not r.strip() for r in raw):
        raise FlexsimError(f"--set {text!r}: empty value in {rest!r} (values are separated by commas)")
    return key, [parse_value(r) for r in raw]


def sweep_points(sets: Sequence[tuple[str, Sequence]], zipped: bool = False) -> list[dict[str, Any]]:
    """The points of a sweep: the grid of all combinations, or with ``zipped`` the i-th values together.

    Raises
    ------
    FlexsimError
        A key given twice, no key, or (zipped) lists of different lengths, naming them.
    """
    if not sets:
        raise FlexsimError("a sweep needs at least one --set KEY=V1,V2,...")
    keys = [k for k, _ in sets]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise FlexsimError(f"--set: key {', '.join(twice)} given more than once")
    if zipped:
        lengths = {k: len(v) for k, v in sets}
        if len(set(lengths.values())) > 1:
            raise FlexsimError("--zip needs the same number of values for every key; got "
                               + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
        return [dict(zip(keys, vals)) for vals in zip(*(v for _, v in sets))]
    return [dict(zip(keys, vals)) for vals in itertools.product(*(v for _, v in sets))]


@dataclass(frozen=True)
class PointTask:
    """One point: the model file, its changes and where its files go (what travels to a worker)."""

    index: int
    model: str
    changes: Mapping[str, Any]
    signals: tuple[str, ...]
    results: str
    summary: str


@dataclass(frozen=True)
class SweepPoint:
    """Outcome of one point.

    Attributes
    ----------
    index
        Point number (0-based, the order of :func:`sweep_points`).
    values
        The swept keys' values.
    status, message
        ``"ok"`` / ``"failed"`` and why (the simulator's message, or the error of the task).
    cpu_time
        Process CPU time [s] of the task on its worker (model loading included).
    figures
        Per signal, ``{"final", "max", "min", "rms"}`` of its samples [the signal's unit];
        empty for a point that did not run.
    results
        The results file (``""`` if none was written).
    machine
        Where it ran.
    reused
        Taken from an earlier call (``resume``) rather than run.
    """

    index: int
    values: Mapping[str, Any]
    status: str
    message: str
    cpu_time: float
    figures: Mapping[str, Mapping[str, float]]
    results: str
    machine: str = ""
    reused: bool = False

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@dataclass(frozen=True)
class Sweep:
    """Outcome of :func:`run_sweep`."""

    model: str
    keys: tuple[str, ...]
    signals: tuple[str, ...]
    points: tuple[SweepPoint, ...]
    zipped: bool = False
    machine: str = ""
    counts: Mapping[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        c = self.counts
        return f"{c.get('ran', 0)} ran ({c.get('failed', 0)} failed), {c.get('reused', 0)} reused"

    def columns(self) -> list[str]:
        return (["point", *self.keys, "status", "cpu_time", "reused"]
                + [f"{s}:{f}" for s in self.signals for f in FIGURES] + ["message", "results"])

    def rows(self) -> list[dict]:
        rows = []
        for p in self.points:
            r = {"point": p.index, **{k: _show(v) for k, v in p.values.items()}, "status": p.status,
                 "cpu_time": p.cpu_time, "reused": p.reused, "message": p.message, "results": p.results}
            for s in self.signals:
                for f in FIGURES:
                    r[f"{s}:{f}"] = p.figures.get(s, {}).get(f, math.nan)
            rows.append(r)
        return rows


def _show(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool)) else json.dumps(value)


def figures_of(samples: np.ndarray) -> dict[str, float]:
    """Final, max, min and RMS of a signal's samples (NaN for none)."""
    y = np.asarray(samples, dtype=float)
    if y.size == 0:
        return {f: math.nan for f in FIGURES}
    return {"final": float(y[-1]), "max": float(np.max(y)), "min": float(np.min(y)),
            "rms": float(np.sqrt(np.mean(y * y)))}


def run_point(task: PointTask) -> dict:
    """The task of a point: load, change, run into its results file, write its summary JSON."""
    from .executor import cached_model

    changes = {**task.changes, "outputs.signals": list(task.signals), "outputs.plot": False}
    model = cached_model(task.model).with_values(changes)
    res = model.run(task.results, plot=False)
    results = res.results
    figs = {s: figures_of(results.signal(s)) for s in task.signals}
    out = {"index": task.index, "changes": _jsonable(task.changes), "status": res.status, "message": res.message,
           "figures": figs, "results": str(task.results)}
    atomic_write_text(task.summary, json.dumps(out, indent=1))
    return out


def _jsonable(changes: Mapping[str, Any]) -> dict:
    return json.loads(json.dumps(dict(changes), default=str))


def _reusable(task: PointTask) -> dict | None:
    """The summary an earlier call wrote for this very point, if its results file is there too."""
    try:
        data = json.loads(Path(task.summary).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if data.get("changes") != _jsonable(task.changes) or not Path(task.results).is_file():
        return None
    return data


def point_problems(item: tuple) -> list:
    """The task that checks a chunk of points: ``(model file, signals, [(index, changes), ...])``
    -> ``[(index, reason, path, key), ...]`` of the points the model format refuses (none: ``[]``)."""
    from flexsim.errors import ModelFileError

    from .executor import cached_model

    path, names, chunk = item
    base = cached_model(path)
    bad = []
    for i, p in chunk:
        try:
            base.with_values({**p, "outputs.signals": list(names), "outputs.plot": False})
        except ModelFileError as exc:
            bad.append((i, exc.reason, None if exc.path is None else str(exc.path), exc.key))
    return bad


def check_points(model_path, points: Sequence[Mapping[str, Any]], signals: Sequence[str] | None,
                 runs: StudyRuns | None = None):
    """Validate every point (and the signals) on the model before any task; the signals to record.

    On a cluster (``runs`` not in process) the points are checked in one chunk per worker,
    each worker loading the model once (:func:`~flexsim.studies.executor.cached_model`), so
    checking a large sweep of a model with SID files (0.6 s a point for ``examples/engine``)
    is not a serial part of the sweep; in process they are checked here.

    Raises
    ------
    ModelFileError
        Naming the key (and the values of the first point, in order, that the model format refuses).
    """
    from flexsim.errors import ModelFileError

    from .executor import cached_model

    base = cached_model(model_path)
    names = list(signals) if signals else [s.text for s in base.spec.outputs.signals]
    if not names:
        raise FlexsimError(f"{model_path}: the model records no signal ([outputs].signals); give --signals")
    indexed = list(enumerate(points))
    path = str(Path(model_path).absolute())
    if runs is None or runs.parallel.in_process or len(points) < 2:
        bad = point_problems((path, names, indexed))
    else:
        n = max(1, min(len(indexed), runs.slots))
        chunks = [(path, names, indexed[k::n]) for k in range(n)]
        bad = [b for o in runs.pool.map(point_problems, chunks, label="sweep check") for b in o.value]
    if bad:
        i, reason, where_path, key = min(bad, key=lambda b: b[0])
        where = ", ".join(f"{k}={_show(v)}" for k, v in points[i].items())
        raise ModelFileError(f"sweep point {where}: {reason}", where_path, key)
    return names


def run_sweep(model_path, sets: Sequence[tuple[str, Sequence]], directory, *, zipped: bool = False,
              signals: Sequence[str] | None = None, runs: StudyRuns | None = None) -> Sweep:
    """Run a model file over the points of ``sets`` as tasks.

    Parameters
    ----------
    model_path
        The model file.
    sets
        ``[(dotted key, [values...]), ...]`` (:func:`parse_set`).
    directory
        Output directory: ``point-NNN.results.h5`` and ``point-NNN.json`` per point.
    zipped
        Points are the i-th values of every key together (else the grid of all combinations).
    signals
        Signals recorded and summarised (default: the model's ``[outputs].signals``).
    runs
        Where the points run (:class:`~flexsim.studies.executor.StudyRuns`: workers,
        scheduler); with ``runs.resume`` a point whose files an earlier call left is reused.
    """
    from .runs import scene_name

    runs = runs if runs is not None else StudyRuns()
    points = sweep_points(sets, zipped)
    names = check_points(model_path, points, signals, runs)
    directory = Path(directory).absolute()
    directory.mkdir(parents=True, exist_ok=True)
    model_abs = str(Path(model_path).absolute())
    tasks = [PointTask(i, model_abs, p, tuple(names), str(directory / f"point-{i:03d}.results.h5"),
                       str(directory / f"point-{i:03d}.json")) for i, p in enumerate(points)]
    done: dict[int, SweepPoint] = {}
    for t in tasks:
        old = _reusable(t) if runs.resume else None
        if old is not None:
            done[t.index] = SweepPoint(t.index, points[t.index], old["status"], old["message"],
                                       float(old.get("cpu_time", math.nan)), old["figures"], old["results"],
                                       old.get("machine", ""), True)
    todo = [t for t in tasks if t.index not in done]
    counts = {"ran": 0, "failed": 0, "reused": len(done)}

    def arrived(o: TaskOutcome) -> None:
        t = todo[o.index]
        if o.ok:
            v = o.value
            p = SweepPoint(t.index, points[t.index], v["status"], v["message"], o.cpu_time, v["figures"],
                           v["results"], o.machine)
            # the summary on disk gets the task's CPU time and machine too (for --resume)
            atomic_write_text(t.summary, json.dumps({**v, "cpu_time": o.cpu_time, "machine": o.machine}, indent=1))
        else:
            p = SweepPoint(t.index, points[t.index], "failed", o.error or "failed", o.cpu_time, {}, "", o.machine)
        done[t.index] = p
        counts["ran"] += 1
        counts["failed"] += not p.ok
        runs.count(o, p.ok)
        log.info("point %d %s: %s", t.index, dict(points[t.index]), p.status)

    runs.pool.map(run_point, todo, errors=POINT_ERRORS, label="sweep", on_result=arrived)
    return Sweep(scene_name(model_path), tuple(k for k, _ in sets), tuple(names),
                 tuple(done[i] for i in range(len(tasks))), zipped, runs.machine(), counts)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def plot_sweep(sweep: Sweep, signal: str, path) -> Path:
    """One panel per figure (final, max, min, RMS) of ``signal`` over the first swept key.

    The first key is the x axis (its values when they are numbers, log-scaled when they
    span more than a factor 50, else one tick per value); a grid over more keys draws one
    line per combination of the others. Failed points are left out and counted in the title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = list(sweep.points)
    key, rest = sweep.keys[0], sweep.keys[1:]
    firsts = list(dict.fromkeys(_show(p.values[key]) for p in pts))
    numeric = all(_is_number(p.values[key]) for p in pts)

    def xpos(p) -> float:
        return float(p.values[key]) if numeric else float(firsts.index(_show(p.values[key])))

    groups: dict[tuple, list] = {}
    for p in pts:
        tag = () if sweep.zipped else tuple(_show(p.values[k]) for k in rest)
        groups.setdefault(tag, []).append(p)
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.4), sharex=True)
    for ax, f in zip(axes.flat, FIGURES):
        for tag, members in groups.items():
            members = sorted(members, key=xpos)
            y = [p.figures.get(signal, {}).get(f, math.nan) if p.ok else math.nan for p in members]
            label = ", ".join(f"{k}={v}" for k, v in zip(rest, tag)) if tag else None
            ax.plot([xpos(p) for p in members], y, "o-", ms=4, label=label)
        ax.set_title(f"{f} of {signal}", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    vals = [xpos(p) for p in pts]
    for ax in axes[1]:
        ax.set_xlabel(key + ("  (zipped with " + ", ".join(rest) + ")" if sweep.zipped and rest else ""), fontsize=8)
        if numeric and min(vals) > 0 and max(vals) / min(vals) > 50:
            ax.set_xscale("log")
        if not numeric:
            ax.set_xticks(range(len(firsts)))
            ax.set_xticklabels([str(v) for v in firsts], fontsize=7)
    if len(groups) > 1:
        axes[0][0].legend(fontsize=6)
    failed = sum(not p.ok for p in pts)
    fig.suptitle(f"Sweep of {sweep.model}" + (f"  ({failed} failed points not drawn)" if failed else ""), fontsize=9)
    fig.text(0.01, 0.005, f"machine: {sweep.machine}", fontsize=5)
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def _file_stem(signal: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in signal)


def write_sweep(sweep: Sweep, directory, stem: str = "sweep") -> dict[str, Path]:
    """Write ``<stem>.csv``, ``<stem>.md`` and one ``<stem>-<signal>.png`` per signal."""
    directory = Path(directory)
    rows = sweep.rows()
    cols = sweep.columns()
    paths = {"csv": write_csv(directory / f"{stem}.csv", rows, cols)}
    md_cols = ["point", *sweep.keys, "status", "cpu_time"] + [f"{s}:{f}" for s in sweep.signals for f in FIGURES]
    md_rows = [{**r, "cpu_time": f"{r['cpu_time']:.3g}",
                **{c: f"{r[c]:.6g}" for c in md_cols if ":" in c}} for r in rows]
    failed = [f"- point {p.index}: {p.message}" for p in sweep.points if not p.ok]
    text = (f"Sweep of `{sweep.model}` over {', '.join(sweep.keys)} ({'zipped' if sweep.zipped else 'grid'}, "
            f"{len(sweep.points)} points: {sweep.summary()}); CPU time per point on its worker [s]; "
            f"machine: {sweep.machine}\n\n" + markdown_table(md_rows, md_cols, md_cols)
            + (("\nFailed points:\n\n" + "\n".join(failed) + "\n") if failed else ""))
    paths["md"] = atomic_write_text(directory / f"{stem}.md", text)
    for s in sweep.signals:
        paths[f"png {s}"] = plot_sweep(sweep, s, directory / f"{stem}-{_file_stem(s)}.png")
    return paths
