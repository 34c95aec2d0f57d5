"""Bad input to ``fembs`` (mesh, reduce, validate, info, convert): one clear error line, exit 1,
nothing half-written. Meshes are tiny structured tet4 boxes written with meshio (no gmsh)."""

from __future__ import annotations

import logging
from pathlib import Path

import meshio
import numpy as np
import pytest

from cli.fembs import main
from fembs_py.errors import MeshError
from fembs_py.mesh.check import signed_volumes
from fembs_py.mesh.model import SolidMesh, boundary_faces
from fembs_py.mesh.read import read_mesh
from fembs_py.mesh.write import write_mesh
from fembs_py.sid.io import read_sid, write_sid

LENGTH = 0.2  # m; 4 x 1 x 1 cubes of 0.05 m


def box_tets(nx: int = 4, h: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Points and positively oriented tet4 of nx cubes along x, each split into six tets."""
    g = np.array([[i, j, k] for i in range(nx + 1) for j in range(2) for k in range(2)], dtype=float)
    pts = g * h
    index = {tuple(p): n for n, p in enumerate(g.astype(int))}
    paths = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    tets = []
    for i in range(nx):
        for perm in paths:
            v = np.zeros(3, dtype=int)
            chain = [tuple(v + (i, 0, 0))]
            for axis in perm:
                v[axis] += 1
                chain.append(tuple(v + (i, 0, 0)))
            tets.append([index[c] for c in chain])
    tets = np.array(tets)
    neg = signed_volumes(pts, tets) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return pts, tets


def end_faces(pts: np.ndarray, tets: np.ndarray, x: float) -> np.ndarray:
    faces, _ = boundary_faces(tets)
    return faces[np.all(np.isclose(pts[faces][:, :, 0], x), axis=1)]


def write_msh(path: Path, groups: dict[str, int] | None = None, extra_cells=(), extra_points=None) -> Path:
    """A gmsh 2.2 file: volume 'material:steel' (tag 1), surfaces root (2) and tip (3) at the ends.

    ``groups`` renames the physical groups: {name: tag}; ``extra_cells`` are (type, data, tag).
    """
    pts, tets = box_tets()
    if extra_points is not None:
        pts = np.vstack([pts, extra_points])
    names = groups or {"material:steel": 1, "interface:root": 2, "interface:tip": 3}
    dims = {1: 3, 2: 2, 3: 2, 4: 1}
    root, tip = end_faces(pts, tets, 0.0), end_faces(pts, tets, LENGTH)
    cells = [("triangle", np.vstack([root, tip])), ("tetra", tets)]
    phys = [np.r_[np.full(len(root), 2), np.full(len(tip), 3)], np.full(len(tets), 1)]
    for kind, data, tag in extra_cells:
        cells.append((kind, np.asarray(data)))
        phys.append(np.full(len(data), tag))
    m = meshio.Mesh(pts, cells, cell_data={"gmsh:physical": phys, "gmsh:geometrical": phys},
                    field_data={k: np.array([t, dims[t]]) for k, t in names.items()})
    meshio.write(path, m, file_format="gmsh22", binary=False)
    return path


def error_line(capsys) -> str:
    """The one line on stderr (and no traceback)."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def files(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


@pytest.fixture(scope="module")
def box(tmp_path_factory) -> Path:
    return write_msh(tmp_path_factory.mktemp("box") / "box.msh")


@pytest.fixture(scope="module")
def box_sid(box) -> Path:
    out = box.with_name("box.sid.h5")
    assert main(["reduce", str(box), "--modes", "2", "--no-validate", "-o", str(out)]) == 0
    return out


# ---- meshes -------------------------------------------------------------------------------------

def test_hexahedra_beside_tets_are_not_dropped_silently(tmp_path, capsys):
    hexa = np.arange(8)[None] + 20  # a separate cube; its mass would simply vanish
    extra = np.array([[x, y, z] for x in (1.0, 1.1) for y in (0, .1) for z in (0, .1)])
    path = write_msh(tmp_path / "mixed.msh", extra_cells=[("hexahedron", hexa, 1)], extra_points=extra)
    assert main(["reduce", str(path), "--no-validate", "-o", str(tmp_path / "x.sid.h5")]) == 1
    assert "unsupported solid elements (1 hexahedron); expected only tetrahedra" in error_line(capsys)
    assert files(tmp_path) == ["mixed.msh"]


def test_interface_group_without_triangles(tmp_path, capsys):
    groups = {"material:steel": 1, "interface:root": 2, "interface:tip": 3, "interface:edge": 4}
    path = write_msh(tmp_path / "edge.msh", groups, extra_cells=[("line", [[0, 1]], 4)])
    assert main(["reduce", str(path), "--frame", "edge", "--no-validate"]) == 1
    assert "physical group 'interface:edge' (dimension 1) has no surface triangles" in error_line(capsys)


def test_misspelt_interface_prefix_is_reported(tmp_path, caplog):
    path = write_msh(tmp_path / "typo.msh", {"material:steel": 1, "interface:root": 2, "interfce:tip": 3})
    with caplog.at_level(logging.WARNING):
        mesh = read_mesh(path)
    assert list(mesh.interfaces) == ["root"]
    assert "['interfce:tip'] ignored: not named 'interface:<name>'" in caplog.text


@pytest.mark.parametrize("suffix,fmt", [(".msh", "gmsh"), (".inp", "abaqus"), (".bdf", "nastran")])
def test_empty_mesh_file(tmp_path, capsys, suffix, fmt):
    path = tmp_path / f"empty{suffix}"
    path.touch()
    assert main(["reduce", str(path)]) == 1
    assert f"{path}: empty file; expected a mesh in {fmt} format" in error_line(capsys)
    assert files(tmp_path) == [path.name]


def test_directory_instead_of_mesh(tmp_path, capsys):
    d = tmp_path / "meshes.msh"
    d.mkdir()
    assert main(["reduce", str(d)]) == 1
    assert f"{d}: is a directory; expected a mesh file" in error_line(capsys)


def test_missing_mesh_in_missing_directory_names_the_mesh(tmp_path, capsys):
    assert main(["reduce", str(tmp_path / "no" / "where.msh")]) == 1
    assert "where.msh: no such mesh file" in error_line(capsys)


def test_nastran_property_without_mat1(tmp_path, capsys):
    pts, tets = box_tets()
    faces = end_faces(pts, tets, 0.0)
    mesh = SolidMesh(pts, tets, np.zeros(len(tets)), ("custom",), {"root": np.unique(faces)})
    path = write_mesh(mesh, tmp_path / "nomat.bdf")  # PSOLID without MAT1: 'custom' has no values
    assert main(["reduce", str(path), "--no-validate"]) == 1
    assert "Nastran property 1 ('pid1') has no PSOLID -> MAT1 card chain" in error_line(capsys)


def test_nan_coordinate_is_named_not_a_singular_matrix(tmp_path, capsys):
    pts, tets = box_tets()
    pts[5, 1] = np.nan
    mesh = SolidMesh(pts, tets, np.zeros(len(tets)), ("steel",), {"root": np.unique(end_faces(pts, tets, 0.0))})
    path = write_mesh(mesh, tmp_path / "nan.inp")
    assert main(["reduce", str(path), "--no-validate"]) == 1
    assert f"{path}: 1 node(s) with non-finite coordinates (nan or inf): ids 6" in error_line(capsys)


def test_node_set_with_an_undefined_node(tmp_path, capsys):
    pts, tets = box_tets()
    mesh = SolidMesh(pts, tets, np.zeros(len(tets)), ("steel",), {"root": np.unique(end_faces(pts, tets, 0.0))})
    path = write_mesh(mesh, tmp_path / "set.inp")
    path.write_text(path.read_text() + "*NSET, NSET=interface_tip\n99999,\n")
    assert main(["reduce", str(path), "--no-validate"]) == 1
    assert "refers to node or set id 99999, which the file does not define" in error_line(capsys)


# ---- reduce options -----------------------------------------------------------------------------

@pytest.mark.parametrize("argv,message", [
    (["--material", "1,2"], "material '1,2': expected three numbers E,NU,RHO (SI), got 2 values"),
    (["--material", "inf,0.3,7850"], "need finite E > 0"),
    (["--fmax", "inf"], "--fmax must be a positive, finite frequency in Hz, got inf"),
    (["--fmax", "nan"], "--fmax must be a positive, finite frequency"),
    (["--modes", "0"], "--modes must be a positive number of modes, got 0"),
    (["--modes", "-3"], "--modes must be a positive number of modes, got -3"),
    (["--damping", "2"], "expected 0 <= zeta <= 1, got 2.0"),
    (["--damping", "nan"], "expected 0 <= zeta <= 1, got nan"),
    (["--nodes", "-1"], "--nodes must be a count >= 0, got -1"),
    (["--nodes", "100000"], "--nodes 100000: "),
    (["--fixed-modes", "0"], "--fixed-modes must be a positive number of interior vectors, got 0"),
    (["--frm", "tip", "--cutoff", "inf"], "--cutoff must be a positive frequency in Hz, got inf"),
])
def test_reduce_option_errors(box, tmp_path, capsys, argv, message):
    out = tmp_path / "x.sid.h5"
    assert main(["reduce", str(box), "--no-validate", "-o", str(out)] + argv) == 1
    assert message in error_line(capsys)
    assert files(tmp_path) == []


def test_too_many_output_nodes_names_the_available_count(box, capsys):
    assert main(["reduce", str(box), "--nodes", "100000", "--no-validate"]) == 1
    # 4 x 1 x 1 cubes: every one of the 5 x 2 x 2 grid points is on the surface
    assert f"{box} has only 20 surface vertex nodes to choose from" in error_line(capsys)


@pytest.mark.parametrize("name,message", [
    ("nodir/x.sid.h5", "cannot write the SID file: the directory"),
    ("x", "unknown SID file type"),
    ("x.txt", "unknown SID file type"),
])
def test_bad_output_is_rejected_before_any_work(box, tmp_path, capsys, name, message):
    out = tmp_path / name
    # an unknown material would fail later: the output error must come first
    assert main(["reduce", str(box), "--material", "cheese", "-o", str(out)]) == 1
    line = error_line(capsys)
    assert message in line and str(out) in line and ".tmp" not in line
    assert capsys.readouterr().out == "" and files(tmp_path) == []


# ---- SID files ----------------------------------------------------------------------------------

@pytest.mark.parametrize("command", [["info"], ["info", "--check"], ["convert"]])
def test_directory_instead_of_sid(tmp_path, capsys, command):
    d = tmp_path / "d.sid.h5"
    d.mkdir()
    argv = command + [str(d)] + ([str(tmp_path / "y.SID_FEM")] if command == ["convert"] else [])
    assert main(argv) == 1
    assert f"{d}: is a directory; expected a SID file" in error_line(capsys)
    assert files(tmp_path) == ["d.sid.h5"]


def test_convert_into_missing_directory_names_the_target(box_sid, tmp_path, capsys):
    out = tmp_path / "nodir" / "y.SID_FEM"
    assert main(["convert", str(box_sid), str(out)]) == 1
    assert f"{out}: cannot write the SID file: the directory {str(out.parent)!r} does not exist" in error_line(capsys)


def test_convert_onto_a_directory_leaves_no_temporary(box_sid, tmp_path, capsys):
    target = tmp_path / "y.sid.h5"
    target.mkdir()
    assert main(["convert", str(box_sid), str(target)]) == 1
    assert f"{target}: is a directory; expected the name of a SID file to write" in error_line(capsys)
    assert files(tmp_path) == ["y.sid.h5"]


def test_convert_onto_itself_is_refused_and_keeps_the_file(box_sid, tmp_path, capsys):
    """An output that is the command's input is refused (issue 13.3), also by another name."""
    path = tmp_path / "same.sid.h5"
    path.write_bytes(box_sid.read_bytes())
    before = path.read_bytes()
    for output in (path, tmp_path / "." / "same.sid.h5"):
        assert main(["convert", str(path), str(output)]) == 1
        assert (f"{output}: refusing to write the SID file over the input SID file ({path}); choose another "
                "output name") in error_line(capsys)
    assert path.read_bytes() == before and read_sid(path).nq == 2 and files(tmp_path) == ["same.sid.h5"]


def test_ascii_sid_with_a_byte_order_mark_reads(box_sid, tmp_path, capsys):
    plain = tmp_path / "plain.SID_FEM"
    assert main(["convert", str(box_sid), str(plain)]) == 0
    bom = tmp_path / "bom.SID_FEM"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())  # as saved by some Windows editors
    assert main(["info", str(bom)]) == 0
    assert read_sid(bom).nq == read_sid(plain).nq == 2


@pytest.mark.parametrize("rtol", ["-1", "nan", "0"])
def test_info_check_rtol_must_be_positive(box_sid, capsys, rtol):
    assert main(["info", "--check", "--rtol", rtol, str(box_sid)]) == 1
    assert "--rtol must be a positive relative tolerance" in error_line(capsys)


def test_write_sid_of_a_non_sid(tmp_path):
    with pytest.raises(TypeError, match="expected a SID, got NoneType"):
        write_sid(tmp_path / "x.sid.h5", None)
    assert files(tmp_path) == []


# ---- validate -----------------------------------------------------------------------------------

@pytest.mark.parametrize("argv,message", [
    (["--rtol", "-1"], "--rtol must be a positive relative tolerance, got -1.0"),
    (["--rtol", "nan"], "--rtol must be a positive relative tolerance, got nan"),
    (["--spin", "0,0,1", "--nfreq", "0"], "--nfreq must be a positive number of frequencies, got 0"),
])
def test_validate_option_errors(box, box_sid, capsys, argv, message):
    assert main(["validate", str(box), str(box_sid)] + argv) == 1
    assert message in error_line(capsys)


def test_validate_against_another_mesh_warns(box_sid, tmp_path, caplog, capsys):
    other = tmp_path / "other.msh"
    other.write_text(box_sid.with_name("box.msh").read_text() + "\n")  # same body, different bytes
    with caplog.at_level(logging.WARNING):
        main(["validate", str(other), str(box_sid)])
    assert f"{other} is not the mesh {box_sid} was reduced from" in caplog.text


# ---- mesh ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv,message", [
    (["--size", "-1"], "--size must be a positive element size in m, got -1.0"),
    (["--size", "0"], "--size must be a positive element size in m, got 0.0"),
    (["--material", "cheese"], "--material: unknown material 'cheese'"),
    (["-o", "{tmp}/b.inp"], "fembs mesh writes gmsh .msh files; expected a name ending in .msh"),
    (["-o", "{tmp}/b"], "fembs mesh writes gmsh .msh files"),
    (["-o", "{tmp}/dir.msh"], "dir.msh: is a directory"),
])
def test_mesh_option_errors(tmp_path, capsys, argv, message):
    (tmp_path / "dir.msh").mkdir()
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    out = ["-o", str(tmp_path / "b.msh")] if "-o" not in argv else []
    assert main(["mesh", "bar"] + out + argv) == 1
    assert message in error_line(capsys)
    assert files(tmp_path) == ["dir.msh"]


def test_example_builder_rejects_a_bad_size(tmp_path):
    from fembs_py.mesh.examples import bar

    with pytest.raises(MeshError, match="element size must be a positive length in m, got -1"):
        bar(tmp_path / "b.msh", size=-1.0)
    assert files(tmp_path) == []
