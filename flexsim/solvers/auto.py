"""``integrator = "auto"`` (the default): the method chosen by the model.

Rule (:func:`choose`; docs/theory-simulator.md section 5 and docs/convergence.md):

* a model with flexible bodies (any modal coordinate) runs ``radau-index1``;
* a rigid model runs ``gen-alpha``;
* integrator options, when given, must belong to the chosen method; if they belong only to
  the other one, that one runs (the options name the method), and options neither knows
  are refused naming them.

Why: the elastic coordinates are what the toolchain is for, and their start-up transients
(a body released under load rings at its constrained frequency) are resolved oscillations
that a second-order method follows only at very small steps. On the small-deflection
benchmark (benchmarks/convergence/pendulum.toml) gen-alpha's error in the elastic
coordinate falls as h^2 (fixed steps: 1.35e-3 of its range at 8 us = 80 steps per period
of the 1.5 kHz ringing, 8.5e-5 at 2 us) and does not depend on ``rho_inf`` (numerical
damping is not the cause); its adaptive run at the default tolerance leaves 2.0e-3 there
(tests/flexsim/solvers/test_convergence_benchmark.py). Radau IIA (order 5) meets 2.5e-6 at
the same tolerance in 418 steps. A rigid model has no such transient: gen-alpha holds the
mechanism signals of the benchmark within 3.1e-5 of their ranges at the default tolerance,
at a fraction of radau's cost per step. The shipped scenes name their integrator
(gen-alpha, for speed at moderate accuracy), so "auto" does not change them.
"""

from __future__ import annotations

import logging

from flexsim.errors import FlexsimError

from .base import Integrator, get_integrator, register
from .genalpha import GenAlpha
from .index1 import RadauIndex1

log = logging.getLogger(__name__)

#: The method of a model with flexible bodies, and of a rigid one.
FLEXIBLE_METHOD = "radau-index1"
RIGID_METHOD = "gen-alpha"


def choose(system, options=None) -> tuple[str, str]:
    """``(integrator name, reason)`` for a finalized ``system`` and the run's integrator
    ``options`` (module docstring)."""
    nq = int(sum(int(b.nq) for b in system.bodies))
    first, second = (FLEXIBLE_METHOD, RIGID_METHOD) if nq else (RIGID_METHOD, FLEXIBLE_METHOD)
    why = (f"{nq} modal coordinate(s): a high-order method resolves their transients" if nq
           else "rigid model: no elastic transients to resolve")
    keys = set(dict(options or {}))
    if not keys or keys <= set(get_integrator(first).OPTIONS):
        return first, why
    if keys <= set(get_integrator(second).OPTIONS):
        return second, f"the options {', '.join(sorted(keys))} are {second}'s"
    raise FlexsimError(f"integrator 'auto': the options {', '.join(sorted(keys))} belong to neither "
                       f"{first} nor {second} together; name the integrator")


@register("auto")
class Auto(Integrator):
    """The method chosen by the model (module docstring); its options are those of the
    chosen method. The chosen name is the attribute ``chosen``."""

    adaptive = True
    OPTIONS = {**RadauIndex1.OPTIONS, **GenAlpha.OPTIONS}

    def __init__(self, system, settings):
        super().__init__(system, settings)
        self.chosen, reason = choose(system, self.options)
        log.info("integrator auto: %s (%s)", self.chosen, reason)
        self.inner = get_integrator(self.chosen)(system, settings)
        self.counters = self.inner.counters  # drift and steps land in the chosen method's record

    def run(self, t0, c0, u0, lam0, on_sample):
        return self.inner.run(t0, c0, u0, lam0, on_sample)

