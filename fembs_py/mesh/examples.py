"""Example geometries built with gmsh's Python API (OpenCASCADE kernel).

Each builder meshes one solid with tetrahedra and writes a ``.msh`` file whose
physical groups carry meaning: one volume group ``material:<name>`` and surface
groups ``interface:<name>`` for the attachment patches. Lengths in metres.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..errors import MeshError


@contextlib.contextmanager
def _gmsh_session(name: str) -> Iterator[object]:
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(name)
        yield gmsh
    except MeshError:
        raise
    except Exception as exc:  # the gmsh API raises bare Exception with its own message
        raise MeshError(f"example geometry {name!r}: gmsh failed: {exc}") from None
    finally:
        gmsh.finalize()


def _finish(gmsh, path: Path, size: float, order: int, msh_version: float, seed: int = 1) -> Path:
    if not (np.isfinite(size) and size > 0):
        raise MeshError(f"{path}: element size must be a positive length in m, got {size!r}")
    if path.suffix.lower() != ".msh":
        raise MeshError(f"{path}: the example meshes are written as gmsh .msh files; got {path.suffix!r}")
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.MeshSizeMin", size / 4)
    gmsh.option.setNumber("Mesh.RandomSeed", seed)
    gmsh.option.setNumber("Mesh.ElementOrder", order)
    gmsh.option.setNumber("Mesh.HighOrderOptimize", 0)
    gmsh.option.setNumber("Mesh.MshFileVersion", msh_version)
    gmsh.option.setNumber("Mesh.Binary", 0)
    gmsh.model.mesh.generate(3)
    if order == 2:
        gmsh.model.mesh.setOrder(2)
    from ..files import atomic_output

    path.parent.mkdir(parents=True, exist_ok=True)
    # gmsh picks the format from the name, so the temporary one must end in .msh
    with atomic_output(path, suffix=".msh") as tmp:
        gmsh.write(str(tmp))
    return path


def _surfaces_at(gmsh, test: Callable[[np.ndarray], bool]) -> list[int]:
    """Surface tags whose bounding box (xmin ymin zmin xmax ymax zmax) passes ``test``."""
    out = []
    for dim, tag in gmsh.model.getEntities(2):
        bb = np.array(gmsh.model.getBoundingBox(dim, tag))
        if test(bb):
            out.append(tag)
    return out


def _groups(gmsh, material: str, interfaces: dict[str, list[int]]) -> None:
    vols = [t for _, t in gmsh.model.getEntities(3)]
    gmsh.model.addPhysicalGroup(3, vols, name=f"material:{material}")
    for name, tags in interfaces.items():
        if not tags:
            raise MeshError(f"example geometry: interface {name!r} matched no surface")
        gmsh.model.addPhysicalGroup(2, tags, name=f"interface:{name}")


def bar(path: str | Path, length: float = 1.0, width: float = 0.05, height: float = 0.05,
        size: float = 0.025, order: int = 2, material: str = "steel",
        msh_version: float = 4.1) -> Path:
    """A rectangular bar along x from 0 to ``length``; interfaces ``root`` (x=0), ``tip`` (x=L).

    The cross-section is centred on the x axis: y in [-w/2, w/2], z in [-h/2, h/2].
    """
    path = Path(path)
    with _gmsh_session("bar") as gmsh:
        gmsh.model.occ.addBox(0, -width / 2, -height / 2, length, width, height)
        gmsh.model.occ.synchronize()
        tol = 1e-5 * length  # OCC pads bounding boxes by ~1e-7
        root = _surfaces_at(gmsh, lambda b: abs(b[3] - b[0]) < tol and abs(b[0]) < tol)
        tip = _surfaces_at(gmsh, lambda b: abs(b[3] - b[0]) < tol and abs(b[0] - length) < tol)
        _groups(gmsh, material, {"root": root, "tip": tip})
        return _finish(gmsh, path, size, order, msh_version)


def conrod(path: str | Path, centre_distance: float = 0.16, big_bore: float = 0.026,
           small_bore: float = 0.011, big_outer: float = 0.042, small_outer: float = 0.02,
           thickness: float = 0.022, web: float = 0.018, size: float = 0.009, order: int = 2,
           material: str = "steel", msh_version: float = 4.1) -> Path:
    """A connecting (piston) rod in the x-y plane, thickness along z.

    The big end's bore is centred at the origin, the small end's at
    (``centre_distance``, 0, 0). Radii in metres. Interfaces: ``big_end`` and
    ``small_end`` (the bore surfaces).
    """
    path = Path(path)
    t = thickness
    with _gmsh_session("conrod") as gmsh:
        occ = gmsh.model.occ
        big = occ.addCylinder(0, 0, -t / 2, 0, 0, t, big_outer)
        small = occ.addCylinder(centre_distance, 0, -t / 2, 0, 0, t, small_outer)
        shank = occ.addBox(0, -web / 2, -t / 2, centre_distance, web, t)
        body, _ = occ.fuse([(3, big)], [(3, small), (3, shank)])
        hb = occ.addCylinder(0, 0, -t, 0, 0, 2 * t, big_bore)
        hs = occ.addCylinder(centre_distance, 0, -t, 0, 0, 2 * t, small_bore)
        occ.cut(body, [(3, hb), (3, hs)])
        occ.synchronize()

        def bore(cx: float, r: float) -> Callable[[np.ndarray], bool]:
            def test(b: np.ndarray) -> bool:
                return (abs(b[0] - (cx - r)) < 1e-5 and abs(b[3] - (cx + r)) < 1e-5
                        and abs(b[1] + r) < 1e-5 and abs(b[4] - r) < 1e-5)
            return test

        _groups(gmsh, material, {"big_end": _surfaces_at(gmsh, bore(0.0, big_bore)),
                                 "small_end": _surfaces_at(gmsh, bore(centre_distance, small_bore))})
        return _finish(gmsh, path, size, order, msh_version)


def plate(path: str | Path, length: float = 0.3, width: float = 0.2, thickness: float = 0.01,
          hole: float = 0.01, size: float = 0.012, order: int = 2, material: str = "aluminium",
          msh_version: float = 4.1) -> Path:
    """A plate in the x-y plane (z thickness) with four corner bolt holes.

    Interfaces ``c1``..``c4``: the hole surfaces at (+-a, +-b), a = L/2 - 3 hole radii.
    """
    path = Path(path)
    a, b = length / 2 - 3 * hole, width / 2 - 3 * hole
    centres = {"c1": (-a, -b), "c2": (a, -b), "c3": (a, b), "c4": (-a, b)}
    with _gmsh_session("plate") as gmsh:
        occ = gmsh.model.occ
        box = occ.addBox(-length / 2, -width / 2, -thickness / 2, length, width, thickness)
        holes = [(3, occ.addCylinder(x, y, -thickness, 0, 0, 2 * thickness, hole))
                 for x, y in centres.values()]
        occ.cut([(3, box)], holes)
        occ.synchronize()
        groups = {}
        for name, (x, y) in centres.items():
            groups[name] = _surfaces_at(
                gmsh, lambda bb, x=x, y=y: abs(bb[0] - (x - hole)) < 1e-5
                and abs(bb[3] - (x + hole)) < 1e-5 and abs(bb[1] - (y - hole)) < 1e-5)
        _groups(gmsh, material, groups)
        return _finish(gmsh, path, size, order, msh_version)


def piston_rod(path: str | Path, size: float = 0.0095, order: int = 2, material: str = "steel",
               msh_version: float = 4.1) -> Path:
    """The paper's piston-rod example (sec. 6.4) in spirit: a steel rod, 250 mm between the bore
    centres, ~15k DOFs in tet10, first free-free modes near 840 and 1180 Hz (the paper's FEMBS
    model: 15,492 DOFs, 809 / 1040 / 1244 Hz; its geometry is not published)."""
    return conrod(path, centre_distance=0.25, big_bore=0.035, big_outer=0.055, small_bore=0.014,
                  small_outer=0.026, thickness=0.028, web=0.022, size=size, order=order,
                  material=material, msh_version=msh_version)


#: Example name -> builder, for ``fembs mesh NAME``.
EXAMPLES: dict[str, Callable[..., Path]] = {"bar": bar, "conrod": conrod, "piston_rod": piston_rod,
                                           "plate": plate}
