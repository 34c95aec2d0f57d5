"""``flexsim sweep``: points, summary, a failing point, --resume, bad --set, and a real
``dask scheduler`` with two ``dask worker`` processes on localhost."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli.flexsim import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "flexsim" / "studies"))
import study_models as sm  # noqa: E402

SETS = ["--set", "joints.pin.initial.position=0.2,0.4", "--set", "simulation.tolerance=1e-4,1e-6"]


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_sweep_grid_summary_matches_single_runs(tmp_path, capsys):
    """Each point's figures are those of the model run alone with the same values (the sweep
    only places values and reads the samples back: equal to the last bit)."""
    import flexsim
    import numpy as np

    model = sm.pendulum(tmp_path)
    out = tmp_path / "sw"
    assert main(["sweep", str(model), *SETS, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 points" in text and "4 ran (0 failed), 0 reused" in text
    rows = _rows(out / "sweep.csv")
    assert [(r["joints.pin.initial.position"], r["simulation.tolerance"]) for r in rows] == \
        [("0.2", "0.0001"), ("0.2", "1e-06"), ("0.4", "0.0001"), ("0.4", "1e-06")]
    alone = flexsim.load(model).with_values({"joints.pin.initial.position": 0.4, "simulation.tolerance": 1e-6})
    y = alone.run(None).results.signal("joints.pin.position")
    fig = json.loads((out / "point-003.json").read_text())["figures"]["joints.pin.position"]
    assert fig["final"] == float(y[-1])
    assert fig["max"] == float(np.max(y)) == 0.4  # released from rest at 0.4 rad
    assert fig["min"] == float(np.min(y))
    # RMS: the same samples; summation order may differ from this one by round-off
    assert math.isclose(fig["rms"], float(np.sqrt(np.mean(y * y))), rel_tol=1e-12)
    # the table rounds for reading (6 significant digits)
    assert math.isclose(float(rows[3]["joints.pin.position:final"]), fig["final"], rel_tol=1e-5)
    assert all((out / f"point-{i:03d}.results.h5").is_file() for i in range(4))
    assert (out / "sweep.md").is_file() and (out / "sweep-joints.pin.position.png").is_file()


def test_zip_failing_point_and_resume(tmp_path, capsys):
    """A point that fails (a CPU budget no run can meet) is recorded with its reason, the others
    finish, the exit code says so; --resume then runs nothing that finished."""
    model = sm.pendulum(tmp_path)
    out = tmp_path / "sw"
    args = ["sweep", str(model), "--zip", "--set", "simulation.max_cpu_time=100,1e-9,100",
            "--set", "joints.pin.initial.position=0.1,0.2,0.3", "-o", str(out)]
    assert main(args) == 1
    text = capsys.readouterr().out
    assert "3 ran (1 failed), 0 reused" in text and "point 1" in text and "budget" in text
    rows = _rows(out / "sweep.csv")
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    stamp = {i: (out / f"point-{i:03d}.results.h5").stat().st_mtime_ns for i in (0, 2)}
    assert main(args + ["--resume"]) == 1
    assert "0 ran (0 failed), 3 reused" in capsys.readouterr().out
    assert {i: (out / f"point-{i:03d}.results.h5").stat().st_mtime_ns for i in (0, 2)} == stamp
    (out / "point-002.json").unlink()  # as if interrupted before point 2 finished
    assert main(args + ["--resume"]) == 1
    assert "1 ran (0 failed), 2 reused" in capsys.readouterr().out


@pytest.mark.parametrize("sets, message", [
    (["--set", "bodies.nope.mass=1,2"], "no body 'nope'"),
    (["--set", "bodies.bob.mass=1,-2"], "mass"),
    (["--set", "simulation.tolerance"], "expected KEY=V1,V2"),
    (["--set", "simulation.tolerance=1e-3,"], "empty value"),
    (["--zip", "--set", "simulation.tolerance=1e-3,1e-4", "--set", "bodies.bob.mass=1"], "same number of values"),
    (["--set", "simulation.tolerance=1e-3", "--set", "simulation.tolerance=1e-4"], "more than once"),
    ([], "at least one --set"),
])
def test_bad_set_is_refused_before_any_task(tmp_path, capsys, sets, message):
    model = sm.pendulum(tmp_path)
    out = tmp_path / "sw"
    assert main(["sweep", str(model), *sets, "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert message in err, err
    assert not list(out.glob("point-*")) if out.exists() else True


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A ``dask scheduler`` and two ``dask worker`` processes on localhost (free ports; every
    wait bounded; all three ended in the finalizer)."""
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    logs = []

    def start(*cmd):
        log = open(tmp_path / f"dask-{len(logs)}.log", "w")
        logs.append(log)
        return subprocess.Popen([sys.executable, "-m", *cmd], cwd=tmp_path, env=env, stdout=log,
                                stderr=subprocess.STDOUT)

    procs = [start("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--dashboard-address", "127.0.0.1:0")]
    try:
        for _ in range(2):
            procs.append(start("distributed.cli.dask_worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                               "--no-dashboard", "--death-timeout", "60"))
        from distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs[::-1]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for log in logs:
            log.close()


def test_sweep_on_a_running_scheduler_equals_in_process(tmp_path, capsys, dask_cluster):
    model = sm.pendulum(tmp_path)
    assert main(["sweep", str(model), *SETS, "-o", str(tmp_path / "here")]) == 0
    t0 = time.monotonic()
    assert main(["sweep", str(model), *SETS, "-o", str(tmp_path / "there"), "--scheduler", dask_cluster]) == 0
    assert time.monotonic() - t0 < 300
    capsys.readouterr()
    here, there = _rows(tmp_path / "here" / "sweep.csv"), _rows(tmp_path / "there" / "sweep.csv")
    drop = ("cpu_time", "results")
    assert [{k: v for k, v in r.items() if k not in drop} for r in there] == \
        [{k: v for k, v in r.items() if k not in drop} for r in here]
    summary = json.loads((tmp_path / "there" / "point-000.json").read_text())
    assert summary["machine"] and summary["cpu_time"] > 0
    # the points are checked on the workers (a chunk each) and a bad one still stops the sweep before
    # any point runs, naming the key and the first bad point
    bad = tmp_path / "bad"
    assert main(["sweep", str(model), "--set", "bodies.bob.mass=1,-2,-3", "-o", str(bad),
                 "--scheduler", dask_cluster]) == 1
    err = capsys.readouterr().err
    assert "[bodies.bob.mass]" in err and "sweep point bodies.bob.mass=-2" in err, err
    assert not list(bad.glob("point-*")) if bad.exists() else True
