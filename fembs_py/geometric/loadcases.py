"""Unit load cases of the geometric stiffness: loads, static solutions, projected matrices.

Sign conventions (derived in ``docs/geometric-stiffness.md``). Every case ``j`` is a
unit load; its static solution gives stresses sigma_j and the projected initial-stress
matrix ``KG_j = Phi^T K_sigma(sigma_j) Phi`` (nq x nq). A load of size ``s_j`` stiffens
the modal equation by ``s_j KG_j`` (tension: positive definite).

- ``node_force`` / ``node_moment``: 1 N (1 N m) at an interface master along axis ``i``.
- ``centrifugal``: the inertia body force of the centrifugal product ``w6_j`` (Oe column
  order [w1^2 w2^2 w3^2 w1w2 w2w3 w1w3]): ``b_j = -rho A_j c`` with
  ``w~ w~ = sum_j w6_j A_j``, i.e. the outward centrifugal force per unit product.
- ``acceleration``: the body force ``b_i = -rho e_i`` per unit ``(a - g)_i``
  (frame acceleration minus gravity), the load behind the term ``Ct (a - g)``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import ReductionError
from ..sid.model import OE_INDEX, LoadCase
from .kernel import (assemble_scalar, element_geometric_stiffness, element_geometry, expand_vector,
                     geometric_stiffness_scalar, project_scalar, stresses)
from .structure import DIRECTIONS, StaticSolver, StructureModel, interface_loads

log = logging.getLogger(__name__)

#: Names of the six centrifugal products, in Oe column order.
PRODUCT_NAMES = tuple(f"w{a + 1}w{b + 1}" if a != b else f"w{a + 1}^2" for a, b in OE_INDEX)
AXES = ("x", "y", "z")


def centrifugal_coefficients() -> np.ndarray:
    """A_j (6, 3, 3) with ``w~ w~ = sum_j w6_j A_j`` in Oe column order."""
    a = np.zeros((6, 3, 3))
    for j, (p, q) in enumerate(OE_INDEX):
        if p == q:
            a[j] = -np.eye(3)
            a[j, p, p] = 0.0  # w w^T - |w|^2 I: the diagonal of w_p^2 misses axis p
        else:
            a[j, p, q] = a[j, q, p] = 1.0
    return a


def body_force_loads(model: StructureModel) -> tuple[np.ndarray, np.ndarray]:
    """Consistent body-force loads in the model space.

    Returns
    -------
    centrifugal
        (n, 6) [N per (rad/s)^2]: ``-M (A_j c)`` for the six products (Oe order).
    acceleration
        (n, 3) [N per m/s^2]: ``-M e_i`` per unit ``(a - g)_i``.

    Positions are interpolated like displacements, so ``integral N_a rho (A c) dV``
    is exactly ``sum_b m_ab A c_b`` with the consistent mass: nothing is lumped.
    """
    ms = model.mass_solid()
    c = model.positions
    nn = len(c)
    fields = np.empty((3 * nn, 9))
    for j, a in enumerate(centrifugal_coefficients()):
        fields[:, j] = (c @ a.T).ravel()
    for i in range(3):
        e = np.zeros((nn, 3))
        e[:, i] = 1.0
        fields[:, 6 + i] = e.ravel()
    f = -model.to_model(ms @ fields)
    return f[:, :6], f[:, 6:]


@dataclass(frozen=True)
class LoadCaseSet:
    """Projected geometric stiffness of all unit load cases.

    Attributes
    ----------
    cases
        One :class:`~fembs_py.sid.model.LoadCase` per unit load.
    frame
        Held interface, or None (inertia relief).
    max_stress
        Largest von Mises stress [Pa per unit load] of each case (diagnostics).
    """

    cases: tuple[LoadCase, ...]
    frame: str | None
    max_stress: tuple[float, ...]

    def get(self, name: str) -> LoadCase:
        for c in self.cases:
            if c.name == name:
                return c
        raise ReductionError(f"no load case {name!r}; have {[c.name for c in self.cases]}")


def _von_mises(sig: np.ndarray) -> float:
    dev = sig - np.trace(sig, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    return float(np.sqrt(1.5 * np.max(np.sum(dev * dev, axis=(-2, -1)))))


def compute_load_cases(
    model: StructureModel,
    modes: np.ndarray,
    *,
    frame: str | None = None,
    interfaces: tuple[str, ...] | None = None,
    moments: bool = True,
    centrifugal: bool = True,
    acceleration: bool = True,
    solver: StaticSolver | None = None,
) -> LoadCaseSet:
    """Unit load cases on the full model, projected onto ``modes``.

    Parameters
    ----------
    model
        The full FE model (model space).
    modes
        Kept mode vectors (n, nq) in the model space (the SID's modes).
    frame
        Interface the body frame is held at; None = free body (inertia relief).
    interfaces
        Interfaces that get force (and moment) cases; default all except ``frame``
        (a load at the held interface goes straight into the support: no stress).
    moments
        Also the three moment cases per interface.
    centrifugal, acceleration
        Include the six centrifugal-product and three acceleration cases.
    solver
        A :class:`StaticSolver` to reuse (its factorization of K); built if None.

    All static solutions share one factorization of K and run as one multi-RHS solve.
    """
    modes = np.asarray(modes, dtype=float)
    if modes.ndim != 2 or modes.shape[0] != model.n:
        raise ReductionError(f"modes must be ({model.n}, nq), got {modes.shape}")
    if interfaces is None:
        interfaces = tuple(n for n in model.interfaces if n != frame)
    solver = solver or StaticSolver(model, frame=frame)
    if solver.frame != frame:
        raise ReductionError(f"solver holds {solver.frame!r}, but the load cases ask for {frame!r}")
    meta: list[tuple[str, str, str, int]] = []
    loads: list[np.ndarray] = []
    dirs = DIRECTIONS if moments else DIRECTIONS[:3]
    for name in interfaces:
        loads.append(interface_loads(model, name, dirs))
        for k, d in enumerate(dirs):
            kind = "node_force" if k < 3 else "node_moment"
            label = "force" if k < 3 else "moment"
            meta.append((f"{label}:{name}:{d}", kind, name, k % 3))
    if centrifugal or acceleration:
        fc, fa = body_force_loads(model)
        if centrifugal:
            loads.append(fc)
            meta += [(f"centrifugal:{p}", "centrifugal", "", j) for j, p in enumerate(PRODUCT_NAMES)]
        if acceleration:
            loads.append(fa)
            meta += [(f"acceleration:{a}", "acceleration", "", i) for i, a in enumerate(AXES)]
    if not meta:
        return LoadCaseSet((), frame, ())
    u = model.to_solid(solver.solve(np.hstack(loads)))
    geom = element_geometry(model.points, model.cells)
    phi = model.to_solid(modes)
    cases, peak = [], []
    for col, (name, kind, node, comp) in enumerate(meta):
        sig = stresses(geom, u[:, col], model.lam, model.mu)
        s = assemble_scalar(geom, element_geometric_stiffness(geom, sig))
        cases.append(LoadCase(name, kind, project_scalar(s, phi), node, comp))
        peak.append(_von_mises(sig))
    log.info("geometric stiffness: %d unit load cases projected on %d modes", len(cases), modes.shape[1])
    return LoadCaseSet(tuple(cases), frame, tuple(peak))


def full_geometric_stiffness(model: StructureModel, u: np.ndarray):
    """Geometric stiffness (n, n) [N/m] in the model space for a displacement field u (n,)."""
    geom = element_geometry(model.points, model.cells)
    s = geometric_stiffness_scalar(geom, model.to_solid(u), model.lam, model.mu)
    kv = expand_vector(s)
    return kv if model.T is None else (model.T.T @ kv @ model.T).tocsr()
