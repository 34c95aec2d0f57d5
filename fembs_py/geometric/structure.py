"""The full FE model as the geometric-stiffness and FRM stages see it, and its static solver.

The stages work in the *model space*: the DOFs the reduction solves in (the solid
DOFs with the interface couplings applied, plus the 6-DOF master nodes). A sparse
map ``T`` takes model-space vectors to the solid nodal displacements (interleaved,
``dof = 3 * node + component``) on which stresses are computed; ``T = None`` means
the model space is the solid space.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import ReductionError
from ..reduction.solver import factorize
from ..sid.model import skew

log = logging.getLogger(__name__)

#: Names of the six master DOFs, in the order of the contract: [ux uy uz rx ry rz].
DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True, eq=False)
class StructureModel:
    """A full FE model in the model space.

    Parameters
    ----------
    K, M
        Stiffness [N/m] and mass [kg] matrices in the model space, (n, n), symmetric.
    points
        Solid node positions [m], (nn, 3), body frame.
    cells
        Tet4 or tet10 connectivity (ne, 4|10), meshio order (see :mod:`.kernel`).
    lam, mu
        Lame constants [Pa], scalars or per element (as the FE model holds them).
    interfaces
        Interface name -> the 6 model-space DOF indices of its master [ux uy uz rx ry rz].
    master_points
        Interface name -> master position [m], (3,).
    T
        Sparse (3 nn, n) map model space -> solid nodal displacements; None = identity.
    M_solid
        Solid consistent mass (3 nn, 3 nn) [kg] for body forces; None = ``M`` (needs T None).
    origin
        Body frame origin [m] in the coordinates of ``points`` (axes parallel). Centrifugal
        loads and rigid-body modes refer to it.
    """

    K: sp.spmatrix
    M: sp.spmatrix
    points: np.ndarray
    cells: np.ndarray
    lam: float | np.ndarray
    mu: float | np.ndarray
    interfaces: Mapping[str, np.ndarray] = field(default_factory=dict)
    master_points: Mapping[str, np.ndarray] = field(default_factory=dict)
    T: sp.spmatrix | None = None
    M_solid: sp.spmatrix | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        n = self.K.shape[0]
        if self.K.shape != (n, n) or self.M.shape != (n, n):
            raise ReductionError(f"K and M must be square of equal size, got {self.K.shape}, {self.M.shape}")
        nsolid = 3 * len(self.points)
        if self.T is None and n != nsolid:
            raise ReductionError(f"without T the model space must be the solid space ({nsolid} DOFs), got {n}")
        if self.T is not None and self.T.shape != (nsolid, n):
            raise ReductionError(f"T must be ({nsolid}, {n}), got {self.T.shape}")
        for name, dofs in self.interfaces.items():
            if np.shape(dofs) != (6,):
                raise ReductionError(f"interface {name!r}: expected 6 master DOF indices, got {np.shape(dofs)}")
            if name not in self.master_points:
                raise ReductionError(f"interface {name!r}: no master position given")

    @property
    def n(self) -> int:
        return self.K.shape[0]

    def to_solid(self, v: np.ndarray) -> np.ndarray:
        """Model-space vectors (n,) or (n, k) -> solid nodal displacements (3 nn,) or (3 nn, k)."""
        return v if self.T is None else self.T @ v

    def mass_solid(self) -> sp.spmatrix:
        return self.M if self.M_solid is None else self.M_solid

    def interface(self, name: str) -> np.ndarray:
        try:
            return np.asarray(self.interfaces[name], dtype=np.int64)
        except KeyError:
            raise ReductionError(
                f"no interface {name!r}; the model has {sorted(self.interfaces)}"
            ) from None

    def to_model(self, f_solid: np.ndarray) -> np.ndarray:
        """Solid nodal loads -> model-space loads (``T^T f``)."""
        return f_solid if self.T is None else self.T.T @ f_solid

    @property
    def positions(self) -> np.ndarray:
        """Solid node positions relative to the frame origin [m], (nn, 3)."""
        return self.points - np.asarray(self.origin, dtype=float)

    def rigid_modes(self) -> np.ndarray:
        """Rigid-body modes (n, 6) in the model space: unit translations, then unit rotations
        [rad] about the frame origin."""
        origin = np.asarray(self.origin, dtype=float)
        r = self.points - origin
        nn = len(r)
        rs = np.zeros((nn, 3, 6))
        rs[:, :, :3] = np.eye(3)
        rs[:, :, 3:] = -skew(r)  # theta x r = -r~ theta
        rs = rs.reshape(3 * nn, 6)
        if self.T is None:
            return rs
        # masters carry the rotation itself; slaves and free solid DOFs follow T
        tt = (self.T.T @ self.T).tocsc()
        rv = np.zeros((self.n, 6))
        cover = np.asarray(abs(self.T).sum(axis=0)).ravel() > 0
        rv[cover] = spla.spsolve(tt[cover][:, cover], (self.T.T @ rs)[cover]).reshape(-1, 6)
        for name, dofs in self.interfaces.items():
            xm = np.asarray(self.master_points[name], dtype=float) - origin
            rv[dofs[:3], :3] = np.eye(3)
            rv[dofs[:3], 3:] = -skew(xm)
            rv[dofs[3:], :3] = 0.0
            rv[dofs[3:], 3:] = np.eye(3)
        res = np.abs(self.T @ rv - rs).max()
        if res > 1e-8 * max(1.0, np.abs(rs).max()):
            raise ReductionError(f"rigid-body modes not representable through T (residual {res:.2e} m)")
        return rv


def interface_loads(model: StructureModel, name: str, dirs=DIRECTIONS) -> np.ndarray:
    """Unit loads (n, len(dirs)) at an interface master: 1 N forces / 1 N m moments."""
    dofs = model.interface(name)
    out = np.zeros((model.n, len(dirs)))
    for k, d in enumerate(dirs):
        if d not in DIRECTIONS:
            raise ReductionError(f"interface {name!r}: unknown direction {d!r}; expected one of {DIRECTIONS}")
        out[dofs[DIRECTIONS.index(d)], k] = 1.0
    return out


@dataclass(frozen=True, eq=False)
class Condensation:
    """Static condensation on a Craig-Bampton boundary, to reuse its interior factorization.

    The boundary is the last ``nb`` model-space DOFs (the masters). With constraint modes
    ``psi = [-K_ii^-1 K_ib; I]`` the static solution of ``K u = f`` is
    ``u = psi u_b + [K_ii^-1 f_i; 0]`` with ``(psi^T K psi) u_b = psi^T f``.

    Attributes
    ----------
    psi
        Constraint modes (n, nb).
    kbb
        Condensed boundary stiffness ``psi^T K psi`` (nb, nb) [N/m].
    factor_ii
        Anything with ``solve(b)`` for the interior stiffness K_ii (first n - nb DOFs).
    """

    psi: np.ndarray
    kbb: np.ndarray
    factor_ii: object

    @property
    def nb(self) -> int:
        return self.psi.shape[1]


@dataclass
class StaticSolver:
    """One sparse factorization of K for many load cases (a class: it holds the factor).

    Parameters
    ----------
    model
        The FE model.
    frame
        Interface held fixed (its 6 master DOFs), or None for a free body solved by
        inertia relief: loads are made self-equilibrated against the rigid-body
        inertia forces (all six), the body is supported statically determinately at
        ``support`` (the 6 master DOFs of any interface), and the rigid part of the
        answer is removed (mean axes). A determinate support carries no reaction for a
        self-equilibrated load, so the stresses do not depend on its choice.
    support
        Interface used as the determinate support of a free body (default: the first).
    condensation
        Reuse a Craig-Bampton interior factorization instead of factorizing K again
        (the held DOFs must be boundary DOFs, as master DOFs are).
    """

    model: StructureModel
    frame: str | None = None
    support: str | None = None
    condensation: Condensation | None = None

    def __post_init__(self) -> None:
        m = self.model
        if self.frame is not None:
            fixed = m.interface(self.frame)
        else:
            if not m.interfaces:
                raise ReductionError("inertia relief needs an interface as the determinate support")
            self.support = self.support or next(iter(m.interfaces))
            fixed = m.interface(self.support)
            self._rigid = m.rigid_modes()
            mr = m.M @ self._rigid
            self._mr = mr
            self._rmr = self._rigid.T @ mr
        self.fixed = fixed
        free = np.ones(m.n, bool)
        free[fixed] = False
        self.free = np.flatnonzero(free)
        label = f"stiffness held at {self.frame or self.support!r}"
        c = self.condensation
        if c is None:
            self.factor = factorize(m.K.tocsr()[self.free][:, self.free], label=label)
            return
        ni = m.n - c.nb
        if c.psi.shape != (m.n, c.nb) or np.any(fixed < ni):
            raise ReductionError("condensation: held DOFs must lie in the boundary (the last nb DOFs)")
        keep = np.setdiff1d(np.arange(c.nb), fixed - ni)
        try:
            chol = sla.cho_factor(c.kbb[np.ix_(keep, keep)])
        except np.linalg.LinAlgError:
            raise ReductionError(f"condensed {label} is not positive definite") from None

        def solve_free(b: np.ndarray) -> np.ndarray:
            rhs = np.zeros((m.n,) + b.shape[1:])
            rhs[self.free] = b
            ub = np.zeros((c.nb,) + b.shape[1:])
            ub[keep] = sla.cho_solve(chol, (c.psi.T @ rhs)[keep])
            u = c.psi @ ub
            u[:ni] += c.factor_ii.solve(np.ascontiguousarray(rhs[:ni]))
            return u[self.free]

        self.factor = _Solve(solve_free)

    def elastic_part(self, x: np.ndarray) -> np.ndarray:
        """Free body: ``x - R C^-1 R^T M x`` (M-orthogonal to rigid motion); held: ``x``."""
        if self.frame is not None:
            return x
        return x - self._rigid @ np.linalg.solve(self._rmr, self._mr.T @ x)

    def equilibrate(self, f: np.ndarray) -> np.ndarray:
        """Inertia relief: ``f - M R (R^T M R)^-1 R^T f`` (free body), else ``f``."""
        if self.frame is not None:
            return f
        return f - self._mr @ np.linalg.solve(self._rmr, self._rigid.T @ f)

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Static displacements [m] (n, k) for loads (n, k) in the model space."""
        f = np.atleast_2d(np.asarray(f, dtype=float).T).T
        f = self.equilibrate(f)
        u = np.zeros_like(f)
        u[self.free] = self.factor.solve(np.ascontiguousarray(f[self.free]))
        if self.frame is None:
            reaction = f[self.fixed] - (self.model.K @ u)[self.fixed]
            scale = np.abs(f).max() + np.finfo(float).tiny
            if np.abs(reaction).max() > 1e-6 * scale:
                log.warning("inertia relief: support %r carries %.2e of the load; not determinate?",
                            self.support, np.abs(reaction).max() / scale)
            u = self.elastic_part(u)
        return u


@dataclass(frozen=True)
class _Solve:
    """``solve(b)`` of the supported stiffness through a condensation."""

    fn: object

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self.fn(np.asarray(b, dtype=float))
