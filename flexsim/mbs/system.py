"""The multibody system: bodies, joints, force elements, and the assembled equations.

Equations (index-3 DAE in body coordinates; see ``docs/theory-simulator.md``)::

    M(c) u' = f(t, c, u, lam) - B(c)^T lam
    Phi(t, c) = 0

``c`` is a :class:`~flexsim.mbs.kinematics.Config`, ``u`` the flat velocity vector,
``B = dPhi/dc`` in the tangent space (the same coordinates as ``u``), so that the
velocity constraint is ``B u + Phi_t = 0`` and the acceleration constraint
``B u' = -(quad + Phi_tt)``. Redundant constraint rows (a planar loop built from
spatial joints) are found once at assembly and left out (``active`` rows).

The evaluation at one state lives in :mod:`flexsim.mbs.evaluation`; its
:class:`~flexsim.mbs.evaluation.Evaluation` is also importable from here.
"""

from __future__ import annotations

import numpy as np

from flexsim.errors import FlexsimError

from .bodies import Body, rigid_frame
from .evaluation import Evaluation
from .forces import ForceElement
from .joints import Joint
from .kinematics import Config
from .rotation import orthonormalize

WORLD = "world"


class Layout:
    """Index bookkeeping of the velocity vector (per body ``[v, w, q']``)."""

    def __init__(self, bodies: list[Body]):
        self.nb = len(bodies)
        self.nvb = np.array([b.nv for b in bodies], dtype=int)
        self.off = np.concatenate([[0], np.cumsum(self.nvb)])[:-1].astype(int)
        self.nv = int(self.nvb.sum())
        self.nqb = np.array([b.nq for b in bodies], dtype=int)
        self.qoff = np.concatenate([[0], np.cumsum(self.nqb)])[:-1].astype(int)
        self.nq = int(self.nqb.sum())
        self.ix_x = np.concatenate([o + np.arange(3) for o in self.off]) if self.nb else np.zeros(0, int)
        self.ix_th = np.concatenate([o + 3 + np.arange(3) for o in self.off]) if self.nb else np.zeros(0, int)
        self.ix_q = np.concatenate([o + 6 + np.arange(n) for o, n in zip(self.off, self.nqb)]) \
            if self.nb else np.zeros(0, int)
        self.ix_q = self.ix_q.astype(int)
        #: per body ``(velocity offset, nv, modal offset, nq)`` as Python ints (the per-body
        #: loops of every evaluation slice with them)
        self.spans = tuple((int(o), int(nv), int(qo), int(nq))
                           for o, nv, qo, nq in zip(self.off, self.nvb, self.qoff, self.nqb))


class System:
    """A multibody system assembled programmatically.

    Parameters
    ----------
    gravity
        Gravitational acceleration [m/s^2] in world axes.

    Examples
    --------
    >>> s = System(gravity=[0, -9.81, 0])
    >>> s.add_body(RigidBody("bar", 1.0, [1e-3, 1e-3, 1e-3], com=[0.5, 0, 0]))  # doctest: +SKIP
    >>> s.add_joint(Joint("j", "revolute", "world", "origin", "bar", "origin", axis=[0, 0, 1]))
    """

    def __init__(self, gravity=(0.0, 0.0, 0.0)):
        self.gravity = np.asarray(gravity, dtype=float).reshape(3)
        self.bodies: list[Body] = []
        self.body_index: dict[str, int] = {}
        self.world = Body(WORLD, 1.0, 0)
        self.joints: list[Joint] = []
        self.joint_index: dict[str, int] = {}
        self.forces: list = []
        self.signals: tuple = ()
        self.last_drift = (0.0, 0.0)
        #: bodies whose elastic tangent stiffness :meth:`record` also forms (stability monitor),
        #: kept with its time in ``last_tangent`` (accelerations not included)
        self.monitor_bodies: tuple = ()
        self.last_tangent: tuple = (None, {})
        #: evaluate the joints with the compiled kernel (False: the NumPy reference)
        self.compiled = True
        self._final = False

    # ------------------------------------------------------------- building
    def add_body(self, body: Body) -> Body:
        if body.name in self.body_index or body.name == WORLD:
            raise FlexsimError(f"body name {body.name!r} is used twice (or is 'world')")
        self.body_index[body.name] = len(self.bodies)
        self.bodies.append(body)
        self._final = False
        return body

    def add_world_frame(self, name: str, position=(0.0, 0.0, 0.0), rotation=None) -> None:
        """A named frame fixed in the world ("origin" exists)."""
        if name in self.world.frames:
            raise FlexsimError(f"world frame {name!r} exists already")
        self.world.frames[name] = rigid_frame(name, 0, position, rotation)

    def add_joint(self, joint: Joint) -> Joint:
        if joint.name in self.joint_index:
            raise FlexsimError(f"joint name {joint.name!r} is used twice")
        self.joint_index[joint.name] = len(self.joints)
        self.joints.append(joint)
        self._final = False
        return joint

    def add_force(self, force) -> object:
        if any(f.name == force.name for f in self.forces):
            raise FlexsimError(f"force name {force.name!r} is used twice")
        self.forces.append(force)
        self._final = False
        return force

    def body(self, name: str) -> Body:
        try:
            return self.bodies[self.body_index[name]]
        except KeyError:
            raise FlexsimError(f"no body {name!r}; bodies are {sorted(self.body_index)}") from None

    def joint(self, name: str) -> Joint:
        try:
            return self.joints[self.joint_index[name]]
        except KeyError:
            raise FlexsimError(f"no joint {name!r}; joints are {sorted(self.joint_index)}") from None

    def resolve_frame(self, body: str, frame: str):
        """``(body index or -1, FrameDef)`` of a frame reference."""
        if body == WORLD:
            return -1, self.world.frame(frame)
        b = self.body_index.get(body)
        if b is None:
            raise FlexsimError(f"no body {body!r}; bodies are {sorted(self.body_index)}")
        return b, self.bodies[b].frame(frame)

    def finalize(self) -> None:
        """Fix the layout and resolve every reference (called automatically)."""
        if self._final:
            return
        if not self.bodies:
            raise FlexsimError("the system has no bodies")
        from flexsim.compile_notice import install

        install()  # one line on the terminal if the kernels below are compiled (cold cache)
        self.layout = Layout(self.bodies)
        self._frames: dict = {}
        self._world_kin: dict = {}
        for j in self.joints:
            j.ref1 = self._ref(j.body1, j.frame1)
            j.ref2 = self._ref(j.body2, j.frame2)
            if j.ref1[0] == j.ref2[0]:
                raise FlexsimError(f"joint {j.name!r} connects {j.body1!r} with itself")
        for f in self.forces:
            for ref in getattr(f, "refs", ()) + ((f.ref,) if hasattr(f, "ref") else ()):
                self._ref(*ref)
            if hasattr(f, "joint"):
                self.joint(f.joint)
            f.resolve(self)
        rows = np.concatenate([[0], np.cumsum([j.ncons for j in self.joints])]).astype(int)
        self.row_start = rows
        self.nrows = int(rows[-1])
        self.active = np.ones(self.nrows, dtype=bool)
        self.uses_lambda = any(f.uses_lambda for f in self.forces)
        #: force elements with switching functions (nonsmooth laws; event location)
        self.switching_forces = tuple(
            f for f in self.forces
            if getattr(type(f), "switching", ForceElement.switching) is not ForceElement.switching)
        hot = {getattr(f, "joint", None) for f in self.forces}
        hot |= {j for f in self.forces for j in getattr(f, "input_joints", ())}  # signals read
        from flexsim.control.states import ElementStates

        #: internal states of force elements (controllers), see flexsim.control.states
        self.element_states = ElementStates(self.forces)
        self._accepting = tuple(f for f in self.forces if getattr(f, "wants_accept", False))
        self._angle_joints = [j for j in self.joints if j.angle_dofs]
        self._angle_joints_hot = [j for j in self._angle_joints
                                  if j.drive is not None or j.name in hot]
        from .program import ConstraintProgram

        self.program = ConstraintProgram(self)
        self._active_ix = None
        self._final = True

    def _ref(self, body, frame):
        key = (body, frame)
        if key not in self._frames:
            self._frames[key] = self.resolve_frame(body, frame)
        return self._frames[key]

    @property
    def nv(self) -> int:
        self.finalize()
        return self.layout.nv

    @property
    def nc(self) -> int:
        """Number of active (independent) constraint rows."""
        self.finalize()
        return int(self.active.sum())

    # -------------------------------------------------------------- states
    def initial_config(self) -> Config:
        self.finalize()
        x = np.array([b.position for b in self.bodies], dtype=float)
        R = np.array([orthonormalize(b.rotation) for b in self.bodies], dtype=float)
        q = np.concatenate([b.q0 for b in self.bodies]) if self.layout.nq else np.zeros(0)
        return Config(x, R, q)

    def initial_velocity(self) -> np.ndarray:
        self.finalize()
        u = np.zeros(self.layout.nv)
        for b, body in enumerate(self.bodies):
            o = self.layout.off[b]
            u[o + 6:o + body.nv] = body.qd0
        return u

    def warm_up(self, dense_output: bool = False) -> None:
        """Call the compiled kernels a run needs once at the initial guess, so that numba's
        one-time compilation or cache load (~0.2 s per process) happens here, before a timed
        run. The dense-output kernel only with ``dense_output`` (the integrators' option of
        that name): a run without it never calls it, and an empty cache would compile it for
        nothing (~1 CPU-s). On an empty cache the constraint kernel is compiled by a helper
        process meanwhile (:mod:`flexsim.mbs.precompile`)."""
        self.finalize()
        c = self.initial_config()
        u = np.zeros(self.layout.nv)
        lam = np.zeros(self.nrows)
        helper = None
        if self.joints:
            from .precompile import Helper

            helper = Helper.start()
        try:
            if helper is not None:
                from .precompile import compile_side

                compile_side("position")  # the helper process starts from the other side
            ev = self.evaluate(0.0, c, u, lam[:self.nc])
            ev.mass_matrix_and_body_forces()
            c.retract(u, self.layout)
            if dense_output:
                from .kernels import hermite

                hermite(u, u, u, u, u, 1.0, 0.5, self.layout.off, self.layout.nb)
            if self.joints:
                # the kernels that need no constraint rows first: the helper compiles those
                self.program.reactions(c, np.zeros((self.nrows, self.layout.nv)), lam)
                self.program.all_coordinates(c, u)
                for j in self.joints:
                    if self.program.has_coordinate(j.name):
                        self.program.coordinate(j, c, u)
                        self.program.coordinate(j, c, None)
                        break
        finally:
            if helper is not None:
                helper.wait()
        if self.joints:
            self.program.rows(0.0, c, u, True)
            self.program.rows(0.0, c, u, False)
            for j in self.joints:
                j.last0 = None

    def evaluate(self, t: float, c: Config, u: np.ndarray | None = None,
                 lam: np.ndarray | None = None) -> Evaluation:
        self.finalize()
        return Evaluation(self, t, c, u, lam)

    # ----------------------------------------------------------- equations
    def mass_force(self, t, c, u, lam=None):
        """``(M, f, forces)``: mass matrix (nv, nv), right side without constraint forces, and
        the force elements' output values by name."""
        ev = self.evaluate(t, c, u, lam)
        return ev.mass_matrix_and_body_forces() + (ev.apply_forces(),)

    def dynamics(self, t, c, u, lam):
        """``(M, f, phi, B, phit)`` from one evaluation (the Newton residual of the integrators)."""
        ev = self.evaluate(t, c, u, lam)
        M, f = ev.mass_matrix_and_body_forces()
        if self.forces:
            ev.apply_forces()
        phi, B, phit, _ = ev.constraints(rates=False)
        return M, f, phi, B, phit

    def constraints(self, t, c, u=None, full=False):
        """``(phi, B, phit, rhs)``: positions (nc,), Jacobian (nc, nv), explicit time derivative
        (nc,) and, with ``u``, the acceleration right side ``-(quad + Phi_tt)``."""
        return self.evaluate(t, c, u).constraints(full=full)

    def switching(self, t, c, u=None) -> np.ndarray:
        """Switching functions of all force elements at ``(t, c, u)`` (empty if none): a sign
        change between two states marks a switch of a nonsmooth force law (contact onset or
        release of a stop) in between. Frame kinematics and joint coordinates only; without
        ``u`` the joint rates are taken as zero (a damped stop's functions use them)."""
        self.finalize()
        if not self.switching_forces:
            return np.zeros(0)
        return self.evaluate(t, c, u).switching_values()

    def accept(self, t, c, u, every_step: bool = True) -> None:
        """Tell the joints an accepted state (angle continuity across +-pi).

        Integrators call this after every step with ``every_step=True``; only joints whose
        angle enters the equations (a drive or a joint force element) need it that often,
        the others are updated at the output samples (``every_step=False``).
        """
        self.finalize()
        if self._accepting:
            ev = self.evaluate(t, c, u)
            for f in self._accepting:
                f.accepted(ev)
        joints = self._angle_joints_hot if every_step else self._angle_joints
        if not joints:
            return
        if every_step and all(j.last0 is not None for j in joints):
            # The drive row / joint force of the last Newton iterate evaluated the angle,
            # within the Newton tolerance of the accepted one: enough for continuity.
            for j in joints:
                j.ref[0] = j.last0
            return
        ev = self.evaluate(t, c, None)
        for j in joints:
            j.accept(j.coordinates(ev.frame(j.ref1), ev.frame(j.ref2), False)[0])

    def active_rows(self) -> np.ndarray | None:
        """Indices of the active rows, or None when every row is active (kept per set of
        active rows: ``take`` with them copies 3-4x faster than the boolean mask)."""
        key = self.active.tobytes()
        item = self.__dict__.get("_active_rows")
        if item is None or item[0] != key:
            ix = None if self.active.all() else np.flatnonzero(self.active)
            item = self._active_rows = (key, ix)
        return item[1]

    def normal_rows(self, name: str) -> tuple[bool, tuple[int, ...], tuple[int, ...]]:
        """``(slide, positions, rows)`` of the rows that carry a joint's normal force
        (:meth:`Evaluation.normal_force`): the two perp rows of a slide, else the three point
        rows, as indices into the active multipliers (-1: a dropped row) and into all rows.
        Kept per joint and set of active rows (friction reads it at every evaluation)."""
        key = (name, self.active.tobytes())
        cache = self.__dict__.setdefault("_normal_rows", {})
        item = cache.get(key)
        if item is None:
            j = self.joint(name)
            i = self.joint_index[name]
            starts = np.cumsum([0] + [p.rows for p in j.kind.primitives])
            if j.kind.friction == "slide":
                rows = [starts[k] for k, p in enumerate(j.kind.primitives) if p.kind == "perp"]
            else:
                point = next(starts[k] for k, p in enumerate(j.kind.primitives) if p.kind == "point")
                rows = [point, point + 1, point + 2]
            at = np.cumsum(self.active) - 1  # row -> its index among the active rows
            r0 = int(self.row_start[i])
            item = (j.kind.friction == "slide",
                    tuple(int(at[r0 + r]) if self.active[r0 + r] else -1 for r in rows),
                    tuple(int(r0 + r) for r in rows))
            cache[key] = item
        return item

    def drift(self, t, c, u) -> tuple[float, float]:
        """``(max |Phi|, max |B u + Phi_t|)`` at a state."""
        phi, B, phit, _ = self.constraints(t, c)
        return _drift(phi, B, phit, u)

    def select_independent_rows(self, t, c, tol: float = 1e-8) -> list[str]:
        """Find redundant constraint rows at ``c`` and deactivate them.

        Rows are taken in joint order and kept while they add rank (so a planar loop
        keeps the constraints of the first joints). Returns descriptions of the dropped rows.
        """
        self.finalize()
        self.active[:] = True
        _, B, _, _ = self.constraints(t, c, full=True)
        basis: list[np.ndarray] = []
        dropped = []
        scale = max(1.0, float(np.abs(B).max(initial=0.0)))
        for i in range(self.nrows):
            r = B[i].copy()
            for e in basis:
                r -= (e @ r) * e
            for e in basis:  # second pass: Gram-Schmidt needs it for accuracy
                r -= (e @ r) * e
            nr = float(np.linalg.norm(r))
            if nr > tol * scale:
                basis.append(r / nr)
            else:
                self.active[i] = False
                j = int(np.searchsorted(self.row_start, i, side="right") - 1)
                dropped.append(f"{self.joints[j].name}[{i - self.row_start[j]}]")
        return dropped

    def record(self, t, c, u, lam) -> dict:
        """Output record at one sample, keyed by results paths (contracts section 4)."""
        ev = self.evaluate(t, c, u, lam)
        if self.monitor_bodies:
            ev.node_loads = []
        reac = None
        if self.joints and self.compiled:
            phi, B, phit, _ = ev.constraints(full=True, rates=False)
            ix = self.active_rows()
            if ix is None:  # the usual case: no row dropped, no copies by fancy indexing
                self.last_drift = _drift(phi, B, phit, u)
                lam_full = np.zeros(self.nrows) if lam is None else np.ascontiguousarray(lam, dtype=float)
            else:
                self.last_drift = _drift(phi.take(ix), B.take(ix, 0), phit.take(ix), u)
                lam_full = np.zeros(self.nrows)
                if lam is not None:
                    lam_full[ix] = lam
            reac = self.program.reactions(c, B, lam_full)
        elif self.joints:
            # fills the joint Jacobians the reactions need; gives the drift for free
            phi, B, phit, _ = ev.constraints(rates=False)
            self.last_drift = _drift(phi, B, phit, u)
        else:
            self.last_drift = (0.0, 0.0)
        keys = self._record_keys()
        out = {}
        # one copy of each state array; the record's entries are views of these copies
        xs, Rs, qs, us = c.x.copy(), c.R.copy(), c.q.copy(), np.array(u, dtype=float)
        for b, (kp, kr, kv, kw, kq, kqd, o, qo, nq, nv) in enumerate(keys["bodies"]):
            out[kp] = xs[b]
            out[kr] = Rs[b]
            out[kv] = us[o:o + 3]
            out[kw] = c.R[b] @ u[o + 3:o + 6]
            # (0,) for a body without modes: a node-displacement signal on it is then 0
            out[kq] = qs[qo:qo + nq]
            out[kqd] = us[o + 6:o + nv]
        coords = self.program.all_coordinates(c, u) if (self.compiled and self.joints) else {}
        for i, j in enumerate(self.joints):
            if j.ndof == 1 and j.name in coords:
                val, rate = coords[j.name]
                vals, rates = np.array([val]), np.array([rate])
            else:
                vals, _, _, rates = ev.joint_coordinates(j)
                vals = np.array(vals, dtype=float)
                rates = np.array(rates, dtype=float)
            if j.angle_dofs:
                j.accept(vals)  # angle continuity for joints not tracked every step
            kp, kv, kr = keys["joints"][i]
            out[kp] = vals
            out[kv] = rates
            out[kr] = reac[i] if reac is not None else ev.reaction(j)
        for name, val in ev.apply_forces().items():
            out[keys["forces"][name]] = np.asarray(val, dtype=float)
        if self.monitor_bodies:
            if reac is None and self.joints:
                reac = [out[k[2]] for k in keys["joints"]]
            self.last_tangent = (t, self.elastic_tangent_stiffness(
                t, c, u, lam, self.monitor_bodies, None, ev, reac))
        for key, src, wts, w0 in keys["signals"]:
            if w0 is None:
                out[key] = float(out[src].ravel() @ wts)
            else:  # one entry: the same product and the same 0.0 + (sign of zero) as the dot
                out[key] = 0.0 + float(out[src].flat[0]) * w0
        return out

    def elastic_tangent_stiffness(self, t, c, u, lam, bodies, accel=None, ev=None,
                                  reactions=None) -> dict:
        """Symmetric elastic tangent stiffness (nq, nq) [N/m per modal unit] of flexible bodies.

        ``Ke`` plus the geometric stiffness of the current loads: point forces at frames
        with ``phi.m1`` (force elements and joint reactions), ``-sum_i f_i Phi1[i]`` with
        ``f`` in body axes (paper eq. 12); centrifugal ``sum_j w6_j Oe.m1[:, j, :]`` (softening
        and stiffening); accelerations ``sum_i (a - g)_i Ct.m1[:, i, :]`` (body axes).
        Coriolis and Cr terms are left out.

        Parameters
        ----------
        t, c, u, lam
            The state (time [s], configuration, velocities, active multipliers).
        bodies
            Body indices to evaluate.
        accel
            Optional ``{body index: origin acceleration (3,) [m/s^2], world}``; bodies not
            in it are taken as unaccelerated (gravity alone).
        ev, reactions
            An evaluation at this state whose forces were applied with ``node_loads`` set to a
            list, and the (nj, 6) joint reactions (:meth:`Evaluation.reaction` layout), to
            reuse those of an output record; None computes them.

        Returns
        -------
        dict
            Body index -> symmetric (nq, nq) matrix.
        """
        lay = self.layout
        if ev is None or ev.node_loads is None:
            ev = self.evaluate(t, c, u, lam)
            ev.f = np.zeros(lay.nv)
            ev.node_loads = []
            if self.forces:
                ev.apply_forces()
            reactions = None
        loads = list(ev.node_loads)
        wanted = set(bodies)
        for i, j in enumerate(self.joints):
            k1, k2 = j.ref1, j.ref2
            h1 = k1[0] in wanted and k1[1].Phi1 is not None
            h2 = k2[0] in wanted and k2[1].Phi1 is not None
            if h1 or h2:
                r = ev.reaction(j) if reactions is None else reactions[i]
                F2 = ev.frame(k1).rotation() @ r[:3]  # on body 2 at frame 2, world axes
                if h2:
                    loads.append((k2[0], k2[1], F2))
                if h1:
                    loads.append((k1[0], k1[1], -F2))
        forces: dict = {b: [] for b in bodies}
        for b, fd, F in loads:
            if b in forces:
                forces[b].append((fd.Phi1, c.R[b].T @ F))
        out = {}
        for b in bodies:
            o = lay.off[b]
            acc = np.zeros(3) if accel is None or b not in accel else accel[b]
            out[b] = self.bodies[b].elastic_tangent_stiffness(
                u[o + 3:o + 6], c.R[b].T @ (acc - self.gravity), forces[b])
        return out

    def _record_keys(self) -> dict:
        """Results paths of the record, built once (string formatting is a visible cost at
        a thousand samples)."""
        keys = getattr(self, "_keys", None)
        if keys is None or keys[0] is not self.signals or keys[2] is not self.layout:
            lay = self.layout
            d = {"bodies": [tuple(f"bodies/{b.name}/{k}" for k in
                                  ("position", "rotation", "velocity", "angular_velocity", "q", "qd"))
                            + (int(lay.off[i]), int(lay.qoff[i]), b.nq, b.nv)
                            for i, b in enumerate(self.bodies)],
                 "joints": [tuple(f"joints/{j.name}/{k}" for k in ("position", "velocity", "reaction"))
                            for j in self.joints],
                 "forces": {f.name: f"forces/{f.name}/value" for f in self.forces},
                 "signals": [(f"signals/{s.text}", s.source, w, float(w[0]) if w.size == 1 else None)
                             for s in self.signals
                             for w in [np.asarray(s.weights, dtype=float).ravel()]]}
            keys = (self.signals, d, lay)
            self._keys = keys
        return keys[1]


def _drift(phi, B, phit, u) -> tuple[float, float]:
    if not phi.size:
        return 0.0, 0.0
    return float(np.abs(phi).max()), float(np.abs(B @ u + phit).max())
