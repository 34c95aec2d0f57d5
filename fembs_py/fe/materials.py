"""Isotropic linear-elastic materials (SI: Pa, -, kg/m^3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import MaterialError


@dataclass(frozen=True)
class Material:
    """Isotropic material: Young's modulus ``E`` [Pa], Poisson ratio ``nu`` [-], density ``rho`` [kg/m^3]."""

    name: str
    E: float
    nu: float
    rho: float

    def __post_init__(self) -> None:
        finite = all(math.isfinite(v) for v in (self.E, self.nu, self.rho))
        if not (finite and self.E > 0 and self.rho > 0 and -1.0 < self.nu < 0.5):
            raise MaterialError(
                f"material {self.name!r}: need finite E > 0, rho > 0 and -1 < nu < 0.5; got "
                f"E={self.E!r}, nu={self.nu!r}, rho={self.rho!r}")

    @property
    def lame(self) -> tuple[float, float]:
        """Lame constants (lambda, mu) [Pa]."""
        lam = self.E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))
        mu = self.E / (2 * (1 + self.nu))
        return lam, mu


#: Built-in table (typical handbook values: structural steel, 6061-type aluminium, Ti-6Al-4V).
MATERIALS: dict[str, Material] = {
    "steel": Material("steel", 210e9, 0.3, 7850.0),
    "aluminium": Material("aluminium", 70e9, 0.33, 2700.0),
    "titanium": Material("titanium", 114e9, 0.34, 4430.0),
}
_ALIASES = {"aluminum": "aluminium", "al": "aluminium", "ti": "titanium", "st": "steel"}


def parse_material(spec: str | Material) -> Material:
    """A material from a table name (``steel``, ``aluminium``, ``titanium``) or ``E,NU,RHO`` in SI.

    Raises
    ------
    MaterialError
        Unknown name or malformed values.
    """
    if isinstance(spec, Material):
        return spec
    text = str(spec).strip()
    key = _ALIASES.get(text.lower(), text.lower())
    if key in MATERIALS:
        return MATERIALS[key]
    parts = text.split(",")
    if len(parts) > 1 and len(parts) != 3:
        raise MaterialError(f"material {text!r}: expected three numbers E,NU,RHO (SI), got {len(parts)} values")
    if len(parts) == 3:
        try:
            E, nu, rho = (float(p) for p in parts)
        except ValueError:
            raise MaterialError(f"material {text!r}: expected three numbers E,NU,RHO (SI)") from None
        return Material(text, E, nu, rho)
    raise MaterialError(f"unknown material {text!r}; expected one of {sorted(MATERIALS)} or E,NU,RHO in SI "
                        "(e.g. 210e9,0.3,7850)")


def material_in_units(spec: str | Material | None, stress: float, density: float) -> str | Material | None:
    """``spec`` with ``E,NU,RHO`` numbers read in a deck's units (``stress`` [Pa] and ``density``
    [kg/m^3] per unit, see :func:`fembs_py.mesh.read.unit_factors`); table names stay SI.

    Raises
    ------
    MaterialError
        Malformed numbers.
    """
    if spec is None or isinstance(spec, Material) or (stress == 1.0 and density == 1.0):
        return spec
    m = parse_material(spec)
    if m.name.lower() in MATERIALS or str(spec).strip().lower() in _ALIASES:
        return m
    return Material(str(spec).strip(), m.E * stress, m.nu, m.rho * density)
