"""Test fixture: a solid bar assembled with scikit-fem's stock forms, RBE2 spiders at the ends.

Independent of the FE helper's assembly on purpose (a second implementation of K and M).
DOF order: node-major interleaved (dof = 3 node + component); skfem's ElementVector numbers
its DOFs that way, and its local tet10 node order is the meshio order (checked in the tests).
Model space: the solid DOFs of the non-slave nodes, then each master's 6 DOFs [ux uy uz rx ry rz].
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from fembs_py.geometric.structure import StructureModel
from fembs_py.sid.model import skew

STEEL = dict(E=210e9, nu=0.3, rho=7850.0)


def skfem_bar(L, b, h, nx, ny, nz, *, order=2, E=STEEL["E"], nu=STEEL["nu"], rho=STEEL["rho"]):
    """Points (nn,3), cells (ne,4|10), K, M (solid space) of a bar along x, section b (y) x h (z)."""
    from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, MeshTet, asm
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    mesh = MeshTet.init_tensor(np.linspace(0, L, nx + 1), np.linspace(-b / 2, b / 2, ny + 1),
                               np.linspace(-h / 2, h / 2, nz + 1))
    elem = ElementVector(ElementTetP2() if order == 2 else ElementTetP1())
    basis = Basis(mesh, elem, intorder=4)

    @BilinearForm
    def mass(u, v, w):
        return rho * dot(u, v)

    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis).tocsr()
    M = asm(mass, basis).tocsr()
    points = basis.doflocs[:, 0::3].T.copy()
    cells = (basis.element_dofs[0::3].T // 3).astype(np.int64)
    return points, cells, K, M


def rbe2_model(points, cells, K, M, patches, *, E=STEEL["E"], nu=STEEL["nu"]):
    """StructureModel with rigid spiders: ``patches`` maps name -> (slave node ids, master position)."""
    nn = len(points)
    slave = np.zeros(nn, bool)
    for ids, _ in patches.values():
        slave[ids] = True
    indep = np.flatnonzero(np.repeat(~slave, 3))
    n = len(indep) + 6 * len(patches)
    rows, cols, vals = list(indep), list(range(len(indep))), [1.0] * len(indep)
    interfaces, masters = {}, {}
    for k, (name, (ids, xm)) in enumerate(patches.items()):
        base = len(indep) + 6 * k
        interfaces[name] = np.arange(base, base + 6)
        masters[name] = np.asarray(xm, float)
        r = points[ids] - masters[name]
        for s, rs in zip(ids, r):
            blk = np.hstack([np.eye(3), -skew(rs)])  # u_s = u_m + theta x r
            for i in range(3):
                for j in range(6):
                    if blk[i, j] != 0.0:
                        rows.append(3 * s + i)
                        cols.append(base + j)
                        vals.append(blk[i, j])
    T = sp.csr_matrix((vals, (rows, cols)), shape=(3 * nn, n))
    return StructureModel((T.T @ K @ T).tocsr(), (T.T @ M @ T).tocsr(), points, cells, *lame(E, nu),
                          interfaces, masters, T, M)


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame constants (lambda, mu) [Pa] of Young's modulus E [Pa] and Poisson's ratio nu."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def bar_with_ends(L, b, h, nx, ny, nz, *, order=2, **mat):
    """The bar with interfaces "root" (x = 0) and "tip" (x = L), masters at the face centres."""
    points, cells, K, M = skfem_bar(L, b, h, nx, ny, nz, order=order, **mat)
    tol = 1e-9 * L
    patches = {"root": (np.flatnonzero(np.abs(points[:, 0]) < tol), [0.0, 0.0, 0.0]),
               "tip": (np.flatnonzero(np.abs(points[:, 0] - L) < tol), [L, 0.0, 0.0])}
    kw = {k: v for k, v in mat.items() if k in ("E", "nu")}
    return rbe2_model(points, cells, K, M, patches, **kw)


def clamped_modes(model, frame, nq):
    """Lowest nq eigenmodes (n, nq), mass-normalized, with the frame interface held, and f [Hz]."""
    import scipy.sparse.linalg as spla

    free = np.setdiff1d(np.arange(model.n), model.interface(frame))
    kff = model.K[free][:, free].tocsc()
    mff = model.M[free][:, free].tocsc()
    w2, x = spla.eigsh(kff, k=nq, M=mff, sigma=0.0)
    order = np.argsort(w2)
    phi = np.zeros((model.n, nq))
    phi[free] = x[:, order]
    return phi, np.sqrt(w2[order]) / (2 * np.pi)


def minimal_sid(model, modes, freqs=None):
    """A SID with the terms the geometric checks read (Me, Ke, nodes, Oe.m1 softening).

    Oe.m1 holds the centrifugal softening sum m_ab P_i,a^T A_j P_k,b (DESIGN.md Appendix A)
    so that spin checks see the whole Oe.m1; the remaining inertia terms are zero here
    (they are the FE helper's and do not enter these checks).
    """
    from fembs_py.geometric.loadcases import centrifugal_coefficients
    from fembs_py.sid.model import SID, Node, Taylor

    nq = modes.shape[1]
    me = modes.T @ (model.M @ modes)
    ke = modes.T @ (model.K @ modes)
    m_s = model.mass_solid().tocsr()[0::3, 0::3]
    p = model.to_solid(modes).reshape(-1, 3, nq)
    oe1 = np.zeros((nq, 6, nq))
    for j, a in enumerate(centrifugal_coefficients()):
        pa = np.einsum("ncq,dc->ndq", p, a)  # A applied to each nodal vector
        oe1[:, j, :] = sum(p[:, c, :].T @ (m_s @ pa[:, c, :]) for c in range(3))
    nodes = []
    for name, dofs in model.interfaces.items():
        phi0 = modes[dofs[:3]]
        psi0 = modes[dofs[3:]]
        ap1 = np.stack([skew(psi0[:, k]) for k in range(nq)], axis=-1)
        nodes.append(Node(name, Taylor(model.master_points[name][:, None], nq, phi0[:, None, :]),
                          Taylor(phi0, nq), Taylor(psi0, nq), Taylor(np.eye(3), nq, ap1)))
    z = lambda r, c, **kw: Taylor(np.zeros((r, c)), nq, **kw)  # noqa: E731
    mass = float(np.ones(model.M_solid.shape[0] // 3) @ m_s @ np.ones(m_s.shape[0]))
    names = [f"mode {k + 1}" + (f": {freqs[k]:.1f} Hz" if freqs is not None else "") for k in range(nq)]
    return SID(mass, names, nodes, z(3, 1), z(6, 1), z(nq, 3), z(nq, 3), Taylor(0.5 * (me + me.T), nq),
               z(3, 3 * nq), z(nq, 3 * nq), Taylor(np.zeros((nq, 6)), nq, oe1), z(nq, 1),
               Taylor(0.5 * (ke + ke.T), nq), z(nq, nq))


def free_modes(model, nq):
    """Lowest nq elastic free-free modes (n, nq), mass-normalized (rigid modes skipped), and f [Hz]."""
    import scipy.sparse.linalg as spla

    shift = -(2 * np.pi * 1.0) ** 2  # K is singular: shift below zero
    w2, x = spla.eigsh(model.K.tocsc(), k=nq + 6, M=model.M.tocsc(), sigma=shift)
    order = np.argsort(w2)[6:]
    if np.sqrt(abs(w2[np.argsort(w2)[5]])) > 1e-3 * np.sqrt(w2[order[0]]):
        raise AssertionError("fixture: the six lowest modes are not rigid")
    return x[:, order], np.sqrt(w2[order]) / (2 * np.pi)
