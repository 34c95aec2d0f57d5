"""The first run after an install compiles on both cores: the constraint kernel in a helper process.

numba compiles one function at a time, in the calling thread and mostly in Python (its
typing and lowering hold the GIL), so a second thread would not help. The largest compile
of :meth:`flexsim.mbs.System.warm_up` is :func:`flexsim.mbs.joint_kernels.constraint_rows`
with its helpers (about two thirds of it); a helper *process* compiles it into the same numba
cache folder while the calling process compiles the body, retraction, reaction and
coordinate kernels. The caller then loads ``constraint_rows`` from the cache (numba writes
its cache files under a temporary name and renames them, so a file is seen whole or not
at all). The machine code is the one the caller would have compiled (same sources, same
compiler, same CPU), so results are identical bit for bit.

The constraint kernel's chain is the longer of the two, so the caller takes part of it: it
first compiles the position-row helpers (:func:`compile_side` ``"position"``) while the helper
process starts from the direction-row helpers; each process loads from the cache what the
other has finished when it gets there (numba looks in the cache before it compiles a
function), and the helper then types ``constraint_rows`` on top of both. Measured on the
slider crank, 2-core AMD EPYC, eight alternating pairs of cold runs: first run 12.6-19.7 s wall
(median 15.0) against 14.5-21.0 (median 16.9) with the whole chain in the helper, 10 % less CPU
(less compiled twice); docs/benchmarks-simulator.md.

Only when the cache has no entry for ``constraint_rows`` yet (the first run after an
install, an upgrade or a change of the kernels' sources) and a second core is free (see
:func:`wanted`, which looks only when the cache is cold); a warm cache starts no process.
If the helper cannot start or fails, the caller compiles the kernel itself as before
(logged at DEBUG): the helper can only save time, never change a result.

The helper compiles by calling the kernel on empty arrays of the argument types a system
passes (C-contiguous float64 and int64 arrays, Python ints, a bool); see :func:`compile_rows`.
The row helpers are compiled for the signatures ``constraint_rows`` calls them with
(:func:`row_helpers`; a test checks them against numba's own typing, so that no second
specialization is compiled).
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import numpy as np

from flexsim.machine import idle_cores, usable_cores

log = logging.getLogger(__name__)


#: the two sides of the constraint rows' helpers (:func:`row_helpers`)
SIDES = ("position", "direction")


def row_helpers(side: str) -> list[tuple]:
    """``(dispatcher, signature)`` of the helpers of one side of
    :func:`~flexsim.mbs.joint_kernels.constraint_rows` (``"position"``: point rows,
    ``"direction"``: direction and angular-velocity rows), callees first, with the argument
    types the kernel calls them with (C-contiguous int64 / float64 arrays, int64, float64, bool,
    3-tuples of float64)."""
    from numba import types as nt

    from . import joint_kernels as jk

    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    i, f, b = nt.int64, nt.float64, nt.boolean
    i2 = nt.Array(nt.int64, 2, "C")
    f1, f2, f3 = (nt.Array(nt.float64, d, "C") for d in (1, 2, 3))
    v3 = nt.UniTuple(nt.float64, 3)
    if side == "position":
        return [(jk._p1q, (f1, i, f1)),
                (jk._position, (i2, f2, f1, i, f2, f3, f1, f1, b)),
                (jk._position_into, (i2, f2, f1, i, f2, f3, f1, f2, f2, f3)),
                (jk._add_pos_row, (f2, i, f, f, f, f, i2, i, f2, f3, i, f3))]
    return [(jk._psi, (i2, f1, i)),
            (jk._dir_scalar, (i2, f2, f1, i, f1, f3, f1)),
            (jk._add_dir_row, (f2, i, v3, i2, f1, i, v3, v3, f3)),
            (jk._direction, (i2, f2, f1, i, f1, f3, f1, f1, b)),
            (jk._omega, (i2, f1, i, f3, f1, b)),
            (jk._add_om_row, (f2, i, f, f1, i2, f1, i, f3))]


def compile_side(side: str) -> None:
    """Compile (or load from numba's cache) the row helpers of one side (:func:`row_helpers`),
    without running them."""
    for dispatcher, signature in row_helpers(side):
        dispatcher.compile(signature)


def compile_rows(first: str | None = "direction") -> None:
    """Compile (or load) :func:`~flexsim.mbs.joint_kernels.constraint_rows` for the argument
    types :meth:`flexsim.mbs.program.ConstraintProgram.rows` passes, on empty arrays; the row
    helpers of side ``first`` before it (None: in the order the kernel's typing meets them)."""
    from . import joint_kernels as jk

    if first is not None:
        compile_side(first)

    i2 = np.zeros((0, 4), dtype=np.int64)
    f2 = np.zeros((0, 3))
    jk.constraint_rows(i2, np.zeros((0, 9)), f2, 0, np.zeros((0, 8), dtype=np.int64),
                       np.zeros((0, 12)), np.zeros(1), f2, np.zeros((0, 3, 3)), np.zeros(0),
                       np.zeros(0), 0, True)


def helper_main() -> None:
    """The helper process's work (:class:`Helper`): compile, then exit without the collector's
    passes at exit (:mod:`fembs_py.process_exit`: 0.35 -> 0.06 s measured), since the caller
    waits for this process's end."""
    from fembs_py.process_exit import last_job

    last_job(compile_rows)


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a ``python`` child process that imports this very flexsim (the
    folder holding the package first on ``PYTHONPATH``), plus ``extra``."""
    env = dict(os.environ, **extra)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def wanted() -> bool:
    """Whether to use a helper process: ``FLEXSIM_COMPILE_HELPER`` = ``1`` always, ``0``
    never; unset (``auto``): when this process may use two cores (its affinity mask and its
    container's CPU quota: :func:`flexsim.machine.usable_cores`) and two of them are idle now
    (:func:`flexsim.machine.idle_cores` >= 1.5 over 0.1 s, what flexsim's own helper processes
    use counted as idle: the plot worker ``flexsim run`` has just started; where that cannot be read, the
    1-minute load average below the usable cores minus one). On a busy machine the helper
    would only add the work both processes do to the compile. The load average alone is not
    enough: it lags by a minute, so right after ``pip install`` (or another first run) it
    calls an idle machine busy. On an idle 2-core machine the helper takes the slider crank's
    first run from ~21 to ~12 s wall (docs/benchmarks-simulator.md)."""
    mode = os.environ.get("FLEXSIM_COMPILE_HELPER", "auto").strip().lower()
    if mode in ("0", "1"):
        return mode == "1"
    usable = usable_cores()
    if usable < 2:
        return False
    idle = idle_cores()
    if idle is not None:
        return idle >= 1.5
    try:
        load = os.getloadavg()[0]
    except (OSError, AttributeError):  # no load average on this platform: assume idle
        load = 0.0
    return load < usable - 1


def rows_cached() -> bool:
    """True if numba's cache folder has an entry for ``constraint_rows`` of these sources
    (or if that cannot be told: then no helper is started)."""
    from . import joint_kernels as jk

    try:
        return bool(jk.constraint_rows._cache._cache_file._load_index())
    except (AttributeError, OSError, EOFError, ValueError, TypeError, ImportError) as exc:
        log.debug("numba cache index of constraint_rows not read (%s): no helper process", exc)
        return True


class Helper:
    """The helper process compiling ``constraint_rows`` (see the module doc), or nothing.

    Use :meth:`start` (returns None on a warm cache or if the process cannot start) and
    :meth:`wait` before the caller's first call of the kernel.
    """

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc

    @classmethod
    def start(cls) -> Helper | None:
        if rows_cached() or not wanted():
            return None
        env = child_env(FLEXSIM_COMPILE_HELPER="0")
        try:
            proc = subprocess.Popen([sys.executable, "-c",
                                     "from flexsim.mbs.precompile import helper_main; helper_main()"],
                                    env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE)
        except OSError as exc:
            log.debug("no compile helper process (%s)", exc)
            return None
        return cls(proc)

    def wait(self) -> None:
        """Wait for the helper; a failure is logged at DEBUG (the caller then compiles)."""
        try:
            _, err = self.proc.communicate()
        except BaseException:
            self.proc.kill()
            self.proc.wait()
            raise
        if self.proc.returncode != 0:
            log.debug("compile helper failed (%s): %s", self.proc.returncode,
                      err.decode(errors="replace")[-2000:])
