"""The compile notice of a first run (issue 13 item 7): one line while numba compiles the
kernels, none when they come from its cache; the results do not depend on which."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexsim
from flexsim import compile_notice

ROOT = Path(__file__).resolve().parents[2]

PENDULUM = """
[simulation]
t_end = 0.5
output_step = 0.05
gravity = [0.0, -9.81, 0.0]

[bodies.bob]
type = "rigid"
mass = 1.0
inertia = [1e-3, 1e-3, 1e-3]
com = [1.0, 0.0, 0.0]

[joints.pivot]
type = "revolute"
body1 = "world"
body2 = "bob"
axis = [0.0, 0.0, 1.0]

[outputs]
signals = ["joints.pivot.position", "joints.pivot.velocity"]
plot = false
"""


def _probe(module: str):
    """A fresh numba function that appears to live in ``module`` (never cached: each call of
    this helper compiles once)."""
    from numba import njit

    ns: dict = {}
    exec("def probe(x):\n    return 2.0 * x\n", ns)
    fn = ns["probe"]
    fn.__module__ = module
    return njit(cache=False)(fn)


@pytest.fixture
def fresh_listener():
    compile_notice.uninstall()
    compile_notice.install()
    yield
    compile_notice.uninstall()


def _notices(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "flexsim.compile_notice"]


def test_first_compile_of_a_flexsim_kernel_is_announced_once(fresh_listener, caplog):
    with caplog.at_level(logging.INFO, logger="flexsim.compile_notice"):
        _probe("tests.somewhere")(1.0)           # not a flexsim kernel: no word
        assert _notices(caplog) == []
        _probe("flexsim.mbs.probe")(1.0)         # compiles: the notice, at WARNING
        _probe("flexsim.mbs.probe2")(1.0)        # a second compile says nothing more
    assert _notices(caplog) == [compile_notice.MESSAGE]
    (rec,) = [r for r in caplog.records if r.name == "flexsim.compile_notice"]
    assert rec.levelno == logging.WARNING       # the CLI shows WARNING by default


def test_install_is_idempotent(fresh_listener, caplog):
    compile_notice.install()
    with caplog.at_level(logging.INFO, logger="flexsim.compile_notice"):
        _probe("flexsim.mbs.probe3")(1.0)
    assert _notices(caplog) == [compile_notice.MESSAGE]  # one listener, one line


def _run(model: Path, out: str, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.run([sys.executable, "-m", "cli.flexsim", "run", str(model), "-o", out,
                           "--no-plot"], capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=1800)


@pytest.mark.slow
def test_cold_cache_shows_the_line_warm_cache_does_not(tmp_path):
    """Two real runs on an empty numba cache directory: the first compiles (~1 min of CPU)
    and says so in one line on stderr; the second loads the cache and is silent."""
    model = tmp_path / "m.toml"
    model.write_text(PENDULUM)
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    cold = _run(model, str(tmp_path / "cold.h5"), cache)
    assert cold.returncode == 0, cold.stderr
    line = f"flexsim: WARNING: {compile_notice.MESSAGE}"
    assert cold.stderr.splitlines().count(line) == 1, cold.stderr
    assert any(cache.rglob("*.nbi"))  # the compile filled the (formerly empty) cache
    warm = _run(model, str(tmp_path / "warm.h5"), cache)
    assert warm.returncode == 0, warm.stderr
    assert "compiling" not in warm.stderr, warm.stderr
    a = flexsim.read_results(tmp_path / "cold.h5")
    b = flexsim.read_results(tmp_path / "warm.h5")
    assert a.stats.status == b.stats.status == "ok"
    np.testing.assert_array_equal(a.time, b.time)
    # The cached kernels are the machine code the cold run compiled, so the runs are the same
    # computation: expected bitwise equal; the 1e-13 margin only allows a threaded BLAS's
    # summation order in the dense solves to differ between processes.
    for key in a.signals:
        np.testing.assert_allclose(a.signals[key], b.signals[key], rtol=1e-13, atol=1e-15)
    assert set(a.signals) == {"joints.pivot.position", "joints.pivot.velocity"}
    assert np.ptp(a.signals["joints.pivot.position"]) > 0.5  # it swung: a real comparison
