"""Plots of recorded signals to PNG (matplotlib, no display needed).

One subplot per signal over time, sharing the time axis; each y label
carries the signal's unit as stored in the results file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from flexsim.errors import ResultsError
from flexsim.results import PNG_SIGNATURE, Results, check_output_path, read_results


def check_plot_output(path: str | os.PathLike, inputs=()) -> Path:
    """The output rule for a PNG: ends in ``.png``, is no input, an existing file there is a PNG."""
    return check_output_path(path, "plot (.png)", inputs=inputs, suffixes=(".png",), signature=PNG_SIGNATURE)


def default_plot_path(results_path: str | os.PathLike) -> Path:
    """``x.results.h5`` -> ``x.results.png`` beside it."""
    return Path(results_path).with_suffix(".png")


def _series(results: Results, name: str) -> tuple[np.ndarray, str, str]:
    """(values (nt, k), label, unit) of a requested signal or a dataset path ``group/name/quantity``."""
    if name in results.signals:
        return results.signals[name][:, None], name, results.units.get(name, "")
    parts = name.strip("/").split("/")
    if len(parts) == 3 and parts[0] in ("bodies", "joints", "forces"):
        kind, item, qty = parts
        holder = {"bodies": results.bodies, "joints": results.joints}.get(kind)
        if kind == "forces" and qty == "value" and item in results.forces:
            data = results.forces[item]
        elif holder is not None and item in holder and getattr(holder[item], qty, None) is not None:
            data = getattr(holder[item], qty)
        else:
            raise ResultsError(f"{results.path}: no dataset /{name.strip('/')} in the file")
        data = np.asarray(data, dtype=float).reshape(len(results.time), -1)
        from flexsim.results import BODY_UNITS

        unit = BODY_UNITS.get(qty, "") if kind == "bodies" else ""
        return data, name.strip("/"), unit
    have = ", ".join(results.signals) or "none"
    raise ResultsError(f"{results.path}: no signal {name!r} (recorded signals: {have}; "
                       "a dataset path like bodies/NAME/position also works)")


def new_figure(n_axes: int):
    """``(figure, axes)``: the empty figure of :func:`plot_signals` for ``n_axes`` signals,
    one subplot each over a shared time axis.

    Made apart so that the plot worker (``cli.plot_worker``) can make it while the run
    integrates: creating the axes and their first ticks is ~0.1 s of the ~0.5 s a plot of six
    signals takes after the run. The PNG is the same either way (the same calls, made earlier).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if n_axes < 1:
        raise ValueError(f"a figure needs at least one signal, got {n_axes}")
    # Fixed margins in inches, not matplotlib's constrained layout: that layout measures every
    # tick label of every subplot and took half the plotting time (six signals: 1.43 -> 0.65
    # CPU-s on a loaded 2-core machine). The y label sits left of tick labels up to ~9
    # characters ("-1.25e-05").
    height = 1.9 * n_axes + 0.8
    fig = Figure(figsize=(8.0, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.95 / 8.0, right=1.0 - 0.15 / 8.0, bottom=0.5 / height,
                        top=1.0 - 0.4 / height, hspace=0.2)
    axes = fig.subplots(n_axes, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def plot_signals(results: Results | str | os.PathLike, output: str | os.PathLike | None = None,
                 signals: Sequence[str] | None = None, *, dpi: int = 120,
                 figure=None) -> Path:
    """Draw signals of a results file to a PNG.

    Parameters
    ----------
    results
        A :class:`~flexsim.results.Results` or the path of a results file.
    output
        PNG file; default: the results file name with ``.png``.
    signals
        Names to draw: requested signal strings, or dataset paths
        (``bodies/NAME/position``: every column in one subplot). Default: every
        recorded signal.
    figure
        An unused ``(figure, axes)`` of :func:`new_figure`, drawn into if it has one axes
        per signal (else a new one is made); each figure serves one PNG.

    Returns
    -------
    Path
        The PNG written (atomically).

    Raises
    ------
    ResultsError
        No signal to draw, or a name the file does not have.
    """
    if not isinstance(results, Results):
        results = read_results(results)
    names = list(results.signals) if not signals else list(signals)
    if not names:
        raise ResultsError(f"{results.path}: no signals to plot (request them in [outputs].signals "
                           "or name datasets explicitly)")
    series = [_series(results, n) for n in names]
    output = check_plot_output(output if output is not None else default_plot_path(results.path),
                               {results.path: "the results file"})

    fits = figure is not None and len(figure[1]) == len(series) and \
        not any(ax.has_data() for ax in figure[1])
    fig, axes = figure if fits else new_figure(len(series))
    for ax, (data, label, unit) in zip(axes, series):
        lines = ax.plot(results.time, data, lw=1.2)
        if len(lines) > 1:
            names = "xyz" if len(lines) == 3 else [str(k + 1) for k in range(len(lines))]
            ax.legend(lines, list(names), fontsize=7, loc="best")
        ax.set_ylabel(f"{label} [{unit}]" if unit and unit != "-" else label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    status = results.stats.status
    title = Path(results.attrs.get("model_path", "") or results.path).name
    if status != "ok":
        title += f"  ({status}: {results.stats.message})" if results.stats.message else f"  ({status})"
    fig.suptitle(title, fontsize=9)

    from fembs_py.files import atomic_output

    with atomic_output(output) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return output
