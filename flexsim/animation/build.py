"""From a model and its results file to an animation :class:`~flexsim.animation.scene.Scene`.

The results file (contracts.md sec. 4) gives, per body, ``position`` (nt, 3)
[m, world], ``rotation`` (nt, 3, 3) body -> world and, for flexible bodies,
``q`` (nt, nq). The model (``flexsim.load`` or ``flexsim.model.load_model``,
reloaded from the results' ``model_path`` attribute) gives each body's
geometry:

- ``rigid``: its ``shape`` (box, cylinder, sphere, mesh file), or a small cube;
- ``beam``: the SurfaceMesh of the beam's SID (exact beam shape functions);
- ``modal``: its ``mesh`` file with Kelvinlet-interpolated modes if given,
  else the SID's SurfaceMesh (exact), else the hull of the SID nodes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from flexsim.errors import FlexsimError, ModelFileError, ResultsError

from .geometry import shape_geometry, sid_geometry
from .kelvinlet import DEFAULT_EPSILON_FACTOR, DEFAULT_POISSON
from .scene import PALETTE, BodyGeometry, BodyMotion, Scene, SceneBody

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RecordedMotion:
    """What the animation needs from a results file.

    Attributes
    ----------
    path
        The results file.
    model_path
        The model file it was computed from (as stored; resolved against the
        results file's directory if relative), or None.
    time
        Sample times [s], (nt,).
    bodies
        Body name -> :class:`BodyMotion`.
    model_toml
        The model's TOML text as stored in the results ("" if none): what the run was
        computed from, used when the model file is gone or never existed (a model built
        in code with ``Model.from_dict`` or ``flexsim.loads``).
    """

    path: Path
    model_path: Path | None
    time: np.ndarray
    bodies: Mapping[str, BodyMotion]
    model_toml: str = ""


def read_motion(path: str | Path) -> RecordedMotion:
    """Read the time, body motions and model path of a results file (``flexsim.read_results``).

    Raises
    ------
    ResultsError
        If the file is missing or unreadable (see ``flexsim.read_results``), or a
        body lacks ``position``/``rotation``.
    """
    from flexsim.results import read_results

    path = Path(path)
    res = read_results(path)
    time = np.asarray(res.time, dtype=float)
    if time.ndim != 1 or len(time) == 0:
        raise ResultsError(f"{path}: /time holds no samples; nothing to animate")
    if getattr(res.stats, "status", "ok") != "ok":
        why = f" ({res.stats.message})" if res.stats.message else ""
        log.warning("%s: run status %r%s; animating the %d samples up to t = %g s", path,
                    res.stats.status, why, len(time), time[-1])
    nt = len(time)
    bodies: dict[str, BodyMotion] = {}
    for name, b in res.bodies.items():
        if b.position is None or b.rotation is None:
            raise ResultsError(f"{path}: /bodies/{name} lacks 'position' or 'rotation'")
        q = np.zeros((nt, 0)) if b.q is None else np.asarray(b.q, dtype=float).reshape(nt, -1)
        bodies[name] = BodyMotion(time, b.position, b.rotation, q)
    raw = res.attrs.get("model_path", "")
    model_path = None
    if raw:
        model_path = Path(raw)
        if not model_path.is_absolute() and not model_path.exists():
            model_path = path.parent / model_path
    return RecordedMotion(path, model_path, time, bodies, str(res.attrs.get("model_toml", "") or ""))


def _shape_table(shape) -> Mapping | None:
    """A ``shape`` table from a ShapeSpec (the model loader's) or a mapping."""
    if shape is None or isinstance(shape, Mapping):
        return shape
    kind = getattr(shape, "type", None)
    center = getattr(shape, "center", None)
    table: dict = {"center": (0.0, 0.0, 0.0) if center is None else center}
    if kind == "mesh":
        table["mesh"] = str(shape.mesh)
        return table
    table["type"] = kind
    for key in ("size", "radius", "length", "axis"):
        value = getattr(shape, key, None)
        if value is not None:
            table[key] = value
    return table


def body_geometry(
    name: str,
    body,
    *,
    poisson: float = DEFAULT_POISSON,
    epsilon_factor: float = DEFAULT_EPSILON_FACTOR,
    base_dir: str | Path = ".",
) -> BodyGeometry:
    """Animation geometry of one body spec of the model (rigid, modal or beam)."""
    kind = getattr(body, "type", None)
    if kind == "rigid":
        return shape_geometry(name, _shape_table(getattr(body, "shape", None)), base_dir)
    if kind in ("modal", "beam"):
        sid = body.sid
        mesh = getattr(body, "mesh", None)
        return sid_geometry(name, sid, mesh, poisson=poisson, epsilon_factor=epsilon_factor)
    raise FlexsimError(f"body {name!r}: unknown body type {kind!r} for animation")


def model_bodies(model) -> Mapping:
    """The body specs of a model: accepts a ModelSpec or an object with ``.spec``/``.bodies``."""
    spec = getattr(model, "spec", model)
    bodies = getattr(spec, "bodies", None)
    if bodies is None:
        raise FlexsimError(f"cannot find the bodies of the model object {type(model).__name__}")
    return bodies


def build_scene(model, motion: RecordedMotion, *, poisson: float = DEFAULT_POISSON,
                epsilon_factor: float = DEFAULT_EPSILON_FACTOR) -> Scene:
    """The in-scale scene of every body of ``model`` that the results record.

    Raises
    ------
    ResultsError
        If a flexible body's number of modal coordinates in the results differs
        from its SID's (the results were computed from another model).
    """
    bodies = model_bodies(model)
    base_dir = motion.model_path.parent if motion.model_path is not None else Path(".")
    drawn = []
    for i, (name, spec) in enumerate(bodies.items()):
        if name not in motion.bodies:
            log.warning("body %s is not in the results file; not drawn", name)
            continue
        geom = body_geometry(name, spec, poisson=poisson, epsilon_factor=epsilon_factor, base_dir=base_dir)
        mot = motion.bodies[name]
        if mot.q.shape[1] != geom.nq:
            if geom.nq == 0 and getattr(spec, "type", "") == "rigid":
                mot = BodyMotion(mot.time, mot.position, mot.rotation, np.zeros((mot.n_frames, 0)))
            else:
                raise ResultsError(
                    f"{motion.path}: body {name!r} has {mot.q.shape[1]} modal coordinates in the results "
                    f"but {geom.nq} modes in the model"
                )
        drawn.append(SceneBody(geom, mot, PALETTE[i % len(PALETTE)]))
    if not drawn:
        raise ResultsError(f"{motion.path}: no body of the model is recorded in the results")
    return Scene(motion.time, tuple(drawn))


def load_model_for(motion: RecordedMotion, model_path: str | Path | None = None):
    """Reload the model the results were computed from (``flexsim.load``)."""
    import flexsim

    if model_path is not None:
        path = Path(model_path)
        if not path.is_file():
            raise ResultsError(f"{motion.path}: the model file {path} given does not exist")
        return flexsim.load(path)
    path = motion.model_path
    if path is not None and path.is_file():
        return flexsim.load(path)
    if motion.model_toml:
        # The model as it was run; relative file names (sid, mesh) are resolved where the
        # model lived (for a model built in code: its base directory).
        base = path.parent if path is not None else motion.path.parent
        why = "was built in code" if path is None or path.name.startswith("<") else f"file {path} is gone"
        log.info("%s: the model %s: using the model text stored in the results", motion.path, why)
        try:
            return flexsim.loads(motion.model_toml, base_dir=base)
        except ModelFileError as exc:
            raise ResultsError(f"{motion.path}: the model stored in the results cannot be loaded "
                               f"({exc}); give the model file explicitly") from None
    if path is None:
        raise ResultsError(f"{motion.path}: no model_path attribute; give the model file explicitly")
    raise ResultsError(f"{motion.path}: its model file {path} does not exist and the results "
                       "hold no model text; give the model file explicitly")


def up_axis(model) -> str:
    """``"z"`` if the model's gravity points mostly along -z, else ``"y"`` (glTF's up)."""
    spec = getattr(model, "spec", model)
    sim = getattr(spec, "simulation", None)
    g = np.asarray(getattr(sim, "gravity", (0.0, -9.81, 0.0)), dtype=float).reshape(-1)
    if g.shape == (3,) and np.linalg.norm(g) > 0 and abs(g[2]) > max(abs(g[0]), abs(g[1])):
        return "z"
    return "y"
