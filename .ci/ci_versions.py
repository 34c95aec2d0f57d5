"""pytest plugin of ``.ci/run``: the CPU and the versions the install brought, before the tests.

Loaded through ``PYTEST_ADDOPTS="-p ci_versions"`` (with ``.ci`` on ``PYTHONPATH``), so that the
install and test line of ``.ci/run`` stays exactly the README's. A result that depends on the
machine or on a dependency release can then be traced from the CI log alone.
"""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata

#: Distributions whose versions are recorded (the numerics and the file formats).
PACKAGES = ("numpy", "scipy", "numba", "scikit-fem", "h5py", "meshio", "gmsh", "mkl")
#: Environment variables that change the numerics (BLAS threads and kernels).
ENVIRONMENT = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_CORETYPE")


def cpu_model() -> str:
    """The CPU model name (``/proc/cpuinfo``; elsewhere what ``platform`` knows)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def openblas_cores() -> str:
    """The OpenBLAS kernels numpy and scipy picked at run time (``get_corename``), if they use
    OpenBLAS: the CPU-dependent part of their rounding."""
    import ctypes
    import glob

    out = []
    for pkg in ("numpy", "scipy"):
        try:
            mod = __import__(pkg)
        except ImportError:
            continue
        libs = os.path.join(os.path.dirname(os.path.dirname(mod.__file__)), f"{pkg}.libs")
        for path in sorted(glob.glob(os.path.join(libs, "lib*openblas*.so*"))):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for sym in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                        "openblas_get_corename64_", "openblas_get_corename"):
                fn = getattr(lib, sym, None)
                if fn is not None:
                    fn.restype = ctypes.c_char_p
                    out.append(f"{pkg}: {fn().decode()}")
                    break
    return ", ".join(out) or "not found"


def version_lines() -> list[str]:
    """One line each: Python, the CPU, the packages and the numerics' environment variables."""
    lines = [f"python {platform.python_version()} ({sys.executable})",
             f"cpu {cpu_model()}, {os.cpu_count()} logical cores, {platform.system()} {platform.machine()}"]
    for name in PACKAGES:
        try:
            lines.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            lines.append(f"{name} not installed")
    lines.append(f"openblas kernels {openblas_cores()}")
    env = ", ".join(f"{k}={os.environ[k]}" for k in ENVIRONMENT if k in os.environ) or "none set"
    lines.append(f"environment {env}")
    return lines


def pytest_sessionstart(session) -> None:
    config = session.config
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: the controller prints
        return
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if reporter is None:
        return
    for line in version_lines():
        reporter.write_line(f"[ci] {line}")
