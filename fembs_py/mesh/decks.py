"""Own readers of Abaqus ``.inp`` and Nastran ``.bdf`` decks: geometry, sets, materials,
sections and couplings, with the file and line of every error.

meshio reads the geometry of both but drops element ids, materials, sections and coupling
cards and reports a truncated file with numpy's text; these readers keep what a reduction
needs and nothing else. Values stay in the deck's units; :mod:`fembs_py.mesh.read`
converts them to SI.

Supported, Abaqus: ``*NODE``, ``*ELEMENT`` (C3D4*, C3D10*), ``*NSET``/``*ELSET`` (also
``GENERATE``), ``*MATERIAL`` with ``*ELASTIC`` (isotropic) and ``*DENSITY``, ``*SOLID
SECTION``, ``*SURFACE`` (element faces ``S1``-``S4`` or nodes), ``*COUPLING`` with
``*KINEMATIC`` or ``*DISTRIBUTING``, ``*INCLUDE``. Nastran (small, large and free field):
``GRID``, ``CTETRA`` (4 or 10 grids), ``PSOLID``, ``MAT1``, ``SET1``, ``RBE2``, ``RBE3``.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MeshError

log = logging.getLogger(__name__)

#: Abaqus keywords that belong to the *MATERIAL above them.
_MATERIAL_OPTIONS = ("ELASTIC", "DENSITY", "EXPANSION", "DAMPING", "PLASTIC", "CONDUCTIVITY", "SPECIFIC HEAT")
#: Abaqus C3D4/C3D10 faces S1..S4 as local vertex numbers (0-based), Abaqus manual convention.
ABAQUS_FACES = ((0, 1, 2), (0, 3, 1), (1, 3, 2), (2, 3, 0))


@dataclass
class Coupling:
    """A deck coupling: reference node + patch (node indices into the deck's node list)."""

    name: str
    kind: str  # "rbe2" or "rbe3"
    ref: int  # node index of the reference (independent) node
    nodes: np.ndarray
    weights: np.ndarray | None = None  # per patch node (RBE3, weighted node surfaces)
    where: str = ""


@dataclass
class Deck:
    """Raw deck content in the file's units; indices are 0-based positions in ``points``."""

    points: np.ndarray
    node_ids: np.ndarray
    tets: np.ndarray
    element_ids: np.ndarray
    element_material: list  # material name per element or None
    materials: dict  # name -> (E, nu, rho) in the deck's units
    node_sets: dict  # name -> node indices (naming-convention interfaces)
    element_sets: dict  # name -> element indices (naming-convention materials)
    couplings: list = field(default_factory=list)
    dialect: str = "abaqus"


class _Lines:
    """Lines of a file (and its includes) with (file, line number) for messages."""

    def __init__(self, path: Path):
        self.items: list[tuple[str, Path, int]] = []
        self._add(path, 0)

    def _add(self, path: Path, depth: int) -> None:
        if depth > 10:
            raise MeshError(f"{path}: *INCLUDE nested more than 10 deep")
        with open(path, encoding="utf-8", errors="replace") as f:
            text = f.read().splitlines()
        for k, line in enumerate(text, start=1):
            if line[:8].upper().startswith("*INCLUDE"):
                m = re.search(r"INPUT\s*=\s*([^,]+)", line, re.IGNORECASE)
                if not m:
                    raise MeshError(f"{path}:{k}: *INCLUDE without INPUT=<file>")
                inc = Path(m.group(1).strip().strip('"'))
                inc = inc if inc.is_absolute() else path.parent / inc
                if not inc.is_file():
                    raise MeshError(f"{path}:{k}: *INCLUDE file {str(inc)!r} does not exist")
                self._add(inc, depth + 1)
            else:
                self.items.append((line, path, k))


def _where(path: Path, line: int) -> str:
    return f"{path}:{line}"


# ----------------------------------------------------------------------------- Abaqus

def _params(line: str) -> tuple[str, dict[str, str]]:
    parts = [p.strip() for p in line.lstrip("*").split(",")]
    key = re.sub(r"\s+", " ", parts[0]).upper()
    params = {}
    for p in parts[1:]:
        if not p:
            continue
        k, _, v = p.partition("=")
        params[re.sub(r"\s+", " ", k.strip()).upper()] = v.strip()
    return key, params


def read_abaqus(path: Path) -> Deck:
    """Parse an Abaqus/CalculiX ``.inp`` deck (see the module docstring for what is read)."""
    lines = _Lines(path)
    # blocks: (keyword, params, [(data line, file, no)], (file, no) of the keyword)
    blocks: list[tuple[str, dict, list, tuple]] = []
    for text, f, k in lines.items:
        s = text.strip()
        if not s or s.startswith("**"):
            continue
        if s.startswith("*"):
            key, params = _params(s)
            blocks.append((key, params, [], (f, k)))
        elif blocks:
            blocks[-1][2].append((s, f, k))
        else:
            raise MeshError(f"{_where(f, k)}: data line before any *KEYWORD; not an Abaqus deck?")
    node_rows: list[tuple[int, float, float, float]] = []
    elems: list[tuple[int, list[int], str | None, tuple]] = []
    nsets: dict[str, list] = {}
    elsets: dict[str, list] = {}
    display: dict[str, str] = {}
    materials: dict[str, tuple] = {}
    sections: list[tuple[str, str, tuple]] = []
    surfaces: dict[str, tuple[str, list]] = {}
    couplings: list[tuple[dict, str, tuple]] = []
    ignored: dict[str, int] = {}
    current_mat: str | None = None
    mat_parts: dict[str, dict] = {}
    for i, (key, params, data, (f, k)) in enumerate(blocks):
        at = _where(f, k)
        if key != "MATERIAL" and key not in _MATERIAL_OPTIONS:
            current_mat = None
        if key == "NODE":
            for s, fl, kl in data:
                vals = _numbers(s, fl, kl, "*NODE", float)
                if len(vals) < 3:
                    raise MeshError(f"{_where(fl, kl)}: *NODE line has {len(vals)} value(s), expected "
                                    "id, x, y[, z]: the file looks truncated or malformed")
                node_rows.append((int(vals[0]), *vals[1:4], *([0.0] * (4 - len(vals)))))
            if "NSET" in params:
                _add_set(nsets, display, params["NSET"], [int(_numbers(s, fl, kl, "*NODE", float)[0])
                                                          for s, fl, kl in data])
        elif key == "ELEMENT":
            etype = params.get("TYPE", "").upper()
            if not etype:
                raise MeshError(f"{at}: *ELEMENT without TYPE=")
            nn = 10 if etype.startswith("C3D10") else 4 if etype.startswith("C3D4") else 0
            numbers = [(v, fl, kl) for s, fl, kl in data for v in _numbers(s, fl, kl, "*ELEMENT", int)]
            if nn == 0:
                if etype.startswith("C3D"):
                    raise MeshError(f"{at}: unsupported solid element type {etype}; expected tetrahedra "
                                    "(C3D4 or C3D10): dropping them would remove part of the body")
                ignored[etype] = ignored.get(etype, 0) + 1
                continue
            if len(numbers) % (nn + 1):
                last = data[-1] if data else (None, f, k)
                raise MeshError(f"{_where(last[1], last[2])}: *ELEMENT, TYPE={etype}: the last element has "
                                f"{len(numbers) % (nn + 1)} of {nn + 1} numbers (id and {nn} nodes): the file "
                                "looks truncated or malformed")
            ids = []
            for j in range(0, len(numbers), nn + 1):
                row = numbers[j:j + nn + 1]
                elems.append((row[0][0], [v for v, _, _ in row[1:]], None, (row[0][1], row[0][2])))
                ids.append(row[0][0])
            if "ELSET" in params:
                _add_set(elsets, display, params["ELSET"], ids)
        elif key in ("NSET", "ELSET"):
            name = params.get(key)
            if not name:
                raise MeshError(f"{at}: *{key} without {key}=<name>")
            target = nsets if key == "NSET" else elsets
            members: list = []
            for s, fl, kl in data:
                toks = [t.strip() for t in s.split(",") if t.strip()]
                if "GENERATE" in params:
                    v = _numbers(s, fl, kl, f"*{key}, GENERATE", int)
                    if len(v) not in (2, 3):
                        raise MeshError(f"{_where(fl, kl)}: *{key}, GENERATE expects start, end[, step]")
                    members.extend(range(v[0], v[1] + 1, v[2] if len(v) == 3 else 1))
                    continue
                for t in toks:
                    if re.fullmatch(r"[+-]?\d+", t):
                        members.append(int(t))
                    elif t.upper() in target:
                        members.extend(target[t.upper()])
                    else:
                        raise MeshError(f"{_where(fl, kl)}: *{key} {name}: {t!r} is neither an id nor a "
                                        f"defined {key.lower()}")
            _add_set(target, display, name, members)
        elif key == "MATERIAL":
            current_mat = params.get("NAME")
            if not current_mat:
                raise MeshError(f"{at}: *MATERIAL without NAME=")
            mat_parts[current_mat.upper()] = {"name": current_mat, "at": at}
        elif key in ("ELASTIC", "DENSITY"):
            if current_mat is None:
                raise MeshError(f"{at}: *{key} outside a *MATERIAL")
            if key == "ELASTIC" and params.get("TYPE", "ISOTROPIC").upper() != "ISOTROPIC":
                raise MeshError(f"{at}: *ELASTIC, TYPE={params['TYPE']} in material {current_mat}: only "
                                "isotropic elasticity is supported")
            if not data:
                raise MeshError(f"{at}: *{key} of material {current_mat} has no data line")
            if len(data) > 1:
                raise MeshError(f"{_where(data[1][1], data[1][2])}: *{key} of material {current_mat}: "
                                "temperature-dependent data is not supported (one data line expected)")
            v = _numbers(data[0][0], data[0][1], data[0][2], f"*{key}", float)
            need = 2 if key == "ELASTIC" else 1
            if len(v) < need:
                raise MeshError(f"{_where(data[0][1], data[0][2])}: *{key} of material {current_mat}: "
                                f"expected {'E, nu' if need == 2 else 'rho'}")
            mat_parts[current_mat.upper()][key] = v[:need]
        elif key == "SOLID SECTION":
            if "ELSET" not in params or "MATERIAL" not in params:
                raise MeshError(f"{at}: *SOLID SECTION needs ELSET= and MATERIAL=")
            sections.append((params["ELSET"], params["MATERIAL"], at))
        elif key == "SURFACE":
            name = params.get("NAME")
            if not name:
                raise MeshError(f"{at}: *SURFACE without NAME=")
            surfaces[name.upper()] = (params.get("TYPE", "ELEMENT").upper(), data)
        elif key == "COUPLING":
            nxt = blocks[i + 1][0] if i + 1 < len(blocks) else ""
            if nxt not in ("KINEMATIC", "DISTRIBUTING"):
                raise MeshError(f"{at}: *COUPLING must be followed by *KINEMATIC or *DISTRIBUTING, got "
                                f"{('*' + nxt) if nxt else 'the end of the file'}")
            couplings.append((params, "rbe2" if nxt == "KINEMATIC" else "rbe3", (f, k)))
        elif key == "STEP":
            break  # history data: no model definition follows
    if ignored:
        log.warning("%s: element types not used by the solid model ignored: %s", path,
                    ", ".join(f"{t} ({n} block(s))" for t, n in sorted(ignored.items())))
    if not node_rows:
        raise MeshError(f"{path}: no *NODE data; not an Abaqus deck or the file looks truncated")
    rows = np.array(node_rows)
    node_ids = rows[:, 0].astype(np.int64)
    uniq, cnt = np.unique(node_ids, return_counts=True)
    if (cnt > 1).any():
        raise MeshError(f"{path}: node id {int(uniq[cnt > 1][0])} defined {int(cnt.max())} times in *NODE")
    lookup = {int(g): j for j, g in enumerate(node_ids)}
    if not elems:
        raise MeshError(f"{path}: no tetrahedra (*ELEMENT, TYPE=C3D4 or C3D10) in the deck")
    kinds = {len(e[1]) for e in elems}
    if len(kinds) > 1:
        raise MeshError(f"{path}: mixed linear and quadratic tetrahedra are not supported")
    eids = np.array([e[0] for e in elems], dtype=np.int64)
    tets = np.empty((len(elems), kinds.pop()), dtype=np.int64)
    for j, (eid, nodes, _, (fl, kl)) in enumerate(elems):
        try:
            tets[j] = [lookup[n] for n in nodes]
        except KeyError as exc:
            raise MeshError(f"{_where(fl, kl)}: element {eid} refers to node {exc.args[0]}, which no *NODE "
                            "line defines: the file looks truncated or malformed") from None
    elookup = {int(e): j for j, e in enumerate(eids)}
    mats = {}
    for key, parts in mat_parts.items():
        if "ELASTIC" not in parts or "DENSITY" not in parts:
            missing = [k for k in ("ELASTIC", "DENSITY") if k not in parts]
            mats[key] = MeshError(f"{parts['at']}: material {parts['name']} has no *{' or *'.join(missing)}")
            continue
        mats[key] = (parts["name"], parts["ELASTIC"][0], parts["ELASTIC"][1], parts["DENSITY"][0])
    element_material: list = [None] * len(eids)
    used_mats: dict[str, tuple] = {}
    for elset, mat, at in sections:
        if elset.upper() not in elsets:
            raise MeshError(f"{at}: *SOLID SECTION refers to element set {elset!r}, which is not defined")
        entry = mats.get(mat.upper())
        if entry is None:
            raise MeshError(f"{at}: *SOLID SECTION refers to material {mat!r}, which no *MATERIAL defines")
        if isinstance(entry, MeshError):
            raise entry
        used_mats[entry[0]] = entry[1:]
        for e in elsets[elset.upper()]:
            if e in elookup:
                element_material[elookup[e]] = entry[0]
    node_sets = {display[k]: _indices(v, lookup, path, f"*NSET {display[k]}") for k, v in nsets.items()}
    element_sets = {display[k]: np.array([elookup[e] for e in v if e in elookup], dtype=np.int64)
                    for k, v in elsets.items()}
    out = []
    for params, kind, (f, k) in couplings:
        at = _where(f, k)
        name = params.get("CONSTRAINT NAME")
        if not name or "REF NODE" not in params or "SURFACE" not in params:
            raise MeshError(f"{at}: *COUPLING needs CONSTRAINT NAME=, REF NODE= and SURFACE=")
        ref = params["REF NODE"]
        if re.fullmatch(r"\d+", ref):
            if int(ref) not in lookup:
                raise MeshError(f"{at}: *COUPLING {name}: reference node {ref} is not defined")
            ref_idx = lookup[int(ref)]
        elif ref.upper() in nsets and len(set(nsets[ref.upper()])) == 1:
            ref_idx = lookup[nsets[ref.upper()][0]]
        else:
            raise MeshError(f"{at}: *COUPLING {name}: REF NODE={ref} must be a node id or a one-node set")
        surf = surfaces.get(params["SURFACE"].upper())
        if surf is None:
            raise MeshError(f"{at}: *COUPLING {name}: surface {params['SURFACE']!r} is not defined")
        nodes, weights = _surface_nodes(surf, name, nsets, elsets, lookup, elookup, tets)
        out.append(Coupling(name, kind, ref_idx, nodes, weights, at))
    return Deck(rows[:, 1:4], node_ids, tets, eids, element_material,
                {k: v for k, v in used_mats.items()}, node_sets, element_sets, out)


def _surface_nodes(surf, name, nsets, elsets, lookup, elookup, tets):
    kind, data = surf
    if kind == "NODE":
        nodes, weights = [], []
        for s, fl, kl in data:
            toks = [t.strip() for t in s.split(",")]
            label = toks[0]
            w = float(toks[1]) if len(toks) > 1 and toks[1] else 1.0
            ids = [int(label)] if re.fullmatch(r"\d+", label) else nsets.get(label.upper())
            if ids is None:
                raise MeshError(f"{_where(fl, kl)}: surface of *COUPLING {name}: {label!r} is neither a node "
                                "id nor a node set")
            for g in ids:
                if g not in lookup:
                    raise MeshError(f"{_where(fl, kl)}: surface of *COUPLING {name}: node {g} is not defined")
                nodes.append(lookup[g])
                weights.append(w)
        w = np.array(weights)
        return np.array(nodes, dtype=np.int64), (None if np.all(w == 1.0) else w)
    nodes = []
    for s, fl, kl in data:
        toks = [t.strip() for t in s.split(",")]
        m = re.fullmatch(r"S([1-4])", toks[1].upper()) if len(toks) > 1 else None
        if m is None:
            raise MeshError(f"{_where(fl, kl)}: element surface of *COUPLING {name}: expected 'ELSET, Sn' "
                            f"with n = 1..4 (tetrahedron faces), got {s!r}")
        label = toks[0]
        els = [int(label)] if re.fullmatch(r"\d+", label) else elsets.get(label.upper())
        if els is None:
            raise MeshError(f"{_where(fl, kl)}: surface of *COUPLING {name}: {label!r} is neither an element "
                            "id nor an element set")
        face = ABAQUS_FACES[int(m.group(1)) - 1]
        local = list(face)
        if tets.shape[1] == 10:
            from .model import TET10_EDGES

            edges = {frozenset(e): 4 + j for j, e in enumerate(TET10_EDGES)}
            local += [edges[frozenset((face[a], face[(a + 1) % 3]))] for a in range(3)]
        for e in els:
            if e not in elookup:
                raise MeshError(f"{_where(fl, kl)}: surface of *COUPLING {name}: element {e} is not a tetrahedron "
                                "of the deck")
            nodes.extend(tets[elookup[e], local])
    return np.unique(np.array(nodes, dtype=np.int64)), None


def _add_set(target: dict, display: dict, name: str, members: list) -> None:
    key = name.upper()
    display.setdefault(key, name)
    target.setdefault(key, []).extend(members)


def _indices(ids, lookup, path, what) -> np.ndarray:
    missing = [g for g in ids if g not in lookup]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise MeshError(f"{path}: {what} refers to node or set id {missing[0]}{more}, which the file does not "
                        "define")
    return np.array([lookup[g] for g in ids], dtype=np.int64)


def _numbers(s: str, f: Path, k: int, what: str, kind) -> list:
    out = []
    for t in s.split(","):
        t = t.strip()
        if not t:
            continue
        try:
            out.append(int(t) if kind is int else float(t.upper().replace("D", "E")))
        except ValueError:
            raise MeshError(f"{_where(f, k)}: {what}: {t!r} is not a{'n integer' if kind is int else ' number'}: "
                            "the file looks truncated or malformed") from None
    return out


# ----------------------------------------------------------------------------- Nastran

@dataclass
class Card:
    name: str
    fields: list[str]
    path: Path
    line: int
    comment: str = ""

    @property
    def where(self) -> str:
        return _where(self.path, self.line)


def nastran_cards(path: Path):
    """Bulk data cards of a Nastran deck (small, large ``*`` and free field), with line numbers.

    Executive and case control before ``BEGIN BULK`` are skipped; reading stops at ``ENDDATA``.
    """
    items = _Lines(path).items
    bulk = any(t.upper().startswith("BEGIN BULK") for t, _, _ in items)
    inside = not bulk
    comment = ""
    card: Card | None = None
    for text, f, k in items:
        if not inside:
            inside = text.upper().startswith("BEGIN BULK")
            continue
        if text.startswith("$"):
            comment = text
            continue
        if not text.strip():
            continue
        head = text[:8] if "," not in text else text.split(",")[0]
        cont = head[:1] in ("+", "*") or (head.strip() == "" and "," not in text[:1]) or text.startswith(",")
        fields = _card_fields(text)
        if cont and card is not None:
            card.fields += fields[1:]
            continue
        if card is not None:
            yield card
        name = fields[0].strip().upper()
        if name == "ENDDATA":
            return
        card = Card(name.rstrip("*"), fields[1:], f, k, comment)
        comment = ""
    if card is not None:
        yield card
    if bulk:
        log.warning("%s: no ENDDATA card: the file may be truncated", path)


def _card_fields(line: str) -> list[str]:
    if "," in line:
        out = [s.strip() for s in line.split(",")]
        if len(out) == 10 and out[-1].startswith("+"):  # free field with a continuation marker
            out = out[:-1]
        return out
    large = line[:8].rstrip().endswith("*") or line.startswith("*")
    w = 16 if large else 8
    out = [line[:8].strip()]
    n = 4 if large else 8
    out += [line[8 + j * w: 8 + (j + 1) * w].strip() for j in range(n)]
    return out


def nastran_float(text: str) -> float | None:
    """Nastran real: '2.1e11', '2.1+11', '7850.', '-.5-3', or blank (None)."""
    t = text.strip().upper().replace("D", "E")
    if not t:
        return None
    m = re.match(r"^([+-]?[0-9]*\.?[0-9]*)([+-][0-9]+)$", t)
    if m and m.group(1) not in ("", "+", "-"):
        t = f"{m.group(1)}E{m.group(2)}"
    return float(t)


def _int(card: Card, j: int, what: str) -> int:
    try:
        return int(card.fields[j])
    except (ValueError, IndexError):
        got = card.fields[j] if j < len(card.fields) else "nothing"
        raise MeshError(f"{card.where}: {card.name} field {j + 2} ({what}): expected an integer, got {got!r}: "
                        "the file looks truncated or malformed") from None


def _real(card: Card, j: int, what: str) -> float | None:
    try:
        return nastran_float(card.fields[j]) if j < len(card.fields) else None
    except ValueError:
        raise MeshError(f"{card.where}: {card.name} field {j + 2} ({what}): expected a number, got "
                        f"{card.fields[j]!r}: the file looks truncated or malformed") from None


def _grid_list(card: Card, vals: list[str]) -> list[int]:
    out: list[int] = []
    k = 0
    vals = [v for v in vals if v]
    while k < len(vals):
        if k + 2 < len(vals) and vals[k + 1].upper() == "THRU":
            out.extend(range(int(vals[k]), int(vals[k + 2]) + 1))
            k += 3
            continue
        try:
            out.append(int(vals[k]))
        except ValueError:
            raise MeshError(f"{card.where}: {card.name}: expected a grid id, got {vals[k]!r}") from None
        k += 1
    return out


_HMNAME = re.compile(r'^\$HMNAME\s+\w+\s+(\d+)\s*"([^"]+)"', re.IGNORECASE)
_SOLIDS = ("CHEXA", "CPENTA", "CPYRAM")


def read_nastran(path: Path) -> Deck:
    """Parse a Nastran bulk deck (see the module docstring for what is read)."""
    grids: list[tuple] = []
    tets: list[tuple] = []
    psolid: dict[int, int] = {}
    mat1: dict[int, tuple] = {}
    sets: dict[str, list[int]] = {}
    rbes: list[Card] = []
    ignored: dict[str, int] = {}
    for c in nastran_cards(path):
        if c.name == "GRID":
            gid = _int(c, 0, "ID")
            cp = c.fields[1] if len(c.fields) > 1 else ""
            if cp not in ("", "0"):
                raise MeshError(f"{c.where}: GRID {gid} is given in coordinate system CP={cp}; only the basic "
                                "system (CP blank or 0) is supported")
            xyz = [_real(c, j, "coordinate") for j in (2, 3, 4)]
            if len(c.fields) < 3 or xyz[0] is None:
                raise MeshError(f"{c.where}: GRID {gid} has no coordinates: the file looks truncated or malformed")
            grids.append((gid, *[v or 0.0 for v in xyz], c))
        elif c.name == "CTETRA":
            eid, pid = _int(c, 0, "EID"), _int(c, 1, "PID")
            g = [v for v in c.fields[2:12] if v]
            if len(g) not in (4, 10):
                raise MeshError(f"{c.where}: CTETRA {eid} has {len(g)} grid(s), expected 4 or 10: the file looks "
                                "truncated or malformed")
            tets.append((eid, pid, [_int(c, 2 + j, "grid") for j in range(len(g))], c))
        elif c.name == "PSOLID":
            psolid[_int(c, 0, "PID")] = _int(c, 1, "MID")
        elif c.name == "MAT1":
            mid = _int(c, 0, "MID")
            E, G, nu, rho = (_real(c, j, w) for j, w in ((1, "E"), (2, "G"), (3, "NU"), (4, "RHO")))
            if nu is None and E and G:
                nu = E / (2 * G) - 1
            if E is None and G and nu is not None:
                E = 2 * G * (1 + nu)
            hm = _HMNAME.match(c.comment)
            mat1[mid] = (E, nu, rho, c, hm.group(2) if hm and int(hm.group(1)) == mid else f"mat{mid}")
        elif c.name == "SET1":
            sid = _int(c, 0, "SID")
            m = _HMNAME.match(c.comment)
            name = m.group(2) if m and int(m.group(1)) == sid else f"set{sid}"
            sets.setdefault(name, []).extend(_grid_list(c, c.fields[1:]))
        elif c.name in ("RBE2", "RBE3"):
            rbes.append(c)
        elif c.name in _SOLIDS:
            raise MeshError(f"{c.where}: unsupported solid element {c.name}; expected only CTETRA "
                            "(dropping it would remove part of the body)")
        elif c.name.startswith("C") and not c.name.startswith("CORD"):
            ignored[c.name] = ignored.get(c.name, 0) + 1
    if ignored:
        log.warning("%s: cards not used by the solid model ignored: %s", path,
                    ", ".join(f"{n} x {t}" for t, n in sorted(ignored.items())))
    if not grids:
        raise MeshError(f"{path}: no GRID cards; not a Nastran bulk deck or the file looks truncated")
    if not tets:
        raise MeshError(f"{path}: no tetrahedra (CTETRA) in the deck")
    node_ids = np.array([g[0] for g in grids], dtype=np.int64)
    uniq, cnt = np.unique(node_ids, return_counts=True)
    if (cnt > 1).any():
        raise MeshError(f"{path}: GRID {int(uniq[cnt > 1][0])} is defined {int(cnt.max())} times")
    lookup = {int(g): j for j, g in enumerate(node_ids)}
    if len({len(t[2]) for t in tets}) > 1:
        raise MeshError(f"{path}: mixed linear and quadratic tetrahedra are not supported")
    conn = np.empty((len(tets), len(tets[0][2])), dtype=np.int64)
    for j, (eid, _, g, c) in enumerate(tets):
        try:
            conn[j] = [lookup[v] for v in g]
        except KeyError as exc:
            raise MeshError(f"{c.where}: CTETRA {eid} refers to GRID {exc.args[0]}, which the deck does not "
                            "define: the file looks truncated or malformed") from None
    materials: dict[str, tuple] = {}
    element_material: list = []
    for eid, pid, _, c in tets:
        mid = psolid.get(pid)
        entry = mat1.get(mid) if mid is not None else None
        if entry is None:
            element_material.append(f"pid{pid}")  # naming fallback; fe.model says what is missing
            continue
        E, nu, rho, mc, name = entry
        if E is None or nu is None or not rho:
            raise MeshError(f"{mc.where}: MAT1 {mid} (PSOLID {pid}) needs E (or G), NU and a non-zero RHO for a "
                            f"dynamic model; got E={E}, NU={nu}, RHO={rho}")
        materials[name] = (E, nu, rho)
        element_material.append(name)
    node_sets = {name: _indices(v, lookup, path, f"SET1 {name!r}") for name, v in sets.items()}
    couplings = [_rbe(c, lookup) for c in rbes]
    pts = np.array([g[1:4] for g in grids], dtype=float)
    return Deck(pts, node_ids, conn, np.array([t[0] for t in tets], dtype=np.int64), element_material,
                materials, node_sets, {}, couplings, "nastran")


def _rbe(c: Card, lookup: dict) -> Coupling:
    eid = _int(c, 0, "EID")
    m = _HMNAME.match(c.comment)
    name = m.group(2) if m else f"{c.name.lower()}_{eid}"

    def idx(g: int) -> int:
        if g not in lookup:
            raise MeshError(f"{c.where}: {c.name} {eid} refers to GRID {g}, which the deck does not define")
        return lookup[g]

    if c.name == "RBE2":
        gn = _int(c, 1, "GN")
        cm = c.fields[2] if len(c.fields) > 2 else ""
        if sorted(cm) != list("123456"):
            log.warning("%s: RBE2 %d couples components %r; fembs couples all six (123456)", c.where, eid, cm)
        vals = [v for v in c.fields[3:] if v]
        if vals and ("." in vals[-1] or "E" in vals[-1].upper()):
            vals = vals[:-1]  # ALPHA (thermal expansion): no effect here
        nodes = _grid_list(c, vals)
        return Coupling(name, "rbe2", idx(gn), np.array([idx(g) for g in nodes], dtype=np.int64), None, c.where)
    ref = _int(c, 2, "REFGRID")
    vals = [v for v in c.fields[4:] if v]
    nodes, weights = [], []
    w = None
    k = 0
    while k < len(vals):
        v = vals[k]
        if v.upper() in ("UM", "ALPHA", "STRESS"):
            break
        if "." in v or "E" in v.upper()[1:]:
            w = nastran_float(v)
            k += 2  # weight, then the component code
            continue
        if w is None:
            raise MeshError(f"{c.where}: RBE3 {eid}: expected a real weight WT1 before the grids, got {v!r}")
        for g in _grid_list(c, [v]):
            nodes.append(idx(g))
            weights.append(w)
        k += 1
    if not nodes:
        raise MeshError(f"{c.where}: RBE3 {eid} has no dependent grids: the file looks truncated or malformed")
    return Coupling(name, "rbe3", idx(ref), np.array(nodes, dtype=np.int64), np.array(weights), c.where)
