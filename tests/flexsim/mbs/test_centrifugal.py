"""Centrifugal stiffening of a rotating cantilever (Oe.m1), the helicopter-blade effect."""

from __future__ import annotations

import numpy as np
import pytest
from mech_helpers import run

from flexsim.functions import ConstantSpeed
from flexsim.mbs import Joint, ModalBody, System
from lumped import lumped_beam_sid


def _frequency(t, x):
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return 1.0 / np.mean(np.diff(tc))


@pytest.mark.parametrize("second_order", [True, False])
def test_flap_frequency_southwell(second_order):
    """Flap (out-of-plane) bending of a blade spinning at Omega about the hub axis:
    omega^2 = omega0^2 + K Omega^2 with Southwell's K = 1.193 for the first mode of a
    uniform cantilever (no hub offset); without the second-order terms omega = omega0."""
    sid = lumped_beam_sid(length=1.0, n_elements=12, width=0.02, height=0.01, n_modes=1)
    f0 = sid.eigenfrequencies()[0]
    assert abs(sid.nodes[-1].phi.m0[2, 0]) > 0.1  # mode 1 bends along z (flap)
    Omega = 2 * np.pi * f0  # spin as fast as the mode: a 48 % frequency rise
    s = System()
    s.add_body(ModalBody("blade", sid, second_order=second_order, q0=[1e-3]))
    s.add_joint(Joint("hub", "revolute", "world", "origin", "blade", "origin", axis=[0, 0, 1],
                      drive=ConstantSpeed(Omega)))
    st, rec = run(s, t_end=0.4, integrator="gen-alpha", tolerance=1e-8, output_step=5e-4)
    assert st.status == "ok", st.message
    t = np.array([r[0] for r in rec])
    q = np.array([r[1]["bodies/blade/q"][0] for r in rec])
    f = _frequency(t, q)
    expected = f0 * np.sqrt(1 + 1.193) if second_order else f0
    # 12 lumped elements and one mode (a Rayleigh-Ritz estimate of K): K within ~2 %,
    # the frequency within 1 %; crossings at 0.5 ms over ~10 periods: 1e-3.
    assert f == pytest.approx(expected, rel=0.01)
