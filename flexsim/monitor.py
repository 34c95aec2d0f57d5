"""Stability monitor of the run loop: every flexible body is watched for an elastic runaway.

At output samples :class:`StabilityMonitor` checks each flexible body (``nq > 0``) for

* **a runaway deflection**: the largest elastic displacement of a SID node,
  ``max_k |phi_k q|``, beyond ``RUNAWAY_DEFLECTION`` times the body's size (the diagonal of
  the box around its nodes and origin). A floating-frame body is a small-deflection model;
  a deflection as large as the body itself is no longer a result of that model. The run
  stops with a :class:`flexsim.errors.SimulationError`.
* **a loss of positive effective stiffness**: the smallest generalized eigenvalue of
  ``(K_t, Me)`` (``K_t`` the elastic tangent stiffness under the current loads, see
  :meth:`flexsim.mbs.System.elastic_tangent_stiffness`) becomes <= 0.

  - A body *without* second-order terms (``second_order = false``, or a SID without
    geometric-stiffness terms) keeps the centrifugal softening of its modes but not the
    stiffening, so this can only be the spin passing a bending frequency: a model artifact.
    If the linearized elastic motion ``Me q'' + (De + G(w)) q' + K_t q = 0`` (``G`` the
    gyroscopic Ge term) then has a growing root, the deflection grows exponentially from this
    time on: the run stops here, with a message naming the body, the spin and the cause.
    A root that the gyroscopic coupling keeps on the imaginary axis (a shaft above its
    critical speed) gives a note instead.
  - A body *with* second-order terms has passed a bifurcation (buckling, divergence): a
    physical event beyond which its linearization is not valid. The run goes on with a note
    (logged as a WARNING, kept in ``RunStats.notes``); the deflection check stops it if the
    deflection then runs away.

The run stops at the first output sample at which a criterion holds (the output step is
the time resolution); the samples before it and that sample are recorded, so the results
file keeps the run up to the runaway (status ``failed``, the message).
"""

from __future__ import annotations

import logging

import numpy as np

from flexsim.errors import SimulationError

log = logging.getLogger(__name__)

#: Output samples the stability monitor may skip between checks of a body far from a
#: bifurcation (its cost is then spread over this many samples).
MONITOR_MAX_SKIP = 9

#: A run stops when an elastic node displacement exceeds this multiple of the body's size.
RUNAWAY_DEFLECTION = 1.0

#: Marker of a runaway stop in the run's message (the studies' classifier reads it).
RUNAWAY = "elastic runaway"


def has_second_order_terms(body) -> bool:
    """Whether ``body`` carries geometric stiffening (second-order terms) in the simulation."""
    return bool(body.nq and getattr(body, "second_order", False)
                and (body.Ct1 is not None or body.Oe1 is not None
                     or any(f.Phi1 is not None for f in body.frames.values())))


def body_size(body) -> float:
    """Size [m] of a body: diagonal of the box around its frames' origins (nodes) and its
    reference origin; for a body whose frames all sit at one point, twice the radius of
    gyration about that point, ``2 sqrt(trace(J0) / (2 m))``."""
    pts = np.array([np.zeros(3)] + [f.s0 for f in body.frames.values()], dtype=float)
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    if size > 0.0:
        return size
    return 2.0 * float(np.sqrt(max(np.trace(body.J0), 0.0) / (2.0 * body.mass)))


def growth_rate(Me, De, G, K) -> float:
    """Largest real part [1/s] of the roots s of ``det(Me s^2 + (De + G) s + K) = 0``."""
    n = Me.shape[0]
    Mi = np.linalg.inv(Me)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ (De + G)]])
    return float(np.max(np.linalg.eigvals(A).real))


def likely_cause(body) -> str:
    """The likely cause of a first-order body's runaway, for the message."""
    if not getattr(body, "second_order", False):
        return ("second-order terms are off for this body (second_order = false) while it spins: "
                "the model keeps the centrifugal softening of the modes but not the centrifugal "
                "stiffening; set second_order = true")
    return ("the body's SID has no second-order (geometric stiffness) terms while it spins: "
            "it keeps the centrifugal softening but not the stiffening; reduce it with "
            "`fembs reduce --geometric-stiffness` (or use a beam body)")


class StabilityMonitor:
    """Watches every flexible body for an elastic runaway (module docstring).

    At output samples (every sample near a bifurcation, every few samples far from one,
    see :meth:`_schedule`), the smallest generalized eigenvalue of ``(K_t, Me)`` (an angular
    frequency squared [1/s^2]) is computed per body, and at every sample its largest node
    deflection. :meth:`check` raises :class:`SimulationError` on a runaway; notes are logged
    as WARNINGs and kept in :attr:`notes`.
    """

    def __init__(self, system):
        self.system = system
        self.bodies = [b for b, body in enumerate(system.bodies) if body.nq]
        self._inv_chol = {}
        for b in list(self.bodies):
            Me = self.system.bodies[b].Me
            try:
                self._inv_chol[b] = np.linalg.inv(np.linalg.cholesky(0.5 * (Me + Me.T)))
            except np.linalg.LinAlgError:
                log.warning("body %r: Me is not positive definite; no stability monitor",
                            system.bodies[b].name)
                self.bodies.remove(b)
        self._second = {b: has_second_order_terms(system.bodies[b]) for b in self.bodies}
        self._ct1 = {b: system.bodies[b].Ct1.reshape(system.bodies[b].nq, 3, -1)
                     for b in self.bodies if system.bodies[b].Ct1 is not None}
        #: per body: stacked node mode shapes (3 n_nodes, nq) [m], size [m], node names
        self._nodes = {}
        for b in self.bodies:
            body = system.bodies[b]
            frames = [f for f in body.frames.values() if np.any(f.Phi0)]
            if frames:
                self._nodes[b] = (np.vstack([f.Phi0 for f in frames]), body_size(body),
                                  [f.name for f in frames])
        self._last_v: tuple | None = None
        self.notes: list[str] = []
        self._done: set[int] = set()
        #: last smallest eigenvalue [1/s^2] per body index
        self.lowest: dict[int, float] = {}
        self._first: dict[int, float] = {}
        #: samples left to skip, and samples since the last check, per body index
        self._skip: dict[int, int] = {b: 0 for b in self.bodies}
        self._since: dict[int, int] = {b: 0 for b in self.bodies}
        system.monitor_bodies = tuple(self.bodies)

    def _accelerations(self, t, u) -> dict:
        """Origin accelerations [m/s^2, world] of the bodies with Ct.m1, as the backward
        difference of the sampled velocities (zero at the first sample): an O(output step)
        estimate, good enough for a sign test and free (an index-1 solve per sample would
        double the cost of the output records)."""
        if not self._ct1:
            return {}
        off = self.system.layout.off
        v = {b: np.array(u[off[b]:off[b] + 3]) for b in self._ct1}
        last, self._last_v = self._last_v, (t, v)
        if last is None or t <= last[0]:
            return {b: np.zeros(3) for b in v}
        return {b: (v[b] - last[1][b]) / (t - last[0]) for b in v}

    def check(self, t, c, u, lam) -> None:
        """Test the bodies at one output sample (after :meth:`System.record` at this state,
        whose tangent stiffness is reused, or standalone).

        Raises
        ------
        SimulationError
            On an elastic runaway of a body (message: body, what happened, likely cause).
        """
        self._check_deflection(t, c, u)
        todo = []
        for b in self.bodies:
            if b in self._done:
                continue
            self._since[b] += 1
            if self._skip[b] > 0:
                self._skip[b] -= 1
            else:
                todo.append(b)
        accel = self._accelerations(t, u)
        if not todo:
            self._plan()
            return
        t_rec, tangents = self.system.last_tangent
        if t_rec != t or any(b not in tangents for b in todo):
            tangents = self.system.elastic_tangent_stiffness(t, c, u, lam, todo)
        R = c.R
        for b in todo:
            K = tangents[b]
            if b in self._ct1:
                da = np.tensordot(self._ct1[b], R[b].T @ accel[b], axes=([1], [0]))
                K = K + 0.5 * (da + da.T)
            Li = self._inv_chol[b]
            low = float(np.linalg.eigvalsh(Li @ K @ Li.T)[0])
            self._schedule(b, low)
            self.lowest[b] = low
            if low <= 0.0:
                self._done.add(b)
                self._lost_stiffness(t, u, b, K, low)
        self._plan()

    def _check_deflection(self, t, c, u) -> None:
        lay = self.system.layout
        for b, (P, size, names) in self._nodes.items():
            q = c.q[lay.qoff[b]:lay.qoff[b] + lay.nqb[b]]
            v = P @ q
            # the usual case, cheaply: the largest squared node displacement under the limit
            # squared (the norms below only for the rare runaway and its message)
            if float(np.dot(v, v)) <= (RUNAWAY_DEFLECTION * size) ** 2:
                continue
            d = np.linalg.norm(v.reshape(-1, 3), axis=1)
            k = int(np.argmax(d))
            if d[k] <= RUNAWAY_DEFLECTION * size:
                continue
            body = self.system.bodies[b]
            earlier = [n for n in self.notes if n.startswith(f"body {body.name}:")]
            o = lay.off[b]
            spin = float(np.linalg.norm(u[o + 3:o + 6]))
            if earlier:
                cause = f"the loads passed a bifurcation earlier ({earlier[0]})"
            elif not self._second[b] and spin >= 0.5 * self._w1(b):
                cause = likely_cause(body)
            else:
                cause = ("loads far beyond the small-deflection range of the model (check their "
                         "size and units, the material and the boundary conditions)")
            raise SimulationError(
                f"body {body.name}: {RUNAWAY}: elastic deflection {d[k]:.3g} m at node "
                f"{names[k]} exceeds {RUNAWAY_DEFLECTION:g} x the body's size {size:.3g} m; "
                f"likely cause: {cause}", t)

    def _w1(self, b: int) -> float:
        """Lowest elastic angular frequency [rad/s] of body ``b`` at rest, sqrt(min eig(Ke, Me))."""
        Li = self._inv_chol[b]
        Ke = self.system.bodies[b].Ke
        return float(np.sqrt(max(np.linalg.eigvalsh(Li @ Ke @ Li.T)[0], 0.0)))

    def _lost_stiffness(self, t, u, b, K, low) -> None:
        """Body ``b``'s tangent stiffness lost positive definiteness at ``t``: note or stop."""
        body = self.system.bodies[b]
        if self._second[b]:
            note = (f"body {body.name}: the elastic stiffness lost positive "
                    f"definiteness at t = {t:.6g} s (load beyond the bifurcation/buckling "
                    "load); the linearized second-order model is not valid beyond this time")
            log.warning(note)
            self.notes.append(note)
            return
        o = self.system.layout.off[b]
        w = np.asarray(u[o + 3:o + 6], dtype=float)
        nq = body.nq
        G = np.tensordot(body.Gef.reshape(nq, 3, nq), w, axes=([1], [0]))
        rate = growth_rate(body.Me, body.De, G, K)
        w1 = self._w1(b)
        what = (f"the effective elastic stiffness lost positive definiteness (lowest eigenvalue "
                f"{low:.3g} 1/s^2) at a spin of {np.linalg.norm(w):.6g} rad/s, above the first "
                f"elastic frequency {w1:.6g} rad/s")
        if rate > 1e-9 * max(w1, 1.0):
            raise SimulationError(
                f"body {body.name}: {RUNAWAY}: {what}; from here the deflection grows exponentially "
                f"(rate {rate:.3g} 1/s); likely cause: {likely_cause(body)}", t)
        note = (f"body {body.name}: at t = {t:.6g} s {what}; the gyroscopic coupling keeps the "
                "motion bounded (no growing root)")
        log.warning(note)
        self.notes.append(note)

    def _schedule(self, b: int, low: float) -> None:
        """Samples to skip before body ``b`` is checked again.

        A body far from a bifurcation (smallest eigenvalue above a quarter of its first value)
        is checked less often, as long as the eigenvalue's present rate of fall could not take
        it to that quarter within twice the skip; near it every sample is checked, so the note
        keeps the output-step resolution where it matters.
        """
        first = self._first.setdefault(b, low)
        prev, since = self.lowest.get(b), max(self._since[b], 1)
        self._since[b] = 0
        margin = low - 0.25 * first
        if first <= 0.0 or margin <= 0.0:
            self._skip[b] = 0
            return
        fall = 0.0 if prev is None else max(prev - low, 0.0) / since  # per sample
        reach = np.inf if fall == 0.0 else margin / fall
        self._skip[b] = int(min(MONITOR_MAX_SKIP, max(reach / 2.0 - 1.0, 0.0))) if prev is not None else 0

    def _plan(self) -> None:
        """Tell the system which bodies the next output record computes the tangent of."""
        self.system.monitor_bodies = tuple(b for b in self.bodies
                                           if b not in self._done and self._skip[b] == 0)
