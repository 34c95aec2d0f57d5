"""Small model files for the study tests, written into a temporary directory.

- ``pendulum``: a rigid physical pendulum (no stiffness, no loop);
- ``slider_crank``: a rigid slider crank, a closed loop driven at constant speed;
- ``stiff_beam_pendulum``: a stubby steel beam (first bending mode near 1 kHz)
  swinging as a pendulum from horizontal under gravity;
- ``spin_up_beam``: the spin-up cantilever of Kane, Ryan and Banerjee (1987),
  L = 10 m, EI = 14 kN m^2, first bending frequency 3.80 rad/s, spun up to
  10 rad/s -- above it.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

#: Stiff beam: length [m], bending height [m] (along y, the bending plane), thickness [m].
STIFF_L, STIFF_H, STIFF_B = 0.2, 0.05, 0.02
#: Steel: Young's modulus [Pa], density [kg/m^3].
STEEL_E, STEEL_RHO = 2.1e11, 7850.0
#: Kane's spin-up beam: length [m], E [Pa], I [m^4], A [m^2], rho [kg/m^3]; final speed [rad/s], ramp [s].
KANE_L, KANE_E, KANE_I, KANE_A, KANE_RHO = 10.0, 7e10, 2e-7, 4e-4, 3000.0
KANE_OMEGA, KANE_RAMP = 10.0, 6.0


def stiff_first_frequency() -> float:
    """Euler-Bernoulli clamped-free first bending frequency [Hz] of the stiff beam."""
    ei = STEEL_E * STIFF_B * STIFF_H**3 / 12.0
    rho_a = STEEL_RHO * STIFF_B * STIFF_H
    return 1.875104068711961**2 / (2 * math.pi * STIFF_L**2) * math.sqrt(ei / rho_a)


def kane_first_frequency() -> float:
    """First bending frequency [rad/s] of Kane's beam, clamped-free, not spinning."""
    return 1.875104068711961**2 * math.sqrt(KANE_E * KANE_I / (KANE_RHO * KANE_A * KANE_L**4))


def kane_crossing_time(speed: float = KANE_OMEGA, ramp_time: float = KANE_RAMP) -> float:
    """Time [s] at which the smooth start-up (drive speed ``speed s(t / ramp_time)``, s the
    quintic blend 10 tau^3 - 15 tau^4 + 6 tau^5) reaches the first bending frequency."""
    from scipy.optimize import brentq

    def excess(t):
        tau = t / ramp_time
        return speed * tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2) - kane_first_frequency()

    return brentq(excess, 0.0, ramp_time, xtol=1e-12)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f'"{value}"' if isinstance(value, str) else repr(value)


def _write(directory: Path, name: str, simulation: dict, text: str) -> Path:
    """``name`` in ``directory``: a gen-alpha ``[simulation]`` table of the ``simulation`` keys,
    then the (dedented) ``text``."""
    settings = {"integrator": "gen-alpha", **simulation}
    head = "[simulation]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in settings.items())
    path = Path(directory) / name
    path.write_text(head + "\n" + textwrap.dedent(text))
    return path


def pendulum(directory: Path, *, t_end: float = 1.0, output_step: float = 0.05) -> Path:
    simulation = {"t_end": t_end, "tolerance": 1e-6, "step": 1e-2, "output_step": output_step,
                  "gravity": [0.0, -9.81, 0.0]}
    return _write(directory, "pendulum.toml", simulation, f"""\
        [bodies.bob]
        type = "rigid"
        mass = 1.0
        inertia = [2e-3, 2e-3, 2e-3]
        position = [0.0, -0.5, 0.0]
        frames = {{ pivot = {{ position = [0.0, 0.5, 0.0] }} }}

        [joints.pin]
        type = "revolute"
        body1 = "world"
        body2 = "bob"
        frame2 = "pivot"
        axis = [0.0, 0.0, 1.0]
        initial = {{ position = 0.5 }}

        [outputs]
        signals = ["joints.pin.position", "bodies.bob.position.x"]
        """)


def slider_crank(directory: Path, *, t_end: float = 1.0, output_step: float = 0.02) -> Path:
    """Rigid crank 0.1 m (driven at 2 pi rad/s), conrod 0.3 m, slider on x; gravity along -z."""
    simulation = {"t_end": t_end, "tolerance": 1e-6, "step": 1e-3, "output_step": output_step,
                  "gravity": [0.0, 0.0, -9.81]}
    return _write(directory, "crank.toml", simulation, f"""\
        [bodies.crank]
        type = "rigid"
        mass = 0.5
        inertia = [1e-4, 5e-4, 5e-4]
        com = [0.05, 0.0, 0.0]
        frames = {{ b = {{ position = [0.1, 0.0, 0.0] }} }}

        [bodies.conrod]
        type = "rigid"
        mass = 1.0
        inertia = [1e-4, 8e-3, 8e-3]
        com = [0.15, 0.0, 0.0]
        position = [0.1, 0.0, 0.0]
        frames = {{ b = {{ position = [0.3, 0.0, 0.0] }} }}

        [bodies.slider]
        type = "rigid"
        mass = 0.5
        inertia = [1e-4, 1e-4, 1e-4]
        position = [0.4, 0.0, 0.0]

        [joints.drive]
        type = "revolute"
        body1 = "world"
        body2 = "crank"
        axis = [0.0, 0.0, 1.0]
        drive = {{ type = "constant_speed", speed = {2 * math.pi} }}

        [joints.crankpin]
        type = "revolute"
        body1 = "crank"
        frame1 = "b"
        body2 = "conrod"
        axis = [0.0, 0.0, 1.0]

        [joints.slide]
        type = "prismatic"
        body1 = "world"
        body2 = "slider"
        axis = [1.0, 0.0, 0.0]

        [joints.pin]
        type = "revolute"
        body1 = "conrod"
        frame1 = "b"
        body2 = "slider"
        axis = [0.0, 0.0, 1.0]

        [outputs]
        signals = ["joints.slide.position", "joints.slide.velocity"]
        """)


def stiff_beam_pendulum(directory: Path, *, t_end: float = 0.1, output_step: float = 0.01) -> Path:
    """The beam hangs on a revolute joint (z) at its clamped end, released horizontal."""
    simulation = {"t_end": t_end, "tolerance": 1e-5, "step": 1e-3, "output_step": output_step,
                  "gravity": [0.0, -9.81, 0.0]}
    return _write(directory, "stiff.toml", simulation, f"""\
        [bodies.bar]
        type = "beam"
        length = {STIFF_L}
        material = {{ E = {STEEL_E}, nu = 0.3, rho = {STEEL_RHO} }}
        section = {{ type = "rectangle", width = {STIFF_H}, height = {STIFF_B} }}
        boundary = "clamped-free"
        modes = {{ bending_xy = [1, 2] }}
        damping = 0.001

        [joints.pin]
        type = "revolute"
        body1 = "world"
        body2 = "bar"
        frame2 = "a"
        axis = [0.0, 0.0, 1.0]

        [outputs]
        signals = ["joints.pin.position", "bodies.bar.q.1"]
        """)


def spin_up_beam(directory: Path, *, t_end: float = 8.0, output_step: float = 0.05,
                 second_order: bool = True, speed: float = KANE_OMEGA, ramp_time: float = KANE_RAMP) -> Path:
    """Kane's cantilever on a hub spun up about z with a smooth start to ``speed`` [rad/s]
    (default KANE_OMEGA) over ``ramp_time`` [s]; no gravity."""
    name = "spin2.toml" if second_order else "spin1.toml"
    simulation = {"t_end": t_end, "tolerance": 1e-5, "step": 1e-2, "output_step": output_step,
                  "second_order": second_order}
    return _write(directory, name, simulation, f"""\
        [bodies.beam]
        type = "beam"
        length = {KANE_L}
        material = {{ E = {KANE_E}, G = {KANE_E / 2.6}, rho = {KANE_RHO} }}
        section = {{ type = "general", A = {KANE_A}, Iy = {KANE_I}, Iz = {KANE_I}, It = {2 * KANE_I} }}
        boundary = "clamped-free"
        modes = {{ bending_xy = [1, 2] }}

        [joints.hub]
        type = "revolute"
        body1 = "world"
        body2 = "beam"
        frame2 = "a"
        axis = [0.0, 0.0, 1.0]
        drive = {{ type = "smooth_start", speed = {speed!r}, ramp_time = {ramp_time!r} }}

        [outputs]
        signals = ["bodies.beam.q.1", "bodies.beam.node.b.displacement.y"]
        """)
