"""SID of an analytic beam: every term by Gauss integration over the beam volume.

Displacement field (body frame at end ``a``, beam axis x from 0 to L, section in y-z):

    u_x = u(x) - 1/2 int_0^x (v'^2 + w'^2) dxi        (axial + foreshortening, eq. 8)
    u_y = v(x) - z theta(x)
    u_z = w(x) + y theta(x)

with u, v, w, theta each a sum of the selected eigenforms of its family times a
modal coordinate. The modal coordinates are ordered by family as in the paper,
``q = [q_u, q_v, q_w, q_theta]`` (axial, bending_xy, bending_xz, torsion), and by
ordinal within a family. In the form of eq. (4), u = Phi q + 1/2 [q^T Phi_x q, 0, 0]
with ``Phi_x[i, k](x) = -int_0^x Theta_i' Theta_k' dxi`` for modes i, k bending in
the same plane.

The rotary inertia of the bending sections (the -y v' and -z w' terms of the full
Bernoulli field) is left out of the mass terms, consistently with the
Euler-Bernoulli eigenforms (whose frequencies then come out exactly); the
rigid-body inertia J0 is that of the full prismatic body. The section rotations
do appear in the node rotations psi and in the animation surface.

Each SID term is a volume integral of products of the particle position ``c`` and the
mode fields. Every field here is affine in the section coordinates,
f(x, y, z) = f0(x) + y fy(x) + z fz(x); over a centroidal principal section
int dA = A, int y dA = int z dA = int y z dA = 0, int y^2 dA = Iz, int z^2 dA = Iy,
so each term is a 1-D integral along x, done by composite Gauss-Legendre
quadrature that is exact to rounding for these entire functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fembs_py.sid.model import SID, Node, Taylor, skew, STRUCTURE_DIAGONAL, STRUCTURE_SYMMETRIC

from .eigenforms import bending_form, wave_form
from .profiles import Section

#: Families in the order of the modal coordinates.
FAMILIES = ("axial", "bending_xy", "bending_xz", "torsion")

#: Gauss points per segment and the minimal segment count of the composite rule.
#: 24 points on a segment spanning at most ~1.6 rad of the fastest product
#: integrates to rounding error.
_GAUSS_POINTS = 24
_MIN_SEGMENTS = 8


@dataclass(frozen=True)
class Material:
    """Isotropic material: Young's modulus E [Pa], shear modulus G [Pa], density rho [kg/m^3]."""

    E: float
    G: float
    rho: float
    name: str = ""


@dataclass(frozen=True)
class BeamMode:
    """One selected mode: family, 1-based ordinal, its eigenform and damping ratio."""

    family: str
    ordinal: int
    form: object
    damping: float

    @property
    def label(self) -> str:
        return f"{self.family}:{self.ordinal}"


def family_ends(boundary: str) -> dict[str, tuple[str, str]]:
    """End conditions of every family for a bending boundary string like ``"clamped-free"``.

    Axial and torsion ends follow the bending ends: a free end is free, every
    other end (clamped, pinned, sliding) holds the axial displacement and the twist.
    """
    parts = tuple(boundary.split("-"))
    if len(parts) != 2:
        raise ValueError(f"boundary must look like 'clamped-free', got {boundary!r}")
    wave = tuple("free" if p == "free" else "fixed" for p in parts)
    return {"axial": wave, "bending_xy": parts, "bending_xz": parts, "torsion": wave}


def make_modes(length: float, ends: dict[str, tuple[str, str]], modes: dict[str, list[int]],
               damping: dict[str, list[float]]) -> tuple[BeamMode, ...]:
    """The selected modes in coordinate order (families as :data:`FAMILIES`, ordinals as given).

    Parameters
    ----------
    length
        Beam length [m].
    ends
        Family -> (end at a, end at b), e.g. from :func:`family_ends`.
    modes
        Family -> 1-based ordinals of the elastic forms.
    damping
        Family -> damping ratio per selected mode (missing families: 0).

    Raises
    ------
    ValueError
        Unknown family, or a damping list whose length differs from the mode list.
    """
    for fam in set(modes) | set(damping):
        if fam not in FAMILIES:
            raise ValueError(f"unknown mode family {fam!r}; expected one of {', '.join(FAMILIES)}")
    for fam, z in damping.items():
        if len(z) != len(modes.get(fam, [])):
            raise ValueError(f"{fam}: {len(z)} damping ratios for {len(modes.get(fam, []))} modes")
    out = []
    for fam in FAMILIES:
        for ordinal, zeta in zip(modes.get(fam, []), damping.get(fam, [0.0] * len(modes.get(fam, [])))):
            if fam.startswith("bending"):
                form = bending_form(ends[fam], int(ordinal), length)
            else:
                form = wave_form(ends[fam], int(ordinal), length)
            out.append(BeamMode(fam, int(ordinal), form, float(zeta)))
    return tuple(out)


def gauss_rule(a: float, b: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre points and weights on [a, b]."""
    t, w = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    edges = np.linspace(a, b, segments + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    x = (mid[:, None] + half[:, None] * t[None, :]).ravel()
    wx = (half[:, None] * w[None, :]).ravel()
    return x, wx


def _segments(modes: tuple[BeamMode, ...]) -> int:
    top = max((m.form.beta_l for m in modes), default=1.0)
    return max(_MIN_SEGMENTS, int(np.ceil(2.0 * top / 1.6)))


def mode_fields(modes: tuple[BeamMode, ...], x: np.ndarray) -> np.ndarray:
    """Mode fields at axial stations ``x``: shape (nq, nx, 3 parts [0, y, z], 3 components)."""
    out = np.zeros((len(modes), len(x), 3, 3))
    for k, m in enumerate(modes):
        th = m.form(x)
        if m.family == "axial":
            out[k, :, 0, 0] = th
        elif m.family == "bending_xy":
            out[k, :, 0, 1] = th
        elif m.family == "bending_xz":
            out[k, :, 0, 2] = th
        else:  # torsion: u_y = -z theta, u_z = y theta
            out[k, :, 1, 2] = th
            out[k, :, 2, 1] = -th
    return out


def position_field(x: np.ndarray) -> np.ndarray:
    """The particle position c = (x, y, z) in the same layout, shape (1, nx, 3, 3)."""
    out = np.zeros((1, len(x), 3, 3))
    out[0, :, 0, 0] = x
    out[0, :, 1, 1] = 1.0
    out[0, :, 2, 2] = 1.0
    return out


def _outer(X: np.ndarray, Y: np.ndarray, w: np.ndarray, part_w: np.ndarray) -> np.ndarray:
    """int rho X Y^T dV for fields (i, g, p, a) and (j, g, p, b): shape (i, j, 3, 3)."""
    return np.einsum("g,p,igpa,jgpb->ijab", w, part_w, X, Y, optimize=True)


def _axial(P: np.ndarray) -> np.ndarray:
    """Integral of X x Y from P = int X Y^T (..., 3, 3) -> (..., 3)."""
    return np.stack([P[..., 1, 2] - P[..., 2, 1], P[..., 2, 0] - P[..., 0, 2], P[..., 0, 1] - P[..., 1, 0]], -1)


def oe_coefficients(S: np.ndarray) -> np.ndarray:
    """Coefficients of a^T (w~ w~) b in w6 = [w1^2 w2^2 w3^2 w1w2 w2w3 w1w3], from S = int a b^T."""
    tr = np.trace(S, axis1=-2, axis2=-1)
    return np.stack([S[..., 0, 0] - tr, S[..., 1, 1] - tr, S[..., 2, 2] - tr,
                     S[..., 0, 1] + S[..., 1, 0], S[..., 1, 2] + S[..., 2, 1], S[..., 0, 2] + S[..., 2, 0]], -1)


def _same_plane(modes: tuple[BeamMode, ...]) -> np.ndarray:
    fam = np.array([m.family for m in modes], dtype=object)
    bend = np.array([f.startswith("bending") for f in fam])
    return (fam[:, None] == fam[None, :]) & bend[:, None] & bend[None, :]


def _slope_products(modes, x: np.ndarray, w: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """sum_g w_g weight_g Theta_i'(x_g) Theta_k'(x_g) for same-plane bending pairs, (nq, nq)."""
    nq = len(modes)
    d1 = np.array([m.form.derivative(x, 1) for m in modes]).reshape(nq, len(x))
    return np.einsum("g,ig,kg->ik", w * weight, d1, d1) * _same_plane(modes)


def build_beam_sid(
    *,
    length: float,
    material: Material,
    section: Section,
    modes: tuple[BeamMode, ...],
    frames: dict[str, float],
    second_order: bool = True,
    name: str = "beam",
    surface: bool = True,
) -> SID:
    """The SID of a uniform beam.

    Parameters
    ----------
    length
        Beam length L [m]; the axis runs from x = 0 (end ``a``, the frame origin) to x = L.
    material
        E, G [Pa], rho [kg/m^3].
    section
        Profile constants A [m^2], Iy, Iz, It [m^4].
    modes
        Selected modes in coordinate order (see :func:`make_modes`).
    frames
        Node name -> axial position x [m] (``a`` at 0 and ``b`` at L included by the caller).
    second_order
        Include the foreshortening terms (node phi.m1, Oe.m1 stiffening, Ct.m1).
    name
        Body name.
    surface
        Attach the swept animation surface with exact mode shapes.

    Returns
    -------
    SID
        All quantities in SI units in the beam frame.
    """
    L, rho = float(length), material.rho
    for nname, xn in frames.items():
        if not 0.0 <= xn <= L:
            raise ValueError(f"frame {nname!r} at x = {xn} m lies outside the beam (0 .. {L} m)")
    A, Iy, Iz, It = section.A, section.Iy, section.Iz, section.It
    nq = len(modes)
    x, w = gauss_rule(0.0, L, _segments(modes))
    mass = rho * A * L
    ct0, J0, J1, cr0, cr1, me, gr, oe0, oe1 = _inertia_terms(modes, x, w, rho, A, Iy, Iz)
    ke, me, de, omega = _elastic_terms(modes, x, w, material, section, me)
    ct1 = None
    fx_nodes = {}
    if second_order and nq:
        ct1, oe1_stiffening, fx_nodes = _second_order_terms(modes, x, w, L, rho * A, frames)
        oe1 = oe1 + oe1_stiffening

    gr_grouped = gr.transpose(1, 2, 0).reshape(3, 3 * nq)  # [r, a*nq + k] = Gr_k[r, a]
    ge = 2.0 * cr1  # [i, k, a]
    ge_grouped = ge.transpose(0, 2, 1).reshape(nq, 3 * nq)  # [i, a*nq + k]

    nodes = tuple(_node(nname, xn, modes, second_order and nq > 0, fx_nodes.get(nname))
                  for nname, xn in frames.items())
    ielastq = tuple(m.label for m in modes)
    sid = SID(
        mass=mass,
        ielastq=ielastq,
        nodes=nodes,
        mdCM=Taylor(np.array([[rho * A * L * L / 2.0], [0.0], [0.0]]), nq, ct0.T[:, None, :], name="mdCM"),
        J=Taylor(_j6(J0)[:, None], nq, _j6(J1).T[:, None, :], name="J"),
        Ct=Taylor(ct0, nq, ct1, name="Ct"),
        Cr=Taylor(cr0, nq, cr1.transpose(0, 2, 1), name="Cr"),
        Me=Taylor(me, nq, structure=STRUCTURE_SYMMETRIC, name="Me"),
        Gr=Taylor(gr_grouped, nq, name="Gr"),
        Ge=Taylor(ge_grouped, nq, name="Ge"),
        Oe=Taylor(oe0, nq, oe1.transpose(0, 2, 1), name="Oe"),
        ksigma=Taylor.zeros(nq, 1, nq, name="ksigma"),
        Ke=Taylor(ke, nq, structure=STRUCTURE_SYMMETRIC, name="Ke"),
        De=Taylor(de, nq, structure=STRUCTURE_DIAGONAL, name="De"),
        name=name,
        surface=None,
        provenance={
            "generator": "flexsim.beam",
            "length": repr(L), "E": repr(material.E), "G": repr(material.G), "rho": repr(rho),
            "material": material.name, "section": section.kind,
            "A": repr(A), "Iy": repr(Iy), "Iz": repr(Iz), "It": repr(It),
            "second_order": str(bool(second_order)),
            "boundary": ";".join(f"{m.label}={'-'.join(m.form.ends)}" for m in modes),
        },
        validation={
            "beta_l": np.array([m.form.beta_l for m in modes]),
            "frequency_hz": omega / (2.0 * np.pi),
        },
        comment=f"flexsim beam {name}",
    )
    if surface:
        from dataclasses import replace

        from .surface import beam_surface

        sid = replace(sid, surface=beam_surface(L, section, modes))
    return sid


def _inertia_terms(modes, x: np.ndarray, w: np.ndarray, rho: float, A: float, Iy: float, Iz: float):
    """The volume integrals of the beam (Gauss points ``x`` [m], weights ``w``): ``(ct0, J0,
    J1, cr0, cr1, me, gr, oe0, oe1)`` in the shapes the SID terms are built from (first
    order in the mode shapes; the section enters through ``rho {A, Iz, Iy}``)."""
    part_w = rho * np.array([A, Iz, Iy])  # weights of the parts (1, y, z): int rho {1, y^2, z^2} dA
    phi = mode_fields(modes, x)
    c = position_field(x)
    Scc = _outer(c, c, w, part_w)[0, 0]
    Sc = _outer(c, phi, w, part_w)[0]  # (nq, 3, 3): int c Phi_k^T
    Spp = _outer(phi, phi, w, part_w)  # (nq, nq, 3, 3): int Phi_i Phi_k^T
    ct0 = np.einsum("g,iga->ia", w * rho * A, phi[:, :, 0, :])
    eye = np.eye(3)

    J0 = np.trace(Scc) * eye - Scc
    trk = np.trace(Sc, axis1=1, axis2=2)
    J1 = 2.0 * trk[:, None, None] * eye - Sc - Sc.transpose(0, 2, 1)  # (nq, 3, 3)
    cr0 = _axial(Sc)
    cr1 = _axial(Spp.transpose(1, 0, 2, 3))  # [i, k, :] = int Phi_k x Phi_i
    me = np.trace(Spp, axis1=2, axis2=3)
    gr = -2.0 * (Sc.transpose(0, 2, 1) - trk[:, None, None] * eye)  # (nq, 3, 3)
    oe0 = oe_coefficients(Sc.transpose(0, 2, 1))
    oe1 = oe_coefficients(Spp)  # [i, k, 6]: centrifugal softening
    return ct0, J0, J1, cr0, cr1, me, gr, oe0, oe1


def _elastic_terms(modes, x: np.ndarray, w: np.ndarray, material: Material, section: Section,
                   me: np.ndarray):
    """``(ke, me, de, omega)``: the modal stiffness [N/m or N m] from the strain energy of
    each family, the symmetrized mass, the modal damping ``2 zeta omega m`` and the modal
    frequencies [rad/s]."""
    nq = len(modes)
    A, Iy, Iz, It = section.A, section.Iy, section.Iz, section.It
    ke = np.zeros((nq, nq))
    stiff = {"axial": (material.E * A, 1), "bending_xy": (material.E * Iz, 2),
             "bending_xz": (material.E * Iy, 2), "torsion": (material.G * It, 1)}
    for fam, (rigidity, order) in stiff.items():
        idx = [k for k, m in enumerate(modes) if m.family == fam]
        if idx:
            d = np.array([modes[k].form.derivative(x, order) for k in idx])
            ke[np.ix_(idx, idx)] = rigidity * np.einsum("g,ig,kg->ik", w, d, d)
    ke = 0.5 * (ke + ke.T)
    me = 0.5 * (me + me.T)
    omega = np.sqrt(np.diag(ke) / np.diag(me)) if nq else np.zeros(0)
    zeta = np.array([m.damping for m in modes])
    de = np.diag(2.0 * zeta * omega * np.diag(me))
    return ke, me, de, omega


def _second_order_terms(modes, x: np.ndarray, w: np.ndarray, L: float, rho_a: float,
                        frames: dict[str, float]):
    """The foreshortening terms: ``(ct1, oe1 stiffening, node phi_x by frame name)``."""
    nq = len(modes)
    # Phi_x[i, k](x) = -int_0^x Theta_i' Theta_k'. Its integrals over the volume,
    # int Phi_x dx and int x Phi_x dx, become single integrals by parts:
    # -int (L - xi) f(xi) dxi and -int (L^2 - xi^2)/2 f(xi) dxi.
    m0 = -rho_a * _slope_products(modes, x, w, L - x)
    m1 = -rho_a * _slope_products(modes, x, w, 0.5 * (L * L - x * x))
    ct1 = np.zeros((nq, 3, nq))
    ct1[:, 0, :] = m0
    s2 = np.zeros((nq, nq, 3, 3))
    s2[:, :, 0, 0] = m1  # int rho Phi2_ik c^T: only the x-x entry survives the section integral
    fx_nodes = {}
    for nname, xn in frames.items():
        if xn > 0.0:
            xs, ws = gauss_rule(0.0, xn, _segments(modes))
            fx_nodes[nname] = -_slope_products(modes, xs, ws, np.ones_like(xs))
    return ct1, oe_coefficients(s2), fx_nodes


def _j6(j: np.ndarray) -> np.ndarray:
    from fembs_py.sid.model import matrix_to_j6

    return matrix_to_j6(j)


def node_shapes(modes: tuple[BeamMode, ...], xn: float) -> tuple[np.ndarray, np.ndarray]:
    """Translation phi (3, nq) [m] and rotation psi (3, nq) [rad] per unit q at the axis point x = xn."""
    nq = len(modes)
    phi, psi = np.zeros((3, nq)), np.zeros((3, nq))
    xa = np.array([xn])
    for k, m in enumerate(modes):
        th, d1 = float(m.form(xa)[0]), float(m.form.derivative(xa, 1)[0])
        if m.family == "axial":
            phi[0, k] = th
        elif m.family == "bending_xy":
            phi[1, k], psi[2, k] = th, d1
        elif m.family == "bending_xz":
            phi[2, k], psi[1, k] = th, -d1
        else:
            psi[0, k] = th
    return phi, psi


def _node(name: str, xn: float, modes: tuple[BeamMode, ...], second_order: bool,
          fx: np.ndarray | None) -> Node:
    nq = len(modes)
    phi, psi = node_shapes(modes, xn)
    phi1 = None
    if second_order:
        # the foreshortening moves the node along x: phi.m1[0, i, k] = Phi_x[i, k](xn)
        phi1 = np.zeros((3, nq, nq))
        if fx is not None:
            phi1[0] = fx
    return Node(
        name=name,
        origin=Taylor(np.array([[xn], [0.0], [0.0]]), nq, phi[:, None, :], name=f"{name}.origin"),
        phi=Taylor(phi, nq, phi1, name=f"{name}.phi"),
        psi=Taylor(psi, nq, name=f"{name}.psi"),
        AP=Taylor(np.eye(3), nq, skew(psi.T).transpose(1, 2, 0), name=f"{name}.AP"),
    )
