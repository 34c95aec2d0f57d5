"""The FMU's slave class (copied into the FMU as ``flexsim_slave.py``; pythonfmu runs it).

It reads ``resources/flexsim_fmu.json`` (written by :func:`flexsim.fmu.export.build_fmu`):
the packed model file, the inputs with their defaults, the outputs, the parameters with their
start values, the communication step. The host's Python must have flexsim installed
(docs/fmu.md). Only the standard library, pythonfmu and flexsim are imported.
"""

import json
import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status


class FlexsimModel(Fmi2Slave):
    author = "flexsim"
    description = "flexsim multibody model (co-simulation)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources, "flexsim_fmu.json"), encoding="utf-8") as fh:
            self._meta = json.load(fh)
        meta = self._meta
        self.modelName = meta["model_name"]
        self.default_experiment = DefaultExperiment(0.0, meta["t_end"], meta["step"])
        self._in = {k: float(v) for k, v in meta["inputs"].items()}
        self._par = {k: float(v) for k, v in meta["parameters"].items()}
        self._out = {k: 0.0 for k in meta["outputs"]}
        self._sim = None
        self._t_stop = None
        for name in self._par:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        getter=lambda n=name: self._par[n],
                                        setter=lambda v, n=name: self._set_par(n, v)), nested=False)
        for name in self._in:
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda n=name: self._in[n],
                                        setter=lambda v, n=name: self._set_in(n, v)), nested=False)
        for name in self._out:
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda n=name: self._get_out(n)), nested=False)

    def _set_par(self, name, value):
        if self._sim is not None:
            self.log(f"parameter {name} cannot change after initialization", Fmi2Status.warning)
            return
        self._par[name] = float(value)

    def _set_in(self, name, value):
        self._in[name] = float(value)
        if self._sim is not None:
            self._sim.set_input(name, value)

    def _get_out(self, name):
        return self._sim.values[name] if self._sim is not None else self._out[name]

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t_stop = stop_time

    def exit_initialization_mode(self):
        from flexsim.fmu.runtime import CoSimulation

        path = os.path.join(self.resources, "model", self._meta["model_file"])
        self._sim = CoSimulation(path, dict(self._par))
        for name, value in self._in.items():
            self._sim.set_input(name, value)
        self._sim.start(self._t_stop)

    def do_step(self, current_time, step_size):
        try:
            self._sim.advance(current_time, step_size)
        except Exception as exc:  # reported to the master, which stops
            self.log(f"flexsim: {exc}", Fmi2Status.error)
            return False
        return True

    def terminate(self):
        if self._sim is not None:
            self._sim.terminate()
