"""Cross-validation 4: a real FEMBS file (five_node_model.sid_fem) as a pendulum in flexsim.

The body (778 kg, centre of mass 3.10 m from node 2519, two free-free elastic modes at 49.6 and
63.5 Hz) (body `bar` in the scene) hangs from a revolute joint about the world y axis at its node 2519, gravity along -z,
released 0.05 rad from the vertical. The energy is evaluated from the SID terms themselves, not
from flexsim's code (``xv_helpers.energies``).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from xv_helpers import GRAVITY, energies, model_text, revolute, run

SID_FILE = Path(__file__).resolve().parents[2].parent / "shared" / "sid_examples" / "five_node_model.sid_fem"
THETA0 = 0.05  # rad from the hanging position
pytestmark = pytest.mark.skipif(not SID_FILE.exists(), reason=f"FEMBS example file not found: {SID_FILE}")


def scene(damping: str, tolerance: float = 1e-7, t_end: float = 4.5) -> str:
    hang = math.pi / 2  # joint angle at which the body x axis points down (-z)
    body = f"{damping}\nrotation = {{ axis = [0.0, 1.0, 0.0], angle = {hang!r} }}"
    joint = revolute("2519", extra=f"initial = {{ position = {hang + THETA0!r} }}")
    return model_text(SID_FILE.name, joint, t_end=t_end, tolerance=tolerance, output_step=0.005,
                      body_extra=body)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    from fembs_py.sid.io import read_sid

    d = tmp_path_factory.mktemp("xv_fembs_file")
    shutil.copy(SID_FILE, d / SID_FILE.name)
    sid = read_sid(d / SID_FILE.name)
    res = run(d, scene("damping = 0.0"), "undamped")
    return d, sid, res


def _drift(res, sid):
    e = energies(res, sid)
    total = e.sum(axis=1)
    swing = e[:, 0].max()  # kinetic energy at the bottom = the energy that moves
    return np.abs(total - total[0]).max() / swing, e[:, 2].max() / swing, swing


def test_energy_is_conserved_without_damping(setup):
    d, sid, res = setup
    drift, elastic, swing = _drift(res, sid)
    print(f"FEMBS pendulum: swing energy {swing:.4f} J, max |E - E0| / swing {drift:.2e}, "
          f"max elastic energy / swing {elastic:.2e}, steps {res.stats.steps}")
    # gen-alpha dissipates a little (numerical damping of the 50-60 Hz modes, which hold 3e-3 of
    # the swing energy). Measured 5.9e-5 at tolerance 1e-7 and 2.3e-5 at 1e-8 since issue 15's
    # error weights (2e-6 before, with atol = 1e-7 for every coordinate; the weights now follow
    # each coordinate's scale, so the steps differ). Bound: 1e-4, 1/30 of the elastic energy ...
    assert drift < 1e-4
    # ... and the loss falls as the tolerance tightens (energy is conserved in the limit):
    # 2.5 x less per decade measured, 1.5 x required
    tight, _, _ = _drift(run(d, scene("damping = 0.0", tolerance=1e-8), "undamped_tight"), sid)
    assert tight < drift / 1.5
    # the elastic energy is really in play: leaving it out would break the balance 30 times over
    assert elastic > 30 * drift


def test_small_angle_period_is_the_compound_pendulum(setup):
    _, sid, res = setup
    a = res.joint("j").position[:, 0] - math.pi / 2
    t = res.time
    i = np.nonzero(np.sign(a[1:]) != np.sign(a[:-1]))[0]
    crossings = t[i] + (t[i + 1] - t[i]) * a[i] / (a[i] - a[i + 1])
    period = 2 * np.mean(np.diff(crossings))
    # compound pendulum from the SID's rigid data: J about the pivot axis (node 2519 is at the
    # frame origin), mass and centre of mass; finite-amplitude factor 1 + theta0^2 / 16
    pivot = sid.node("2519").position
    assert np.allclose(pivot, 0.0)
    d = sid.center_of_mass[0]
    t0 = 2 * math.pi * math.sqrt(sid.inertia()[1, 1] / (sid.mass * GRAVITY * d)) * (1 + THETA0**2 / 16)
    f1 = sid.eigenfrequencies()[0]
    estimate = (1 / period / f1) ** 2  # the elastic modes shift the period by ~(f_pendulum / f1)^2
    print(f"period {period:.6f} s, compound pendulum {t0:.6f} s, relative {period / t0 - 1:+.2e} "
          f"(elastic estimate (f/f1)^2 = {estimate:.1e}); {len(crossings)} crossings")
    assert len(crossings) >= 2
    # 1e-4: the elastic shift is ~1e-5 (measured -5e-6), the interpolated zero crossings of 5 ms
    # samples and the integrator (tolerance 1e-7) ~1e-6
    assert period == pytest.approx(t0, rel=1e-4)


def test_file_damping_dissipates_what_de_says(setup):
    """With the file's De: the energy lost equals the integral of q'^T De q' (power balance)."""
    d, sid, undamped = setup
    res = run(d, scene("", tolerance=1e-7, t_end=1.5), "damped")
    e = energies(res, sid).sum(axis=1)
    qd = res.body("bar").qd
    power = np.einsum("ti,ij,tj->t", qd, sid.De.m0, qd)
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.time))])
    lost = e[0] - e
    print(f"damped: energy lost {lost[-1]:.5e} J, integral of q'De q' {dissipated[-1]:.5e} J")
    assert lost[-1] > 0
    # 5 %: trapezoidal integration of the power sampled every 5 ms against 50-60 Hz modal
    # velocities (about 3 samples per period: coarse) plus the integrator's own dissipation
    assert lost[-1] == pytest.approx(dissipated[-1], rel=5e-2)
