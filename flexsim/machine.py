"""The machine a figure or a run came from, and the cores a process may use.

The one home of the machine description: standard library only, so that a results file,
a study and the batch runner (``batch_tasks`` imports from here) name the machine without
loading the distributed package. :func:`usable_cores` is what this process may run on (its
affinity mask and its container's CPU quota, not the host's core count), :func:`idle_cores`
how many of those are idle now: the default number of local workers and the first run's
compile helper (``flexsim.mbs.precompile``) go by them.
"""

from __future__ import annotations

import math
import os
import platform
import time
from pathlib import Path

#: How long :func:`idle_cores` watches the processor counters [s].
IDLE_WINDOW = 0.1


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_quota(root: str = "/sys/fs/cgroup") -> float | None:
    """Cores this process's control group may use (a container's ``--cpus``: cgroup v2
    ``cpu.max``, v1 ``cpu.cfs_quota_us`` over ``cpu.cfs_period_us``); None without a limit or
    where that cannot be read."""
    try:
        with open(os.path.join(root, "cpu.max"), encoding="ascii") as f:
            quota, period = (f.read().split() + ["100000"])[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        pass
    try:
        with open(os.path.join(root, "cpu", "cpu.cfs_quota_us"), encoding="ascii") as f:
            quota = int(f.read())
        with open(os.path.join(root, "cpu", "cpu.cfs_period_us"), encoding="ascii") as f:
            period = int(f.read())
    except (OSError, ValueError):
        return None
    return None if quota <= 0 or period <= 0 else quota / period


def _affinity() -> set[int] | None:
    """The CPUs this process may run on (None where the platform does not tell)."""
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None


def usable_cores() -> int:
    """Whole cores this process may use: the CPUs of its affinity mask (else
    ``os.cpu_count()``), fewer if its container's CPU quota (:func:`cpu_quota`) is lower; at
    least 1. A container limited to 2 CPUs on a 64-core host has 2."""
    cpus = _affinity()
    n = float(len(cpus)) if cpus else float(os.cpu_count() or 1)
    quota = cpu_quota()
    if quota is not None:
        n = min(n, quota)
    return max(1, math.floor(n + 1e-9))


def _cpu_counters(cpus: set[int] | None = None) -> tuple[int, int, int]:
    """``(idle, total, n)`` clock ticks since boot of the CPUs ``cpus`` (None: all) from Linux's
    ``/proc/stat`` per-CPU lines, and how many of them were counted; idle includes iowait,
    total leaves out guest time (user time already holds it)."""
    with open("/proc/stat", encoding="ascii") as f:
        lines = f.read().splitlines()
    idle = total = n = 0
    for line in lines[1:]:
        fields = line.split()
        if not fields or not fields[0].startswith("cpu"):
            break
        if cpus is not None and int(fields[0][3:]) not in cpus:
            continue
        ticks = [int(v) for v in fields[1:9]]
        idle += ticks[3] + ticks[4]
        total += sum(ticks)
        n += 1
    if n == 0:
        raise ValueError("no per-CPU lines in /proc/stat")
    return idle, total, n


#: Process ids of the helper processes flexsim started for the job at hand (the plot worker of
#: ``flexsim run``): :func:`idle_cores` counts what they use as idle (see there).
_OWN_PIDS: set[int] = set()


def count_as_own(pid: int) -> None:
    """Count the CPU use of process ``pid`` (one flexsim started) as idle in :func:`idle_cores`."""
    _OWN_PIDS.add(int(pid))


def forget_own(pid: int) -> None:
    """Undo :func:`count_as_own` (the process ended or is about to)."""
    _OWN_PIDS.discard(int(pid))


def _own_ticks(proc: str = "/proc") -> dict[int, int]:
    """``{pid: user + system clock ticks}`` of the running processes of :func:`count_as_own`
    (Linux ``/proc/PID/stat``; a process that ended is left out)."""
    out: dict[int, int] = {}
    for pid in tuple(_OWN_PIDS):
        try:
            with open(os.path.join(proc, str(pid), "stat"), encoding="ascii", errors="replace") as f:
                text = f.read()
            # after the command name in parentheses: state, ppid, ..., utime (14th), stime (15th)
            fields = text.rsplit(")", 1)[1].split()
            if fields[0] not in ("Z", "X"):
                out[pid] = int(fields[11]) + int(fields[12])
        except (OSError, ValueError, IndexError):
            continue
    return out


def idle_cores(window: float = IDLE_WINDOW) -> float | None:
    """How many of the CPUs this process may run on (its affinity mask) were idle over the
    next ``window`` seconds (Linux: ``/proc/stat``), counting what flexsim's own helper
    processes (:func:`count_as_own`) used meanwhile as idle; None where that cannot be read.

    They count as idle because they are this job's start-up work, not another job's load:
    ``flexsim run`` starts its plot worker (importing matplotlib, ~1 CPU-s) just before the
    compile helper is decided, and counted as busy it kept every first run with a plot from
    the helper on a 2-core machine (23.3 against 13.1 s wall for the slider crank). Their
    ticks are read inside the counters' window, so any error counts them short (busy).
    """
    cpus = _affinity()
    try:
        idle0, total0, n = _cpu_counters(cpus)
        own0 = _own_ticks()
        time.sleep(window)
        own1 = _own_ticks()
        idle1, total1, _ = _cpu_counters(cpus)
    except (OSError, ValueError, IndexError):
        return None
    if total1 <= total0:
        return None
    ours = sum(max(0, own1[pid] - own0[pid]) for pid in own1.keys() & own0.keys())
    return min(float(n), n * (idle1 - idle0 + ours) / (total1 - total0))


def machine_info() -> str:
    """``"<CPU model>, <n> cores, <OS> <arch>, Python <version>"`` (the cores this process
    may use, :func:`usable_cores`)."""
    n = usable_cores()
    return (f"{cpu_model()}, {n} cores, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}")
