"""flexsim stepped between communication points: the engine behind an exported FMU.

One run of the model (:func:`flexsim.simulate.simulate`, the model's integrator and
settings, ``t_end`` = the master's stop time) goes on in a worker thread. Its output samples
are the communication points: the output step of the model is the FMU's communication step
(a ``do_step`` may span several). At each sample the worker hands the outputs over and waits;
the master may then set inputs, which hold over the next interval (zero-order hold: the
value set at t_k applies on (t_k, t_k+1], its end included), and asks for the next point.
So the FMU computes exactly what ``flexsim run`` computes with ``hold`` functions taking the
same values over the same intervals (same steps, same error control), which is how it is
tested (tests/flexsim/fmu).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import queue
import threading
import tomllib
from pathlib import Path

from flexsim.errors import FlexsimError, ModelFileError, SimulationError

log = logging.getLogger(__name__)

#: relative slack when matching a requested time to the output grid
GRID_SLACK = 1e-9
#: integrators whose steps end on every output time (the communication points), so that an
#: input set at a point acts from there on; scipy's radau/bdf step across output times and
#: interpolate (an input change would act from inside their current step)
FMU_INTEGRATORS = ("gen-alpha", "gen-alpha-fixed", "rk45-index1")


def check_integrator(spec) -> None:
    """Refuse a model whose integrator cannot be stepped between communication points."""
    sim = spec.simulation
    if sim.integrator not in FMU_INTEGRATORS:
        raise ModelFileError(f"an FMU needs an integrator whose steps end on the communication "
                             f"points: one of {', '.join(FMU_INTEGRATORS)}, got {sim.integrator!r}",
                             spec.path, "simulation.integrator")
    if (getattr(sim, "options", None) or {}).get("dense_output"):
        raise ModelFileError("an FMU needs steps that end on the communication points: "
                             "dense_output = false", spec.path, "simulation.options.dense_output")


class _Stop(SimulationError):
    """The master terminated the FMU: ends the worker's run."""


class CoSimulation:
    """A model run stepped from outside.

    Parameters
    ----------
    model_path
        The model file (with ``[fmu]``).
    parameters
        Dotted model keys -> numbers (the FMU parameters), applied before the build.

    Attributes
    ----------
    inputs
        Input name -> its default value.
    outputs
        Output signal names (``[fmu].outputs``).
    dt
        Communication step [s] (the model's output step).
    """

    def __init__(self, model_path, parameters: dict | None = None):
        from flexsim.model.controls import input_functions
        from flexsim.model.dotted import set_values
        from flexsim.model.loader import load_data, load_model

        path = Path(model_path)
        spec = load_model(path)
        if parameters:
            data = set_values(tomllib.loads(spec.text), parameters, path)
            spec = load_data(data, path, spec.text)
        if spec.fmu is None:
            raise FlexsimError(f"{path}: the model has no [fmu] table (outputs to expose)")
        check_integrator(spec)
        self.spec = spec
        functions = input_functions(spec.forces)
        names = spec.fmu.inputs if spec.fmu.inputs is not None else tuple(sorted(functions))
        self._inputs = {n: functions[n] for n in names}
        self.inputs = {n: fns[0].default for n, fns in self._inputs.items()}
        self.outputs = tuple(s.text for s in spec.fmu.output_signals)
        self._signals = spec.fmu.output_signals
        self.dt = float(spec.simulation.output_step)
        self.values = {n: math.nan for n in self.outputs}
        self.t = 0.0
        self._thread = None
        self._to_worker: queue.Queue = queue.Queue()
        self._to_master: queue.Queue = queue.Queue()
        self.stats = None

    # ------------------------------------------------------------ master side
    def set_input(self, name: str, value: float) -> None:
        """Hold ``value`` for input ``name`` from the current communication point on."""
        for fn in self._inputs[name]:
            fn.set(float(value))
        self.inputs[name] = float(value)

    def start(self, t_stop: float | None = None) -> None:
        """Start the run (consistent initial state, outputs at t = 0)."""
        from flexsim.build import build_system

        settings = self.spec.simulation
        if t_stop is not None and t_stop > 0.0:
            settings = dataclasses.replace(settings, t_end=float(t_stop))
        self.t_end = float(settings.t_end)
        for fns in self._inputs.values():  # values set before the start are no jump
            for fn in fns:
                fn.jumps_at(0.0, 0.0)
        system = build_system(self.spec)
        self._thread = threading.Thread(target=self._work, args=(system, settings),
                                        name="flexsim-fmu", daemon=True)
        self._target = 0.0
        self._thread.start()
        self._wait()

    def advance(self, t: float, h: float) -> None:
        """From communication point ``t`` to ``t + h`` (a whole number of output steps).

        Raises
        ------
        SimulationError
            ``h`` is not a multiple of the communication step, the time is beyond the run's
            stop time, or the run failed (its message).
        """
        n = h / self.dt
        if round(n) < 1 or abs(n - round(n)) > 1e-6:
            raise SimulationError(f"the communication step {h:g} s must be a multiple of the "
                                  f"model's output step {self.dt:g} s", t)
        if abs(t - self.t) > GRID_SLACK * max(1.0, abs(t)) + 1e-12:
            raise SimulationError(f"the FMU is at t = {self.t:.9g} s, asked to step from "
                                  f"{t:.9g} s", t)
        target = t + h
        if target > self.t_end * (1.0 + GRID_SLACK) + 1e-12:
            raise SimulationError(f"t = {target:g} s is beyond the stop time {self.t_end:g} s", t)
        self._target = target
        self._to_worker.put(target)
        self._wait()

    def terminate(self) -> None:
        """End the worker (if still running)."""
        if self._thread is not None and self._thread.is_alive():
            self._to_worker.put(None)
            self._thread.join(timeout=30.0)

    def _wait(self) -> None:
        kind, payload = self._to_master.get()
        if kind == "failed":
            raise SimulationError(payload)

    # ------------------------------------------------------------ worker side
    def _work(self, system, settings) -> None:
        from flexsim.simulate import simulate

        def on_output(t, record):
            for s in self._signals:
                self.values[s.text] = s.value(record[s.source])
            self.t = t
            if t >= self._target - GRID_SLACK * max(1.0, abs(t)) - 1e-12:
                self._to_master.put(("at", t))
                target = self._to_worker.get()
                if target is None:
                    raise _Stop("terminated by the master")

        try:
            stats = simulate(system, settings, on_output)
        except BaseException as exc:  # noqa: BLE001 - reported to the master thread
            self._to_master.put(("failed", f"{type(exc).__name__}: {exc}"))
            return
        self.stats = stats
        if stats.status != "ok" and "terminated by the master" not in stats.message:
            self._to_master.put(("failed", stats.message))
        else:
            self._to_master.put(("failed", f"the run ended at t = {stats.t_reached:g} s "
                                 f"(stop time {self.t_end:g} s)"))
