"""Stand-in runners for the distributed tests, pickled by value so that Dask workers need not import
the test directory."""

from __future__ import annotations

import os
from pathlib import Path

import cloudpickle

from flexsim.studies.runs import simulator_runner


class KillOnce:
    """The real simulator, except that the first run with ``tolerance == trigger`` kills its
    worker process (``os._exit``, as a crash or an out-of-memory kill would): the marker file
    makes the rerun elsewhere go through."""

    def __init__(self, marker: Path, trigger: float):
        self.marker, self.trigger = str(marker), trigger

    def __call__(self, model, settings):
        if settings.tolerance == self.trigger and not os.path.exists(self.marker):
            Path(self.marker).write_text(str(os.getpid()))
            os._exit(1)
        return simulator_runner(model, settings)


class Interrupted(KeyboardInterrupt):
    """Raised by :class:`StopAfter`."""


class StopAfter:
    """The simulator for ``n`` runs, then a Ctrl-C (counts the runs it made in ``calls``)."""

    def __init__(self, n: int | None):
        self.n, self.calls = n, []

    def __call__(self, model, settings):
        if self.n is not None and len(self.calls) >= self.n:
            raise Interrupted()
        self.calls.append(settings)
        return simulator_runner(model, settings)


cloudpickle.register_pickle_by_value(__import__(__name__))


def worker_profiler_enabled() -> bool:
    """Dask's statistical profiler setting in the process that calls it (run on each worker)."""
    import dask

    return bool(dask.config.get("distributed.worker.profile.enabled"))


class Slow:
    """The simulator after ``seconds`` of sleep (a long run without the CPU)."""

    def __init__(self, seconds: float):
        self.seconds = seconds

    def __call__(self, model, settings):
        import time

        time.sleep(self.seconds)
        return simulator_runner(model, settings)
