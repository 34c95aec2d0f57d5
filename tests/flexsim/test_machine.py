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


def _fake_proc_stat(monkeypatch, tmp_path, texts, cpus, children=None):
    """``/proc/stat`` reads give ``texts`` in turn, the affinity mask is ``cpus`` and the own
    helper processes' ticks are the dicts ``children`` in turn (default: none)."""
    stat = tmp_path / "stat"
    reads = iter(texts)
    real_open = open

    def fake_open(path, *a, **k):
        if path == "/proc/stat":
            stat.write_text(next(reads))
            return real_open(stat, *a, **k)
        return real_open(path, *a, **k)

    kids = iter(children or [{}, {}])
    monkeypatch.setattr("builtins.open", fake_open)
    monkeypatch.setattr(machine, "_affinity", lambda: cpus)
    monkeypatch.setattr(machine, "_own_ticks", lambda: next(kids))


def test_idle_cores_of_the_cpus_this_process_may_use(monkeypatch, tmp_path):
    """Two reads of the per-CPU counters: idle ticks over all ticks, times the CPUs counted,
    of the CPUs in the affinity mask only."""
    # CPUs 0 and 1 idle, CPU 2 busy: of the mask {0, 1, 2} two are idle, of {1, 2} one
    _fake_proc_stat(monkeypatch, tmp_path, [
        "cpu  9 9 9 9 9 9 9 9\ncpu0 100 0 0 900 0 0 0 0 0 0\ncpu1 0 0 0 1000 0 0 0 0 0 0\n"
        "cpu2 1000 0 0 0 0 0 0 0 0 0\nintr 5\n",
        "cpu  9 9 9 9 9 9 9 9\ncpu0 100 0 0 1000 0 0 0 0 0 0\ncpu1 0 0 0 1100 0 0 0 0 0 0\n"
        "cpu2 1100 0 0 0 0 0 0 0 0 0\nintr 5\n"], {0, 1, 2})
    assert machine.idle_cores(window=0.0) == pytest.approx(2.0)
    monkeypatch.undo()
    _fake_proc_stat(monkeypatch, tmp_path, [
        "cpu  9\ncpu0 100 0 0 900 0 0 0 0\ncpu1 0 0 0 1000 0 0 0 0\ncpu2 1000 0 0 0 0 0 0 0\n",
        "cpu  9\ncpu0 100 0 0 1000 0 0 0 0\ncpu1 0 0 0 1100 0 0 0 0\ncpu2 1100 0 0 0 0 0 0 0\n"],
        {1, 2})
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


def test_idle_cores_count_flexsim_s_own_helper_processes_as_idle(monkeypatch, tmp_path):
    """What a helper process flexsim started (the plot worker's import) used in the window
    counts as idle: CPU 0 idle, CPU 1 busy, 60 of CPU 1's 100 ticks the helper's -> 1.6 idle
    cores. One seen at the second read only (456) or at the first only (789, ended) has no
    difference to count and stays busy; the result is capped at the CPUs counted."""
    texts = ["cpu  9\ncpu0 0 0 0 1000 0 0 0 0\ncpu1 1000 0 0 0 0 0 0 0\n",
             "cpu  9\ncpu0 0 0 0 1100 0 0 0 0\ncpu1 1100 0 0 0 0 0 0 0\n"]
    _fake_proc_stat(monkeypatch, tmp_path, texts, {0, 1},
                    children=[{123: 50, 789: 0}, {123: 110, 456: 10}])
    assert machine.idle_cores(window=0.0) == pytest.approx(1.6)
    monkeypatch.undo()
    _fake_proc_stat(monkeypatch, tmp_path, texts, {0, 1}, children=[{123: 0}, {123: 500}])
    assert machine.idle_cores(window=0.0) == pytest.approx(2.0)


@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="Linux /proc")
def test_own_ticks_are_those_of_the_processes_counted_as_own():
    import subprocess
    import sys
    import time

    spin = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass\n"
    ours = subprocess.Popen([sys.executable, "-c", spin])
    other = subprocess.Popen([sys.executable, "-c", spin])
    machine.count_as_own(ours.pid)
    busy = spinning = None
    try:
        ours.wait()
        other.wait()
        # both ended and reaped: nothing to read any more
        assert machine._own_ticks() == {}
        busy = subprocess.Popen([sys.executable, "-c", spin + "import sys\nsys.stdin.read()\n"],
                                stdin=subprocess.PIPE)
        machine.count_as_own(busy.pid)
        spinning = subprocess.Popen([sys.executable, "-c", spin + "import sys\nsys.stdin.read()\n"],
                                    stdin=subprocess.PIPE)  # not counted as own
        clk = os.sysconf("SC_CLK_TCK")
        ticks = {}
        for _ in range(200):  # until its 0.3 s of CPU are in (a loaded machine is slower)
            ticks = machine._own_ticks()
            if ticks.get(busy.pid, 0) >= 0.25 * clk:
                break
            time.sleep(0.05)
        assert set(ticks) == {busy.pid} and ticks[busy.pid] >= 0.25 * clk
        machine.forget_own(busy.pid)
        assert machine._own_ticks() == {}
    finally:
        for p in (q for q in (ours, other, busy, spinning) if q is not None):
            machine.forget_own(p.pid)
            if p.poll() is None:
                p.communicate(b"")
