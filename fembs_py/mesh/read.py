"""Mesh readers: gmsh ``.msh`` (2.2 and 4.x, via meshio), Abaqus ``.inp`` and Nastran
``.bdf``/``.nas`` (own parsers, :mod:`fembs_py.mesh.decks`), all converted to SI.

Materials: Abaqus ``*SOLID SECTION`` -> ``*MATERIAL`` and Nastran ``PSOLID`` -> ``MAT1`` give
E, nu, rho (``SolidMesh.material_values``); without them, volume groups / element sets
``material:<name>`` (also ``material_<name>``) name a table material; Nastran elements
without a MAT1 chain get ``pid<N>``. Interfaces: deck couplings (Nastran ``RBE2``/``RBE3``,
Abaqus ``*COUPLING``) with their reference node and type, and

- surface groups ``interface:<name>`` (gmsh) and node sets ``interface:<name>`` /
  ``interface_<name>`` (Abaqus) or ``SET1`` cards (Nastran, named ``set<id>`` or
  by a ``$HMNAME SETS`` comment) mark interface patches. Without any prefixed
  group, every surface group / node set becomes an interface.

Nodes not used by any tetrahedron are dropped and the rest renumbered.
"""

from __future__ import annotations

import dataclasses
import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import MeshError
from .check import orient_elements
from .model import SolidMesh

log = logging.getLogger(__name__)

_TET = {"tetra": 4, "tetra10": 10}
_TRI = {"triangle": 3, "triangle6": 6}
#: Cell types that carry no volume (surface patches, edges, points): ignored beside the tets.
_LOWER_DIM = ("vertex", "line", "line3", "triangle", "triangle6", "quad", "quad8", "quad9")
_PREFIX = re.compile(r"^(material|interface)[:_](.+)$", re.IGNORECASE)


def _split_name(name: str) -> tuple[str, str]:
    """('material'|'interface'|'', bare name)."""
    m = _PREFIX.match(name.strip())
    if m:
        return m.group(1).lower(), m.group(2)
    return "", name.strip()


#: Unit systems of a mesh file: name -> (length, mass, time) of one file unit in m, kg, s.
UNITS = {"m-kg-s": (1.0, 1.0, 1.0), "mm-t-s": (1e-3, 1e3, 1.0), "mm-kg-ms": (1e-3, 1.0, 1e-3)}


def unit_factors(units: str) -> tuple[float, float, float]:
    """SI factors (length [m], stress [Pa], density [kg/m^3]) of one unit of ``units``.

    Raises
    ------
    MeshError
        Unknown unit system.
    """
    if units not in UNITS:
        raise MeshError(f"unknown unit system {units!r}; expected one of {list(UNITS)}")
    L, M, T = UNITS[units]
    return L, M / (L * T * T), M / L ** 3


def read_mesh(path: str | Path, units: str = "m-kg-s") -> SolidMesh:
    """Read a solid tetrahedron mesh with its material and interface groups, in SI.

    Parameters
    ----------
    path
        ``.msh`` (gmsh 2.2 or 4.x), ``.inp`` (Abaqus), ``.bdf``/``.nas``/``.dat`` (Nastran).
    units
        Unit system of the file (``m-kg-s``, ``mm-t-s``, ``mm-kg-ms``): coordinates and deck
        materials are converted to SI here. Negatively oriented elements are reoriented
        (``SolidMesh.n_reoriented``).

    Raises
    ------
    MeshError
        Unreadable, truncated or malformed file (with the section or line), no tetrahedra,
        mixed tet4/tet10.
    """
    unit_factors(units)  # an unknown unit system is refused before the file is read
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"{path}: is a directory; expected a mesh file ({_KNOWN})")
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    suffix = path.suffix.lower()
    reader = _BY_SUFFIX.get(suffix)
    if reader is None:
        raise MeshError(f"{path}: unknown mesh format {suffix!r}; expected {_KNOWN}")
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: empty file; expected a mesh in {reader.name} format")
    mesh = orient_elements(reader.read(path, units))
    warn_units(mesh, reader.name)
    return mesh


@dataclass(frozen=True)
class MeshReader:
    """A mesh format: its name (in messages), its file suffixes (lower case) and
    ``read(path, units) -> SolidMesh`` in SI (before the elements are oriented)."""

    name: str
    suffixes: tuple[str, ...]
    read: Callable[[Path, str], SolidMesh]


def _gmsh(path: Path, units: str) -> SolidMesh:
    mesh = _from_gmsh(_read_gmsh(path), path)
    return dataclasses.replace(mesh, points=mesh.points * unit_factors(units)[0], units=units)


def _abaqus(path: Path, units: str) -> SolidMesh:
    from .decks import read_abaqus

    return _from_deck(read_abaqus(path), path, units)


def _nastran(path: Path, units: str) -> SolidMesh:
    from .decks import read_nastran

    return _from_deck(read_nastran(path), path, units)


#: The mesh readers, one per format; :func:`read_mesh` picks one by the file's suffix.
READERS: tuple[MeshReader, ...] = (
    MeshReader("gmsh", (".msh",), _gmsh),
    MeshReader("abaqus", (".inp",), _abaqus),
    MeshReader("nastran", (".bdf", ".nas", ".dat", ".fem"), _nastran),
)
_BY_SUFFIX = {suffix: r for r in READERS for suffix in r.suffixes}
_KNOWN = ", ".join(r.suffixes[0] for r in READERS[:-1]) + f" or {READERS[-1].suffixes[0]}"


def _read_gmsh(path: Path):
    """meshio's gmsh reader, its errors turned into 'truncated/malformed, section X, line N'."""
    import meshio

    try:
        # the format module directly: meshio.read() would sys.exit on a ReadError
        return meshio.gmsh.read(str(path))
    except Exception as exc:  # meshio raises many types (ReadError, ValueError, KeyError, ...)
        detail = f"{type(exc).__name__}: {exc}".strip().rstrip(":")
    sections = _msh_sections(path)
    open_ = [(name, line) for name, line, end in sections if end is None]
    if not sections:
        raise MeshError(f"{path}: cannot read as gmsh mesh: no $MeshFormat/$Nodes/$Elements sections ({detail})")
    if open_:
        name, line = open_[0]
        raise MeshError(f"{path}: cannot read as gmsh mesh: the file looks truncated: section ${name} (from line {line}) has no "
                        f"$End{name}")
    names = [n for n, _, _ in sections]
    missing = [n for n in ("MeshFormat", "Nodes", "Elements") if n not in names]
    if missing:
        raise MeshError(f"{path}: cannot read as gmsh mesh: the file looks truncated or malformed: no ${', $'.join(missing)} section")
    raise MeshError(f"{path}: cannot read as gmsh mesh: the file looks malformed: gmsh sections {names} are complete but their "
                    f"content does not parse ({detail})")


def _msh_sections(path: Path) -> list[tuple[str, int, int | None]]:
    """(name, first line, end line or None) of each ``$Name`` ... ``$EndName`` section."""
    out: list[list] = []
    with open(path, "rb") as f:
        for k, raw in enumerate(f, start=1):
            if not raw.startswith(b"$"):
                continue
            tag = raw[1:].strip().decode("ascii", "replace")
            if tag.startswith("End") and out and out[-1][0] == tag[3:] and out[-1][2] is None:
                out[-1][2] = k
            elif not tag.startswith("End"):
                out.append([tag, k, None])
    return [tuple(x) for x in out]


def _msh_element_tags(path: Path, n_tets: int) -> np.ndarray | None:
    """The file's tags of the tetrahedra (gmsh types 4 and 11) in file order, for ASCII meshes."""
    try:
        with open(path, encoding="ascii") as f:
            lines = f.read().splitlines()
        version = float(lines[lines.index("$MeshFormat") + 1].split()[0])
        if lines[lines.index("$MeshFormat") + 1].split()[1] != "0":
            return None  # binary
        k = lines.index("$Elements") + 1
        end = lines.index("$EndElements", k)
        tags = []
        if version >= 4:
            k += 1
            while k < end:
                _, _, etype, count = (int(v) for v in lines[k].split())
                if etype in (4, 11):
                    tags.extend(int(lines[j].split()[0]) for j in range(k + 1, k + 1 + count))
                k += 1 + count
        else:
            for line in lines[k + 1:end]:
                v = line.split()
                if v[1] in ("4", "11"):
                    tags.append(int(v[0]))
    except (ValueError, IndexError, UnicodeDecodeError):
        return None
    return np.array(tags, dtype=np.int64) if len(tags) == n_tets else None


def warn_units(mesh: SolidMesh, fmt: str = "") -> None:
    """Log a warning when the part's size or a deck material looks like another unit system."""
    size = float(np.ptp(mesh.points, axis=0).max()) if mesh.n_nodes else 0.0
    hint = "" if mesh.units != "m-kg-s" else " (give --units mm-t-s or mm-kg-ms for a deck in millimetres)"
    if size > 50.0:
        log.warning("%s: the part is %.4g m long in %s: that looks like millimetres read as metres%s",
                    mesh.source, size, mesh.units, hint)
    elif 0 < size < 1e-4:
        log.warning("%s: the part is %.4g m long in %s: that looks like metres read as millimetres "
                    "(check --units)", mesh.source, size, mesh.units)
    for name, (E, nu, rho) in mesh.material_values.items():
        # engineering solids: E from ~1e7 Pa (soft polymers) to ~1e12 Pa (diamond),
        # rho from ~100 kg/m^3 (foams) to ~2.3e4 kg/m^3 (osmium)
        if not (1e7 <= E <= 2e12) or not (50.0 <= rho <= 3e4):
            log.warning("%s: material %s has E = %.4g Pa, rho = %.4g kg/m^3 in SI (read as %s): that looks like "
                        "another unit system (steel is 2.1e11 Pa, 7850 kg/m^3)%s", mesh.source, name, E, rho,
                        mesh.units, hint)


def _tet_blocks(m, path: Path) -> list[int]:
    blocks = [i for i, b in enumerate(m.cells) if b.type in _TET]
    if not blocks:
        raise MeshError(f"{path}: no tetrahedra (tetra or tetra10) in the mesh; found "
                        f"{sorted({b.type for b in m.cells})}")
    other = sorted({b.type for b in m.cells if b.type not in _TET and b.type not in _LOWER_DIM})
    if other:
        counts = ", ".join(f"{sum(len(b.data) for b in m.cells if b.type == t)} {t}" for t in other)
        # dropping them would silently remove part of the body (its mass and stiffness)
        raise MeshError(f"{path}: unsupported solid elements ({counts}); expected only tetrahedra "
                        "(tetra or tetra10, e.g. Abaqus C3D4/C3D10, Nastran CTETRA)")
    kinds = {m.cells[i].type for i in blocks}
    if len(kinds) > 1:
        raise MeshError(f"{path}: mixed linear and quadratic tetrahedra are not supported")
    return blocks


def _warn_dropped(path: Path, names: list[str], what: str) -> None:
    """Groups without the ``interface:`` prefix are ignored once any group has it: say so, since a
    misspelt prefix (``interfce:hub``) would otherwise make an interface vanish without a word."""
    if names:
        log.warning("%s: %s(s) %s ignored: not named 'interface:<name>' while other groups are",
                    path, what, names)


def _from_gmsh(m, path: Path) -> SolidMesh:
    blocks = _tet_blocks(m, path)
    phys = m.cell_data.get("gmsh:physical")
    names = {(int(v[1]), int(v[0])): k for k, v in m.field_data.items()}  # (dim, tag) -> name
    tets = np.concatenate([m.cells[i].data for i in blocks])
    mat_tags = (np.concatenate([phys[i] for i in blocks]) if phys is not None
                else np.full(len(tets), -1))
    mat_names: list[str] = []
    materials = np.full(len(tets), -1, dtype=np.int64)
    for tag in np.unique(mat_tags):
        label = names.get((3, int(tag)))
        if label is None:
            continue
        kind, bare = _split_name(label)
        if kind == "interface":
            continue
        mat_names.append(bare)
        materials[mat_tags == tag] = len(mat_names) - 1
    surf: dict[str, list[np.ndarray]] = {}
    prefixed: dict[str, bool] = {}
    if phys is not None:
        for i, b in enumerate(m.cells):
            if b.type not in _TRI:
                continue
            for tag in np.unique(phys[i]):
                label = names.get((2, int(tag)))
                if label is None:
                    continue
                kind, bare = _split_name(label)
                if kind == "material":
                    continue
                surf.setdefault(bare, []).append(b.data[phys[i] == tag])
                prefixed[bare] = kind == "interface"
    if any(prefixed.values()):
        _warn_dropped(path, [k for k, v in prefixed.items() if not v], "surface group")
        surf = {k: v for k, v in surf.items() if prefixed[k]}
    for label, (tag, dim) in m.field_data.items():
        kind, bare = _split_name(label)
        if kind == "interface" and bare not in surf:
            # a typo'd or empty group would otherwise vanish and --frame/--frm would not find it
            raise MeshError(f"{path}: physical group {label!r} (dimension {int(dim)}) has no surface "
                            "triangles; an interface must be a surface group with mesh elements")
    nodes = {k: np.concatenate([a.ravel() for a in v]) for k, v in surf.items()}
    faces = {k: np.concatenate([a[:, :3] for a in v]) for k, v in surf.items()}
    mesh = _compact(m.points, tets, materials, mat_names, nodes, faces, None, path)
    tags = _msh_element_tags(path, len(tets))
    return mesh if tags is None else dataclasses.replace(mesh, element_ids=tags)


def _from_deck(deck, path: Path, units: str) -> SolidMesh:
    """SolidMesh (SI) from a parsed deck: sections/MAT1 first, ``material_<name>`` sets as fallback;
    deck couplings and ``interface_<name>`` node sets as interfaces (every node set when neither)."""
    L, S, D = unit_factors(units)
    n_el = len(deck.tets)
    materials = np.full(n_el, -1, dtype=np.int64)
    mat_names: list[str] = []
    for e, name in enumerate(deck.element_material):
        if name is None:
            continue
        if name not in mat_names:
            mat_names.append(name)
        materials[e] = mat_names.index(name)
    for label, idx in deck.element_sets.items():
        kind, bare = _split_name(label)
        if kind != "material" or not len(idx):
            continue
        free = idx[materials[idx] < 0]  # a section in the deck wins over the naming convention
        if len(free):
            if bare not in mat_names:
                mat_names.append(bare)
            materials[free] = mat_names.index(bare)
    values = {k: (E * S, nu, rho * D) for k, (E, nu, rho) in deck.materials.items()}
    nodes: dict[str, np.ndarray] = {}
    weights: dict[str, np.ndarray] = {}
    masters: dict[str, np.ndarray] = {}
    kinds: dict[str, str] = {}
    for c in deck.couplings:
        if c.name in nodes:
            raise MeshError(f"{c.where}: coupling {c.name!r} is defined twice")
        nodes[c.name] = c.nodes
        masters[c.name] = deck.points[c.ref] * L
        kinds[c.name] = c.kind
        if c.weights is not None:
            weights[c.name] = c.weights
    sets, prefixed = {}, {}
    for label, idx in deck.node_sets.items():
        kind, bare = _split_name(label)
        if kind == "material":
            continue
        sets[bare] = idx
        prefixed[bare] = kind == "interface"
    if deck.couplings:
        sets = {k: v for k, v in sets.items() if prefixed[k]}  # the rest: the couplings' patches
    elif any(prefixed.values()) and deck.dialect == "abaqus":  # every Nastran SET1 is an interface
        _warn_dropped(path, [k for k, v in prefixed.items() if not v], "node set")
        sets = {k: v for k, v in sets.items() if prefixed[k]}
    for name, idx in sets.items():
        if name in nodes:
            raise MeshError(f"{path}: interface {name!r} is both a deck coupling and a node set")
        nodes[name] = idx
    mesh = _compact(deck.points * L, deck.tets, materials, mat_names, nodes, {}, deck.node_ids, path,
                    weights=weights, element_ids=deck.element_ids)
    return dataclasses.replace(mesh, material_values=values, interface_masters=masters,
                               interface_kinds=kinds, units=units)


def _compact(points, tets, materials, mat_names, iface_nodes, iface_faces, node_ids, path, *,
             weights=None, element_ids=None):
    """Drop nodes no tetrahedron uses; renumber connectivity and groups (weights follow their nodes)."""
    points = np.asarray(points, dtype=float)[:, :3]
    tets = np.asarray(tets, dtype=np.int64)
    used = np.unique(tets)
    new = np.full(len(points), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    ifaces, faces, wts, off = {}, {}, {}, {}
    for name, nodes in iface_nodes.items():
        nodes = np.asarray(nodes, dtype=np.int64)
        uniq, first = np.unique(nodes, return_index=True)
        mapped = new[uniq]
        keep = mapped >= 0
        ifaces[name] = mapped[keep]
        if weights and name in weights:
            wts[name] = np.asarray(weights[name], dtype=float)[first][keep]
        if (~keep).any():
            off[name] = int((~keep).sum())
            if keep.any():
                log.warning("%s: interface %r: %d of its %d node(s) are not on the solid (no tetrahedron "
                            "uses them) and are left out", path, name, off[name], len(uniq))
        if name in iface_faces:
            f = new[iface_faces[name]]
            faces[name] = f[(f >= 0).all(axis=1)]
    ids = np.arange(1, len(points) + 1) if node_ids is None else np.asarray(node_ids)
    log.info("%s: %d nodes used of %d", path, len(used), len(points))
    return SolidMesh(points[used], new[tets], materials, tuple(mat_names), ifaces, faces,
                     ids[used], element_ids, str(path), interface_weights=wts, interface_off_solid=off)
