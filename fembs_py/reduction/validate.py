"""Validation of a reduction against its full FE model (stored with every SID).

1. Eigenfrequencies of the full coupled model (same couplings, same reference
   condition) against the kept reduced ones.
2. Static deflections under a unit force (1 N) and a unit moment (1 N m) in each
   direction at every interface master: full FE solution vs the modal one,
   ``u = Phi Omega^-2 Phi^T f``. Held at the frame interface (clamped frame), or by
   inertia relief (free frame: the load minus its rigid-body inertia share, the
   deflection taken M-orthogonal to rigid motion = mean axes).

All comparisons are in ``u_bar`` of the reduction (the same coupled model), so they
measure the modal truncation only.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import ReductionError
from ..fe.model import FEModel
from ..sid.model import SID
from .coupling import Coupling, build_coupling
from .craig_bampton import CBBasis, craig_bampton
from .full_solver import FullSolver
from .reduce import Reduction, rigid_modes_bar
from .solver import dense_blas_threads

log = logging.getLogger(__name__)
DIRECTIONS = ("fx", "fy", "fz", "mx", "my", "mz")


@dataclass(frozen=True)
class ValidationReport:
    """Full FE vs reduced model.

    Attributes
    ----------
    f_full, f_reduced
        Eigenfrequencies [Hz] of the kept band, (nq,).
    cases
        Load-case labels ``"<interface>:<fx|fy|fz|mx|my|mz>"``.
    static_full, static_reduced
        Direct deflection [m per N or rad per N m] at the loaded DOF, (ncases,).
    static_vector_error
        |u_red - u_full| / |u_full| of the loaded master's translation (forces) or
        rotation (moments) 3-vector, (ncases,).
    """

    f_full: np.ndarray
    f_reduced: np.ndarray
    cases: tuple[str, ...]
    static_full: np.ndarray
    static_reduced: np.ndarray
    static_vector_error: np.ndarray

    @property
    def frequency_error(self) -> np.ndarray:
        return (self.f_reduced - self.f_full) / self.f_full

    @property
    def static_error(self) -> np.ndarray:
        return (self.static_reduced - self.static_full) / np.abs(self.static_full)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The table as named arrays for ``SID.validation``."""
        return {
            "frequency_full_hz": self.f_full, "frequency_reduced_hz": self.f_reduced,
            "frequency_rel_error": self.frequency_error,
            "static_case": np.array([c.encode() for c in self.cases], dtype="S"),
            "static_full": self.static_full, "static_reduced": self.static_reduced,
            "static_rel_error": self.static_error, "static_vector_rel_error": self.static_vector_error,
        }

    def table(self) -> str:
        lines = [f"{'mode':>4} {'full FE [Hz]':>14} {'reduced [Hz]':>14} {'rel. error':>11}"]
        for k, (a, b, e) in enumerate(zip(self.f_full, self.f_reduced, self.frequency_error)):
            lines.append(f"{k + 1:4d} {a:14.6g} {b:14.6g} {e:11.2e}")
        lines.append("")
        lines.append(f"{'static load case':<22} {'full FE':>12} {'reduced':>12} {'rel. error':>11} {'vector err':>11}")
        for c, a, b, e, v in zip(self.cases, self.static_full, self.static_reduced, self.static_error,
                                 self.static_vector_error):
            lines.append(f"{c:<22} {a:12.4e} {b:12.4e} {e:11.2e} {v:11.2e}")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class _Full:
    f: np.ndarray            # elastic eigenfrequencies [Hz]
    cases: tuple[str, ...]
    cols: np.ndarray         # loaded positions in u_bar
    U_b: np.ndarray          # master-DOF deflections (nb, ncases)


def _full_side(K, M, cpl: Coupling, cb: CBBasis, frame: str, points: np.ndarray, nev: int,
               start: np.ndarray | None = None) -> _Full:
    """Full coupled FE eigenfrequencies and unit-load deflections, exact, via the CB factor."""
    n = K.shape[0]
    free = frame == "free"
    hold = cpl.interfaces[0].name if free else frame
    R = rigid_modes_bar(cpl, points, np.zeros(3)) if free else None
    solver = FullSolver(sp.csr_matrix(K), sp.csr_matrix(M), cb, cpl.master_bar(hold), R)
    w2, _ = solver.eigs(nev, start=start)
    f_full = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    cases, cols = [], []
    for i in cpl.interfaces:
        if not free and i.name == frame:
            continue
        for d, lab in enumerate(DIRECTIONS):
            cases.append(f"{i.name}:{lab}")
            cols.append(cpl.master_bar(i.name)[d])
    F = np.zeros((n, len(cols)))
    F[cols, np.arange(len(cols))] = 1.0
    U = solver.static(F)
    nb = cpl.n_boundary
    return _Full(f_full, tuple(cases), np.array(cols, dtype=int), U[n - nb:])


def _report(full: _Full, f_red: np.ndarray, U_red_b: np.ndarray, n: int, nb: int) -> ValidationReport:
    j = np.arange(len(full.cols))
    b = full.cols - (n - nb)  # loaded positions within the master block
    full_d = full.U_b[b, j]
    red_d = U_red_b[b, j]
    vec_err = np.empty(len(b))
    for k, c in enumerate(b):  # one entry per load case (6 per interface)
        blk = 6 * (c // 6) + (np.arange(3) if c % 6 < 3 else 3 + np.arange(3))
        vec_err[k] = np.linalg.norm(U_red_b[blk, k] - full.U_b[blk, k]) / np.linalg.norm(full.U_b[blk, k])
    return ValidationReport(full.f[: len(f_red)], np.asarray(f_red, dtype=float), full.cases, full_d, red_d,
                            vec_err)


@dense_blas_threads()
def validate_reduction(red: Reduction, n_freq: int | None = None) -> ValidationReport:
    """Compare the reduction with the full coupled FE model (no extra factorization).

    Parameters
    ----------
    red
        The reduction; its K_ii factorization is reused for every full-model solve.
    n_freq
        Compare the lowest ``n_freq`` frequencies only (None: every kept mode). With
        frequency-response modes this is the number of eigenmodes: the FRMs have no
        full-model counterpart, and asking the eigensolver for them costs Krylov steps.
        The static deflections always use every kept mode.
    """
    cpl = red.coupling
    n = cpl.n_bar
    nb = cpl.n_boundary
    nf = red.nq if n_freq is None else n_freq
    if not 1 <= nf <= red.nq:
        raise ReductionError(f"n_freq = {n_freq!r}: expected 1 .. {red.nq} (the kept modes)")
    full = _full_side(red.K_bar, red.M_bar, cpl, red.cb, red.frame, red.fe.mesh.points, nf,
                      start=red.modes_bar[:, :nf])
    Phi_b = red.modes_bar[n - nb:]
    U_red_b = Phi_b @ ((Phi_b[full.cols - (n - nb)].T) / red.omega[:, None] ** 2)
    return _report(full, red.frequencies[:nf], U_red_b, n, nb)


@dense_blas_threads()
def compare_sid(fe: FEModel, sid: SID, *, frame: str = "free", coupling: str = "rbe2") -> ValidationReport:
    """Validate a SID file against the full FE model of its mesh.

    The SID must have one node per interface, named like the mesh's interface
    groups (as ``fembs reduce`` writes them). Reduced statics use the SID's own
    Ke and the nodes' phi and psi.
    """
    cpl = build_coupling(fe.mesh, coupling)
    if frame != "free":
        cpl.index(frame)
    K, M = cpl.project(fe.K), cpl.project(fe.M)
    cb = craig_bampton(K, M, cpl.n_boundary, 1)
    Phi_b = np.vstack([np.vstack([sid.node(i.name).phi.m0, sid.node(i.name).psi.m0]) for i in cpl.interfaces])
    f_red = sid.eigenfrequencies()
    if sid.nq == 0:
        raise ReductionError("the SID has no modes to validate")
    full = _full_side(K, M, cpl, cb, frame, fe.mesh.points, sid.nq)
    n, nb = cpl.n_bar, cpl.n_boundary
    Q = np.linalg.solve(sid.Ke.m0, Phi_b[full.cols - (n - nb)].T)
    return _report(full, f_red, Phi_b @ Q, n, nb)
