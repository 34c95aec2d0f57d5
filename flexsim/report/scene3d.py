"""The 3D view of a report: an animation scene as compact arrays for the page's viewer.

The scene is the one ``flexsim animate`` builds (:func:`flexsim.animation.animate.scene_from_results`:
rigid shapes, exact surface modes where the SID has its mesh, Kelvinlet-interpolated modes
otherwise). Per body the page receives, once, the undeformed vertices ``c_i`` [m, body
frame], the triangles and the vertex mode shapes ``modes[k, i]`` [m per unit q_k, body frame];
per frame the body frame origin ``r`` [m, world], the rotation ``R`` (body -> world, row-major)
and the modal coordinates ``q``. The page's script evaluates the floating-frame kinematics of
:mod:`flexsim.animation.scene`,

    x_i = r + R (c_i + K sum_k modes[k, i] q_k),

with ``K`` the deformation scale the reader sets in the page. All arrays are float32
(vertex positions to 1e-7 relative, far below a pixel) and base64 encoded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexsim.errors import FlexsimError

from .page import b64_array

#: Default cap on the frames of a page (more recorded samples: every s-th one is shown). The
#: per-frame arrays are small (a body's pose and modal coordinates), so the cap is generous;
#: the byte budget below bounds the page.
MAX_FRAMES = 5000

#: Default budget [bytes] of the per-frame arrays (before base64's 4/3).
FRAME_BYTES = 3_000_000


@dataclass(frozen=True)
class ScenePayload:
    """What the viewer script reads (``data``), and how many frames it holds.

    Attributes
    ----------
    data
        JSON-ready dict: ``time`` (base64 float32, nf), ``up`` (``"y"`` or ``"z"``),
        ``range`` ([[xmin, xmax], ...] [m], world), ``scale`` (initial K) and ``bodies``
        (per body: ``name``, ``source``, ``color``, ``n``, ``nq``, ``points``, ``triangles``,
        ``modes``, ``position``, ``rotation``, ``q``).
    n_frames
        Frames in the page.
    n_recorded
        Samples in the results file.
    stride
        Every how many samples a frame is shown.
    """

    data: dict[str, Any]
    n_frames: int
    n_recorded: int
    stride: int = 1


def frame_stride(n_recorded: int, bytes_per_frame: int, max_frames: int = MAX_FRAMES,
                 frame_bytes: int = FRAME_BYTES) -> int:
    """Every how many recorded samples a frame is shown: 1 if all fit, else the smallest stride
    that keeps the frames within ``max_frames`` and the byte budget.

    Parameters
    ----------
    n_recorded
        Recorded samples (>= 1).
    bytes_per_frame
        Bytes of the per-frame arrays of one frame.
    max_frames
        Largest number of frames (>= 2).
    frame_bytes
        Budget of all per-frame arrays together [bytes].
    """
    if max_frames < 2:
        raise FlexsimError(f"the number of frames of a report must be at least 2, got {max_frames}")
    allowed = max(2, min(max_frames, frame_bytes // max(bytes_per_frame, 1)))
    return max(1, -(-n_recorded // allowed))


def scene_payload(scene, up: str = "y", *, scale: float = 1.0, max_frames: int = MAX_FRAMES,
                  frame_bytes: int = FRAME_BYTES) -> ScenePayload:
    """Compact arrays of an animation scene for the page.

    Parameters
    ----------
    scene
        A :class:`flexsim.animation.scene.Scene` (in scale, one entry per body).
    up
        The world's up axis (``"y"`` or ``"z"``), for the initial camera.
    scale
        Initial deformation scale K of the page (> 0).
    max_frames, frame_bytes
        Caps of :func:`frame_stride`; the frames are every s-th recorded sample (exact
        recorded states, no interpolation).
    """
    from flexsim.animation.scene import resample_scene

    if not (math.isfinite(scale) and scale > 0.0):
        raise FlexsimError(f"deformation scale must be a positive finite number, got {scale!r}")
    n_recorded = scene.n_frames
    per_frame = 4 * (1 + sum(3 + 9 + b.geometry.nq for b in scene.bodies))
    stride = frame_stride(n_recorded, per_frame, max_frames, frame_bytes)
    if stride > 1:
        scene = resample_scene(scene, scene.time[::stride])
    bounds = scene.bounds()
    span = float(np.max(bounds[1] - bounds[0])) or 1.0
    pad = 0.05 * span
    bodies = []
    for b in scene.bodies:
        g, m = b.geometry, b.motion
        bodies.append({
            "name": b.label, "source": g.source,
            "color": "rgb({:.0f},{:.0f},{:.0f})".format(*(255 * np.asarray(b.color[:3]))),
            "n": int(len(g.points)), "nq": int(g.nq),
            "points": b64_array(g.points), "triangles": b64_array(g.triangles, "uint32"),
            "modes": b64_array(g.modes), "position": b64_array(m.position + b.offset),
            "rotation": b64_array(m.rotation.reshape(-1, 9)), "q": b64_array(m.q),
        })
    data = {"time": b64_array(scene.time), "up": up, "scale": float(scale),
            "range": [[float(bounds[0, a] - pad), float(bounds[1, a] + pad)] for a in range(3)],
            "bodies": bodies}
    return ScenePayload(data, scene.n_frames, n_recorded, stride)
