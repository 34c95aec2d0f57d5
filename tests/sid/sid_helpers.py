"""Helpers of the SID I/O tests: the shared FEMBS files and synthetic SIDs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fembs_py.sid import SID, LoadCase, Node, SurfaceMesh, Taylor, matrix_to_j6, skew

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "sid_examples"
EXAMPLES = ("example.sid_fem", "example_3_ev.sid_fem", "example_all_ev.sid_fem",
            "five_node_model.sid_fem")


def shared_file(name: str) -> Path:
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"shared SID example {path} is not available (needs ../shared beside the repo)")
    return path


def synthetic_sid(seed: int = 0, n_points: int = 40, n_nodes: int = 4, nq: int = 3, *,
                  extras: bool = True) -> SID:
    """A SID computed from a random point-mass body by the formulas of DESIGN.md Appendix A.

    Point masses make the mass matrix diagonal, so every term is a plain sum
    over the points; the result satisfies all consistency relations by
    construction (independently of ``check.py``, which only compares stored
    copies). ``extras`` adds sigma, order-1 phi, a surface, load cases,
    provenance and a validation table.
    """
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.5, 2.0, n_points)  # kg
    c = rng.normal(0.0, 0.3, (n_points, 3))  # m
    P = rng.normal(0.0, 0.01, (nq, n_points, 3))  # m per unit q
    mass = m.sum()
    eye = np.eye(3)
    mdcm0 = (m[:, None] * c).sum(0)
    ct0 = np.einsum("a,kai->ki", m, P)
    j0 = np.einsum("a,aij->ij", m, np.einsum("ai,ai->a", c, c)[:, None, None] * eye
                   - np.einsum("ai,aj->aij", c, c))
    cp = np.einsum("ai,kai->ka", c, P)
    j1 = (2.0 * np.einsum("a,ka->k", m, cp)[:, None, None] * eye
          - np.einsum("a,ai,kaj->kij", m, c, P) - np.einsum("a,kai,aj->kij", m, P, c))
    cr0 = np.einsum("a,kai->ki", m, np.cross(c[None], P))
    # cross[k, i, a, :] = P_k,a x P_i,a;  dCr(i,:)/dq_k = sum_a m_a (P_k,a x P_i,a)
    cross = np.cross(P[:, None], P[None, :])
    dcr = np.einsum("a,kiax->kix", m, cross)  # (k, i, axis)
    cr1 = dcr.transpose(1, 2, 0)  # m1[i, axis, k]
    me = np.einsum("a,kax,lax->kl", m, P, P)
    gr_blocks = -2.0 * np.einsum("a,aij,kajl->kil", m, skew(c), skew(P))  # (k, 3, 3)
    gr = gr_blocks.transpose(1, 2, 0).reshape(3, 3 * nq)  # column a*nq + k
    ge = 2.0 * cr1.reshape(nq, 3 * nq)
    j16 = matrix_to_j6(j1)  # (nq, 6) [11 22 33 12 13 23]
    oe0 = j16[:, [0, 1, 2, 3, 5, 4]] * np.array([-0.5, -0.5, -0.5, -1.0, -1.0, -1.0])
    oe1 = rng.normal(0.0, 1e-3, (nq, 6, nq))
    ke = np.diag(np.sort(rng.uniform(1e3, 1e6, nq)))
    de = 0.01 * ke
    nodes = []
    picks = rng.choice(n_points, n_nodes, replace=False)
    for i, a in enumerate(picks):
        phi0 = P[:, a, :].T  # (3, nq)
        psi0 = rng.normal(0.0, 0.05, (3, nq))
        ap1 = skew(psi0.T).transpose(1, 2, 0)
        phi1 = rng.normal(0.0, 1e-4, (3, nq, nq)) if extras and i == 0 else None
        sigma = Taylor(rng.normal(0.0, 1e6, (6, nq)), nq, name="sigma") if extras else None
        name = f"iface {i}" if extras and i % 2 else str(1000 + int(a))
        nodes.append(Node(name, Taylor(c[a][:, None], nq, phi0[:, None, :], name="origin"),
                          Taylor(phi0, nq, phi1, name="phi"), Taylor(psi0, nq, name="psi"),
                          Taylor(eye, nq, ap1, name="AP"), sigma))
    terms = dict(
        mdCM=Taylor(mdcm0[:, None], nq, ct0.T[:, None, :], name="mdCM"),
        J=Taylor(matrix_to_j6(j0)[:, None], nq, j16.T[:, None, :], name="J"),
        Ct=Taylor(ct0, nq, name="Ct"), Cr=Taylor(cr0, nq, cr1, name="Cr"),
        Me=Taylor(me, nq, structure=2, name="Me"), Gr=Taylor(gr, nq, name="Gr"),
        Ge=Taylor(ge, nq, name="Ge"), Oe=Taylor(oe0, nq, oe1, name="Oe"),
        ksigma=Taylor.zeros(nq, 1, nq, name="ksigma"),
        Ke=Taylor(ke, nq, structure=2, name="Ke"), De=Taylor(de, nq, structure=2, name="De"),
    )
    kw = {}
    if extras:
        pts = c[:6]
        kw = dict(
            surface=SurfaceMesh(pts, np.array([[0, 1, 2], [3, 4, 5]]), P[:, :6, :]),
            load_cases=(LoadCase("force:tip:x", "node_force", _sym(rng.normal(size=(nq, nq))),
                                 nodes[0].name, 0),
                        LoadCase("centrifugal:w1w2", "centrifugal",
                                 _sym(rng.normal(size=(nq, nq))), "", 3)),
            provenance={"tool": "tests", "seed": str(seed)},
            validation={"frequency_full_hz": rng.uniform(1, 100, nq),
                        "frequency_reduced_hz": rng.uniform(1, 100, nq)},
        )
    return SID(mass, tuple(f"mode {k + 1}" for k in range(nq)), tuple(nodes), **terms,
               name=f"synthetic{seed}", comment=f"synthetic point-mass body, seed {seed}", **kw)


def modal_model(directory: Path, sid_name: str, body: str = "rod") -> Path:
    """A flexsim model file with one free modal body ``body`` reading ``sid_name``."""
    path = directory / "model.toml"
    path.write_text(f'[simulation]\nt_end = 1.0\n\n[bodies.{body}]\ntype = "modal"\n'
                    f'sid = "{sid_name}"\n')
    return path


def _sym(a: np.ndarray) -> np.ndarray:
    """Symmetric part: projected geometric stiffness matrices are symmetric."""
    return 0.5 * (a + a.T)


def taylor_pairs(a: SID, b: SID):
    """(label, Taylor of a, Taylor of b) for every term of two SIDs with the same nodes."""
    assert a.node_names == b.node_names
    for term in ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De"):
        yield term, getattr(a, term), getattr(b, term)
    for na, nb in zip(a.nodes, b.nodes):
        for term in ("origin", "phi", "psi", "AP", "sigma"):
            ta, tb = getattr(na, term), getattr(nb, term)
            assert (ta is None) == (tb is None), f"node {na.name}.{term}"
            if ta is not None:
                yield f"node {na.name}.{term}", ta, tb


def assert_same_sid(a: SID, b: SID, rtol: float = 0.0) -> None:
    """Equal core data; ``rtol=0`` demands bit-exact arrays, else elementwise relative."""
    assert a.mass == pytest.approx(b.mass, rel=rtol, abs=0)
    assert a.ielastq == b.ielastq and a.name == b.name and a.comment == b.comment
    assert [n.rframe for n in a.nodes] == [n.rframe for n in b.nodes]
    for label, ta, tb in taylor_pairs(a, b):
        assert (ta.order, ta.structure, ta.nqn) == (tb.order, tb.structure, tb.nqn), label
        for x, y in ((ta.m0, tb.m0), (ta.m1, tb.m1)):
            if x is None:
                assert y is None, label
            elif rtol == 0.0:
                assert np.array_equal(x, y), label
            else:
                np.testing.assert_allclose(y, x, rtol=rtol, atol=0, err_msg=label)
