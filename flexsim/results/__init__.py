"""Results files (HDF5): an incremental writer and a reader.

Layout (``docs/results-format.md``)::

    /time                          (nt,)        s
    /bodies/<name>/position        (nt, 3)      m, body frame origin in world
    /bodies/<name>/rotation        (nt, 3, 3)   body -> world rotation matrix
    /bodies/<name>/velocity        (nt, 3)      m/s, world
    /bodies/<name>/angular_velocity (nt, 3)     rad/s, world
    /bodies/<name>/q, /qd          (nt, nq)     modal coordinates and rates (flexible bodies)
    /joints/<name>/position, /velocity  (nt, ndof)
    /joints/<name>/reaction        (nt, 6)      [F (N), M (N m)] in frame1 axes
    /forces/<name>/value           (nt, k)
    /signals/<signal string>       (nt,)        every requested signal
    attrs on "/": model_path, model_toml, format_version, created, flexsim_version
    /stats attrs: status, message, t_reached, steps, rejected_steps, newton_iterations,
                  jacobian_evaluations, max_position_drift, max_velocity_drift, cpu_time, integrator

The writer appends one record per output time (a dict ``results path -> array``
from the simulator), buffers them and writes every ``flush_every`` samples into
resizable datasets, so a run that dies keeps what it wrote. It holds the output's
lock (:class:`OutputLock`, ``<name>.lock``) so that a second run on the same file is
refused before it touches anything, writes to a temporary file of its own
(``<name>.<random>.part``) and renames it to ``<name>`` at :meth:`ResultsWriter.close`,
which is called also when the run failed (``status = "failed"``) or was interrupted
(``status = "interrupted"``). SIGINT/SIGTERM arriving while the file is being written
are held until the write is complete, so an interrupted run's file is always readable.

One concept per module: :mod:`.layout` (constants of the file layout), :mod:`.output` (file
names, the output-path rule, the lock, held signals), :mod:`.writer` (:class:`ResultsWriter`)
and :mod:`.reader` (:func:`read_results` and its frozen dataclasses). The names below are the
package's interface.
"""

from .layout import (BODY_UNITS, FLUSH_SECONDS, FORMAT_VERSION, INT_STATS, PNG_SIGNATURE, RESULTS_WHAT,
                     STATS_FIELDS, STR_STATS, attr_text)
from .output import (OutputLock, check_output_path, check_results_output, held_interrupts, lock_path,
                     part_files, part_path, results_file_problem)
from .reader import BodyResults, JointResults, Results, ResultsStats, read_results
from .writer import ResultsWriter, stats_dict

__all__ = ["BODY_UNITS", "FLUSH_SECONDS", "FORMAT_VERSION", "INT_STATS", "PNG_SIGNATURE", "RESULTS_WHAT",
           "STATS_FIELDS", "STR_STATS", "attr_text", "OutputLock", "check_output_path", "check_results_output",
           "held_interrupts", "lock_path", "part_files", "part_path", "results_file_problem", "BodyResults",
           "JointResults", "Results", "ResultsStats", "read_results", "ResultsWriter", "stats_dict"]
