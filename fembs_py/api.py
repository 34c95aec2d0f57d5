"""The Python entry point of ``fembs``: ``fembs_py.reduce(mesh, ...)`` and the SID file functions.

:func:`reduce` is ``fembs reduce`` as a call: the command line builds its options through
it (``cli/fembs_reduce.py``), so both take the same options with the same defaults and the
same checks. It returns the SID and the validation table and writes a file only when
``output=`` is given.
"""

from __future__ import annotations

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
    import dataclasses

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
