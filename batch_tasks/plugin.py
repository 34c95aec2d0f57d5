"""A Dask worker plugin that runs a warm-up once per worker (imported only with Dask)."""

from __future__ import annotations

import logging
import time
from typing import Any, Callable

from distributed.diagnostics.plugin import WorkerPlugin

log = logging.getLogger("batch_tasks")


class WarmUp(WorkerPlugin):
    """Calls ``func()`` when a worker starts (or joins later), before it runs tasks.

    The CPU time it took is kept on the worker as ``worker.warm_up_cpu_time`` [s]
    (read with ``client.run``), so a benchmark can tell it apart from the tasks.
    """

    def __init__(self, func: Callable[[], Any]):
        self.func = func

    def setup(self, worker) -> None:
        cpu0 = time.process_time()
        self.func()
        worker.warm_up_cpu_time = time.process_time() - cpu0
        log.debug("worker %s warmed up in %.3g s CPU", worker.address, worker.warm_up_cpu_time)
