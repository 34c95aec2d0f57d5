"""Glue: run the geometric-stiffness and FRM stages on a ``fembs_py.reduction`` result.

The reduction's model space is its ``u_bar`` (independent solid DOFs, then the masters);
``coupling.T`` maps it to ``u_full = [solid DOFs; master DOFs]``, whose first 3n rows are
the solid nodal displacements the stresses need.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Sequence

import numpy as np

from ..errors import ReductionError
from ..sid.model import SID
from .loadcases import LoadCaseSet, compute_load_cases
from .sidterms import add_geometric_stiffness
from .structure import Condensation, StaticSolver, StructureModel


def structure_from_reduction(red) -> StructureModel:
    """The :class:`StructureModel` of a ``fembs_py.reduction.reduce.Reduction``."""
    fe, cpl = red.fe, red.coupling
    return StructureModel(
        K=red.K_bar, M=red.M_bar, points=fe.mesh.points, cells=fe.mesh.tets,
        lam=np.asarray(fe.lam, float), mu=np.asarray(fe.mu, float),
        interfaces={i.name: cpl.master_bar(i.name) for i in cpl.interfaces},
        master_points={i.name: np.asarray(i.position, float) for i in cpl.interfaces},
        T=cpl.T[: cpl.n_solid].tocsr(), M_solid=fe.M, origin=np.asarray(red.frame_origin, float),
    )


def structure_from_fe(fe, *, frame: str = "free", coupling: str = "rbe2") -> StructureModel:
    """The :class:`StructureModel` of an assembled ``FEModel`` without a reduction (for
    ``fembs validate``): the same couplings and frame origin as ``reduce_model`` uses."""
    from ..reduction.coupling import build_coupling

    cpl = build_coupling(fe.mesh, coupling)
    names = [i.name for i in cpl.interfaces]
    if frame != "free" and frame not in names:
        raise ReductionError(f"unknown frame {frame!r}: expected 'free' or one of the interfaces {names}")
    origin = np.zeros(3) if frame == "free" else cpl.interfaces[cpl.index(frame)].position
    return StructureModel(
        K=cpl.project(fe.K), M=cpl.project(fe.M), points=fe.mesh.points, cells=fe.mesh.tets,
        lam=np.asarray(fe.lam, float), mu=np.asarray(fe.mu, float),
        interfaces={i.name: cpl.master_bar(i.name) for i in cpl.interfaces},
        master_points={i.name: np.asarray(i.position, float) for i in cpl.interfaces},
        T=cpl.T[: cpl.n_solid].tocsr(), M_solid=fe.M, origin=np.asarray(origin, float),
    )


def static_solver(red, structure: StructureModel | None = None) -> StaticSolver:
    """A :class:`StaticSolver` for the reduction's frame that reuses its K_ii factorization."""
    structure = structure or structure_from_reduction(red)
    cb = red.cb
    cond = Condensation(cb.V[:, : cb.nb], cb.K[: cb.nb, : cb.nb], cb.factor)
    return StaticSolver(structure, frame=frame_of(red), condensation=cond)


def frame_of(red) -> str | None:
    """The held interface of a reduction, or None for a free frame."""
    return None if red.frame == "free" else red.frame


def geometric_load_cases(red, modes: np.ndarray | None = None, *, structure: StructureModel | None = None,
                         moments: bool = True, centrifugal: bool = True,
                         acceleration: bool = True) -> LoadCaseSet:
    """All unit load cases of a reduction projected on its modes (or on ``modes``, (n_bar, nq))."""
    structure = structure or structure_from_reduction(red)
    modes = red.modes_bar if modes is None else modes
    t = time.perf_counter()
    out = compute_load_cases(structure, modes, frame=frame_of(red), moments=moments,
                             centrifugal=centrifugal, acceleration=acceleration,
                             solver=static_solver(red, structure))
    red.timings["geometric stiffness"] = time.perf_counter() - t
    return out


def with_geometric_stiffness(red, sid: SID, **options) -> SID:
    """``sid`` (built from ``red``'s modes) plus the geometric stiffness of all unit load cases."""
    cases = geometric_load_cases(red, **options)
    sid = add_geometric_stiffness(sid, cases)
    prov = dict(sid.provenance)
    prov["geometric_stiffness"] = f"{len(cases.cases)} unit load cases, frame {red.frame}"
    return dataclasses.replace(sid, provenance=prov)


def frm_for_reduction(red, specs: Sequence[str], *, structure: StructureModel | None = None,
                      shift_hz: float | None = None, cutoff_hz: float | None = None,
                      f_interest: tuple[float, float] | None = None):
    """Frequency-response modes for ``--frm`` specs ("INTERFACE[:DIRS]") on a reduction."""
    from ..frm import frequency_response_modes, parse_frm_spec

    structure = structure or structure_from_reduction(red)
    loads: dict[str, tuple[str, ...]] = {}
    for spec in specs:
        name, dirs = parse_frm_spec(spec)
        loads[name] = tuple(dict.fromkeys(loads.get(name, ()) + dirs))
    names = [f"eigenmode {k + 1}: {f:.6g} Hz" for k, f in enumerate(red.frequencies)]
    t = time.perf_counter()
    out = frequency_response_modes(structure, red.modes_bar, loads, frame=frame_of(red), names=names,
                                   shift_hz=shift_hz, cutoff_hz=cutoff_hz, f_interest=f_interest)
    red.timings["frequency response modes"] = time.perf_counter() - t
    return out


def reduction_with_modes(red, frm) -> object:
    """A copy of ``red`` whose kept modes are the FRM-enriched basis ``frm.modes``.

    The enriched modes are not in the span of the Craig-Bampton basis, so the copy's
    basis is ``cb.V = [constraint modes, enriched modes]`` with ``X = [0; I]`` (the
    constraint modes stay, so their K_ii factorization remains usable); everything
    computed from ``modes_bar`` (SID terms, validation) then sees the enriched modes.
    Rename the SID's modes with ``frm.names`` afterwards.
    """
    nq = frm.modes.shape[1]
    nb = red.cb.nb
    v = np.hstack([red.cb.V[:, :nb], frm.modes])
    kr = v.T @ (red.K_bar @ v)
    mr = v.T @ (red.M_bar @ v)
    cb = dataclasses.replace(red.cb, V=v, K=0.5 * (kr + kr.T), M=0.5 * (mr + mr.T))
    x = np.vstack([np.zeros((nb, nq)), np.eye(nq)])
    return dataclasses.replace(red, cb=cb, X=x, omega=2 * np.pi * np.asarray(frm.frequencies))


def rename_modes(sid: SID, names: Sequence[str]) -> SID:
    """``sid`` with new ``ielastq`` names (e.g. the FRM names)."""
    return dataclasses.replace(sid, ielastq=tuple(names))


def apply_frm(red, specs: Sequence[str], *, shift_hz: float | None = None, cutoff_hz: float | None = None):
    """``--frm`` on a reduction: (enriched reduction, FRMResult); (red, None) without specs."""
    if not specs:
        return red, None
    res = frm_for_reduction(red, specs, shift_hz=shift_hz, cutoff_hz=cutoff_hz)
    return reduction_with_modes(red, res), res


def finish_sid(red, sid: SID, *, frm=None, geometric_stiffness: bool = False) -> SID:
    """The SID built from ``red`` with the FRM names and (``--geometric-stiffness``) the
    load cases projected on the same modes."""
    if frm is not None:
        sid = rename_modes(sid, frm.names)
    if geometric_stiffness:
        sid = with_geometric_stiffness(red, sid)
    return sid
