"""Modal bodies against closed-form responses and the SID's own static solutions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mech_helpers import fixed_modal, run, spring_mass_sid

from fembs_py.sid.model import Taylor
from flexsim.errors import FlexsimError
from flexsim.functions import Constant
from flexsim.mbs import Load, ModalBody, System
from lumped import lumped_beam_sid

K, MP, MB = 800.0, 2.0, 3.0


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1", "bdf-index1"])
def test_spring_mass_free_vibration(integrator):
    sid = spring_mass_sid(MP, K, MB)
    q0 = 0.01
    s = fixed_modal(sid, q0=[q0])
    st, rec = run(s, t_end=0.5, integrator=integrator, tolerance=1e-9, step=1e-3, output_step=0.01,
                  options={"rho_inf": 1.0})
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    q = np.array([r[1]["bodies/body/q"][0] for r in rec])
    w = np.sqrt(K / MP)  # the mass-normalized mode: Ke = k / m
    # The tolerance bounds the local error; over the ~1000 steps of gen-alpha (order 2)
    # the phase error adds up to ~2e-4 of q0 (measured 2e-6), the higher-order methods less.
    np.testing.assert_allclose(q, q0 * np.cos(w * t), atol=5e-4 * q0)


def test_spring_mass_floating_reduced_mass():
    """Free-floating: the base recoils, the spring sees the reduced mass (Ct coupling)."""
    sid = spring_mass_sid(MP, K, MB)
    s = System()
    s.add_body(ModalBody("body", sid, q0=[0.01]))
    st, rec = run(s, t_end=0.3, integrator="gen-alpha", tolerance=1e-9, output_step=0.005,
                  options={"rho_inf": 1.0})
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    q = np.array([r[1]["bodies/body/q"][0] for r in rec])
    wr = np.sqrt(K * (MP + MB) / (MP * MB))
    np.testing.assert_allclose(q, 0.01 * np.cos(wr * t), atol=5e-6)  # as above
    # centre of mass at rest: base x + m_p (0.5 + P q) / M stays constant
    x = np.array([r[1]["bodies/body/position"][0] for r in rec])
    com = x + MP * (0.5 + q / np.sqrt(MP)) / (MP + MB)
    assert np.ptp(com) < 1e-9


def test_spring_mass_static_under_gravity():
    """Static start: the spring stretches by m g / k (Ke q = Ct g)."""
    s = fixed_modal(spring_mass_sid(MP, K, MB), gravity=[9.81, 0, 0])
    st, rec = run(s, t_end=0.05, integrator="gen-alpha", start="static", output_step=0.05)
    assert st.status == "ok", st.message
    for _, r in rec:  # stays in equilibrium
        assert r["bodies/body/q"][0] / np.sqrt(MP) == pytest.approx(MP * 9.81 / K, rel=1e-8)


def test_modal_damping_override():
    zeta = 0.05
    s = fixed_modal(spring_mass_sid(MP, K, MB), q0=[0.01], damping=[zeta])
    st, rec = run(s, t_end=0.7, integrator="rk45-index1", tolerance=1e-10, output_step=0.001)
    q = np.array([r[1]["bodies/body/q"][0] for r in rec])
    peaks = [q[i] for i in range(1, len(q) - 1) if q[i] > q[i - 1] and q[i] >= q[i + 1]]
    ratio = peaks[1] / peaks[0]
    # logarithmic decrement; peak sampling at 1 ms over a 0.1 s period: ~1e-3 relative
    assert ratio == pytest.approx(np.exp(-2 * np.pi * zeta / np.sqrt(1 - zeta ** 2)), rel=3e-3)


def test_mode_subset_and_bad_input():
    sid = lumped_beam_sid(n_elements=6, n_modes=4)
    b = ModalBody("b", sid, modes=[1, 3])
    f = np.sqrt(np.diag(b.Ke)) / (2 * np.pi)
    np.testing.assert_allclose(f, sid.eigenfrequencies()[[0, 2]], rtol=1e-10)
    with pytest.raises(FlexsimError, match="modes must be 1..4"):
        ModalBody("b", sid, modes=[0, 5])
    with pytest.raises(FlexsimError, match="damping needs 4"):
        ModalBody("b", sid, damping=[0.1])


def _cantilever(**kw):
    return lumped_beam_sid(length=1.0, n_elements=10, width=0.02, height=0.02, **kw)


def test_cantilever_static_gravity():
    """Static deflection = the SID's own solution Ke q = Ct g, and near Euler-Bernoulli."""
    n = 30
    sid = _cantilever(n_modes=n)
    g = np.array([0, -9.81, 0])
    s = fixed_modal(sid, gravity=g)
    st, rec = run(s, t_end=0.01, integrator="gen-alpha", start="static", output_step=0.01)
    assert st.status == "ok", st.message
    q = rec[0][1]["bodies/body/q"]
    q_ref = np.linalg.solve(sid.Ke.m0, sid.Ct.m0 @ g)
    np.testing.assert_allclose(q, q_ref, rtol=1e-8, atol=1e-12)
    tip = sid.node("tip").phi.m0 @ q
    EI = 2.1e11 * 0.02 ** 4 / 12
    w_eb = 7850 * 4e-4 * 9.81 / (8 * EI)  # uniform load q L^4 / 8 EI
    # 10 lumped elements, all modes kept: discretization error of the lumping ~2 %.
    assert -tip[1] == pytest.approx(w_eb, rel=0.03)


@pytest.mark.parametrize("second_order", [True, False])
def test_geometric_stiffening_buckling_amplification(second_order):
    """A compressive tip force P amplifies the bending under a small side force by
    1/(1 - P/P_cr) (Euler P_cr = pi^2 EI/(4 L^2)); dropping the second-order terms loses it."""
    sid = _cantilever(n_modes=6)
    EI = 2.1e11 * 0.02 ** 4 / 12
    Pcr = np.pi ** 2 * EI / 4.0
    P, F = 0.5 * Pcr, 1.0
    s = fixed_modal(sid, second_order=second_order)
    s.add_force(Load("axial", "force", "body", "tip", [-1, 0, 0], Constant(P)))
    s.add_force(Load("side", "force", "body", "tip", [0, 1, 0], Constant(F)))
    st, rec = run(s, t_end=0.01, start="static", output_step=0.01)
    assert st.status == "ok", st.message
    tip = sid.node("tip").phi.m0 @ rec[0][1]["bodies/body/q"]
    linear = F / (3 * EI)
    amp = 1.0 / (1.0 - P / Pcr) if second_order else 1.0
    # lumped chain (10 elements): P_cr and the flexibility within ~2 % -> amplification 4 %
    assert tip[1] == pytest.approx(linear * amp, rel=0.05)


def _spin(scale):
    sid = lumped_beam_sid(n_elements=6, n_modes=4, E=2e9, hub_inertia=[0.01] * 3)
    sid = dataclasses.replace(sid, Oe=Taylor(sid.Oe.m0, sid.nq, name="Oe"))
    s = System()
    body = s.add_body(ModalBody("bar", sid, qd0=scale * np.array([0.3, 0.1, -0.2, 0.1])))
    u_init = s.initial_velocity()
    u_init[0:6] = [0.1, 0, 0, 0.5, 2.0, 3.0]
    s.initial_velocity = lambda: u_init.copy()
    st, rec = run(s, t_end=0.5, integrator="rk45-index1", tolerance=1e-10, output_step=0.01)
    assert st.status == "ok", st.message
    E, P, H = [], [], []
    for _, r in rec:
        R, x, v = r["bodies/bar/rotation"], r["bodies/bar/position"], r["bodies/bar/velocity"]
        w = R.T @ r["bodies/bar/angular_velocity"]
        q, qd = r["bodies/bar/q"], r["bodies/bar/qd"]
        u = np.concatenate([v, w, qd])
        M, _ = body.equations_numpy(R, w, q, qd, np.zeros(3))
        E.append(0.5 * u @ M @ u + 0.5 * q @ body.Ke @ q)
        Ct = body.Ct0 + (body.Ct1 @ q).reshape(-1, 3)
        md = body.md0 + body.md1 @ q + 0.5 * q @ (body.Ct1 @ q).reshape(-1, 3)
        J = body.J0 + (body.J1 @ q).reshape(3, 3)
        Cr = body.Cr0 + (body.Cr1 @ q).reshape(-1, 3)
        p = body.mass * v + R @ (np.cross(w, md) + Ct.T @ qd)
        ho = np.cross(md, R.T @ v) + J @ w + Cr.T @ qd
        P.append(p)
        H.append(np.cross(x, p) + R @ ho)
    flex = np.ptp(np.array([r["bodies/bar/q"] for _, r in rec]), axis=0).max()
    return np.array(E), np.array(P), np.array(H), flex


def test_free_spinning_flexible_body_conserves_energy_and_momentum():
    """No gravity, no joints. With the SID's Oe.m1 taken out (its rotational counterpart,
    a quadratic J, is not in a SID) the equations are Lagrangian: energy and linear momentum
    are conserved to the tolerance. Angular momentum is conserved up to the SID's
    truncation: the rotation equation lacks the term of int u x (2 w x u') dm that is
    bilinear in (q, q') (Gr carries no first-order part).

    That drift is not a pure power of the modal velocity amplitude a (qd0 = a v): the spin
    alone deflects the bar (a centrifugal part q_s of q that does not scale with a), so the
    missing term q q' has parts in a^0, a^1 (q_s with the excited part), a^2, a^3 ... and a
    ratio of two drifts is a power law only in a range not known beforehand (the former
    check dH(1) / dH(0.1) = 100 +- 20 measured 126: the a^1 and a^3 parts). The part of
    the drift even in a, minus the unexcited drift,
    ``S(a) = max_t |(dH(a) + dH(-a)) / 2 - dH(0)|``, is ``a^2 A2 (1 + O(a^2))`` exactly,
    so S(a) / S(a/2) -> 4 with an O(a^2) error.
    """
    E, P, H, flex = _spin(1.0)
    assert flex > 1e-2  # it really flexes
    # tolerance 1e-10 on ~100 steps: ~1e-9 relative (energy: measured 2e-11)
    assert np.ptp(E) / E[0] < 1e-8
    assert np.ptp(P, axis=0).max() < 1e-8
    assert np.ptp(H, axis=0).max() < 1e-2 * np.linalg.norm(H[0])  # truncation only (measured 2e-3)
    drift = {}
    for a in (0.0, 0.1, -0.1, 0.2, -0.2):
        E2, P2, H2, _ = _spin(a)
        assert np.ptp(E2) / E2[0] < 1e-8 and np.ptp(P2, axis=0).max() < 1e-8
        drift[a] = H2 - H2[0]

    def even(a):
        return np.abs(0.5 * (drift[a] + drift[-a]) - drift[0.0]).max()

    # The O(a^2) relative correction of the ratio is ~0.02 a^2 (measured ratios 4.001,
    # 4.004, 4.016, 4.061 at a = 0.1, 0.2, 0.4, 0.8): 1e-3 at a = 0.2; the integration
    # error (tolerance 1e-10, |H| ~ 4) is ~1e-5 of S(0.1) = 6.5e-5. 5 % covers both many
    # times over and still tells a^2 from a drift linear (ratio 2) or cubic (8) in a.
    assert even(0.2) / even(0.1) == pytest.approx(4.0, rel=0.05)  # second order in the amplitude
