"""Assemble the SID data model from a :class:`~fembs_py.reduction.reduce.Reduction`."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import __version__
from ..errors import ReductionError
from ..mesh.model import surface_triangles
from ..sid.model import SID, SurfaceMesh
from .reduce import Reduction
from .sidterms import body_terms, sid_node


def spread_surface_nodes(red: Reduction, count: int) -> np.ndarray:
    """``count`` surface vertex nodes spread out by farthest-point sampling (deterministic)."""
    mesh = red.fe.mesh
    tris = surface_triangles(mesh.tets[:, :4])
    cand = np.unique(tris)
    count = int(count)
    if not 0 <= count <= len(cand):
        raise ReductionError(f"output nodes: {count} asked, expected 0 .. {len(cand)} (the mesh's surface "
                             "vertex nodes)")
    if count == 0:
        return np.zeros(0, dtype=np.int64)
    p = mesh.points[cand]
    first = int(np.argmax(np.linalg.norm(p - p.mean(axis=0), axis=1)))
    chosen = [first]
    d = np.linalg.norm(p - p[first], axis=1)
    for _ in range(count - 1):  # loop over chosen sensor nodes (a handful), not over mesh nodes
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(p - p[k], axis=1))
    return cand[np.array(chosen)]


def surface_mesh(red: Reduction) -> SurfaceMesh:
    """Boundary triangles (tet10 faces split in four) with the full mode shapes."""
    mesh = red.fe.mesh
    tris = surface_triangles(mesh.tets)
    used = np.unique(tris)
    new = np.full(mesh.n_nodes, -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    modes = red.node_modes[used].transpose(2, 0, 1)
    return SurfaceMesh(mesh.points[used] - red.frame_origin, new[tris], modes)


def file_hash(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def build_sid(red: Reduction, *, damping: float | np.ndarray = 0.0, output_nodes: int = 0,
              surface: bool = True, name: str = "", validation: Mapping[str, np.ndarray] | None = None,
              provenance: Mapping[str, str] | None = None) -> SID:
    """The SID of a reduced body.

    Parameters
    ----------
    red
        The reduction.
    damping
        Modal damping ratio(s) zeta (scalar or (nq,)); De = diag(2 zeta w).
    output_nodes
        Number of extra surface nodes (sensors, animation) spread over the body,
        named ``n<file node id>``; their psi is zero (solid nodes carry no rotation).
    surface
        Store the surface mesh with full mode shapes.
    validation
        Validation table to store (see :mod:`fembs_py.reduction.validate`).
    provenance
        Extra key/value strings.
    """
    mesh = red.fe.mesh
    c = mesh.points - red.frame_origin
    P = red.node_modes
    zeta = np.atleast_1d(np.asarray(damping, dtype=float))
    if zeta.size not in (1, red.nq) or not np.all(np.isfinite(zeta)) or np.any(zeta < 0) or np.any(zeta > 1):
        raise ReductionError(f"damping {np.array2string(zeta, precision=4)}: expected modal damping ratios "
                             f"0 <= zeta <= 1, one value or one per kept mode ({red.nq})")
    terms = body_terms(red.fe.m, c, P, red.omega, damping)
    mass = terms.pop("mass")
    nodes = []
    mm = red.master_modes
    for k, i in enumerate(red.coupling.interfaces):
        nodes.append(sid_node(i.name, i.position - red.frame_origin, mm[k, :3], mm[k, 3:]))
    for a in spread_surface_nodes(red, output_nodes):
        nodes.append(sid_node(f"n{int(mesh.node_ids[a])}", c[a], P[a], np.zeros((3, red.nq))))
    freqs = red.frequencies
    ielastq = tuple(f"eigenmode {k + 1}: {f:.6g} Hz" for k, f in enumerate(freqs))
    opts = red.options
    prov = {
        "tool": f"fembs {__version__}",
        "mesh": mesh.source,
        "elements": f"{mesh.n_elements} tet{10 if mesh.order == 2 else 4}",
        "dofs": str(red.fe.n_dofs),
        "materials": "; ".join(f"{m.name}: E={m.E:g} Pa, nu={m.nu:g}, rho={m.rho:g} kg/m^3"
                               for m in red.fe.materials),
        "frame": opts.frame,
        "frame_origin": " ".join(f"{v:.9g}" for v in red.frame_origin) + " m (mesh frame)",
        "coupling": red.coupling.kind,
        "modes": (str(opts.modes) if opts.modes is not None else "all") if opts.fmax is None
        else f"fmax={opts.fmax:g} Hz",
        "basis": opts.basis,
        "fixed_interface_modes": str(len(red.cb.fixed_frequencies)),
        "damping": str(np.atleast_1d(damping).tolist()),
    }
    if mesh.source and Path(mesh.source).is_file():
        prov["mesh_sha256"] = file_hash(mesh.source)
    prov.update(provenance or {})
    return SID(mass, ielastq, tuple(nodes), name=name or (Path(mesh.source).name.split(".")[0] or "body"),
               surface=surface_mesh(red) if surface else None, provenance=prov,
               validation=dict(validation or {}),
               comment=f"fembs {__version__}: {mesh.n_elements} elements, {red.fe.n_dofs} DOF, frame {opts.frame}",
               **terms)
