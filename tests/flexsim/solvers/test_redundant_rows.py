"""Redundant constraint rows (issue 13 item 4): a left-out row that carries a drive or an
``initial`` value, or that the state at t = 0 violates, is an error naming the joints; other
left-out rows are a WARNING naming joints and rows, except a planar loop's out-of-plane rows
(expected with spatial joints), which are logged at INFO."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from mech_helpers import G, run, slider_crank

from flexsim.errors import SimulationError
from flexsim.functions import Constant, ConstantSpeed, Ramp
from flexsim.mbs import Joint, RigidBody, System
from flexsim.simulate import initial_state

X, Z = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
MASS = 2.0


def _welded_block(slide_first: bool = False, drive=None, initial=None) -> System:
    """A block welded to the world and on a prismatic joint along x (the issue's scene)."""
    s = System(gravity=[0.0, 0.0, -G])
    s.add_body(RigidBody("block", MASS, [1e-3, 1e-3, 1e-3]))
    weld = Joint("weld", "fixed", "world", "origin", "block", "origin")
    slide = Joint("slide", "prismatic", "world", "origin", "block", "origin", axis=X,
                  drive=drive, velocity=initial)
    for j in ((slide, weld) if slide_first else (weld, slide)):
        s.add_joint(j)
    return s


def _records(caplog, level):
    return [r.getMessage() for r in caplog.records
            if r.levelno == level and "redundant constraint rows" in r.getMessage()]


def test_dropped_drive_row_is_an_error_naming_both_joints():
    """The issue's repro: weld first, so all six rows of the driven slide were left out and
    the drive (1 m/s) was silently ignored."""
    s = _welded_block(drive=ConstantSpeed(1.0))
    with pytest.raises(SimulationError, match=r"at t = 0 s: joint 'slide': its drive row slide\[5\] "
                                              r"repeats the rows of joint\(s\) weld"):
        initial_state(s)


@pytest.mark.parametrize("drive", [ConstantSpeed(1.0), Ramp(1.0, t0=0.2)], ids=["speed", "ramp"])
def test_row_repeating_a_drive_is_an_error(drive):
    """Slide first: its drive row is kept and the weld's x row left out. A ramp starting at
    0.2 s is consistent with the weld at t = 0 on every level, but not afterwards: the error
    comes from the dependence on the drive, not from the residual."""
    s = _welded_block(slide_first=True, drive=drive)
    with pytest.raises(SimulationError, match=r"joint 'weld': row weld\[0\] repeats the drive of "
                                              r"joint 'slide'"):
        initial_state(s)


def test_run_fails_at_t0_without_steps():
    st, rec = run(_welded_block(drive=ConstantSpeed(1.0)), t_end=0.1, integrator="gen-alpha",
                  tolerance=1e-6, step=1e-3, output_step=0.01)
    assert st.status == "failed" and st.t_reached == 0.0 and st.steps == 0
    assert "joint 'slide'" in st.message and "weld" in st.message
    assert rec == []  # nothing recorded from a contradictory model


def test_unmet_initial_velocity_of_a_redundant_joint_is_an_error():
    """All slide rows are redundant with the weld, so its initial rate 1 m/s cannot hold."""
    s = _welded_block(initial=[1.0])
    with pytest.raises(SimulationError, match=r"joint 'slide': the other joints do not allow its "
                                              r"initial velocity 1 m/s \(displacement\), they give 0 m/s"):
        initial_state(s)


@pytest.mark.parametrize("slide_first, drive, rows", [
    (False, None, "slide[0], slide[1], slide[2], slide[3], slide[4]"),
    (True, Constant(0.0), "weld[0], weld[1], weld[2], weld[3], weld[4], weld[5]"),
], ids=["weld-then-slide", "locked-drive-then-weld"])
def test_consistent_redundancy_is_a_warning_and_the_run_is_right(caplog, slide_first, drive, rows):
    """Consistent repeats (an undriven slide on a welded block, a drive locked at the weld's
    value) are legal: WARNING (shown without -v) naming joints and rows; the block stays put
    and the kept rows carry its weight (static equilibrium: vertical reaction m g)."""
    s = _welded_block(slide_first=slide_first, drive=drive)
    with caplog.at_level(logging.INFO, logger="flexsim"):
        st, rec = run(s, t_end=0.2, integrator="gen-alpha", tolerance=1e-8, step=1e-3,
                      output_step=0.05)
    assert st.status == "ok", st.message
    (msg,) = _records(caplog, logging.WARNING)
    assert rows in msg and ("joints weld, slide" in msg or "joints slide, weld" in msg)
    assert ", ".join(st.dropped_constraints) == rows
    for _, r in rec:
        # constraint residual only (tolerance 1e-8 scaled): far below 1e-9 m
        assert np.abs(r["bodies/block/position"]).max() < 1e-9
    # the kept joint holds the block against gravity: sum of the vertical reactions = m g
    # (world-fixed frames: frame-1 axes are world axes); 1e-6 relative covers the Newton
    # tolerance of the multipliers
    fz = sum(rec[-1][1][f"joints/{j}/reaction"][2] for j in ("weld", "slide"))
    assert fz == pytest.approx(MASS * G, rel=1e-6)


def _slider_crank(modes: int) -> System:
    """The driven slider crank; with ``modes = 1`` the conrod is flexible with its in-plane
    mode only."""
    return slider_crank(modes, drive=ConstantSpeed(2.0))


@pytest.mark.parametrize("modes", [0, 1], ids=["rigid", "in-plane-mode"])
def test_planar_loop_redundancy_is_info_not_warning(caplog, modes):
    """The shipped slider crank's case: the three out-of-plane rows of the last pin are
    left out at INFO (expected), with no WARNING, and the drive still acts."""
    with caplog.at_level(logging.INFO, logger="flexsim"):
        _, u, dropped = initial_state(_slider_crank(modes))
    assert dropped == ("pin2[2]", "pin2[3]", "pin2[4]")
    assert not _records(caplog, logging.WARNING)
    (msg,) = _records(caplog, logging.INFO)
    assert "out-of-plane rows of a planar loop, normal [0, 0, 1]" in msg
    assert u[5] == pytest.approx(2.0, rel=1e-9)  # crank rate = drive speed (body z = world z)


def test_singular_start_with_motion_is_an_error():
    """A rod hinged at the origin whose tip is pinned to a slider on the line y = L, started
    at 90 deg (the tip touches the line) with 1 rad/s: the rows are dependent only at this
    instant (the tip would leave the line at once), so the left-out in-plane row is violated
    on acceleration level: -L w^2 = -1 m/s^2 against 0."""
    L = 1.0
    s = System(gravity=[0.0, 0.0, 0.0])
    s.add_world_frame("line", position=[0.0, L, 0.0])
    s.add_body(RigidBody("rod", 1.0, [1e-4, 0.08, 0.08], com=[0.5, 0, 0],
                         rotation=[[0, -1, 0], [1, 0, 0], [0, 0, 1]], frames={"tip": [L, 0, 0]}))
    s.add_body(RigidBody("slider", 0.5, [1e-3, 1e-3, 1e-3], position=[0.0, L, 0.0]))
    s.add_joint(Joint("hinge", "revolute", "world", "origin", "rod", "origin", axis=Z,
                      position=[np.pi / 2], velocity=[1.0]))
    s.add_joint(Joint("guide", "prismatic", "world", "line", "slider", "origin", axis=X))
    s.add_joint(Joint("pin", "revolute", "rod", "tip", "slider", "origin", axis=Z))
    with pytest.raises(SimulationError, match=r"violated on acceleration level .*singular position"):
        initial_state(s)


def test_contradicting_positions_name_the_joints():
    """A weld at the origin and a slide whose guide runs 0.1 m beside it: no position meets
    both, and the failure names the violated rows' joints (was: a bare residual)."""
    s = System(gravity=[0.0, 0.0, -G])
    s.add_world_frame("beside", position=[0.0, 0.1, 0.0])
    s.add_body(RigidBody("block", MASS, [1e-3, 1e-3, 1e-3]))
    s.add_joint(Joint("weld", "fixed", "world", "origin", "block", "origin"))
    s.add_joint(Joint("slide", "prismatic", "world", "beside", "block", "origin", axis=X))
    with pytest.raises(SimulationError, match=r"could not be satisfied at t0 .*violated rows "
                                              r".*of joint\(s\) (weld, slide|slide, weld)\)"):
        initial_state(s)
