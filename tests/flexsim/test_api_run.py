"""``flexsim.load(...).run()``: orchestration with a stand-in simulator, and end to end with the real one."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from run_helpers import OMEGA, FakeMechanics, measured_period, pendulum_model, pendulum_period

import flexsim
from flexsim.api import default_results_path
from flexsim.errors import FlexsimError, ModelFileError, SimulationError
from flexsim.results import part_files


@pytest.fixture
def fake(monkeypatch):
    return FakeMechanics().install(monkeypatch)


def test_import_is_light():
    import subprocess
    import sys

    code = "import sys, flexsim; print(sorted(m for m in ('h5py', 'matplotlib', 'scipy') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_default_results_path(tmp_path):
    assert default_results_path(tmp_path / "a.b.toml") == tmp_path / "a.b.results.h5"


def test_run_writes_results_and_plot(fake, tmp_path):
    model = flexsim.load(pendulum_model(tmp_path, t_end=0.1))
    result = model.run()
    assert result.ok and result.status == "ok" and result.t_reached == pytest.approx(0.1)
    assert result.results_path == tmp_path / "pendulum.results.h5" and result.results_path.is_file()
    assert result.plot_path == tmp_path / "pendulum.results.png" and result.plot_path.is_file()
    assert not part_files(result.results_path)
    res = flexsim.read_results(result.results_path)
    np.testing.assert_allclose(res.time, np.arange(51) * 2e-3, atol=1e-15)
    np.testing.assert_allclose(res.signal("joints.pin.position"), OMEGA * res.time, rtol=1e-15)
    assert res.stats.status == "ok" and res.stats.newton_iterations == 100 and res.stats.integrator == "gen-alpha"
    assert "[bodies.bob]" in res.model_toml


def test_overrides_reach_the_simulator(fake, tmp_path):
    model = flexsim.load(pendulum_model(tmp_path, t_end=0.1))
    out = tmp_path / "sub.h5"
    result = model.run(out, integrator="rk45-index1" if _solvers() else None, t_end=0.02, plot=False)
    assert fake.settings.t_end == 0.02 and result.results_path == out and result.plot_path is None
    assert len(flexsim.read_results(out).time) == 11
    assert model.spec.simulation.t_end == 0.1  # the model itself is unchanged


def _solvers() -> bool:
    try:
        import flexsim.solvers  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.parametrize("kw, match", [({"t_end": -1.0}, "t_end must be a positive"),
                                       ({"t_end": float("nan")}, "t_end must be a positive"),
                                       ({"tolerance": 0.0}, "tolerance must be a positive"),
                                       ({"step": float("inf")}, "step must be a positive"),
                                       ({"max_cpu_time": -2.0}, "max_cpu_time must be a positive")])
def test_bad_overrides(fake, tmp_path, kw, match):
    model = flexsim.load(pendulum_model(tmp_path))
    with pytest.raises(FlexsimError, match=match):
        model.run(**kw)


def test_unknown_integrator_override(fake, tmp_path):
    pytest.importorskip("flexsim.solvers")
    with pytest.raises(FlexsimError, match="unknown integrator 'nope'; available: .*gen-alpha"):
        flexsim.load(pendulum_model(tmp_path)).run(integrator="nope")


def test_failed_run_keeps_results_until_failure(fake, tmp_path):
    fake.fail_at = 0.05
    result = flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run()
    assert result.status == "failed" and not result.ok and result.t_reached == 0.05
    assert "at t = 0.05 s: Newton iteration diverged" in result.message
    res = flexsim.read_results(result.results_path)
    assert res.stats.status == "failed" and res.stats.message == result.message
    assert res.time[-1] == pytest.approx(0.05) and len(res.time) == 26  # samples 0 .. 0.05 s kept
    assert result.plot_path is not None and result.plot_path.is_file()  # the plot shows the data up to t
    assert not part_files(result.results_path)


def test_simulation_error_raised_becomes_failed_result(fake, tmp_path):
    fake.fail_at, fake.raise_error = 0.03, SimulationError("step size underflow", 0.031)
    result = flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(plot=False)
    assert result.status == "failed" and result.message == "at t = 0.031 s: step size underflow"
    assert result.t_reached == 0.031
    res = flexsim.read_results(result.results_path)
    assert res.stats.status == "failed" and res.time[-1] == pytest.approx(0.03)


def test_unexpected_error_is_raised_and_file_closed(fake, tmp_path):
    fake.fail_at, fake.raise_error = 0.01, KeyboardInterrupt()
    model = flexsim.load(pendulum_model(tmp_path, t_end=0.1))
    with pytest.raises(KeyboardInterrupt, match=r"interrupted by SIGINT \(KeyboardInterrupt\) at t = 0.01 s"):
        model.run()
    res = flexsim.read_results(default_results_path(model.path))
    assert res.stats.status == "interrupted" and "at t = 0.01 s" in res.stats.message and len(res.time) == 6


def test_load_error_names_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[simulation]\nt_end = 1\n[bodies.a]\ntype = 'rigid'\nmass = 0\ninertia = [1, 1, 1]\n")
    with pytest.raises(ModelFileError, match=r"bad.toml \[bodies.a.mass\]: expected a positive number in kg"):
        flexsim.load(path)


# ---------------------------------------------------------------- end to end (real mechanics)
def test_rigid_pendulum_period_end_to_end(tmp_path):
    if importlib.util.find_spec("flexsim.build") is None:  # skipped only while the module is absent
        pytest.skip("integration test: needs the mechanics (flexsim.build)")
    result = flexsim.load(pendulum_model(tmp_path, t_end=3.0, plot=False)).run()
    assert result.ok, result.message
    res = flexsim.read_results(result.results_path)
    angle = res.signal("joints.pin.position")
    assert angle[0] == pytest.approx(0.05, rel=1e-9)  # the initial joint position was honoured
    # period from two zero crossings (linear interpolation on a 2 ms grid: the error of the
    # crossing time is ~ dt^2 * |theta'''| / |theta'| ~ 1e-5 s); the small-angle formula with the
    # theta0^2/16 correction is exact to O(theta0^4) ~ 1e-7. Tolerance 1e-4 relative.
    assert measured_period(res.time, angle) == pytest.approx(pendulum_period(), rel=1e-4)
    # the recorded bob position is the pendulum's: x = L sin(theta)
    np.testing.assert_allclose(res.signal("bodies.bob.position.x"), 0.5 * np.sin(angle), atol=1e-6)
    assert res.stats.steps > 0 and res.stats.newton_iterations > 0


def test_results_record_the_settings_the_run_used_and_the_machine(fake, tmp_path):
    """The results file keeps the effective settings (the model file's with the run's
    changes) and the machine, so a report or a later reader need not guess them."""
    import json

    from flexsim.report.run import summary_rows

    model = flexsim.load(pendulum_model(tmp_path, t_end=0.1))
    result = model.run(t_end=0.05, tolerance=1e-8, plot=False)
    res = flexsim.read_results(result.results_path)
    used = json.loads(res.attrs["settings"])
    assert used["t_end"] == 0.05 and used["tolerance"] == 1e-8 and used["integrator"] == "gen-alpha"
    assert "cores" in res.attrs["machine"] and "Python" in res.attrs["machine"]
    rows = dict(summary_rows(res, res.attrs["machine"]))
    assert "t_end = 0.05" in rows["settings of the run"] and "tolerance = 1e-08" in rows["settings of the run"]


def test_a_signal_ends_the_real_run_at_the_next_output_sample(tmp_path, monkeypatch):
    """The handler only records the request; the run loop ends the run at the sample after
    it, as interrupted, with every sample up to that one in the file (the real simulator:
    the signal may arrive while compiled code runs, which then must not see it)."""
    import os
    import signal

    from flexsim.api import RunInterrupted

    # a script's Ctrl-C: Model.run defers Python's default SIGINT handler to the samples
    monkeypatch.setattr(signal, "getsignal", lambda s: signal.default_int_handler)
    sent = []

    def progress(t, t_end):
        if t >= 0.02 and not sent:
            sent.append(t)
            os.kill(os.getpid(), signal.SIGINT)  # handled now: inside the loop, between samples

    model = flexsim.load(pendulum_model(tmp_path, t_end=3.0, plot=False))
    with pytest.raises(RunInterrupted) as info:
        model.run(progress=progress)
    result = info.value.result
    assert result.status == "interrupted" and "SIGINT" in result.message
    res = flexsim.read_results(result.results_path)
    assert res.stats.status == "interrupted" and res.stats.steps > 0
    # ended at the sample during which the signal came, that sample kept (2 ms output step)
    assert res.time[-1] == pytest.approx(sent[0], abs=1e-12)
    assert result.t_reached == pytest.approx(sent[0], abs=1e-12)
    assert result.samples == res.time.size == round(sent[0] / 2e-3) + 1
