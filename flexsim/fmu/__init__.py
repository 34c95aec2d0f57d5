"""FMI 2.0 co-simulation export of a model (``flexsim fmu MODEL -o model.fmu``, docs/fmu.md).

- :mod:`flexsim.fmu.runtime`: :class:`CoSimulation`, flexsim stepped between communication
  points with inputs held (what the FMU's slave calls);
- :mod:`flexsim.fmu.export`: :func:`build_fmu`, the archive (pythonfmu's FMI wrapper, the
  slave, the model and its SID files).
"""

from .runtime import CoSimulation

__all__ = ["CoSimulation"]
