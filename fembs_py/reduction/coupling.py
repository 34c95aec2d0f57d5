"""Interface master nodes and their couplings to the surface patches (RBE2, RBE3).

Full DOF vector (the issue-4 contract): ``u_full = [solid DOFs (3 * node + comp);
master DOFs (6 per interface, [ux uy uz rx ry rz], interfaces in order)]``, size
3n + 6 n_if. The couplings are linear constraints eliminated by a transformation
``u_full = T u_bar``: ``u_bar`` keeps the independent solid DOFs (ascending) and
then all master DOFs, so the Craig-Bampton boundary is the last 6 n_if entries.

- RBE2 (rigid spider): every patch node follows the master rigidly,
  u_s = u_m + theta_m x (x_s - x_m); all slave DOFs are dependent.
- RBE3 (distributing): the master moves with the weighted least-squares rigid
  fit of the patch, u_m = G u_s, G = (sum w S^T S)^-1 [w_s S_s^T], S_s = [I, -r~_s];
  six well-conditioned slave DOFs per interface (pivoted QR of G) become dependent.
  It adds no stiffness to the patch.
Weights are nodal areas of the patch (boundary triangles, tet10 faces split in four).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import ReductionError
from ..mesh.model import SolidMesh, surface_triangles
from ..sid.model import skew

COUPLINGS = ("rbe2", "rbe3")


@dataclass(frozen=True, eq=False)
class Interface:
    """A 6-DOF master node tied to a patch of solid nodes.

    Attributes
    ----------
    name
        Interface name (the SID node name).
    position
        Master position [m], the area-weighted centre of the patch, mesh frame.
    nodes
        Patch node indices (slaves), ascending.
    weights
        Nodal area weights [m^2] (or 1 for node sets off the surface, or the deck's RBE3
        weights), (len(nodes),).
    kind
        ``"rbe2"`` or ``"rbe3"``.
    """

    name: str
    position: np.ndarray
    nodes: np.ndarray
    weights: np.ndarray
    kind: str = "rbe2"


@dataclass(frozen=True, eq=False)
class Coupling:
    """The constraint elimination ``u_full = T u_bar``.

    Attributes
    ----------
    kind
        ``"rbe2"`` or ``"rbe3"``.
    interfaces
        The masters, in DOF order.
    n_solid
        Number of solid DOFs, 3n.
    T
        CSR (3n + 6 n_if) x n_bar.
    independent
        Positions in ``u_full`` of the first ``n_bar - 6 n_if`` entries of ``u_bar``.
    """

    kind: str
    interfaces: tuple[Interface, ...]
    n_solid: int
    T: sp.csr_matrix
    independent: np.ndarray

    @property
    def n_full(self) -> int:
        return self.n_solid + 6 * len(self.interfaces)

    @property
    def n_bar(self) -> int:
        return self.T.shape[1]

    @property
    def n_boundary(self) -> int:
        return 6 * len(self.interfaces)

    def master_dofs(self, name: str) -> np.ndarray:
        """The six positions of interface ``name``'s master in ``u_full``."""
        k = self.index(name)
        return self.n_solid + 6 * k + np.arange(6)

    def master_bar(self, name: str) -> np.ndarray:
        """The six positions of interface ``name``'s master in ``u_bar``."""
        k = self.index(name)
        return self.n_bar - self.n_boundary + 6 * k + np.arange(6)

    def index(self, name: str) -> int:
        names = [i.name for i in self.interfaces]
        if name not in names:
            raise ReductionError(f"no interface {name!r}; the mesh has {names}")
        return names.index(name)

    def project(self, A: sp.spmatrix) -> sp.csr_matrix:
        """T^T A T for a solid-DOF matrix A (3n x 3n) padded with zero master rows."""
        Ts = self.T[: self.n_solid]
        return (Ts.T @ (A @ Ts)).tocsr()


def build_interfaces(mesh: SolidMesh, kind: str = "rbe2") -> tuple[Interface, ...]:
    """Masters at the area-weighted patch centres with nodal area weights, or where and how a
    deck coupling puts them (``mesh.interface_masters``, ``_weights``, ``_kinds``; else ``kind``)."""
    tris = surface_triangles(mesh.tets)
    p = mesh.points
    area = 0.5 * np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
    out = []
    for name, nodes in mesh.interfaces.items():
        if len(nodes) == 0:
            raise ReductionError(f"interface {name!r} has no nodes")
        inside = np.zeros(mesh.n_nodes, dtype=bool)
        inside[nodes] = True
        sel = inside[tris].all(axis=1)
        w_all = np.zeros(mesh.n_nodes)
        if sel.any():
            np.add.at(w_all, tris[sel].ravel(), np.repeat(area[sel] / 3.0, 3))
            w = w_all[nodes]
            keep = w > 0
            nodes, w = nodes[keep], w[keep]
        else:
            w = np.ones(len(nodes))
        if name in mesh.interface_weights:
            nodes, w = mesh.interfaces[name], mesh.interface_weights[name]
        # as an offset from one patch node: a face at x = c gives exactly c (not c +- 1 ulp), so a
        # deck's reference node at the same place matches bit for bit
        centre = p[nodes[0]] + (w[:, None] * (p[nodes] - p[nodes[0]])).sum(axis=0) / w.sum()
        out.append(Interface(name, mesh.interface_masters.get(name, centre), nodes, w,
                             mesh.interface_kinds.get(name, kind).lower()))
    return tuple(out)


def _rigid_ok(iface: Interface, points: np.ndarray) -> None:
    r = points[iface.nodes] - iface.position
    if len(iface.nodes) < 3 or np.linalg.matrix_rank(r - r.mean(axis=0), tol=1e-9 * np.abs(r).max()) < 2:
        raise ReductionError(f"interface {iface.name!r}: its {len(iface.nodes)} node(s) are collinear; "
                             "a 6-DOF master needs at least three non-collinear patch nodes")


def parse_coupling_spec(spec: str) -> tuple[str, dict[str, str]]:
    """``"rbe2"``, ``"tip=rbe3"``, ``"rbe3,root=rbe2"`` -> (default kind, {interface: kind}).

    The per-interface kinds win over a deck's coupling type, which wins over the default.

    Raises
    ------
    ReductionError
        An unknown kind or an empty name.
    """
    default, per_name = "rbe2", {}
    for part in str(spec).split(","):
        name, eq, k = part.strip().rpartition("=")
        k = k.strip().lower()
        if k not in COUPLINGS or (eq and not name.strip()):
            raise ReductionError(f"unknown coupling {part.strip()!r}; expected rbe2, rbe3 or INTERFACE=rbe2|rbe3")
        if eq:
            per_name[name.strip()] = k
        else:
            default = k
    return default, per_name


def build_coupling(mesh: SolidMesh, kind: str = "rbe2", interfaces: tuple[Interface, ...] | None = None) -> Coupling:
    """Build the constraint transformation for all interfaces of ``mesh``.

    Raises
    ------
    ReductionError
        Unknown kind, overlapping patches, collinear patches.
    """
    default, per_name = parse_coupling_spec(kind)
    unknown = sorted(set(per_name) - set(mesh.interfaces))
    if unknown:
        raise ReductionError(f"coupling {kind!r}: no interface {unknown[0]!r}; the mesh has {list(mesh.interfaces)}")
    ifs = build_interfaces(mesh, default) if interfaces is None else interfaces
    ifs = tuple(dataclasses.replace(i, kind=per_name[i.name]) if i.name in per_name else i for i in ifs)
    for i in ifs:
        if i.kind not in COUPLINGS:
            raise ReductionError(f"unknown coupling {i.kind!r} of interface {i.name!r}; expected one of {COUPLINGS}")
    kinds = {i.kind for i in ifs}
    kind = kinds.pop() if len(kinds) == 1 else ",".join(f"{i.name}={i.kind}" for i in ifs)
    n = mesh.n_nodes
    ns = 3 * n
    owner = np.full(n, -1)
    for k, i in enumerate(ifs):
        clash = owner[i.nodes] >= 0
        if clash.any():
            other = ifs[int(owner[i.nodes][clash][0])].name
            raise ReductionError(f"interfaces {other!r} and {i.name!r} share {int(clash.sum())} node(s); "
                                 "patches must not overlap")
        owner[i.nodes] = k
        _rigid_ok(i, mesh.points)
    nm = len(ifs)
    rows, cols, vals = [], [], []
    dependent = np.zeros(ns, dtype=bool)
    dep_rows = []  # (dof rows (k,), full-column ids (k, c), values (k, c)) in u_full columns
    for k, i in enumerate(ifs):
        r = mesh.points[i.nodes] - i.position
        mcols = ns + 6 * k + np.arange(6)
        S = np.zeros((len(r), 3, 6))
        S[:, :, :3] = np.eye(3)
        S[:, :, 3:] = -skew(r)
        sdofs = (3 * i.nodes[:, None] + np.arange(3)).ravel()
        if i.kind == "rbe2":
            dependent[sdofs] = True
            dep_rows.append((sdofs, np.broadcast_to(mcols, (len(sdofs), 6)), S.reshape(-1, 6)))
        else:
            W = i.weights / i.weights.sum()
            A = np.einsum("s,sij,sik->jk", W, S, S)
            G = np.linalg.solve(A, (W[:, None, None] * S).transpose(2, 0, 1).reshape(6, -1))  # 6 x 3ns
            _, _, piv = sla.qr(G, pivoting=True, mode="economic")
            d = np.sort(piv[:6])
            rest = np.setdiff1d(np.arange(G.shape[1]), d)
            Gd = G[:, d]
            if np.linalg.cond(Gd) > 1e10:
                raise ReductionError(f"interface {i.name!r}: RBE3 patch is degenerate")
            # u_d = Gd^-1 (u_m - G_r u_r): rows for the dependent DOFs in u_full columns.
            Gi = np.linalg.inv(Gd)
            coef = np.hstack([Gi, -Gi @ G[:, rest]])
            fcols = np.concatenate([mcols, sdofs[rest]])
            dependent[sdofs[d]] = True
            dep_rows.append((sdofs[d], np.broadcast_to(fcols, (6, len(fcols))), coef))
    independent = np.nonzero(~dependent)[0]
    nbar = len(independent) + 6 * nm
    col_of = np.full(ns + 6 * nm, -1)
    col_of[independent] = np.arange(len(independent))
    col_of[ns:] = len(independent) + np.arange(6 * nm)
    rows.append(independent)
    cols.append(np.arange(len(independent)))
    vals.append(np.ones(len(independent)))
    rows.append(ns + np.arange(6 * nm))
    cols.append(len(independent) + np.arange(6 * nm))
    vals.append(np.ones(6 * nm))
    for drow, dcols, dval in dep_rows:
        c = col_of[dcols]
        if (c < 0).any():
            raise ReductionError("internal: dependent DOF refers to another dependent DOF")
        rows.append(np.repeat(drow, dcols.shape[1]))
        cols.append(c.ravel())
        vals.append(np.asarray(dval).ravel())
    T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(ns + 6 * nm, nbar))
    T.eliminate_zeros()
    return Coupling(kind, ifs, ns, T, independent)
