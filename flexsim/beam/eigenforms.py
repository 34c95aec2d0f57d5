"""Analytic eigenforms of a uniform straight beam (paper eq. 10).

Bending (Euler-Bernoulli): ``EI v'''' = rho A omega^2 v`` has the solutions

    Theta(x) = c1 cosh(beta x) + c2 sinh(beta x) + c3 cos(beta x) + c4 sin(beta x)

with ``omega = beta^2 sqrt(EI / (rho A))``. Each end imposes two conditions:

    clamped  Theta = 0,   Theta' = 0
    pinned   Theta = 0,   Theta'' = 0
    free     Theta'' = 0, Theta''' = 0
    sliding  Theta' = 0,  Theta''' = 0      (guided: slope and shear force zero)

For large ``beta L`` the hyperbolic form cancels catastrophically (cosh and sinh
grow like exp(beta L) while Theta stays O(1)). We therefore work in the
equivalent, well-conditioned basis

    exp(-beta x), exp(-beta (L - x)), cos(beta x), sin(beta x)

in which every entry of the 4 x 4 boundary matrix is bounded by one. Its
determinant is a smooth O(1) function of ``beta L`` whose simple zeros are the
eigenvalues; they are bracketed by a scan and polished by Brent's method to
machine precision. The constants c1..c4 of eq. (10) follow from the basis change
``exp(-b x) = cosh - sinh`` and ``exp(-b (L - x)) = exp(-b L) (cosh + sinh)``.

Axial (``EA u'' = -rho A omega^2 u``) and torsion (``G It theta'' = -rho Ip omega^2 theta``)
have sine/cosine forms; an end is "fixed" (u = 0) or "free" (u' = 0).

Rigid-body solutions (beta = 0: translation or rotation of a free-free, pinned-free
or sliding-free beam; the constant of a free-free axial or torsion family) are
never returned: the scan starts above zero and the axial/torsion ordinals count
from the first elastic form. The elastic forms of such families are orthogonal to
the rigid ones, so the floating frame satisfies the mean-axis conditions for them.

Bending shapes are normalized to a maximum absolute value of one over [0, L] (so
the modal coordinate is the largest deflection [m]), positive at the maximum
nearest to x = L. Axial and torsion shapes are sin(beta x) (fixed at x = 0) or
cos(beta x) (free at x = 0) with unit amplitude (q in m, or rad of twist).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

BENDING_ENDS = ("clamped", "pinned", "free", "sliding")
AXIAL_ENDS = ("fixed", "free")

#: Derivative orders constrained by each bending end condition.
_BENDING_CONDITIONS = {
    "clamped": (0, 1),
    "pinned": (0, 2),
    "free": (2, 3),
    "sliding": (1, 3),
}

#: Scan of beta*L: start (above every rigid root, below every elastic one: the
#: smallest elastic root of the 16 end combinations is pi/2 of sliding-pinned)
#: and step (roots are spaced about pi apart, never closer than ~2.8).
_SCAN_START = 0.5
_SCAN_STEP = 0.05


@dataclass(frozen=True)
class BendingForm:
    """One bending eigenform in the stable exponential/trigonometric basis.

    Parameters
    ----------
    ends
        End conditions at x = 0 and x = L.
    ordinal
        1-based number among the elastic forms.
    beta_l
        Eigenvalue ``beta * L`` [-].
    length
        Beam length L [m].
    coef
        Coefficients of exp(-beta x), exp(-beta (L - x)), cos(beta x), sin(beta x),
        already scaled to unit maximum.
    """

    ends: tuple[str, str]
    ordinal: int
    beta_l: float
    length: float
    coef: np.ndarray

    @property
    def beta(self) -> float:
        """Wave number beta [1/m]."""
        return self.beta_l / self.length

    def derivative(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """``d^order Theta / dx^order`` at positions ``x`` [m] (unit: 1/m^order)."""
        return self.beta**order * _bending_basis(np.asarray(x, float), self.beta, self.length, order) @ self.coef

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.derivative(x, 0)

    def paper_constants(self) -> np.ndarray:
        """c1..c4 of eq. (10): Theta = c1 cosh + c2 sinh + c3 cos + c4 sin (may overflow for huge beta L)."""
        a, b, c, d = self.coef
        e = np.exp(-self.beta_l)
        return np.array([a + b * e, -a + b * e, c, d])


@dataclass(frozen=True)
class WaveForm:
    """One axial or torsion eigenform ``cos`` or ``sin`` of ``beta x``.

    Parameters
    ----------
    ends
        "fixed"/"free" at x = 0 and x = L.
    ordinal
        1-based elastic ordinal.
    beta_l
        Eigenvalue ``beta * L``: n pi (fixed-fixed, free-free) or (2n - 1) pi / 2.
    length
        Beam length [m].
    kind
        "sin" (fixed at x = 0) or "cos" (free at x = 0).
    """

    ends: tuple[str, str]
    ordinal: int
    beta_l: float
    length: float
    kind: str

    @property
    def beta(self) -> float:
        return self.beta_l / self.length

    def derivative(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """``d^order Theta / dx^order`` at ``x`` [m]; the shape has unit maximum."""
        phase = 0.0 if self.kind == "cos" else -0.5 * np.pi
        return self.beta**order * np.cos(self.beta * np.asarray(x, float) + phase + order * 0.5 * np.pi)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.derivative(x, 0)


def _bending_basis(x: np.ndarray, beta: float, length: float, order: int) -> np.ndarray:
    """Basis functions (divided by beta^order) at x, shape x.shape + (4,)."""
    bx = beta * x
    shift = order * 0.5 * np.pi
    return np.stack(
        [
            (-1.0) ** order * np.exp(-bx),
            np.exp(-beta * (length - x)),
            np.cos(bx + shift),
            np.sin(bx + shift),
        ],
        axis=-1,
    )


def _boundary_matrix(beta_l: float, ends: tuple[str, str]) -> np.ndarray:
    """4 x 4 boundary matrix in the stable basis for a beam of unit length."""
    rows = []
    for x, end in zip((0.0, 1.0), ends):
        for order in _BENDING_CONDITIONS[end]:
            rows.append(_bending_basis(np.array(x), beta_l, 1.0, order))
    return np.array(rows)


def _characteristic(beta_l: float, ends: tuple[str, str]) -> float:
    return float(np.linalg.det(_boundary_matrix(beta_l, ends)))


def check_bending_ends(ends: tuple[str, str]) -> tuple[str, str]:
    """Validate a pair of bending end conditions; ValueError names the bad one."""
    if len(ends) != 2:
        raise ValueError(f"expected two end conditions, got {ends!r}")
    for e in ends:
        if e not in BENDING_ENDS:
            raise ValueError(f"unknown end condition {e!r}; expected one of {', '.join(BENDING_ENDS)}")
    return (str(ends[0]), str(ends[1]))


def bending_roots(ends: tuple[str, str], count: int) -> np.ndarray:
    """The first ``count`` elastic eigenvalues ``beta_n L`` for the given ends.

    Parameters
    ----------
    ends
        (end at x = 0, end at x = L), each one of ``BENDING_ENDS``.
    count
        Number of roots.

    Returns
    -------
    numpy.ndarray
        Increasing roots, to machine precision (Brent, xtol 1e-15 relative).
    """
    ends = check_bending_ends(tuple(ends))
    block = 16 * ((int(count) + 15) // 16)  # scan in blocks so repeated calls reuse one scan
    return _roots(ends, block)[: int(count)].copy()


@lru_cache(maxsize=64)
def _roots(ends: tuple[str, str], count: int) -> np.ndarray:
    roots: list[float] = []
    lo = _SCAN_START
    f_lo = _characteristic(lo, ends)
    while len(roots) < count:
        hi = lo + _SCAN_STEP
        f_hi = _characteristic(hi, ends)
        if f_lo == 0.0:
            roots.append(lo)
        elif f_lo * f_hi < 0.0:
            from scipy.optimize import brentq  # here: a cached form needs no scipy.optimize

            roots.append(
                brentq(_characteristic, lo, hi, args=(ends,), xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            )
        lo, f_lo = hi, f_hi
    return np.array(roots[:count])


def _unit_max(values: np.ndarray) -> float:
    """Scale making max |values| one, positive at the last maximum (nearest x = L)."""
    mag = np.abs(values)
    top = mag.max()
    idx = np.nonzero(mag >= top * (1.0 - 1e-9))[0][-1]
    return 1.0 / values[idx]


def _refine_max(f, x_grid: np.ndarray) -> np.ndarray:
    """Grid plus the refined local extrema of f (golden section between grid neighbours)."""
    from scipy.optimize import minimize_scalar

    v = np.abs(f(x_grid))
    i = int(np.argmax(v))
    extra = []
    if 0 < i < len(x_grid) - 1:
        res = minimize_scalar(lambda s: -abs(float(f(np.array([s]))[0])),
                              bounds=(x_grid[i - 1], x_grid[i + 1]), method="bounded",
                              options={"xatol": 1e-13 * x_grid[-1]})
        extra.append(res.x)
    return np.concatenate([x_grid, extra])


def bending_form(ends: tuple[str, str], ordinal: int, length: float) -> BendingForm:
    """The ``ordinal``-th (1-based) elastic bending eigenform of a beam of ``length`` [m]."""
    ends = check_bending_ends(tuple(ends))
    if ordinal < 1:
        raise ValueError(f"mode ordinals start at 1, got {ordinal}")
    from .form_cache import form_cache

    key = f"{ends[0]},{ends[1]},{int(ordinal)},{float(length).hex()}"
    cached = form_cache().get(key)
    if cached is not None:  # the bits this code computed before (see flexsim.beam.form_cache)
        return BendingForm(ends, int(ordinal), cached[0], float(length), np.array(cached[1]))
    beta_l = float(bending_roots(ends, int(ordinal))[-1])
    m = _boundary_matrix(beta_l, ends)
    _, _, vt = np.linalg.svd(m)
    coef = vt[-1]
    form = BendingForm(ends, int(ordinal), beta_l, float(length), coef / np.max(np.abs(coef)))
    x = _refine_max(form, np.linspace(0.0, length, 64 * (ordinal + 2) + 1))
    scale = _unit_max(form(x))
    out = BendingForm(ends, int(ordinal), beta_l, float(length), form.coef * scale)
    form_cache().put(key, out.beta_l, out.coef)
    return out


def wave_form(ends: tuple[str, str], ordinal: int, length: float) -> WaveForm:
    """The ``ordinal``-th elastic axial/torsion form for ends "fixed"/"free"."""
    for e in ends:
        if e not in AXIAL_ENDS:
            raise ValueError(f"unknown axial/torsion end {e!r}; expected 'fixed' or 'free'")
    if ordinal < 1:
        raise ValueError(f"mode ordinals start at 1, got {ordinal}")
    n = int(ordinal)
    if ends[0] == ends[1]:
        beta_l = n * np.pi
    else:
        beta_l = (n - 0.5) * np.pi
    kind = "sin" if ends[0] == "fixed" else "cos"
    return WaveForm((ends[0], ends[1]), n, float(beta_l), float(length), kind)
