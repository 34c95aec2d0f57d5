"""Column layouts of Gr and Ge in an ASCII SID file, given or detected from the consistency relations.

``Gr`` (3 x 3nq) and ``Ge`` (nq x 3nq) hold one 3-column group per mode. FEMBS writes them
*axis-grouped* (column ``a*nq + k``, 0-based, for axis ``a`` and mode ``k``); other writers
*mode-grouped* (column ``k*3 + a``), and some third-party files mix the two (Gr mode-grouped,
Ge axis-grouped). The numbers alone do not tell the layouts apart, but each term has a
relation with a term that has no such ambiguity (``fembs_py.sid.check``):

- ``J/Gr``: ``J.m1_k = sym(Gr_k)`` decides the layout of Gr;
- ``Ge/Cr``: ``Ge_k = 2 dCr/dq_k`` decides the layout of Ge.

:func:`resolve_layouts` reads the terms under each layout that is not given and keeps the
one whose relation holds; the choice and the evidence are returned as :class:`LayoutChoice`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .check import DEFAULT_RTOL, ge_cr_pairs, j_gr_pairs, relative_deviation
from .errors import SIDFormatError
from .model import SID, Taylor


#: Layouts a file may use; ``"auto"`` asks for detection.
LAYOUTS = ("axis", "mode")
LAYOUT_OPTIONS = LAYOUTS + ("auto",)
#: Layout assumed when the relations cannot decide: the FEMBS one.
DEFAULT_LAYOUT = "axis"
#: The relation that decides the layout of each term.
DECIDING_RELATION = {"Gr": "J/Gr", "Ge": "Ge/Cr"}


@dataclass(frozen=True)
class LayoutChoice:
    """How the columns of one term (Gr or Ge) were read.

    Attributes
    ----------
    term
        ``"Gr"`` or ``"Ge"``.
    layout
        ``"axis"`` or ``"mode"``: the layout of the file's columns.
    how
        ``"given"`` (by the caller), ``"detected"`` (exactly one layout satisfies the
        relation), ``"either"`` (both do, e.g. one mode), ``"neither"`` (none does) or
        ``"undetectable"`` (the relation does not apply); in the last three cases the
        layout is :data:`DEFAULT_LAYOUT`.
    deviation
        Relative deviation of the deciding relation under each layout tried
        (``{"axis": 1e-13, "mode": 0.7}``); empty if nothing was tried.
    """

    term: str
    layout: str
    how: str
    deviation: dict = dataclasses.field(default_factory=dict)

    @property
    def relation(self) -> str:
        return DECIDING_RELATION[self.term]

    def describe(self) -> str:
        """One line, e.g. ``Gr: mode-grouped (detected: J/Gr holds mode-grouped ...)``."""
        dev = ", ".join(f"{k}-grouped {v:.2g}" for k, v in self.deviation.items())
        what = {
            "given": "as given",
            "detected": f"detected: {self.relation} holds only so; relative deviation {dev}",
            "either": f"{self.relation} holds either way ({dev}); FEMBS layout kept",
            "neither": f"{self.relation} fails either way ({dev}); FEMBS layout assumed",
            "undetectable": f"{self.relation} does not apply; FEMBS layout assumed",
        }[self.how]
        return f"{self.term}: {self.layout}-grouped ({what})"


def mode_to_axis_columns(nq: int) -> np.ndarray:
    """Index array p with ``axis_grouped = mode_grouped[:, p]`` for 3*nq columns.

    Axis-grouped column ``a*nq + k`` is mode-grouped column ``k*3 + a`` (0-based).
    """
    a, k = np.divmod(np.arange(3 * nq), nq)
    return k * 3 + a


def to_axis_grouped(t: Taylor, layout: str) -> Taylor:
    """``t`` (Gr or Ge as written in a file with ``layout``) with axis-grouped columns."""
    if layout == "axis":
        return t
    p = mode_to_axis_columns(t.nq)
    m1 = None if t.m1 is None else t.m1[:, p, :]
    return Taylor(t.m0[:, p], t.nq, m1, t.structure, t.nqn, t.name)


def check_layout_option(value: str, option: str, path=None) -> None:
    """Raise :class:`SIDFormatError` unless ``value`` is one of :data:`LAYOUT_OPTIONS`."""
    if value not in LAYOUT_OPTIONS:
        raise SIDFormatError(f"{option} must be one of {LAYOUT_OPTIONS}, got {value!r}", path)


def _deviation(sid: SID, term: str, layout: str) -> float | None:
    """Relative deviation of ``term``'s relation with its columns read as ``layout``."""
    t = to_axis_grouped(getattr(sid, term), layout)
    pairs = j_gr_pairs(sid.J, t) if term == "Gr" else ge_cr_pairs(t, sid.Cr)
    return relative_deviation(pairs)


def resolve_layouts(sid: SID, gr_layout: str = "auto", ge_layout: str = "auto", *,
                    rtol: float = DEFAULT_RTOL) -> tuple[SID, tuple[LayoutChoice, LayoutChoice]]:
    """Bring Gr and Ge as read from a file (columns in file order) to the axis-grouped form.

    Parameters
    ----------
    sid
        The body with Gr and Ge exactly as the file lists their columns.
    gr_layout, ge_layout
        ``"axis"``, ``"mode"`` or ``"auto"`` (detect from J/Gr and Ge/Cr respectively).
    rtol
        Tolerance of the deciding relations (that of ``fembs info --check``).

    Returns
    -------
    (SID, (LayoutChoice for Gr, LayoutChoice for Ge))
    """
    choices = []
    terms = {}
    for term, option in (("Gr", gr_layout), ("Ge", ge_layout)):
        if option in LAYOUTS:
            choice = LayoutChoice(term, option, "given")
        else:
            dev = {layout: _deviation(sid, term, layout) for layout in LAYOUTS}
            if any(v is None for v in dev.values()):
                choice = LayoutChoice(term, DEFAULT_LAYOUT, "undetectable")
            else:
                holds = [layout for layout in LAYOUTS if dev[layout] <= rtol]
                if len(holds) == 1:
                    choice = LayoutChoice(term, holds[0], "detected", dev)
                else:
                    choice = LayoutChoice(term, DEFAULT_LAYOUT, "either" if holds else "neither",
                                          dev)
        choices.append(choice)
        if choice.layout != "axis":
            terms[term] = to_axis_grouped(getattr(sid, term), choice.layout)
    return (dataclasses.replace(sid, **terms) if terms else sid), (choices[0], choices[1])
