"""The reduction pipeline: FE model -> couplings -> Craig-Bampton -> second step.

Each stage is a pure function; ``reduce_model`` times them and returns a frozen
:class:`Reduction` that later stages (frequency-response modes, geometric
stiffness, issue 4) can extend: it exposes the full matrices, the coupling
transformation, the CB basis with its factorization, and the full-space modes.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np
import scipy.sparse as sp

from ..errors import ReductionError
from ..fe.model import FEModel, expand_mass
from .coupling import Coupling, build_coupling
from .craig_bampton import CBBasis, craig_bampton, rigid_floor, second_step, truncated

log = logging.getLogger(__name__)

#: Default number of kept modes when neither ``modes`` nor ``fmax`` is given.
DEFAULT_MODES = 10
#: The kept frequencies from the CB basis and from the basis without its top quarter
#: must agree this well, else the basis is doubled (the band's error is then ~1e-6 or less).
CONVERGENCE_RTOL = 1e-5


@dataclass(frozen=True)
class ReductionOptions:
    """Settings of ``fembs reduce``.

    Attributes
    ----------
    modes
        Number of elastic modes to keep (ignored when ``fmax`` is set).
    fmax
        Keep every elastic mode up to this frequency [Hz].
    frame
        ``"free"`` (free-free modes, mean axes, frame = mesh origin and axes) or an
        interface name (modes clamped there, frame origin at its master).
    coupling
        ``"rbe2"`` or ``"rbe3"``.
    n_fixed
        Interior vectors of the CB basis; None: max(30, 4 * kept modes), which kept
        the band within 1e-5 of the full model in our tests (docs/fembs-reduce.md).
    cb_method
        ``"krylov"`` (block Krylov Ritz vectors, default) or ``"modes"`` (exact
        fixed-interface normal modes by ARPACK).
    """

    modes: int | None = DEFAULT_MODES
    fmax: float | None = None
    frame: str = "free"
    coupling: str = "rbe2"
    n_fixed: int | None = None
    cb_method: str = "krylov"

    def __post_init__(self) -> None:
        if self.fmax is not None and not (math.isfinite(self.fmax) and self.fmax > 0):
            raise ReductionError(f"fmax must be a positive, finite frequency in Hz, got {self.fmax!r}")
        if self.fmax is None and (self.modes is None or self.modes < 1):
            raise ReductionError(f"modes must be a positive count, got {self.modes!r}")
        if self.n_fixed is not None and self.n_fixed < 1:
            raise ReductionError(f"n_fixed (interior vectors) must be a positive count or None, got {self.n_fixed!r}")


@dataclass(frozen=True, eq=False)
class Reduction:
    """Result of the reduction (all SI; positions in the mesh frame unless stated).

    Attributes
    ----------
    fe
        The FE model (``fe.K``, ``fe.m``, ``fe.mesh.tets`` = element connectivity).
    coupling
        Interfaces and the elimination ``u_full = T u_bar`` (see ``coupling`` module).
    K_bar, M_bar
        Coupled stiffness and mass in ``u_bar`` (CSR).
    cb
        Craig-Bampton basis (``cb.V`` in ``u_bar``), reduced matrices and K_ii factor.
    frame
        ``"free"`` or the clamped interface's name.
    frame_origin
        Body frame origin [m] in the mesh frame (axes are the mesh axes).
    X
        Second-step modes in CB coordinates, (ncb, nq).
    omega
        Kept eigen-angular-frequencies [rad/s], (nq,).
    rigid_residual
        |Kcb R| / (|Kcb| |R|) of the rigid-body modes (free frame): ~1e-12 on compact
        bodies, up to ~1e-6 on thin, ill-conditioned ones (4.4e-7 on the NAFEMS FV12 plate,
        whose reduced frequencies still equal the full model's to 6e-8).
    options
        The settings used.
    timings
        Stage name -> wall time [s].
    """

    fe: FEModel
    coupling: Coupling
    K_bar: sp.csr_matrix
    M_bar: sp.csr_matrix
    cb: CBBasis
    frame: str
    frame_origin: np.ndarray
    X: np.ndarray
    omega: np.ndarray
    rigid_residual: float
    options: ReductionOptions
    timings: dict = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return len(self.omega)

    @property
    def frequencies(self) -> np.ndarray:
        """Kept eigenfrequencies [Hz]."""
        return self.omega / (2 * np.pi)

    @cached_property
    def modes_bar(self) -> np.ndarray:
        """Mode vectors in ``u_bar`` (n_bar, nq), mass-normalized."""
        return self.cb.V @ self.X

    @cached_property
    def modes_full(self) -> np.ndarray:
        """Mode vectors in ``u_full`` (3n + 6 n_if, nq): solid translations then master DOFs."""
        return np.asarray(self.coupling.T @ self.modes_bar)

    @property
    def node_modes(self) -> np.ndarray:
        """Translations of every solid node per mode [m], (n, 3, nq)."""
        n = self.fe.mesh.n_nodes
        return self.modes_full[: 3 * n].reshape(n, 3, self.nq)

    @property
    def master_modes(self) -> np.ndarray:
        """Master DOFs [ux uy uz rx ry rz] per mode, (n_if, 6, nq)."""
        nm = len(self.coupling.interfaces)
        return self.modes_full[self.coupling.n_solid:].reshape(nm, 6, self.nq)

    def rigid_bar(self) -> np.ndarray:
        """Rigid-body modes in ``u_bar`` (n_bar, 6): translations x y z, rotations about the frame origin."""
        return rigid_modes_bar(self.coupling, self.fe.mesh.points, self.frame_origin)


def rigid_modes_full(coupling: Coupling, points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Rigid-body modes in ``u_full`` (n_full, 6) about ``origin``."""
    from ..sid.model import skew

    n = len(points)
    R = np.zeros((coupling.n_full, 6))
    r = points - origin
    blk = np.zeros((n, 3, 6))
    blk[:, :, :3] = np.eye(3)
    blk[:, :, 3:] = -skew(r)
    R[: 3 * n] = blk.reshape(3 * n, 6)
    for k, i in enumerate(coupling.interfaces):
        b = np.zeros((6, 6))
        b[:3, :3] = np.eye(3)
        b[:3, 3:] = -skew(i.position - origin)
        b[3:, 3:] = np.eye(3)
        R[coupling.n_solid + 6 * k: coupling.n_solid + 6 * k + 6] = b
    return R


def rigid_modes_bar(coupling: Coupling, points: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Rigid-body modes in ``u_bar`` (the independent entries of the full ones)."""
    Rf = rigid_modes_full(coupling, points, origin)
    return np.vstack([Rf[coupling.independent], Rf[coupling.n_solid:]])


def reduce_model(fe: FEModel, options: ReductionOptions = ReductionOptions(),
                 progress: Callable[[str], None] | None = None) -> Reduction:
    """Couplings, Craig-Bampton and the second step on an assembled FE model.

    Parameters
    ----------
    fe
        The assembled model; its mesh needs at least one interface (the
        Craig-Bampton boundary), also for a free frame.
    options
        Mode selection, frame, coupling.
    progress
        Called with each stage name before it starts.

    Raises
    ------
    ReductionError
        Unknown frame interface, no interfaces, no modes in the band.
    """
    note = progress or (lambda s: None)
    timings: dict[str, float] = {}
    mesh = fe.mesh
    names = list(mesh.interfaces)
    if not names:
        raise ReductionError(f"{mesh.source}: the mesh has no interface groups ('interface:<name>'); "
                             "at least one is needed as Craig-Bampton boundary")
    if options.frame != "free" and options.frame not in names:
        raise ReductionError(f"unknown frame {options.frame!r}: expected 'free' or one of the interfaces {names}")

    note("coupling")
    t = time.perf_counter()
    cpl = build_coupling(mesh, options.coupling)
    K_bar = cpl.project(fe.K)
    # from the scalar mass, not fe.M: that cached 3n x 3n copy would stay with fe for the
    # whole run (1.2 GB at 1.28M DOFs) while only M_bar is used from here on
    M_bar = cpl.project(expand_mass(fe.m))
    timings["coupling"] = time.perf_counter() - t

    guess = options.modes if options.fmax is None else 10
    n_fixed = options.n_fixed or max(30, 4 * guess)
    cb = None
    origin = np.zeros(3) if options.frame == "free" else \
        cpl.interfaces[cpl.index(options.frame)].position.copy()

    rigid_bar = rigid_modes_bar(cpl, mesh.points, origin)
    rigid_b = rigid_bar[cpl.n_bar - cpl.n_boundary:]
    floor = rigid_floor(K_bar, M_bar, rigid_bar)

    def modal(basis: CBBasis):
        Rb = np.zeros((basis.V.shape[1], 6))
        Rb[: cpl.n_boundary] = rigid_b
        if options.frame == "free":
            return second_step(basis, Rb, None, floor)
        clamp = cpl.master_bar(options.frame) - (cpl.n_bar - cpl.n_boundary)
        return second_step(basis, Rb, clamp, floor)

    n_max = max(cpl.n_bar - cpl.n_boundary - 2, 1)
    while True:
        note("craig-bampton")
        t = time.perf_counter()
        f_fixed = None if options.fmax is None else 3.0 * options.fmax
        cb = craig_bampton(K_bar, M_bar, cpl.n_boundary, min(n_fixed, n_max), f_fixed, options.cb_method,
                           reuse=cb)
        timings["craig-bampton"] = timings.get("craig-bampton", 0.0) + time.perf_counter() - t

        note("modal analysis")
        t = time.perf_counter()
        res = modal(cb)
        f = res.omega / (2 * np.pi)
        if options.fmax is not None:
            nq = int(np.searchsorted(f, options.fmax, side="right"))
            if nq == 0:
                raise ReductionError(f"no elastic mode up to fmax = {options.fmax:g} Hz; "
                                     f"the first is at {f[0]:.4g} Hz")
        else:
            nq = options.modes
            if nq > len(f):
                raise ReductionError(f"asked for {nq} modes but the reduced model has only {len(f)}")
        # A-posteriori convergence of the band: the same second step on the nested basis
        # one Krylov block smaller (or 3/4 of the exact modes) must agree to
        # CONVERGENCE_RTOL, else the basis grows by a block.
        n_int = cb.V.shape[1] - cb.nb
        step = cb.block if cb.method == "krylov" else max(n_int // 4, 1)
        coarse = modal(truncated(cb, max(n_int - step, 0)))
        nc = min(nq, len(coarse.omega))
        change = float(np.max(np.abs(coarse.omega[:nc] / res.omega[:nc] - 1.0))) if nc == nq else np.inf
        timings["modal analysis"] = timings.get("modal analysis", 0.0) + time.perf_counter() - t
        if options.n_fixed is not None or change <= CONVERGENCE_RTOL or n_int >= n_max:
            if change > CONVERGENCE_RTOL:
                log.warning("band not converged to %.0e (change %.1e) with %d interior vectors",
                            CONVERGENCE_RTOL, change, n_int)
            break
        log.info("band changed by %.1e with %d interior vectors; enlarging", change, n_int)
        n_fixed = n_int + step if cb.method == "krylov" else 2 * n_int
    log.info("kept %d modes, %.4g .. %.4g Hz", nq, f[0], f[nq - 1])
    return Reduction(fe, cpl, K_bar, M_bar, cb, options.frame, origin, res.X[:, :nq], res.omega[:nq],
                     res.rigid_residual, options, timings)
