"""``modes = "auto"`` sees a ``joint_force``: its significant harmonics at its argument's speed.

The rule (flexsim/bands.py, docs/study-modes.md): a joint_force ``F(x mod P)`` excites
``K v / P`` [Hz], ``v`` the argument's speed, ``K`` the smallest harmonic number whose harmonics
``1..K`` carry ``ENERGY_FRACTION`` = 99 % of the variance of ``F`` over one period.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest
from model_helpers import write_model  # noqa: F401 (fixture)
from test_modes_auto import known_sid_file

from flexsim.errors import FlexsimError
from flexsim.functions import ConstantSpeed, Harmonic, SmoothStart
from flexsim.model import load_model
from flexsim.bands import (ENERGY_FRACTION, HARMONIC_SAMPLES, SAFETY_FACTOR, auto_mode_band,
                                   excitation_frequencies, significant_harmonics)

ENGINE = Path(__file__).resolve().parents[3] / "examples" / "engine" / "model.toml"
#: cos(3 x) as the loader's harmonic function sin(2 pi f x + phase)
COS3 = f"{{ type = \"harmonic\", amplitude = 1.0, frequency = {3 / (2 * math.pi)!r}, phase = {math.pi / 2!r} }}"


def spun_model(spin: str, period: str = f"period = {2 * math.pi!r}", function: str = COS3) -> str:
    """A hub on joint ``spin`` (``spin``: its drive or initial table) carrying the rod on ``hinge``;
    a joint_force on the hinge over the spin angle."""
    return f"""
    [simulation]
    t_end = 1.0
    [bodies.hub]
    type = "rigid"
    mass = 1.0
    inertia = [0.1, 0.1, 0.1]
    [bodies.rod]
    type = "modal"
    sid = "known.sid.h5"
    modes = "auto"
    [joints.spin]
    type = "revolute"
    body1 = "world"
    body2 = "hub"
    axis = [0, 0, 1]
    {spin}
    [joints.hinge]
    type = "revolute"
    body1 = "hub"
    body2 = "rod"
    frame2 = "n0"
    axis = [0, 0, 1]
    [forces.pulse]
    type = "joint_force"
    joint = "hinge"
    argument = "spin"
    {period}
    function = {function}
    """


def test_pure_harmonic_over_a_driven_argument_is_exact(write_model, tmp_path):
    # cos(3 x) over 2 pi at 10 rad/s: 3 x 10 / (2 pi) = 4.775 Hz, band x 3 = 14.32 Hz. Exact: the
    # 4096 samples hold exactly 3 periods, so all the variance is in harmonic 3 (to rounding)
    known_sid_file(tmp_path, [50.0, 14.2, 3.0, 14.5])
    path = write_model(spun_model('drive = { type = "constant_speed", speed = 10.0 }'))
    spec = load_model(path)
    assert spec.bodies["rod"].modes == (2, 3)
    why = spec.bodies["rod"].modes_reason
    assert "joint_force pulse: harmonic 3 of 1.592 Hz (argument spin driven up to 10 rad/s" in why
    f_max, _ = auto_mode_band(spec)
    assert f_max == pytest.approx(SAFETY_FACTOR * 3 * 10.0 / (2 * math.pi), rel=1e-12)


@dataclass(frozen=True)
class TwoHarmonics:
    """cos(2 x) + a cos(5 x) [N], x in rad."""

    a: float

    def value(self, x):
        return np.cos(2 * x) + self.a * np.cos(5 * x)

    def derivative(self, x):
        return -2 * np.sin(2 * x) - 5 * self.a * np.sin(5 * x)


def scene(function, argument, period=2 * math.pi, t_end=1.0, **force):
    fo = NS(name="gas", type="joint_force", joint="slide", argument=argument.name, function=function,
            period=period, **force)
    return NS(joints={argument.name: argument}, forces={"gas": fo}, simulation=NS(t_end=t_end))


def driven(speed_function):
    return NS(name="crank", type="revolute", drive=speed_function, position=np.zeros(1), velocity=np.zeros(1))


@pytest.mark.parametrize("a, kept", [(0.3, 5), (0.106, 5), (0.095, 2), (0.05, 2)])
def test_two_harmonics_keep_the_higher_one_only_when_significant(a, kept):
    # harmonics 1..2 carry 1 / (1 + a^2) of the variance: >= 99 % when a <= sqrt(1/99) = 0.1005
    h = significant_harmonics(TwoHarmonics(a).value(np.arange(HARMONIC_SAMPLES) * 2 * math.pi / HARMONIC_SAMPLES))
    assert h.highest == kept
    assert h.fraction == pytest.approx(1.0 if kept == 5 else 1.0 / (1.0 + a * a), rel=1e-12)
    f_max, why = auto_mode_band(scene(TwoHarmonics(a), driven(ConstantSpeed(7.0))))
    assert f_max == pytest.approx(SAFETY_FACTOR * kept * 7.0 / (2 * math.pi), rel=1e-12)
    assert f"joint_force gas: harmonic {kept} of" in why


def test_the_criterion_in_numbers():
    assert ENERGY_FRACTION == 0.99  # documented in docs/study-modes.md with its threshold sqrt(1/99)
    # a square wave's odd harmonics carry 8 / (pi^2 k^2) of its variance: harmonics up to 39 carry
    # 98.99 %, up to 41 99.04 %: K = 41 (a jump is broadband: K ~ 4 / (pi^2 (1 - fraction)))
    x = np.arange(HARMONIC_SAMPLES) * 2 * math.pi / HARMONIC_SAMPLES
    h = significant_harmonics(np.where(x < math.pi, 1.0, -1.0))
    share = 8 / math.pi ** 2 * sum(1 / k ** 2 for k in range(1, 42, 2))
    assert h.highest == 41 and h.fraction == pytest.approx(share, rel=1e-3)  # 1e-3: the sampled jump (4096 points)
    with pytest.raises(FlexsimError, match="energy fraction must be in"):
        significant_harmonics(x, fraction=1.5)


def test_the_drive_maximum_sets_the_speed():
    # a smooth start to 40 rad/s over 2 s of a 4 s run: the fundamental of a 4 pi period at 40 rad/s
    # cos(2 x) over a 4 pi period is its harmonic 4, of 40 / (4 pi) Hz
    m = scene(TwoHarmonics(0.0), driven(SmoothStart(40.0, 2.0)), 4 * math.pi, t_end=4.0)
    ((freq, what),) = [e for e in excitation_frequencies(m) if e[1].startswith("joint_force")]
    assert freq == pytest.approx(4 * 40.0 / (4 * math.pi), rel=1e-12) and "driven up to 40 rad/s" in what


def test_initial_velocity_and_stated_speeds():
    # prismatic argument starting at -0.5 m/s, period 0.1 m, one harmonic per period: 5 Hz
    slide = NS(name="cyl", type="prismatic", drive=None, position=np.zeros(1), velocity=np.array([-0.5]))
    one = Harmonic(1.0, 10.0)  # sin(2 pi 10 x): one period per 0.1 m
    f, why = auto_mode_band(scene(one, slide, period=0.1))
    assert f == pytest.approx(SAFETY_FACTOR * 5.0, rel=1e-12) and "starts at 0.5 m/s" in why
    # a stated speed above the initial one wins (the larger of the two)
    f, why = auto_mode_band(scene(one, slide, period=0.1), speeds={"cyl": 2.0})
    assert f == pytest.approx(SAFETY_FACTOR * 20.0, rel=1e-12) and "stated 2 m/s" in why
    f, _ = auto_mode_band(scene(one, slide, period=0.1, argument_speed=0.1))
    assert f == pytest.approx(SAFETY_FACTOR * 5.0, rel=1e-12)


@pytest.mark.parametrize("argument", [
    driven(ConstantSpeed(2 * math.pi)),
    NS(name="crank", type="revolute", drive=None, position=np.array([0.3]), velocity=np.array([-2 * math.pi]))])
def test_without_a_period_the_function_follows_the_argument(argument):
    # sin(2 pi 0.5 x) along x = x0 +- 2 pi t (the drive, or the initial velocity) is sin(2 pi (0.5 x 2 pi) t): pi Hz. Sampled RMS frequency
    # over 10 s (31.4 periods, not a whole number): within 2e-3, as for a time function
    m = scene(Harmonic(1.0, 0.5), argument, period=None, t_end=10.0)
    f = dict((what.split(":")[0], fr) for fr, what in excitation_frequencies(m))
    assert f["joint_force gas"] == pytest.approx(math.pi, rel=2e-3)


def test_constant_over_the_period_counts_nothing():
    m = scene(Harmonic(0.0, 1.0, offset=5.0), driven(ConstantSpeed(100.0)))
    f = dict((what.split(":")[0], fr) for fr, what in excitation_frequencies(m))
    assert f["joint_force gas"] == 0.0


def test_unknown_speed_warns_naming_the_element(write_model, tmp_path, caplog):
    known_sid_file(tmp_path, [50.0, 14.2, 3.0, 14.5])
    path = write_model(spun_model("initial = { position = 0.0, velocity = 0.0 }"))
    with caplog.at_level(logging.WARNING):
        rod = load_model(path).bodies["rod"]
    (record,) = [r for r in caplog.records if r.levelno == logging.WARNING and "joint_force" in r.getMessage()]
    msg = record.getMessage()
    assert str(path) in msg and "bodies.rod.modes" in msg and "joint_force pulse" in msg
    assert "argument joint spin is not known" in msg and "band used is 3 Hz (from run length 1 s)" in msg
    assert rod.modes == (3,)  # band 3 Hz from the run length: the 3 Hz mode
    assert "joint_force pulse not counted" in rod.modes_reason


def test_engine_gas_force_without_a_known_crank_speed(caplog):
    # the shipped engine starts from rest with an undriven crank: the gas force cannot be placed
    spec = load_model(ENGINE)
    with caplog.at_level(logging.WARNING):
        f_max, why = auto_mode_band(spec)
    assert f_max == pytest.approx(SAFETY_FACTOR / spec.simulation.t_end)
    assert "joint_force gas not counted" in why
    assert any("joint_force gas" in r.getMessage() for r in caplog.records if r.levelno == logging.WARNING)


def test_an_argument_missing_from_a_partial_scene_is_named(caplog):
    m = scene(TwoHarmonics(0.0), driven(ConstantSpeed(1.0)))
    m.joints = {}
    with caplog.at_level(logging.WARNING):
        f_max, why = auto_mode_band(m, where="here: ")
    assert f_max == pytest.approx(SAFETY_FACTOR) and "argument joint crank is not in the model" in why
    assert any(r.getMessage().startswith("here: joint_force gas not counted") for r in caplog.records)


def test_argument_speed_key_of_a_model_file_places_the_force(write_model, tmp_path):
    # an undriven argument at rest with the file key argument_speed = 10 rad/s: the same band as
    # the driven case above, 3 x 3 x 10 / (2 pi) = 14.32 Hz (exact, same reasoning)
    known_sid_file(tmp_path, [50.0, 14.2, 3.0, 14.5])
    text = spun_model("initial = { position = 0.0, velocity = 0.0 }").replace(
        'argument = "spin"', 'argument = "spin"\n    argument_speed = 10.0')
    spec = load_model(write_model(text))
    assert spec.forces["pulse"].argument_speed == 10.0
    assert spec.bodies["rod"].modes == (2, 3)
    assert "at the stated 10 rad/s" in spec.bodies["rod"].modes_reason


def test_argument_speed_must_be_positive(write_model, tmp_path):
    from flexsim.errors import ModelFileError

    known_sid_file(tmp_path, [50.0, 14.2, 3.0, 14.5])
    text = spun_model("initial = { position = 0.0, velocity = 0.0 }").replace(
        'argument = "spin"', 'argument = "spin"\n    argument_speed = -1.0')
    with pytest.raises(ModelFileError, match="argument_speed"):
        load_model(write_model(text))
