"""Model files: TOML -> validated :class:`~flexsim.model.spec.ModelSpec`."""

from __future__ import annotations

from .spec import (JOINT_COORDINATES, JOINT_UNITS, BeamBodySpec, BodySpec, BumpStopSpec, ForceSpec,
                   FrameSpec, FrictionSpec, JointSpec, JointSpringDamperSpec, LoadSpec, ModalBodySpec,
                   ModelSpec, OutputSpec, RigidBodySpec, ShapeSpec, SignalSpec, SimulationSpec,
                   SpringDamperSpec)
from .spec import __all__ as _RECORDS


def load_model(path):
    """Read and validate a model file; see :func:`flexsim.model.loader.load_model`."""
    from .loader import load_model as _load

    return _load(path)


__all__ = [*_RECORDS, "load_model"]
