"""``flexsim animate`` end to end: a model with a rigid, a beam and a modal (FEMBS SID + OBJ)
body, synthetic results written with the results writer, every format and the preview."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from anim_helpers import parse_glb, quat_matrix, rotation_z

from cli.flexsim import main

SHARED = Path(__file__).resolve().parents[3] / ".." / "shared"
FEMBS_SID = SHARED / "sid_examples" / "example.sid_fem"

MODEL = """
[simulation]
t_end = 0.2
output_step = 0.01
gravity = [0.0, -9.81, 0.0]

[bodies.crank]
type = "rigid"
mass = 1.0
inertia = [0.01, 0.01, 0.02]
shape = { type = "box", size = [0.1, 0.02, 0.02], center = [0.05, 0, 0] }

[bodies.blade]
type = "beam"
length = 1.0
material = "steel"
section = { type = "rectangle", width = 0.02, height = 0.01 }
boundary = "clamped-free"
modes = { bending_xz = [1, 2] }

[bodies.rod]
type = "modal"
sid = "rod.sid_fem"
mesh = "rod.obj"

[joints.j1]
type = "revolute"
body1 = "world"
frame1 = "origin"
body2 = "crank"
frame2 = "origin"
axis = [0, 0, 1]
"""


def _rod_obj(path: Path, length: float) -> None:
    """A box around the rod's axis (x in [0, length]), 10 segments, its axis points included."""
    import trimesh

    mesh = trimesh.creation.box(extents=(length, 20.0, 20.0))
    mesh.vertices = mesh.vertices + [length / 2, 0, 0]
    mesh = mesh.subdivide().subdivide()
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def results(tmp_path):
    if not FEMBS_SID.is_file():
        pytest.skip("shared/sid_examples not available")
    import flexsim
    from flexsim.results import ResultsWriter

    from fembs_py.sid.io import read_sid

    shutil.copy(FEMBS_SID, tmp_path / "rod.sid_fem")
    rod = read_sid(tmp_path / "rod.sid_fem")
    _rod_obj(tmp_path / "rod.obj", max(n.position[0] for n in rod.nodes))
    (tmp_path / "model.toml").write_text(MODEL)
    model = flexsim.load(tmp_path / "model.toml")
    t = np.linspace(0.0, 0.2, 21)
    path = tmp_path / "model.results.h5"
    writer = ResultsWriter(path, model.spec)
    for k, tk in enumerate(t):
        rec = {}
        for i, name in enumerate(("crank", "blade", "rod")):
            rec[f"bodies/{name}/position"] = [0.5 * i, 0.1 * tk, 0.0]
            rec[f"bodies/{name}/rotation"] = rotation_z(3.0 * tk * (i + 1))
        rec["bodies/blade/q"] = [0.01 * np.sin(30 * tk), 0.002 * np.cos(30 * tk)]
        rec["bodies/rod/q"] = [0.5 * np.sin(20 * tk), 0.1, -0.2 * tk]
        writer.append(tk, rec)
    writer.close()
    return path


def test_animate_glb_all_body_kinds(results, tmp_path, capsys):
    import flexsim

    out = tmp_path / "anim.glb"
    assert main(["animate", str(results), "--scale", "20", "-o", str(out), "--frames", "11"]) == 0
    text = capsys.readouterr().out
    assert "11 frames" in text and "Kelvinlet-interpolated" in text and "exact modes" in text
    assert (tmp_path / "anim.preview.png").is_file()
    doc, accessor = parse_glb(out)
    assert [n["name"] for n in doc["nodes"][1:]] == ["crank", "blade", "rod", "crank x20", "blade x20",
                                                      "rod x20"]
    # The beam's vertices at the last frame from the GLB equal R (c + K modes^T q) + r computed
    # here from the beam's own SurfaceMesh and the results' last sample (t = 0.2, K = 20 copy).
    model = flexsim.load(tmp_path / "model.toml")
    surf = model.bodies["blade"].sid.surface
    q = 20.0 * np.array([0.01 * np.sin(6.0), 0.002 * np.cos(6.0)])
    node = doc["nodes"][5]
    prim = doc["meshes"][node["mesh"]]["primitives"][0]
    anim = doc["animations"][0]
    vals = {ch["target"]["path"]: accessor(anim["samplers"][ch["sampler"]]["output"])
            for ch in anim["channels"] if ch["target"]["node"] == 5}
    mesh = doc["meshes"][node["mesh"]]
    w = vals["weights"].reshape(11, 2)[-1]
    # Weights are K q / s_k with the target scales s_k stored beside them.
    np.testing.assert_allclose(w * mesh["extras"]["targetScales"], q, rtol=1e-6)
    base = accessor(prim["attributes"]["POSITION"]).astype(float)
    targets = np.array([accessor(t["POSITION"]) for t in prim["targets"]], dtype=float)
    world = (base + np.einsum("k,kni->ni", w, targets)) @ quat_matrix(vals["rotation"][-1]).T
    world += vals["translation"][-1]
    expected = (surf.points + np.einsum("k,kni->ni", q, surf.modes)) @ rotation_z(3.0 * 0.2 * 2).T
    shift = np.asarray(vals["translation"][-1]) - np.array([0.5, 0.02, 0.0])
    np.testing.assert_allclose(world, expected + [0.5, 0.02, 0.0] + shift, atol=1e-5)
    assert np.linalg.norm(shift) > 0.1  # the exaggerated copy is drawn beside


def test_animate_rod_nodes_follow_sid(results, tmp_path):
    """Interpolated rod: mesh vertices on the rod axis at SID nodes move exactly as phi q."""
    import flexsim

    from flexsim.animation.animate import scene_from_results

    scene, up = scene_from_results(results)
    assert up == "y"
    rod = next(b for b in scene.bodies if b.label == "rod")
    sid = flexsim.load(tmp_path / "model.toml").bodies["rod"].sid
    for node in sid.nodes:
        d = np.linalg.norm(rod.geometry.points - node.position, axis=1)
        if d.min() < 1e-9:  # node on the mesh: exact
            i = int(np.argmin(d))
            np.testing.assert_allclose(rod.geometry.modes[:, i, :], node.phi.m0.T, atol=1e-9)


@pytest.mark.parametrize("fmt", ["pvd", "obj"])
def test_animate_pvd_and_obj(results, tmp_path, fmt, capsys):
    assert main(["animate", str(results), "--format", fmt, "--fps", "50"]) == 0
    out = tmp_path / ("model.pvd" if fmt == "pvd" else "model_obj")
    assert out.exists()
    assert (tmp_path / ("model.preview.png" if fmt == "pvd" else "model_obj.preview.png")).is_file()
    if fmt == "pvd":
        from flexsim.animation.export_pvd import read_pvd

        assert len(read_pvd(out)) == 11 * 3  # 0.2 s at 50 fps -> 11 frames, 3 bodies
    else:
        assert len(list(out.glob("frame_*.obj"))) == 11


def test_animate_errors(results, tmp_path, capsys):
    assert main(["animate", str(tmp_path / "missing.h5")]) == 1
    assert "missing.h5" in capsys.readouterr().err
    assert main(["animate", str(results), "--scale", "-1"]) == 1
    assert "deformation scale" in capsys.readouterr().err
    assert main(["animate", str(results), "--model", str(tmp_path / "nope.toml")]) == 1
    assert "nope.toml" in capsys.readouterr().err
    assert main(["animate", str(results), "--frames", "0"]) == 1
    assert "frames" in capsys.readouterr().err


def test_up_axis_from_gravity():
    from types import SimpleNamespace

    from flexsim.animation.build import up_axis

    def model(g):
        return SimpleNamespace(spec=SimpleNamespace(simulation=SimpleNamespace(gravity=g)))

    assert up_axis(model([0.0, 0.0, -9.81])) == "z"
    assert up_axis(model([0.0, -9.81, 0.0])) == "y"
    assert up_axis(model([0.0, 0.0, 0.0])) == "y"


def test_results_from_another_model(results, tmp_path, capsys):
    """The model now selects fewer rod modes than the results carry: a clear error."""
    text = (tmp_path / "model.toml").read_text()
    text = text.replace('sid = "rod.sid_fem"', 'sid = "rod.sid_fem"\nmodes = [1, 2]')
    (tmp_path / "model.toml").write_text(text)
    assert main(["animate", str(results)]) == 1
    err = capsys.readouterr().err
    assert "'rod' has 3 modal coordinates in the results but 2 modes in the model" in err


def test_model_file_gone_uses_the_stored_model(results, tmp_path, capsys):
    """The results hold the model's text: with the model file deleted the animation is made
    from the model as it was run (relative SID and mesh names resolved where it lived)."""
    (tmp_path / "model.toml").unlink()
    out = tmp_path / "gone.glb"
    assert main(["animate", str(results), "-o", str(out), "--frames", "3"]) == 0, capsys.readouterr().err
    assert parse_glb(out)  # a readable GLB


def test_model_built_in_code_can_be_animated(tmp_path, monkeypatch):
    """A run of ``Model.from_dict`` (no model file ever existed) is re-animated from the
    model text stored in its results."""
    import flexsim

    data = {"simulation": {"t_end": 0.05, "output_step": 0.01, "gravity": [0.0, -9.81, 0.0]},
            "bodies": {"bob": {"type": "rigid", "mass": 1.0, "inertia": [0.01, 0.01, 0.01],
                               "position": [0.5, 0.0, 0.0],
                               "shape": {"type": "box", "size": [0.1, 0.1, 0.1]}}},
            "joints": {"pin": {"type": "revolute", "body1": "world", "frame1": "origin",
                               "body2": "bob", "frame2": "origin", "axis": [0, 0, 1]}}}
    model = flexsim.Model.from_dict(data, base_dir=tmp_path)
    res = model.run(tmp_path / "code.results.h5", plot=False)
    assert res.ok, res.message
    out = tmp_path / "code.glb"
    assert main(["animate", str(res.results_path), "-o", str(out), "--frames", "3"]) == 0
    assert parse_glb(out)
