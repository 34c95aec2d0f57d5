"""A command-line process's exit without the garbage collector's last passes over numba and scipy.

When CPython shuts down it runs its cyclic garbage collector over every object still alive
while it tears the modules down. After a ``flexsim run`` that is numba's typing and lowering
registries, LLVM wrappers, scipy's and matplotlib's modules: some hundreds of thousands of
objects, traversed several times for nothing, since the process is about to end. Measured on
a 2-core AMD EPYC (Python 3.11, numba 0.68), from ``main`` returning to the process's end:

========================================================  ==========  ================
process                                                   as it was   after :func:`skip_exit_collection`
========================================================  ==========  ================
``flexsim run examples/slider_crank/model.toml`` (warm)   0.21-0.32 s  0.04-0.05 s
the compile helper of a first run (its kernels compiled)  0.35 s       0.06 s
``fembs reduce meshes/piston_rod.msh --modes 3``          0.26-0.29 s  0.05 s
========================================================  ==========  ================

:func:`gc.freeze` moves every tracked object into the permanent generation, which those
passes skip. Nothing else about the exit changes: reference counting still frees objects and
runs their finalizers, ``atexit`` handlers run (logging's flush, ``weakref.finalize``
callbacks such as temporary folders), and the HDF5 and MKL libraries' own exit handlers run.
Only objects kept alive by reference cycles are left to the operating system, which takes
the whole process back anyway. Every file the toolchain writes is closed (and renamed into
place) before the command returns, so none depends on a collector pass at exit.

Only for a process that is ending: the console scripts after their command
(``cli.flexsim.console_main``, ``cli.fembs.console_main``; ``main`` itself, as tests and scripts
call it, does not), the plot worker and the compile helper after their one job. Library code
never calls it (a frozen object is never collected while the process lives on).
"""

from __future__ import annotations

import gc
from typing import Callable, TypeVar

T = TypeVar("T")


def skip_exit_collection() -> None:
    """Freeze the heap and switch the collector off: the process is about to exit."""
    gc.disable()
    gc.freeze()


def last_job(job: Callable[[], T]) -> T:
    """``job()``, the process's last work, then :func:`skip_exit_collection` however it ended
    (returned, raised, interrupted): the console scripts, the plot worker and the compile
    helper end this way."""
    try:
        return job()
    finally:
        skip_exit_collection()
