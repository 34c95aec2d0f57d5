"""Compiled constraint kernels (numba): every joint's rows in one call.

The same arithmetic as the NumPy reference in :mod:`flexsim.mbs.joints` and
:mod:`flexsim.mbs.kinematics` (``Evaluation.constraints_numpy`` keeps it for the tests),
compiled because the reference costs ~0.1 ms per joint and evaluation in call overhead
on 3-vectors, which dominated multi-body scenes.

Data layout (built once by :class:`flexsim.mbs.program.ConstraintProgram`):

* frames ``FI`` int (nf, 8): body index (-1 world), nq, q offset, velocity offset,
  rotation-elastic flag, offsets of ``Phi0`` (3, nq), ``Psi`` (3, nq) and ``Phi1``
  (3, nq, nq; -1 if absent) in the flat float array ``FM``;
  ``FS`` float (nf, 12): ``s0`` (3) and ``A0`` (3x3 row-major).
* primitives ``PI`` int (np, 4): kind, first row, frame 1, frame 2; ``PV`` float (np, 9):
  up to three direction vectors (frame axes); ``PD`` float (np, 3): drive value, rate and
  second derivative at the evaluation time.

Kinds: 0 point (3 rows, ``p2 - p1``), 1 dot (``a1 . b2``, V0 in frame 1, V1 in frame 2),
2 perp (``(p2 - p1) . u1``, V0 in frame 1), 3 angle drive (axis V0, perpendiculars V1, V2),
4 slide drive (axis V0), 5 screw (``s - pitch theta`` about and along axis V0, perpendiculars
V1, V2; the pitch [m/rad] in ``PD[k, 0]``). Units: m, rad, s (the rows' own).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import _axpy, _cross, _mm, _mv, _vm, inner
from .kernels import expm3 as _expm

POINT, DOT, PERP, ANGLE, SLIDE, SCREW = 0, 1, 2, 3, 4, 5

# Compile time: see flexsim.mbs.kernels. Every kernel here takes ``with_u`` as a run-time
# bool handed down from its Python caller, so that each helper has one specialization.


@inner
def _dot3(a, b):  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@inner
def _p1q(P1, nq, v):  # pragma: no cover - compiled
    """(Phi1 @ v).reshape(3, nq) for the flat (3 nq, nq) Phi1."""
    out = np.zeros((3, nq))
    for a in range(3):
        for j in range(nq):
            acc = 0.0
            for k in range(nq):
                acc += P1[(a * nq + j) * nq + k] * v[k]
            out[a, j] = acc
    return out


@inner
def _psi(FI, FM, i):  # pragma: no cover - compiled
    """Psi (3, nq) of frame i: small rotation of the frame per mode."""
    nq = FI[i, 1]
    o = FI[i, 6]
    return FM[o:o + 3 * nq].reshape(3, nq)


@inner
def _position(FI, FS, FM, i, x, R, q, u, with_u):  # pragma: no cover - compiled
    """``(p, s, Phi, pd, pq)`` of frame i (world axes; pd, pq zero without u)."""
    b = FI[i, 0]
    s = FS[i, 0:3].copy()
    nq = FI[i, 1]
    z = np.zeros(3)
    if b < 0:
        return s, s, np.zeros((3, 0)), z, z
    qo = FI[i, 2]
    Phi = np.zeros((3, nq))
    qb = q[qo:qo + nq]
    if nq > 0:
        o0 = FI[i, 5]
        Phi0 = FM[o0:o0 + 3 * nq].reshape(3, nq)
        Phi = Phi0.copy()
        s = _axpy(s, 1.0, _mv(Phi0, qb))
        if FI[i, 7] >= 0:
            o = FI[i, 7]
            P1q = _p1q(FM[o:o + 3 * nq * nq], nq, qb)
            s = _axpy(s, 0.5, _mv(P1q, qb))
            for a in range(3):
                for k in range(nq):
                    Phi[a, k] += P1q[a, k]
    Rb = R[b]
    p = _axpy(x[b], 1.0, _mv(Rb, s))
    pd = z
    pq = z
    if with_u:
        vo = FI[i, 3]
        v = u[vo:vo + 3]
        w = u[vo + 3:vo + 6]
        ws = _cross(w, s)
        quad = _cross(w, ws)
        rel = ws
        if nq > 0:
            qd = u[vo + 6:vo + 6 + nq]
            ud = _mv(Phi, qd)
            quad = _axpy(quad, 2.0, _cross(w, ud))
            if FI[i, 7] >= 0:
                o = FI[i, 7]
                quad = _axpy(quad, 1.0, _mv(_p1q(FM[o:o + 3 * nq * nq], nq, qd), qd))
            rel = _axpy(ws, 1.0, ud)
        pd = _axpy(v, 1.0, _mv(Rb, rel))
        pq = _mv(Rb, quad)
    return p, s, Phi, pd, pq


@inner
def _direction(FI, FS, FM, i, n, R, q, u, with_u):  # pragma: no cover - compiled
    """``(a, a_b, a0, ad, aq)``: the frame-fixed unit vector n in world and body axes."""
    a0 = np.zeros(3)
    for r in range(3):
        a0[r] = FS[i, 3 + 3 * r] * n[0] + FS[i, 4 + 3 * r] * n[1] + FS[i, 5 + 3 * r] * n[2]
    b = FI[i, 0]
    z = np.zeros(3)
    if b < 0:
        return a0, a0, a0, z, z
    nq = FI[i, 1]
    vo = FI[i, 3]
    elastic = FI[i, 4] != 0 and nq > 0
    a_b = a0
    Psi = np.zeros((3, 0))
    if elastic:
        Psi = _psi(FI, FM, i)
        qo = FI[i, 2]
        a_b = _axpy(a0, 1.0, _cross(_mv(Psi, q[qo:qo + nq]), a0))
    Rb = R[b]
    a = _mv(Rb, a_b)
    ad = z
    aq = z
    if with_u:
        w = u[vo + 3:vo + 6]
        wa = _cross(w, a_b)
        if elastic:
            abd = _cross(_mv(Psi, u[vo + 6:vo + 6 + nq]), a0)
            ad = _mv(Rb, _axpy(wa, 1.0, abd))
            aq = _mv(Rb, _axpy(_cross(w, wa), 2.0, _cross(w, abd)))
        else:
            ad = _mv(Rb, wa)
            aq = _mv(Rb, _cross(w, wa))
    return a, a_b, a0, ad, aq


@inner
def _dir_scalar(FI, FS, FM, i, n, R, q):  # pragma: no cover - compiled
    """Allocation-free :func:`_direction` without rates: ``(a0, a_b, a)`` as float tuples."""
    n0, n1, n2 = n[0], n[1], n[2]
    a0x = FS[i, 3] * n0 + FS[i, 4] * n1 + FS[i, 5] * n2
    a0y = FS[i, 6] * n0 + FS[i, 7] * n1 + FS[i, 8] * n2
    a0z = FS[i, 9] * n0 + FS[i, 10] * n1 + FS[i, 11] * n2
    b = FI[i, 0]
    if b < 0:
        return (a0x, a0y, a0z), (a0x, a0y, a0z), (a0x, a0y, a0z)
    bx, by, bz = a0x, a0y, a0z
    nq = FI[i, 1]
    if FI[i, 4] != 0 and nq > 0:
        o = FI[i, 6]
        qo = FI[i, 2]
        px = 0.0
        py = 0.0
        pz = 0.0
        for k in range(nq):
            qk = q[qo + k]
            px += FM[o + k] * qk
            py += FM[o + nq + k] * qk
            pz += FM[o + 2 * nq + k] * qk
        bx += py * a0z - pz * a0y
        by += pz * a0x - px * a0z
        bz += px * a0y - py * a0x
    ax = R[b, 0, 0] * bx + R[b, 0, 1] * by + R[b, 0, 2] * bz
    ay = R[b, 1, 0] * bx + R[b, 1, 1] * by + R[b, 1, 2] * bz
    az = R[b, 2, 0] * bx + R[b, 2, 1] * by + R[b, 2, 2] * bz
    return (a0x, a0y, a0z), (bx, by, bz), (ax, ay, az)


@inner
def _add_dir_row(B, r, vec, FI, FM, i, a_b, a0, R):  # pragma: no cover - compiled
    """B[r] += vec^T da/du of frame i: ``[0, a_b x R^T vec, Psi^T (a0 x R^T vec)]`` (the
    vectors as float 3-tuples: one specialization, no allocation)."""
    b = FI[i, 0]
    if b < 0:
        return
    vo = FI[i, 3]
    v0, v1, v2 = vec
    r0 = R[b, 0, 0] * v0 + R[b, 1, 0] * v1 + R[b, 2, 0] * v2
    r1 = R[b, 0, 1] * v0 + R[b, 1, 1] * v1 + R[b, 2, 1] * v2
    r2 = R[b, 0, 2] * v0 + R[b, 1, 2] * v1 + R[b, 2, 2] * v2
    B[r, vo + 3] += a_b[1] * r2 - a_b[2] * r1
    B[r, vo + 4] += a_b[2] * r0 - a_b[0] * r2
    B[r, vo + 5] += a_b[0] * r1 - a_b[1] * r0
    nq = FI[i, 1]
    if FI[i, 4] != 0 and nq > 0:
        cx = a0[1] * r2 - a0[2] * r1
        cy = a0[2] * r0 - a0[0] * r2
        cz = a0[0] * r1 - a0[1] * r0
        o = FI[i, 6]
        for k in range(nq):
            B[r, vo + 6 + k] += FM[o + k] * cx + FM[o + nq + k] * cy + FM[o + 2 * nq + k] * cz


@inner
def _position_into(FI, FS, FM, i, x, R, q, FP, FSS, FPHI):  # pragma: no cover - compiled
    """Allocation-free :func:`_position` without rates into rows i of FP, FSS, FPHI."""
    b = FI[i, 0]
    sx, sy, sz = FS[i, 0], FS[i, 1], FS[i, 2]
    if b < 0:
        FP[i, 0], FP[i, 1], FP[i, 2] = sx, sy, sz
        FSS[i, 0], FSS[i, 1], FSS[i, 2] = sx, sy, sz
        return
    nq = FI[i, 1]
    if nq > 0:
        qo = FI[i, 2]
        o = FI[i, 5]
        o1 = FI[i, 7]
        for a in range(3):
            acc = 0.0
            for j in range(nq):
                pj = FM[o + a * nq + j]
                if o1 >= 0:
                    c1 = 0.0
                    base = o1 + (a * nq + j) * nq
                    for k in range(nq):
                        c1 += FM[base + k] * q[qo + k]
                    acc += (pj + 0.5 * c1) * q[qo + j]
                    pj += c1
                else:
                    acc += pj * q[qo + j]
                FPHI[i, a, j] = pj
            if a == 0:
                sx += acc
            elif a == 1:
                sy += acc
            else:
                sz += acc
    FSS[i, 0], FSS[i, 1], FSS[i, 2] = sx, sy, sz
    for a in range(3):
        FP[i, a] = x[b, a] + R[b, a, 0] * sx + R[b, a, 1] * sy + R[b, a, 2] * sz


@inner
def _add_pos_row(B, r, sign, v0, v1, v2, FI, i, S, PHI, k, R):  # pragma: no cover - compiled
    """B[r] += sign * v^T dp/du of frame i, ``[v, s x R^T v, Phi^T R^T v]`` with s = S[k] and
    Phi = PHI[k] (3, >= nq), e.g. the frame cache's rows (indexed, not sliced: a view would
    cost a reference count per call)."""
    b = FI[i, 0]
    if b < 0:
        return
    vo = FI[i, 3]
    r0 = R[b, 0, 0] * v0 + R[b, 1, 0] * v1 + R[b, 2, 0] * v2
    r1 = R[b, 0, 1] * v0 + R[b, 1, 1] * v1 + R[b, 2, 1] * v2
    r2 = R[b, 0, 2] * v0 + R[b, 1, 2] * v1 + R[b, 2, 2] * v2
    sx, sy, sz = S[k, 0], S[k, 1], S[k, 2]
    B[r, vo] += sign * v0
    B[r, vo + 1] += sign * v1
    B[r, vo + 2] += sign * v2
    B[r, vo + 3] += sign * (sy * r2 - sz * r1)
    B[r, vo + 4] += sign * (sz * r0 - sx * r2)
    B[r, vo + 5] += sign * (sx * r1 - sy * r0)
    for m in range(FI[i, 1]):
        B[r, vo + 6 + m] += sign * (PHI[k, 0, m] * r0 + PHI[k, 1, m] * r1 + PHI[k, 2, m] * r2)


@inner
def _omega(FI, FM, i, R, u, with_u):  # pragma: no cover - compiled
    """``(om, wq)``: angular velocity [rad/s] and its velocity-product rate, world axes."""
    b = FI[i, 0]
    z = np.zeros(3)
    if b < 0 or not with_u:
        return z, z
    vo = FI[i, 3]
    nq = FI[i, 1]
    w = u[vo + 3:vo + 6]
    Rb = R[b]
    if nq > 0:
        pq = _mv(_psi(FI, FM, i), u[vo + 6:vo + 6 + nq])
        return _mv(Rb, _axpy(w, 1.0, pq)), _mv(Rb, _cross(w, pq))
    return _mv(Rb, w), z


@inner
def _add_om_row(B, r, sign, vec, FI, FM, i, R):  # pragma: no cover - compiled
    """B[r] += sign * vec^T dom/du: ``[0, R^T vec, Psi^T R^T vec]``."""
    b = FI[i, 0]
    if b < 0:
        return
    vo = FI[i, 3]
    rv = _vm(vec, R[b])
    for k in range(3):
        B[r, vo + 3 + k] += sign * rv[k]
    nq = FI[i, 1]
    if nq > 0:
        pr = _vm(rv, _psi(FI, FM, i))
        for k in range(nq):
            B[r, vo + 6 + k] += sign * pr[k]


@inner
def _coordinate(kind, f1, f2, V, FI, FS, FM, x, R, q, u, with_u, G, r):  # pragma: no cover
    """Joint coordinate of an angle (kind 3) or slide (kind 4): ``(raw value, rate, quad)``;
    its Jacobian row is added to ``G[r]``. The angle is in (-pi, pi] (unwrapped by the caller)."""
    n = V[0:3]
    an, an_b, an0, nd, nqd = _direction(FI, FS, FM, f1, n, R, q, u, with_u)
    rate = 0.0
    quad = 0.0
    if kind == ANGLE:
        u1 = _dir_scalar(FI, FS, FM, f1, V[3:6], R, q)[2]
        u2 = _dir_scalar(FI, FS, FM, f1, V[6:9], R, q)[2]
        bb = _dir_scalar(FI, FS, FM, f2, V[3:6], R, q)[2]
        val = np.arctan2(bb[0] * u2[0] + bb[1] * u2[1] + bb[2] * u2[2],
                         bb[0] * u1[0] + bb[1] * u1[1] + bb[2] * u1[2])
        _add_om_row(G, r, -1.0, an, FI, FM, f1, R)
        _add_om_row(G, r, 1.0, an, FI, FM, f2, R)
        if with_u:
            om1, wq1 = _omega(FI, FM, f1, R, u, with_u)
            om2, wq2 = _omega(FI, FM, f2, R, u, with_u)
            rel = _axpy(om2, -1.0, om1)
            rate = _dot3(an, rel)
            quad = _dot3(nd, rel) + _dot3(an, _axpy(wq2, -1.0, wq1))
        return val, rate, quad
    p1, s1, Phi1, pd1, pq1 = _position(FI, FS, FM, f1, x, R, q, u, with_u)
    p2, s2, Phi2, pd2, pq2 = _position(FI, FS, FM, f2, x, R, q, u, with_u)
    d = _axpy(p2, -1.0, p1)
    val = _dot3(an, d)
    k0 = np.int64(0)  # a run-time row index (a literal 0 would make a second specialization)
    _add_pos_row(G, r, -1.0, an[0], an[1], an[2], FI, f1, s1.reshape(1, 3),
                 Phi1.reshape(1, 3, Phi1.shape[1]), k0, R)
    _add_dir_row(G, r, (d[0], d[1], d[2]), FI, FM, f1, (an_b[0], an_b[1], an_b[2]),
                 (an0[0], an0[1], an0[2]), R)
    _add_pos_row(G, r, 1.0, an[0], an[1], an[2], FI, f2, s2.reshape(1, 3),
                 Phi2.reshape(1, 3, Phi2.shape[1]), k0, R)
    if with_u:
        dd = _axpy(pd2, -1.0, pd1)
        rate = _dot3(an, dd) + _dot3(d, nd)
        quad = _dot3(an, _axpy(pq2, -1.0, pq1)) + 2.0 * _dot3(nd, dd) + _dot3(d, nqd)
    return val, rate, quad


@njit(cache=True)
def constraint_rows(PI, PV, PD, nrows, FI, FS, FM, x, R, q, u, nv, with_u):  # pragma: no cover
    """All constraint rows but the screws' (left zero: :func:`screw_rows`, compiled only for
    a model that has a screw): ``(phi, B, phit, rhs, raw)``; ``rhs = -(quad + Phi_tt)`` (zeros
    without u), ``raw`` the raw drive coordinate of each primitive (0 for others)."""
    phi = np.zeros(nrows)
    B = np.zeros((nrows, nv))
    phit = np.zeros(nrows)
    rhs = np.zeros(nrows)
    npr = PI.shape[0]
    raw = np.zeros(npr)
    # Frame positions once per call (a frame serves several primitives).
    nf = FI.shape[0]
    mq = 1
    for i in range(nf):
        mq = max(mq, FI[i, 1])
    FP = np.zeros((nf, 3))
    FSS = np.zeros((nf, 3))
    FPHI = np.zeros((nf, 3, mq))
    FPD = np.zeros((nf, 3))
    FPQ = np.zeros((nf, 3))
    for i in range(nf):
        if with_u:
            p_, s_, Phi_, pd_, pq_ = _position(FI, FS, FM, i, x, R, q, u, with_u)
            for a in range(3):
                FP[i, a] = p_[a]
                FSS[i, a] = s_[a]
                FPD[i, a] = pd_[a]
                FPQ[i, a] = pq_[a]
                for j in range(Phi_.shape[1]):
                    FPHI[i, a, j] = Phi_[a, j]
        else:
            _position_into(FI, FS, FM, i, x, R, q, FP, FSS, FPHI)
    for k in range(npr):
        kind = PI[k, 0]
        r = PI[k, 1]
        f1 = PI[k, 2]
        f2 = PI[k, 3]
        V = PV[k]
        if kind == POINT:
            for m in range(3):
                phi[r + m] = FP[f2, m] - FP[f1, m]
                v0 = 1.0 if m == 0 else 0.0
                v1 = 1.0 if m == 1 else 0.0
                v2 = 1.0 if m == 2 else 0.0
                _add_pos_row(B, r + m, -1.0, v0, v1, v2, FI, f1, FSS, FPHI, f1, R)
                _add_pos_row(B, r + m, 1.0, v0, v1, v2, FI, f2, FSS, FPHI, f2, R)
                if with_u:
                    rhs[r + m] = -(FPQ[f2, m] - FPQ[f1, m])
        elif kind == PERP and not with_u:
            u0, u_b, uu = _dir_scalar(FI, FS, FM, f1, V[0:3], R, q)
            d0 = FP[f2, 0] - FP[f1, 0]
            d1 = FP[f2, 1] - FP[f1, 1]
            d2 = FP[f2, 2] - FP[f1, 2]
            phi[r] = d0 * uu[0] + d1 * uu[1] + d2 * uu[2]
            _add_dir_row(B, r, (d0, d1, d2), FI, FM, f1, u_b, u0, R)
            _add_pos_row(B, r, -1.0, uu[0], uu[1], uu[2], FI, f1, FSS, FPHI, f1, R)
            _add_pos_row(B, r, 1.0, uu[0], uu[1], uu[2], FI, f2, FSS, FPHI, f2, R)
        elif kind == DOT and not with_u:
            a0, a_b, a = _dir_scalar(FI, FS, FM, f1, V[0:3], R, q)
            b0, b_b, bv = _dir_scalar(FI, FS, FM, f2, V[3:6], R, q)
            phi[r] = a[0] * bv[0] + a[1] * bv[1] + a[2] * bv[2]
            _add_dir_row(B, r, bv, FI, FM, f1, a_b, a0, R)
            _add_dir_row(B, r, a, FI, FM, f2, b_b, b0, R)
        elif kind == DOT:
            a, a_b, a0, ad, aq = _direction(FI, FS, FM, f1, V[0:3], R, q, u, with_u)
            bv, b_b, b0, bd, bq = _direction(FI, FS, FM, f2, V[3:6], R, q, u, with_u)
            phi[r] = _dot3(a, bv)
            _add_dir_row(B, r, (bv[0], bv[1], bv[2]), FI, FM, f1, (a_b[0], a_b[1], a_b[2]),
                         (a0[0], a0[1], a0[2]), R)
            _add_dir_row(B, r, (a[0], a[1], a[2]), FI, FM, f2, (b_b[0], b_b[1], b_b[2]),
                         (b0[0], b0[1], b0[2]), R)
            rhs[r] = -(_dot3(aq, bv) + 2.0 * _dot3(ad, bd) + _dot3(a, bq))
        elif kind == PERP:
            uu, u_b, u0, ud, uq = _direction(FI, FS, FM, f1, V[0:3], R, q, u, with_u)
            d = _axpy(FP[f2], -1.0, FP[f1])
            phi[r] = _dot3(d, uu)
            _add_dir_row(B, r, (d[0], d[1], d[2]), FI, FM, f1, (u_b[0], u_b[1], u_b[2]),
                         (u0[0], u0[1], u0[2]), R)
            _add_pos_row(B, r, -1.0, uu[0], uu[1], uu[2], FI, f1, FSS, FPHI, f1, R)
            _add_pos_row(B, r, 1.0, uu[0], uu[1], uu[2], FI, f2, FSS, FPHI, f2, R)
            rhs[r] = -(_dot3(_axpy(FPQ[f2], -1.0, FPQ[f1]), uu)
                       + 2.0 * _dot3(_axpy(FPD[f2], -1.0, FPD[f1]), ud) + _dot3(d, uq))
        elif kind != SCREW:  # an angle or slide drive; screw rows: screw_rows
            val, rate, quad = _coordinate(kind, f1, f2, V, FI, FS, FM, x, R, q, u, with_u, B, r)
            raw[k] = val
            res = val - PD[k, 0]
            if kind == ANGLE:
                res = (res + np.pi) % (2.0 * np.pi) - np.pi
            phi[r] = res
            phit[r] = -PD[k, 1]
            if with_u:
                rhs[r] = -quad + PD[k, 2]
    return phi, B, phit, rhs, raw


@njit(cache=True)
def screw_rows(PI, PV, PD, FI, FS, FM, x, R, q, u, with_u, phi, B, rhs):  # pragma: no cover
    """The screw rows ``s - pitch theta`` (modulo ``2 pi |pitch|``; the pitch [m/rad] in
    ``PD[k, 0]``) into ``phi``, ``B`` and, with u, ``rhs`` (in place, after
    :func:`constraint_rows`)."""
    # the coordinate kinds as run-time integers: a literal argument would make numba compile
    # _coordinate (and its helpers) once more for each constant
    slide = np.int64(SLIDE)
    angle = np.int64(ANGLE)
    G = np.zeros((1, B.shape[1]))
    for k in range(PI.shape[0]):
        if PI[k, 0] != SCREW:
            continue
        r, f1, f2 = PI[k, 1], PI[k, 2], PI[k, 3]
        V = PV[k]
        pitch = PD[k, 0]
        s, _, squad = _coordinate(slide, f1, f2, V, FI, FS, FM, x, R, q, u, with_u, B, r)
        for i in range(B.shape[1]):
            G[0, i] = 0.0
        a, _, aquad = _coordinate(angle, f1, f2, V, FI, FS, FM, x, R, q, u, with_u, G, r - r)
        for i in range(B.shape[1]):
            B[r, i] -= pitch * G[0, i]
        half = np.pi * abs(pitch)
        phi[r] = (s - pitch * a + half) % (2.0 * half) - half
        if with_u:
            rhs[r] = -(squad - pitch * aquad)


@njit(cache=True)
def _coordinates(CI, CV, FI, FS, FM, x, R, q, u, nv, with_u):  # pragma: no cover - compiled
    """Raw values, Jacobian rows (n, nv), rates and velocity-product terms of the first
    coordinates ``CI`` int (n, 3): kind, frame 1, frame 2; ``CV`` (n, 9) their vectors."""
    n = CI.shape[0]
    vals = np.zeros(n)
    rates = np.zeros(n)
    quads = np.zeros(n)
    G = np.zeros((n, nv))
    for k in range(n):
        v, rt, qd = _coordinate(CI[k, 0], CI[k, 1], CI[k, 2], CV[k], FI, FS, FM, x, R, q, u,
                                with_u, G, k)
        vals[k] = v
        rates[k] = rt
        quads[k] = qd
    return vals, G, rates, quads


_CI: dict = {}  # (kind, frame 1, frame 2) -> its (1, 3) row for _coordinates


def joint_coordinate(kind, f1, f2, V, FI, FS, FM, x, R, q, u, nv, with_u):
    """``(raw value, G (nv,), rate, quad)`` of one angle or slide coordinate (the compiled
    kernel of :func:`joint_coordinates` on one row)."""
    key = (kind, f1, f2)
    CI = _CI.get(key)
    if CI is None:
        CI = _CI[key] = np.array((key,), dtype=np.int64)
    vals, G, rates, quads = _coordinates(CI, V.reshape(1, 9), FI, FS, FM, x, R, q, u, nv,
                                         bool(with_u))
    return float(vals[0]), G[0], float(rates[0]), float(quads[0])


def joint_coordinates(CI, CV, FI, FS, FM, x, R, q, u, nv):
    """Raw values and rates of many first coordinates at once (``CI`` int (n, 3): kind,
    frame 1, frame 2; ``CV`` (n, 9) their vectors); u must be given."""
    vals, _, rates, _ = _coordinates(CI, CV, FI, FS, FM, x, R, q, u, nv, True)
    return vals, rates


@inner
def _frame_rotation(FI, FS, FM, i, R, q):  # pragma: no cover - compiled
    """Frame -> world rotation, the elastic rotation as an exponential (FrameKin.rotation)."""
    A0 = FS[i, 3:12].copy().reshape(3, 3)
    b = FI[i, 0]
    if b < 0:
        return A0
    nq = FI[i, 1]
    M = R[b].copy()
    if FI[i, 4] != 0 and nq > 0:
        qo = FI[i, 2]
        th = _mv(_psi(FI, FM, i), q[qo:qo + nq])
        M = _mm(M, _expm(th[0], th[1], th[2]))
    return _mm(M, A0)


@njit(cache=True)
def _reactions(JI, B, lam, FI, FS, FM, x, R, q, u, with_u):  # pragma: no cover - compiled
    nj = JI.shape[0]
    out = np.zeros((nj, 6))
    for j in range(nj):
        r0, r1, f1, f2 = JI[j, 0], JI[j, 1], JI[j, 2], JI[j, 3]
        k = f2
        sign = 1.0
        if FI[f2, 0] < 0:
            k = f1
            sign = -1.0
        b = FI[k, 0]
        if b < 0:
            continue
        vo = FI[k, 3]
        F = np.zeros(3)
        Mb = np.zeros(3)
        for r in range(r0, r1):
            for m in range(3):
                F[m] -= B[r, vo + m] * lam[r]
                Mb[m] -= B[r, vo + 3 + m] * lam[r]
        s = _position(FI, FS, FM, k, x, R, q, u, with_u)[1]
        Mb = _axpy(Mb, -1.0, _cross(s, _vm(F, R[b])))
        Rf1 = _frame_rotation(FI, FS, FM, f1, R, q)
        Mw = _mv(R[b], Mb)
        Fl = _vm(F, Rf1)
        Ml = _vm(Mw, Rf1)
        for m in range(3):
            out[j, m] = sign * Fl[m]
            out[j, 3 + m] = sign * Ml[m]
    return out


def reactions(JI, B, lam, FI, FS, FM, x, R, q, u):
    """Force [N] and moment [N m] of every joint on body 2 at frame 2, in frame-1 axes (nj, 6).

    ``JI`` int (nj, 4): first row, end row, frame 1, frame 2; ``B`` the full constraint
    Jacobian, ``lam`` the full multipliers (zeros on dropped rows). The reaction is
    ``-J^T lam`` restricted to the rigid columns of the body of frame 2 (of frame 1, with
    the sign turned, if frame 2 is on the world), moved to the frame origin.
    """
    return _reactions(JI, B, lam, FI, FS, FM, x, R, q, u, u.shape[0] > 0)
