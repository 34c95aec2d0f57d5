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
``Hold(time, values)``
    Piecewise constant (zero-order hold): f = values[0] for t <= time[1], f = values[i] for
    time[i] < t <= time[i+1], f = values[-1] after time[-1]; derivatives 0. The value at a
    break point is that of the interval that ends there (as a co-simulation master holds an
    input over its communication interval, the interval's end included).
``Input(name, default)``
    An external input (an FMU input, see docs/fmu.md): f = the value last set with
    ``set(value)``, ``default`` until then (``flexsim run`` uses the default); derivatives 0.
    The one mutable function: its holder (the FMU) changes it between communication points.

Both have ``jumps_at(t, tol)``: whether the value jumps at the sample time t (a hold's break
within tol, an input set since the last call); gen-alpha and rk45 restart there
(``flexsim.control.states.held_input_jump``).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

__all__ = [
    "TimeFunction", "Constant", "Ramp", "Harmonic", "Table", "SmoothStep", "SmoothStart",
    "ConstantSpeed", "Hold", "Input",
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


class _Steady(TimeFunction):
    """A function constant between its jumps: both derivatives 0 (subclasses give ``value``)."""

    def derivative(self, t):
        return _like(t, 0.0)

    def second_derivative(self, t):
        return _like(t, 0.0)


@dataclass(frozen=True, eq=False)
class _Points(TimeFunction):
    """A function given at points (a table, a hold).

    Parameters
    ----------
    time
        Strictly increasing times [s], at least ``_LEAST``.
    values
        One value per time.
    """

    time: np.ndarray
    values: np.ndarray
    _KIND = "table"  # the name in messages
    _LEAST = 2  # the fewest points

    def __post_init__(self):
        _points(self, self._KIND, self._LEAST)


@dataclass(frozen=True)
class Constant(_Steady):
    """f = value."""

    level: float

    def __post_init__(self):
        object.__setattr__(self, "level", _finite("level", self.level))

    def value(self, t):
        return _like(t, self.level)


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
    """f = offset + amplitude * sin(2 pi frequency t + phase).

    Parameters
    ----------
    amplitude, offset
        In the unit of the quantity driven or loaded (rad, m, N, N m).
    frequency
        [Hz].
    phase
        [rad] at t = 0.
    """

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


class Table(_Points):
    """Natural cubic spline through (time, values), linear beyond the ends (C2 everywhere).

    Parameters
    ----------
    time
        Strictly increasing sample times [s], at least 2.
    values
        Values at those times, same length.
    """

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "_m", _natural_spline_moments(self.time, self.values))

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


def _points(fn, what: str, least: int) -> tuple[np.ndarray, np.ndarray]:
    """Check and freeze the ``time`` / ``values`` of a point-wise function ``fn`` (a table or a
    hold) in place; returns them."""
    x = np.array(fn.time, dtype=float).ravel()
    y = np.array(fn.values, dtype=float).ravel()
    if x.size < least or x.size != y.size:
        raise ValueError(f"a {what} needs at least {least} point{'s' if least > 1 else ''} "
                         "and as many values as times")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"{what} entries must be finite")
    if np.any(np.diff(x) <= 0.0):
        raise ValueError(f"{what} times must be strictly increasing")
    x.setflags(write=False)
    y.setflags(write=False)
    object.__setattr__(fn, "time", x)
    object.__setattr__(fn, "values", y)
    return x, y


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


class _Blended(TimeFunction):
    """A function of the quintic blend over ``tau = (t - t0) / ramp_time`` (fields ``t0``
    [s] and ``ramp_time`` [s], checked positive at construction)."""

    def __post_init__(self):
        ramp_time = float(self.ramp_time)
        if not (np.isfinite(ramp_time) and ramp_time > 0.0):
            raise ValueError(f"ramp_time must be positive, got {ramp_time!r}")
        object.__setattr__(self, "ramp_time", ramp_time)

    def _blend_at(self, t):
        """s, ds/dtau, d2s/dtau2 of the blend at time(s) ``t`` [s]."""
        return _blend((_as_time(t) - self.t0) / self.ramp_time)


@dataclass(frozen=True)
class SmoothStep(_Blended):
    """f = value * s((t - t0) / ramp_time) with the quintic blend s (C2)."""

    level: float
    ramp_time: float
    t0: float = 0.0

    def value(self, t):
        s, _, _ = self._blend_at(t)
        return _like(t, self.level * s)

    def derivative(self, t):
        _, ds, _ = self._blend_at(t)
        return _like(t, self.level * ds / self.ramp_time)

    def second_derivative(self, t):
        _, _, dds = self._blend_at(t)
        return _like(t, self.level * dds / self.ramp_time**2)


@dataclass(frozen=True)
class SmoothStart(_Blended):
    """Position drive whose speed rises as ``speed * s(tau)`` over ``ramp_time`` (see module doc)."""

    speed: float
    ramp_time: float
    position: float = 0.0
    t0: float = 0.0

    def value(self, t):
        tt = _as_time(t)
        T = self.ramp_time
        tau = np.clip((tt - self.t0) / T, 0.0, 1.0)
        during = T * tau**4 * (2.5 - 3.0 * tau + tau**2)
        after = np.maximum(tt - self.t0 - T, 0.0)  # the part beyond the ramp, at full speed
        return _like(t, self.position + self.speed * (during + after))

    def derivative(self, t):
        s, _, _ = self._blend_at(t)
        return _like(t, self.speed * s)

    def second_derivative(self, t):
        _, ds, _ = self._blend_at(t)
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


class Hold(_Points, _Steady):
    """Piecewise constant: ``values[i]`` over ``(time[i], time[i+1]]`` (see module doc).

    Parameters
    ----------
    time
        Strictly increasing break times [s], at least 1.
    values
        One value per break time.
    """

    _KIND = "hold"
    _LEAST = 1

    def jumps_at(self, t: float, tol: float) -> bool:
        """Whether a break time within ``tol`` of ``t`` changes the value."""
        i = np.flatnonzero(np.abs(self.time[1:] - t) <= tol)
        return bool(np.any(self.values[i + 1] != self.values[i]))

    def value(self, t):
        # interval i = (time[i], time[i+1]]: the number of break times strictly below t, less one
        i = np.clip(np.searchsorted(self.time, _as_time(t), side="left") - 1, 0, self.time.size - 1)
        return _like(t, self.values[i])


class Input(_Steady):
    """An external input ``name``: the value last :meth:`set`, ``default`` before (module doc)."""

    def __init__(self, name: str, default: float = 0.0):
        self.name = str(name)
        self.default = _finite("default", default)
        self.current = self.default

    def set(self, value: float) -> None:
        """Hold ``value`` from now on (until the next call)."""
        value = _finite(f"input {self.name!r}", value)
        self._changed = self._changed or value != self.current
        self.current = value

    _changed = False

    def jumps_at(self, t: float, tol: float) -> bool:
        """Whether the value changed since the last call (the holder sets it between steps)."""
        changed, self._changed = self._changed, False
        return changed

    def value(self, t):
        return _like(t, self.current)

    def __repr__(self) -> str:
        return f"Input(name={self.name!r}, default={self.default!r})"
