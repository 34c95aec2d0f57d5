"""Frequency-response modes (paper section 4, eq. 11; DESIGN.md 5.6).

For each unit load p_i at a chosen interface DOF solve ``(K - W^2 M) u_i = p_i`` on the
full model (one factorization for all loads), W = half the lowest eigenfrequency of
interest. The candidates are M-orthogonalized against the rigid-body modes (free body)
and the kept eigenmodes, Gram-Schmidt-ed among themselves (dependent ones are dropped),
and the small eigenproblem of the combined basis [eigenmodes, candidates] is solved.
Modes of the combined basis that are essentially one of the kept eigenmodes stay
eigenmodes; the others are the new frequency-response modes, kept if their frequency is
at most the cut-off (default 5x the highest frequency of interest).

All vectors live in the model space of :class:`~fembs_py.geometric.structure.StructureModel`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg as sla

from .errors import ReductionError
from .reduction.solver import factorize
from .geometric.structure import DIRECTIONS, StructureModel, interface_loads

log = logging.getLogger(__name__)

#: Relative M-norm below which a candidate counts as dependent on the basis so far.
DEPENDENCE_TOL = 1e-6
#: Share of a combined mode's modal mass in one kept eigenmode above which it stays that eigenmode.
EIGEN_SHARE = 0.5


@dataclass(frozen=True)
class FRMCandidate:
    """One unit load's candidate and what became of it.

    Attributes
    ----------
    interface, direction
        Where the unit load acts (direction in x, y, z, rx, ry, rz).
    status
        ``"kept"`` (a kept FRM is dominated by it), ``"dependent"`` (nothing new after
        orthogonalization), ``"above cutoff"`` (its mode exceeds the cut-off) or
        ``"merged"`` (independent, but no combined mode is dominated by it).
    reason
        A sentence for the report.
    """

    interface: str
    direction: str
    status: str
    reason: str


@dataclass(frozen=True)
class FRMResult:
    """The enriched basis.

    Attributes
    ----------
    modes
        Mode vectors (n, nq), model space, M-normalized, ascending frequency.
    frequencies
        Eigenfrequencies [Hz] of the enriched basis (clamped at ``frame``, or free-free elastic).
    names
        One name per mode; eigenmodes keep their names, new ones read
        ``"FRM j (interface:dir) : f Hz"``.
    kinds
        ``"eigen"`` or ``"frm"`` per mode.
    candidates
        The fate of every candidate.
    dropped
        (name, frequency [Hz]) of FRMs above the cut-off.
    shift, cutoff
        W/(2 pi) [Hz] used in the solves, and the cut-off [Hz].
    """

    modes: np.ndarray
    frequencies: np.ndarray
    names: tuple[str, ...]
    kinds: tuple[str, ...]
    candidates: tuple[FRMCandidate, ...]
    dropped: tuple[tuple[str, float], ...]
    shift: float
    cutoff: float

    @property
    def n_frm(self) -> int:
        return sum(k == "frm" for k in self.kinds)

    def table(self) -> str:
        """Plain-text report: the enriched modes, then every candidate's fate."""
        lines = [f"frequency-response modes: shift {self.shift:.6g} Hz, cut-off {self.cutoff:.6g} Hz",
                 f"  {'#':>3} {'kind':<6} name"]
        lines += [f"  {k + 1:3d} {kind:<6} {name}" for k, (kind, name) in enumerate(zip(self.kinds, self.names))]
        lines.append("  candidates:")
        lines += [f"    {c.interface}:{c.direction:<3} {c.status:<13} {c.reason}" for c in self.candidates]
        lines += [f"  dropped {name} at {f:.6g} Hz (above the cut-off)" for name, f in self.dropped]
        return "\n".join(lines)


def parse_frm_spec(spec: str) -> tuple[str, tuple[str, ...]]:
    """``"INTERFACE[:DIRS]"`` -> (interface, dirs); DIRS comma-separated, default all six."""
    name, _, dirs = spec.partition(":")
    if not name:
        raise ReductionError(f"--frm {spec!r}: expected INTERFACE[:DIRS]")
    if not dirs:
        return name, DIRECTIONS
    out = tuple(d.strip() for d in dirs.split(",") if d.strip())
    bad = [d for d in out if d not in DIRECTIONS]
    if bad or not out:
        raise ReductionError(f"--frm {spec!r}: unknown directions {bad}; expected a subset of {DIRECTIONS}")
    return name, out


def _m_normalize(x: np.ndarray, m) -> np.ndarray:
    return x / np.sqrt(np.einsum("ik,ik->k", x, m @ x))


def frequency_response_modes(
    model: StructureModel,
    modes: np.ndarray,
    loads: Mapping[str, Sequence[str]],
    *,
    frame: str | None = None,
    names: Sequence[str] | None = None,
    shift_hz: float | None = None,
    f_interest: tuple[float, float] | None = None,
    cutoff_hz: float | None = None,
) -> FRMResult:
    """Enrich the kept eigenmodes with frequency-response modes.

    Parameters
    ----------
    model
        The full FE model (model space).
    modes
        Kept eigenmodes (n, nq) in the model space (clamped at ``frame``, or free-free elastic).
    loads
        Interface -> directions of the unit loads (subset of x, y, z, rx, ry, rz).
    frame
        Held interface (its DOFs are zero in every mode), or None for a free body.
    names
        Names of the kept eigenmodes (default ``"mode k: f Hz"``).
    shift_hz
        W/(2 pi) [Hz]; default half the lowest frequency of interest.
    f_interest
        (lowest, highest) frequency of interest [Hz]; default the kept modes' range.
    cutoff_hz
        Keep new modes up to this frequency [Hz]; default 5x the highest of interest.
    """
    phi = np.asarray(modes, dtype=float)
    if phi.ndim != 2 or phi.shape[0] != model.n:
        raise ReductionError(f"modes must be ({model.n}, nq), got {phi.shape}")
    K, M = model.K.tocsr(), model.M.tocsr()
    nq = phi.shape[1]
    phi = _m_normalize(phi, M) if nq else phi
    f_kept = np.sqrt(np.abs(np.einsum("ik,ik->k", phi, K @ phi))) / (2 * np.pi)
    shift, cutoff = _shift_and_cutoff(f_kept, frame, shift_hz, f_interest, cutoff_hz)
    names = list(names) if names is not None else [f"mode {k + 1}: {f:.1f} Hz" for k, f in enumerate(f_kept)]
    if len(names) != nq:
        raise ReductionError(f"{len(names)} mode names for {nq} modes")
    p, meta = _unit_loads(model, loads, frame)
    u = _shifted_response(model, K, M, p, frame, shift)
    basis = phi
    if frame is None:
        r = model.rigid_modes()
        r = r @ np.linalg.inv(np.linalg.cholesky(r.T @ (M @ r))).T  # M-orthonormal rigid modes
        basis = np.hstack([r, phi])
    kept_cols, kept_meta, candidates = _orthogonalize(M, basis, u, meta)
    if not kept_cols:
        return FRMResult(phi, f_kept, tuple(names), ("eigen",) * nq, tuple(candidates), (), shift, cutoff)
    out_modes, out_f, out_names, out_kinds, dropped, dominated, n_frm = _enriched_modes(
        K, M, phi, np.column_stack(kept_cols), names, kept_meta, cutoff)
    final = _candidate_report(candidates, dominated, cutoff)
    order = np.argsort(out_f, kind="stable")
    log.info("FRM: %d candidates, %d new modes kept, %d above the cut-off %.1f Hz",
             len(meta), n_frm, len(dropped), cutoff)
    return FRMResult(
        np.column_stack([out_modes[i] for i in order]),
        np.asarray(out_f)[order],
        tuple(out_names[i] for i in order),
        tuple(out_kinds[i] for i in order),
        tuple(final),
        tuple(dropped),
        shift,
        cutoff,
    )


def _shift_and_cutoff(f_kept: np.ndarray, frame, shift_hz, f_interest, cutoff_hz) -> tuple[float, float]:
    """The shift W/(2 pi) [Hz] and the cut-off [Hz] from the band of interest (default: the
    kept modes' range): half its lowest and five times its highest frequency."""
    if f_interest is None:
        if len(f_kept) == 0:
            raise ReductionError("no kept modes: give the frequency band of interest (f_interest)")
        f_interest = (float(f_kept.min()), float(f_kept.max()))
    lo, hi = f_interest
    shift = 0.5 * lo if shift_hz is None else float(shift_hz)
    cutoff = 5.0 * hi if cutoff_hz is None else float(cutoff_hz)
    if shift < 0 or (frame is None and shift == 0):
        raise ReductionError(f"FRM shift must be > 0 Hz for a free body (>= 0 held), got {shift}")
    return shift, cutoff


def _unit_loads(model: StructureModel, loads: Mapping[str, Sequence[str]], frame
                ) -> tuple[np.ndarray, list[tuple[str, str]]]:
    """The unit interface loads (n, k) in the model space and their (interface, direction)."""
    meta, cols = [], []
    for iface, dirs in loads.items():
        if iface == frame:
            raise ReductionError(f"--frm {iface!r}: the frame interface is held; its loads go to the support")
        cols.append(interface_loads(model, iface, tuple(dirs)))
        meta += [(iface, d) for d in dirs]
    if not meta:
        raise ReductionError("no FRM loads given")
    return np.hstack(cols), meta


def _shifted_response(model: StructureModel, K, M, p: np.ndarray, frame, shift: float) -> np.ndarray:
    """``(K - W^2 M)^-1 p`` with the frame interface held (its rows zero)."""
    free = np.ones(model.n, bool)
    if frame is not None:
        free[model.interface(frame)] = False
    w2 = (2 * np.pi * shift) ** 2
    # free body: the rigid modes sit at -W^2, so the matrix is indefinite
    lu = factorize((K - w2 * M)[free][:, free], label=f"K - W^2 M at the FRM shift {shift:.4g} Hz",
                   definite=frame is not None)
    u = np.zeros_like(p)
    u[free] = lu.solve(np.ascontiguousarray(p[free]))
    return u


def _orthogonalize(M, basis: np.ndarray, u: np.ndarray, meta):
    """The responses M-orthonormalized against ``basis`` and each other (Gram-Schmidt, twice):
    ``(kept columns, their (interface, direction), one FRMCandidate per response)``."""
    candidates: list[FRMCandidate] = []
    kept_cols, kept_meta = [], []
    for (iface, d), col in zip(meta, u.T):
        x = col.copy()
        norm0 = np.sqrt(x @ (M @ x))
        for _ in range(2):  # twice is enough (classical Gram-Schmidt re-orthogonalization)
            for b in (basis, *([np.column_stack(kept_cols)] if kept_cols else [])):
                x -= b @ (b.T @ (M @ x))
        norm = np.sqrt(x @ (M @ x))
        if norm <= DEPENDENCE_TOL * norm0:
            candidates.append(FRMCandidate(iface, d, "dependent",
                                           f"lies in the span of the kept modes and earlier candidates "
                                           f"(residual {norm / norm0:.1e} of its M-norm)"))
            continue
        kept_cols.append(x / norm)
        kept_meta.append((iface, d))
        candidates.append(FRMCandidate(iface, d, "kept", ""))
    return kept_cols, kept_meta, candidates


def _enriched_modes(K, M, phi: np.ndarray, v: np.ndarray, names, kept_meta, cutoff: float):
    """The eigenmodes of the basis [phi, v], each named after the kept eigenmode or the FRM
    candidate that dominates it (modal-mass share); FRM modes above ``cutoff`` are dropped.

    Returns ``(modes, frequencies, names, kinds, dropped, dominated, n_frm)``; ``dominated``
    maps a candidate's column to the FRM numbers it dominates (-1: one above the cut-off).
    """
    nq = phi.shape[1]
    b = np.hstack([phi, v])
    kb = b.T @ (K @ b)
    mb = b.T @ (M @ b)
    lam, y = sla.eigh(0.5 * (kb + kb.T), 0.5 * (mb + mb.T))
    freqs = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    share = y**2 / np.sum(y**2, axis=0)  # M_B is the identity to round-off: shares of modal mass
    out_modes, out_f, out_names, out_kinds, dropped = [], [], [], [], []
    dominated: dict[int, list[int]] = {}
    eigen_taken: set[int] = set()
    n_frm = 0
    for j in range(len(lam)):
        k = int(np.argmax(share[:nq, j])) if nq else -1
        if nq and share[k, j] > EIGEN_SHARE and k not in eigen_taken:
            eigen_taken.add(k)
            out_modes.append(b @ y[:, j])
            out_f.append(freqs[j])
            out_names.append(names[k])
            out_kinds.append("eigen")
            continue
        c = int(np.argmax(share[nq:, j]))
        iface, d = kept_meta[c]
        label = f"({iface}:{d}) : {freqs[j]:.1f} Hz"
        if freqs[j] > cutoff:
            dropped.append((f"FRM ({iface}:{d})", float(freqs[j])))
            dominated.setdefault(c, []).append(-1)
            continue
        n_frm += 1
        dominated.setdefault(c, []).append(n_frm)
        out_modes.append(b @ y[:, j])
        out_f.append(freqs[j])
        out_names.append(f"FRM {n_frm} {label}")
        out_kinds.append("frm")
    if len(eigen_taken) < nq:
        lost = sorted(set(range(nq)) - eigen_taken)
        log.warning("FRM: kept eigenmodes %s changed beyond recognition in the enriched basis", lost)
    return out_modes, out_f, out_names, out_kinds, dropped, dominated, n_frm


def _candidate_report(candidates, dominated: dict[int, list[int]], cutoff: float) -> list[FRMCandidate]:
    """Every kept candidate reported by the modes it dominates."""
    final, ci = [], 0
    for cand in candidates:
        if cand.status == "dependent":
            final.append(cand)
            continue
        marks = dominated.get(ci, [])
        ci += 1
        if any(m > 0 for m in marks):
            final.append(FRMCandidate(cand.interface, cand.direction, "kept",
                                      "dominates FRM " + ", ".join(str(m) for m in marks if m > 0)))
        elif marks:
            final.append(FRMCandidate(cand.interface, cand.direction, "above cutoff",
                                      f"its mode lies above the cut-off {cutoff:.1f} Hz"))
        else:
            final.append(FRMCandidate(cand.interface, cand.direction, "merged",
                                      "independent, but no mode of the enriched basis is dominated by it"))
    return final
