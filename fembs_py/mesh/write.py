"""Write a :class:`SolidMesh` as Abaqus ``.inp`` or Nastran ``.bdf`` (gmsh meshes come from gmsh).

The groups are written so that :func:`fembs_py.mesh.read_mesh` reads them back:
Abaqus element sets ``material_<name>`` and node sets ``interface_<name>``;
Nastran ``CTETRA`` with property id = material index + 1 and one ``SET1`` per
interface, named by a ``$HMNAME SETS`` comment. Nastran grid ids are the mesh's
node ids; coordinates in free-field format with 16 significant digits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MeshError
from ..files import atomic_output
from .model import SolidMesh


def write_mesh(mesh: SolidMesh, path: str | Path) -> Path:
    """Write ``mesh`` to ``path`` (format from the suffix: .inp or .bdf/.nas), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    with atomic_output(path) as tmp:
        if suffix == ".inp":
            _abaqus(mesh, tmp)
        elif suffix in (".bdf", ".nas"):
            _nastran(mesh, tmp)
        else:
            raise MeshError(f"{path}: cannot write mesh format {suffix!r}; expected .inp or .bdf")
    return path


def _meshio(mesh: SolidMesh):
    import meshio

    kind = "tetra10" if mesh.order == 2 else "tetra"
    cell_sets = {f"material_{name}": [np.nonzero(mesh.materials == k)[0]]
                 for k, name in enumerate(mesh.material_names)}
    point_sets = {f"interface_{k}": v for k, v in mesh.interfaces.items()}
    return meshio.Mesh(mesh.points, [(kind, mesh.tets)], point_sets=point_sets, cell_sets=cell_sets)


def _abaqus(mesh: SolidMesh, tmp: Path) -> None:
    import meshio

    meshio.abaqus.write(str(tmp), _meshio(mesh))


def _nastran(mesh: SolidMesh, tmp: Path) -> None:
    ids = np.asarray(mesh.node_ids)
    lines = [f"$ written by fembs: {mesh.summary()}", "BEGIN BULK"]
    lines += [f"GRID,{int(i)},,{p[0]:.16g},{p[1]:.16g},{p[2]:.16g}" for i, p in zip(ids, mesh.points)]
    pid = np.where(mesh.materials >= 0, mesh.materials + 1, 1)
    for e, (t, p) in enumerate(zip(mesh.tets, pid)):
        nodes = ",".join(str(int(v)) for v in ids[t])
        lines.append(f"CTETRA,{int(mesh.element_ids[e])},{int(p)},{nodes}")
    from ..errors import MaterialError
    from ..fe.materials import parse_material

    for k, name in enumerate(mesh.material_names, start=1):
        lines.append(f"$ material {name}")
        lines.append(f"PSOLID,{k},{k}")
        try:
            mat = parse_material(name)
        except MaterialError:
            continue  # no values known: the property stays without MAT1 (reader names it pid<k>)
        lines.append(f"MAT1,{k},{mat.E:.16g},,{mat.nu:.16g},{mat.rho:.16g}")
    for k, (name, nodes) in enumerate(mesh.interfaces.items(), start=1):
        lines.append(f'$HMNAME SETS {k}"interface:{name}"')
        lines.append(f"SET1,{k}," + ",".join(str(int(v)) for v in ids[nodes]))
    lines.append("ENDDATA")
    tmp.write_text("\n".join(lines) + "\n")
