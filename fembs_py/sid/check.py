"""Consistency check of a SID: the redundancies that hold in every correct file.

The SID stores several quantities twice (DESIGN.md section 4, Appendix A). A
file whose copies disagree was written with a wrong convention (a transposed
m1, a mode-grouped Gr read as axis-grouped, a sign slip), so comparing them is
a cheap, strong test of both the producer and our reader. Conventions
(0-based, ``m1[r, c, k] = dM[r, c]/dq_k``, checked on the four FEMBS files):

==========  ===============================================================
relation    definition
==========  ===============================================================
mdCM/Ct     ``mdCM.m1[:, 0, k] = Ct.m0[k, :]``
origin/phi  ``node.origin.m1[:, 0, k] = node.phi.m0[:, k]`` (every node)
AP/psi      ``node.AP.m1[:, :, k] = skew(node.psi.m0[:, k])`` (every node)
Ge/Cr       ``Ge[i, a*nq + k] = 2 Cr.m1[i, a, k]`` (Ge_k = 2 dCr/dq_k)
Oe/J        ``Oe.m0[k] = [-J1_11/2, -J1_22/2, -J1_33/2, -J1_12, -J1_23, -J1_13]``
            with ``J1 = J.m1[:, 0, k]`` (Oe0 = -1/2 d(w^T J w)/dq_k)
J/Gr        ``J1_k = (Gr_k + Gr_k^T)/2``, ``Gr_k[r, a] = Gr[r, a*nq + k]``
==========  ===============================================================

A relation is *applicable* only when the SID carries both sides: an m1 side
needs an order-1 object, and neither object may have structure 0 (zero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import SID, STRUCTURE_ZERO, Taylor, matrix_to_j6, skew

#: Default relative tolerance. FEMBS writes 12 significant digits, so two copies
#: of one number agree to about 1e-11 relative to the largest entry; 1e-9 leaves
#: a margin of 100 and still catches any convention error (those are O(1)).
DEFAULT_RTOL = 1e-9


@dataclass(frozen=True)
class ConsistencyRow:
    """One relation of the check.

    Attributes
    ----------
    name
        Short name, e.g. ``"Ge/Cr"``.
    relation
        The relation as a formula.
    max_deviation
        Largest absolute difference between the two sides (units of the term).
    relative_deviation
        ``max_deviation`` over the largest absolute entry of either side.
    applicable
        Whether the SID carries both sides.
    passed
        ``relative_deviation <= rtol`` if applicable, else None.
    detail
        Why it is not applicable, or where the largest deviation is.
    """

    name: str
    relation: str
    max_deviation: float
    relative_deviation: float
    applicable: bool
    passed: bool | None
    detail: str = ""


@dataclass(frozen=True)
class ConsistencyReport:
    """Result of :func:`check_consistency`: one row per relation."""

    rows: tuple[ConsistencyRow, ...]
    rtol: float

    @property
    def ok(self) -> bool:
        """True if every applicable relation holds."""
        return all(r.passed is not False for r in self.rows)

    @property
    def failed(self) -> tuple[ConsistencyRow, ...]:
        return tuple(r for r in self.rows if r.passed is False)

    def row(self, name: str) -> ConsistencyRow:
        """The row called ``name``; KeyError if there is none."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)

    def table(self) -> str:
        """A plain-text table of the rows."""
        head = f"{'relation':<11} {'max |dev|':>11} {'relative':>10}  {'result':<8} detail"
        lines = [head, "-" * len(head)]
        for r in self.rows:
            if r.applicable:
                result = "ok" if r.passed else "FAILED"
                lines.append(f"{r.name:<11} {r.max_deviation:11.3e} {r.relative_deviation:10.2e}"
                             f"  {result:<8} {r.detail}")
            else:
                lines.append(f"{r.name:<11} {'-':>11} {'-':>10}  {'n/a':<8} {r.detail}")
        return "\n".join(lines)


def _carries(t: Taylor | None, first_order: bool) -> bool:
    if t is None or t.structure == STRUCTURE_ZERO:
        return False
    return t.m1 is not None if first_order else True


def _compare(lhs: np.ndarray, rhs: np.ndarray) -> tuple[float, float]:
    if lhs.size == 0:
        return 0.0, 0.0
    dev = float(np.max(np.abs(lhs - rhs)))
    scale = max(float(np.max(np.abs(lhs))), float(np.max(np.abs(rhs))))
    return dev, (dev / scale if scale > 0.0 else 0.0)


def _row(name: str, relation: str, rtol: float, pairs, absent: str) -> ConsistencyRow:
    """Row from (label, lhs, rhs) pairs; no pairs means not applicable."""
    if not pairs or all(lhs.size == 0 for _, lhs, _ in pairs):
        why = absent if not pairs else "no modes"
        return ConsistencyRow(name, relation, float("nan"), float("nan"), False, None, why)
    worst_label, worst = "", (-1.0, -1.0)
    max_dev = 0.0
    for label, lhs, rhs in pairs:
        dev, rel = _compare(lhs, rhs)
        max_dev = max(max_dev, dev)
        if rel > worst[1]:
            worst_label, worst = label, (dev, rel)
    detail = ""
    if len(pairs) > 1:
        detail = f"{len(pairs)} nodes" + (f", worst {worst_label}" if worst[1] > 0.0 else "")
    return ConsistencyRow(name, relation, max_dev, worst[1], True, worst[1] <= rtol, detail)


def _absent(*items: tuple[str, Taylor | None, bool]) -> str:
    missing = [label for label, t, first in items if not _carries(t, first)]
    return "not carried: " + ", ".join(missing)


def check_consistency(sid: SID, rtol: float = DEFAULT_RTOL) -> ConsistencyReport:
    """Compare the redundant terms of ``sid`` (see the module docstring).

    Parameters
    ----------
    sid
        The body.
    rtol
        Relative tolerance of a pass, against the largest entry of either side.

    Returns
    -------
    ConsistencyReport
        One row per relation, in the order of the module docstring.
    """
    rows = []

    ok = _carries(sid.mdCM, True) and _carries(sid.Ct, False)
    pairs = [("", sid.mdCM.m1[:, 0, :], sid.Ct.m0.T)] if ok else []
    rows.append(_row("mdCM/Ct", "mdCM.m1_k = Ct0(k,:)^T", rtol, pairs,
                     _absent(("mdCM.m1", sid.mdCM, True), ("Ct", sid.Ct, False))))

    pairs = [(repr(n.name), n.origin.m1[:, 0, :], n.phi.m0) for n in sid.nodes
             if _carries(n.origin, True) and _carries(n.phi, False)]
    rows.append(_row("origin/phi", "origin.m1 = phi.m0", rtol, pairs,
                     "no node carries origin.m1 and phi"))

    pairs = [(repr(n.name), n.AP.m1, skew(n.psi.m0.T).transpose(1, 2, 0)) for n in sid.nodes
             if _carries(n.AP, True) and _carries(n.psi, False)]
    rows.append(_row("AP/psi", "AP.m1_k = skew(psi_k)", rtol, pairs,
                     "no node carries AP.m1 and psi"))

    rows.append(_row("Ge/Cr", "Ge_k = 2 dCr/dq_k", rtol, ge_cr_pairs(sid.Ge, sid.Cr),
                     _absent(("Ge", sid.Ge, False), ("Cr.m1", sid.Cr, True))))

    j1 = sid.J.m1[:, 0, :].T if sid.J.m1 is not None else None  # (nq, 6), [11 22 33 12 13 23]
    ok = _carries(sid.Oe, False) and _carries(sid.J, True)
    if ok:
        factor = np.array([-0.5, -0.5, -0.5, -1.0, -1.0, -1.0])
        rhs = j1[:, [0, 1, 2, 3, 5, 4]] * factor  # to Oe's column order [11 22 33 12 23 13]
        pairs = [("", sid.Oe.m0, rhs)]
    else:
        pairs = []
    rows.append(_row("Oe/J", "Oe0 = -1/2 d(w^T J w)/dq", rtol, pairs,
                     _absent(("Oe", sid.Oe, False), ("J.m1", sid.J, True))))

    rows.append(_row("J/Gr", "J1_k = sym(Gr_k)", rtol, j_gr_pairs(sid.J, sid.Gr),
                     _absent(("Gr", sid.Gr, False), ("J.m1", sid.J, True))))
    return ConsistencyReport(tuple(rows), rtol)


def ge_cr_pairs(ge: Taylor, cr: Taylor) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The two sides of Ge/Cr (Ge axis-grouped), or [] if the relation does not apply."""
    if not (_carries(ge, False) and _carries(cr, True)):
        return []
    nq = cr.nq
    return [("", ge.m0, 2.0 * cr.m1.reshape(nq, 3 * nq))]


def j_gr_pairs(j: Taylor, gr: Taylor) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The two sides of J/Gr (Gr axis-grouped), or [] if the relation does not apply."""
    if not (_carries(gr, False) and _carries(j, True)):
        return []
    nq = gr.nq
    g = gr.m0.reshape(3, 3, nq).transpose(2, 0, 1)  # Gr_k, as SID.gr_blocks
    return [("", j.m1[:, 0, :].T, matrix_to_j6(0.5 * (g + g.transpose(0, 2, 1))))]


def relative_deviation(pairs: list[tuple[str, np.ndarray, np.ndarray]]) -> float | None:
    """Largest relative deviation over ``pairs`` (as in the report), None if there are none."""
    if not pairs:
        return None
    return max(_compare(lhs, rhs)[1] for _, lhs, rhs in pairs)
