"""SID of a lumped-mass cantilever beam: a reference body for tests and benchmarks (a test
fixture, kept out of the product; benchmarks/simulator.py imports it from here).

The beam lies on the body x axis from 0 to ``length``, clamped at x = 0 (the body
frame is the clamped end). Point masses sit at the N + 1 equally spaced nodes
(half masses at the ends); Euler-Bernoulli elements (axial, two bending planes,
torsion) connect them and their rotations, which carry no mass, are condensed out.
Because the mass is lumped, every SID volume integral is an exact finite sum
(DESIGN.md appendix A with m_ab = m_a delta_ab), including the second-order terms.

Second-order (geometric) terms follow from the second-order displacement field of
the chain: the axial shortening of node a is -1/2 sum_{e <= a} |dv_e|^2 / L_e (dv_e the
transverse displacement difference over element e). Hence
``phi.m1[x]`` of node a = -(geometric stiffness of a unit tension in the elements up to a),
``Ct.m1[:, x, :] = sum_a m_a phi_a.m1[x]`` and the centrifugal stiffening in ``Oe.m1``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from fembs_py.sid.model import SID, Node, Taylor, matrix_to_j6, skew


def _beam_stiffness(n_el, L, E, G, A, Iy, Iz, It):
    """Global stiffness (6 DOFs per node: u v w rx ry rz) of the element chain."""
    n = 6 * (n_el + 1)
    K = np.zeros((n, n))
    le = L / n_el
    kb = lambda EI: EI / le ** 3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le * le, -6 * le, 2 * le * le],
                                              [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le * le, -6 * le, 4 * le * le]])
    for e in range(n_el):
        a, b = 6 * e, 6 * (e + 1)
        for (i, j), k in (((0, 0), E * A / le), ((3, 3), G * It / le)):
            idx = [a + i, b + i]
            K[np.ix_(idx, idx)] += k * np.array([[1, -1], [-1, 1]])
        # xy plane: v, rz with rz = v'; xz plane: w, ry with ry = -w'
        idx = [a + 1, a + 5, b + 1, b + 5]
        K[np.ix_(idx, idx)] += kb(E * Iz)
        idx = [a + 2, a + 4, b + 2, b + 4]
        S = np.diag([1.0, -1.0, 1.0, -1.0])
        K[np.ix_(idx, idx)] += S @ kb(E * Iy) @ S
    return K


def lumped_beam_sid(length=1.0, n_elements=10, E=2.1e11, rho=7850.0, width=0.02, height=0.02,
                    nu=0.3, n_modes=6, geometric=True, hub_inertia=(0.0, 0.0, 0.0),
                    name="beam") -> SID:
    """SID of a clamped-free lumped-mass beam with a rectangular section.

    Parameters
    ----------
    length, width, height
        Beam length along x, section sizes along y and z [m].
    n_elements
        Number of elements (nodes ``n0`` .. ``nN``; also named ``root`` and ``tip``).
    E, rho, nu
        Young's modulus [Pa], density [kg/m^3], Poisson ratio.
    n_modes
        Lowest modes kept (mass-normalized, Me = I).
    hub_inertia
        Principal inertia [kg m^2] of a massless-but-inertial hub at the clamped end
        (point masses on a line have no inertia about it; a free body needs some).
    geometric
        Include the second-order terms (node phi.m1, Ct.m1, centrifugal part of Oe.m1);
        the kinematic first-order terms (mdCM, J, Cr, Oe) are always there.
    """
    N = int(n_elements)
    A = width * height
    Iz = width ** 3 * height / 12.0   # bending in xy (deflection along y)
    Iy = width * height ** 3 / 12.0   # bending in xz
    It = 0.141 * max(width, height) * min(width, height) ** 3
    G = E / (2 * (1 + nu))
    K = _beam_stiffness(N, length, E, G, A, Iy, Iz, It)
    xs = np.linspace(0.0, length, N + 1)
    m_node = np.full(N + 1, rho * A * length / N)
    m_node[[0, -1]] *= 0.5
    free = np.arange(6, 6 * (N + 1))
    tr = np.array([d for d in free if d % 6 < 3])
    rot = np.array([d for d in free if d % 6 >= 3])
    Krr = K[np.ix_(rot, rot)]
    T = -np.linalg.solve(Krr, K[np.ix_(rot, tr)])
    Kc = K[np.ix_(tr, tr)] + K[np.ix_(tr, rot)] @ T
    Kc = 0.5 * (Kc + Kc.T)
    Mc = np.repeat(m_node[1:], 3)
    w2, X = eigh(Kc, np.diag(Mc), subset_by_index=[0, n_modes - 1])
    nq = n_modes
    P = np.zeros((N + 1, 3, nq))       # translations per node
    P[1:] = X.reshape(N, 3, nq)
    Psi = np.zeros((N + 1, 3, nq))
    Psi[1:] = (T @ X).reshape(N, 3, nq)
    c = np.zeros((N + 1, 3))
    c[:, 0] = xs
    m = m_node
    mass = float(m.sum())
    # ---- order 0 and kinematic order 1
    md0 = (m[:, None] * c).sum(0)
    md1 = np.einsum("a,ark->rk", m, P)
    J0 = np.einsum("a,ar,ar->", m, c, c) * np.eye(3) - np.einsum("a,ar,as->rs", m, c, c)
    J0 = J0 + np.diag(np.asarray(hub_inertia, dtype=float))
    cP = np.einsum("ar,ark->ak", c, P)
    J1 = (2 * np.einsum("a,ak->k", m, cP)[:, None, None] * np.eye(3)
          - np.einsum("a,ar,ask->krs", m, c, P) - np.einsum("a,ark,as->krs", m, P, c))
    Ct0 = md1.T.copy()
    crossP = np.cross(c[:, :, None], P, axis=1)  # (a, 3, k): c_a x P_k,a
    Cr0 = np.einsum("a,ark->kr", m, crossP)
    # Cr1[i, :, k] = sum m P_k x P_i
    PkxPi = np.cross(P[:, :, :, None], P[:, :, None, :], axis=1)  # (a, 3, k, i)
    Cr1 = np.einsum("a,arki->irk", m, PkxPi)
    Me = np.einsum("ark,arl->kl", m[:, None, None] * P, P)
    Gr = -2.0 * np.einsum("a,ars,astk->krt", m, skew(c), skew(P.transpose(0, 2, 1)).transpose(0, 2, 3, 1))
    Ge = 2.0 * Cr1.transpose(2, 0, 1)  # blocks k: (i, 3)
    Oe0 = np.stack([-J1[:, 0, 0] / 2, -J1[:, 1, 1] / 2, -J1[:, 2, 2] / 2,
                    -J1[:, 0, 1], -J1[:, 1, 2], -J1[:, 0, 2]], axis=1)
    PP = np.einsum("a,ari,ask->irsk", m, P, P)  # sum m P_i,r P_k,s
    dot = np.einsum("irrk->ik", PP)
    Oe1 = np.stack([PP[:, 0, 0] - dot, PP[:, 1, 1] - dot, PP[:, 2, 2] - dot,
                    PP[:, 0, 1] + PP[:, 1, 0], PP[:, 1, 2] + PP[:, 2, 1], PP[:, 0, 2] + PP[:, 2, 0]], axis=1)
    # ---- second-order field of the chain: geometric stiffness of unit tension per element
    le = length / N
    dP = P[1:, 1:3, :] - P[:-1, 1:3, :]                   # (e, 2, k) transverse differences
    Ge_el = np.einsum("eri,erk->eik", dP, dP) / le        # (e, i, k)
    Gcum = np.concatenate([np.zeros((1, nq, nq)), np.cumsum(Ge_el, axis=0)])  # up to node a
    phi1 = np.zeros((N + 1, 3, nq, nq))
    Ct1 = np.zeros((nq, 3, nq))
    if geometric:
        phi1[:, 0] = -Gcum
        Ct1[:, 0, :] = np.einsum("a,aik->ik", m, phi1[:, 0])
        # centrifugal load on node a along x: m_a (w~w~ c_a)_x = -m_a x_a (w2^2 + w3^2)
        cent = np.einsum("a,aik->ik", -m * xs, phi1[:, 0])
        Oe1[:, 1, :] += cent
        Oe1[:, 2, :] += cent
    J6 = matrix_to_j6(J0)[:, None]
    J6_1 = matrix_to_j6(J1).T[:, None, :]
    T_ = Taylor
    Ke = X.T @ Kc @ X
    Ke = 0.5 * (Ke + Ke.T)
    nodes = []
    for a in range(N + 1):
        names = [f"n{a}"] + (["root"] if a == 0 else []) + (["tip"] if a == N else [])
        AP1 = skew(Psi[a].T).transpose(1, 2, 0)
        for nm in names:
            nodes.append(Node(nm, T_(c[a][:, None], nq, P[a][:, None, :], name="origin"),
                              T_(P[a], nq, phi1[a] if geometric else None, name="phi"),
                              T_(Psi[a], nq, name="psi"), T_(np.eye(3), nq, AP1, name="AP")))
    return SID(
        mass=mass, ielastq=tuple(f"mode {k + 1}" for k in range(nq)), nodes=tuple(nodes),
        mdCM=T_(md0[:, None], nq, md1[:, None, :], name="mdCM"),
        J=T_(J6, nq, J6_1, name="J"),
        Ct=T_(Ct0, nq, Ct1 if geometric else None, name="Ct"),
        Cr=T_(Cr0, nq, Cr1, name="Cr"),
        Me=T_(Me, nq, structure=2, name="Me"),
        Gr=T_(Gr.transpose(1, 2, 0).reshape(3, 3 * nq), nq, name="Gr"),
        Ge=T_(Ge.transpose(1, 2, 0).reshape(nq, 3 * nq), nq, name="Ge"),
        Oe=T_(Oe0, nq, Oe1, name="Oe"),
        ksigma=T_(np.zeros((nq, 1)), nq, name="ksigma"),
        Ke=T_(Ke, nq, structure=2, name="Ke"),
        De=T_(np.zeros((nq, nq)), nq, structure=2, name="De"),
        name=name, comment="lumped-mass cantilever (flexsim.mbs.lumped)",
    )

