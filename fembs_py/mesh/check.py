"""Mesh checks run before assembly; each failure names the offending entities by the file's ids."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from ..errors import MeshError
from .model import TET10_EDGES, SolidMesh

log = logging.getLogger(__name__)

#: An element is degenerate when its volume is below this fraction of the cube of
#: its mean edge length (a regular tet has 0.118; slivers from gmsh stay above 1e-4).
#: A ratio of two volumes: the same in every unit system.
DEGENERATE_RATIO = 1e-8
#: A tet10 mid-edge node may sit this fraction of the edge length off the edge's
#: midpoint (curved boundaries move it a little; a wrong node order moves it ~0.5+).
MIDNODE_TOL = 0.25
#: Local node order that mirrors a tet (vertices 1 and 2 swapped) with its mid-edge nodes
#: following their edges: new (0,1) = old (0,2) = 6, new (1,2) = 5, new (2,0) = old (1,0) = 4,
#: new (0,3) = 7, new (1,3) = old (2,3) = 9, new (2,3) = old (1,3) = 8.
MIRROR = {4: np.array([0, 2, 1, 3]), 10: np.array([0, 2, 1, 3, 6, 5, 4, 7, 9, 8])}


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Volumes [m^3] of the vertex tetrahedra, positive for right-handed vertex order."""
    p = points[tets[:, :4]]
    a, b, c = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    return np.einsum("ij,ij->i", np.cross(a, b), c) / 6.0


def _sample_points() -> np.ndarray:
    """Reference points (3, 15) where a tet10's Jacobian is sampled: vertices, edge midpoints,
    face centroids and the centroid (det J is a cubic; a sign change inside shows at these)."""
    eye = np.eye(4)
    faces = (1.0 - eye) / 3.0  # face k omits vertex k
    L = np.vstack([eye, [0.5 * (eye[i] + eye[j]) for i, j in TET10_EDGES], faces, np.full((1, 4), 0.25)])
    return L[:, 1:].T


def jacobian_range(points: np.ndarray, tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest det J [m^3] of each tet10 over the sample points (e,), (e,)."""
    from ..fe.elements import shape_functions

    _, dN = shape_functions(10, _sample_points())
    lo, hi = np.empty(len(tets)), np.empty(len(tets))
    for s in range(0, len(tets), 50_000):  # 15 x 3 x 3 per element: bounded memory on big meshes
        det = np.linalg.det(np.einsum("eai,qaj->eqij", points[tets[s:s + 50_000]], dN))
        lo[s:s + 50_000], hi[s:s + 50_000] = det.min(axis=1), det.max(axis=1)
    return lo, hi


def _ids(mesh: SolidMesh, idx: np.ndarray, limit: int = 10) -> str:
    ids = mesh.element_ids[idx]
    more = f" (and {len(ids) - limit} more)" if len(ids) > limit else ""
    return ", ".join(str(int(i)) for i in ids[:limit]) + more


def _scale(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Cube of the mean vertex-edge length of each element [m^3]."""
    p = points[tets[:, :4]]
    edges = np.array(TET10_EDGES)
    return np.linalg.norm(p[:, edges[:, 0]] - p[:, edges[:, 1]], axis=2).mean(axis=1) ** 3


def orient_elements(mesh: SolidMesh) -> SolidMesh:
    """Mirror the local node order of negatively oriented tets (tet4 and tet10), logged.

    Other FE codes accept either orientation; the FE kernel needs det J > 0. An element
    is reoriented when its vertex volume is negative and (tet10) its Jacobian is negative
    at every sample point; degenerate and tangled elements are left for :func:`check_mesh`
    to refuse. The count is kept in ``SolidMesh.n_reoriented``.
    """
    if mesh.n_elements == 0 or not np.isfinite(mesh.points).all():
        return mesh
    vol = signed_volumes(mesh.points, mesh.tets)
    flip = vol < -DEGENERATE_RATIO * _scale(mesh.points, mesh.tets)
    if mesh.order == 2 and flip.any():
        _, hi = jacobian_range(mesh.points, mesh.tets[flip])
        flip[np.nonzero(flip)[0][hi >= 0]] = False  # tangled: check_mesh names it
    n = int(flip.sum())
    if n == 0:
        return mesh
    tets = mesh.tets.copy()
    tets[flip] = tets[flip][:, MIRROR[tets.shape[1]]]
    log.warning("%s: %d of %d element(s) were negatively oriented (clockwise node order) and have been "
                "reoriented, ids %s", mesh.source or "mesh", n, mesh.n_elements, _ids(mesh, np.nonzero(flip)[0]))
    return dataclasses.replace(mesh, tets=tets, n_reoriented=mesh.n_reoriented + n)


def check_mesh(mesh: SolidMesh, *, require_material: bool = True) -> None:
    """Raise :class:`MeshError` if the mesh cannot give a sound FE model.

    Checks: non-finite node coordinates, inverted (call :func:`orient_elements` first),
    degenerate and tangled elements (by the file's element ids), tet10 mid-edge nodes far
    from their edges, disconnected parts, elements without a material (when
    ``require_material``), interfaces without solid nodes. Every threshold is a ratio of
    lengths or volumes, so the verdict does not depend on the unit system.
    """
    src = mesh.source or "mesh"
    if mesh.n_elements == 0:
        raise MeshError(f"{src}: no elements")
    bad_xyz = np.nonzero(~np.isfinite(mesh.points).all(axis=1))[0]
    if len(bad_xyz):
        ids = ", ".join(str(int(i)) for i in mesh.node_ids[bad_xyz[:10]])
        raise MeshError(f"{src}: {len(bad_xyz)} node(s) with non-finite coordinates (nan or inf): ids {ids}")
    vol = signed_volumes(mesh.points, mesh.tets)
    p = mesh.points[mesh.tets[:, :4]]
    edges = np.array(TET10_EDGES)
    elen = np.linalg.norm(p[:, edges[:, 0]] - p[:, edges[:, 1]], axis=2)
    scale = elen.mean(axis=1) ** 3
    bad_deg = np.nonzero(np.abs(vol) <= DEGENERATE_RATIO * scale)[0]
    if len(bad_deg):
        raise MeshError(f"{src}: {len(bad_deg)} degenerate element(s) (zero volume): ids {_ids(mesh, bad_deg)}")
    if mesh.order == 2:
        e = np.array(TET10_EDGES)
        mid = 0.5 * (p[:, e[:, 0]] + p[:, e[:, 1]])
        off = (np.linalg.norm(mesh.points[mesh.tets[:, 4:]] - mid, axis=2) / elen).max(axis=1)
        lo, hi = jacobian_range(mesh.points, mesh.tets)
        bad = np.nonzero((lo <= 6 * DEGENERATE_RATIO * scale) & (hi > 0))[0]
        if len(bad):
            why = ("; mid-edge nodes are not on their edges (wrong node order?)" if (off[bad] > MIDNODE_TOL).any()
                   else ": mid-edge nodes pulled across the element")
            raise MeshError(f"{src}: {len(bad)} tangled tet10 element(s) (the Jacobian changes sign inside{why}): "
                            f"ids {_ids(mesh, bad)}")
        bad = np.nonzero(off > MIDNODE_TOL)[0]
        if len(bad):
            raise MeshError(f"{src}: {len(bad)} tet10 element(s) whose mid-edge nodes are not on their "
                            f"edges (wrong node order?): ids {_ids(mesh, bad)}")
    bad_inv = np.nonzero(vol < 0)[0]
    if len(bad_inv):
        raise MeshError(f"{src}: {len(bad_inv)} inverted element(s) (negative volume; "
                        f"orient_elements reorients them): ids {_ids(mesh, bad_inv)}")
    _check_connected(mesh, src)
    if require_material:
        missing = np.nonzero(mesh.materials < 0)[0]
        if len(missing):
            raise MeshError(
                f"{src}: {len(missing)} element(s) have no material (no 'material:<name>' group, no section "
                f"in the deck and no --material given): ids {_ids(mesh, missing)}")
    for name, nodes in mesh.interfaces.items():
        if len(nodes) == 0:
            off = mesh.interface_off_solid.get(name, 0)
            why = (f"its {off} node(s) are not on the solid (no tetrahedron uses them)" if off
                   else "empty group")
            raise MeshError(f"{src}: interface {name!r} has no nodes ({why})")


def _check_connected(mesh: SolidMesh, src: str) -> None:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    t = mesh.tets[:, :4]
    n = mesh.n_nodes
    rows = np.repeat(t[:, 0], 3)
    cols = t[:, 1:].ravel()
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    used = np.unique(t)
    _, labels = connected_components(g, directed=False)
    parts = np.unique(labels[used])
    if len(parts) > 1:
        sizes = sorted(np.bincount(labels[t[:, 0]])[parts].tolist(), reverse=True)
        raise MeshError(f"{src}: the mesh has {len(parts)} disconnected parts (element counts {sizes}); "
                        "a flexible body must be one connected solid")
