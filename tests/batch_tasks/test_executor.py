"""The generic task layer in process: order, per-task CPU time and machine, failures, option checks."""

from __future__ import annotations

import pytest

from batch_tasks import Parallel, TaskOutcome, TaskPool, occupancy, run_tasks
from batch_tasks.errors import TaskError


def square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is refused")
    if x == 5:
        raise KeyError("not listed")
    return x * x


def test_in_process_map_keeps_order_and_records_failures():
    out = run_tasks(square_or_fail, [0, 1, 2, 3, 4], Parallel(progress=False), errors=(ValueError,))
    assert [o.value for o in out] == [0, 1, 4, None, 16]
    assert [o.index for o in out] == [0, 1, 2, 3, 4]
    assert out[3].error == "ValueError: three is refused" and not out[3].ok
    assert all(o.worker == "in-process" and o.machine and o.cpu_time >= 0.0 for o in out)


def test_an_error_not_listed_ends_the_batch_as_without_the_layer():
    with pytest.raises(KeyError, match="not listed"):
        run_tasks(square_or_fail, [4, 5], Parallel(progress=False), errors=(ValueError,))


def test_in_process_needs_no_client():
    pool = TaskPool(Parallel(workers=1))
    assert pool.client is None and pool.n_slots() == 1 and Parallel().in_process
    from flexsim.machine import usable_cores

    assert Parallel(workers=None).n_workers == usable_cores()
    assert not Parallel(workers=2).in_process and not Parallel(scheduler="tcp://h:8786").in_process


@pytest.mark.parametrize("kw, message", [
    ({"workers": 0}, "workers: expected a whole number >= 1"),
    ({"workers": 2.5}, "workers: expected a whole number"),
    ({"scheduler": ""}, "scheduler: expected an address"),
    ({"retries": -1}, "retries: expected a whole number >= 0"),
])
def test_bad_options(kw, message):
    with pytest.raises(TaskError, match=message):
        Parallel(**kw)


def test_unreachable_scheduler_is_named(monkeypatch):
    pytest.importorskip("distributed")
    import batch_tasks.executor as ex

    monkeypatch.setattr(ex, "CONNECT_TIMEOUT", 2.0)
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(TaskError, match=f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}"):
        run_tasks(square_or_fail, [1], Parallel(scheduler=f"tcp://127.0.0.1:{port}", progress=False))


def _task(started: float, wall: float, cpu: float) -> TaskOutcome:
    return TaskOutcome(0, None, None, cpu, wall, "m", "w", started)


def test_occupancy_from_the_tasks_clocks():
    """Two slots kept busy for 2 s: busy 1; one slot idle half the span: busy 0.75; a lost task
    (NaN clocks) is left out. Exact arithmetic on the given numbers."""
    full = occupancy([_task(0, 1, 1), _task(0, 1, 0.5), _task(1, 1, 1), _task(1, 1, 0.5)], 2)
    assert full == {"span": 2.0, "busy": 1.0, "cpu_share": 0.75, "cpu": 3.0}
    lost = TaskOutcome(1, None, "KilledWorker: x", float("nan"), float("nan"), "", "")
    part = occupancy([_task(0, 2, 2), _task(0, 1, 1), lost], 2)
    assert part["span"] == 2.0 and part["busy"] == 0.75 and part["cpu"] == 3.0
    import math

    assert math.isnan(occupancy([lost], 2)["busy"])


def test_the_costliest_tasks_are_submitted_first():
    """Longest first, a stable order among equal costs, NaN as 0, no costs: as given."""
    from batch_tasks.executor import submission_order

    assert submission_order([3.0, 7.0, 1.0, 7.0, 5.0], 5) == [1, 3, 4, 0, 2]
    assert submission_order([float("nan"), 2.0, -1.0], 3) == [1, 0, 2]
    assert submission_order(None, 3) == [0, 1, 2]


def test_costs_must_match_the_tasks():
    with pytest.raises(TaskError, match="squares: 2 costs for 3 tasks"):
        TaskPool(Parallel(progress=False)).map(square_or_fail, [1, 2, 3], costs=[1.0, 2.0], label="squares")
    # in process the order of the items is kept whatever the costs
    out = TaskPool(Parallel(progress=False)).map(square_or_fail, [1, 2, 4], costs=[1.0, 3.0, 2.0])
    assert [o.index for o in out] == [0, 1, 2] and [o.value for o in out] == [1, 4, 16]


def test_local_workers_run_without_the_stack_sampler(monkeypatch):
    from batch_tasks.executor import PROFILE_ENV, local_worker_config

    monkeypatch.delenv(PROFILE_ENV, raising=False)
    assert local_worker_config() == {"distributed.worker.profile.enabled": False}
    monkeypatch.setenv(PROFILE_ENV, "True")  # the user's own choice stays
    assert local_worker_config() == {}


class _FakeFuture:
    def __init__(self, value):
        self.key, self.status, self._value = None, "finished", value

    def result(self):
        return self._value

    def done(self):
        return True


class _FakeClient:
    """Records what a batch submits; every task has already run (in the order submitted)."""

    def __init__(self):
        self.submitted = []  # (index of the item, priority)

    def submit(self, func, *args, key, priority, pure, retries):
        self.submitted.append((args[2], priority))
        fut = _FakeFuture(func(*args))
        fut.key = key
        return fut

    def nthreads(self):
        return {"w1": 1, "w2": 1}

    def cancel(self, futures):
        pass

    def close(self):
        pass


def test_a_cluster_batch_is_submitted_costliest_first_with_falling_priorities(monkeypatch):
    """What reaches Dask: the items in falling cost, each with a higher priority than the next
    (Dask starts the task of higher priority first); outcomes still in the items' order."""
    import distributed

    monkeypatch.setattr(distributed, "as_completed", lambda futures: iter(list(futures)[::-1]))
    pool = TaskPool(Parallel(workers=2, progress=False))
    pool._client = client = _FakeClient()
    with pool:  # one "cluster" for both batches
        out = pool.map(square_or_fail, [1, 2, 4, 6], costs=[3.0, 7.0, 1.0, 8.0], label="sq")
        assert [i for i, _ in client.submitted] == [3, 1, 0, 2]
        priorities = [p for _, p in client.submitted]
        assert priorities == sorted(priorities, reverse=True) and len(set(priorities)) == 4
        assert [o.index for o in out] == [0, 1, 2, 3] and [o.value for o in out] == [1, 4, 16, 36]
        client.submitted.clear()
        pool.map(square_or_fail, [1, 2, 4], label="sq")  # no costs: the items' order
        assert [i for i, _ in client.submitted] == [0, 1, 2]
