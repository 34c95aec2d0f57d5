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
from .solver import dense_blas_threads

log = logging.getLogger(__name__)

#: Default number of kept modes when neither ``modes`` nor ``fmax`` is given.
DEFAULT_MODES = 10
#: Interior bases: the converged default, and the classical Hurty-Craig-Bampton one.
BASES = ("krylov", "hcb")
#: Most interior vectors ``fmax`` may grow the basis to when the band is not bracketed
#: (every Ritz frequency below fmax); each doubling of the basis is one step, so at most
#: ~6 steps from the default 40 vectors.
FMAX_MAX_VECTORS = 2000
#: The default basis starts with 4 interior vectors per kept mode (``n_fixed`` default) and
#: must have room to check the band: more modes than ``n_max / 4`` are refused up front.
KRYLOV_VECTORS_PER_MODE = 4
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
        With ``basis="hcb"`` the number of fixed-interface normal modes (required).
    cb_method
        ``"krylov"`` (block Krylov Ritz vectors, default) or ``"modes"`` (exact
        fixed-interface normal modes by ARPACK).
    basis
        ``"krylov"`` (default: the interior basis grows until the kept band has
        converged, ``cb_method`` says which vectors) or ``"hcb"``: the classical
        Hurty-Craig-Bampton basis, exactly the static constraint modes of the
        interfaces plus ``n_fixed`` fixed-interface normal modes (required), nothing
        added. Its modes are those of that basis; ``modes=None`` keeps all of them
        (6 per interface + n_fixed - 6 rigid or held frame DOFs).
    """

    modes: int | None = DEFAULT_MODES
    fmax: float | None = None
    frame: str = "free"
    coupling: str = "rbe2"
    n_fixed: int | None = None
    cb_method: str = "krylov"
    basis: str = "krylov"

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise ReductionError(f"unknown basis {self.basis!r}: expected one of {BASES}")
        if self.fmax is not None and not (math.isfinite(self.fmax) and self.fmax > 0):
            raise ReductionError(f"fmax must be a positive, finite frequency in Hz, got {self.fmax!r}")
        hcb_all = self.basis == "hcb" and self.modes is None
        if self.fmax is None and not hcb_all and (self.modes is None or self.modes < 1):
            raise ReductionError(f"modes must be a positive count, got {self.modes!r}")
        if self.n_fixed is not None and self.n_fixed < 1:
            raise ReductionError(f"n_fixed (interior vectors) must be a positive count or None, got {self.n_fixed!r}")
        if self.basis == "hcb" and self.n_fixed is None:
            raise ReductionError("basis 'hcb' needs the number of fixed-interface normal modes (n_fixed, "
                                 "--fixed-modes N)")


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
        |Kcb R| / (|Kcb| |R|) of the rigid-body modes (free frame; CB coordinates
        Jacobi-scaled by the mass diagonal, see ``second_step``): ~1e-12 on compact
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


@dense_blas_threads()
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

    guess = options.modes if options.fmax is None and options.modes is not None else 10
    n_fixed = options.n_fixed or max(30, KRYLOV_VECTORS_PER_MODE * guess)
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
    check_mode_count(options, cpl.n_bar, cpl.n_boundary, n_max, mesh.source)
    hcb = options.basis == "hcb"
    method = "modes" if hcb else options.cb_method
    f_top = None  # highest frequency of the FE model, estimated only if fmax needs it
    cap = min(n_max, FMAX_MAX_VECTORS)
    while True:
        note("craig-bampton")
        t = time.perf_counter()
        f_fixed = None if options.fmax is None or hcb else 3.0 * options.fmax
        cb = craig_bampton(K_bar, M_bar, cpl.n_boundary, min(n_fixed, n_max), f_fixed, method, reuse=cb)
        timings["craig-bampton"] = timings.get("craig-bampton", 0.0) + time.perf_counter() - t

        note("modal analysis")
        t = time.perf_counter()
        res = modal(cb)
        f = res.omega / (2 * np.pi)
        n_int = cb.V.shape[1] - cb.nb
        if options.fmax is not None:
            nq = int(np.searchsorted(f, options.fmax, side="right"))
            if nq == 0:
                raise ReductionError(f"no elastic mode up to fmax = {options.fmax:g} Hz; "
                                     f"the first is at {f[0]:.4g} Hz")
        else:
            nq = len(f) if options.modes is None else options.modes
            if nq > len(f):
                raise ReductionError(f"asked for {nq} modes but this reduced basis resolves only {len(f)} "
                                     f"independent ones ({cb.nb} constraint + {n_int} interior vectors, "
                                     f"{'hcb' if hcb else options.cb_method}); ask for at most {len(f)}"
                                     + ("" if hcb else "; --basis hcb --fixed-modes N gives exact "
                                        "fixed-interface modes instead"))
        if hcb:
            timings["modal analysis"] = timings.get("modal analysis", 0.0) + time.perf_counter() - t
            break  # the classical basis as it is: no convergence check, no growth
        if options.fmax is not None and nq == len(f) and options.n_fixed is None:
            # fmax not bracketed: every Ritz frequency of the basis is below it
            timings["modal analysis"] = timings.get("modal analysis", 0.0) + time.perf_counter() - t
            if f_top is None:
                note("highest frequency")
                f_top = highest_frequency(K_bar, M_bar)
            if options.fmax >= f_top:
                raise ReductionError(
                    f"fmax = {options.fmax:g} Hz is above the highest frequency this FE model resolves "
                    f"(~{f_top:.4g} Hz, element level: all {cpl.n_bar - 6} elastic modes of the coupled model "
                    f"lie below it); give --modes N or an fmax below the model's highest frequency")
            if n_int >= cap:
                raise ReductionError(
                    f"fmax = {options.fmax:g} Hz: the band is not closed with the basis size cap reached "
                    f"({n_int} interior vectors: all {len(f)} modes of the reduced model, up to {f[-1]:.4g} Hz, "
                    f"lie below fmax; the FE model resolves up to ~{f_top:.4g} Hz); give --modes N or a lower "
                    "--fmax")
            log.info("fmax %.4g Hz above every Ritz frequency (top %.4g Hz) of %d interior vectors; doubling",
                     options.fmax, f[-1], n_int)
            n_fixed = min(2 * n_int, cap)
            continue
        # A-posteriori convergence of the band: the same second step on the nested basis
        # one Krylov block smaller (or 3/4 of the exact modes) must agree to
        # CONVERGENCE_RTOL, else the basis grows by a block.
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


def check_mode_count(options: ReductionOptions, n_bar: int, nb: int, n_max: int, source: str = "") -> None:
    """Refuse, before any factorization, more modes than the mesh and the basis can give.

    The coupled model has ``n_bar - 6`` elastic modes (free: six rigid-body modes; held:
    the frame master's six DOFs). The default basis needs ``KRYLOV_VECTORS_PER_MODE``
    interior vectors per kept mode (its band check), at most ``n_max`` (all interior DOFs
    but two, the eigensolvers' limit); the HCB basis holds exactly ``n_fixed``
    fixed-interface modes, at most ``n_max`` (:func:`max_fixed_modes`). Less the six
    rigid or held DOFs.

    Raises
    ------
    ReductionError
        ``modes`` or ``n_fixed`` above those counts, naming the most this mesh allows.
    """
    where = f"{source}: " if source else ""
    n_fix_max = max_fixed_modes(n_max)
    hcb_most = min(n_bar - 6, nb - 6 + n_fix_max)
    if options.basis == "hcb":
        if options.n_fixed > n_fix_max:
            raise ReductionError(f"{where}--fixed-modes {options.n_fixed}: this mesh has {n_max + 2} interior DOFs "
                                 f"after coupling, so at most {n_fix_max} fixed-interface normal modes")
        most = nb - 6 + options.n_fixed
        what = f"the HCB basis ({nb} constraint modes + {options.n_fixed} fixed-interface modes - 6)"
        hint = ""
    else:
        most = min(n_bar - 6, nb - 6 + n_max // KRYLOV_VECTORS_PER_MODE)
        what = (f"this mesh with the krylov basis ({n_bar} DOFs after coupling, {nb} of them interface masters; "
                f"{KRYLOV_VECTORS_PER_MODE} interior vectors per mode)")
        hint = f"; --basis hcb --fixed-modes N gives up to {hcb_most} (N up to {n_fix_max})"
    if options.fmax is None and options.modes is not None and options.modes > most:
        raise ReductionError(f"{where}--modes {options.modes}: {what} gives at most {most} elastic modes{hint}")


def max_fixed_modes(n_max: int) -> int:
    """Most fixed-interface modes the HCB basis computes: every interior direction but two
    (dense eigensolver) up to ``DENSE_FIXED_MAX`` interior DOFs, a quarter beyond (ARPACK)."""
    from .craig_bampton import DENSE_FIXED_MAX

    return n_max if n_max + 2 <= DENSE_FIXED_MAX else (n_max + 2) // 4


def highest_frequency(K: sp.spmatrix, M: sp.spmatrix) -> float:
    """Highest eigenfrequency [Hz] of the pencil (K, M), to ~1 % (ARPACK on M^-1 K).

    One factorization of M (positive definite) and a few Lanczos steps: the top of an FE
    spectrum (element-level modes) is what the mesh resolves at all.
    """
    from scipy.sparse.linalg import ArpackNoConvergence, eigsh

    from .solver import factorize

    fac = factorize(sp.csr_matrix(M), label="coupled mass matrix")
    n = K.shape[0]
    try:
        lam = eigsh(sp.csr_matrix(K), k=1, M=sp.csr_matrix(M), Minv=fac.operator(), which="LA", tol=1e-3,
                    maxiter=max(300, n // 10), ncv=min(n - 1, 30), v0=np.ones(n), return_eigenvectors=False)
    except ArpackNoConvergence as exc:
        lam = exc.eigenvalues if len(exc.eigenvalues) else np.array([np.inf])
    return float(np.sqrt(max(float(np.max(lam)), 0.0)) / (2 * np.pi))
