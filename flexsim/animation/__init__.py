"""Animation of flexible multibody results (paper sec. 5).

Exact where full-surface mode shapes are known, Kelvinlet interpolation of the
SID nodes where not; exports to ParaView (PVD/VTU), glTF binary (GLB) and
Wavefront OBJ sequences, plus a PNG preview. See ``docs/animation.md``.

Importing this package imports nothing (its names load on first use, so the
command line's help does not pull numpy); the modules pull numpy; trimesh, meshio, matplotlib and scipy
are imported by the functions that need them.
"""

__all__ = [
    "BodyGeometry", "BodyMotion", "KelvinletInterpolator", "Scene", "SceneBody",
    "kelvinlet_interpolator", "kelvinlet_kernel", "modal_displacement", "resample_scene",
    "resampled_times", "surface_displacement",
]

from flexsim._lazy import lazy_getattr

_LAZY = {"modal_displacement": ".exact", "surface_displacement": ".exact",
         "KelvinletInterpolator": ".kelvinlet", "kelvinlet_interpolator": ".kelvinlet",
         "kelvinlet_kernel": ".kelvinlet", "BodyGeometry": ".scene", "BodyMotion": ".scene",
         "Scene": ".scene", "SceneBody": ".scene", "resample_scene": ".scene",
         "resampled_times": ".scene"}


__getattr__ = lazy_getattr(__name__, _LAZY)
