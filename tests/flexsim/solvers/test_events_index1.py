"""Event location of the index-1 integrators (rk45-index1, radau-index1, bdf-index1) at
the switches of a bump stop.

Reference (as in test_events.py): a mass at speed v0 on a linear undamped stop k is a half
period of the oscillator w = sqrt(k/m) in contact: duration pi/w, penetration v0/w,
rebound speed v0; before and after it free flight at constant speed. The run ends at
twice the time of the deepest penetration (in free flight after the release), with a
sample exactly at the deepest penetration; the release time follows from the final state.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from mech_helpers import run
from test_events import GAP, K, M, V0, _slider

from flexsim.errors import FlexsimError
from flexsim.mbs import BumpStop
from flexsim.solvers import check_options

W = np.sqrt(K / M)
T_CONTACT, PEN = np.pi / W, V0 / W          # s, m: 31.4 ms, 10 mm
T_ON = GAP / V0                             # s: onset at 50 ms
T_DEEP = T_ON + 0.5 * T_CONTACT             # s: deepest penetration


def _stop_system():
    s = _slider(velocity=[-V0])
    s.add_force(BumpStop("stop", "rail", lower=-GAP, upper=1.0, stiffness=K))
    return s


def _impact(integrator, events, tol):
    """Relative errors (rebound speed, penetration, contact duration) and the stats; steps
    bounded by nothing but the error control (samples at T_DEEP and 2 T_DEEP only)."""
    st, rec = run(_stop_system(), t_end=2.0 * T_DEEP, integrator=integrator, tolerance=tol,
                  step=1e-3, output_step=T_DEEP, options={"events": events})
    assert st.status == "ok", st.message
    (t1, r1), (t2, r2) = rec[-2:]
    assert t1 == pytest.approx(T_DEEP, abs=1e-12) and t2 == pytest.approx(2.0 * T_DEEP, abs=1e-12)
    x2, v2 = r2["joints/rail/position"][0], r2["joints/rail/velocity"][0]
    assert x2 > -GAP                                      # back in free flight
    duration = 2.0 * T_DEEP - (x2 + GAP) / v2 - T_ON      # release from the final state
    pen = -GAP - r1["joints/rail/position"][0]
    return st, (abs(v2 / V0 - 1.0), abs(pen / PEN - 1.0), abs(duration / T_CONTACT - 1.0))


# (integrator, tolerance, bounds on the relative errors with events (rebound, penetration,
# duration), minimum gain without/with events (rebound, penetration, duration)).
# Measured with events / without:
#   rk45-index1 1e-4: rebound 4.5e-5 / 1.1e-2, penetration 1.4e-5 / 7.2e-3, duration 1.4e-4 / 3.7e-4
#   radau-index1 1e-6: rebound 7.5e-8 / 9.4e-6, penetration 1.3e-6 / 3.5e-6, duration 7.0e-10 / 3.0e-8
# Bounds: the rebound error (in m/s, V0 = 1 m/s) within the tolerance; penetration and
# duration 2.5 to 15 x the measured (radau's penetration 1e-5 = 1e-7 m, a tenth of the
# tolerance). Gains: the measured ones with a margin of 1.7 (rk45 duration) to 5.
CASES = [("rk45-index1", 1e-4, (1e-4, 1e-4, 3e-4), (50.0, 100.0, 1.5)),
         ("radau-index1", 1e-6, (1e-6, 1e-5, 1e-8), (30.0, 1.0, 10.0))]


@pytest.mark.parametrize("integrator, tol, bounds, gains", CASES, ids=[c[0] for c in CASES])
def test_impact_on_a_linear_stop_with_and_without_events(integrator, tol, bounds, gains):
    st_on, err_on = _impact(integrator, True, tol)
    st_off, err_off = _impact(integrator, False, tol)
    assert st_on.events == 2 and st_off.events == 0       # onset and release (upper bound far)
    for name, e, b in zip(("rebound", "penetration", "duration"), err_on, bounds):
        assert e < b, f"{name}: {e:.2e} >= {b:.0e}"
    for name, e1, e0, gain in zip(("rebound", "penetration", "duration"), err_on, err_off, gains):
        assert e0 > gain * e1, f"{name}: without events {e0:.2e}, with {e1:.2e}"


def test_bdf_locates_the_switches_its_own_error_dominates():
    # measured at 1e-6 with events / without: rebound 5.8e-5 / 9.5e-6, penetration 3.7e-6 /
    # 4.7e-6, duration 1.1e-5 / 1.3e-5: the restart at order 1 after each switch costs as
    # much as the switch did; bounds 3 x the larger measurement
    st_on, err_on = _impact("bdf-index1", True, 1e-6)
    st_off, err_off = _impact("bdf-index1", False, 1e-6)
    assert st_on.events == 2 and st_off.events == 0
    for e in (err_on, err_off):
        assert e[0] < 2e-4 and e[1] < 1.5e-5 and e[2] < 4e-5


@pytest.mark.parametrize("integrator, tol, bound, gain", [("rk45-index1", 1e-8, 1e-7, 30.0),
                                                          ("radau-index1", 1e-6, 1e-5, None)])
def test_damped_stop_rebound_with_and_without_events(integrator, tol, bound, gain):
    # A force jump c v0 at the onset, and the release where the law k p + c p' reaches zero
    # (p > 0 still): rebound speed p'(t*) of the damped half-oscillation (zeta 0.3; t* lies
    # between a quarter and a half undamped period). Measured relative error with / without
    # events, OpenBLAS Haswell kernels / Nehalem kernels (OPENBLAS_CORETYPE):
    #   rk45 (1e-8)  3.3e-8 / 4.0e-6, the same on both: bound 3 x, gain about a third of it;
    #   radau (1e-6) 7.4e-7 / 1.7e-5 (Haswell), 1.8e-6 / 3.7e-6 (Nehalem); at 1e-7, 1e-8 the gain
    #   is 1.3 to 5. Radau's error estimate controls the step across the force jump as well, so
    #   without events its error is tolerance-controlled too: a gain is no property of the
    #   method (it was 23 or 2 by the LAPACK kernels' rounding). What holds is that with the
    #   switches located its global error stays within a few tolerances (0.5 to 1.9 x measured
    #   at 1e-6 .. 1e-8 on both kernel sets): bound 10 x.
    c = 2.0 * 0.3 * W * M
    # (p, p') in contact: the linear flow exp(A t) from (0, v0)
    flow = lambda t: expm(np.array([[0.0, 1.0], [-K / M, -c / M]]) * t) @ [0.0, V0]
    t_star = brentq(lambda t: [K, c] @ flow(t), 0.5 * T_CONTACT, T_CONTACT)
    rebound = -flow(t_star)[1]                     # m/s, free flight from then on
    errors = {}
    for events in (True, False):
        s = _slider(velocity=[-V0])
        s.add_force(BumpStop("stop", "rail", lower=-GAP, stiffness=K, damping=c))
        st, rec = run(s, t_end=0.2, integrator=integrator, tolerance=tol, step=1e-3,
                      output_step=0.2, options={"events": events})
        assert st.status == "ok", st.message
        assert st.events == (2 if events else 0)
        errors[events] = abs(rec[-1][1]["joints/rail/velocity"][0] / rebound - 1.0)
    assert errors[True] < bound, errors
    if gain is not None:
        assert errors[False] > gain * errors[True], errors


def _exact_position(t):
    return np.where(t < T_ON, -V0 * t,
                    np.where(t < T_ON + T_CONTACT, -GAP - PEN * np.sin(W * (t - T_ON)),
                             -GAP + V0 * (t - T_ON - T_CONTACT)))


@pytest.mark.parametrize("integrator, bound", [("rk45-index1", 1e-8), ("radau-index1", 5e-8),
                                               ("bdf-index1", 2e-6)])
def test_samples_around_the_switches_follow_the_exact_motion(integrator, bound):
    # Samples every 0.5 ms (radau/bdf: from the dense output, steps cross the samples),
    # among them the ones between a step start and a located switch. Measured at 1e-6:
    # max |x - x_exact| 1.5e-9 m (rk45), 1.1e-8 m (radau), 4.2e-7 m (bdf)
    st, rec = run(_stop_system(), t_end=0.1, integrator=integrator, tolerance=1e-6, step=1e-3,
                  output_step=5e-4, options={"events": True})
    assert st.status == "ok" and st.events == 2
    t = np.array([tk for tk, _ in rec])
    np.testing.assert_allclose(t, 5e-4 * np.arange(201), rtol=0, atol=1e-12)
    x = np.array([r["joints/rail/position"][0] for _, r in rec])
    assert np.abs(x - _exact_position(t)).max() < bound


def test_events_option_is_declared_and_checked():
    for name in ("rk45-index1", "radau-index1", "bdf-index1"):
        assert check_options(name, {"events": False}) == {"events": False}
        with pytest.raises(FlexsimError, match=f"{name}.*'events' must be true or false"):
            check_options(name, {"events": "yes"})


def test_fixed_step_rk45_does_not_locate():
    st, _ = run(_stop_system(), t_end=0.1, integrator="rk45-index1", step=1e-4, output_step=0.1,
                options={"fixed_step": True})
    assert st.status == "ok" and st.events == 0 and st.steps == 1000
