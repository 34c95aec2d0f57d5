"""The small-deflection convergence benchmark (``benchmarks/convergence.py``): its
hand-written minimal-coordinate ODE is the same model as flexsim's absolute-coordinate
formulation (right-hand sides compared at random states), and flexsim with the model
file's settings meets the accuracy bar against the ODE's DOP853 solution."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from flexsim.build import build_system
from flexsim.mbs.kinematics import Config
from flexsim.solvers.initial import accelerations

ROOT = Path(__file__).resolve().parents[3]


def _benchmark():
    spec = importlib.util.spec_from_file_location("convergence_benchmark", ROOT / "benchmarks" / "convergence.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def bench():
    cv = _benchmark()
    model, ode = cv.load()
    return cv, model, ode


def _state(system, th, q, thd, qd):
    lay = system.layout
    cth, sth = np.cos(th), np.sin(th)
    R = np.array([[cth, -sth, 0.0], [sth, cth, 0.0], [0.0, 0.0, 1.0]])
    c = Config(np.zeros((1, 3)), R[None], np.array(q, dtype=float))
    u = np.zeros(lay.nv)
    u[lay.ix_th[2]] = thd
    u[lay.ix_q] = qd
    return c, u


@pytest.mark.parametrize("qscale", [1e-6, 1e-3, 3e-2])
def test_hand_written_ode_matches_flexsim_at_random_states(bench, qscale):
    """Accelerations of the two formulations at random consistent states. The largest
    modal amplitudes (3e-2 m at the tip, far beyond the scene's 1e-6 m) make the
    q-dependent terms (mdCM.m1, Oe.m1) and the velocity terms (De) large enough to be
    seen: a term missing or with a wrong sign in either formulation
    changes the accelerations by far more than the 1e-9 allowed (linear algebra in
    double precision on the two systems agrees to ~1e-13)."""
    _, model, ode = bench
    system = build_system(model)
    system.finalize()
    rng = np.random.default_rng(15)
    ix = [system.layout.ix_th[2]] + list(system.layout.ix_q)
    for _ in range(8):
        th = rng.uniform(-np.pi, np.pi)
        q = rng.normal(size=ode.nq) * qscale
        thd = rng.normal() * 10.0                       # rad/s (the swing reaches 9.9)
        qd = rng.normal(size=ode.nq) * qscale * 2e3     # about omega_1 x amplitude
        c, u = _state(system, th, q, thd, qd)
        phi, B, phit, _ = system.constraints(0.0, c, u)
        assert np.abs(phi).max() < 1e-15 and np.abs(B @ u + phit).max() < 1e-12  # consistent
        ud, _ = accelerations(system, 0.0, c, u)
        a = ode.accelerations(np.concatenate([[th], q, [thd], qd]))
        scale = np.abs(a).max()
        assert np.abs(ud[ix] - a).max() < 1e-9 * scale, (ud[ix], a)


def test_hand_written_ode_sees_each_term(bench):
    """The comparison above can fail: dropping any one SID term that this planar motion
    sees changes the accelerations by more than its tolerance. (For in-plane bending of a
    bar along x several terms vanish identically: J.m1_zz and Gr_zz since c . P = 0,
    Cr.m1 and Ge since P_k x P_i = 0 for modes that all move along y.)"""
    from dataclasses import replace

    _, _, ode = bench
    y = np.array([0.7, 3e-2, 8.0, 50.0])
    a = ode.accelerations(y)
    seen = [f for f in ("jzz1", "cr0", "cr1", "md0", "md1", "ct0", "oe0", "oe1", "grzz", "gez", "De",
                        "Ke") if np.any(getattr(ode, f))]
    assert {"cr0", "md0", "md1", "ct0", "oe1", "De", "Ke"} <= set(seen)
    for field in seen:
        cut = replace(ode, **{field: np.zeros_like(getattr(ode, field))})
        assert np.abs(cut.accelerations(y) - a).max() > 1e-7 * np.abs(a).max(), field


def test_model_file_settings_meet_1e_4_of_every_signal_range(bench):
    """Issue 15 bar: with the model file's settings (no tolerance given) every signal,
    the elastic coordinates (~1e-6 m) included, within 1e-4 of its range of the DOP853
    reference. The reference runs at rtol 1e-9 here (the benchmark script: 1e-12), whose
    own error is ~1e-9 of the ranges, 1e5 x below the bar."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, model, ode = bench
    times, sig, _ = cv.reference(ode, model, rtol=1e-9)
    out = simulator_runner(model, RunSettings())
    assert out.status == "ok", out.message
    errs = cv.errors(times, sig, out)
    assert max(errs.values()) < 1e-4, errs


@pytest.fixture(scope="module")
def reference(bench):
    """DOP853 at rtol 1e-10: its own error ~1e-10 of the ranges, 1e4 x below the errors
    the tests below compare."""
    cv, model, ode = bench
    times, sig, _ = cv.reference(ode, model, rtol=1e-10)
    return times, sig


def _order(e1, n1, e2, n2):
    """Observed order in the step: -d log(error) / d log(mean step) between two runs."""
    return float(np.log(e1 / e2) / np.log(n2 / n1))


def test_gen_alpha_converges_at_second_order(bench, reference):
    """gen-alpha is second order in h (Arnold & Bruls 2007). Positions: fixed steps of
    2, 1 and 0.5 ms (measured order 2.0; their error has no start-up transient, the
    output samples are the step ends). Elastic coordinate: the adaptive method at
    tolerance 1e-7 and 1e-8 (its error is set by the 1.2 kHz start-up ringing, where
    the steps are controlled: measured order 2.1, the steps double per decade of
    tolerance). 1.5 leaves room for the step sequence of another machine's rounding."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, model, _ = bench
    times, sig = reference
    pos = "joints.pivot.position"
    fixed = []
    for h in (2e-3, 1e-3, 5e-4):
        out = simulator_runner(model, RunSettings(integrator="gen-alpha-fixed", step=h))
        assert out.status == "ok", out.message
        fixed.append((cv.errors(times, sig, out)[pos], out.stats["steps"]))
    for (e1, n1), (e2, n2) in zip(fixed, fixed[1:]):
        assert _order(e1, n1, e2, n2) > 1.5, fixed
    adaptive = []
    for tol in (1e-7, 1e-8):
        out = simulator_runner(model, RunSettings(integrator="gen-alpha", tolerance=tol))
        assert out.status == "ok", out.message
        adaptive.append((cv.errors(times, sig, out)["bodies.rod.q.1"], out.stats["steps"]))
    assert _order(*adaptive[0], *adaptive[1]) > 1.5, adaptive


def test_gen_alpha_run_error_meets_the_bar_at_the_default_tolerance(bench, reference):
    """With ``run_error`` (the estimate scaled to the run) gen-alpha at the default
    tolerance 1e-6 holds every signal within 1e-4 of its range (measured: 3.8e-5 for the
    elastic coordinate, 5.4e-6 for the angle); local control gives 2.0e-3 there."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, model, _ = bench
    times, sig = reference
    out = simulator_runner(model, RunSettings(integrator="gen-alpha", tolerance=1e-6,
                                              options={"run_error": True}))
    assert out.status == "ok", out.message
    errs = cv.errors(times, sig, out)
    assert max(errs.values()) < 1e-4, errs


def test_default_settings_meet_1e_4_of_every_signal_range(bench, reference, tmp_path):
    """Issue 15 bar for "the default": a copy of the benchmark's model file with its
    ``integrator`` and ``tolerance`` lines removed (what a user gets who gives neither)
    holds every signal within 1e-4 of its range. The default ``auto`` runs
    ``radau-index1`` on a model with flexible bodies (flexsim/solvers/auto.py); measured
    2.5e-6 (the elastic coordinate), 1.5e-7 (the angle)."""
    from flexsim.model.loader import load_model
    from flexsim.settings import DEFAULT_INTEGRATOR, DEFAULT_TOLERANCE
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, _, _ = bench
    times, sig = reference
    text = cv.MODEL.read_text(encoding="utf-8")
    kept = [ln for ln in text.splitlines() if not ln.startswith(("integrator =", "tolerance ="))]
    assert len(kept) == len(text.splitlines()) - 2  # both lines were there and are gone
    path = tmp_path / "pendulum.toml"
    path.write_text("\n".join(kept) + "\n", encoding="utf-8")
    model = load_model(path)
    assert model.simulation.integrator == DEFAULT_INTEGRATOR == "auto"
    assert model.simulation.tolerance == DEFAULT_TOLERANCE
    out = simulator_runner(model, RunSettings())
    assert out.status == "ok", out.message
    errs = cv.errors(times, sig, out)
    assert max(errs.values()) < 1e-4, errs


def _start_errors(cv, model, sig, times, t_end, **kw):
    """Per signal: max error over the samples up to ``t_end`` of a run of the benchmark cut
    at ``t_end``, over the range of the whole reference signal."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    out = simulator_runner(model, RunSettings(t_end=t_end, **kw))
    assert out.status == "ok", out.message
    w = times <= t_end + 1e-12
    return {n: float(np.max(np.abs(np.interp(times[w], out.time, out.signals[n]) - sig[n][w]))
                     / np.ptp(sig[n])) for n in cv.SIGNALS}


def test_gen_alpha_elastic_error_is_the_truncation_error_of_the_ringing(bench, reference):
    """Cause of gen-alpha's elastic error at the default tolerance (docs/convergence.md):
    the rod, released undeformed, rings at ~1.5 kHz (its pinned frequency) with a third of
    the coordinate's range, decaying within ~10 ms. (a) The adaptive run's elastic error
    sits there: before 20 ms it is at least 20x its error after 0.1 s (measured 2.0e-3
    against 1.8e-5). (b) Fixed steps of 16 and 8 us over the first 10 ms (40 and 80 steps
    per period) converge at order 2 (measured 1.97; bound 1.8: the order of the method,
    the step sequence is fixed), and the error at 8 us (measured 1.35e-3) is that of the
    adaptive run, whose steps there are ~8 us. (c) Not numerical damping: rho_inf = 1 (no
    damping) changes the error at 8 us by 6 % (bound 25 %)."""
    from flexsim.studies.runs import RunSettings, simulator_runner

    cv, model, _ = bench
    times, sig = reference
    q = "bodies.rod.q.1"
    out = simulator_runner(model, RunSettings(integrator="gen-alpha", tolerance=1e-6))
    assert out.status == "ok", out.message
    d = np.abs(np.interp(times, out.time, out.signals[q]) - sig[q]) / np.ptp(sig[q])
    assert d[times < 0.02].max() > 20 * d[times > 0.1].max(), (d[times < 0.02].max(), d[times > 0.1].max())
    e16 = _start_errors(cv, model, sig, times, 0.01, integrator="gen-alpha-fixed", step=1.6e-5)[q]
    e8 = _start_errors(cv, model, sig, times, 0.01, integrator="gen-alpha-fixed", step=8e-6)[q]
    assert np.log2(e16 / e8) > 1.8, (e16, e8)
    assert 0.3 < e8 / d[times < 0.02].max() < 3.0
    e8_undamped = _start_errors(cv, model, sig, times, 0.01, integrator="gen-alpha-fixed", step=8e-6,
                                options={"rho_inf": 1.0})[q]
    assert abs(e8_undamped / e8 - 1.0) < 0.25, (e8, e8_undamped)


@pytest.mark.parametrize("omega_h", [0.02, 0.08])
def test_gen_alpha_estimate_is_not_below_its_phase_error_per_step(omega_h):
    """The local estimate ``h^2 |beta - 1/6| (a_n+1 - a_n)`` does not underestimate: on
    x'' + x = 0 (amplitude 1, Omega = omega h) it is |beta - 1/6| Omega^3, and the exact
    phase error per step of gen-alpha (the angle of its amplification matrix's principal
    eigenvalue against Omega, the exact solution's) is 0.62 of that at rho_inf = 0.8
    (bounds 0.5-0.75), while its numerical damping per step is below 1e-3 of the phase
    error. So the elastic error of the benchmark is the phase error of a second-order
    method adding up coherently over the ~500 steps of the ringing, not a wrong estimate."""
    from flexsim.solvers.genalpha import coefficients

    am, af, gamma, beta = coefficients(0.8)
    h = omega_h
    # unknowns (x, v, a, u') of step n+1 from those of step n: A z1 = B z0
    A = np.array([[1.0, 0.0, -h * h * beta, 0.0], [0.0, 1.0, -h * gamma, 0.0],
                  [0.0, 0.0, 1.0 - am, -(1.0 - af)], [1.0, 0.0, 0.0, 1.0]])
    B = np.array([[1.0, h, h * h * (0.5 - beta), 0.0], [0.0, 1.0, h * (1.0 - gamma), 0.0],
                  [0.0, 0.0, -am, af], [0.0, 0.0, 0.0, 0.0]])
    ev = np.linalg.eigvals(np.linalg.solve(A, B))
    lead = ev[np.argmax(np.abs(ev))]
    phase = abs(abs(np.angle(lead)) - omega_h)
    estimate = abs(beta - 1.0 / 6.0) * omega_h ** 3
    assert 0.5 < phase / estimate < 0.75, phase / estimate
    # rho_inf < 1 damps (|lead| < 1), by O(Omega^4): 1.6e-4 and 6.2e-4 of the phase error
    # here, so the bound 1e-3 keeps a 1.6x margin at Omega h = 0.08
    damping = 1.0 - abs(lead)
    assert abs(lead.imag) > 0.0 and 0.0 < damping < 1e-3 * phase, (lead, damping, phase)
