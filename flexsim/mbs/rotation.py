"""Rotation utilities: skew matrices, the SO(3) exponential and logarithm, axis-angle.

Rotation matrices map body (or frame) axes to world axes: ``v_world = R @ v_body``.
Incremental rotation vectors are resolved in body axes and applied on the right,
``R_new = R @ expm(theta)``, the convention of the Lie-group integrators.
"""

from __future__ import annotations

import numpy as np

from fembs_py.sid.model import skew

__all__ = ["skew", "expm_so3", "logm_so3", "axis_angle", "tangent_so3", "orthonormalize"]


def skew3(v) -> np.ndarray:
    """Skew matrix of one 3-vector (a fast special case of :func:`skew`)."""
    x, y, z = v.tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def expm_so3(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``theta`` [rad] (Rodrigues), shape (3, 3)."""
    x, y, z = np.asarray(theta, dtype=float).tolist()
    a2 = x * x + y * y + z * z
    th = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if a2 < 1e-12:
        # Taylor series to O(a^4): exact to double precision in this range.
        return np.eye(3) + (1.0 - a2 / 6.0) * th + (0.5 - a2 / 24.0) * (th @ th)
    a = np.sqrt(a2)
    return np.eye(3) + (np.sin(a) / a) * th + ((1.0 - np.cos(a)) / a2) * (th @ th)


def tangent_so3(theta: np.ndarray) -> np.ndarray:
    """Right tangent operator T(theta): d/dt expm(theta) = expm(theta) skew(T theta')."""
    theta = np.asarray(theta, dtype=float)
    a2 = float(theta @ theta)
    th = skew(theta)
    if a2 < 1e-12:
        return np.eye(3) - 0.5 * th + (th @ th) / 6.0
    a = np.sqrt(a2)
    return np.eye(3) - ((1.0 - np.cos(a)) / a2) * th + ((a - np.sin(a)) / (a2 * a)) * (th @ th)


def logm_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of a rotation matrix (inverse of :func:`expm_so3`), |theta| <= pi."""
    R = np.asarray(R, dtype=float)
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    a = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if a < 1e-6:
        return 0.5 * v * (1.0 + a * a / 6.0)
    if np.pi - a < 1e-6:
        # Near pi the antisymmetric part vanishes; take the axis from R + I.
        m = R + np.eye(3)
        k = int(np.argmax(np.linalg.norm(m, axis=0)))
        axis = m[:, k] / np.linalg.norm(m[:, k])
        return axis * a
    return v * (a / (2.0 * np.sin(a)))


def axis_angle(axis, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the (normalized) ``axis``."""
    axis = np.asarray(axis, dtype=float)
    return expm_so3(axis / np.linalg.norm(axis) * float(angle))


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition by SVD)."""
    u, _, vt = np.linalg.svd(np.asarray(R, dtype=float))
    out = u @ vt
    if np.linalg.det(out) < 0:
        u[:, -1] *= -1.0
        out = u @ vt
    return out


def perpendicular_pair(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors u1, u2 with (u1, u2, n) right-handed and orthonormal."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n)
    k = int(np.argmin(np.abs(n)))
    e = np.zeros(3)
    e[k] = 1.0
    u1 = np.cross(e, n)
    u1 /= np.linalg.norm(u1)
    u2 = np.cross(n, u1)
    return u1, u2


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``numpy.cross`` costs ~20x more for this size;
    Python floats via ``tolist`` are 3x faster than NumPy scalars)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def quaternion_rates(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Rates ``1/2 p * (0, w)`` of unit quaternions ``p`` (nb, 4), scalar first, for the
    angular velocities ``w`` (nb, 3) [rad/s] in body axes; shape (nb, 4) [1/s]."""
    pw, px, py, pz = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    return 0.5 * np.stack([-px * wx - py * wy - pz * wz,
                           pw * wx + py * wz - pz * wy,
                           pw * wy + pz * wx - px * wz,
                           pw * wz + px * wy - py * wx], axis=1)
