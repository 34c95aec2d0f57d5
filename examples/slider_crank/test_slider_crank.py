"""Slider crank scene (paper sec. 6.1): rigid kinematics in closed form, flexible run vs reference."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import flexsim
import slider_crank_analysis as sca

log = logging.getLogger(__name__)

MU, M_SLIDER, G = 0.1, 0.5, 9.81   # friction coefficient, slider mass [kg], gravity [m/s^2] of model.toml


def test_beam_frequencies_are_the_papers():
    # conrod 1 Hz, crank 3.9 Hz (paper sec. 6.1); the section widths carry 5 significant digits
    m = flexsim.load(sca.MODEL)
    assert m.bodies["crank"].sid.eigenfrequencies()[0] == pytest.approx(3.9, rel=1e-3)
    assert m.bodies["conrod"].sid.eigenfrequencies()[0] == pytest.approx(1.0, rel=1e-3)


def test_rigid_twin_has_the_beams_mass_and_inertia():
    flex, rigid = flexsim.load(sca.MODEL).bodies, flexsim.load(sca.RIGID).bodies
    for name in ("crank", "conrod"):
        sid = flex[name].sid
        assert rigid[name].mass == pytest.approx(sid.mass, rel=1e-5)
        # J of the SID is about the body frame origin (end a); the rigid one about the centre
        length = sca.geometry()[0 if name == "crank" else 1]
        jzz_a = np.asarray(rigid[name].inertia)[2, 2] + sid.mass * (length / 2) ** 2
        assert jzz_a == pytest.approx(sid.J.m0.ravel()[2], rel=1e-4)


@pytest.fixture(scope="module")
def rigid_run(tmp_path_factory):
    run = flexsim.load(sca.RIGID).run(tmp_path_factory.mktemp("rigid") / "rigid.h5", t_end=5.0,
                                      plot=False)
    assert run.ok, run.message
    return flexsim.read_results(run.results_path)


def test_rigid_slider_follows_the_closed_form(rigid_run):
    r, l, w = sca.geometry(sca.RIGID)
    theta = rigid_run.signal("joints.drive.position")
    np.testing.assert_allclose(theta, w * rigid_run.time, atol=1e-9)   # the drive, to rounding
    x, x1, _ = sca.slider_closed_form(theta, r, l)
    # positions: the index-3 method holds the position constraints to Newton tolerance
    np.testing.assert_allclose(rigid_run.signal("joints.slide.position"), x, atol=1e-8)
    # velocities satisfy the velocity constraints only to the error tolerance (index-3
    # generalized-alpha): 1e-4 m/s against a peak speed of 1.6 m/s
    np.testing.assert_allclose(rigid_run.signal("joints.slide.velocity"), x1 * w, atol=1e-4)


def test_friction_carries_the_slider_weight_and_the_side_force(rigid_run):
    v = rigid_run.signal("joints.slide.velocity")
    F = rigid_run.signal("forces.fric.force")
    R = rigid_run.joint("slide").reaction       # on the slider, world axes [N]
    normal = np.hypot(R[:, 1], R[:, 2])
    # the guide carries the weight (z) plus the conrod's side force (y)
    assert np.abs(R[:, 2]).min() == pytest.approx(M_SLIDER * G, rel=1e-6)
    slide = np.abs(v) > 0.05                     # away from the reversals (exact law: everywhere)
    np.testing.assert_allclose(np.abs(F[slide]), MU * normal[slide], rtol=1e-4)
    assert np.all(np.sign(F[slide]) == -np.sign(v[slide]))


@pytest.fixture(scope="module")
def flexible_run(tmp_path_factory):
    run = flexsim.load(sca.MODEL).run(tmp_path_factory.mktemp("flex") / "flex.h5", plot=True)
    assert run.ok, run.message
    return run


def test_flexible_run_against_the_tight_tolerance_reference(flexible_run):
    ref = sca.load_reference()
    assert float(ref["tolerance"]) <= 1e-3 * 1e-6 * 1.0001
    dev = sca.deviation(sca.signals_of(flexible_run.results_path), ref)
    log.info("slider crank at 1e-6: CPU %.2f s, deviations %s", flexible_run.stats.cpu_time, dev)
    # The global error was measured to fall as about tol^0.5 (conrod amplitude: 1.1 % at 1e-6,
    # 0.36 % at 1e-7, 0.1 % at 1e-8 against this 1e-9 reference; crank 1.3 %; slider 1.9e-4;
    # README.md); the bounds leave a factor 3 for changes of the step-size control.
    assert dev["crank_angle"] < 1e-12
    assert dev["slider_x_rel"] < 1e-3
    assert dev["q_crank_rel"] < 0.04
    assert dev["q_conrod_rel"] < 0.03
    assert flexible_run.plot_path is not None and flexible_run.plot_path.stat().st_size > 10_000


def test_flexibility_is_visible_but_small(flexible_run, rigid_run):
    flex = flexsim.read_results(flexible_run.results_path)
    n = len(rigid_run.time)
    dx = np.abs(flex.signal("joints.slide.position")[:n] - rigid_run.signal("joints.slide.position"))
    # the crank tip deflects a few cm under the conrod force (F l^3 / 3 EI ~ 0.04 m for 3 N):
    # the slider path moves by that much, not more
    assert 1e-3 < dx.max() < 0.1
    q = flex.signal("bodies.conrod.q.1")
    assert 0.01 < np.abs(q).max() < 0.2          # conrod deflection [m] on a 2 m span: small


def test_tolerance_variant_needs_the_line(tmp_path):
    bad = tmp_path / "m.toml"
    bad.write_text(sca.MODEL.read_text().replace("tolerance = 1e-6", "# no tolerance"))
    with pytest.raises(ValueError, match="tolerance"):
        sca.with_tolerance(1e-8, bad)
