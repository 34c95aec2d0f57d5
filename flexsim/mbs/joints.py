"""Joints: algebraic constraints between two body frames, their coordinates and drives.

Every joint acts between frame 1 (on body 1) and frame 2 (on body 2); either body may be
the world. At zero joint coordinates frame 2 coincides with frame 1 (the joint axis is
given in frame-1 axes and means the same axis in frame-2 axes). What a type is made of
(its primitives, coordinates, axes, drive, parameters) is its record in
:mod:`flexsim.joint_types`; this module evaluates the primitives, each with its exact
Jacobian and velocity-product term:

- point:   p2 - p1 = 0                         (3 rows, world axes)
- dot:     a1 . b2 = 0                          (a1 fixed in frame 1, b2 fixed in frame 2)
- perp:    (p2 - p1) . u1 = 0                   (u1 fixed in frame 1)
- screw:   s - pitch * theta = 0                (s the slide along n, theta the angle about n;
                                                 the residual modulo 2 pi |pitch|)

A driven joint adds the row ``coordinate - drive(t) = 0`` (rheonomic).
"""

from __future__ import annotations

import numpy as np

from flexsim.errors import FlexsimError
from flexsim.joint_types import JOINT_TYPES, JointType, types_where

from .rotation import logm_so3, perpendicular_pair

_EX, _EY, _EZ = np.eye(3)
_FRAME_AXES = {"ex": _EX, "ey": _EY, "ez": _EZ}


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class Joint:
    """A joint between ``frame1`` of ``body1`` and ``frame2`` of ``body2``.

    Parameters
    ----------
    name
        Joint name.
    type
        A key of :data:`flexsim.joint_types.JOINT_TYPES`.
    body1, frame1, body2, frame2
        Body names (``"world"`` allowed) and frame names.
    axis
        Axis in frame-1 axes (the types whose record asks for one; universal: first axis;
        planar: the plane normal).
    axis2
        Universal joint: second axis in frame-2 axes (perpendicular to ``axis``).
    position, velocity
        Initial coordinates [rad or m] and rates; None = not prescribed. Honored at
        t0 as far as the closed loops allow (first joints first).
    drive
        Prescribed first coordinate: an object with ``value(t)``, ``derivative(t)``,
        ``second_derivative(t)`` (a :class:`flexsim.functions.TimeFunction`).
    parameters
        The type's scalar parameters by name (screw: ``pitch`` [m/rad]).
    """

    def __init__(self, name: str, type: str, body1: str, frame1: str, body2: str, frame2: str,
                 axis=None, axis2=None, position=None, velocity=None, drive=None,
                 parameters=None):
        if type not in JOINT_TYPES:
            raise FlexsimError(f"joint {name!r}: unknown type {type!r}; expected one of {sorted(JOINT_TYPES)}")
        kind: JointType = JOINT_TYPES[type]
        self.name = str(name)
        self.type = type
        self.kind = kind
        self.body1, self.frame1, self.body2, self.frame2 = body1, frame1, body2, frame2
        self.coord_names = kind.coordinate_names
        self.ndof = kind.ndof
        if kind.axis:
            if axis is None:
                raise FlexsimError(f"joint {name!r}: a {type} joint needs an axis")
            axis = np.asarray(axis, dtype=float).reshape(3)
            if np.linalg.norm(axis) < 1e-12:
                raise FlexsimError(f"joint {name!r}: axis must not be zero")
            self.axis = axis / np.linalg.norm(axis)
            self.u1, self.u2 = perpendicular_pair(self.axis)
            self.p1, self.p2 = _plane_pair(self.axis)
        else:
            self.axis = None
        if kind.axis2:
            if axis2 is None:
                raise FlexsimError(f"joint {name!r}: a {type} joint needs axis2")
            a2 = np.asarray(axis2, dtype=float).reshape(3)
            a2 = a2 / np.linalg.norm(a2)
            if abs(a2 @ self.axis) > 1e-9:
                raise FlexsimError(f"joint {name!r}: axis2 must be perpendicular to axis")
            self.axis2 = a2
            self.c1p = np.cross(self.axis, a2)
            self.d2p = np.cross(a2, self.axis)
        given = dict(parameters or {})
        for par in kind.parameters:
            value = given.pop(par.name, None)
            if value is None or not np.isfinite(float(value)) or float(value) == 0.0:
                raise FlexsimError(f"joint {name!r}: a {type} joint needs a finite nonzero "
                                   f"{par.name} [{par.unit}], got {value!r}")
            setattr(self, par.name, float(value))
        if given:
            raise FlexsimError(f"joint {name!r}: a {type} joint has no parameter "
                               f"{', '.join(sorted(given))}")
        if drive is not None and not kind.drivable:
            drivable = types_where(lambda t: t.drivable)
            raise FlexsimError(f"joint {name!r}: only {', '.join(drivable[:-1])} and {drivable[-1]} "
                               "joints can be driven")
        self.drive = drive
        self.ncons = kind.rows + (1 if drive is not None else 0)
        self.position = None if position is None or len(np.atleast_1d(position)) == 0 else \
            np.asarray(position, dtype=float).reshape(self.ndof)
        self.velocity = None if velocity is None or len(np.atleast_1d(velocity)) == 0 else \
            np.asarray(velocity, dtype=float).reshape(self.ndof)
        self.angle_dofs = kind.angles
        self.ref = np.zeros(self.ndof)  # unwrapped angles at the last accepted step
        self.last0 = None
        # resolved by the System
        self.ref1 = self.ref2 = None

    def vector(self, name: str) -> np.ndarray:
        """The joint vector a record names (:mod:`flexsim.joint_types`), in its frame's axes."""
        return _FRAME_AXES[name] if name in _FRAME_AXES else getattr(self, name)

    # ---------------------------------------------------------------- rows
    def constraints(self, k1, k2, t: float, with_u: bool):
        """Rows of the joint: ``(phi, J1, J2, quad, phit, phitt)``.

        J1, J2 are (rows, nv_body) blocks (None for the world); quad is the
        velocity-product part of phi'' (None without u); phit, phitt the explicit
        time derivatives (rheonomic drive), or None.
        """
        parts = []
        for prim in self.kind.primitives:
            if prim.kind == "point":
                parts.append(_point(k1, k2, with_u))
            elif prim.kind == "dot":
                a, b = (self.vector(v) for v in prim.vectors)
                parts.append(_dot(k1.direction(a, with_u), k2.direction(b, with_u), with_u))
            elif prim.kind == "perp":
                parts.append(_perp(k1, k2, k1.direction(self.vector(prim.vectors[0]), with_u), with_u))
            else:
                parts.append(self._screw(k1, k2, with_u))
        phit = phitt = None
        if self.drive is not None:
            val, G1, G2, rate, quad = self.coordinate0(k1, k2, with_u)
            d = float(self.drive.value(t))
            r = val - d
            if self.kind.first_unit == "rad":
                r = _wrap(r)
            parts.append((np.array([r]), None if G1 is None else G1[None, :],
                          None if G2 is None else G2[None, :], None if quad is None else np.array([quad])))
            phit = np.zeros(self.ncons)
            phitt = np.zeros(self.ncons)
            phit[-1] = -float(self.drive.derivative(t))
            phitt[-1] = -float(self.drive.second_derivative(t))
        phi = np.concatenate([p[0] for p in parts])
        J1 = None if k1.body < 0 else np.concatenate([p[1] for p in parts])
        J2 = None if k2.body < 0 else np.concatenate([p[2] for p in parts])
        quad = np.concatenate([p[3] for p in parts]) if with_u else None
        return phi, J1, J2, quad, phit, phitt

    def _screw(self, k1, k2, with_u):
        """The screw row ``s - pitch * theta`` (modulo ``2 pi |pitch|``)."""
        s, Gs1, Gs2, _, qs = self._slide(k1, k2, with_u, self.axis)
        a, Ga1, Ga2, _, qa = self._angle(k1, k2, with_u)
        p = self.pitch
        half = np.pi * abs(p)
        phi = np.array([(s - p * a + half) % (2.0 * half) - half])
        J1 = None if Gs1 is None else (Gs1 - p * Ga1)[None, :]
        J2 = None if Gs2 is None else (Gs2 - p * Ga2)[None, :]
        quad = np.array([qs - p * qa]) if with_u else None
        return phi, J1, J2, quad

    # --------------------------------------------------------- coordinates
    def coordinate0(self, k1, k2, with_u: bool):
        """First coordinate (the drivable one): ``(value, G1, G2, rate, quad)``."""
        first = self.kind.coordinates[0]
        if first.measure == "angle":
            out = self._angle(k1, k2, with_u)
            self.last0 = out[0]  # the integrators' last evaluation, for angle continuity
            return out
        return self._slide(k1, k2, with_u, self.vector(first.along))

    def coordinates(self, k1, k2, with_u: bool):
        """All coordinates: ``(values (ndof,), G1 (ndof, nv1) | None, G2 | None, rates | None)``.

        ``G`` is the Jacobian of the coordinates with respect to the body velocities
        (exact for angles and slides; the relative angular velocity projected on the
        axes for universal and spherical joints).
        """
        coords = self.kind.coordinates
        if not coords:
            e = np.zeros(0)
            return e, None if k1.body < 0 else np.zeros((0, k1.nvb)), \
                None if k2.body < 0 else np.zeros((0, k2.nvb)), e if with_u else None
        if coords[0].measure == "rotation":
            return self._spherical(k1, k2, with_u)
        if coords[0].measure == "universal":
            items = self._universal(k1, k2, with_u)
        else:
            items = [self.coordinate0(k1, k2, with_u)] + [
                self._angle(k1, k2, with_u, k) if c.measure == "angle"
                else self._slide(k1, k2, with_u, self.vector(c.along))
                for k, c in enumerate(coords) if k > 0]
        vals = np.array([it[0] for it in items])
        G1 = None if k1.body < 0 else np.vstack([it[1] for it in items])
        G2 = None if k2.body < 0 else np.vstack([it[2] for it in items])
        rates = np.array([it[3] for it in items]) if with_u else None
        return vals, G1, G2, rates

    def _unwrap(self, dof: int, raw: float) -> float:
        ref = self.ref[dof]
        return ref + _wrap(raw - ref)

    def _angle(self, k1, k2, with_u, dof=0):
        n, _, nd, _ = k1.direction(self.axis, with_u)
        u1 = k1.direction(self.u1, False)[0]
        u2 = k1.direction(self.u2, False)[0]
        b = k2.direction(self.u1, False)[0]
        val = self._unwrap(dof, float(np.arctan2(b @ u2, b @ u1)))
        Jw1, om1, wq1 = k1.omega()
        Jw2, om2, wq2 = k2.omega()
        G1 = None if Jw1 is None else -(n @ Jw1)
        G2 = None if Jw2 is None else n @ Jw2
        rate = quad = None
        if with_u:
            rel = om2 - om1
            rate = float(n @ rel)
            quad = float(nd @ rel + n @ (wq2 - wq1))
        return val, G1, G2, rate, quad

    def _slide(self, k1, k2, with_u, along):
        n, Jn, nd, nq = k1.direction(along, with_u)
        d = k2.p - k1.p
        val = float(n @ d)
        G1 = None if k1.body < 0 else -(n @ k1.Jp) + d @ Jn
        G2 = None if k2.body < 0 else n @ k2.Jp
        rate = quad = None
        if with_u:
            dd = k2.pd - k1.pd
            rate = float(n @ dd + d @ nd)
            quad = float(n @ (k2.pq - k1.pq) + 2.0 * nd @ dd + d @ nq)
        return val, G1, G2, rate, quad

    def _rel_omega(self, k1, k2, with_u):
        Jw1, om1, _ = k1.omega()
        Jw2, om2, _ = k2.omega()
        return Jw1, Jw2, (om2 - om1) if with_u else None

    def _universal(self, k1, k2, with_u):
        a1 = k1.direction(self.axis, False)[0]
        c1 = k1.direction(self.axis2, False)[0]
        c1p = k1.direction(self.c1p, False)[0]
        a2 = k2.direction(self.axis2, False)[0]
        d2 = k2.direction(self.axis, False)[0]
        d2p = k2.direction(self.d2p, False)[0]
        th1 = self._unwrap(0, float(np.arctan2(a2 @ c1p, a2 @ c1)))
        th2 = self._unwrap(1, float(np.arctan2(-(a1 @ d2p), a1 @ d2)))
        Jw1, Jw2, rel = self._rel_omega(k1, k2, with_u)
        out = []
        for val, e in ((th1, a1), (th2, a2)):
            out.append((val, None if Jw1 is None else -(e @ Jw1), None if Jw2 is None else e @ Jw2,
                        float(e @ rel) if with_u else None))
        return out

    def _spherical(self, k1, k2, with_u):
        R1 = k1.rotation()
        val = logm_so3(R1.T @ k2.rotation())
        Jw1, Jw2, rel = self._rel_omega(k1, k2, with_u)
        G1 = None if Jw1 is None else -(R1.T @ Jw1)
        G2 = None if Jw2 is None else R1.T @ Jw2
        return val, G1, G2, (R1.T @ rel) if with_u else None

    def accept(self, values: np.ndarray) -> None:
        """Remember unwrapped angles of an accepted step (for continuity across +-pi)."""
        for k in self.angle_dofs:
            self.ref[k] = values[k]


def _plane_pair(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plane axes of a planar joint with unit normal ``n``: the frame axis most
    perpendicular to n, projected on the plane and normalized, and ``n x`` that one
    (x and y for n = z)."""
    e = np.eye(3)[int(np.argmin(np.abs(n)))]
    p1 = e - (e @ n) * n
    p1 = p1 / np.linalg.norm(p1)
    return p1, np.cross(n, p1)


# ------------------------------------------------------------------- primitives
def _point(k1, k2, with_u):
    phi = k2.p - k1.p
    J1 = None if k1.body < 0 else -k1.Jp
    J2 = None if k2.body < 0 else k2.Jp
    quad = (k2.pq - k1.pq) if with_u else None
    return phi, J1, J2, quad


def _dot(A, B, with_u):
    a, Ja, ad, aq = A
    b, Jb, bd, bq = B
    phi = np.array([a @ b])
    J1 = None if Ja is None else (b @ Ja)[None, :]
    J2 = None if Jb is None else (a @ Jb)[None, :]
    quad = np.array([aq @ b + 2.0 * (ad @ bd) + a @ bq]) if with_u else None
    return phi, J1, J2, quad


def _perp(k1, k2, U, with_u):
    u, Ju, ud, uq = U
    d = k2.p - k1.p
    phi = np.array([d @ u])
    J1 = None if k1.body < 0 else (d @ Ju - u @ k1.Jp)[None, :]
    J2 = None if k2.body < 0 else (u @ k2.Jp)[None, :]
    quad = None
    if with_u:
        quad = np.array([(k2.pq - k1.pq) @ u + 2.0 * ((k2.pd - k1.pd) @ ud) + d @ uq])
    return phi, J1, J2, quad
