"""The generic task layer in process: order, per-task CPU time and machine, failures, option checks."""

from __future__ import annotations

import pytest

from batch_tasks import Parallel, TaskPool, run_tasks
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
    import os

    assert Parallel(workers=None).n_workers == (os.cpu_count() or 1)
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
