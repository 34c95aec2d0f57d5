"""Errors of a run against a reference, and references cached on disk.

Error of one signal: ``max_t |y(t) - y_ref(t)| / range(y_ref)`` over the
reference's sample times (the run interpolated linearly onto them), where
``range = max(y_ref) - min(y_ref)``; a signal that does not move uses
``max |y_ref|`` instead, and one that stays zero uses 1 (its unit). A run that
stopped early, or whose samples are not finite, has error ``inf``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from flexsim.errors import FlexsimError

from .runs import RunOutcome, RunSettings, model_hash

log = logging.getLogger(__name__)


def signal_scale(ref: np.ndarray) -> float:
    """The range a signal's error is relative to (see the module docstring)."""
    ref = np.asarray(ref, dtype=float)
    if ref.size == 0 or not np.all(np.isfinite(ref)):
        return 1.0
    span = float(ref.max() - ref.min())
    if span > 0.0:
        return span
    peak = float(np.abs(ref).max())
    return peak if peak > 0.0 else 1.0


def signal_errors(run: RunOutcome, ref: RunOutcome, signals: Sequence[str]) -> dict[str, float]:
    """Relative max-norm error of each signal of ``run`` against ``ref`` (module docstring)."""
    t_ref = np.asarray(ref.time, dtype=float)
    t_run = np.asarray(run.time, dtype=float)
    out: dict[str, float] = {}
    tol_t = 1e-9 * max(1.0, float(t_ref[-1]) if t_ref.size else 1.0)
    complete = t_run.size >= 2 and t_ref.size >= 1 and t_run[-1] >= t_ref[-1] - tol_t and t_run[0] <= t_ref[0] + tol_t
    for name in signals:
        y_ref = np.asarray(ref.signals[name], dtype=float)
        y = np.asarray(run.signals.get(name, np.zeros(0)), dtype=float)
        if not complete or y.size != t_run.size or not np.all(np.isfinite(y)):
            out[name] = math.inf
            continue
        y_on_ref = np.interp(t_ref, t_run, y)
        out[name] = float(np.max(np.abs(y_on_ref - y_ref)) / signal_scale(y_ref))
    return out


#: Signal groups of the study charts: a signal of a flexible body's deformation (its modal
#: coordinates and rates, node displacements, stresses) is elastic; every other one (joints,
#: rigid-body motion, force elements) belongs to the mechanism.
MECHANISM, ELASTIC = "mechanism signals", "elastic signals"


def is_elastic_signal(name: str) -> bool:
    """Whether signal ``name`` measures deformation (``bodies.B.q.K``, ``bodies.B.qd.K``,
    ``bodies.B.node.N.displacement.x``, any ``stress``), not the mechanism's motion or forces."""
    parts = name.split(".")
    return (len(parts) >= 3 and parts[0] == "bodies" and parts[2] in ("q", "qd", "node")) or "stress" in name


def signal_groups(signals: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """The signals split into :data:`MECHANISM` and :data:`ELASTIC` (in their order; empty groups left out)."""
    groups = {MECHANISM: tuple(s for s in signals if not is_elastic_signal(s)),
              ELASTIC: tuple(s for s in signals if is_elastic_signal(s))}
    return {k: v for k, v in groups.items() if v}


def worst(errors: Mapping[str, float]) -> float:
    """The largest error of a run (``inf`` if there are none)."""
    return max(errors.values()) if errors else math.inf


def worst_of(attribute: str, doc: str) -> property:
    """A read-only property: :func:`worst` of the per-signal errors held in ``attribute``."""
    return property(lambda self: worst(getattr(self, attribute)), doc=doc)


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference solution and its own convergence check.

    Attributes
    ----------
    outcome
        The reference run (the tighter of the two).
    check
        The looser run it is checked against.
    settings, check_settings
        Their settings.
    self_error
        Per signal, the error of ``check`` against ``outcome``: an upper estimate
        of the reference's own error (errors below it are not resolved).
    """

    #: the reference's error estimate: the largest self error over the signals
    floor = worst_of("self_error", "Largest self error over the signals.")

    outcome: RunOutcome
    check: RunOutcome
    settings: RunSettings
    check_settings: RunSettings
    self_error: Mapping[str, float]


class ReferenceCache:
    """Reference runs on disk, keyed by model hash and settings.

    Parameters
    ----------
    directory
        Where the ``.npz`` files go (created on first write); None = no caching.
    """

    def __init__(self, directory: str | os.PathLike | None):
        self.directory = Path(directory) if directory is not None else None

    def _path(self, model, settings: RunSettings) -> Path | None:
        if self.directory is None:
            return None
        import hashlib

        key = json.dumps({"model": model_hash(model), "settings": settings.key()}, sort_keys=True)
        return self.directory / f"ref-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"

    def get(self, model, settings: RunSettings, runner: Callable) -> tuple[RunOutcome, bool]:
        """The cached run, or run it and store it; also whether it came from the cache."""
        path = self._path(model, settings)
        if path is not None and path.is_file():
            try:
                with np.load(path, allow_pickle=False) as data:
                    return RunOutcome.from_npz(data), True
            except (OSError, ValueError, KeyError) as exc:
                log.warning("ignoring unreadable reference cache %s (%s)", path, exc)
        out = runner(model, settings)
        if path is not None and out.ok:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(path.stem + ".tmp.npz")
            np.savez(tmp, **out.to_npz_dict())
            os.replace(tmp, path)
        return out, False


def compute_reference(model, runner: Callable, settings: RunSettings, check_settings: RunSettings,
                      signals: Sequence[str] | None, cache: ReferenceCache | None = None,
                      max_self_error: float = 1e-3) -> Reference:
    """Run (or fetch) the reference and its check; FlexsimError if either fails or they disagree.

    Parameters
    ----------
    settings, check_settings
        The reference (tightest) and a looser check setting of the same method.
    signals
        Signals compared (None = every recorded one).
    max_self_error
        Largest accepted self error (relative, per signal): a reference that
        has not converged to this is refused rather than silently used.
    """
    cache = cache or ReferenceCache(None)
    ref, hit = cache.get(model, settings, runner)
    if not ref.ok:
        raise FlexsimError(f"the reference run ({settings.label()}) failed: {ref.message}")
    chk, _ = cache.get(model, check_settings, runner)
    if not chk.ok:
        raise FlexsimError(f"the reference check run ({check_settings.label()}) failed: {chk.message}")
    from .runs import checked_signals

    names = checked_signals(ref.signals, signals)
    self_err = signal_errors(chk, ref, names)
    bad = {k: v for k, v in self_err.items() if not v <= max_self_error}
    if bad:
        raise FlexsimError(f"the reference has not converged: {check_settings.label()} and {settings.label()} "
                           f"differ by {', '.join(f'{k}: {v:.2e}' for k, v in bad.items())} "
                           f"(> {max_self_error:g} of the signal range); tighten the reference")
    log.info("reference %s%s: self error %.2e", settings.label(), " (cached)" if hit else "", worst(self_err))
    return Reference(ref, chk, settings, check_settings, self_err)


def tightened_reference(model, runner: Callable, ref: Reference, cache: ReferenceCache | None,
                        target: float, min_tolerance: float) -> Reference:
    """Tighten a converged reference until its self error is at most ``target``.

    Each pass runs the same method at a tenth of the reference's tolerance and checks it
    against the previous reference (whose run is reused: one run a pass), down to
    ``min_tolerance``; the tightest reference reached is returned, with its own self
    error, whether or not it met ``target`` (the chart draws what was reached, and the
    log says so). A tighter run that fails keeps the last reference.
    """
    cache = cache or ReferenceCache(None)
    names = list(ref.self_error)
    while ref.floor > target:
        tol = (ref.settings.tolerance or 0.0) / 10.0
        if not tol >= min_tolerance * (1.0 - 1e-9):
            log.warning("reference %s: self error %.2e above %.0e at the tightest tolerance %.0e",
                        ref.settings.label(), ref.floor, target, min_tolerance)
            break
        settings = dataclasses.replace(ref.settings, tolerance=tol)
        out, _ = cache.get(model, settings, runner)
        if not out.ok:
            log.warning("tighter reference %s failed (%s); keeping %s", settings.label(), out.message,
                        ref.settings.label())
            break
        self_err = signal_errors(ref.outcome, out, names)
        log.info("reference %s: self error %.2e (against %s)", settings.label(), worst(self_err),
                 ref.settings.label())
        ref = Reference(out, ref.outcome, settings, ref.settings, self_err)
    return ref

