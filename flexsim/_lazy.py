"""Names of a package that are imported on first use (module ``__getattr__``, PEP 562).

Keeps ``import flexsim`` (and its sub-packages) light: numpy-heavy modules load when a
name from them is first asked for.
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable, Mapping


def lazy_getattr(package: str, table: Mapping[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for ``package`` that imports ``table[name]`` on first use.

    ``table`` maps a public name to the module that defines it: ``".scene"`` (relative to
    ``package``), ``"flexsim.bands"`` (absolute) or ``"runs"`` (a submodule of
    ``package``). The value is kept in the package, so the import happens once.
    """

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        if module.startswith("."):
            mod = importlib.import_module(module, package)
        else:
            mod = importlib.import_module(module if "." in module else f"{package}.{module}")
        value = getattr(mod, name)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__
