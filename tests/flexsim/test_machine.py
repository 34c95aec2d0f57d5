"""The cores a process may use and how many of them are idle (flexsim.machine)."""

from __future__ import annotations

import os

import pytest

from flexsim import machine


def test_cpu_quota_of_cgroup_v2_and_v1(tmp_path):
    v2 = tmp_path / "v2"
    v2.mkdir()
    (v2 / "cpu.max").write_text("150000 100000\n")
    assert machine.cpu_quota(str(v2)) == pytest.approx(1.5)
    (v2 / "cpu.max").write_text("max 100000\n")
    assert machine.cpu_quota(str(v2)) is None
    v1 = tmp_path / "v1"
    (v1 / "cpu").mkdir(parents=True)
    (v1 / "cpu" / "cpu.cfs_quota_us").write_text("200000\n")
    (v1 / "cpu" / "cpu.cfs_period_us").write_text("100000\n")
    assert machine.cpu_quota(str(v1)) == pytest.approx(2.0)
    (v1 / "cpu" / "cpu.cfs_quota_us").write_text("-1\n")
    assert machine.cpu_quota(str(v1)) is None
    assert machine.cpu_quota(str(tmp_path / "none")) is None


def test_usable_cores_are_the_affinity_mask_capped_by_the_quota(monkeypatch):
    monkeypatch.setattr(machine, "_affinity", lambda: set(range(8)))
    monkeypatch.setattr(machine, "cpu_quota", lambda: None)
    assert machine.usable_cores() == 8
    monkeypatch.setattr(machine, "cpu_quota", lambda: 2.0)  # docker --cpus 2 on an 8-core host
    assert machine.usable_cores() == 2
    monkeypatch.setattr(machine, "cpu_quota", lambda: 1.5)
    assert machine.usable_cores() == 1
    monkeypatch.setattr(machine, "cpu_quota", lambda: 0.2)
    assert machine.usable_cores() == 1  # at least one
    monkeypatch.setattr(machine, "_affinity", lambda: {3})
    monkeypatch.setattr(machine, "cpu_quota", lambda: 4.0)
    assert machine.usable_cores() == 1
    assert ", 1 cores, " in machine.machine_info()


def test_idle_cores_of_the_cpus_this_process_may_use(monkeypatch, tmp_path):
    """Two reads of the per-CPU counters: idle ticks over all ticks, times the CPUs counted,
    of the CPUs in the affinity mask only."""
    stat = tmp_path / "stat"
    reads = iter([
        "cpu  9 9 9 9 9 9 9 9\ncpu0 100 0 0 900 0 0 0 0 0 0\ncpu1 0 0 0 1000 0 0 0 0 0 0\n"
        "cpu2 1000 0 0 0 0 0 0 0 0 0\nintr 5\n",
        "cpu  9 9 9 9 9 9 9 9\ncpu0 100 0 0 1000 0 0 0 0 0 0\ncpu1 0 0 0 1100 0 0 0 0 0 0\n"
        "cpu2 1100 0 0 0 0 0 0 0 0 0\nintr 5\n"])
    real_open = open

    def fake_open(path, *a, **k):
        if path == "/proc/stat":
            stat.write_text(next(reads))
            return real_open(stat, *a, **k)
        return real_open(path, *a, **k)

    monkeypatch.setattr("builtins.open", fake_open)
    # CPUs 0 and 1 idle, CPU 2 busy: of the mask {0, 1, 2} two are idle, of {1, 2} one
    monkeypatch.setattr(machine, "_affinity", lambda: {0, 1, 2})
    assert machine.idle_cores(window=0.0) == pytest.approx(2.0)
    monkeypatch.undo()
    reads = iter([
        "cpu  9\ncpu0 100 0 0 900 0 0 0 0\ncpu1 0 0 0 1000 0 0 0 0\ncpu2 1000 0 0 0 0 0 0 0\n",
        "cpu  9\ncpu0 100 0 0 1000 0 0 0 0\ncpu1 0 0 0 1100 0 0 0 0\ncpu2 1100 0 0 0 0 0 0 0\n"])
    monkeypatch.setattr("builtins.open", fake_open)
    monkeypatch.setattr(machine, "_affinity", lambda: {1, 2})
    assert machine.idle_cores(window=0.0) == pytest.approx(1.0)
    monkeypatch.undo()


def test_idle_cores_is_none_without_the_counters_and_a_share_of_the_real_cpus(monkeypatch):
    def unreadable(cpus=None):
        raise OSError("no /proc here")

    monkeypatch.setattr(machine, "_cpu_counters", unreadable)
    assert machine.idle_cores(window=0.0) is None
    monkeypatch.undo()
    if os.path.exists("/proc/stat"):  # Linux: between none and every usable CPU
        idle = machine.idle_cores(window=0.05)
        assert idle is not None and -1e-9 <= idle <= len(os.sched_getaffinity(0)) + 1e-9
