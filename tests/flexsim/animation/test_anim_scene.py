"""Exact modal displacement, world kinematics of the scene, exaggeration, resampling, geometry."""

from __future__ import annotations

import numpy as np
import pytest
from anim_helpers import bar_modes, bar_surface, rotation_z

from flexsim.animation.exact import modal_displacement, surface_displacement
from flexsim.animation.geometry import hull_geometry, shape_geometry, sid_geometry
from flexsim.animation.scene import BodyMotion, Scene, resample_scene, resampled_times
from flexsim.errors import FlexsimError, ModelFileError


def test_exact_displacement_equals_analytic_field():
    from fembs_py.sid.model import SurfaceMesh

    pts, tri = bar_surface(2)
    surface = SurfaceMesh(pts, tri, bar_modes(pts))
    q = np.array([[0.3, -1.2, 0.7], [0.0, 0.0, 0.0], [1.0, 2.0, -3.0]])
    got = surface_displacement(surface, q)
    # Independent reference: the analytic fields evaluated with the combined amplitudes.
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    for f in range(3):
        a, b, c = q[f]
        ux = -z * a * 0.2 * x - y * b * 0.05 * np.pi * np.cos(0.5 * np.pi * x)
        uy = b * 0.1 * np.sin(0.5 * np.pi * x) - c * z * x
        uz = a * 0.1 * x**2 + c * y * x
        np.testing.assert_allclose(got[f], np.column_stack([ux, uy, uz]), atol=1e-15)
    with pytest.raises(FlexsimError, match="modal coordinates must be"):
        modal_displacement(surface.modes, np.zeros(4))


def test_world_vertices_rigid_and_flexible(bar_scene):
    bar, box = bar_scene.bodies
    f = 5
    t = bar_scene.time[f]
    # Rigid box: x = R(-2t) c + (1.2, 0, 0), written out with cos/sin.
    c, s = np.cos(-2 * t), np.sin(-2 * t)
    p = box.geometry.points
    expected = np.column_stack([c * p[:, 0] - s * p[:, 1] + 1.2, s * p[:, 0] + c * p[:, 1], p[:, 2]])
    np.testing.assert_allclose(box.world_vertices()[f], expected, atol=1e-14)
    # Flexible bar: x = R (c + Phi q) + r.
    local = bar.geometry.points + np.einsum("k,kni->ni", bar.motion.q[f], bar_modes(bar.geometry.points))
    expected = local @ rotation_z(2 * t).T + bar.motion.position[f]
    np.testing.assert_allclose(bar.world_vertices()[f], expected, atol=1e-14)


def test_exaggeration_beside_and_over(bar_scene):
    k = 20.0
    beside = bar_scene.with_exaggeration(k)
    assert len(beside.bodies) == 4
    shift = beside.bodies[2].offset
    assert np.count_nonzero(shift) == 1 and shift.max() > 0
    bar, copy = beside.bodies[0], beside.bodies[2]
    assert copy.color != bar.color and copy.label == "bar x20"
    # The copy's elastic displacement is K times the in-scale one, its frame motion shifted.
    np.testing.assert_allclose(copy.displacement(), k * bar.displacement(), rtol=1e-14)
    rigid_part = copy.world_vertices() - np.einsum("fij,fnj->fni", bar.motion.rotation, copy.displacement())
    in_scale = bar.world_vertices() - np.einsum("fij,fnj->fni", bar.motion.rotation, bar.displacement())
    np.testing.assert_allclose(rigid_part, in_scale + shift, atol=1e-13)
    # The in-scale copies of rigid bodies do not overlap the originals when drawn beside.
    lo0, hi0 = bar_scene.bounds()
    v = np.concatenate([b.world_vertices() for b in beside.bodies[2:]], axis=1)
    axis = np.flatnonzero(shift)[0]
    assert v[..., axis].min() > hi0[axis] - 1e-9 or v[..., axis].max() < lo0[axis]
    over = bar_scene.with_exaggeration(k, placement="over")
    assert [b.label for b in over.bodies] == ["bar", "box", "bar x20"]
    np.testing.assert_array_equal(over.bodies[2].offset, np.zeros(3))
    assert bar_scene.with_exaggeration(1.0) is bar_scene
    with pytest.raises(FlexsimError, match="positive"):
        bar_scene.with_exaggeration(-2.0)
    with pytest.raises(FlexsimError, match="placement"):
        bar_scene.with_exaggeration(2.0, placement="under")


def test_resampling_interpolates_motion(bar_scene):
    times = resampled_times(bar_scene.time, frames=5)
    np.testing.assert_allclose(times, np.linspace(0, 0.4, 5))
    np.testing.assert_allclose(resampled_times(bar_scene.time, fps=10.0), np.arange(5) * 0.1, atol=1e-15)
    mid = resample_scene(bar_scene, np.array([0.025, 0.125]))
    bar = mid.bodies[0].motion
    # Rotation about z by 2t: slerp between samples is exact for a constant rate.
    np.testing.assert_allclose(bar.rotation, rotation_z(2 * np.array([0.025, 0.125])), atol=1e-12)
    np.testing.assert_allclose(bar.position[:, 0], 0.2 * np.array([0.025, 0.125]), atol=1e-15)
    with pytest.raises(FlexsimError, match="outside the recorded"):
        bar_scene.bodies[0].motion.resample(np.array([1.0]))
    with pytest.raises(FlexsimError, match="not both"):
        resampled_times(bar_scene.time, frames=3, fps=2.0)


def test_motion_and_scene_shape_errors(bar_scene):
    with pytest.raises(FlexsimError, match="body motion"):
        BodyMotion(np.zeros(3), np.zeros((2, 3)), np.zeros((3, 3, 3)), np.zeros((3, 0)))
    with pytest.raises(FlexsimError, match="frames"):
        Scene(bar_scene.time[:3], bar_scene.bodies)


def test_rigid_shapes(tmp_path):
    box = shape_geometry("b", {"type": "box", "size": [0.2, 0.1, 0.05], "center": [0.1, 0, 0]})
    np.testing.assert_allclose(box.points.min(axis=0), [0.0, -0.05, -0.025])
    np.testing.assert_allclose(box.points.max(axis=0), [0.2, 0.05, 0.025])
    cyl = shape_geometry("c", {"type": "cylinder", "radius": 0.01, "length": 0.3, "axis": [1, 0, 0]})
    np.testing.assert_allclose(np.ptp(cyl.points, axis=0), [0.3, 0.02, 0.02], atol=1e-3)
    sph = shape_geometry("s", {"type": "sphere", "radius": 0.05})
    np.testing.assert_allclose(np.linalg.norm(sph.points, axis=1), 0.05, rtol=1e-12)
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    mesh = shape_geometry("m", {"mesh": "tri.obj"}, tmp_path)
    np.testing.assert_array_equal(mesh.points[1], [1, 0, 0])
    assert mesh.triangles.shape == (2, 3)
    with pytest.raises(ModelFileError, match="shape type must be"):
        shape_geometry("x", {"type": "cone"})
    with pytest.raises(ModelFileError, match="radius"):
        shape_geometry("x", {"type": "sphere", "radius": -1})
    with pytest.raises(FlexsimError, match="not found"):
        shape_geometry("x", {"mesh": "missing.obj"}, tmp_path)


class _FakeSID:
    """Just what the geometry needs of a SID: nodes with position and phi, a surface."""

    def __init__(self, nodes, phi, surface=None, psi=None):
        from types import SimpleNamespace

        self.name = "fake"
        self.surface = surface
        psi = np.zeros_like(phi) if psi is None else psi
        self.nodes = tuple(SimpleNamespace(position=p, phi=SimpleNamespace(m0=f.T), psi=SimpleNamespace(m0=r.T))
                           for p, f, r in zip(nodes, phi, psi))


def test_sid_geometry_paths(tmp_path):
    pts, tri = bar_surface(2)
    nodes, _ = bar_surface(1)
    phi = bar_modes(nodes).transpose(1, 0, 2)  # (n, nq, 3)
    obj = tmp_path / "bar.obj"
    obj.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in pts)
                   + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tri))
    g = sid_geometry("bar", _FakeSID(nodes, phi), obj)
    assert g.source == "kelvinlet" and g.modes.shape == (3, len(pts), 3)
    # At mesh vertices that are SID nodes, the interpolated modes are the nodes' phi exactly.
    d = np.linalg.norm(pts[:, None] - nodes[None], axis=2)
    at_node = np.flatnonzero(d.min(axis=1) < 1e-12)
    assert len(at_node) == len(nodes)
    # Round-off of the 78 x 78 solve: ~1e-12 on modes of order 0.1 m.
    np.testing.assert_allclose(g.modes[:, at_node], bar_modes(pts[at_node]), atol=1e-10)
    hull = hull_geometry("bar", _FakeSID(nodes, phi))
    assert hull.source == "nodes"
    np.testing.assert_allclose(hull.modes, bar_modes(hull.points), atol=1e-15)
    # Collinear nodes (a beam axis): an octagonal tube around them, 2 % of their length
    # across, with rings at and between the nodes that follow the nodes' bending.
    line_nodes = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    line_phi = np.zeros((3, 1, 3))
    line_phi[:, 0, 2] = [0.0, 0.05, 0.2]  # (n, nq, 3): z displacement
    tube = sid_geometry("line", _FakeSID(line_nodes, line_phi))
    assert tube.source == "kelvinlet" and len(tube.points) == 13 * 8  # 2 gaps x 6 + 1 rings
    assert np.ptp(tube.points[:, 0]) == pytest.approx(2.0)
    np.testing.assert_allclose(np.linalg.norm(tube.points[:, 1:], axis=1), 0.02, rtol=1e-12)
    # Rings 0.02 off the axis at the nodes move almost as the nodes (the kernel is smooth
    # over the node spacing 1, so a 1 % offset changes the value by well under 10 %).
    for x, w in zip((0.0, 1.0, 2.0), (0.0, 0.05, 0.2)):
        at = np.abs(tube.points[:, 0] - x) < 1e-9
        np.testing.assert_allclose(tube.modes[0, at, 2], w, atol=0.02 * 0.2)
    plate_nodes = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 0.0]])
    sheet = sid_geometry("sheet", _FakeSID(plate_nodes, np.ones((5, 1, 3))))
    assert sheet.source == "nodes" and len(sheet.triangles) == 4
    with pytest.raises(FlexsimError, match="coincide"):
        sid_geometry("point", _FakeSID(np.zeros((2, 3)), np.zeros((2, 1, 3))))


def test_tube_of_beam_nodes_follows_their_rotations():
    # Axis nodes that carry rotations (a beam): the rings are rigid cross-sections,
    # u = phi + psi x r. Mode 1: torsion theta_x = x / 2 (no translation): the tube twists,
    # a vertex at r moves by theta x r exactly at the node stations (1e-12: the Kelvinlet
    # solve reproduces the node data to roundoff). Mode 2: bending w = x^2 / 4, slope
    # theta_y = -x / 2: rings at the nodes turn with the slope as well as translate.
    line_nodes = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    x = line_nodes[:, 0]
    phi = np.zeros((3, 2, 3))
    psi = np.zeros((3, 2, 3))
    psi[:, 0, 0] = x / 2
    phi[:, 1, 2] = x ** 2 / 4
    psi[:, 1, 1] = -x / 2
    tube = sid_geometry("beam", _FakeSID(line_nodes, phi, psi=psi))
    for j, xj in enumerate(x):
        at = np.abs(tube.points[:, 0] - xj) < 1e-9
        r = tube.points[at] - line_nodes[j]
        np.testing.assert_allclose(tube.modes[0, at], np.cross(psi[j, 0], r), atol=1e-12)
        np.testing.assert_allclose(tube.modes[1, at], phi[j, 1] + np.cross(psi[j, 1], r), atol=1e-12)
    # between the nodes the twist is interpolated smoothly: monotone along the axis
    twist = np.linalg.norm(tube.modes[0], axis=1) / 0.01
    order = np.argsort(tube.points[:, 0])
    assert np.all(np.diff(twist[order][::8]) >= -1e-9)


def test_stored_model_whose_sid_is_gone_is_a_clear_results_error(tmp_path):
    # the results' model file is gone and the model text stored in them names a SID that is
    # gone too: the error names the results file and asks for the model, not a NameError
    from types import SimpleNamespace

    from flexsim.animation.build import load_model_for
    from flexsim.errors import ResultsError

    text = """
[simulation]
t_end = 0.1
[bodies.rod]
type = "modal"
sid = "missing.sid.h5"
[joints.pin]
type = "revolute"
body1 = "world"
body2 = "rod"
axis = [0.0, 0.0, 1.0]
"""
    motion = SimpleNamespace(path=tmp_path / "run.results.h5", model_path=tmp_path / "model.toml",
                             model_toml=text)
    with pytest.raises(ResultsError, match=r"run\.results\.h5: the model stored in the results cannot "
                                           r"be loaded \(.*missing\.sid\.h5.*\); give the model file explicitly"):
        load_model_for(motion)
