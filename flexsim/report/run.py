"""``write_report(results)``: one self-contained HTML page of a run.

Sections: the run's summary (model, status and message, time reached, integrator and its
settings, steps, rejections, Newton iterations, CPU time, machine), the 3D animation
(:mod:`flexsim.report.scene3d`, :mod:`flexsim.report.viewer`), interactive plots of every
recorded signal and dataset grouped by joint, body and force element, and each flexible
body's SID summary (mass, modes with frequencies, the full-FE validation table when the SID
has one). A failed or interrupted run gets a banner with its message and the data up to
where it stopped.
"""

from __future__ import annotations

import logging
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from flexsim.errors import FlexsimError, ResultsError

from .page import check_html_output, esc, figure_block, page, table, typed, write_page
from .scene3d import FRAME_BYTES, MAX_FRAMES, scene_payload
from .viewer import VIEWER_JS, scene_section

log = logging.getLogger(__name__)

#: Pixel columns a plot's line is decimated to: a wide screen's plot area (a 1920 px window
#: less the margins). A longer line keeps, per column, its smallest and largest sample (and
#: the first and last), so what the screen shows, peaks included, is unchanged.
PLOT_COLUMNS = 1600

#: Largest number of points per plotted line: two per pixel column and the two ends.
MAX_SAMPLES = 2 * PLOT_COLUMNS + 2

#: Colours of the columns of one dataset (x, y, z, ...), cycled.
COLUMN_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")


@dataclass(frozen=True)
class ReportResult:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    output
        The page.
    size
        Its size [bytes].
    n_frames
        Frames of the 3D animation (0: no 3D view, see ``scene_note``).
    n_plots
        Interactive figures in the page (the 3D view not counted).
    status
        The run's status (``"ok"``, ``"failed"``, ...).
    scene_note
        Why the page has no 3D view (empty when it has one).
    """

    output: Path
    size: int
    n_frames: int
    n_plots: int
    status: str
    scene_note: str = ""


def default_report_path(results: str | os.PathLike) -> Path:
    """``x.results.h5`` -> ``x.html`` beside it."""
    results = Path(results)
    stem = results.name
    for suffix in (".h5", ".results"):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
    return results.with_name(stem + ".html")


def decimation_indices(values: np.ndarray, max_samples: int = MAX_SAMPLES) -> np.ndarray:
    """Sample indices that keep the shape of a long line: each bucket's min and max.

    Parameters
    ----------
    values
        One column, (nt,).
    max_samples
        Largest number of indices returned (>= 4); the first and last sample are kept.

    Returns
    -------
    numpy.ndarray
        Increasing indices into ``values``.
    """
    nt = len(values)
    if nt <= max_samples:
        return np.arange(nt)
    buckets = max(1, (max_samples - 2) // 2)
    width = -(-nt // buckets)
    padded = np.full(buckets * width, np.nan)
    padded[:nt] = values
    safe = np.where(np.isfinite(padded), padded, np.nan).reshape(buckets, width)
    base = np.arange(buckets) * width
    with np.errstate(all="ignore"):
        filled_lo = np.where(np.isnan(safe), np.inf, safe)
        filled_hi = np.where(np.isnan(safe), -np.inf, safe)
    lo = base + np.argmin(filled_lo, axis=1)
    hi = base + np.argmax(filled_hi, axis=1)
    idx = np.unique(np.concatenate([[0, nt - 1], np.minimum(lo, nt - 1), np.minimum(hi, nt - 1)]))
    return idx


def _columns(name: str, unit: str, data: np.ndarray, quantity: str = "") -> list[tuple[str, str, np.ndarray]]:
    """``(label, panel, column)`` of every column of a dataset.

    ``unit`` is one unit or one per column (comma-separated, as the results file stores them);
    ``panel`` is the y axis title of the subplot the column goes to: ``"quantity [unit]"``, so
    columns of one quantity and unit share a subplot.
    """
    data = np.asarray(data, dtype=float)
    data = data.reshape(data.shape[0], int(np.prod(data.shape[1:], dtype=int)))
    units = [u.strip() for u in unit.split(",")] if unit else [""]
    k = data.shape[1]
    if len(units) != k:
        units = [units[0]] * k
    names = ("x", "y", "z") if k == 3 else tuple(str(i + 1) for i in range(k))
    if quantity == "reaction" and k == 6:  # [F, M] in frame1 axes (docs/results-format.md)
        names = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")

    def panel(u: str) -> str:
        text = f"[{u}]" if u and u != "-" else ""
        return f"{quantity} {text}".strip()

    return [(name if k == 1 else f"{name}[{names[i]}]", panel(units[i]), data[:, i]) for i in range(k)]


def _figure(title: str, time: np.ndarray, series: Sequence[tuple[str, str, np.ndarray]],
            t_stop: float | None, max_samples: int = MAX_SAMPLES) -> dict[str, Any]:
    """One figure: a subplot per panel (shared time axis), a line per column (decimated to
    ``max_samples`` points), legend to toggle."""
    panels = list(dict.fromkeys(p for _, p, _ in series))
    n = len(panels)
    gap = 0.06 if n > 1 else 0.0
    height = (1.0 - gap * (n - 1)) / n
    layout: dict[str, Any] = {
        "title": {"text": esc(title), "font": {"size": 13}}, "hovermode": "x unified",
        "margin": {"l": 70, "r": 20, "t": 40, "b": 40}, "legend": {"font": {"size": 10}},
        "xaxis": {"title": {"text": "time [s]"}, "anchor": f"y{n if n > 1 else ''}"},
    }
    traces = []
    for row, name in enumerate(panels):
        axis = "" if row == 0 else str(row + 1)
        top = 1.0 - row * (height + gap)
        layout[f"yaxis{axis}"] = {"title": {"text": esc(name)}, "domain": [max(top - height, 0.0), top],
                                  "anchor": "x", "exponentformat": "e"}
    if t_stop is not None:
        layout["shapes"] = [{"type": "line", "xref": "x", "yref": "paper", "x0": t_stop, "x1": t_stop,
                             "y0": 0, "y1": 1, "line": {"color": "#d9534f", "dash": "dot"}}]
    for i, (label, name, column) in enumerate(series):
        idx = decimation_indices(column, max_samples)
        axis = panels.index(name)
        # time as float32: 6e-8 relative, far below a pixel of any time axis
        traces.append({"type": "scatter", "mode": "lines", "name": esc(label),
                       "x": typed(time[idx]), "y": typed(column[idx]),
                       "yaxis": "y" if axis == 0 else f"y{axis + 1}",
                       "line": {"width": 1.3, "color": COLUMN_COLORS[i % len(COLUMN_COLORS)]}})
    return {"data": traces, "layout": layout}


def _signal_groups(res) -> dict[str, list[tuple[str, str, np.ndarray]]]:
    """Requested signals grouped by the entity they come from (``joints.crank`` ...)."""
    groups: dict[str, list] = {}
    for name, values in res.signals.items():
        source = str(res.labels.get(name, name))
        parts = name.split(".")
        key = ".".join(parts[:2]) if len(parts) >= 3 and parts[0] in ("joints", "bodies", "forces") else name
        groups.setdefault(key, []).extend(_columns(source if source != name else name, res.units.get(name, ""),
                                                    values))
    return groups


def dataset_units(path: Path) -> dict[str, str]:
    """The ``unit`` attribute of every dataset of a results file (``"joints/crank/position"`` ->
    ``"rad"``); the reader keeps the signals' units only."""
    import h5py

    from flexsim.results import attr_text

    units: dict[str, str] = {}

    def visit(key, obj):
        if isinstance(obj, h5py.Dataset) and "unit" in obj.attrs:
            units[key] = attr_text(obj.attrs["unit"])

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return units


def _dataset_groups(res, units: Mapping[str, str]) -> dict[str, dict[str, list[tuple[str, str, np.ndarray]]]]:
    """Every dataset of the file by kind (joints, bodies, forces) and entity."""
    out: dict[str, dict[str, list]] = {"joints": {}, "bodies": {}, "forces": {}}
    for kind, table, quantities in (("joints", res.joints, ("position", "velocity", "reaction")),
                                    ("bodies", res.bodies, ("position", "velocity", "angular_velocity", "q", "qd"))):
        for name, item in table.items():
            series = []
            for qty in quantities:
                data = getattr(item, qty)
                if data is not None and data.size:
                    series += _columns(qty, units.get(f"{kind}/{name}/{qty}", ""), data, qty.replace("_", " "))
            if series:
                out[kind][name] = series
    for name, data in res.forces.items():
        if data.size:
            out["forces"][name] = _columns("value", units.get(f"forces/{name}/value", ""), data, "value")
    return out


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "n/a" if not math.isfinite(value) else f"{value:.6g}"
    if isinstance(value, (int, np.integer)) and value < 0:
        return "n/a"
    return str(value)


def _simulation_table(model_toml: str) -> Mapping[str, Any]:
    """The ``[simulation]`` table of the stored model text (empty if it cannot be parsed)."""
    try:
        return tomllib.loads(model_toml).get("simulation", {}) if model_toml else {}
    except tomllib.TOMLDecodeError as exc:
        log.warning("the model text stored in the results does not parse (%s); no settings shown", exc)
        return {}


def _run_settings(text) -> dict:
    """The results' ``settings`` attribute (JSON, written by the results writer), or {}."""
    import json

    try:
        value = json.loads(str(text)) if text else {}
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}


def summary_rows(res, machine: str) -> list[tuple[str, str]]:
    """(field, value) rows of the run summary."""
    st = res.stats
    sim = _simulation_table(res.model_toml)
    settings = ", ".join(f"{k} = {v}" for k, v in sim.items() if k != "integrator")
    settings_label = "settings in the model file"
    used = _run_settings(res.attrs.get("settings", ""))
    if used:  # what the run used: the model file's with the command line's / API's changes
        settings_label = "settings of the run"
        settings = ", ".join(f"{k} = {v}" for k, v in used.items()
                             if k != "integrator" and v not in (None, {}, ""))
    t = res.time
    rows = [
        ("model", res.attrs.get("model_path", "") or "(not recorded)"),
        ("results file", str(res.path)),
        ("status", st.status),
        ("message", st.message or "-"),
        ("time reached", f"{_fmt(float(st.t_reached))} s" if math.isfinite(float(st.t_reached))
         else (f"{t[-1]:.6g} s (last sample)" if len(t) else "n/a")),
        ("samples", f"{len(t)}" + (f" (t = {t[0]:g} .. {t[-1]:g} s)" if len(t) else "")),
        ("integrator", st.integrator or str(sim.get("integrator", "")) or "n/a"),
        (settings_label, settings or "n/a"),
        ("steps", _fmt(st.steps)), ("rejected steps", _fmt(st.rejected_steps)),
        ("Newton iterations", _fmt(st.newton_iterations)),
        ("Jacobian evaluations", _fmt(st.jacobian_evaluations)),
        ("max position / velocity drift", f"{_fmt(st.max_position_drift)} / {_fmt(st.max_velocity_drift)}"),
        ("CPU time", f"{_fmt(st.cpu_time)} s"),
        ("machine", machine),
        ("created", res.attrs.get("created", "n/a")), ("flexsim version", res.attrs.get("flexsim_version", "n/a")),
    ]
    rows += [(k, _fmt(v)) for k, v in st.extra.items() if k != "machine" and str(v).strip()]
    return rows


def validation_tables(validation: Mapping[str, np.ndarray]) -> str:
    """The SID's validation arrays as tables: one per array length (modes, load cases, ...)."""
    by_len: dict[int, list[tuple[str, np.ndarray]]] = {}
    for key, value in validation.items():
        arr = np.asarray(value).reshape(-1)
        by_len.setdefault(len(arr), []).append((key, arr))
    out = []
    for n, cols in by_len.items():
        def cell(a, r):
            v = a[r]
            if isinstance(v, bytes):
                return v.decode(errors="replace")
            return f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v)

        numeric = [True] + [np.issubdtype(a.dtype, np.number) for _, a in cols]
        rows = [[r + 1] + [cell(a, r) for _, a in cols] for r in range(n)]
        out.append(table(rows, ["#"] + [k for k, _ in cols], numeric))
    return "".join(out)


def sid_section(name: str, sid) -> str:
    """Mass, modes with frequencies and the validation table of one flexible body's SID."""
    try:
        freqs = sid.eigenfrequencies()
        how = "Ke x = w^2 Me x of the SID"
    except np.linalg.LinAlgError:
        freqs = np.full(sid.nq, np.nan)
        how = "none: Me is not positive definite"
    parts = [f"<h3>{esc(name)}</h3>",
             table([("mass", f"{sid.mass:.6g} kg"),
                    ("centre of mass", " ".join(f"{x:.6g}" for x in sid.center_of_mass) + " m (body frame)"),
                    ("modes", f"{sid.nq} (frequencies: {how})"), ("nodes", str(len(sid.nodes))),
                    ("surface mesh", f"{len(sid.surface.points)} points" if sid.surface is not None else "none")])]
    if sid.nq:
        parts.append(table([(k + 1, f"{f:.6g}", label) for k, (f, label) in enumerate(zip(freqs, sid.ielastq))],
                           ["mode", "f [Hz]", "name"], [True, True, False]))
    if sid.validation:
        parts.append("<p>Validation against the full FE model (written by <code>fembs reduce</code>):</p>")
        parts.append(validation_tables(sid.validation))
    else:
        parts.append('<p class="note">The SID has no validation table.</p>')
    return "\n".join(parts)


def _load_scene(results_path: Path, model_path, scale: float, max_frames: int, frame_bytes: int):
    """(payload or None, model or None, note): the 3D scene, or why there is none."""
    from fembs_py.sid.errors import SIDError
    from flexsim.animation.build import build_scene, load_model_for, read_motion, up_axis

    model = None
    try:
        motion = read_motion(results_path)
        model = load_model_for(motion, model_path)
        scene = build_scene(model, motion)
        return scene_payload(scene, up_axis(model), scale=scale, max_frames=max_frames,
                             frame_bytes=frame_bytes), model, ""
    except (FlexsimError, SIDError, OSError) as exc:
        log.warning("%s: no 3D view: %s", results_path, exc)
        return None, model, str(exc)


def write_report(
    results: str | os.PathLike,
    output: str | os.PathLike | None = None,
    *,
    scale: float = 1.0,
    model_path: str | os.PathLike | None = None,
    max_frames: int = MAX_FRAMES,
    frame_bytes: int = FRAME_BYTES,
    plot_columns: int = PLOT_COLUMNS,
) -> ReportResult:
    """Write the HTML report of a results file.

    Parameters
    ----------
    results
        The HDF5 results file of ``flexsim run`` (also of a failed or interrupted run).
    output
        The page (``.html``); default: beside the results, ``x.results.h5`` -> ``x.html``.
    scale
        Initial deformation scale K of the 3D view (> 0; the reader changes it in the page).
    model_path
        The model file, if not the one named in the results (moved or renamed).
    max_frames, frame_bytes
        Caps on the 3D animation's frames (:func:`flexsim.report.scene3d.frame_stride`).
    plot_columns
        Pixel columns the plots' lines are decimated to (min and max per column, >= 1).

    Returns
    -------
    ReportResult

    Raises
    ------
    ResultsError
        ``results`` is missing or not a flexsim results file (the message names it), or the
        output may not be written there (a directory, an input, a file of another kind).
    FlexsimError
        Plotly is missing, or ``scale`` is not a positive number.
    """
    from flexsim.results import read_results, results_file_problem
    from flexsim.machine import machine_info

    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0.0):
        raise FlexsimError(f"deformation scale must be a positive finite number, got {scale!r}")
    if not (isinstance(plot_columns, int) and plot_columns >= 1):
        raise FlexsimError(f"plot columns must be a positive integer, got {plot_columns!r}")
    max_samples = 2 * plot_columns + 2
    results = Path(results)
    problem = results_file_problem(results) if results.is_file() else None
    if problem is not None:
        raise ResultsError(f"{results}: not a flexsim results file: it {problem} "
                           "(results files are written by 'flexsim run')")
    res = read_results(results)
    out = check_html_output(output if output is not None else default_report_path(results),
                            {results: "the results file"})
    machine = str(res.attrs.get("machine", "") or res.stats.extra.get("machine", "")) or \
        f"not recorded in the results file; this page was written on {machine_info()}"
    payload, model, note = _load_scene(results, model_path, scale, max_frames, frame_bytes)

    title = Path(res.attrs.get("model_path", "") or results).name
    body = [f"<h1>flexsim run: {esc(title)}</h1>"]
    st = res.stats
    stopped = st.status != "ok"
    t_stop = float(res.time[-1]) if stopped and len(res.time) else None
    if stopped:
        body.append(f'<div class="failed" id="flexsim-failure"><b>Run {esc(st.status)}</b>: '
                    f"{esc(st.message or 'no message')}. The data below go up to t = "
                    f"{(res.time[-1] if len(res.time) else float('nan')):.6g} s, the last recorded sample "
                    "(dotted red line in the plots).</div>")
    body.append("<h2>Summary</h2>")
    body.append(table(summary_rows(res, machine)))

    body.append("<h2>3D animation</h2>")
    n_frames = 0
    scripts = []
    if payload is not None:
        n_frames = payload.n_frames
        body.append(scene_section(payload))
        scripts.append(VIEWER_JS)
    else:
        body.append(f'<p class="note" id="flexsim-no-scene">No 3D view: {esc(note)}</p>')

    n_plots = 0
    groups = _signal_groups(res) if len(res.time) else {}
    if groups:
        body.append("<h2>Requested signals</h2>")
        for key, series in groups.items():
            body.append(figure_block(_figure(key, res.time, series, t_stop, max_samples), f"plot-{n_plots}",
                                     260 + 60 * len({p for _, p, _ in series})))
            n_plots += 1
    datasets = _dataset_groups(res, dataset_units(results)) if len(res.time) else \
        {"joints": {}, "bodies": {}, "forces": {}}
    for kind, title_kind in (("joints", "Joints"), ("bodies", "Bodies"), ("forces", "Force elements")):
        entities = datasets[kind]
        if not entities:
            continue
        body.append(f"<h2>{title_kind}</h2>")
        for name, series in entities.items():
            # folded: drawn when opened (the page's first screen is not held back by them)
            body.append(f'<details class="flexsim-group"><summary>{esc(kind)}.{esc(name)}</summary>')
            body.append(figure_block(_figure(f"{kind}.{name}", res.time, series, t_stop, max_samples),
                                     f"plot-{n_plots}", 240 + 110 * len({p for _, p, _ in series})))
            body.append("</details>")
            n_plots += 1
    if not n_plots:
        body.append('<p class="note">The file holds no recorded samples to plot.</p>')

    if model is not None:
        flexible = [(n, b.sid) for n, b in model.spec.bodies.items() if getattr(b, "type", "") in ("modal", "beam")]
        if flexible:
            body.append("<h2>Flexible bodies (SID)</h2>")
            body += [sid_section(n, sid) for n, sid in flexible]
    if res.model_toml:
        body.append(f"<h2>Model file</h2><details><summary>{esc(title)}</summary><pre>{esc(res.model_toml)}</pre>"
                    "</details>")
    text = page(f"flexsim report: {title}", "\n".join(body), scripts)
    write_page(out, text)
    return ReportResult(out, out.stat().st_size, n_frames, n_plots, st.status, note)
