"""Mechanisms in the loop: signals read by force elements, controllers, Python force laws.

- :mod:`flexsim.control.inputs`: output signals (``[outputs]`` names) evaluated from the
  current state inside every step, as inputs of force elements;
- :mod:`flexsim.control.states`: internal states of force elements (PID integral,
  actuator lag, derivative filter) integrated with the mechanics by every integrator;
- :mod:`flexsim.control.pid`: the ``type = "pid"`` element;
- :mod:`flexsim.control.python_law`: the ``type = "python"`` element.

See docs/control.md.
"""

from .inputs import InputReader
from .pid import PID
from .python_law import PythonLaw, load_callable
from .states import ElementStates

__all__ = ["InputReader", "PID", "PythonLaw", "ElementStates", "load_callable"]
