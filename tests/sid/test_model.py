"""Data-model validation of the SID contract."""

import numpy as np
import pytest

from fembs_py.sid import SID, Node, SIDValueError, Taylor, j6_to_matrix, matrix_to_j6, skew


def _sid(nq=2, **over):
    def t(shape, name, m1=False):
        return Taylor(np.zeros(shape), nq, np.zeros(shape + (nq,)) if m1 else None, 3, 0, name)

    node = Node("a", t((3, 1), "origin", True), t((3, nq), "phi"), t((3, nq), "psi"),
                Taylor(np.eye(3), nq, np.zeros((3, 3, nq)), 3, 0, "AP"))
    terms = dict(
        mdCM=t((3, 1), "mdCM"), J=t((6, 1), "J"), Ct=t((nq, 3), "Ct"), Cr=t((nq, 3), "Cr"),
        Me=Taylor(np.eye(nq), nq, name="Me"), Gr=t((3, 3 * nq), "Gr"), Ge=t((nq, 3 * nq), "Ge"),
        Oe=t((nq, 6), "Oe"), ksigma=t((nq, 1), "ksigma"),
        Ke=Taylor(np.diag(np.arange(1.0, nq + 1)), nq, name="Ke"), De=t((nq, nq), "De"),
    )
    terms.update(over)
    return SID(1.0, tuple(f"mode {i}" for i in range(nq)), (node,), **terms)


def test_valid_sid_and_mode_selection():
    sid = _sid(3)
    assert sid.nq == 3
    sub = sid.with_modes([2, 0])
    assert sub.nq == 2
    assert np.allclose(np.diag(sub.Ke.m0), [3.0, 1.0])
    assert sub.Gr.m0.shape == (3, 6)


def test_taylor_evaluates_first_order():
    m1 = np.zeros((2, 2, 3))
    m1[0, 1, 2] = 5.0
    t = Taylor(np.eye(2), 3, m1)
    assert t(np.array([0.0, 0.0, 2.0]))[0, 1] == pytest.approx(10.0)


def test_shape_mismatch_names_the_term():
    with pytest.raises(SIDValueError, match=r"Ke: m0 must have shape \(2, 2\)"):
        _sid(2, Ke=Taylor(np.eye(3), 2, name="Ke"))


def test_asymmetric_stiffness_rejected():
    with pytest.raises(SIDValueError, match="Ke: must be symmetric"):
        _sid(2, Ke=Taylor(np.array([[1.0, 0.5], [0.0, 1.0]]), 2, name="Ke"))


def test_non_finite_and_mass_rejected():
    with pytest.raises(SIDValueError, match="De: m0 has non-finite"):
        _sid(2, De=Taylor(np.full((2, 2), np.nan), 2, name="De"))
    sid = _sid(2)
    with pytest.raises(SIDValueError, match="mass must be positive"):
        SID(-1.0, sid.ielastq, sid.nodes, **{k: getattr(sid, k) for k in
            ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De")})


def test_j6_round_trip_and_skew():
    j = np.array([[3.0, 0.1, 0.2], [0.1, 4.0, 0.3], [0.2, 0.3, 5.0]])
    assert np.allclose(j6_to_matrix(matrix_to_j6(j)), j)
    assert np.allclose(matrix_to_j6(j), [3, 4, 5, 0.1, 0.2, 0.3])
    a, b = np.array([1.0, 2, 3]), np.array([-1.0, 0.5, 2])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


# ------------------------------------------------------------ node orientation (AP)
def _node_with_ap(ap, nq=2):
    z = Taylor(np.zeros((3, nq)), nq)
    return Node("a", Taylor(np.zeros((3, 1)), nq), z, z, Taylor(ap, nq, name="AP"))


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("ap, fragment", [
    (np.zeros((3, 3)), r"max \|A\^T A - I\| = 1,"),  # structure 4 -> 0 in a file
    (2.0 * np.eye(3), r"max \|A\^T A - I\| = 3,"),
    (np.diag([1.0, 1.0, -1.0]), r"a reflection \(det < 0\)"),
    (np.array([[1.0, 1e-3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), r"max \|A\^T A - I\| = 0.001"),
])
def test_node_orientation_must_be_a_rotation(ap, fragment):
    with pytest.raises(SIDValueError, match=r"node 'a'.AP: the node orientation must be a rotation "
                                            r"matrix \(orthonormal within 1e-06, det \+1\); got "
                                            + fragment):
        _node_with_ap(ap).check(2)


def test_rotation_tolerance_accepts_rounded_rotations():
    # A 30 degree rotation rounded to 7 significant digits (single precision files) deviates
    # from orthonormality by ~1e-7, below ROTATION_TOL = 1e-6; FEMBS's 12 digits by ~1e-12.
    from fembs_py.sid.model import ROTATION_TOL

    for digits in (7, 12):
        ap = np.array([[float(f"{x:.{digits - 1}e}") for x in row] for row in _rotation(np.pi / 6)])
        dev = np.max(np.abs(ap.T @ ap - np.eye(3)))
        assert 0.0 < dev < ROTATION_TOL
        _node_with_ap(ap).check(2)


# ------------------------------------------------------------ load cases
def _with_case(case):
    sid = _sid(2)
    import dataclasses

    return dataclasses.replace(sid, load_cases=(case,))


@pytest.mark.parametrize("args, fragment", [
    (("c", "node_force", np.full((2, 2), np.nan), "a", 0),
     r"load case 'c': matrix has non-finite values \(first at row 1, column 1: nan\)"),
    (("c", "centrifugal", np.array([[1.0, np.inf], [np.inf, 1.0]]), "", 0),
     r"non-finite values \(first at row 1, column 2: inf\)"),
    (("c", "-7", np.eye(2), "a", 0),
     r"load case 'c': kind must be one of node_force, node_moment, centrifugal, acceleration, "
     r"got '-7'"),
    (("c", "node_force", np.eye(2), "a", 3), r"component of a 'node_force' case must be an "
                                              r"integer 0..2, got 3"),
    (("c", "centrifugal", np.eye(2), "", 6), r"integer 0..5, got 6"),
    (("c", "acceleration", np.eye(2), "", -1), r"integer 0..2, got -1"),
    (("c", "node_moment", np.eye(2), "", 0), r"a 'node_moment' case must name the loaded SID node"),
    (("c", "acceleration", np.eye(2), "a", 0), r"is not applied at a node, but names node 'a'"),
    (("c", "node_force", np.array([[1.0, 2.0], [0.0, 1.0]]), "a", 0),
     r"load case 'c': matrix: must be symmetric"),
    (("c", "node_force", np.ones((2, 3)), "a", 0), r"matrix must be square \(nq, nq\)"),
    (("", "node_force", np.eye(2), "a", 0), r"the name must be a non-empty string"),
])
def test_bad_load_case(args, fragment):
    from fembs_py.sid import LoadCase

    with pytest.raises(SIDValueError, match=fragment):
        LoadCase(*args)


def test_load_case_must_load_an_existing_node():
    from fembs_py.sid import LoadCase

    _with_case(LoadCase("force:a:x", "node_force", np.eye(2), "a", 0))  # valid
    with pytest.raises(SIDValueError, match=r"load case 'force:garbage:x': no SID node 'garbage' to "
                                            r"load; the SID has nodes \['a'\]"):
        _with_case(LoadCase("force:garbage:x", "node_force", np.eye(2), "garbage", 0))
    with pytest.raises(SIDValueError, match=r"load case 'force:a:x': matrix must be \(2, 2\)"):
        _with_case(LoadCase("force:a:x", "node_force", np.eye(3), "a", 0))
