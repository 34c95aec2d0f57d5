"""Consistent initial conditions, static equilibrium and consistent accelerations.

Positions: Newton on ``Phi(t0, c) = 0`` together with the initial joint coordinates
the user gave (joints without ``initial`` and drive prescribe nothing), taken in joint
order as long as they are independent of the constraints and of earlier ones through
the rigid-body coordinates (a closed loop keeps the first joint's angle and drops the
dependent ones); each Newton step is the weighted minimum-norm correction (least
squares) with the elastic coordinates weighted by ``ELASTIC_WEIGHT``, so that they keep
their guesses unless a constraint cannot be met otherwise, and coordinates nothing
determines stay at their guesses. Velocities: the same with ``B u + Phi_t = 0`` and the
initial joint rates.
"""

from __future__ import annotations

import logging

import numpy as np

from flexsim.errors import SimulationError

from .base import accelerations_fixed_point

log = logging.getLogger(__name__)


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _target_rows(system, ev, kind: str):
    """Rows ``(G (k, nv), value (k,), target (k,), angle mask)`` of the joint initial values."""
    lay = system.layout
    rows, vals, tgts, ang = [], [], [], []
    for j in system.joints:
        target = j.position if kind == "position" else j.velocity
        if target is None or j.drive is not None or j.ndof == 0:
            continue
        v, G1, G2, rates = ev.joint_coordinates(j)
        G = np.zeros((j.ndof, lay.nv))
        if G1 is not None:
            o = lay.off[j.ref1[0]]
            G[:, o:o + G1.shape[1]] += G1
        if G2 is not None:
            o = lay.off[j.ref2[0]]
            G[:, o:o + G2.shape[1]] += G2
        cur = v if kind == "position" else rates
        for k in range(j.ndof):
            rows.append(G[k])
            vals.append(float(cur[k]))
            tgts.append(float(target[k]))
            ang.append(kind == "position" and (k in j.angle_dofs or j.type == "spherical"))
    if not rows:
        return np.zeros((0, lay.nv)), np.zeros(0), np.zeros(0), np.zeros(0, bool)
    return np.array(rows), np.array(vals), np.array(tgts), np.array(ang)


#: weight of the elastic coordinates in the minimum-norm corrections of the assembly: they
#: move only where the rigid-body coordinates cannot satisfy a constraint
ELASTIC_WEIGHT = 1e-6


def _column_weights(layout) -> np.ndarray:
    w = np.ones(layout.nv)
    w[layout.ix_q] = ELASTIC_WEIGHT
    return w


def _weighted_lstsq(A, r, w):
    """Minimum of ``|delta / w|`` subject to ``A delta = r`` in the least-squares sense."""
    return w * np.linalg.lstsq(A * w, r, rcond=None)[0]


def _independent(B, G, tol=1e-8):
    """Indices of rows of G independent of B's rows and of earlier G rows."""
    keep = []
    base = B.copy()
    r0 = np.linalg.matrix_rank(base, tol=tol * max(1.0, np.abs(B).max(initial=0.0))) if base.size else 0
    for i in range(G.shape[0]):
        trial = np.vstack([base, G[i]])
        r = np.linalg.matrix_rank(trial, tol=tol * max(1.0, np.abs(trial).max(initial=0.0)))
        if r > r0:
            keep.append(i)
            base, r0 = trial, r
    return keep


def _rows_adding_no_rank(B, tol=1e-8) -> list[int]:
    """Indices of rows of B that are (numerically) combinations of earlier rows."""
    basis: list[np.ndarray] = []
    out = []
    scale = max(1.0, float(np.abs(B).max(initial=0.0)))
    for i in range(B.shape[0]):
        r = B[i].copy()
        for _ in range(2):  # Gram-Schmidt twice for accuracy
            for e in basis:
                r -= (e @ r) * e
        nr = float(np.linalg.norm(r))
        if nr > tol * scale:
            basis.append(r / nr)
        else:
            out.append(i)
    return out


def elastic_locking_rows(system, t0, c, tol=1e-8) -> list[str]:
    """Active constraint rows that are independent only through elastic coordinates.

    Such a row (rank of B without the modal columns below the rank of B) prescribes a
    combination of modal coordinates: it locks a deformation, e.g. the out-of-plane rows
    of a planar loop whose flexible body has out-of-plane modes. Returns ``joint[row]``
    descriptions (row numbers within the joint's rows).
    """
    lay = system.layout
    if not lay.nq or not system.nc:
        return []
    _, B, _, _ = system.constraints(t0, c)
    rigid = np.ones(lay.nv, dtype=bool)
    rigid[lay.ix_q] = False
    rows = np.flatnonzero(system.active)
    names = []
    for i in _rows_adding_no_rank(B[:, rigid], tol):
        full = int(rows[i])
        j = int(np.searchsorted(system.row_start, full, side="right") - 1)
        names.append(f"{system.joints[j].name}[{full - system.row_start[j]}]")
    return names


def assemble_positions(system, t0, c, tol=1e-10, maxit=50):
    """Configuration satisfying the position constraints (and the honored joint values)."""
    for j in system.joints:
        if j.position is not None:
            j.ref[: j.ndof] = j.position if j.type != "spherical" else 0.0
        elif j.drive is not None:
            j.ref[0] = float(j.drive.value(t0))
    lay = system.layout
    w = _column_weights(lay)
    rigid = w == 1.0
    ev = system.evaluate(t0, c)
    _, B, _, _ = ev.constraints(full=True)
    G, _, _, _ = _target_rows(system, ev, "position")
    # Targets are honored where they are independent through the rigid-body coordinates
    # alone: a target that only a deformation could meet (a joint angle at a SID node of a
    # closed loop) would bend the body at t = 0.
    keep = _independent(B[:, rigid], G[:, rigid])
    if len(keep) < G.shape[0]:
        log.info("%d initial joint coordinate(s) follow from the others (closed loop) and are "
                 "not imposed", G.shape[0] - len(keep))
    for it in range(maxit):
        ev = system.evaluate(t0, c)
        phi, B, _, _ = ev.constraints(full=True)
        G, val, tgt, ang = _target_rows(system, ev, "position")
        dv = val - tgt
        dv[ang] = _wrap(dv[ang])
        A = np.vstack([B, G[keep]])
        r = np.concatenate([phi, dv[keep]])
        err = float(np.abs(r).max(initial=0.0))
        if not np.isfinite(err):
            raise SimulationError("initial assembly diverged (non-finite positions)", t0)
        if err < tol:
            return c, it
        delta = _weighted_lstsq(A, -r, w)
        # Damp huge first steps (a poor guess) to stay in Newton's basin.
        step = float(np.abs(delta[system.layout.ix_th]).max(initial=0.0))
        if step > 0.5:
            delta *= 0.5 / step
        c = c.retract(delta, system.layout)
    phi = system.constraints(t0, c, full=True)[0]
    raise SimulationError(
        f"the position constraints could not be satisfied at t0 (residual {np.abs(phi).max():.3e} "
        f"after {maxit} Newton steps): check the initial guesses, frames and axes", t0)


def assemble_velocities(system, t0, c, u):
    """Velocities satisfying ``B u + Phi_t = 0`` and the honored joint rates (min-norm change)."""
    ev = system.evaluate(t0, c, u)
    phi, B, phit, _ = ev.constraints()
    G, val, tgt, _ = _target_rows(system, ev, "velocity")
    w = _column_weights(system.layout)
    rigid = w == 1.0
    keep = _independent(B[:, rigid], G[:, rigid])
    A = np.vstack([B, G[keep]])
    r = np.concatenate([B @ u + phit, (val - tgt)[keep]])
    if A.shape[0] == 0:
        return u
    return u - _weighted_lstsq(A, r, w)


def accelerations(system, t, c, u, lam_guess=None):
    """Consistent ``(u', lam)`` at a state (fixed-point passes to convergence if friction
    uses lam: :func:`flexsim.solvers.base.accelerations_fixed_point`)."""
    lam = np.zeros(system.nc) if lam_guess is None else lam_guess
    _, B, _, rhs = system.constraints(t, c, u)
    ud, lam, _ = accelerations_fixed_point(system, t, c, u, B, rhs, lam)  # M u' = f - B^T lam
    return ud, lam


def residual_jacobian(system, t, c, u, ud, lam, eps=1e-7):
    """Forward-difference ``(K, C)`` of ``r = M u' - f + B^T lam`` w.r.t. configuration
    increments and velocities (nv x nv each)."""
    lay = system.layout
    nv = lay.nv

    def res(cc, uu):
        M, f, _ = system.mass_force(t, cc, uu, lam)
        r = M @ ud - f
        if system.nc:
            _, B, _, _ = system.constraints(t, cc)
            r += B.T @ lam
        return r

    r0 = res(c, u)
    K = np.empty((nv, nv))
    C = np.empty((nv, nv))
    scale_c = np.ones(nv)
    if lay.nb:
        scale_c[lay.ix_x] = np.maximum(1.0, np.abs(c.x).ravel())
    for i in range(nv):
        e = np.zeros(nv)
        h = eps * scale_c[i]
        e[i] = h
        K[:, i] = (res(c.retract(e, lay), u) - r0) / h
        hu = eps * max(1.0, abs(u[i]))
        uu = u.copy()
        uu[i] += hu
        C[:, i] = (res(c, uu) - r0) / hu
    return K, C


def static_equilibrium(system, t0, c, tol=1e-9, maxit=300):
    """Static equilibrium at ``t0`` (u = 0, drives frozen).

    Solves ``-f(t0, c, 0, lam) + B^T lam = 0`` and ``Phi(t0, c) = 0`` for the
    configuration (rigid and modal coordinates) and the multipliers by pseudo-transient
    continuation: Newton steps on ``[[K + M/dtau, B^T], [B, 0]]``. The ``M/dtau`` term
    regularizes directions without stiffness (a blade resting on a stop it has not
    reached yet moves towards it like a heavily damped body); ``dtau`` [s^2] grows with
    the residual decrease (switched evolution relaxation), so the end game is Newton's.
    """
    lay = system.layout
    nv, nc = lay.nv, system.nc
    u0 = np.zeros(nv)
    lam = np.zeros(nc)
    zero = np.zeros(nv)

    def resid(cc, ll):
        M, f, _ = system.mass_force(t0, cc, u0, ll)
        phi, B, _, _ = system.constraints(t0, cc)
        return np.concatenate([-f + B.T @ ll, phi]), B, f, M

    r, B, f, M = resid(c, lam)
    fscale = 1.0 + float(np.abs(f).max(initial=0.0))
    dtau = 1e-3
    nr_prev = float(np.abs(r).max())
    K = None
    for it in range(maxit):
        nr = float(np.abs(r).max())
        if not np.isfinite(nr):
            raise SimulationError("static equilibrium diverged (non-finite forces)", t0)
        if nr < tol * fscale:
            return c, lam, it
        if K is None or it % 5 == 0 or dtau < 1e6:
            K, _ = residual_jacobian(system, t0, c, u0, zero, lam)
        A = np.zeros((nv + nc, nv + nc))
        A[:nv, :nv] = K + M / dtau
        A[:nv, nv:] = B.T
        A[nv:, :nv] = B
        d = np.linalg.lstsq(A, -r, rcond=None)[0]
        rot = float(np.abs(d[lay.ix_th]).max(initial=0.0))
        if rot > 0.3:  # keep rotation increments in the range where B is a good model
            d *= 0.3 / rot
        c_new = c.retract(d[:nv], lay)
        lam_new = lam + d[nv:]
        r_new, B_new, _, M_new = resid(c_new, lam_new)
        nr_new = float(np.abs(r_new).max())
        if np.isfinite(nr_new) and nr_new < 1.5 * nr:
            c, lam, r, B, M = c_new, lam_new, r_new, B_new, M_new
            dtau = min(dtau * max(0.5, min(10.0, nr_prev / max(nr_new, 1e-300))), 1e12)
            nr_prev = nr_new
        else:
            dtau *= 0.1
            if dtau < 1e-12:
                break
    raise SimulationError(f"static equilibrium not found in {maxit} iterations "
                          f"(force residual {np.abs(r).max():.3e}): unstable or unconstrained "
                          "configuration?", t0)
