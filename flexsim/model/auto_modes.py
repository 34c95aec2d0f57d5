"""``modes = "auto"``: the modes of a flexible body chosen from the scene's excitation band.

The band comes from :func:`flexsim.bands.auto_mode_band` (drive speeds, load
frequencies and the significant harmonics of ``joint_force`` functions at their argument's
speed, times ``[simulation].auto_modes_safety``); see docs/model-format.md and
docs/study-modes.md.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from types import SimpleNamespace
from typing import Callable

import numpy as np

from .fields import Section
from .spec import SimulationSpec

log = logging.getLogger("flexsim.model.loader")

#: ``modes = "auto"`` on a beam: at most this many ordinals per family are candidates.
AUTO_BEAM_MAX_ORDINAL = 32


def is_auto(sec: Section, explicit_form: str) -> bool:
    """Whether ``modes = "auto"``; any other string is an error naming the allowed forms."""
    raw = sec.raw("modes", None)
    if isinstance(raw, str) and raw != "auto":
        raise sec.error(f'unknown modes {raw!r}: expected {explicit_form}, or "auto" (the modes in the band '
                        "of the scene's excitation, docs/study-modes.md)", "modes")
    return raw == "auto"


def _sid_frequencies(sid) -> np.ndarray:
    """``sqrt(Ke_ii / Me_ii) / 2 pi`` [Hz] per modal coordinate (as ``flexsim.studies.modes``).

    Exact for modal coordinates (diagonal Ke, Me); for a coordinate that is not a mode it is
    the coordinate's Rayleigh quotient, which keeps the number-to-coordinate mapping that a
    generalized eigenproblem would lose.
    """
    k = np.diag(np.asarray(sid.Ke.m0, dtype=float))
    m = np.diag(np.asarray(sid.Me.m0, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(m > 0.0, k / m, np.inf)
    return np.sqrt(np.clip(ratio, 0.0, None)) / (2.0 * np.pi)


def beam_family_frequencies(beam, count: int) -> dict[str, np.ndarray]:
    """The first ``count`` analytic frequencies [Hz] of each family of a parsed beam.

    Bending ``(beta L)^2 / L^2 sqrt(E I / (rho A))`` (Iz for bending_xy, Iy for bending_xz),
    axial ``beta sqrt(E / rho)``, torsion ``beta sqrt(G It / (rho Ip))``: the Euler-Bernoulli
    and wave equations whose eigenforms ``flexsim.beam`` uses (its Ke / Me give the same).
    """
    from flexsim.beam.eigenforms import bending_roots, wave_form

    L, mat, s = beam.length, beam.material, beam.section
    n = np.arange(1, count + 1)
    out = {}
    for fam, inertia in (("bending_xy", s.Iz), ("bending_xz", s.Iy)):
        beta = bending_roots(tuple(beam.ends[fam]), count) / L
        out[fam] = beta ** 2 * np.sqrt(mat.E * inertia / (mat.rho * s.A)) / (2.0 * np.pi)
    for fam, speed in (("axial", np.sqrt(mat.E / mat.rho)), ("torsion", np.sqrt(mat.G * s.It / (mat.rho * s.Ip)))):
        beta = np.array([wave_form(tuple(beam.ends[fam]), int(k), L).beta_l for k in n]) / L
        out[fam] = beta * speed / (2.0 * np.pi)
    return out


def apply_auto_modes(body, sec: Section, sim: SimulationSpec, joints, forces, *,
                     parse_beam: Callable[[Section, dict, SimulationSpec], object]):
    """The body with ``modes = "auto"`` resolved: the modes in the excitation band.

    The band is ``flexsim.bands.auto_mode_band`` of the parsed joints and forces with
    ``[simulation].auto_modes_safety``; the modes are chosen by ``select_modes_in_band``
    (at least one). The choice and its reason are logged (INFO) and kept in ``modes_reason``.
    A beam is parsed again with the chosen ordinals by ``parse_beam(sec, data, sim)`` (the
    loader's, handed down so that this module needs nothing of the loader).
    """
    from flexsim.bands import auto_mode_band, select_modes_in_band

    scene = SimpleNamespace(joints=joints, forces=forces, simulation=sim)
    # a joint_force whose argument speed is unknown is left out with a WARNING naming this key
    f_max, band_why = auto_mode_band(scene, safety=sim.auto_modes_safety,
                                     where=f"{sec.path} [{sec.dotted('modes')}]: ")
    if body.type == "modal":
        numbers, why = select_modes_in_band(_sid_frequencies(body.sid), f_max)
        damping = None if body.damping is None or not len(body.damping) else \
            np.full(len(numbers), body.damping[0])
        body = replace(body, sid=body.sid.with_modes(np.array(numbers) - 1), modes=tuple(numbers),
                       damping=damping)
    else:
        freqs = beam_family_frequencies(body.beam, AUTO_BEAM_MAX_ORDINAL)
        # per family the ordinals in the band and the first above it (the minimum rule may need it)
        cands = [(fam, k + 1, float(f[k])) for fam, f in freqs.items()
                 for k in range(min(len(f), int(np.sum(f <= f_max)) + 1))]
        numbers, why = select_modes_in_band([c[2] for c in cands], f_max)
        picked = [cands[i - 1] for i in numbers]
        table = {fam: sorted(o for g, o, _ in picked if g == fam) for fam in freqs}
        table = {fam: lst for fam, lst in table.items() if lst}
        inside = sum(f <= f_max for _, _, f in picked)
        why = (f"kept {', '.join(f'{fam}:{o} ({f:.4g} Hz)' for fam, o, f in picked)}: {inside} within "
               f"{f_max:.4g} Hz" + (f", {len(picked) - inside} above it kept as the minimum of 1"
                                    if inside < len(picked) else ""))
        next_out = [f"{fam}:{len(table.get(fam, [])) + 1} ({freqs[fam][len(table.get(fam, []))]:.4g} Hz)"
                    for fam in freqs if len(table.get(fam, [])) < AUTO_BEAM_MAX_ORDINAL]
        why += f"; the lowest left out per family: {', '.join(next_out)}"
        full = [fam for fam, f in freqs.items() if f[-1] <= f_max]
        if full:
            why += f"; capped at {AUTO_BEAM_MAX_ORDINAL} ordinals of {', '.join(full)}"
            log.warning("%s [%s]: the band %.4g Hz holds more than %d %s modes; only the first %d are kept",
                        sec.path, sec.dotted("modes"), f_max, AUTO_BEAM_MAX_ORDINAL, "/".join(full),
                        AUTO_BEAM_MAX_ORDINAL)
        beam = parse_beam(sec, {**sec.data, "modes": table}, sim)
        body = replace(body, beam=beam)
    reason = f"{band_why}; {why}"
    log.info("%s [%s]: modes = \"auto\": %s", sec.path, sec.dotted("modes"), reason)
    return replace(body, modes_reason=reason)
