"""``Model.run(output=None)``: results kept in memory equal those of a results file."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest
from run_helpers import OMEGA, FakeMechanics, pendulum_model

import flexsim
from flexsim.errors import FlexsimError


@pytest.fixture
def fake(monkeypatch):
    return FakeMechanics().install(monkeypatch)


def assert_same_results(mem, disk, *, rtol: float = 0.0, atol: float = 0.0):
    """Every array of two Results agrees (exactly with the default tolerances)."""
    def same(a, b):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)

    same(mem.time, disk.time)
    assert list(mem.signals) == list(disk.signals) and mem.units == disk.units and mem.labels == disk.labels
    for name in disk.signals:
        same(mem.signal(name), disk.signal(name))
    assert set(mem.bodies) == set(disk.bodies) and set(mem.joints) == set(disk.joints)
    for name, body in disk.bodies.items():
        for field in ("position", "rotation", "velocity", "angular_velocity", "q", "qd"):
            a, b = getattr(mem.body(name), field), getattr(body, field)
            assert (a is None) == (b is None), (name, field)
            if b is not None:
                same(a, b)
    for name, joint in disk.joints.items():
        for field in ("position", "velocity", "reaction"):
            same(getattr(mem.joint(name), field), getattr(joint, field))
    assert set(mem.forces) == set(disk.forces)
    for name in disk.forces:
        same(mem.force(name), disk.force(name))
    for field in ("status", "message", "t_reached", "steps", "newton_iterations", "integrator"):
        assert getattr(mem.stats, field) == getattr(disk.stats, field), field
    assert mem.model_toml == disk.model_toml


def test_memory_run_equals_file_run_orchestration(fake, tmp_path):
    # the stand-in simulator is deterministic, so the two runs record the same samples: exact
    model = flexsim.load(pendulum_model(tmp_path, t_end=0.1, extra="", plot=True))
    before = sorted(tmp_path.iterdir())
    mem = model.run(output=None)
    assert sorted(tmp_path.iterdir()) == before  # no file (no results, no plot, no lock)
    assert mem.ok and mem.results_path is None and mem.plot_path is None and mem.memory is mem.results
    disk = model.run(tmp_path / "r.h5", plot=False)
    assert_same_results(mem.results, disk.results)
    np.testing.assert_allclose(mem.results.signal("joints.pin.position"), OMEGA * mem.results.time, rtol=1e-15)


def test_dict_model_runs_in_memory_by_default(fake, tmp_path):
    text = pendulum_model(tmp_path, t_end=0.1).read_text()
    (tmp_path / "pendulum.toml").unlink()
    result = flexsim.loads(text, base_dir=tmp_path).run()
    assert result.results_path is None and not list(tmp_path.iterdir())
    assert len(result.results.time) == 51 and result.results.stats.status == "ok"


def test_failed_memory_run_keeps_samples_until_failure(fake, tmp_path):
    fake.fail_at = 0.05
    result = flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(output=None)
    assert result.status == "failed" and "Newton iteration diverged" in result.message
    res = result.results
    assert res.stats.status == "failed" and len(res.time) == 26 and res.time[-1] == pytest.approx(0.05)


def test_interrupted_memory_run_carries_results(fake, tmp_path):
    fake.fail_at, fake.raise_error = 0.01, KeyboardInterrupt()
    with pytest.raises(KeyboardInterrupt, match=r"interrupted by SIGINT") as err:
        flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(output=None)
    assert err.value.result.status == "interrupted" and len(err.value.result.results.time) == 6


def test_memory_run_refuses_plot(fake, tmp_path):
    with pytest.raises(FlexsimError, match=r"plot=True needs a results file"):
        flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(output=None, plot=True)


def test_to_dataframe(fake, tmp_path):
    pd = pytest.importorskip("pandas")  # optional dependency: skipped only where pandas is absent
    result = flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(output=None)
    frame = result.to_dataframe()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == list(result.results.signals)
    np.testing.assert_array_equal(frame.index.to_numpy(), result.results.time)
    np.testing.assert_array_equal(frame["joints.pin.position"].to_numpy(),
                                  result.results.signal("joints.pin.position"))


def test_to_dataframe_without_pandas(fake, tmp_path, monkeypatch):
    result = flexsim.load(pendulum_model(tmp_path, t_end=0.1)).run(output=None)
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(FlexsimError, match=r"to_dataframe needs pandas"):
        result.to_dataframe()


def test_memory_run_equals_file_run_real_simulator(tmp_path):
    if importlib.util.find_spec("flexsim.build") is None:
        pytest.skip("needs the mechanics (flexsim.build)")
    model = flexsim.load(pendulum_model(tmp_path, t_end=0.2, plot=False))
    mem = model.run(output=None)
    disk = model.run(tmp_path / "r.h5")
    assert mem.ok and disk.ok, (mem.message, disk.message)
    # The same model integrated twice by the same code in one process: the samples agree to the
    # last bits; 1e-12 relative (plus 1e-15 absolute for entries that are 0) leaves room only for
    # a threaded BLAS that sums in another order, never for a different trajectory.
    assert_same_results(mem.results, disk.results, rtol=1e-12, atol=1e-15)
    # and the motion is the pendulum's: the initial angle is honoured
    assert mem.results.signal("joints.pin.position")[0] == pytest.approx(0.05, rel=1e-9)
