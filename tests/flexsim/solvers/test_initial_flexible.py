"""Consistent start of closed loops with flexible bodies: joints without ``initial`` impose
nothing, elastic coordinates keep their guesses, and rows that lock modes are reported."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from mech_helpers import slider_crank

from flexsim.simulate import initial_state


def _slider_crank(n_modes: int, position=None, slider_guess=1.23):
    """The undriven flexible slider crank (mech_helpers.slider_crank), slider 3 cm off."""
    return slider_crank(n_modes, position=position, slider_guess=slider_guess)


def test_closed_loop_without_initial_starts_undeformed():
    # The slider guess is 3 cm off the loop (x = 1.2 for the crank at 0): the assembly has
    # to move rigid coordinates; an unweighted minimum-norm step would spread part of the
    # correction over the modal coordinate (bending the rod), the weighted one does not.
    s = _slider_crank(n_modes=1)
    c, u, dropped = initial_state(s)
    assert c.q.shape == (1,)
    # 1e-9 is Newton-tolerance level; the unweighted minimum-norm assembly gives q = -1.6e-5
    # here (measured), i.e. a bent rod
    assert abs(c.q[0]) < 1e-9
    assert float(np.abs(s.constraints(0.0, c)[0]).max()) < 1e-9
    # the crank kept its guessed angle 0 (nothing prescribed it), the slider moved to x = 1.2
    np.testing.assert_allclose(c.x[2], [1.2, 0.0, 0.0], atol=1e-9)
    assert abs(c.R[0][1, 0]) < 1e-9
    assert len(dropped) == 3  # the planar loop's out-of-plane rows


def test_given_initial_angle_is_still_honored_without_bending():
    s = _slider_crank(n_modes=1, position=0.5)
    c, _, _ = initial_state(s)
    angle = np.arctan2(c.R[0][1, 0], c.R[0][0, 0])
    assert angle == pytest.approx(0.5, abs=1e-9)
    assert abs(c.q[0]) < 1e-9
    # closed form of the rigid slider crank: x = r cos a + sqrt(l^2 - r^2 sin^2 a); the
    # undeformed rod has l = 1 exactly
    r, length = 0.2, 1.0
    x = r * np.cos(0.5) + np.sqrt(length ** 2 - (r * np.sin(0.5)) ** 2)
    assert c.x[2][0] == pytest.approx(x, abs=1e-9)


def test_planar_loop_with_out_of_plane_modes_warns(caplog):
    s = _slider_crank(n_modes=2)
    with caplog.at_level(logging.WARNING, logger="flexsim.simulate"):
        initial_state(s)
    msg = " ".join(r.getMessage() for r in caplog.records if r.levelno == logging.WARNING)
    assert "independent only through the elastic coordinates" in msg
    assert "pin2" in msg and "spherical or universal" in msg


def test_in_plane_modes_do_not_warn(caplog):
    s = _slider_crank(n_modes=1)
    with caplog.at_level(logging.WARNING, logger="flexsim.simulate"):
        initial_state(s)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]



def test_assembly_is_polished_to_round_off():
    # Issue 15: the assembly stopped at its 1e-10 tolerance and left 2.1e-13 m in the
    # engine's loop (measured); the first integrator step then closed that gap as if it
    # were motion (an acceleration of residual / h^2), so gen-alpha's error estimate at
    # t = 0 did not fall with h and the run failed with a step-size underflow. After the
    # polish the residual is round-off of the positions: 1e-15 m is ~4 ulp of the 0.3 m
    # loop (5.6e-17 m per ulp), two orders below the old stop (1e-18 m is measured).
    from pathlib import Path

    from flexsim.build import build_system
    from flexsim.model import load_model

    model = Path(__file__).resolve().parents[3] / "examples" / "engine" / "model.toml"
    s = build_system(load_model(model))
    c, _, _ = initial_state(s)
    assert float(np.abs(s.constraints(0.0, c, full=True)[0]).max()) < 1e-15
