"""The run settings: one record, one place for each default.

:class:`RunSettings` is what a run needs to know about its time integration. It is read
from a model file's ``[simulation]`` table (:class:`flexsim.model.spec.SimulationSpec`
extends it with the model's gravity and body defaults), built in code for
:func:`flexsim.simulate.simulate` (``flexsim.simulate.Settings`` is this class) and
handed to the integrators (``flexsim.solvers.SolverSettings`` is this class too).
A study's per-run changes (``flexsim.studies.runs.RunSettings``, None = keep the model's)
are applied to it with :meth:`RunSettings.with_changes`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

#: Registry name of the default integrator.
DEFAULT_INTEGRATOR = "auto"
#: Default relative tolerance ``rtol`` [-] of adaptive methods.
DEFAULT_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class RunSettings:
    """How a run integrates in time.

    Parameters
    ----------
    t_end
        End time [s] (the run starts at t = 0).
    integrator
        Registry name of the integrator (``flexsim.solvers.available()``).
    tolerance
        Relative error tolerance ``rtol`` [-] of adaptive methods.
    step
        Fixed step [s] of fixed-step methods, initial step of adaptive ones.
    output_step
        Time [s] between recorded samples.
    start
        ``"initial"`` (initial conditions made consistent at t = 0) or ``"static"``
        (static equilibrium at t = 0 with drives frozen).
    max_cpu_time
        CPU-time budget [s] (``inf`` = none); when exceeded the run stops cleanly.
    options
        Integrator options (validated against the chosen integrator's ``OPTIONS``, e.g.
        ``rho_inf``, ``stabilization``); empty = the method's defaults.
    atol
        Absolute tolerances: None (automatic per coordinate class), a positive number
        (every coordinate) or a dict of classes ``translation`` [m], ``rotation`` [rad],
        ``modal`` (a number or body name -> number); see ``flexsim.solvers.weights``.
    """

    t_end: float = 1.0
    integrator: str = DEFAULT_INTEGRATOR
    tolerance: float = DEFAULT_TOLERANCE
    step: float = 1e-3
    output_step: float = 0.01
    start: str = "initial"
    max_cpu_time: float = math.inf
    options: dict = field(default_factory=dict)
    atol: float | dict | None = None

    def __post_init__(self):
        # None for "no options" is accepted from callers; integrators read a dict
        if self.options is None:
            object.__setattr__(self, "options", {})

    def with_changes(self, **changes: Any) -> "RunSettings":
        """A copy with the given fields replaced; None values keep the current ones."""
        kept = {k: v for k, v in changes.items() if v is not None}
        return dataclasses.replace(self, **kept) if kept else self

    def run_settings(self) -> "RunSettings":
        """These settings as a plain :class:`RunSettings` (drops the fields of a subclass,
        e.g. a model's gravity)."""
        if type(self) is RunSettings:
            return self
        return RunSettings(**{f.name: getattr(self, f.name) for f in dataclasses.fields(RunSettings)})


def run_settings_of(settings: Any) -> RunSettings:
    """``settings`` as a :class:`RunSettings`: itself, the run part of a subclass (a
    model's ``SimulationSpec``), or the fields of any object that has them (missing
    ones take the defaults)."""
    if isinstance(settings, RunSettings):
        return settings.run_settings()
    values = {f.name: getattr(settings, f.name) for f in dataclasses.fields(RunSettings)
              if hasattr(settings, f.name)}
    return RunSettings(**values)
