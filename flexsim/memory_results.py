"""Results kept in memory: the same :class:`~flexsim.results.Results` a results file reads as.

``Model.run(output=None)`` records into a :class:`MemoryWriter` instead of a
:class:`~flexsim.results.ResultsWriter`: the same records, the same signals computed the
same way (``SignalSpec.value`` of the signal's source), float64 arrays of the same shapes,
so the arrays equal those :func:`~flexsim.results.read_results` gives for a file run of the
same model, bit for bit. No file, no lock: for loops over many short runs.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from flexsim import __version__
from flexsim.errors import FlexsimError, ResultsError
from flexsim.results import (
    BODY_UNITS,
    FORMAT_VERSION,
    STATS_FIELDS,
    BodyResults,
    JointResults,
    Results,
    ResultsStats,
    stats_dict,
)

#: ``Results.path`` of results kept in memory.
MEMORY_PATH = Path("<memory>")
_JOINT_KEYS = ("position", "velocity", "reaction")


class MemoryWriter:
    """Collect the output records of a run; :meth:`close` gives the :class:`Results`.

    Parameters
    ----------
    model
        The :class:`~flexsim.model.spec.ModelSpec` (its signals and text).
    """

    def __init__(self, model):
        self.model = model
        self.signals = tuple(model.outputs.signals)
        self._times: list[float] = []
        self._rows: list[dict[str, np.ndarray]] = []
        self._shapes: dict[str, tuple[int, ...]] | None = None
        self.results: Results | None = None

    @property
    def t_last(self) -> float:
        """Time [s] of the last sample (``-inf`` before the first)."""
        return self._times[-1] if self._times else -math.inf

    @property
    def samples(self) -> int:
        return len(self._times)

    def append(self, t: float, record: Mapping[str, Any]) -> None:
        """Keep the sample at time ``t`` [s] (``record``: results path -> array)."""
        t = float(t)
        if not t > self.t_last:
            raise ResultsError(f"{MEMORY_PATH}: sample time {t!r} s is not after the previous {self.t_last!r} s")
        values = {str(k).strip("/"): np.array(v, dtype=float) for k, v in record.items()}
        if self._shapes is None:
            for sig in self.signals:
                if f"signals/{sig.text}" not in values and sig.source not in values:
                    raise ResultsError(f"signal {sig.text!r} needs /{sig.source}, which the simulator "
                                       "does not record")
            self._shapes = {k: v.shape for k, v in values.items()}
        if {k: v.shape for k, v in values.items()} != self._shapes:
            raise ResultsError(f"{MEMORY_PATH}: record at t = {t:.6g} s differs from the first one")
        for sig in self.signals:
            key = f"signals/{sig.text}"
            if key not in values:  # not computed by the simulator: as the file writer computes it
                values[key] = np.asarray(sig.value(values[sig.source]), dtype=float)
        self._times.append(t)
        self._rows.append(values)

    def close(self, stats: Any = None, *, status: str | None = None, message: str | None = None) -> Results:
        """The :class:`Results` of the samples so far, with the run statistics."""
        self.results = self._results(_stats(stats, status, message, self.t_last if self.samples else math.nan))
        return self.results

    def _results(self, stats: ResultsStats) -> Results:
        nt = len(self._times)
        keys = list(self._shapes or ())
        keys += [f"signals/{s.text}" for s in self.signals if f"signals/{s.text}" not in keys]
        arrays = {k: np.array([row[k] for row in self._rows], dtype=float).reshape(
            (nt,) + np.shape(self._rows[0][k]) if nt else (0,)) for k in keys}

        def group(name: str) -> dict[str, dict[str, np.ndarray]]:
            out: dict[str, dict[str, np.ndarray]] = {}
            for k, v in arrays.items():
                parts = k.split("/")
                if len(parts) == 3 and parts[0] == name:
                    out.setdefault(parts[1], {})[parts[2]] = v
            return out

        bodies = {n: BodyResults(n, **{k: v for k, v in d.items() if k in BODY_UNITS})
                  for n, d in group("bodies").items()}
        joints = {n: JointResults(n, **{k: v for k, v in d.items() if k in _JOINT_KEYS})
                  for n, d in group("joints").items()}
        forces = {n: d["value"] for n, d in group("forces").items() if "value" in d}
        empty = np.zeros(0)
        signals = {s.text: arrays.get(f"signals/{s.text}", empty) for s in self.signals}
        units = {s.text: s.unit for s in self.signals}
        labels = {s.text: s.label for s in self.signals}
        attrs = {"model_path": str(self.model.path), "model_toml": self.model.text,
                 "format_version": FORMAT_VERSION, "flexsim_version": __version__,
                 "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
        return Results(MEMORY_PATH, np.array(self._times, dtype=float), bodies, joints, forces, signals,
                       units, labels, stats, attrs)


def _stats(stats: Any, status: str | None, message: str | None, t_reached: float) -> ResultsStats:
    """The run statistics as a results file stores them (numbers, NaN or -1 where missing)."""
    values = {"status": "failed", "message": "", "t_reached": t_reached, **stats_dict(stats)}
    values.update({k: v for k, v in (("status", status), ("message", message)) if v is not None})
    kinds = {f.name: type(f.default) for f in dataclasses.fields(ResultsStats) if f.name in STATS_FIELDS}
    known = {}
    for name in STATS_FIELDS:
        v = values.get(name)
        if kinds[name] is float:
            known[name] = math.nan if v is None else float(v)
        elif kinds[name] is int:
            known[name] = -1 if v is None else int(v)
        else:  # status (no default), message, integrator
            known[name] = "" if v is None else str(v)
    extra = {k: v for k, v in values.items() if k not in STATS_FIELDS}
    return ResultsStats(**known, extra=extra)


def results_dataframe(results: Results):
    """The signals of ``results`` as a :class:`pandas.DataFrame`: index ``time`` [s], one column
    per requested signal (in its SI unit), in the requested order.

    Raises
    ------
    FlexsimError
        pandas is not installed (it is optional: ``pip install pandas``).
    """
    try:
        import pandas as pd
    except ImportError:
        raise FlexsimError("to_dataframe needs pandas, which is not installed (pip install pandas); "
                           "the arrays are in .results.time and .results.signals") from None
    frame = pd.DataFrame({name: np.asarray(v) for name, v in results.signals.items()},
                         index=pd.Index(np.asarray(results.time), name="time"))
    frame.attrs["units"] = dict(results.units)
    return frame
