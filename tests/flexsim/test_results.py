"""Results files: incremental writer round trip, failed runs, reader errors, plots."""

from __future__ import annotations

import logging
import os
import shutil
import signal
import textwrap

import h5py
import numpy as np
import pytest

from flexsim.errors import ResultsError
from flexsim.model import load_model
from flexsim.results import (FORMAT_VERSION, OutputLock, ResultsWriter, lock_path, part_files,
                             read_results)

MODEL = textwrap.dedent("""\
    [simulation]
    t_end = 1.0
    [bodies.bob]
    type = "rigid"
    mass = 1.0
    inertia = [1e-3, 1e-3, 1e-3]
    [joints.pin]
    type = "revolute"
    body1 = "world"
    body2 = "bob"
    axis = [0, 0, 1]
    [joints.weld]
    type = "fixed"
    body1 = "world"
    body2 = "bob"
    [forces.spr]
    type = "joint_spring_damper"
    joint = "pin"
    stiffness = 2.0
    [outputs]
    signals = ["joints.pin.position", "bodies.bob.position.y", "joints.pin.reaction.mz", "forces.spr.force"]
    plot = true
    """)


@pytest.fixture
def model(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(MODEL)
    return load_model(path)


def record(t: float) -> dict:
    """A sample whose every entry is a known function of t."""
    c, s = np.cos(t), np.sin(t)
    return {
        "bodies/bob/position": [c, s, 0.0],
        "bodies/bob/rotation": [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
        "bodies/bob/velocity": [-s, c, 0.0],
        "bodies/bob/angular_velocity": [0.0, 0.0, 1.0],
        "joints/pin/position": [t],
        "joints/pin/velocity": [1.0],
        "joints/pin/reaction": np.arange(6.0) * t,
        "joints/weld/position": np.zeros(0),
        "joints/weld/velocity": np.zeros(0),
        "joints/weld/reaction": np.ones(6),
        "forces/spr/value": [-2.0 * t],
    }


def write(model, path, times, flush_every=7, **close):
    w = ResultsWriter(path, model, flush_every=flush_every)
    for t in times:
        w.append(t, record(t))
    assert part_files(path) == [w.part] and not path.exists()  # written under its own temporary name
    assert lock_path(path).is_file()  # and holds the output's lock meanwhile
    w.close(close or {"status": "ok", "message": "", "t_reached": times[-1], "steps": 123,
                      "rejected_steps": 4, "newton_iterations": 456, "jacobian_evaluations": 7,
                      "max_position_drift": 1e-12, "max_velocity_drift": 2e-10, "cpu_time": 0.5,
                      "integrator": "gen-alpha"})
    return w


def test_round_trip(model, tmp_path):
    path = tmp_path / "r.h5"
    times = np.arange(23) * 0.01  # 23 samples, flushes at 7, 14, 21 and at close
    write(model, path, times)
    assert path.is_file() and not part_files(path) and not lock_path(path).exists()
    r = read_results(path)
    np.testing.assert_array_equal(r.time, times)
    bob = r.body("bob")
    np.testing.assert_array_equal(bob.position[:, 1], np.sin(times))
    np.testing.assert_array_equal(bob.rotation[:, 1, 0], np.sin(times))
    assert bob.q is None and bob.velocity.shape == (23, 3)
    np.testing.assert_array_equal(r.joint("pin").reaction[:, 5], 5 * times)
    assert r.joint("weld").position.shape == (23, 0)
    np.testing.assert_array_equal(r.force("spr")[:, 0], -2 * times)
    assert list(r.signals) == list(model.outputs.signals[i].text for i in range(4))  # requested order
    np.testing.assert_array_equal(r.signal("joints.pin.position"), times)
    np.testing.assert_array_equal(r.signal("bodies.bob.position.y"), np.sin(times))
    np.testing.assert_array_equal(r.signal("joints.pin.reaction.mz"), 5 * times)
    np.testing.assert_array_equal(r.signal("forces.spr.force"), -2 * times)
    assert r.units["joints.pin.position"] == "rad" and r.units["forces.spr.force"] == "N m"
    s = r.stats
    assert (s.status, s.steps, s.rejected_steps, s.newton_iterations, s.jacobian_evaluations) == \
        ("ok", 123, 4, 456, 7)
    assert (s.max_position_drift, s.cpu_time, s.integrator, s.t_reached) == (1e-12, 0.5, "gen-alpha", 0.22)
    assert r.model_toml == MODEL and r.attrs["format_version"] == FORMAT_VERSION
    assert r.attrs["model_path"] == str(model.path)
    with h5py.File(path) as f:
        assert f["bodies/bob/position"].attrs["unit"] == "m" and f["time"].attrs["unit"] == "s"
        assert f["joints/pin/reaction"].attrs["unit"] == "N, N, N, N m, N m, N m"


def test_failed_run_keeps_data_up_to_t(model, tmp_path):
    path = tmp_path / "fail.h5"
    times = np.arange(25) * 0.01
    write(model, path, times, flush_every=10, status="failed",
          message="at t = 0.245 s: Newton iteration diverged", t_reached=0.245)
    assert path.is_file() and not part_files(path) and not lock_path(path).exists()
    r = read_results(path)
    assert r.stats.status == "failed" and "Newton iteration diverged" in r.stats.message
    assert r.stats.t_reached == 0.245 and r.stats.steps == -1  # not reported: -1
    np.testing.assert_array_equal(r.time, times)  # everything before the failure is kept
    np.testing.assert_array_equal(r.signal("joints.pin.position"), times)


def test_exception_inside_writer_context_closes_as_failed(model, tmp_path):
    path = tmp_path / "boom.h5"
    with pytest.raises(RuntimeError, match="solver blew up"):
        with ResultsWriter(path, model, flush_every=3) as w:
            for t in (0.0, 0.1, 0.2, 0.3):
                w.append(t, record(t))
            raise RuntimeError("solver blew up")
    r = read_results(path)
    assert r.stats.status == "failed" and "t = 0.3 s" in r.stats.message and "solver blew up" in r.stats.message
    assert len(r.time) == 4 and r.stats.t_reached == 0.3
    assert not part_files(path) and not lock_path(path).exists()


def test_no_sample_at_all(model, tmp_path):
    path = tmp_path / "empty.h5"
    ResultsWriter(path, model).close(status="failed", message="at t = 0 s: inconsistent initial conditions")
    r = read_results(path)
    assert r.time.shape == (0,) and r.signal("joints.pin.position").shape == (0,)
    assert r.stats.status == "failed"


def test_data_reach_the_disk_at_each_flush(model, tmp_path):
    path = tmp_path / "live.h5"
    w = ResultsWriter(path, model, flush_every=5)
    for t in np.arange(12) * 0.1:
        w.append(t, record(t))
    # 11 samples flushed (the first at once, then 5 + 5), 1 buffered. A copy of the file as it
    # is on disk now (what a killed process would leave behind) is a readable results file
    # with the flushed samples.
    crash = tmp_path / "crash.h5"
    shutil.copyfile(w.part, crash)
    r = read_results(crash)
    assert r.time.shape == (11,) and r.stats.status == "running"
    np.testing.assert_array_equal(r.signal("joints.pin.position"), np.arange(11) * 0.1)
    w.close({"status": "ok"})
    assert len(read_results(path).time) == 12


@pytest.mark.parametrize("mutate, match", [
    (lambda r: r.pop("forces/spr/value"), r"missing \['forces/spr/value'\]"),
    (lambda r: r.update({"bodies/bob/q": [0.0]}), r"new \['bodies/bob/q'\]"),
    (lambda r: r.update({"joints/pin/position": [0.0, 1.0]}), r"/joints/pin/position .* shape \(2,\), expected \(1,\)"),
])
def test_inconsistent_records(model, tmp_path, mutate, match):
    w = ResultsWriter(tmp_path / "x.h5", model)
    w.append(0.0, record(0.0))
    bad = record(0.1)
    mutate(bad)
    with pytest.raises(ResultsError, match=match):
        w.append(0.1, bad)
    w.close({"status": "ok"})


def test_time_must_increase(model, tmp_path):
    w = ResultsWriter(tmp_path / "x.h5", model)
    w.append(0.1, record(0.1))
    with pytest.raises(ResultsError, match=r"sample time 0.1 s is not after the previous 0.1 s"):
        w.append(0.1, record(0.1))
    w.close({"status": "ok"})


def test_signal_source_not_recorded(model, tmp_path):
    rec = record(0.0)
    del rec["joints/pin/reaction"]
    w = ResultsWriter(tmp_path / "x.h5", model)
    with pytest.raises(ResultsError, match=r"'joints.pin.reaction.mz' needs /joints/pin/reaction"):
        w.append(0.0, rec)
    w.close(status="failed", message="test")


# ------------------------------------------------------------------ reader errors
def test_read_missing_file(tmp_path):
    with pytest.raises(ResultsError, match=r"nope.h5: no such results file"):
        read_results(tmp_path / "nope.h5")


def test_read_not_hdf5(tmp_path):
    path = tmp_path / "text.h5"
    path.write_text("hello")
    with pytest.raises(ResultsError, match=r"text.h5: not a readable HDF5 results file"):
        read_results(path)


def test_read_missing_time_and_bad_lengths(model, tmp_path):
    path = tmp_path / "r.h5"
    write(model, path, np.arange(5) * 0.1)
    with h5py.File(path, "a") as f:
        del f["bodies/bob/velocity"]
        f["bodies/bob/velocity"] = np.zeros((4, 3))
    with pytest.raises(ResultsError, match=r"dataset /bodies/bob/velocity has 4 samples, /time has 5"):
        read_results(path)
    with h5py.File(path, "a") as f:
        del f["time"]
    with pytest.raises(ResultsError, match=r"dataset /time is missing"):
        read_results(path)


def test_read_wrong_version(model, tmp_path):
    path = tmp_path / "r.h5"
    write(model, path, [0.0, 0.1])
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = "9.0"
    with pytest.raises(ResultsError, match=r"format_version '9.0'"):
        read_results(path)


def test_unknown_names_list_what_exists(model, tmp_path):
    path = tmp_path / "r.h5"
    write(model, path, [0.0, 0.1])
    r = read_results(path)
    with pytest.raises(ResultsError, match=r"no signal 'joints.pin.angle' in the file \(have: joints.pin.position"):
        r.signal("joints.pin.angle")
    with pytest.raises(ResultsError, match=r"no body 'bobb'.*have: bob"):
        r.body("bobb")


# ------------------------------------------------------------------ plots
def test_plot_png(model, tmp_path):
    from flexsim.plot import plot_signals

    path = tmp_path / "r.h5"
    write(model, path, np.arange(30) * 0.01)
    out = plot_signals(path)
    assert out == tmp_path / "r.png"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out2 = plot_signals(path, tmp_path / "p.png", ["bodies/bob/position", "joints.pin.position"])
    assert out2.stat().st_size > 1000
    with pytest.raises(ResultsError, match=r"no signal 'bodies.bob.q.1'"):
        plot_signals(path, tmp_path / "q.png", ["bodies.bob.q.1"])
    assert not (tmp_path / "q.png").exists()


def test_a_figure_made_beforehand_gives_the_same_png(model, tmp_path):
    # the plot worker makes the figure while the run integrates (flexsim.plot.new_figure);
    # drawn into, it must give the bytes of a figure made afterwards; one of the wrong size,
    # or one already drawn into, is not used
    from flexsim.plot import new_figure, plot_signals

    path = tmp_path / "r.h5"
    write(model, path, np.arange(30) * 0.01)
    fresh = plot_signals(path, tmp_path / "fresh.png").read_bytes()
    n = len(read_results(path).signals)
    used = new_figure(n)
    assert plot_signals(path, tmp_path / "early.png", figure=used).read_bytes() == fresh
    assert any(ax.has_data() for ax in used[1])  # it was drawn into, not a copy
    assert plot_signals(path, tmp_path / "again.png", figure=used).read_bytes() == fresh
    wrong = new_figure(n + 1)
    assert plot_signals(path, tmp_path / "wrong.png", figure=wrong).read_bytes() == fresh
    assert not any(ax.has_data() for ax in wrong[1])
    with pytest.raises(ValueError, match="at least one signal, got 0"):
        new_figure(0)


def test_signals_in_the_record_are_stored_as_given(model, tmp_path):
    # The simulator may compute signals itself ("signals/<text>" in the record); the writer then
    # stores its values (here deliberately different from the writer's own formula) and adds units.
    path = tmp_path / "r.h5"
    w = ResultsWriter(path, model, flush_every=2)
    for t in (0.0, 0.1, 0.2):
        rec = record(t)
        rec["signals/joints.pin.position"] = 100.0 + t
        w.append(t, rec)
    w.close({"status": "ok", "function_evaluations": 9, "dropped_constraints": ("weld[0]", "weld[1]")})
    r = read_results(path)
    np.testing.assert_array_equal(r.signal("joints.pin.position"), [100.0, 100.1, 100.2])
    np.testing.assert_array_equal(r.signal("forces.spr.force"), [0.0, -0.2, -0.4])
    assert r.units["joints.pin.position"] == "rad" and list(r.signals)[0] == "joints.pin.position"
    assert r.stats.extra == {"function_evaluations": 9, "dropped_constraints": "weld[0], weld[1]"}


def test_slow_runs_are_flushed_by_wall_clock(model, tmp_path, monkeypatch):
    import flexsim.results.writer as results_mod

    # creation, flush of sample 1 (at once), sample 2 (1 s later), sample 3 (20 s later), its flush
    clock = iter([0.0, 1.0, 2.0, 20.0, 21.0, 22.0])
    monkeypatch.setattr(results_mod, "monotonic", lambda: next(clock))
    path = tmp_path / "slow.h5"
    w = ResultsWriter(path, model, flush_every=1000)
    w.append(0.0, record(0.0))
    assert w._written == 1  # the first sample goes to disk at once
    w.append(0.1, record(0.1))
    assert w._written == 1  # 1 s after the last flush: still buffered
    w.append(0.2, record(0.2))
    assert w._written == 3  # more than FLUSH_SECONDS since the last flush: on disk
    w.close({"status": "ok"})


# ---------------------------------------------------------------- one writer per output (issue 13.2)
def test_second_writer_on_the_same_output_is_refused_before_it_touches_anything(model, tmp_path):
    path = tmp_path / "r.h5"
    first = ResultsWriter(path, model, flush_every=3)
    for t in (0.0, 0.1, 0.2, 0.3):
        first.append(t, record(t))
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(ResultsError, match=rf"r.h5: another run is writing this results file "
                                           rf"\(pid {os.getpid()}, started .*\); wait for it to end"):
        ResultsWriter(path, model)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no second temporary file, lock kept
    first.append(0.4, record(0.4))
    first.close({"status": "ok"})
    r = read_results(path)  # the first writer's file is whole
    np.testing.assert_array_equal(r.time, [0.0, 0.1, 0.2, 0.3, 0.4])
    assert not lock_path(path).exists() and not part_files(path)
    ResultsWriter(path, model).close({"status": "ok"})  # free again once the first is done


def test_temporary_files_are_each_writers_own(model, tmp_path):
    a = ResultsWriter(tmp_path / "a.h5", model)
    b = ResultsWriter(tmp_path / "b.h5", model)
    assert a.part != b.part and a.part.name.startswith("a.h5.") and a.part.name.endswith(".part")
    a.close({"status": "ok"})
    b.close({"status": "ok"})


def test_stale_lock_of_a_dead_process_is_taken_over_with_a_warning(model, tmp_path, caplog):
    path = tmp_path / "r.h5"
    part = tmp_path / "r.h5.abc123.part"
    part.write_bytes(b"data of the killed run")
    # what a SIGKILLed run leaves: its lock file (the kernel dropped the flock with the process)
    lock_path(path).write_text(f"pid 999999\nhost x\nstarted 2026-01-01T00:00:00+00:00\npart {part}\n")
    with caplog.at_level(logging.WARNING, logger="flexsim.results"):
        w = ResultsWriter(path, model)
    assert "an earlier run (pid 999999, started 2026-01-01T00:00:00+00:00) did not end cleanly" in caplog.text
    assert f"its data up to the kill are in {part}" in caplog.text
    w.append(0.0, record(0.0))
    w.close({"status": "ok"})
    assert part.read_bytes() == b"data of the killed run"  # the other run's file is not ours to touch
    assert len(read_results(path).time) == 1


def test_lock_is_exclusive_between_lock_objects(tmp_path):
    path = tmp_path / "r.h5"
    with OutputLock(path):
        with pytest.raises(ResultsError, match="another run is writing this results file"):
            OutputLock(path).acquire()
    OutputLock(path).acquire().release()
    assert not lock_path(path).exists()


# ---------------------------------------------------------------- interrupts (issue 13.5)
@pytest.fixture
def default_ctrl_c():
    """Python's own SIGINT handler (KeyboardInterrupt) for the test's duration, as in a
    script. The suite may run with SIGINT ignored: a command started in the background
    (``&``) of a non-interactive shell inherits SIG_IGN for SIGINT, and Python then keeps
    it (the fresh-clone suite failed this test once so; no test leaves it behind). What is
    tested is how the writer delivers a held signal to the handler that was there."""
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, saved)


def test_signal_during_a_write_is_held_until_the_file_is_consistent(model, tmp_path,
                                                                     default_ctrl_c):
    """SIGINT raised while the writer flushes would leave datasets of unequal lengths; it
    is held and delivered (as KeyboardInterrupt) after the flush."""
    path = tmp_path / "r.h5"
    w = ResultsWriter(path, model, flush_every=2)
    w.append(0.0, record(0.0))
    original = w._write
    calls = []

    def write_and_interrupt(key, data, new):
        original(key, data, new)
        if not calls:
            calls.append(key)
            signal.raise_signal(signal.SIGINT)  # arrives after the first dataset of the flush

    w._write = write_and_interrupt
    w.append(0.1, record(0.1))
    with pytest.raises(KeyboardInterrupt):
        w.append(0.2, record(0.2))  # the flush completes, then the interrupt is delivered
    w._write = original
    w.close(status="interrupted", message="interrupted at t = 0.2 s")
    r = read_results(path)  # every dataset has the samples of /time
    np.testing.assert_array_equal(r.time, [0.0, 0.1, 0.2])
    np.testing.assert_array_equal(r.joint("pin").position[:, 0], [0.0, 0.1, 0.2])
    assert r.stats.status == "interrupted" and r.stats.t_reached == pytest.approx(0.2)


def test_keyboard_interrupt_inside_writer_context_closes_as_interrupted(model, tmp_path):
    path = tmp_path / "ki.h5"
    with pytest.raises(KeyboardInterrupt):
        with ResultsWriter(path, model) as w:
            for t in (0.0, 0.1):
                w.append(t, record(t))
            raise KeyboardInterrupt
    r = read_results(path)
    assert r.stats.status == "interrupted" and r.stats.message == "interrupted at t = 0.1 s"
    assert len(r.time) == 2 and not part_files(path) and not lock_path(path).exists()


def test_without_flock_the_run_goes_on_with_a_warning(model, tmp_path, caplog, monkeypatch):
    """Where flock does not exist (no fcntl) or the file system refuses it, the output is
    not protected: said in a warning, and the results are still written."""
    import sys

    monkeypatch.setitem(sys.modules, "fcntl", None)  # import fcntl -> ImportError
    path = tmp_path / "r.h5"
    with caplog.at_level(logging.WARNING, logger="flexsim.results"):
        w = ResultsWriter(path, model)
    assert "cannot lock r.h5.lock (no flock on this system): a second run on this output would not be stopped" \
        in caplog.text
    w.append(0.0, record(0.0))
    w.close({"status": "ok"})
    assert len(read_results(path).time) == 1 and not lock_path(path).exists()


def test_rejected_sample_leaves_no_trace_and_key_order_does_not_matter(model, tmp_path):
    """The writer's row buffer: a record failing its shape check half-way is not counted
    (the next good one takes its row), a record with the same keys in another order (or with
    a leading '/') lands in the same datasets, and more samples than the initial buffer holds
    (256 rows) before a flush all arrive. Exact equality: values are only copied."""
    path = tmp_path / "o.h5"
    w = ResultsWriter(path, model, flush_every=10_000)
    times = np.arange(600) * 1e-3
    for k, t in enumerate(times):
        rec = record(t)
        if k == 300:
            bad = dict(rec, **{"forces/spr/value": [1.0, 2.0]})  # the last key: all others written
            with pytest.raises(ResultsError, match=r"/forces/spr/value .* shape \(2,\), expected \(1,\)"):
                w.append(t, bad)
            assert w.samples == 300 and w.t_last == times[299]
        if k % 2:
            rec = {"/" + key: rec[key] for key in reversed(list(rec))}
        w.append(t, rec)
    w.close({"status": "ok"})
    r = read_results(path)
    np.testing.assert_array_equal(r.time, times)
    np.testing.assert_array_equal(r.body("bob").rotation[:, 0, 1], -np.sin(times))
    np.testing.assert_array_equal(r.joint("pin").reaction[:, 4], 4 * times)
    np.testing.assert_array_equal(r.force("spr")[:, 0], -2 * times)
    np.testing.assert_array_equal(r.signal("joints.pin.reaction.mz"), 5 * times)
    assert r.joint("weld").position.shape == (600, 0)
