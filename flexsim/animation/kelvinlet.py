"""Elasticity-based interpolation of node displacements onto an animation mesh.

A SID knows the elastic displacement only at its few nodes; the animation mesh
has thousands of points. Following the paper's "potential theory applied to
elasticity" (sec. 5.1), the displacement field is written as the response of
an infinite elastic medium to point forces at the nodes plus an affine field:

    u(y) = sum_j G_eps(y - x_j) f_j + C p(y),     p(y) = [1, v_1.y, .., v_d.y]

where ``G_eps`` is the regularized Kelvinlet (de Goes & James 2017), the
displacement of an infinite isotropic medium under a force spread over a
blob of radius ``eps``::

    G_eps(r) = ((a - b)/r_e + a eps^2 / (2 r_e^3)) I + (b / r_e^3) r r^T,
    r_e = sqrt(|r|^2 + eps^2),  a = 1/(4 pi mu),  b = a / (4 (1 - nu)).

The forces ``f_j`` and the affine coefficients ``C`` solve the saddle-point
system

    [ K    P ] [f]   [u_nodes]
    [ P^T  0 ] [C] = [   0   ]

(``K`` the kernel between nodes, ``P`` the affine basis at the nodes), so the
interpolant reproduces the node displacements exactly, reproduces every
affine field (rigid motions included) exactly because the second block row
forbids the forces from doing any affine work, and is C-infinity smooth for
``eps > 0``. The shear modulus only scales the forces, so ``a = 1`` is used;
the Poisson ratio sets the shape of the kernel.

Everything is linear in the node displacements, so the whole map is one dense
operator ``W`` of shape (3 n_points, 3 n_nodes), computed once per body; each
frame is one matrix product. DOF ordering is node-major interleaved,
``3 * node + component`` (contracts.md sec. 2).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from flexsim.errors import FlexsimError

log = logging.getLogger(__name__)

from .defaults import DEFAULT_EPSILON_FACTOR, DEFAULT_POISSON  # noqa: E402  (re-exported)


#: Singular values of the centred node cloud below this fraction of the largest
#: are treated as zero: the nodes then span a plane or a line, and the affine
#: part is restricted to the directions the nodes actually span (an out-of-plane
#: gradient is not determined by coplanar data). 1e-9 keeps real thin bodies
#: (aspect ratio 1e6 and below) three-dimensional.
AFFINE_RANK_RTOL = 1e-9

#: Eigenvalues of the projected kernel below this fraction of the largest are
#: clipped: a condition number of 1e12 still leaves about 4 significant digits
#: in the forces, far more than a picture needs, and bounds the noise otherwise.
EIG_RTOL = 1e-12

#: With the default radius, the radius is narrowed while the projected kernel's
#: smallest / largest eigenvalue is below this. Node values are then reproduced
#: to about machine epsilon / this ~ 1e-6 of the data in the worst case
#: (measured 1.3e-6 on a dense cluster in a coarse cloud; ~1e-13 for smooth
#: data), invisible in a picture; a stricter limit narrows the kernel of
#: refined meshes and costs accuracy (1.5 % -> 5.6 % on the bar of the tests
#: at 1e-8).
CONDITION_RTOL = 1e-10

#: With the default radius, an ill-conditioned kernel narrows the radius by
#: :data:`RADIUS_STEP`, trying at most this many radii.
MAX_RADIUS_STEPS = 16
RADIUS_STEP = 0.7

#: Evaluation points are processed in blocks of this many, which bounds the
#: temporary kernel block to (3 * block) x (3 * n_nodes) doubles.
EVAL_BLOCK = 4096


def kelvinlet_kernel(r: np.ndarray, epsilon: float, poisson: float) -> np.ndarray:
    """Regularized Kelvinlet ``G_eps(r)`` for ``a = 1/(4 pi mu) = 1``.

    Parameters
    ----------
    r
        Offsets ``y - x`` [m], shape (..., 3).
    epsilon
        Regularization radius [m], > 0.
    poisson
        Poisson ratio nu, in (-1, 0.5).

    Returns
    -------
    numpy.ndarray
        Shape (..., 3, 3): displacement per unit force, up to the factor 1/(4 pi mu).
    """
    r = np.asarray(r, dtype=float)
    b = 1.0 / (4.0 * (1.0 - poisson))
    re2 = np.einsum("...i,...i->...", r, r) + epsilon * epsilon
    re = np.sqrt(re2)
    re3 = re2 * re
    diag = (1.0 - b) / re + 0.5 * epsilon * epsilon / re3
    out = (b / re3)[..., None, None] * r[..., :, None] * r[..., None, :]
    out[..., 0, 0] += diag
    out[..., 1, 1] += diag
    out[..., 2, 2] += diag
    return out


def _kernel_matrix(y: np.ndarray, x: np.ndarray, epsilon: float, poisson: float) -> np.ndarray:
    """Kernel block (3 len(y), 3 len(x)) in node-major interleaved ordering."""
    g = kelvinlet_kernel(y[:, None, :] - x[None, :, :], epsilon, poisson)  # (m, n, 3, 3)
    return g.transpose(0, 2, 1, 3).reshape(3 * len(y), 3 * len(x))


def _affine_basis(y: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Vector affine basis kron(p(y), I3): shape (3 len(y), 3 (1 + d))."""
    p = np.hstack([np.ones((len(y), 1)), y @ directions.T])  # (m, 1 + d)
    return np.kron(p, np.eye(3))


def fill_distance(nodes: np.ndarray, points: np.ndarray) -> float:
    """Largest distance [m] from a point to its nearest node (how far data must reach)."""
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(np.asarray(nodes, dtype=float)).query(np.asarray(points, dtype=float), k=1)
    return float(np.max(dist))


def _neighbour_distances(nodes: np.ndarray) -> np.ndarray:
    """Distance [m] from each node to its nearest other node, (n,)."""
    from scipy.spatial import cKDTree

    nodes = np.asarray(nodes, dtype=float)
    dist, _ = cKDTree(nodes).query(nodes, k=2)
    return dist[:, 1]


def nearest_neighbour_spacing(nodes: np.ndarray) -> float:
    """Median distance [m] from each node to its nearest other node."""
    return float(np.median(_neighbour_distances(nodes)))


@dataclass(frozen=True)
class KelvinletInterpolator:
    """A precomputed interpolation operator from SID nodes to animation points.

    Attributes
    ----------
    operator
        ``W``, shape (3 n_points, 3 n_nodes): ``u_points.ravel() = W @ u_nodes.ravel()``
        with node-major interleaved DOFs (``3 * index + component``).
    nodes
        Node positions [m], body frame, (n_nodes, 3).
    points
        Animation point positions [m], body frame, (n_points, 3).
    epsilon
        Regularization radius [m].
    poisson
        Poisson ratio of the kernel.
    affine_rank
        Number of spatial directions of the affine part (3 for a 3-D node cloud,
        2 for coplanar, 1 for collinear nodes).
    node_error
        Largest deviation of the operator restricted to the nodes from the
        identity: how exactly node values are reproduced (round-off, ~1e-12,
        unless ill-conditioning forced clipping).
    """

    operator: np.ndarray = field(repr=False)
    nodes: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    epsilon: float
    poisson: float
    affine_rank: int
    node_error: float = 0.0

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_points(self) -> int:
        return self.points.shape[0]

    def apply(self, u_nodes: np.ndarray) -> np.ndarray:
        """Interpolate node displacements.

        Parameters
        ----------
        u_nodes
            Node displacements [m], shape (n_nodes, 3) or (n_frames, n_nodes, 3).

        Returns
        -------
        numpy.ndarray
            Point displacements [m], shape (n_points, 3) or (n_frames, n_points, 3).
        """
        u = np.asarray(u_nodes, dtype=float)
        if u.shape[-2:] != (self.n_nodes, 3) or u.ndim not in (2, 3):
            raise FlexsimError(
                f"Kelvinlet interpolation: node displacements must be ({self.n_nodes}, 3) "
                f"or (n_frames, {self.n_nodes}, 3), got {u.shape}"
            )
        lead = u.shape[:-2]
        flat = u.reshape(-1, 3 * self.n_nodes) @ self.operator.T
        return flat.reshape(lead + (self.n_points, 3))

    def interpolate_modes(self, phi: np.ndarray) -> np.ndarray:
        """Mode shapes at the points from the nodes' ``phi``: (nq, n_nodes, 3) -> (nq, n_points, 3).

        Interpolating the modes once and then forming ``modes^T q`` per frame is
        the same as interpolating ``phi q`` per frame (the map is linear), and it
        costs (3 n_points x nq) instead of (3 n_points x 3 n_nodes) per frame.
        """
        return self.apply(phi)


def kelvinlet_interpolator(
    nodes: np.ndarray,
    points: np.ndarray,
    *,
    poisson: float = DEFAULT_POISSON,
    epsilon: float | None = None,
    epsilon_factor: float = DEFAULT_EPSILON_FACTOR,
) -> KelvinletInterpolator:
    """Build the Kelvinlet interpolation operator for one body.

    Parameters
    ----------
    nodes
        SID node positions [m] in the body frame, (n_nodes, 3), distinct.
    points
        Animation points [m] in the body frame, (n_points, 3).
    poisson
        Poisson ratio of the kernel, in (-1, 0.5). 0.3 suits metals.
    epsilon
        Regularization radius [m]. Default: ``epsilon_factor`` times the larger
        of the fill distance (the largest distance from an animation point to
        its nearest node) and the median nearest-neighbour spacing of the
        nodes: the kernel is then smooth on the scale over which the data must
        be carried (a much smaller radius leaves a needle at each node, see
        docs/animation.md). Should that radius make the system ill-conditioned
        (close nodes), it is narrowed until it is not, so node values stay exact.
        An explicit radius is used as given (ill-conditioned directions are
        then clipped, and ``node_error`` says how exact the nodes remain).
    epsilon_factor
        See ``epsilon``.

    Returns
    -------
    KelvinletInterpolator

    Raises
    ------
    FlexsimError
        For bad shapes, fewer than two nodes, coincident nodes or a bad Poisson ratio.
    """
    x = np.asarray(nodes, dtype=float)
    y = np.asarray(points, dtype=float)
    for label, arr in (("nodes", x), ("points", y)):
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise FlexsimError(f"Kelvinlet interpolation: {label} must be (n, 3), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise FlexsimError(f"Kelvinlet interpolation: {label} have non-finite coordinates")
    n = x.shape[0]
    if n < 2:
        raise FlexsimError(f"Kelvinlet interpolation needs at least 2 nodes, got {n}")
    if not -1.0 < poisson < 0.5:
        raise FlexsimError(f"Kelvinlet interpolation: Poisson ratio must be in (-1, 0.5), got {poisson}")

    # Work in centred, unit-size coordinates: the interpolant is invariant under
    # this similarity (the kernel is homogeneous of degree -1 in r and eps), and
    # the saddle-point matrix is far better conditioned.
    centre = x.mean(axis=0)
    size = float(np.max(np.linalg.norm(x - centre, axis=1)))
    if size == 0.0:
        raise FlexsimError("Kelvinlet interpolation: all nodes coincide")
    xs = (x - centre) / size
    ys = (y - centre) / size
    spacings = _neighbour_distances(xs)
    min_dist = float(spacings.min())
    if min_dist < 1e-9:
        raise FlexsimError(
            f"Kelvinlet interpolation: two nodes coincide (distance {min_dist * size:.3e} m); "
            "give every node a distinct position"
        )
    if epsilon is None:
        reach = float(np.median(spacings))
        if len(ys):
            reach = max(reach, fill_distance(xs, ys))
        eps = epsilon_factor * reach
    else:
        eps = float(epsilon) / size
    if not eps > 0.0:
        raise FlexsimError(f"Kelvinlet interpolation: regularization radius must be > 0, got {eps * size}")

    _, sv, vt = np.linalg.svd(xs, full_matrices=False)
    directions = vt[sv > AFFINE_RANK_RTOL * sv[0]]
    d = directions.shape[0]
    if d < 3:
        log.info("Kelvinlet interpolation: nodes span %d direction(s); affine part restricted", d)

    p = _affine_basis(xs, directions)
    q, r = np.linalg.qr(p, mode="complete")
    q2 = q[:, p.shape[1]:]
    for _ in range(MAX_RADIUS_STEPS):
        k = _kernel_matrix(xs, xs, eps, poisson)
        rcond = _conditioning(q2.T @ k @ q2)
        if epsilon is not None or rcond >= CONDITION_RTOL:
            break
        # The default radius is too wide for the closest nodes: exactness at the
        # nodes would suffer, so narrow the kernel instead (0.7^16 ~ 3e-3).
        log.info("Kelvinlet interpolation: radius %.3g m ill-conditioned for %d nodes; narrowing",
                 eps * size, n)
        eps *= RADIUS_STEP
    else:
        k = _kernel_matrix(xs, xs, eps, poisson)
        rcond = _conditioning(q2.T @ k @ q2)
    m_w, m_c, clipped = _saddle_solution(k, q, r, p.shape[1], rcond)
    node_error = float(np.max(np.abs(k @ m_w + p @ m_c - np.eye(3 * n))))
    if clipped:
        log.warning("Kelvinlet interpolation: %d of %d kernel directions below the conditioning "
                    "limit (radius %.3g m for %d nodes); node values reproduced to %.1e relative",
                    clipped, m_w.shape[0], eps * size, n, node_error)

    # W P must equal P_Y (affine fields reproduced). Mathematically it does; in
    # floating point W carries round-off amplified by the kernel's condition
    # number (~1e-8 relative at 1e10), so the affine part is restored exactly by
    # the rank-(3 (d + 1)) correction W += (P_Y - W P) P^+, which leaves the
    # non-affine part untouched (P^+ P = I, P^+ = R^-1 Q1^T).
    pinv = np.linalg.solve(r[: p.shape[1]], q[:, : p.shape[1]].T)
    operator = np.empty((3 * len(y), 3 * n))
    for start in range(0, len(y), EVAL_BLOCK):
        block = ys[start : start + EVAL_BLOCK]
        p_y = _affine_basis(block, directions)
        w = _kernel_matrix(block, xs, eps, poisson) @ m_w + p_y @ m_c
        operator[3 * start : 3 * (start + len(block))] = w + (p_y - w @ p) @ pinv
    _snap_to_nodes(operator, xs, ys)
    return KelvinletInterpolator(operator, x, y, eps * size, float(poisson), d, node_error)


def _snap_to_nodes(operator: np.ndarray, xs: np.ndarray, ys: np.ndarray, tol: float = 1e-9) -> None:
    """Make rows of points that coincide with a node (within ``tol``, unit-size
    coordinates) copy that node's displacement exactly.

    The interpolant equals the node value there anyway, up to round-off that
    the kernel's condition number amplifies (~1e-9 relative at a radius three
    times the node reach); animation meshes usually contain the SID nodes as
    vertices, and there the values are then exact by construction.
    """
    from scipy.spatial import cKDTree

    if len(ys) == 0:
        return
    dist, idx = cKDTree(xs).query(ys, k=1)
    hit = np.flatnonzero(dist < tol)
    operator[(3 * hit[:, None] + np.arange(3)).ravel()] = 0.0
    for a in range(3):
        operator[3 * hit + a, 3 * idx[hit] + a] = 1.0


def _conditioning(a: np.ndarray) -> float:
    """Reciprocal condition number (1-norm LAPACK estimate) of the SPD matrix ``a``.

    0 if ``a`` is not numerically positive definite; 1 if it is empty. A Cholesky
    factorization and ``pocon`` cost a third of a full eigendecomposition.
    """
    from scipy.linalg import lapack

    if a.shape[0] == 0:
        return 1.0
    chol, info = lapack.dpotrf(a, lower=False, clean=False)
    if info != 0:
        return 0.0
    rcond, info = lapack.dpocon(chol, float(np.max(np.sum(np.abs(a), axis=0))))
    return float(rcond) if info == 0 else 0.0


def _saddle_solution(
    k: np.ndarray, q: np.ndarray, r: np.ndarray, na: int, rcond: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Solve ``[K P; P^T 0] [f; c] = [u; 0]`` for every unit ``u`` (null-space method).

    With ``P = [Q1 Q2] [R; 0]`` (complete QR, ``na`` columns) the constraint
    ``P^T f = 0`` means ``f = Q2 a``, and ``(Q2^T K Q2) a = Q2^T u``,
    ``R c = Q1^T (u - K f)``; ``rcond`` is the reciprocal condition number of
    ``Q2^T K Q2`` (:func:`_conditioning`). The kernel is strictly positive definite, so
    ``Q2^T K Q2`` is SPD and is solved by Cholesky. If its condition number
    exceeds 1 / :data:`EIG_RTOL` (a wide radius on close nodes makes the kernel
    nearly rank-deficient), it is inverted through its eigendecomposition
    instead, eigenvalues below :data:`EIG_RTOL` times the largest being clipped
    to that limit, which keeps the operator smooth instead of noisy.

    Returns
    -------
    m_w, m_c, clipped
        ``f = m_w @ u`` (3n x 3n), ``c = m_c @ u`` (na x 3n), number of clipped eigenvalues.
    """
    n3 = k.shape[0]
    q1, q2 = q[:, :na], q[:, na:]
    if q2.shape[1] == 0:  # as many affine unknowns as data (d + 1 nodes): purely affine
        return np.zeros((n3, n3)), np.linalg.solve(r[:na], q1.T), 0
    a = q2.T @ k @ q2
    if rcond >= EIG_RTOL:
        import scipy.linalg

        m_w = q2 @ scipy.linalg.cho_solve(scipy.linalg.cho_factor(a), q2.T)
        clipped = 0
    else:
        lam, vec = np.linalg.eigh(a)
        floor = EIG_RTOL * float(lam[-1])
        clipped = int(np.count_nonzero(lam < floor))
        lam = np.maximum(lam, floor)
        b = q2 @ vec
        m_w = (b / lam) @ b.T
    m_c = np.linalg.solve(r[:na], q1.T @ (np.eye(n3) - k @ m_w))
    return m_w, m_c, clipped
