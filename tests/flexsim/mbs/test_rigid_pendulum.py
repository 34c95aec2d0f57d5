"""Rigid pendulums: small-angle period, energy conservation, reactions."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import G, pendulum_energy, point_pendulum, rod_pendulum, run

from flexsim.mbs import Joint, RigidBody, System


def _period(t, x):
    """Mean period from the upward zero crossings of x(t) (linear interpolation)."""
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return np.mean(np.diff(tc))


@pytest.mark.parametrize("integrator", ["gen-alpha", "rk45-index1"])
def test_small_angle_period(integrator):
    s, T0 = rod_pendulum(angle0=0.01)
    st, rec = run(s, t_end=3.2, integrator=integrator, tolerance=1e-9, step=1e-3, output_step=0.01)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    th = np.array([r[1]["joints/pivot/position"][0] for r in rec]) + np.pi / 2
    # Reference: 2 pi sqrt(I_o/(m g d)); the finite amplitude lengthens it by theta0^2/16
    # = 6e-6; at a zero crossing the curvature vanishes, so linear interpolation over
    # 0.01 s errs by O(h^3 theta0 omega^3) ~ 1e-7 s: 1e-4 relative leaves margin.
    assert _period(t, th) == pytest.approx(T0, rel=1e-4)


@pytest.mark.parametrize("integrator,tol,bound", [
    # rho_inf = 1 (no numerical damping): energy error is the integration error;
    # measured 1.7e-6 J at tol 1e-8, so 2e-5 J leaves margin (E ~ 9.8 J, 2e-6 relative).
    ("gen-alpha", 1e-8, 2e-5),
    ("rk45-index1", 1e-8, 1e-7),
    ("radau-index1", 1e-8, 1e-6),
])
def test_point_pendulum_energy(integrator, tol, bound):
    s = point_pendulum(angle0=-1.0)
    st, rec = run(s, t_end=2.0, integrator=integrator, tolerance=tol, step=1e-3, output_step=0.01,
                  options={"rho_inf": 1.0})
    assert st.status == "ok", st.message
    E = pendulum_energy([r for _, r in rec])
    assert np.ptp(E) < bound


def test_double_pendulum_energy():
    """Two rods in a chain, released from horizontal (chaotic): total energy conserved."""
    s = System(gravity=[0, -G, 0])
    for name in ("a", "b"):
        s.add_body(RigidBody(name, 1.0, [1e-3, 1.0 / 12, 1.0 / 12], com=[0.5, 0, 0],
                             position=[0.0 if name == "a" else 1.0, 0, 0],
                             frames={"tip": [1.0, 0, 0]}))
    s.add_joint(Joint("j1", "revolute", "world", "origin", "a", "origin", axis=[0, 0, 1]))
    s.add_joint(Joint("j2", "revolute", "a", "tip", "b", "origin", axis=[0, 0, 1]))
    st, rec = run(s, t_end=1.5, integrator="rk45-index1", tolerance=1e-9, output_step=0.01)
    assert st.status == "ok", st.message

    def energy(r):
        E = 0.0
        for name in ("a", "b"):
            R = r[f"bodies/{name}/rotation"]
            x = r[f"bodies/{name}/position"]
            v = r[f"bodies/{name}/velocity"]
            w = r[f"bodies/{name}/angular_velocity"]
            com = x + R @ np.array([0.5, 0, 0])
            vc = v + np.cross(w, R @ np.array([0.5, 0, 0]))
            Jw = R @ np.diag([1e-3, 1 / 12, 1 / 12]) @ R.T
            E += 0.5 * vc @ vc + 0.5 * w @ Jw @ w + G * com[1]
        return E

    E = np.array([energy(r) for _, r in rec])
    # Speeds reach ~8 m/s (E ~ 15 J scale); tolerance 1e-9 gives ~1e-8 J drift: bound 1e-6 J.
    assert np.ptp(E) < 1e-6
    assert max(abs(r["joints/j2/velocity"][0]) for _, r in rec) > 1.0  # it really moved


def test_hanging_reaction_and_rest():
    """A rod hanging straight down stays there; the pivot carries m g (in frame-1 axes)."""
    s, _ = rod_pendulum(mass=2.0, angle0=0.0)
    st, rec = run(s, t_end=0.2, integrator="gen-alpha-fixed", step=1e-2, output_step=0.1)
    assert st.status == "ok"
    r = rec[-1][1]
    assert r["joints/pivot/position"][0] == pytest.approx(-np.pi / 2, abs=1e-12)
    np.testing.assert_allclose(r["joints/pivot/reaction"][:3], [0, 2.0 * G, 0], atol=1e-9)
