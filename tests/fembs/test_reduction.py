"""Craig-Bampton + second step against the full FE model (independent scipy solves)."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from fembs_py.errors import ReductionError
from fembs_py.mesh import SolidMesh
from fembs_py.reduction import ReductionOptions, build_coupling, reduce_model, validate_reduction
from fembs_py.reduction.full_solver import FullSolver


def _full_freqs(red, n):
    """Reference eigenfrequencies of the full coupled model by ARPACK (not our block solver)."""
    K, M, cpl = red.K_bar, red.M_bar, red.coupling
    if red.frame == "free":
        w2 = sla.eigsh(K, n + 6, M, sigma=-(0.1 * red.omega[0]) ** 2, return_eigenvectors=False,
                       v0=np.ones(K.shape[0]))  # deterministic start
        w2 = np.sort(w2)[6:]
    else:
        keep = np.setdiff1d(np.arange(K.shape[0]), cpl.master_bar(red.frame))
        w2 = np.sort(sla.eigsh(K[keep][:, keep], n, M[keep][:, keep], sigma=0, return_eigenvectors=False,
                               v0=np.ones(len(keep))))
    return np.sqrt(w2) / (2 * np.pi)


@pytest.mark.parametrize("frame,coupling", [("free", "rbe2"), ("root", "rbe2"), ("tip", "rbe3")])
def test_bar_band_within_0p1_percent(bar_fe, frame, coupling):
    """The issue's bar: 10 kept modes within 0.1 % of the full coupled model (the CB basis of
    4 x 10 Krylov vectors gives ~1e-7; 1e-3 is the contract)."""
    red = reduce_model(bar_fe, ReductionOptions(modes=10, frame=frame, coupling=coupling))
    ref = _full_freqs(red, 10)
    np.testing.assert_allclose(red.frequencies, ref, rtol=1e-3)
    rep = validate_reduction(red)  # our validation agrees with ARPACK on the full model
    np.testing.assert_allclose(rep.f_full, ref, rtol=1e-8)


def test_conrod_band_and_fmax(conrod_fe):
    red = reduce_model(conrod_fe, ReductionOptions(fmax=12000.0, frame="free"))
    assert red.frequencies.max() <= 12000.0
    ref = _full_freqs(red, red.nq + 1)
    assert ref[red.nq] > 12000.0  # nothing in the band was missed
    np.testing.assert_allclose(red.frequencies, ref[: red.nq], rtol=1e-3)


def test_exact_fixed_interface_modes_option(bar_fe):
    """The classic CB basis (ARPACK fixed-interface modes) also meets 0.1 % with enough modes."""
    red = reduce_model(bar_fe, ReductionOptions(modes=6, n_fixed=40, cb_method="modes"))
    np.testing.assert_allclose(red.frequencies, _full_freqs(red, 6), rtol=1e-3)
    fixed = red.cb.fixed_frequencies
    assert np.all(np.diff(fixed) >= 0) and fixed[0] > 0


def test_cantilever_tip_deflection(bar_fe):
    """Clamped at the root, unit transverse tip force: 10 eigenmodes reproduce the full FE tip
    deflection within 1 % (the first bending mode alone carries ~97 % of it). Axial and torsion
    loads converge slowly with eigenmodes only (-19 % here): the job of frequency-response
    modes (issue 4); the report stores those numbers honestly."""
    red = reduce_model(bar_fe, ReductionOptions(modes=10, frame="root"))
    rep = validate_reduction(red)
    err = dict(zip(rep.cases, rep.static_error))
    assert abs(err["tip:fy"]) < 0.01 and abs(err["tip:fz"]) < 0.01
    assert err["tip:fx"] < -0.05  # truncation underestimates compliance (Rayleigh-Ritz bound)
    assert np.all(rep.static_reduced <= rep.static_full * (1 + 1e-9))
    # full-model reference deflection against a direct sparse solve
    K, cpl = red.K_bar, red.coupling
    keep = np.setdiff1d(np.arange(K.shape[0]), cpl.master_bar("root"))
    f = np.zeros(K.shape[0])
    f[cpl.master_bar("tip")[1]] = 1.0
    u = sla.spsolve(sp.csc_matrix(K[keep][:, keep]), f[keep])
    full_tip = u[np.searchsorted(keep, cpl.master_bar("tip")[1])]
    assert rep.static_full[rep.cases.index("tip:fy")] == pytest.approx(full_tip, rel=1e-9)
    # Euler-Bernoulli cantilever: F L^3 / (3 E I), shear adds ~0.1 % at L/h = 25
    EI = 210e9 * 0.04 ** 4 / 12
    assert full_tip == pytest.approx(1.0 / (3 * EI), rel=0.01)


def test_inertia_relief_against_supported_solve(conrod_fe):
    """Free frame: the inertia-relief deflection equals a solve with any statically determinate
    support followed by removing the rigid part (done here with scipy on the full matrix)."""
    red = reduce_model(conrod_fe, ReductionOptions(modes=4))
    K, M, cpl = red.K_bar, red.M_bar, red.coupling
    R = red.rigid_bar()
    MR = M @ R
    G = np.linalg.inv(R.T @ MR)
    f = np.zeros(K.shape[0])
    f[cpl.master_bar("small_end")[2]] = 1.0
    fe = f - MR @ (G @ (R.T @ f))
    keep = np.setdiff1d(np.arange(K.shape[0]), cpl.master_bar("small_end"))  # other support
    u = np.zeros_like(f)
    u[keep] = sla.spsolve(sp.csc_matrix(K[keep][:, keep]), fe[keep])
    u -= R @ (G @ (MR.T @ u))
    solver = FullSolver(K, M, red.cb, cpl.master_bar("big_end"), R)
    np.testing.assert_allclose(solver.static(f[:, None])[:, 0], u, rtol=1e-7, atol=1e-9 * np.abs(u).max())


def test_rbe3_does_not_stiffen(bar_fe):
    """RBE3 only observes its patch: the coupled free-free frequencies equal the bare solid's,
    while RBE2 (rigid end faces) stiffens the bar."""
    bare = np.sort(sla.eigsh(bar_fe.K, 10, bar_fe.M, sigma=-100.0, return_eigenvectors=False,
                             v0=np.ones(bar_fe.n_dofs)))[6:]
    bare = np.sqrt(bare) / (2 * np.pi)
    r3 = reduce_model(bar_fe, ReductionOptions(modes=4, coupling="rbe3"))
    r2 = reduce_model(bar_fe, ReductionOptions(modes=4, coupling="rbe2"))
    np.testing.assert_allclose(_full_freqs(r3, 4), bare, rtol=1e-8)
    assert np.all(_full_freqs(r2, 4) >= bare * (1 - 1e-9))


def test_rbe2_master_at_patch_centre_follows_rigidly(bar_fe):
    cpl = build_coupling(bar_fe.mesh, "rbe2")
    tip = cpl.interfaces[cpl.index("tip")]
    np.testing.assert_allclose(tip.position, [1.0, 0, 0], atol=1e-12)  # area-weighted centre
    u_bar = np.zeros(cpl.n_bar)
    u_bar[cpl.master_bar("tip")] = [0, 0, 0, 0.1, 0, 0]  # rotate the master about x
    u = cpl.T @ u_bar
    r = bar_fe.mesh.points[tip.nodes] - tip.position
    np.testing.assert_allclose(u[3 * tip.nodes[:, None] + np.arange(3)], np.cross([0.1, 0, 0], r), atol=1e-15)


def test_error_paths(bar_fe):
    with pytest.raises(ReductionError, match=r"unknown frame 'hub'.*\['root', 'tip'\]"):
        reduce_model(bar_fe, ReductionOptions(frame="hub"))
    with pytest.raises(ReductionError, match="unknown coupling 'glue'"):
        reduce_model(bar_fe, ReductionOptions(coupling="glue"))
    with pytest.raises(ReductionError, match="no elastic mode up to fmax = 1 Hz"):
        reduce_model(bar_fe, ReductionOptions(fmax=1.0))
    with pytest.raises(ReductionError, match="modes must be a positive count"):
        ReductionOptions(modes=0)
    with pytest.raises(ReductionError, match="fmax must be a positive, finite frequency"):
        ReductionOptions(fmax=float("inf"))  # used to hang: the band never ends
    with pytest.raises(ReductionError, match="n_fixed .* must be a positive count"):
        ReductionOptions(n_fixed=0)  # used to fall back to the default silently
    mesh = bar_fe.mesh
    both = dict(mesh.interfaces, again=mesh.interfaces["tip"])
    m2 = SolidMesh(mesh.points, mesh.tets, mesh.materials, mesh.material_names, both, source="x")
    with pytest.raises(ReductionError, match="interfaces 'tip' and 'again' share"):
        build_coupling(m2)
    m3 = SolidMesh(mesh.points, mesh.tets, mesh.materials, mesh.material_names, {"one": mesh.interfaces["tip"][:1]})
    with pytest.raises(ReductionError, match="collinear"):
        build_coupling(m3)
    import dataclasses
    bare = dataclasses.replace(bar_fe, mesh=SolidMesh(mesh.points, mesh.tets, mesh.materials,
                                                       mesh.material_names, {}, source="nogroups.msh"))
    with pytest.raises(ReductionError, match="no interface groups"):
        reduce_model(bare)


def test_sid_options_out_of_range_are_errors(bar_fe):
    from fembs_py.reduction.sid_build import build_sid

    red = reduce_model(bar_fe, ReductionOptions(modes=2, n_fixed=8))
    for zeta in (2.0, -0.1, float("nan"), [0.01, 0.02, 0.03]):
        with pytest.raises(ReductionError, match="expected modal damping ratios 0 <= zeta <= 1"):
            build_sid(red, damping=zeta)
    with pytest.raises(ReductionError, match="output nodes: -1 asked, expected 0"):
        build_sid(red, output_nodes=-1)
    assert build_sid(red, damping=[0.01, 0.02], output_nodes=3).De.m0.shape == (2, 2)


@pytest.mark.parametrize("case", ["bar-krylov", "bar-modes", "block-exhausted"])
def test_reduced_matrices_are_the_basis_projection(bar_fe, case):
    """cb.K reuses the Krylov basis' product K_ii Q instead of forming K V again (issue 16):
    cb.K and cb.M must equal V^T K V and V^T M V of the basis formed directly, also on the
    18-tet block of meshes/block_mm.inp, whose 30 interior DOFs the Krylov space exhausts
    (there the M Q carried beside Q is roundoff, which once gave 20 % frequency errors).
    1e-12 of the largest entry: the same products summed in another order (~1e-15
    relative), while a wrong block is O(1) off."""
    from pathlib import Path

    from fembs_py.fe import build_fe_model
    from fembs_py.mesh.read import read_mesh
    from fembs_py.reduction.craig_bampton import craig_bampton

    if case == "block-exhausted":
        fe = build_fe_model(read_mesh(Path(__file__).parents[2] / "meshes" / "block_mm.inp", "mm-t-s"))
    else:
        fe = bar_fe
    cpl = build_coupling(fe.mesh, "rbe2")
    K, M = cpl.project(fe.K), cpl.project(fe.M)
    n_fixed = 30 if case == "block-exhausted" else 24
    cb = craig_bampton(K, M, cpl.n_boundary, n_fixed, method="modes" if case == "bar-modes" else "krylov")
    for red, full in ((cb.K, K), (cb.M, M)):
        ref = cb.V.T @ (full @ cb.V)
        np.testing.assert_allclose(red, 0.5 * (ref + ref.T), rtol=0, atol=1e-12 * np.abs(ref).max())
