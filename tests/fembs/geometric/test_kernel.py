"""Element kernels: node order, stresses, initial-stress matrices, body-force loads."""

from __future__ import annotations

import numpy as np
import pytest

from barmodel import STEEL, bar_with_ends, lame, skfem_bar
from fembs_py.errors import MaterialError, MeshError
from fembs_py.geometric.kernel import (GMSH_TO_MESHIO_TET10, assemble_scalar, check_tet10_order, element_geometric_stiffness,
                                       element_geometry, expand_vector, geometric_stiffness_scalar,
                                       project_scalar, stresses, to_meshio_order)
from fembs_py.geometric.loadcases import body_force_loads, centrifugal_coefficients
from fembs_py.sid.model import omega6, skew

RNG = np.random.default_rng(4)


@pytest.fixture(scope="module")
def p2_bar():
    return skfem_bar(0.3, 0.05, 0.04, 3, 2, 2, order=2)


def test_skfem_p2_local_order_is_the_meshio_order(p2_bar):
    points, cells, _, _ = p2_bar
    assert check_tet10_order(points, cells) == "meshio"
    gmsh_cells = cells[:, np.argsort(GMSH_TO_MESHIO_TET10)]
    assert check_tet10_order(points, gmsh_cells) == "gmsh"
    assert np.array_equal(to_meshio_order(gmsh_cells, "gmsh"), cells)
    with pytest.raises(MeshError, match="unknown tet10 node order"):
        to_meshio_order(cells, "abaqus")


@pytest.mark.parametrize("order", [1, 2])
def test_homogeneous_strain_gives_hooke_stress(order):
    # u = H x is reproduced exactly by tet4 and tet10; sigma = lam tr(eps) I + 2 mu eps
    points, cells, _, _ = skfem_bar(0.2, 0.05, 0.04, 2, 1, 1, order=order)
    h = RNG.normal(size=(3, 3)) * 1e-4
    geom = element_geometry(points, cells)
    E, nu = STEEL["E"], STEEL["nu"]
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    sig = stresses(geom, points @ h.T, lam, mu)
    eps = 0.5 * (h + h.T)
    expect = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    assert np.allclose(sig, expect, rtol=1e-10, atol=1e-10 * np.abs(expect).max())


def test_initial_stress_quadratic_form_for_uniform_stress(p2_bar):
    # For a uniform stress S and a linear field u = H x: u^T K_sigma u = V tr(H S H^T) exactly.
    points, cells, _, _ = p2_bar
    geom = element_geometry(points, cells)
    s = RNG.normal(size=(3, 3))
    s = s + s.T
    sig = np.broadcast_to(s, geom.grad.shape[:2] + (3, 3))
    kfull = expand_vector(assemble_scalar(geom, element_geometric_stiffness(geom, sig)))
    h = RNG.normal(size=(3, 3))
    u = (points @ h.T).ravel()
    volume = 0.3 * 0.05 * 0.04
    assert u @ (kfull @ u) == pytest.approx(volume * np.trace(h @ s @ h.T), rel=1e-10)
    t = np.tile([1.0, -2.0, 0.5], len(points))  # translations carry no initial-stress energy
    assert np.abs(kfull @ t).max() < 1e-9 * np.abs(kfull).max()
    assert abs(kfull - kfull.T).max() < 1e-12 * abs(kfull).max()


def test_projection_matches_kron(p2_bar):
    points, cells, _, _ = p2_bar
    geom = element_geometry(points, cells)
    u = RNG.normal(size=points.shape) * 1e-5
    s = geometric_stiffness_scalar(geom, u, *lame(STEEL["E"], STEEL["nu"]))
    phi = RNG.normal(size=(3 * len(points), 4))
    assert np.allclose(project_scalar(s, phi), phi.T @ (expand_vector(s) @ phi), rtol=1e-10, atol=1e-6)


def test_kernel_errors(p2_bar):
    points, cells, _, _ = p2_bar
    with pytest.raises(MeshError, match=r"\(ne, 4\) or \(ne, 10\)"):
        element_geometry(points, cells[:, :6])
    flat = points.copy()
    flat[:, 2] = 0.0
    with pytest.raises(MeshError, match="degenerate elements"):
        element_geometry(flat, cells)
    with pytest.raises(MeshError, match="outside the point list"):
        element_geometry(points[:5], cells)
    geom = element_geometry(points, cells)
    with pytest.raises(MaterialError, match="nu < 0.5"):
        stresses(geom, np.zeros(points.shape), np.inf, 1e9)  # nu = 0.5: lam is infinite
    with pytest.raises(MaterialError, match="mu > 0"):
        stresses(geom, np.zeros(points.shape), 1e9, -1.0)


def test_centrifugal_coefficients_rebuild_omega_tilde_squared():
    a = centrifugal_coefficients()
    for _ in range(5):
        w = RNG.normal(size=3)
        assert np.allclose(np.einsum("j,jab->ab", omega6(w), a), skew(w) @ skew(w), atol=1e-14)


def test_body_force_resultants():
    # Spin about z through the root of a bar along x: resultant outward force rho A W^2 L^2 / 2
    # per unit W^2 (integral of rho A x dx), and -m per unit acceleration.
    L, b, h = 0.5, 0.04, 0.02
    model = bar_with_ends(L, b, h, 5, 1, 1)
    fc, fa = body_force_loads(model)
    rig = model.rigid_modes()
    mass = STEEL["rho"] * L * b * h
    res_c = rig.T @ fc  # generalized resultants: forces then moments about the origin
    assert res_c[0, 2] == pytest.approx(STEEL["rho"] * b * h * L**2 / 2, rel=1e-10)  # w3^2 -> +x
    assert res_c[0, 0] == pytest.approx(0.0, abs=1e-9)  # w1^2 has no x component
    res_a = rig.T @ fa
    assert np.allclose(res_a[:3], -mass * np.eye(3), rtol=1e-10)
