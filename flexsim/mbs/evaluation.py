"""One evaluation of a :class:`~flexsim.mbs.system.System` at a state ``(t, c, u, lam)``.

An :class:`Evaluation` caches the frame kinematics and joint coordinates of that state and
accumulates the right side ``f`` of ``M(c) u' = f(t, c, u, lam) - B(c)^T lam``: body
equations, force elements (:mod:`flexsim.mbs.forces` call its ``add_*`` methods) and the
constraint rows (compiled :class:`~flexsim.mbs.program.ConstraintProgram` or the NumPy
reference). Joint reactions are recovered from the multipliers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .joints import Joint
from .kinematics import Config, FrameKin
from .rotation import cross

if TYPE_CHECKING:
    from .system import System


class Evaluation:
    """One evaluation of the system at ``(t, c, u, lam)`` with cached frame kinematics."""

    def __init__(self, system: System, t, c: Config, u, lam):
        self.s = system
        self.t = float(t)
        self.c = c
        self.u = u
        self.lam = lam
        self._kin: dict = {}
        self._coord: dict = {}
        self._jc: dict = {}
        self.f: np.ndarray | None = None
        #: ``[(body index, FrameDef, F world)]`` of point forces on frames with phi.m1, collected
        #: by :meth:`add_point_force` only when set to a list (the stability monitor does)
        self.node_loads: list | None = None

    def frame(self, ref) -> FrameKin:
        """Kinematics of a frame given as ``(body name, frame name)`` or a resolved pair."""
        k = self._kin.get(id(ref))
        if k is not None:
            return k
        if isinstance(ref[0], str):
            ref = self.s._ref(*ref)
        key = (ref[0], id(ref[1]))
        k = self._kin.get(key)
        if k is None:
            b, fd = ref
            if b < 0:
                # World frames never move: one evaluation per frame for the whole run.
                wk = self.s._world_kin
                k = wk.get(key)
                if k is None:
                    z = np.zeros(3)
                    k = FrameKin(-1, fd, np.eye(3), z, np.zeros(0), z, z, np.zeros(0))
                    wk[key] = k
            else:
                lay = self.s.layout
                body = self.s.bodies[b]
                qo = lay.qoff[b]
                q = self.c.q[qo:qo + body.nq]
                v = w = qd = None
                if self.u is not None:
                    o = lay.off[b]
                    v, w, qd = self.u[o:o + 3], self.u[o + 3:o + 6], self.u[o + 6:o + body.nv]
                k = FrameKin(b, fd, self.c.R[b], self.c.x[b], q, v, w, qd)
            self._kin[key] = k
        if isinstance(ref, tuple) and not isinstance(ref[0], str):
            self._kin[id(ref)] = k  # resolved refs (joints) are long-lived objects
        return k

    # ------------------------------------------------------------- bodies
    def mass_matrix_and_body_forces(self):
        lay = self.s.layout
        n = lay.nv
        M = np.zeros((n, n))
        f = np.zeros(n)
        g = self.s.gravity
        R, q, u = self.c.R, self.c.q, self.u
        for b, (body, (o, nvb, qo, nq)) in enumerate(zip(self.s.bodies, lay.spans)):
            Mb, fb = body.equations(R[b], u[o + 3:o + 6], q[qo:qo + nq], u[o + 6:o + nvb], g)
            M[o:o + nvb, o:o + nvb] = Mb
            f[o:o + nvb] = fb
        self.f = f
        return M, f

    # ------------------------------------------------------------- forces
    def _add(self, body: int, vec: np.ndarray) -> None:
        if body >= 0:
            o = self.s.layout.off[body]
            self.f[o:o + len(vec)] += vec

    def add_point_force(self, k: FrameKin, F: np.ndarray) -> None:
        """Force ``F`` [N, world] acting at the origin of frame ``k``."""
        if k.body >= 0:
            self._add(k.body, k.Jp.T @ F)
            if self.node_loads is not None and k.fd.Phi1 is not None:
                self.node_loads.append((k.body, k.fd, np.array(F, dtype=float)))

    def add_torque(self, k: FrameKin, T: np.ndarray) -> None:
        """Torque ``T`` [N m, world] acting on frame ``k``."""
        if k.body >= 0:
            self._add(k.body, k.omega()[0].T @ T)

    def joint_coordinate(self, name: str):
        """``(x, x')`` of the first coordinate of joint ``name``."""
        item = self._coord.get(name)
        if item is None:
            j = self.s.joint(name)
            prog = self.s.program
            if self.s.compiled and prog.has_coordinate(name):
                val, G, rate, quad = prog.coordinate(j, self.c, self.u)
                item = (val, G, None, rate, quad, True)  # G over the whole velocity vector
            else:
                item = j.coordinate0(self.frame(j.ref1), self.frame(j.ref2),
                                     self.u is not None) + (False,)
            self._coord[name] = item
        return item[0], item[3]

    def add_joint_force(self, name: str, tau: float) -> None:
        """Generalized force ``tau`` [N or N m] on the first coordinate of joint ``name``."""
        self.joint_coordinate(name)
        _, G1, G2, _, _, full = self._coord[name]
        if self.f is None:
            self.f = np.zeros(self.s.layout.nv)
        if full:
            self.f += G1 * tau
            return
        j = self.s.joint(name)
        self._add(j.ref1[0], G1 * tau if G1 is not None else np.zeros(0))
        self._add(j.ref2[0], G2 * tau if G2 is not None else np.zeros(0))

    def _joint_lambda(self, j: Joint) -> np.ndarray:
        """The joint's multipliers (zeros on dropped rows; read only: may be a view)."""
        s = self.s
        i = s.joint_index[j.name]
        r0, r1 = s.row_start[i], s.row_start[i + 1]
        if self.lam is not None and len(self.lam) == s.nrows:  # every row active
            return self.lam[r0:r1]
        full = np.zeros(s.nrows)
        if self.lam is not None:
            full[s.active] = self.lam
        return full[r0:r1]

    def normal_force(self, name: str) -> float:
        """Reaction force [N] of a joint perpendicular to its axis: of its perp rows (a slide),
        or of its point rows (a pin), as its record's ``friction`` says."""
        slide, pos, rows = self.s.normal_rows(name)
        lam = self.lam
        if lam is not None and len(lam) == self.s.nrows:  # multipliers of every row
            pos = rows
        # the rows' multipliers (0 on a dropped row), as _joint_lambda has them
        vals = [0.0 if k < 0 or lam is None else lam[k] for k in pos]
        if slide:
            return float(np.hypot(vals[0], vals[1]))  # the two perp rows of a slide
        j = self.s.joint(name)
        n = self.frame(j.ref1).direction(j.axis, False)[0]
        F = np.array(vals, dtype=float)
        return float(np.linalg.norm(F - (F @ n) * n))

    def apply_forces(self) -> dict:
        if self.f is None:
            self.f = np.zeros(self.s.layout.nv)
        return {fe.name: fe.apply(self) for fe in self.s.forces}

    def switching_values(self) -> np.ndarray:
        """The switching functions of the force elements that have any, concatenated in
        force order (:meth:`flexsim.mbs.forces.ForceElement.switching`); no forces added."""
        parts = [fe.switching(self) for fe in self.s.switching_forces]
        return np.concatenate(parts) if parts else np.zeros(0)

    # ---------------------------------------------------------- constraints
    def constraints(self, full=False, rates=True):
        s = self.s
        with_u = rates and self.u is not None
        if s.compiled:
            phi, B, phit, rhs = s.program.rows(self.t, self.c, self.u, with_u)
            if not with_u:
                rhs = None
            ix = None if full else s.active_rows()
            if ix is None:
                return phi, B, phit, rhs
            return phi.take(ix), B.take(ix, 0), phit.take(ix), None if rhs is None else rhs.take(ix)
        return self.constraints_numpy(full, rates)

    def constraints_numpy(self, full=False, rates=True):
        """The NumPy reference of :meth:`constraints` (joint by joint, per-body blocks)."""
        s = self.s
        lay = s.layout
        nr = s.nrows
        with_u = rates and self.u is not None
        phi = np.zeros(nr)
        B = np.zeros((nr, lay.nv))
        phit = np.zeros(nr)
        rhs = np.zeros(nr) if with_u else None
        for i, j in enumerate(s.joints):
            r0, r1 = s.row_start[i], s.row_start[i + 1]
            k1, k2 = self.frame(j.ref1), self.frame(j.ref2)
            p, J1, J2, quad, pt, ptt = j.constraints(k1, k2, self.t, with_u)
            self._jc[j.name] = (J1, J2)
            phi[r0:r1] = p
            if J1 is not None:
                o = lay.off[k1.body]
                B[r0:r1, o:o + J1.shape[1]] += J1
            if J2 is not None:
                o = lay.off[k2.body]
                B[r0:r1, o:o + J2.shape[1]] += J2
            if pt is not None:
                phit[r0:r1] = pt
            if with_u:
                rhs[r0:r1] = -quad - (ptt if ptt is not None else 0.0)
        if full:
            return phi, B, phit, rhs
        a = s.active
        return phi[a], B[a], phit[a], None if rhs is None else rhs[a]

    def joint_coordinates(self, j: Joint):
        return j.coordinates(self.frame(j.ref1), self.frame(j.ref2), self.u is not None)

    def reaction(self, j: Joint) -> np.ndarray:
        """Force [N] and moment [N m] on body 2 at frame 2 from the joint, in frame-1 axes."""
        if j.name not in self._jc:
            k1, k2 = self.frame(j.ref1), self.frame(j.ref2)
            _, J1, J2, _, _, _ = j.constraints(k1, k2, self.t, False)
            self._jc[j.name] = (J1, J2)
        J1, J2 = self._jc[j.name]
        lam = self._joint_lambda(j)
        k1, k2 = self.frame(j.ref1), self.frame(j.ref2)
        if J2 is not None:
            k, J, sign = k2, J2, 1.0
        else:
            k, J, sign = k1, J1, -1.0
        F = -(J[:, :3].T @ lam)
        Mb = -(J[:, 3:6].T @ lam) - cross(k.s, k.R.T @ F)
        Rf1 = k1.rotation()
        return sign * np.concatenate([Rf1.T @ F, Rf1.T @ (k.R @ Mb)])
