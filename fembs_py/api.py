"""The Python entry point of ``fembs``: ``fembs_py.reduce(mesh, ...)`` and the SID file functions.

:func:`reduce` is ``fembs reduce`` as a call: the command line builds its options through
it (``cli/fembs_reduce.py``), so both take the same options with the same defaults and the
same checks. It returns the SID and the validation table and writes a file only when
``output=`` is given.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from fembs_py.errors import FembsError

if TYPE_CHECKING:
    from fembs_py.reduction.pipeline import ReduceResult
    from fembs_py.sid.check import ConsistencyReport
    from fembs_py.sid.model import SID

#: Defaults of :func:`reduce` that the command line shows as its own.
FRAME = "free"
COUPLING = "rbe2"
UNITS = "m-kg-s"
DAMPING = 0.0
NODES = 0
BASIS = "krylov"


def option_name(name: str) -> str:
    """How :func:`reduce` names keyword ``name`` in its messages (``fmax=``)."""
    return f"{name}="


def flag_name(name: str) -> str:
    """How ``fembs reduce`` names it (``--fmax``, ``--fixed-modes``)."""
    return "--" + name.replace("_", "-")


def check_numbers(*, modes=None, fmax=None, damping=DAMPING, nodes=NODES, fixed_modes=None, cutoff=None,
                  frm_shift=None, frm: Sequence[str] = (), spell: Callable[[str], str] = option_name) -> None:
    """Reject option values that would fail deep inside the reduction or give a silent wrong answer.

    Parameters
    ----------
    spell
        Names an option in the message (:func:`option_name`, or :func:`flag_name` for the
        command line).

    Raises
    ------
    FembsError
        Naming the option, the expected range and the value.
    """
    finite = math.isfinite
    if fmax is not None and not (finite(fmax) and fmax > 0):
        raise FembsError(f"{spell('fmax')} must be a positive, finite frequency in Hz, got {fmax}")
    if modes is not None and modes < 1:
        raise FembsError(f"{spell('modes')} must be a positive number of modes, got {modes}")
    # a ratio above 1 is overcritical: almost always a percentage typed as a number (2 for 2 %)
    if not (finite(damping) and 0 <= damping <= 1):
        raise FembsError(f"{spell('damping')} is a modal damping ratio zeta (0.02 = 2 % of critical); expected "
                         f"0 <= zeta <= 1, got {damping}")
    if nodes < 0:
        raise FembsError(f"{spell('nodes')} must be a count >= 0, got {nodes}")
    if fixed_modes is not None and fixed_modes < 1:
        raise FembsError(f"{spell('fixed_modes')} must be a positive number of interior vectors, got {fixed_modes}")
    for name, v in (("cutoff", cutoff), ("frm_shift", frm_shift)):
        if v is not None and not (finite(v) and (v >= 0 if name == "frm_shift" else v > 0)):
            raise FembsError(f"{spell(name)} must be a {'non-negative' if name == 'frm_shift' else 'positive'} "
                             f"frequency in Hz, got {v}")
        if v is not None and not frm:
            raise FembsError(f"{spell(name)} needs {spell('frm')} INTERFACE[:DIRS]")


def reduce(mesh: str | os.PathLike, *, modes: int | None = None, fmax: float | None = None,
           frame: str = FRAME, frm: Sequence[str] = (), geometric_stiffness: bool = False,
           material: str | None = None, units: str = UNITS, coupling: str | Sequence[str] = COUPLING,
           nodes: int = NODES, damping: float = DAMPING, order: int | None = None,
           fixed_modes: int | None = None, cutoff: float | None = None, frm_shift: float | None = None,
           basis: str = BASIS, validate: bool = True, surface: bool = True,
           output: str | os.PathLike | None = None, progress: Callable[[str], None] | None = None) -> "ReduceResult":
    """Reduce a solid tet mesh to a SID: ``fembs reduce`` as a call (docs/fembs-reduce.md).

    Parameters
    ----------
    mesh
        ``.msh`` (gmsh), ``.inp`` (Abaqus) or ``.bdf`` (Nastran) file with the interfaces as
        named groups.
    modes, fmax
        Number of elastic modes to keep (default 10), or every mode up to ``fmax`` [Hz];
        not both.
    frame
        ``"free"`` (free-free modes, mean axes) or an interface name (modes clamped there).
    frm
        Frequency-response modes for unit loads at interfaces: ``["tip", "root:x,y"]``
        (``INTERFACE[:DIRS]``, DIRS a subset of x, y, z, rx, ry, rz; docs/frm.md).
    geometric_stiffness
        Add the unit load cases' geometric stiffness (stress stiffening) to the SID.
    material
        ``"steel"``, ``"aluminium"``, ``"titanium"`` or ``"E,NU,RHO"`` (in ``units``);
        default: the deck's materials, else the mesh's ``material:<name>`` groups.
    units
        Unit system of the mesh file: ``"m-kg-s"``, ``"mm-t-s"`` or ``"mm-kg-ms"``; the SID is SI.
    coupling
        ``"rbe2"`` (rigid spider) or ``"rbe3"`` (distributing), for every interface without a
        deck coupling, or per interface ``"tip=rbe3"``; several as a list or comma-separated.
    nodes
        Number of spread-out surface nodes added as SID output nodes.
    damping
        Modal damping ratio zeta [-] of De (0 <= zeta <= 1).
    order
        Element order 1 (tet4) or 2 (tet10); default: the mesh's.
    fixed_modes
        Interior Craig-Bampton basis size; default max(30, 4 x modes).
    basis
        Interior basis of the Craig-Bampton step: ``"krylov"`` (grown until the kept band has
        converged) where the installed reduction offers others (``"hcb"``: ``fixed_modes``
        fixed-interface normal modes, then required).
    cutoff, frm_shift
        Keep FRMs up to ``cutoff`` [Hz] (default 5x the highest kept eigenfrequency); shift
        [Hz] of the FRM solves (default half the lowest kept eigenfrequency). Need ``frm``.
    validate
        Compare with the full FE model (frequencies, static deflections); the table goes into
        the result and the SID.
    surface
        Store the surface mesh (for animation) in the SID.
    output
        Write the SID there (``.sid.h5`` or ``.SID_FEM``, from the suffix), atomically; default:
        write nothing.
    progress
        Called with each stage's name before it starts.

    Returns
    -------
    ReduceResult
        ``.sid`` (the :class:`~fembs_py.sid.model.SID`), ``.validation`` (the comparison with
        the full model, or None), ``.reduction``, ``.frm``, ``.timings`` [s].

    Raises
    ------
    FembsError
        An unreadable mesh, a bad option (named), an output that may not be written; checked
        before the expensive work.
    """
    plan = reduce_plan(mesh, modes=modes, fmax=fmax, frame=frame, frm=frm,
                       geometric_stiffness=geometric_stiffness, material=material, units=units,
                       coupling=coupling, nodes=nodes, damping=damping, order=order, fixed_modes=fixed_modes,
                       cutoff=cutoff, frm_shift=frm_shift, basis=basis, validate=validate, surface=surface)
    if output is not None:
        from fembs_py.sid.io import check_sid_output

        check_sid_output(output, {mesh: "the mesh file"})
    from fembs_py.reduction.pipeline import run_reduce

    return run_reduce(mesh, **plan, output=None if output is None else str(output), progress=progress)


def reduce_plan(mesh: str | os.PathLike, *, modes: int | None = None, fmax: float | None = None,
                frame: str = FRAME, frm: Sequence[str] = (), geometric_stiffness: bool = False,
                material: str | None = None, units: str = UNITS, coupling: str | Sequence[str] = COUPLING,
                nodes: int = NODES, damping: float = DAMPING, order: int | None = None,
                fixed_modes: int | None = None, cutoff: float | None = None, frm_shift: float | None = None,
                basis: str = BASIS, validate: bool = True, surface: bool = True,
                spell: Callable[[str], str] = option_name) -> dict:
    """The checked keyword arguments of :func:`fembs_py.reduction.pipeline.run_reduce` for the
    options of :func:`reduce` (the one place that turns them into a reduction; ``fembs reduce``
    calls it with ``spell=flag_name``).

    Raises
    ------
    FembsError
        An unreadable mesh or a bad option, named by ``spell``, before any work.
    """
    from fembs_py.reduction.coupling import parse_coupling_spec
    from fembs_py.reduction.reduce import DEFAULT_MODES, ReductionOptions

    if not os.path.isfile(mesh):
        from fembs_py.mesh.read import read_mesh

        read_mesh(mesh)  # raises the reader's 'no such mesh file' / 'is a directory' error
    if modes is not None and fmax is not None:
        raise FembsError(f"give {spell('modes')} or {spell('fmax')}, not both")
    check_numbers(modes=modes, fmax=fmax, damping=damping, nodes=nodes, fixed_modes=fixed_modes,
                  cutoff=cutoff, frm_shift=frm_shift, frm=frm, spell=spell)
    extra = {"basis": basis} if "basis" in {f.name for f in dataclasses.fields(ReductionOptions)} else {}
    if basis != BASIS and not extra:
        raise FembsError(f"{spell('basis')} {basis}: this installation's reduction has only the {BASIS!r} basis")
    if basis == "hcb" and fixed_modes is None:
        raise FembsError(f"{spell('basis')} hcb needs {spell('fixed_modes')} N (the number of fixed-interface "
                         "normal modes)")
    default_modes = None if basis == "hcb" else DEFAULT_MODES  # hcb: every mode of its basis
    modes = None if fmax is not None else (default_modes if modes is None else modes)
    coupling = coupling if isinstance(coupling, str) else ",".join(coupling) or COUPLING
    parse_coupling_spec(coupling)  # a bad coupling fails before any work
    opts = ReductionOptions(modes=modes, fmax=fmax, frame=frame, coupling=coupling, n_fixed=fixed_modes, **extra)
    return dict(material=material, order=order, options=opts, damping=damping, output_nodes=nodes,
                validate=validate, surface=surface, frm=list(frm), frm_shift=frm_shift, cutoff=cutoff,
                geometric_stiffness=geometric_stiffness, units=units)


def read_sid(path: str | os.PathLike, **layouts) -> "SID":
    """Read a SID file (``.sid.h5`` or ``.SID_FEM``); see :func:`fembs_py.sid.io.read_sid`."""
    from fembs_py.sid.io import read_sid as _read

    return _read(path, **layouts)


def write_sid(path: str | os.PathLike, sid: "SID", **options) -> None:
    """Write ``sid`` to ``path`` (format from the suffix), atomically; see
    :func:`fembs_py.sid.io.write_sid`."""
    from fembs_py.sid.io import write_sid as _write

    _write(path, sid, **options)


def check_sid(sid: "SID | str | os.PathLike", rtol: float | None = None) -> "ConsistencyReport":
    """The consistency relations of a SID (``fembs info --check``): a SID or a SID file.

    Parameters
    ----------
    rtol
        Relative tolerance of a pass; default that of :func:`fembs_py.sid.check.check_consistency`.

    Returns
    -------
    ConsistencyReport
        ``.ok``, ``.failed`` and one row per relation.
    """
    from fembs_py.sid.check import check_consistency

    if isinstance(sid, (str, os.PathLike)):
        sid = read_sid(Path(sid))
    return check_consistency(sid) if rtol is None else check_consistency(sid, rtol)


# -- batch reductions: several meshes, several option sets, as tasks (docs/python-api.md) ---------

#: The options of :func:`reduce` a variant may set, and the kind of value each takes.
REDUCE_OPTIONS: dict[str, str] = {
    "modes": "int", "fmax": "float", "frame": "str", "frm": "list of str", "geometric_stiffness": "bool",
    "material": "str", "units": "str", "coupling": "str or list of str", "nodes": "int", "damping": "float",
    "order": "int", "fixed_modes": "int", "cutoff": "float", "frm_shift": "float", "basis": "str",
    "validate": "bool", "surface": "bool",
}

_KIND_TEXT = {"int": "a whole number", "float": "a number", "str": "a string", "bool": "true or false",
              "list of str": "a list of strings", "str or list of str": "a string or a list of strings"}


def _fits(kind: str, value) -> bool:
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "bool":
        return isinstance(value, bool)
    strings = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
    if kind == "list of str":
        return strings
    return isinstance(value, str) or (kind == "str or list of str" and strings)


def check_reduce_options(options: dict, where: str, spell: Callable[[str], str] = option_name) -> dict:
    """``options`` (keyword -> value of :func:`reduce`) checked for names and kinds of values.

    Parameters
    ----------
    options
        E.g. one variant of a variants file: ``{"modes": 6, "frm": ["tip"]}``.
    where
        Names the options in a message (``"variants.toml [variants.m6]"``).
    spell
        How an option is named (``modes=``, or ``modes`` in a file).

    Returns
    -------
    dict
        A copy (lists as tuples).

    Raises
    ------
    FembsError
        Naming ``where`` and the key: an unknown option (with the known ones) or a value of
        the wrong kind. The values' ranges are checked by :func:`reduce_plan`.
    """
    if not isinstance(options, dict):
        raise FembsError(f"{where}: expected a table of options, got {options!r}")
    out = {}
    for key, value in options.items():
        kind = REDUCE_OPTIONS.get(key)
        if kind is None:
            raise FembsError(f"{where}: unknown option {spell(key)!r}; expected any of "
                             + ", ".join(REDUCE_OPTIONS))
        if value is not None and not _fits(kind, value):
            raise FembsError(f"{where}: {spell(key)} expects {_KIND_TEXT[kind]}, got {value!r}")
        out[key] = tuple(value) if isinstance(value, list) else value
    return out


def merge_options(common: dict, variant: dict) -> dict:
    """A variant's options over the common ones; a variant giving ``modes`` or ``fmax`` replaces
    the other of the two (they exclude each other)."""
    out = dict(common)
    for key, other in (("modes", "fmax"), ("fmax", "modes")):
        if variant.get(key) is not None and other not in variant:
            out.pop(other, None)
    out.update(variant)
    return out


def read_variants(path: str | os.PathLike) -> dict[str, dict]:
    """The option sets of a variants file: ``[variants.NAME]`` tables of :func:`reduce` options.

    ::

        [variants.m6]
        modes = 6
        [variants.m12-frm]
        modes = 12
        frm = ["tip"]

    Returns
    -------
    dict
        Variant name -> its checked options (:func:`check_reduce_options`), in file order.

    Raises
    ------
    FembsError
        Naming the file and the variant: an unreadable file, no ``[variants]`` table, a name
        that cannot be part of a file name, an unknown key or a value of the wrong kind.
    """
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise FembsError(f"{path}: cannot read the variants file ({exc})") from None
    extra = sorted(set(data) - {"variants"})
    if extra:
        raise FembsError(f"{path}: unknown table or key {extra[0]!r}; a variants file has only [variants.NAME] tables")
    table = data.get("variants")
    if not isinstance(table, dict) or not table:
        raise FembsError(f"{path}: no variants; give one [variants.NAME] table of reduce options per variant")
    return {check_variant_name(name, f"{path} [variants.{name}]"):
            check_reduce_options(opts, f"{path} [variants.{name}]", spell=str) for name, opts in table.items()}


def check_variant_name(name: str, where: str) -> str:
    """A variant's name, which goes into its SID file's name (letters, digits, ``-``, ``_``, ``.``)."""
    if not name or not all(c.isalnum() or c in "-_." for c in name) or name.startswith("."):
        raise FembsError(f"{where}: a variant's name goes into its SID file name: use letters, digits, "
                         f"'-', '_' or '.' (got {name!r})")
    return name


def variant_output(mesh: str | os.PathLike, variant: str | None, output_dir: str | os.PathLike | None = None,
                   fmt: str = "h5") -> Path:
    """Where a batch writes the SID of ``mesh`` under ``variant``: ``<stem>-<variant>.sid.h5``
    beside the mesh, or in ``output_dir``; ``<stem>.sid.h5`` without a variant."""
    from fembs_py.reduction.pipeline import default_output

    out = default_output(mesh, fmt)
    if variant is not None:
        stem = Path(mesh).name[: -len(Path(mesh).suffix)] if Path(mesh).suffix else Path(mesh).name
        out = out.with_name(f"{stem}-{variant}" + out.name[len(stem):])
    return out if output_dir is None else Path(output_dir) / out.name


@dataclasses.dataclass(frozen=True)
class BatchReduction:
    """One reduction of :func:`reduce_many`.

    Attributes
    ----------
    mesh
        The mesh file.
    variant
        The option set's name (None: the common options only).
    output
        The SID file written (``""`` when the reduction failed).
    ok, error
        Whether it succeeded; why not (``"ExceptionType: message"``), else None.
    frequencies
        Eigenfrequencies [Hz] of the kept modes, in the SID's mode order.
    validation_error
        Largest relative frequency error against the full FE model (NaN without validation).
    mass
        Body mass [kg].
    n_dofs
        Degrees of freedom of the full FE model.
    cpu_time, wall_time
        Process CPU time and wall time [s] of the task on its worker.
    machine
        Where it ran (host and CPU model).
    """

    mesh: str
    variant: str | None
    output: str
    ok: bool
    error: str | None
    frequencies: tuple[float, ...] = ()
    validation_error: float = math.nan
    mass: float = math.nan
    n_dofs: int = 0
    cpu_time: float = math.nan
    wall_time: float = math.nan
    machine: str = ""


@dataclasses.dataclass(frozen=True)
class _BatchTask:
    mesh: str
    variant: str | None
    output: str
    options: dict


def _reduce_task(task: _BatchTask) -> dict:
    """One reduction on a worker: the SID into ``task.output``; what the record needs."""
    import numpy as np

    res = reduce(task.mesh, **task.options, output=task.output)
    rep = res.validation
    err = float(np.max(np.abs(rep.frequency_error))) if rep is not None and len(rep.frequency_error) else math.nan
    return {"frequencies": tuple(float(f) for f in res.reduction.frequencies), "validation_error": err,
            "mass": float(res.sid.mass), "n_dofs": int(res.reduction.fe.n_dofs)}


def reduce_many(meshes: str | os.PathLike | Sequence[str | os.PathLike], *,
                variants: "dict[str, dict] | str | os.PathLike | None" = None,
                output_dir: str | os.PathLike | None = None, format: str = "h5", workers: int | None = 1,
                scheduler: str | None = None, progress: bool | None = False,
                **options) -> tuple[BatchReduction, ...]:
    """Reduce several meshes, or one mesh under several option sets, as independent tasks.

    Every (mesh, variant) pair is one reduction as :func:`reduce` does it, writing its SID;
    where the tasks run does not change them (``workers``/``scheduler`` as for the studies,
    docs/distributed.md). A reduction that fails is a record with its reason; the others go on.

    Parameters
    ----------
    meshes
        One mesh file or several.
    variants
        Option sets by name (``{"m6": {"modes": 6}, "frm": {"modes": 6, "frm": ["tip"]}}``)
        or a variants file (:func:`read_variants`); each is applied over ``options``. None:
        one reduction per mesh with ``options``.
    output_dir
        Directory of the SID files (default: beside each mesh); names from
        :func:`variant_output`.
    format
        ``"h5"`` (``.sid.h5``) or another SID format's name.
    workers, scheduler
        1: in this process; N: a LocalCluster of N single-threaded workers; None: one per
        core; ``scheduler``: the address of a running Dask scheduler (then the files must be
        on a file system every worker sees).
    progress
        Draw a progress bar over the tasks on stderr (None: when stderr is a terminal).
    **options
        Keyword arguments of :func:`reduce` common to all (``modes=6``, ``frame="root"``).

    Returns
    -------
    tuple of BatchReduction
        Mesh by mesh, variant by variant in the order given.

    Raises
    ------
    FembsError
        Before any task starts: an unknown option or variant key (named), a bad value
        (:func:`reduce_plan`), an output that may not be written, two reductions writing one
        file, an unreachable scheduler.
    """
    from fembs_py.sid.errors import SIDError
    from fembs_py.sid.io import check_sid_output

    meshes = [str(meshes)] if isinstance(meshes, (str, os.PathLike)) else [str(m) for m in meshes]
    if not meshes:
        raise FembsError("reduce_many: no mesh given")
    common = check_reduce_options(dict(options), "reduce_many")
    if variants is None:
        sets: dict[str | None, dict] = {None: {}}
    elif isinstance(variants, (str, os.PathLike)):
        sets = dict(read_variants(variants))
    else:
        if not isinstance(variants, dict) or not variants:
            raise FembsError(f"variants: expected a dict of option sets by name or a variants file, got {variants!r}")
        sets = {check_variant_name(str(n), f"variants[{n!r}]"): check_reduce_options(v, f"variants[{n!r}]")
                for n, v in variants.items()}
    if output_dir is not None and not Path(output_dir).is_dir():
        raise FembsError(f"output_dir {str(output_dir)!r}: no such directory")
    tasks = []
    for mesh in meshes:
        for name, opts in sets.items():
            merged = merge_options(common, opts)
            reduce_plan(mesh, **merged)  # every option set checked before any task
            out = variant_output(mesh, name, output_dir, format)
            check_sid_output(out, {mesh: "the mesh file"})
            tasks.append(_BatchTask(mesh, name, str(out), merged))
    outs = [t.output for t in tasks]
    twice = sorted({o for o in outs if outs.count(o) > 1})
    if twice:
        raise FembsError(f"two reductions would write the same SID file {twice[0]!r}")
    from batch_tasks import Parallel, TaskPool
    from batch_tasks.errors import TaskError

    try:
        parallel = Parallel(workers=workers, scheduler=scheduler, progress=progress)
    except TaskError as exc:
        raise FembsError(str(exc)) from None
    with TaskPool(parallel, error=FembsError) as pool:
        got = pool.map(_reduce_task, tasks, errors=(FembsError, SIDError, OSError), label="reduce")
    return tuple(BatchReduction(t.mesh, t.variant, t.output if o.ok else "", o.ok, o.error,
                                cpu_time=o.cpu_time, wall_time=o.wall_time, machine=o.machine,
                                **(o.value if o.ok else {})) for t, o in zip(tasks, got))
