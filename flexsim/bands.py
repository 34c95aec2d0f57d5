"""The rule behind ``modes = "auto"``: a frequency band from the scene's excitation.

Excitation frequencies [Hz] of a model:

- a driven joint that turns (its coordinate an angle: revolute, screw): its largest
  rotation rate ``max |theta'| / 2 pi`` (a body turning at that rate sees gravity and unbalance forces once per turn);
- a driven joint that slides (prismatic) and every force/torque time function: its RMS
  frequency ``sqrt(mean(x''^2) / mean((x' - mean x')^2)) / 2 pi`` for a drive,
  ``sqrt(mean(F'^2) / mean((F - mean F)^2)) / 2 pi`` for a force, sampled over
  the run (exact for a harmonic; a ramp or a smooth start gives a low frequency
  of the order of 1 / its duration);
- a ``joint_force`` ``F(x mod P)`` over the coordinate ``x`` of joint ``argument``
  (e.g. a gas force over the crank angle, ``P = 4 pi``): ``K v / P`` with ``v``
  the argument's speed [rad/s or m/s] and ``K`` the highest harmonic that
  matters (:func:`significant_harmonics`: harmonics ``1..K`` of ``F`` over one
  period carry ``ENERGY_FRACTION`` = 99 % of its variance). ``v`` is the
  drive's ``max |x'|`` over the run when the argument is driven, else the larger
  of ``|initial velocity|`` and a stated speed (``speeds[argument]``, or an
  ``argument_speed`` attribute of the element). Without a ``period`` the function
  is followed along ``x(t)`` (the drive, or ``x0 + v t``) and counted like a time
  function. When ``v`` is not known (no drive, at rest, nothing stated) the
  element is left out and :func:`auto_mode_band` logs a warning naming it;
- the run itself: ``1 / t_end`` (nothing in the scene varies slower).

Band: ``f_max = SAFETY_FACTOR * max(excitation frequencies)``. With the factor 3 a
mode just outside the band is driven at most at a third of its frequency,
where its dynamic amplification ``1 / (1 - (1/3)^2) = 1.125`` is close to
static: leaving it out loses at most its quasi-static contribution, not a
resonance. Modes with frequency up to ``f_max`` are kept, and at least
``min_modes`` (default 1: a body the user made flexible stays flexible).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from flexsim.errors import FlexsimError
from flexsim.joint_types import JOINT_TYPES

log = logging.getLogger("flexsim.bands")

SAFETY_FACTOR = 3.0
#: Samples per run for the RMS frequency of a time function.
SAMPLES = 4001
#: Share of a joint_force's variance over one period that its kept harmonics carry. The
#: harmonics left out hold 1 % of the variance, i.e. 10 % of its RMS variation: in a
#: two-harmonic ``cos(m x) + a cos(n x)`` (n > m) harmonic n counts when ``a > sqrt(1/99) = 0.1005``.
ENERGY_FRACTION = 0.99
#: Samples of one period of a joint_force (resolves harmonics up to 2047).
HARMONIC_SAMPLES = 4096


@dataclass(frozen=True)
class Harmonics:
    """What :func:`significant_harmonics` found in one period of a function.

    Attributes
    ----------
    highest
        Highest harmonic ``K`` kept (1 = the fundamental); 0 when the function is
        constant over the period.
    fraction
        Share of the variance (mean square of ``F - mean F``) that harmonics ``1..K`` carry.
    """

    highest: int
    fraction: float


def _items(table: Any) -> Iterable:
    if table is None:
        return ()
    return table.values() if isinstance(table, Mapping) else table


def _rms_frequency(x: np.ndarray, dx: np.ndarray) -> float:
    """``sqrt(mean(dx^2) / mean((x - mean x)^2)) / 2 pi`` [Hz], 0 for a constant ``x``."""
    var = float(np.mean((x - x.mean()) ** 2))
    if not var > 1e-30 * max(1.0, float(np.mean(x ** 2))):
        return 0.0
    return math.sqrt(float(np.mean(dx ** 2)) / var) / (2.0 * math.pi)


def _on(t: np.ndarray, values) -> np.ndarray:
    """``values`` as a float array of ``t``'s shape (a constant function may give a scalar)."""
    return np.asarray(values, dtype=float) * np.ones_like(t)


def significant_harmonics(values: Sequence[float], fraction: float = ENERGY_FRACTION) -> Harmonics:
    """The harmonics of one period that carry ``fraction`` of a function's variance.

    Parameters
    ----------
    values
        ``F(k P / N)``, ``k = 0 .. N-1``: the function at ``N`` equally spaced points of
        one period ``P`` (the end point left out).
    fraction
        Share of the variance the kept harmonics must carry, in (0, 1].

    Returns
    -------
    Harmonics
        The smallest ``K`` whose harmonics ``1..K`` carry at least ``fraction`` of the
        variance (Parseval: harmonic ``k`` carries ``|c_k|^2 / sum_j |c_j|^2`` of it).
    """
    if not 0.0 < fraction <= 1.0:
        raise FlexsimError(f"the energy fraction must be in (0, 1], got {fraction!r}")
    v = np.asarray(values, dtype=float)
    n = v.size
    c = np.fft.rfft(v - v.mean())[1:]
    energy = np.abs(c) ** 2
    energy[: (n - 1) // 2] *= 2.0  # k and N - k; the Nyquist term (even N) has no twin
    total = float(energy.sum())
    scale = float(np.max(np.abs(v))) if n else 0.0
    if not total > (1e-12 * scale) ** 2 * n * n:
        return Harmonics(0, 1.0)
    cumulative = np.cumsum(energy) / total
    k = int(np.searchsorted(cumulative, fraction * (1.0 - 1e-12)))  # rounding of a pure harmonic
    k = min(k, len(cumulative) - 1)
    return Harmonics(k + 1, float(cumulative[k]))


def _first_unit(joint) -> str:
    """Unit of a joint's first coordinate, from its type's record (``"rad"`` without a type)."""
    return JOINT_TYPES[getattr(joint, "type", "revolute")].first_unit


def _argument_speed(fo, joint, t: np.ndarray, speeds: Mapping[str, float]) -> tuple[float | None, str]:
    """``(speed [rad/s or m/s], where it comes from)`` of a joint_force's argument; None if unknown."""
    unit = _first_unit(joint) + "/s"
    drive = getattr(joint, "drive", None)
    if drive is not None:
        v = float(np.max(np.abs(_on(t, drive.derivative(t)))))
        return v, f"argument {joint.name} driven up to {v:.4g} {unit}"
    known = []
    vel = np.asarray(getattr(joint, "velocity", ()), dtype=float).ravel()
    if vel.size and vel[0] != 0.0:
        known.append((abs(float(vel[0])), f"argument {joint.name} starts at {abs(float(vel[0])):.4g} {unit}"))
    for hint in (speeds.get(joint.name), getattr(fo, "argument_speed", None)):
        if hint is not None and float(hint) != 0.0:
            known.append((abs(float(hint)), f"argument {joint.name} at the stated {abs(float(hint)):.4g} {unit}"))
    if not known:
        return None, (f"joint_force {fo.name} not counted: the speed of its argument joint {joint.name} is not "
                      "known before the run (no drive, initial velocity 0, no stated speed)")
    return max(known, key=lambda k: k[0])


def joint_force_frequency(fo, joint, t: np.ndarray, speeds: Mapping[str, float] | None = None
                          ) -> tuple[float | None, str]:
    """``(frequency [Hz], what)`` of a ``joint_force`` (module docstring); None if its speed is unknown.

    Parameters
    ----------
    fo
        The element: ``name``, ``function`` (``value(x)``, ``derivative(x)``) and ``period``
        [rad or m, or None]; an ``argument_speed`` attribute [rad/s or m/s] counts as stated.
    joint
        Its argument joint: ``name``, ``drive`` (or None), ``position``, ``velocity``
        (first coordinate first).
    t
        Sample times of the run [s].
    speeds
        Stated argument speeds [rad/s or m/s] by joint name.
    """
    v, source = _argument_speed(fo, joint, t, speeds or {})
    if v is None:
        return None, source
    fn, period = fo.function, getattr(fo, "period", None)
    if period is None:  # not periodic: follow the function along the argument's motion
        drive = getattr(joint, "drive", None)
        if drive is not None:
            x, xd = _on(t, drive.value(t)), _on(t, drive.derivative(t))
        else:
            pos = np.asarray(getattr(joint, "position", ()), dtype=float).ravel()
            vel = np.asarray(getattr(joint, "velocity", ()), dtype=float).ravel()
            sign = -1.0 if vel.size and vel[0] < 0.0 else 1.0
            x = (float(pos[0]) if pos.size else 0.0) + sign * v * t
            xd = np.full_like(t, sign * v)
        f = _rms_frequency(_on(t, fn.value(x)), _on(t, fn.derivative(x)) * xd)
        return f, f"joint_force {fo.name}: function along the argument ({source})"
    x = np.arange(HARMONIC_SAMPLES) * (float(period) / HARMONIC_SAMPLES)
    unit = _first_unit(joint)
    h = significant_harmonics(_on(x, fn.value(x)))
    f1 = v / float(period)
    if h.highest == 0:
        return 0.0, f"joint_force {fo.name}: constant over its period"
    return h.highest * f1, (f"joint_force {fo.name}: harmonic {h.highest} of {f1:.4g} Hz ({source}, period "
                            f"{float(period):.4g} {unit}; harmonics 1-{h.highest} carry {100 * h.fraction:.4g} % of "
                            "the variance)")


def _excitations(model, t_end: float | None, speeds: Mapping[str, float] | None
                 ) -> tuple[list[tuple[float, str]], list[str]]:
    """The counted excitations and the notes on the elements left out (unknown speed)."""
    if t_end is None:
        t_end = float(model.simulation.t_end)
    t = np.linspace(0.0, t_end, SAMPLES)
    out: list[tuple[float, str]] = [(1.0 / t_end, f"run length {t_end:g} s")]
    joints = {j.name: j for j in _items(getattr(model, "joints", None))}
    for j in joints.values():
        drive = getattr(j, "drive", None)
        if drive is None:
            continue
        v = _on(t, drive.derivative(t))
        if _first_unit(j) == "rad":  # a turning drive: its rotation rate
            f = float(np.max(np.abs(v))) / (2.0 * math.pi)
            out.append((f, f"joint {j.name}: drive up to {2 * math.pi * f:.4g} rad/s"))
        else:
            a = _on(t, drive.second_derivative(t))
            out.append((_rms_frequency(v, a), f"joint {j.name}: prescribed motion"))
    left_out: list[str] = []
    for fo in _items(getattr(model, "forces", None)):
        fn = getattr(fo, "function", None)
        if fn is None:
            continue
        if getattr(fo, "type", "") == "joint_force":
            joint = joints.get(fo.argument)
            f, what = (None, f"joint_force {fo.name} not counted: its argument joint {fo.argument} is not "
                       "in the model") if joint is None else joint_force_frequency(fo, joint, t, speeds)
            if f is None:
                left_out.append(what)
            else:
                out.append((f, what))
            continue
        x, dx = _on(t, fn.value(t)), _on(t, fn.derivative(t))
        out.append((_rms_frequency(x, dx), f"{fo.type} {fo.name}: {type(fn).__name__.lower()} function"))
    return out, left_out


def excitation_frequencies(model, t_end: float | None = None, speeds: Mapping[str, float] | None = None
                           ) -> list[tuple[float, str]]:
    """``(frequency [Hz], what)`` of every excitation of ``model`` (module docstring).

    ``model`` needs ``joints`` (with ``name``, ``type``, ``drive``, ``position``,
    ``velocity``) and ``forces`` (loads with ``function``; joint_forces with
    ``argument`` and ``period`` too), as a ModelSpec has, and ``simulation.t_end``
    unless ``t_end`` is given; the loader may pass a partial namespace. ``speeds``:
    stated speeds [rad/s or m/s] of joint_force arguments by joint name. A joint_force
    whose argument speed is unknown is not in the list (see :func:`auto_mode_band`).
    """
    return _excitations(model, t_end, speeds)[0]


def auto_mode_band(model, safety: float = SAFETY_FACTOR, t_end: float | None = None,
                   speeds: Mapping[str, float] | None = None, where: str = "") -> tuple[float, str]:
    """``(f_max [Hz], reason)``: keep the modes up to ``f_max`` (module docstring).

    A joint_force left out for an unknown argument speed is named in ``reason`` and in a
    WARNING that states the band used instead; ``where`` prefixes the warning (e.g. the
    model file and key).
    """
    if not safety >= 1.0:
        raise FlexsimError(f"the safety factor must be >= 1, got {safety!r}")
    exc, left_out = _excitations(model, t_end, speeds)
    f_exc, what = max(exc, key=lambda e: e[0])
    f_max = safety * f_exc
    reason = (f"band up to {f_max:.4g} Hz = safety factor {safety:g} x the highest excitation "
              f"frequency {f_exc:.4g} Hz ({what})")
    for note in left_out:
        log.warning("%s%s; the band used is %.4g Hz (from %s)",
                    where, note, f_max, what)
        reason += f"; {note}"
    return f_max, reason


def select_modes_in_band(frequencies: Sequence[float], f_max: float, min_modes: int = 1) -> tuple[list[int], str]:
    """1-based numbers of the modes with frequency <= ``f_max`` [Hz] (at least ``min_modes``, lowest first)."""
    f = np.asarray(frequencies, dtype=float)
    order = np.argsort(f, kind="stable")
    chosen = [int(i) for i in order if f[i] <= f_max]
    extra = [int(i) for i in order if int(i) not in chosen][:max(0, min_modes - len(chosen))]
    chosen = sorted(chosen + extra)
    numbers = [i + 1 for i in chosen]
    why = (f"kept modes {numbers} ({', '.join(f'{f[i]:.4g}' for i in chosen)} Hz): "
           f"{len(chosen) - len(extra)} within {f_max:.4g} Hz")
    if extra:
        why += f", {len(extra)} above it kept as the minimum of {min_modes}"
    dropped = [i + 1 for i in range(len(f)) if i not in chosen]
    if dropped:
        why += f"; left out {dropped}"
    return numbers, why
