"""Writing study results: CSV, JSON, markdown tables and the machine they ran on.

Every file is written to a temporary name in its directory and renamed, so a
study that is interrupted never leaves a half-written table.

With ``flexsim study ... --html`` the charts also go into one interactive page: inside
:func:`collecting_charts`, every chart :func:`save_figure` writes as PNG is also kept as a
plotly figure (:func:`chart_figure`, read from the matplotlib axes: lines, scatter points,
annotations, log axes, tick labels), and :func:`write_study_html` writes them, with the
CSV table beside each chart, into ``<stem>.html`` (``flexsim.report.page``: plotly.js inlined).
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from flexsim.machine import machine_info  # noqa: F401  (re-exported: the studies name the machine of their figures)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary name in the same directory."""
    from fembs_py.files import atomic_output

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG via a temporary name (and keep it for the HTML page
    inside :func:`collecting_charts`)."""
    from fembs_py.files import atomic_output

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    charts = _CHARTS.get()
    if charts is not None:
        charts.append((path, chart_figure(fig), [t.get_text() for t in fig.texts if t.get_text()]))
    return path


#: The charts kept for the HTML page while collecting: (PNG path, plotly figures, figure texts).
_CHARTS: contextvars.ContextVar[list | None] = contextvars.ContextVar("flexsim_study_charts", default=None)


@contextlib.contextmanager
def collecting_charts() -> Iterator[list[tuple[Path, list[dict], list[str]]]]:
    """Keep every chart saved inside as plotly figures: yields the list of
    ``(PNG path, [figure per axes], [footer texts])`` that :func:`write_study_html` takes."""
    charts: list = []
    token = _CHARTS.set(charts)
    try:
        yield charts
    finally:
        _CHARTS.reset(token)


_MARKERS = {"o": "circle", "s": "square", "^": "triangle-up", "v": "triangle-down", "D": "diamond",
            "d": "diamond", "x": "x", "+": "cross", "*": "star", ".": "circle", "p": "pentagon", "h": "hexagon"}
_DASHES = {"-": "solid", "--": "dash", ":": "dot", "-.": "dashdot"}


def _axis_layout(ax, which: str) -> dict[str, Any]:
    """A plotly axis from a matplotlib one: title, log scale, text tick labels, inversion."""
    axis = getattr(ax, f"{which}axis")
    out: dict[str, Any] = {"title": {"text": getattr(ax, f"get_{which}label")()}, "exponentformat": "e",
                           "zeroline": False}  # matplotlib draws no zero line
    if getattr(ax, f"get_{which}scale")() == "log":
        out["type"] = "log"
    from matplotlib.ticker import FixedFormatter, FixedLocator, LogFormatter, ScalarFormatter

    labels = [t.get_text() for t in getattr(ax, f"get_{which}ticklabels")()]
    fmt = axis.get_major_formatter()
    text_ticks = isinstance(fmt, FixedFormatter) or (  # set_*ticklabels (FuncFormatter in newer matplotlib)
        isinstance(axis.get_major_locator(), FixedLocator) and not isinstance(fmt, (ScalarFormatter, LogFormatter)))
    if text_ticks and any(labels):
        out["tickvals"] = [float(v) for v in getattr(ax, f"get_{which}ticks")()]
        out["ticktext"] = labels
        out["automargin"] = True
    if axis.get_inverted():
        out["autorange"] = "reversed"
    return out


def chart_figure(fig) -> list[dict[str, Any]]:
    """The plotly figures (one per axes that holds data) of a matplotlib figure.

    Lines keep their label, colour, dash and marker; scatter points are grouped by colour (named
    by the legend entry of that colour); annotations become hover-free text labels.
    """
    from matplotlib.colors import to_hex

    from flexsim.report.page import typed

    figures = []
    for ax in fig.get_axes():
        legend = ax.get_legend()
        names = {}
        if legend is not None:
            handles = getattr(legend, "legend_handles", None)
            if handles is None:  # matplotlib < 3.7
                handles = getattr(legend, "legendHandles", [])
            for handle, text in zip(handles, legend.get_texts()):
                if hasattr(handle, "get_facecolor"):
                    names[to_hex(handle.get_facecolor())] = text.get_text()
        traces = []
        for line in ax.get_lines():
            xy = np.column_stack([np.asarray(line.get_xdata(orig=False), dtype=float),
                                  np.asarray(line.get_ydata(orig=False), dtype=float)])
            if len(xy) == 0:
                continue
            if line.get_transform() != ax.transData:  # axhline/axvline: partly in axes fractions
                fig.canvas.draw_idle()
                xy = ax.transData.inverted().transform(line.get_transform().transform(xy))
            x, y = xy[:, 0], xy[:, 1]
            label = line.get_label()
            mode = "lines" if line.get_linestyle() not in ("None", " ", "") else ""
            marker = _MARKERS.get(str(line.get_marker()))
            if marker:
                mode = f"{mode}+markers" if mode else "markers"
            traces.append({"type": "scatter", "mode": mode or "lines", "name": label,
                           "showlegend": not label.startswith("_"),
                           "x": typed(x, "float64"), "y": typed(y, "float64"),
                           "line": {"color": to_hex(line.get_color()),
                                    "dash": _DASHES.get(line.get_linestyle(), "solid")},
                           "marker": {"symbol": marker or "circle", "size": 7}})
        for coll in ax.collections:
            offsets = np.asarray(coll.get_offsets(), dtype=float).reshape(-1, 2)
            if not len(offsets):
                continue
            colors = np.asarray(coll.get_facecolors()).reshape(-1, 4)
            hexes = [to_hex(c) for c in (colors if len(colors) == len(offsets) else
                                         np.repeat(colors[:1], len(offsets), axis=0))] if len(colors) else \
                ["#1f77b4"] * len(offsets)
            for color in dict.fromkeys(hexes):
                sel = np.array([h == color for h in hexes])
                traces.append({"type": "scatter", "mode": "markers", "name": names.get(color, coll.get_label()),
                               "showlegend": color in names or not coll.get_label().startswith("_"),
                               "x": typed(offsets[sel, 0], "float64"), "y": typed(offsets[sel, 1], "float64"),
                               "marker": {"color": color, "symbol": "square", "size": 11,
                                          "line": {"color": "#000", "width": 0.5}}})
        if not traces:
            continue
        seen = set()
        for trace in traces:  # one legend entry per name (a verdict's points come from many rows)
            trace["legendgroup"] = trace["name"]
            trace["showlegend"] = trace["showlegend"] and trace["name"] not in seen
            seen.add(trace["name"])
        notes = [{"x": float(t.xy[0]), "y": float(t.xy[1]), "text": t.get_text(), "showarrow": False,
                  "font": {"size": 9}, "xanchor": "left", "yanchor": "bottom"}
                 for t in ax.texts if hasattr(t, "xy") and t.get_text()]
        layout = {"title": {"text": ax.get_title(), "font": {"size": 13}}, "hovermode": "closest",
                  "xaxis": _axis_layout(ax, "x"), "yaxis": _axis_layout(ax, "y"),
                  "margin": {"l": 80, "r": 20, "t": 50, "b": 50}, "legend": {"font": {"size": 10}}}
        for note in notes:  # plotly places annotations on log axes by the exponent
            for key, axis in (("x", layout["xaxis"]), ("y", layout["yaxis"])):
                if axis.get("type") == "log" and note[key] > 0:
                    note[key] = math.log10(note[key])
        if notes:
            layout["annotations"] = notes
        figures.append({"data": traces, "layout": layout})
    return figures


def study_html_path(charts: Sequence[tuple[Path, list, list]]) -> Path | None:
    """``<stem>.html`` beside the first chart's ``<stem>.png`` (None without a chart)."""
    return charts[0][0].with_suffix(".html") if charts else None


def write_study_html(path: str | os.PathLike, title: str, charts: Sequence[tuple[Path, list, list]],
                     footer: str = "") -> Path:
    """One self-contained interactive page of a study's charts and their CSV tables.

    Parameters
    ----------
    path
        The page (``.html``).
    title
        Its heading.
    charts
        What :func:`collecting_charts` collected; each chart's ``<stem>.csv`` beside its PNG,
        if there is one, is shown as a table under it.
    footer
        A line under the heading (e.g. the machine the page was written on).
    """
    from flexsim.report.page import check_html_output, esc, figure_block, page, table, write_page

    out = check_html_output(path)
    body = [f"<h1>{esc(title)}</h1>"]
    if footer:
        body.append(f'<p class="note">{esc(footer)}</p>')
    n = 0
    for png, figures, notes in charts:
        body.append(f"<h2>{esc(png.stem)}</h2>")
        for fig in figures:
            rows = len(fig["layout"]["yaxis"].get("ticktext", ()))
            body.append(figure_block(fig, f"chart-{n}", max(420, 120 + 28 * rows)))
            n += 1
        body += [f'<p class="note">{esc(note)}</p>'.replace("\n", "<br>") for note in notes]
        table_path = png.with_suffix(".csv")
        if table_path.is_file():
            with open(table_path, newline="", encoding="utf-8") as fh:
                rows = list(csv.reader(fh))
            if rows:
                body.append(f"<details><summary>{esc(table_path.name)} ({len(rows) - 1} rows)</summary>")
                body.append(table(rows[1:], rows[0]) + "</details>")
        body.append(f'<p class="note">Beside this page: {esc(png.name)} (the same chart as PNG).</p>')
    return write_page(out, page(title, "\n".join(body)))


def finish_chart(fig, ax, path: str | os.PathLike, footer: str, legend_size: int = 8) -> Path:
    """Grid, legend and footer (signals, machine) of a study chart; saved as PNG and closed.

    ``ax``: one axes or a sequence of them (panels, each with its grid and legend)."""
    import matplotlib.pyplot as plt

    for a in np.atleast_1d(ax).ravel():
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=legend_size)
    fig.text(0.01, 0.01, footer, fontsize=6)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def finish_study_chart(fig, ax, path: str | os.PathLike, study, legend_size: int = 8) -> Path:
    """:func:`finish_chart` with the footer every study chart carries: the signals scored
    (``study.signals``) and the machine the study ran on (``study.machine``)."""
    return finish_chart(fig, ax, path, f"signals: {', '.join(study.signals)}\nmachine: {study.machine}",
                        legend_size=legend_size)


def study_files(directory: str | os.PathLike, stem: str | None, default: str) -> tuple[Path, str]:
    """The output directory and file stem of a study's files (``stem`` or ``default``)."""
    return Path(directory), stem or default


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def write_csv(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> Path:
    """Rows (dicts) as CSV with the given columns."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c, "")) for c in columns])
    return atomic_write_text(path, buf.getvalue())


def _json_safe(obj):
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def write_json(path: str | os.PathLike, data: Mapping[str, Any]) -> Path:
    """``data`` as indented JSON; non-finite numbers as ``"inf"`` / null."""
    return atomic_write_text(path, json.dumps(_json_safe(data), indent=2) + "\n")


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
                   headers: Sequence[str] | None = None) -> str:
    """A GitHub-style markdown table."""
    headers = list(headers or columns)
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(_cell(r.get(c, ""))).replace("|", "/") for c in columns) + " |")
    return "\n".join(out) + "\n"


def fmt_error(x: float) -> str:
    """An error for tables: ``3.2e-05``, ``inf`` for a failed run."""
    return "inf" if not math.isfinite(x) else f"{x:.2e}"
