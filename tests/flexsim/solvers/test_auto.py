"""integrator = "auto" (the default): the method chosen by the model (flexsim/solvers/auto.py).

Reference for the runs: the chosen method run by name on the same model (the same
trajectory to round-off: auto only delegates)."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import point_pendulum, run
from test_convergence_benchmark import _benchmark

from flexsim.build import build_system
from flexsim.errors import FlexsimError
from flexsim.settings import DEFAULT_INTEGRATOR
from flexsim.solvers import SolverSettings, available, check_options, get_integrator
from flexsim.solvers.auto import FLEXIBLE_METHOD, RIGID_METHOD, choose


@pytest.fixture(scope="module")
def flexible():
    model, _ = _benchmark().load()
    system = build_system(model)
    system.finalize()
    return system


@pytest.fixture(scope="module")
def rigid():
    system = point_pendulum()
    system.finalize()
    return system


def test_auto_is_the_registered_default():
    assert DEFAULT_INTEGRATOR == "auto" and "auto" in available()
    assert SolverSettings().integrator == "auto"


def test_chooses_by_the_model(flexible, rigid):
    assert choose(flexible)[0] == FLEXIBLE_METHOD == "radau-index1"
    assert choose(rigid)[0] == RIGID_METHOD == "gen-alpha"
    # options name the method: gen-alpha's on a flexible model run gen-alpha
    assert choose(flexible, {"rho_inf": 0.5})[0] == "gen-alpha"
    assert choose(rigid, {"jacobian": "scipy"})[0] == "radau-index1"
    # an option both know keeps the model's choice
    assert choose(flexible, {"events": False})[0] == "radau-index1"


def test_options_of_neither_method_together_are_refused(flexible):
    with pytest.raises(FlexsimError, match="integrator 'auto': the options jacobian, rho_inf belong to neither"):
        choose(flexible, {"rho_inf": 0.5, "jacobian": "scipy"})
    with pytest.raises(FlexsimError, match="integrator 'auto' has no option 'max_order'"):
        check_options("auto", {"max_order": 3})
    with pytest.raises(FlexsimError, match="option 'rho_inf' must be a finite number"):
        check_options("auto", {"rho_inf": "high"})


def test_runs_the_chosen_method(rigid):
    """The default run of a rigid pendulum is gen-alpha's run, sample for sample."""
    integ = get_integrator("auto")(rigid, SolverSettings(t_end=0.5))
    assert integ.chosen == "gen-alpha" and integ.counters is integ.inner.counters
    st_auto, rec_auto = run(point_pendulum(), t_end=0.5, output_step=0.05)
    st_ga, rec_ga = run(point_pendulum(), t_end=0.5, output_step=0.05, integrator="gen-alpha")
    assert st_auto.status == st_ga.status == "ok"
    assert st_auto.steps == st_ga.steps and st_auto.integrator == "gen-alpha"  # the chosen method
    a = np.array([r["joints/pivot/position"][0] for _, r in rec_auto])
    b = np.array([r["joints/pivot/position"][0] for _, r in rec_ga])
    assert np.array_equal(a, b)


def test_studies_do_not_sweep_auto_twice():
    """A study's default method list is the registry without ``auto``, which would run
    radau-index1 or gen-alpha a second time."""
    from flexsim.studies.runs import available_integrators

    names = available_integrators()
    assert "auto" not in names and {"gen-alpha", "radau-index1", "ida"} <= set(names)
