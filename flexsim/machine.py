"""One line naming the machine a figure or a run came from (CPU model, cores, OS, Python)."""

from __future__ import annotations

import os
import platform


def machine_info() -> str:
    """``"<CPU model>, <n> cores, <OS> <arch>, Python <version>"`` (cores available to
    this process)."""
    from batch_tasks import cpu_model

    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{cpu_model()}, {n} cores, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}")
