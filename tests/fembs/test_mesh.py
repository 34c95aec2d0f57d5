"""Mesh readers (gmsh 2.2/4.1, Abaqus, Nastran) and the pre-assembly checks."""

from pathlib import Path

import numpy as np
import pytest

from fembs_py.errors import MeshError
from fembs_py.fe import build_fe_model
from fembs_py.mesh import SolidMesh, check_mesh, read_mesh
from fembs_py.mesh.examples import bar, plate
from fembs_py.mesh.model import surface_triangles


def test_gmsh_22_and_41_read_the_same(tmp_path):
    a = read_mesh(bar(tmp_path / "a.msh", size=0.05, width=0.05, height=0.05, msh_version=4.1))
    b = read_mesh(bar(tmp_path / "b.msh", size=0.05, width=0.05, height=0.05, msh_version=2.2))
    assert a.n_nodes == b.n_nodes and a.n_elements == b.n_elements and a.order == 2
    np.testing.assert_allclose(np.sort(a.points, axis=0), np.sort(b.points, axis=0))
    assert a.material_names == b.material_names == ("steel",)
    for k in ("root", "tip"):
        assert len(a.interfaces[k]) == len(b.interfaces[k])
        # the root patch is exactly the nodes on x = 0
        pts = a.points[a.interfaces[k]]
        assert np.ptp(pts[:, 0]) < 1e-12


def test_abaqus_node_and_element_sets(bar_msh, tmp_path):
    import meshio

    m = read_mesh(bar_msh)
    meshio.Mesh(m.points, [("tetra10", m.tets)],
                point_sets={"interface_root": m.interfaces["root"], "interface_tip": m.interfaces["tip"],
                            "ALL": np.arange(m.n_nodes)},
                cell_sets={"material_steel": [np.arange(m.n_elements)]}).write(tmp_path / "bar.inp")
    r = read_mesh(tmp_path / "bar.inp")
    assert set(r.interfaces) == {"root", "tip"}  # prefixed sets win; "ALL" is not an interface
    assert r.material_names == ("steel",)
    assert len(r.interfaces["tip"]) == len(m.interfaces["tip"])
    fe = build_fe_model(r)
    assert fe.mass == pytest.approx(7850 * 1.0 * 0.04 * 0.04, rel=1e-10)


def _write_bdf(path, m, sets):
    lines = ["$ test deck", "BEGIN BULK"]
    for i, p in enumerate(m.points):
        lines.append(f"GRID,{i + 101},,{p[0]:.12e},{p[1]:.12e},{p[2]:.12e}")
    for e, t in enumerate(m.tets):
        ids = ",".join(str(int(v) + 101) for v in t)
        lines.append(f"CTETRA,{e + 1},7,{ids}")
    for k, (name, nodes) in enumerate(sets.items(), start=1):
        lines.append(f'$HMNAME SETS {k}"{name}"')
        lines.append(f"SET1,{k}," + ",".join(str(int(v) + 101) for v in nodes))
    lines.append("ENDDATA")
    path.write_text("\n".join(lines) + "\n")


def test_nastran_set1_and_property_ids(bar_msh, tmp_path):
    m = read_mesh(bar_msh)
    _write_bdf(tmp_path / "bar.bdf", m, {"interface:root": m.interfaces["root"], "tip": m.interfaces["tip"]})
    r = read_mesh(tmp_path / "bar.bdf")
    assert set(r.interfaces) == {"root", "tip"}
    assert r.material_names == ("pid7",)
    assert r.node_ids.min() == 101
    np.testing.assert_allclose(r.points[r.interfaces["tip"]][:, 0], 1.0)
    with pytest.raises(Exception, match="pid7"):
        build_fe_model(r)  # pid7 is no table material
    assert build_fe_model(r, material="steel").mass == pytest.approx(12.56, rel=1e-10)


def _small(mesh: SolidMesh, tets=None, materials=None, interfaces=None):
    return SolidMesh(mesh.points, mesh.tets if tets is None else tets,
                     mesh.materials if materials is None else materials, mesh.material_names,
                     mesh.interfaces if interfaces is None else interfaces, node_ids=mesh.node_ids,
                     element_ids=mesh.element_ids, source="test.msh")


def test_inverted_element_names_its_id(bar_msh):
    m = read_mesh(bar_msh)
    t = m.tets.copy()
    t[5, [1, 2]] = t[5, [2, 1]]  # swap two vertices: negative volume
    t[5, [4, 6]] = t[5, [6, 4]]  # keep the mid-edge nodes on their (swapped) edges
    t[5, [8, 9]] = t[5, [9, 8]]
    # named by the file's element id (the gmsh element tag), not the position among the tets
    assert m.element_ids[5] != 6
    with pytest.raises(MeshError, match=rf"1 inverted element\(s\).*ids {m.element_ids[5]}\b"):
        check_mesh(_small(m, tets=t))


def test_degenerate_element(bar_msh):
    m = read_mesh(bar_msh)
    pts = m.points.copy()
    t = m.tets.copy()
    t[3, 3] = t[3, 0]  # collapse a vertex onto another
    with pytest.raises(MeshError, match=r"degenerate element.*ids 4\b"):  # no element_ids given: 1-based
        check_mesh(SolidMesh(pts, t, m.materials, m.material_names, m.interfaces, source="x"))


def test_wrong_tet10_node_order_detected(bar_msh):
    m = read_mesh(bar_msh)
    t = m.tets.copy()
    t[:, [4, 9]] = t[:, [9, 4]]
    with pytest.raises(MeshError, match="mid-edge nodes are not on their edges"):
        check_mesh(_small(m, tets=t))


def test_missing_material_and_empty_interface(bar_msh):
    m = read_mesh(bar_msh)
    mats = m.materials.copy()
    mats[[0, 7]] = -1
    with pytest.raises(MeshError, match=rf"2 element\(s\) have no material.*ids {m.element_ids[0]}, "
                                        rf"{m.element_ids[7]}\b"):
        check_mesh(_small(m, materials=mats))
    check_mesh(_small(m, materials=mats), require_material=False)  # --material covers them
    with pytest.raises(MeshError, match="interface 'hole' has no nodes"):
        check_mesh(_small(m, interfaces={**m.interfaces, "hole": np.zeros(0, dtype=int)}))


def test_disconnected_parts(bar_msh):
    m = read_mesh(bar_msh)
    n = m.n_nodes
    pts = np.vstack([m.points, m.points + [0, 1.0, 0]])
    tets = np.vstack([m.tets, m.tets + n])
    two = SolidMesh(pts, tets, np.zeros(len(tets)), ("steel",), {}, source="two.msh")
    with pytest.raises(MeshError, match="2 disconnected parts"):
        check_mesh(two)


def test_unknown_file_and_format(tmp_path):
    with pytest.raises(MeshError, match="no such mesh file"):
        read_mesh(tmp_path / "none.msh")
    (tmp_path / "x.stl").write_text("solid\n")
    with pytest.raises(MeshError, match="unknown mesh format '.stl'"):
        read_mesh(tmp_path / "x.stl")
    (tmp_path / "bad.msh").write_text("garbage\n")
    with pytest.raises(MeshError, match="cannot read as gmsh mesh"):
        read_mesh(tmp_path / "bad.msh")


def test_surface_is_closed_and_outward(bar_fe):
    """Each edge of the closed boundary is shared by exactly two triangles, and the
    divergence theorem with outward normals gives the volume (1 m x 40 mm x 40 mm)."""
    tris = surface_triangles(bar_fe.mesh.tets)
    p = bar_fe.mesh.points
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    vol = np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0
    assert vol == pytest.approx(1.0 * 0.04 * 0.04, rel=1e-12)
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_order_conversion_round_trip(bar_msh):
    m = read_mesh(bar_msh)
    lin = m.to_linear()
    assert lin.order == 1 and lin.n_nodes < m.n_nodes
    quad = lin.to_quadratic()
    assert quad.n_nodes == m.n_nodes and quad.order == 2
    assert len(quad.interfaces["tip"]) == len(m.interfaces["tip"])


def test_plate_example_has_four_hole_interfaces(tmp_path):
    m = read_mesh(plate(tmp_path / "p.msh", size=0.03))
    assert sorted(m.interfaces) == ["c1", "c2", "c3", "c4"]
    assert m.material_names == ("aluminium",)


@pytest.mark.parametrize("suffix", [".inp", ".bdf"])
def test_write_read_round_trip_keeps_groups_and_material(bar_msh, tmp_path, suffix):
    """write_mesh -> read_mesh: same nodes, elements, interfaces; Nastran carries the material
    values through PSOLID -> MAT1 ('E,NU,RHO'), so the mass is the steel one without --material."""
    from fembs_py.mesh.write import write_mesh

    m = read_mesh(bar_msh)
    r = read_mesh(write_mesh(m, tmp_path / f"bar{suffix}"))
    assert r.n_nodes == m.n_nodes and r.n_elements == m.n_elements
    assert {k: len(v) for k, v in r.interfaces.items()} == {k: len(v) for k, v in m.interfaces.items()}
    assert build_fe_model(r).mass == pytest.approx(7850 * 1.0 * 0.04 * 0.04, rel=1e-10)


def test_write_unknown_format(bar_msh, tmp_path):
    from fembs_py.mesh.write import write_mesh

    with pytest.raises(MeshError, match="cannot write mesh format '.vtk'"):
        write_mesh(read_mesh(bar_msh), tmp_path / "x.vtk")
    assert not list(tmp_path.iterdir())  # no half-written or temporary file left


MESHES = Path(__file__).resolve().parents[2] / "meshes"


@pytest.mark.parametrize("name", ["bar.msh", "conrod.msh", "piston_rod.msh", "plate.msh"])
def test_shipped_meshes_pass_the_checks(name):
    m = read_mesh(MESHES / name)
    check_mesh(m)
    assert m.order == 2 and len(m.interfaces) >= 2 and all(len(v) > 10 for v in m.interfaces.values())
    assert (MESHES / name).stat().st_size < 3e6


def test_shipped_piston_rod_is_the_same_in_three_formats():
    """meshes/piston_rod.{msh,inp,bdf}: same nodes, elements and interface patches (~15.5k DOFs,
    like the paper's 15,492-DOF piston rod)."""
    ref = read_mesh(MESHES / "piston_rod.msh")
    assert 15000 < ref.n_dofs < 16000
    for suffix in (".inp", ".bdf"):
        m = read_mesh(MESHES / f"piston_rod{suffix}")
        np.testing.assert_allclose(m.points, ref.points, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(m.tets, ref.tets)
        for k, v in ref.interfaces.items():
            np.testing.assert_array_equal(m.interfaces[k], v)
