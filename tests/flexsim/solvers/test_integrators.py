"""Integrators: order of convergence, registry, and clean failures."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import point_pendulum, run

from flexsim.errors import FlexsimError, SimulationError
from flexsim.solvers.base import SolverSettings
from flexsim.functions import ConstantSpeed
from flexsim.mbs import Joint, RigidBody, System
from flexsim.solvers import available, get_integrator


def _final_angle(**kw):
    st, rec = run(point_pendulum(angle0=-1.0), t_end=1.0, output_step=0.5, **kw)
    assert st.status == "ok", st.message
    return rec[-1][1]["joints/pivot/position"][0]


@pytest.fixture(scope="module")
def reference():
    # Dormand-Prince at tolerance 1e-12: error ~1e-11, far below the errors measured below.
    return _final_angle(integrator="rk45-index1", tolerance=1e-12, step=1e-3)


@pytest.mark.parametrize("integrator,steps,order,opts", [
    ("gen-alpha-fixed", (0.02, 0.01, 0.005), 2.0, {"rho_inf": 0.8}),
    ("gen-alpha-fixed", (0.02, 0.01, 0.005), 2.0, {"rho_inf": 0.5}),
    ("rk45-index1", (0.05, 0.025, 0.0125), 5.0, {"fixed_step": True}),
])
def test_order_of_convergence(reference, integrator, steps, order, opts):
    errs = [abs(_final_angle(integrator=integrator, step=h, tolerance=1e-6, options=opts) - reference)
            for h in steps]
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # asymptotic range: the observed order within 0.3 of the theoretical one
    np.testing.assert_allclose(observed, order, atol=0.3)


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1", "radau-index1", "bdf-index1"])
def test_adaptive_methods_converge_with_tolerance(reference, integrator):
    e1 = abs(_final_angle(integrator=integrator, tolerance=1e-5) - reference)
    e2 = abs(_final_angle(integrator=integrator, tolerance=1e-8) - reference)
    # 1000x tighter tolerance: at least 30x smaller error (order >= 2 methods give > 100x)
    assert e2 < e1 / 30 or e2 < 1e-9


def test_registry():
    assert {"gen-alpha", "gen-alpha-fixed", "rk45-index1", "radau-index1", "bdf-index1"} <= set(available())
    with pytest.raises(FlexsimError, match="unknown integrator 'euler'"):
        get_integrator("euler")


def test_cpu_budget_stops_cleanly():
    st, rec = run(point_pendulum(), t_end=10.0, max_cpu_time=0.05, output_step=0.01, step=1e-4,
                  integrator="gen-alpha-fixed")
    assert st.status == "failed"
    assert "CPU time budget" in st.message
    assert 0.0 <= st.t_reached < 10.0
    assert all(np.isfinite(r["joints/pivot/position"]).all() for _, r in rec)


def test_step_size_underflow_is_reported():
    st, _ = run(point_pendulum(), t_end=1.0, tolerance=1e-14, integrator="gen-alpha",
                options={"h_min": 1e-3}, step=0.01)
    assert st.status == "failed"
    assert "step size underflow" in st.message


def test_inconsistent_assembly_fails_at_t0():
    s = System()
    s.add_body(RigidBody("b", 1.0, [1, 1, 1]))
    s.add_world_frame("far", [1.0, 0, 0])
    s.add_joint(Joint("a", "fixed", "world", "origin", "b", "origin"))
    s.add_joint(Joint("c", "spherical", "world", "far", "b", "origin"))
    st, rec = run(s, t_end=1.0)
    assert st.status == "failed" and "t = 0" in st.message
    assert "position constraints could not be satisfied" in st.message
    assert rec == []


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_locked_mechanism_stops_with_time_and_reason(integrator):
    """A crank driven into a position the conrod cannot reach (offset slider line)."""
    s = System()
    s.add_body(RigidBody("crank", 0.5, [1e-3] * 3, com=[0.05, 0, 0], frames={"b": [0.1, 0, 0]}))
    s.add_body(RigidBody("rod", 1.0, [1e-3] * 3, com=[0.15, 0, 0], frames={"b": [0.3, 0, 0]}))
    s.add_body(RigidBody("slider", 1.0, [1e-3] * 3, position=[0.25, 0.35, 0]))
    s.add_world_frame("rail", [0, 0.35, 0])
    s.add_joint(Joint("drive", "revolute", "world", "origin", "crank", "origin", axis=[0, 0, 1],
                      drive=ConstantSpeed(-2.0, np.pi / 2)))
    s.add_joint(Joint("pin", "revolute", "crank", "b", "rod", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("wrist", "revolute", "rod", "b", "slider", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("slide", "prismatic", "world", "rail", "slider", "origin", axis=[1, 0, 0]))
    st, rec = run(s, t_end=2.0, integrator=integrator, output_step=0.01, max_cpu_time=20.0)
    assert st.status == "failed"
    assert 0.0 < st.t_reached < 1.0  # the pin leaves the reachable band at phi ~ pi/2 - 0.52
    assert "t = " in st.message
    assert all(np.isfinite(r["bodies/slider/position"]).all() for _, r in rec)


def test_budget_check_reads_the_cpu_clock_at_most_once_per_interval(monkeypatch):
    # the process CPU clock is a system call: a check per step reads it only when
    # BUDGET_CHECK_INTERVAL of wall time has passed, and still stops an exceeded budget
    import time as _time

    from flexsim.solvers import base

    s = point_pendulum()
    s.finalize()
    integ = get_integrator("gen-alpha")(s, SolverSettings(t_end=1.0, max_cpu_time=0.0))
    reads = []
    real = _time.process_time
    monkeypatch.setattr(base.time, "process_time", lambda: reads.append(1) or real() + 1.0)
    with pytest.raises(SimulationError, match="CPU time budget of 0 s exceeded"):
        integ.check_budget(0.0)  # the first check reads the clock
    integ._budget._wall = _time.perf_counter()  # as after a read just now
    for _ in range(1000):
        integ.check_budget(0.5)  # within the interval: no read, no error
    assert len(reads) == 1
