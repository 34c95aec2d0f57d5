"""The ``modes = "auto"`` rule: excitation frequencies, band and mode choice."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import pytest

from flexsim.errors import FlexsimError
from flexsim.functions import ConstantSpeed, Harmonic, Ramp, SmoothStart
from flexsim.bands import SAFETY_FACTOR, auto_mode_band, excitation_frequencies, select_modes_in_band


def scene(joints=(), forces=(), t_end=10.0):
    return NS(joints={j.name: j for j in joints}, forces={f.name: f for f in forces},
              simulation=NS(t_end=t_end))


def test_harmonic_force_sets_the_band():
    # a 5 Hz harmonic torque (offset 2) beside a 1 rev/s drive: the RMS frequency of a sine is its own
    m = scene([NS(name="crank", type="revolute", drive=ConstantSpeed(2 * math.pi))],
              [NS(name="shake", type="torque", function=Harmonic(1.0, 5.0, 0.3, 2.0))])
    freqs = dict((what.split(":")[0], f) for f, what in excitation_frequencies(m))
    assert freqs["joint crank"] == pytest.approx(1.0, rel=1e-12)
    # sampled over 10 s with 4001 points: the mean of sin^2 is 1/2 to within 1e-3
    assert freqs["torque shake"] == pytest.approx(5.0, rel=2e-3)
    f_max, why = auto_mode_band(m)
    assert f_max == pytest.approx(SAFETY_FACTOR * 5.0, rel=2e-3) and "torque shake" in why and "safety factor 3" in why


def test_drive_speed_and_slow_loads():
    # smooth start to 40 rad/s; a ramp is slow (RMS frequency sqrt(3)/(pi T) for T = 10 s)
    m = scene([NS(name="rotor", type="revolute", drive=SmoothStart(40.0, 5.0))],
              [NS(name="push", type="force", function=Ramp(1660.0))])
    f = dict((what.split(":")[0], f) for f, what in excitation_frequencies(m))
    assert f["joint rotor"] == pytest.approx(40.0 / (2 * math.pi), rel=1e-9)
    assert f["force push"] == pytest.approx(math.sqrt(3) / (math.pi * 10.0), rel=1e-2)
    assert auto_mode_band(m, safety=2.0)[0] == pytest.approx(2.0 * 40.0 / (2 * math.pi), rel=1e-9)


def test_no_excitation_uses_the_run_length():
    f_max, why = auto_mode_band(scene(t_end=4.0))
    assert f_max == pytest.approx(SAFETY_FACTOR / 4.0) and "run length 4 s" in why
    with pytest.raises(FlexsimError, match="safety factor must be >= 1"):
        auto_mode_band(scene(), safety=0.5)


def test_select_modes_in_band():
    nums, why = select_modes_in_band([7.9, 78.0, 26.0, 252.0, 53.0], 60.0)
    assert nums == [1, 3, 5] and "left out [2, 4]" in why
    nums, why = select_modes_in_band([100.0, 300.0], 10.0)
    assert nums == [1] and "1 above it kept as the minimum of 1" in why
    assert select_modes_in_band([100.0, 300.0], 10.0, min_modes=0)[0] == []
