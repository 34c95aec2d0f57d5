"""Writing study results: CSV, JSON, markdown tables and the machine they ran on.

Every file is written to a temporary name in its directory and renamed, so a
study that is interrupted never leaves a half-written table.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
from pathlib import Path
from typing import Any, Mapping, Sequence


def machine_info() -> str:
    """One line naming the machine: CPU model, core count, OS and Python."""
    from batch_tasks import cpu_model

    cpu = cpu_model()
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return f"{cpu}, {n} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}"


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary name in the same directory."""
    from fembs_py.sid.io import atomic_output

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG via a temporary name."""
    from fembs_py.sid.io import atomic_output

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path


def finish_chart(fig, ax, path: str | os.PathLike, footer: str, legend_size: int = 8) -> Path:
    """Grid, legend and footer (signals, machine) of a study chart; saved as PNG and closed."""
    import matplotlib.pyplot as plt

    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)
    fig.text(0.01, 0.01, footer, fontsize=6)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    out = save_figure(fig, path)
    plt.close(fig)
    return out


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
