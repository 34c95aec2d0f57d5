"""The run loop's stability monitor: a note when a body's elastic stiffness loses definiteness.

Scene: a pinned-pinned steel column (the beam-buckling example's section, shortened run) with
an axial thrust at end b ramped linearly, P(t) = s t. With sine (pinned-pinned) modes the
foreshortening terms of the beam SID are exact, so the column's tangent stiffness becomes
singular exactly at the Euler load P_cr = pi^2 E I / L^2, computed here from the section alone.
"""

from __future__ import annotations

import logging
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import flexsim

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
import study_models as sm  # noqa: E402  (Kane's spin-up beam, shared with the studies' tests)

L = 1.67683        # m
D = 0.0260255      # m, solid circle
E = 210e9          # Pa (the "steel" material)
RHO = 7850.0       # kg/m^3
P_CR = math.pi**2 * E * (math.pi * D**4 / 64.0) / L**2   # Euler, pinned-pinned
T_CR = 0.1234      # s: time at which the ramp reaches P_cr (off the output grid on purpose)
DT_OUT = 1e-3      # s


def column_text(t_end: float, slope: float | None = None, thrust: float | None = None,
                on_roller: bool = False) -> str:
    """The column; ``on_roller`` puts the thrust on the roller, so that it reaches the column
    through the joint ``pin_b`` (a reaction at node b) instead of a force element at b."""
    fn = (f'{{ type = "ramp", slope = {slope!r} }}' if slope is not None
          else f'{{ type = "constant", value = {thrust!r} }}')
    target = 'body = "roller"' if on_roller else 'body = "column"\nframe = "b"'
    return f"""[simulation]
t_end = {t_end!r}
integrator = "gen-alpha"
tolerance = 1e-6
step = 1e-3
output_step = {DT_OUT!r}
gravity = [0.0, 0.0, 0.0]

[bodies.column]
type = "beam"
length = {L!r}
material = "steel"
section = {{ type = "circle", diameter = {D!r} }}
boundary = "pinned-pinned"
modes = {{ bending_xy = [1, 2, 3] }}
damping = {{ bending_xy = [0.02, 0.02, 0.02] }}

[bodies.roller]
type = "rigid"
mass = 0.1
inertia = [1e-5, 1e-5, 1e-5]
position = [{L!r}, 0.0, 0.0]

[joints.pin_a]
type = "revolute"
body1 = "world"
body2 = "column"
frame2 = "a"
axis = [0.0, 0.0, 1.0]

[joints.guide]
type = "prismatic"
body1 = "world"
body2 = "roller"
axis = [1.0, 0.0, 0.0]

[joints.pin_b]
type = "revolute"
body1 = "column"
frame1 = "b"
body2 = "roller"
axis = [0.0, 0.0, 1.0]

[forces.thrust]
type = "force"
{target}
direction = [-1.0, 0.0, 0.0]
resolved_in = "world"
function = {fn}

[forces.excitation]
type = "torque"
body = "column"
frame = "a"
direction = [0.0, 0.0, 1.0]
resolved_in = "world"
function = {{ type = "harmonic", amplitude = 1.0, frequency = 1.0 }}
"""


def run_text(tmp_path, text: str, name: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    run = flexsim.load(path).run(tmp_path / f"{name}.h5", plot=False)
    assert run.ok, run.message
    return run


def test_tangent_stiffness_follows_the_euler_load(tmp_path):
    """At a frozen thrust P the lowest generalized eigenvalue of (K_t, Me) is
    omega1^2 (1 - P / P_cr), omega1 = pi sqrt(P_cr / (rho A)) / L (pinned-pinned)."""
    from flexsim.build import build_system
    from flexsim.simulate import StabilityMonitor, initial_state

    path = tmp_path / "frozen.toml"
    path.write_text(column_text(0.01, thrust=0.5 * P_CR))
    system = build_system(flexsim.load(path).spec)
    c, u, _ = initial_state(system)
    monitor = StabilityMonitor(system)
    assert [system.bodies[b].name for b in monitor.bodies] == ["column"]
    monitor.check(0.0, c, u, np.zeros(system.nc))
    omega1_sq = (math.pi / L) ** 2 * P_CR / (RHO * math.pi * D**2 / 4.0)
    # 1e-6: the beam SID's Gauss integrals are exact for sine modes; the joint reaction at b
    # (the roller's inertia, zero here) adds nothing
    assert monitor.lowest[monitor.bodies[0]] == pytest.approx(0.5 * omega1_sq, rel=1e-6)
    assert not monitor.notes


@pytest.mark.parametrize("on_roller", [False, True])
def test_note_at_the_euler_load(tmp_path, caplog, capsys, on_roller):
    import h5py

    from cli.flexsim import main

    path = tmp_path / "ramp.toml"
    path.write_text(column_text(T_CR + 0.006, slope=P_CR / T_CR, on_roller=on_roller))
    with caplog.at_level(logging.WARNING, logger="flexsim.monitor"):
        assert main(["run", str(path), "-o", str(tmp_path / "ramp.h5"), "--no-plot"]) == 0
    with h5py.File(tmp_path / "ramp.h5") as f:
        notes = str(f["stats"].attrs["notes"]).split("\n")
    assert len(notes) == 1 and "body column" in notes[0] and "not valid beyond" in notes[0]
    t_note = float(notes[0].split("t = ")[1].split(" s")[0])
    print(f"P_cr = {P_CR:.1f} N reached at {T_CR} s; note at t = {t_note} s")
    # the first output sample at or after P(t) = P_cr (the output step is the resolution)
    assert T_CR <= t_note < T_CR + DT_OUT + 1e-9
    assert t_note == pytest.approx(T_CR, rel=1e-2)
    assert any("lost positive definiteness" in r.getMessage() for r in caplog.records)
    assert notes[0] in capsys.readouterr().out  # the end-of-run summary shows it


def test_no_note_below_the_euler_load(tmp_path):
    # ramp to 0.95 P_cr: stays positive definite
    run = run_text(tmp_path, column_text(0.95 * T_CR, slope=P_CR / T_CR), "below")
    assert run.stats.notes == ()


# ----------------------------------------------------------------- elastic runaway: the run stops

def failed_run(tmp_path, text: str, name: str):
    """Run a model that must fail; returns (RunResult, Results read back from its file)."""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    out = tmp_path / f"{name}.results.h5"
    run = flexsim.load(path).run(out, plot=False)
    assert not run.ok
    return run, flexsim.read_results(out)


def assert_kept_up_to_the_stop(run, res, dt: float) -> None:
    """The results file holds the failure and every output sample up to the stop, finite."""
    assert res.stats.status == "failed" and res.stats.message == run.message
    assert res.stats.t_reached == pytest.approx(run.stats.t_reached, abs=1e-12)
    assert res.time[-1] == pytest.approx(run.stats.t_reached, abs=1e-12)
    np.testing.assert_allclose(np.diff(res.time), dt, rtol=1e-9)  # no sample lost
    for y in res.signals.values():
        assert len(y) == len(res.time) and np.all(np.isfinite(y))


def test_first_order_beam_spun_past_its_bending_frequency_stops_there(tmp_path):
    """Without second-order terms a cantilever spun about its clamped end keeps the centrifugal
    softening of its in-plane modes but not the stiffening: K_eff = Ke - w^2 Me is singular
    exactly when the spin w reaches the first bending frequency w1, and from there the tip
    grows exponentially (it used to run on to ~1e22 m and end in a step-size underflow blamed
    on the mechanism). The run must stop at that time and say why; the data up to it stay."""
    # Kane's peak angular acceleration (speed / ramp 1.875 = 3.1 rad/s^2): a faster start-up
    # bends even the second-order beam by more than its length (the monitor stops that too)
    speed, ramp, dt = 5.0, 3.0, 0.02
    path = sm.spin_up_beam(tmp_path, t_end=4.0, output_step=dt, second_order=False, speed=speed,
                           ramp_time=ramp)
    run, res = failed_run(tmp_path, path.read_text(), "spin1")
    assert re.fullmatch(
        r"at t = \S+ s: body beam: elastic runaway: the effective elastic stiffness lost positive "
        r"definiteness \(lowest eigenvalue -\S+ 1/s\^2\) at a spin of \S+ rad/s, above the first "
        rf"elastic frequency {sm.kane_first_frequency():.6g} rad/s; .*likely cause: second-order terms "
        r"are off for this body \(second_order = false\) while it spins.*", run.message), run.message
    t_cross = sm.kane_crossing_time(speed, ramp)  # 1.94 s
    # the first output sample at or after the crossing (the output step is the resolution)
    assert t_cross <= run.stats.t_reached <= t_cross + dt + 1e-9, (t_cross, run.stats.t_reached)
    assert_kept_up_to_the_stop(run, res, dt)
    # with the second-order terms the same start-up stiffens the beam and runs to the end
    path = sm.spin_up_beam(tmp_path, t_end=4.0, output_step=dt, speed=speed, ramp_time=ramp)
    ok = run_text(tmp_path, path.read_text(), "spin2")
    assert ok.stats.notes == ()


def test_deflection_beyond_the_body_size_stops_the_run(tmp_path):
    """A steel cantilever (L = 1 m, 10 mm square) under a tip force ramped slowly to past
    F_L = 3 E I / L^2, the static load of a tip deflection equal to the beam's length: the run
    stops when the tip deflection passes L, at F(t) = F_L."""
    EI = 2.1e11 * 0.01**4 / 12.0
    F_L = 3.0 * EI / 1.0**2
    T, dt = 1.0, 5e-3  # s: F reaches F_L at T
    text = f"""[simulation]
t_end = {1.5 * T!r}
integrator = "gen-alpha"
tolerance = 1e-6
step = 1e-3
output_step = {dt!r}
second_order = false

[bodies.bar]
type = "beam"
length = 1.0
material = "steel"
section = {{ type = "rectangle", width = 0.01, height = 0.01 }}
boundary = "clamped-free"
modes = {{ bending_xy = [1, 2, 3] }}
damping = 0.05

[joints.clamp]
type = "fixed"
body1 = "world"
body2 = "bar"
frame2 = "a"

[forces.tip]
type = "force"
body = "bar"
frame = "b"
direction = [0.0, -1.0, 0.0]
resolved_in = "body"
function = {{ type = "ramp", slope = {F_L / T!r} }}

[outputs]
signals = ["bodies.bar.node.b.displacement.y"]
"""
    run, res = failed_run(tmp_path, text, "overload")
    assert re.fullmatch(r"at t = \S+ s: body bar: elastic runaway: elastic deflection \S+ m at node b "
                        r"exceeds 1 x the body's size 1 m; likely cause: loads far beyond the "
                        r"small-deflection range of the model .*", run.message), run.message
    # Quasi-static tip deflection F L^3 / (3 EI): three modes hold 99.8 % of the static tip
    # flexibility, and the dynamic response to a ramp departs from the quasi-static one by at
    # most slope / (k omega1) = 1 / (omega1 T) = 1.9 % (omega1 = 52.5 rad/s, undamped bound).
    print(f"stop at t = {run.stats.t_reached} s (F = F_L at {T} s)")
    assert 0.97 * T <= run.stats.t_reached <= 1.03 * T + dt, run.stats.t_reached
    assert_kept_up_to_the_stop(run, res, dt)
    assert abs(res.signal("bodies.bar.node.b.displacement.y")[-2]) <= 1.0  # the sample before: within L


def test_growth_rate_tells_a_runaway_from_a_gyroscopically_bounded_rotor():
    """Two bending directions of a round shaft spinning at w about its axis, in the rotating
    frame: Me = I, K = (k - w^2) I, gyroscopic G = 2 w [[0, -1], [1, 0]]. Above the critical
    speed (w^2 > k) K is negative definite, but the roots s = i (+-w +- sqrt(k)) stay on the
    imaginary axis (the whirl is bounded in the fixed frame); without G the root
    s = sqrt(w^2 - k) grows."""
    from flexsim.monitor import growth_rate

    k, w = 4.0, 3.0
    M, D, K = np.eye(2), np.zeros((2, 2)), (k - w**2) * np.eye(2)
    G = 2.0 * w * np.array([[0.0, -1.0], [1.0, 0.0]])
    assert abs(growth_rate(M, D, G, K)) < 1e-12 * w  # distinct roots of a 4x4 companion matrix: round-off ~1e-15 |s|
    assert growth_rate(M, D, np.zeros((2, 2)), K) == pytest.approx(math.sqrt(w**2 - k), rel=1e-12)
