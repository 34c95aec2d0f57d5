"""An initial elastic state from the model file (``[bodies.NAME] initial = { q, qd }``),
honoured by the consistent start: a clamped cantilever released from a deformed state
vibrates as the analytic free vibration of its first bending mode."""

from __future__ import annotations

import numpy as np
import pytest

from flexsim.build import build_system
from flexsim.errors import ModelFileError
from flexsim.model.loader import load_model
from flexsim.simulate import initial_state
from flexsim.studies.runs import RunSettings, simulator_runner

# steel strip 0.5 m x 10 mm (bending plane) x 20 mm, clamped at x = 0
E, RHO, L, W, H = 210e9, 7850.0, 0.5, 0.01, 0.02


def _model(tmp_path, initial: str, integrator="rk45-index1", extra="", modes="{ bending_xy = [1, 2] }",
           boundary="clamped-free"):
    text = f"""
[simulation]
t_end = 0.06
integrator = "{integrator}"
tolerance = 1e-9
output_step = 0.001

[bodies.beam]
type = "beam"
length = {L}
material = {{ E = {E}, nu = 0.3, rho = {RHO} }}
section = {{ type = "rectangle", width = {W}, height = {H} }}
boundary = "{boundary}"
modes = {modes}
damping = 0.0
{initial}
{extra}

[joints.clamp]
type = "fixed"
body1 = "world"
body2 = "beam"

[outputs]
signals = ["bodies.beam.q.1", "bodies.beam.q.2"]
"""
    p = tmp_path / "cantilever.toml"
    p.write_text(text)
    return p


def _omega1() -> float:
    """First bending frequency [rad/s] of a clamped-free Euler-Bernoulli beam:
    (1.87510407 / L)^2 sqrt(E I / (rho A)) (textbook, beta_1 L = 1.87510407)."""
    inertia = H * W ** 3 / 12.0  # bending in the x-y plane: the width is along y
    return (1.87510407 / L) ** 2 * np.sqrt(E * inertia / (RHO * W * H))


def test_initial_state_is_kept_by_the_consistent_start(tmp_path):
    model = load_model(_model(tmp_path, "initial = { q = [2e-3, -1e-4], qd = [0.5, 0.0] }"))
    system = build_system(model)
    c, u, _ = initial_state(system)
    lay = system.layout
    # nothing constrains the modal coordinates of a clamped body: kept exactly
    np.testing.assert_allclose(c.q, [2e-3, -1e-4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(u[lay.ix_q], [0.5, 0.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("integrator", ["rk45-index1", "gen-alpha"])
def test_released_cantilever_vibrates_at_its_bending_frequency(tmp_path, integrator):
    q0, qd0 = 1e-3, 0.2                              # tip-normalized mode: metres at the tip
    model = load_model(_model(tmp_path, f"initial = {{ q = [{q0}, 0.0], qd = [{qd0}, 0.0] }}",
                              integrator))
    out = simulator_runner(model, RunSettings())
    assert out.status == "ok", out.message
    w = _omega1()
    exact = q0 * np.cos(w * out.time) + qd0 / w * np.sin(w * out.time)
    err = np.abs(out.signals["bodies.beam.q.1"] - exact).max() / np.abs(exact).max()
    # The beam body's analytic modes are Euler-Bernoulli modes (frequency within 1.4e-9 of
    # the textbook value), so the only errors are the integrator's: two periods at
    # tolerance 1e-9, measured 1.7e-8 (rk45) and 1.2e-5 (gen-alpha, second order); 1e-3
    # leaves margin and still fails for a start from rest (error 1) or a frequency off by
    # 1 % (error ~0.04).
    assert err < 1e-3
    # the second mode is orthogonal and not excited
    assert np.abs(out.signals["bodies.beam.q.2"]).max() < 1e-9 * q0


def test_initial_elastic_state_errors(tmp_path):
    with pytest.raises(ModelFileError, match=r"bodies\.beam\.initial\.q.*2 numbers"):
        load_model(_model(tmp_path, "initial = { q = [1e-3] }"))
    with pytest.raises(ModelFileError, match=r"bodies\.beam\.initial.*unknown key 'x'"):
        load_model(_model(tmp_path, "initial = { x = [1e-3, 0.0] }"))
    with pytest.raises(ModelFileError, match=r"bodies\.beam\.initial.*expected a table"):
        load_model(_model(tmp_path, "initial = 3.0"))
    with pytest.raises(ModelFileError, match=r"modes = \"auto\".*initial elastic state"):
        load_model(_model(tmp_path, "initial = { q = [1e-3] }", modes='"auto"'))
