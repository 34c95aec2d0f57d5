"""The exact Coulomb law (``v_reg = 0``): slip reversals located by every adaptive method.

Physics reference: a block launched up a ramp (angle 30 deg, mu = 0.2 < tan 30 deg, so it
slides back down). With the reaction N = m g cos(theta) of the rail (the friction takes it
from the joint's multipliers), the motion is two parabolas joined where the velocity
passes zero:

    up:    x = v0 t - a1 t^2 / 2,             a1 = g (sin theta + mu cos theta)
    stop:  t1 = v0 / a1,  slip distance up  x1 = v0^2 / (2 a1)
    down:  x = x1 - a2 (t - t1)^2 / 2,        a2 = g (sin theta - mu cos theta)

and the friction force is -mu N sign(v): +1.70 N after the reversal, -1.70 N before.
"""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import G, rail_slider, run

from flexsim.errors import FlexsimError
from flexsim.mbs import Friction
from flexsim.mbs.forces import CoulombFriction

THETA, MU, V0, T_END = np.radians(30.0), 0.2, 1.0, 0.6
A1 = G * (np.sin(THETA) + MU * np.cos(THETA))
A2 = G * (np.sin(THETA) - MU * np.cos(THETA))
T1, X1 = V0 / A1, V0 ** 2 / (2.0 * A1)
ADAPTIVE = ["gen-alpha", "rk45-index1", "radau-index1", "bdf-index1", "ida"]


def _ramp(tolerance: float, integrator: str, v_reg: float = 0.0):
    """(t, x, v, F) samples of the block on the ramp (rail along x, gravity tilted)."""
    s = rail_slider(1.0, gravity=(-G * np.sin(THETA), -G * np.cos(THETA), 0.0), velocity=[V0])
    s.add_force(Friction("f", "rail", coefficient=MU, v_reg=v_reg))
    st, rec = run(s, t_end=T_END, integrator=integrator, tolerance=tolerance, output_step=0.01)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    get = lambda key: np.array([r[1][key][0] for r in rec])  # noqa: E731
    return st, t, get("joints/rail/position"), get("joints/rail/velocity"), get("forces/f/value")


def _exact(t):
    x = np.where(t < T1, V0 * t - 0.5 * A1 * t ** 2, X1 - 0.5 * A2 * (t - T1) ** 2)
    v = np.where(t < T1, V0 - A1 * t, -A2 * (t - T1))
    return x, v


@pytest.mark.parametrize("integrator", ADAPTIVE)
def test_block_on_a_ramp_slides_up_stops_and_slides_back(integrator):
    """Stop time, slip distance and the slide back against the closed form, at tolerance 1e-8.

    Bounds: 3e-6 m on the position (1e-5 of the 0.32 m travel) and 1e-6 m/s on the
    velocity (1e-6 of v0). Measured worst: bdf-index1 and ida 1.1-1.6e-7 m, gen-alpha
    6.8e-10 m/s; the reversal located to the tolerance is what makes them this small
    (tanh with v_reg = 1e-3 m/s is off by 1.7e-3 m/s after the same reversal, below).
    """
    st, t, x, v, F = _ramp(1e-8, integrator)
    assert st.events == 1  # the one reversal, located
    xe, ve = _exact(t)
    np.testing.assert_allclose(x, xe, rtol=0, atol=3e-6)
    np.testing.assert_allclose(v, ve, rtol=0, atol=1e-6)
    # the law switched at the reversal: -mu N before, +mu N after (exact at the samples)
    N = 1.0 * G * np.cos(THETA)
    np.testing.assert_allclose(F[1:], -MU * N * np.sign(ve[1:]), rtol=1e-9)
    assert np.max(x) <= X1 + 3e-6  # the block does not slide farther up than x1


@pytest.mark.parametrize("integrator", ADAPTIVE)
def test_the_reversal_error_falls_with_the_tolerance(integrator):
    """The velocity error after the reversal follows the tolerance: at least 2 decades
    less from tolerance 1e-5 to 1e-8 (the methods' observed rates: 2.4 .. 5 decades; below
    1e-10 m/s the samples' round-off is reached, so that counts as converged too). The
    regularized law stays off by its smearing: the reversal is spread over |v| < 3 v_reg.
    """
    errs = []
    for tol in (1e-5, 1e-8):
        _, t, _, v, _ = _ramp(tol, integrator)
        errs.append(np.abs(v - _exact(t)[1]).max())
    assert errs[1] <= max(1e-2 * errs[0], 1e-10), errs


def test_the_regularized_law_is_smeared_at_the_reversal():
    """Contrast: tanh(v / v_reg) at v_reg = 1e-3 m/s, tolerance 1e-8: the reversal takes
    ~2 v_reg / a of creep, a velocity error of order v_reg afterwards (measured 1e-3 m/s),
    which no tolerance removes -- what the exact law is for."""
    _, t, _, v, _ = _ramp(1e-8, "radau-index1", v_reg=1e-3)
    assert np.abs(v - _exact(t)[1]).max() > 1e-4


def test_exact_law_is_its_own_class_with_a_switching_function():
    """v_reg = 0 selects CoulombFriction (only it costs the solvers switching evaluations)."""
    assert type(Friction("f", "rail", force=1.0, v_reg=0.0)) is CoulombFriction
    assert type(Friction("f", "rail", 0.0, 1.0, 0.0)) is CoulombFriction
    assert type(Friction("f", "rail", force=1.0)) is Friction
    with pytest.raises(FlexsimError, match=r"friction 'f': v_reg must be >= 0"):
        Friction("f", "rail", force=1.0, v_reg=-1e-3)


def test_model_file_accepts_v_reg_zero_and_refuses_negative(tmp_path):
    from pathlib import Path

    from flexsim.errors import ModelFileError
    from flexsim.model.loader import load_model

    root = Path(__file__).resolve().parents[3]
    text = (root / "examples" / "slider_crank" / "model.toml").read_text()
    assert load_model(root / "examples" / "slider_crank" / "model.toml").forces["fric"].v_reg == 0.0
    bad = tmp_path / "model.toml"
    bad.write_text(text.replace("v_reg = 0.0 ", "v_reg = -0.01 ", 1))
    with pytest.raises(ModelFileError, match=r"forces\.fric.*v_reg"):
        load_model(bad)


@pytest.mark.slow
def test_slider_crank_friction_force_converges_with_the_tolerance():
    """The shipped slider crank (exact law on its guide), 3 s: the crank turns at 2 pi / 5 s
    from the dead centre, the slider reverses once (t ~ 2.5 s, a located switch). Reference:
    radau-index1 at 1e-9 (its own error against 1e-10: 7e-11 of the friction force's range).

    radau-index1 follows the tolerance (measured friction-force errors 5.0e-7 at 1e-5, 5.3e-9
    at 1e-7: two decades for two); asserted: at least one decade, and below 1e-7 of the range
    at 1e-7 (the issue's bar). gen-alpha's global error falls more slowly (about tol^(1/4)
    here, 3.3e-5 at 1e-5 to 6.2e-6 at 1e-8; docs/theory-simulator.md section 5.4): asserted,
    at least a factor 2 over those three decades. Before, the regularized law's friction
    force stalled: gen-alpha at 1e-8 and 1e-9 differed by 1.0e-3 of its range.
    """
    import flexsim
    from flexsim.studies.metrics import signal_errors
    from flexsim.studies.runs import RunSettings, simulator_runner

    root = __import__("pathlib").Path(__file__).resolve().parents[3]
    spec = flexsim.load(root / "examples" / "slider_crank" / "model.toml").spec

    def go(method, tol):
        out = simulator_runner(spec, RunSettings(integrator=method, tolerance=tol, t_end=3.0))
        assert out.ok, out.message
        return out

    ref = go("radau-index1", 1e-9)
    assert ref.stats.get("events", 0) >= 1  # the reversal was located
    name = "forces.fric.force"
    err = {(m, tol): signal_errors(go(m, tol), ref, [name])[name]
           for m, tol in (("radau-index1", 1e-5), ("radau-index1", 1e-7), ("gen-alpha", 1e-5),
                          ("gen-alpha", 1e-8))}
    assert err["radau-index1", 1e-7] <= 0.1 * err["radau-index1", 1e-5], err
    assert err["radau-index1", 1e-7] <= 1e-7, err
    assert err["gen-alpha", 1e-8] <= 0.5 * err["gen-alpha", 1e-5], err
