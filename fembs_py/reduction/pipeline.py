"""``fembs reduce`` as a library call: mesh file -> FE -> CB -> SID (-> file)."""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ..errors import ReductionError
from ..fe.model import FEModel, build_fe_model
from ..mesh.read import read_mesh
from ..sid.model import SID
from .reduce import Reduction, ReductionOptions, reduce_model
from .sid_build import build_sid
from .solver import dense_blas_threads
from .validate import ValidationReport, validate_reduction

if TYPE_CHECKING:
    from ..frm import FRMResult

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class ReduceResult:
    """Everything ``fembs reduce`` produced; ``timings`` maps stage -> wall time [s].

    ``reduction`` is the one the SID was built from: with ``--frm`` its kept modes are
    the FRM-enriched basis, and ``frm`` says which mode is which.
    """

    sid: SID
    reduction: Reduction
    validation: ValidationReport | None
    timings: dict = field(default_factory=dict)
    frm: "FRMResult | None" = None


@dense_blas_threads()
def run_reduce(mesh_path: str | Path, *, material: str | None = None, order: int | None = None,
               options: ReductionOptions = ReductionOptions(), damping: float = 0.0,
               output_nodes: int = 0, validate: bool = True, surface: bool = True,
               output: str | Path | None = None,
               progress: Callable[[str], None] | None = None,
               frm: Sequence[str] = (), frm_shift: float | None = None, cutoff: float | None = None,
               geometric_stiffness: bool = False, units: str = "m-kg-s") -> ReduceResult:
    """Read, assemble, reduce, build the SID, validate and (if ``output``) write it.

    Parameters
    ----------
    mesh_path
        ``.msh``, ``.inp`` or ``.bdf`` mesh.
    material, order
        See :func:`fembs_py.fe.build_fe_model`.
    options
        Mode selection, frame, coupling.
    damping
        Modal damping ratio for De.
    output_nodes
        Extra spread-out surface nodes in the SID.
    validate
        Compare with the full FE model and store the table in the SID.
    output
        Write the SID there (format from the suffix) if given.
    progress
        Called with each stage's name before it starts.
    frm
        ``--frm`` specs ``"INTERFACE[:DIRS]"`` (DIRS a comma-separated subset of
        x, y, z, rx, ry, rz): frequency-response modes added to the kept eigenmodes
        before validation and SID terms (docs/frm.md).
    frm_shift
        Shift W / (2 pi) [Hz] of the FRM solves; default half the lowest kept frequency.
    cutoff
        Keep FRMs up to this frequency [Hz]; default 5x the highest kept eigenfrequency.
    geometric_stiffness
        Add the unit load cases' geometric stiffness as order-1 SID terms
        (docs/geometric-stiffness.md), projected on the same (enriched) modes.
    units
        Unit system of the mesh file (``m-kg-s``, ``mm-t-s``, ``mm-kg-ms``); the file and an
        ``E,NU,RHO`` ``material`` are converted to SI at import; the SID is SI.
    """
    note = progress or (lambda s: None)
    timings: dict[str, float] = {}

    def stage(name: str, fn, *a, **k):
        note(name)
        t = time.perf_counter()
        out = fn(*a, **k)
        timings[name] = time.perf_counter() - t
        return out

    if output is not None:  # fail before the work, not at the final write
        from ..files import check_output_path
        from ..sid.io import format_of

        format_of(output)
        check_output_path(output)
    # --- meshes and decks from other codes (docs/fembs-reduce.md): units, deck materials
    from ..fe.materials import material_in_units
    from ..mesh.read import unit_factors

    _, stress, density = unit_factors(units)
    material = material_in_units(material, stress, density)
    mesh = stage("read mesh", read_mesh, mesh_path, units)
    # --- end of the deck block
    if output_nodes:  # before any work: build_sid would find it only after the reduction
        from ..mesh.model import surface_triangles

        available = len(np.unique(surface_triangles(mesh.tets[:, :4])))
        if not 0 <= int(output_nodes) <= available:
            raise ReductionError(f"--nodes {output_nodes}: {mesh_path} has only {available} surface vertex nodes "
                                 "to choose from")
    check_frm_specs(frm, list(mesh.interfaces), options.frame)
    fe: FEModel = stage("assemble", build_fe_model, mesh, material, order)
    red = reduce_model(fe, options, progress=note)
    timings.update(red.timings)
    frm_res = None
    if frm:
        from ..geometric.pipeline import apply_frm

        # before validation and the SID: both must see the enriched modes
        red, frm_res = stage("frequency response modes", apply_frm, red, list(frm), shift_hz=frm_shift,
                             cutoff_hz=cutoff)
    # with FRMs only the eigenmodes' band has full-model counterparts to solve for
    n_freq = None if frm_res is None else int(np.sum(np.asarray(frm_res.kinds) == "eigen"))
    prov = {"element_order": str(fe.mesh.order), "units": units, "reoriented_elements": str(mesh.n_reoriented)}
    rep = None
    if validate:
        try:
            rep = stage("validate", validate_reduction, red, n_freq=n_freq or None)
        except ReductionError as exc:
            # the reduction itself is fine: write the SID, marked as not validated
            log.warning("validation against the full FE model failed (%s); the SID is written without "
                        "a validation table, marked 'not validated'", exc)
            prov["validation"] = f"not validated: {exc}"
    if rep is not None and frm_res is not None:
        rep = eigen_band(rep, frm_res.kinds)
    if frm_res is not None:
        prov.update(frm=" ".join(frm), frm_shift_hz=f"{frm_res.shift:.9g}",
                    frm_cutoff_hz=f"{frm_res.cutoff:.9g}",
                    frm_modes=f"{frm_res.n_frm} FRMs + {len(frm_res.kinds) - frm_res.n_frm} eigenmodes")
    sid = stage("SID terms", build_sid, red, damping=damping, output_nodes=output_nodes, surface=surface,
                validation=rep.as_arrays() if rep else None, provenance=prov)
    if frm_res is not None or geometric_stiffness:
        from ..geometric.pipeline import finish_sid

        # the load cases reuse the K_ii factorization of the Craig-Bampton stage
        sid = stage("geometric stiffness", finish_sid, red, sid, frm=frm_res,
                    geometric_stiffness=geometric_stiffness) if geometric_stiffness else \
            finish_sid(red, sid, frm=frm_res)
    if output is not None:
        from ..sid.io import write_sid

        stage("write", write_sid, output, sid)
    return ReduceResult(sid, red, rep, timings, frm_res)


def check_frm_specs(specs: Sequence[str], interfaces: Sequence[str], frame: str) -> None:
    """Fail early (before any factorization) on a bad ``--frm`` spec.

    Raises
    ------
    ReductionError
        Bad syntax or direction, an interface the mesh lacks, or the held frame interface.
    """
    from ..frm import parse_frm_spec

    for spec in specs:
        name, _ = parse_frm_spec(spec)
        if name not in interfaces:
            raise ReductionError(f"--frm {spec!r}: unknown interface {name!r}; the mesh has {list(interfaces)}")
        if name == frame:
            raise ReductionError(f"--frm {spec!r}: {name!r} is the held frame interface; "
                                 "its loads go straight into the support")


def eigen_band(rep: ValidationReport, kinds: Sequence[str]) -> ValidationReport:
    """The report with its frequency table restricted to the eigenmodes of an FRM basis.

    FRMs are Ritz vectors, not eigenmodes: their frequencies lie above the full model's
    of the same rank by construction and measure nothing. The kept eigenmodes come first
    (Ritz values of the enriched basis bound the lowest full ones from above, and the
    eigenmodes are in the basis), so the band is the first ``n_eigen`` entries.

    Parameters
    ----------
    rep
        Validation of the enriched reduction (one frequency per mode).
    kinds
        ``"eigen"`` or ``"frm"`` per mode, ascending frequency (``FRMResult.kinds``,
        or :func:`mode_kinds` of a SID).
    """
    kinds = np.asarray(kinds)
    n_eig = int(np.sum(kinds == "eigen"))
    if not np.all(kinds[:n_eig] == "eigen"):
        log.warning("FRM basis: an FRM lies below a kept eigenmode; frequency table by rank")
    return dataclasses.replace(rep, f_full=rep.f_full[:n_eig], f_reduced=rep.f_reduced[:n_eig])


def mode_kinds(sid: SID) -> tuple[str, ...]:
    """``"frm"`` for the SID's frequency-response modes (named ``"FRM ..."``), else ``"eigen"``."""
    return tuple("frm" if n.startswith("FRM ") else "eigen" for n in sid.ielastq)


def default_output(mesh_path: str | Path, fmt: str = "h5") -> Path:
    """``mesh.msh`` -> ``mesh.sid.h5`` (or ``mesh.SID_FEM``: the format's output suffix) beside the mesh."""
    from ..sid.io import format_named

    p = Path(mesh_path)
    stem = p.name[: -len(p.suffix)] if p.suffix else p.name
    return p.with_name(stem + format_named(fmt).output_suffix)


def peak_memory_mb() -> float:
    """Peak resident memory of this process [MB] (Linux ru_maxrss is in kB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


__all__ = ["ReduceResult", "run_reduce", "eigen_band", "mode_kinds", "check_frm_specs", "default_output", "peak_memory_mb"]
