"""Reading a results file into numpy arrays (:func:`read_results`)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from flexsim.errors import ResultsError
from .layout import FORMAT_VERSION, STATS_FIELDS, STR_STATS, BODY_UNITS, attr_text
from .output import lock_path, part_files, part_path


# ====================================================================== reading


@dataclass(frozen=True, eq=False)
class BodyResults:
    """Time histories of one body (None where the file has no such dataset)."""

    name: str
    position: np.ndarray | None = None
    rotation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    q: np.ndarray | None = None
    qd: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class JointResults:
    """Time histories of one joint: coordinates (nt, ndof), rates, reaction (nt, 6)."""

    name: str
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    reaction: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ResultsStats:
    """The ``/stats`` attributes of a results file (``status = "running"`` in a ``.part`` file)."""

    status: str
    message: str = ""
    t_reached: float = float("nan")
    steps: int = -1
    rejected_steps: int = -1
    newton_iterations: int = -1
    jacobian_evaluations: int = -1
    max_position_drift: float = float("nan")
    max_velocity_drift: float = float("nan")
    cpu_time: float = float("nan")
    integrator: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Results:
    """A whole results file, read into memory.

    Attributes
    ----------
    path
        The file.
    time
        Sample times [s], (nt,).
    bodies, joints
        Per-name histories.
    forces
        ``name -> value`` array (nt, k).
    signals
        ``signal string -> (nt,)`` array, in the order requested.
    units
        ``signal string -> unit``.
    stats
        Run statistics.
    attrs
        The root attributes (model_path, model_toml, format_version, created, flexsim_version).
    """

    path: Path
    time: np.ndarray
    bodies: Mapping[str, BodyResults]
    joints: Mapping[str, JointResults]
    forces: Mapping[str, np.ndarray]
    signals: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    labels: Mapping[str, str]
    stats: ResultsStats
    attrs: Mapping[str, str] = field(default_factory=dict)

    @property
    def model_toml(self) -> str:
        """Text of the model file the results came from."""
        return self.attrs.get("model_toml", "")

    def _get(self, kind: str, table: Mapping, name: str):
        if name not in table:
            have = ", ".join(table) or "none"
            raise ResultsError(f"{self.path}: no {kind} {name!r} in the file (have: {have})")
        return table[name]

    def signal(self, name: str) -> np.ndarray:
        """The requested signal ``name`` (as written in ``[outputs].signals``), (nt,)."""
        return self._get("signal", self.signals, name)

    def body(self, name: str) -> BodyResults:
        return self._get("body", self.bodies, name)

    def joint(self, name: str) -> JointResults:
        return self._get("joint", self.joints, name)

    def force(self, name: str) -> np.ndarray:
        return self._get("force element", self.forces, name)


def read_results(path: str | os.PathLike) -> Results:
    """Read a results file (also a ``.part`` file of a run still going or killed).

    Raises
    ------
    ResultsError
        The file is missing, not HDF5, of another format version, or a dataset
        has the wrong length; the message names the file and the dataset.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        hint = ""
        if lock_path(path).is_file() or part_files(path):
            hint = " (a run in progress or a killed one writes a temporary file beside it: " + \
                ", ".join(p.name for p in part_files(path) or [part_path(path)]) + ")"
        raise ResultsError(f"{path}: no such results file{hint}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ResultsError(f"{path}: not a readable HDF5 results file ({exc})") from None
    with f:
        attrs = {k: attr_text(v) for k, v in f.attrs.items()}
        version = attrs.get("format_version", "")
        if not version:
            raise ResultsError(f"{path}: not a flexsim results file (no attribute format_version on '/'; "
                               "results files are written by 'flexsim run')")
        if version.split(".")[0] != FORMAT_VERSION.split(".")[0]:
            raise ResultsError(f"{path}: format_version {version!r} on '/', expected {FORMAT_VERSION}")
        if "time" not in f or not isinstance(f["time"], h5py.Dataset):
            raise ResultsError(f"{path}: dataset /time is missing")
        time = f["time"][()]
        nt = len(time)

        def load(key: str) -> np.ndarray:
            data = f[key][()]
            if data.ndim == 0 or data.shape[0] != nt:
                raise ResultsError(f"{path}: dataset /{key} has {data.shape[0] if data.ndim else 0} samples, "
                                   f"/time has {nt}")
            return data

        def group(name: str) -> dict[str, dict[str, np.ndarray]]:
            out = {}
            for item, g in f.get(name, {}).items():
                out[item] = {k: load(f"{name}/{item}/{k}") for k in g if isinstance(g[k], h5py.Dataset)}
            return out

        bodies = {n: BodyResults(n, **{k: v for k, v in d.items() if k in BODY_UNITS})
                  for n, d in group("bodies").items()}
        joints = {n: JointResults(n, **{k: v for k, v in d.items() if k in ("position", "velocity", "reaction")})
                  for n, d in group("joints").items()}
        forces = {n: d["value"] for n, d in group("forces").items() if "value" in d}
        sig = f.get("signals", {})
        signals = {k: load(f"signals/{k}") for k in _signal_order(sig)}
        units = {k: attr_text(sig[k].attrs.get("unit", "")) for k in signals}
        labels = {k: attr_text(sig[k].attrs.get("label", k)) for k in signals}
        st = {k: v.item() if hasattr(v, "item") else v for k, v in f["stats"].attrs.items()} \
            if "stats" in f else {"status": "unknown"}
        stats = ResultsStats(**{k: (attr_text(v) if k in STR_STATS else v) for k, v in st.items()
                                if k in STATS_FIELDS},
                             extra={k: v for k, v in st.items() if k not in STATS_FIELDS})
    return Results(path, time, bodies, joints, forces, signals, units, labels, stats, attrs)


def _signal_order(group) -> list[str]:
    """Signal names in the order requested (the ``order`` attribute), else alphabetical."""
    names = list(group)
    order = [attr_text(n) for n in getattr(group, "attrs", {}).get("order", [])]
    return [n for n in order if n in names] + [n for n in names if n not in order]
