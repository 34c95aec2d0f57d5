"""The validated model: frozen dataclasses produced by the model-file loader.

Everything here is already checked and converted to SI units and numpy arrays:
positions are float arrays of shape (3,) [m], rotations are proper orthonormal
3x3 matrices (frame -> parent), axes are unit vectors, mode numbers are
resolved, SID files are loaded and restricted to the selected modes. The
mechanics (``flexsim.build``) consumes these objects and never sees TOML.

Importable with numpy only (the SID and beam types are referenced for typing).

Conventions
-----------
- A *frame* of a body is named ``"origin"`` (the body reference frame), a name
  of the body's ``frames`` table, or, for flexible bodies, a SID node name.
- ``FrameSpec.rotation`` maps frame axes to body (or world) axes:
  ``v_body = rotation @ v_frame``.
- Joint coordinates, in the order of :data:`JOINT_COORDINATES`; units rad for
  angles, m for displacements.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Union

import numpy as np

from flexsim.joint_types import JOINT_TYPES
from flexsim.settings import RunSettings

if TYPE_CHECKING:  # pragma: no cover - typing only
    from fembs_py.sid.model import SID
    from flexsim.functions import TimeFunction

#: What ``flexsim.model`` hands on.
__all__ = [
    "JOINT_COORDINATES", "JOINT_UNITS", "BeamBodySpec", "BodySpec", "BumpStopSpec", "ForceSpec",
    "FrameSpec", "FrictionSpec", "JointSpec", "JointSpringDamperSpec", "LoadSpec", "ModalBodySpec",
    "ModelSpec", "OutputSpec", "RigidBodySpec", "ShapeSpec", "SignalSpec", "SimulationSpec",
    "SpringDamperSpec",
]

#: Joint types and the names of their coordinates (the order of ``position``,
#: ``velocity`` arrays and of the results ``/joints/<name>/position`` columns): a view of
#: the records in :mod:`flexsim.joint_types`, which say everything else about a type.
#: Spherical: rotation vector (axis * angle) of frame2 relative to frame1,
#: resolved in frame1 axes [rad]; its velocity is the relative angular
#: velocity in frame1 axes [rad/s].
JOINT_COORDINATES: Mapping[str, tuple[str, ...]] = {
    name: t.coordinate_names for name, t in JOINT_TYPES.items()}

#: Units of each joint coordinate, same order as :data:`JOINT_COORDINATES`.
JOINT_UNITS: Mapping[str, tuple[str, ...]] = {name: t.units for name, t in JOINT_TYPES.items()}

#: Columns of ``/forces/<name>/value`` per force-element type: the generalized
#: force on the joint coordinate or the spring tension [N or N m], or for loads
#: the applied vector in world axes.
FORCE_VALUE_COLUMNS: Mapping[str, tuple[str, ...]] = {
    "spring_damper": ("force",),
    "joint_spring_damper": ("force",),
    "bump_stop": ("force",),
    "friction": ("force",),
    "joint_force": ("force",),
    "force": ("x", "y", "z"),
    "torque": ("x", "y", "z"),
    "pid": ("force",),
    "python": ("force",),  # on a joint; on a body frame x, y, z (PythonForceSpec.columns)
}


@dataclass(frozen=True, eq=False)
class SimulationSpec(RunSettings):
    """``[simulation]``: how to integrate (the fields of
    :class:`flexsim.settings.RunSettings`, with their defaults there) and the model-wide
    physics and body defaults.

    Parameters
    ----------
    gravity
        Gravitational acceleration [m/s^2] in world axes, shape (3,).
    second_order
        Default of ``second_order`` for every flexible body.
    auto_modes_safety
        Safety factor [-] >= 1 of the band of ``modes = "auto"``: modes up to this
        factor times the highest excitation frequency are kept
        (``flexsim.bands.auto_mode_band``).
    """

    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    second_order: bool = True
    auto_modes_safety: float = 3.0


@dataclass(frozen=True, eq=False)
class FrameSpec:
    """A named frame fixed in a body's reference frame (or in the world).

    Parameters
    ----------
    name
        Frame name.
    position
        Origin [m] in the parent (body reference or world) axes, shape (3,).
    rotation
        Frame -> parent rotation matrix, shape (3, 3).
    """

    name: str
    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True, eq=False)
class ShapeSpec:
    """Animation shape of a rigid body (no influence on the dynamics).

    ``type`` is ``"box"`` (``size`` (3,) [m]), ``"cylinder"`` (``radius``,
    ``length`` [m], ``axis`` unit (3,)), ``"sphere"`` (``radius``) or
    ``"mesh"`` (``mesh``: path of a mesh file); ``center`` [m] in body axes.
    """

    type: str
    center: np.ndarray
    size: np.ndarray | None = None
    radius: float | None = None
    length: float | None = None
    axis: np.ndarray | None = None
    mesh: Path | None = None


@dataclass(frozen=True, eq=False)
class _BodyBase:
    """Fields every body has.

    Parameters
    ----------
    name
        Body name.
    position
        Initial guess [m] of the body frame origin in world axes, shape (3,).
    rotation
        Initial guess of the body -> world rotation, shape (3, 3).
    frames
        User frames by name (``"origin"`` and SID nodes are implicit).
    """

    name: str
    position: np.ndarray
    rotation: np.ndarray
    frames: Mapping[str, FrameSpec]

    def node_names(self) -> tuple[str, ...]:
        """Names of the SID nodes of the body (empty for rigid bodies)."""
        sid = getattr(self, "sid", None)
        return () if sid is None else sid.node_names

    def frame_names(self) -> tuple[str, ...]:
        """Every frame name a joint or force may use on this body."""
        return ("origin",) + tuple(self.frames) + self.node_names()

    def frame_kind(self, name: str) -> str:
        """``"origin"``, ``"frame"`` (user frame), ``"node"`` (SID node); KeyError if none."""
        if name == "origin":
            return "origin"
        if name in self.frames:
            return "frame"
        if name in self.node_names():
            return "node"
        raise KeyError(name)


@dataclass(frozen=True, eq=False)
class RigidBodySpec(_BodyBase):
    """``type = "rigid"``.

    Parameters
    ----------
    mass
        Mass [kg] > 0.
    inertia
        Inertia tensor [kg m^2] about the centre of mass in body axes, 3x3,
        symmetric positive definite.
    com
        Centre of mass [m] in body axes, shape (3,).
    shape
        Optional animation shape.
    """

    mass: float = 1.0
    inertia: np.ndarray = field(default_factory=lambda: np.eye(3))
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    shape: ShapeSpec | None = None
    type = "rigid"


@dataclass(frozen=True, eq=False)
class ModalBodySpec(_BodyBase):
    """``type = "modal"``: a flexible body from a SID file.

    Parameters
    ----------
    sid
        The SID, already restricted to the selected modes (``sid.nq`` of them).
    sid_path
        The SID file (absolute).
    modes
        The selected 1-based mode numbers of the file, in order (length ``sid.nq``).
    damping
        Modal damping ratios [-] per selected mode, shape (nq,), replacing the
        file's De; None = use the file's De.
    second_order
        Keep the first-order Taylor terms (geometric stiffening) of the SID.
    mesh
        Optional animation mesh file (absolute path).
    modes_reason
        With ``modes = "auto"``: the band, the chosen modes with their frequencies and
        why (for logs and the results' model note); ``""`` for an explicit list.
    initial_q, initial_qd
        ``initial = { q = [...], qd = [...] }``: initial modal coordinates and their rates
        [1/s], shape (nq,), in the order of the selected modes; None = zeros.
    """

    sid: "SID" = None  # type: ignore[assignment]
    sid_path: Path = Path()
    modes: tuple[int, ...] = ()
    damping: np.ndarray | None = None
    second_order: bool = True
    mesh: Path | None = None
    modes_reason: str = ""
    initial_q: np.ndarray | None = None
    initial_qd: np.ndarray | None = None
    type = "modal"


@dataclass(frozen=True, eq=False)
class BeamBodySpec(_BodyBase):
    """``type = "beam"``: an analytic beam (``flexsim.beam``).

    Parameters
    ----------
    beam
        The beam body parsed by ``flexsim.beam.parse_beam_body``; ``beam.sid``
        is its SID (modes and damping already applied by the beam parser).
    second_order
        Keep the first-order Taylor terms (geometric stiffening).
    modes_reason
        With ``modes = "auto"``: the band and the chosen family ordinals with their
        frequencies; ``""`` for an explicit table.
    initial_q, initial_qd
        Initial modal coordinates and rates, shape (nq,), in the order of the beam's
        modes (families in the order of the ``modes`` table); None = zeros.
    """

    beam: object = None
    second_order: bool = True
    modes_reason: str = ""
    initial_q: np.ndarray | None = None
    initial_qd: np.ndarray | None = None
    type = "beam"

    @property
    def sid(self) -> "SID":
        """The beam's SID."""
        return self.beam.sid  # type: ignore[attr-defined]


BodySpec = Union[RigidBodySpec, ModalBodySpec, BeamBodySpec]


@dataclass(frozen=True, eq=False)
class JointSpec:
    """``[joints.NAME]``.

    Parameters
    ----------
    name, type
        Joint name and type (a key of :data:`JOINT_COORDINATES`).
    body1, frame1, body2, frame2
        The two bodies (``"world"`` allowed) and frames; the joint acts between
        frame1 (on body1) and frame2 (on body2).
    axis
        Unit joint axis in frame1 axes (revolute, prismatic, cylindrical, screw,
        universal first axis, planar normal); None for the other types.
    axis2
        Universal joint: unit second axis in frame2 axes; None otherwise.
    position, velocity
        Initial joint coordinates [rad or m] and rates [rad/s or m/s], shape
        (ndof,), in the order of :data:`JOINT_COORDINATES`; empty arrays (shape (0,))
        when the joint has neither an ``initial`` table nor a drive: then nothing is
        prescribed and the assembly keeps the bodies' guesses as far as the constraints allow.
        In an ``initial`` table a missing key means zeros.
    drive
        Prescribed first coordinate (the drivable types) as a function of time, or None.
        With a drive, ``position``/``velocity`` are the drive's values at t = 0.
    parameters
        The type's scalar parameters by name, in SI units (screw: ``pitch`` [m/rad]).
    """

    name: str
    type: str
    body1: str
    frame1: str
    body2: str
    frame2: str
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    position: np.ndarray = field(default_factory=lambda: np.zeros(0))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    drive: "TimeFunction | None" = None
    parameters: Mapping[str, float] = field(default_factory=dict)

    @property
    def ndof(self) -> int:
        """Number of joint coordinates."""
        return JOINT_TYPES[self.type].ndof


@dataclass(frozen=True, eq=False)
class SpringDamperSpec:
    """``type = "spring_damper"``: translational spring-damper between two frames.

    Force magnitude ``stiffness * (d - length) + damping * d'`` [N] along the
    line from frame1 to frame2 (``d`` the distance [m]); positive = tension.
    """

    name: str
    body1: str
    frame1: str
    body2: str
    frame2: str
    stiffness: float = 0.0  # N/m
    damping: float = 0.0  # N s/m
    length: float = 0.0  # m
    type = "spring_damper"


@dataclass(frozen=True, eq=False)
class JointSpringDamperSpec:
    """``type = "joint_spring_damper"``: on the (first) coordinate of a joint.

    Generalized force ``-(stiffness * (x - offset) + damping * x')`` with ``x``
    the joint coordinate; units N/m, N s/m (prismatic) or N m/rad, N m s/rad.
    """

    name: str
    joint: str
    stiffness: float = 0.0
    damping: float = 0.0
    offset: float = 0.0
    type = "joint_spring_damper"


@dataclass(frozen=True, eq=False)
class BumpStopSpec:
    """``type = "bump_stop"``: one-sided spring on a joint coordinate beyond a gap.

    With penetration ``p = lower - x`` (if > 0) or ``x - upper`` (if > 0), the
    restoring generalized force is ``stiffness * p**exponent + damping * p'``
    (only while in contact). ``lower < upper``; either may be infinite.
    """

    name: str
    joint: str
    lower: float = -float("inf")
    upper: float = float("inf")
    stiffness: float = 0.0
    damping: float = 0.0
    exponent: float = 1.0
    type = "bump_stop"


@dataclass(frozen=True, eq=False)
class FrictionSpec:
    """``type = "friction"``: Coulomb friction in a revolute or prismatic joint.

    Friction magnitude ``coefficient * |normal reaction| (* radius for a
    revolute joint) + force`` [N or N m], regularized below ``v_reg``.
    """

    name: str
    joint: str
    coefficient: float = 0.0
    force: float = 0.0
    v_reg: float = 1e-3
    radius: float | None = None  # m; revolute joints with coefficient > 0
    type = "friction"


@dataclass(frozen=True, eq=False)
class JointForceSpec:
    """``type = "joint_force"``: a generalized force on a joint coordinate that is a
    function of a joint coordinate (e.g. an engine's gas force over crank angle).

    The value is ``function(x)`` [N on a prismatic, N m on a revolute joint] with
    ``x`` the first coordinate of the joint ``argument`` [m or rad], taken modulo
    ``period`` when one is given (4 pi for one four-stroke cycle). The function's
    time axis is read as that argument. ``argument_speed`` [rad/s or m/s], optional,
    states the argument's typical speed for ``modes = "auto"`` when the model does not
    drive it (docs/study-modes.md); it does not affect the simulation.
    """

    name: str
    joint: str
    argument: str
    function: "TimeFunction"
    period: float | None = None
    argument_speed: float | None = None
    type = "joint_force"


@dataclass(frozen=True, eq=False)
class LoadSpec:
    """``type = "force"`` or ``"torque"`` on a body frame, from a time function.

    The vector is ``function(t) * direction`` [N or N m], with ``direction`` a
    unit vector in world axes (``resolved_in = "world"``) or in the axes of the
    frame (``"body"``, it follows the frame).
    """

    name: str
    type: str  # "force" | "torque"
    body: str
    frame: str
    direction: np.ndarray
    resolved_in: str
    function: "TimeFunction"


ForceSpec = Union[SpringDamperSpec, JointSpringDamperSpec, BumpStopSpec, FrictionSpec, JointForceSpec,
                  LoadSpec]


@dataclass(frozen=True, eq=False)
class SignalSpec:
    """One requested output signal, resolved against the model.

    A signal is a fixed linear combination of the per-sample entries of one
    recorded dataset, ``record[source].ravel() @ weights``, so it can be
    computed without knowing the mechanics. Most signals pick one entry
    (``weights`` one-hot at ``index``); a node displacement combines the modal
    coordinates with the node's mode shapes.

    Parameters
    ----------
    text
        The string as written in the model file (also the dataset name under
        ``/signals``).
    source
        Results path of the dataset it is taken from, e.g. ``bodies/rod/q``.
    unit
        SI unit of the signal (for labels), e.g. ``"m"``, ``"rad/s"``; ``""`` if unknown.
    label
        Human-readable description.
    weights
        Weights over the flattened per-sample entries of ``source`` (its full size).
    index
        The 0-based entry picked, or None for a combination.
    """

    text: str
    source: str
    unit: str
    label: str
    weights: np.ndarray
    index: int | None = None

    def evaluate(self, values: np.ndarray) -> np.ndarray:
        """Signal from ``values`` of ``source``, shape (nt, ...) -> (nt,)."""
        flat = np.asarray(values, dtype=float).reshape(len(values), -1)
        return flat @ self.weights

    def value(self, sample: np.ndarray) -> float:
        """Signal from one sample of ``source``."""
        return float(np.ravel(sample) @ self.weights)


@dataclass(frozen=True, eq=False)
class OutputSpec:
    """``[outputs]``: requested signals and whether to plot them; ``study_t_end`` [s], the
    end time the speed/accuracy studies use by default (None: ``[simulation] t_end``)."""

    signals: tuple[SignalSpec, ...] = ()
    plot: bool = False
    study_t_end: float | None = None


@dataclass(frozen=True, eq=False)
class ModelSpec:
    """A whole validated model file.

    Parameters
    ----------
    path
        The model file (absolute).
    text
        The file's text (stored in results for provenance).
    simulation, outputs
        ``[simulation]`` and ``[outputs]``.
    world_frames
        Fixed world frames by name, ``"origin"`` always included.
    bodies, joints, forces
        By name, in file order.
    """

    path: Path
    text: str
    simulation: SimulationSpec
    world_frames: Mapping[str, FrameSpec]
    bodies: Mapping[str, BodySpec]
    joints: Mapping[str, JointSpec]
    forces: Mapping[str, ForceSpec]
    outputs: OutputSpec
    #: ``[fmu]`` (None: the model has no such table)
    fmu: "FMUSpec | None" = None


@dataclass(frozen=True, eq=False)
class PIDSpec:
    """``type = "pid"``: a PID controller on a joint's first coordinate (docs/control.md).

    ``measured`` is the signal string (default ``joints.<joint>.position``), resolved into
    ``measured_signal`` once the model is complete; gains kp [N m / unit], ki [N m / (unit s)],
    kd [N m s / unit] (N for a prismatic joint); ``limit`` [N m or N]; ``tracking_time``,
    ``actuator_lag``, ``derivative_filter`` [s]; None where not given.
    """

    name: str
    joint: str
    measured: str
    setpoint: "TimeFunction"
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    limit: float | None = None
    tracking_time: float | None = None
    actuator_lag: float | None = None
    derivative_filter: float | None = None
    measured_signal: "SignalSpec | None" = None
    measured_rate: "SignalSpec | None" = None
    type = "pid"


@dataclass(frozen=True, eq=False)
class PythonForceSpec:
    """``type = "python"``: ``function(t, values)`` with ``values`` the ``inputs`` signals.

    On ``joint`` (its first coordinate) or on ``body``/``frame`` as a ``kind`` = "force" [N]
    or "torque" [N m] 3-vector in ``resolved_in`` axes. ``law`` is the loaded callable (key
    ``function``), ``path`` its ``module:name``; ``input_signals`` the resolved ``inputs``.
    """

    name: str
    path: str
    law: object
    inputs: tuple[str, ...]
    joint: str | None = None
    body: str | None = None
    frame: str = "origin"
    kind: str = "force"
    resolved_in: str = "world"
    input_signals: tuple = ()
    type = "python"

    @property
    def columns(self) -> tuple[str, ...]:
        """Columns of ``/forces/<name>/value``: one on a joint, x, y, z on a body frame."""
        return ("force",) if self.joint is not None else ("x", "y", "z")


@dataclass(frozen=True, eq=False)
class FMUSpec:
    """``[fmu]``: what an exported FMU exposes (docs/fmu.md).

    ``outputs``: signal strings (resolved: ``output_signals``); ``inputs``: the names of the
    model's ``input`` functions exposed as FMU inputs (default: all of them); ``parameters``:
    dotted model keys of plain numbers exposed as FMU parameters.
    """

    outputs: tuple[str, ...] = ()
    inputs: tuple[str, ...] | None = None
    parameters: tuple[str, ...] = ()
    output_signals: tuple = ()
