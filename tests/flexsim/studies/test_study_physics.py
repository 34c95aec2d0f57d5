"""The studies on the real simulator: the failures physics and numerics predict.

Small models (``study_models``) and short runs, so each test takes a few seconds.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
import study_models as sm

import flexsim
from flexsim.studies.metrics import signal_errors
from flexsim.studies.modes import modes_study, write_modes
from flexsim.studies.precision import precision_study, write_precision
from flexsim.studies.runs import RunSettings, simulator_runner
from flexsim.studies.stability import classify, stability_study, write_stability


def test_generalized_alpha_fixed_step_is_second_order(tmp_path):
    """Halving the step of gen-alpha-fixed divides the error by about 4 (order 2, Arnold & Bruls 2007)."""
    model = flexsim.load(sm.pendulum(tmp_path, t_end=1.0, output_step=0.05)).spec
    study = precision_study(model, integrators=["gen-alpha-fixed"], steps=[1e-2, 5e-3, 2.5e-3], tolerances=[1e-6],
                            reference="rk45-index1", reference_tolerance=1e-10, cache_dir=tmp_path / "cache",
                            budget=20.0)
    errs = [p.error for p in study.points]
    assert all(p.status == "ok" for p in study.points)
    ratios = errs[0] / errs[1], errs[1] / errs[2]
    # asymptotic ratio 4; at these steps (omega h <= 0.05) the next term changes it by a few per cent
    assert all(3.3 < r < 4.7 for r in ratios), ratios
    assert errs[-1] > 30 * study.reference_floor  # the reference resolves the smallest error
    paths = write_precision(study, tmp_path / "out")
    assert paths["png"].is_file() and paths["csv"].is_file()


def test_explicit_method_on_a_stiff_beam_is_bound_by_stability_and_stops_at_its_budget(tmp_path):
    """rk45 on a beam with modes at 1.0 and 6.5 kHz: the step is capped by the stability limit.

    An explicit s-stage Runge-Kutta method is stable on the imaginary axis only for
    h omega <= s - 1 (Kinnmark & Gray 1984; Dormand-Prince uses 6 stages per step), so it
    needs at least omega_max / 5 steps per simulated second whatever the tolerance; the
    A-stable generalized-alpha steps over the stiff modes.
    """
    model = flexsim.load(sm.stiff_beam_pendulum(tmp_path, t_end=0.1, output_step=1e-3)).spec
    f_max = float(np.max(model.bodies["bar"].sid.eigenfrequencies()))
    assert 6000 < f_max < 7000 and 950 < sm.stiff_first_frequency() < 1100
    omega_max = 2 * math.pi * f_max
    runs = {tol: simulator_runner(model, RunSettings(integrator="rk45-index1", tolerance=tol, max_cpu_time=0.7))
            for tol in (1e-2, 1e-3)}
    rate = {}
    for tol, out in runs.items():
        assert out.status == "failed" and classify(out)[0] == "budget", out.message
        t_stop = float(re.match(r"at t = (\S+) s: CPU time budget of 0.7 s exceeded", out.message).group(1))
        assert 0 < t_stop < 0.1 and np.all(np.isfinite(out.signals["bodies.bar.q.1"]))
        rate[tol] = out.stats["steps"] / t_stop
        assert rate[tol] > omega_max / 5.0
    # stability-bound, not accuracy-bound: 10 x looser tolerance buys less than 1.33 x fewer
    # steps (an accuracy-bound rk45 would take 10^(1/5) = 1.6 x fewer; measured 1.1 x).
    # (Since issue 15 the modes' own errors are weighed (flexsim/solvers/weights.py), so
    # from about 1e-4 on the 6.5 kHz mode's accuracy, not stability, sets the step: 2x the
    # rate at 1e-5, measured; the pair of tolerances stays on the stability side.)
    assert rate[1e-2] > 0.75 * rate[1e-3]
    # gen-alpha with the modes' errors left unweighed (atol 1 in modal units: the ringing is
    # not resolved, as for every method before issue 15) steps over them: one step per 1 ms
    # output sample here, 40 x fewer than the explicit method, which is held by stability
    loose = dataclasses.replace(model, simulation=dataclasses.replace(model.simulation, atol={"modal": 1.0}))
    ga = simulator_runner(loose, RunSettings(integrator="gen-alpha", tolerance=1e-3, max_cpu_time=10.0))
    assert ga.ok and ga.stats["steps"] / 0.1 < min(rate.values()) / 20.0


def test_unstabilized_index1_drifts_off_the_closed_loop(tmp_path):
    """Slider crank on rk45: without stabilization |Phi| grows with time; projection holds it at round-off."""
    model = flexsim.load(sm.slider_crank(tmp_path, output_step=0.1)).spec

    def drift(stab, t_end):
        out = simulator_runner(model, RunSettings(integrator="rk45-index1", tolerance=1e-3, t_end=t_end,
                                                  options={"stabilization": stab}))
        assert out.ok, out.message
        return out, out.stats["max_position_drift"]

    free1, d1 = drift("none", 1.0)
    free4, d4 = drift("none", 4.0)
    proj4, p4 = drift("projection", 4.0)
    # the index-1 form only holds Phi'' = 0: errors in Phi and Phi' are integrated, at least linearly in time
    assert d4 > 3.0 * d1 > 0
    assert p4 < 1e-12 < d1  # projection onto Phi = 0 after each step (tolerance 1e-12 m)
    assert classify(free4, drift_tolerance=0.1 * d4)[0] == "drift"
    assert classify(proj4, drift_tolerance=0.1 * d4)[0] == "ok"


def test_first_order_spinning_beam_is_grossly_wrong(tmp_path):
    """Kane's beam spun up to 10 rad/s (above its 3.8 rad/s first bending frequency).

    Without the second-order terms the rotation does not stiffen the beam while the
    centrifugal softening stays: its in-plane bending modes see K_eff = Ke - w^2 Me, which
    loses positive definiteness exactly when the spin w passes the first bending frequency;
    from there the tip runs away exponentially (the paper: "completely wrong results"),
    whatever the integrator does with it. The stability monitor stops the run at the first
    output sample past that time and names the cause; the classifier calls it ``wrong`` (the
    model, not the method, fails). The second-order model converges.
    """
    assert sm.kane_first_frequency() < sm.KANE_OMEGA
    dt = 0.05  # output step [s]: the time resolution of the stop
    so = flexsim.load(sm.spin_up_beam(tmp_path, t_end=8.0, output_step=dt)).spec
    fo = flexsim.load(sm.spin_up_beam(tmp_path, t_end=8.0, output_step=dt, second_order=False)).spec
    ref = simulator_runner(so, RunSettings(tolerance=1e-7))
    second = simulator_runner(so, RunSettings(tolerance=1e-5))
    first = simulator_runner(fo, RunSettings(tolerance=1e-5))
    names = list(ref.signals)
    assert max(signal_errors(second, ref, names).values()) < 0.01  # 1e-5 against 1e-7 (measured 1.5e-3)
    assert not first.ok
    verdict, reason = classify(first)
    assert verdict == "wrong", reason
    assert re.search(r"body beam: elastic runaway: the effective elastic stiffness lost positive "
                     r"definiteness .* likely cause: second-order terms are off .*second_order = false",
                     first.message), first.message
    # the eigenvalue crosses zero at w = w1 (2.61 s); the monitor checks every sample near it
    t_cross = sm.kane_crossing_time()
    assert t_cross <= first.t_reached <= t_cross + dt + 1e-9, (t_cross, first.t_reached)
    # the samples up to the stop are kept (every output step) and finite
    assert first.time[-1] == pytest.approx(first.t_reached) and len(first.time) == round(first.t_reached / dt) + 1
    tip1 = first.signals["bodies.beam.node.b.displacement.y"]
    tip = ref.signals["bodies.beam.node.b.displacement.y"]
    assert np.all(np.isfinite(tip1))
    n = len(tip1)
    # grossly wrong by then: measured 3.9 m off a response of 2.0 m at its largest
    assert abs(tip1[-1] - tip[n - 1]) > 0.3 * np.max(np.abs(tip))
    # while the spin is slow (w < 0.2 rad/s up to 0.75 s) the two models agree: the
    # stiffening they differ by is ~(w / w1)^2 < 0.2 % (measured 1e-4 of the largest tip)
    early = first.time <= 0.75
    assert np.max(np.abs(tip1[early] - tip[:n][early])) < 0.01 * np.max(np.abs(tip))
    late = ref.time > sm.KANE_RAMP + 0.5
    assert np.max(np.abs(tip[late])) < 0.3 * np.max(np.abs(tip))  # bounded: only a residual vibration left


def test_stability_map_of_the_stiff_beam(tmp_path):
    model = flexsim.load(sm.stiff_beam_pendulum(tmp_path, t_end=0.2)).spec
    # The verdicts must not hang on this machine's speed: over 0.2 s the explicit rk45,
    # held by the 6.5 kHz mode's stability limit, needs 7000-8700 steps and 6-7 CPU-s for
    # it (measured; at 1e-2 it ends in a step-size underflow at t = 0.17 s, after 6 s), the
    # A-stable gen-alpha at 1e-2 ~450 steps and 0.17 CPU-s. A budget of 1 s sits ~5x from
    # each.
    smap = stability_study(model, integrators=["gen-alpha", "rk45-index1"], tolerances=[1e-2, 1e-4], budget=1.0,
                           reference="gen-alpha", reference_tolerance=1e-5, cache_dir=tmp_path / "cache",
                           wrong_threshold=0.05)
    got = {(c.method, c.setting): c.verdict for c in smap.cells}
    assert got[("rk45-index1", 1e-2)] == "budget" and got[("rk45-index1", 1e-4)] == "budget"
    assert got[("gen-alpha", 1e-2)] == "ok"
    paths = write_stability(smap, tmp_path / "out")
    assert "budget" in paths["md"].read_text() and paths["png"].is_file()


def test_modes_study_keeps_second_order_terms_of_the_spinning_beam(tmp_path):
    path = sm.spin_up_beam(tmp_path, t_end=8.0)
    st = modes_study(path, signals=["bodies.beam.node.b.displacement.y"], tol=0.02, workdir=tmp_path / "v",
                     full_sweep=True)
    assert st.second_order_matters["beam"] > 0.3 and st.chosen.order.second_order["beam"] is True
    ladder = [s for s in st.steps if s.stage == "modes"]
    # a rigid beam shows no deflection (or, while the core records no q for zero modes, cannot run)
    assert ladder[0].order.size == 0 and (ladder[0].status == "failed" or ladder[0].error_vs_full > 0.5)
    assert st.chosen.order.size >= 1 and st.chosen.error_vs_full < 0.05
    paths = write_modes(st, tmp_path / "out")
    assert paths["png"].is_file()
