"""The SID contract: data model, readers and writers (numpy and h5py only).

This subpackage must never import gmsh, scikit-fem or matplotlib: ``flexsim``
reads SID files through it without pulling the FE stack.

The names below are imported on first use (PEP 562 module ``__getattr__``), so
``import fembs_py.sid.errors`` -- all a command line needs before it parses its
arguments -- does not import numpy (``flexsim --help`` stays fast).
"""

from __future__ import annotations

import importlib

from .errors import SIDError, SIDFormatError, SIDValueError

_LAZY = {
    "ConsistencyReport": ".check", "ConsistencyRow": ".check", "check_consistency": ".check",
    "read_sid": ".io", "write_sid": ".io",
    "BODY_TERMS": ".model", "NODE_TERMS": ".model", "SID": ".model", "LoadCase": ".model",
    "Node": ".model", "SurfaceMesh": ".model", "Taylor": ".model", "j6_to_matrix": ".model",
    "matrix_to_j6": ".model", "omega6": ".model", "skew": ".model",
    "select_modes": ".model",
}

__all__ = [
    "BODY_TERMS", "NODE_TERMS", "SID", "ConsistencyReport", "ConsistencyRow", "LoadCase", "Node",
    "SIDError", "SIDFormatError", "SIDValueError", "SurfaceMesh", "Taylor", "check_consistency",
    "j6_to_matrix", "matrix_to_j6", "omega6", "read_sid", "select_modes", "skew", "write_sid",
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
