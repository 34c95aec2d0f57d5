"""Read a TOML model file and validate it into a :class:`~flexsim.model.spec.ModelSpec`.

Every problem is a :class:`~flexsim.errors.ModelFileError` naming the file,
the dotted key and the expected form; the key reference is
``docs/model-format.md``. SID files are read with ``fembs_py.sid.io.read_sid``
and beam bodies parsed by ``flexsim.beam.parse_beam_body``, both imported only
when a model uses them.
"""

from __future__ import annotations

import logging
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from flexsim import functions as tf
from flexsim.errors import FlexsimError, ModelFileError
from flexsim.joint_types import JOINT_TYPES, JointType, types_where

from . import controls

from .auto_modes import apply_auto_modes, is_auto
from .fields import Section, did_you_mean
from .signals import parse_signals
from .spec import (
    BeamBodySpec,
    BumpStopSpec,
    FrameSpec,
    FrictionSpec,
    JointForceSpec,
    JointSpec,
    JointSpringDamperSpec,
    LoadSpec,
    ModalBodySpec,
    ModelSpec,
    OutputSpec,
    RigidBodySpec,
    ShapeSpec,
    SimulationSpec,
    SpringDamperSpec,
)


log = logging.getLogger(__name__)

TOP_KEYS = ("simulation", "world", "bodies", "joints", "forces", "outputs", "fmu")
SIMULATION_KEYS = ("t_end", "integrator", "tolerance", "step", "output_step", "gravity", "start",
                   "max_cpu_time", "second_order", "auto_modes_safety", "options", "atol")
BODY_TYPES = ("rigid", "modal", "beam")
COMMON_BODY_KEYS = ("type", "position", "rotation", "frames")
RIGID_KEYS = COMMON_BODY_KEYS + ("mass", "inertia", "com", "shape")
MODAL_KEYS = COMMON_BODY_KEYS + ("sid", "modes", "damping", "second_order", "mesh", "initial")
JOINT_KEYS = ("type", "body1", "frame1", "body2", "frame2", "axis", "axis2", "initial", "drive") + \
    tuple(sorted({p.name for t in JOINT_TYPES.values() for p in t.parameters}))
FORCE_TYPES = ("spring_damper", "joint_spring_damper", "bump_stop", "friction", "joint_force", "force",
               "torque", "pid", "python")
#: Relative tolerance of the triangle inequality of principal moments of inertia.
INERTIA_TOLERANCE = 1e-9


# --------------------------------------------------------------------- entry
def load_model(path: str | Path) -> ModelSpec:
    """Read and validate a model file: its text, parsed, through :func:`load_data`.

    Parameters
    ----------
    path
        The ``.toml`` model file; relative paths inside it are relative to its directory.

    Raises
    ------
    ModelFileError
        The file cannot be read, is not TOML, or breaks a rule of the format.
    """
    path = Path(path).absolute()
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"cannot read the model file ({exc})", path) from None
    return load_text(text, path)


def load_text(text: str, path: Path) -> ModelSpec:
    """Validate the TOML ``text`` of a model named ``path`` (see :func:`load_data`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"not valid TOML: {exc}", path) from None
    return load_data(data, path, text)


def load_data(data: dict, path: Path, text: str) -> ModelSpec:
    """Validate model data (the tables of a model file) into a :class:`ModelSpec`.

    The one definition of the model format: files (:func:`load_model`), TOML text and
    dicts built in Python (``flexsim.Model.from_dict``) all come here.

    Parameters
    ----------
    data
        The tables, as :func:`tomllib.loads` returns them.
    path
        The model's name in error messages (the file, or ``<base_dir>/<dict>``); relative
        file names in ``data`` are relative to its directory.
    text
        The model's TOML text (kept in the results for provenance).

    Raises
    ------
    ModelFileError
        A rule of the format is broken; the message names ``path`` and the dotted key.
    """
    path = Path(path)
    if not isinstance(data, dict):
        raise ModelFileError(f"expected a table of tables, got {type(data).__name__}", path)
    root = Section(data, "", path)
    root.check_keys(TOP_KEYS, required=("simulation", "bodies"))
    sim = parse_simulation(root.table("simulation"))
    world = parse_world(root.table("world", {}))
    bodies = {name: parse_body(sec, sim) for name, sec in root.table("bodies").items()}
    if "world" in bodies:
        raise root.error("'world' is reserved for the fixed world; rename the body", "bodies.world")
    if not bodies:
        raise root.error("a model needs at least one body", "bodies")
    if sim.atol is not None:  # atol.modal may name flexible bodies only
        _atol(root.table("simulation"), [n for n, b in bodies.items() if b.type != "rigid"])
    joints = {name: parse_joint(sec, bodies, world) for name, sec in root.table("joints", {}).items()}
    forces = {name: parse_force(sec, bodies, world, joints)
              for name, sec in root.table("forces", {}).items()}
    body_secs = root.table("bodies")
    for name in bodies:
        if body_secs.table(name).raw("modes", None) == "auto":
            bodies[name] = apply_auto_modes(bodies[name], body_secs.table(name), sim, joints, forces,
                                            parse_beam=_parse_beam)
    forces = controls.resolve_inputs(root, forces, bodies, joints)  # signals read by elements
    outputs = root.table("outputs", {})
    outputs.check_keys(("signals", "plot", "study_t_end"))
    signals = parse_signals(outputs, bodies, joints, forces)
    # (a study_t_end beyond t_end is capped there by the studies: a variant may shorten t_end)
    study_t_end = outputs.number("study_t_end", None, unit="s", positive=True)
    out = OutputSpec(signals=signals, plot=outputs.boolean("plot", False), study_t_end=study_t_end)
    fmu = controls.parse_fmu(root.table("fmu", None), bodies, joints, forces,
                             sorted(controls.input_functions(forces)))
    if fmu is not None:
        controls.check_parameters(root.table("fmu"), data, fmu.parameters)
    return ModelSpec(path, text, sim, world, bodies, joints, forces, out, fmu)


# ---------------------------------------------------------------- simulation
def _known_integrators() -> tuple[str, ...] | None:
    """Names of the integrator registry, or None if the solvers are not installed."""
    try:
        from flexsim.solvers import available

        return tuple(available())
    except ImportError:
        return None


def parse_simulation(sec: Section) -> SimulationSpec:
    """``[simulation]``."""
    sec.check_keys(SIMULATION_KEYS, required=("t_end",))
    d = SimulationSpec()  # the defaults (flexsim.settings.RunSettings and the model's own)
    integrator = sec.string("integrator", d.integrator)
    known = _known_integrators()
    if known is not None and integrator not in known:
        raise sec.error(f"unknown integrator {integrator!r}{did_you_mean(integrator, known)} "
                        f"(available: {', '.join(known)})", "integrator")
    spec = SimulationSpec(
        t_end=sec.number("t_end", unit="s", positive=True),
        integrator=integrator,
        tolerance=sec.number("tolerance", d.tolerance, positive=True),
        step=sec.number("step", d.step, unit="s", positive=True),
        output_step=sec.number("output_step", d.output_step, unit="s", positive=True),
        gravity=sec.vector("gravity", d.gravity, unit="m/s^2"),
        start=sec.string("start", d.start, choices=("initial", "static")),
        max_cpu_time=sec.number("max_cpu_time", d.max_cpu_time, unit="s", positive=True, allow_inf=True),
        second_order=sec.boolean("second_order", d.second_order),
        auto_modes_safety=sec.number("auto_modes_safety", d.auto_modes_safety),
        options=_integrator_options(sec, integrator),
        atol=_atol(sec),
    )
    if not spec.auto_modes_safety >= 1.0:
        raise sec.error(f"expected a safety factor >= 1, got {spec.auto_modes_safety}", "auto_modes_safety")
    if spec.output_step > spec.t_end:
        raise sec.error(f"output_step ({spec.output_step} s) is longer than t_end ({spec.t_end} s)",
                        "output_step")
    return spec


def _atol(sec: Section, flexible=None):
    """``[simulation] atol``: a positive number or a table of coordinate classes
    (``flexsim.solvers.weights.check_atol``); ``flexible``: the flexible body names that
    ``atol.modal`` may name (None: checked later, when the bodies are known)."""
    if "atol" not in sec:
        return None
    from flexsim.solvers.weights import check_atol

    raw = sec.raw("atol")
    try:
        return check_atol(raw, flexible, where="atol")
    except FlexsimError as exc:
        msg = str(exc)
        key = msg.split(":", 1)[0]
        detail = msg.split(":", 1)[1].strip() if ":" in msg else msg
        raise sec.error(detail, key) from None


def _integrator_options(sec: Section, integrator: str) -> dict:
    """``[simulation.options]``: checked against the integrator's known options."""
    opts = sec.table("options", None)
    if opts is None:
        return {}
    raw = {name: opts.raw(name) for name in opts.names()}
    try:
        from flexsim.solvers import check_options
    except ImportError:  # pragma: no cover - the solvers are part of the package
        return raw
    from flexsim.errors import FlexsimError

    from .options import option_range_error

    try:
        checked = check_options(integrator, raw)
    except FlexsimError as exc:
        bad = next((k for k in raw if repr(k) in str(exc)), None)
        raise opts.error(str(exc), bad) from None
    problem = option_range_error(checked)
    if problem is not None:
        raise opts.error(f"integrator {integrator!r}: {problem[1]}", problem[0])
    return checked


# --------------------------------------------------------------------- frames
def parse_frames(sec: Section | None, reserved: tuple[str, ...] = ()) -> dict[str, FrameSpec]:
    """A ``frames`` table: name -> { position = [..], rotation = ... }."""
    frames: dict[str, FrameSpec] = {}
    if sec is None:
        return frames
    for name, fsec in sec.items():
        if name == "origin" or name in reserved:
            what = "the reference frame" if name == "origin" else "a SID node"
            raise fsec.error(f"frame name {name!r} is already {what}; choose another name")
        fsec.check_keys(("position", "rotation"))
        frames[name] = FrameSpec(name, fsec.vector("position", np.zeros(3), unit="m"),
                                 fsec.rotation("rotation", np.eye(3)))
    return frames


def parse_world(sec: Section) -> dict[str, FrameSpec]:
    """``[world]``: its ``frames``; ``origin`` is always there."""
    sec.check_keys(("frames",))
    frames = {"origin": FrameSpec("origin", np.zeros(3), np.eye(3))}
    frames.update(parse_frames(sec.table("frames", None)))
    return frames


# --------------------------------------------------------------------- bodies
def parse_body(sec: Section, sim: SimulationSpec):
    """``[bodies.NAME]`` of any type."""
    btype = sec.string("type", choices=BODY_TYPES)
    name = sec.key.split(".", 1)[1]
    position = sec.vector("position", np.zeros(3), unit="m")
    rotation = sec.rotation("rotation", np.eye(3))
    if btype == "rigid":
        sec.check_keys(RIGID_KEYS, required=("mass", "inertia"))
        return RigidBodySpec(name, position, rotation, parse_frames(sec.table("frames", None)),
                             mass=sec.number("mass", unit="kg", positive=True),
                             inertia=_inertia(sec), com=sec.vector("com", np.zeros(3), unit="m"),
                             shape=_shape(sec.table("shape", None)))
    if btype == "modal":
        return _modal_body(sec, name, position, rotation, sim)
    return _beam_body(sec, name, position, rotation, sim)


def _inertia(sec: Section) -> np.ndarray:
    """3 principal moments or a symmetric 3x3 tensor, physically realizable."""
    raw = sec.raw("inertia")
    form = "[Jxx, Jyy, Jzz] or a symmetric 3x3 matrix, in kg m^2 about the centre of mass"
    if isinstance(raw, list) and raw and not isinstance(raw[0], list):
        j = np.diag(sec.array("inertia", shape=(3,), form=form))
    else:
        j = sec.array("inertia", shape=(3, 3), form=form)
        if np.max(np.abs(j - j.T)) > 1e-12 * max(np.max(np.abs(j)), 1e-300):
            raise sec.error(f"expected {form}; the matrix is not symmetric", "inertia")
    w = np.linalg.eigvalsh(j)
    if w[0] <= 0.0:
        raise sec.error(f"expected {form}; principal moments {w.tolist()} must be positive", "inertia")
    if w[2] > (w[0] + w[1]) * (1.0 + INERTIA_TOLERANCE):
        raise sec.error(f"principal moments {w.tolist()} violate the triangle inequality "
                        "(no mass distribution has them)", "inertia")
    return j


def _shape(sec: Section | None) -> ShapeSpec | None:
    if sec is None:
        return None
    if "mesh" in sec and "type" not in sec:
        stype = "mesh"
    else:
        stype = sec.string("type", choices=("box", "cylinder", "sphere", "mesh"))
    allowed = {"box": ("size",), "cylinder": ("radius", "length", "axis"), "sphere": ("radius",),
               "mesh": ("mesh",)}[stype]
    sec.check_keys(("type", "center") + allowed, required=allowed if stype != "cylinder" else
                   ("radius", "length"))
    center = sec.vector("center", np.zeros(3), unit="m")
    if stype == "box":
        size = sec.vector("size", unit="m")
        if np.any(size <= 0.0):
            raise sec.error(f"expected 3 positive edge lengths in m, got {size.tolist()}", "size")
        return ShapeSpec("box", center, size=size)
    if stype == "mesh":
        return ShapeSpec("mesh", center, mesh=sec.file("mesh"))
    radius = sec.number("radius", unit="m", positive=True)
    if stype == "sphere":
        return ShapeSpec("sphere", center, radius=radius)
    return ShapeSpec("cylinder", center, radius=radius, length=sec.number("length", unit="m", positive=True),
                     axis=sec.axis("axis", np.array([0.0, 0.0, 1.0])))


def _read_sid(sec: Section):
    from fembs_py.sid.check import check_consistency
    from fembs_py.sid.errors import SIDError
    from fembs_py.sid.io import read_sid

    path = sec.file("sid")
    try:
        sid = read_sid(path)
    except (SIDError, OSError) as exc:
        raise sec.error(f"cannot read the SID file {path}: {exc}", "sid") from None
    for row in check_consistency(sid).failed:  # a wrong convention of the writer, simulated as is
        log.warning("%s [%s]: the SID file %s fails the consistency relation %s (%s: relative deviation "
                    "%.2g); see `fembs info --check`", sec.path, sec.dotted("sid"), path, row.name,
                    row.relation, row.relative_deviation)
    return path, sid


def _modal_body(sec: Section, name, position, rotation, sim: SimulationSpec) -> ModalBodySpec:
    sec.check_keys(MODAL_KEYS, required=("sid",))
    sid_path, sid = _read_sid(sec)
    nq = sid.nq
    modes = tuple(range(1, nq + 1))
    auto = is_auto(sec, 'a list of 1-based mode numbers, e.g. [1, 3]')
    if "modes" in sec and not auto:
        raw = sec.raw("modes")
        if not isinstance(raw, list) or not all(isinstance(m, int) and not isinstance(m, bool) for m in raw):
            raise sec.error("expected a list of 1-based mode numbers, e.g. [1, 3]", "modes")
        bad = [m for m in raw if not 1 <= m <= nq]
        if bad:
            raise sec.error(f"mode numbers {bad} out of range: {sid_path.name} has {nq} modes (1..{nq})",
                            "modes")
        if len(set(raw)) != len(raw):
            raise sec.error(f"mode numbers repeat: {raw}", "modes")
        modes = tuple(raw)
        if modes != tuple(range(1, nq + 1)):
            sid = sid.with_modes(np.array(modes) - 1)
    damping = None
    if "damping" in sec:
        raw = sec.raw("damping")
        if isinstance(raw, list) and auto:
            raise sec.error('with modes = "auto" the chosen modes are not known in advance: give one '
                            'damping ratio for all of them (damping = 0.01), not a list', "damping")
        if isinstance(raw, list):
            damping = sec.array("damping", shape=(len(modes),),
                                form=f"{len(modes)} damping ratios (one per selected mode)")
        else:
            damping = np.full(len(modes), sec.number("damping", nonnegative=True))
        if np.any(damping < 0.0):
            raise sec.error(f"damping ratios must be >= 0, got {damping.tolist()}", "damping")
    moments = np.linalg.eigvalsh(sid.inertia())
    if moments[0] <= 0.0:  # legal in a file, but the body's mass matrix is singular
        log.warning("%s [%s]: the SID's inertia J about the body origin is not positive definite "
                    "(principal moments %s kg m^2); a run fails unless joints lock those rotations",
                    sec.path, sec.dotted("sid"), np.array2string(moments, precision=4))
    frames = parse_frames(sec.table("frames", None), reserved=sid.node_names)
    mesh = sec.file("mesh", None)
    q0, qd0 = _initial_elastic(sec, len(modes), auto)
    return ModalBodySpec(name, position, rotation, frames, sid=sid, sid_path=sid_path, modes=modes,
                         damping=damping, second_order=sec.boolean("second_order", sim.second_order),
                         mesh=mesh, initial_q=q0, initial_qd=qd0)


def _initial_elastic(sec: Section, nq: int, auto: bool):
    """``initial = { q = [...], qd = [...] }`` of a flexible body: ``(q0, qd0)``, each an
    array of the ``nq`` selected modes or None (absent: zeros)."""
    if "initial" not in sec:
        return None, None
    init = sec.table("initial")
    init.check_keys(("q", "qd"))
    if auto:
        raise init.error('with modes = "auto" the chosen modes are not known in advance: give the '
                         "modes explicitly to set an initial elastic state")
    form = f"{nq} numbers (one per selected mode, in the order of the body's modes)"
    out = []
    for key in ("q", "qd"):
        out.append(init.array(key, shape=(nq,), form=form) if key in init else None)
    return tuple(out)


def _beam_body(sec: Section, name, position, rotation, sim: SimulationSpec) -> BeamBodySpec:
    """``type = "beam"``: the beam parser validates every key but position and rotation.

    Its ``frames`` are points along the beam axis and become SID nodes, so the
    spec's user frames are empty (the nodes are the frames).
    """
    try:
        import flexsim.beam.parse  # noqa: F401 (availability; _parse_beam uses it)
    except ImportError:
        raise sec.error("beam bodies are not available in this installation (flexsim.beam)", "type") from None
    for key in ("velocity", "angular_velocity"):  # accepted by the beam parser, not by flexsim
        if key in sec:
            raise sec.error(f"unknown key {key!r} (bodies have no initial velocity keys; the motion starts "
                            "from the joints' initial values)", key)
    table = {k: v for k, v in sec.data.items() if k != "initial"}  # flexsim's, not the beam parser's
    auto = is_auto(sec, "a table of ordinals per family, e.g. { bending_xz = [1, 2] }")
    if auto:
        # a one-mode stand-in until the joints and forces give the band (apply_auto_modes);
        # the frames, material and section are the same
        if "damping" in sec and isinstance(sec.raw("damping"), dict):
            raise sec.error('with modes = "auto" the chosen modes are not known in advance: give one '
                            'damping ratio for all of them (damping = 0.01), not a table', "damping")
        table = {**table, "modes": {"bending_xz": [1]}}
    beam = _parse_beam(sec, table, sim)
    q0, qd0 = _initial_elastic(sec, beam.sid.nq, auto)
    return BeamBodySpec(name, position, rotation, {}, beam=beam, second_order=bool(beam.second_order),
                        initial_q=q0, initial_qd=qd0)


def _parse_beam(sec: Section, table: dict, sim: SimulationSpec):
    from flexsim.beam.parse import parse_beam_body

    try:
        return parse_beam_body(table, path=sec.path, key=sec.key, second_order=sim.second_order)
    except ModelFileError:
        raise
    except FlexsimError as exc:
        raise sec.error(f"invalid beam: {exc}") from None


# --------------------------------------------------------------------- references
def _body_ref(sec: Section, key: str, bodies, allow_world: bool = True) -> str:
    name = sec.string(key)
    if name == "world" and allow_world:
        return name
    if name not in bodies:
        choices = (["world"] if allow_world else []) + list(bodies)
        raise sec.error(f"no body {name!r}{did_you_mean(name, choices)} (bodies: {', '.join(choices)})", key)
    return name


def _frame_ref(sec: Section, key: str, body: str, bodies, world) -> str:
    name = sec.string(key, "origin")
    choices = tuple(world) if body == "world" else bodies[body].frame_names()
    if name not in choices:
        shown = ", ".join(choices[:20]) + (" ..." if len(choices) > 20 else "")
        raise sec.error(f"body {body!r} has no frame {name!r}{did_you_mean(name, choices)} "
                        f"(frames: {shown})", key)
    return name


def _first_exact(t: JointType) -> bool:
    return t.first_exact


def _has_friction(t: JointType) -> bool:
    return t.friction is not None


def _joint_ref(sec: Section, joints, accepts, key: str = "joint",
               allow_driven: bool = False) -> JointSpec:
    """The joint that ``sec[key]`` names; its type's record must pass ``accepts``."""
    name = sec.string(key)
    if name not in joints:
        raise sec.error(f"no joint {name!r}{did_you_mean(name, joints)} (joints: {', '.join(joints) or 'none'})",
                        key)
    joint = joints[name]
    if not accepts(JOINT_TYPES[joint.type]):
        types = types_where(accepts)
        raise sec.error(f"joint {name!r} is {joint.type}; expected a {' or '.join(types)} joint", key)
    if joint.drive is not None and not allow_driven:
        raise sec.error(f"joint {name!r} is driven (its coordinate is prescribed), so this element "
                        "would have no effect on the motion", key)
    return joint


# --------------------------------------------------------------------- joints
def parse_joint(sec: Section, bodies, world) -> JointSpec:
    """``[joints.NAME]``."""
    sec.check_keys(JOINT_KEYS, required=("type", "body1", "body2"))
    jtype = sec.string("type", choices=tuple(JOINT_TYPES))
    kind = JOINT_TYPES[jtype]
    name = sec.key.split(".", 1)[1]
    body1 = _body_ref(sec, "body1", bodies)
    body2 = _body_ref(sec, "body2", bodies)
    if body1 == body2:
        raise sec.error(f"body1 and body2 are both {body1!r}; a joint connects two different bodies", "body2")
    frame1 = _frame_ref(sec, "frame1", body1, bodies, world)
    frame2 = _frame_ref(sec, "frame2", body2, bodies, world)
    for key, needed in (("axis", kind.axis), ("axis2", kind.axis2)):
        if key in sec and not needed:
            raise sec.error(f"a {jtype} joint has no {key}", key)
        if key not in sec and needed:
            raise sec.error(f"a {jtype} joint needs {key} = [x, y, z]", key)
    axis = sec.axis("axis", None)
    axis2 = sec.axis("axis2", None)
    parameters = _joint_parameters(sec, kind)
    ndof = kind.ndof
    drive = None
    if "drive" in sec:
        if not kind.drivable:
            drivable = ", ".join(types_where(lambda t: t.drivable))
            raise sec.error(f"a {jtype} joint cannot be driven (only {drivable})", "drive")
        if "initial" in sec:
            raise sec.error("a driven joint takes its initial position and velocity from the drive; "
                            "remove 'initial'", "initial")
        drive = parse_function(sec.table("drive"), drive=True)
        position = np.array([drive.value(0.0)])
        velocity = np.array([drive.derivative(0.0)])
    else:
        position, velocity = _initial(sec.table("initial", None), jtype, ndof)
    return JointSpec(name, jtype, body1, frame1, body2, frame2, axis, axis2, position, velocity, drive,
                     parameters)


def _joint_parameters(sec: Section, kind: JointType) -> dict[str, float]:
    """The scalar parameters of the joint's type (finite, nonzero); another type's are refused."""
    known = {p.name for p in kind.parameters}
    for key in sorted({p.name for t in JOINT_TYPES.values() for p in t.parameters} - known):
        if key in sec:
            raise sec.error(f"a {kind.name} joint has no {key}", key)
    out = {}
    for par in kind.parameters:
        if par.name not in sec:
            raise sec.error(f"a {kind.name} joint needs {par.name} = ... in {par.unit} ({par.meaning})",
                            par.name)
        value = sec.number(par.name, unit=par.unit)
        if value == 0.0:
            raise sec.error(f"expected a nonzero {par.name} in {par.unit} ({par.meaning}), got 0", par.name)
        out[par.name] = value
    return out


def _initial(sec: Section | None, jtype: str, ndof: int) -> tuple[np.ndarray, np.ndarray]:
    if sec is None:
        # not given: empty arrays, so that the assembly imposes no targets (zeros would bend
        # a flexible body that closes a loop)
        return np.zeros(0), np.zeros(0)
    if ndof == 0:
        raise sec.error("a fixed joint has no coordinates to initialize")
    sec.check_keys(("position", "velocity"))
    names = ", ".join(JOINT_TYPES[jtype].coordinate_names)
    values = []
    for key in ("position", "velocity"):
        if key not in sec:
            values.append(np.zeros(ndof))
            continue
        raw = sec.raw(key, 0.0)
        if isinstance(raw, list):
            values.append(sec.array(key, shape=(ndof,), form=f"{ndof} values ({names})"))
        elif ndof == 1:
            values.append(np.array([sec.number(key, 0.0)]))
        else:
            raise sec.error(f"a {jtype} joint has {ndof} coordinates: expected [{names}]", key)
    return values[0], values[1]


# --------------------------------------------------------------------- functions
def parse_function(sec: Section, *, drive: bool) -> tf.TimeFunction:
    """A time function table: ``{ type = ..., ... }`` (drives of position, or loads)."""
    unit = "rad or m" if drive else "N or N m"
    level = "position" if drive else "value"
    ftypes = ("constant_speed", "smooth_start", "table", "harmonic", "ramp", "constant") if drive else \
        ("constant", "ramp", "harmonic", "table", "smooth_start", "hold", "input")
    ftype = sec.string("type", choices=ftypes)
    keys = {
        "constant": ("value",),
        "constant_speed": ("speed", "position"),
        "ramp": ("slope", "t0", "offset"),
        "harmonic": ("amplitude", "frequency", "phase", "offset"),
        "table": ("time", level),
        "smooth_start": ("speed", "ramp_time", "position", "t0") if drive else ("value", "ramp_time", "t0"),
        "hold": ("time", "value"),
        "input": ("name", "default"),
    }[ftype]
    required = {"constant": ("value",), "constant_speed": ("speed",), "ramp": ("slope",),
                "harmonic": ("amplitude", "frequency"), "table": ("time", level),
                "smooth_start": ("speed" if drive else "value", "ramp_time"),
                "hold": ("time", "value"), "input": ("name",)}[ftype]
    sec.check_keys(("type",) + keys, required=required)
    if ftype == "constant":
        return tf.Constant(sec.number("value", unit=unit))
    if ftype == "constant_speed":
        return tf.ConstantSpeed(sec.number("speed", unit=f"({unit})/s"), sec.number("position", 0.0, unit=unit))
    if ftype == "ramp":
        return tf.Ramp(sec.number("slope", unit=f"({unit})/s"), sec.number("t0", 0.0, unit="s"),
                       sec.number("offset", 0.0, unit=unit))
    if ftype == "harmonic":
        return tf.Harmonic(sec.number("amplitude", unit=unit), sec.number("frequency", unit="Hz", nonnegative=True),
                           sec.number("phase", 0.0, unit="rad"), sec.number("offset", 0.0, unit=unit))
    if ftype in ("hold", "input"):
        return controls.parse_hold_or_input(sec, ftype, unit)
    if ftype == "table":
        time = sec.array("time", shape=(-1,), unit="s", form="a list of times")
        values = sec.array(level, shape=(len(time),), unit=unit, form=f"{len(time)} values (one per time)")
        if len(time) < 2:
            raise sec.error("a table needs at least 2 points", "time")
        if np.any(np.diff(time) <= 0.0):
            raise sec.error("times must be strictly increasing", "time")
        return tf.Table(time, values)
    ramp_time = sec.number("ramp_time", unit="s", positive=True)
    t0 = sec.number("t0", 0.0, unit="s")
    if drive:
        return tf.SmoothStart(sec.number("speed", unit=f"({unit})/s"), ramp_time,
                              sec.number("position", 0.0, unit=unit), t0)
    return tf.SmoothStep(sec.number("value", unit=unit), ramp_time, t0)


# --------------------------------------------------------------------- forces
def parse_force(sec: Section, bodies, world, joints):
    """``[forces.NAME]`` of any type."""
    ftype = sec.string("type", choices=FORCE_TYPES)
    name = sec.key.split(".", 1)[1]
    if ftype == "spring_damper":
        sec.check_keys(("type", "body1", "frame1", "body2", "frame2", "stiffness", "damping", "length"),
                       required=("body1", "body2"))
        body1, body2 = _body_ref(sec, "body1", bodies), _body_ref(sec, "body2", bodies)
        if body1 == body2:
            raise sec.error(f"body1 and body2 are both {body1!r}", "body2")
        return SpringDamperSpec(
            name, body1, _frame_ref(sec, "frame1", body1, bodies, world),
            body2, _frame_ref(sec, "frame2", body2, bodies, world),
            stiffness=sec.number("stiffness", 0.0, unit="N/m", nonnegative=True),
            damping=sec.number("damping", 0.0, unit="N s/m", nonnegative=True),
            length=sec.number("length", 0.0, unit="m", nonnegative=True))
    if ftype == "joint_spring_damper":
        sec.check_keys(("type", "joint", "stiffness", "damping", "offset"), required=("joint",))
        joint = _joint_ref(sec, joints, _first_exact)
        return JointSpringDamperSpec(
            name, joint.name, sec.number("stiffness", 0.0, unit="N/m or N m/rad", nonnegative=True),
            sec.number("damping", 0.0, unit="N s/m or N m s/rad", nonnegative=True),
            sec.number("offset", 0.0, unit="m or rad"))
    if ftype == "bump_stop":
        return _bump_stop(sec, name, joints)
    if ftype == "friction":
        return _friction(sec, name, joints)
    if ftype == "joint_force":
        return _joint_force(sec, name, joints)
    if ftype == "pid":
        return controls.parse_pid(sec, name, joints, _joint_ref, parse_function)
    if ftype == "python":
        return controls.parse_python_force(sec, name, bodies, world, joints, _joint_ref, _body_ref,
                                           _frame_ref)
    sec.check_keys(("type", "body", "frame", "direction", "resolved_in", "function"),
                   required=("body", "direction", "function"))
    body = _body_ref(sec, "body", bodies, allow_world=False)
    return LoadSpec(name, ftype, body, _frame_ref(sec, "frame", body, bodies, world),
                    sec.axis("direction"), sec.string("resolved_in", "world", choices=("world", "body")),
                    parse_function(sec.table("function"), drive=False))


def _bump_stop(sec: Section, name: str, joints) -> BumpStopSpec:
    sec.check_keys(("type", "joint", "lower", "upper", "stiffness", "damping", "exponent"),
                   required=("joint", "stiffness"))
    joint = _joint_ref(sec, joints, _first_exact)
    lower = sec.number("lower", -float("inf"), unit="m or rad", allow_inf=True)
    upper = sec.number("upper", float("inf"), unit="m or rad", allow_inf=True)
    if not lower < upper:
        raise sec.error(f"expected lower < upper, got lower = {lower}, upper = {upper}", "upper")
    if np.isinf(lower) and np.isinf(upper):
        raise sec.error("give at least one finite limit (lower or upper)", "lower")
    return BumpStopSpec(name, joint.name, lower, upper,
                        stiffness=sec.number("stiffness", unit="N/m^e or N m/rad^e", positive=True),
                        damping=sec.number("damping", 0.0, unit="N s/m or N m s/rad", nonnegative=True),
                        exponent=sec.number("exponent", 1.0, positive=True))


def _joint_force(sec: Section, name: str, joints) -> JointForceSpec:
    sec.check_keys(("type", "joint", "argument", "period", "function", "argument_speed"),
                   required=("joint", "function"))
    joint = _joint_ref(sec, joints, _first_exact)
    argument = joint.name
    if "argument" in sec:
        argument = _joint_ref(sec, joints, _first_exact, key="argument",
                              allow_driven=True).name
    period = None
    if "period" in sec:
        period = sec.number("period", unit="m or rad", positive=True)
    speed = sec.number("argument_speed", unit="rad/s or m/s", positive=True) if "argument_speed" in sec else None
    return JointForceSpec(name, joint.name, argument,
                          parse_function(sec.table("function"), drive=False), period, speed)


def _friction(sec: Section, name: str, joints) -> FrictionSpec:
    sec.check_keys(("type", "joint", "coefficient", "force", "v_reg", "radius"), required=("joint",))
    joint = _joint_ref(sec, joints, _has_friction)
    coefficient = sec.number("coefficient", 0.0, nonnegative=True)
    force = sec.number("force", 0.0, unit="N or N m", nonnegative=True)
    if coefficient == 0.0 and force == 0.0:
        raise sec.error("give a friction coefficient > 0 or a Coulomb force > 0", "coefficient")
    radius = None
    pin = JOINT_TYPES[joint.type].friction == "pin"
    if pin and coefficient > 0.0:
        if "radius" not in sec:
            raise sec.error(f"friction with a coefficient in a {joint.type} joint needs the pin radius "
                            "radius = ... in m (torque = coefficient * |reaction| * radius)", "radius")
        radius = sec.number("radius", unit="m", positive=True)
    elif "radius" in sec:
        raise sec.error("radius is only used with a coefficient on a pin joint ("
                        + ", ".join(types_where(lambda t: t.friction == "pin")) + ")",
                        "radius")
    return FrictionSpec(name, joint.name, coefficient, force,
                        sec.number("v_reg", 1e-3, unit="m/s or rad/s", nonnegative=True), radius)
