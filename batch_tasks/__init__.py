"""Independent tasks on one process, a local Dask cluster or a running one (``docs/distributed.md``).

Shared by ``flexsim`` (studies, sweeps) and ``fembs`` (batch reductions): it imports
neither (but ``flexsim.machine``, the standard-library machine description), and Dask only
when a cluster is used. :func:`run_tasks` maps a pure function of
picklable inputs over a list; :class:`Parallel` says where (``workers=1``: in this
process, ``workers=N``: a ``LocalCluster`` of N single-threaded worker processes,
``scheduler=ADDRESS``: a running cluster).
"""

from __future__ import annotations

from .executor import Parallel, TaskOutcome, TaskPool, cpu_model, machine_name, occupancy, run_tasks

__all__ = ["Parallel", "TaskOutcome", "TaskPool", "cpu_model", "machine_name", "occupancy", "run_tasks"]
