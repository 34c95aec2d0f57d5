"""Compiled kernel of the generalized Newton-Euler equations of one body (numba), and the
small compiled helpers every kernel of :mod:`flexsim.mbs` shares.

The same arithmetic as the documented NumPy form in :meth:`flexsim.mbs.bodies.Body.equations_numpy`
(kept as the reference the tests compare with); compiled because a body with 14 modes
costs ~100 us per call in NumPy, almost all of it call overhead on small arrays.
Absent first-order terms are passed as zero-size arrays.

Compile time (the first run after an install pays it; numba caches the machine code): every
helper is compiled once, for one set of argument types (C-contiguous float arrays, int64
indices, run-time booleans, never literal constants, which numba would specialize on), and
called, not inlined at the numba level (LLVM still inlines the small ones). No array
expressions (``a + 2.0 * b`` on arrays), no ``np.cross``, no ``@``: each of those costs numba a
separately compiled loop (and a broadcasting check with its error-message formatting); the
helpers below do the same arithmetic in the same order.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher


class _InnerKernel(CPUDispatcher):
    """A compiled helper that only compiled kernels call (see :func:`inner`)."""

    def __call__(self, *args, **kwargs):
        # compiled without a CPython entry point: numba's call from Python would jump to address 0
        raise TypeError(f"{self.py_func.__module__}.{self.py_func.__qualname__} is compiled for "
                        "calls from compiled kernels only; call its .py_func from Python")


def inner(func):
    """``njit(cache=True)`` for a helper that only other compiled kernels call.

    numba gives every compiled function a CPython entry point and a C-callable wrapper, which a
    helper inlined into its callers never uses; leaving both out takes about 12 % off the
    first run's compile (slider crank's ``System.warm_up``, median 16.9 against 14.9 CPU-s,
    docs/benchmarks-simulator.md).
    The machine code of the helper and of its callers is the same. Calling such a helper from
    Python raises ``TypeError`` (its ``py_func`` is the plain Python function).
    """
    if numba.config.DISABLE_JIT:
        return func
    disp = _InnerKernel(py_func=func, locals={}, targetoptions={
        "nopython": True, "boundscheck": None,
        "no_cpython_wrapper": True, "no_cfunc_wrapper": True})
    disp.enable_caching()
    return disp


@inner
def _mv(A, x):  # pragma: no cover - compiled
    """A @ x by loops: numba's BLAS call costs more than the arithmetic at these sizes."""
    m, n = A.shape
    out = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += A[i, k] * x[k]
        out[i] = acc
    return out


@inner
def _vm(x, A):  # pragma: no cover - compiled
    """x @ A (= A.T @ x) by loops."""
    m, n = A.shape
    out = np.zeros(n)
    for i in range(m):
        xi = x[i]
        for k in range(n):
            out[k] += xi * A[i, k]
    return out


@inner
def _mm(A, B):  # pragma: no cover - compiled
    """A @ B by loops."""
    m, n = A.shape
    p = B.shape[1]
    out = np.zeros((m, p))
    for i in range(m):
        for k in range(n):
            a = A[i, k]
            for j in range(p):
                out[i, j] += a * B[k, j]
    return out


@inner
def _cross(a, b):  # pragma: no cover - compiled
    """a x b of 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@inner
def _skew(v):  # pragma: no cover - compiled
    """The cross-product matrix of a 3-vector: ``_skew(v) @ a = v x a``."""
    S = np.zeros((3, 3))
    S[0, 1] = -v[2]
    S[0, 2] = v[1]
    S[1, 0] = v[2]
    S[1, 2] = -v[0]
    S[2, 0] = -v[1]
    S[2, 1] = v[0]
    return S


@inner
def _axpy(a, c, b):  # pragma: no cover - compiled
    """New array a + c b (1-D; c = 1 or -1 give a + b, a - b exactly)."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = a[i] + c * b[i]
    return out


@inner
def _acc(a, c, b):  # pragma: no cover - compiled
    """a += c b in place (1-D)."""
    for i in range(a.shape[0]):
        a[i] += c * b[i]


@inner
def _acc2(A, c, b):  # pragma: no cover - compiled
    """A += c b.reshape(A.shape) in place (A 2-D C-contiguous, b 1-D of A.size)."""
    m, n = A.shape
    for i in range(m):
        for k in range(n):
            A[i, k] += c * b[i * n + k]


@njit(cache=True)
def body_equations(m, md0, md1, J0, J1, Ct0, Ct1, Cr0, Cr1, Me, Ke, De, Grf, Gef, Oe0, Oe1,
                   ksigma, R, w, q, qd, g):  # pragma: no cover - compiled
    nq = q.shape[0]
    n = 6 + nq
    M = np.zeros((n, n))
    f = np.zeros(n)
    gb = _vm(g, R)
    md = md0.copy()
    if md1.shape[0] > 0:
        _acc(md, 1.0, _mv(md1, q))
    Ct1q = np.zeros((0, 3))
    Ct1qd = np.zeros((0, 3))
    if nq > 0 and Ct1.shape[0] > 0:
        Ct1q = _mv(Ct1, q).reshape(nq, 3)
        Ct1qd = _mv(Ct1, qd).reshape(nq, 3)
        _acc(md, 0.5, _vm(q, Ct1q))
    J = J0.copy()
    if J1.shape[0] > 0:
        _acc2(J, 1.0, _mv(J1, q))
    mdx = _skew(md)
    for i in range(3):
        M[i, i] = m
    RM = _mm(R, mdx)
    for i in range(3):
        for k in range(3):
            M[i, 3 + k] = -RM[i, k]
            M[3 + k, i] = -RM[i, k]
            M[3 + i, 3 + k] = J[i, k]
    wxmd = _cross(w, md)
    ht = _cross(w, wxmd)
    hr = _cross(w, _mv(J, w))
    if nq > 0:
        Ct = Ct0.copy()
        if Ct1.shape[0] > 0:
            _acc2(Ct, 1.0, Ct1q.reshape(3 * nq))
        Cr = Cr0.copy()
        if Cr1.shape[0] > 0:
            _acc2(Cr, 1.0, _mv(Cr1, q))
        CtR = _mm(Ct, R.T.copy())
        for i in range(nq):
            for k in range(3):
                M[6 + i, k] = CtR[i, k]
                M[k, 6 + i] = CtR[i, k]
                M[6 + i, 3 + k] = Cr[i, k]
                M[3 + k, 6 + i] = Cr[i, k]
            for k in range(nq):
                M[6 + i, 6 + k] = Me[i, k]
        _acc(ht, 2.0, _cross(w, _vm(qd, Ct)))
        if Ct1.shape[0] > 0:
            _acc(ht, 1.0, _vm(qd, Ct1qd))
        _acc(hr, 1.0, _mv(_mv(Grf, qd).reshape(3, 3), w))
        w6 = np.empty(6)
        w6[0] = w[0] * w[0]
        w6[1] = w[1] * w[1]
        w6[2] = w[2] * w[2]
        w6[3] = w[0] * w[1]
        w6[4] = w[1] * w[2]
        w6[5] = w[0] * w[2]
        Oe = Oe0.copy()
        if Oe1.shape[0] > 0:
            _acc2(Oe, 1.0, _mv(Oe1, q))
        he = _mv(_mv(Gef, qd).reshape(nq, 3), w)
        _acc(he, 1.0, _mv(Oe, w6))
        a = _mv(Ct, gb)
        Kq = _mv(Ke, q)
        Dqd = _mv(De, qd)
        for i in range(nq):
            f[6 + i] = a[i] - he[i] - Kq[i] - Dqd[i] - ksigma[i]
    gh = np.empty(3)
    for i in range(3):
        gh[i] = m * gb[i] - ht[i]
    ft = _mv(R, gh)
    fr = _cross(md, gb)
    for i in range(3):
        f[i] = ft[i]
        f[3 + i] = fr[i] - hr[i]
    return M, f


@inner
def expm3(t0, t1, t2):  # pragma: no cover - compiled
    """Rotation matrix of the rotation vector (t0, t1, t2) [rad] (Rodrigues; Taylor series to
    O(a^4) below a^2 = 1e-12, exact to double precision there)."""
    a2 = t0 * t0 + t1 * t1 + t2 * t2
    if a2 < 1e-12:
        s1 = 1.0 - a2 / 6.0
        s2 = 0.5 - a2 / 24.0
    else:
        a = np.sqrt(a2)
        s1 = np.sin(a) / a
        s2 = (1.0 - np.cos(a)) / a2
    E = np.empty((3, 3))
    E[0, 0] = 1.0 + s2 * (t0 * t0 - a2)
    E[1, 1] = 1.0 + s2 * (t1 * t1 - a2)
    E[2, 2] = 1.0 + s2 * (t2 * t2 - a2)
    E[0, 1] = -s1 * t2 + s2 * t0 * t1
    E[1, 0] = s1 * t2 + s2 * t0 * t1
    E[0, 2] = s1 * t1 + s2 * t0 * t2
    E[2, 0] = -s1 * t1 + s2 * t0 * t2
    E[1, 2] = -s1 * t0 + s2 * t1 * t2
    E[2, 1] = s1 * t0 + s2 * t1 * t2
    return E


@njit(cache=True)
def retract(x, R, q, delta, off, qoff, nqb):  # pragma: no cover - compiled
    """``(x + dx, R expm(dtheta), q + dq)`` for every body (see ``Config.retract``);
    ``off``/``qoff``/``nqb`` are the bodies' velocity and modal offsets and mode counts."""
    nb = x.shape[0]
    xn = np.empty_like(x)
    Rn = np.empty_like(R)
    qn = np.empty_like(q)
    for b in range(nb):
        o = off[b]
        for i in range(3):
            xn[b, i] = x[b, i] + delta[o + i]
        E = expm3(delta[o + 3], delta[o + 4], delta[o + 5])
        for i in range(3):
            for k in range(3):
                Rn[b, i, k] = R[b, i, 0] * E[0, k] + R[b, i, 1] * E[1, k] + R[b, i, 2] * E[2, k]
        qo = qoff[b]
        for k in range(nqb[b]):
            qn[qo + k] = q[qo + k] + delta[o + 6 + k]
    return xn, Rn, qn


@inner
def _tangent_inverse(t):  # pragma: no cover - compiled
    """Inverse of the right tangent operator of SO(3),
    T(t)^-1 = I + 1/2 t~ + (1/a^2 - (1 + cos a)/(2 a sin a)) t~^2."""
    a2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]
    a = np.sqrt(a2)
    c1 = 0.5
    c2 = 1.0 / 12.0 + a2 / 720.0 if a2 < 1e-6 else 1.0 / a2 - (1.0 + np.cos(a)) / (2.0 * a * np.sin(a))
    S = _skew(t)
    S2 = _mm(S, S)
    T = np.empty((3, 3))
    for i in range(3):
        for k in range(3):
            T[i, k] = ((1.0 if i == k else 0.0) + c1 * S[i, k]) + c2 * S2[i, k]
    return T


@njit(cache=True)
def hermite(D, u0, u1, a0, a1, h, s, off, nb):  # pragma: no cover - compiled
    """Dense output at the fraction ``s`` of a step with the group increment ``D``: the
    increment ``d`` (cubic Hermite of the configuration) and the velocity ``u`` (cubic
    Hermite of the velocities with the accelerations ``a0``, ``a1``); see
    ``flexsim.solvers.dense``."""
    v1 = u1.copy()
    for b in range(nb):
        o = off[b]
        w1 = _mv(_tangent_inverse(D[o + 3:o + 6]), u1[o + 3:o + 6])
        for i in range(3):
            v1[o + 3 + i] = w1[i]
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + s
    h01 = 3.0 * s2 - 2.0 * s3
    h11 = s3 - s2
    n = D.shape[0]
    d = np.empty(n)
    u = np.empty(n)
    for i in range(n):
        d[i] = h10 * h * u0[i] + h01 * D[i] + h11 * h * v1[i]
        u[i] = h00 * u0[i] + h10 * h * a0[i] + h01 * u1[i] + h11 * h * a1[i]
    return d, u
