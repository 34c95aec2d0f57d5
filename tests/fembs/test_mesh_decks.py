"""Decks from other FE codes (issue 14 items 2, 6, 11, 12-14; issue 22 item 2).

meshes/block_mm.{inp,bdf} are written by hand in mm-t-s (materials, sections, couplings, half
the tets clockwise); the same part is built here with gmsh's API in SI.
"""

from pathlib import Path

import numpy as np
import pytest

from fembs_py.errors import MaterialError, MeshError, ReductionError
from fembs_py.fe import build_fe_model
from fembs_py.mesh import SolidMesh, read_mesh
from fembs_py.mesh.check import signed_volumes
from fembs_py.mesh.model import TET_FACES, boundary_faces
from fembs_py.mesh.read import unit_factors, warn_units
from fembs_py.reduction import ReductionOptions, reduce_model
from fembs_py.reduction.pipeline import run_reduce

MESHES = Path(__file__).resolve().parents[2] / "meshes"
BLOCK = {".inp": MESHES / "block_mm.inp", ".bdf": MESHES / "block_mm.bdf"}


def _block_points_and_tets():
    """The hand decks' nodes (SI) and tets (file order, half of them clockwise), read from the .inp
    text independently of the reader under test."""
    lines = BLOCK[".inp"].read_text().splitlines()
    i = lines.index("*NODE")
    pts = [[float(v) * 1e-3 for v in ln.split(",")[1:]] for ln in lines[i + 1:i + 17]]
    j = lines.index("*ELEMENT, TYPE=C3D4, ELSET=BLOCK")
    tets = [[int(v) - 1 for v in ln.split(",")[1:]] for ln in lines[j + 1:j + 19]]
    return np.array(pts), np.array(tets)


@pytest.fixture(scope="module")
def block_msh(tmp_path_factory):
    """The same part as meshes/block_mm.* as a gmsh mesh in SI (steel from the table)."""
    import gmsh

    pts, tets = _block_points_and_tets()
    path = tmp_path_factory.mktemp("block") / "block.msh"
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("block")
        gmsh.model.addDiscreteEntity(3, 1)
        gmsh.model.mesh.addNodes(3, 1, list(range(1, 17)), pts.ravel().tolist())
        gmsh.model.mesh.addElements(3, 1, [4], [list(range(21, 39))], [(tets + 1).ravel().tolist()])
        for tag, nodes in ((1, [1, 2, 3, 4]), (2, [13, 14, 15, 16])):
            gmsh.model.addDiscreteEntity(2, tag)
            a, b, c, d = nodes
            gmsh.model.mesh.addElements(2, tag, [2], [[100 + 2 * tag, 101 + 2 * tag]], [[a, b, c, a, c, d]])
        gmsh.model.addPhysicalGroup(3, [1], name="material:steel")
        gmsh.model.addPhysicalGroup(2, [1], name="interface:root")
        gmsh.model.addPhysicalGroup(2, [2], name="interface:tip")
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 0)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return path


def test_hand_decks_read_materials_couplings_and_file_ids():
    """Items 12, 13 and 22.2: the deck's material, sections and couplings, and the file's ids."""
    for path in BLOCK.values():
        m = read_mesh(path, units="mm-t-s")
        assert m.n_elements == 18 and m.n_nodes == 16  # the reference nodes 101, 102 are not solid nodes
        assert list(m.element_ids) == list(range(21, 39))
        (name, values), = m.material_values.items()
        # 210000 MPa, 7.85e-9 t/mm^3 = 2.1e11 Pa, 7850 kg/m^3 (exact decimal scalings, rel. 1e-15)
        np.testing.assert_allclose(values, (2.1e11, 0.3, 7850.0), rtol=1e-14)
        assert m.interface_kinds == {"root": "rbe2", "tip": "rbe3"}
        np.testing.assert_allclose(m.interface_masters["root"], [0, 0.005, 0.005], atol=1e-18)
        np.testing.assert_allclose(m.interface_masters["tip"], [0.03, 0.005, 0.005], atol=1e-18)
        np.testing.assert_array_equal(m.node_ids[m.interfaces["tip"]], [13, 14, 15, 16])
        np.testing.assert_array_equal(m.interface_weights["tip"], [2.0, 1.0, 2.0, 1.0])
        fe = build_fe_model(m)  # no --material needed
        # 30 x 10 x 10 mm of steel: 3e-6 m^3 x 7850 kg/m^3
        assert fe.mass == pytest.approx(3e-6 * 7850.0, rel=1e-12)


def test_hand_decks_have_half_their_tets_reoriented(caplog):
    """Item 14.2: the shipped block has its odd-permutation (clockwise) tets reoriented, counted
    and named; afterwards every element is positive and the volume is the block's."""
    pts, tets = _block_points_and_tets()
    assert (signed_volumes(pts, tets) < 0).sum() == 9  # the deck really is half clockwise
    for path in BLOCK.values():
        with caplog.at_level("WARNING"):
            m = read_mesh(path, units="mm-t-s")
        assert m.n_reoriented == 9
        assert "9 of 18 element(s) were negatively oriented" in caplog.text and "ids 22, 23, 26" in caplog.text
        vol = signed_volumes(m.points, m.tets)
        assert (vol > 0).all()
        assert vol.sum() == pytest.approx(3e-6, rel=1e-12)
        caplog.clear()


def _coupled_frequencies(fe, spec):
    """Free-free elastic frequencies [Hz] of the full coupled model (dense; 48-DOF block)."""
    import scipy.linalg as sla

    from fembs_py.reduction.coupling import build_coupling

    cpl = build_coupling(fe.mesh, spec)
    w2 = sla.eigh(cpl.project(fe.K).toarray(), cpl.project(fe.M).toarray(), eigvals_only=True)
    return np.sqrt(w2[6:]) / (2 * np.pi)


@pytest.mark.parametrize("suffix", [".inp", ".bdf"])
def test_hand_deck_in_mm_equals_gmsh_mesh_in_si(block_msh, suffix):
    """Items 12-14: the hand-written mm-t-s deck, without --material, gives the same full model as
    the same part built in SI with gmsh (table steel; --coupling tip=rbe3 where the deck has RBE3):
    identical K and m, and the coupled model's 36 elastic frequencies equal to 1e-10.

    Tolerance 1e-10: the two differ only by the rounding of the mm -> m scaling of the reference
    nodes and of the RBE3 weights (1e-16); a dense symmetric eigensolver keeps that at ~1e-14.
    (The Craig-Bampton reduction of this 48-DOF block is not compared: its basis spans nearly the
    whole space and is ill-conditioned; the cantilever deck below compares whole SIDs.)
    """
    ref = build_fe_model(read_mesh(block_msh))
    deck = build_fe_model(read_mesh(BLOCK[suffix], units="mm-t-s"))
    np.testing.assert_allclose(deck.mesh.points, ref.mesh.points, rtol=0, atol=1e-18)
    assert abs(deck.K - ref.K).max() <= 1e-14 * abs(ref.K).max()
    assert abs(deck.m - ref.m).max() <= 1e-14 * abs(ref.m).max()
    f_ref = _coupled_frequencies(ref, "tip=rbe3")
    f_deck = _coupled_frequencies(deck, "rbe2")  # the deck's own RBE2 / RBE3
    assert len(f_ref) == 36 and f_ref[0] > 1e4  # a 30 mm steel block: tens of kHz
    np.testing.assert_allclose(f_deck, f_ref, rtol=1e-10)
    # and a different coupling gives a different model: the comparison can fail
    assert np.abs(_coupled_frequencies(deck, "tip=rbe2")[:6] / f_ref[:6] - 1).max() > 1e-3


@pytest.mark.parametrize("suffix", [".inp", ".bdf"])
def test_hand_deck_in_mm_gives_the_sid_of_the_si_mesh(block_msh, suffix):
    """Item 14.14: the same part in both unit systems gives the same SID to 1e-10 (mm-t-s deck
    without --material vs the SI gmsh mesh with table steel). The decimal coordinates, E and rho
    scale to the SI floats exactly and the deck's reference nodes sit where fembs puts a master,
    so the inputs agree bit for bit; 1e-10 is the issue's bound."""
    opts = ReductionOptions(modes=6)
    ref = run_reduce(block_msh, options=ReductionOptions(modes=6, coupling="tip=rbe3"), validate=False)
    deck = run_reduce(BLOCK[suffix], options=opts, validate=False, units="mm-t-s")
    a, b = ref.sid, deck.sid
    np.testing.assert_allclose(b.eigenfrequencies(), a.eigenfrequencies(), rtol=1e-10)
    assert b.mass == pytest.approx(a.mass, rel=1e-10)
    for key in ("J", "mdCM", "Ke", "Me"):
        x, y = getattr(a, key).m0, getattr(b, key).m0
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-10 * np.abs(x).max())
    for name in ("root", "tip"):
        np.testing.assert_allclose(b.node(name).origin.m0, a.node(name).origin.m0, rtol=0, atol=1e-13)
        pa, pb = a.node(name).phi.m0, b.node(name).phi.m0  # mode shapes up to each mode's sign
        np.testing.assert_allclose(np.abs(pb), np.abs(pa), rtol=0, atol=1e-10 * np.abs(pa).max())
    assert deck.sid.provenance["units"] == "mm-t-s" and deck.sid.provenance["reoriented_elements"] == "9"
    assert deck.reduction.coupling.kind == ref.reduction.coupling.kind == "root=rbe2,tip=rbe3"


def test_thresholds_do_not_depend_on_the_unit_system(cantilever_inp):
    """Item 14.14: a mm-t-s deck read as if it were SI (lengths x1000, E x1e-6, rho x1e-12) is the
    same structure in another consistent unit system with the same time unit, so its frequencies
    are the same numbers; an absolute threshold in the checks, couplings or reduction would show.

    Block, full coupled model (dense): 1e-10, as above. Block, Craig-Bampton clamped at the root:
    1e-10 (measured 1.5e-13). Slender cantilever (L/h = 50, 13k DOFs): 1e-6, because the inputs are
    no longer bitwise equal and a relative rounding change of 1e-16 in K reaches the lowest
    eigenvalues amplified by up to (f_max / f_1)^2 ~ 1e7 (measured ~1e-7 between the two).
    """
    si = build_fe_model(read_mesh(BLOCK[".inp"], units="mm-t-s"))
    raw = build_fe_model(read_mesh(BLOCK[".inp"]))
    np.testing.assert_allclose(_coupled_frequencies(raw, "rbe2"), _coupled_frequencies(si, "rbe2"), rtol=1e-10)
    opts = ReductionOptions(modes=6, frame="root")
    np.testing.assert_allclose(reduce_model(raw, opts).frequencies, reduce_model(si, opts).frequencies, rtol=1e-10)
    opts = ReductionOptions(modes=4, frame="root")
    a = run_reduce(cantilever_inp, options=opts, validate=False, units="mm-t-s")
    b = run_reduce(cantilever_inp, options=opts, validate=False)
    np.testing.assert_allclose(b.reduction.frequencies, a.reduction.frequencies, rtol=1e-6)
    assert b.sid.mass == pytest.approx(a.sid.mass * 1e-3, rel=1e-10)  # tonnes read as kg


def test_raw_mm_deck_warns_about_units(caplog):
    """Item 14.14: a mm-t-s deck read as SI is flagged (steel with E = 2.1e5 Pa)."""
    with caplog.at_level("WARNING"):
        read_mesh(BLOCK[".inp"])
    assert "material STEEL has E = 2.1e+05 Pa" in caplog.text and "another unit system" in caplog.text
    assert "--units mm-t-s" in caplog.text


def test_unit_factors_and_size_warning(caplog):
    # mm-t-s: 1 N/mm^2 = 1e6 Pa, 1 t/mm^3 = 1e12 kg/m^3; mm-kg-ms: 1 kg/(mm ms^2) = 1e9 Pa
    assert unit_factors("mm-t-s") == pytest.approx((1e-3, 1e6, 1e12), rel=1e-15)
    assert unit_factors("mm-kg-ms") == pytest.approx((1e-3, 1e9, 1e9), rel=1e-15)
    with pytest.raises(MeshError, match="unknown unit system 'inch'"):
        unit_factors("inch")
    with pytest.raises(MeshError, match="unknown unit system"):
        read_mesh(BLOCK[".inp"], units="cm-g-s")
    pts, tets = _block_points_and_tets()
    long = SolidMesh(pts * 4000.0, tets, np.zeros(18), ("steel",), {}, source="long.inp")  # 120 m
    with caplog.at_level("WARNING"):
        warn_units(long)
    assert "long.inp: the part is 120 m long" in caplog.text and "--units mm-t-s" in caplog.text


def test_material_in_deck_units_on_the_command_line():
    """--material E,NU,RHO is read in --units (mm-t-s: MPa, t/mm^3); table names stay SI."""
    from fembs_py.fe.materials import material_in_units

    _, s, d = unit_factors("mm-t-s")
    m = material_in_units("210000,0.3,7.85e-9", s, d)
    assert (m.E, m.nu, m.rho) == pytest.approx((2.1e11, 0.3, 7850.0), rel=1e-14)
    assert material_in_units("steel", s, d).E == 210e9
    with pytest.raises(MaterialError, match="expected three numbers"):
        material_in_units("1,2", s, d)


def test_per_interface_coupling_spec_and_errors(block_msh):
    """Item 13: NAME=KIND wins over the deck's type, which wins over the bare default."""
    from fembs_py.reduction.coupling import build_coupling, parse_coupling_spec

    assert parse_coupling_spec("rbe3") == ("rbe3", {})
    assert parse_coupling_spec("rbe3,root=rbe2") == ("rbe3", {"root": "rbe2"})
    with pytest.raises(ReductionError, match="expected rbe2, rbe3 or INTERFACE=rbe2|rbe3"):
        parse_coupling_spec("tip=rbe4")
    deck = read_mesh(BLOCK[".bdf"], units="mm-t-s")
    assert build_coupling(deck, "rbe3").kind == "root=rbe2,tip=rbe3"  # the deck's types stay
    assert build_coupling(deck, "tip=rbe2").kind == "rbe2"
    with pytest.raises(ReductionError, match="no interface 'hub'"):
        build_coupling(deck, "hub=rbe3")
    gm = read_mesh(block_msh)
    assert build_coupling(gm, "rbe3").kind == "rbe3"


# --------------------------------------------------------------------- decks written by the tests

def _abaqus_faces(mesh, nodes):
    """(element id, 'Sn') of the boundary faces with all vertices in ``nodes``."""
    from fembs_py.mesh.decks import ABAQUS_FACES

    faces, owner = boundary_faces(mesh.tets[:, :4])
    inside = np.zeros(mesh.n_nodes, bool)
    inside[nodes] = True
    out = []
    for (e, k) in owner[inside[faces].all(axis=1)]:
        verts = {TET_FACES[k][j] for j in range(3)}
        s = next(n for n, f in enumerate(ABAQUS_FACES, start=1) if set(f) == verts)
        out.append((int(mesh.element_ids[e]), f"S{s}"))
    return out


def _write_inp_mm(mesh, path, E_mpa=210000.0, nu=0.3, rho_t=7.85e-9):
    """An Abaqus deck in mm-t-s with kinematic couplings on element-face surfaces at each interface."""
    from fembs_py.reduction.coupling import build_interfaces

    lines = ["*HEADING", "test deck in mm-t-s", "*NODE"]
    lines += [f"{int(i)}, " + ", ".join(repr(float(v)) for v in p * 1e3) for i, p in zip(mesh.node_ids, mesh.points)]
    ref = int(mesh.node_ids.max()) + 1
    for k, itf in enumerate(build_interfaces(mesh)):
        lines += [f"*NODE, NSET={itf.name}_ref", f"{ref + k}, " + ", ".join(repr(float(v)) for v in itf.position * 1e3)]
    lines.append(f"*ELEMENT, TYPE=C3D{mesh.tets.shape[1]}, ELSET=solid")
    for eid, t in zip(mesh.element_ids, mesh.tets):
        ids = [str(int(v)) for v in mesh.node_ids[t]]
        lines.append(f"{int(eid)}, " + ", ".join(ids[:7]) + ",")  # a continued element line
        lines.append(", ".join(ids[7:]) if len(ids) > 7 else "")
    lines = [ln for ln in lines if ln != ""]
    for k, (name, nodes) in enumerate(mesh.interfaces.items()):
        lines.append(f"*SURFACE, NAME={name}_faces")
        lines += [f"{e}, {s}" for e, s in _abaqus_faces(mesh, nodes)]
        lines += [f"*COUPLING, CONSTRAINT NAME={name}, REF NODE={ref + k}, SURFACE={name}_faces", "*KINEMATIC"]
    lines += ["*MATERIAL, NAME=steel_mm", "*ELASTIC", f"{E_mpa!r}, {nu!r}", "*DENSITY", f"{rho_t!r}",
              "*SOLID SECTION, ELSET=solid, MATERIAL=steel_mm", ","]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def cantilever_inp(tmp_path_factory):
    """Steel bar 400 mm x 8 mm x 8 mm (L/h = 50), tet10 of about 4 mm, as an mm-t-s .inp deck."""
    from fembs_py.mesh.examples import bar

    d = tmp_path_factory.mktemp("cantilever")
    msh = bar(d / "bar.msh", length=0.4, width=0.008, height=0.008, size=0.004)
    return _write_inp_mm(read_mesh(msh), d / "cantilever_mm.inp")


def test_cantilever_deck_against_euler_bernoulli(cantilever_inp):
    """Independent check of a deck (item 12-14 'must show'): the mm-t-s cantilever clamped at its
    root (RBE2 face, --frame root) against Euler-Bernoulli, f_n = (beta_n L)^2 / (2 pi L^2)
    sqrt(E I / (rho A)), beta_1 L = 1.875104, beta_2 L = 4.694091 (e.g. Blevins, Formulas for
    Natural Frequency and Mode Shape, table 8-1).

    Expected deviation: Timoshenko shear and rotary inertia lower the solid's frequencies by about
    (1 + E/(k G)) (beta r)^2 / 2 with r = h / sqrt(12): 0.02 % (mode 1) and 0.1 % (mode 2) at
    L/h = 50; tet10 at two elements across the 8 mm section is 0.1-0.6 % (docs/fembs-tet-convergence.md
    measures -0.53 % to -0.57 % free-free at one to five elements across), and the rigid RBE2 face
    stiffens the root slightly. Bound 0.5 %; measured on 1,916 tet10 (13k DOFs): +0.09 % (41.814 Hz vs
    41.776 Hz) and -0.09 % (261.570 Hz vs 261.805 Hz).
    """
    res = run_reduce(cantilever_inp, options=ReductionOptions(modes=4, frame="root"), validate=False,
                     units="mm-t-s")
    E, rho, L, h = 2.1e11, 7850.0, 0.4, 0.008
    base = np.sqrt(E * h ** 4 / 12 / (rho * h * h)) / (2 * np.pi * L ** 2)
    eb = np.array([1.875104, 1.875104, 4.694091, 4.694091]) ** 2 * base
    f = res.reduction.frequencies[:4]
    err = f / eb - 1
    assert np.all(np.abs(err) < 0.005), f"f = {f}, Euler-Bernoulli {eb}, rel. err {err}"
    assert res.sid.mass == pytest.approx(L * h * h * rho, rel=1e-9)  # straight-sided box: exact volume


# ------------------------------------------------------------------------------ error messages

def test_truncated_msh_names_the_open_section(block_msh, tmp_path):
    """Item 14.6: a cut .msh says 'truncated' and which section, not numpy's reshape text."""
    text = block_msh.read_text().splitlines()
    cut = text.index("$Nodes") + 8
    (tmp_path / "cut.msh").write_text("\n".join(text[:cut]) + "\n")
    with pytest.raises(MeshError, match=rf"cut.msh: cannot read as gmsh mesh: the file looks truncated: "
                                        rf"section \$Nodes \(from line {text.index('$Nodes') + 1}\) has no \$EndNodes"):
        read_mesh(tmp_path / "cut.msh")
    cut = text.index("$Elements") + 3
    (tmp_path / "cut2.msh").write_text("\n".join(text[:cut]) + "\n")
    with pytest.raises(MeshError, match=r"truncated: section \$Elements .* has no \$EndElements"):
        read_mesh(tmp_path / "cut2.msh")


def test_truncated_and_malformed_decks_name_the_line(tmp_path, caplog):
    """Item 14.6: truncated .bdf and .inp name the file, line and what was expected."""
    bdf = BLOCK[".bdf"].read_text().splitlines()
    k = next(i for i, ln in enumerate(bdf) if ln.startswith("CTETRA,30"))
    (tmp_path / "cut.bdf").write_text("\n".join(bdf[:k] + ["CTETRA,30,1,5,6"]) + "\n")
    with pytest.raises(MeshError, match=rf"cut.bdf:{k + 1}: CTETRA 30 has 2 grid\(s\), expected 4 or 10: "
                                        "the file looks truncated or malformed"):
        read_mesh(tmp_path / "cut.bdf")
    (tmp_path / "cut2.bdf").write_text("\n".join(bdf[:k]) + "\n")  # cut between cards: no RBE2 defines root
    with caplog.at_level("WARNING"):
        cut = read_mesh(tmp_path / "cut2.bdf")
    assert "no ENDDATA card: the file may be truncated" in caplog.text and cut.n_elements == 9
    bad = [ln.replace("GRID,7,,10.,10.,10.", "GRID,7,,10.,1o.,10.") for ln in bdf]
    (tmp_path / "bad.bdf").write_text("\n".join(bad) + "\n")
    with pytest.raises(MeshError, match=r"bad.bdf:\d+: GRID field 5 \(coordinate\): expected a number, got '1o.'"):
        read_mesh(tmp_path / "bad.bdf")
    inp = BLOCK[".inp"].read_text().splitlines()
    k = inp.index("30, 5, 6, 7, 11")
    (tmp_path / "cut.inp").write_text("\n".join(inp[:k] + ["30, 5, 6"]) + "\n")
    with pytest.raises(MeshError, match=rf"cut.inp:{k + 1}: \*ELEMENT, TYPE=C3D4: the last element has 3 of 5 "
                                        "numbers .* looks truncated or malformed"):
        read_mesh(tmp_path / "cut.inp")
    (tmp_path / "node.inp").write_text("\n".join(inp[:k] + ["30, 5, 6, 7, 77"]) + "\n")
    with pytest.raises(MeshError, match=rf"node.inp:{k + 1}: element 30 refers to node 77, which no \*NODE"):
        read_mesh(tmp_path / "node.inp")
    sec = [ln.replace("MATERIAL=STEEL", "MATERIAL=STEAL") for ln in inp]
    (tmp_path / "sec.inp").write_text("\n".join(sec) + "\n")
    with pytest.raises(MeshError, match=r"sec.inp:\d+: \*SOLID SECTION refers to material 'STEAL'"):
        read_mesh(tmp_path / "sec.inp")


def test_interface_on_nodes_off_the_solid(tmp_path):
    """Item 14.11a: a node set on nodes no tet uses says so, not '(empty group)'."""
    inp = BLOCK[".inp"].read_text().replace("1, 2, 3, 4\n*SURFACE", "101, 102\n*SURFACE")
    inp = inp.split("*COUPLING")[0].replace("*NSET, NSET=ROOTFACE", "*NSET, NSET=interface_hub")
    (tmp_path / "off.inp").write_text(inp)
    m = read_mesh(tmp_path / "off.inp", units="mm-t-s")
    with pytest.raises(MeshError, match=r"interface 'hub' has no nodes \(its 2 node\(s\) are not on the solid"):
        build_fe_model(m)


def test_bad_elements_named_by_file_id_and_tangled_tet10(tmp_path, cantilever_inp):
    """Issue 22 item 2 and item 14.2: a degenerate tet is named by its id in the file (29, the
    9th element), a tangled tet10 (Jacobian changes sign inside) is refused by id, an inverted
    tet10 (mirrored with its mid-edge nodes) is reoriented and gives the same model."""
    inp = BLOCK[".inp"].read_text().replace("29, 5, 6, 10, 11", "29, 5, 6, 10, 6")
    (tmp_path / "deg.inp").write_text(inp)
    with pytest.raises(MeshError, match=r"1 degenerate element\(s\) \(zero volume\): ids 29$"):
        build_fe_model(read_mesh(tmp_path / "deg.inp", units="mm-t-s"))
    m = read_mesh(cantilever_inp, units="mm-t-s")
    t = m.tets.copy()
    # mirror element 3 with its mid-edge nodes (vertices 1 <-> 2): it must come back positive
    from fembs_py.mesh.check import MIRROR, orient_elements

    t[3] = t[3][MIRROR[10]]
    flipped = orient_elements(SolidMesh(m.points, t, m.materials, m.material_names, m.interfaces,
                                        element_ids=m.element_ids, source="flip",
                                        material_values=m.material_values))
    assert flipped.n_reoriented == 1
    np.testing.assert_array_equal(np.sort(flipped.tets[3]), np.sort(m.tets[3]))
    K0 = build_fe_model(m).K
    K1 = build_fe_model(flipped).K
    assert abs(K1 - K0).max() <= 1e-12 * abs(K0).max()  # the same element matrix (rounding only)
    # tangle the elements around one edge: its mid-edge node at 0.2 of the edge from vertex a, inside
    # the quarter point, where the 1D Jacobian L (4 s - 1) of the edge turns negative
    pts = m.points.copy()
    a, b, mid = m.tets[5][0], m.tets[5][1], m.tets[5][4]
    pts[mid] = pts[a] + 0.2 * (pts[b] - pts[a])
    around = np.nonzero((m.tets == mid).any(axis=1))[0]
    tangled = SolidMesh(pts, m.tets, m.materials, m.material_names, m.interfaces, element_ids=m.element_ids,
                        source="tangled.inp", material_values=m.material_values)
    ids = ", ".join(str(int(i)) for i in m.element_ids[around])
    with pytest.raises(MeshError, match=rf"{len(around)} tangled tet10 element\(s\) \(the Jacobian changes sign "
                                        rf"inside.*: ids {ids}$"):
        build_fe_model(tangled)


def test_two_materials_by_section_and_by_property(tmp_path):
    """Item 12: each section / property gets its own material (Abaqus *SOLID SECTION per element
    set, Nastran PSOLID per CTETRA property id); the mass is each half's volume (nine tets of
    1e-6 / 6 m^3) times its density."""
    inp = BLOCK[".inp"].read_text().replace(
        "*SOLID SECTION, ELSET=BLOCK, MATERIAL=STEEL",
        "*ELSET, ELSET=FRONT, GENERATE\n21, 29, 1\n*ELSET, ELSET=BACK, GENERATE\n30, 38\n"
        "*MATERIAL, NAME=ALU\n*ELASTIC\n70000., 0.33\n*DENSITY\n2.7E-9\n"
        "*SOLID SECTION, ELSET=FRONT, MATERIAL=STEEL\n,\n*SOLID SECTION, ELSET=BACK, MATERIAL=ALU")
    (tmp_path / "two.inp").write_text(inp)
    bdf = BLOCK[".bdf"].read_text().splitlines()
    bdf = [ln.replace(",1,", ",2,", 1) if ln.startswith("CTETRA,3") else ln for ln in bdf]  # ids 30-38
    k = bdf.index("ENDDATA")
    bdf[k:k] = ["PSOLID,2,2", "MAT1,2,70000.,,0.33,2.7-9"]
    (tmp_path / "two.bdf").write_text("\n".join(bdf) + "\n")
    for name in ("two.inp", "two.bdf"):
        fe = build_fe_model(read_mesh(tmp_path / name, units="mm-t-s"))
        assert sorted(m.rho for m in fe.materials) == pytest.approx([2700.0, 7850.0], rel=1e-14)
        # nine tets of 1e-6 / 6 m^3 each per material
        assert fe.mass == pytest.approx(1.5e-6 * (7850.0 + 2700.0), rel=1e-12), name
