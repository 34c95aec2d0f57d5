"""Consistent initial conditions, static equilibrium and consistent accelerations.

Positions: Newton on ``Phi(t0, c) = 0`` together with the initial joint coordinates
the user gave (joints without ``initial`` and drive prescribe nothing), taken in joint
order as long as they are independent of the constraints and of earlier ones through
the rigid-body coordinates (a closed loop keeps the first joint's angle and drops the
dependent ones); each Newton step is the weighted minimum-norm correction (least
squares) with the elastic coordinates weighted by ``ELASTIC_WEIGHT``, so that they keep
their guesses unless a constraint cannot be met otherwise, and coordinates nothing
determines stay at their guesses. Velocities: the same with ``B u + Phi_t = 0`` and the
initial joint rates. After both, the constraint rows left out as redundant are checked
(:func:`check_redundant_rows`: a left-out drive row, a row repeating a drive, or one violated
at t0 is an error) and the joint values that were not imposed are compared with the ones the
other joints give (:func:`unmet_initial_values`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from flexsim.errors import SimulationError

from flexsim.mbs.rotation import perpendicular_pair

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
            ang.append(kind == "position" and (k in j.angle_dofs or j.kind.rotation_vector))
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
        names.append(_row_name(system, int(rows[i]))[1])
    return names


def assemble_positions(system, t0, c, tol=1e-10, maxit=50):
    """Configuration satisfying the position constraints (and the honored joint values)."""
    for j in system.joints:
        if j.position is not None:
            j.ref[: j.ndof] = j.position if not j.kind.rotation_vector else 0.0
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
        A, r = _assembly_residual(system, t0, c, keep)
        err = float(np.abs(r).max(initial=0.0))
        if not np.isfinite(err):
            raise SimulationError("initial assembly diverged (non-finite positions)", t0)
        if err < tol:
            # Polish to round-off: an integrator meets the constraints to its own (weighted)
            # Newton tolerance from the first step on, and a residual left here (1e-13 m
            # after a 1e-10 stop) would be corrected inside that step as if it were motion:
            # an acceleration of residual / h^2, an error estimate that does not fall with h.
            return _polish(system, t0, c, keep, w, err), it
        delta = _weighted_lstsq(A, -r, w)
        # Damp huge first steps (a poor guess) to stay in Newton's basin.
        step = float(np.abs(delta[system.layout.ix_th]).max(initial=0.0))
        if step > 0.5:
            delta *= 0.5 / step
        c = c.retract(delta, system.layout)
    phi = system.constraints(t0, c, full=True)[0]
    worst = np.flatnonzero(np.abs(phi) > max(1e3 * tol, 1e-3 * float(np.abs(phi).max())))
    rows = [_row_name(system, int(i)) for i in worst[np.argsort(-np.abs(phi[worst]))][:6]]
    joints = ", ".join(dict.fromkeys(n for n, _ in rows))
    raise SimulationError(
        f"the position constraints could not be satisfied at t0 (residual {np.abs(phi).max():.3e} "
        f"after {maxit} Newton steps; violated rows {', '.join(r for _, r in rows)} of joint(s) "
        f"{joints}): the joints contradict each other, or check the initial guesses, frames "
        "and axes", t0)


#: Extra Newton steps of the position assembly after its tolerance is met (quadratic
#: convergence: one or two reach round-off).
POLISH_STEPS = 3


def _assembly_residual(system, t0, c, keep):
    """``(A, r)``: the assembly's Jacobian (constraint rows, then the honored targets
    ``keep``) and residual at ``c``."""
    ev = system.evaluate(t0, c)
    phi, B, _, _ = ev.constraints(full=True)
    G, val, tgt, ang = _target_rows(system, ev, "position")
    dv = val - tgt
    dv[ang] = _wrap(dv[ang])
    return np.vstack([B, G[keep]]), np.concatenate([phi, dv[keep]])


def _polish(system, t0, c, keep, w, err):
    """``c`` after up to :data:`POLISH_STEPS` further Newton steps of the assembly, each
    kept only while it halves the largest residual ``err`` (it stalls at round-off)."""
    A, r = _assembly_residual(system, t0, c, keep)
    for _ in range(POLISH_STEPS):
        if err == 0.0:
            break
        trial = c.retract(_weighted_lstsq(A, -r, w), system.layout)
        A_new, r_new = _assembly_residual(system, t0, trial, keep)
        e_new = float(np.abs(r_new).max(initial=0.0))
        if not e_new < 0.5 * err:
            break
        c, A, r, err = trial, A_new, r_new, e_new
    return c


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


#: Residual of a left-out constraint row at t0 (velocity and acceleration level), relative to
#: the scale of the system's rows there, above which the row contradicts the kept rows. The
#: kept rows hold to ~1e-10 after the assembly, a dependent row's residual is then the same
#: combination of theirs (rounding, ~1e-12 relative); a real conflict (a drive against a weld)
#: is of the order of the prescribed rates themselves.
REDUNDANT_TOLERANCE = 1e-6

#: Largest size of a left-out row's components within the plane of motion, relative to the
#: row's size, for it to count as an out-of-plane row of a planar loop (the rank test that
#: left it out uses 1e-8).
PLANAR_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Redundancy:
    """Constraint rows left out at t0 because they add no rank, and how they depend.

    Attributes
    ----------
    rows
        Left-out rows as ``joint[row]`` (row number within the joint's rows, in the order of
        ``docs/model-format.md``, section Joints).
    joints
        Joints whose rows are left out, followed by those whose kept rows they repeat.
    planar_normal
        World unit vector n when every left-out row restricts only out-of-plane motion for
        the plane normal to n (translation along n, rotation about axes in the plane): the
        expected redundancy of a planar loop built from spatial joints. None otherwise.
    """

    rows: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()
    planar_normal: np.ndarray | None = None


def _row_name(system, i: int) -> tuple[str, str]:
    """``(joint name, "joint[row]")`` of row ``i`` of the full constraint vector."""
    j = int(np.searchsorted(system.row_start, i, side="right") - 1)
    name = system.joints[j].name
    return name, f"{name}[{i - system.row_start[j]}]"


def _drive_rows(system, moving: bool = False) -> dict[int, str]:
    """Row index -> joint name of every drive row (the last row of a driven joint); with
    ``moving``, only drives that are not a constant (a locked coordinate)."""
    from flexsim.functions import Constant

    return {int(system.row_start[k + 1] - 1): j.name for k, j in enumerate(system.joints)
            if j.drive is not None and not (moving and isinstance(j.drive, Constant))}


def _planar_normal(system, ev, R, B_dropped) -> np.ndarray | None:
    """A joint axis n (world) of a type whose record calls it a plane normal (revolute,
    cylindrical, planar) for which every row of ``B_dropped``
    vanishes on the planar motions (body velocities normal to n, angular velocities along n,
    any elastic rates), or None."""
    lay = system.layout
    seen: list[np.ndarray] = []
    for j in system.joints:
        if not j.kind.plane_normal:
            continue
        n = ev.frame(j.ref1).rotation() @ j.axis
        if any(abs(abs(float(n @ m)) - 1.0) < 1e-9 for m in seen):
            continue
        seen.append(n)
        e1, e2 = perpendicular_pair(n)
        cols = []
        for b in range(lay.nb):
            o = lay.off[b]
            for v in (e1, e2):
                p = np.zeros(lay.nv)
                p[o:o + 3] = v
                cols.append(p)
            p = np.zeros(lay.nv)
            p[o + 3:o + 6] = R[b].T @ n  # body-axes angular velocity along n
            cols.append(p)
        for i in lay.ix_q:  # a row that moves with the modes is not a pure out-of-plane row
            p = np.zeros(lay.nv)
            p[i] = 1.0
            cols.append(p)
        P = np.column_stack(cols)
        inplane = np.abs(B_dropped @ P).max(axis=1)
        size = np.linalg.norm(B_dropped, axis=1)
        if np.all(inplane <= PLANAR_TOLERANCE * np.maximum(size, 1e-300)):
            return n
    return None


def check_redundant_rows(system, t0, c, u) -> Redundancy:
    """Check the rows that :meth:`System.select_independent_rows` left out, at a consistent state.

    A left-out row is not enforced for the whole run, so it must be a consequence of the kept
    rows. This is an error (the model contradicts itself or a prescribed motion would be
    ignored) when

    - the row is a drive row (the drive would be ignored),
    - the row repeats a kept drive row (its consistency then depends on the drive function,
      e.g. a weld on a driven slider: the drive's motion is impossible), or
    - the row is violated at t0 on position, velocity or acceleration level although the kept
      rows hold (they are dependent only at this configuration, or contradict each other).

    Parameters
    ----------
    system
        A finalized system after ``select_independent_rows``.
    t0
        Time [s].
    c, u
        Assembled configuration and velocities at t0 (the kept rows hold).

    Returns
    -------
    Redundancy
        The left-out rows, the joints involved and whether they are a planar loop's
        out-of-plane rows.

    Raises
    ------
    SimulationError
        At ``t0``, naming the joints and rows in conflict.
    """
    dropped = np.flatnonzero(~system.active)
    if not dropped.size:
        return Redundancy()
    kept = np.flatnonzero(system.active)
    ev = system.evaluate(t0, c, u)
    phi, B, phit, rhs = ev.constraints(full=True)
    names = [_row_name(system, int(i)) for i in range(system.nrows)]
    drives = _drive_rows(system)
    moving = _drive_rows(system, moving=True)
    # dropped row = coef.T @ kept rows (unique: the kept rows are independent)
    coef = np.linalg.lstsq(B[kept].T, B[dropped].T, rcond=None)[0] if kept.size else \
        np.zeros((0, dropped.size))
    big = np.abs(coef) > 1e-8 * np.maximum(np.abs(coef).max(axis=0, initial=0.0), 1.0)
    joints = list(dict.fromkeys(names[i][0] for i in dropped))
    for k, i in enumerate(dropped):
        own, row = names[i]
        others = list(dict.fromkeys(names[kept[m]][0] for m in np.flatnonzero(big[:, k])))
        joints += [o for o in others if o not in joints]
        with_ = (f"the rows of joint(s) {', '.join(others)}" if others else
                 "the other rows")
        if i in drives:
            raise SimulationError(
                f"joint {own!r}: its drive row {row} repeats {with_}, which already fix that "
                "coordinate: the drive cannot act (remove the drive or the joint that fixes "
                "the motion)", t0)
        hit = [moving[kept[m]] for m in np.flatnonzero(big[:, k]) if kept[m] in moving]
        if hit:
            raise SimulationError(
                f"joint {own!r}: row {row} repeats the drive of joint {hit[0]!r}: the two "
                f"prescribe the same motion, which contradicts any drive but a constant one "
                "(remove one of them)", t0)
    vel = B @ u + phit
    scale_v = 1.0 + float(np.abs(phit).max(initial=0.0)) + \
        float(np.abs(B).max(initial=0.0)) * float(np.abs(u).max(initial=0.0))
    acc = rhs[dropped] - coef.T @ rhs[kept]
    scale_a = 1.0 + float(np.abs(rhs).max(initial=0.0))
    for k, i in enumerate(dropped):
        own, row = names[i]
        for level, res, scale in (("position", phi[i], 1.0), ("velocity", vel[i], scale_v),
                                  ("acceleration", acc[k], scale_a)):
            if abs(float(res)) > REDUNDANT_TOLERANCE * scale:
                others = [names[kept[m]][0] for m in np.flatnonzero(big[:, k])]
                raise SimulationError(
                    f"joint {own!r}: row {row} depends on the rows of joint(s) "
                    f"{', '.join(dict.fromkeys(others)) or '(none)'} at t = {t0:.6g} s but is "
                    f"violated on {level} level (residual {float(res):.3e}) while they hold: "
                    "the joints contradict each other, or the mechanism starts in a singular "
                    "position", t0)
    normal = _planar_normal(system, ev, c.R, B[dropped])
    return Redundancy(rows=tuple(names[i][1] for i in dropped), joints=tuple(joints),
                      planar_normal=normal)


#: Largest difference between a joint's ``initial`` value and the assembled one, relative to
#: max(1, |value|), accepted as met: the assembly meets the honored values to 1e-10, so only a
#: value that the other joints do not allow (or one given to fewer digits) differs by more.
INITIAL_TOLERANCE = 1e-4


def unmet_initial_values(system, t0, c, u) -> list[str]:
    """Joint ``initial`` values that the assembled state at t0 does not have.

    A value that follows from the other joints (a closed loop, or a joint whose rows are
    all redundant) is not imposed by the assembly; if it differs from the one the other
    joints give, the run would silently start elsewhere. Velocities are compared only where
    a non-zero rate was given (a missing ``velocity`` means zero, which a dependent joint
    need not have); spherical joints' positions (a rotation vector, only a guess) are skipped.

    Parameters
    ----------
    system
        A finalized system.
    t0
        Time [s].
    c, u
        Assembled configuration and velocities.

    Returns
    -------
    list of str
        One sentence per unmet value, naming the joint and both values.
    """
    ev = system.evaluate(t0, c, u)
    out = []
    for j in system.joints:
        if j.drive is not None or j.ndof == 0:
            continue
        vals, _, _, rates = ev.joint_coordinates(j)
        for kind, target, got in (("position", j.position, vals), ("velocity", j.velocity, rates)):
            if target is None or (kind == "position" and j.kind.rotation_vector):
                continue
            for k, want in enumerate(np.atleast_1d(target)):
                want = float(want)
                if kind == "velocity" and want == 0.0:
                    continue
                diff = float(got[k]) - want
                unit = j.kind.coordinates[k].unit
                if kind == "position" and unit == "rad":
                    diff = float(_wrap(diff))
                if abs(diff) > INITIAL_TOLERANCE * max(1.0, abs(want)):
                    unit += "/s" if kind == "velocity" else ""
                    out.append(f"joint {j.name!r}: the other joints do not allow its initial "
                               f"{kind} {want:.6g} {unit} ({j.coord_names[k]}), they give "
                               f"{float(got[k]):.6g} {unit} at t = {t0:.6g} s (this coordinate "
                               "follows from the other joints: remove the value or give a "
                               "consistent one)")
    return out


def report_redundant_rows(red: Redundancy) -> None:
    """Log the left-out rows: INFO for a planar loop's out-of-plane rows (expected), else WARNING."""
    if not red.rows:
        return
    if red.planar_normal is not None:
        n = ", ".join(f"{v:.3g}" for v in red.planar_normal + 0.0)
        log.info("redundant constraint rows left out: %s (out-of-plane rows of a planar loop, "
                 "normal [%s]; joints %s)", ", ".join(red.rows), n, ", ".join(red.joints))
        return
    log.warning("redundant constraint rows left out: %s (joints %s repeat each other's "
                "constraints; the run enforces the first joints' rows only, see "
                "docs/model-format.md, Redundant constraints)", ", ".join(red.rows),
                ", ".join(red.joints))
