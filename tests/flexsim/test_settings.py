"""One run-settings record (issue 17 item 3): the model file's [simulation], the API's
Settings and the integrators' SolverSettings are one class with one default per field."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import flexsim
from flexsim.model.spec import SimulationSpec
from flexsim.settings import RunSettings, run_settings_of
from flexsim.simulate import Settings
from flexsim.solvers import SolverSettings

MODEL = """
[simulation]
t_end = 0.5

[bodies.bob]
type = "rigid"
mass = 1.0
inertia = [0.01, 0.01, 0.01]
"""


def test_one_class_for_the_api_and_the_integrators():
    assert Settings is RunSettings and SolverSettings is RunSettings
    assert issubclass(SimulationSpec, RunSettings)


def test_a_model_file_without_the_keys_gets_the_records_defaults():
    sim = flexsim.loads(MODEL).spec.simulation
    ref = RunSettings(t_end=0.5)
    for f in dataclasses.fields(RunSettings):
        assert getattr(sim, f.name) == getattr(ref, f.name), f.name
    assert sim.integrator == "auto" and sim.tolerance == 1e-6 and math.isinf(sim.max_cpu_time)


def test_run_settings_of_a_model_drop_its_physics():
    sim = SimulationSpec(t_end=2.0, tolerance=1e-8, gravity=np.array([0.0, -9.81, 0.0]))
    rs = run_settings_of(sim)
    assert type(rs) is RunSettings and rs.t_end == 2.0 and rs.tolerance == 1e-8
    assert not hasattr(rs, "gravity")
    # any object with some of the fields (e.g. a namespace of a script) takes defaults for the rest
    ns = type("NS", (), {"t_end": 3.0, "integrator": "rk45-index1"})()
    got = run_settings_of(ns)
    assert (got.t_end, got.integrator, got.tolerance) == (3.0, "rk45-index1", RunSettings().tolerance)


def test_with_changes_keeps_what_is_not_given():
    base = SimulationSpec(t_end=1.0, tolerance=1e-7, gravity=np.array([0.0, 0.0, -9.81]))
    changed = base.with_changes(tolerance=None, t_end=4.0)
    assert type(changed) is SimulationSpec and changed.t_end == 4.0 and changed.tolerance == 1e-7
    np.testing.assert_array_equal(changed.gravity, base.gravity)
    assert base.with_changes() is base
    assert RunSettings(options=None).options == {}
