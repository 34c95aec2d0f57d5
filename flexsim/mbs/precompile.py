"""The first run after an install compiles on both cores: the constraint kernel in a helper process.

numba compiles one function at a time, in the calling thread and mostly in Python (its
typing and lowering hold the GIL), so a second thread would not help. The largest compile
of :meth:`flexsim.mbs.System.warm_up` is :func:`flexsim.mbs.joint_kernels.constraint_rows`
with its helpers (about half of it); a helper *process* compiles it into the same numba
cache folder while the calling process compiles the body, retraction, reaction and
coordinate kernels. The caller then loads ``constraint_rows`` from the cache (numba writes
its cache files under a temporary name and renames them, so a file is seen whole or not
at all). The machine code is the one the caller would have compiled (same sources, same
compiler, same CPU), so results are identical bit for bit.

Only when the cache has no entry for ``constraint_rows`` yet (the first run after an
install, an upgrade or a change of the kernels' sources) and a second core is free (see
:func:`wanted`); a warm cache starts no process.
If the helper cannot start or fails, the caller compiles the kernel itself as before
(logged at DEBUG): the helper can only save time, never change a result.

The helper compiles by calling the kernel on empty arrays of the argument types a system
passes (C-contiguous float64 and int64 arrays, Python ints, a bool); see :func:`compile_rows`.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import numpy as np

log = logging.getLogger(__name__)


def compile_rows() -> None:
    """Compile (or load) :func:`~flexsim.mbs.joint_kernels.constraint_rows` for the argument
    types :meth:`flexsim.mbs.program.ConstraintProgram.rows` passes, on empty arrays."""
    from . import joint_kernels as jk

    i2 = np.zeros((0, 4), dtype=np.int64)
    f2 = np.zeros((0, 3))
    jk.constraint_rows(i2, np.zeros((0, 9)), f2, 0, np.zeros((0, 8), dtype=np.int64),
                       np.zeros((0, 12)), np.zeros(1), f2, np.zeros((0, 3, 3)), np.zeros(0),
                       np.zeros(0), 0, True)


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a ``python`` child process that imports this very flexsim (the
    folder holding the package first on ``PYTHONPATH``), plus ``extra``."""
    env = dict(os.environ, **extra)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def wanted() -> bool:
    """Whether to use a helper process: ``FLEXSIM_COMPILE_HELPER`` = ``1`` always, ``0``
    never; unset (``auto``): when a second core is free, i.e. the 1-minute load average is
    below the number of cores minus one (on a busy machine the helper would only add its
    duplicated work, ~3.5 CPU-s of ~18, to the compile: the helpers both need are compiled
    twice). On an idle 2-core machine it takes the slider crank's compile from ~17.8 CPU-s
    in one process to ~9.3 in the run beside ~11.9 in the helper (docs/benchmarks-simulator.md)."""
    mode = os.environ.get("FLEXSIM_COMPILE_HELPER", "auto").strip().lower()
    if mode in ("0", "1"):
        return mode == "1"
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (OSError, AttributeError):  # no load average on this platform: assume idle
        load = 0.0
    return cores >= 2 and load < cores - 1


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
        if not wanted() or rows_cached():
            return None
        env = child_env(FLEXSIM_COMPILE_HELPER="0")
        try:
            proc = subprocess.Popen([sys.executable, "-c",
                                     "from flexsim.mbs.precompile import compile_rows; compile_rows()"],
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
