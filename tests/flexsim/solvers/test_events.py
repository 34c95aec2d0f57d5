"""Event location of the adaptive gen-alpha integrator at the switches of a bump stop.

References: a mass at speed v0 on a linear undamped stop k is a half period of the
oscillator sqrt(k/m) in contact (duration pi sqrt(m/k), penetration v0 sqrt(m/k), rebound
speed v0); a ball dropped from height H on an undamped stop climbs back to H (energy); on
a damped stop the rebound speed is that of the damped oscillator where its force reaches zero.
Free flight is integrated exactly by the Newmark family (constant acceleration), so
the state at the end of the run gives the release time and the apex exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from mech_helpers import G, rail_slider, run

from flexsim.errors import FlexsimError
from flexsim.mbs import BumpStop, SpringDamper
from flexsim.simulate import initial_state
from flexsim.solvers import check_options

M, K, V0, GAP = 1.0, 1e4, 1.0, 0.05      # kg, N/m, m/s, m: contact 31.4 ms, penetration 10 mm
T_END = 0.2                                # s: onset at 50 ms, release at 81.4 ms


def _slider(gravity=(0.0, 0.0, 0.0), **joint):
    return rail_slider(M, gravity, **joint)


def _impact(events: bool):
    """Mass at -V0 into the stop at -GAP; loose tolerance (1e-4 m = 1 % of the penetration)
    and steps not bounded by the output (h_max 0.1 s, dense samples every 0.5 ms)."""
    s = _slider(velocity=[-V0])
    s.add_force(BumpStop("stop", "rail", lower=-GAP, upper=1.0, stiffness=K))
    st, rec = run(s, t_end=T_END, integrator="gen-alpha", tolerance=1e-4, step=1e-3,
                  output_step=5e-4, options={"h_max": 0.1, "events": events, "dense_output": True})
    assert st.status == "ok", st.message
    x = np.array([r["joints/rail/position"][0] for _, r in rec])
    v = rec[-1][1]["joints/rail/velocity"][0]
    t_release = T_END - (x[-1] + GAP) / v          # free flight back from the final state
    duration = t_release - GAP / V0                # onset: exact free flight from x = 0
    return st, duration, v, -GAP - x.min()


@pytest.fixture(scope="module")
def impacts():
    return _impact(True), _impact(False)


def test_contact_duration_rebound_and_penetration_with_events(impacts):
    (st, duration, v, pen), _ = impacts
    assert st.events == 2                          # onset and release (the upper bound is far)
    # measured: duration +1.9e-2, rebound -1.7e-4, penetration +3.3e-4. The duration error is
    # the period error of the Newmark family inside the contact (about 10 steps per half
    # period at this tolerance; it goes to 4e-6 at tolerance 1e-10), not the event location.
    assert duration == pytest.approx(np.pi * np.sqrt(M / K), rel=0.03)
    assert v == pytest.approx(V0, rel=1e-3)
    assert pen == pytest.approx(V0 * np.sqrt(M / K), rel=3e-3)   # plus the 0.5 ms sampling


def test_without_events_the_rebound_is_much_worse(impacts):
    (_, d_on, v_on, p_on), (st_off, d_off, v_off, p_off) = impacts
    assert st_off.events == 0
    # measured without events: rebound speed -3.5e-2 (210 x worse), penetration -4.0e-2
    # (120 x), duration +4.7e-2: the steps straddle onset and release
    assert abs(v_off - V0) > 30.0 * abs(v_on - V0)
    assert abs(p_off - V0 * np.sqrt(M / K)) > 30.0 * abs(p_on - V0 * np.sqrt(M / K))
    assert abs(d_off - np.pi * np.sqrt(M / K)) > abs(d_on - np.pi * np.sqrt(M / K))


@pytest.mark.parametrize("events, bound", [(True, 2e-3), (False, None)])
def test_bouncing_ball_climbs_back_to_its_drop_height(events, bound):
    H, kb = 0.1, 1e5                               # m, N/m: impact 1.40 m/s, contact 9.9 ms
    s = _slider(gravity=(-G, 0.0, 0.0), position=[H])
    s.add_force(BumpStop("floor", "rail", lower=0.0, stiffness=kb))
    t_end = 0.33                                   # s: past the first apex (0.296 s), falling again
    # atol = 1e-5 m: the absolute tolerance these numbers were measured with (the automatic
    # one, rtol x the 0.1 m length scale, controls the straddling steps 5 x tighter and
    # shrinks the gap without events to 2.4e-3); the test is about event location
    st, rec = run(s, t_end=t_end, integrator="gen-alpha", tolerance=1e-5, step=1e-3,
                  output_step=t_end, options={"h_max": 0.1, "events": events}, atol=1e-5)
    assert st.status == "ok", st.message
    x, v = rec[-1][1]["joints/rail/position"][0], rec[-1][1]["joints/rail/velocity"][0]
    assert x > 0.0                                 # in free flight: the apex follows exactly
    apex_err = abs(x + v * v / (2.0 * G) - H) / H
    if events:
        # measured 9.8e-4 (numerical dissipation of rho_inf = 0.8 inside the contact)
        assert st.events == 2 and apex_err < bound
    else:
        assert st.events == 0 and apex_err > 1e-2  # measured 2.9e-2: 30 x worse


@pytest.mark.parametrize("rate, expected", [(2.0, 18.0), (30.0, -10.0)])
def test_damped_stop_switches_where_its_force_law_reaches_zero(rate, expected):
    # x = 0.3 m inside a lower stop at 0.5 m (p = 0.2 m), leaving it at `rate`; k = 1e4 N/m,
    # c = 100 N s/m: min(p k / c, (k p - c x') / c) = min(20, 20 - x') m/s by hand
    s = _slider(position=[0.3], velocity=[rate])
    s.add_force(BumpStop("low", "rail", lower=0.5, stiffness=1e4, damping=100.0))
    c, u, _ = initial_state(s)
    g = s.switching(0.0, c, u)
    np.testing.assert_allclose(g, [expected], rtol=1e-12)
    # positive exactly while the stop pushes
    force = s.mass_force(0.0, c, u)[2]["low"][0]
    assert (force > 0.0) == (g[0] > 0.0)


def test_damped_stop_rebound_matches_the_damped_half_oscillation():
    # In contact p = v0/wd exp(-zeta wn t) sin(wd t) until the law k p + c p' reaches zero
    # (the stop never pulls) with p still > 0; from then on free flight at p'(t*).
    zeta = 0.3
    wn = np.sqrt(K / M)
    c = 2.0 * zeta * wn * M
    wd = wn * np.sqrt(1.0 - zeta**2)
    p = lambda t: V0 / wd * np.exp(-zeta * wn * t) * np.sin(wd * t)
    pd = lambda t: V0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) - zeta * wn / wd * np.sin(wd * t))
    t_star = brentq(lambda t: K * p(t) + c * pd(t), np.pi / (2 * wd), np.pi / wd)
    errors = {}
    for events in (True, False):
        s = _slider(velocity=[-V0])
        s.add_force(BumpStop("stop", "rail", lower=-GAP, stiffness=K, damping=c))
        st, rec = run(s, t_end=T_END, integrator="gen-alpha", tolerance=1e-8, step=1e-3,
                      output_step=T_END, options={"h_max": 0.1, "events": events})
        assert st.status == "ok", st.message
        # onset and the force law's zero; the gap opening after it switches nothing
        assert st.events == (2 if events else 0)
        errors[events] = abs(rec[-1][1]["joints/rail/velocity"][0] + pd(t_star)) / -pd(t_star)
    # measured 1.7e-4 with events, 1.3e-3 without
    assert errors[True] < 5e-4 and errors[False] > 3.0 * errors[True]


def test_switching_functions_are_the_penetrations_of_the_finite_bounds():
    s = _slider(position=[0.3])
    s.add_force(SpringDamper("sd", "world", "origin", "m", "origin", stiffness=1.0))
    s.add_force(BumpStop("both", "rail", lower=-0.1, upper=0.2, stiffness=K))
    s.add_force(BumpStop("low", "rail", lower=0.5, stiffness=K))
    c, u, _ = initial_state(s)                     # x = 0.3 m from the joint's initial value
    assert [f.name for f in s.switching_forces] == ["both", "low"]
    np.testing.assert_allclose(s.switching(0.0, c, u), [-0.4, 0.1, 0.2], atol=1e-12)
    smooth = _slider()
    assert smooth.switching(0.0, smooth.initial_config()).size == 0


def test_fixed_step_variant_has_no_event_option():
    assert check_options("gen-alpha", {"events": False}) == {"events": False}
    with pytest.raises(FlexsimError, match="'events' must be true or false"):
        check_options("gen-alpha", {"events": 1})
    with pytest.raises(FlexsimError, match="gen-alpha-fixed.*no option 'events'"):
        check_options("gen-alpha-fixed", {"events": True})
    s = _slider(velocity=[-V0])
    s.add_force(BumpStop("stop", "rail", lower=-GAP, stiffness=K))
    st, _ = run(s, t_end=0.1, integrator="gen-alpha-fixed", step=1e-3, output_step=0.1)
    assert st.status == "ok" and st.events == 0
