"""Map a pure function over independent inputs: in process, on a LocalCluster or on a running cluster.

Every task is ``func(item)`` with ``func`` a module-level function and ``item`` picklable
(a file path, settings, dotted overrides): nothing else travels to a worker. Each task
measures its own CPU time (:func:`time.process_time` around the call, on the worker that
ran it) and names the machine, so figures from a mixed cluster say where they came from.

Faults: an error of a type in ``errors`` raised by ``func`` makes that task's outcome
failed with the reason and the other tasks go on; any other error is raised, as it would
be in process (after ``retries`` more tries on a cluster, for a transient fault). A worker
that dies takes its task to another worker (Dask reschedules it); a task that kills the
workers it runs on is failed with Dask's reason (``KilledWorker``). Progress: one tqdm bar over the tasks (done / failed /
running) when stderr is a terminal; the dashboard address is logged at INFO.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from flexsim.machine import cpu_model, usable_cores  # the one home of the machine description (stdlib only)

from .errors import TaskError

log = logging.getLogger("batch_tasks")

#: Seconds to wait for a scheduler given by address before giving up.
CONNECT_TIMEOUT = 30.0


#: The environment variable that keeps Dask's statistical profiler on in a LocalCluster's workers.
PROFILE_ENV = "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"


def local_worker_config() -> dict:
    """Dask settings of the workers of a LocalCluster started here.

    Dask's worker samples the stack of its task thread 100 times a second for the
    dashboard's profile page; on a simulation run (Python glue around compiled kernels)
    that costs about 8 % of the task's CPU (`examples/engine`, radau-index1, 0.05 s: median
    task 0.675 against 0.621 CPU-s, 2 workers, 8 tasks each way; docs/distributed.md). It is
    off unless the user's environment sets ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED``; a
    running cluster's workers keep their own settings.
    """
    if PROFILE_ENV in os.environ:
        return {}
    return {"distributed.worker.profile.enabled": False}


def machine_name() -> str:
    """``host (CPU model)``: where a task ran."""
    return f"{socket.gethostname()} ({cpu_model()})"


@dataclass(frozen=True)
class Parallel:
    """Where the tasks run.

    Parameters
    ----------
    workers
        1: one after the other in this process (no Dask); N > 1: a ``LocalCluster`` of N
        single-threaded worker processes; None: one per core this process may use
        (:func:`flexsim.machine.usable_cores`: its affinity mask and its container's CPU quota,
        not the host's core count). Ignored with ``scheduler``.
    scheduler
        Address of a running Dask scheduler (``tcp://10.0.0.5:8786``).
    retries
        Extra tries of a task that raised an error not in the caller's ``errors``
        (a worker lost mid-task is rescheduled by Dask in any case).
    progress
        Draw the progress bar; None: when stderr is a terminal.
    """

    workers: int | None = 1
    scheduler: str | None = None
    retries: int = 2
    progress: bool | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise TaskError(f"workers: expected a whole number >= 1 (or None: one per core), got {self.workers!r}")
        if self.scheduler is not None and (not isinstance(self.scheduler, str) or not self.scheduler.strip()):
            raise TaskError(f"scheduler: expected an address like 'tcp://10.0.0.5:8786', got {self.scheduler!r}")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise TaskError(f"retries: expected a whole number >= 0, got {self.retries!r}")

    @property
    def n_workers(self) -> int:
        """Workers of a LocalCluster (:func:`~flexsim.machine.usable_cores` for None)."""
        return self.workers if self.workers is not None else usable_cores()

    @property
    def in_process(self) -> bool:
        """Whether the tasks run in this process (``workers=1``, no scheduler)."""
        return self.scheduler is None and self.n_workers == 1

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"the Dask scheduler at {self.scheduler}"
        return "this process" if self.in_process else f"a LocalCluster of {self.n_workers} workers"


@dataclass(frozen=True)
class TaskOutcome:
    """What one task gave.

    Attributes
    ----------
    index
        Position of its input.
    value
        ``func(item)``; None when the task failed.
    error
        None, or why it failed (``"ExceptionType: message"``).
    cpu_time
        Process CPU time [s] of the call, measured on the worker that ran it.
    wall_time
        Wall-clock time [s] of the call on that worker.
    machine
        :func:`machine_name` of that worker's machine.
    worker
        ``"in-process"`` or the Dask worker's address.
    started
        Wall-clock time (:func:`time.time`, seconds since the epoch) at which the call began on
        that worker: with ``wall_time`` it places the task on its worker's timeline (how busy
        the workers were, :func:`occupancy`); NaN for a task Dask lost.
    """

    index: int
    value: Any
    error: str | None
    cpu_time: float
    wall_time: float
    machine: str
    worker: str
    started: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.error is None


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "in-process"


def call_task(func: Callable, errors: tuple, index: int, item: Any) -> TaskOutcome:
    """Run one task and time it where it runs (the function shipped to the workers)."""
    cpu0, wall0, started = time.process_time(), time.perf_counter(), time.time()
    try:
        value, error = func(item), None
    except errors as exc:
        value, error = None, f"{type(exc).__name__}: {exc}"
    return TaskOutcome(index, value, error, time.process_time() - cpu0, time.perf_counter() - wall0,
                       machine_name(), _worker_address(), started)


def occupancy(outcomes: Sequence[TaskOutcome], slots: int) -> dict[str, float]:
    """How well a batch used its workers, from the tasks' own clocks.

    Parameters
    ----------
    outcomes
        The batch's outcomes (lost tasks, with NaN times, are left out).
    slots
        Tasks that could run at once (workers x threads).

    Returns
    -------
    dict
        ``span`` [s]: first task's start to last task's end; ``busy``: sum of the tasks'
        wall time over ``span x slots`` (1: no worker ever waited for work);
        ``cpu_share``: sum of the tasks' CPU time over their wall time (below 1 when the
        machine's cores are shared with other processes); ``cpu`` [s]: sum of the tasks' CPU.
    """
    got = [o for o in outcomes if o.started == o.started and o.wall_time == o.wall_time]
    if not got:
        return {"span": float("nan"), "busy": float("nan"), "cpu_share": float("nan"), "cpu": 0.0}
    span = max(o.started + o.wall_time for o in got) - min(o.started for o in got)
    wall = sum(o.wall_time for o in got)
    cpu = sum(o.cpu_time for o in got)
    return {"span": span, "busy": wall / (span * max(1, slots)) if span > 0 else float("nan"),
            "cpu_share": cpu / wall if wall > 0 else float("nan"), "cpu": cpu}


class _Bar:
    """One bar over the tasks with done / failed / running counts (nothing when off)."""

    def __init__(self, total: int, label: str, enabled: bool | None, slots: int):
        self.total, self.slots, self.failed, self.done = total, max(1, slots), 0, 0
        on = sys.stderr.isatty() if enabled is None else enabled
        self.bar = None
        if on and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="task", file=sys.stderr, leave=True)
            self._post()

    def _post(self) -> None:
        running = min(self.slots, self.total - self.done)
        self.bar.set_postfix_str(f"done {self.done - self.failed}, failed {self.failed}, running {running}")

    def update(self, outcome: TaskOutcome) -> None:
        self.done += 1
        self.failed += not outcome.ok
        if self.bar is not None:
            self.bar.update(1)
            self._post()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class TaskPool:
    """Runs batches of tasks where :class:`Parallel` says; a cluster is started once per pool.

    Use as a context manager (``with TaskPool(Parallel(workers=2)) as pool: ...``) so
    that several batches share one cluster and it is shut down at the end; without it
    every :meth:`map` starts and stops its own.

    Parameters
    ----------
    parallel
        Where the tasks run.
    error
        Exception class raised for a cluster that cannot be started or reached
        (the caller's own hierarchy; default :class:`~batch_tasks.errors.TaskError`).
    warm_up
        Module-level function run once on every worker when it joins (e.g. loading
        compiled kernels); its cost is not charged to any task.
    """

    def __init__(self, parallel: Parallel | None = None, *, error: type[Exception] = TaskError,
                 warm_up: Callable[[], Any] | None = None):
        self.parallel = parallel or Parallel()
        self.error = error
        self.warm_up = warm_up
        self._client = None
        self._cluster = None
        self._depth = 0
        self._starting = threading.Lock()  # batches submitted from several threads start one cluster
        self._nesting = threading.Lock()
        self._stopped = threading.Event()  # set by stop(): every batch under way ends
        self._live: set = set()  # futures of the batches under way (all threads)
        self._live_lock = threading.Lock()

    # -- cluster lifetime --------------------------------------------------------------
    def __enter__(self) -> "TaskPool":
        with self._nesting:
            self._depth += 1
        return self

    def __exit__(self, *exc) -> None:
        with self._nesting:
            self._depth -= 1
            last = self._depth == 0
        if last:
            self.close()

    @property
    def client(self):
        """The Dask client (started on first use); None when the tasks run in process."""
        if self.parallel.in_process:
            return None
        with self._starting:
            if self._client is None:
                self._client = self._start()
        return self._client

    def _start(self):
        from distributed import Client

        p = self.parallel
        try:
            if p.scheduler is not None:
                client = Client(p.scheduler, timeout=f"{CONNECT_TIMEOUT}s")
            else:
                from distributed import LocalCluster

                # Every worker a process with one thread: the kernels are not thread-safe to share
                # and one simulation per core is the unit of work. The dashboard takes a free port.
                import dask

                with dask.config.set(local_worker_config()):
                    self._cluster = LocalCluster(n_workers=p.n_workers, threads_per_worker=1, processes=True,
                                                 dashboard_address=":0", silence_logs=logging.ERROR)
                client = Client(self._cluster)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise self.error(f"cannot reach {p.describe()}: {exc}") from None
        link = getattr(client, "dashboard_link", None)
        log.info("tasks run on %s; Dask dashboard: %s", p.describe(), link or "not available")
        if self.warm_up is not None:
            from .plugin import WarmUp

            client.register_plugin(WarmUp(self.warm_up), name="batch-tasks-warm-up")
        return client

    def stop(self) -> None:
        """End every batch under way, from any thread (e.g. on Ctrl-C in the thread that waits
        for several batches): their tasks not yet finished are cancelled and each ``map``
        raises the pool's error saying so; outcomes already delivered (``on_result``) stay.
        The pool takes batches again after :meth:`reopen` or :meth:`close`."""
        self._stopped.set()
        client = self._client
        with self._live_lock:
            live = list(self._live)
        if client is not None and live:
            client.cancel(live)

    def reopen(self) -> None:
        """Take batches again after :meth:`stop` (once the batches it stopped have ended)."""
        self._stopped.clear()

    def close(self) -> None:
        """Shut the client and a LocalCluster down (a running cluster stays up)."""
        self._stopped.clear()
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            # A worker slow to exit at shutdown is killed by its nanny; expected, not worth a warning.
            nanny = logging.getLogger("distributed.nanny")
            level = nanny.level
            nanny.setLevel(logging.ERROR)
            try:
                self._cluster.close()
            finally:
                nanny.setLevel(level)
            self._cluster = None

    def n_slots(self) -> int:
        """Tasks that can run at once."""
        if self.parallel.in_process:
            return 1
        return max(1, sum(self.client.nthreads().values()))

    # -- running -----------------------------------------------------------------------
    def map(self, func: Callable, items: Sequence, *, errors: tuple = (), label: str = "tasks",
            on_result: Callable[[TaskOutcome], None] | None = None,
            costs: Sequence[float] | None = None) -> list[TaskOutcome]:
        """``func(item)`` for every item; outcomes in the order of ``items``.

        Parameters
        ----------
        func
            A module-level (picklable) function of one argument.
        errors
            Exception types that fail one task (recorded with the reason) instead of the batch.
        label
            Name of the bar.
        on_result
            Called in this process with each outcome as it arrives (e.g. to store it).
        costs
            Expected cost of each item (any unit, only the order counts): on a cluster the
            costliest start first (Dask priorities), so that the batch does not end with one
            worker on a long task the others could have shared out; in process the order of
            ``items`` is kept. None: ``items``' order.
        """
        items = list(items)
        if not items:
            return []
        if costs is not None:
            costs = [float(c) for c in costs]
            if len(costs) != len(items):
                raise self.error(f"{label}: {len(costs)} costs for {len(items)} tasks")
        if self.parallel.in_process:
            return self._map_here(func, items, tuple(errors), label, on_result)
        with self:
            return self._map_cluster(func, items, tuple(errors), label, on_result, costs)

    def _map_here(self, func, items, errors, label, on_result):
        bar = _Bar(len(items), label, self.parallel.progress, 1)
        out = []
        try:
            for i, item in enumerate(items):
                o = call_task(func, errors, i, item)
                out.append(o)
                bar.update(o)
                if on_result is not None:
                    on_result(o)
        finally:
            bar.close()
        return out

    def _map_cluster(self, func, items, errors, label, on_result, costs=None):
        from distributed import as_completed

        client = self.client
        n = len(items)
        order = submission_order(costs, n)
        # Dask runs the task of higher priority first; ties in the order submitted.
        futures = [client.submit(call_task, func, errors, i, items[i], pure=False, priority=n - rank,
                                 retries=self.parallel.retries, key=f"{label}-{i}-{os.urandom(4).hex()}")
                   for rank, i in enumerate(order)]
        index = {f.key: i for f, i in zip(futures, order)}
        with self._live_lock:
            self._live.update(futures)
        results: list[TaskOutcome | None] = [None] * n
        bar = _Bar(n, label, self.parallel.progress, self.n_slots())
        try:
            if self._stopped.is_set():  # stop() came before this batch's futures were known
                client.cancel(futures)
            for fut in as_completed(futures):
                if self._stopped.is_set():
                    raise self.error(f"{label}: stopped, {sum(r is not None for r in results)} of {n} tasks done")
                i = index[fut.key]
                if fut.status == "finished":
                    o = fut.result()
                else:
                    exc = fut.exception()
                    if not _lost(exc):
                        raise exc  # as it would be in process: an error the caller did not list
                    # Lost for good (its workers kept dying): failed, the rest go on.
                    o = TaskOutcome(i, None, f"{type(exc).__name__}: {exc}", float("nan"), float("nan"), "", "")
                results[i] = o
                bar.update(o)
                if on_result is not None:
                    on_result(o)
        finally:
            bar.close()
            with self._live_lock:
                self._live.difference_update(futures)
            client.cancel([f for f in futures if not f.done()])
        return results  # type: ignore[return-value]


def submission_order(costs: Sequence[float] | None, n: int) -> list[int]:
    """Indices of ``n`` tasks in the order they should start: costliest first (a stable sort:
    equal costs keep their order; an unknown cost, NaN, counts as 0); ``range(n)`` without costs.

    Longest first is the classic rule for independent tasks on identical workers (its
    batch takes at most 4/3 of the shortest possible): the short tasks fill in at the end
    instead of one long task running alone."""
    if costs is None:
        return list(range(n))
    key = [-c if c == c else 0.0 for c in costs]
    return sorted(range(n), key=key.__getitem__)


def _lost(exc: BaseException) -> bool:
    """Whether a task's error comes from the cluster (a worker that died) rather than from the task."""
    from distributed import KilledWorker

    return isinstance(exc, KilledWorker)


def run_tasks(func: Callable, items: Sequence, parallel: Parallel | None = None, *, errors: tuple = (),
              label: str = "tasks") -> list[TaskOutcome]:
    """``TaskPool(parallel).map(func, items, errors=errors, label=label)`` with its own cluster."""
    with TaskPool(parallel) as pool:
        return pool.map(func, items, errors=errors, label=label)
