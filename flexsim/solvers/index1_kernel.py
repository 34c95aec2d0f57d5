"""Compiled pieces of the index-1 right side (numba): the rotation matrices of the
quaternions, and the coordinate rates with the accelerations and multipliers copied out of
the KKT solution, each in one call.

:meth:`flexsim.solvers.index1.Index1Problem.rhs` is called ~10^4 times in a run of
``radau-index1`` or ``rk45-index1``; around the compiled body and constraint kernels the
rest was two dozen small NumPy operations whose call overhead (~90 us) was two thirds of
an evaluation. These kernels do the same arithmetic in the same order (the quaternion
rates as :func:`flexsim.mbs.rotation.quaternion_rates` writes them, the matrices as
:func:`flexsim.solvers.index1.quat_to_matrix_numpy`), so results are identical bit for bit;
:func:`kkt_system` fills the KKT matrix and its right side (the Baumgarte terms included)
in one call, and the caller solves it with LAPACK's ``dgesv`` directly (``np.linalg.solve``
cost ~15 us of checks and copies around a 2 us factorization of a 12 x 12 matrix).

Compile cost: three small functions without array expressions (~0.5 CPU-s together on the
first index-1 run after an install, measured in docs/benchmarks-simulator.md; cached by
numba afterwards). The conventions of :mod:`flexsim.mbs.kernels`: C-contiguous float64
arrays, int64 indices, no literal arguments.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def index1_rates(sol, u, p, ix_x, ix_th, ix_q, out, lam):  # pragma: no cover - compiled
    """Fill ``out`` (7 nb + nq + nv,) with ``y' = [v, 1/2 p * (0, w), q', u']`` (per body)
    and ``lam`` (m,) from the KKT solution ``sol = [u'; lam]`` (nv + m,) and the state's
    velocities ``u`` and quaternions ``p`` (nb, 4). Returns False if ``sol`` is not finite."""
    nb = p.shape[0]
    nv = u.shape[0]
    o = 7 * nb + ix_q.shape[0]
    for i in range(sol.shape[0]):
        v = sol[i]
        if not (abs(v) <= 1.7976931348623157e308):
            return False
        if i < nv:
            out[o + i] = v
        else:
            lam[i - nv] = v
    for i in range(3 * nb):
        out[i] = u[ix_x[i]]
    for b in range(nb):
        pw, px, py, pz = p[b, 0], p[b, 1], p[b, 2], p[b, 3]
        wx, wy, wz = u[ix_th[3 * b]], u[ix_th[3 * b + 1]], u[ix_th[3 * b + 2]]
        k = 3 * nb + 4 * b
        out[k] = 0.5 * (-px * wx - py * wy - pz * wz)
        out[k + 1] = 0.5 * (pw * wx + py * wz - pz * wy)
        out[k + 2] = 0.5 * (pw * wy + pz * wx - px * wz)
        out[k + 3] = 0.5 * (pw * wz + px * wy - py * wx)
    for i in range(ix_q.shape[0]):
        out[7 * nb + i] = u[ix_q[i]]
    return True


@njit(cache=True)
def rotations(p, R):  # pragma: no cover - compiled
    """Fill ``R`` (nb, 3, 3) with the rotation matrices of the quaternions ``p`` (nb, 4)
    [w, x, y, z], normalized here: the operations, in their order, of
    :func:`flexsim.solvers.index1.quat_to_matrix_numpy` (the norm summed left to right as
    NumPy sums four numbers)."""
    for b in range(p.shape[0]):
        s = 0.0
        for k in range(4):
            s += p[b, k] * p[b, k]
        nrm = s ** 0.5
        w, x, y, z = p[b, 0] / nrm, p[b, 1] / nrm, p[b, 2] / nrm, p[b, 3] / nrm
        R[b, 0, 0] = 1 - 2 * (y * y + z * z)
        R[b, 0, 1] = 2 * (x * y - w * z)
        R[b, 0, 2] = 2 * (x * z + w * y)
        R[b, 1, 0] = 2 * (x * y + w * z)
        R[b, 1, 1] = 1 - 2 * (x * x + z * z)
        R[b, 1, 2] = 2 * (y * z - w * x)
        R[b, 2, 0] = 2 * (x * z - w * y)
        R[b, 2, 1] = 2 * (y * z + w * x)
        R[b, 2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def kkt_system(M, B, f, rhs, phi, phit, u, wb, At, b):  # pragma: no cover - compiled
    """Fill the KKT system of the accelerations, ``A [u'; lam] = b`` with
    ``A = [[M, B^T], [B, 0]]`` and ``b = [f; rhs - 2 wb (B u + phit) - wb^2 phi]``, the
    Baumgarte terms only for ``wb > 0`` (``wb`` [1/s]). ``At`` is ``A`` transposed, C-contiguous
    (nv + m, nv + m): the caller passes ``A.T`` of a Fortran-ordered ``A``, which LAPACK takes
    without a copy, and may overwrite with its factors (every entry is written here, the
    lower right block zeros). ``b`` (nv + m,).

    The stabilized right side is summed in the order NumPy evaluates
    ``rhs - 2.0 * wb * (B @ u + phit) - wb ** 2 * phi`` (``B @ u`` as a left-to-right sum)."""
    nv = M.shape[0]
    m = B.shape[0]
    for i in range(nv):
        for j in range(nv):
            At[j, i] = M[i, j]
        b[i] = f[i]
    for r in range(m):
        for j in range(nv):
            At[nv + r, j] = B[r, j]  # A[j, nv + r] = B^T
            At[j, nv + r] = B[r, j]  # A[nv + r, j] = B
        for k in range(m):
            At[nv + r, nv + k] = 0.0
        if wb > 0.0:
            bu = 0.0
            for j in range(nv):
                bu += B[r, j] * u[j]
            b[nv + r] = rhs[r] - 2.0 * wb * (bu + phit[r]) - wb * wb * phi[r]
        else:
            b[nv + r] = rhs[r]
