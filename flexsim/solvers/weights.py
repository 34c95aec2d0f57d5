"""Error weights per coordinate, shared by every adaptive integrator.

An adaptive method measures a local error ``e`` (or a Newton correction) in the weighted
RMS norm ``sqrt(mean((e_i / w_i)^2))`` with the weight of each coordinate

    w_i = rtol |y_i| + atol_i

as SUNDIALS and scipy do; a norm of 1 is "at the tolerance". ``atol_i`` has the unit and
the scale of its coordinate (:func:`error_weights` builds them once per run):

* body translations [m]: ``rtol L`` with the model's length scale ``L``
  (:func:`length_scale`: the largest distance of a body origin or frame from the world
  origin, at least the largest body size);
* body rotations [rad]: ``rtol x 1 rad`` (the rotation has no "size" on the group; its
  relative part is taken at 1 rad);
* modal coordinates of each flexible body: ``rtol q_ref,k`` with ``q_ref,k`` the largest
  static response of mode k to the body's own weight (1 g along each body axis) or to
  the angular acceleration ``g / L_b`` about each axis (``L_b`` the body size):
  ``Ke q = Ct^T g`` or ``Cr^T alpha`` (:func:`modal_scales`). The deflection a mode
  takes in a mechanism is an inertia load times its compliance, so this scale follows
  the mode's stiffness and mass (a 0.15 kg rod and a 200 kg casting get scales orders
  of magnitude apart, as their deflections are), whatever the mode normalization. A
  floor keeps the atol above round-off: at least the coordinate that moves a point of
  the body by ``1e-15 L`` (:data:`ROUNDOFF_FLOOR`);
* velocities (index-1 forms): the position atol times a rate, ``1 / (1 s)`` for rigid
  coordinates and the mode's circular frequency ``omega_k`` for modal ones (an
  oscillation of amplitude A has the speed ``omega A``).

The formulation has absolute body coordinates only: there are no joint coordinates to
weigh (joint positions follow from the body coordinates). Multipliers are not
error-controlled by the index-3 gen-alpha (they are algebraic unknowns of each step); the
index-1 forms do not integrate them either. An integrator that integrates them (an index-2
/ GGL DAE solver) should give them no weight (SUNDIALS IDA: ``suppressalg``).

The model file's ``[simulation] atol`` (a number for every coordinate, or a table with the
classes ``translation`` [m], ``rotation`` [rad], ``modal`` (a number, or a table of body
name -> number)) replaces the automatic values of the classes it names.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from flexsim.errors import FlexsimError

#: Coordinate classes that ``atol`` may name.
ATOL_CLASSES = ("translation", "rotation", "modal")
#: Standard gravity [m/s^2] of the modal scale (independent of the model's gravity).
G0 = 9.80665
#: Time scale [s] of the rigid-coordinate velocity weights (index-1 forms).
VELOCITY_TIME_SCALE = 1.0
#: Smallest modal atol: the coordinate that moves a point of the body by this fraction
#: of the model's length scale (positions of size L carry a round-off of 2.2e-16 L; 1e-14
#: capped the benchmark rod's accuracy at rtol 4e-9, 1e-15 runs clean to rtol 1e-10).
ROUNDOFF_FLOOR = 1e-15


@dataclass(frozen=True, eq=False)
class ErrorWeights:
    """Per-coordinate error weights of one run.

    Attributes
    ----------
    rtol
        Relative tolerance [-].
    atol_position
        Absolute tolerance per position coordinate, shape (nv,), in the velocity layout's
        order (per body: translation [m] x3, rotation [rad] x3, modal coordinates).
    atol_velocity
        Absolute tolerance per velocity coordinate, shape (nv,) ([m/s], [rad/s], [1/s]).
    length_scale
        The model's length scale L [m].
    classes
        Class label per coordinate (``"translation"``, ``"rotation"``, ``"modal:BODY"``).
    """

    rtol: float
    atol_position: np.ndarray
    atol_velocity: np.ndarray
    length_scale: float
    classes: tuple[str, ...]
    q_reach: np.ndarray = None
    q_groups: tuple[tuple[int, int], ...] = ()

    def modal_size(self, q: np.ndarray) -> np.ndarray:
        """Per modal coordinate (shape of ``q``): the deformation of its body, ``D_b =
        max_j |q_j| r_j`` (``r_j`` [m] the displacement per unit coordinate, the reach of
        :func:`modal_scales`), over ``r_k``: the coordinate that moves a point by the body's
        present deflection."""
        if self.q_reach is None or not self.q_groups:
            return np.abs(q).astype(float)
        # every modal coordinate is in one group, the groups in order (one per flexible body):
        # one reduction for all bodies (a loop over the bodies cost 4x as much, 3 calls a step)
        starts, lengths = self._group_index
        d = np.maximum.reduceat(np.abs(q) * self.q_reach, starts)
        return np.repeat(d, lengths) / self.q_reach

    @functools.cached_property
    def _group_index(self) -> tuple[np.ndarray, np.ndarray]:
        starts = np.array([a for a, _ in self.q_groups], dtype=np.intp)
        lengths = np.array([b - a for a, b in self.q_groups], dtype=np.intp)
        if starts[0] != 0 or int(lengths.sum()) != len(self.q_reach) or (lengths <= 0).any():
            raise FlexsimError("error weights: the modal groups must tile the modal coordinates")
        return starts, lengths

    def position(self, c, layout, peak=None) -> np.ndarray:
        """Weights ``rtol |y| + atol`` of the position coordinates at configuration ``c``
        (rotations: ``|y|`` = 1 rad), shape (nv,). A modal coordinate's ``|y|`` is its
        body's deflection (:meth:`modal_size`), or its running peak ``peak`` (same shape
        as ``c.q``) when that is larger: the error of a body's displacement field is
        measured against the size of that field, not against each mode's own share."""
        w = self.atol_position + self.rtol * self._rot_unit
        w[layout.ix_x] += self.rtol * np.abs(c.x).ravel()
        size = self.modal_size(c.q)
        if peak is not None:
            size = np.maximum(size, peak)
        w[layout.ix_q] += self.rtol * size
        return w

    def velocity(self, u: np.ndarray) -> np.ndarray:
        """Weights ``rtol |u| + atol`` of the velocity coordinates, shape (nv,)."""
        return self.atol_velocity + self.rtol * np.abs(u)

    @functools.cached_property
    def _rot_unit(self) -> np.ndarray:
        # once per run (read-only): built from the class labels it cost ~10 us a call, and
        # gen-alpha asks for the position weights at every step and every Newton start
        unit = np.array([1.0 if k == "rotation" else 0.0 for k in self.classes])
        unit.flags.writeable = False
        return unit

    def index1_atol(self, nb: int, layout) -> np.ndarray:
        """atol of the index-1 state ``[x (3 nb), p (4 nb quaternions), q, u]``; the
        quaternion components (|p| = 1, half-angle scale) take the rotation atol."""
        ap = self.atol_position
        rot = ap[layout.ix_th].reshape(nb, 3).min(axis=1) if nb else np.zeros(0)
        quat = np.repeat(0.5 * rot, 4)
        return np.concatenate([ap[layout.ix_x], quat, ap[layout.ix_q], self.atol_velocity])


def weighted_rms(e: np.ndarray, w: np.ndarray) -> float:
    """``sqrt(mean((e / w)^2))`` (0 for an empty vector)."""
    return float(np.sqrt(np.mean((e / w) ** 2))) if e.size else 0.0


def length_scale(system, c=None) -> float:
    """The model's length scale L [m]: the largest distance from the world origin of a
    body origin or a body frame (SID nodes included) at configuration ``c`` (default the
    initial guess), and at least the largest body size; 1 m for a model of points at the
    origin."""
    c = system.initial_config() if c is None else c
    L = 0.0
    for b, body in enumerate(system.bodies):
        x = np.asarray(c.x[b], dtype=float)
        R = np.asarray(c.R[b], dtype=float)
        size = body_size(body)
        L = max(L, size, float(np.linalg.norm(x)))
        for fr in body.frames.values():
            L = max(L, float(np.linalg.norm(x + R @ fr.s0)))
    return L if L > 0.0 else 1.0


def body_size(body) -> float:
    """Largest distance [m] of a frame (SID node) of ``body`` from its origin."""
    return max([float(np.linalg.norm(fr.s0)) for fr in body.frames.values()] + [0.0])


def modal_scales(body, L: float) -> tuple[np.ndarray, np.ndarray]:
    """``(q_ref, floor)`` per modal coordinate of a flexible body (module docstring):
    ``q_ref`` the largest static response to 1 g along a body axis or to ``g / L_b``
    about one; ``floor`` the coordinate that moves the body's farthest-moving point by
    ``ROUNDOFF_FLOOR * L`` (the smallest atol); shapes (nq,)."""
    nq = body.nq
    if nq == 0:
        return np.zeros(0), np.zeros(0)
    Lb = body_size(body) or L
    loads = np.hstack([G0 * np.asarray(body.Ct0, dtype=float).reshape(nq, 3),
                       (G0 / Lb) * np.asarray(body.Cr0, dtype=float).reshape(nq, 3)])
    Ke = np.asarray(body.Ke, dtype=float)
    resp = np.linalg.lstsq(Ke, loads, rcond=1e-12)[0] if np.any(Ke) else np.zeros_like(loads)
    scale = np.abs(resp).max(axis=1)
    reach = modal_reach(body)
    floor = ROUNDOFF_FLOOR * L / reach
    # A mode the weight does not load (or a rigid-body mode, Ke = 0): the coordinate that
    # moves a point by L (only the relative part rtol |q| then controls it in practice).
    scale = np.where(scale > 0.0, scale, L / reach)
    return scale, floor


def modal_reach(body) -> np.ndarray:
    """Displacement [m] per unit modal coordinate, shape (nq,): the largest at a frame (SID
    node), and at least the mass-weighted RMS over the body, ``sqrt(Me_kk / m)`` (nodes may
    sit where a mode does not move, e.g. the pinned ends of a pinned-pinned beam); 1 where
    both are zero."""
    reach = np.sqrt(np.clip(np.diag(np.asarray(body.Me, dtype=float)), 0.0, None) / body.mass)
    for fr in body.frames.values():
        reach = np.maximum(reach, np.linalg.norm(np.asarray(fr.Phi0, dtype=float), axis=0))
    return np.where(reach > 0.0, reach, 1.0)


def modal_frequencies(body) -> np.ndarray:
    """Circular frequency [rad/s] per modal coordinate, ``sqrt(Ke_kk / Me_kk)``, and
    ``1 / VELOCITY_TIME_SCALE`` where that is zero."""
    ke = np.diag(np.asarray(body.Ke, dtype=float))
    me = np.diag(np.asarray(body.Me, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.sqrt(np.where((ke > 0) & (me > 0), ke / me, 0.0))
    return np.where(w > 0.0, w, 1.0 / VELOCITY_TIME_SCALE)


def check_atol(atol, bodies=None, where: str = "atol"):
    """Validated copy of an ``atol`` setting: None, a positive number, or a mapping of
    :data:`ATOL_CLASSES` to positive numbers (``modal``: a number or body name -> number).
    ``bodies``: the flexible body names ``modal`` may name (None: not checked)."""
    def number(v, key):
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0
        if not ok:
            raise FlexsimError(f"{key}: expected a positive number, got {v!r}")
        return float(v)

    if atol is None:
        return None
    if not isinstance(atol, Mapping):
        return number(atol, where)
    out = {}
    for key, v in atol.items():
        if key not in ATOL_CLASSES:
            raise FlexsimError(f"{where}: unknown coordinate class {key!r}; expected "
                               f"{', '.join(ATOL_CLASSES)} (the formulation has no joint "
                               "coordinates: joints are constraints between body coordinates)")
        if key == "modal" and isinstance(v, Mapping):
            per = {}
            for name, x in v.items():
                if bodies is not None and name not in bodies:
                    raise FlexsimError(f"{where}.modal: {name!r} is not a flexible body "
                                       f"(flexible bodies: {', '.join(sorted(bodies)) or 'none'})")
                per[str(name)] = number(x, f"{where}.modal.{name}")
            out[key] = per
        else:
            out[key] = number(v, f"{where}.{key}")
    return out


def error_weights(system, rtol: float, atol=None, c=None) -> ErrorWeights:
    """The error weights of ``system`` for the relative tolerance ``rtol``.

    Parameters
    ----------
    system
        A finalized :class:`flexsim.mbs.System`.
    rtol
        Relative tolerance [-] (``[simulation] tolerance``).
    atol
        None (automatic, module docstring), a number (every coordinate) or a mapping
        (:func:`check_atol`); classes it does not name stay automatic.
    c
        Configuration for the length scale (default the initial guess).
    """
    rtol = float(rtol)
    if not (np.isfinite(rtol) and rtol > 0):
        raise FlexsimError(f"tolerance must be a positive number, got {rtol!r}")
    names = [b.name for b in system.bodies if b.nq]
    atol = check_atol(atol, names)
    lay = system.layout
    L = length_scale(system, c)
    ap = np.empty(lay.nv)
    av = np.empty(lay.nv)
    classes = [""] * lay.nv
    reach = np.ones(int(sum(b.nq for b in system.bodies)))
    groups = []
    given = atol if isinstance(atol, Mapping) else {}
    scalar = atol if isinstance(atol, float) else None
    ax = scalar if scalar is not None else given.get("translation", rtol * L)
    ar = scalar if scalar is not None else given.get("rotation", rtol * 1.0)
    modal = given.get("modal")
    for b, body in enumerate(system.bodies):
        o = int(lay.off[b])
        ap[o:o + 3], av[o:o + 3] = ax, ax / VELOCITY_TIME_SCALE
        ap[o + 3:o + 6], av[o + 3:o + 6] = ar, ar / VELOCITY_TIME_SCALE
        classes[o:o + 3] = ["translation"] * 3
        classes[o + 3:o + 6] = ["rotation"] * 3
        nq = body.nq
        if nq:
            if scalar is not None:
                aq = np.full(nq, scalar)
            elif isinstance(modal, Mapping) and body.name in modal:
                aq = np.full(nq, modal[body.name])
            elif isinstance(modal, float):
                aq = np.full(nq, modal)
            else:
                scale, floor = modal_scales(body, L)
                aq = np.maximum(rtol * scale, floor)
            ap[o + 6:o + 6 + nq] = aq
            qo = int(lay.qoff[b])
            reach[qo:qo + nq] = modal_reach(body)
            groups.append((qo, qo + nq))
            av[o + 6:o + 6 + nq] = aq * modal_frequencies(body)
            classes[o + 6:o + 6 + nq] = [f"modal:{body.name}"] * nq
    return ErrorWeights(rtol, ap, av, L, tuple(classes), reach, tuple(groups))
