"""Speed against accuracy: work-precision, stability map and model order (issue 8).

``precision_study``, ``stability_study`` and ``modes_study`` take a
``runner(model, RunSettings) -> RunOutcome`` (default: the real simulator,
:func:`~flexsim.studies.runs.simulator_runner`), so each study's logic can run
on a stand-in. Charts and tables: ``write_precision``, ``write_stability``,
``write_modes``. ``auto_mode_band(model)`` is the rule behind ``modes = "auto"`` (in
:mod:`flexsim.bands`, below both the model loader and the studies).
Where the runs go (in process, a LocalCluster, a Dask scheduler; per-run cache and resume):
``StudyRuns`` (``runs=`` of every study). Parameter sweeps: ``run_sweep``, ``write_sweep``.
Submodules are imported on use (matplotlib only when a chart is drawn).
"""

from __future__ import annotations

from flexsim._lazy import lazy_getattr

_LAZY = {
    "RunSettings": "runs", "RunOutcome": "runs", "Method": "runs", "parse_method": "runs",
    "simulator_runner": "runs",
    "precision_study": "precision", "write_precision": "precision", "PrecisionStudy": "precision",
    "stability_study": "stability", "write_stability": "stability", "StabilityMap": "stability",
    "classify": "stability",
    "modes_study": "modes", "write_modes": "modes", "ModesStudy": "modes",
    "auto_mode_band": "flexsim.bands", "select_modes_in_band": "flexsim.bands",
    "StudyRuns": "executor", "run_sweep": "sweep", "write_sweep": "sweep", "parse_set": "sweep",
}

__all__ = sorted(_LAZY)


# a submodule, or a whole dotted name (the band rule lives below)
__getattr__ = lazy_getattr(__name__, _LAZY)
