"""Output signals read as inputs by force elements, evaluated at the state being evaluated.

A signal (:class:`flexsim.model.spec.SignalSpec`, the names of ``[outputs].signals``) is a
fixed linear combination of one results dataset. :class:`InputReader` computes that dataset's
entries from an :class:`~flexsim.mbs.evaluation.Evaluation` instead of from a record, so a
force element sees the signal of the very state the integrator is iterating on (every
Newton iterate, every Runge-Kutta stage, every finite-difference perturbation of the
Jacobian). Readable: body position / velocity / angular velocity (world axes), modal
coordinates and rates, SID-node displacements, joint coordinates and rates, joint
reactions (from the current multipliers), and the values of other force elements
(``forces.NAME.value``: the element's law evaluated at the same state, its generalized
forces kept out of the system's; the loader refuses an element that reads itself or a
cycle of elements reading each other).
"""

from __future__ import annotations

import numpy as np

#: dataset kinds readable as inputs (the third part of the results path)
READABLE = {"bodies": ("position", "velocity", "angular_velocity", "q", "qd"),
            "joints": ("position", "velocity", "reaction"), "forces": ("value",)}
#: the rate of a readable position-like dataset (for a PID's derivative on the measurement)
RATE_OF = {"position": "velocity", "q": "qd"}


def rate_signal(signal):
    """The SignalSpec of the time derivative of ``signal`` (same weights on the rate
    dataset), or None when the derivative is not a signal (velocities, reactions)."""
    from dataclasses import replace

    kind, name, qty = signal.source.split("/")
    rate = RATE_OF.get(qty)
    if rate is None:
        return None
    return replace(signal, text=signal.text + "'", source=f"{kind}/{name}/{rate}",
                   label=signal.label + " rate")


class InputReader:
    """Evaluates signals at the state of an evaluation.

    Parameters
    ----------
    signals
        SignalSpecs, in the order the element reads them.
    """

    def __init__(self, signals):
        self.signals = tuple(signals)
        self.texts = tuple(s.text for s in self.signals)
        self._plan = None

    @property
    def joints(self) -> tuple[str, ...]:
        """Joints whose coordinates are read (their angle continuity is tracked every step)."""
        return tuple(s.source.split("/")[1] for s in self.signals if s.source.startswith("joints/"))

    @property
    def uses_lambda(self) -> bool:
        """Whether the multipliers are read: a joint reaction, or the value of a force
        element that reads them (friction; known once resolved)."""
        return any(s.source.endswith("/reaction") for s in self.signals) or any(
            kind == "f" and getattr(ref, "uses_lambda", False) for kind, ref, _, _ in (self._plan or ()))

    def resolve(self, system) -> None:
        """Index bookkeeping against a finalized layout (called from the element's resolve)."""
        plan = []
        for s in self.signals:
            kind, name, qty = s.source.split("/")
            w = np.asarray(s.weights, dtype=float).ravel()
            if kind == "bodies":
                plan.append(("b", system.body_index[name], qty, w))
            elif kind == "forces":
                element = next(f for f in system.forces if f.name == name)
                plan.append(("f", element, qty, w))
            else:
                j = system.joint(name)
                first = qty in ("position", "velocity") and j.ndof == 1 and w.size == 1
                plan.append(("j1" if first else "j", j, qty, w))
        self._plan = plan

    def values(self, ev) -> np.ndarray:
        """The signals at the state of ``ev`` (1-D, in declaration order)."""
        out = np.empty(len(self._plan))
        lay = ev.s.layout
        for i, (kind, ref, qty, w) in enumerate(self._plan):
            if kind == "j1":
                x, xd = ev.joint_coordinate(ref.name)
                out[i] = (x if qty == "position" else xd) * w[0]
                continue
            if kind == "f":
                out[i] = float(np.ravel(element_value(ev, ref)) @ w)
                continue
            out[i] = float(np.ravel(_dataset(ev, lay, kind, ref, qty)) @ w)
        return out


def element_value(ev, element) -> np.ndarray:
    """The value array of force element ``element`` at the state of ``ev``, with its
    generalized forces (and node loads) added to a scratch copy, not to ``ev``: the
    element still acts once, through the system's own evaluation of it."""
    import copy

    scratch = copy.copy(ev)  # shares the state and its kinematic caches
    scratch.f = None
    scratch.node_loads = None
    return element.apply(scratch)


def _dataset(ev, lay, kind, ref, qty):
    """The entries of one results dataset at the state of ``ev``."""
    if kind == "b":
        b = ref
        o, qo, body = lay.off[b], lay.qoff[b], ev.s.bodies[b]
        if qty == "position":
            return ev.c.x[b]
        if qty == "q":
            return ev.c.q[qo:qo + body.nq]
        if qty == "velocity":
            return ev.u[o:o + 3]
        if qty == "angular_velocity":
            return ev.c.R[b] @ ev.u[o + 3:o + 6]
        return ev.u[o + 6:o + body.nv]  # qd
    if qty == "reaction":
        return ev.reaction(ref)
    vals, _, _, rates = ev.joint_coordinates(ref)
    return vals if qty == "position" else rates
