"""Studies as Dask tasks: the same results as one by one, a killed worker, --resume.

A LocalCluster of 2 single-threaded workers on the pendulum of ``study_models`` (1 s, gen-alpha,
a few tolerances): short runs, so the cluster's start (a few seconds) dominates.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
import study_models as sm
from dist_helpers import KillOnce, Slow, StopAfter, worker_profiler_enabled

from flexsim.errors import FlexsimError
from flexsim.studies.executor import FileRun, StudyRuns, cached_model, kernel_compiles, run_file
from flexsim.studies.precision import precision_study
from flexsim.studies.runs import RunSettings, simulator_runner
from flexsim.studies.stability import stability_study

pytest.importorskip("distributed")

TOLS = (1e-3, 1e-4, 1e-5)
KW = dict(integrators=["gen-alpha", "gen-alpha-fixed"], tolerances=TOLS, steps=[2e-2, 1e-2],
          reference="gen-alpha", reference_tolerance=1e-8, budget=30.0)


def _spec(tmp_path):
    import flexsim

    return flexsim.load(sm.pendulum(tmp_path)).spec


def test_local_cluster_equals_serial_and_survives_a_killed_worker(tmp_path):
    """Two workers give the very numbers of one process (same code on the same inputs: the errors
    are computed from bit-identical samples); a worker killed mid-study loses no run."""
    spec = _spec(tmp_path)
    serial = precision_study(spec, **KW)
    with StudyRuns(workers=2, progress=False) as runs:
        dist = precision_study(spec, **KW, runs=runs)
        assert runs.summary() == f"{len(serial.points)} ran (0 failed), 0 reused"
        # the kernels were loaded (or compiled) once per worker by the warm-up: no task compiled
        compiles = runs.pool.client.run(kernel_compiles)
        assert len(compiles) == 2 and all(c["after"] == 0 for c in compiles.values()), compiles
        # Dask's stack sampler is off on the LocalCluster's workers (about 8 % of a run's CPU)
        assert set(runs.pool.client.run(worker_profiler_enabled).values()) == {False}
        killed = stability_study(spec, runner=KillOnce(tmp_path / "killed", 1e-4), **KW, runs=runs)
        # two studies together (one pool of tasks) give what each gives alone
        both = runs.together([lambda r: precision_study(spec, **KW, runs=r),
                              lambda r: stability_study(spec, **KW, use_reference=False, runs=r)])
        # also on the worker started in place of the killed one (if it has joined yet)
        assert all(c["after"] == 0 for c in runs.pool.client.run(kernel_compiles).values())
    key = [(p.method, p.setting, p.status, dict(p.errors), p.steps) for p in serial.points]
    assert [(p.method, p.setting, p.status, dict(p.errors), p.steps) for p in dist.points] == key
    assert "runs on 1 machine(s)" in dist.machine
    assert (tmp_path / "killed").is_file(), "the runner never killed its worker"
    assert [(p.method, p.setting, p.status, dict(p.errors), p.steps) for p in both[0].points] == key
    alone = stability_study(spec, **KW, use_reference=False)
    assert [(c.method, c.setting, c.verdict, c.t_reached) for c in both[1].cells] == \
        [(c.method, c.setting, c.verdict, c.t_reached) for c in alone.cells]
    reference = stability_study(spec, **KW)
    assert [(c.method, c.setting, c.verdict, c.error) for c in killed.cells] == \
        [(c.method, c.setting, c.verdict, c.error) for c in reference.cells]
    assert all(c.verdict == "ok" for c in killed.cells if c.setting == 1e-4)


def test_resume_reruns_nothing_finished(tmp_path):
    """A study stopped by Ctrl-C after 2 runs: --resume runs only the others, same results."""
    spec = _spec(tmp_path)
    cache = tmp_path / "cache"
    first = StopAfter(2)
    with pytest.raises(KeyboardInterrupt):
        stability_study(spec, runner=first, use_reference=False, **KW, runs=StudyRuns(cache_dir=cache))
    again = StopAfter(None)
    runs = StudyRuns(cache_dir=cache, resume=True)
    smap = stability_study(spec, runner=again, use_reference=False, **KW, runs=runs)
    n = len(smap.cells)
    assert len(again.calls) == n - 2 and runs.summary() == f"{n - 2} ran (0 failed), 2 reused"
    assert first.calls[0] not in again.calls and first.calls[1] not in again.calls
    fresh = stability_study(spec, use_reference=False, **KW)
    assert [(c.setting, c.verdict, c.t_reached) for c in smap.cells] == \
        [(c.setting, c.verdict, c.t_reached) for c in fresh.cells]


def test_run_options_are_checked():
    with pytest.raises(FlexsimError, match="workers: expected a whole number >= 1"):
        StudyRuns(workers=0)
    with pytest.raises(FlexsimError, match="resume needs a cache directory"):
        StudyRuns(resume=True)
    with pytest.raises(FlexsimError, match="scheduler: expected an address"):
        StudyRuns(scheduler=" ")


def test_cached_run_keeps_samples_and_machine(tmp_path):
    spec = _spec(tmp_path)
    runs = StudyRuns(cache_dir=tmp_path / "c")
    out, = runs.run(simulator_runner, spec,
                    [RunSettings(tolerance=1e-4)])
    again = StudyRuns(cache_dir=tmp_path / "c", resume=True)
    back, = again.run(simulator_runner, spec,
                      [RunSettings(tolerance=1e-4)])
    assert again.reused == 1 and again.ran == 0 and back.machine == out.machine != ""
    for name in out.signals:
        np.testing.assert_array_equal(back.signals[name], out.signals[name])
    assert math.isclose(back.cpu_time, out.cpu_time)


def test_a_model_file_is_loaded_once_per_process_and_again_when_changed(tmp_path):
    """Runs of a model file through the per-process model cache give the samples of a fresh load bit
    for bit (the records are not changed by a run); a changed file is loaded again."""
    import flexsim

    path = sm.pendulum(tmp_path)
    settings = RunSettings(integrator="gen-alpha", tolerance=1e-4)
    first, second = run_file(FileRun(str(path), settings)), run_file(FileRun(str(path), settings))
    fresh = simulator_runner(flexsim.load(path).spec, settings)
    for name in fresh.signals:
        np.testing.assert_array_equal(first.signals[name], fresh.signals[name])
        np.testing.assert_array_equal(second.signals[name], fresh.signals[name])
    assert cached_model(path) is cached_model(path)
    old = cached_model(path)
    text = path.read_text()
    path.write_text(text.replace("t_end = 1.0", "t_end = 0.5") + "\n")
    assert cached_model(path) is not old
    assert cached_model(path).spec.text != old.spec.text


def test_expected_steps_put_tight_tolerances_and_small_steps_first(tmp_path):
    """The order a batch starts its runs in (longest first): steps of a fixed-step method are
    t_end / h exactly; an adaptive method's grow as the tolerance tightens; unknown is NaN."""
    from flexsim.studies.runs import expected_steps

    spec = _spec(tmp_path)  # 1 s, tolerance 1e-6, step 1e-2, gen-alpha
    assert expected_steps(spec, RunSettings(integrator="gen-alpha-fixed", step=1e-3)) == pytest.approx(1000.0)
    assert expected_steps(spec, RunSettings(integrator="gen-alpha-fixed")) == pytest.approx(100.0)
    assert expected_steps(spec, RunSettings(integrator="gen-alpha-fixed", t_end=0.5)) == pytest.approx(50.0)
    loose, model, tight = (expected_steps(spec, RunSettings(integrator="radau-index1", tolerance=t))
                           for t in (1e-3, None, 1e-9))
    assert loose < model < tight
    assert math.isnan(expected_steps(object(), RunSettings()))


def test_ctrl_c_while_studies_run_together_stops_them_and_keeps_finished_runs(tmp_path):
    """Ctrl-C while two studies run together on a cluster (sent when the first run is stored)
    ends both at once (their unfinished tasks cancelled, their threads joined), is raised,
    leaves the finished runs in the cache, and the pool takes the next batch."""
    import signal
    import threading

    spec = _spec(tmp_path)
    slow = Slow(1.0)
    cache = tmp_path / "cache"
    # two studies of five runs each, no run in both (their own tolerances and steps)
    grids = (((1e-3, 1e-4, 1e-5), (2e-2, 1e-2)), ((2e-3, 2e-4, 2e-5), (4e-2, 5e-3)))

    def studies_of(runner):
        return [lambda r, tols=tols, steps=steps: stability_study(
            spec, runner=runner, **dict(KW, tolerances=tols, steps=steps), use_reference=False, runs=r)
            for tols, steps in grids]

    studies = studies_of(slow)
    try:  # Ctrl-C as in a terminal: a test runner's worker process may ignore SIGINT
        before = signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread: no signal handler can be set here
        pytest.skip("needs the main thread to take SIGINT")
    try:
        sent = []

        def ctrl_c_after_the_first_stored_run():
            deadline = time.perf_counter() + 120.0
            while not list(cache.glob("run-*.npz")) and time.perf_counter() < deadline:
                time.sleep(0.02)
            sent.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)

        with StudyRuns(workers=2, progress=False, cache_dir=cache) as runs:
            runs.pool.client  # noqa: B018 (the cluster up before the studies start)
            watcher = threading.Thread(target=ctrl_c_after_the_first_stored_run, daemon=True)
            watcher.start()
            with pytest.raises(KeyboardInterrupt):
                runs.together(studies)
            stopped_after = time.perf_counter() - sent[0]
            watcher.join()
            # the studies' threads have ended, and no run finishes after the stop
            assert not [t.name for t in threading.enumerate() if t.name.startswith("study")]
            at_stop = len(list(cache.glob("run-*.npz")))
            time.sleep(1.5)
            assert len(list(cache.glob("run-*.npz"))) == at_stop
            again = runs.run(simulator_runner, spec, [RunSettings(integrator="gen-alpha", tolerance=1e-3)])
    finally:
        signal.signal(signal.SIGINT, before)
    # at the first stored run >= 8 of the 10 one-second runs were still to go (>= 4 s on 2 workers)
    assert stopped_after < 2.0, stopped_after
    assert again[0].ok
    # what was stored is whole and reused: resumed in process, the two studies run only the rest
    stored = at_stop  # the studies' runs (the cache holds the next batch's run too)
    resumed = StudyRuns(cache_dir=cache, resume=True)
    # the same runner (the cache key names its class), without the sleep
    resumed.together(studies_of(Slow(0.0)))
    assert resumed.summary() == f"{10 - stored} ran (0 failed), {stored} reused"
    assert stored < 10  # the stop came while runs were still to go
