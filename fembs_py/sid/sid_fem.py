"""The FEMBS ASCII dialect of the SID (``.SID_FEM``): reader and writer.

Layout and rules: ``docs/sid-format.md``. Header line ``<nNodes> <nModes> :No.
nodes, No. modes:<comment>``, then ``part`` / ``new modal = name`` / ``refmod``
/ ``frame`` with ``new node`` blocks / the body terms, each a Taylor block with
``order``, ``nrow``, ``ncol``, ``nq``, ``nqn``, ``structure`` and the nonzero
entries ``m0(row, col) = v`` and ``m1(row, mode, col) = v`` (1-based), numbers
with Fortran ``D`` exponents. The reader is one pass over the lines with
precompiled regular expressions; it checks every index, count and keyword and
raises :class:`~fembs_py.sid.errors.SIDFormatError` with the file and line.
"""

from __future__ import annotations

import logging
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SIDFormatError, SIDValueError
from ..files import atomic_output
from .io import GR_LAYOUTS
from .layout import LayoutChoice, check_layout_option, mode_to_axis_columns, resolve_layouts
from .model import (BODY_TERMS, SID, STRUCTURE_SYMMETRIC, STRUCTURE_UNIT, STRUCTURE_ZERO, Node,
                    Taylor)

# Column of the "=" sign and the widths of the FEMBS records.
_EQ_COL = 48
_RECORD = 49
_TERM_WIDTH = 8
_NAME_WIDTH = 80
_INDENT = {"part": 1, "modal": 6, "block": 11, "item": 16, "node": 21, "taylor": 26}

_ENTRY = re.compile(r"\s*m([01])\(\s*(\d+)\s*,\s*(\d+)\s*(?:,\s*(\d+)\s*)?\)\s*=\s*(\S+)\s*$")
_HEADER = re.compile(r"\s*(\d+)\s+(\d+)\s*:(.*)$")
_HEADER_LABEL = "No. nodes, No. modes:"
_IELASTQ = re.compile(r"ielastq\s*\(\s*(\d+)\s*\)$")
# Fortran drops the exponent letter when the exponent has three digits: 1.0-100.
_BARE_EXPONENT = re.compile(r"([+-]?(?:\d+\.?\d*|\.\d+))([+-]\d{3})$")
_D_TO_E = str.maketrans("Dd", "Ee")

_NODE_TERMS = {"origin": "origin", "phi": "phi", "psi": "psi", "ap": "AP", "sigma": "sigma"}
_NODE_REQUIRED = ("origin", "phi", "psi", "AP")
_BODY_TERMS = {t.lower(): t for t in BODY_TERMS}
#: Body terms a file may omit; they default to zero (structure 0).
OPTIONAL_BODY_TERMS = ("ksigma", "De")
_PARAMS = ("order", "nrow", "ncol", "nq", "nqn", "structure")

log = logging.getLogger(__name__)


def body_shapes(nq: int) -> dict[str, tuple[int, int]]:
    """Shapes (nrow, ncol) of the body terms for ``nq`` modes."""
    return {
        "mdCM": (3, 1), "J": (6, 1), "Ct": (nq, 3), "Cr": (nq, 3), "Me": (nq, nq),
        "Gr": (3, 3 * nq), "Ge": (nq, 3 * nq), "Oe": (nq, 6), "ksigma": (nq, 1),
        "Ke": (nq, nq), "De": (nq, nq),
    }


def node_shapes(nq: int) -> dict[str, tuple[int, int]]:
    """Shapes (nrow, ncol) of the node terms for ``nq`` modes."""
    return {"origin": (3, 1), "phi": (3, nq), "psi": (3, nq), "AP": (3, 3), "sigma": (6, nq)}


# --------------------------------------------------------------------------- reader
@dataclass
class _Block:
    """A parsed Taylor block before it becomes a :class:`Taylor`."""

    label: str
    line: int
    taylor: Taylor


class _Reader:
    def __init__(self, text: str, path: str):
        # split on "\n" only, so that line numbers are those of an editor
        self.lines = text.split("\n")
        self.last = len(self.lines) - (self.lines[-1] == "")  # number of the last line
        self.empty = not text.strip()
        self.pos = 0
        self.path = path
        self.nq: int | None = None

    # ---------------------------------------------------------------- lexing
    def error(self, message: str, line: int | None = None) -> SIDFormatError:
        return SIDFormatError(message, self.path, self.pos if line is None else line)

    def next_line(self, expected: str) -> tuple[int, str, str | None]:
        """Next non-blank line as (line number, normalized key, value or None)."""
        lines = self.lines
        while self.pos < len(lines):
            raw = lines[self.pos]
            self.pos += 1
            if raw.strip():
                key, sep, value = raw.partition("=")
                key = " ".join(key.split()).lower()
                return self.pos, key, (value.strip() if sep else None)
        raise self.error(f"unexpected end of file (truncated?); expected {expected}", self.last)

    def expect(self, key: str, *, value: bool = False) -> tuple[int, str | None]:
        line, got, val = self.next_line(f"'{key}'")
        if got != key:
            raise self.error(f"expected '{key}', found {self._show(got, val)}", line)
        if value and val is None:
            raise self.error(f"expected '{key} = <value>'", line)
        if not value and val is not None:
            raise self.error(f"'{key}' takes no value, found '= {val}'", line)
        return line, val

    @staticmethod
    def _show(key: str, value: str | None) -> str:
        text = key if value is None else f"{key} = {value}"
        return repr(text if len(text) <= 60 else text[:57] + "...")

    def number(self, text: str, what: str, line: int) -> float:
        try:
            v = float(text.translate(_D_TO_E))
        except ValueError:
            m = _BARE_EXPONENT.match(text)
            if m is None:
                raise self.error(f"{what}: expected a number, found {text!r}", line) from None
            v = float(f"{m.group(1)}e{m.group(2)}")
        if "_" in text or not math.isfinite(v):
            raise self.error(f"{what}: expected a finite number, found {text!r}", line)
        return v

    def _numbers(self, texts: list[str], lines_of: list[int], label: str) -> np.ndarray:
        """Convert number texts in one batch; on failure find the offending line."""
        joined = "\n".join(texts).translate(_D_TO_E)
        try:
            if "_" in joined:
                raise ValueError("underscore")
            v = np.array(list(map(float, joined.split("\n"))) if texts else [], dtype=float)
        except ValueError:
            v = np.array([self.number(t, label, line) for t, line in zip(texts, lines_of)])
        bad = ~np.isfinite(v)
        if bad.any():
            at = int(np.argmax(bad))
            self.number(texts[at], label, lines_of[at])  # raises with the line
        return v

    def integer(self, text: str | None, what: str, line: int) -> int:
        if text is None or not (text.strip().isascii() and text.strip().isdigit()):
            raise self.error(f"{what}: expected a non-negative integer, found {text!r}", line)
        return int(text)

    # ---------------------------------------------------------------- grammar
    def read(self) -> SID:
        n_nodes, n_modes, comment = self.header()
        self.expect("part")
        modal_line, name = self.expect("new modal", value=True)
        mass_line, mass, ielastq = self.refmod()
        nq = len(ielastq)
        if n_modes != nq:
            raise self.error(f"header says {n_modes} modes, but refmod has nelastq = {nq}", 1)
        nodes: list[tuple[int, Node]] = []
        body: dict[str, _Block] = {}
        while True:
            line, key, val = self.next_line("a body term block or 'end modal'")
            if key == "end modal" and val is None:
                end_line = line
                break
            if key == "frame" and val is None:
                if nodes:
                    raise self.error("a second 'frame' block", line)
                nodes = self.frame()
                if not nodes:
                    raise self.error("the frame has no nodes", line)
            elif key in _BODY_TERMS and val is None:
                term = _BODY_TERMS[key]
                if term in body:
                    first = body[term].line
                    raise self.error(f"duplicate block '{term}' (first at line {first})", line)
                body[term] = self.taylor(term, term, line, body_shapes(nq)[term])
            else:
                raise self.error(
                    f"unknown block {self._show(key, val)}; expected 'frame', one of "
                    f"{', '.join(BODY_TERMS)} or 'end modal'", line)
        self.expect("end part")
        while self.pos < len(self.lines):
            self.pos += 1
            if self.lines[self.pos - 1].strip():
                raise self.error("text after 'end part'")
        if not nodes:
            raise self.error("missing the 'frame' block with the nodes", end_line)
        if n_nodes != len(nodes):
            raise self.error(f"header says {n_nodes} nodes, but the frame has {len(nodes)}", 1)
        terms = {}
        shapes = body_shapes(nq)
        for term in BODY_TERMS:
            if term in body:
                terms[term] = body[term].taylor
            elif term in OPTIONAL_BODY_TERMS:
                terms[term] = Taylor.zeros(*shapes[term], nq, name=term)
            else:
                raise self.error(f"missing required term '{term}' (expected a '{term}' block "
                                 f"before 'end modal')", end_line)
        try:
            return SID(mass, ielastq, tuple(n for _, n in nodes), **terms, name=name or "",
                       comment=comment)
        except SIDValueError as exc:
            line = self._line_of(str(exc), body, nodes, mass_line, modal_line)
            raise self.error(str(exc), line) from None

    @staticmethod
    def _line_of(message: str, body: dict[str, _Block], nodes, mass_line: int,
                 modal_line: int) -> int:
        """Best line for a data-model error: the block its message names."""
        head = message.split(":", 1)[0].strip()
        if head in body:
            return body[head].line
        if "node" in message:
            for line, node in nodes:
                if repr(node.name) in message:
                    return line
        if "mass" in head:
            return mass_line
        return modal_line

    def header(self) -> tuple[int, int, str]:
        if self.empty:
            raise self.error("empty file; expected the header '<nNodes> <nModes> :No. nodes, "
                             "No. modes:<comment>'", 1)
        self.pos = 1
        m = _HEADER.match(self.lines[0])
        if m is None:
            raise self.error("expected the header line '<nNodes> <nModes> :No. nodes, No. modes:"
                             "<comment>'", 1)
        rest = m.group(3)
        comment = rest[len(_HEADER_LABEL):] if rest.startswith(_HEADER_LABEL) else rest
        return int(m.group(1)), int(m.group(2)), comment.strip()

    def refmod(self) -> tuple[int, float, tuple[str, ...]]:
        """(line of 'mass', mass, ielastq names)."""
        self.expect("refmod")
        mass = nelastq = mass_line = None
        names: dict[int, str] = {}
        while True:
            line, key, val = self.next_line("'mass', 'nelastq', 'ielastq (i)' or 'end refmod'")
            if key == "end refmod" and val is None:
                break
            m = _IELASTQ.match(key)
            if key == "mass" and mass is None:
                mass, mass_line = self.number(val or "", "refmod.mass", line), line
            elif key == "nelastq" and nelastq is None:
                nelastq = self.integer(val, "refmod.nelastq", line)
            elif m is not None and val is not None:
                i = int(m.group(1))
                if i in names:
                    raise self.error(f"duplicate 'ielastq ({i})'", line)
                if nelastq is None:
                    raise self.error("'ielastq' before 'nelastq'", line)
                if not 1 <= i <= nelastq:
                    raise self.error(f"ielastq index {i} outside 1..nelastq = {nelastq}", line)
                names[i] = val
            elif key in ("mass", "nelastq"):
                raise self.error(f"duplicate '{key}' in refmod", line)
            else:
                raise self.error(f"unknown entry {self._show(key, val)} in refmod; expected "
                                 f"'mass', 'nelastq', 'ielastq (i)' or 'end refmod'", line)
        if mass is None or nelastq is None:
            missing = "mass" if mass is None else "nelastq"
            raise self.error(f"refmod: missing required '{missing}'")
        if len(names) != nelastq:
            absent = sorted(set(range(1, nelastq + 1)) - set(names))
            raise self.error(f"refmod: nelastq = {nelastq}, but 'ielastq' is missing for "
                             f"mode(s) {absent[:10]}")
        self.nq = nelastq
        return mass_line, mass, tuple(names[i] for i in range(1, nelastq + 1))

    def frame(self) -> list[tuple[int, Node]]:
        nodes: list[tuple[int, Node]] = []
        shapes = node_shapes(self.nq)
        while True:
            line, key, val = self.next_line("'new node = <name>' or 'end frame'")
            if key == "end frame" and val is None:
                return nodes
            if key != "new node" or not val:
                raise self.error(f"expected 'new node = <name>' or 'end frame', found "
                                 f"{self._show(key, val)}", line)
            name, start = val, line
            terms: dict[str, Taylor] = {}
            rframe = "body ref"
            while True:
                line, key, val = self.next_line("a node term or 'end node'")
                if key == "end node" and val is None:
                    break
                if key == "rframe" and val is not None:
                    rframe = val
                elif key in _NODE_TERMS and val is None:
                    term = _NODE_TERMS[key]
                    if term in terms:
                        raise self.error(f"node {name!r}: duplicate block '{term}'", line)
                    label = f"node {name!r}.{term}"
                    terms[term] = self.taylor(term, label, line, shapes[term]).taylor
                else:
                    raise self.error(f"node {name!r}: unknown entry {self._show(key, val)}; "
                                     f"expected 'rframe', origin, phi, psi, AP, sigma or "
                                     f"'end node'", line)
            for term in _NODE_REQUIRED:
                if term not in terms:
                    raise self.error(f"node {name!r}: missing required term '{term}'")
            try:
                node = Node(name, terms["origin"], terms["phi"], terms["psi"], terms["AP"],
                            terms.get("sigma"), rframe)
            except SIDValueError as exc:
                raise self.error(str(exc), start) from None
            nodes.append((start, node))

    def taylor(self, term: str, label: str, start: int, shape: tuple[int, int]) -> _Block:
        """Parse one Taylor block whose opening line ``start`` was just read."""
        end_key = f"end {term.lower()}"
        params: dict[str, int] = {}
        rows: list[int] = []
        cols: list[int] = []
        modes: list[int] = []  # -1 for an m0 entry
        values: list[str] = []  # number texts, converted in one batch at the end
        lines_of: list[int] = []
        lines = self.lines
        entry = _ENTRY.match
        while True:
            if self.pos >= len(lines):
                raise self.error(f"unexpected end of file (truncated?); expected 'end {term}' "
                                 f"closing '{term}' of line {start}", self.last)
            raw = lines[self.pos]
            self.pos += 1
            m = entry(raw)
            if m is not None:
                kind, i, j, k, text = m.groups()
                if kind == "0":
                    if k is not None:
                        raise self.error(f"{label}: m0 takes two indices, 'm0(row, col)'")
                    rows.append(int(i))
                    cols.append(int(j))
                    modes.append(-1)
                else:
                    if k is None:
                        raise self.error(f"{label}: m1 takes three indices, 'm1(row, mode, col)'")
                    rows.append(int(i))
                    modes.append(int(j))
                    cols.append(int(k))
                values.append(text)
                lines_of.append(self.pos)
                continue
            if not raw.strip():
                continue
            key, sep, val = raw.partition("=")
            key = " ".join(key.split()).lower()
            if key == end_key and not sep:
                break
            if key in _PARAMS and sep:
                if key in params:
                    raise self.error(f"{label}: duplicate '{key}'")
                if rows:
                    raise self.error(f"{label}: '{key}' after the first entry")
                params[key] = self.integer(val.strip(), f"{label}.{key}", self.pos)
            elif key.startswith(("m0(", "m1(", "m0 (", "m1 (")):
                raise self.error(f"{label}: malformed entry; expected 'm0(row, col) = number' or "
                                 f"'m1(row, mode, col) = number', found {raw.strip()!r}")
            else:
                shown = self._show(key, val.strip() if sep else None)
                raise self.error(f"{label}: unknown entry {shown}"
                                 f"; expected one of {', '.join(_PARAMS)}, m0(..), m1(..) or "
                                 f"'end {term}'")
        return _Block(label, start, self._build(label, start, params, shape, rows, cols, modes,
                                                values, lines_of, term))

    def _build(self, label, start, params, shape, rows, cols, modes, values, lines_of,
               term) -> Taylor:
        for p in ("order", "nrow", "ncol", "nq", "structure"):
            if p not in params:
                raise self.error(f"{label}: missing '{p}'", start)
        order, nrow, ncol, nq = params["order"], params["nrow"], params["ncol"], params["nq"]
        structure, nqn = params["structure"], params.get("nqn", 0)
        if order not in (0, 1):
            raise self.error(f"{label}: order must be 0 or 1, got {order}", start)
        if structure > 4:
            raise self.error(f"{label}: structure must be 0..4, got {structure}", start)
        if nq != self.nq:
            raise self.error(f"{label}: nq = {nq}, but refmod has nelastq = {self.nq}", start)
        if (nrow, ncol) != shape:
            raise self.error(f"{label}: (nrow, ncol) = ({nrow}, {ncol}), expected {shape} for "
                             f"nq = {nq}", start)
        try:
            r = np.asarray(rows, dtype=np.int64) - 1
            c = np.asarray(cols, dtype=np.int64) - 1
            k = np.asarray(modes, dtype=np.int64)
        except OverflowError:
            at = next(i for i, x in enumerate(zip(rows, cols, modes)) if max(x) >= 2**63)
            raise self.error(f"{label}: index {max(rows[at], cols[at], modes[at])} is far "
                             f"outside the matrix", lines_of[at]) from None
        v = self._numbers(values, lines_of, label)
        is1 = k >= 0
        k = np.where(is1, k - 1, 0)
        if order == 0 and is1.any():
            raise self.error(f"{label}: m1 entry in an order-0 object",
                             lines_of[int(np.argmax(is1))])
        for idx, size, limit, what in ((r, nrow, "nrow", "row"), (c, ncol, "ncol", "column"),
                                       (k, nq, "nq", "mode")):
            bad = (idx < 0) | (idx >= size)
            if what == "mode":
                bad &= is1
            if bad.any():
                at = int(np.argmax(bad))
                raise self.error(f"{label}: {what} index {int(idx[at]) + 1} outside "
                                 f"1..{limit} = {size}", lines_of[at])
        lin = np.where(is1, ((r * ncol + c) * max(nq, 1) + k) + nrow * ncol, r * ncol + c)
        if len(np.unique(lin)) != len(lin):
            seen: dict[int, int] = {}
            for x, line in zip(lin.tolist(), lines_of):
                if x in seen:
                    raise self.error(f"{label}: duplicate entry (first at line {seen[x]})", line)
                seen[x] = line
        m0 = np.zeros((nrow, ncol))
        m0[r[~is1], c[~is1]] = v[~is1]
        m1 = None
        if order == 1:
            m1 = np.zeros((nrow, ncol, nq))
            m1[r[is1], c[is1], k[is1]] = v[is1]
        if structure == STRUCTURE_UNIT and not (~is1).any():
            if nrow != ncol:
                raise self.error(f"{label}: structure 4 (unit) needs a square matrix", start)
            m0 = np.eye(nrow)
        if structure == STRUCTURE_SYMMETRIC and nrow == ncol:
            # Writers that list one triangle only: fill the unwritten mirror entries.
            w0 = np.zeros((nrow, ncol), dtype=bool)
            w0[r[~is1], c[~is1]] = True
            m0 = np.where(~w0 & w0.T, m0.T, m0)
            if m1 is not None:
                w1 = np.zeros(m1.shape, dtype=bool)
                w1[r[is1], c[is1], k[is1]] = True
                m1 = np.where(~w1 & w1.transpose(1, 0, 2), m1.transpose(1, 0, 2), m1)
        try:  # Gr and Ge keep the file's column order here; see read_layouts
            return Taylor(m0, nq, m1, structure, nqn, term)
        except SIDValueError as exc:
            raise self.error(f"{label}: {exc}", start) from None


def read(path: str | os.PathLike, *, gr_layout: str = "auto", ge_layout: str | None = None) -> SID:
    """Read a FEMBS-dialect ASCII SID file; see :func:`read_layouts`."""
    return read_layouts(path, gr_layout=gr_layout, ge_layout=ge_layout)[0]


def read_layouts(path: str | os.PathLike, *, gr_layout: str = "auto",
                 ge_layout: str | None = None) -> tuple[SID, tuple[LayoutChoice, LayoutChoice]]:
    """Read a FEMBS-dialect ASCII SID file and say how the Gr and Ge columns were read.

    Parameters
    ----------
    path
        The file.
    gr_layout
        Column layout of Gr: ``"axis"`` (FEMBS: column ``(a-1)*nq + k``), ``"mode"``
        (column ``(k-1)*3 + a``) or ``"auto"`` (default: the one for which J/Gr holds).
    ge_layout
        Column layout of Ge, likewise (``"auto"``: the one for which Ge/Cr holds);
        None (default) takes ``gr_layout``. The result is axis-grouped either way.

    Returns
    -------
    (SID, (LayoutChoice of Gr, LayoutChoice of Ge))

    Raises
    ------
    SIDFormatError
        With the file name, the 1-based line and what was expected.
    """
    data = Path(path).read_bytes()
    try:
        # utf-8-sig: a byte-order mark from a Windows editor is not part of the header line
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    if "\x00" in text:
        raise SIDFormatError("binary data in an ASCII SID file", path)
    return parse_layouts(text, path=str(path), gr_layout=gr_layout, ge_layout=ge_layout)


def parse(text: str, *, path: str = "<string>", gr_layout: str = "auto",
          ge_layout: str | None = None) -> SID:
    """Parse the text of an ASCII SID file (see :func:`read_layouts`)."""
    return parse_layouts(text, path=path, gr_layout=gr_layout, ge_layout=ge_layout)[0]


def parse_layouts(text: str, *, path: str = "<string>", gr_layout: str = "auto",
                  ge_layout: str | None = None) -> tuple[SID, tuple[LayoutChoice, LayoutChoice]]:
    """Parse the text of an ASCII SID file; the SID and the layout choices (see :func:`read_layouts`)."""
    ge_layout = gr_layout if ge_layout is None else ge_layout
    check_layout_option(gr_layout, "gr_layout", path)
    check_layout_option(ge_layout, "ge_layout", path)
    sid, choices = resolve_layouts(_Reader(text, path).read(), gr_layout, ge_layout)
    for choice in choices:
        log.info("%s: %s", path, choice.describe())
    return sid, choices


# --------------------------------------------------------------------------- writer
def _number(v: float) -> str:
    """FEMBS number: sign or blank, 12 significant digits, D exponent."""
    return f"{v: .11E}".replace("E", "D")


def _kv(indent: int, key: str, value: str) -> str:
    return (" " * indent + key).ljust(_EQ_COL) + "=" + value


def _keyword(indent: int, key: str) -> str:
    return (" " * indent + key).ljust(_RECORD)


def _check_text(value: str, what: str, *, strip: bool) -> None:
    if "\n" in value or "\r" in value:
        raise SIDValueError(f"{what} {value!r}: the ASCII form needs a single line")
    if strip and (not value.strip() or value != value.strip()):
        raise SIDValueError(f"{what} {value!r}: must be non-empty without surrounding blanks "
                            f"in the ASCII form")


def _taylor_lines(t: Taylor, term: str, indent: int, layout: str, nq: int) -> list[str]:
    m0, m1 = t.m0, t.m1
    if layout == "mode":
        inv = np.argsort(mode_to_axis_columns(nq))
        m0 = m0[:, inv]
        m1 = None if m1 is None else m1[:, inv, :]
    structure = t.structure
    if structure == STRUCTURE_ZERO and (np.any(m0) or (m1 is not None and np.any(m1))):
        structure = 3  # never drop data behind a stale "zero" flag
    pad = _INDENT["taylor"]
    out = [" " * indent + term.ljust(_TERM_WIDTH)]
    for key, value in (("order", t.order), ("nrow", t.nrow), ("ncol", t.ncol), ("nq", t.nq),
                       ("nqn", t.nqn), ("structure", structure)):
        out.append(_kv(pad, key, f"{value:5d}"))
    lead = " " * pad
    r, c = np.nonzero(m0)
    # FEMBS writes each index as " <i>" and a fixed gap before "=", so the "=" moves
    # right when an index has more than one digit.
    out.extend(f"{lead}m0( {i}, {j})             =" + _number(x)
               for i, j, x in zip((r + 1).tolist(), (c + 1).tolist(), m0[r, c].tolist()))
    if m1 is not None:
        # FEMBS order: column outermost, then row, then mode.
        cc, rr, kk = np.nonzero(m1.transpose(1, 0, 2))
        out.extend(f"{lead}m1( {i}, {k}, {j})          =" + _number(x)
                   for i, k, j, x in zip((rr + 1).tolist(), (kk + 1).tolist(), (cc + 1).tolist(),
                                         m1[rr, cc, kk].tolist()))
    out.append(" " * indent + "end " + term.ljust(_TERM_WIDTH))
    return out


def format_sid(sid: SID, *, gr_layout: str = "axis", ge_layout: str | None = None) -> str:
    """The ASCII text of ``sid`` in the FEMBS dialect.

    Parameters
    ----------
    gr_layout, ge_layout
        Column layout of Gr and of Ge in the file: ``"axis"`` (FEMBS, default) or
        ``"mode"``; ``ge_layout`` None takes ``gr_layout``.

    Raises
    ------
    SIDValueError
        If a name cannot be represented (a line break; an empty node name) or a
        layout is unknown.
    """
    ge_layout = gr_layout if ge_layout is None else ge_layout
    for option, value in (("gr_layout", gr_layout), ("ge_layout", ge_layout)):
        if value not in GR_LAYOUTS:
            raise SIDValueError(f"{option} must be one of {GR_LAYOUTS}, got {value!r}")
    layouts = {"Gr": gr_layout, "Ge": ge_layout}
    _check_text(sid.comment, "comment", strip=False)
    _check_text(sid.name, "body name", strip=False)
    for s in sid.ielastq:
        _check_text(s, "ielastq name", strip=False)
    for n in sid.nodes:
        _check_text(n.name, "node name", strip=True)
        _check_text(n.rframe, f"node {n.name!r}: rframe", strip=True)
    nq = sid.nq
    ind = _INDENT
    out = [f"{len(sid.nodes):5d}{nq:4d}    :{_HEADER_LABEL}{sid.comment}",
           _keyword(ind["part"], "part"),
           _kv(ind["modal"], "new modal", " " + sid.name.ljust(_NAME_WIDTH)),
           _keyword(ind["block"], "refmod"),
           _kv(ind["item"], "mass", _number(sid.mass)),
           _kv(ind["item"], "nelastq", f"{nq:4d}")]
    out.extend(_kv(ind["item"], f"ielastq ({i:4d})", " " + s)
               for i, s in enumerate(sid.ielastq, start=1))
    out += [_keyword(ind["block"], "end refmod"), _keyword(ind["block"], "frame")]
    for n in sid.nodes:
        out.append(_kv(ind["item"], "new node", f"{n.name:>9}"))
        out.append(_kv(ind["node"], "rframe", " " + n.rframe))
        for term in ("origin", "phi", "psi", "AP", "sigma"):
            t = getattr(n, term)
            if t is not None:
                out += _taylor_lines(t, term, ind["node"], "axis", nq)
        out.append(_keyword(ind["item"], "end node"))
    out.append(_keyword(ind["block"], "end frame"))
    for term in BODY_TERMS:
        out += _taylor_lines(getattr(sid, term), term, ind["block"], layouts.get(term, "axis"), nq)
    out += [_keyword(ind["modal"], "end modal"), _keyword(ind["part"], "end part")]
    return "\n".join(out) + "\n"


def write(path: str | os.PathLike, sid: SID, *, gr_layout: str = "axis",
          ge_layout: str | None = None) -> None:
    """Write ``sid`` as a FEMBS-dialect ASCII file, atomically (temporary name + rename).

    Parameters
    ----------
    gr_layout, ge_layout
        ``"axis"`` (FEMBS, default) or ``"mode"`` for readers that expect mode-grouped
        Gr / Ge columns; ``ge_layout`` None takes ``gr_layout``.
    """
    text = format_sid(sid, gr_layout=gr_layout, ge_layout=ge_layout)
    with atomic_output(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
