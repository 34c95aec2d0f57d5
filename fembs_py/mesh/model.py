"""The solid mesh data model handed from the readers to the FE model.

Units: SI (metres; readers convert other unit systems at import). Node indices are 0-based positions in ``points``; ``node_ids``
keeps the file's own numbers for messages and SID node names.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

#: Local vertex pairs of the six tet10 mid-edge nodes (meshio/VTK order).
TET10_EDGES = ((0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3))
#: Faces of a tetrahedron as local vertex triples, outward for a positive tet.
TET_FACES = ((0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2))
#: For each face, the local mid-edge nodes (tet10) between its vertices in order
#: (v0,v1), (v1,v2), (v2,v0).
_EDGE_NODE = {frozenset(e): 4 + i for i, e in enumerate(TET10_EDGES)}
TET10_FACE_MIDS = tuple(
    tuple(_EDGE_NODE[frozenset((f[i], f[(i + 1) % 3]))] for i in range(3)) for f in TET_FACES
)


@dataclass(frozen=True, eq=False)
class SolidMesh:
    """A tetrahedral solid mesh with material and interface groups.

    Parameters
    ----------
    points
        Node coordinates [m], shape (n, 3).
    tets
        Connectivity, shape (e, 4) (linear) or (e, 10) (quadratic), 0-based,
        meshio/VTK local order.
    materials
        Material name per element, as an index into ``material_names``; -1 = none.
    material_names
        Names of the material groups (``material:<name>`` without the prefix).
    interfaces
        Interface name -> sorted unique node indices of its patch.
    interface_faces
        Interface name -> surface triangles (k, 3) of linear vertex indices (for
        area weights); may be missing for node-set interfaces.
    node_ids
        The file's node numbers, shape (n,).
    element_ids
        The file's element numbers, shape (e,).
    source
        Path or description of where the mesh came from.
    material_values
        Material name -> (E [Pa], nu [-], rho [kg/m^3]) defined in the deck (Abaqus
        ``*MATERIAL``, Nastran ``MAT1``); names without an entry are looked up in the table.
    interface_masters
        Interface name -> master (reference node) position [m] from a deck coupling
        (RBE2/RBE3, ``*COUPLING``); missing: the area-weighted patch centre.
    interface_kinds
        Interface name -> ``"rbe2"`` or ``"rbe3"`` from the deck; missing: the default.
    interface_weights
        Interface name -> weight per patch node (aligned with ``interfaces[name]``), e.g.
        RBE3 weights; missing: nodal areas.
    interface_off_solid
        Interface name -> number of its group's nodes that no tetrahedron uses (for messages).
    n_reoriented
        Number of elements whose node order was mirrored at import (negative orientation).
    units
        Unit system of the file (``m-kg-s``, ``mm-t-s``, ``mm-kg-ms``); values here are SI.
    """

    points: np.ndarray
    tets: np.ndarray
    materials: np.ndarray
    material_names: tuple[str, ...]
    interfaces: Mapping[str, np.ndarray]
    interface_faces: Mapping[str, np.ndarray] = field(default_factory=dict)
    node_ids: np.ndarray | None = None
    element_ids: np.ndarray | None = None
    source: str = ""
    material_values: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    interface_masters: Mapping[str, np.ndarray] = field(default_factory=dict)
    interface_kinds: Mapping[str, str] = field(default_factory=dict)
    interface_weights: Mapping[str, np.ndarray] = field(default_factory=dict)
    interface_off_solid: Mapping[str, int] = field(default_factory=dict)
    n_reoriented: int = 0
    units: str = "m-kg-s"

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(self.points, dtype=float)
        tets = np.ascontiguousarray(self.tets, dtype=np.int64)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "tets", tets)
        object.__setattr__(self, "materials", np.asarray(self.materials, dtype=np.int64))
        object.__setattr__(self, "material_names", tuple(self.material_names))
        ifaces, weights = {}, {}
        for k, v in self.interfaces.items():
            v = np.asarray(v, dtype=np.int64)
            ifaces[k], first = np.unique(v, return_index=True)
            if k in self.interface_weights:
                w = np.asarray(self.interface_weights[k], dtype=float)
                weights[k] = w if len(w) == len(ifaces[k]) and np.array_equal(v, ifaces[k]) else w[first]
        object.__setattr__(self, "interfaces", ifaces)
        object.__setattr__(self, "interface_weights", weights)
        object.__setattr__(self, "interface_masters",
                           {k: np.asarray(v, dtype=float) for k, v in self.interface_masters.items()})
        object.__setattr__(self, "interface_faces",
                           {k: np.asarray(v, dtype=np.int64) for k, v in self.interface_faces.items()})
        if self.node_ids is None:
            object.__setattr__(self, "node_ids", np.arange(1, len(pts) + 1))
        if self.element_ids is None:
            object.__setattr__(self, "element_ids", np.arange(1, len(tets) + 1))

    @property
    def n_nodes(self) -> int:
        return len(self.points)

    @property
    def n_elements(self) -> int:
        return len(self.tets)

    @property
    def order(self) -> int:
        """1 for tet4, 2 for tet10."""
        return 2 if self.tets.shape[1] == 10 else 1

    @property
    def n_dofs(self) -> int:
        """Translational DOFs of the solid nodes (3 per node)."""
        return 3 * len(self.points)

    def used_nodes(self) -> np.ndarray:
        """Indices of the nodes referenced by at least one element."""
        return np.unique(self.tets)

    def to_linear(self) -> "SolidMesh":
        """The tet4 mesh on the vertices; mid-edge nodes dropped and nodes renumbered."""
        if self.order == 1:
            return self
        tets = self.tets[:, :4]
        used = np.unique(tets)
        new = np.full(self.n_nodes, -1, dtype=np.int64)
        new[used] = np.arange(len(used))
        ifaces = {k: new[v][new[v] >= 0] for k, v in self.interfaces.items()}
        weights = {k: w[new[self.interfaces[k]] >= 0] for k, w in self.interface_weights.items()}
        faces = {k: new[v] for k, v in self.interface_faces.items()}
        return dataclasses.replace(self, points=self.points[used], tets=new[tets], interfaces=ifaces,
                                   interface_faces=faces, node_ids=self.node_ids[used],
                                   interface_weights=weights)

    def to_quadratic(self) -> "SolidMesh":
        """The tet10 mesh with straight-edged mid-edge nodes added after the existing nodes.

        A new node joins an interface when both ends of its edge belong to it.
        """
        if self.order == 2:
            return self
        e = np.array(TET10_EDGES)
        pairs = np.sort(self.tets[:, e].reshape(-1, 2), axis=1)
        uniq, inv = np.unique(pairs, axis=0, return_inverse=True)
        n0 = self.n_nodes
        mids = 0.5 * (self.points[uniq[:, 0]] + self.points[uniq[:, 1]])
        tets = np.concatenate([self.tets, n0 + inv.reshape(-1, 6)], axis=1)
        ifaces = {}
        for k, v in self.interfaces.items():
            if k in self.interface_weights:  # a deck coupling lists exactly its grids
                ifaces[k] = v
                continue
            inside = np.zeros(n0, dtype=bool)
            inside[v] = True
            extra = n0 + np.nonzero(inside[uniq[:, 0]] & inside[uniq[:, 1]])[0]
            ifaces[k] = np.concatenate([v, extra])
        start = int(self.node_ids.max()) + 1 if n0 else 1
        ids = np.concatenate([self.node_ids, np.arange(start, start + len(uniq))])
        return dataclasses.replace(self, points=np.vstack([self.points, mids]), tets=tets,
                                   interfaces=ifaces, node_ids=ids)

    def summary(self) -> str:
        return (f"{self.n_nodes} nodes, {self.n_elements} tet{4 if self.order == 1 else 10} "
                f"elements, materials {list(self.material_names)}, interfaces {list(self.interfaces)}")


def boundary_faces(tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Faces that belong to one element only.

    Returns
    -------
    faces
        Linear triangles (k, 3), vertex indices oriented outward for positive tets.
    owner
        (k, 2): element index and local face number (0..3, see ``TET_FACES``).
    """
    tets = np.asarray(tets)
    local = np.array(TET_FACES)
    faces = tets[:, local]  # (e, 4, 3)
    flat = faces.reshape(-1, 3)
    key = np.sort(flat, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    once = counts[inv.ravel()] == 1
    idx = np.nonzero(once)[0]
    owner = np.stack([idx // 4, idx % 4], axis=1)
    return flat[idx], owner


def surface_triangles(tets: np.ndarray) -> np.ndarray:
    """Boundary as linear triangles; tet10 faces are split into four triangles.

    Returns vertex indices (k, 3) into the mesh's node list, outward oriented.
    """
    tets = np.asarray(tets)
    faces, owner = boundary_faces(tets[:, :4])
    if tets.shape[1] == 4:
        return faces
    mids = np.array(TET10_FACE_MIDS)[owner[:, 1]]  # (k, 3) local mid-node numbers
    m = tets[owner[:, 0][:, None], mids]            # (k, 3) global: m01, m12, m20
    a, b, c = faces.T
    m01, m12, m20 = m.T
    tris = np.concatenate([
        np.stack([a, m01, m20], 1), np.stack([m01, b, m12], 1),
        np.stack([m20, m12, c], 1), np.stack([m01, m12, m20], 1),
    ])
    return tris
