"""Time functions for drives (prescribed joint coordinates) and loads.

Each function is a small frozen object with ``value(t)``, ``derivative(t)``
and ``second_derivative(t)``, vectorized over ``t`` (a float gives a float, an
array gives an array of the same shape). Time in s; the value's unit is that of
the quantity driven (rad, m, N, N m).

Formulas
--------
``Constant(level)``
    f = level.
``Ramp(slope, t0=0, offset=0)``
    f = offset + slope * max(t - t0, 0)  (kink at t0).
``Harmonic(amplitude, frequency, phase=0, offset=0)``
    f = offset + amplitude * sin(2 pi frequency t + phase), frequency in Hz, phase in rad.
``Table(time, values)``
    Natural cubic spline through the points (second derivative 0 at both ends),
    continued linearly outside the table with the end slopes. Because the
    natural end condition makes f'' = 0 at the ends, the continuation is C2 too:
    f is twice continuously differentiable on the whole time axis.
``SmoothStep(level, ramp_time, t0=0)``
    f = level * s(tau), tau = clip((t - t0) / ramp_time, 0, 1), with the
    quintic blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (s' = s'' = 0 at both
    ends, so f is C2). For loads that are switched on smoothly.
``SmoothStart(speed, ramp_time, position=0, t0=0)``
    A drive of position whose *speed* is ``speed * s(tau)``, the same quintic
    blend; the position is its integral,
    f = position + speed * ramp_time * (5/2 tau^4 - 3 tau^5 + tau^6)  for 0 <= tau <= 1,
    f = position + speed * (t - t0 - ramp_time / 2)                   after the ramp,
    f = position before t0. Speed and acceleration are continuous (the
    position is C3), so a driven rotor spins up without a jerk in the forces.
``ConstantSpeed(speed, position=0)``
    f = position + speed * t.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

__all__ = [
    "TimeFunction", "Constant", "Ramp", "Harmonic", "Table", "SmoothStep", "SmoothStart",
    "ConstantSpeed",
]


def _as_time(t):
    return np.asarray(t, dtype=float)


def _like(t, y):
    """Return ``y`` as a float if ``t`` was a scalar, else as an array of t's shape."""
    y = np.asarray(y, dtype=float)
    if np.ndim(t) == 0:
        return float(y)
    return np.broadcast_to(y, np.shape(t)).copy()


def _finite(name: str, x: float) -> float:
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return x


class TimeFunction(abc.ABC):
    """Abstract base: a scalar function of time with two derivatives (each kind implements all three)."""

    @abc.abstractmethod
    def value(self, t):
        """f(t)."""

    @abc.abstractmethod
    def derivative(self, t):
        """df/dt."""

    @abc.abstractmethod
    def second_derivative(self, t):
        """d2f/dt2."""

    def __call__(self, t):
        return self.value(t)


@dataclass(frozen=True)
class Constant(TimeFunction):
    """f = value."""

    level: float

    def __post_init__(self):
        object.__setattr__(self, "level", _finite("level", self.level))

    def value(self, t):
        return _like(t, self.level)

    def derivative(self, t):
        return _like(t, 0.0)

    def second_derivative(self, t):
        return _like(t, 0.0)


@dataclass(frozen=True)
class Ramp(TimeFunction):
    """f = offset + slope * max(t - t0, 0)."""

    slope: float
    t0: float = 0.0
    offset: float = 0.0

    def value(self, t):
        tt = _as_time(t)
        return _like(t, self.offset + self.slope * np.maximum(tt - self.t0, 0.0))

    def derivative(self, t):
        tt = _as_time(t)
        return _like(t, np.where(tt > self.t0, self.slope, 0.0))

    def second_derivative(self, t):
        return _like(t, 0.0)


@dataclass(frozen=True)
class Harmonic(TimeFunction):
    """f = offset + amplitude * sin(2 pi frequency t + phase); frequency [Hz], phase [rad]."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0

    @property
    def _omega(self) -> float:
        return 2.0 * np.pi * self.frequency

    def value(self, t):
        arg = self._omega * _as_time(t) + self.phase
        return _like(t, self.offset + self.amplitude * np.sin(arg))

    def derivative(self, t):
        arg = self._omega * _as_time(t) + self.phase
        return _like(t, self.amplitude * self._omega * np.cos(arg))

    def second_derivative(self, t):
        arg = self._omega * _as_time(t) + self.phase
        return _like(t, -self.amplitude * self._omega**2 * np.sin(arg))


@dataclass(frozen=True, eq=False)
class Table(TimeFunction):
    """Natural cubic spline through (time, values), linear beyond the ends (C2 everywhere).

    Parameters
    ----------
    time
        Strictly increasing sample times [s], at least 2.
    values
        Values at those times, same length.
    """

    time: np.ndarray
    values: np.ndarray

    def __post_init__(self):
        x = np.array(self.time, dtype=float).ravel()
        y = np.array(self.values, dtype=float).ravel()
        if x.size < 2 or x.size != y.size:
            raise ValueError("a table needs at least 2 points and as many values as times")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("table entries must be finite")
        if np.any(np.diff(x) <= 0.0):
            raise ValueError("table times must be strictly increasing")
        x.setflags(write=False)
        y.setflags(write=False)
        object.__setattr__(self, "time", x)
        object.__setattr__(self, "values", y)
        object.__setattr__(self, "_m", _natural_spline_moments(x, y))

    def _segments(self, tt):
        x = self.time
        i = np.clip(np.searchsorted(x, tt, side="right") - 1, 0, x.size - 2)
        h = x[i + 1] - x[i]
        a = (x[i + 1] - tt) / h
        b = (tt - x[i]) / h
        return i, h, a, b

    def _end_slopes(self):
        x, y, m = self.time, self.values, self._m
        h0, h1 = x[1] - x[0], x[-1] - x[-2]
        s0 = (y[1] - y[0]) / h0 - (2.0 * m[0] + m[1]) * h0 / 6.0
        s1 = (y[-1] - y[-2]) / h1 + (m[-2] + 2.0 * m[-1]) * h1 / 6.0
        return s0, s1

    def value(self, t):
        tt = _as_time(t)
        y, m = self.values, self._m
        i, h, a, b = self._segments(tt)
        f = a * y[i] + b * y[i + 1] + ((a**3 - a) * m[i] + (b**3 - b) * m[i + 1]) * h**2 / 6.0
        s0, s1 = self._end_slopes()
        f = np.where(tt < self.time[0], y[0] + s0 * (tt - self.time[0]), f)
        f = np.where(tt > self.time[-1], y[-1] + s1 * (tt - self.time[-1]), f)
        return _like(t, f)

    def derivative(self, t):
        tt = _as_time(t)
        y, m = self.values, self._m
        i, h, a, b = self._segments(tt)
        d = (y[i + 1] - y[i]) / h + (-(3.0 * a**2 - 1.0) * m[i] + (3.0 * b**2 - 1.0) * m[i + 1]) * h / 6.0
        s0, s1 = self._end_slopes()
        d = np.where(tt < self.time[0], s0, d)
        d = np.where(tt > self.time[-1], s1, d)
        return _like(t, d)

    def second_derivative(self, t):
        tt = _as_time(t)
        m = self._m
        i, _, a, b = self._segments(tt)
        dd = a * m[i] + b * m[i + 1]
        dd = np.where((tt < self.time[0]) | (tt > self.time[-1]), 0.0, dd)
        return _like(t, dd)


def _natural_spline_moments(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives M_i of the natural cubic spline (M_0 = M_{n-1} = 0).

    Thomas algorithm on the symmetric tridiagonal system
    h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),
    d_i the slope of segment i. Runs once per table, not in the time loop.
    """
    n = x.size
    m = np.zeros(n)
    if n < 3:
        return m
    h = np.diff(x)
    d = np.diff(y) / h
    diag = 2.0 * (h[:-1] + h[1:])
    rhs = 6.0 * np.diff(d)
    off = h[1:-1]
    for k in range(1, n - 2):  # forward elimination
        w = off[k - 1] / diag[k - 1]
        diag[k] -= w * off[k - 1]
        rhs[k] -= w * rhs[k - 1]
    inner = np.zeros(n - 2)
    inner[-1] = rhs[-1] / diag[-1]
    for k in range(n - 4, -1, -1):
        inner[k] = (rhs[k] - off[k] * inner[k + 1]) / diag[k]
    m[1:-1] = inner
    return m


def _blend(tau):
    """Quintic blend s(tau) and its first two derivatives w.r.t. tau, tau clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def _check_ramp_time(ramp_time: float) -> float:
    ramp_time = float(ramp_time)
    if not (np.isfinite(ramp_time) and ramp_time > 0.0):
        raise ValueError(f"ramp_time must be positive, got {ramp_time!r}")
    return ramp_time


@dataclass(frozen=True)
class SmoothStep(TimeFunction):
    """f = value * s((t - t0) / ramp_time) with the quintic blend s (C2)."""

    level: float
    ramp_time: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "ramp_time", _check_ramp_time(self.ramp_time))

    def value(self, t):
        s, _, _ = _blend((_as_time(t) - self.t0) / self.ramp_time)
        return _like(t, self.level * s)

    def derivative(self, t):
        _, ds, _ = _blend((_as_time(t) - self.t0) / self.ramp_time)
        return _like(t, self.level * ds / self.ramp_time)

    def second_derivative(self, t):
        _, _, dds = _blend((_as_time(t) - self.t0) / self.ramp_time)
        return _like(t, self.level * dds / self.ramp_time**2)


@dataclass(frozen=True)
class SmoothStart(TimeFunction):
    """Position drive whose speed rises as ``speed * s(tau)`` over ``ramp_time`` (see module doc)."""

    speed: float
    ramp_time: float
    position: float = 0.0
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "ramp_time", _check_ramp_time(self.ramp_time))

    def value(self, t):
        tt = _as_time(t)
        T = self.ramp_time
        tau = np.clip((tt - self.t0) / T, 0.0, 1.0)
        during = T * tau**4 * (2.5 - 3.0 * tau + tau**2)
        after = np.maximum(tt - self.t0 - T, 0.0)  # the part beyond the ramp, at full speed
        return _like(t, self.position + self.speed * (during + after))

    def derivative(self, t):
        s, _, _ = _blend((_as_time(t) - self.t0) / self.ramp_time)
        return _like(t, self.speed * s)

    def second_derivative(self, t):
        _, ds, _ = _blend((_as_time(t) - self.t0) / self.ramp_time)
        return _like(t, self.speed * ds / self.ramp_time)


@dataclass(frozen=True)
class ConstantSpeed(TimeFunction):
    """f = position + speed * t."""

    speed: float
    position: float = 0.0

    def value(self, t):
        return _like(t, self.position + self.speed * _as_time(t))

    def derivative(self, t):
        return _like(t, self.speed)

    def second_derivative(self, t):
        return _like(t, 0.0)
