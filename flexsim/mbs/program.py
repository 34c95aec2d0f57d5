"""The constraint program: every joint as a list of primitives for the compiled kernel.

Built once per :class:`flexsim.mbs.system.System` (at ``finalize``); see
:mod:`flexsim.mbs.joint_kernels` for the data layout. The primitive list of each joint type
is its record's (:mod:`flexsim.joint_types`), as in :meth:`flexsim.mbs.joints.Joint.constraints`
(same rows, same order).
"""

from __future__ import annotations

import numpy as np

from . import joint_kernels as jk

#: the compiled kernel's kind of each primitive of :mod:`flexsim.joint_types`
_KINDS = {"point": jk.POINT, "dot": jk.DOT, "perp": jk.PERP, "screw": jk.SCREW}


def _coordinate_primitive(j) -> tuple[int, tuple]:
    """Kernel kind and vectors of joint ``j``'s first coordinate (an angle about the axis
    with its perpendicular pair, or a slide along its vector)."""
    first = j.kind.coordinates[0]
    if first.measure == "angle":
        return jk.ANGLE, (j.axis, j.u1, j.u2)
    return jk.SLIDE, (j.vector(first.along), j.u1, j.u2)


class ConstraintProgram:
    """Packed frames and primitives of a system's joints (and drive bookkeeping).

    Parameters
    ----------
    system
        A finalized-in-progress :class:`~flexsim.mbs.system.System` (layout and joint
        references resolved, ``row_start`` set).
    """

    def __init__(self, system):
        self.system = system
        lay = system.layout
        self.nv = lay.nv
        self.nrows = system.nrows
        self._frame_ix: dict = {}
        FI, FS, FM = [], [], [np.zeros(1)]
        self._fm_len = 1

        def frame(ref):
            b, fd = ref
            key = (b, id(fd))
            if key in self._frame_ix:
                return self._frame_ix[key]
            nq = fd.nq if b >= 0 else 0
            offs = [-1, -1, -1]
            if b >= 0 and nq:
                blocks = [fd.Phi0, fd.Psi, fd.Phi1]
                for k, arr in enumerate(blocks):
                    if arr is None:
                        continue
                    offs[k] = self._fm_len
                    flat = np.ascontiguousarray(arr, dtype=float).ravel()
                    FM.append(flat)
                    self._fm_len += flat.size
            FI.append([b, nq, lay.qoff[b] if b >= 0 else 0, lay.off[b] if b >= 0 else 0,
                       int(b >= 0 and fd.rot_elastic)] + offs)
            FS.append(np.concatenate([fd.s0, np.asarray(fd.A0, dtype=float).ravel()]))
            self._frame_ix[key] = len(FI) - 1
            return len(FI) - 1

        PI, PV = [], []
        self.drive_prims: list = []  # (primitive index, joint)
        z = np.zeros(3)

        def prim(kind, row, f1, f2, *vecs):
            vs = list(vecs) + [z] * (3 - len(vecs))
            PI.append([kind, row, f1, f2])
            PV.append(np.concatenate(vs))
            return row + (3 if kind == jk.POINT else 1)

        screws = []  # (primitive index, pitch)
        for i, j in enumerate(system.joints):
            r = int(system.row_start[i])
            f1, f2 = frame(j.ref1), frame(j.ref2)
            for p in j.kind.primitives:
                if p.kind == "screw":
                    screws.append((len(PI), j.pitch))
                    r = prim(jk.SCREW, r, f1, f2, j.axis, j.u1, j.u2)
                else:
                    r = prim(_KINDS[p.kind], r, f1, f2, *(j.vector(v) for v in p.vectors))
            if j.drive is not None:
                self.drive_prims.append((len(PI), j))
                kind, vecs = _coordinate_primitive(j)
                r = prim(kind, r, f1, f2, *vecs)
            if r != system.row_start[i + 1]:  # pragma: no cover - a programming error
                raise RuntimeError(f"joint {j.name!r}: primitive rows do not match")
        self.FI = np.array(FI, dtype=np.int64).reshape(-1, 8)
        self.FS = np.array(FS, dtype=float).reshape(-1, 12)
        self.FM = np.concatenate(FM)
        self.PI = np.array(PI, dtype=np.int64).reshape(-1, 4)
        self.PV = np.array(PV, dtype=float).reshape(-1, 9)
        self.PD = np.zeros((len(PI), 3))
        #: whether the screw kernel is needed (compiled only for a model with a screw)
        self.has_screw = bool(screws)
        for k, pitch in screws:
            self.PD[k, 0] = pitch  # a screw row's constant: its pitch [m/rad]
        self._coord: dict = {}
        for j in system.joints:
            if j.kind.first_exact:
                kind, vecs = _coordinate_primitive(j)
                self._coord[j.name] = (kind, frame(j.ref1), frame(j.ref2), np.concatenate(vecs))
        names = list(self._coord)
        self._cnames = names
        self._citems = None
        self.CI = np.array([self._coord[n][:3] for n in names], dtype=np.int64).reshape(-1, 3)
        self.CV = np.array([self._coord[n][3] for n in names], dtype=float).reshape(-1, 9)
        self.JI = np.array([[system.row_start[i], system.row_start[i + 1], frame(j.ref1),
                             frame(j.ref2)] for i, j in enumerate(system.joints)],
                           dtype=np.int64).reshape(-1, 4)
        # frames added by the coordinates and reactions: repack
        self.FI = np.array(FI, dtype=np.int64).reshape(-1, 8)
        self.FS = np.array(FS, dtype=float).reshape(-1, 12)
        self.FM = np.concatenate(FM)
        self._empty = np.zeros(0)
        self._t_drive = None

    def _drives(self, t: float) -> None:
        if self._t_drive == t:
            return
        for k, j in self.drive_prims:
            d = j.drive
            self.PD[k, 0] = float(d.value(t))
            self.PD[k, 1] = float(d.derivative(t))
            self.PD[k, 2] = float(d.second_derivative(t))
        self._t_drive = t

    def rows(self, t: float, c, u, with_u: bool):
        """``(phi, B, phit, rhs)`` of all rows (full, not only the active ones)."""
        if self.drive_prims:
            self._drives(t)
        uu = u if (with_u and u is not None) else self._empty
        phi, B, phit, rhs, raw = jk.constraint_rows(
            self.PI, self.PV, self.PD, self.nrows, self.FI, self.FS, self.FM,
            c.x, c.R, c.q, uu, self.nv, bool(with_u and u is not None))
        if self.has_screw:
            jk.screw_rows(self.PI, self.PV, self.PD, self.FI, self.FS, self.FM, c.x, c.R, c.q,
                          uu, bool(with_u and u is not None), phi, B, rhs)
        for k, j in self.drive_prims:
            j.last0 = j._unwrap(0, float(raw[k])) if j.kind.first_unit == "rad" else float(raw[k])
        return phi, B, phit, rhs

    def reactions(self, c, B_full, lam_full) -> np.ndarray:
        """(nj, 6) reactions [N, N m] of all joints (see :func:`joint_kernels.reactions`)."""
        return jk.reactions(self.JI, B_full, lam_full, self.FI, self.FS, self.FM, c.x, c.R, c.q,
                            self._empty)

    def all_coordinates(self, c, u) -> dict:
        """``{joint name: (value, rate)}`` of every joint's first coordinate that is an angle or
        a slide (:attr:`flexsim.joint_types.JointType.first_exact`); one compiled call, angles
        unwrapped against the joints' references."""
        if not self._cnames:
            return {}
        raw, rates = jk.joint_coordinates(self.CI, self.CV, self.FI, self.FS, self.FM, c.x, c.R,
                                          c.q, u, self.nv)
        items = self._citems
        if items is None:  # (name, joint, is an angle) per coordinate, once
            joints, index = self.system.joints, self.system.joint_index
            items = self._citems = [(name, joints[index[name]], bool(self.CI[k, 0] == jk.ANGLE))
                                    for k, name in enumerate(self._cnames)]
        out = {}
        for (name, j, angle), val, rate in zip(items, raw.tolist(), rates.tolist()):
            if angle:
                val = j._unwrap(0, val)
                j.last0 = val
            out[name] = (val, rate)
        return out

    def has_coordinate(self, name: str) -> bool:
        return name in self._coord

    def coordinate(self, joint, c, u):
        """``(value, G (nv,), rate | None, quad | None)`` of the joint's first coordinate."""
        kind, f1, f2, V = self._coord[joint.name]
        with_u = u is not None
        raw, G, rate, quad = jk.joint_coordinate(kind, f1, f2, V, self.FI, self.FS, self.FM,
                                                 c.x, c.R, c.q, u if with_u else self._empty,
                                                 self.nv, with_u)
        val = joint._unwrap(0, raw) if kind == jk.ANGLE else raw
        if kind == jk.ANGLE:
            joint.last0 = val  # as Joint.coordinate0: the last evaluation, for angle continuity
        return val, G, (rate if with_u else None), (quad if with_u else None)
