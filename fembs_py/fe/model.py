"""The assembled FE model handed to the reduction (frozen; see ``build_fe_model``)."""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..errors import MaterialError, MeshError
from ..mesh.check import check_mesh
from ..mesh.model import SolidMesh
from .assembly import assemble, expand_mass
from .materials import Material, parse_material

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class FEModel:
    """Linear-elastic solid FE model.

    DOF order: node-major interleaved, global DOF = 3 * node + component (x, y, z).

    Attributes
    ----------
    mesh
        The mesh (after any order conversion); ``mesh.tets`` is the element connectivity.
    materials
        Material per material index of ``mesh.materials``.
    K
        Stiffness [N/m], CSR (3n x 3n), symmetric.
    m
        Scalar consistent mass [kg], CSR (n x n): the 3x3 block of M between
        nodes a and b is ``m[a, b] * I3``.
    lam, mu, rho
        Per-element Lame constants [Pa] and density [kg/m^3].
    """

    mesh: SolidMesh
    materials: tuple[Material, ...]
    K: sp.csr_matrix
    m: sp.csr_matrix
    lam: np.ndarray
    mu: np.ndarray
    rho: np.ndarray

    @cached_property
    def M(self) -> sp.csr_matrix:
        """Full consistent mass matrix [kg] = m (x) I3, CSR (3n x 3n)."""
        return expand_mass(self.m)

    @property
    def n_dofs(self) -> int:
        return 3 * self.mesh.n_nodes

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(self.m.sum())


def build_fe_model(mesh: SolidMesh, material: str | Material | None = None, order: int | None = None) -> FEModel:
    """Check the mesh and assemble K and m.

    Parameters
    ----------
    mesh
        Tetrahedral mesh.
    material
        Overrides the mesh's material groups for every element (name or E,NU,RHO);
        None: each ``material:<name>`` group is looked up in the table.
    order
        1 (tet4) or 2 (tet10); None keeps the mesh's order. A tet4 mesh is raised
        to tet10 with straight edges, a tet10 mesh lowered by dropping mid-edge nodes.

    Raises
    ------
    MeshError, MaterialError
    """
    if order not in (None, 1, 2):
        raise MeshError(f"element order must be 1 (tet4) or 2 (tet10), got {order!r}")
    if order == 1:
        mesh = mesh.to_linear()
    elif order == 2:
        mesh = mesh.to_quadratic()
    check_mesh(mesh, require_material=material is None)
    if material is not None:
        mats = (parse_material(material),)
        mat_index = np.zeros(mesh.n_elements, dtype=np.int64)
    else:
        for name in mesh.material_names:
            if re.fullmatch(r"pid\d+", name):
                # the Nastran reader names a property without a PSOLID -> MAT1 chain pid<N>
                raise MaterialError(f"{mesh.source}: Nastran property {name[3:]} ({name!r}) has no PSOLID -> MAT1 "
                                    "card chain with E, NU and RHO; give --material NAME|E,NU,RHO")
        try:
            # deck materials (*MATERIAL, MAT1; SI after import) first, then the table
            mats = tuple(Material(name, *mesh.material_values[name]) if name in mesh.material_values
                         else parse_material(name) for name in mesh.material_names)
        except MaterialError as exc:
            raise MaterialError(f"{mesh.source}: material group: {exc}; give --material NAME|E,NU,RHO") from None
        mat_index = mesh.materials
    lam_m = np.array([m.lame[0] for m in mats])
    mu_m = np.array([m.lame[1] for m in mats])
    rho_m = np.array([m.rho for m in mats])
    lam, mu, rho = lam_m[mat_index], mu_m[mat_index], rho_m[mat_index]
    K, m, detmin = assemble(mesh.points, mesh.tets, lam, mu, rho)
    bad = np.nonzero(detmin <= 0)[0]
    if len(bad):
        ids = ", ".join(str(int(i)) for i in mesh.element_ids[bad[:10]])
        raise MeshError(f"{mesh.source}: {len(bad)} element(s) with a non-positive Jacobian inside "
                        f"(distorted curved tet10): ids {ids}")
    log.info("assembled %d DOFs, %d elements, mass %.6g kg", 3 * mesh.n_nodes, mesh.n_elements, m.sum())
    if not 1e-5 <= m.sum() <= 1e7:  # 10 mg .. 10,000 t: outside, the units are likely wrong
        log.warning("%s: the part's mass is %.4g kg (read in %s): that looks like another unit system; "
                    "check --units and --material", mesh.source, m.sum(), mesh.units)
    return FEModel(mesh, mats, K, m, lam, mu, rho)
