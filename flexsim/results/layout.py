"""Results-file constants shared by the writer and the reader (layout: ``docs/results-format.md``)."""

from __future__ import annotations

from typing import Any


FORMAT_VERSION = "1.0"
#: Longest wall-clock time [s] between flushes, so a slow run that dies keeps recent samples.
FLUSH_SECONDS = 10.0
STATS_FIELDS = ("status", "message", "t_reached", "steps", "rejected_steps", "newton_iterations",
                "jacobian_evaluations", "max_position_drift", "max_velocity_drift", "cpu_time", "integrator")
INT_STATS = ("steps", "rejected_steps", "newton_iterations", "jacobian_evaluations")
STR_STATS = ("status", "message", "integrator")
#: Units of the standard per-body datasets.
BODY_UNITS = {"position": "m", "rotation": "-", "velocity": "m/s", "angular_velocity": "rad/s",
              "q": "-", "qd": "1/s"}


#: PNG files start with these eight bytes.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RESULTS_WHAT = "results file (.h5)"


def attr_text(value: Any) -> str:
    """An HDF5 string attribute as ``str`` (h5py gives ``bytes`` for fixed-length strings)."""
    return value.decode() if isinstance(value, bytes) else str(value)
