"""Structured tet10 boxes (no gmsh): bars from 1000:1 to cubes, any size, for the reduction tests."""

from __future__ import annotations

import numpy as np

from fembs_py.fe import build_fe_model
from fembs_py.mesh import SolidMesh
from fembs_py.mesh.check import signed_volumes

#: The six tets of a unit cube along the monotone vertex paths (a conforming Kuhn split).
_PATHS = ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))


def box_mesh(size: tuple[float, float, float], cells: tuple[int, int, int], *, offset=(0.0, 0.0, 0.0),
             material: str = "steel") -> SolidMesh:
    """Tet10 box [0, Lx] x [-Ly/2, Ly/2] x [-Lz/2, Lz/2] (+ offset), cells (nx, ny, nz) cubes of 6 tets.

    Interfaces ``root`` (face x = 0) and ``tip`` (face x = Lx), material group ``material``.
    """
    n = np.asarray(cells)
    g = np.stack(np.meshgrid(*(np.arange(k + 1) for k in n), indexing="ij"), -1).reshape(-1, 3)
    index = np.full(n + 1, -1)
    index[tuple(g.T)] = np.arange(len(g))
    tets = []
    for c in np.stack(np.meshgrid(*(np.arange(k) for k in n), indexing="ij"), -1).reshape(-1, 3):
        for perm in _PATHS:
            v = c.copy()
            chain = [index[tuple(v)]]
            for axis in perm:
                v[axis] += 1
                chain.append(index[tuple(v)])
            tets.append(chain)
    tets = np.array(tets)
    L = np.asarray(size, dtype=float)
    pts = g / n * L - np.array([0.0, L[1] / 2, L[2] / 2]) + np.asarray(offset)
    neg = signed_volumes(pts, tets) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    x = g[:, 0]
    ifaces = {"root": np.nonzero(x == 0)[0], "tip": np.nonzero(x == n[0])[0]}
    lin = SolidMesh(pts, tets, np.zeros(len(tets), dtype=int), (material,), ifaces,
                    source=f"box {L[0]:g} x {L[1]:g} x {L[2]:g} m")
    return lin.to_quadratic()


def box_fe(size, cells, **kw):
    """The assembled FE model of :func:`box_mesh`."""
    return build_fe_model(box_mesh(size, cells, **kw))
