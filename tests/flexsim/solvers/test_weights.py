"""Error weights per coordinate (``flexsim/solvers/weights.py``), the model file's
``[simulation] atol``, and the friction fixed point of the accelerations."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mechanics"))
from mech_helpers import spring_mass_sid  # noqa: E402

from flexsim.build import build_system  # noqa: E402
from flexsim.errors import FlexsimError, ModelFileError  # noqa: E402
from flexsim.mbs import Joint, ModalBody, RigidBody, System  # noqa: E402
from flexsim.model.loader import load_model  # noqa: E402
from flexsim.simulate import initial_state  # noqa: E402
from flexsim.solvers.weights import G0, check_atol, error_weights  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]


def _spring_mass_system(m_point=2.0, k=800.0):
    s = System(gravity=[0.0, 0.0, 0.0])
    s.add_body(ModalBody("box", spring_mass_sid(m_point=m_point, k=k), position=[2.0, 0.0, 0.0]))
    s.add_body(RigidBody("arm", 1.0, [1e-2, 1e-2, 1e-2], position=[0.0, 0.0, 0.0]))
    s.add_joint(Joint("base", "fixed", "world", "origin", "arm", "origin"))
    s.finalize()
    return s


def test_modal_atol_is_rtol_times_the_static_response_to_the_body_weight():
    """The spring-mass SID: a point mass m on a spring k; its mode is mass-normalized
    (displacement = q / sqrt(m)). Hooke's law: 1 g along the spring deflects it by
    m g / k, i.e. q = sqrt(m) m g / k; nothing else loads the mode (the point lies on
    the spring axis, so angular accelerations move it across the spring)."""
    m, k, rtol = 2.0, 800.0, 1e-7
    s = _spring_mass_system(m, k)
    w = error_weights(s, rtol)
    lay = s.layout
    q_ref = np.sqrt(m) * m * G0 / k
    np.testing.assert_allclose(w.atol_position[lay.ix_q], rtol * q_ref, rtol=1e-12)
    # velocity weight of the mode: its circular frequency sqrt(k / m) times that
    np.testing.assert_allclose(w.atol_velocity[lay.ix_q], rtol * q_ref * np.sqrt(k / m), rtol=1e-12)
    # translations: rtol x the length scale (the box's farthest node is 2.5 m out)
    assert w.length_scale == pytest.approx(2.5, rel=1e-12)
    np.testing.assert_allclose(w.atol_position[lay.ix_x], rtol * 2.5, rtol=1e-12)
    np.testing.assert_allclose(w.atol_position[lay.ix_th], rtol, rtol=1e-12)
    assert w.classes[lay.ix_q[0]] == "modal:box"


def test_modal_atol_stays_above_round_off():
    """At a tolerance near round-off the modal atol is floored at the coordinate that
    moves the point by ROUNDOFF_FLOOR x the length scale (2.5 m; the point moves
    1/sqrt(m) per unit q), not rtol x the 0.035 static response."""
    from flexsim.solvers.weights import ROUNDOFF_FLOOR

    s = _spring_mass_system(2.0, 800.0)
    w = error_weights(s, 1e-16)
    floor = ROUNDOFF_FLOOR * 2.5 * np.sqrt(2.0)
    assert 1e-16 * 0.035 < 0.1 * floor
    np.testing.assert_allclose(w.atol_position[s.layout.ix_q], floor, rtol=1e-12)
    assert error_weights(s, 1e-9).atol_position[s.layout.ix_q][0] > 100 * floor


def test_pinned_pinned_beam_scale_is_its_static_sag_under_one_g():
    """The slider crank's conrod: a pinned-pinned steel strip (2 m, 1.7 x 40 mm, bending
    in the width) whose mode is the exact sine (unit amplitude at mid-span). Its modal
    response to a uniform 1 g load is 4 rho A g L^4 / (pi^5 E I) (Galerkin on the sine:
    the load's projection 2 rho A g L / pi over the modal stiffness E I pi^4 / (2 L^3)).
    Its nodes sit at the pinned ends, where the mode does not move: the round-off floor
    must not take that for an infinite coordinate (it did: atol 38.6 at any tolerance)."""
    system = build_system(load_model(ROOT / "examples" / "slider_crank" / "model.toml"))
    w = error_weights(system, 1e-6)
    b = [i for i, body in enumerate(system.bodies) if body.name == "conrod"][0]
    o = system.layout.off[b]
    E, rho, L, wd, h = 210e9, 7850.0, 2.0, 0.0017055, 0.04
    A, I = wd * h, h * wd ** 3 / 12.0
    expected = 4.0 * rho * A * G0 * L ** 4 / (np.pi ** 5 * E * I)   # 0.316 m
    assert w.atol_position[o + 6] == pytest.approx(1e-6 * expected, rel=1e-6)


def test_a_stiffer_mode_gets_a_proportionally_smaller_atol():
    """The scale follows the compliance: 100 x the stiffness, 1/100 of the atol (what a
    single number in metres for every coordinate cannot do)."""
    a = error_weights(_spring_mass_system(k=800.0), 1e-6)
    b = error_weights(_spring_mass_system(k=80000.0), 1e-6)
    ix = _spring_mass_system().layout.ix_q
    np.testing.assert_allclose(b.atol_position[ix] / a.atol_position[ix], 1e-2, rtol=1e-12)


def test_atol_given_per_class_replaces_the_automatic_values():
    s = _spring_mass_system()
    lay = s.layout
    w = error_weights(s, 1e-6, {"translation": 1e-9, "modal": {"box": 1e-12}})
    np.testing.assert_allclose(w.atol_position[lay.ix_x], 1e-9)
    np.testing.assert_allclose(w.atol_position[lay.ix_q], 1e-12)
    np.testing.assert_allclose(w.atol_position[lay.ix_th], 1e-6)  # automatic: rtol x 1 rad
    w = error_weights(s, 1e-6, 1e-8)
    np.testing.assert_allclose(w.atol_position, 1e-8)


def test_atol_errors():
    with pytest.raises(FlexsimError, match=r"atol: unknown coordinate class 'joint'.*no joint coordinates"):
        check_atol({"joint": 1e-6})
    with pytest.raises(FlexsimError, match=r"atol\.rotation: expected a positive number, got -1"):
        check_atol({"rotation": -1})
    with pytest.raises(FlexsimError, match=r"atol: expected a positive number, got 'x'"):
        check_atol("x")
    with pytest.raises(FlexsimError, match=r"atol\.modal: 'arm' is not a flexible body"):
        check_atol({"modal": {"arm": 1e-9}}, ["box"])
    with pytest.raises(FlexsimError, match=r"tolerance must be a positive number"):
        error_weights(_spring_mass_system(), 0.0)


def _with_atol(tmp_path, atol_line: str) -> Path:
    text = (ROOT / "examples" / "slider_crank" / "model.toml").read_text()
    text = text.replace("tolerance = 1e-6\n", f"tolerance = 1e-6\n{atol_line}\n", 1)
    p = tmp_path / "model.toml"
    p.write_text(text)
    return p


def test_model_file_atol(tmp_path):
    m = load_model(_with_atol(tmp_path, 'atol = { translation = 1e-7, modal = { conrod = 1e-9 } }'))
    assert m.simulation.atol == {"translation": 1e-7, "modal": {"conrod": 1e-9}}
    assert load_model(_with_atol(tmp_path, "atol = 1e-8")).simulation.atol == 1e-8
    assert load_model(_with_atol(tmp_path, "")).simulation.atol is None
    with pytest.raises(ModelFileError, match=r"\[simulation\.atol\.modal\].*'slider' is not a flexible body"):
        load_model(_with_atol(tmp_path, "atol = { modal = { slider = 1e-9 } }"))
    with pytest.raises(ModelFileError, match=r"\[simulation\.atol\].*unknown coordinate class 'joints'"):
        load_model(_with_atol(tmp_path, "atol = { joints = 1e-9 }"))
    with pytest.raises(ModelFileError, match=r"\[simulation\.atol\.translation\].*positive number"):
        load_model(_with_atol(tmp_path, "atol = { translation = 0.0 }"))


def test_friction_accelerations_satisfy_the_coulomb_law_with_their_own_normal_force():
    """The slider crank's guide friction F = mu |N| tanh(v / v_reg) needs the normal force
    N, a multiplier that itself depends on F (the conrod's side force): the accelerations
    solve both together. Self-consistency is the physical requirement: one more pass with
    the returned multipliers must give them back. A fixed 3 passes (before) left mu^3 =
    1e-3 of the difference between the start and the answer, which no tolerance
    controlled; now the passes run to 1e-12 of the multipliers."""
    from flexsim.solvers.base import accelerations_fixed_point, kkt_solve
    from flexsim.solvers.initial import accelerations

    from flexsim.solvers import SolverSettings, get_integrator

    system = build_system(load_model(ROOT / "examples" / "slider_crank" / "model.toml"))
    c, u, _ = initial_state(system)
    states = []
    get_integrator("rk45-index1")(system, SolverSettings(t_end=1.0, output_step=1.0)).run(
        0.0, c, u, np.zeros(system.nc), lambda *state: states.append(state))
    t, c, u, _ = states[-1]  # a quarter turn on: the slider at speed
    ud, lam = accelerations(system, t, c, u)  # from lam = 0, as at the start of a run
    M, f, forces = system.mass_force(t, c, u, lam)
    _, B, _, rhs = system.constraints(t, c, u)
    ud2, lam2 = kkt_solve(M, B, f, rhs)
    assert abs(forces["fric"][0]) > 0.1  # N: the law is active
    assert np.abs(lam2 - lam).max() < 1e-10 * np.abs(lam).max()
    assert np.abs(ud2 - ud).max() < 1e-10 * np.abs(ud).max()
    # the cause, shown: three passes from zero leave a multiplier error (measured 3.4e-6 N,
    # 7e-6 of the guide's normal force) 1e5 x the converged residual (~3e-11 N)
    _, lam3, _ = accelerations_fixed_point(system, t, c, u, B, rhs, np.zeros(system.nc), passes=3)
    assert np.abs(lam3 - lam).max() > 1e3 * max(np.abs(lam2 - lam).max(), 1e-13)


def test_modal_weight_follows_the_body_deflection_and_its_running_peak():
    """Norm control per flexible body (issue 15): a mode that carries a small share of a
    body's deflection D = max_j |q_j| r_j (r_j the displacement per unit coordinate) is
    weighed against D, not against its own value, so a quiet mode (or one passing through
    zero) does not cut the step while the body bends by D in another mode. Reference:
    the definition, with r_j from the SID's node shapes (the tip of a cantilever)."""
    from lumped import lumped_beam_sid
    from flexsim.mbs.kinematics import Config
    from flexsim.solvers.weights import modal_reach

    s = System(gravity=[0.0, -9.81, 0.0])
    sid = lumped_beam_sid(length=1.0, n_elements=6, width=0.01, height=0.03, n_modes=2)
    s.add_body(ModalBody("rod", sid))
    s.finalize()
    rtol = 1e-6
    w = error_weights(s, rtol)
    r = modal_reach(s.bodies[0])
    # the reach is at least the tip's displacement per unit coordinate
    tip = max(np.linalg.norm(fr.Phi0, axis=0)[0] for fr in s.bodies[0].frames.values())
    assert r[0] >= tip > 0
    c0 = s.initial_config()
    c = Config(c0.x, c0.R, np.array([2e-3, 0.0]))
    lay = s.layout
    D = 2e-3 * r[0]
    wq = w.position(c, lay)[lay.ix_q]
    np.testing.assert_allclose(wq, w.atol_position[lay.ix_q] + rtol * D / r, rtol=1e-12)
    # a running peak above the present deflection replaces it
    peak = 10.0 * D / r
    wq = w.position(c, lay, peak)[lay.ix_q]
    np.testing.assert_allclose(wq, w.atol_position[lay.ix_q] + rtol * peak, rtol=1e-12)


def test_modal_size_is_each_bodys_deflection_over_each_coordinates_reach():
    """``D_b / r_k`` with ``D_b = max_j |q_j| r_j`` over body b's coordinates, computed in one
    reduction for all bodies: the same bits as the definition written per body."""
    from flexsim.solvers.weights import ErrorWeights

    reach = np.array([0.5, 2.0, 1e-3, 4.0, 0.25, 7.0])
    groups = ((0, 2), (2, 3), (3, 6))  # three bodies: 2, 1 and 3 modes
    ew = ErrorWeights(1e-6, np.ones(6), np.ones(6), 1.0, ("modal:a",) * 6, reach, groups)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.normal(size=6) * 10.0 ** rng.uniform(-9, -3, size=6)
        want = np.empty(6)
        for a, b in groups:
            want[a:b] = np.max(np.abs(q[a:b]) * reach[a:b]) / reach[a:b]
        assert np.array_equal(ew.modal_size(q), want)
    q = np.zeros(6)
    q[4] = np.nan
    size = ew.modal_size(q)
    assert np.isnan(size[3:]).all() and np.array_equal(size[:3], np.zeros(3))  # NaN stays in its body
    bad = ErrorWeights(1e-6, np.ones(6), np.ones(6), 1.0, ("modal:a",) * 6, reach, ((0, 2), (3, 6)))
    with pytest.raises(FlexsimError, match="groups must tile"):
        bad.modal_size(q)
