"""integrator = "ida": SUNDIALS IDA on the stabilized index-2 (GGL) form.

References: the pendulum's energy and its constraints (invariants of the exact solution), a
Dormand-Prince run at tolerance 1e-12 (error ~1e-11), the small-deflection benchmark's
hand-written DOP853 ODE (benchmarks/convergence.py), and the half-period contact of a mass
on a linear stop (tests/flexsim/solvers/test_events_index1.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import pendulum_energy, point_pendulum, run
from test_events_index1 import _impact
from test_convergence_benchmark import _benchmark

from flexsim.errors import FlexsimError
from flexsim.solvers import SolverSettings, available, check_options, get_integrator


def _pendulum(tol):
    st, rec = run(point_pendulum(angle0=-1.0), t_end=1.0, output_step=0.05, integrator="ida",
                  tolerance=tol)
    assert st.status == "ok", st.message
    return st, rec


@pytest.fixture(scope="module")
def reference_angle():
    st, rec = run(point_pendulum(angle0=-1.0), t_end=1.0, output_step=0.05,
                  integrator="rk45-index1", tolerance=1e-12, step=1e-3)
    assert st.status == "ok", st.message
    return rec[-1][1]["joints/pivot/position"][0]


def test_registered():
    assert "ida" in available()
    assert get_integrator("ida").adaptive
    from flexsim.studies.runs import available_integrators

    assert "ida" in available_integrators()  # precision and stability studies sweep the registry


@pytest.mark.parametrize("tol", [1e-5, 1e-8])
def test_pendulum_invariants(tol):
    st, rec = _pendulum(tol)
    E = pendulum_energy([r for _, r in rec])
    # Energy of the point pendulum (m g L = 9.81 J): the global error of a BDF run is a few
    # times the tolerance per unit of the state's scale; measured drift 6.1e-4 J at 1e-5 and
    # 1.2e-6 J at 1e-8, bound 1e3 x tol J (a factor 1.6 to 9 over the measured).
    assert np.ptp(E) < 1e3 * tol
    # GGL keeps the positions and velocities on their constraints to round-off at every
    # step (measured < 1e-27): bound far above round-off, far below the tolerance.
    assert st.max_position_drift < 1e-10 and st.max_velocity_drift < 1e-10


def test_pendulum_converges_to_tight_reference(reference_angle):
    errs = [abs(_pendulum(tol)[1][-1][1]["joints/pivot/position"][0] - reference_angle)
            for tol in (1e-5, 1e-8)]
    # 1000x tighter tolerance: at least 30x smaller error (a BDF of order >= 2 gives more),
    # and at 1e-8 the final angle (2.14 rad) within 1e-6 rad
    assert errs[1] < errs[0] / 30
    assert errs[1] < 1e-6


@pytest.fixture(scope="module")
def bench():
    cv = _benchmark()
    model, ode = cv.load()
    # DOP853 at rtol 1e-10: its own error ~1e-10 of the ranges, 100x below the 1e-8 floor below
    times, sig, _ = cv.reference(ode, model, rtol=1e-10)
    return cv, model, times, sig


@pytest.fixture(scope="module")
def bench_errors(bench):
    """``errors(tol)``: each signal's error against the reference of an IDA run at ``tol``,
    each tolerance run once per module (the convergence and the order tests share 1e-8)."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, model, times, sig = bench
    done = {}

    def errors(tol):
        if tol not in done:
            out = simulator_runner(model, RunSettings(integrator="ida", tolerance=tol,
                                                      max_cpu_time=600))
            assert out.ok, out.message
            done[tol] = cv.errors(times, sig, out)
        return done[tol]

    return errors


@pytest.mark.slow
def test_small_deflection_benchmark_converges(bench, bench_errors):
    """Every signal of the small-deflection pendulum (elastic coordinates ~1e-6 m) against
    the hand-written DOP853 reference, as the tolerance tightens from 1e-5 to 1e-8."""
    cv = bench[0]
    errs = [bench_errors(1e-5), bench_errors(1e-8)]
    for name in cv.SIGNALS:
        # Error relative to the signal's range. Measured (tolerance 1e-5 -> 1e-8): pivot angle
        # 4.9e-5 -> 5.8e-9, pivot rate 9.6e-5 -> 1.4e-8, q1 5.2e-4 -> 2.2e-6, q2 6.2e-4 ->
        # 2.7e-6. Bounds: 1000x tighter tolerance gives at least 30x smaller error (or below
        # 1e-8 of the range, 100x the reference's own error); at 1e-8 the mechanism within
        # 1e-7 and the elastic coordinates within 1e-5 (3.7x over the measured: they converge
        # more slowly than the tolerance, docs/theory-simulator.md section 5.5).
        e1, e2 = errs[0][name], errs[1][name]
        assert e2 < max(e1 / 30, 1e-8), f"{name}: {e1:.2e} -> {e2:.2e}"
        bound = 1e-5 if name.startswith("bodies.") else 1e-7
        assert e2 < bound, f"{name}: {e2:.2e} at tolerance 1e-8"


def test_root_finding_locates_the_stop():
    # Measured at 1e-6 with events / without: rebound 3.8e-7 / 1.0e-4, penetration 1.2e-5 /
    # 9.7e-5, duration 7.7e-5 / 4.4e-5. Bounds: the rebound within the tolerance and at
    # least 30x better than without (measured 260x); penetration 3x the measured and better
    # than without; duration 3x the measured (the restart at order 1 costs as much as the
    # switch, as for bdf-index1).
    st_on, err_on = _impact("ida", True, 1e-6)
    st_off, err_off = _impact("ida", False, 1e-6)
    assert st_on.events == 2 and st_off.events == 0      # onset and release
    assert err_on[0] < 1e-6 and err_off[0] > 30 * err_on[0]
    assert err_on[1] < 4e-5 and err_on[1] < err_off[1]
    assert err_on[2] < 3e-4


def test_bad_options_name_the_option():
    with pytest.raises(FlexsimError, match="integrator 'ida' has no option 'rho_inf'"):
        check_options("ida", {"rho_inf": 0.5})
    with pytest.raises(FlexsimError, match="option 'events' must be true or false"):
        check_options("ida", {"events": "yes"})
    cls = get_integrator("ida")
    system = point_pendulum()
    system.finalize()
    with pytest.raises(FlexsimError, match="option 'max_order' must be an integer in 1..5"):
        cls(system, SolverSettings(options={"max_order": 6}))
    with pytest.raises(FlexsimError, match="option 'h_max' must be a positive step"):
        cls(system, SolverSettings(options={"h_max": -1.0}))


def test_small_deflection_observed_order(bench, bench_errors):
    """Observed order in the tolerance, d log(error) / d log(tol), between 1e-6 and 1e-8 on
    the small-deflection benchmark. Measured: pivot angle 0.97, pivot rate 1.00, elastic
    coordinate 0.85 (1.36e-4 -> 2.7e-6 of its range). The elastic error is made in the
    start-up ringing (step-end errors, not the interpolated samples; the same with IDA's
    own difference-quotient Jacobian, with a finite-difference step 1e-9 instead of 1e-7
    and with the multipliers' atol 1e6 instead of 1e12: the Jacobian and the GGL
    multipliers are not the cause; scipy's BDF on the index-1 form gives the same 1.3e-4
    at 1e-6). Bounds: 0.85 for the mechanism, 0.7 for the elastic coordinate (a variable
    order, variable step method: the step sequence of another machine may differ)."""
    cv = bench[0]
    errs = [bench_errors(1e-6), bench_errors(1e-8)]
    for name in cv.SIGNALS:
        slope = np.log10(errs[0][name] / errs[1][name]) / 2.0
        assert slope > (0.7 if name.startswith("bodies.") else 0.85), f"{name}: {errs[0][name]:.2e} -> {errs[1][name]:.2e}"


def test_matrix_watch_says_once_when_most_steps_form_a_new_matrix():
    from flexsim.solvers.ida import MatrixWatch

    w = MatrixWatch(steps=10, share=0.5)
    assert w.update(0.1, 10, 3) is None            # 3 of 10: healthy
    assert w.update(0.15, 15, 12) is None          # window not full yet
    said = w.update(0.2, 20, 12)                   # 9 in the last 10 steps
    assert said is not None and "t = 0.2 s" in said
    assert "9 new iteration matrices in the last 10 accepted steps" in said
    assert w.update(0.3, 30, 22) is None           # said once
    # matrices formed at rejected attempts too: more matrices than steps is a count, not a share
    said = MatrixWatch(steps=200, share=0.5).update(0.17, 200, 394)
    assert "394 new iteration matrices in the last 200 accepted steps" in said


def test_a_struggling_run_is_reported(monkeypatch, caplog):
    """The watch is wired into the run: with a window of 5 steps and a share of -1 (every
    window counts as struggling) the pendulum run logs the warning once and still finishes."""
    import logging

    from flexsim.solvers import ida

    monkeypatch.setattr(ida, "MATRIX_WATCH_STEPS", 5)
    monkeypatch.setattr(ida, "MATRIX_WATCH_SHARE", -1.0)
    with caplog.at_level(logging.WARNING, logger="flexsim.solvers.ida"):
        st, _ = _pendulum(1e-5)
    said = [r.getMessage() for r in caplog.records if "new iteration matrices" in r.getMessage()]
    assert len(said) == 1 and "radau-index1" in said[0]
    assert st.status == "ok"
