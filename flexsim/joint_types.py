"""Joint types as data: one frozen record per type, read by every part of flexsim.

A joint acts between frame 1 (on body 1) and frame 2 (on body 2); at zero coordinates the
two frames coincide. Its constraint rows are a list of primitives (see
:mod:`flexsim.mbs.joints` for their formulas and :mod:`flexsim.mbs.joint_kernels` for the
compiled ones), each naming the vectors it uses:

- ``point``: ``p2 - p1 = 0`` (3 rows, world axes);
- ``dot``: ``a1 . b2 = 0`` (a1 fixed in frame 1, b2 fixed in frame 2; 1 row);
- ``perp``: ``(p2 - p1) . u1 = 0`` (u1 fixed in frame 1; 1 row);
- ``screw``: ``s - pitch * theta = 0`` with ``s`` the slide along the axis [m] and ``theta``
  the rotation about it [rad] (1 row; the residual is taken modulo ``2 pi |pitch|``).

Vector names: ``axis`` (n, frame-1 axes), ``axis2`` (universal: second axis, frame-2 axes),
``u1``, ``u2`` (the perpendicular pair of n, right-handed with n), ``p1``, ``p2`` (the plane
axes of a planar joint: the frame-1 axis most perpendicular to n, projected on the plane,
and ``n x p1``; for n = z they are x and y), ``ex``, ``ey``, ``ez`` (frame axes).

A coordinate is measured as an ``angle`` about the axis [rad, unwrapped continuously], a
``slide`` along a named vector [m], one of the two ``universal`` angles [rad, unwrapped], or a
component of the ``rotation`` vector of frame 2 relative to frame 1 in frame-1 axes [rad].
Angles and slides have an exact Jacobian; the universal and rotation coordinates' rates are
the relative angular velocity projected on the axes.

Importable without numpy; the model loader, the mechanics, the assembly, the results and
the studies all read :data:`JOINT_TYPES` instead of lists of type names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

from flexsim.errors import FlexsimError


@dataclass(frozen=True)
class Primitive:
    """One constraint primitive of a joint type.

    Parameters
    ----------
    kind
        ``"point"``, ``"dot"``, ``"perp"`` or ``"screw"`` (module docstring).
    vectors
        Names of the vectors it uses (``dot``: the frame-1 one, then the frame-2 one;
        ``perp``: the frame-1 one; ``point`` and ``screw``: none, the screw uses the axis).
    """

    kind: str
    vectors: tuple[str, ...] = ()

    @property
    def rows(self) -> int:
        """Number of constraint rows (3 for a point, else 1)."""
        return 3 if self.kind == "point" else 1


@dataclass(frozen=True)
class Coordinate:
    """One joint coordinate.

    Parameters
    ----------
    name
        Its name (results columns, signals, messages).
    unit
        ``"rad"`` or ``"m"``; rates are per second.
    measure
        ``"angle"``, ``"slide"``, ``"universal"`` or ``"rotation"`` (module docstring).
    along
        The vector a slide is measured along (``"axis"``, ``"p1"``, ``"p2"``).
    """

    name: str
    unit: str
    measure: str
    along: str = "axis"

    @property
    def exact(self) -> bool:
        """True if the coordinate has an exact Jacobian (angle or slide)."""
        return self.measure in ("angle", "slide")


@dataclass(frozen=True)
class Parameter:
    """A scalar parameter of a joint type (model key, unit, meaning)."""

    name: str
    unit: str
    meaning: str


@dataclass(frozen=True)
class JointType:
    """Everything flexsim knows about one joint type.

    Parameters
    ----------
    name
        The model file's ``type``.
    primitives
        Constraint rows, in order.
    coordinates
        The coordinates, in the order of ``position``/``velocity`` and results columns.
    axis, axis2
        Whether the type needs ``axis`` (frame-1 axes) / ``axis2`` (frame-2 axes).
    drivable
        Whether a ``drive`` may prescribe the first coordinate (an angle about the axis or
        a slide along it).
    parameters
        Scalar parameters the model gives (``screw``: the pitch).
    friction
        How a friction element finds the normal force: ``"pin"`` (the point reaction
        perpendicular to the axis, times a pin radius) or ``"slide"`` (the reaction of the
        perp rows), or None (no friction on this type).
    plane_normal
        True if the axis is the normal of a planar motion that the joint allows (used to
        recognize the out-of-plane rows of planar loops as expected redundancies).
    """

    name: str
    primitives: tuple[Primitive, ...]
    coordinates: tuple[Coordinate, ...]
    axis: bool = False
    axis2: bool = False
    drivable: bool = False
    parameters: tuple[Parameter, ...] = ()
    friction: str | None = None
    plane_normal: bool = False

    @property
    def rows(self) -> int:
        """Number of constraint rows without a drive."""
        return sum(p.rows for p in self.primitives)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.coordinates)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(c.unit for c in self.coordinates)

    @property
    def ndof(self) -> int:
        return len(self.coordinates)

    @property
    def angles(self) -> tuple[int, ...]:
        """Indices of the angles kept continuous across +-pi (angle and universal)."""
        return tuple(k for k, c in enumerate(self.coordinates) if c.measure in ("angle", "universal"))

    @property
    def rotation_vector(self) -> bool:
        """True if the coordinates are a rotation vector (a position there is only a guess)."""
        return any(c.measure == "rotation" for c in self.coordinates)

    @property
    def first_exact(self) -> bool:
        """True if the first coordinate has an exact Jacobian: joint force elements
        (spring-dampers, stops, joint forces) act on it."""
        return bool(self.coordinates) and self.coordinates[0].exact

    @property
    def first_unit(self) -> str:
        """Unit of the first coordinate (``"rad"`` or ``"m"``; ``""`` without coordinates)."""
        return self.coordinates[0].unit if self.coordinates else ""

    @property
    def force_unit(self) -> str:
        """Unit of a generalized force on the first coordinate: N m on an angle, N on a slide."""
        return "N m" if self.first_unit == "rad" else "N"


_POINT = Primitive("point")
_AXIS_PARALLEL = (Primitive("dot", ("u1", "axis")), Primitive("dot", ("u2", "axis")))
_NO_ROTATION = (Primitive("dot", ("ex", "ey")), Primitive("dot", ("ex", "ez")),
                Primitive("dot", ("ey", "ez")))
_ON_AXIS = (Primitive("perp", ("u1",)), Primitive("perp", ("u2",)))
_ANGLE = Coordinate("angle", "rad", "angle")

#: The joint types by name.
JOINT_TYPES: Mapping[str, JointType] = {t.name: t for t in (
    JointType("revolute", (_POINT,) + _AXIS_PARALLEL, (_ANGLE,), axis=True, drivable=True,
              friction="pin", plane_normal=True),
    JointType("prismatic", _NO_ROTATION + _ON_AXIS, (Coordinate("displacement", "m", "slide"),),
              axis=True, drivable=True, friction="slide"),
    JointType("cylindrical", _AXIS_PARALLEL + _ON_AXIS,
              (_ANGLE, Coordinate("displacement", "m", "slide")), axis=True, plane_normal=True),
    JointType("universal", (_POINT, Primitive("dot", ("axis", "axis2"))),
              (Coordinate("angle1", "rad", "universal"), Coordinate("angle2", "rad", "universal")),
              axis=True, axis2=True),
    JointType("spherical", (_POINT,), tuple(Coordinate(n, "rad", "rotation") for n in ("rx", "ry", "rz"))),
    JointType("fixed", (_POINT,) + _NO_ROTATION, ()),
    JointType("planar", _AXIS_PARALLEL + (Primitive("perp", ("axis",)),),
              (Coordinate("x", "m", "slide", "p1"), Coordinate("y", "m", "slide", "p2"), _ANGLE),
              axis=True, plane_normal=True),
    JointType("screw", _AXIS_PARALLEL + _ON_AXIS + (Primitive("screw"),), (_ANGLE,), axis=True,
              drivable=True,
              parameters=(Parameter("pitch", "m/rad", "translation along the axis per radian of "
                                    "rotation (the lead per turn is 2 pi pitch); nonzero, "
                                    "negative for a left-handed thread"),)),
)}


def joint_type(name: str) -> JointType:
    """The record of joint type ``name``; a :class:`~flexsim.errors.FlexsimError` naming the
    known types otherwise."""
    try:
        return JOINT_TYPES[name]
    except KeyError:
        raise FlexsimError(f"unknown joint type {name!r}; expected one of {sorted(JOINT_TYPES)}") from None


def types_where(accepts: Callable[[JointType], bool]) -> tuple[str, ...]:
    """Names of the joint types whose record passes ``accepts`` (for messages and choices)."""
    return tuple(t.name for t in JOINT_TYPES.values() if accepts(t))
