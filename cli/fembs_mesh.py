"""``fembs mesh NAME``: build a shipped example mesh (bar, conrod, piston_rod, plate) with gmsh."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from fembs_py.errors import FembsError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", choices=["bar", "conrod", "piston_rod", "plate"], help="example geometry")
    p.add_argument("-o", "--output", help="gmsh .msh file to write (default NAME.msh)")
    p.add_argument("--size", type=float, help="target element size [m]")
    p.add_argument("--order", type=int, choices=[1, 2], default=2, help="1 tet4, 2 tet10 (default)")
    p.add_argument("--msh-version", type=float, choices=[2.2, 4.1], default=4.1)
    p.add_argument("--material", help="material written into the mesh's 'material:<name>' group: "
                   "steel|aluminium|titanium or E,NU,RHO (SI)")


def run(args) -> int:
    from fembs_py.fe.materials import parse_material
    from fembs_py.mesh.examples import EXAMPLES
    from fembs_py.mesh.read import read_mesh
    from fembs_py.files import check_output_path

    out = Path(args.output or f"{args.name}.msh")
    if out.suffix.lower() != ".msh":
        raise FembsError(f"-o {str(out)!r}: fembs mesh writes gmsh .msh files; expected a name ending in .msh")
    # an existing file there must be a gmsh mesh (ASCII or binary .msh start with $MeshFormat)
    check_output_path(out, "gmsh mesh (.msh)", signature=b"$MeshFormat", make_parents=True)
    if args.size is not None and not (math.isfinite(args.size) and args.size > 0):
        raise FembsError(f"--size must be a positive element size in m, got {args.size}")
    kw = {"order": args.order, "msh_version": args.msh_version}
    if args.size is not None:
        kw["size"] = args.size
    if args.material:
        try:  # a name fembs reduce could not look up would make a useless mesh
            parse_material(args.material)
        except FembsError as exc:
            raise FembsError(f"--material: {exc}") from None
        kw["material"] = args.material
    path = EXAMPLES[args.name](out, **kw)
    mesh = read_mesh(path)
    print(f"fembs mesh: wrote {path}: {mesh.summary()}, {mesh.n_dofs} DOFs")
    return 0
