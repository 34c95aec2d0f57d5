"""Faults of a run seen from outside, with real processes and real signals (issue 13, items 2, 5).

- Two ``flexsim run`` on one results file: the second is refused with one line before it
  creates anything, the first's results are whole.
- SIGINT and SIGTERM end a run the same way: the results up to the last output sample in
  the normal file, ``status = "interrupted"``, the time reached, and a line saying where.
- SIGKILL leaves the previous results file as it was; the next run takes the stale lock over.

The model is the rigid slider crank (fast to start) with an end time no machine reaches
before the test stops the run, so nothing here depends on the speed of the machine: the
tests wait for states (a lock file, a flushed sample), never for a time.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import flexsim
from cli.flexsim import main
from flexsim.results import lock_path, part_files

REPO = Path(__file__).resolve().parents[2]
RIGID = REPO / "examples" / "slider_crank" / "model_rigid.toml"
#: Longest wait [s] for a subprocess to reach a state (the first run after an install
#: compiles numba kernels for about a minute on a 2-core machine): a hang guard, not a timing.
PATIENCE = 900.0
OUTPUT_STEP = 0.01  # [s], [simulation].output_step of the rigid slider crank
LONG = "1e6"  # [s] end time never reached: every long run here is stopped by the test


@pytest.fixture
def model(tmp_path) -> Path:
    text = RIGID.read_text()
    assert f"output_step = {OUTPUT_STEP}" in text and "plot = true" in text
    path = tmp_path / "model.toml"
    path.write_text(text.replace("plot = true", "plot = false"))
    return path


def start(model: Path, *args: str) -> subprocess.Popen:
    """``flexsim run MODEL ARGS`` in a new process (the installed command line)."""
    code = "import sys; from cli.flexsim import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-c", code, "run", str(model), *args], cwd=model.parent,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(condition, procs=(), what: str = "") -> None:
    """Poll ``condition`` until true; fail if a process in ``procs`` ended first."""
    deadline = time.monotonic() + PATIENCE
    while not condition():
        for p in procs:
            if p.poll() is not None:
                out, err = p.communicate()
                pytest.fail(f"process ended (rc {p.returncode}) before {what}:\n{out}\n{err}")
        if time.monotonic() > deadline:
            pytest.fail(f"gave up waiting for {what}")
        time.sleep(0.05)


def lock_holder_pid(results: Path) -> int | None:
    match = re.search(r"^pid (\d+)$", lock_path(results).read_text(), re.M) if lock_path(results).is_file() else None
    return int(match.group(1)) if match else None


def samples_on_disk(results: Path) -> int:
    """Samples a running writer has flushed to its temporary file (0 while unreadable)."""
    for part in part_files(results):
        try:
            with h5py.File(part, "r", locking=False) as f:
                return int(f["time"].shape[0])
        except (OSError, KeyError):
            return 0
    return 0


def running(results: Path, proc: subprocess.Popen, samples: int = 1) -> None:
    """Wait until ``proc`` holds the lock and ``samples`` samples are on disk (the first is
    written at once, the next ones at the writer's next flush)."""
    wait_for(lambda: lock_holder_pid(results) == proc.pid and samples_on_disk(results) >= samples, [proc],
             f"{samples} samples of the run on disk")


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def assert_whole_interrupted_file(results: Path, signame: str) -> flexsim.Results:
    """The file is readable, says how the run ended, and holds every sample up to then."""
    r = flexsim.read_results(results)
    assert r.stats.status == "interrupted" and f"interrupted by {signame} at t = " in r.stats.message
    assert len(r.time) >= 1 and r.time[0] == 0.0 and r.stats.t_reached == r.time[-1]
    # nothing lost: one sample per output step from 0 to the time reached (1e-9 s: the
    # output times are multiples of the step accumulated in floating point)
    np.testing.assert_allclose(r.time, OUTPUT_STEP * np.arange(len(r.time)), rtol=0, atol=1e-9)
    assert all(len(j.position) == len(r.time) for j in r.joints.values())
    assert not lock_path(results).exists() and not part_files(results)
    return r


# ------------------------------------------------------------------ two runs, one output (13.2)
def test_second_run_on_the_same_output_is_refused_and_the_first_is_not_damaged(model):
    results = model.with_name("model.results.h5")
    first = start(model, "--t-end", LONG)
    try:
        running(results, first)
        before = {p.name: p.stat().st_ino for p in model.parent.iterdir()}
        second = start(model, "--t-end", LONG)
        out, err = second.communicate(timeout=PATIENCE)
        assert second.returncode == 1 and out == ""
        assert err.strip() == (f"flexsim: error: {results}: another run is writing this results file "
                               f"(pid {first.pid}, started {err.split('started ')[1].split(')')[0]}); "
                               "wait for it to end, stop it, or write elsewhere with -o")
        # refused before it touched anything: no file created, replaced or removed
        assert {p.name: p.stat().st_ino for p in model.parent.iterdir()} == before
        assert first.poll() is None  # the first run goes on
        first.send_signal(signal.SIGTERM)
        out, err = first.communicate(timeout=PATIENCE)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 128 + signal.SIGTERM, err
    assert_whole_interrupted_file(results, "SIGTERM")


def test_two_runs_started_at_the_same_instant(model):
    """Used to fail with a raw HDF5 lock message; now exactly one runs, the other gets the line."""
    results = model.with_name("model.results.h5")
    procs = [start(model, "--t-end", LONG), start(model, "--t-end", LONG)]
    try:
        wait_for(lambda: any(p.poll() is not None for p in procs), (), "one of the two runs to give up")
        loser = next(p for p in procs if p.poll() is not None)
        winner = next(p for p in procs if p is not loser)
        out, err = loser.communicate()
        assert loser.returncode == 1 and len(err.strip().splitlines()) == 1, err
        assert f"{results}: another run is writing this results file" in err and "HDF5" not in err
        running(results, winner)
        winner.send_signal(signal.SIGINT)
        winner.communicate(timeout=PATIENCE)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    assert winner.returncode == 128 + signal.SIGINT
    assert_whole_interrupted_file(results, "SIGINT")


# ------------------------------------------------------------------ interrupts (13.5)
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_and_sigterm_keep_the_results_in_the_output_file(model, signum):
    results = model.with_name("out.results.h5")
    proc = start(model, "--t-end", LONG, "-o", results.name)
    try:
        running(results, proc, samples=2)  # past the first flush: the buffer is flushed at the end
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=PATIENCE)
    finally:
        if proc.poll() is None:
            proc.kill()
    name = signal.Signals(signum).name
    assert proc.returncode == 128 + signum, err
    r = assert_whole_interrupted_file(results, name)
    t = f"{r.stats.t_reached:.6g}"
    assert "Traceback" not in err and err.strip() == (
        f"flexsim: {model}: run interrupted by {name} at t = {t} s; the results up to t = {t} s "
        f"are in {results.name} (status 'interrupted')")
    assert r.stats.t_reached > 0.0
    assert f"status             interrupted: interrupted by {name} at t = {t} s" in out
    assert r.stats.steps > 0 and r.stats.integrator == "gen-alpha"  # the run's statistics are kept


def test_sigkill_leaves_the_previous_results_intact_and_the_next_run_takes_over(model, caplog):
    results = model.with_name("model.results.h5")
    assert main(["run", str(model), "--t-end", "0.05", "--no-plot"]) == 0
    previous = digest(results)
    proc = start(model, "--t-end", LONG)
    try:
        running(results, proc)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=PATIENCE)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert digest(results) == previous  # the previous results file as it was
    assert flexsim.read_results(results).stats.status == "ok"
    [part] = part_files(results)  # the killed run's own temporary file, with what it flushed
    killed = flexsim.read_results(part)
    assert killed.stats.status == "running" and len(killed.time) >= 1
    assert lock_holder_pid(results) == proc.pid  # its lock file is left, its flock is gone
    with caplog.at_level(logging.WARNING, logger="flexsim.results"):
        assert main(["run", str(model), "--t-end", "0.02", "--no-plot"]) == 0
    assert f"an earlier run (pid {proc.pid}" in caplog.text and f"are in {part}" in caplog.text
    r = flexsim.read_results(results)
    assert r.stats.status == "ok" and r.time[-1] == pytest.approx(0.02)
    assert not lock_path(results).exists() and part_files(results) == [part]  # not ours to remove
