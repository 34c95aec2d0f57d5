"""build_system: model files (TOML) onto the mechanics, end to end with a SID file."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from fembs_py.sid.io import write_sid
from flexsim.build import build_system
from flexsim.mbs import BumpStop, Friction, JointSpringDamper, Load, ModalBody, RigidBody, SpringDamper
from lumped import lumped_beam_sid
from flexsim.model import load_model
from flexsim.simulate import simulate


def _model(tmp_path, extra=""):
    sid = lumped_beam_sid(n_elements=6, n_modes=4, width=0.02, height=0.01)
    write_sid(tmp_path / "bar.sid.h5", sid)
    text = textwrap.dedent(f"""\
        [simulation]
        t_end = 0.05
        integrator = "gen-alpha"
        tolerance = 1e-6
        output_step = 0.01
        gravity = [0.0, 0.0, -9.81]

        [world.frames]
        hub = {{ position = [0.0, 0.0, 0.5] }}

        [bodies.bar]
        type = "modal"
        sid = "bar.sid.h5"
        modes = [1, 3]
        damping = [0.02, 0.05]
        position = [0.0, 0.0, 0.5]

        [bodies.weight]
        type = "rigid"
        mass = 0.5
        inertia = [1e-4, 1e-4, 1e-4]
        position = [1.0, 0.0, 0.3]

        [joints.hinge]
        type = "revolute"
        body1 = "world"
        frame1 = "hub"
        body2 = "bar"
        frame2 = "root"
        axis = [0, 1, 0]

        [joints.rail]
        type = "prismatic"
        body1 = "world"
        body2 = "weight"
        axis = [0, 0, 1]
        initial = {{ position = 0.3 }}

        [forces.rope]
        type = "spring_damper"
        body1 = "bar"
        frame1 = "tip"
        body2 = "weight"
        frame2 = "origin"
        stiffness = 1e3
        damping = 5.0
        length = 0.2

        [forces.stop]
        type = "bump_stop"
        joint = "hinge"
        lower = -0.2
        stiffness = 1e4

        [forces.tspring]
        type = "joint_spring_damper"
        joint = "hinge"
        stiffness = 10.0

        [forces.fric]
        type = "friction"
        joint = "rail"
        force = 0.1

        [forces.push]
        type = "force"
        body = "bar"
        frame = "tip"
        direction = [0, 0, 1]
        function = {{ type = "harmonic", amplitude = 1.0, frequency = 5.0 }}

        [outputs]
        signals = ["joints.hinge.position", "bodies.bar.q.3", "forces.rope.force"]
        {extra}
        """)
    path = tmp_path / "model.toml"
    path.write_text(text)
    return path


def test_build_maps_every_element(tmp_path):
    spec = load_model(_model(tmp_path))
    s = build_system(spec)
    bar = s.body("bar")
    assert isinstance(bar, ModalBody) and bar.nq == 2
    sid = spec.bodies["bar"].sid
    w = 2 * np.pi * sid.eigenfrequencies()
    np.testing.assert_allclose(np.diag(bar.De), 2 * np.array([0.02, 0.05]) * w, rtol=1e-9)
    assert isinstance(s.body("weight"), RigidBody)
    kinds = {f.name: type(f) for f in s.forces}
    assert kinds == {"rope": SpringDamper, "stop": BumpStop, "tspring": JointSpringDamper,
                     "fric": Friction, "push": Load}
    np.testing.assert_allclose(s.world.frames["hub"].s0, [0, 0, 0.5])
    assert [sig.text for sig in s.signals] == ["joints.hinge.position", "bodies.bar.q.3",
                                               "forces.rope.force"]


def test_built_model_runs_and_records_signals(tmp_path):
    spec = load_model(_model(tmp_path))
    s = build_system(spec)
    rec = []
    st = simulate(s, spec.simulation, lambda t, r: rec.append((t, r)))
    assert st.status == "ok", st.message
    assert len(rec) == 6
    r = rec[-1][1]
    assert r["signals/bodies.bar.q.3"] == pytest.approx(r["bodies/bar/q"][1])
    assert r["signals/joints.hinge.position"] == pytest.approx(r["joints/hinge/position"][0])
    assert rec[0][1]["joints/rail/position"][0] == pytest.approx(0.3, abs=1e-10)
    for _, r in rec:
        assert all(np.all(np.isfinite(v)) for v in r.values())
