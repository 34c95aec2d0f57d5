"""SID data model: Taylor objects, nodes and the flexible body (Wallrapp 1994).

Importable with numpy only. All quantities are SI (kg, m, s, N) and resolved
in the body's floating frame of reference.

Conventions (the FEMBS dialect, which is also our in-memory form)
-----------------------------------------------------------------
- A Taylor object holds ``m0`` (nrow x ncol) and, for order 1, ``m1`` of shape
  (nrow, ncol, nq) with ``m1[r, c, k] = d M[r, c] / d q_k``, so that
  ``M(q) = m0 + m1 @ q``. (The ASCII file writes the entry as
  ``m1(row, mode, col)``.)
- ``J`` is 6 x 1: [J11 J22 J33 J12 J13 J23].
- ``Oe`` is nq x 6 with columns [w1^2 w2^2 w3^2 w1w2 w2w3 w1w3].
- ``Gr`` (3 x 3nq) and ``Ge`` (nq x 3nq) are axis-grouped: column
  ``a * nq + k`` (0-based) belongs to axis ``a`` and mode ``k``.
- Node terms: ``origin`` (3 x 1, order 1 with m1 = phi), ``phi`` and ``psi``
  (3 x nq; phi may carry order-1 geometric stiffness), ``AP`` (3 x 3, order 1
  with AP.m1_k = skew(psi_k)), optional ``sigma`` (6 x nq stress modes).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping

import numpy as np

from .errors import SIDValueError

STRUCTURE_ZERO = 0
STRUCTURE_DIAGONAL = 1
STRUCTURE_SYMMETRIC = 2
STRUCTURE_FULL = 3
STRUCTURE_UNIT = 4
STRUCTURES = (0, 1, 2, 3, 4)

#: Relative tolerance for the symmetry of Me, Ke and De: |A - A^T| <= tol * max|A|.
#: FEMBS writes 12 significant digits, so a symmetric matrix read back deviates by
#: about 1e-12 relative; 1e-8 leaves room for assembled matrices and rejects real
#: asymmetry.
SYMMETRY_RTOL = 1e-8

#: Tolerance of the rotation check of a node's ``AP.m0``: max |A^T A - I| <= ROTATION_TOL and
#: det A > 0. A rotation written with 7 significant digits (single precision, the shortest
#: format in use) has entry errors <= 5e-8, so |A^T A - I| <= 3e-7; FEMBS's 12 digits give
#: about 1e-11. 1e-6 accepts both, and an orientation that far off is a negligible 1e-6 rad,
#: while a matrix that is not a rotation (zero, scaled, sheared) deviates by O(1).
ROTATION_TOL = 1e-6

#: Kinds of geometric-stiffness load cases and the number of components of each:
#: 3 axes for nodal forces, nodal moments and translational accelerations, the 6
#: centrifugal products (in Oe's column order) for ``centrifugal``.
LOAD_CASE_KINDS = {"node_force": 3, "node_moment": 3, "centrifugal": 6, "acceleration": 3}
#: Load-case kinds applied at a SID node (their ``node`` names it).
NODAL_LOAD_CASE_KINDS = ("node_force", "node_moment")

#: Body terms in the order of the SID file.
BODY_TERMS = ("mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke", "De")
#: Node terms in the order of the SID file.
NODE_TERMS = ("origin", "phi", "psi", "AP", "sigma")

#: Index pairs of J's six entries [11 22 33 12 13 23] (0-based).
J_INDEX = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
#: Index pairs of Oe's six columns [11 22 33 12 23 13] (0-based): w_i w_j products.
OE_INDEX = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix ``v~`` with ``v~ @ y = v x y``; ``v`` of shape (..., 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def j6_to_matrix(j6: np.ndarray) -> np.ndarray:
    """Inertia 3x3 from the SID's 6-vector(s) [J11 J22 J33 J12 J13 J23] (..., 6)."""
    j6 = np.asarray(j6, dtype=float)
    out = np.empty(j6.shape[:-1] + (3, 3))
    for col, (a, b) in enumerate(J_INDEX):
        out[..., a, b] = j6[..., col]
        out[..., b, a] = j6[..., col]
    return out


def matrix_to_j6(j: np.ndarray) -> np.ndarray:
    """SID 6-vector(s) [J11 J22 J33 J12 J13 J23] from inertia matrices (..., 3, 3)."""
    j = np.asarray(j, dtype=float)
    return np.stack([j[..., a, b] for a, b in J_INDEX], axis=-1)


def omega6(w: np.ndarray) -> np.ndarray:
    """Centrifugal products [w1^2 w2^2 w3^2 w1w2 w2w3 w1w3] of an angular velocity."""
    w = np.asarray(w, dtype=float)
    return np.stack([w[..., a] * w[..., b] for a, b in OE_INDEX], axis=-1)


@dataclass(frozen=True, eq=False)
class Taylor:
    """A SID matrix with its first-order Taylor expansion in the modal coordinates.

    Parameters
    ----------
    m0
        Zeroth-order matrix, shape (nrow, ncol).
    nq
        Number of modal coordinates the object refers to.
    m1
        First-order coefficients, shape (nrow, ncol, nq), or None for order 0.
        ``m1[r, c, k] = dM[r, c]/dq_k``.
    structure
        0 zero, 1 diagonal, 2 symmetric, 3 full, 4 unit (as written in a file).
    nqn
        Number of second-order coordinates (always 0 here; kept for the file).
    name
        Term name, used in error messages.
    """

    m0: np.ndarray
    nq: int
    m1: np.ndarray | None = None
    structure: int = STRUCTURE_FULL
    nqn: int = 0
    name: str = ""

    def __post_init__(self) -> None:
        label = self.name or "Taylor object"
        try:
            m0 = np.array(self.m0, dtype=float)
        except (TypeError, ValueError) as exc:
            raise SIDValueError(f"{label}: m0 is not numeric ({exc})") from None
        if m0.ndim != 2:
            raise SIDValueError(f"{label}: m0 must be 2-D (nrow x ncol), got shape {m0.shape}")
        if not isinstance(self.nq, (int, np.integer)) or self.nq < 0:
            raise SIDValueError(f"{label}: nq must be a non-negative integer, got {self.nq!r}")
        object.__setattr__(self, "nq", int(self.nq))
        if not np.all(np.isfinite(m0)):
            raise SIDValueError(f"{label}: m0 has non-finite values")
        object.__setattr__(self, "m0", m0)
        if self.m1 is not None:
            try:
                m1 = np.array(self.m1, dtype=float)
            except (TypeError, ValueError) as exc:
                raise SIDValueError(f"{label}: m1 is not numeric ({exc})") from None
            expected = m0.shape + (self.nq,)
            if m1.shape != expected:
                raise SIDValueError(
                    f"{label}: m1 must have shape (nrow, ncol, nq) = {expected}, got {m1.shape}"
                )
            if not np.all(np.isfinite(m1)):
                raise SIDValueError(f"{label}: m1 has non-finite values")
            object.__setattr__(self, "m1", m1)
        if self.structure not in STRUCTURES:
            raise SIDValueError(f"{label}: structure must be one of 0..4, got {self.structure!r}")

    @property
    def order(self) -> int:
        """0 or 1."""
        return 0 if self.m1 is None else 1

    @property
    def nrow(self) -> int:
        return self.m0.shape[0]

    @property
    def ncol(self) -> int:
        return self.m0.shape[1]

    def __call__(self, q: np.ndarray | None = None) -> np.ndarray:
        """Value ``m0 + m1 @ q`` at modal coordinates ``q`` (m0 if q is None or order 0)."""
        if q is None or self.m1 is None:
            return self.m0
        return self.m0 + self.m1 @ np.asarray(q, dtype=float)

    def m1_or_zeros(self) -> np.ndarray:
        """``m1``, or zeros of shape (nrow, ncol, nq) for an order-0 object."""
        if self.m1 is None:
            return np.zeros(self.m0.shape + (self.nq,))
        return self.m1

    def with_modes(self, index: np.ndarray, rows: bool = False, cols: bool = False) -> "Taylor":
        """Restrict to a subset of modes.

        Parameters
        ----------
        index
            0-based indices of the kept modes.
        rows, cols
            Whether the rows or columns of m0 are indexed by mode as well.
        """
        index = np.asarray(index, dtype=int)
        m0 = self.m0
        m1 = self.m1
        if rows:
            m0 = m0[index, :]
            m1 = None if m1 is None else m1[index, :, :]
        if cols:
            m0 = m0[:, index]
            m1 = None if m1 is None else m1[:, index, :]
        if m1 is not None:
            m1 = m1[:, :, index]
        return Taylor(m0, len(index), m1, self.structure, self.nqn, self.name)

    @classmethod
    def zeros(cls, nrow: int, ncol: int, nq: int, order: int = 0, name: str = "") -> "Taylor":
        """A zero object (structure 0)."""
        m1 = np.zeros((nrow, ncol, nq)) if order == 1 else None
        return cls(np.zeros((nrow, ncol)), nq, m1, STRUCTURE_ZERO, 0, name)


@dataclass(frozen=True, eq=False)
class Node:
    """A SID node: an attachment or output point of the flexible body.

    Parameters
    ----------
    name
        Node name (FEMBS writes the FE node number; ``fembs`` writes interface names).
    origin
        Position [m], 3 x 1, order 1 with ``origin.m1 = phi.m0``.
    phi
        Translational mode shapes at the node [m per unit q], 3 x nq. An order-1
        ``phi.m1`` carries the geometric stiffness of a unit force at the node.
    psi
        Rotational mode shapes [rad per unit q], 3 x nq.
    AP
        Orientation of the node frame, 3 x 3, order 1 with AP.m1_k = skew(psi_k).
    sigma
        Optional stress modes, 6 x nq.
    rframe
        Name of the reference frame the node is resolved in.
    """

    name: str
    origin: Taylor
    phi: Taylor
    psi: Taylor
    AP: Taylor
    sigma: Taylor | None = None
    rframe: str = "body ref"

    def check(self, nq: int) -> None:
        """Raise :class:`SIDValueError` if a term's shape does not fit ``nq`` modes."""
        label = f"node {self.name!r}"
        expected = {"origin": (3, 1), "phi": (3, nq), "psi": (3, nq), "AP": (3, 3)}
        for term, shape in expected.items():
            _check_term(getattr(self, term), f"{label}.{term}", shape, nq)
        if self.sigma is not None:
            _check_term(self.sigma, f"{label}.sigma", (6, nq), nq)
        _check_rotation(self.AP.m0, f"{label}.AP")

    @property
    def position(self) -> np.ndarray:
        """Undeformed position [m], shape (3,)."""
        return self.origin.m0[:, 0]


@dataclass(frozen=True)
class SurfaceMesh:
    """Animation surface of a body with full mode shapes (our ``.sid.h5`` only).

    Parameters
    ----------
    points
        Undeformed vertex positions [m] in the body frame, shape (n, 3).
    triangles
        Vertex indices, shape (m, 3), 0-based.
    modes
        Displacement of every vertex per unit modal coordinate [m], shape (nq, n, 3).
    """

    points: np.ndarray
    triangles: np.ndarray
    modes: np.ndarray

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=float)
        triangles = np.asarray(self.triangles, dtype=np.int64)
        modes = np.asarray(self.modes, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise SIDValueError(f"surface mesh: points must be (n, 3), got {points.shape}")
        if triangles.ndim != 2 or triangles.shape[1] != 3:
            raise SIDValueError(f"surface mesh: triangles must be (m, 3), got {triangles.shape}")
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(points)):
            raise SIDValueError("surface mesh: triangle index outside the point list")
        if modes.ndim != 3 or modes.shape[1:] != points.shape:
            raise SIDValueError(
                f"surface mesh: modes must be (nq, {len(points)}, 3), got {modes.shape}"
            )
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "triangles", triangles)
        object.__setattr__(self, "modes", modes)


@dataclass(frozen=True)
class LoadCase:
    """A geometric-stiffness unit load case projected onto the modes.

    Parameters
    ----------
    name
        E.g. ``"force:tip:x"``, ``"centrifugal:w1w2"``, ``"acceleration:z"``.
    kind
        ``"node_force"``, ``"node_moment"``, ``"centrifugal"`` or ``"acceleration"``.
    matrix
        Projected geometric stiffness per unit load [N/m per N, ...], (nq, nq).
    node
        The loaded node's name for nodal cases, else "".
    component
        0-based component (axis, or centrifugal-product column in Oe order).
    """

    name: str
    kind: str
    matrix: np.ndarray
    node: str = ""
    component: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SIDValueError(f"load case {self.name!r}: the name must be a non-empty string")
        label = f"load case {self.name!r}"
        if self.kind not in LOAD_CASE_KINDS:
            raise SIDValueError(f"{label}: kind must be one of {', '.join(LOAD_CASE_KINDS)}, "
                                f"got {self.kind!r}")
        n = LOAD_CASE_KINDS[self.kind]
        if (isinstance(self.component, bool) or not isinstance(self.component, (int, np.integer))
                or not 0 <= self.component < n):
            raise SIDValueError(f"{label}: component of a {self.kind!r} case must be an integer "
                                f"0..{n - 1}, got {self.component!r}")
        object.__setattr__(self, "component", int(self.component))
        if not isinstance(self.node, str):
            raise SIDValueError(f"{label}: node must be a string, got {self.node!r}")
        if self.kind in NODAL_LOAD_CASE_KINDS and not self.node:
            raise SIDValueError(f"{label}: a {self.kind!r} case must name the loaded SID node")
        if self.kind not in NODAL_LOAD_CASE_KINDS and self.node:
            raise SIDValueError(f"{label}: a {self.kind!r} case is not applied at a node, "
                                f"but names node {self.node!r}")
        try:
            matrix = np.array(self.matrix, dtype=float)
        except (TypeError, ValueError) as exc:
            raise SIDValueError(f"{label}: matrix is not numeric ({exc})") from None
        if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
            raise SIDValueError(f"{label}: matrix must be square (nq, nq), got shape {matrix.shape}")
        if not np.all(np.isfinite(matrix)):
            bad = np.argwhere(~np.isfinite(matrix))[0]
            raise SIDValueError(f"{label}: matrix has non-finite values (first at row {bad[0] + 1}, "
                                f"column {bad[1] + 1}: {float(matrix[tuple(bad)])})")
        _check_symmetric(matrix, f"{label}: matrix")
        object.__setattr__(self, "matrix", matrix)


@dataclass(frozen=True, eq=False)
class SID:
    """A flexible body in the Standard Input Data form.

    Parameters
    ----------
    mass
        Body mass [kg], > 0.
    ielastq
        One name per modal coordinate (its length is nelastq = nq).
    nodes
        The SID nodes, in file order.
    mdCM, J, Ct, Cr, Me, Gr, Ge, Oe, ksigma, Ke, De
        Body terms, shapes (3,1), (6,1), (nq,3), (nq,3), (nq,nq), (3,3nq),
        (nq,3nq), (nq,6), (nq,1), (nq,nq), (nq,nq); see the module docstring
        for the column conventions.
    name
        Body name (``new modal = name``).
    surface
        Optional animation surface with full mode shapes.
    load_cases
        Optional geometric-stiffness load cases.
    provenance
        Free-form key/value strings (tool version, input hash, settings).
    validation
        Named arrays of the validation table (full vs reduced).
    comment
        Comment of the ASCII header line.
    """

    mass: float
    ielastq: tuple[str, ...]
    nodes: tuple[Node, ...]
    mdCM: Taylor
    J: Taylor
    Ct: Taylor
    Cr: Taylor
    Me: Taylor
    Gr: Taylor
    Ge: Taylor
    Oe: Taylor
    ksigma: Taylor
    Ke: Taylor
    De: Taylor
    name: str = ""
    surface: SurfaceMesh | None = None
    load_cases: tuple[LoadCase, ...] = ()
    provenance: Mapping[str, str] = field(default_factory=dict)
    validation: Mapping[str, np.ndarray] = field(default_factory=dict)
    comment: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "ielastq", tuple(str(s) for s in self.ielastq))
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "load_cases", tuple(self.load_cases))
        try:
            mass = float(self.mass)
        except (TypeError, ValueError):
            raise SIDValueError(f"refmod.mass must be a number, got {self.mass!r}") from None
        if not np.isfinite(mass) or mass <= 0.0:
            raise SIDValueError(f"refmod.mass must be positive and finite, got {mass!r}")
        object.__setattr__(self, "mass", mass)
        nq = self.nq
        shapes = {
            "mdCM": (3, 1), "J": (6, 1), "Ct": (nq, 3), "Cr": (nq, 3), "Me": (nq, nq),
            "Gr": (3, 3 * nq), "Ge": (nq, 3 * nq), "Oe": (nq, 6), "ksigma": (nq, 1),
            "Ke": (nq, nq), "De": (nq, nq),
        }
        for term, shape in shapes.items():
            _check_term(getattr(self, term), term, shape, nq)
        for term in ("Me", "Ke", "De"):
            _check_symmetric(getattr(self, term).m0, term)
        names = [n.name for n in self.nodes]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise SIDValueError(f"duplicate node names: {dup}")
        for node in self.nodes:
            node.check(nq)
        if self.surface is not None and self.surface.modes.shape[0] != nq:
            raise SIDValueError(
                f"surface mesh: modes has {self.surface.modes.shape[0]} mode shapes, expected nq = {nq}"
            )
        for case in self.load_cases:
            if not isinstance(case, LoadCase):
                raise SIDValueError(f"load cases: expected LoadCase objects, got {type(case).__name__}")
            if np.shape(case.matrix) != (nq, nq):
                raise SIDValueError(
                    f"load case {case.name!r}: matrix must be ({nq}, {nq}), got {np.shape(case.matrix)}"
                )
            if case.kind in NODAL_LOAD_CASE_KINDS and case.node not in names:
                raise SIDValueError(f"load case {case.name!r}: no SID node {case.node!r} to load; "
                                    f"the SID has nodes {names}")

    # ---------------------------------------------------------------- basics
    @property
    def nq(self) -> int:
        """Number of modal coordinates (nelastq)."""
        return len(self.ielastq)

    @property
    def node_names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    def node(self, name: str) -> Node:
        """The node called ``name``; :class:`SIDValueError` if there is none."""
        for n in self.nodes:
            if n.name == str(name):
                return n
        raise SIDValueError(f"no node {name!r}; the SID has nodes {list(self.node_names)}")

    @property
    def center_of_mass(self) -> np.ndarray:
        """Undeformed centre of mass [m], shape (3,)."""
        return self.mdCM.m0[:, 0] / self.mass

    def inertia(self, q: np.ndarray | None = None) -> np.ndarray:
        """Inertia tensor about the frame origin [kg m^2], 3x3, at modal coordinates q."""
        return j6_to_matrix(self.J(q)[:, 0])

    # ------------------------------------------------ axis-grouped blocks
    def gr_blocks(self) -> np.ndarray:
        """Gr as blocks ``Gr_k`` (nq, 3, 3): the gyroscopic term is sum_k Gr_k q'_k w."""
        nq = self.nq
        return self.Gr.m0.reshape(3, 3, nq).transpose(2, 0, 1)

    def ge_blocks(self) -> np.ndarray:
        """Ge as blocks ``Ge_k`` (nq, nq, 3): the term is sum_k Ge_k q'_k w."""
        nq = self.nq
        return self.Ge.m0.reshape(nq, 3, nq).transpose(2, 0, 1)

    def eigenfrequencies(self) -> np.ndarray:
        """Undamped eigenfrequencies [Hz] of the clamped-frame problem Ke x = w^2 Me x."""
        from scipy.linalg import eigh  # scipy is a dependency of both packages

        if self.nq == 0:
            return np.zeros(0)
        w2 = eigh(self.Ke.m0, self.Me.m0, eigvals_only=True)
        return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)

    def with_modes(self, index) -> "SID":
        """A SID restricted to the 0-based mode indices ``index`` (order kept as given)."""
        return select_modes(self, index)


def _check_term(t: Taylor, label: str, shape: tuple[int, int], nq: int) -> None:
    if not isinstance(t, Taylor):
        raise SIDValueError(f"{label}: expected a Taylor object, got {type(t).__name__}")
    if t.m0.shape != shape:
        raise SIDValueError(f"{label}: m0 must have shape {shape} for nq = {nq}, got {t.m0.shape}")
    if t.nq != nq:
        raise SIDValueError(f"{label}: nq = {t.nq}, but the body has nelastq = {nq}")


def _check_rotation(a: np.ndarray, label: str) -> None:
    """Raise :class:`SIDValueError` unless ``a`` (3, 3) is a rotation within ROTATION_TOL."""
    dev = float(np.max(np.abs(a.T @ a - np.eye(3))))
    det = float(np.linalg.det(a))
    if not dev <= ROTATION_TOL or det <= 0.0:
        what = "a reflection (det < 0)" if dev <= ROTATION_TOL else f"max |A^T A - I| = {dev:.3g}"
        raise SIDValueError(f"{label}: the node orientation must be a rotation matrix "
                            f"(orthonormal within {ROTATION_TOL:g}, det +1); got {what}, "
                            f"det = {det:.3g}")


def _check_symmetric(a: np.ndarray, label: str) -> None:
    if a.size == 0:
        return
    scale = float(np.max(np.abs(a)))
    dev = float(np.max(np.abs(a - a.T)))
    if dev > SYMMETRY_RTOL * max(scale, np.finfo(float).tiny):
        raise SIDValueError(
            f"{label}: must be symmetric within {SYMMETRY_RTOL:g} relative; "
            f"max |A - A^T| = {dev:.3e} against max |A| = {scale:.3e}"
        )


# ------------------------------------------------ restriction to a subset of the modes
def _axis_grouped_cols(nq: int, index: np.ndarray) -> np.ndarray:
    """Column indices of an axis-grouped 3*nq block for the kept modes."""
    return np.concatenate([a * nq + index for a in range(3)])


def _restrict_grouped(t: Taylor, nq: int, index: np.ndarray, rows: bool) -> Taylor:
    cols = _axis_grouped_cols(nq, index)
    m0 = t.m0[:, cols]
    m1 = None if t.m1 is None else t.m1[:, cols, :][:, :, index]
    if rows:
        m0 = m0[index, :]
        m1 = None if m1 is None else m1[index]
    return Taylor(m0, len(index), m1, t.structure, t.nqn, t.name)


def select_modes(sid: SID, index) -> SID:
    """Return ``sid`` restricted to the modes ``index`` (0-based, in the given order).

    Raises
    ------
    SIDValueError
        If an index is outside 0..nq-1 or repeated.
    """
    index = np.asarray(index, dtype=int).ravel()
    nq = sid.nq
    if index.size and (index.min() < 0 or index.max() >= nq):
        raise SIDValueError(f"mode index out of range 0..{nq - 1}: {index.tolist()}")
    if len(set(index.tolist())) != index.size:
        raise SIDValueError(f"mode indices repeat: {index.tolist()}")

    def nodes():
        for n in sid.nodes:
            yield Node(
                n.name,
                n.origin.with_modes(index),
                n.phi.with_modes(index, cols=True),
                n.psi.with_modes(index, cols=True),
                n.AP.with_modes(index),
                None if n.sigma is None else n.sigma.with_modes(index, cols=True),
                n.rframe,
            )

    surface = None
    if sid.surface is not None:
        surface = SurfaceMesh(sid.surface.points, sid.surface.triangles, sid.surface.modes[index])
    cases = tuple(
        LoadCase(c.name, c.kind, np.asarray(c.matrix)[np.ix_(index, index)], c.node, c.component)
        for c in sid.load_cases
    )
    return replace(
        sid,
        ielastq=tuple(sid.ielastq[i] for i in index),
        nodes=tuple(nodes()),
        mdCM=sid.mdCM.with_modes(index),
        J=sid.J.with_modes(index),
        Ct=sid.Ct.with_modes(index, rows=True),
        Cr=sid.Cr.with_modes(index, rows=True),
        Me=sid.Me.with_modes(index, rows=True, cols=True),
        Gr=_restrict_grouped(sid.Gr, nq, index, rows=False),
        Ge=_restrict_grouped(sid.Ge, nq, index, rows=True),
        Oe=sid.Oe.with_modes(index, rows=True),
        ksigma=sid.ksigma.with_modes(index, rows=True),
        Ke=sid.Ke.with_modes(index, rows=True, cols=True),
        De=sid.De.with_modes(index, rows=True, cols=True),
        surface=surface,
        load_cases=cases,
    )
