"""flexsim: a flexible multibody simulator in the floating frame of reference.

Entry points (imported lazily, so ``import flexsim`` stays light)::

    model = flexsim.load("model.toml")      # validate the model file
    result = model.run()                     # simulate; results in model.results.h5
    res = flexsim.read_results(result.results_path)

    model = flexsim.Model.from_dict({...}, base_dir=".")   # or flexsim.loads(toml_text)
    stiffer = model.with_values({"bodies.rod.damping": 0.02})
    res = stiffer.run(output=None).results   # kept in memory: res.time, res.signal("...")
"""

__version__ = "0.1.0"

__all__ = ["load", "loads", "read_results", "Model", "RunResult", "__version__"]

from flexsim._lazy import lazy_getattr

_LAZY = {"load": "flexsim.api", "loads": "flexsim.api", "Model": "flexsim.api", "RunResult": "flexsim.api",
         "read_results": "flexsim.results"}


__getattr__ = lazy_getattr(__name__, _LAZY)
