"""One line naming the machine a figure or a run came from (CPU model, cores, OS, Python).

The one home of the machine description: standard library only, so that a results file,
a study and the batch runner (``batch_tasks`` imports :func:`cpu_model` from here) name the
machine without loading the distributed package.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> str:
    """``"<CPU model>, <n> cores, <OS> <arch>, Python <version>"`` (cores available to
    this process)."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{cpu_model()}, {n} cores, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}")
